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
use crate::kinematics::{check, joint_angles, joint_placement};
use crate::model::Model;
use crate::spatial::{Force, Motion, mat3_tr_vec, mat3_vec};

/// `p = M(q) v` into `data.momentum`, `C(q, v)ᵀ v` into `data.ctv` and `g(q)` into `data.g`
/// (each nv; N·m·s or N·s, N·m or N), in O(n). Also fills `data.o_mi`, `data.li_mi`,
/// `data.ov`, `data.s_world` and `data.ds_world` as [`crate::coriolis_matrix`] does; leaves
/// `data.v` (the twists in the joint frames: this pass needs none), `data.m` and `data.c`
/// untouched.
///
/// The forward pass stays in world axes about the world origin, where twists add along the
/// tree: `v_i = v_parent + Σ_k S_k v_k`, and body i's momentum is `(m v_c, c × m v_c + R I_c Rᵀ ω)`
/// with `c` its centre of mass in the world, `v_c = v_lin + ω × c` its velocity and `I_c` its
/// rotational inertia about `c` in its own axes: no twist is moved into a body frame and no
/// momentum back to the world, as a body-frame pass would.
pub fn momentum_terms(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> Result<(), DynamicsError> {
    check(model, data, Some(q), Some(v), None)?;
    joint_angles(data, q);
    for (i, j) in model.joints.iter().enumerate().skip(1) {
        let li = joint_placement(j, q, data);
        let (o, mut ov) =
            if j.parent == 0 { (li, Motion::zero()) } else { (data.o_mi[j.parent].mul(&li), data.ov[j.parent]) };
        data.li_mi[i] = li;
        // Stored field by field: a whole-struct copy went through the stack, where its 16-byte
        // reload straddled two smaller stores of `o` and waited for them (a failed store-to-load
        // forward: 12 % of this function's samples in `perf annotate`, ~4 % of its time).
        data.o_mi[i].rot = o.rot;
        data.o_mi[i].trans = o.trans;
        let dofs = j.idx_v..j.idx_v + j.nv;
        if let Some(c) = j.axis_code.column() {
            // A revolute joint about a coordinate axis: S = (0, e_c), so o.act_motion(S) is
            // (p × R e_c, R e_c) with R e_c a column of R (the same numbers, without the
            // multiplications by 0 and 1).
            let w = o.rot.column(c).into_owned();
            let s = Motion { lin: o.trans.cross(&w), ang: w };
            data.s_world[j.idx_v] = s;
            ov = ov.add(&s.scale(v[j.idx_v]));
        } else {
            for k in dofs.clone() {
                let s = o.act_motion(&model.dof_subspace[k]);
                data.s_world[k] = s;
                ov = ov.add(&s.scale(v[k]));
            }
        }
        data.ov[i] = ov;
        for k in dofs {
            data.ds_world[k] = ov.cross(&data.s_world[k]);
        }
        // Body momentum about the world origin, world axes.
        let y = &j.inertia;
        let c = o.act_point(&y.com);
        let lin = (ov.lin + ov.ang.cross(&c)) * y.mass;
        let spin = mat3_vec(&o.rot, &mat3_vec(&y.rot_inertia, &mat3_tr_vec(&o.rot, &ov.ang)));
        data.o_hc[i] = Force { lin, ang: spin + c.cross(&lin) };
        data.mass_c[i] = y.mass;
        data.first_moment_c[i] = c * y.mass;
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
