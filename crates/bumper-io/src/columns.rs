//! Users' own logs: how a log names its columns and which conventions it uses, when it is not
//! written in bumper's own format (docs/log-format.md, *Other logs*). The `[log]` section of a
//! configuration file; every key defaults to bumper's format, so a log already in that format
//! needs none of it.
//!
//! A log exported from a robot's recorder (a ROS bag through `rostopic echo -p`, a controller's
//! CSV dump) is read as it is: its column names, a time column in another unit (nanosecond
//! stamps), joint names that differ from the URDF's, base velocities in the world frame. Nothing
//! is rewritten on disk; the reader maps the columns once, at the header, and converts the values
//! per row (a scale, and for world-frame base velocities one rotation).

use bumper_dynamics::Model;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use thiserror::Error;

/// The frame in which a log gives the base's linear and angular velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityFrame {
    /// The base frame (bumper's format, Pinocchio's free-flyer convention, ROS odometry's twist).
    #[default]
    Base,
    /// The world frame (MuJoCo's free joint's linear velocity, a motion-capture system's):
    /// rotated into the base frame by the row's orientation, `v_B = Rᵀ v_W`.
    World,
}

/// The unit of a log's angles.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AngleUnit {
    /// Radians (rad, rad/s): bumper's format.
    #[default]
    Rad,
    /// Degrees (deg, deg/s; industrial arms' controllers, some IMUs): converted to radians.
    Deg,
}

/// The placeholder of a joint's name in the joint column templates.
pub const JOINT: &str = "{joint}";
/// The placeholder of a contact frame's name in the contact column template.
pub const FRAME: &str = "{frame}";

/// Column names and conventions of a log (the `[log]` section). The defaults are bumper's
/// format.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LogColumns {
    /// The time column.
    pub time: String,
    /// Seconds per unit of the time column (1e-9 for nanosecond stamps); > 0.
    pub time_scale: f64,
    /// Joint position column, `{joint}` standing for the joint's log name (rad or m).
    pub joint_position: String,
    /// Joint velocity column (rad/s or m/s).
    pub joint_velocity: String,
    /// Measured joint torque column (N m or N).
    pub joint_torque: String,
    /// Desired joint velocity column (optional in a log).
    pub joint_velocity_desired: String,
    /// A joint's name in the log's columns, by URDF joint name, where they differ.
    pub joint_names: BTreeMap<String, String>,
    /// Stance flag column of a contact frame, `{frame}` standing for the URDF frame's name.
    pub contact: String,
    /// The mode column.
    pub mode: String,
    /// Base position in the world, x y z (m).
    pub base_position: [String; 3],
    /// Base orientation quaternion, its x y z w components in that order (whatever the order
    /// of the columns in the file).
    pub base_orientation: [String; 4],
    /// Base linear velocity x y z (m/s), in `base_velocity_frame`.
    pub base_linear_velocity: [String; 3],
    /// Base angular velocity x y z (rad/s), in `base_velocity_frame`.
    pub base_angular_velocity: [String; 3],
    /// The frame of both base velocities.
    pub base_velocity_frame: VelocityFrame,
    /// The unit of revolute joints' positions, velocities and desired velocities and of the
    /// base's angular velocity (prismatic joints stay in m, m/s; the quaternion has none).
    pub angle_unit: AngleUnit,
    /// F/T sensor force x y z (N, sensor frame).
    pub ft_force: [String; 3],
    /// F/T sensor moment x y z (N m, sensor frame).
    pub ft_moment: [String; 3],
}

fn names<const N: usize>(prefix: &str, axes: [&str; N]) -> [String; N] {
    axes.map(|a| format!("{prefix}{a}"))
}

