//! Dynamics benchmarks on the bundled 24-DoF anymal-kinova (floating base), one random state.
//! Run: `cargo bench -p bumper-dynamics --bench dynamics`; `tools/bench/side_by_side.sh` runs
//! these and Pinocchio's Python bindings in one go and prints the ratios.

use bumper_dynamics::{
    Data, Matrix6xX, Model, ReferenceFrame, RootJoint, compute_joint_jacobians, coriolis_matrix, crba, frame_jacobian,
    gravity, integrate, nonlinear_effects, rnea,
};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;

const URDF: &str = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
/// The frames of the "jacobians" benchmark: four feet and one arm link.
pub const FRAMES: [&str; 5] = ["LF_FOOT", "LH_FOOT", "RF_FOOT", "RH_FOOT", "j2s6s200_link_4"];

fn bench(c: &mut Criterion) {
    let model = Model::from_urdf_str(URDF, "anymal-kinova.urdf", RootJoint::Floating).expect("model");
    let mut data = Data::new(&model);
    let q0 = model.neutral();
    let mut q = q0.clone();
    let dq: Vec<f64> = (0..model.nv).map(|k| ((k * 37 % 11) as f64 - 5.0) * 0.1).collect();
    integrate(&model, &q0, &dq, 1.0, &mut q).expect("integrate");
    let v: Vec<f64> = (0..model.nv).map(|k| ((k * 13 % 7) as f64 - 3.0) * 0.2).collect();
    let a: Vec<f64> = (0..model.nv).map(|k| ((k * 5 % 9) as f64 - 4.0) * 0.3).collect();
    let frames: Vec<usize> = FRAMES.iter().map(|f| model.frame_id(f).expect("frame")).collect();
    let mut jac = vec![Matrix6xX::zeros(model.nv); frames.len()];

    let mut g = c.benchmark_group("anymal_kinova");
    g.bench_function("crba", |b| b.iter(|| crba(&model, &mut data, black_box(&q)).map(|m| m[(0, 0)])));
    g.bench_function("rnea", |b| b.iter(|| rnea(&model, &mut data, black_box(&q), &v, &a).map(|t| t[0])));
    g.bench_function("nonlinear_effects", |b| {
        b.iter(|| nonlinear_effects(&model, &mut data, black_box(&q), &v).map(|t| t[0]))
    });
    g.bench_function("gravity", |b| b.iter(|| gravity(&model, &mut data, black_box(&q)).map(|t| t[0])));
    g.bench_function("coriolis_matrix", |b| {
        b.iter(|| coriolis_matrix(&model, &mut data, black_box(&q), &v).map(|m| m[(0, 0)]))
    });
    g.bench_function("jacobians", |b| {
        b.iter(|| {
            compute_joint_jacobians(&model, &mut data, black_box(&q)).expect("j");
            for (f, j) in frames.iter().zip(jac.iter_mut()) {
                frame_jacobian(&model, &data, *f, ReferenceFrame::LocalWorldAligned, j).expect("fj");
            }
            jac[0][(0, 0)]
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(50);
    targets = bench
}
criterion_main!(benches);
