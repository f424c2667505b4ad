//! The metrics on hand-built cases whose values are worked out by hand, and the statistics
//! against direct formulas.

use bumper_dynamics::{Model, RootJoint};
use bumper_eval::runner::{DetectedEvent, LogResult};
use bumper_eval::stats::{Summary, Welford, quantile};
use bumper_eval::{BodyMap, evaluate};
use bumper_io::GtCollision;
use bumper_pipeline::PipelineConfig;
use bumper_pipeline::pipeline::CollisionEvent;

fn anymal() -> Model {
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Floating).expect("model")
}

fn gt(start: f64, end: f64, peak: f64, link: &str, label: &str) -> GtCollision {
    GtCollision { start, end, peak, link: link.into(), label: label.into() }
}

fn ev(start: f64, end: f64, peak: f64, raw: f64, body: &str, gt_at_start: f64) -> DetectedEvent {
    DetectedEvent {
        // The thesis's baseline (unfiltered) peak 4 N above the raw (low-passed) one.
        event: CollisionEvent {
            start,
            end,
            body: 0,
            peak_force: peak,
            direction: [1.0, 0.0, 0.0],
            peak_raw: raw,
            peak_observer: raw + 4.0,
        },
        body: body.into(),
        gt_force_at_start: gt_at_start,
    }
}

fn log(file: &str, events: Vec<DetectedEvent>, gts: Vec<GtCollision>) -> LogResult {
    LogResult {
        file: file.into(),
        events,
        ground_truth: Some(gts),
        bodies: vec!["arm".into(), "base".into()],
        ticks: 1000,
        skipped: 0,
        gaps: 0,
        rank_deficient: 0,
        stats: Default::default(),
        noise: Default::default(),
        quiet_ticks: 0,
        quiet_alarm_ticks: 0,
        step_ns: 5_000_000,
        trace: None,
        feet_without_contact: Vec::new(),
    }
}

