//! Fault injection on the composed pipeline, on a MuJoCo log with ground-truth collisions: NaN/Inf
//! and corrupt (finite, 1e300) bursts in every input column, dropped ticks (gaps up to 1 s), duplicated ticks, a time jump
//! backwards, a sudden contact-set change, a singular arm held for seconds. The pipeline never
//! panics, never emits a non-finite value, counts each condition, and detects the collisions that
//! follow the fault.

use bumper_dynamics::{Model, RootJoint};
use bumper_io::demo::DEMO_LOGS;
use bumper_pipeline::pipeline::{Mode, Pipeline, PipelineConfig, TickInput};

mod common;

struct Row {
    t: f64,
    q: Vec<f64>,
    v: Vec<f64>,
    tau: Vec<f64>,
    contact: Vec<bool>,
}

impl Row {
    /// The row as the pipeline's input in `mode`, no F/T reading, no gap flag.
    fn input(&self, mode: Mode) -> TickInput<'_> {
        TickInput {
            t: self.t,
            q: &self.q,
            v: &self.v,
            tau: &self.tau,
            vdes: &[],
            contact: &self.contact,
            mode: Some(mode),
            ft: None,
            gap: false,
        }
    }
}

/// The stance demo log: collisions at 4.08-5.82 s (arm), 9.08-9.32 s (arm), 11.73-15.28 s (base).
fn rows(model: &Model) -> Vec<Row> {
    rows_with_modes(DEMO_LOGS[0].reader(model).expect("reader"), model).into_iter().map(|(r, _)| r).collect()
}

/// Every row of a log, with its mode (stance where the log has none).
fn rows_with_modes(mut r: bumper_io::log::LogReader, model: &Model) -> Vec<(Row, Mode)> {
    let mut s = r.new_sample(model);
    let mut out = Vec::new();
    while r.next_into(&mut s).expect("row") {
        let mode = match s.mode {
            bumper_io::Mode::ArmMotion => Mode::ArmMotion,
            bumper_io::Mode::Trot => Mode::Trot,
            _ => Mode::Stance,
        };
        out.push((
            Row { t: s.t, q: s.q.clone(), v: s.v.clone(), tau: s.tau.clone(), contact: s.contact.clone() },
            mode,
        ));
    }
    out
}

/// A log run with holes against the same log complete.
struct Holed {
    /// Collision starts (s).
    starts: Vec<f64>,
    /// The largest |τ̂_ext| and |F'| differences to the complete log's (N·m or N, and N).
    dtau: f64,
    dforce: f64,
    stats: bumper_pipeline::pipeline::PipelineStats,
}

/// `rows` through the pipeline with `drop` ticks lost every 800 (every 2 s) from tick 1000 on
/// (after the warm-up), compared tick by tick with a pipeline given every row. With `reanchor`,
/// the tick after each hole is flagged as a gap (`TickInput::gap`): the observers re-anchor
/// there, as every step above 1.5 T_s did before the bridge.
fn run_with_holes(cfg: &PipelineConfig, model: &Model, rows: &[(Row, Mode)], drop: usize, reanchor: bool) -> Holed {
    let (mut p, mut complete) = (Pipeline::new(cfg, model).expect("p"), Pipeline::new(cfg, model).expect("p"));
    let (mut starts, mut dtau, mut dforce) = (Vec::new(), 0.0f64, 0.0f64);
    let mut after_hole = false;
    for (k, (r, mode)) in rows.iter().enumerate() {
        let input = r.input(*mode);
        complete.step(&input);
        if k > 1000 && k % 800 < drop {
            after_hole = true;
            continue;
        }
        p.step(&TickInput { gap: reanchor && std::mem::take(&mut after_hole), ..input });
        if k > 1000 {
            dtau = dtau.max((p.tau_ext() - complete.tau_ext()).amax());
            for (a, b) in p.outputs().iter().zip(complete.outputs()) {
                for j in 0..3 {
                    dforce = dforce.max((a.filtered[j] - b.filtered[j]).abs());
                }
            }
        }
        if let Some(e) = p.take_start() {
            starts.push(e.start);
        }
    }
    Holed { starts, dtau, dforce, stats: p.stats() }
}

struct Outcome {
    starts: Vec<f64>,
    stats: bumper_pipeline::pipeline::PipelineStats,
}

