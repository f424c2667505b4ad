//! `bumper compare`: the thesis's method comparisons (Paper 1 Sec. VI, Table II; Paper 2
//! Table II; Figs. 6–9) on the same logs.
//!
//! Every variant changes one choice of the base configuration: the torque estimator (with the
//! thesis's detection), the filter (band-pass vs the frequency-domain filter with a rectangular
//! or half-Hann window, with the conventional detector as in Paper 1), the threshold kind
//! (constant, Eq. (15), Eq. (16)), and the detector (conventional vs time-span). Identification
//! vs the raw observer force is reported in every row (`raw` columns). Fairness: the constant
//! thresholds of each variant are tuned by the same rule ([`crate::tune`]) on the tuning logs and
//! the metrics come from the held-apart validation logs; the dynamic thresholds keep their
//! Table D-7/D-8 parameters.

use bumper_io::config::{
    ConfigFile, DetectorKind, EstimatorKind, FilterKind, IsolationMethodKind, ThresholdKind, WindowKind,
};

/// A named configuration.
#[derive(Clone, Debug)]
pub struct Variant {
    /// Group ("estimator", "filter", "threshold", "detector", "trot", "identification", "isolation").
    pub group: &'static str,
    /// Label.
    pub name: String,
    /// The configuration.
    pub file: ConfigFile,
    /// Whether its constant thresholds are tuned.
    pub tune: bool,
}

/// The variants of `base`.
pub fn variants(base: &ConfigFile) -> Vec<Variant> {
    let mut out = Vec::new();
    let mk = |group: &'static str, name: &str, f: &dyn Fn(&mut ConfigFile)| {
        let mut file = base.clone();
        f(&mut file);
        let tune = file.thresholds.kind == ThresholdKind::Constant;
        Variant { group, name: name.into(), file, tune }
    };
    for (name, k) in [
        ("continuous MBO", EstimatorKind::Mbo),
        ("discrete MBO", EstimatorKind::DiscreteMbo),
        ("3rd-order MBO", EstimatorKind::HigherOrder),
        ("MBKO", EstimatorKind::Mbko),
        ("direct", EstimatorKind::Direct),
        ("static direct", EstimatorKind::Static),
    ] {
        out.push(mk("estimator", name, &|f| {
            f.estimator.kind = k;
            // Mode-switched gains are the momentum observers' option only.
            if !k.switches_gains() {
                f.estimator.trot_gain = 0.0;
            }
        }));
    }
    out.push(mk("filter", "band-pass + conventional", &|f| f.detector.kind = DetectorKind::Conventional));
    for (name, w) in [
        ("DFT half-Hann + conventional", WindowKind::HalfHann),
        ("DFT rectangular + conventional", WindowKind::Rectangular),
    ] {
        out.push(mk("filter", name, &|f| {
            f.filter.kind = FilterKind::Spectral;
            f.filter.spectral.window = w;
            f.detector.kind = DetectorKind::Conventional;
        }));
    }
    out.push(mk("threshold", "dynamic on q̇_des (Eq. 15)", &|f| f.thresholds.kind = ThresholdKind::Velocity));
    out.push(mk("threshold", "dynamic on σ (Eq. 16)", &|f| f.thresholds.kind = ThresholdKind::Sigma));
    // Bumper's additions beside the thesis's rules: the detector's T_no2peaks on the collision's
    // own axis (the other setting than the base configuration's), the other isolation method.
    let on_axis = !base.detector.no2peaks_on_axis;
    out.push(mk(
        "detector",
        if on_axis { "T_no2peaks on the collision's axis" } else { "T_no2peaks on all three axes" },
        &|f| f.detector.no2peaks_on_axis = on_axis,
    ));
    // The release window (the other setting than the base's: T_no2peaks, or off).
    let window = if base.detector.release_window == 0.0 { base.detector.t_no2peaks } else { 0.0 };
    out.push(mk("detector", if window > 0.0 { "release window T_no2peaks" } else { "no release window" }, &|f| {
        f.detector.release_window = window
    }));
    // The trotting observer gain with the trotting look-back (the other setting than the base's:
    // on at 25 /s and 0.5 s, or off).
    let trot_on = base.estimator.trot_gain == 0.0;
    out.push(mk(
        "trot",
        if trot_on {
            "one gain 25 /s while trotting + 0.5 s look-back"
        } else {
            "thesis gains while trotting, no look-back"
        },
        &|f| {
            f.estimator.trot_gain = if trot_on { 25.0 } else { 0.0 };
            f.identification.lookback_trot_s = if trot_on { 0.5 } else { 0.0 };
        },
    ));
    // The identification's force low-pass (the other setting than the base's: 10 Hz, or off).
    let lowpass = if base.identification.force_lowpass_hz == 0.0 { 10.0 } else { 0.0 };
    out.push(mk(
        "identification",
        if lowpass > 0.0 { "F_c low-passed at 10 Hz before its peak" } else { "F_c as in Eq. (6), no low-pass" },
        &|f| f.identification.force_lowpass_hz = lowpass,
    ));
    // Bumper's addition beside the thesis's rule (the base configuration's isolation).
    let other = match base.isolation.method {
        IsolationMethodKind::JointTorques => ("isolation by residual", IsolationMethodKind::Residual),
        IsolationMethodKind::Residual | IsolationMethodKind::ResidualChain => {
            ("isolation by joint torques", IsolationMethodKind::JointTorques)
        }
    };
    out.push(mk("isolation", other.0, &|f| f.isolation.method = other.1));
    out
}