#[test]
fn matching_and_metrics_by_hand() {
    let model = anymal();
    let cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    let bodies = BodyMap::new(&model, &cfg.isolation);
    // The chain rule's body groups: a forearm link is on the arm, the base and a foot are base.
    assert_eq!(bodies.group_of("j2s6s200_link_3"), Some("arm"));
    assert_eq!(bodies.group_of("base"), Some("base"));
    assert_eq!(bodies.group_of("LF_FOOT"), Some("base"));
    assert_eq!(bodies.group_of("no_such_link"), None);
    let mut a = log(
        "stance__r00.csv.gz",
        vec![
            // Collision 1 (2.0-3.0 s, 40 N on the forearm): detected 100 ms late, ends 0.2 s early,
            // identified 36 N (10 %), raw 30 N (25 %), gt had risen to 10 N (25 %); on the arm.
            ev(2.1, 2.8, 36.0, 30.0, "arm", 10.0),
            // Collision 2 (5.0-7.0 s, 50 N on the base) split in two events, isolated to the arm:
            // delay 200 ms, span 5.2..7.5 = 2.3 s vs 2 s (15 %), peak max(45, 55) = 55 N (10 %).
            ev(5.2, 6.0, 45.0, 60.0, "arm", 20.0),
            ev(6.1, 7.5, 55.0, 40.0, "base", 5.0),
            // A false positive.
            ev(9.0, 9.5, 12.0, 12.0, "base", 0.0),
        ],
        vec![gt(2.0, 3.0, 40.0, "j2s6s200_link_3", "stance/r00-c0"), gt(5.0, 7.0, 50.0, "base", "stance/r00-c1")],
    );
    // Another scenario with one missed collision and nothing detected.
    let mut b = log("trot__r00.csv.gz", vec![], vec![gt(1.0, 2.0, 80.0, "base", "trot/r00-c0")]);
    // Carried: one event from 1.2 to 4.5 s overlaps collisions at 1.0-2.0 s and 3.0-4.0 s; the
    // second counts as detected (by overlap, delay -1.8 s) but not at its onset. A third
    // collision (6.0-7.0 s) gets an event of its own that starts with it (delay 0: not carried).
    let c = evaluate(
        &[log(
            "arm__r00.csv.gz",
            vec![ev(1.2, 4.5, 30.0, 30.0, "base", 5.0), ev(6.0, 6.5, 30.0, 30.0, "base", 1.0)],
            vec![
                gt(1.0, 2.0, 30.0, "base", "arm/r00-c0"),
                gt(3.0, 4.0, 30.0, "base", "arm/r00-c1"),
                gt(6.0, 7.0, 30.0, "base", "arm/r00-c2"),
            ],
        )],
        &bodies,
    );
    let carried: Vec<bool> = c.collisions.iter().map(|r| r.carried).collect();
    assert_eq!(carried, [false, true, false]);
    assert!(c.collisions.iter().all(|r| r.detected));
    assert!((c.collisions[1].delay_ms.expect("delay") + 1800.0).abs() < 1e-9);
    assert_eq!((c.overall.detected, c.overall.carried), (3, 1));
    assert_eq!(c.overall.success_rate, Some(1.0));
    assert_eq!(c.overall.onset_success_rate, Some(2.0 / 3.0));
    // False-alarm time: 100 of 400 collision-free ticks flagged in one log, none of 200 in the other.
    (a.quiet_ticks, a.quiet_alarm_ticks, b.quiet_ticks, b.quiet_alarm_ticks) = (400, 100, 200, 0);
    let e = evaluate(&[a, b], &bodies);
    assert_eq!(e.scenarios["stance"].false_alarm_time, Some(0.25));
    assert_eq!(e.scenarios["trot"].false_alarm_time, Some(0.0));
    assert_eq!(e.overall.false_alarm_time, Some(100.0 / 600.0));
    let s = &e.scenarios["stance"];
    assert_eq!((s.collisions, s.detected, s.false_positives, s.false_negatives), (2, 2, 1, 0));
    assert_eq!(s.success_rate, Some(1.0));
    assert_eq!((s.carried, s.onset_success_rate), (0, Some(1.0)));
    assert_eq!(s.precision, Some(2.0 / 3.0));
    assert_eq!(s.precision_tp, Some(3.0 / 4.0));
    let close = |x: Option<f64>, y: f64| assert!((x.expect("value") - y).abs() < 1e-9, "{x:?} vs {y}");
    close(s.delay_ms.median, 150.0);
    close(s.delay_ms.mean, 150.0);
    close(s.delay_ms.p90, 190.0);
    close(s.force_error_pct.median, 10.0);
    close(s.raw_force_error_pct.mean, (25.0 + 20.0) / 2.0);
    // Observer peaks 34 N (15 %) and max(64, 44) = 64 N (28 %).
    close(s.observer_force_error_pct.mean, (15.0 + 28.0) / 2.0);
    close(s.time_span_error_pct.mean, (30.0 + 15.0) / 2.0);
    close(s.force_rise_pct.mean, (25.0 + 40.0) / 2.0);
    close(s.isolation_accuracy, 0.5);
    close(s.isolation_accuracy_default, 0.5);
    close(s.cpu_us_per_tick, 5.0);
    let t = &e.scenarios["trot"];
    assert_eq!((t.collisions, t.detected, t.false_negatives), (1, 0, 1));
    assert_eq!(t.success_rate, Some(0.0));
    assert_eq!(t.delay_ms.median, None);
    let o = &e.overall;
    assert_eq!((o.collisions, o.detected, o.false_positives), (3, 2, 1));
    close(o.success_rate, 2.0 / 3.0);
    close(o.precision, 3.0 / 4.0);
    assert_eq!(e.false_positives.len(), 1);
    assert_eq!(e.collisions.iter().filter(|c| !c.detected).count(), 1);
    // The JSON has the documented shape.
    let j = serde_json::to_value(&e).expect("json");
    assert!(j["overall"]["delay_ms"]["p90"].is_f64() && j["scenarios"]["trot"]["delay_ms"]["median"].is_null());
}

