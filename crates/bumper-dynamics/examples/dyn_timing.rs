//! Times the dynamics algorithms on the bundled anymal-kinova the way `timeit.repeat` times
//! Pinocchio in tools/bench/pinocchio_timing.py (median over 7 batches of N calls), and prints
//! JSON `{"median_ns": {name: ns per call}}`. Used by tools/bench/side_by_side.sh; also handy under
//! a profiler: `cargo run --release -p bumper-dynamics --example dyn_timing -- 20000`.

use bumper_dynamics::{
    Data, Matrix6xX, Model, ReferenceFrame, RootJoint, compute_joint_jacobians, coriolis_matrix, crba, frame_jacobian,
    gravity, integrate, nonlinear_effects, rnea,
};
use std::hint::black_box;
use std::time::Instant;

const FRAMES: [&str; 5] = ["LF_FOOT", "LH_FOOT", "RF_FOOT", "RH_FOOT", "j2s6s200_link_4"];

fn median_ns(n: usize, mut f: impl FnMut() -> f64) -> f64 {
    let mut acc = 0.0;
    for _ in 0..n / 10 + 1 {
        acc += f();
    }
    let mut runs: Vec<f64> = (0..7)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..n {
                acc += f();
            }
            t.elapsed().as_secs_f64() * 1e9 / n as f64
        })
        .collect();
    black_box(acc);
    runs.sort_by(f64::total_cmp);
    runs[3]
}

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20_000);
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    let model = Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Floating).expect("model");
    let mut data = Data::new(&model);
    let q0 = model.neutral();
    let mut q = q0.clone();
    let dq: Vec<f64> = (0..model.nv).map(|k| ((k * 37 % 11) as f64 - 5.0) * 0.1).collect();
    integrate(&model, &q0, &dq, 1.0, &mut q).expect("integrate");
    let v: Vec<f64> = (0..model.nv).map(|k| ((k * 13 % 7) as f64 - 3.0) * 0.2).collect();
    let a: Vec<f64> = (0..model.nv).map(|k| ((k * 5 % 9) as f64 - 4.0) * 0.3).collect();
    let frames: Vec<usize> = FRAMES.iter().map(|f| model.frame_id(f).expect("frame")).collect();
    let mut jac = vec![Matrix6xX::zeros(model.nv); frames.len()];
    let q = black_box(q);
    let mut out = Vec::new();
    out.push(("crba", median_ns(n, || crba(&model, &mut data, &q).map_or(0.0, |m| m[(0, 0)]))));
    out.push(("rnea", median_ns(n, || rnea(&model, &mut data, &q, &v, &a).map_or(0.0, |t| t[0]))));
    out.push((
        "nonlinear_effects",
        median_ns(n, || nonlinear_effects(&model, &mut data, &q, &v).map_or(0.0, |t| t[0])),
    ));
    out.push(("gravity", median_ns(n, || gravity(&model, &mut data, &q).map_or(0.0, |t| t[0]))));
    out.push((
        "coriolis_matrix",
        median_ns(n, || coriolis_matrix(&model, &mut data, &q, &v).map_or(0.0, |m| m[(0, 0)])),
    ));
    out.push((
        "jacobians",
        median_ns(n, || {
            let _ = compute_joint_jacobians(&model, &mut data, &q);
            for (f, j) in frames.iter().zip(jac.iter_mut()) {
                let _ = frame_jacobian(&model, &data, *f, ReferenceFrame::LocalWorldAligned, j);
            }
            jac[4][(0, 0)]
        }),
    ));
    let body: Vec<String> = out.iter().map(|(k, v)| format!("\"{k}\": {v:.1}")).collect();
    println!("{{\"median_ns\": {{{}}}}}", body.join(", "));
}
