//! `bumper bench`: per-stage median, p99 and p99.9 time per tick on this machine, for a robot and a
//! configuration, so users can size their control loop — and, measured first, how often the
//! machine stalls a running thread ([`Stalls`]), which bounds every tail from below.
//!
//! The input is a synthetic stream for the robot (every joint moving sinusoidally about the
//! neutral configuration, the base at rest, all feet in contact, a push on the force every 4 s).
//! Stages below ~1 µs are timed in batches of calls (the clock's own cost, ~20 ns, would
//! dominate single calls): their median and p99 are over batch means, so the p99 of a single
//! call can be higher. The whole pipeline tick (`pipeline`) is timed call by call.

use crate::runner::{ContactMap, RunError, select_columns, tick_input};
use bumper_dynamics::{
    Data, Matrix6xX, Model, ReferenceFrame, compute_joint_jacobians, coriolis_matrix, crba, frame_jacobian, gravity,
    nonlinear_effects, rnea,
};
use bumper_pipeline::detect::{
    BandPass, SigmaThreshold, SigmaThresholdConfig, SpectralConfig, SpectralFilter, TimeSpanDetector,
    VelocityThreshold, VelocityThresholdConfig,
};
use bumper_pipeline::estimate::{
    ContinuousMbo, CovarianceUpdate, DirectConfig, DirectEstimator, DiscreteMbo, Estimator, HigherOrderMbo, Mbko,
    MbkoConfig, MboConfig,
};
use bumper_pipeline::identify::Identifier;
use bumper_pipeline::isolate::Isolator;
use bumper_pipeline::pipeline::{EventStage, Mode, Pipeline, TickInput, TickStatus};
use bumper_pipeline::terms::{DofRoles, Role, TermsNeed};
use bumper_pipeline::wrench::WrenchEstimator;
use bumper_pipeline::{ConfigError, EstimatorInput, PipelineConfig, Terms, TorqueEstimator, defaults};
use serde::Serialize;
use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::Instant;

/// Median and 99th percentile of one stage (ns per tick).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Timing {
    /// Median (ns).
    pub median_ns: f64,
    /// 99th percentile (ns).
    pub p99_ns: f64,
    /// 99.9th percentile (ns): with `--ticks 1000000`, the real-time budget's tail.
    pub p999_ns: f64,
}

/// How often the machine took the CPU away from a thread that does nothing but read the clock
/// (interrupts, the hypervisor, other processes), measured before the stages are timed. A
/// computation of duration `d` overlaps a stall longer than `s` with probability about
/// `rate(s) · d`: when that is above 0.1 %, no code has a p99.9 below `s` on this machine.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Stalls {
    /// Length of the measurement (s).
    pub seconds: f64,
    /// Stalls longer than 5 µs, per second.
    pub over_5us_per_s: f64,
    /// Stalls longer than 15 µs (issue 7's p99.9 budget for a tick), per second.
    pub over_15us_per_s: f64,
    /// The longest stall (µs).
    pub max_us: f64,
}

/// Reads the clock in a loop for `seconds` and counts the gaps between consecutive readings
/// (one reading takes ~20 ns, so a gap of microseconds is time the thread did not run).
pub fn stalls(seconds: f64) -> Stalls {
    let start = Instant::now();
    let mut prev = start;
    let (mut n5, mut n15, mut max_us) = (0u64, 0u64, 0.0f64);
    loop {
        let now = Instant::now();
        let gap_us = now.duration_since(prev).as_secs_f64() * 1e6;
        prev = now;
        if gap_us > 5.0 {
            n5 += 1;
            n15 += u64::from(gap_us > 15.0);
            max_us = max_us.max(gap_us);
        }
        if now.duration_since(start).as_secs_f64() >= seconds {
            break;
        }
    }
    let t = prev.duration_since(start).as_secs_f64().max(1e-9);
    Stalls { seconds: t, over_5us_per_s: n5 as f64 / t, over_15us_per_s: n15 as f64 / t, max_us }
}

/// The result of `bumper bench`.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// Robot name.
    pub robot: String,
    /// nv.
    pub nv: usize,
    /// Per stage; `pipeline` is one whole tick with the given configuration.
    pub stages: BTreeMap<String, Timing>,
    /// The machine's own interruptions of a running thread (the floor under every tail above).
    pub machine: Stalls,
    /// The instruction set the MBKO's dense kernels run with on this CPU (`Avx512`, `Avx2`,
    /// `Baseline`): the faster of AVX-512 and AVX2, timed on its first ticks.
    pub mbko_kernels: String,
}