impl Default for LogColumns {
    fn default() -> Self {
        LogColumns {
            time: "t".into(),
            time_scale: 1.0,
            joint_position: "q.{joint}".into(),
            joint_velocity: "v.{joint}".into(),
            joint_torque: "tau.{joint}".into(),
            joint_velocity_desired: "vdes.{joint}".into(),
            joint_names: BTreeMap::new(),
            contact: "contact.{frame}".into(),
            mode: "mode".into(),
            base_position: names("base.p", ["x", "y", "z"]),
            base_orientation: names("base.q", ["x", "y", "z", "w"]),
            base_linear_velocity: names("base.v", ["x", "y", "z"]),
            base_angular_velocity: names("base.w", ["x", "y", "z"]),
            base_velocity_frame: VelocityFrame::Base,
            angle_unit: AngleUnit::Rad,
            ft_force: names("ft.f", ["x", "y", "z"]),
            ft_moment: names("ft.m", ["x", "y", "z"]),
        }
    }
}

/// A `[log]` value that cannot be used.
#[derive(Clone, Debug, Error, PartialEq)]
#[error("[log] {key} = {value}: {why}")]
pub struct ColumnsError {
    /// The key (`joint_names.LF_HAA` for a table entry).
    pub key: String,
    /// The value given.
    pub value: String,
    /// What is wrong with it.
    pub why: String,
}

/// A column template: the text before and after its placeholder.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Template {
    pub(crate) prefix: String,
    pub(crate) suffix: String,
}

impl Template {
    fn parse(key: &str, value: &str, placeholder: &str) -> Result<Template, ColumnsError> {
        let err = |why: String| ColumnsError { key: key.into(), value: format!("{value:?}"), why };
        let mut parts = value.split(placeholder);
        let (Some(prefix), Some(suffix), None) = (parts.next(), parts.next(), parts.next()) else {
            return Err(err(format!("must hold {placeholder} exactly once")));
        };
        if prefix.trim() != prefix || suffix.trim() != suffix {
            return Err(err("leading or trailing spaces (the reader trims header names)".into()));
        }
        Ok(Template { prefix: prefix.into(), suffix: suffix.into() })
    }

    /// The column of `name`.
    pub(crate) fn column(&self, name: &str) -> String {
        format!("{}{name}{}", self.prefix, self.suffix)
    }

    /// The name in `column` when it has this template's shape.
    pub(crate) fn name_in<'a>(&self, column: &'a str) -> Option<&'a str> {
        column.strip_prefix(self.prefix.as_str())?.strip_suffix(self.suffix.as_str()).filter(|n| !n.is_empty())
    }

    /// True when every column of this template's shape must name a joint (frame) of the model:
    /// only a template with a prefix claims the columns it matches (`q.LF_HAAX` is a typo, while
    /// a column `base_pos` is no joint `base` of `{joint}_pos`).
    pub(crate) fn claims(&self) -> bool {
        !self.prefix.is_empty()
    }
}

/// [`LogColumns`] checked against a model, as the reader uses them.
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnMap {
    pub(crate) time: String,
    pub(crate) time_scale: f64,
    /// q, v, tau, vdes.
    pub(crate) joint: [Template; 4],
    /// Log name by URDF joint name (every actuated joint).
    pub(crate) joint_names: BTreeMap<String, String>,
    pub(crate) contact: Template,
    pub(crate) mode: String,
    /// Position, quaternion x y z w, linear and angular velocity.
    pub(crate) base: [String; 13],
    pub(crate) base_velocity_frame: VelocityFrame,
    /// Radians per unit of the log's angles (1, or π/180 for degrees).
    pub(crate) angle_scale: f64,
    pub(crate) ft: [String; 6],
}

impl ColumnMap {
    /// Bumper's own format.
    pub fn bumper(model: &Model) -> ColumnMap {
        // Cannot fail: the defaults are valid, and a model's joint names are unique (the URDF
        // loader refuses duplicates), so no two joints share a log name.
        LogColumns::default().map_for(model).unwrap_or_else(|_| unreachable!("the default [log] is valid"))
    }

    /// The thirteen base columns: position, quaternion x y z w, linear and angular velocity.
    pub fn base_columns(&self) -> &[String; 13] {
        &self.base
    }

    /// The joint column template for `q.` (0), `v.` (1), `tau.` (2) or `vdes.` (3) and the
    /// column of joint `urdf_name`.
    pub(crate) fn joint_column(&self, which: usize, urdf_name: &str) -> String {
        let name = self.joint_names.get(urdf_name).map_or(urdf_name, String::as_str);
        self.joint[which].column(name)
    }
}

