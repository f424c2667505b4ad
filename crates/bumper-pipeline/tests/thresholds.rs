//! Thresholds: the O(1) rolling variance against a two-pass computation, and Eq. (14)..(16).

use bumper_pipeline::detect::{
    ConstantThreshold, RollingStats, SigmaThreshold, SigmaThresholdConfig, VelocityThreshold, VelocityThresholdConfig,
    epsilon,
};

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

#[test]
fn rolling_variance_matches_two_pass_over_a_million_samples() {
    let n = 400;
    let mut rs = RollingStats::<3>::new(n).expect("stats");
    let mut rng = Rng(9);
    let mut hist: Vec<[f64; 3]> = Vec::new();
    let mut worst: f64 = 0.0;
    for k in 0..1_000_000usize {
        // Offsets like the estimated forces' (several N), slowly varying, plus noise.
        let x = [7.0 + rng.next(), -3.0 + 0.5 * rng.next() + (k as f64 * 1e-4).sin(), 100.0 + 2.0 * rng.next()];
        rs.push(&x);
        hist.push(x);
        if k % 99_991 == 0 || k == 999_999 || k == 10 {
            let w = &hist[hist.len().saturating_sub(n)..];
            for c in 0..3 {
                let m = w.iter().map(|v| v[c]).sum::<f64>() / w.len() as f64;
                let var = w.iter().map(|v| (v[c] - m).powi(2)).sum::<f64>() / (w.len() - 1) as f64;
                worst = worst.max((rs.variance()[c] - var).abs() / var);
                assert!((rs.mean()[c] - m).abs() < 1e-9 * m.abs().max(1.0));
            }
        }
        if hist.len() > 2 * n {
            hist.drain(..n);
        }
    }
    assert!(worst < 1e-9, "rolling variance deviates from two-pass by {worst:e} (relative)");
}

#[test]
fn thresholds_follow_eq_14_to_16() {
    let b = ConstantThreshold::new([1.8, 1.8, 1.8]).expect("b");
    assert!((epsilon(&[0.9, -3.6, 1.0], &b.b) - 2.0).abs() < 1e-15);
    assert!(epsilon(&[0.9, -1.0, 1.0], &b.b) < 1.0);
    assert!(ConstantThreshold::new([1.0, 0.0, 1.0]).is_err());
    // Velocity threshold: steady state = b_stat + Σ k |q̇|/q̇_max.
    let cfg = VelocityThresholdConfig {
        ts: 0.0025,
        b_stat: [4.0, 3.0, 6.5],
        gains: vec![[2.0, 2.0, 2.0], [5.0, 5.0, 20.0]],
        qdot_max: vec![2.0, 1.0],
        lowpass_hz: 5.0,
    };
    let mut vt = VelocityThreshold::new(&cfg).expect("vt");
    let mut out = [0.0; 3];
    for _ in 0..2000 {
        out = vt.step(&[1.0, -0.5]);
    }
    let want = [4.0 + 1.0 + 2.5, 3.0 + 1.0 + 2.5, 6.5 + 1.0 + 10.0];
    for j in 0..3 {
        assert!((out[j] - want[j]).abs() < 1e-9, "{out:?} vs {want:?}");
    }
    assert!(VelocityThreshold::new(&VelocityThresholdConfig { qdot_max: vec![2.0, 0.0], ..cfg.clone() }).is_err());
    assert!(VelocityThreshold::new(&VelocityThresholdConfig { gains: vec![[1.0; 3]], ..cfg.clone() }).is_err());
    // σ threshold: capped at F_σ, steady state for constant-variance input.
    let scfg = SigmaThresholdConfig {
        ts: 0.0025,
        b_stat: [1.0, 1.0, 2.0],
        c: [2.0, 2.0, 1.0],
        sigma_max: [1.0, 1.0, 1.0],
        f_sigma: [10.0, 0.5, 10.0],
        window: 400,
        lowpass_hz: 5.0,
    };
    let mut st = SigmaThreshold::new(&scfg).expect("st");
    let mut b = [0.0; 3];
    for k in 0..4000 {
        let s = if k % 2 == 0 { 1.0 } else { -1.0 }; // σ = 1 (sample std ~1.001)
        b = st.step(&[s, s, s]);
    }
    assert!((b[0] - (1.0 + 2.0 * 1.00125)).abs() < 1e-3, "{b:?}");
    assert!((b[1] - 1.5).abs() < 1e-9, "capped: {b:?}");
    assert!(SigmaThreshold::new(&SigmaThresholdConfig { window: 1, ..scfg }).is_err());
    assert!(SigmaThreshold::new(&SigmaThresholdConfig { sigma_max: [1.0, 0.0, 1.0], ..scfg }).is_err());
}