impl BenchReport {
    /// A text table.
    pub fn to_text(&self) -> String {
        let mut s = format!(
            "bumper bench: {} (nv = {}), ns per tick\n{:<52} {:>10} {:>10} {:>10}\n",
            self.robot, self.nv, "stage", "median", "p99", "p99.9"
        );
        for (k, t) in &self.stages {
            s.push_str(&format!("{k:<52} {:>10.0} {:>10.0} {:>10.0}\n", t.median_ns, t.p99_ns, t.p999_ns));
        }
        s.push_str(&format!(
            "\nMBKO kernels: {} (of AVX-512 and AVX2, the faster on this CPU, timed on the first ticks)",
            self.mbko_kernels
        ));
        if let Some(p) = self.stages.get("pipeline") {
            s.push_str(&format!(
                "\nwhole pipeline tick: median {:.1} us, p99 {:.1} us, p99.9 {:.1} us -> at most {:.0} Hz on one core\n",
                p.median_ns / 1e3,
                p.p99_ns / 1e3,
                p.p999_ns / 1e3,
                1e9 / p.p99_ns.max(1.0)
            ));
            let at_rate = |how: &str| {
                self.stages.iter().find(|(k, _)| k.starts_with("pipeline (one tick per T_s") && k.contains(how))
            };
            let cold = self.stages.iter().find(|(k, _)| k.contains("caches cold")).map(|(_, t)| t);
            if let (Some((_, spin)), Some((_, sleep)), Some(cold)) = (at_rate("spinning"), at_rate("sleeping"), cold) {
                s.push_str(&format!(
                    "at the control rate (one tick per T_s): median {:.1} us with the thread spinning between ticks, \
                     {:.1} us sleeping (p99 {:.1} / {:.1} us); with the caches cold {:.1} us: a loop that sleeps or \
                     shares its core starts each tick cold\n",
                    spin.median_ns / 1e3,
                    sleep.median_ns / 1e3,
                    spin.p99_ns / 1e3,
                    sleep.p99_ns / 1e3,
                    cold.median_ns / 1e3
                ));
            }
            let m = &self.machine;
            let hit = m.over_15us_per_s * p.median_ns * 1e-9 * 100.0;
            s.push_str(&format!(
                "machine: a thread reading the clock lost the CPU for more than 15 us {:.0} times per second \
                 (more than 5 us: {:.0}/s; longest {:.0} us, over {:.1} s): {:.2} % of median-length ticks overlap \
                 such a stall{}\n",
                m.over_15us_per_s,
                m.over_5us_per_s,
                m.max_us,
                m.seconds,
                hit,
                if hit > 0.1 { ", so no p99.9 below 15 us is possible here" } else { "" }
            ));
        }
        s
    }
}

fn quantiles(mut v: Vec<f64>) -> Timing {
    v.sort_by(f64::total_cmp);
    let q = |p: f64| crate::stats::quantile(&v, p).unwrap_or(f64::NAN);
    Timing { median_ns: q(0.5), p99_ns: q(0.99), p999_ns: q(0.999) }
}

/// Times `f(k)` for `ticks` calls in batches of `batch`.
fn time(ticks: usize, batch: usize, mut f: impl FnMut(usize)) -> Timing {
    for k in 0..(ticks / 10).max(10) {
        f(k);
    }
    let mut v = Vec::with_capacity(ticks / batch + 1);
    let mut k = 0;
    while k < ticks {
        let t = Instant::now();
        for _ in 0..batch {
            f(k);
            k += 1;
        }
        v.push(t.elapsed().as_nanos() as f64 / batch as f64);
    }
    quantiles(v)
}

/// Times `f(k)` call by call for `n` calls, running `before()` (not timed) ahead of each.
fn time_each(n: usize, mut before: impl FnMut(), mut f: impl FnMut(usize)) -> Timing {
    let mut v = Vec::with_capacity(n);
    for k in 0..n {
        before();
        let t = Instant::now();
        f(k);
        v.push(t.elapsed().as_nanos() as f64);
    }
    quantiles(v)
}

struct Stream {
    q: Vec<Vec<f64>>,
    v: Vec<Vec<f64>>,
    tau: Vec<Vec<f64>>,
    force: Vec<[f64; 3]>,
}

fn stream(model: &Model, ts: f64, n: usize) -> Stream {
    let q0 = model.neutral();
    let mut s = Stream { q: Vec::new(), v: Vec::new(), tau: Vec::new(), force: Vec::new() };
    for k in 0..n {
        let t = k as f64 * ts;
        let mut q = q0.clone();
        let mut v = vec![0.0; model.nv];
        let mut tau = vec![0.0; model.nv];
        for (i, j) in model.joints.iter().filter(|j| j.nv == 1).enumerate() {
            let w = 2.0 * std::f64::consts::PI * (0.3 + 0.05 * i as f64);
            q[j.idx_q] += 0.2 * (w * t + i as f64).sin();
            v[j.idx_v] = 0.2 * w * (w * t + i as f64).cos();
            tau[j.idx_v] = 2.0 * (w * t).sin();
        }
        let push = if t % 4.0 < 0.5 { 20.0 * (std::f64::consts::PI * (t % 4.0) / 0.5).sin() } else { 0.0 };
        s.q.push(q);
        s.v.push(v);
        s.tau.push(tau);
        s.force.push([push, 0.3, -0.2]);
    }
    s
}

