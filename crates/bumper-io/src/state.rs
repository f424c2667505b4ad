//! Robot state files (`STATE.json`), mapped onto a model's `q` and `v` by joint name.
//!
//! ```json
//! {"base": {"position": [0, 0, 0.5], "quaternion_xyzw": [0, 0, 0, 1],
//!           "linear_velocity": [0, 0, 0], "angular_velocity": [0, 0, 0]},
//!  "joints": {"LF_HAA": {"q": 0.1, "v": 0.0}}}
//! ```
//! - `base` (floating-base models only): position in the world (m), orientation quaternion
//!   (x, y, z, w), linear velocity of the base origin and angular velocity, both in the base frame
//!   (m/s, rad/s). Every field is optional (default: origin, identity, at rest).
//! - `joints`: per URDF joint name, `q` (rad or m) and `v` (rad/s or m/s), each optional (0).
//!   A joint that is missing is at 0 with zero velocity.
//! - Unknown keys, unknown joint names, non-finite numbers and arrays of the wrong length are
//!   errors. A quaternion whose norm is within [`QUATERNION_TOLERANCE`] of 1 is normalised with a
//!   warning; one that is zero, non-finite or farther from unit is an error.

use bumper_dynamics::{JointKind, Model, RootJoint};
use serde::Deserialize;
use std::collections::BTreeMap;
use thiserror::Error;

/// How far from 1 the norm of a quaternion may be and still be normalised (with a warning).
pub const QUATERNION_TOLERANCE: f64 = 1e-2;

/// A state file could not be used with the model.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum StateError {
    /// Not valid JSON or not the documented shape (serde's message has line and column).
    #[error("{file}: {message}")]
    Parse {
        /// File name.
        file: String,
        /// Parser message (with line and column).
        message: String,
    },
    /// A joint the model does not have.
    #[error("{file}: joints.{name}: the model has no joint '{name}' (its joints: {known})")]
    UnknownJoint {
        /// File.
        file: String,
        /// Name found.
        name: String,
        /// The model's actuated joints.
        known: String,
    },
    /// `base` given for a fixed-base model.
    #[error("{file}: base: the model has a fixed base; remove \"base\" or load the URDF with --floating-base")]
    BaseOnFixedModel {
        /// File.
        file: String,
    },
    /// An array with the wrong number of entries.
    #[error("{file}: {field}: expected {expected} numbers, found {found}")]
    Length {
        /// File.
        file: String,
        /// Field path.
        field: String,
        /// Expected count.
        expected: usize,
        /// Count found.
        found: usize,
    },
    /// NaN or infinite value.
    #[error("{file}: {field}: value {value} is not finite")]
    NonFinite {
        /// File.
        file: String,
        /// Field path.
        field: String,
        /// Value.
        value: f64,
    },
    /// Quaternion that cannot be normalised.
    #[error("{file}: base.quaternion_xyzw: {value:?} has norm {norm}; expected a unit quaternion (x, y, z, w)")]
    BadQuaternion {
        /// File.
        file: String,
        /// Value.
        value: [f64; 4],
        /// Its norm.
        norm: f64,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StateFile {
    #[serde(default)]
    base: Option<BaseFile>,
    #[serde(default)]
    joints: BTreeMap<String, JointFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BaseFile {
    position: Option<Vec<f64>>,
    quaternion_xyzw: Option<Vec<f64>>,
    linear_velocity: Option<Vec<f64>>,
    angular_velocity: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JointFile {
    q: Option<f64>,
    v: Option<f64>,
}

/// A state mapped onto a model: `q` (nq) and `v` (nv) in the model's conventions, plus warnings.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotState {
    /// Configuration (dim nq).
    pub q: Vec<f64>,
    /// Velocity (dim nv).
    pub v: Vec<f64>,
    /// Non-fatal findings (a normalised quaternion).
    pub warnings: Vec<String>,
}

impl RobotState {
    /// The model's neutral configuration at rest.
    pub fn neutral(model: &Model) -> RobotState {
        RobotState { q: model.neutral(), v: vec![0.0; model.nv], warnings: Vec::new() }
    }
}

fn fixed<const N: usize>(
    file: &str,
    field: &str,
    x: &Option<Vec<f64>>,
    default: [f64; N],
) -> Result<[f64; N], StateError> {
    let Some(x) = x else { return Ok(default) };
    if x.len() != N {
        return Err(StateError::Length { file: file.into(), field: field.into(), expected: N, found: x.len() });
    }
    let mut out = [0.0; N];
    for (o, &v) in out.iter_mut().zip(x) {
        if !v.is_finite() {
            return Err(StateError::NonFinite { file: file.into(), field: field.into(), value: v });
        }
        *o = v;
    }
    Ok(out)
}

/// Parses `STATE.json` text (`file` names it in messages) into a state of `model`.
pub fn parse_state(text: &str, file: &str, model: &Model) -> Result<RobotState, StateError> {
    let sf: StateFile =
        serde_json::from_str(text).map_err(|e| StateError::Parse { file: file.into(), message: e.to_string() })?;
    let mut st = RobotState::neutral(model);
    if let Some(b) = &sf.base {
        if model.root != RootJoint::Floating {
            return Err(StateError::BaseOnFixedModel { file: file.into() });
        }
        let p = fixed(file, "base.position", &b.position, [0.0; 3])?;
        let quat = fixed(file, "base.quaternion_xyzw", &b.quaternion_xyzw, [0.0, 0.0, 0.0, 1.0])?;
        let lv = fixed(file, "base.linear_velocity", &b.linear_velocity, [0.0; 3])?;
        let av = fixed(file, "base.angular_velocity", &b.angular_velocity, [0.0; 3])?;
        let norm = quat.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(norm.is_finite() && (norm - 1.0).abs() <= QUATERNION_TOLERANCE) {
            return Err(StateError::BadQuaternion { file: file.into(), value: quat, norm });
        }
        if (norm - 1.0).abs() > 1e-12 {
            st.warnings.push(format!("{file}: base.quaternion_xyzw {quat:?} has norm {norm}; normalised"));
        }
        st.q[0..3].copy_from_slice(&p);
        for (dst, x) in st.q[3..7].iter_mut().zip(quat) {
            *dst = x / norm;
        }
        st.v[0..3].copy_from_slice(&lv);
        st.v[3..6].copy_from_slice(&av);
    }
    for (name, jf) in &sf.joints {
        let id = model.joint_id(name).filter(|&i| model.joints[i].nv == 1 && model.joints[i].kind != JointKind::Free);
        let Some(id) = id else {
            let known: Vec<&str> = model.actuated_joint_names().collect();
            return Err(StateError::UnknownJoint { file: file.into(), name: name.clone(), known: known.join(", ") });
        };
        let j = &model.joints[id];
        for (what, val) in [("q", jf.q), ("v", jf.v)] {
            if let Some(x) = val
                && !x.is_finite()
            {
                return Err(StateError::NonFinite {
                    file: file.into(),
                    field: format!("joints.{name}.{what}"),
                    value: x,
                });
            }
        }
        if let Some(x) = jf.q {
            st.q[j.idx_q] = x;
        }
        if let Some(x) = jf.v {
            st.v[j.idx_v] = x;
        }
    }
    Ok(st)
}
