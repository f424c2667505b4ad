//! Runs the wrench estimate in a loop for profilers: `cargo run --release -p bumper-pipeline --example wrench_loop
//! -- [TICKS] [first|stretched|dense-cut]`; with `first`, each timed tick is a new estimator's first tick with all
//! four feet in contact (after five on two feet): a contact set seen the first time; with
//! `stretched`, the LF knee is straight (σ_min / σ_max of the base hypothesis's stack 5.6e-7, below
//! the rank tolerance: the angle from a scan of the knee), so every tick solves a rank-deficient stack;
//! with `dense-cut`, the rank tolerance is raised to 1.2x the largest σ_min / σ_max of the pose, so
//! the cut falls inside a dense part of the spectrum (the case the truncation hands on to the whole
//! eigen-decomposition).
use bumper_dynamics::{Model, RootJoint};
use bumper_pipeline::wrench::WrenchEstimator;
use bumper_pipeline::{Terms, defaults};
fn main() {
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    let model = Model::from_urdf_str(urdf, "a.urdf", RootJoint::Floating).expect("model");
    let mut q = model.neutral();
    q[2] = 0.5;
    for (name, x) in [
        ("LF_HFE", 0.7),
        ("LF_KFE", -1.0),
        ("RF_HFE", 0.7),
        ("RF_KFE", -1.0),
        ("LH_HFE", -0.7),
        ("LH_KFE", 1.0),
        ("RH_HFE", -0.7),
        ("RH_KFE", 1.0),
        ("j2s6s200_joint_2", 3.665),
        ("j2s6s200_joint_3", 1.047),
        ("j2s6s200_joint_5", 2.094),
    ] {
        q[model.joints[model.joint_id(name).expect("j")].idx_q] = x;
    }
    if std::env::args().nth(2).as_deref() == Some("stretched") {
        q[model.joints[model.joint_id("LF_KFE").expect("j")].idx_q] = 0.30176;
    }
    let mut terms = Terms::new(&model);
    terms.update(&model, &q, &vec![0.01; model.nv]).expect("terms");
    let tau: Vec<f64> = (0..model.nv).map(|k| (k as f64 * 0.37).sin()).collect();
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20000);
    if std::env::args().nth(2).as_deref() == Some("first") {
        let (mut total, mut acc) = (0.0, 0.0);
        for _ in 0..n {
            let mut w = WrenchEstimator::new(&defaults::anymal_wrench(), &model).expect("w");
            for _ in 0..5 {
                acc += w.step(&model, terms.data(), &tau, &[true, false, false, true])[0].force[0];
            }
            let t = std::time::Instant::now();
            acc += w.step(&model, terms.data(), &tau, &[true; 4])[0].force[0];
            total += t.elapsed().as_secs_f64();
        }
        println!("{:.2} us per first tick of a contact set ({acc})", total * 1e6 / n as f64);
        return;
    }
    let mut wc = defaults::anymal_wrench();
    if std::env::args().nth(2).as_deref() == Some("dense-cut") {
        let mut w = WrenchEstimator::new(&wc, &model).expect("w");
        let est = w.step(&model, terms.data(), &tau, &[true; 4]);
        wc.rank_tolerance = 1.2 * est.iter().map(|e| e.diag.sigma_min / e.diag.sigma_max).fold(0.0, f64::max);
    }
    let mut w = WrenchEstimator::new(&wc, &model).expect("w");
    let t = std::time::Instant::now();
    let mut acc = 0.0;
    for _ in 0..n {
        acc += w.step(&model, terms.data(), &tau, &[true; 4])[0].force[0];
    }
    println!(
        "{:.2} us/tick ({acc}) {:?} {:?}",
        t.elapsed().as_secs_f64() * 1e6 / n as f64,
        w.estimates().iter().map(|e| e.diag).collect::<Vec<_>>(),
        w.stats()
    );
}