/// Runs `rows` through a fresh pipeline, each tick passed through `fault` first (which may drop
/// it by returning false); asserts every output is finite at every tick.
fn run(model: &Model, rows: &[Row], mut fault: impl FnMut(usize, &mut Row, &mut Option<[f64; 6]>) -> bool) -> Outcome {
    let mut cfg = PipelineConfig::anymal_kinova(model, 0.0025).expect("cfg");
    cfg.ft = Some(bumper_pipeline::ft::FtConfig::at("j2s6s200_end_effector"));
    let mut pipe = Pipeline::new(&cfg, model).expect("pipeline");
    let mut starts = Vec::new();
    for (k, r0) in rows.iter().enumerate() {
        let mut r = Row { t: r0.t, q: r0.q.clone(), v: r0.v.clone(), tau: r0.tau.clone(), contact: r0.contact.clone() };
        let mut ft = Some([0.0; 6]);
        if !fault(k, &mut r, &mut ft) {
            continue;
        }
        let out = pipe.step(&TickInput { ft: ft.as_ref(), ..r.input(Mode::Stance) });
        for o in out {
            let id = &o.identification;
            assert!(
                o.force
                    .iter()
                    .chain(&o.filtered)
                    .chain(&o.threshold)
                    .chain(&id.f_c)
                    .chain(&id.f_dis)
                    .all(|x| x.is_finite())
                    && o.detection.epsilon.is_finite()
                    && id.magnitude.is_finite(),
                "non-finite output at tick {k}"
            );
        }
        assert!(pipe.tau_ext().iter().all(|x| x.is_finite()), "non-finite τ̂ at tick {k}");
        if let Some(e) = pipe.take_start() {
            starts.push(e.start);
        }
    }
    Outcome { starts, stats: pipe.stats() }
}

/// The collisions after the fault window (9.08 s on the arm, 11.73 s on the base) are detected
/// within their intervals.
fn detects_the_later_collisions(o: &Outcome, what: &str) {
    for (a, b) in [(9.08, 9.32), (11.73, 15.28)] {
        assert!(
            o.starts.iter().any(|s| *s >= a - 0.05 && *s <= b),
            "{what}: no detection in {a}-{b} s: {:?}",
            o.starts
        );
    }
}

#[test]
fn nan_inf_and_corrupt_bursts_in_every_column_are_skipped_counted_and_survived() {
    let model = common::anymal();
    let all = rows(&model);
    let nq = model.nq;
    let nv = model.nv;
    // Columns: t, q (nq), v (nv), tau (nv), ft (6); a 0.25 s burst at 6.5 s.
    let ncols = 1 + nq + 2 * nv + 6;
    for col in 0..ncols {
        // NaN, ±Inf, or a finite but corrupt 1e300 (beyond `defaults::INPUT_LIMIT`: without the
        // limit its squares overflow to ∞ and the observer's integral holds ~1e297 for minutes).
        let bad = [f64::NAN, f64::INFINITY, 1e300][col % 3];
        let o = run(&model, &all, |_, r, ft| {
            if (6.5..6.75).contains(&r.t) {
                match col {
                    0 => r.t = bad,
                    c if c <= nq => r.q[c - 1] = bad,
                    c if c <= nq + nv => r.v[c - 1 - nq] = bad,
                    c if c <= nq + 2 * nv => r.tau[c - 1 - nq - nv] = -bad,
                    c => {
                        if let Some(f) = ft.as_mut() {
                            f[c - 1 - nq - 2 * nv] = bad;
                        }
                    }
                }
            }
            true
        });
        let counted = if col > nq + 2 * nv { o.stats.ft_nonfinite } else { o.stats.skipped_nonfinite };
        assert!(counted >= 99, "column {col}: {} counted", counted);
        detects_the_later_collisions(&o, &format!("{bad} burst in column {col}"));
    }
}