/// Two rows for the ticks at which the feet's contact set changes, `n` ticks each from tick `k0`
/// of `input`, and the tick after the last one stepped; no rows for a robot with fewer than three
/// feet (with two, the pair below is all of them). The timed tick is a touchdown (from
/// the first and last foot in contact — a trot's diagonal pair for the bundled quadruped — to
/// all feet), which changes the wrench's contact set at once; a lift-off changes it only after
/// [`PipelineConfig::contact_hold`].
/// - A set seen before: each sample steps the pair untimed until the lifted feet have left the
///   set, then times the touchdown.
/// - A set seen the first time: a new pipeline per sample (at most 200 samples) stepped untimed
///   on the pair, then timed at the touchdown (all feet in contact for the first time).
fn contact_change_rows<'a>(
    cfg: &PipelineConfig,
    model: &Model,
    input: &dyn Fn(usize) -> TickInput<'a>,
    k0: usize,
    n: usize,
) -> Result<(Vec<(String, Timing)>, usize), ConfigError> {
    let feet = cfg.wrench.feet.len();
    if feet < 3 {
        return Ok((Vec::new(), k0));
    }
    let pair: Vec<bool> = (0..feet).map(|j| j == 0 || j == feet - 1).collect();
    let all = vec![true; feet];
    // Ticks on the pair until the lifted feet's hold has run out (and a few more).
    let lifted = (cfg.contact_hold / cfg.ts).round() as usize + 3;
    let mut pipe = Pipeline::new(cfg, model)?;
    let mut k = k0;
    let step = |pipe: &mut Pipeline, contact: &[bool], k: &mut usize| {
        black_box(pipe.step(&TickInput { contact, ..input(*k) }).len());
        *k += 1;
    };
    for _ in 0..lifted {
        step(&mut pipe, &pair, &mut k);
    }
    step(&mut pipe, &all, &mut k);
    let mut seen = Vec::with_capacity(n);
    for _ in 0..n {
        for _ in 0..lifted {
            step(&mut pipe, &pair, &mut k);
        }
        let t = Instant::now();
        step(&mut pipe, &all, &mut k);
        seen.push(t.elapsed().as_nanos() as f64);
    }
    let samples = n.min(200);
    let mut first = Vec::with_capacity(samples);
    for s in 0..samples {
        let mut pipe = Pipeline::new(cfg, model)?;
        let mut k = k0 + 20 * s;
        for _ in 0..10 {
            step(&mut pipe, &pair, &mut k);
        }
        let t = Instant::now();
        step(&mut pipe, &all, &mut k);
        first.push(t.elapsed().as_nanos() as f64);
    }
    let rows = vec![
        ("pipeline (a touchdown: a contact set seen before)".into(), quantiles(seen)),
        ("pipeline (a touchdown: a contact set seen the first time)".into(), quantiles(first)),
    ];
    Ok((rows, k))
}

/// A pose with a stance leg at its singularity (for a robot with feet): the first foot's
/// supporting one-DoF joints each scanned over [-π, π] (2,000 steps, then two finer scans about
/// the best) from the neutral pose for the smallest σ_min / σ_max of any hypothesis's stacked
/// Jacobian with every foot in contact (exact: a new estimator per pose). `Some` when that ratio
/// is below the configured rank tolerance, so that the stack is rank-deficient at every tick
/// there (the thesis's quadruped: a straight knee makes the base hypothesis lose a rank).
fn singular_leg_pose(cfg: &PipelineConfig, model: &Model) -> Result<Option<Vec<f64>>, ConfigError> {
    let Some(foot) = cfg.wrench.feet.first().and_then(|f| model.frame_id(f)) else {
        return Ok(None);
    };
    let mut chain = Vec::new();
    let mut j = model.frames[foot].parent_joint;
    while j > 0 && j < model.joints.len() {
        let jm = &model.joints[j];
        if jm.nq == 1 && jm.nv == 1 {
            chain.push(jm.idx_q);
        }
        j = jm.parent;
    }
    let contact = vec![true; cfg.wrench.feet.len()];
    let zero = vec![0.0; model.nv];
    let mut terms = Terms::new(model);
    let mut ratio = |q: &[f64]| -> Result<f64, ConfigError> {
        if terms.update(model, q, &zero).is_err() {
            return Ok(f64::INFINITY);
        }
        let mut w = WrenchEstimator::new(&cfg.wrench, model)?;
        let est = w.step(model, terms.data(), &zero, &contact);
        Ok(est.iter().map(|e| e.diag.sigma_min / e.diag.sigma_max).fold(f64::INFINITY, f64::min))
    };
    let mut best = (f64::INFINITY, model.neutral());
    for &iq in &chain {
        let mut q = model.neutral();
        let (mut centre, mut width, mut steps) = (0.0, std::f64::consts::PI, 2000);
        for _ in 0..3 {
            let mut local = (f64::INFINITY, centre);
            for s in 0..=steps {
                q[iq] = centre - width + 2.0 * width * s as f64 / steps as f64;
                let r = ratio(&q)?;
                if r < local.0 {
                    local = (r, q[iq]);
                }
            }
            (centre, width, steps) = (local.1, 4.0 * width / steps as f64, 200);
            q[iq] = centre;
            if local.0 < best.0 {
                best = (local.0, q.clone());
            }
        }
    }
    Ok((best.0 < cfg.wrench.rank_tolerance).then_some(best.1))
}

