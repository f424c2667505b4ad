//! The JSON that `bumper model` prints: a model summary, or the dynamics at one state.
//!
//! Rows and columns of every matrix and the entries of every vector follow `dof_names`
//! (`base.vx .. base.wz` first for a floating base, then one entry per actuated joint in model
//! order). This interface is stable: tools outside bumper parse it.

use crate::state::RobotState;
use bumper_dynamics::{
    Data, DynamicsError, Matrix6xX, Model, ReferenceFrame, RootJoint, compute_joint_jacobians, coriolis_matrix, crba,
    frame_jacobian, frame_placement, gravity, nonlinear_effects,
};
use serde::Serialize;
use std::collections::BTreeMap;

/// `bumper model` without `--state` / `--frames`.
#[derive(Serialize, Debug)]
pub struct ModelSummary {
    /// `<robot name>`.
    pub name: String,
    /// Dimension of q.
    pub nq: usize,
    /// Dimension of v.
    pub nv: usize,
    /// True for a free-flyer root.
    pub floating_base: bool,
    /// The URDF root link.
    pub root_link: String,
    /// Names of the velocity entries.
    pub dof_names: Vec<String>,
    /// Actuated joints in model order.
    pub joint_names: Vec<String>,
    /// Mass moved by the joints (kg).
    pub total_mass: f64,
    /// Mass welded to the world (kg, fixed base only).
    pub welded_mass: f64,
    /// Names of all frames (links first).
    pub frames: Vec<String>,
    /// Per actuated joint: limits from the URDF (null when absent).
    pub joints: BTreeMap<String, JointSummary>,
}

/// Limits of one joint.
#[derive(Serialize, Debug)]
pub struct JointSummary {
    /// URDF type after loading: revolute, continuous, prismatic.
    #[serde(rename = "type")]
    pub kind: &'static str,
    /// Index in v.
    pub index_v: usize,
    /// Lower position limit.
    pub lower: Option<f64>,
    /// Upper position limit.
    pub upper: Option<f64>,
    /// Effort limit.
    pub effort: Option<f64>,
    /// Velocity limit.
    pub velocity: Option<f64>,
}

/// One frame's placement and Jacobian.
#[derive(Serialize, Debug)]
pub struct FrameReport {
    /// Origin in the world (m).
    pub position: [f64; 3],
    /// Orientation in the world, 3 x 3 row-major.
    pub rotation: [[f64; 3]; 3],
    /// 6 x nv LOCAL_WORLD_ALIGNED Jacobian, linear rows first.
    pub jacobian_local_world_aligned: Vec<Vec<f64>>,
}

/// `bumper model --state ... --frames ...`.
#[derive(Serialize, Debug)]
pub struct ModelReport {
    /// Dimension of q.
    pub nq: usize,
    /// Dimension of v.
    pub nv: usize,
    /// Names of the velocity entries (row/column order of everything below).
    pub dof_names: Vec<String>,
    /// Actuated joints in model order.
    pub joint_names: Vec<String>,
    /// Mass moved by the joints (kg).
    pub total_mass: f64,
    /// M(q), nv x nv.
    pub mass_matrix: Vec<Vec<f64>>,
    /// h = C v + g, nv.
    pub nonlinear_effects: Vec<f64>,
    /// g(q), nv.
    pub gravity: Vec<f64>,
    /// C(q, v), nv x nv, with dM/dt = C + C^T.
    pub coriolis: Vec<Vec<f64>>,
    /// Requested frames.
    pub frames: BTreeMap<String, FrameReport>,
}

/// The model summary.
pub fn model_summary(model: &Model) -> ModelSummary {
    let joints = model
        .joints
        .iter()
        .filter(|j| j.nv == 1)
        .map(|j| {
            let kind = match j.kind {
                bumper_dynamics::JointKind::Revolute { continuous: true, .. } => "continuous",
                bumper_dynamics::JointKind::Prismatic { .. } => "prismatic",
                _ => "revolute",
            };
            let l = j.limits;
            (
                j.name.clone(),
                JointSummary {
                    kind,
                    index_v: j.idx_v,
                    lower: l.lower,
                    upper: l.upper,
                    effort: l.effort,
                    velocity: l.velocity,
                },
            )
        })
        .collect();
    ModelSummary {
        name: model.name.clone(),
        nq: model.nq,
        nv: model.nv,
        floating_base: model.root == RootJoint::Floating,
        root_link: model.root_link.clone(),
        dof_names: model.dof_names.clone(),
        joint_names: model.actuated_joint_names().map(str::to_string).collect(),
        total_mass: model.total_mass,
        welded_mass: model.welded_mass,
        frames: model.frames.iter().map(|f| f.name.clone()).collect(),
        joints,
    }
}

fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|r| m.row(r).iter().copied().collect()).collect()
}

/// Dynamics of `model` at `state` and the placements/Jacobians of `frames` (names of links or
/// joints). An unknown frame name is an error that lists what exists.
pub fn model_report(model: &Model, state: &RobotState, frames: &[String]) -> Result<ModelReport, DynamicsError> {
    let ids: Vec<(String, usize)> = frames
        .iter()
        .map(|f| model.frame_id(f).map(|i| (f.clone(), i)).ok_or_else(|| DynamicsError::UnknownFrame(f.clone())))
        .collect::<Result<_, _>>()?;
    let mut data = Data::new(model);
    let (q, v) = (&state.q, &state.v);
    let mass_matrix = rows(crba(model, &mut data, q)?);
    let nonlinear_effects = nonlinear_effects(model, &mut data, q, v)?.iter().copied().collect();
    let gravity = gravity(model, &mut data, q)?.iter().copied().collect();
    let coriolis = rows(coriolis_matrix(model, &mut data, q, v)?);
    compute_joint_jacobians(model, &mut data, q)?;
    let mut jac = Matrix6xX::zeros(model.nv);
    let mut out = BTreeMap::new();
    for (name, id) in ids {
        let p = frame_placement(model, &data, id);
        frame_jacobian(model, &data, id, ReferenceFrame::LocalWorldAligned, &mut jac)?;
        let rot = [0, 1, 2].map(|r| [0, 1, 2].map(|c| p.rot[(r, c)]));
        out.insert(
            name,
            FrameReport {
                position: [p.trans.x, p.trans.y, p.trans.z],
                rotation: rot,
                jacobian_local_world_aligned: (0..6).map(|r| jac.row(r).iter().copied().collect()).collect(),
            },
        );
    }
    Ok(ModelReport {
        nq: model.nq,
        nv: model.nv,
        dof_names: model.dof_names.clone(),
        joint_names: model.actuated_joint_names().map(str::to_string).collect(),
        total_mass: model.total_mass,
        mass_matrix,
        nonlinear_effects,
        gravity,
        coriolis,
        frames: out,
    })
}