#[test]
fn gaps_duplicates_and_a_jump_back_in_time_are_counted_and_survived() {
    let model = common::anymal();
    let all = rows(&model);
    // Drop 1 s of ticks (6.0-7.0 s).
    let o = run(&model, &all, |_, r, _| !(6.0..7.0).contains(&r.t));
    assert_eq!(o.stats.gaps, 1);
    detects_the_later_collisions(&o, "1 s gap");
    // Every tick of 6-7 s sent twice.
    let dup = std::cell::Cell::new(false);
    let mut twice: Vec<Row> = Vec::new();
    for r in &all {
        let n = if (6.0..7.0).contains(&r.t) { 2 } else { 1 };
        for _ in 0..n {
            twice.push(Row { t: r.t, q: r.q.clone(), v: r.v.clone(), tau: r.tau.clone(), contact: r.contact.clone() });
        }
    }
    let o = run(&model, &twice, |_, _, _| {
        dup.set(true);
        true
    });
    assert_eq!(o.stats.duplicates, 400);
    detects_the_later_collisions(&o, "duplicated ticks");
    // Time jumps back by 2 s at 7 s (the clock restarts), and continues from there.
    let o = run(&model, &all, |_, r, _| {
        if r.t >= 7.0 {
            r.t -= 2.0;
        }
        true
    });
    assert_eq!(o.stats.time_backwards, 1);
    assert!(o.starts.iter().any(|s| (7.08..7.33).contains(s)), "the 9.08 s collision, 2 s earlier: {:?}", o.starts);
}

#[test]
fn a_sudden_contact_change_is_counted_and_survived() {
    let model = common::anymal();
    let all = rows(&model);
    // The contact flags claim the left-front foot is in the air for 0.5 s while it stands.
    let o = run(&model, &all, |_, r, _| {
        if (6.5..7.0).contains(&r.t) {
            r.contact[0] = false;
        }
        true
    });
    assert_eq!(o.stats.contact_changes, 2);
    detects_the_later_collisions(&o, "contact change");
}

#[test]
fn a_singular_arm_held_for_seconds_is_flagged_and_survived() {
    // The arm of anymal-kinova welded to the world (a fixed-base 6-DoF arm) at its wrist
    // singularity (joint 5 such that the axes of joints 4 and 6 align) for 5 s, pushed meanwhile:
    // its end-effector Jacobian loses rank.
    use bumper_pipeline::wrench::HypothesisConfig;
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    let model = Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Fixed).expect("fixed anymal");
    let mut cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    cfg.wrench.feet.clear();
    cfg.wrench.hypotheses =
        vec![HypothesisConfig { name: "arm".into(), frame: "j2s6s200_end_effector".into(), offset: [0.0; 3] }];
    cfg.isolation.groups.clear();
    cfg.isolation.thresholds.clear();
    cfg.isolation.default_group = "arm".into();
    let j5 = model.joints[model.joint_id("j2s6s200_joint_5").expect("j5")].idx_q;
    let mut q = model.neutral();
    // The most singular joint-5 angle, by a scan of σ_min / σ_max of the end-effector Jacobian
    // (nalgebra's SVD, independent of the stage under test).
    let ee = model.frame_id("j2s6s200_end_effector").expect("ee");
    let mut terms = bumper_pipeline::Terms::new(&model);
    let zero = vec![0.0; model.nv];
    let mut jac = bumper_dynamics::Matrix6xX::zeros(model.nv);
    let mut best = (f64::INFINITY, 0.0);
    for (lo, width) in [(0.5, 5.3), (-0.004, 0.008)] {
        let start = if lo < 0.0 { best.1 + lo } else { lo };
        for k in 0..=2000 {
            q[j5] = start + width * k as f64 / 2000.0;
            terms.update(&model, &q, &zero).expect("terms");
            bumper_dynamics::frame_jacobian(
                &model,
                terms.data(),
                ee,
                bumper_dynamics::ReferenceFrame::LocalWorldAligned,
                &mut jac,
            )
            .expect("jacobian");
            let sv =
                nalgebra::DMatrix::from_column_slice(6, model.nv, jac.as_slice()).svd(false, false).singular_values;
            let r = sv.min() / sv.max();
            if r < best.0 {
                best = (r, q[j5]);
            }
        }
    }
    q[j5] = best.1;
    let mut pipe = Pipeline::new(&cfg, &model).expect("pipeline");
    let g = {
        let mut d = bumper_dynamics::Data::new(&model);
        bumper_dynamics::gravity(&model, &mut d, &q).expect("g").as_slice().to_vec()
    };
    let arm1 = model.joints[model.joint_id("j2s6s200_joint_1").expect("j1")].idx_v;
    for k in 0..2000 {
        let mut tau = g.clone();
        if (800..1200).contains(&k) {
            tau[arm1] -= 3.0; // a push on the arm while singular
        }
        let out = pipe.step(&TickInput {
            t: k as f64 * 0.0025,
            q: &q,
            v: &zero,
            tau: &tau,
            vdes: &[],
            contact: &[],
            mode: None,
            ft: None,
            gap: false,
        });
        assert!(out.iter().all(|o| o.force.iter().chain(&o.filtered).all(|x| x.is_finite())), "tick {k}");
    }
    let st = pipe.stats();
    assert!(st.rank_deficient >= 1900, "σ_min/σ_max {} at joint 5 = {}: {st:?}", best.0, best.1);
}

