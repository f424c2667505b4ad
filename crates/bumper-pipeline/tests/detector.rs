//! Detectors on band-pass responses of synthetic pushes (independently computed crossings).

use bumper_pipeline::detect::{BandPass, BandPassConfig, ConventionalDetector, Edge, TimeSpanConfig, TimeSpanDetector};
use std::f64::consts::PI;

mod common;

use common::push;

const TS: f64 = 0.0025;
const B: [f64; 3] = [1.8, 1.8, 1.8];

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

/// `no2peaks_on_axis`: a collision started on x whose second peak never comes, while y grazes
/// its threshold for 10 ms every second until 9 s. The thesis's rule (all three axes inside for
/// T_no2peaks) keeps it open as long as y grazes; on its own axis it ends T_no2peaks after x
/// fell back inside. Both end at a second peak alike.
#[test]
fn no2peaks_on_the_collisions_own_axis_ignores_the_other_axes() {
    let n = (12.0 / TS) as usize;
    // x: a step into the collision at 1 s, back inside from 1.5 s, never the opposite sign.
    // y: 2.0 N (above 1.8) for 4 ticks at each whole second from 2 s to 9 s, else 0.
    let fs: Vec<[f64; 3]> = (0..n)
        .map(|k| {
            let t = k as f64 * TS;
            let x = if (1.0..1.5).contains(&t) { 5.0 } else { 0.0 };
            let y = if (2.0..10.0).contains(&t) && k % 400 < 4 { 2.0 } else { 0.0 };
            [x, y, 0.0]
        })
        .collect();
    let run = |on_axis: bool| {
        let cfg = TimeSpanConfig { warmup: 0.0, no2peaks_on_axis: on_axis, ..TimeSpanConfig::thesis(TS) };
        let mut d = TimeSpanDetector::new(&cfg).expect("det");
        edges(&fs, |f| d.step(f, &B).edge)
    };
    let tick = |t: f64| (t / TS).round() as usize;
    // The detector starts in phase 2: the first start needs T_rippling inside first (it is).
    let thesis = run(false);
    let own = run(true);
    assert_eq!(thesis[0], (tick(1.0), Edge::Start), "{thesis:?}");
    assert_eq!(own[0], thesis[0]);
    // Thesis: the last graze on y at 9.0 s, then 2.5 s with all three inside: 11.5 s.
    assert_eq!(thesis.len(), 2, "{thesis:?}");
    assert!(thesis[1].0.abs_diff(tick(11.5)) <= 6 && thesis[1].1 == Edge::End, "{thesis:?}");
    // Own axis: x inside from 1.5 s, the end 2.5 s later (one tick past T_no2peaks). (The
    // grazes on y then start collisions of their own, which is what a graze is from phase 0.)
    assert_eq!(own[1].1, Edge::End, "{own:?}");
    assert!(own[1].0.abs_diff(tick(4.0)) <= 2, "{own:?}");
    // A second peak ends both at the same tick.
    let fs2: Vec<[f64; 3]> = (0..n)
        .map(|k| {
            if (1.0..1.5).contains(&(k as f64 * TS)) {
                [5.0, 0.0, 0.0]
            } else if (1.5..1.6).contains(&(k as f64 * TS)) {
                [-5.0, 0.0, 0.0]
            } else {
                [0.0; 3]
            }
        })
        .collect();
    let ends: Vec<Vec<(usize, Edge)>> = [false, true]
        .iter()
        .map(|&on_axis| {
            let cfg = TimeSpanConfig { warmup: 0.0, no2peaks_on_axis: on_axis, ..TimeSpanConfig::thesis(TS) };
            let mut d = TimeSpanDetector::new(&cfg).expect("det");
            edges(&fs2, |f| d.step(f, &B).edge)
        })
        .collect();
    assert_eq!(ends[0], ends[1]);
    assert_eq!(ends[0][1], (tick(1.5), Edge::End), "{:?}", ends[0]);
}