/// Times every stage for `model` with `cfg` over `ticks` ticks.
pub fn bench(model: &Model, cfg: &PipelineConfig, ticks: usize) -> Result<BenchReport, ConfigError> {
    let machine = stalls(1.0);
    let ts = cfg.ts;
    let n = 4096;
    let st = stream(model, ts, n);
    let mut stages = BTreeMap::new();
    let mut data = Data::new(model);
    let a = vec![0.1; model.nv];
    // Dynamics.
    stages.insert(
        "dynamics.crba".into(),
        time(ticks, 16, |k| {
            black_box(crba(model, &mut data, &st.q[k % n]).map(|m| m[(0, 0)]).ok());
        }),
    );
    stages.insert(
        "dynamics.rnea".into(),
        time(ticks, 16, |k| {
            black_box(rnea(model, &mut data, &st.q[k % n], &st.v[k % n], &a).map(|t| t[0]).ok());
        }),
    );
    stages.insert(
        "dynamics.nonlinear_effects".into(),
        time(ticks, 16, |k| {
            black_box(nonlinear_effects(model, &mut data, &st.q[k % n], &st.v[k % n]).map(|t| t[0]).ok());
        }),
    );
    stages.insert(
        "dynamics.gravity".into(),
        time(ticks, 16, |k| {
            black_box(gravity(model, &mut data, &st.q[k % n]).map(|t| t[0]).ok());
        }),
    );
    stages.insert(
        "dynamics.coriolis_matrix".into(),
        time(ticks, 8, |k| {
            black_box(coriolis_matrix(model, &mut data, &st.q[k % n], &st.v[k % n]).map(|c| c[(0, 0)]).ok());
        }),
    );
    let frames: Vec<usize> = cfg
        .wrench
        .feet
        .iter()
        .chain(cfg.wrench.hypotheses.iter().map(|h| &h.frame))
        .filter_map(|f| model.frame_id(f))
        .collect();
    let mut jac = Matrix6xX::zeros(model.nv);
    stages.insert(
        format!("dynamics.jacobians ({} frames)", frames.len()),
        time(ticks, 16, |k| {
            let _ = compute_joint_jacobians(model, &mut data, &st.q[k % n]);
            for &f in &frames {
                let _ = frame_jacobian(model, &data, f, ReferenceFrame::LocalWorldAligned, &mut jac);
            }
            black_box(jac[(0, 0)]);
        }),
    );
    let mut terms = Terms::with_need(model, TermsNeed::Momentum);
    stages.insert(
        "terms_update (p, n, g in O(n): momentum observers)".into(),
        time(ticks, 8, |k| {
            black_box(terms.update(model, &st.q[k % n], &st.v[k % n]).is_ok());
        }),
    );
    let mut terms = Terms::new(model);
    stages.insert(
        "terms_update (M, p, n, h: MBKO, direct)".into(),
        time(ticks, 8, |k| {
            black_box(terms.update(model, &st.q[k % n], &st.v[k % n]).is_ok());
        }),
    );
    // Estimators, on the terms of one state.
    let _ = terms.update(model, &st.q[7], &st.v[7]);
    let feet: Vec<&str> = cfg.wrench.feet.iter().map(String::as_str).collect();
    let mut roles = DofRoles::from_tree(model, &feet, None)?;
    for &k in &cfg.mode_rule.arm_dofs {
        roles.roles[k] = Role::Arm;
    }
    let mbo = MboConfig { ts, gains: defaults::MBO_GAINS.expand(&roles) };
    let mut ests: Vec<(&str, Estimator)> = vec![
        ("estimator.mbo", Estimator::ContinuousMbo(ContinuousMbo::new(&mbo, model.nv)?)),
        ("estimator.discrete_mbo", Estimator::DiscreteMbo(DiscreteMbo::new(&mbo, model.nv)?)),
        (
            "estimator.mbo_r3",
            Estimator::HigherOrderMbo(HigherOrderMbo::new(&defaults::third_order(&roles, ts), model.nv)?),
        ),
        ("estimator.mbko", Estimator::Mbko(Mbko::new(&defaults::mbko(&roles, ts), model.nv)?)),
        (
            "estimator.mbko_downdate",
            Estimator::Mbko(Mbko::new(
                &MbkoConfig { covariance_update: CovarianceUpdate::Downdate, ..defaults::mbko(&roles, ts) },
                model.nv,
            )?),
        ),
        (
            "estimator.direct",
            Estimator::Direct(DirectEstimator::new(&DirectConfig { ts, ..Default::default() }, model.nv)?),
        ),
    ];
    let mut mbko_kernels = String::new();
    for (name, e) in ests.iter_mut() {
        let kalman = name.contains("mbko");
        let batch = if kalman { 1 } else { 32 };
        let ticks = if kalman { ticks.min(5000) } else { ticks };
        stages.insert(
            name.to_string(),
            time(ticks, batch, |k| {
                black_box(e.step(&EstimatorInput { terms: &terms, tau: &st.tau[k % n], gap: false })[0]);
            }),
        );
        if let (Estimator::Mbko(k), "estimator.mbko") = (&*e, *name) {
            mbko_kernels = format!("{:?}", k.kernel_level());
        }
        if kalman {
            // A tick across lost ticks (inputs interpolated by the pipeline's bridge): the
            // last measured tick's gain, O(N²).
            stages.insert(
                format!("{name} (bridged tick)"),
                time(ticks, batch, |k| {
                    black_box(e.step_bridged(&EstimatorInput { terms: &terms, tau: &st.tau[k % n], gap: false })[0]);
                }),
            );
        }
    }
    // Wrench.
    let mut wrench = WrenchEstimator::new(&cfg.wrench, model)?;
    let contact = vec![true; cfg.wrench.feet.len()];
    let tau_hat: Vec<f64> = (0..model.nv).map(|i| 0.1 * (i as f64).sin()).collect();
    stages.insert(
        format!("wrench ({} hypotheses)", cfg.wrench.hypotheses.len()),
        time(ticks, 8, |_| {
            black_box(wrench.step(model, terms.data(), &tau_hat, &contact)[0].force[0]);
        }),
    );
    // Steps 2-4, per stage.
    let mut bp = BandPass::<3>::new(&cfg.band)?;
    stages.insert(
        "filter.band_pass (3 components)".into(),
        time(ticks, 64, |k| {
            black_box(bp.step(&st.force[k % n])[0]);
        }),
    );
    let spc = match &cfg.filter {
        bumper_pipeline::pipeline::FilterChoice::Spectral(s) => *s,
        _ => SpectralConfig::thesis(ts),
    };
    let mut sp = SpectralFilter::<3>::new(&spc)?;
    stages.insert(
        format!("filter.spectral (3 components, N_w = {})", sp.window_len()),
        time(ticks, 64, |k| {
            black_box(sp.step(&st.force[k % n])[0]);
        }),
    );
    let dofs: Vec<usize> = (0..model.nv).filter(|&k| !matches!(roles.roles[k], Role::Base(_))).collect();
    let mut vt = VelocityThreshold::new(&VelocityThresholdConfig {
        ts,
        b_stat: defaults::VELOCITY_B_STAT,
        gains: vec![defaults::VELOCITY_K_ARM; dofs.len()],
        qdot_max: vec![0.3; dofs.len()],
        lowpass_hz: 3.0,
    })?;
    let qd: Vec<f64> = dofs.iter().map(|&k| st.v[3][k]).collect();
    stages.insert(
        format!("threshold.velocity ({} joints)", dofs.len()),
        time(ticks, 64, |_| {
            black_box(vt.step(&qd)[0]);
        }),
    );
    let mut sg = SigmaThreshold::new(&SigmaThresholdConfig {
        ts,
        b_stat: defaults::SIGMA_B_STAT,
        c: defaults::SIGMA_C,
        sigma_max: defaults::SIGMA_MAX,
        f_sigma: defaults::SIGMA_F_CAP,
        window: (defaults::SIGMA_WINDOW_S / ts).round() as usize,
        lowpass_hz: 3.0,
    })?;
    stages.insert(
        "threshold.sigma".into(),
        time(ticks, 64, |k| {
            black_box(sg.step(&st.force[k % n])[0]);
        }),
    );
    let mut det = TimeSpanDetector::new(&cfg.detector)?;
    let b = cfg.thresholds.stance;
    let mut bp2 = BandPass::<3>::new(&cfg.band)?;
    let filtered: Vec<[f64; 3]> = st.force.iter().map(|f| bp2.step(f)).collect();
    stages.insert(
        "detector.time_span".into(),
        time(ticks, 64, |k| {
            black_box(det.step(&filtered[k % n], &b).epsilon);
        }),
    );
    let mut iso = Isolator::new(&cfg.isolation, model)?;
    stages.insert(
        format!("isolation ({} joints)", cfg.isolation.thresholds.len()),
        time(ticks, 64, |k| {
            black_box(iso.step(&tau_hat, k % 1000 > 800));
        }),
    );
    let mut id = Identifier::new(ts, cfg.identification_hz)?;
    stages.insert(
        "identification".into(),
        time(ticks, 64, |k| {
            black_box(id.step(&st.force[k % n], k % 1000 > 800).magnitude);
        }),
    );
    let mut ev = EventStage::new(cfg, model)?;
    let nh = cfg.wrench.hypotheses.len();
    let forces: Vec<Vec<[f64; 3]>> = st.force.iter().map(|f| vec![*f; nh]).collect();
    stages.insert(
        "steps_2_to_4 (filters..identification)".into(),
        time(ticks, 32, |k| {
            black_box(ev.step(k as f64 * ts, Mode::Stance, &forces[k % n], &tau_hat, &[]));
        }),
    );
    // The whole tick, call by call; then the same with interference filtered out: five identical
    // pipelines get the same inputs (so they do the same work tick by tick) and each tick counts
    // with the fastest of the five — what is left is the pipeline's own tail (diagnostics
    // refreshes, contact changes), not the machine's (interrupts, other processes).
    let input = |k: usize| TickInput {
        t: k as f64 * ts,
        q: &st.q[k % n],
        v: &st.v[k % n],
        tau: &st.tau[k % n],
        vdes: &[],
        contact: &contact,
        mode: Some(Mode::Stance),
        ft: None,
        gap: false,
    };
    let mut replicas = (0..5).map(|_| Pipeline::new(cfg, model)).collect::<Result<Vec<_>, _>>()?;
    let mut v = Vec::with_capacity(ticks);
    for k in 0..ticks {
        let mut best = f64::INFINITY;
        for pipe in replicas.iter_mut() {
            let t = Instant::now();
            black_box(pipe.step(&input(k)).len());
            best = best.min(t.elapsed().as_nanos() as f64);
        }
        // The first ticks (cold start: eigen-decompositions for the contact set) are kept.
        v.push(best);
    }
    stages.insert("pipeline (per tick: fastest of 5 identical replicas)".into(), quantiles(v));
    let mut pipe = Pipeline::new(cfg, model)?;
    stages.insert(
        "pipeline".into(),
        time(ticks, 1, |k| {
            black_box(pipe.step(&input(k)).len());
        }),
    );
    // Cold caches: 8 MiB written between ticks (more than any core's L1 + L2) — the pipeline's
    // data and code come from the last-level cache or memory, the worst a loop sharing its core
    // with other work sees.
    // These rows take wall time (the rate rows T_s per tick): at most 2,000 ticks each.
    let apart = ticks.min(2000);
    let mut junk = vec![0u8; 8 << 20];
    let mut k0 = ticks;
    let sweep = || {
        for x in junk.iter_mut().step_by(64) {
            *x = x.wrapping_add(1);
        }
        black_box(&junk);
    };
    stages.insert(
        "pipeline (8 MiB written between ticks: caches cold)".into(),
        time_each(apart, sweep, |k| {
            black_box(pipe.step(&input(k0 + k)).len());
        }),
    );
    k0 += apart;
    // The tick after a hole as long as the pipeline bridges (defaults::BRIDGE_MAX_S): the
    // estimator steps through every missing tick first, so this is the longest tick of a
    // stream that loses ticks but not the stream.
    let hole = ((defaults::BRIDGE_MAX_S / ts).round() as usize).min(defaults::BRIDGE_MAX_TICKS as usize);
    stages.insert(
        format!("pipeline (the tick after {hole} lost ticks: bridged)"),
        time_each(
            apart,
            || {},
            |k| {
                black_box(pipe.step(&input(k0 + k * (hole + 1))).len());
            },
        ),
    );
    k0 += apart * (hole + 1);
    // The ticks at which the feet's contact set changes (a trot changes it several times a
    // second): the wrench's singular-value diagnostics are refreshed by inverse and power
    // iterations for a set seen before, and computed exactly from the extreme eigenpairs of the
    // stacked Jacobian's Gram matrix the first time a set is seen.
    let (rows, next) = contact_change_rows(cfg, model, &input, k0, apart)?;
    stages.extend(rows);
    k0 = next;
    // A stance leg held at its singularity (a straight knee): a hypothesis's stack is
    // rank-deficient at every tick, and its truncated pseudo-inverse needs the eigenvalues of the
    // Gram matrix below the cut and their subspace.
    if let Some(q) = singular_leg_pose(cfg, model)? {
        let zero = vec![0.0; model.nv];
        let mut pipe = Pipeline::new(cfg, model)?;
        stages.insert(
            "pipeline (a stance leg at its singularity: a rank-deficient stack)".into(),
            time(apart, 1, |k| {
                black_box(pipe.step(&TickInput { q: &q, v: &zero, ..input(k0 + k) }).len());
            }),
        );
        k0 += apart;
    }
    // At the control rate: one tick every T_s, as a control loop calls it, with the thread
    // spinning (a real-time loop polling its clock) or sleeping between ticks. The caches, the
    // branch predictors and the vector units' power state then start each tick colder than in
    // the back-to-back rows above.
    let period = std::time::Duration::from_secs_f64(ts);
    for (name, sleep) in [("spinning", false), ("sleeping", true)] {
        let mut next = Instant::now();
        let wait = || {
            next += period;
            if sleep {
                std::thread::sleep(next.saturating_duration_since(Instant::now()));
            } else {
                while Instant::now() < next {
                    std::hint::spin_loop();
                }
            }
        };
        let timing = time_each(apart, wait, |k| {
            black_box(pipe.step(&input(k0 + k)).len());
        });
        stages.insert(format!("pipeline (one tick per T_s = {:.1} ms, {name} between)", ts * 1e3), timing);
        k0 += apart;
    }
    Ok(BenchReport { robot: model.name.clone(), nv: model.nv, stages, machine, mbko_kernels })
}

