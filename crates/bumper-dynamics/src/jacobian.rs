//! Geometric Jacobians of joints, frames and points on links (Appendix C Eq. (C-4)..(C-6)).
//!
//! A 6 x nv Jacobian maps `v` to the twist `[ṗ; ω]` of a frame: `ṗ` the velocity of the frame's
//! origin (m/s), `ω` its angular velocity (rad/s). Rows are linear first.
//! - [`ReferenceFrame::LocalWorldAligned`]: both in world axes (Pinocchio's `LOCAL_WORLD_ALIGNED`).
//!   Its transpose maps a wrench at the frame origin in world axes to joint torques
//!   (`τ = Jᵀ F`, Paper 1 Eq. (3)).
//! - [`ReferenceFrame::Local`]: both in the frame's own axes (Pinocchio's `LOCAL`).

use crate::data::{Data, Matrix6xX};
use crate::error::DynamicsError;
use crate::kinematics::{check, fk_placements};
use crate::model::Model;
use crate::spatial::{Motion, Se3, mat3_tr_vec};
use nalgebra::Vector3;

/// Axes in which a frame Jacobian is expressed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReferenceFrame {
    /// World-oriented axes at the frame origin.
    LocalWorldAligned,
    /// The frame's own axes at its origin.
    Local,
}

/// Forward kinematics plus the world-frame joint Jacobian columns `data.s_world` and `data.j`
/// (6 x nv, each the joint's motion subspace in world axes about the world origin). Frame
/// Jacobians read them afterwards ([`crate::crba()`] and [`crate::coriolis_matrix`] fill
/// `data.s_world` too, so frame Jacobians may follow them directly).
pub fn compute_joint_jacobians<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
) -> Result<&'a Matrix6xX, DynamicsError> {
    check(model, data, Some(q), None, None)?;
    fk_placements(model, data, q);
    for k in 0..model.nv {
        let s = data.o_mi[model.dof_joint[k]].act_motion(&model.dof_subspace[k]);
        data.s_world[k] = s;
        write_col(data.j.as_mut_slice(), k, &s);
    }
    Ok(&data.j)
}

/// Jacobian (6 x nv, into `out`) of `frame` after [`compute_joint_jacobians`] (or [`crate::crba()`],
/// [`crate::coriolis_matrix`]) for the current `q`.
pub fn frame_jacobian(
    model: &Model,
    data: &Data,
    frame: usize,
    rf: ReferenceFrame,
    out: &mut Matrix6xX,
) -> Result<(), DynamicsError> {
    let f = model.frames.get(frame).ok_or_else(|| DynamicsError::UnknownFrame(format!("#{frame}")))?;
    jacobian_at(model, data, f.parent_joint, &f.placement, rf, out)
}

/// Jacobian (6 x nv, into `out`) of the point `offset` (m, in the axes of `frame`) rigidly attached to
/// `frame`'s body — the contact point of a collision on a link. With
/// [`ReferenceFrame::Local`] the axes are `frame`'s.
pub fn point_jacobian(
    model: &Model,
    data: &Data,
    frame: usize,
    offset: &Vector3<f64>,
    rf: ReferenceFrame,
    out: &mut Matrix6xX,
) -> Result<(), DynamicsError> {
    let f = model.frames.get(frame).ok_or_else(|| DynamicsError::UnknownFrame(format!("#{frame}")))?;
    let at = f.placement.mul(&Se3::new(nalgebra::Matrix3::identity(), *offset));
    jacobian_at(model, data, f.parent_joint, &at, rf, out)
}

/// Jacobian (6 x nv, into `out`) of a frame placed at `placement` in joint `joint`'s frame.
pub fn jacobian_at(
    model: &Model,
    data: &Data,
    joint: usize,
    placement: &Se3,
    rf: ReferenceFrame,
    out: &mut Matrix6xX,
) -> Result<(), DynamicsError> {
    check_jacobian(model, data, joint, out)?;
    out.as_mut_slice().fill(0.0);
    jacobian_columns_at(model, data, joint, placement, rf, out)
}

/// As [`jacobian_at`], but only the columns of the velocity entries that move joint `joint`'s
/// body are written; the others are left as they are. For a caller that keeps one `out` per
/// frame, zeroed once: those columns stay zero, and nothing is cleared per call.
pub fn jacobian_columns_at(
    model: &Model,
    data: &Data,
    joint: usize,
    placement: &Se3,
    rf: ReferenceFrame,
    out: &mut Matrix6xX,
) -> Result<(), DynamicsError> {
    check_jacobian(model, data, joint, out)?;
    supporting_columns(model, data, joint, placement, rf, out.as_mut_slice());
    Ok(())
}

fn check_jacobian(model: &Model, data: &Data, joint: usize, out: &Matrix6xX) -> Result<(), DynamicsError> {
    if out.ncols() != model.nv {
        return Err(DynamicsError::SizeMismatch { what: "out", expected: model.nv, found: out.ncols() });
    }
    if data.j.ncols() != model.nv || joint >= data.o_mi.len() {
        return Err(DynamicsError::DataMismatch { expected: model.nv, found: data.j.ncols() });
    }
    Ok(())
}

/// The supporting columns of [`jacobian_at`] into the column-major 6 x nv `out` (sizes checked).
#[inline(always)]
fn supporting_columns(model: &Model, data: &Data, joint: usize, placement: &Se3, rf: ReferenceFrame, out: &mut [f64]) {
    let o = data.o_mi[joint].mul(placement);
    let p = o.trans;
    let jm = &model.joints[joint];
    let mut k = if jm.nv > 0 { Some(jm.idx_v + jm.nv - 1) } else { None };
    while let Some(c) = k {
        let s = &data.s_world[c];
        let w = s.ang;
        let lin = s.lin - p.cross(&w);
        let (lin, w) = match rf {
            ReferenceFrame::LocalWorldAligned => (lin, w),
            ReferenceFrame::Local => (mat3_tr_vec(&o.rot, &lin), mat3_tr_vec(&o.rot, &w)),
        };
        write_col(out, c, &Motion::new(lin, w));
        k = model.dof_parent[c];
    }
}

/// Writes a twist as column `k` of a column-major 6 x n matrix.
#[inline(always)]
fn write_col(m: &mut [f64], k: usize, s: &Motion) {
    let c = &mut m[6 * k..6 * k + 6];
    c[0] = s.lin.x;
    c[1] = s.lin.y;
    c[2] = s.lin.z;
    c[3] = s.ang.x;
    c[4] = s.ang.y;
    c[5] = s.ang.z;
}