mod event_stage {
    //! Steps 2–4 composed ([`EventStage`]): the threshold kinds settle to their analytic values
    //! (Eq. (15), Eq. (16)), the trotting set stays constant, events carry the push.
    use super::{PI, TS, push};
    use bumper_pipeline::detect::{SigmaThresholdConfig, VelocityThresholdConfig};
    use bumper_pipeline::pipeline::{DetectorChoice, EventStage, Mode, PipelineConfig, ThresholdChoice};

    use super::common;

    #[test]
    fn velocity_threshold_settles_to_eq_15() {
        let model = common::anymal();
        let mut cfg = PipelineConfig::anymal_kinova(&model, TS).expect("cfg");
        let dofs: Vec<usize> = (6..24).collect();
        let gains: Vec<[f64; 3]> = dofs.iter().map(|&k| if k >= 18 { [5.0, 5.0, 20.0] } else { [2.0; 3] }).collect();
        cfg.threshold = ThresholdChoice::Velocity {
            cfg: VelocityThresholdConfig {
                ts: TS,
                b_stat: [2.0, 1.1, 3.0],
                gains,
                qdot_max: vec![0.5; 18],
                lowpass_hz: 3.0,
            },
            dofs,
        };
        let mut ev = EventStage::new(&cfg, &model).expect("stage");
        let mut vdes = vec![0.0; model.nv];
        vdes[20] = -0.25; // half of q̇_max on one arm joint
        vdes[7] = 0.5; // q̇_max on one leg joint
        let tau = vec![0.0; model.nv];
        for k in 0..2000 {
            ev.step(k as f64 * TS, Mode::ArmMotion, &[[0.0; 3]; 2], &tau, &vdes);
        }
        let b = ev.outputs()[0].threshold;
        // b = b_stat + Σ k_i |q̇_i| / q̇_max,i = b_stat + 5 * 0.5 + 2 * 1.
        let want = [2.0 + 2.5 + 2.0, 1.1 + 2.5 + 2.0, 3.0 + 10.0 + 2.0];
        for j in 0..3 {
            assert!((b[j] - want[j]).abs() < 1e-9, "{b:?} vs {want:?}");
        }
        // Trotting keeps the constant trotting set.
        ev.step(5.0, Mode::Trot, &[[0.0; 3]; 2], &tau, &vdes);
        assert_eq!(ev.outputs()[0].threshold, cfg.thresholds.trot);
    }

    #[test]
    fn sigma_threshold_settles_to_eq_16() {
        let model = common::anymal();
        let mut cfg = PipelineConfig::anymal_kinova(&model, TS).expect("cfg");
        let s = SigmaThresholdConfig {
            ts: TS,
            b_stat: [1.0, 0.7, 3.0],
            c: [45.0, 35.0, 20.0],
            sigma_max: [22.3234, 24.7723, 17.0872],
            f_sigma: [3.0, 3.0, 4.0],
            window: 400,
            lowpass_hz: 3.0,
        };
        cfg.threshold = ThresholdChoice::Sigma(s);
        let mut ev = EventStage::new(&cfg, &model).expect("stage");
        let tau = vec![0.0; model.nv];
        // x: sinusoid of amplitude 2 N at 10 Hz (an integer number of periods per 1 s window):
        // σ = 2/√2; y: constant (σ = 0); z: amplitude 20 N (σ large, capped by F_σ).
        for k in 0..4000 {
            let t = k as f64 * TS;
            let w = (2.0 * PI * 10.0 * t).sin();
            ev.step(t, Mode::Stance, &[[2.0 * w, 5.0, 20.0 * w]; 2], &tau, &[]);
        }
        let b = ev.outputs()[0].threshold;
        let sx = 2.0 / 2f64.sqrt();
        let want = [1.0 + 45.0 * sx / 22.3234, 0.7, 3.0 + 4.0];
        for j in 0..3 {
            assert!((b[j] - want[j]).abs() < 0.02 * want[j], "component {j}: {b:?} vs {want:?}");
        }
    }

