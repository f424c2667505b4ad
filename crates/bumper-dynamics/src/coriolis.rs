//! The Coriolis matrix `C(q, v)` with `dM/dt = C + C^T`, its product `C^T v`, and `dM/dt`.
//!
//! The momentum observer of the seed (Paper 1 Eq. (4), Appendix B Eq. (B-7)) uses
//! `n(q, v) = g(q) - C(q,v)^T v`, so `C` must be the Christoffel-consistent factorisation (the one
//! with `dM/dt - 2C` skew-symmetric), not any matrix with the right `C v`.
//!
//! In world coordinates with `J_i` the Jacobian of body `i` (columns `S_k`, about the world origin),
//! `C = Σ_i J_i^T (I_i dJ_i + B_i J_i)` with
//! `B_i = ½ (v_i ×* I_i − I_i v_i ×) + ½ (I_i v_i) ×̄` (the last term the skew matrix of
//! `x ↦ x ×* (I_i v_i)`), `dS_k/dt = v_i × S_k`. Since `B_i + B_iᵀ = dI_i/dt`, `C + Cᵀ = dM/dt`.
//! Accumulating `I` and `B` over subtrees gives an O(n·depth) recursion, the same as
//! Pinocchio's `computeCoriolisMatrix` (Echeandia & Wensing, 2021).

use crate::data::Data;
use crate::error::DynamicsError;
use crate::kinematics::{check, joint_motion, joint_placement};
use crate::model::Model;
use crate::spatial::{Force, force_cross_matrix, motion_cross_matrix};
use nalgebra::{DMatrix, DVector, Vector6};

/// Coriolis matrix `C(q, v)` (nv x nv) in `data.c`; also fills `data.j` (joint Jacobian columns,
/// world frame about the world origin) and `data.dj` (their time derivative).
pub fn coriolis_matrix<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<&'a DMatrix<f64>, DynamicsError> {
    check(model, data, Some(q), Some(v), None)?;
    coriolis_impl(model, data, q, v);
    Ok(&data.c)
}

/// `C(q, v)^T v` (dim nv) in `data.ctv` (computes [`coriolis_matrix`] first).
pub fn coriolis_transpose_times_v<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<&'a DVector<f64>, DynamicsError> {
    check(model, data, Some(q), Some(v), None)?;
    coriolis_impl(model, data, q, v);
    let vv = nalgebra::DVectorView::from_slice(v, v.len());
    data.c.tr_mul_to(&vv, &mut data.ctv);
    Ok(&data.ctv)
}

/// Time derivative of the mass matrix along `v`: `dM/dt = C + C^T` (nv x nv) in `data.mdot`.
pub fn mass_matrix_dot<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<&'a DMatrix<f64>, DynamicsError> {
    check(model, data, Some(q), Some(v), None)?;
    coriolis_impl(model, data, q, v);
    let n = model.nv;
    for c in 0..n {
        for r in 0..n {
            data.mdot[(r, c)] = data.c[(r, c)] + data.c[(c, r)];
        }
    }
    Ok(&data.mdot)
}

#[inline]
fn col(m: &crate::data::Matrix6xX, k: usize) -> Vector6<f64> {
    m.fixed_view::<6, 1>(0, k).into_owned()
}

fn coriolis_impl(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) {
    // Forward pass: placements, world twists, world inertias, B operators, J and dJ columns.
    for (i, j) in model.joints.iter().enumerate().skip(1) {
        let li = joint_placement(j, q);
        let vj = joint_motion(model, j, v);
        let (o, vi) = if j.parent == 0 {
            (li, vj)
        } else {
            (
                data.o_mi[j.parent].mul(&li),
                li.act_inv_motion(&data.v[j.parent]).add(&vj),
            )
        };
        data.li_mi[i] = li;
        data.o_mi[i] = o;
        data.v[i] = vi;
        let ov = o.act_motion(&vi);
        data.ov[i] = ov;
        let oy = o.act_inertia(&j.inertia);
        let ym = oy.matrix();
        let oh: Force = oy.mul_motion(&ov);
        let crm = motion_cross_matrix(&ov);
        // B = ½ (crf(v) I − I crm(v)) + ½ h̄ with crf(v) = −crm(v)^T.
        let mut b = (crm.transpose() * ym + ym * crm) * -0.5;
        b += force_cross_matrix(&Force {
            lin: oh.lin * 0.5,
            ang: oh.ang * 0.5,
        });
        data.o_ycrb[i] = ym;
        data.b[i] = b;
        for k in j.idx_v..j.idx_v + j.nv {
            let s = o.act_motion(&model.dof_subspace[k]);
            let ds = ov.cross(&s);
            data.j
                .fixed_view_mut::<6, 1>(0, k)
                .copy_from(&s.to_vector());
            data.dj
                .fixed_view_mut::<6, 1>(0, k)
                .copy_from(&ds.to_vector());
        }
    }
    // Backward pass over subtrees.
    data.c.fill(0.0);
    for i in (1..model.njoints()).rev() {
        let j = &model.joints[i];
        let yc = data.o_ycrb[i];
        let bc = data.b[i];
        for k in j.idx_v..j.idx_v + j.nv {
            let f = yc * col(&data.dj, k) + bc * col(&data.j, k);
            data.dfdv.fixed_view_mut::<6, 1>(0, k).copy_from(&f);
        }
        let end = model.subtree_end_v[i];
        for a in j.idx_v..j.idx_v + j.nv {
            let ja = col(&data.j, a);
            // Columns of the subtree (this joint's own entries included).
            for bcol in j.idx_v..end {
                data.c[(a, bcol)] = ja.dot(&col(&data.dfdv, bcol));
            }
            // Columns of the ancestors.
            let r1 = yc * ja;
            let r2 = bc.transpose() * ja;
            let mut p = model.dof_parent[j.idx_v];
            while let Some(bcol) = p {
                data.c[(a, bcol)] = r1.dot(&col(&data.dj, bcol)) + r2.dot(&col(&data.j, bcol));
                p = model.dof_parent[bcol];
            }
        }
        if j.parent > 0 {
            let (pi, ii) = (j.parent, i);
            let add_y = data.o_ycrb[ii];
            let add_b = data.b[ii];
            data.o_ycrb[pi] += add_y;
            data.b[pi] += add_b;
        }
    }
}
