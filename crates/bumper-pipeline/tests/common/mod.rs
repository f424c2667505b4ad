//! Test helpers: the bundled robots and a small RK4 simulation of
//! `M(q) v̇ + h(q, v) = τ_m + τ_ext` with the dynamics crate (a perfect model).
#![allow(dead_code)]

use bumper_dynamics::{Data, Model, RootJoint, crba, integrate, nonlinear_effects};
use nalgebra::DVector;
use std::f64::consts::PI;
use std::path::Path;

/// A human-like push starting at `t0` (s): raised-cosine rise, hold, raised-cosine release (N).
pub fn push(t: f64, t0: f64, mag: f64, rise: f64, hold: f64, release: f64) -> f64 {
    let s = t - t0;
    if s < 0.0 || s > rise + hold + release {
        0.0
    } else if s < rise {
        mag * (0.5 - 0.5 * (PI * s / rise).cos())
    } else if s < rise + hold {
        mag
    } else {
        mag * (0.5 + 0.5 * (PI * (s - rise - hold) / release).cos())
    }
}

pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().and_then(Path::parent).expect("root")
}

pub fn anymal() -> Model {
    Model::from_urdf_file(root().join("robots/anymal_kinova/anymal-kinova.urdf"), RootJoint::Floating).expect("anymal")
}

pub fn panda() -> Model {
    Model::from_urdf_file(root().join("robots/panda/panda.urdf"), RootJoint::Fixed).expect("panda")
}

/// A standing-like configuration of anymal-kinova (SRDF standing_with_arm_up), base at 0.5 m.
pub fn anymal_stand(model: &Model) -> Vec<f64> {
    let mut q = model.neutral();
    q[2] = 0.5;
    let set = |q: &mut Vec<f64>, n: &str, x: f64| {
        let j = &model.joints[model.joint_id(n).expect("joint")];
        q[j.idx_q] = x;
    };
    for (leg, s) in [("LF", 1.0), ("RF", 1.0), ("LH", -1.0), ("RH", -1.0)] {
        set(&mut q, &format!("{leg}_HAA"), if leg.starts_with('L') { -0.1 } else { 0.1 });
        set(&mut q, &format!("{leg}_HFE"), 0.7 * s);
        set(&mut q, &format!("{leg}_KFE"), -s);
    }
    let arm = [
        3.0 * std::f64::consts::PI / 2.0,
        7.0 * std::f64::consts::PI / 6.0,
        std::f64::consts::PI / 3.0,
        0.0,
        2.0 * std::f64::consts::PI / 3.0,
        0.0,
    ];
    for (i, x) in arm.iter().enumerate() {
        set(&mut q, &format!("j2s6s200_joint_{}", i + 1), *x);
    }
    q
}

/// RK4 integration of the perfect-model dynamics.
pub struct Sim<'a> {
    pub model: &'a Model,
    data: Data,
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    tmp: Vec<f64>,
}

impl<'a> Sim<'a> {
    pub fn new(model: &'a Model, q: Vec<f64>, v: Vec<f64>) -> Self {
        Sim { model, data: Data::new(model), tmp: q.clone(), q, v }
    }

    /// v̇ = M⁻¹ (τ - h).
    fn accel(&mut self, q: &[f64], v: &[f64], tau: &[f64]) -> Vec<f64> {
        let m = crba(self.model, &mut self.data, q).expect("crba").clone();
        let h = nonlinear_effects(self.model, &mut self.data, q, v).expect("h").clone();
        let rhs = DVector::from_column_slice(tau) - h;
        let chol = m.cholesky().expect("M positive definite");
        chol.solve(&rhs).as_slice().to_vec()
    }

    /// Advances by `dt` with the generalised force `tau` held constant (motor + external).
    pub fn step(&mut self, dt: f64, tau: &[f64]) {
        let nv = self.model.nv;
        let (q0, v0) = (self.q.clone(), self.v.clone());
        let k1v = self.accel(&q0, &v0, tau);
        let k1q = v0.clone();
        let mut q = q0.clone();
        let vmid: Vec<f64> = (0..nv).map(|i| v0[i] + 0.5 * dt * k1v[i]).collect();
        integrate(self.model, &q0, &k1q, 0.5 * dt, &mut q).expect("int");
        let k2v = self.accel(&q, &vmid, tau);
        let k2q = vmid.clone();
        let vmid2: Vec<f64> = (0..nv).map(|i| v0[i] + 0.5 * dt * k2v[i]).collect();
        integrate(self.model, &q0, &k2q, 0.5 * dt, &mut q).expect("int");
        let k3v = self.accel(&q, &vmid2, tau);
        let k3q = vmid2.clone();
        let vend: Vec<f64> = (0..nv).map(|i| v0[i] + dt * k3v[i]).collect();
        integrate(self.model, &q0, &k3q, dt, &mut q).expect("int");
        let k4v = self.accel(&q, &vend, tau);
        let k4q = vend;
        let dq: Vec<f64> = (0..nv).map(|i| (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i]) / 6.0).collect();
        let dv: Vec<f64> = (0..nv).map(|i| (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]) / 6.0).collect();
        integrate(self.model, &q0, &dq, dt, &mut self.tmp).expect("int");
        self.q.copy_from_slice(&self.tmp);
        for i in 0..nv {
            self.v[i] = v0[i] + dt * dv[i];
        }
    }
}
