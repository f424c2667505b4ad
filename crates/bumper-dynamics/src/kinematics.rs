//! Forward kinematics, frame placements, configuration integration and argument checks.

use crate::data::Data;
use crate::error::DynamicsError;
use crate::model::{AxisCode, JointKind, JointModel, Model};
use crate::spatial::{Motion, Se3, mat3_mul, mat3_vec, rotation_about_axis, rotation_from_xyzw};
use crate::trig::sin_cos_batch;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// Checks that `data` belongs to `model` and that each given vector has its expected length.
#[inline]
pub(crate) fn check(
    model: &Model,
    data: &Data,
    q: Option<&[f64]>,
    v: Option<&[f64]>,
    a: Option<&[f64]>,
) -> Result<(), DynamicsError> {
    if data.nv != model.nv || data.nq != model.nq || data.li_mi.len() != model.njoints() {
        return Err(DynamicsError::DataMismatch { expected: model.nv, found: data.nv });
    }
    let sizes = [("q", q, model.nq), ("v", v, model.nv), ("a", a, model.nv)];
    for (what, x, n) in sizes {
        if let Some(x) = x
            && x.len() != n
        {
            return Err(DynamicsError::SizeMismatch { what, expected: n, found: x.len() });
        }
    }
    Ok(())
}

/// Placement of joint `j`'s frame in its parent's frame at configuration `q`: `placement * M_J(q)`.
/// Rotations about a coordinate axis (almost every URDF joint) cost 12 multiplications.
/// The sine and cosine of a revolute joint's angle come from `data.sin_q` / `data.cos_q`, which
/// [`joint_angles`] fills for the whole configuration before the pass.
#[inline(always)]
pub(crate) fn joint_placement(j: &JointModel, q: &[f64], data: &Data) -> Se3 {
    match j.kind {
        JointKind::Universe => Se3::identity(),
        JointKind::Free => {
            let p = &q[j.idx_q..j.idx_q + 7];
            j.placement.mul(&Se3::new(rotation_from_xyzw(p[3], p[4], p[5], p[6]), Vector3::new(p[0], p[1], p[2])))
        }
        JointKind::Revolute { axis, .. } => {
            let (s, c) = match (data.sin_q.get(j.idx_q), data.cos_q.get(j.idx_q)) {
                (Some(&s), Some(&c)) => (s, c),
                _ => q[j.idx_q].sin_cos(),
            };
            let p = &j.placement.rot.data.0;
            // Columns of placement.rot times the elementary rotation.
            let lin = |a: &[f64; 3], ca: f64, b: &[f64; 3], cb: f64| {
                [a[0] * ca + b[0] * cb, a[1] * ca + b[1] * cb, a[2] * ca + b[2] * cb]
            };
            let cols = match j.axis_code {
                AxisCode::X => [p[0], lin(&p[1], c, &p[2], s), lin(&p[2], c, &p[1], -s)],
                AxisCode::Y => [lin(&p[0], c, &p[2], -s), p[1], lin(&p[0], s, &p[2], c)],
                AxisCode::Z => [lin(&p[0], c, &p[1], s), lin(&p[1], c, &p[0], -s), p[2]],
                AxisCode::General => mat3_mul(&j.placement.rot, &rotation_about_axis(&axis, q[j.idx_q])).data.0,
            };
            Se3::new(Matrix3::from_data(nalgebra::ArrayStorage(cols)), j.placement.trans)
        }
        JointKind::Prismatic { axis } => {
            Se3::new(j.placement.rot, j.placement.trans + mat3_vec(&j.placement.rot, &(axis * q[j.idx_q])))
        }
    }
}

/// `data.sin_q`, `data.cos_q` for configuration `q`: every entry's sine and cosine in one
/// vectorized loop ([`crate::trig::sin_cos_batch`]) instead of a libm call per joint.
#[inline]
pub(crate) fn joint_angles(data: &mut Data, q: &[f64]) {
    sin_cos_batch(q, &mut data.sin_q, &mut data.cos_q);
}

/// Joint twist `S v_J` of joint `j` in its own frame.
#[inline]
pub(crate) fn joint_motion(model: &Model, j: &JointModel, v: &[f64]) -> Motion {
    match j.kind {
        JointKind::Universe => Motion::zero(),
        JointKind::Free => {
            let s = &v[j.idx_v..j.idx_v + 6];
            Motion::new(Vector3::new(s[0], s[1], s[2]), Vector3::new(s[3], s[4], s[5]))
        }
        _ => model.dof_subspace[j.idx_v].scale(v[j.idx_v]),
    }
}

/// Forward kinematics: fills `data.li_mi` and `data.o_mi` (joint placements) for configuration
/// `q` (dim nq; the base quaternion must be unit).
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) -> Result<(), DynamicsError> {
    check(model, data, Some(q), None, None)?;
    fk_placements(model, data, q);
    Ok(())
}

#[inline]
pub(crate) fn fk_placements(model: &Model, data: &mut Data, q: &[f64]) {
    joint_angles(data, q);
    for (i, j) in model.joints.iter().enumerate().skip(1) {
        let li = joint_placement(j, q, data);
        data.o_mi[i] = if j.parent == 0 { li } else { data.o_mi[j.parent].mul(&li) };
        data.li_mi[i] = li;
    }
}