/// `PipelineConfig::reads_vdes` (which decides whether the log reader parses `vdes.*`) tells the
/// truth: with the thesis's constant thresholds and the mode given, wild desired velocities change
/// nothing; without the mode, the mode rule reads them and they do.
#[test]
fn desired_velocities_are_read_only_where_reads_vdes_says() {
    let model = common::anymal();
    let rows = rows(&model);
    let cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    let wild: Vec<f64> = (0..model.nv).map(|k| 3.0 * ((k * 7) as f64).sin()).collect();
    let trace = |mode: Option<Mode>, vdes: &[f64]| -> Vec<(Mode, [f64; 3], bool)> {
        let mut pipe = Pipeline::new(&cfg, &model).expect("pipeline");
        rows.iter()
            .map(|r| {
                let out = pipe.step(&TickInput {
                    t: r.t,
                    q: &r.q,
                    v: &r.v,
                    tau: &r.tau,
                    vdes,
                    contact: &r.contact,
                    mode,
                    ft: None,
                    gap: false,
                });
                let (filtered, collision) = (out[0].filtered, out[0].detection.collision);
                (pipe.mode(), filtered, collision)
            })
            .collect()
    };
    assert!(!cfg.reads_vdes(true) && cfg.reads_vdes(false));
    let given = Some(Mode::Stance);
    assert!(trace(given, &[]) == trace(given, &wild), "vdes changed a pipeline that does not read it");
    assert!(trace(None, &[]) != trace(None, &wild), "the mode rule ignored vdes");
}

/// `Pipeline::status` names what each tick was: the warm-up of the thesis's detector (the
/// author's 1000 samples), each fault kind, the bridging of a few missing ticks and the
/// re-anchoring after a longer gap; a skipped tick
/// holds the outputs bit for bit, `unused_ticks` counts the held stretch, and the bumper detects
/// again after each fault (the base collision at 11.73 s).
#[test]
fn the_tick_status_names_the_warm_up_each_fault_and_the_bridging() {
    use bumper_pipeline::TickStatus;
    let model = common::anymal();
    let all = rows(&model);
    let mut cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    cfg.detector.warmup = 1000.0 * 0.0025;
    let mut pipe = Pipeline::new(&cfg, &model).expect("pipeline");
    assert_eq!(pipe.status(), TickStatus::NotStarted);
    let bits = |p: &Pipeline| -> Vec<u64> {
        p.outputs().iter().flat_map(|o| o.force.iter().chain(&o.filtered).map(|x| x.to_bits())).collect()
    };
    // Tick k of the log, with a fault: (k, what was sent, the status expected, unused_ticks after).
    let mut seen = Vec::new();
    let mut detected_after_faults = false;
    let mut k = 0usize;
    let mut sent = 0usize;
    while k < all.len() {
        let r = &all[k];
        let (mut t, mut q) = (r.t, r.q.clone());
        let mut gap = false;
        // The fault schedule (ticks of the 400 Hz log): 4000-4001 NaN in q (two ticks), 4400 a
        // duplicate of 4399, 4800 a NaN time, 5000-5002 dropped (bridged), 5200-5599 dropped
        // (1 s: a gap), 5700 flagged as a gap by the caller, 6000 two seconds back in time (then
        // the log continues 2 s early).
        let expect = match k {
            4000 | 4001 => {
                q[3] = f64::NAN;
                Some((TickStatus::SkippedInput, (k - 3999) as u64))
            }
            4002 => Some((TickStatus::Bridged, 0)),
            4400 if sent == k => {
                t = all[k - 1].t;
                Some((TickStatus::Duplicate, 1))
            }
            4800 => {
                t = f64::NAN;
                Some((TickStatus::SkippedTime, 1))
            }
            4801 => Some((TickStatus::Bridged, 0)),
            5000 => {
                k = 5003;
                continue;
            }
            5003 => Some((TickStatus::Bridged, 0)),
            5200 => {
                k = 5600;
                continue;
            }
            5600 => Some((TickStatus::Reanchored, 0)),
            5700 => {
                gap = true;
                Some((TickStatus::Reanchored, 0))
            }
            k if k >= 6000 => {
                t -= 2.0;
                (k == 6000).then_some((TickStatus::Reanchored, 0))
            }
            _ => None,
        };
        let before = bits(&pipe);
        pipe.step(&TickInput { t, q: &q, gap, ..r.input(Mode::Stance) });
        let st = pipe.status();
        match expect {
            Some((want, unused)) => {
                assert_eq!((st, pipe.unused_ticks()), (want, unused), "tick {k}");
                if !want.used() {
                    assert_eq!(bits(&pipe), before, "tick {k}: the outputs are held");
                }
                seen.push(want);
            }
            // The first 1000 ticks are the warm-up; every other tick is armed.
            None if k < 1000 => assert_eq!(st, TickStatus::WarmingUp, "tick {k}"),
            None => assert_eq!((st, pipe.unused_ticks()), (TickStatus::Armed, 0), "tick {k}"),
        }
        assert_eq!(st.detecting(), matches!(st, TickStatus::Armed | TickStatus::Bridged | TickStatus::Reanchored));
        if k > 6000 && pipe.take_start().is_some_and(|e| (9.73..13.28).contains(&e.start)) {
            detected_after_faults = true;
        }
        if k == 4400 && sent == k {
            // The duplicate was sent in place of tick 4400: send tick 4400 itself next.
            sent += 1;
            continue;
        }
        sent = k + 1;
        k += 1;
    }
    assert_eq!(seen.len(), 10, "{seen:?}");
    let st = pipe.stats();
    // Bridged: 2 (NaN in q) + 1 (NaN time) + 3 (dropped); gaps: the two dropped stretches, the
    // NaN time's step, the caller's and the jump back.
    assert_eq!((st.bridged, st.gaps, st.duplicates, st.time_backwards), (6, 5, 1, 1), "{st:?}");
    assert!(detected_after_faults, "the base collision (11.73 s, sent 2 s early) after all the faults");
}