    #[test]
    fn a_push_is_one_event_for_the_time_span_detector_and_two_for_the_conventional() {
        let model = common::anymal();
        for kind in [DetectorChoice::TimeSpan, DetectorChoice::Conventional] {
            let mut cfg = PipelineConfig::anymal_kinova(&model, TS).expect("cfg");
            cfg.detector_kind = kind;
            cfg.detector.warmup = 0.5;
            let mut ev = EventStage::new(&cfg, &model).expect("stage");
            let tau = vec![0.0; model.nv];
            let (mut starts, mut ends, mut peak, mut k_start) = (0, 0, 0.0f64, 0);
            for k in 0..4000 {
                let t = k as f64 * TS;
                let f = push(t, 3.0, 30.0, 0.2, 0.6, 0.2);
                let on = ev.step(t, Mode::Stance, &[[0.0, f, 0.0], [0.0; 3]], &tau, &[]);
                if on {
                    peak = peak.max(ev.outputs()[0].identification.magnitude);
                }
                if ev.outputs()[0].detection.edge == Some(bumper_pipeline::detect::Edge::Start) {
                    starts += 1;
                    k_start = k;
                }
                ends += usize::from(ev.outputs()[0].detection.edge == Some(bumper_pipeline::detect::Edge::End));
            }
            // The conventional detector fires again on the band-pass response's second (opposite)
            // peak — the double detection that motivates Paper 2's time-span detector.
            let want = if kind == DetectorChoice::TimeSpan { (1, 1) } else { (2, 2) };
            assert_eq!((starts, ends), want, "{kind:?}");
            if kind == DetectorChoice::Conventional {
                continue;
            }
            // F_dis is frozen at the tick before the detection: the low-pass of Eq. (6) as a
            // convolution, Σ (1 - a) a^(n-k) F(k); the peak of F_c is 30 N minus it.
            let a = (-2.0 * PI * 0.5 * TS).exp();
            let f_dis: f64 = (0..k_start)
                .map(|k| (1.0 - a) * a.powi(k_start - 1 - k) * push(k as f64 * TS, 3.0, 30.0, 0.2, 0.6, 0.2))
                .sum();
            assert!(f_dis > 0.01, "the push had started before the detection");
            assert!((peak - (30.0 - f_dis)).abs() < 1e-9, "{kind:?}: peak {peak}, F_dis {f_dis}");
        }
    }

    #[test]
    fn the_raw_peak_is_low_passed_like_f_c_and_the_thesis_baseline_peak_is_not() {
        // A 30 N push with a 3 N ripple at 150 Hz on it (the observer's velocity noise).
        let model = common::anymal();
        let force = |t: f64| push(t, 3.0, 30.0, 0.2, 0.6, 0.2) + 3.0 * (2.0 * PI * 150.0 * t).sin();
        let mut peaks = Vec::new();
        for lowpass_hz in [0.0, 10.0] {
            let mut cfg = PipelineConfig::anymal_kinova(&model, TS).expect("cfg");
            cfg.detector.warmup = 0.5;
            cfg.identification_force_lowpass_hz = lowpass_hz;
            let mut ev = EventStage::new(&cfg, &model).expect("stage");
            let tau = vec![0.0; model.nv];
            let (mut max_in, mut event) = (0.0f64, None);
            for k in 0..4000 {
                let t = k as f64 * TS;
                let f = [0.0, force(t), 0.0];
                // The same force on both hypotheses: whichever body is isolated reads it.
                if ev.step(t, Mode::Stance, &[f, f], &tau, &[]) {
                    max_in = max_in.max(f[1].abs());
                }
                event = event.or(ev.take_event());
            }
            let e = event.expect("the push is detected");
            // The thesis's baseline: the largest |F_ext| over the collision's ticks, as given.
            assert_eq!(e.peak_observer, max_in, "low-pass {lowpass_hz} Hz");
            peaks.push(e);
        }
        // Off (the thesis): raw and baseline are one peak.
        assert_eq!(peaks[0].peak_raw, peaks[0].peak_observer);
        // At 10 Hz the ripple is cut to 3 N / |1 + j 150/10| ≈ 0.2 N in the raw peak only.
        assert!(peaks[1].peak_observer > 32.5, "{}", peaks[1].peak_observer);
        assert!((peaks[1].peak_raw - 30.0).abs() < 0.5, "{}", peaks[1].peak_raw);
    }