#[test]
fn welford_and_quantiles_match_direct_formulas() {
    let xs: Vec<f64> = (0..10_000).map(|k| 1e3 + ((k * 7919) % 1000) as f64 * 0.01).collect();
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (xs.len() - 1) as f64;
    let (mut a, mut b) = (Welford::default(), Welford::default());
    for (k, x) in xs.iter().enumerate() {
        if k % 3 == 0 { a.push(*x) } else { b.push(*x) }
    }
    a.merge(&b);
    assert!((a.std() - var.sqrt()).abs() < 1e-9 * var.sqrt());
    assert!((a.mean() - mean).abs() < 1e-9);
    // NumPy's linear quantiles of [1, 2, 3, 4]: median 2.5, p90 3.7.
    let v = [1.0, 2.0, 3.0, 4.0];
    assert_eq!(quantile(&v, 0.5), Some(2.5));
    assert!((quantile(&v, 0.9).expect("q") - 3.7).abs() < 1e-12);
    let s = Summary::of(&[4.0, f64::NAN, 1.0, 3.0, 2.0]);
    assert_eq!((s.median, s.mean), (Some(2.5), Some(2.5)));
    assert_eq!(Summary::of(&[]).median, None);
}

#[test]
fn tuning_picks_the_largest_quiet_force_times_the_margin_and_separates_arm_from_base() {
    use bumper_eval::tune::{TuneOptions, TuneStats, choose};
    let mut a = TuneStats::default();
    a.quiet_max[0] = [1.0, 2.0, 3.0];
    a.quiet_ticks[0] = 1000;
    a.quiet_max[2] = [10.0, 10.0, 10.0];
    a.quiet_ticks[2] = 10; // too few trotting ticks: kept
    // Base pushes move joint 0 up to 2 N m and joint 1 up to 0.1; arm pushes move joint 1 by 1 N m.
    a.iso_peaks =
        vec![(true, vec![2.0, 0.1]), (true, vec![1.5, 0.05]), (false, vec![0.5, 1.0]), (false, vec![0.3, 0.8])];
    a.iso_default_max = vec![2.0, 0.1];
    a.default_collisions = 2;
    let mut b = TuneStats::default();
    b.quiet_max[0] = [1.5, 1.0, 2.0];
    b.quiet_ticks[0] = 500;
    let opts = TuneOptions { margin: 1.25, ..Default::default() };
    let t = choose(&[a, b], &opts, &[0.2, 0.2], None);
    assert_eq!(t.thresholds[0], Some([1.5 * 1.25, 2.0 * 1.25, 3.0 * 1.25]));
    assert_eq!(t.thresholds[1], None);
    assert_eq!(t.thresholds[2], None);
    // Start: 0.2 / 0.2 puts everything on the arm (50 % balanced); tuned: joint 0 never decides
    // (base pushes reach it), joint 1's threshold sits between 0.1 and 0.8.
    let iso = t.isolation.expect("tuned");
    assert!(iso[1] > 0.1 && iso[1] < 0.8, "{iso:?}");
    assert!(iso[0] >= 2.0, "{iso:?}");
    assert_eq!(t.isolation_accuracy, (0.5, 1.0));
}

/// With the arm split into groups, isolation accuracy counts the group; the default-group
/// accuracy only base vs the rest (an upper-arm push put on the forearm is right there).
#[test]
fn default_group_accuracy_ignores_the_split_of_the_arm() {
    use bumper_pipeline::isolate::BodyGroup;
    let model = anymal();
    let mut cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    let arm = bumper_pipeline::defaults::anymal_arm_joints();
    cfg.isolation.groups = vec![
        BodyGroup { name: "upperarm".into(), joints: arm[..2].to_vec() },
        BodyGroup { name: "forearm".into(), joints: arm[2..].to_vec() },
    ];
    let bodies = BodyMap::new(&model, &cfg.isolation);
    assert_eq!(bodies.group_of("j2s6s200_link_2"), Some("upperarm"));
    let a = log(
        "stance__r00.csv.gz",
        vec![ev(2.1, 2.8, 36.0, 30.0, "forearm", 10.0), ev(5.1, 5.8, 36.0, 30.0, "base", 10.0)],
        vec![gt(2.0, 3.0, 40.0, "j2s6s200_link_2", "stance/r00-c0"), gt(5.0, 6.0, 40.0, "base", "stance/r00-c1")],
    );
    let e = evaluate(&[a], &bodies);
    assert_eq!(e.overall.isolation_accuracy, Some(0.5));
    assert_eq!(e.overall.isolation_accuracy_default, Some(1.0));
}