/// Lost ticks, up to `defaults::BRIDGE_MAX_S` of them, are bridged: with 1 or 20 ticks dropped
/// every 2 s from each demo log (stance, arm motion, gripper in stance) the pipeline detects the collisions
/// it detects on the complete log, at the same times, and nothing else, and `τ̂_ext` stays within
/// 0.5 N·m (1 tick) and 4 N·m (20 ticks) of the complete log's — below every detection
/// threshold of the thesis (3–6.5 N). Re-anchoring after each hole instead (after 21 lost ticks,
/// or after one when the caller flags it as a gap, which this also shows) leaves over 4 N·m.
/// `-- --nocapture` prints each case.
#[test]
fn short_gaps_are_bridged_without_false_detections() {
    let model = common::anymal();
    let cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    assert_eq!((bumper_pipeline::defaults::BRIDGE_MAX_S / 0.0025).round(), 20.0);
    for (log, demo) in bumper_io::demo::DEMO_LOGS.iter().enumerate() {
        let all = rows_with_modes(demo.reader(&model).expect("reader"), &model);
        let run = |drop: usize, reanchor: bool| run_with_holes(&cfg, &model, &all, drop, reanchor);
        let reference = run(0, false).starts;
        assert!(!reference.is_empty(), "log {log}: the complete log has collisions");
        let say = |what: &str, drop: usize, diff: f64, starts: &[f64]| {
            println!(
                "log {log} ({}), {drop} ticks lost every 2 s, {what}: τ̂_ext off by at most {diff:.2}; starts {starts:.2?} (complete log: {reference:.2?})",
                demo.name
            );
        };
        for (drop, bound) in [(1, 0.5), (20, 4.0)] {
            let Holed { starts, dtau: diff, stats, .. } = run(drop, false);
            say("bridged", drop, diff, &starts);
            assert!(diff < bound, "log {log}, {drop} lost every 2 s: τ̂_ext off by {diff} (bound {bound})");
            assert_eq!(starts.len(), reference.len(), "log {log}, {drop} lost: {starts:?} vs {reference:?}");
            for (a, b) in starts.iter().zip(&reference) {
                assert!((a - b).abs() <= 0.025, "log {log}, {drop} lost: start {a} s vs {b} s");
            }
            assert!(stats.bridged > 0 && stats.gaps > 0, "log {log}, {drop} lost: {stats:?}");
        }
        // 21 lost ticks are a gap: re-anchored, not bridged, and much further off; so is a
        // single lost tick re-anchored.
        let Holed { starts, dtau: diff, stats, .. } = run(21, false);
        say("re-anchored (beyond the bridge)", 21, diff, &starts);
        assert_eq!(stats.bridged, 0, "log {log}");
        assert!(diff > 4.0, "log {log}: re-anchoring leaves {diff}");
        let Holed { starts, dtau: diff, .. } = run(1, true);
        say("re-anchored (flagged as gaps)", 1, diff, &starts);
        assert!(diff > 4.0, "log {log}: re-anchoring leaves {diff}");
    }
}

