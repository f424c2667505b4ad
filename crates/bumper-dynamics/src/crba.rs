//! Composite rigid-body algorithm: the joint-space inertia matrix `M(q)` (Paper 1 Eq. (1)).

use crate::data::Data;
use crate::error::DynamicsError;
use crate::kinematics::{check, fk_placements};
use crate::model::Model;
use nalgebra::DMatrix;

/// Joint-space inertia matrix `M(q)` (nv x nv, symmetric, both triangles filled) in `data.m`.
///
/// Composite inertias are accumulated leaf to root in each joint's frame; for each velocity entry
/// `k` the force `F = Ic_i S_k` is carried up the chain, giving `M[j, k] = S_j^T F` for every
/// ancestor entry `j` (Featherstone, RBDA Table 6.2).
pub fn crba<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
) -> Result<&'a DMatrix<f64>, DynamicsError> {
    check(model, data, Some(q), None, None)?;
    fk_placements(model, data, q);
    for (y, j) in data.ycrb.iter_mut().zip(&model.joints) {
        *y = j.inertia;
    }
    data.m.fill(0.0);
    for i in (1..model.njoints()).rev() {
        let j = &model.joints[i];
        let yc = data.ycrb[i];
        for k in j.idx_v..j.idx_v + j.nv {
            let mut f = yc.mul_motion(&model.dof_subspace[k]);
            // Entries of this joint (a free flyer has a 6 x 6 diagonal block).
            for r in j.idx_v..=k {
                let x = model.dof_subspace[r].dot(&f);
                data.m[(r, k)] = x;
                data.m[(k, r)] = x;
            }
            // Entries of every ancestor joint.
            let mut child = i;
            let mut p = j.parent;
            while p > 0 {
                f = data.li_mi[child].act_force(&f);
                let jp = &model.joints[p];
                for r in jp.idx_v..jp.idx_v + jp.nv {
                    let x = model.dof_subspace[r].dot(&f);
                    data.m[(r, k)] = x;
                    data.m[(k, r)] = x;
                }
                child = p;
                p = jp.parent;
            }
        }
        if j.parent > 0 {
            let moved = data.li_mi[i].act_inertia(&yc);
            data.ycrb[j.parent] = data.ycrb[j.parent].add(&moved);
        }
    }
    Ok(&data.m)
}