/// The static offset: per log |mean force between collisions|, the median over logs.
#[test]
fn static_offset_is_the_median_over_logs_of_the_mean_force() {
    let model = anymal();
    let cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    let bodies = BodyMap::new(&model, &cfg.isolation);
    let mut logs = Vec::new();
    for (i, mean) in [[3.0, 4.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -2.0]].iter().enumerate() {
        let mut l = log(&format!("s__r0{i}.csv.gz"), vec![], vec![gt(1.0, 2.0, 10.0, "base", "s/c0")]);
        for k in 0..100 {
            let wobble = if k % 2 == 0 { 0.5 } else { -0.5 };
            for (w, m) in l.noise.iter_mut().zip(mean) {
                w.push(m + wobble);
            }
        }
        logs.push(l);
    }
    // Offsets 5, 1 and 2 N: median 2 N.
    let e = evaluate(&logs, &bodies);
    assert!((e.overall.offset_n.expect("offset") - 2.0).abs() < 1e-12, "{:?}", e.overall.offset_n);
    // A log without collision-free ticks has no offset.
    let e = evaluate(&[log("s__r09.csv.gz", vec![], vec![gt(1.0, 2.0, 10.0, "base", "s/c0")])], &bodies);
    assert_eq!(e.overall.offset_n, None);
}

/// The chain rule's thresholds (`isolation.method = "residual_chain"`): each joint just above the
/// largest peak of the tuning collisions on the groups it rules out, so that none of them is
/// ruled out; joints that rule out no group with a collision keep theirs.
#[test]
fn chain_rule_tuning_rules_out_no_tuning_collision() {
    use bumper_eval::tune::{TuneOptions, TuneStats, choose};
    // Groups: 0 upper arm (joint 0), 1 rest of the arm (joints 1, 2), 2 base. Joints 1 and 2
    // rule out the upper arm.
    let rules_out = [0u64, 0b001, 0b001];
    let a = TuneStats {
        iso_peaks: vec![
            (false, vec![3.0, 0.20, 0.05]), // upper arm
            (false, vec![2.0, 0.30, 0.02]), // upper arm
            (false, vec![4.0, 1.50, 0.40]), // rest of the arm
            (true, vec![0.5, 0.60, 0.10]),  // base
        ],
        iso_groups: vec![0, 0, 1, 2],
        default_collisions: 1,
        ..Default::default()
    };
    let opts = TuneOptions { margin: 1.25, ..Default::default() };
    let t = choose(&[a], &opts, &[1.0, 0.1, 0.01], Some(&rules_out));
    let iso = t.isolation.expect("tuned");
    assert_eq!(iso[0], 1.0, "joint 0 rules nothing out: kept");
    assert!((iso[1] - 0.30 * 1.25).abs() < 1e-12 && (iso[2] - 0.05 * 1.25).abs() < 1e-12, "{iso:?}");
    // Before: both upper-arm pushes crossed joint 1's 0.1 (and joint 2's 0.01); after: none.
    assert_eq!(t.wrongly_ruled_out, Some((2, 0)));
}

#[test]
fn restricting_to_a_body_keeps_its_collisions_and_the_false_positives() {
    let model = anymal();
    let cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    let bodies = BodyMap::new(&model, &cfg.isolation);
    let mut r = log(
        "x__r00.csv.gz",
        vec![
            ev(2.1, 2.8, 36.0, 30.0, "arm", 10.0),
            ev(5.2, 6.0, 45.0, 60.0, "base", 20.0),
            ev(9.0, 9.5, 12.0, 12.0, "arm", 0.0),
        ],
        vec![gt(2.0, 3.0, 40.0, "j2s6s200_link_3", "s/c0"), gt(5.0, 7.0, 50.0, "base", "s/c1")],
    );
    bumper_eval::compare::restrict_to_group(&mut r, &bodies, "arm");
    let g = r.ground_truth.as_ref().expect("gt");
    assert_eq!(g.len(), 1);
    assert_eq!(g[0].link, "j2s6s200_link_3");
    // The base push's event goes with it; the false positive stays one.
    let starts: Vec<f64> = r.events.iter().map(|e| e.event.start).collect();
    assert_eq!(starts, vec![2.1, 9.0]);
}

