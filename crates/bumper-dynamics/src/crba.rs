//! Composite rigid-body algorithm: the joint-space inertia matrix `M(q)` (Paper 1 Eq. (1)).

use crate::data::Data;
use crate::error::DynamicsError;
use crate::kinematics::{check, joint_angles, joint_placement};
use crate::model::Model;
use crate::spatial::InertiaAtOrigin;
use nalgebra::DMatrix;

/// Joint-space inertia matrix `M(q)` (nv x nv, symmetric, both triangles filled) in `data.m`.
///
/// World-frame CRBA (as Pinocchio's): with `S_k` the motion subspace of entry `k` in world axes and
/// `Ic_i` the composite inertia of the subtree of joint `i` about the world origin,
/// `M[a, b] = S_aᵀ Ic_b S_b` for `a` an ancestor-or-self of `b`, zero for unrelated entries.
/// Also fills `data.o_mi`, `data.li_mi` and `data.s_world` (the Jacobian columns).
pub fn crba<'a>(model: &Model, data: &'a mut Data, q: &[f64]) -> Result<&'a DMatrix<f64>, DynamicsError> {
    check(model, data, Some(q), None, None)?;
    joint_angles(data, q);
    for (i, j) in model.joints.iter().enumerate().skip(1) {
        let li = joint_placement(j, q, data);
        let o = if j.parent == 0 { li } else { data.o_mi[j.parent].mul(&li) };
        data.li_mi[i] = li;
        data.o_mi[i] = o;
        data.o_ycrb[i] = InertiaAtOrigin::from_transformed(&o, &j.inertia);
        for k in j.idx_v..j.idx_v + j.nv {
            data.s_world[k] = o.act_motion(&model.dof_subspace[k]);
        }
    }
    let nv = model.nv;
    let m = data.m.as_mut_slice(); // column-major nv x nv
    m.fill(0.0);
    for i in (1..model.njoints()).rev() {
        let j = &model.joints[i];
        let yc = data.o_ycrb[i];
        for k in j.idx_v..j.idx_v + j.nv {
            data.f_cols[k] = yc.mul_motion(&data.s_world[k]);
        }
        let end = model.subtree_end_v[i];
        for a in j.idx_v..j.idx_v + j.nv {
            let sa = data.s_world[a];
            for (b, f) in data.f_cols.iter().enumerate().take(end).skip(a) {
                let x = sa.dot(f);
                m[a + b * nv] = x;
                m[b + a * nv] = x;
            }
        }
        if j.parent > 0 {
            data.o_ycrb[j.parent].add_assign(&yc);
        }
    }
    Ok(&data.m)
}
