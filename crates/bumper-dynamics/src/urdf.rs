//! URDF parsing into plain link/joint records, each with its source line.
//!
//! Only what the dynamics need is read: links (`<inertial>`: origin, mass, inertia) and joints
//! (type, origin, parent, child, axis, limit, dynamics, mimic). Visuals, collisions, transmissions
//! and `<gazebo>` blocks are ignored.

use crate::error::{Location, UrdfError};
use crate::spatial::{Inertia, Se3, rotation_from_rpy};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// The type of a URDF joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UrdfJointType {
    /// Rotation about an axis, with position limits.
    Revolute,
    /// Rotation about an axis, unbounded.
    Continuous,
    /// Translation along an axis.
    Prismatic,
    /// Rigid attachment (merged into the parent body).
    Fixed,
}

/// Joint limits as written in `<limit>` (absent entries are `None`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Limits {
    /// Lower position limit (rad or m).
    pub lower: Option<f64>,
    /// Upper position limit (rad or m).
    pub upper: Option<f64>,
    /// Effort limit (N·m or N).
    pub effort: Option<f64>,
    /// Velocity limit (rad/s or m/s).
    pub velocity: Option<f64>,
}

/// A `<link>` record.
#[derive(Clone, Debug)]
pub struct RawLink {
    /// Link name.
    pub name: String,
    /// Inertia expressed in the link frame (zero when there is no `<inertial>`).
    pub inertia: Inertia,
    /// Source line.
    pub line: u32,
}

/// A `<joint>` record.
#[derive(Clone, Debug)]
pub struct RawJoint {
    /// Joint name.
    pub name: String,
    /// Joint type.
    pub kind: UrdfJointType,
    /// Parent link name.
    pub parent: String,
    /// Child link name.
    pub child: String,
    /// Placement of the joint frame (= child link frame at zero position) in the parent link.
    pub origin: Se3,
    /// Unit axis in the joint frame (movable joints only).
    pub axis: Vector3<f64>,
    /// Limits.
    pub limits: Limits,
    /// Viscous damping (N·m·s/rad) and Coulomb friction (N·m) of `<dynamics>`.
    pub damping: f64,
    /// Coulomb friction of `<dynamics>`.
    pub friction: f64,
    /// Source line.
    pub line: u32,
}

/// A parsed URDF: robot name, links and joints in file order, and warnings.
#[derive(Clone, Debug)]
pub struct RawRobot {
    /// `<robot name=...>`.
    pub name: String,
    /// Links in file order.
    pub links: Vec<RawLink>,
    /// Joints in file order.
    pub joints: Vec<RawJoint>,
    /// Non-fatal findings (normalised axes, semi-definite inertias, ignored mimic tags).
    pub warnings: Vec<String>,
}

struct Ctx<'a, 'input> {
    doc: &'a roxmltree::Document<'input>,
    file: &'a str,
}

impl Ctx<'_, '_> {
    fn at(&self, node: roxmltree::Node) -> Location {
        Location { file: self.file.to_string(), line: self.doc.text_pos_at(node.range().start).row }
    }

    fn attr<'n>(&self, node: roxmltree::Node<'n, '_>, attr: &str, name: &str) -> Result<&'n str, UrdfError> {
        node.attribute(attr).ok_or_else(|| UrdfError::MissingAttribute {
            at: self.at(node),
            element: node.tag_name().name().to_string(),
            name: name.to_string(),
            attribute: attr.to_string(),
        })
    }

    fn numbers<const N: usize>(
        &self,
        node: roxmltree::Node,
        attr: &str,
        name: &str,
        text: &str,
    ) -> Result<[f64; N], UrdfError> {
        let bad = || UrdfError::BadNumber {
            at: self.at(node),
            element: node.tag_name().name().to_string(),
            name: name.to_string(),
            attribute: attr.to_string(),
            value: text.to_string(),
            expected: if N == 1 { "a finite number".into() } else { format!("{N} finite numbers") },
        };
        let mut out = [0.0; N];
        let mut it = text.split_whitespace();
        for o in out.iter_mut() {
            let v: f64 = it.next().ok_or_else(bad)?.parse().map_err(|_| bad())?;
            if !v.is_finite() {
                return Err(bad());
            }
            *o = v;
        }
        if it.next().is_some() {
            return Err(bad());
        }
        Ok(out)
    }

    fn number(&self, node: roxmltree::Node, attr: &str, name: &str) -> Result<f64, UrdfError> {
        let text = self.attr(node, attr, name)?;
        Ok(self.numbers::<1>(node, attr, name, text)?[0])
    }

