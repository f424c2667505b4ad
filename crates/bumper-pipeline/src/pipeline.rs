//! The composed collision event pipeline (Paper 1 Fig. 2, Paper 2 Fig. 2): one call per tick.
//!
//! Per tick: dynamics terms → `τ̂_ext` (any estimator, `τ_ft` added when an F/T sensor is
//! configured) → wrench per hypothesis (arm, base, …) → per hypothesis: filter (band-pass; while
//! trotting a 1 Hz low-pass first and the trotting band) → threshold of the current mode →
//! detector → the collision flag is the OR over hypotheses → isolation on the band-passed joint
//! torques → identification of the isolated body's hypothesis force → collision events (start,
//! end, body, peak |F_c|, direction at the peak), emitted when a collision ends.
//!
//! Everything is allocated in [`Pipeline::new`]; [`Pipeline::step`] does not allocate, never
//! fails, and skips (and counts) ticks whose inputs are not finite.

use crate::detect::{BandPass, BandPassConfig, Detection, Edge, LowPass, TimeSpanConfig, TimeSpanDetector};
use crate::error::ConfigError;
use crate::estimate::{ContinuousMbo, Estimator, EstimatorInput, MboConfig, TorqueEstimator};
use crate::ft::{FtConfig, FtSensor};
use crate::identify::{Identification, Identifier};
use crate::isolate::{BodyGroup, IsolationConfig, Isolator};
use crate::terms::Terms;
use crate::wrench::{WrenchConfig, WrenchEstimator};
use crate::{defaults, terms::DofRoles};
use bumper_dynamics::Model;
use nalgebra::DVector;

/// Operating mode of a tick (selects thresholds and the filter band).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Mode {
    /// Standing (also used when the mode is unknown).
    #[default]
    Stance,
    /// Standing, the arm moving.
    ArmMotion,
    /// Trotting.
    Trot,
}

/// Constant thresholds per mode (N, x/y/z), Table D-9.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeThresholds {
    /// Stance.
    pub stance: [f64; 3],
    /// Arm motion.
    pub arm_motion: [f64; 3],
    /// Trotting.
    pub trot: [f64; 3],
}

/// Configuration of the composed pipeline.
#[derive(Clone, Debug)]
pub struct PipelineConfig {
    /// Sampling time (s).
    pub ts: f64,
    /// Continuous MBO gains (the default estimator; see [`Pipeline::with_estimator`]).
    pub mbo: MboConfig,
    /// F/T sensor, if the robot has one.
    pub ft: Option<FtConfig>,
    /// Feet and hypotheses; the detector runs on every hypothesis.
    pub wrench: WrenchConfig,
    /// Band for stance and arm motion.
    pub band: BandPassConfig,
    /// Band while trotting.
    pub band_trot: BandPassConfig,
    /// Low-pass applied before the band-pass while trotting (Hz), the author's 1 Hz.
    pub trot_lowpass_hz: f64,
    /// Thresholds per mode.
    pub thresholds: ModeThresholds,
    /// Time-span detector.
    pub detector: TimeSpanConfig,
    /// Isolation (groups of joints); the group names must be hypothesis names, or the default.
    pub isolation: IsolationConfig,
    /// Identification low-pass (Hz), 0.5 in the thesis.
    pub identification_hz: f64,
}

impl PipelineConfig {
    /// The thesis's parameters (Tables D-6, D-9, D-10) for the bundled anymal-kinova.
    pub fn anymal_kinova(model: &Model, ts: f64) -> Result<PipelineConfig, ConfigError> {
        let roles: DofRoles = defaults::anymal_roles(model)?;
        Ok(PipelineConfig {
            ts,
            mbo: defaults::mbo(&roles, ts),
            ft: None,
            wrench: defaults::anymal_wrench(),
            band: BandPassConfig::stance(ts),
            band_trot: BandPassConfig::trot(ts),
            trot_lowpass_hz: 1.0,
            thresholds: ModeThresholds { stance: [1.8; 3], arm_motion: [4.0, 3.0, 6.5], trot: [12.7, 10.0, 7.5] },
            detector: TimeSpanConfig::thesis(ts),
            isolation: IsolationConfig {
                band: BandPassConfig::stance(ts),
                groups: vec![BodyGroup {
                    name: "arm".into(),
                    joints: (1..=6).map(|i| format!("j2s6s200_joint_{i}")).collect(),
                }],
                thresholds: vec![1.30, 3.50, 1.70, 0.075, 0.95, 0.16],
                default_group: "base".into(),
            },
            identification_hz: 0.5,
        })
    }
}