/// Appendix E-1-2: detection on the band-passed estimated *joint torques* of the isolation joints
/// (the arm's) instead of on the wrench forces — a collision while any |τ̂'_j| exceeds its
/// isolation threshold (conventional detector, the detection band, the detector's warm-up).
/// Returns the log's result with these events (body "arm"; peak: the arm hypothesis's |F_c|).
pub fn torque_detection(
    src: &crate::batch::LogSource,
    model: &bumper_dynamics::Model,
    cfg: &bumper_pipeline::PipelineConfig,
    read: &bumper_io::ReadOptions,
    opts: &crate::runner::RunOptions,
) -> Result<crate::runner::LogResult, crate::runner::RunError> {
    use bumper_pipeline::pipeline::{CollisionEvent, Pipeline};
    let mut reader = src.open(model, read)?;
    let mut s = reader.new_sample(model);
    let mut pipe = Pipeline::new(cfg, model)?;
    let has_mode = reader.has_mode();
    let has_gt = reader.has_ground_truth();
    let mut contacts = crate::runner::ContactMap::new(&reader, cfg);
    let thr = &cfg.isolation.thresholds;
    let mut gt = bumper_io::GtIntervals::new(opts.gt_threshold, opts.gt_merge);
    let mut events = Vec::new();
    let mut current: Option<(CollisionEvent, f64)> = None;
    let mut t0 = None;
    while reader.next_into(&mut s)? {
        let contact = contacts.apply(&s.contact);
        let out = pipe.step(&crate::runner::tick_input(&s, contact, has_mode));
        let fc = out.first().map_or(0.0, |o| crate::runner::norm(&o.force));
        // The isolation stage's band-passed joint torques against its thresholds.
        let mut hit = pipe.isolation_torques().iter().zip(thr).any(|(y, b)| y.abs() > *b);
        let start = *t0.get_or_insert(s.t);
        hit &= s.t - start >= cfg.detector.warmup;
        let gt_mag = s.gt.as_ref().map_or(f64::NAN, |g| crate::runner::norm(&g.force));
        match (&mut current, hit) {
            (None, true) => {
                current = Some((
                    CollisionEvent {
                        start: s.t,
                        end: s.t,
                        peak_force: fc,
                        peak_raw: fc,
                        peak_observer: fc,
                        ..Default::default()
                    },
                    gt_mag,
                ))
            }
            (Some((e, _)), true) => {
                e.end = s.t;
                e.peak_force = e.peak_force.max(fc);
                e.peak_raw = e.peak_force;
                e.peak_observer = e.peak_force;
            }
            (Some(_), false) => {
                if let Some((e, g)) = current.take() {
                    events.push(crate::runner::DetectedEvent { event: e, body: "arm".into(), gt_force_at_start: g });
                }
            }
            (None, false) => {}
        }
        if let Some(g) = &s.gt {
            gt.push(s.t, g);
        }
    }
    if let Some((e, g)) = current.take() {
        events.push(crate::runner::DetectedEvent { event: e, body: "arm".into(), gt_force_at_start: g });
    }
    let st = pipe.stats();
    Ok(crate::runner::LogResult {
        file: reader.file().to_string(),
        events,
        ground_truth: has_gt.then(|| gt.finish()),
        bodies: vec!["arm".into()],
        ticks: reader.stats().rows,
        skipped: st.skipped_nonfinite,
        gaps: st.gaps,
        rank_deficient: st.rank_deficient,
        stats: st,
        noise: Default::default(),
        quiet_ticks: 0,
        quiet_alarm_ticks: 0,
        step_ns: 0,
        trace: None,
        feet_without_contact: Vec::new(),
    })
}

/// Keeps only the ground-truth collisions on `group` (by `bodies`) and the events overlapping
/// them or no collision at all, so that detection can be compared on one body's collisions.
pub fn restrict_to_group(r: &mut crate::runner::LogResult, bodies: &crate::metrics::BodyMap, group: &str) {
    let Some(gts) = r.ground_truth.as_mut() else { return };
    let all = gts.clone();
    gts.retain(|g| bodies.group_of(&g.link) == Some(group));
    let kept = gts.clone();
    r.events.retain(|e| {
        let on_kept = kept.iter().any(|g| e.event.start <= g.end && e.event.end >= g.start);
        let on_any = all.iter().any(|g| e.event.start <= g.end && e.event.end >= g.start);
        on_kept || !on_any
    });
}
