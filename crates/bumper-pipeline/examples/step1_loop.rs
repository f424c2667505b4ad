//! Step 1 of the pipeline inside a control loop: per tick, the dynamics terms, the continuous
//! momentum observer (thesis gains) and the arm/base wrench hypotheses — allocation-free.
//! Runs over the embedded demo log as a stand-in for the robot:
//! `cargo run --release -p bumper-pipeline --example step1_loop`.

use bumper_dynamics::{Model, RootJoint};
use bumper_io::demo::DEMO_LOGS;
use bumper_pipeline::estimate::ContinuousMbo;
use bumper_pipeline::wrench::WrenchEstimator;
use bumper_pipeline::{EstimatorInput, Terms, TorqueEstimator, defaults};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Once, at start-up.
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    let model = Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Floating)?;
    let roles = defaults::anymal_roles(&model)?;
    let ts = 0.0025;
    let mut observer = ContinuousMbo::new(&defaults::mbo(&roles, ts), model.nv)?;
    // The terms the observer reads: p = M v, n = g - Cᵀ v (in O(n), without M and C).
    let mut terms = Terms::with_need(&model, observer.terms_need());
    let mut wrench = WrenchEstimator::new(&defaults::anymal_wrench(), &model)?;
    // The robot's state stream (here: a recorded log).
    let mut log = DEMO_LOGS[0].reader(&model)?;
    let mut s = log.new_sample(&model);
    let mut peak = 0.0_f64;
    while log.next_into(&mut s)? {
        // Every tick: q (nq), v (nv), Sᵀτ_m (nv), contact flags.
        terms.update(&model, &s.q, &s.v)?;
        let tau_ext = observer.step(&EstimatorInput { terms: &terms, tau: &s.tau, gap: s.flags.gap });
        let est = wrench.step(&model, terms.data(), tau_ext.as_slice(), &s.contact);
        let (arm, base) = (&est[0], &est[1]);
        let f = arm.force;
        peak = peak.max((f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt());
        if arm.diag.rank_deficient || base.diag.rank_deficient {
            // e.g. warn the operator: the wrench of this hypothesis is not observable here.
        }
    }
    println!(
        "{} ticks; largest arm-hypothesis force {peak:.1} N; observer skipped {} ticks",
        log.stats().rows,
        observer.stats().skipped_nonfinite
    );
    Ok(())
}