/// Per-hypothesis output of one tick.
#[derive(Clone, Debug, Default)]
pub struct HypothesisOutput {
    /// Estimated wrench force `F_ext` (N, world).
    pub force: [f64; 3],
    /// Filtered force `F'` (N).
    pub filtered: [f64; 3],
    /// Threshold in force (N).
    pub threshold: [f64; 3],
    /// Detector state.
    pub detection: Detection,
    /// Identification.
    pub identification: Identification,
    /// Stacked Jacobian rank-deficient at this tick.
    pub rank_deficient: bool,
}

/// A detected collision, emitted when it ends.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CollisionEvent {
    /// Start (s).
    pub start: f64,
    /// End (s).
    pub end: f64,
    /// Index of the isolated body group ([`Pipeline::body_names`]).
    pub body: usize,
    /// Peak |F_c| during the collision (N).
    pub peak_force: f64,
    /// Unit direction of F_c at the peak (world).
    pub direction: [f64; 3],
}

/// Counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PipelineStats {
    /// Ticks.
    pub ticks: u64,
    /// Ticks skipped for non-finite inputs.
    pub skipped_nonfinite: u64,
    /// Ticks after a time gap.
    pub gaps: u64,
    /// Ticks with a rank-deficient hypothesis.
    pub rank_deficient: u64,
    /// Collisions detected.
    pub collisions: u64,
}

/// One tick of input (model conventions, see bumper-dynamics).
#[derive(Clone, Copy, Debug)]
pub struct TickInput<'a> {
    /// Time (s).
    pub t: f64,
    /// Configuration (nq).
    pub q: &'a [f64],
    /// Velocity (nv).
    pub v: &'a [f64],
    /// `Sᵀ τ_m` (nv).
    pub tau: &'a [f64],
    /// Contact flags of the configured feet (empty: all in contact).
    pub contact: &'a [bool],
    /// Mode.
    pub mode: Mode,
    /// Raw F/T reading, if any.
    pub ft: Option<&'a [f64; 6]>,
    /// Ticks were lost before this one.
    pub gap: bool,
}

struct Hyp {
    band: BandPass<3>,
    band_trot: BandPass<3>,
    trot_lp: LowPass<3>,
    detector: TimeSpanDetector,
    identifier: Identifier,
}

/// The composed pipeline.
pub struct Pipeline {
    model: Model,
    terms: Terms,
    estimator: Estimator,
    ft: Option<FtSensor>,
    tau: DVector<f64>,
    wrench: WrenchEstimator,
    hyps: Vec<Hyp>,
    out: Vec<HypothesisOutput>,
    thresholds: ModeThresholds,
    isolator: Isolator,
    /// Hypothesis index per isolation group.
    group_hyp: Vec<usize>,
    in_collision: bool,
    peaks: Vec<(f64, [f64; 3])>,
    current: CollisionEvent,
    body: Option<usize>,
    last_event: Option<CollisionEvent>,
    stats: PipelineStats,
}

impl Pipeline {
    /// Builds every stage (all validation happens here).
    pub fn new(cfg: &PipelineConfig, model: &Model) -> Result<Pipeline, ConfigError> {
        let est = Estimator::ContinuousMbo(ContinuousMbo::new(&cfg.mbo, model.nv)?);
        Self::with_estimator(cfg, model, est)
    }