/// Ticks read ahead of the replay in [`replay`] (the reading is not timed; memory stays bounded
/// for logs of any length).
pub const REPLAY_CHUNK: usize = 1 << 13;

/// One kind of tick in a replayed log ([`ReplayReport::kinds`]).
#[derive(Clone, Debug, Serialize)]
pub struct KindTiming {
    /// Ticks of this kind.
    pub ticks: u64,
    /// Median, p99, p99.9 (ns).
    pub timing: Timing,
    /// The longest (ns).
    pub max_ns: f64,
}

/// A tick among the slowest of a replayed log.
#[derive(Clone, Debug, Serialize)]
pub struct SlowTick {
    /// Its time in the log (s).
    pub t: f64,
    /// Its place in the log: the n-th tick read, from 1.
    pub tick: u64,
    /// How long `Pipeline::step` took (ns).
    pub ns: f64,
    /// Its kind ([`ReplayReport::kinds`]).
    pub kind: String,
}

/// `bumper bench --log`: a log replayed through the pipeline tick by tick, each
/// `Pipeline::step` timed, with the inputs read ahead in chunks of [`REPLAY_CHUNK`] ticks — the
/// latencies a control loop would see on this robot's own stream (contact changes, lost ticks,
/// singular poses as they occur in it), on this machine.
#[derive(Clone, Debug, Serialize)]
pub struct ReplayReport {
    /// The log's name.
    pub file: String,
    /// Ticks stepped.
    pub ticks: u64,
    /// Every tick.
    pub all: KindTiming,
    /// By kind, each tick counted once, in this order of precedence: `skipped` (not used: a
    /// duplicate, a non-finite or corrupt input), `re-anchored` (after a long gap), `bridged`
    /// (after a short one), `warming up`, `contact change` (`Pipeline::contact_set` changed: a
    /// touchdown, or a lifted foot's hold ran out), `rank-deficient` (some hypothesis's stack),
    /// `ordinary`.
    pub kinds: BTreeMap<String, KindTiming>,
    /// The slowest ticks, slowest first (at most 5).
    pub slowest: Vec<SlowTick>,
    /// The first tick's time (ns): the first call of `Pipeline::step` in this process, which
    /// also pays for the code's first run (page faults, cold caches and branch predictors) and
    /// the first contact set's factorisations. 0 for a log without rows.
    pub first_tick_ns: f64,
    /// Whether the pipeline was warmed up on the log's first row before the replay
    /// (`Pipeline::warm_up`, `bumper bench --log LOG --warm-up`).
    pub warmed_up: bool,
    /// The machine's stalls, measured before the replay (the floor under every tail).
    pub machine: Stalls,
    /// Page faults (minor and major) the replaying thread took while stepping: over the timed
    /// loops (the steps and their bookkeeping, into buffers touched before; not the reading
    /// ahead), and in the first tick alone. `None` where the kernel does not count them per
    /// thread (`/proc/thread-self/stat`, Linux). A page fault costs microseconds: a loop with
    /// deadlines wants none after its start-up ([`Pipeline::warm_up`] takes the first tick's).
    pub page_faults: Option<PageFaults>,
}