/// The comparison of `short_gaps_are_bridged_without_false_detections` on the suite's logs
/// (`tools/results/simulate.sh scenarios/suite.toml DIR 55`; not in the repository), for the trot
/// and arm-motion ones: `BUMPER_SUITE=DIR cargo test --release -p bumper-pipeline --test faults
/// -- --ignored --nocapture bridging_on_the_suites_logs`. Prints, per log and per case (1 or 4
/// ticks lost every 2 s, bridged or re-anchored), the largest differences of `τ̂_ext` and of the
/// band-passed force F' to the complete log's, and the collision starts.
#[test]
#[ignore = "needs the suite's logs: BUMPER_SUITE=DIR"]
fn bridging_on_the_suites_logs() {
    let Ok(dir) = std::env::var("BUMPER_SUITE") else { return };
    let model = common::anymal();
    let cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    for name in ["trot__r00", "trot__r01", "armmotion_noload__r01"] {
        let path = std::path::Path::new(&dir).join(format!("{name}.csv.gz"));
        let r = bumper_io::log::LogReader::open(&path, &model, Default::default()).expect("suite log");
        let all = rows_with_modes(r, &model);
        for (drop, reanchor) in [(0usize, false), (1, false), (1, true), (4, false), (4, true)] {
            let Holed { starts, dtau, dforce, .. } = run_with_holes(&cfg, &model, &all, drop, reanchor);
            let how = if drop == 0 {
                "complete"
            } else if reanchor {
                "re-anchored"
            } else {
                "bridged"
            };
            println!(
                "{name}: {drop} lost every 2 s, {how}: τ̂_ext off by {dtau:.2}, F' by {dforce:.2} N; starts {starts:.2?}"
            );
        }
    }
}