    fn opt_number(&self, node: roxmltree::Node, attr: &str, name: &str) -> Result<Option<f64>, UrdfError> {
        match node.attribute(attr) {
            None => Ok(None),
            Some(t) => Ok(Some(self.numbers::<1>(node, attr, name, t)?[0])),
        }
    }

    /// `<origin xyz rpy>` (both optional, default zero).
    fn origin(&self, parent: roxmltree::Node, name: &str) -> Result<Se3, UrdfError> {
        let Some(o) = child(parent, "origin") else {
            return Ok(Se3::identity());
        };
        let xyz = match o.attribute("xyz") {
            Some(t) => self.numbers::<3>(o, "xyz", name, t)?,
            None => [0.0; 3],
        };
        let rpy = match o.attribute("rpy") {
            Some(t) => self.numbers::<3>(o, "rpy", name, t)?,
            None => [0.0; 3],
        };
        Ok(Se3::new(rotation_from_rpy(rpy[0], rpy[1], rpy[2]), Vector3::from(xyz)))
    }
}

fn child<'a, 'i>(node: roxmltree::Node<'a, 'i>, tag: &str) -> Option<roxmltree::Node<'a, 'i>> {
    node.children().find(|c| c.is_element() && c.tag_name().name() == tag)
}

/// Parses URDF text. `file` names the source in error messages.
pub fn parse(text: &str, file: &str) -> Result<RawRobot, UrdfError> {
    let opts = roxmltree::ParsingOptions { allow_dtd: true, ..Default::default() };
    let doc = roxmltree::Document::parse_with_options(text, opts).map_err(|e| UrdfError::Xml {
        at: Location { file: file.to_string(), line: e.pos().row },
        message: e.to_string(),
    })?;
    let ctx = Ctx { doc: &doc, file };
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(UrdfError::NotARobot { at: ctx.at(root), found: root.tag_name().name().to_string() });
    }
    let mut robot = RawRobot {
        name: root.attribute("name").unwrap_or("").to_string(),
        links: Vec::new(),
        joints: Vec::new(),
        warnings: Vec::new(),
    };
    for node in root.children().filter(|c| c.is_element()) {
        match node.tag_name().name() {
            "link" => {
                let link = parse_link(&ctx, node, &mut robot.warnings)?;
                robot.links.push(link);
            }
            "joint" => {
                let joint = parse_joint(&ctx, node, &mut robot.warnings)?;
                robot.joints.push(joint);
            }
            _ => {}
        }
    }
    Ok(robot)
}

fn parse_link(ctx: &Ctx, node: roxmltree::Node, warnings: &mut Vec<String>) -> Result<RawLink, UrdfError> {
    let name = ctx.attr(node, "name", "")?.to_string();
    let line = ctx.at(node).line;
    let Some(inertial) = child(node, "inertial") else {
        return Ok(RawLink { name, inertia: Inertia::zero(), line });
    };
    let origin = ctx.origin(inertial, &name)?;
    let mass_node = child(inertial, "mass").ok_or_else(|| UrdfError::MissingElement {
        at: ctx.at(inertial),
        element: "inertial".into(),
        name: name.clone(),
        child: "mass".into(),
    })?;
    let mass = ctx.number(mass_node, "value", &name)?;
    let inertia_node = child(inertial, "inertia").ok_or_else(|| UrdfError::MissingElement {
        at: ctx.at(inertial),
        element: "inertial".into(),
        name: name.clone(),
        child: "inertia".into(),
    })?;
    let mut e = [0.0; 6];
    for (k, a) in ["ixx", "iyy", "izz", "ixy", "ixz", "iyz"].iter().enumerate() {
        e[k] = ctx.number(inertia_node, a, &name)?;
    }
    let [ixx, iyy, izz, ixy, ixz, iyz] = e;
    let i_com = Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
    let at = ctx.at(mass_node);
    if mass < 0.0 {
        return Err(UrdfError::InvalidMass { at, link: name, value: mass, reason: "a mass must not be negative" });
    }
    let scale = i_com.abs().max();
    if mass == 0.0 && scale > 0.0 {
        return Err(UrdfError::InvalidMass {
            at,
            link: name,
            value: mass,
            reason: "a zero mass with a non-zero rotational inertia is not physical (a massless link needs all-zero inertia, or no <inertial>)",
        });
    }
    // Physical validity of the rotational inertia: indefinite is an error; semi-definite (e.g. the
    // 1e-6 "dummy" inertias of KDL-era URDFs) or violating the triangle inequality is a warning.
    let eig = SymmetricEigen::new(i_com).eigenvalues;
    let min = eig.min();
    let tol = 1e-12 * scale.max(1e-300);
    if min < -tol.max(1e-14) {
        return Err(UrdfError::InertiaNotPositive {
            at: ctx.at(inertia_node),
            link: name,
            min_eigenvalue: min,
            entries: format!("ixx={ixx}, iyy={iyy}, izz={izz}, ixy={ixy}, ixz={ixz}, iyz={iyz}"),
        });
    }
    if mass > 0.0
        && (min <= 1e-9 * scale
            || eig[0] + eig[1] < eig[2] * (1.0 - 1e-9)
            || eig[1] + eig[2] < eig[0] * (1.0 - 1e-9)
            || eig[0] + eig[2] < eig[1] * (1.0 - 1e-9))
    {
        warnings.push(format!(
            "{}: link '{name}': rotational inertia is not positive definite or violates the triangle inequality (eigenvalues {:.3e}, {:.3e}, {:.3e} kg m^2); used as given",
            ctx.at(inertia_node),
            eig[0],
            eig[1],
            eig[2]
        ));
    }
    // Express in the link frame: com = origin.t, I rotated by origin.R.
    let inertia = Inertia { mass, com: origin.trans, rot_inertia: origin.rot * i_com * origin.rot.transpose() };
    Ok(RawLink { name, inertia, line })
}

