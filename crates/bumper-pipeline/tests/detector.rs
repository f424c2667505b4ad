//! Detectors on band-pass responses of synthetic pushes (independently computed crossings).

use bumper_pipeline::detect::{BandPass, BandPassConfig, ConventionalDetector, Edge, TimeSpanConfig, TimeSpanDetector};
use std::f64::consts::PI;

const TS: f64 = 0.0025;
const B: [f64; 3] = [1.8, 1.8, 1.8];

/// A human-like push on the y axis: raised-cosine rise, hold, release (N).
fn push(t: f64, t0: f64, mag: f64, rise: f64, hold: f64, release: f64) -> f64 {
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

fn filtered(signal: impl Fn(f64) -> [f64; 3], n: usize) -> Vec<[f64; 3]> {
    let mut bp = BandPass::<3>::new(&BandPassConfig::stance(TS)).expect("bpf");
    (0..n).map(|k| bp.step(&signal(k as f64 * TS))).collect()
}

fn edges(fs: &[[f64; 3]], mut step: impl FnMut(&[f64; 3]) -> Option<Edge>) -> Vec<(usize, Edge)> {
    fs.iter().enumerate().filter_map(|(k, f)| step(f).map(|e| (k, e))).collect()
}

#[test]
fn start_and_end_are_the_first_and_the_opposite_crossings() {
    let fs = filtered(|t| [0.0, push(t, 4.0, 20.0, 0.3, 2.0, 0.3), 0.0], 4000);
    let warm = 1000;
    // Independent crossings: first |F'_y| > b after the warm-up, then the opposite sign.
    let ks = (warm..fs.len()).find(|&k| fs[k][1].abs() > B[1]).expect("first peak");
    let sign = fs[ks][1].signum();
    let ke = (ks..fs.len()).find(|&k| sign * fs[k][1] < -B[1]).expect("second peak");
    let mut d = TimeSpanDetector::new(&TimeSpanConfig::thesis(TS)).expect("det");
    let e = edges(&fs, |f| d.step(f, &B).edge);
    assert_eq!(e, vec![(ks, Edge::Start), (ke, Edge::End)], "crossings at {ks}, {ke}");
    // The detected span covers the push (4.0 .. 6.6 s) within the band-pass's delays.
    let (t_start, t_end) = (ks as f64 * TS, ke as f64 * TS);
    assert!((4.0..4.5).contains(&t_start) && (6.3..7.2).contains(&t_end), "{t_start} .. {t_end}");
}

#[test]
fn rippling_after_a_short_hard_push_is_one_collision() {
    // A 0.5 s push followed by the arm shaking: a decaying 2 Hz oscillation.
    let ripple =
        |t: f64| if t > 5.5 { 8.0 * (-(t - 5.5) / 1.5).exp() * (2.0 * PI * 2.0 * (t - 5.5)).sin() } else { 0.0 };
    let fs = filtered(|t| [0.0, push(t, 5.0, 40.0, 0.15, 0.2, 0.15) + ripple(t), 0.0], 4400);
    let mut conv = ConventionalDetector::new(TS, 1000.0 * TS).expect("conv");
    let conv_starts = edges(&fs, |f| conv.step(f, &B).edge).iter().filter(|(_, e)| *e == Edge::Start).count();
    let mut d = TimeSpanDetector::new(&TimeSpanConfig::thesis(TS)).expect("det");
    let ts_starts = edges(&fs, |f| d.step(f, &B).edge).iter().filter(|(_, e)| *e == Edge::Start).count();
    assert!(conv_starts >= 3, "the conventional detector should see the rippling as several collisions: {conv_starts}");
    assert_eq!(ts_starts, 1, "time-span detector: one collision");
}

#[test]
fn a_missing_second_peak_ends_the_collision_after_t_no2peaks() {
    // A slow release (5 s) gives no second peak beyond -b.
    let fs = filtered(|t| [0.0, 0.0, -push(t, 4.0, 12.0, 0.3, 1.0, 5.0)], 8000);
    let mut d = TimeSpanDetector::new(&TimeSpanConfig::thesis(TS)).expect("det");
    let e = edges(&fs, |f| d.step(f, &B).edge);
    assert_eq!(e.len(), 2, "{e:?}");
    let (ks, ke) = (e[0].0, e[1].0);
    assert!(fs[ks][2] < -B[2], "starts on the negative crossing");
    assert!(fs[ks..ke].iter().all(|f| f[2] < B[2]), "no opposite crossing inside");
    // The end is T_no2peaks after the last tick outside the thresholds.
    let last_out = (ks..ke).rev().find(|&k| fs[k].iter().zip(&B).any(|(x, b)| x.abs() > *b)).expect("outside");
    let want = last_out + (2.5 / TS).round() as usize + 1;
    assert!(ke.abs_diff(want) <= 1, "end at {ke}, expected {want}");
}

#[test]
fn nothing_is_detected_during_the_warm_up_and_bad_configs_are_refused() {
    let fs = filtered(|t| [push(t, 0.5, 30.0, 0.2, 0.5, 0.2), 0.0, 0.0], 900);
    let mut d = TimeSpanDetector::new(&TimeSpanConfig::thesis(TS)).expect("det");
    assert!(edges(&fs, |f| d.step(f, &B).edge).is_empty());
    assert!(TimeSpanDetector::new(&TimeSpanConfig { t_rippling: -1.0, ..TimeSpanConfig::thesis(TS) }).is_err());
    assert!(TimeSpanDetector::new(&TimeSpanConfig { ts: 0.0, ..TimeSpanConfig::thesis(TS) }).is_err());
    assert!(ConventionalDetector::new(TS, f64::NAN).is_err());
    let mut d = TimeSpanDetector::new(&TimeSpanConfig { warmup: 0.0, ..TimeSpanConfig::thesis(TS) }).expect("det");
    let r = d.step(&[f64::NAN, 0.0, 0.0], &B);
    assert!(!r.collision && r.epsilon == 0.0);
}