    /// As [`Pipeline::new`] with any torque estimator.
    pub fn with_estimator(cfg: &PipelineConfig, model: &Model, estimator: Estimator) -> Result<Pipeline, ConfigError> {
        let wrench = WrenchEstimator::new(&cfg.wrench, model)?;
        let mut hyps = Vec::new();
        for _ in &cfg.wrench.hypotheses {
            hyps.push(Hyp {
                band: BandPass::new(&cfg.band)?,
                band_trot: BandPass::new(&cfg.band_trot)?,
                trot_lp: LowPass::new(cfg.ts, cfg.trot_lowpass_hz)?,
                detector: TimeSpanDetector::new(&cfg.detector)?,
                identifier: Identifier::new(cfg.ts, cfg.identification_hz)?,
            });
        }
        for (what, b) in [
            ("stance", cfg.thresholds.stance),
            ("arm motion", cfg.thresholds.arm_motion),
            ("trot", cfg.thresholds.trot),
        ] {
            crate::detect::threshold::positive3(&format!("{what} thresholds"), &b)?;
        }
        let isolator = Isolator::new(&cfg.isolation, model)?;
        let names: Vec<String> = cfg.wrench.hypotheses.iter().map(|h| h.name.clone()).collect();
        let group_hyp = isolator
            .group_names()
            .iter()
            .map(|g| {
                names.iter().position(|n| n == g).ok_or_else(|| ConfigError::UnknownName {
                    what: "isolation group (must name a wrench hypothesis)".into(),
                    kind: "hypothesis",
                    name: g.clone(),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let ft = match &cfg.ft {
            Some(f) => Some(FtSensor::new(f, model)?),
            None => None,
        };
        Ok(Pipeline {
            terms: Terms::new(model),
            estimator,
            ft,
            tau: DVector::zeros(model.nv),
            out: vec![HypothesisOutput::default(); hyps.len()],
            hyps,
            wrench,
            thresholds: cfg.thresholds,
            isolator,
            group_hyp,
            in_collision: false,
            peaks: vec![(0.0, [0.0; 3]); cfg.wrench.hypotheses.len()],
            current: CollisionEvent::default(),
            body: None,
            last_event: None,
            stats: PipelineStats::default(),
            model: model.clone(),
        })
    }

    /// Names of the isolation body groups (the `body` of events indexes this).
    pub fn body_names(&self) -> &[String] {
        self.isolator.group_names()
    }

    /// Counters.
    pub fn stats(&self) -> PipelineStats {
        self.stats
    }

    /// The current estimate `τ̂_ext` (nv).
    pub fn tau_ext(&self) -> &DVector<f64> {
        self.estimator.estimate()
    }

    /// The per-hypothesis outputs of the last tick.
    pub fn outputs(&self) -> &[HypothesisOutput] {
        &self.out
    }

    /// The isolated body while in collision.
    pub fn isolated_body(&self) -> Option<usize> {
        self.body
    }

    /// One tick. Returns the per-hypothesis outputs; a collision that ended at this tick is
    /// available from [`Pipeline::take_event`].
    pub fn step(&mut self, input: &TickInput) -> &[HypothesisOutput] {
        self.stats.ticks += 1;
        self.stats.gaps += u64::from(input.gap);
        let finite = input.q.iter().chain(input.v).chain(input.tau).all(|x| x.is_finite());
        if !finite
            || input.q.len() != self.model.nq
            || input.v.len() != self.model.nv
            || input.tau.len() != self.model.nv
        {
            self.stats.skipped_nonfinite += 1;
            return &self.out;
        }
        if self.terms.update(&self.model, input.q, input.v).is_err() {
            self.stats.skipped_nonfinite += 1;
            return &self.out;
        }
        self.tau.copy_from_slice(input.tau);
        if let (Some(ft), Some(raw)) = (self.ft.as_mut(), input.ft) {
            let tft = ft.step(&self.model, self.terms.data(), raw);
            self.tau += tft;
        }
        let tau_hat =
            self.estimator.step(&EstimatorInput { terms: &self.terms, tau: self.tau.as_slice(), gap: input.gap });
        let est = self.wrench.step(&self.model, self.terms.data(), tau_hat.as_slice(), input.contact);
        let b = match input.mode {
            Mode::Stance => self.thresholds.stance,
            Mode::ArmMotion => self.thresholds.arm_motion,
            Mode::Trot => self.thresholds.trot,
        };
        let mut collision = false;
        for (i, (h, e)) in self.hyps.iter_mut().zip(est).enumerate() {
            let f = e.force;
            let fb = h.band.step(&f);
            let lp = h.trot_lp.step(&f);
            let ft = h.band_trot.step(&lp);
            let filtered = if input.mode == Mode::Trot { ft } else { fb };
            let det = h.detector.step(&filtered, &b);
            collision |= det.collision;
            let o = &mut self.out[i];
            o.force = f;
            o.filtered = filtered;
            o.threshold = b;
            o.detection = det;
            o.rank_deficient = e.diag.rank_deficient;
            self.stats.rank_deficient += u64::from(e.diag.rank_deficient);
        }
        for (h, o) in self.hyps.iter_mut().zip(self.out.iter_mut()) {
            o.identification = h.identifier.step(&o.force, collision);
        }
        let tau_hat = self.estimator.estimate();
        self.body = self.isolator.step(tau_hat.as_slice(), collision);
        // Events: peaks are tracked for every hypothesis; the event reports the isolated body's.
        if collision && !self.in_collision {
            self.current = CollisionEvent { start: input.t, end: input.t, ..Default::default() };
            for p in self.peaks.iter_mut() {
                *p = (0.0, [0.0; 3]);
            }
            self.stats.collisions += 1;
        }
        if collision {
            for (p, o) in self.peaks.iter_mut().zip(&self.out) {
                if o.identification.magnitude > p.0 {
                    *p = (o.identification.magnitude, o.identification.direction);
                }
            }
            self.current.body = self.body.unwrap_or(0);
            self.current.end = input.t;
            let (peak, dir) = self.peaks[self.group_hyp[self.current.body]];
            self.current.peak_force = peak;
            self.current.direction = dir;
        } else if self.in_collision {
            self.current.end = input.t;
            self.last_event = Some(self.current);
        }
        self.in_collision = collision;
        &self.out
    }

    /// The collision that ended most recently, once.
    pub fn take_event(&mut self) -> Option<CollisionEvent> {
        self.last_event.take()
    }

    /// In collision at the last tick, and the event so far.
    pub fn ongoing(&self) -> Option<CollisionEvent> {
        self.in_collision.then_some(self.current)
    }

    /// Edges of the hypotheses' detectors at the last tick (for diagnostics).
    pub fn edges(&self) -> impl Iterator<Item = Option<Edge>> + '_ {
        self.out.iter().map(|o| o.detection.edge)
    }
}

/// The documented rule for the mode when a log has no `mode` column (Paper 2 Sec. IV-B):
/// trotting while any foot has left the ground within the last `trot_hold` seconds; otherwise arm
/// motion while any arm joint's desired speed |q̇_des| exceeds `vdes_bound` (rad/s), held for
/// `arm_hold` seconds after the arm stops; otherwise stance.
#[derive(Clone, Debug)]
pub struct ModeRule {
    arm_dofs: Vec<usize>,
    vdes_bound: f64,
    trot_hold: u64,
    arm_hold: u64,
    since_swing: u64,
    since_arm: u64,
}

impl ModeRule {
    /// `arm_dofs`: velocity indices of the arm joints; durations in seconds at sampling time `ts`.
    pub fn new(
        arm_dofs: Vec<usize>,
        vdes_bound: f64,
        trot_hold: f64,
        arm_hold: f64,
        ts: f64,
    ) -> Result<Self, ConfigError> {
        crate::error::check_ts(ts)?;
        for (what, x) in [("arm |q̇_des| bound", vdes_bound), ("trot hold", trot_hold), ("arm hold", arm_hold)] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(ConfigError::OutOfRange {
                    what: format!("mode rule: {what}"),
                    value: x,
                    requirement: "must be finite and >= 0".into(),
                });
            }
        }
        Ok(ModeRule {
            arm_dofs,
            vdes_bound,
            trot_hold: (trot_hold / ts).round() as u64,
            arm_hold: (arm_hold / ts).round() as u64,
            since_swing: u64::MAX / 2,
            since_arm: u64::MAX / 2,
        })
    }

    /// The anymal-kinova defaults: arm joints `j2s6s200_joint_*`, 0.05 rad/s, 0.5 s, 0.5 s.
    pub fn anymal_kinova(model: &Model, ts: f64) -> Result<Self, ConfigError> {
        let arm = (1..=6)
            .map(|i| {
                let n = format!("j2s6s200_joint_{i}");
                model.joint_id(&n).map(|j| model.joints[j].idx_v).ok_or(ConfigError::UnknownName {
                    what: "mode rule".into(),
                    kind: "joint",
                    name: n,
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Self::new(arm, 0.05, 0.5, 0.5, ts)
    }

    /// One tick: contact flags of the feet and desired velocities (nv; empty when unknown).
    pub fn step(&mut self, contact: &[bool], vdes: &[f64]) -> Mode {
        self.since_swing = if contact.iter().any(|c| !c) { 0 } else { self.since_swing.saturating_add(1) };
        let arm_moving = self.arm_dofs.iter().any(|&k| vdes.get(k).is_some_and(|v| v.abs() > self.vdes_bound));
        self.since_arm = if arm_moving { 0 } else { self.since_arm.saturating_add(1) };
        if self.since_swing <= self.trot_hold {
            Mode::Trot
        } else if self.since_arm <= self.arm_hold {
            Mode::ArmMotion
        } else {
            Mode::Stance
        }
    }
}