/// The MBKO's bridged tick (`TorqueEstimator::step_bridged`: the state predicted and corrected
/// with the last measured tick's gain, the covariance held; O(N²)) against full Kalman ticks
/// (the covariance predicted and corrected, the gain formed anew; O(N³)) on the same inputs
/// interpolated across the holes, as the pipeline forms them: 1, 4 or 20 ticks lost every 2 s
/// from each demo log, both covariance forms. `τ̂_ext` at every measured tick agrees to within
/// 0.01 N·m (0.0012 at most); the holes themselves move it by 0.3–2.7 N·m from the complete log's (test
/// `short_gaps_are_bridged_without_false_detections` for the MBO). `-- --nocapture` prints each
/// case.
#[test]
fn an_mbko_bridge_keeps_its_gain() {
    use bumper_pipeline::estimate::{CovarianceUpdate, EstimatorInput, Mbko, MbkoConfig, TorqueEstimator};
    use bumper_pipeline::terms::{Terms, TermsNeed};
    let model = common::anymal();
    let roles = bumper_pipeline::defaults::anymal_roles(&model).expect("roles");
    for (log, demo) in DEMO_LOGS.iter().enumerate() {
        let rows = rows_with_modes(demo.reader(&model).expect("reader"), &model);
        for update in [CovarianceUpdate::Joseph, CovarianceUpdate::Downdate] {
            let cfg = MbkoConfig { covariance_update: update, ..bumper_pipeline::defaults::mbko(&roles, 0.0025) };
            for drop in [1usize, 4, 20] {
                let (mut bridged, mut full) =
                    (Mbko::new(&cfg, model.nv).expect("mbko"), Mbko::new(&cfg, model.nv).expect("mbko"));
                let mut terms = [(); 3].map(|_| Terms::with_need(&model, TermsNeed::Full));
                let (mut prev_tau, mut tau) = (vec![0.0; model.nv], vec![0.0; model.nv]);
                let (mut missing, mut diff, mut steps) = (0usize, 0.0f64, 0u64);
                for (k, (r, _)) in rows.iter().enumerate() {
                    if k > 1000 && k % 800 < drop {
                        missing += 1;
                        continue;
                    }
                    let [prev, cur, between] = &mut terms;
                    cur.update(&model, &r.q, &r.v).expect("terms");
                    for i in 1..=missing {
                        let s = i as f64 / (missing + 1) as f64;
                        between.lerp_values(prev, cur, s);
                        for ((t, a), b) in tau.iter_mut().zip(&prev_tau).zip(&r.tau) {
                            *t = a + s * (b - a);
                        }
                        let input = EstimatorInput { terms: between, tau: &tau, gap: false };
                        bridged.step_bridged(&input);
                        full.step(&input);
                        steps += 1;
                    }
                    missing = 0;
                    let input = EstimatorInput { terms: cur, tau: &r.tau, gap: false };
                    let a = bridged.step(&input).clone();
                    diff = diff.max((a - full.step(&input)).amax());
                    prev.copy_values_from(cur);
                    prev_tau.copy_from_slice(&r.tau);
                }
                println!(
                    "log {log} ({}), {update:?}, {drop} lost every 2 s ({steps} bridged): τ̂_ext of the bridged ticks vs full ones off by at most {diff:.4} N·m",
                    demo.name
                );
                assert!(steps > 0 && bridged.stats().regularised == 0, "log {log}");
                assert!(diff < 0.01, "log {log}, {update:?}, {drop} lost: {diff} N·m");
            }
        }
    }
}

/// The event stage counts lost ticks in the detectors' durations, from the tick times: a push
/// on every hypothesis whose slow release gives no second peak (12 N in z, 5 s release) ends
/// `T_no2peaks` after its force fell back inside, at the same tick with 0.5 s of ticks lost in
/// between as without (before, a hole lengthened every collision it fell in by its own length
/// and could merge it with the next one).
#[test]
fn a_hole_does_not_lengthen_a_collision() {
    use bumper_pipeline::pipeline::EventStage;
    let model = common::anymal();
    let cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    let nh = cfg.wrench.hypotheses.len();
    let tau_hat = vec![0.0; model.nv];
    let force = |k: usize| vec![[0.0, 0.0, -common::push(k as f64 * 0.0025, 4.0, 12.0, 0.3, 1.0, 5.0)]; nh];
    let run = |hole: std::ops::Range<usize>| {
        let mut ev = EventStage::new(&cfg, &model).expect("stage");
        let mut events = Vec::new();
        for k in (0..6000).filter(|k| !hole.contains(k)) {
            ev.step(k as f64 * 0.0025, Mode::Stance, &force(k), &tau_hat, &[]);
            events.extend(ev.take_event().map(|e| (e.start, e.end)));
        }
        events
    };
    let complete = run(0..0);
    assert_eq!(complete.len(), 1, "{complete:?}");
    let (start, end) = complete[0];
    assert!(start > 4.0 && end - start > 3.0, "{complete:?}");
    // 0.5 s lost from 1.5 s before the end: after the last tick outside the thresholds
    // (T_no2peaks = 2.5 s before the end).
    let k_end = (end / 0.0025).round() as usize;
    let holed = run(k_end - 600..k_end - 400);
    assert_eq!(holed.len(), 1, "{holed:?}");
    assert!((holed[0].0 - start).abs() < 1e-9 && (holed[0].1 - end).abs() < 1e-9, "{holed:?} vs {complete:?}");
}