/// Forward kinematics with velocities: placements as [`forward_kinematics`], and `data.v[i]`, the
/// twist of every body in its own joint frame, for velocity `v` (dim nv).
pub fn forward_kinematics_velocity(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> Result<(), DynamicsError> {
    check(model, data, Some(q), Some(v), None)?;
    joint_angles(data, q);
    for (i, j) in model.joints.iter().enumerate().skip(1) {
        fk_velocity_joint(model, data, i, j, q, v);
    }
    Ok(())
}

/// One joint of the forward pass with velocities (parents first): fills `data.li_mi[i]`,
/// `data.o_mi[i]` and `data.v[i]` (the body twist in its joint frame) and returns the last two.
#[inline(always)]
pub(crate) fn fk_velocity_joint(
    model: &Model,
    data: &mut Data,
    i: usize,
    j: &JointModel,
    q: &[f64],
    v: &[f64],
) -> (Se3, Motion) {
    let li = joint_placement(j, q, data);
    let vj = joint_motion(model, j, v);
    let (o, vi) = if j.parent == 0 {
        (li, vj)
    } else {
        (data.o_mi[j.parent].mul(&li), li.act_inv_motion(&data.v[j.parent]).add(&vj))
    };
    data.li_mi[i] = li;
    data.o_mi[i] = o;
    data.v[i] = vi;
    (o, vi)
}

/// Fills `data.o_mf` (every frame's placement in the world) from `data.o_mi`; call after any
/// algorithm that ran forward kinematics.
pub fn update_frame_placements(model: &Model, data: &mut Data) {
    for (f, out) in model.frames.iter().zip(data.o_mf.iter_mut()) {
        *out = data.o_mi[f.parent_joint].mul(&f.placement);
    }
}

/// Placement of one frame in the world from `data.o_mi` (after forward kinematics).
#[inline]
pub fn frame_placement(model: &Model, data: &Data, frame: usize) -> Se3 {
    let f = &model.frames[frame];
    data.o_mi[f.parent_joint].mul(&f.placement)
}

/// Twist of a frame, LOCAL_WORLD_ALIGNED (linear velocity of the frame origin and angular
/// velocity, both in world axes), from `data.v` after [`forward_kinematics_velocity`].
pub fn frame_velocity_world_aligned(model: &Model, data: &Data, frame: usize) -> Motion {
    let f = &model.frames[frame];
    let oj = &data.o_mi[f.parent_joint];
    // Twist of the joint body at the frame origin, in the joint frame's axes.
    let vj = &data.v[f.parent_joint];
    let lin_at = vj.lin + vj.ang.cross(&f.placement.trans);
    Motion::new(oj.rot * lin_at, oj.rot * vj.ang)
}

/// Integrates a configuration: `out = q ⊕ v dt` (dims nq, nv, nq). The free flyer moves along the
/// screw `exp(v dt)` in its own frame (as Pinocchio's `integrate`); other joints add `v dt`.
pub fn integrate(model: &Model, q: &[f64], v: &[f64], dt: f64, out: &mut [f64]) -> Result<(), DynamicsError> {
    for (what, x, n) in [("q", q.len(), model.nq), ("v", v.len(), model.nv), ("out", out.len(), model.nq)] {
        if x != n {
            return Err(DynamicsError::SizeMismatch { what, expected: n, found: x });
        }
    }
    for j in model.joints.iter().skip(1) {
        match j.kind {
            JointKind::Free => {
                let (iq, iv) = (j.idx_q, j.idx_v);
                let r = rotation_from_xyzw(q[iq + 3], q[iq + 4], q[iq + 5], q[iq + 6]);
                let vl = Vector3::new(v[iv], v[iv + 1], v[iv + 2]) * dt;
                let w = Vector3::new(v[iv + 3], v[iv + 4], v[iv + 5]) * dt;
                let th = w.norm();
                // SE(3) exponential: p = V(w) vl with V = I + b [w]x + c [w]x^2.
                let (b, c) = if th < 1e-6 {
                    (0.5 - th * th / 24.0, 1.0 / 6.0 - th * th / 120.0)
                } else {
                    ((1.0 - th.cos()) / (th * th), (th - th.sin()) / (th * th * th))
                };
                let dp = vl + w.cross(&vl) * b + w.cross(&w.cross(&vl)) * c;
                let p = Vector3::new(q[iq], q[iq + 1], q[iq + 2]) + r * dp;
                let quat = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(
                    q[iq + 6],
                    q[iq + 3],
                    q[iq + 4],
                    q[iq + 5],
                )) * UnitQuaternion::from_scaled_axis(w);
                out[iq..iq + 3].copy_from_slice(p.as_slice());
                out[iq + 3] = quat.i;
                out[iq + 4] = quat.j;
                out[iq + 5] = quat.k;
                out[iq + 6] = quat.w;
            }
            JointKind::Universe => {}
            _ => out[j.idx_q] = q[j.idx_q] + v[j.idx_v] * dt,
        }
    }
    Ok(())
}