impl LogColumns {
    /// Checks every key, and the joint names against `model`'s actuated joints.
    pub fn map_for(&self, model: &Model) -> Result<ColumnMap, ColumnsError> {
        let err = |key: &str, value: String, why: &str| ColumnsError { key: key.into(), value, why: why.into() };
        if !(self.time_scale.is_finite() && self.time_scale > 0.0) {
            return Err(err("time_scale", self.time_scale.to_string(), "must be a finite number > 0"));
        }
        let plain = |key: &str, v: &str| -> Result<String, ColumnsError> {
            if v.trim().is_empty() || v.trim() != v {
                return Err(err(key, format!("{v:?}"), "a column name, not empty, without leading or trailing spaces"));
            }
            Ok(v.to_string())
        };
        let time = plain("time", &self.time)?;
        let mode = plain("mode", &self.mode)?;
        let joint = [
            Template::parse("joint_position", &self.joint_position, JOINT)?,
            Template::parse("joint_velocity", &self.joint_velocity, JOINT)?,
            Template::parse("joint_torque", &self.joint_torque, JOINT)?,
            Template::parse("joint_velocity_desired", &self.joint_velocity_desired, JOINT)?,
        ];
        for (i, a) in joint.iter().enumerate() {
            if joint[..i].contains(a) {
                return Err(err(
                    ["joint_position", "joint_velocity", "joint_torque", "joint_velocity_desired"][i],
                    format!("{:?}", a.column(JOINT)),
                    "the same template as another joint column",
                ));
            }
        }
        let contact = Template::parse("contact", &self.contact, FRAME)?;
        let mut joint_names = BTreeMap::new();
        for (urdf, log) in &self.joint_names {
            let key = format!("joint_names.{urdf}");
            if model.joint_id(urdf).is_none_or(|i| model.joints[i].nv != 1) {
                return Err(err(&key, format!("{log:?}"), "the URDF has no actuated joint of that name"));
            }
            joint_names.insert(urdf.clone(), plain(&key, log)?);
        }
        for j in model.joints.iter().filter(|j| j.nv == 1) {
            joint_names.entry(j.name.clone()).or_insert_with(|| j.name.clone());
        }
        let mut seen: BTreeMap<&str, &str> = BTreeMap::new();
        for (urdf, log) in &joint_names {
            if let Some(other) = seen.insert(log.as_str(), urdf.as_str()) {
                return Err(err(
                    &format!("joint_names.{urdf}"),
                    format!("{log:?}"),
                    &format!("joint {other} has the same log name"),
                ));
            }
        }
        // Base and F/T columns with their keys; a column named twice is a mistake.
        let groups: [(&str, &[String]); 6] = [
            ("base_position", &self.base_position),
            ("base_orientation", &self.base_orientation),
            ("base_linear_velocity", &self.base_linear_velocity),
            ("base_angular_velocity", &self.base_angular_velocity),
            ("ft_force", &self.ft_force),
            ("ft_moment", &self.ft_moment),
        ];
        let mut keyed: Vec<(&str, String)> = Vec::with_capacity(19);
        for (key, cols) in groups {
            for c in cols {
                let c = plain(key, c)?;
                if let Some((first, _)) = keyed.iter().find(|(_, d)| *d == c) {
                    return Err(err(key, format!("{c:?}"), &format!("names a column that {first} names too")));
                }
                keyed.push((key, c));
            }
        }
        let base: [String; 13] = std::array::from_fn(|k| keyed[k].1.clone());
        let ft: [String; 6] = std::array::from_fn(|k| keyed[13 + k].1.clone());
        Ok(ColumnMap {
            time,
            time_scale: self.time_scale,
            joint,
            joint_names,
            contact,
            mode,
            base,
            base_velocity_frame: self.base_velocity_frame,
            angle_scale: match self.angle_unit {
                AngleUnit::Rad => 1.0,
                AngleUnit::Deg => std::f64::consts::PI / 180.0,
            },
            ft,
        })
    }
}
