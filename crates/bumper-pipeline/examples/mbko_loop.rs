//! Runs the MBKO update in a loop for profilers: `cargo run --release -p bumper-pipeline --example mbko_loop`.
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
    let t = std::time::Instant::now();
    let mut acc = 0.0;
    for _ in 0..n {
        acc += k.step(&EstimatorInput { terms: &terms, tau: &tau, gap: false })[0];
    }
    println!("{:.2} us/tick ({acc})", t.elapsed().as_secs_f64() * 1e6 / n as f64);
}
