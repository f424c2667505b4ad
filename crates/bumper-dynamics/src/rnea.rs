//! Recursive Newton–Euler algorithm: inverse dynamics, nonlinear effects and gravity.
//!
//! `tau = M(q) a + C(q,v) v + g(q)` (Paper 1 Eq. (1) without external forces), computed in
//! O(n) with body twists and wrenches in each joint's frame (Featherstone, RBDA Table 5.1).
//! These functions fill `data.li_mi`, `data.v`, `data.a`, `data.f` (not the world placements).

use crate::data::Data;
use crate::error::DynamicsError;
use crate::kinematics::{check, joint_angles, joint_motion, joint_placement};
use crate::model::Model;
use crate::spatial::Motion;
use nalgebra::{DVector, Vector3};

#[derive(Clone, Copy)]
enum Out {
    Tau,
    Nle,
    G,
}

/// Inverse dynamics `tau = M a + C v + g` (N·m / N, dim nv) for `q` (nq), `v` (nv), `a` (nv);
/// result in `data.tau`.
pub fn rnea<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
) -> Result<&'a DVector<f64>, DynamicsError> {
    check(model, data, Some(q), Some(v), Some(a))?;
    rnea_impl(model, data, q, Some(v), Some(a), Out::Tau);
    Ok(&data.tau)
}

/// Nonlinear effects `h(q, v) = C(q,v) v + g(q)` (dim nv), result in `data.nle`.
pub fn nonlinear_effects<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<&'a DVector<f64>, DynamicsError> {
    check(model, data, Some(q), Some(v), None)?;
    rnea_impl(model, data, q, Some(v), None, Out::Nle);
    Ok(&data.nle)
}

/// Generalised gravity `g(q)` (dim nv), result in `data.g`.
pub fn gravity<'a>(model: &Model, data: &'a mut Data, q: &[f64]) -> Result<&'a DVector<f64>, DynamicsError> {
    check(model, data, Some(q), None, None)?;
    rnea_impl(model, data, q, None, None, Out::G);
    Ok(&data.g)
}

fn rnea_impl(model: &Model, data: &mut Data, q: &[f64], v: Option<&[f64]>, a: Option<&[f64]>, out: Out) {
    // Gravity enters as an acceleration -g of the world (lin part).
    let a0 = Motion::new(-model.gravity, Vector3::zeros());
    joint_angles(data, q);
    for (i, j) in model.joints.iter().enumerate().skip(1) {
        let li = joint_placement(j, q, data);
        let vj = v.map_or(Motion::zero(), |v| joint_motion(model, j, v));
        let aj = a.map_or(Motion::zero(), |a| joint_motion(model, j, a));
        let (vp, ap) = if j.parent == 0 { (Motion::zero(), a0) } else { (data.v[j.parent], data.a[j.parent]) };
        data.o_mi[i] = if j.parent == 0 { li } else { data.o_mi[j.parent].mul(&li) };
        let vi = li.act_inv_motion(&vp).add(&vj);
        let ai = li.act_inv_motion(&ap).add(&aj).add(&vi.cross(&vj));
        let y = &j.inertia;
        data.f[i] = y.mul_motion(&ai).add(&vi.cross_force(&y.mul_motion(&vi)));
        data.li_mi[i] = li;
        data.v[i] = vi;
        data.a[i] = ai;
    }
    let tau = match out {
        Out::Tau => &mut data.tau,
        Out::Nle => &mut data.nle,
        Out::G => &mut data.g,
    };
    for i in (1..model.njoints()).rev() {
        let j = &model.joints[i];
        let fi = data.f[i];
        for k in j.idx_v..j.idx_v + j.nv {
            tau[k] = model.dof_subspace[k].dot(&fi);
        }
        if j.parent > 0 {
            let fp = data.li_mi[i].act_force(&fi);
            data.f[j.parent] = data.f[j.parent].add(&fp);
        }
    }
}
