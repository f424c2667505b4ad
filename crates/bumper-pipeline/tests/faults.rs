//! Fault injection on the composed pipeline, on a MuJoCo log with ground-truth collisions: NaN/Inf
//! and corrupt (finite, 1e300) bursts in every input column, dropped ticks (gaps up to 1 s), duplicated ticks, a time jump
//! backwards, a sudden contact-set change, a singular arm held for seconds. The pipeline never
//! panics, never emits a non-finite value, counts each condition, and detects the collisions that
//! follow the fault.

use bumper_dynamics::{Model, RootJoint};
use bumper_io::demo::DEMO_LOGS;
use bumper_pipeline::pipeline::{Mode, Pipeline, PipelineConfig, TickInput};

struct Row {
    t: f64,
    q: Vec<f64>,
    v: Vec<f64>,
    tau: Vec<f64>,
    contact: Vec<bool>,
}

fn model() -> Model {
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Floating).expect("model")
}

/// The stance demo log: collisions at 4.08-5.82 s (arm), 9.08-9.32 s (arm), 11.73-15.28 s (base).
fn rows(model: &Model) -> Vec<Row> {
    let mut r = DEMO_LOGS[0].reader(model).expect("reader");
    let mut s = r.new_sample(model);
    let mut out = Vec::new();
    while r.next_into(&mut s).expect("row") {
        out.push(Row { t: s.t, q: s.q.clone(), v: s.v.clone(), tau: s.tau.clone(), contact: s.contact.clone() });
    }
    out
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
        let out = pipe.step(&TickInput {
            t: r.t,
            q: &r.q,
            v: &r.v,
            tau: &r.tau,
            vdes: &[],
            contact: &r.contact,
            mode: Some(Mode::Stance),
            ft: ft.as_ref(),
            gap: false,
        });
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
    let model = model();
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
    let model = model();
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
    let model = model();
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
    let model = model();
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