fn parse_joint(ctx: &Ctx, node: roxmltree::Node, warnings: &mut Vec<String>) -> Result<RawJoint, UrdfError> {
    let name = ctx.attr(node, "name", "")?.to_string();
    let type_str = ctx.attr(node, "type", &name)?;
    let at = ctx.at(node);
    let kind = match type_str {
        "revolute" => UrdfJointType::Revolute,
        "continuous" => UrdfJointType::Continuous,
        "prismatic" => UrdfJointType::Prismatic,
        "fixed" => UrdfJointType::Fixed,
        other => {
            return Err(UrdfError::UnknownJointType { at, joint: name, found: other.to_string() });
        }
    };
    let link_of = |tag: &str| -> Result<String, UrdfError> {
        let n = child(node, tag).ok_or_else(|| UrdfError::MissingElement {
            at: ctx.at(node),
            element: "joint".into(),
            name: name.clone(),
            child: tag.into(),
        })?;
        Ok(ctx.attr(n, "link", &name)?.to_string())
    };
    let parent = link_of("parent")?;
    let child_link = link_of("child")?;
    let origin = ctx.origin(node, &name)?;
    let mut axis = Vector3::zeros();
    if kind != UrdfJointType::Fixed {
        let Some(a) = child(node, "axis") else {
            return Err(UrdfError::BadAxis {
                at,
                joint: name,
                kind: type_str.into(),
                problem:
                    "has no <axis>; bumper requires it to be explicit (the URDF default would be <axis xyz=\"1 0 0\"/>)"
                        .into(),
            });
        };
        let text = ctx.attr(a, "xyz", &name)?;
        let v = Vector3::from(ctx.numbers::<3>(a, "xyz", &name, text)?);
        let n = v.norm();
        if n < 1e-12 {
            return Err(UrdfError::BadAxis {
                at: ctx.at(a),
                joint: name,
                kind: type_str.into(),
                problem: format!("has a zero axis xyz=\"{text}\""),
            });
        }
        if (n - 1.0).abs() > 1e-9 {
            warnings.push(format!("{}: joint '{name}': axis xyz=\"{text}\" has norm {n}; normalised", ctx.at(a)));
        }
        axis = v / n;
    }
    let mut limits = Limits::default();
    if let Some(l) = child(node, "limit") {
        limits.lower = ctx.opt_number(l, "lower", &name)?;
        limits.upper = ctx.opt_number(l, "upper", &name)?;
        limits.effort = ctx.opt_number(l, "effort", &name)?;
        limits.velocity = ctx.opt_number(l, "velocity", &name)?;
    }
    let (mut damping, mut friction) = (0.0, 0.0);
    if let Some(d) = child(node, "dynamics") {
        damping = ctx.opt_number(d, "damping", &name)?.unwrap_or(0.0);
        friction = ctx.opt_number(d, "friction", &name)?.unwrap_or(0.0);
    }
    if child(node, "mimic").is_some() && kind != UrdfJointType::Fixed {
        warnings.push(format!(
            "{}: joint '{name}': <mimic> is ignored; the joint is an independent degree of freedom (as in Pinocchio)",
            ctx.at(node)
        ));
    }
    Ok(RawJoint { name, kind, parent, child: child_link, origin, axis, limits, damping, friction, line: at.line })
}
