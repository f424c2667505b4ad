//! The momentum observer's terms without the matrices: `p = M(q) v`, `Cᵀ(q, v) v` and `g(q)` in
//! O(n) (one forward and one backward pass), for observers that need no `M` or `C` themselves
//! (Paper 1 Eq. (4), (5), (B-17): continuous, discrete and higher-order MBO).
//!
//! In world axes about the world origin, with `S_k` the k-th joint Jacobian column, `v_i` the
//! twist of body i, `h_i = I_i v_i` its spatial momentum and `H_i = Σ_{subtree(i)} h` the
//! subtree's (composite) momentum:
//! - `p_k = S_kᵀ H_i` (`M v = Σ_i J_iᵀ I_i J_i v`, and column k of `J_i` is `S_k` for every body
//!   i of the subtree of joint k);
//! - `(Cᵀ v)_k = (v_i × S_k)ᵀ H_i = Ṡ_kᵀ H_i` for the Christoffel-consistent `C` of
//!   [`crate::coriolis_matrix`]: `C = Σ_i J_iᵀ (I_i J̇_i + B_i J_i)` gives
//!   `Cᵀ v = Σ_i J̇_iᵀ h_i + J_iᵀ B_iᵀ v_i`, and `B_iᵀ v_i = 0` (its three terms are
//!   `-½ I (v × v) = 0`, `+½ v ×* (I v)` and `-½ v ×* (I v)`, the last because `(I v)×̄` is skew);
//! - `g_k = S_kᵀ (m_i a_g, c_i × m_i a_g)` with `a_g = -gravity`, `m_i` and `m_i c_i` the
//!   subtree's mass and first moment (every body's acceleration at rest is the world's `a_g`).
//!
//! The same forward pass fills what frame Jacobians read (`data.o_mi`, `data.s_world`), so the
//! wrench estimate can follow it directly.

use crate::data::Data;
use crate::error::DynamicsError;
use crate::kinematics::{check, fk_velocity_joint};
use crate::model::Model;
use crate::spatial::{Force, Motion};

/// `p = M(q) v` into `data.momentum`, `C(q, v)ᵀ v` into `data.ctv` and `g(q)` into `data.g`
/// (each nv; N·m·s or N·s, N·m or N), in O(n). Also fills `data.o_mi`, `data.li_mi`, `data.v`,
/// `data.ov`, `data.s_world` and `data.ds_world` as [`crate::coriolis_matrix`] does; leaves
/// `data.m` and `data.c` untouched.
pub fn momentum_terms(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> Result<(), DynamicsError> {
    check(model, data, Some(q), Some(v), None)?;
    for (i, j) in model.joints.iter().enumerate().skip(1) {
        let (o, vi) = fk_velocity_joint(model, data, i, j, q, v);
        let ov = o.act_motion(&vi);
        data.ov[i] = ov;
        // Body momentum, formed in the body frame and moved to the world origin.
        data.o_hc[i] = o.act_force(&j.inertia.mul_motion(&vi));
        data.mass_c[i] = j.inertia.mass;
        data.first_moment_c[i] = o.act_point(&j.inertia.com) * j.inertia.mass;
        if let Some(c) = j.axis_code.column() {
            // A revolute joint about a coordinate axis: S = (0, e_c), so o.act_motion(S) is
            // (p × R e_c, R e_c) with R e_c a column of R (the same numbers, without the
            // multiplications by 0 and 1).
            let w = o.rot.column(c).into_owned();
            let s = Motion { lin: o.trans.cross(&w), ang: w };
            data.s_world[j.idx_v] = s;
            data.ds_world[j.idx_v] = ov.cross(&s);
        } else {
            for k in j.idx_v..j.idx_v + j.nv {
                let s = o.act_motion(&model.dof_subspace[k]);
                data.s_world[k] = s;
                data.ds_world[k] = ov.cross(&s);
            }
        }
    }
    let a_g = -model.gravity;
    for i in (1..model.njoints()).rev() {
        let j = &model.joints[i];
        let h = data.o_hc[i];
        let fg = Force { lin: a_g * data.mass_c[i], ang: data.first_moment_c[i].cross(&a_g) };
        for k in j.idx_v..j.idx_v + j.nv {
            data.momentum[k] = data.s_world[k].dot(&h);
            data.ctv[k] = data.ds_world[k].dot(&h);
            data.g[k] = data.s_world[k].dot(&fg);
        }
        if j.parent > 0 {
            let pi = j.parent;
            data.o_hc[pi] = data.o_hc[pi].add(&h);
            data.mass_c[pi] += data.mass_c[i];
            let fm = data.first_moment_c[i];
            data.first_moment_c[pi] += fm;
        }
    }
    Ok(())
}