/// [`ReplayReport::page_faults`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct PageFaults {
    /// Over every timed loop.
    pub stepping: u64,
    /// In the first tick.
    pub first_tick: u64,
}

/// The calling thread's page faults, minor and major (fields 10 and 12 of
/// `/proc/thread-self/stat`), read without allocating: the file stays open (it names the thread
/// that opened it) and is read again from its start into a buffer on the stack, so that reading
/// the count takes no page fault of its own.
struct FaultCounter {
    #[cfg(unix)]
    stat: std::fs::File,
}

impl FaultCounter {
    /// `None` where the kernel does not count page faults per thread.
    fn open() -> Option<FaultCounter> {
        #[cfg(unix)]
        {
            let c = FaultCounter { stat: std::fs::File::open("/proc/thread-self/stat").ok()? };
            c.read().map(|_| c)
        }
        #[cfg(not(unix))]
        None
    }

    fn read(&self) -> Option<u64> {
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileExt;
            let mut buf = [0u8; 4096];
            let n = self.stat.read_at(&mut buf, 0).ok()?;
            let stat = std::str::from_utf8(buf.get(..n)?).ok()?;
            // The command name (field 2) is in parentheses and may hold spaces: count after the
            // last ')'.
            let mut rest = stat.get(stat.rfind(')')? + 1..)?.split_ascii_whitespace();
            let minor: u64 = rest.nth(7)?.parse().ok()?;
            let major: u64 = rest.nth(1)?.parse().ok()?;
            Some(minor + major)
        }
        #[cfg(not(unix))]
        None
    }
}

