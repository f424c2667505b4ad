//! The immutable kinematic tree built from a URDF ([`Model`]).
//!
//! # Conventions (identical to Pinocchio's free-flyer, so golden data compare directly)
//! - Joint 0 is the *universe* (world). With [`RootJoint::Floating`], joint 1 is the free-flyer
//!   `root_joint` that carries the URDF's root link.
//! - Configuration `q` (dim [`Model::nq`]): `[base position in world (m, 3), base orientation
//!   quaternion (x, y, z, w), one entry per actuated joint (rad or m)]`. A continuous joint has
//!   *one* entry, its angle in rad (Pinocchio stores (cos, sin) instead; bumper does not).
//! - Velocity `v` (dim [`Model::nv`]): `[base linear velocity of the base origin in the base frame
//!   (m/s, 3), base angular velocity in the base frame (rad/s, 3), one entry per actuated joint]`.
//! - Joint order: depth-first through the tree from the root link, the child joints of each link
//!   visited in byte order of their names (the order urdfdom, and so Pinocchio, produces:
//!   anymal-kinova gives LF, LH, RF, RH legs, then the arm). Use [`Model::joint_id`] /
//!   [`Model::dof_index`] to reach a joint by its URDF name rather than by index.
//! - Fixed joints are merged: the child link's inertia is added to the body of its nearest movable
//!   ancestor; the link and the fixed joint remain as [`Frame`]s.
//! - Gravity is `(0, 0, -9.81)` m/s² in the world frame ([`Model::gravity`]).

use crate::error::{Location, UrdfError};
use crate::spatial::{Inertia, Motion, Se3};
use crate::urdf::{self, Limits, RawRobot, UrdfJointType};
use nalgebra::Vector3;
use std::collections::HashMap;

/// How the URDF's root link is attached to the world.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RootJoint {
    /// Welded to the world (fixed-base arm).
    Fixed,
    /// A 6-DoF free-flyer joint (legged robot): nq += 7, nv += 6.
    Floating,
}

/// The motion type of a joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointKind {
    /// Joint 0, the world.
    Universe,
    /// The 6-DoF free-flyer root (see the module docs for its q and v layout).
    Free,
    /// Rotation about the unit `axis` (joint frame); `continuous` when the URDF type was
    /// `continuous` (no position limits).
    Revolute {
        /// Unit axis in the joint frame.
        axis: Vector3<f64>,
        /// True for URDF `continuous`.
        continuous: bool,
    },
    /// Translation along the unit `axis` (joint frame).
    Prismatic {
        /// Unit axis in the joint frame.
        axis: Vector3<f64>,
    },
}

/// One joint of the tree, with the rigid body it moves.
#[derive(Clone, Debug)]
pub struct JointModel {
    /// URDF joint name (`universe`, `root_joint` for the two synthetic ones).
    pub name: String,
    /// Motion type.
    pub kind: JointKind,
    /// Index of the parent joint (0 for children of the world / root of a fixed-base robot).
    pub parent: usize,
    /// Placement of this joint's frame in the parent joint's frame, at zero joint position.
    pub placement: Se3,
    /// First index in `q`.
    pub idx_q: usize,
    /// First index in `v`.
    pub idx_v: usize,
    /// Number of configuration entries (7 free, 1 otherwise, 0 universe).
    pub nq: usize,
    /// Number of velocity entries (6 free, 1 otherwise, 0 universe).
    pub nv: usize,
    /// Inertia of the body moved by this joint (all links merged into it), in the joint frame.
    pub inertia: Inertia,
    /// URDF `<limit>` values.
    pub limits: Limits,
    /// URDF `<dynamics damping>` (N·m·s/rad or N·s/m), informational.
    pub damping: f64,
    /// URDF `<dynamics friction>` (N·m or N), informational.
    pub friction: f64,
    /// Which coordinate axis a revolute joint turns about (for the fast path of the kinematics).
    pub(crate) axis_code: AxisCode,
}

/// A revolute axis that is exactly a positive coordinate axis, or another one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum AxisCode {
    X,
    Y,
    Z,
    General,
}