    /// Starts and ends of the event stage (first hypothesis) and the releases it absorbed, for a
    /// force on y and a release window (s).
    fn starts_ends(force: impl Fn(f64) -> f64, window: f64, mode: Mode) -> (usize, usize, u64) {
        let model = common::anymal();
        let mut cfg = PipelineConfig::anymal_kinova(&model, TS).expect("cfg");
        cfg.detector.warmup = 0.5;
        cfg.detector.release_window = window;
        let mut ev = EventStage::new(&cfg, &model).expect("stage");
        let tau = vec![0.0; model.nv];
        let (mut starts, mut ends) = (0, 0);
        for k in 0..6000 {
            let t = k as f64 * TS;
            ev.step(t, mode, &[[0.0, force(t), 0.0], [0.0; 3]], &tau, &[]);
            let edge = ev.outputs()[0].detection.edge;
            starts += usize::from(edge == Some(bumper_pipeline::detect::Edge::Start));
            ends += usize::from(edge == Some(bumper_pipeline::detect::Edge::End));
        }
        (starts, ends, ev.releases())
    }

    #[test]
    fn release_window_takes_a_held_pushs_release_for_its_second_peak_not_for_a_new_collision() {
        // A 20 N push held 3.5 s: its band-passed force decays inside the thresholds, so the
        // thesis's detector ends the collision after T_no2peaks while the push still holds, and
        // the release (the opposite swing, ~0.7 s later) starts a second collision.
        let held = |t: f64| push(t, 3.0, 20.0, 0.2, 3.5, 0.2);
        assert_eq!(starts_ends(held, 0.0, Mode::Stance), (2, 2, 0), "thesis detector");
        // With the window the release is that collision's owed second peak.
        assert_eq!(starts_ends(held, 2.5, Mode::Stance), (1, 1, 1), "release window");
        // The rule is off while trotting.
        assert_eq!(starts_ends(held, 2.5, Mode::Trot).2, 0, "trot");
        // A new push the opposite way within the window, after the first one was released
        // (the force moves away from its level before the last push): a collision.
        let two = |t: f64| push(t, 3.0, 20.0, 0.2, 0.6, 0.2) - push(t, 5.8, 20.0, 0.2, 0.6, 0.2);
        assert_eq!(starts_ends(two, 0.0, Mode::Stance), (2, 2, 0), "two pushes, thesis detector");
        assert_eq!(starts_ends(two, 2.5, Mode::Stance), (2, 2, 0), "two pushes, release window");
    }
}