/// The kinds of [`ReplayReport::kinds`], in their order of precedence.
const KINDS: [&str; 7] =
    ["skipped", "re-anchored", "bridged", "warming up", "contact change", "rank-deficient", "ordinary"];

fn kind_timing(v: Vec<f64>) -> KindTiming {
    let ticks = v.len() as u64;
    let max_ns = v.iter().copied().fold(0.0, f64::max);
    KindTiming { ticks, timing: quantiles(v), max_ns }
}

/// Replays `reader`'s log through a new pipeline for `cfg` and times every tick
/// ([`ReplayReport`]); a bad row ends it with the reader's error (file and line named).
pub fn replay(
    mut reader: bumper_io::LogReader,
    model: &Model,
    cfg: &PipelineConfig,
    warm_up: bool,
) -> Result<ReplayReport, RunError> {
    let has_mode = select_columns(&mut reader, cfg);
    let machine = stalls(1.0);
    let mut pipe = Pipeline::new(cfg, model)?;
    let mut contacts = ContactMap::new(&reader, cfg);
    let mut chunk: Vec<bumper_io::Sample> = Vec::new();
    // Per kind, each tick's time (ns in an f32: 4 bytes a tick, for logs of millions of ticks).
    let mut by_kind: Vec<Vec<f32>> = vec![Vec::new(); KINDS.len()];
    let mut slowest: Vec<SlowTick> = Vec::with_capacity(6);
    let mut ticks = 0u64;
    let mut first_tick_ns = 0.0;
    let mut set: Vec<bool> = pipe.contact_set().to_vec();
    // This chunk's tick times and kinds, written in the timed loop. Filled with a value that is
    // not zero, so that its pages are touched here (a zeroed allocation's are mapped only when
    // first written) and the loop's own stores take no page fault.
    let mut times: Vec<(f32, u8)> = vec![(f32::NAN, u8::MAX); REPLAY_CHUNK];
    let counter = FaultCounter::open();
    let count = || counter.as_ref().and_then(FaultCounter::read);
    let mut faults = counter.as_ref().map(|_| PageFaults::default());
    let mut more = true;
    while more {
        let mut filled = 0;
        while filled < REPLAY_CHUNK {
            if filled == chunk.len() {
                chunk.push(reader.new_sample(model));
            }
            if !reader.next_into(&mut chunk[filled])? {
                more = false;
                break;
            }
            filled += 1;
        }
        if let (true, 0, Some(s)) = (warm_up, ticks, chunk[..filled].first()) {
            let contact = contacts.apply(&s.contact);
            pipe.warm_up(&tick_input(s, contact, has_mode));
        }
        let chunk_start = ticks;
        let faults_before = count();
        for (s, slot) in chunk[..filled].iter().zip(times.iter_mut()) {
            let before = pipe.stats();
            set.copy_from_slice(pipe.contact_set());
            let contact = contacts.apply(&s.contact);
            let input = tick_input(s, contact, has_mode);
            let first = (ticks == 0).then(count).flatten();
            let clock = Instant::now();
            pipe.step(&input);
            // Kept as f32 (exact below 16.7 ms), the slowest ticks' too.
            let ns = f64::from(clock.elapsed().as_nanos() as f32);
            if ticks == 0 {
                first_tick_ns = ns;
                if let (Some(f), Some(a), Some(b)) = (faults.as_mut(), first, count()) {
                    f.first_tick = b.saturating_sub(a);
                }
            }
            ticks += 1;
            let after = pipe.stats();
            let status = pipe.status();
            let k = match status {
                _ if !status.used() => 0,
                TickStatus::Reanchored => 1,
                TickStatus::Bridged => 2,
                TickStatus::WarmingUp => 3,
                _ if pipe.contact_set() != set.as_slice() => 4,
                _ if after.rank_deficient > before.rank_deficient => 5,
                _ => 6,
            };
            *slot = (ns as f32, k as u8);
        }
        if let (Some(f), Some(a), Some(b)) = (faults.as_mut(), faults_before, count()) {
            f.stepping += b.saturating_sub(a);
        }
        // Outside the timed loop: the times by kind, and the slowest ticks.
        for (i, (&(ns32, k), s)) in times.iter().zip(&chunk[..filled]).enumerate() {
            let (ns, k) = (f64::from(ns32), usize::from(k));
            by_kind[k].push(ns32);
            if slowest.len() < 5 || slowest.last().is_some_and(|l| ns > l.ns) {
                let at = slowest.iter().position(|x| ns > x.ns).unwrap_or(slowest.len());
                let tick = chunk_start + i as u64 + 1;
                slowest.insert(at, SlowTick { t: s.t, tick, ns, kind: KINDS[k].into() });
                slowest.truncate(5);
            }
        }
    }
    let widen = |v: &[f32]| v.iter().map(|&x| f64::from(x)).collect::<Vec<f64>>();
    let mut kinds = BTreeMap::new();
    for (v, name) in by_kind.iter().zip(KINDS) {
        if !v.is_empty() {
            kinds.insert(name.to_string(), kind_timing(widen(v)));
        }
    }
    let all = kind_timing(by_kind.iter().flat_map(|v| widen(v)).collect());
    Ok(ReplayReport {
        file: reader.file().to_string(),
        ticks,
        all,
        kinds,
        slowest,
        first_tick_ns,
        warmed_up: warm_up,
        machine,
        page_faults: faults,
    })
}

