//! Runs the MBKO update in a loop for profilers:
//! `cargo run --release -p bumper-pipeline --example mbko_loop -- [TICKS] [baseline|avx2|avx512]`
//! (the second argument pins the dense kernels' instruction set, `simd::limit_level` and
//! `simd::set_adaptive(false)`; without it the MBKO picks AVX-512 or AVX2 by timing its first ticks).
use bumper_dynamics::{Model, RootJoint};
use bumper_pipeline::estimate::Mbko;
use bumper_pipeline::{EstimatorInput, Terms, TorqueEstimator, defaults};
fn main() {
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    let model = Model::from_urdf_str(urdf, "a.urdf", RootJoint::Floating).expect("model");
    let roles = defaults::anymal_roles(&model).expect("roles");
    let mut terms = Terms::new(&model);
    let mut q = model.neutral();
    q[2] = 0.5;
    terms.update(&model, &q, &vec![0.01; model.nv]).expect("terms");
    let tau = vec![0.3; model.nv];
    let mut k = Mbko::new(&defaults::mbko(&roles, 0.0025), model.nv).expect("mbko");
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20000);
    use bumper_pipeline::simd::{SimdLevel, level, limit_level, set_adaptive};
    let pinned = std::env::args().nth(2);
    match pinned.as_deref() {
        Some("baseline") => limit_level(SimdLevel::Baseline),
        Some("avx2") => limit_level(SimdLevel::Avx2),
        Some("avx512") => set_adaptive(false),
        _ => {}
    }
    let t = std::time::Instant::now();
    let mut acc = 0.0;
    for _ in 0..n {
        acc += k.step(&EstimatorInput { terms: &terms, tau: &tau, gap: false })[0];
    }
    let at = if pinned.is_some() { format!("{:?}", level()) } else { "the level the MBKO chose".into() };
    println!("{:.2} us/tick at {at} ({acc})", t.elapsed().as_secs_f64() * 1e6 / n as f64);
}
