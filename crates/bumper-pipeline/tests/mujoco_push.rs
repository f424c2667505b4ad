//! Step 1 on the MuJoCo world (independent truth): a standing robot with model error, friction
//! and sensor noise gets a 30 N push on the forearm (sim/scenarios/test_forearm_push.toml,
//! tests/data/forearm_push.csv.gz). The continuous MBO + wrench estimate must recover the peak
//! within 15 % once the static offset is removed. The peak is read from the force low-passed at
//! 3 Hz (the raw estimate carries sensor noise of ~2 N std, whose excursions would otherwise set
//! the "peak"). Offset and noise are printed.

mod common;

use bumper_io::{LogReader, ReadOptions};
use bumper_pipeline::estimate::ContinuousMbo;
use bumper_pipeline::wrench::{HypothesisConfig, WrenchConfig, WrenchEstimator};
use bumper_pipeline::{EstimatorInput, Terms, TorqueEstimator, defaults};

#[test]
fn forearm_push_is_recovered_within_15_percent() {
    let model = common::anymal();
    let roles = defaults::anymal_roles(&model).expect("roles");
    let mut mbo = ContinuousMbo::new(&defaults::mbo(&roles, 0.0025), model.nv).expect("mbo");
    let mut cfg: WrenchConfig = defaults::anymal_wrench();
    cfg.hypotheses[0] = HypothesisConfig { name: "arm".into(), frame: "j2s6s200_link_3".into(), offset: [0.0; 3] };
    let mut wrench = WrenchEstimator::new(&cfg, &model).expect("wrench");
    let mut terms = Terms::new(&model);
    let path = common::root().join("crates/bumper-pipeline/tests/data/forearm_push.csv.gz");
    let mut r = LogReader::open(&path, &model, ReadOptions::default()).expect("log");
    let mut s = r.new_sample(&model);
    let mut quiet: Vec<[f64; 3]> = Vec::new();
    let mut during: Vec<([f64; 3], f64)> = Vec::new();
    let a = (-2.0 * std::f64::consts::PI * 3.0 * 0.0025_f64).exp();
    let mut lp = [0.0; 3];
    while r.next_into(&mut s).expect("row") {
        terms.update(&model, &s.q, &s.v).expect("terms");
        let tau_hat = mbo.step(&EstimatorInput { terms: &terms, tau: &s.tau, gap: s.flags.gap }).clone();
        let est = wrench.step(&model, terms.data(), tau_hat.as_slice(), &s.contact);
        let f = est[0].force;
        for k in 0..3 {
            lp[k] = a * lp[k] + (1.0 - a) * f[k];
        }
        let gt = s.gt.as_ref().expect("ground truth").force;
        let gt_mag = (gt[0] * gt[0] + gt[1] * gt[1] + gt[2] * gt[2]).sqrt();
        if (3.0..4.9).contains(&s.t) {
            quiet.push(f);
        }
        if gt_mag > 0.0 {
            during.push((lp, gt_mag));
        }
    }
    let n = quiet.len() as f64;
    let mean: Vec<f64> = (0..3).map(|k| quiet.iter().map(|f| f[k]).sum::<f64>() / n).collect();
    let std: Vec<f64> =
        (0..3).map(|k| (quiet.iter().map(|f| (f[k] - mean[k]).powi(2)).sum::<f64>() / n).sqrt()).collect();
    let offset = (mean[0].powi(2) + mean[1].powi(2) + mean[2].powi(2)).sqrt();
    let peak_est = during
        .iter()
        .map(|(f, _)| ((f[0] - mean[0]).powi(2) + (f[1] - mean[1]).powi(2) + (f[2] - mean[2]).powi(2)).sqrt())
        .fold(0.0, f64::max);
    let peak_gt = during.iter().map(|(_, g)| *g).fold(0.0, f64::max);
    let err = (peak_est / peak_gt - 1.0).abs();
    println!(
        "forearm push: static offset |F| = {offset:.2} N ({:.2}, {:.2}, {:.2}), noise std = ({:.3}, {:.3}, {:.3}) N, \
         peak {peak_est:.2} N vs ground truth {peak_gt:.2} N: error {:.1} %",
        mean[0],
        mean[1],
        mean[2],
        std[0],
        std[1],
        std[2],
        err * 100.0
    );
    assert!((29.0..31.5).contains(&peak_gt), "the scenario pushes with 30 N: {peak_gt}");
    assert!(err < 0.15, "peak error {:.1} % (estimate {peak_est:.2} N, truth {peak_gt:.2} N)", err * 100.0);
    assert_eq!(r.stats().nonfinite_rows, 0);
}