impl ReplayReport {
    /// A text table.
    pub fn to_text(&self) -> String {
        let mut s = format!(
            "bumper bench --log {}: {} ticks replayed (read ahead {} at a time), ns per Pipeline::step\n\
             {:<16} {:>9} {:>10} {:>10} {:>10} {:>10}\n",
            self.file, self.ticks, REPLAY_CHUNK, "ticks", "count", "median", "p99", "p99.9", "max"
        );
        let row = |s: &mut String, name: &str, k: &KindTiming| {
            s.push_str(&format!(
                "{name:<16} {:>9} {:>10.0} {:>10.0} {:>10.0} {:>10.0}\n",
                k.ticks, k.timing.median_ns, k.timing.p99_ns, k.timing.p999_ns, k.max_ns
            ));
        };
        row(&mut s, "all", &self.all);
        for name in KINDS {
            if let Some(k) = self.kinds.get(name) {
                row(&mut s, name, k);
            }
        }
        s.push_str(&format!(
            "first tick: {:.1} us ({})\n",
            self.first_tick_ns / 1e3,
            if self.warmed_up {
                "after Pipeline::warm_up on the first row"
            } else {
                "the process's first run of the code"
            }
        ));
        match self.page_faults {
            Some(f) => s.push_str(&format!(
                "page faults while stepping: {} ({} in the first tick)\n",
                f.stepping, f.first_tick
            )),
            None => s.push_str("page faults while stepping: not counted here (no /proc/thread-self/stat)\n"),
        }
        s.push_str("slowest ticks:");
        for t in &self.slowest {
            s.push_str(&format!(" {:.1} us at t = {:.4} s (tick {}, {});", t.ns / 1e3, t.t, t.tick, t.kind));
        }
        let m = &self.machine;
        s.push_str(&format!(
            "\nmachine: a thread reading the clock lost the CPU for more than 15 us {:.0} times per second \
             (more than 5 us: {:.0}/s; longest {:.0} us): single slow ticks of every kind can be the machine's\n",
            m.over_15us_per_s, m.over_5us_per_s, m.max_us
        ));
        s
    }
}
