//! Detection filters against their analytic responses.

use bumper_pipeline::detect::{BandPass, BandPassConfig, LowPass};
use std::f64::consts::PI;

fn analytic_bpf(f: f64, fmin: f64, fmax: f64) -> f64 {
    let (wmin, wmax, w) = (2.0 * PI * fmin, 2.0 * PI * fmax, 2.0 * PI * f);
    // |wmax s / ((s + wmin)(s + wmax))| at s = jw
    wmax * w / ((w * w + wmin * wmin).sqrt() * (w * w + wmax * wmax).sqrt())
}

/// Steady-state amplitude of the filter's output for a sampled sinusoid, by a least-squares fit
/// of sin and cos over whole periods after the transient.
fn measured_gain(cfg: &BandPassConfig, f: f64) -> f64 {
    let mut bp = BandPass::<1>::new(cfg).expect("bpf");
    let ts = cfg.ts;
    let settle = (8.0 / (2.0 * PI * cfg.f_min_hz) / ts) as usize; // 8 time constants of the high-pass
    let per = 1.0 / f / ts;
    let n_fit = ((20.0 * per).max(4000.0) / per).ceil() as usize * per.round().max(1.0) as usize;
    let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 0..settle + n_fit {
        let th = 2.0 * PI * f * k as f64 * ts;
        let y = bp.step(&[th.sin()])[0];
        if k >= settle {
            let (s, c) = (th.sin(), th.cos());
            ss += s * s;
            sc += s * c;
            cc += c * c;
            ys += y * s;
            yc += y * c;
        }
    }
    let det = ss * cc - sc * sc;
    let a = (ys * cc - yc * sc) / det;
    let b = (yc * ss - ys * sc) / det;
    (a * a + b * b).sqrt()
}

#[test]
fn band_pass_magnitude_matches_eq_9_up_to_0_3_nyquist() {
    let ts = 0.0025;
    for cfg in [BandPassConfig::stance(ts), BandPassConfig::trot(ts)] {
        let freqs = [0.05, 0.1, 0.2, 0.4, 0.8, 1.2, 2.0, 3.0, 5.0, 10.0, 20.0, 40.0, 60.0];
        for f in freqs {
            let g = analytic_bpf(f, cfg.f_min_hz, cfg.f_max_hz);
            let m = measured_gain(&cfg, f);
            assert!((m / g - 1.0).abs() < 0.01, "{cfg:?} at {f} Hz: measured {m} vs analytic {g}");
            // The closed-form response agrees with the recursion.
            let bp = BandPass::<1>::new(&cfg).expect("bpf");
            let (re, im) = bp.response(f, ts);
            assert!(((re * re + im * im).sqrt() / m - 1.0).abs() < 1e-3, "{f} Hz");
        }
    }
}

#[test]
fn band_pass_step_response_is_the_analytic_one() {
    // Step response of Eq. (9): ω_max/(ω_max - ω_min) (e^{-ω_min t} - e^{-ω_max t}).
    let cfg = BandPassConfig::stance(0.0025);
    let (wmin, wmax) = (2.0 * PI * cfg.f_min_hz, 2.0 * PI * cfg.f_max_hz);
    let mut bp = BandPass::<3>::new(&cfg).expect("bpf");
    bp.step(&[0.0; 3]);
    let a = |t: f64| wmax / (wmax - wmin) * ((-wmin * t).exp() - (-wmax * t).exp());
    // Within one sample of the analytic response: y_k lies between a(k T_s) and a((k+1) T_s).
    let mut worst: f64 = 0.0;
    for k in 0..4000 {
        let y = bp.step(&[1.0, -2.0, 0.5]);
        let (t0, t1) = (k as f64 * cfg.ts, (k + 1) as f64 * cfg.ts);
        let (lo, hi) = (a(t0).min(a(t1)), a(t0).max(a(t1)));
        for (i, s) in [1.0, -2.0, 0.5].iter().enumerate() {
            let v = y[i] / s;
            worst = worst.max((lo - v).max(v - hi).max(0.0));
        }
    }
    assert!(worst < 2e-3, "step response leaves the one-sample band by {worst}");
}