/// Holes of 4 to 400 ticks (10 ms to 1 s) every 4 s in the demo logs and in the suite's trot,
/// arm-motion and stance logs (`BUMPER_SUITE=DIR cargo test --release -p bumper-pipeline --test
/// faults -- --ignored --nocapture holes_every_4_s`; without the variable, the demo logs only):
/// per log and hole length, how many of the complete log's collisions are still detected
/// (a start within 50 ms before their start or during them), how many starts match none, and
/// the mean |end - end of the complete log's| of the detected ones.
#[test]
#[ignore = "a report; BUMPER_SUITE=DIR adds the suite's logs"]
fn holes_every_4_s() {
    let model = common::anymal();
    let cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    let mut logs: Vec<(String, Vec<(Row, Mode)>)> = DEMO_LOGS
        .iter()
        .map(|d| (d.name.to_string(), rows_with_modes(d.reader(&model).expect("reader"), &model)))
        .collect();
    if let Ok(dir) = std::env::var("BUMPER_SUITE") {
        for name in ["trot__r00", "trot__r01", "armmotion_noload__r01", "stance_noload__r00"] {
            let path = std::path::Path::new(&dir).join(format!("{name}.csv.gz"));
            let r = bumper_io::log::LogReader::open(&path, &model, Default::default()).expect("suite log");
            logs.push((name.to_string(), rows_with_modes(r, &model)));
        }
    }
    let events = |rows: &[(Row, Mode)], drop: usize| {
        let mut p = Pipeline::new(&cfg, &model).expect("pipeline");
        let mut out = Vec::new();
        for (k, (r, mode)) in rows.iter().enumerate() {
            if k > 1000 && k % 1600 < drop {
                continue;
            }
            p.step(&r.input(*mode));
            out.extend(p.take_event().map(|e| (e.start, e.end)));
        }
        out
    };
    for (name, rows) in &logs {
        let reference = events(rows, 0);
        for drop in [4usize, 20, 40, 120, 200, 400] {
            let got = events(rows, drop);
            let hit = |s: f64, (a, b): (f64, f64)| s >= a - 0.05 && s <= b;
            let found: Vec<f64> =
                reference.iter().filter_map(|&r| got.iter().find(|g| hit(g.0, r)).map(|g| (g.1 - r.1).abs())).collect();
            let extra = got.iter().filter(|g| !reference.iter().any(|&r| hit(g.0, r))).count();
            let mean_end = found.iter().sum::<f64>() / found.len().max(1) as f64;
            println!(
                "{name}: {drop} ticks lost every 4 s: {} of {} collisions detected, {extra} other starts, ends off by {mean_end:.2} s on average",
                found.len(),
                reference.len()
            );
        }
    }
}

/// `Pipeline::warm_up` leaves no trace: a warmed pipeline gives the outputs of a cold one to the
/// bit at every tick (per-hypothesis outputs, τ̂_ext, status, contact set, counters, events), on
/// the stance and the arm-motion demo logs, with the default estimator and with the MBKO (the
/// estimator with the most state). The warm-up input is each log's first row, as a control loop
/// would use its state at start-up.
#[test]
fn warm_up_changes_no_output() {
    let model = common::anymal();
    let base = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    let roles = bumper_pipeline::defaults::anymal_roles(&model).expect("roles");
    let mbko = PipelineConfig {
        estimator: bumper_pipeline::EstimatorConfig::Mbko(bumper_pipeline::defaults::mbko(&roles, 0.0025)),
        ..base.clone()
    };
    for (cfg, name) in [(&base, "mbo"), (&mbko, "mbko")] {
        for log in &DEMO_LOGS[..2] {
            let rows = rows_with_modes(log.reader(&model).expect("reader"), &model);
            let (mut cold, mut warm) =
                (Pipeline::new(cfg, &model).expect("cold"), Pipeline::new(cfg, &model).expect("warm"));
            warm.warm_up(&rows[0].0.input(rows[0].1));
            let mut events = 0;
            for (k, (r, mode)) in rows.iter().enumerate() {
                let a = format!("{:?}", cold.step(&r.input(*mode)));
                let b = format!("{:?}", warm.step(&r.input(*mode)));
                assert_eq!(a, b, "{name}, {}: tick {k}", log.name);
                let state = |p: &Pipeline| {
                    format!(
                        "{:?} {:?} {:?} {:?} {:?}",
                        p.tau_ext(),
                        p.status(),
                        p.contact_set(),
                        p.stats(),
                        p.isolated_body()
                    )
                };
                assert_eq!(state(&cold), state(&warm), "{name}, {}: tick {k}", log.name);
                let (ea, eb) = (cold.take_event(), warm.take_event());
                assert_eq!(format!("{ea:?}"), format!("{eb:?}"), "{name}, {}: tick {k}", log.name);
                events += usize::from(ea.is_some());
            }
            assert!(events > 0, "{name}, {}: the log's collisions are detected", log.name);
        }
    }
}