#[test]
fn torque_detection_finds_the_arm_pushes_of_the_demo_log() {
    use bumper_eval::batch::LogSource;
    let model = anymal();
    let cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    // gripper_stance: arm pushes at 4.04-6.71 s and 9.88-11.27 s, a base push at 13.40-15.99 s.
    let src = LogSource::Demo(&bumper_io::demo::DEMO_LOGS[2]);
    let r = bumper_eval::compare::torque_detection(&src, &model, &cfg, &Default::default(), &Default::default())
        .expect("run");
    for (a, b) in [(4.04, 6.71), (9.88, 11.27)] {
        assert!(
            r.events.iter().any(|e| e.event.start >= a && e.event.start <= b),
            "no torque detection in {a}-{b}: {:?}",
            r.events.iter().map(|e| (e.event.start, e.event.end)).collect::<Vec<_>>()
        );
    }
}

/// `bumper compare`'s variants: every estimator, the filters, the dynamic thresholds, and
/// bumper's detector and isolation options each set to the other value than the base's.
#[test]
fn compare_variants_cover_the_methods_and_flip_bumpers_options() {
    use bumper_io::config::{ConfigFile, IsolationMethodKind};
    let base = ConfigFile::anymal_kinova();
    let v = bumper_eval::compare::variants(&base);
    let count = |g: &str| v.iter().filter(|x| x.group == g).count();
    assert_eq!((count("estimator"), count("filter"), count("threshold")), (6, 3, 2));
    let det: Vec<_> = v.iter().filter(|x| x.group == "detector").collect();
    assert_eq!(det.len(), 2);
    assert!(det[0].file.detector.no2peaks_on_axis && !base.detector.no2peaks_on_axis);
    assert_eq!((det[1].file.detector.release_window, det[1].file.detector.no2peaks_on_axis), (2.5, false));
    let iso: Vec<_> = v.iter().filter(|x| x.group == "isolation").collect();
    assert_eq!(iso.len(), 1);
    assert_eq!(iso[0].file.isolation.method, IsolationMethodKind::Residual);
    let trot: Vec<_> = v.iter().filter(|x| x.group == "trot").collect();
    assert_eq!(trot.len(), 1);
    assert_eq!((trot[0].file.estimator.trot_gain, trot[0].file.identification.lookback_trot_s), (25.0, 0.5));
    let id: Vec<_> = v.iter().filter(|x| x.group == "identification").collect();
    assert_eq!(id.len(), 1);
    assert_eq!(id[0].file.identification.force_lowpass_hz, 10.0);
    // From a base with the options on, the variants turn them off.
    let mut on = base.clone();
    on.detector.no2peaks_on_axis = true;
    on.isolation.method = IsolationMethodKind::ResidualChain;
    on.estimator.trot_gain = 25.0;
    on.identification.lookback_trot_s = 0.5;
    on.identification.force_lowpass_hz = 10.0;
    on.detector.release_window = 2.5;
    let v = bumper_eval::compare::variants(&on);
    assert!(v.iter().any(|x| x.group == "detector" && x.file.detector.release_window == 0.0));
    let id = v.iter().find(|x| x.group == "identification").expect("identification variant");
    assert_eq!(id.file.identification.force_lowpass_hz, 0.0);
    let trot = v.iter().find(|x| x.group == "trot").expect("trot variant");
    assert_eq!((trot.file.estimator.trot_gain, trot.file.identification.lookback_trot_s), (0.0, 0.0));
    // The other estimators drop the momentum observers' trotting gain (they have none).
    use bumper_io::config::EstimatorKind;
    assert!(
        v.iter()
            .filter(|x| x.group == "estimator")
            .all(|x| matches!(x.file.estimator.kind, EstimatorKind::Mbo | EstimatorKind::DiscreteMbo)
                == (x.file.estimator.trot_gain == 25.0))
    );
    let det = v.iter().find(|x| x.group == "detector").expect("detector variant");
    assert!(!det.file.detector.no2peaks_on_axis);
    let iso = v.iter().find(|x| x.group == "isolation").expect("isolation variant");
    assert_eq!(iso.file.isolation.method, IsolationMethodKind::JointTorques);
}