#[test]
fn low_pass_has_its_exact_step_response_and_filters_skip_nan() {
    let ts = 0.0025;
    let mut lp = LowPass::<2>::new(ts, 0.5).expect("lpf");
    let a = (-2.0 * PI * 0.5 * ts).exp();
    assert!((lp.coefficient() - a).abs() < 1e-15);
    lp.step(&[0.0, 0.0]);
    for k in 1..500 {
        let y = lp.step(&[1.0, 3.0]);
        let want = 1.0 - a.powi(k);
        assert!((y[0] - want).abs() < 1e-12 && (y[1] - 3.0 * want).abs() < 1e-12);
    }
    let before = lp.output();
    assert_eq!(lp.step(&[f64::NAN, 1.0]), before);
    assert_eq!(lp.skipped(), 1);
    let mut bp = BandPass::<1>::new(&BandPassConfig::stance(ts)).expect("bpf");
    bp.step(&[1.0]);
    bp.step(&[2.0]);
    let y = bp.output();
    assert_eq!(bp.step(&[f64::INFINITY]), y);
    assert_eq!(bp.skipped(), 1);
}

#[test]
fn bad_filter_configurations_are_refused() {
    let ts = 0.0025;
    let e = BandPass::<3>::new(&BandPassConfig { ts, f_min_hz: 3.0, f_max_hz: 0.4 }).expect_err("order");
    assert!(e.to_string().contains("ω_max") && e.to_string().contains("exceed"), "{e}");
    let e = BandPass::<3>::new(&BandPassConfig { ts, f_min_hz: 0.4, f_max_hz: 250.0 }).expect_err("nyquist");
    assert!(e.to_string().contains("Nyquist"), "{e}");
    assert!(BandPass::<3>::new(&BandPassConfig { ts, f_min_hz: 0.0, f_max_hz: 3.0 }).is_err());
    assert!(BandPass::<3>::new(&BandPassConfig { ts: 0.0, f_min_hz: 0.4, f_max_hz: 3.0 }).is_err());
    assert!(LowPass::<3>::new(ts, 300.0).is_err());
    assert!(LowPass::<3>::new(ts, f64::NAN).is_err());
}

/// Why not the bilinear transform: its frequency warping puts the band-pass of Eq. (9) 7.5 % off
/// the analytic magnitude at 0.3 × Nyquist (60 Hz at 400 Hz). Printed for the README's figure.
#[test]
fn the_bilinear_transform_would_miss_one_percent_at_0_3_nyquist() {
    let ts: f64 = 0.0025;
    let (fmin, fmax) = (0.4, 3.0);
    let bilinear = |f: f64| {
        // s = (2/T)(1 - z⁻¹)/(1 + z⁻¹) at z = e^{jωT} is j (2/T) tan(ωT/2): a pure imaginary.
        let w = 2.0 / ts * (PI * f * ts).tan();
        analytic_bpf(w / (2.0 * PI), fmin, fmax)
    };
    let mut errs = Vec::new();
    for f in [20.0, 30.0, 60.0] {
        let e = (bilinear(f) / analytic_bpf(f, fmin, fmax) - 1.0).abs();
        errs.push((f, e));
    }
    println!("bilinear transform magnitude error: {errs:?}");
    assert!(errs[2].1 > 0.05, "{errs:?}");
    assert!(errs[1].1 > 0.01, "{errs:?}");
}

#[test]
fn filter_states_never_become_subnormal() {
    // A constant input (a robot standing still with a perfect model) makes the band-pass output
    // and a low-pass of zero decay geometrically; without a guard they pass through subnormal
    // numbers (each operation on them ~100x slower) on their way to zero.
    let ts = 0.0025;
    let mut bp = BandPass::<2>::new(&BandPassConfig::stance(ts)).expect("bpf");
    let mut lp = LowPass::<1>::new(ts, 0.5).expect("lpf");
    bp.step(&[0.0, 1.0]);
    lp.step(&[1.0]);
    let mut zero_at = None;
    for k in 0..2_000_000 {
        let y = bp.step(&[5.0, -2.0]);
        let z = lp.step(&[0.0]);
        for v in y.iter().chain(&z) {
            assert!(!v.is_subnormal(), "tick {k}: subnormal state {v:e}");
        }
        if zero_at.is_none() && y == [0.0, 0.0] && z == [0.0] {
            zero_at = Some(k);
        }
    }
    // ... and they do reach exact zero (the decay is not stopped early: 1e-200 is where it stops).
    assert!(zero_at.is_some(), "states never reached zero");
}