/// The release guard: a long push whose force dips mid-hold makes the band-passed force cross
/// the opposite threshold while the push still holds; the thesis's detector ends the collision
/// there, the guarded one at the release.
#[test]
fn the_release_guard_keeps_a_varying_push_as_one_collision_until_it_is_released() {
    use bumper_pipeline::pipeline::{EventStage, Mode, PipelineConfig};
    let model = common::anymal();
    // 60 N push from 3 s, held to 7 s with a 25 N dip around 5 s, released by 7.3 s.
    let force = |t: f64| {
        let p = push(t, 3.0, 60.0, 0.3, 4.0, 0.3);
        let dip = if (4.6..5.4).contains(&t) { 25.0 * (PI * (t - 4.6) / 0.8).sin() } else { 0.0 };
        (p - dip).max(0.0)
    };
    let mut ends = Vec::new();
    for release in [0.0, 0.3] {
        let mut cfg = PipelineConfig::anymal_kinova(&model, TS).expect("cfg");
        cfg.detector.warmup = 0.5;
        cfg.detector.release_fraction = release;
        let mut ev = EventStage::new(&cfg, &model).expect("stage");
        let tau = vec![0.0; model.nv];
        let mut first_end = None;
        for k in 0..4400 {
            let t = k as f64 * TS;
            ev.step(t, Mode::Stance, &[[0.0, force(t), 0.0], [0.0; 3]], &tau, &[]);
            if ev.outputs()[0].detection.edge == Some(Edge::End) && first_end.is_none() {
                first_end = Some(t);
            }
        }
        ends.push(first_end.expect("an end"));
    }
    assert!(ends[0] < 5.5, "the thesis's detector ends at the dip: {}", ends[0]);
    assert!(ends[1] > 7.0 && ends[1] < 7.6, "the guarded one at the release: {}", ends[1]);
}

/// Lost ticks (`TimeSpanDetector::skip`): in a collision they count in `T_no2peaks` — the slow
/// release of `a_missing_second_peak_ends_the_collision_after_t_no2peaks` with 0.5 s lost after
/// the force fell back inside ends at the same tick as without the hole (stepping it with the
/// hole but without `skip` would end it 0.5 s later) — and they do not count in `T_rippling`:
/// after a second peak, 10 quiet ticks and a 0.8 s hole, the detector re-arms only after
/// `T_rippling` of ticks it has seen inside.
#[test]
fn a_hole_counts_in_t_no2peaks_but_not_in_t_rippling() {
    let fs = filtered(|t| [0.0, 0.0, -push(t, 4.0, 12.0, 0.3, 1.0, 5.0)], 8000);
    let mut whole = TimeSpanDetector::new(&TimeSpanConfig::thesis(TS)).expect("det");
    let e = edges(&fs, |f| whole.step(f, &B).edge);
    let (ks, ke) = (e[0].0, e[1].0);
    let last_out = (ks..ke).rev().find(|&k| fs[k].iter().zip(&B).any(|(x, b)| x.abs() > *b)).expect("outside");
    let hole = last_out + 200..last_out + 400;
    let run = |skip: bool| {
        let mut d = TimeSpanDetector::new(&TimeSpanConfig::thesis(TS)).expect("det");
        let mut got = Vec::new();
        for (k, f) in fs.iter().enumerate() {
            if hole.contains(&k) {
                continue;
            }
            if skip && k == hole.end {
                d.skip(hole.len() as u64);
            }
            if let Some(edge) = d.step(f, &B).edge {
                got.push((k, edge));
            }
        }
        got
    };
    assert_eq!(run(true), e, "ends as without the hole");
    assert_eq!(run(false)[1].0, ke + hole.len(), "without skip the hole lengthens the collision");

    // T_rippling: a push with its second peak, then nothing; 0.8 s lost right after the end.
    let fs = filtered(|t| [0.0, push(t, 4.0, 20.0, 0.3, 2.0, 0.3), 0.0], 6000);
    let mut d = TimeSpanDetector::new(&TimeSpanConfig::thesis(TS)).expect("det");
    let end = fs.iter().position(|f| d.step(f, &B).edge == Some(Edge::End)).expect("second peak");
    assert_eq!(d.phase(), 2);
    let (rippling, seen) = ((0.6 / TS).round() as usize, 10);
    let zero = [0.0; 3];
    for _ in 0..seen {
        d.step(&zero, &B);
    }
    d.skip((0.8 / TS) as u64);
    for k in seen..rippling {
        assert_eq!(d.step(&zero, &B).phase, 2, "{k} observed quiet ticks (end at {end}, then the hole)");
    }
    assert_eq!(d.step(&zero, &B).phase, 0, "re-armed after T_rippling of observed quiet");
}
