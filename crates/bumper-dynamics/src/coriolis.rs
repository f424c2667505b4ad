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
use crate::kinematics::{check, fk_velocity_joint, joint_angles};
use crate::model::Model;
use crate::spatial::{Force, InertiaAtOrigin, mat3_axpby, mat3_mul, mat3_tr_vec, mat3_vec, outer, skew};
use nalgebra::{DMatrix, DVector};

/// Coriolis matrix `C(q, v)` (nv x nv) in `data.c`; also fills `data.o_mi`, `data.v`,
/// `data.s_world` (joint Jacobian columns, world frame about the world origin) and `data.ds_world`.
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

/// `M(q)`, `C(q, v)` and `g(q)` in one pass (into `data.m`, `data.c`, `data.g`), for the
/// momentum observers' per-tick terms: the Coriolis recursion already forms the subtree
/// composite inertias `Ic` and the world Jacobian columns `S`, so `M[a, b] = S_bᵀ Ic S_a` (a in
/// the subtree of b, the world-frame CRBA) and `g_k = S_kᵀ Ic a_g` (every body's spatial
/// acceleration at rest is the world's `a_g = (-gravity, 0)`) come almost free. Results equal
/// [`crate::crba()`], [`coriolis_matrix`] and [`crate::gravity`] called one after the other.
pub fn mass_coriolis_gravity(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> Result<(), DynamicsError> {
    check(model, data, Some(q), Some(v), None)?;
    data.m.as_mut_slice().fill(0.0);
    coriolis_pass(model, data, q, v, true);
    Ok(())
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

fn coriolis_impl(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) {
    coriolis_pass(model, data, q, v, false);
}

fn coriolis_pass(model: &Model, data: &mut Data, q: &[f64], v: &[f64], with_m_g: bool) {
    // Forward pass: placements, world twists, world inertias, B operators, S and dS columns.
    joint_angles(data, q);
    for (i, j) in model.joints.iter().enumerate().skip(1) {
        let (o, vi) = fk_velocity_joint(model, data, i, j, q, v);
        let ov = o.act_motion(&vi);
        data.ov[i] = ov;
        let oy = InertiaAtOrigin::from_transformed(&o, &j.inertia);
        let oh = oy.mul_motion(&ov);
        // B = ½ (v ×* I − I v ×) + ½ (I v)×̄ in closed form. With I = [[m, -[h]x], [[h]x, I_o]] and
        // I v = (f, n): B = [[0, -[f]x], [0, B_ang]],
        // B_ang = -½ (h v_linᵀ + v_lin hᵀ - 2 (v_lin·h) 1) + ½ ([ω]x I_o - I_o [ω]x) - ½ [n]x.
        let w = skew(&ov.ang);
        let hv = oy.h.dot(&ov.lin);
        let sym = mat3_axpby(-0.5, &outer(&oy.h, &ov.lin), -0.5, &outer(&ov.lin, &oy.h));
        let comm = mat3_axpby(0.5, &mat3_mul(&w, &oy.io), -0.5, &mat3_mul(&oy.io, &w));
        let mut b_ang = mat3_axpby(1.0, &mat3_axpby(1.0, &sym, 1.0, &comm), -0.5, &skew(&oh.ang));
        b_ang[(0, 0)] += hv;
        b_ang[(1, 1)] += hv;
        b_ang[(2, 2)] += hv;
        data.o_ycrb[i] = oy;
        data.b_f[i] = oh.lin;
        data.b_ang[i] = b_ang;
        for k in j.idx_v..j.idx_v + j.nv {
            let s = o.act_motion(&model.dof_subspace[k]);
            data.s_world[k] = s;
            data.ds_world[k] = ov.cross(&s);
        }
    }
    // Backward pass over subtrees.
    let nv = model.nv;
    let cm = data.c.as_mut_slice(); // column-major nv x nv
    cm.fill(0.0);
    let mm = data.m.as_mut_slice();
    let a_g = crate::spatial::Motion::new(-model.gravity, nalgebra::Vector3::zeros());
    for i in (1..model.njoints()).rev() {
        let j = &model.joints[i];
        let yc = data.o_ycrb[i];
        let (bf, ba) = (data.b_f[i], data.b_ang[i]);
        for k in j.idx_v..j.idx_v + j.nv {
            let s = &data.s_world[k];
            // Ic dS + Bc S with Bc (l, a) = (-b_f × a, B_ang a).
            let f = yc.mul_motion(&data.ds_world[k]);
            data.f_cols[k] = Force { lin: f.lin - bf.cross(&s.ang), ang: f.ang + mat3_vec(&ba, &s.ang) };
        }
        let end = model.subtree_end_v[i];
        for a in j.idx_v..j.idx_v + j.nv {
            let sa = data.s_world[a];
            // Columns of the subtree (this joint's own entries included).
            for (b, f) in data.f_cols.iter().enumerate().take(end).skip(j.idx_v) {
                cm[a + b * nv] = sa.dot(f);
            }
            // Columns of the ancestors: C[a, b] = (Ic S_a)·dS_b + (Bcᵀ S_a)·S_b,
            // Bcᵀ (l, a) = (0, b_f × l + B_angᵀ a).
            let r1 = yc.mul_motion(&sa);
            let r2 = bf.cross(&sa.lin) + mat3_tr_vec(&ba, &sa.ang);
            let mut p = model.dof_parent[j.idx_v];
            while let Some(b) = p {
                cm[a + b * nv] = r1.dot_motion(&data.ds_world[b]) + r2.dot(&data.s_world[b].ang);
                if with_m_g {
                    let x = r1.dot_motion(&data.s_world[b]);
                    mm[a + b * nv] = x;
                    mm[b + a * nv] = x;
                }
                p = model.dof_parent[b];
            }
            if with_m_g {
                // Within the joint (the free flyer's 6 x 6 block).
                for b in j.idx_v..j.idx_v + j.nv {
                    mm[a + b * nv] = r1.dot_motion(&data.s_world[b]);
                }
            }
        }
        if with_m_g {
            let fg = yc.mul_motion(&a_g);
            for k in j.idx_v..j.idx_v + j.nv {
                data.g[k] = data.s_world[k].dot(&fg);
            }
        }
        if j.parent > 0 {
            let pi = j.parent;
            data.o_ycrb[pi].add_assign(&yc);
            data.b_f[pi] += bf;
            data.b_ang[pi] = mat3_axpby(1.0, &data.b_ang[pi], 1.0, &ba);
        }
    }
}