impl AxisCode {
    fn of(kind: &JointKind) -> AxisCode {
        match kind {
            JointKind::Revolute { axis, .. } if *axis == Vector3::x() => AxisCode::X,
            JointKind::Revolute { axis, .. } if *axis == Vector3::y() => AxisCode::Y,
            JointKind::Revolute { axis, .. } if *axis == Vector3::z() => AxisCode::Z,
            _ => AxisCode::General,
        }
    }

    /// For a revolute joint about a coordinate axis, that axis (0, 1, 2): its motion subspace is
    /// `(0, e_c)`.
    #[inline(always)]
    pub(crate) fn column(self) -> Option<usize> {
        match self {
            AxisCode::X => Some(0),
            AxisCode::Y => Some(1),
            AxisCode::Z => Some(2),
            AxisCode::General => None,
        }
    }
}

/// What a [`Frame`] stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameKind {
    /// A URDF link (its link frame).
    Link,
    /// A movable joint's frame.
    Joint,
    /// A fixed joint's frame.
    FixedJoint,
}

/// A named frame rigidly attached to a joint's body.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Name (link or joint name of the URDF).
    pub name: String,
    /// Kind.
    pub kind: FrameKind,
    /// Joint whose body carries the frame.
    pub parent_joint: usize,
    /// Placement of the frame in the parent joint's frame.
    pub placement: Se3,
}

/// The immutable robot model. Build with [`Model::from_urdf_str`] / [`Model::from_urdf_file`];
/// allocate a [`crate::Data`] workspace for it once with [`crate::Data::new`].
#[derive(Clone, Debug)]
pub struct Model {
    /// `<robot name>` of the URDF.
    pub name: String,
    /// Root attachment chosen by the caller.
    pub root: RootJoint,
    /// Name of the URDF root link.
    pub root_link: String,
    /// Dimension of `q`.
    pub nq: usize,
    /// Dimension of `v`.
    pub nv: usize,
    /// Joints; index 0 is the universe.
    pub joints: Vec<JointModel>,
    /// Frames (all links, then all joints as they were met, depth-first).
    pub frames: Vec<Frame>,
    /// Name of each velocity entry: `base.vx .. base.wz` for a floating base, then joint names.
    pub dof_names: Vec<String>,
    /// Joint owning each velocity entry (dim nv).
    pub dof_joint: Vec<usize>,
    /// Motion subspace column of each velocity entry, in its joint's frame (dim nv).
    pub dof_subspace: Vec<Motion>,
    /// Previous velocity entry along the chain to the root (`None` at the root), Pinocchio's
    /// `parents_fromRow` (dim nv).
    pub dof_parent: Vec<Option<usize>>,
    /// One past the last velocity entry of each joint's subtree (dim njoints).
    pub subtree_end_v: Vec<usize>,
    /// Gravity in the world frame (m/s²).
    pub gravity: Vector3<f64>,
    /// Mass of all bodies moved by joints (kg): the whole robot for a floating base; for a fixed
    /// base the links welded to the world are excluded (Pinocchio's `computeTotalMass`).
    pub total_mass: f64,
    /// Mass of the links welded to the world (kg), 0 for a floating base.
    pub welded_mass: f64,
    /// Non-fatal findings of the loader (printed by the CLI).
    pub warnings: Vec<String>,
    frame_index: HashMap<String, usize>,
    joint_index: HashMap<String, usize>,
}

impl Model {
    /// Reads and builds a model from a URDF file.
    pub fn from_urdf_file(path: impl AsRef<std::path::Path>, root: RootJoint) -> Result<Model, UrdfError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|e| UrdfError::Io { file: file.clone(), message: e.to_string() })?;
        Self::from_urdf_str(&text, &file, root)
    }

    /// Builds a model from URDF text; `source` names it in error messages (a path or a label).
    pub fn from_urdf_str(text: &str, source: &str, root: RootJoint) -> Result<Model, UrdfError> {
        let raw = urdf::parse(text, source)?;
        build(raw, source, root)
    }

    /// Number of joints including the universe.
    pub fn njoints(&self) -> usize {
        self.joints.len()
    }

    /// Index of a joint by URDF name (`root_joint` for the free flyer).
    pub fn joint_id(&self, name: &str) -> Option<usize> {
        self.joint_index.get(name).copied()
    }

    /// Index of a frame by name. A link wins over a joint of the same name.
    pub fn frame_id(&self, name: &str) -> Option<usize> {
        self.frame_index.get(name).copied()
    }

    /// Velocity index of a 1-DoF joint by URDF name, or of a `base.*` entry.
    pub fn dof_index(&self, name: &str) -> Option<usize> {
        self.dof_names.iter().position(|n| n == name)
    }

    /// Names of the actuated (1-DoF) joints in model order.
    pub fn actuated_joint_names(&self) -> impl Iterator<Item = &str> {
        self.joints.iter().filter(|j| j.nv == 1).map(|j| j.name.as_str())
    }

    /// Number of actuated joints (`nv - 6` for a floating base, `nv` otherwise).
    pub fn n_actuated(&self) -> usize {
        self.joints.iter().filter(|j| j.nv == 1).count()
    }

    /// The neutral configuration: base at the origin, identity orientation, joints at zero
    /// (clamped into their limits when zero lies outside them).
    pub fn neutral(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.nq];
        for j in &self.joints {
            match j.kind {
                JointKind::Free => q[j.idx_q + 6] = 1.0,
                JointKind::Revolute { continuous: false, .. } | JointKind::Prismatic { .. } => {
                    let (lo, hi) = (j.limits.lower.unwrap_or(f64::MIN), j.limits.upper.unwrap_or(f64::MAX));
                    if lo <= hi {
                        q[j.idx_q] = 0.0_f64.clamp(lo, hi);
                    }
                }
                _ => {}
            }
        }
        q
    }
}

struct Pending {
    /// URDF joint leading to this link (None for the root link).
    joint: Option<usize>,
    link: usize,
    /// Movable joint carrying the parent link.
    body: usize,
    /// Placement of the parent link's frame in `body`'s frame.
    parent_placement: Se3,
}

fn build(raw: RawRobot, file: &str, root: RootJoint) -> Result<Model, UrdfError> {
    let at = |line: u32| Location { file: file.to_string(), line };
    let mut link_index: HashMap<&str, usize> = HashMap::new();
    for (i, l) in raw.links.iter().enumerate() {
        if link_index.insert(l.name.as_str(), i).is_some() {
            return Err(UrdfError::Duplicate { at: at(l.line), kind: "link", name: l.name.clone() });
        }
    }
    let mut seen_joint: HashMap<&str, usize> = HashMap::new();
    let mut parent_of: Vec<Option<usize>> = vec![None; raw.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); raw.links.len()];
    for (k, j) in raw.joints.iter().enumerate() {
        if seen_joint.insert(j.name.as_str(), k).is_some() {
            return Err(UrdfError::Duplicate { at: at(j.line), kind: "joint", name: j.name.clone() });
        }
        let p = *link_index.get(j.parent.as_str()).ok_or_else(|| UrdfError::UnknownLink {
            at: at(j.line),
            joint: j.name.clone(),
            role: "parent",
            link: j.parent.clone(),
        })?;
        let c = *link_index.get(j.child.as_str()).ok_or_else(|| UrdfError::UnknownLink {
            at: at(j.line),
            joint: j.name.clone(),
            role: "child",
            link: j.child.clone(),
        })?;
        if p == c {
            return Err(UrdfError::Loop { at: at(j.line), link: j.child.clone() });
        }
        if let Some(first) = parent_of[c] {
            return Err(UrdfError::MultipleParents {
                at: at(j.line),
                link: j.child.clone(),
                first: raw.joints[first].name.clone(),
                second: j.name.clone(),
            });
        }
        parent_of[c] = Some(k);
        children[p].push(k);
    }
    for ch in &mut children {
        ch.sort_by(|a, b| raw.joints[*a].name.as_bytes().cmp(raw.joints[*b].name.as_bytes()));
    }
    let roots: Vec<usize> = (0..raw.links.len()).filter(|&l| parent_of[l].is_none()).collect();
    let root_link = match roots.as_slice() {
        [r] => *r,
        [] if raw.links.is_empty() => {
            return Err(UrdfError::Root { file: file.into(), message: "the URDF has no <link>".into() });
        }
        [] => {
            return Err(UrdfError::Loop { at: at(raw.links[0].line), link: raw.links[0].name.clone() });
        }
        many => {
            let names: Vec<&str> = many.iter().map(|&l| raw.links[l].name.as_str()).collect();
            return Err(UrdfError::Root {
                file: file.into(),
                message: format!(
                    "the URDF has {} root links ({}); it must be one connected tree",
                    names.len(),
                    names.join(", ")
                ),
            });
        }
    };

    let mut joints = vec![JointModel {
        name: "universe".into(),
        kind: JointKind::Universe,
        parent: 0,
        placement: Se3::identity(),
        idx_q: 0,
        idx_v: 0,
        nq: 0,
        nv: 0,
        inertia: Inertia::zero(),
        limits: Limits::default(),
        damping: 0.0,
        friction: 0.0,
        axis_code: AxisCode::General,
    }];
    if root == RootJoint::Floating {
        joints.push(JointModel {
            name: "root_joint".into(),
            kind: JointKind::Free,
            parent: 0,
            placement: Se3::identity(),
            idx_q: 0,
            idx_v: 0,
            nq: 7,
            nv: 6,
            inertia: Inertia::zero(),
            limits: Limits::default(),
            damping: 0.0,
            friction: 0.0,
            axis_code: AxisCode::General,
        });
    }
    let root_body = joints.len() - 1;
    let mut link_frames: Vec<Frame> = Vec::with_capacity(raw.links.len());
    let mut joint_frames: Vec<Frame> = Vec::with_capacity(raw.joints.len());
    let mut total_mass = 0.0;
    let mut welded_mass = 0.0;
    let mut visited = vec![false; raw.links.len()];
    let mut stack = vec![Pending { joint: None, link: root_link, body: root_body, parent_placement: Se3::identity() }];
    while let Some(item) = stack.pop() {
        let (body, placement) = match item.joint {
            None => (item.body, Se3::identity()),
            Some(k) => {
                let rj = &raw.joints[k];
                let in_body = item.parent_placement.mul(&rj.origin);
                match rj.kind {
                    UrdfJointType::Fixed => {
                        joint_frames.push(Frame {
                            name: rj.name.clone(),
                            kind: FrameKind::FixedJoint,
                            parent_joint: item.body,
                            placement: in_body,
                        });
                        (item.body, in_body)
                    }
                    kind => {
                        let jk = match kind {
                            UrdfJointType::Prismatic => JointKind::Prismatic { axis: rj.axis },
                            UrdfJointType::Continuous => JointKind::Revolute { axis: rj.axis, continuous: true },
                            _ => JointKind::Revolute { axis: rj.axis, continuous: false },
                        };
                        joints.push(JointModel {
                            name: rj.name.clone(),
                            kind: jk,
                            parent: item.body,
                            placement: in_body,
                            idx_q: 0,
                            idx_v: 0,
                            nq: 1,
                            nv: 1,
                            inertia: Inertia::zero(),
                            limits: rj.limits,
                            damping: rj.damping,
                            friction: rj.friction,
                            axis_code: AxisCode::of(&jk),
                        });
                        let id = joints.len() - 1;
                        joint_frames.push(Frame {
                            name: rj.name.clone(),
                            kind: FrameKind::Joint,
                            parent_joint: id,
                            placement: Se3::identity(),
                        });
                        (id, Se3::identity())
                    }
                }
            }
        };
        let link = &raw.links[item.link];
        visited[item.link] = true;
        if body == 0 {
            welded_mass += link.inertia.mass;
        } else {
            total_mass += link.inertia.mass;
            let y = placement.act_inertia(&link.inertia);
            joints[body].inertia = joints[body].inertia.add(&y);
        }
        link_frames.push(Frame { name: link.name.clone(), kind: FrameKind::Link, parent_joint: body, placement });
        for &k in children[item.link].iter().rev() {
            let c = *link_index.get(raw.joints[k].child.as_str()).unwrap_or(&0);
            stack.push(Pending { joint: Some(k), link: c, body, parent_placement: placement });
        }
    }
    if let Some(l) = visited.iter().position(|v| !v) {
        return Err(UrdfError::Loop { at: at(raw.links[l].line), link: raw.links[l].name.clone() });
    }

    // Index bookkeeping (q and v offsets, dof tables, subtrees).
    let (mut iq, mut iv) = (0, 0);
    let mut dof_names = Vec::new();
    let mut dof_joint = Vec::new();
    let mut dof_subspace = Vec::new();
    let mut dof_parent = Vec::new();
    let mut last_dof: Vec<Option<usize>> = vec![None; joints.len()];
    for i in 1..joints.len() {
        joints[i].idx_q = iq;
        joints[i].idx_v = iv;
        iq += joints[i].nq;
        iv += joints[i].nv;
        let mut prev = last_dof[joints[i].parent];
        match joints[i].kind {
            JointKind::Free => {
                for (k, n) in ["base.vx", "base.vy", "base.vz", "base.wx", "base.wy", "base.wz"].iter().enumerate() {
                    dof_names.push((*n).to_string());
                    let mut s = Motion::zero();
                    if k < 3 {
                        s.lin[k] = 1.0;
                    } else {
                        s.ang[k - 3] = 1.0;
                    }
                    dof_subspace.push(s);
                }
            }
            JointKind::Revolute { axis, .. } => {
                dof_names.push(joints[i].name.clone());
                dof_subspace.push(Motion::new(Vector3::zeros(), axis));
            }
            JointKind::Prismatic { axis } => {
                dof_names.push(joints[i].name.clone());
                dof_subspace.push(Motion::new(axis, Vector3::zeros()));
            }
            JointKind::Universe => {}
        }
        for _ in 0..joints[i].nv {
            dof_joint.push(i);
            dof_parent.push(prev);
            prev = Some(dof_parent.len() - 1);
        }
        last_dof[i] = prev;
    }
    let nv = iv;
    let mut subtree_end_v = vec![0; joints.len()];
    for i in (0..joints.len()).rev() {
        let own = joints[i].idx_v + joints[i].nv;
        subtree_end_v[i] = subtree_end_v[i].max(own);
        if i > 0 {
            let p = joints[i].parent;
            subtree_end_v[p] = subtree_end_v[p].max(subtree_end_v[i]);
        }
    }
    subtree_end_v[0] = nv;
    if nv == 0 {
        return Err(UrdfError::Structure {
            file: file.into(),
            message: "the model has no degree of freedom (no movable joint and a fixed root)".into(),
        });
    }

    let mut frames = link_frames;
    frames.extend(joint_frames);
    let mut frame_index = HashMap::new();
    // Links first so that a link wins over a joint of the same name.
    for (i, f) in frames.iter().enumerate() {
        frame_index.entry(f.name.clone()).or_insert(i);
    }
    let joint_index = joints.iter().enumerate().map(|(i, j)| (j.name.clone(), i)).collect();
    let mut warnings = raw.warnings;
    if root == RootJoint::Floating && joints[root_body].inertia.mass <= 0.0 {
        warnings.push(format!("{file}: the floating base body has zero mass"));
    }
    Ok(Model {
        name: raw.name,
        root,
        root_link: raw.links[root_link].name.clone(),
        nq: iq,
        nv,
        joints,
        frames,
        dof_names,
        dof_joint,
        dof_subspace,
        dof_parent,
        subtree_end_v,
        gravity: Vector3::new(0.0, 0.0, -9.81),
        total_mass,
        welded_mass,
        warnings,
        frame_index,
        joint_index,
    })
}
