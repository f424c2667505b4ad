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

use crate::detect::{
    BandPass, BandPassConfig, ConventionalDetector, Detection, Edge, LowPass, SigmaThreshold, SigmaThresholdConfig,
    SpectralConfig, SpectralFilter, TimeSpanConfig, TimeSpanDetector, VelocityThreshold, VelocityThresholdConfig,
};
use crate::error::ConfigError;
use crate::estimate::{Estimator, EstimatorConfig, EstimatorInput, TorqueEstimator};
use crate::ft::{FtConfig, FtSensor};
use crate::identify::{Identification, Identifier};
use crate::isolate::{BodyGroup, IsolationConfig, IsolationMethod, Isolator};
use crate::linalg::all_within;
use crate::terms::{Role, Terms};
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

impl Mode {
    /// "stance", "arm_motion", "trot" (the log format's names).
    pub fn name(self) -> &'static str {
        match self {
            Mode::Stance => "stance",
            Mode::ArmMotion => "arm_motion",
            Mode::Trot => "trot",
        }
    }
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

impl ModeThresholds {
    /// The set of `mode`.
    pub fn of(&self, mode: Mode) -> [f64; 3] {
        match mode {
            Mode::Stance => self.stance,
            Mode::ArmMotion => self.arm_motion,
            Mode::Trot => self.trot,
        }
    }
}

/// Step 2's filter of the hypothesis forces.
#[derive(Clone, Debug, PartialEq)]
pub enum FilterChoice {
    /// The band-pass of Eq. (9) with [`PipelineConfig::band`] (stance, arm motion) and
    /// [`PipelineConfig::band_trot`] behind the trotting low-pass (the thesis's final method).
    BandPass,
    /// The frequency-domain filter of Eq. (11)–(13) (Paper 1 Sec. IV-A-2): a non-negative
    /// in-band magnitude per component, so only the conventional detector applies. While
    /// trotting its input is the trotting low-pass of the force.
    Spectral(SpectralConfig),
}

/// Step 2's threshold.
#[derive(Clone, Debug, PartialEq)]
pub enum ThresholdChoice {
    /// Constant per mode, Eq. (14) with Table D-9 ([`PipelineConfig::thresholds`]).
    Constant,
    /// Dynamic on desired joint velocity, Eq. (15), Table D-7, in stance and arm motion (the
    /// trotting set stays constant). `dofs`: the velocity indices whose `q̇_des` enter, in the
    /// order of `cfg.gains` / `cfg.qdot_max`.
    Velocity {
        /// Eq. (15)'s parameters.
        cfg: VelocityThresholdConfig,
        /// Velocity indices of the joints (nv-indexing of [`TickInput::vdes`]).
        dofs: Vec<usize>,
    },
    /// Dynamic on the standard deviation of the unfiltered force, Eq. (16), Table D-8, in stance
    /// and arm motion (one per hypothesis).
    Sigma(SigmaThresholdConfig),
}

/// Step 2's detector.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DetectorChoice {
    /// Paper 2's two-peak time-span detector (Fig. C-3).
    TimeSpan,
    /// Conventional: collision while `ε > 1` (Eq. (14)).
    Conventional,
}

/// The rule for the mode when the input has none ([`ModeRule`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ModeRuleConfig {
    /// Velocity indices of the arm joints.
    pub arm_dofs: Vec<usize>,
    /// Arm motion while any arm joint's |q̇_des| exceeds this (rad/s).
    pub vdes_bound: f64,
    /// Trotting while a foot left the ground within this time (s).
    pub trot_hold: f64,
    /// Arm motion held this long after the arm stops (s).
    pub arm_hold: f64,
}

/// Configuration of the composed pipeline.
#[derive(Clone, Debug, PartialEq)]
pub struct PipelineConfig {
    /// Sampling time (s).
    pub ts: f64,
    /// Step 1: the torque estimator.
    pub estimator: EstimatorConfig,
    /// Observer gains while trotting (1/s, one per velocity entry; empty: the estimator's gains
    /// in every mode). Bumper's option for the momentum observers (kind = mbo, discrete_mbo): one gain on every row
    /// keeps the rows' bandwidths equal, so the feet's load swaps stay in the range of the
    /// stacked Jacobian of Eq. (3) instead of leaking into the hypotheses.
    pub trot_gains: Vec<f64>,
    /// F/T sensor, if the robot has one.
    pub ft: Option<FtConfig>,
    /// Feet and hypotheses; the detector runs on every hypothesis.
    pub wrench: WrenchConfig,
    /// Per hypothesis (in `wrench.hypotheses` order), whether its detection counts in the
    /// collision flag (the OR over hypotheses); empty = all do. A hypothesis left out still runs
    /// every stage and can be isolated and identified (per-link hypotheses that should refine
    /// isolation without changing what is detected). Bumper's addition.
    pub detect: Vec<bool>,
    /// A foot stays in the wrench estimate's contact set this long after its contact flag
    /// clears (s; 0 = the flags as given, the thesis). The observer's τ̂ holds a lifted foot's
    /// force for a while after lift-off (it decays as `exp(-K_O t)` for the momentum observer);
    /// without the foot's columns in Eq. (3) of Paper 2 that residual is attributed to the
    /// hypotheses — hundreds of newtons at every lift-off of a trot. Bumper's addition.
    pub contact_hold: f64,
    /// Filter kind.
    pub filter: FilterChoice,
    /// Band for stance and arm motion.
    pub band: BandPassConfig,
    /// Band while trotting.
    pub band_trot: BandPassConfig,
    /// Low-pass applied before the band-pass while trotting (Hz), the author's 1 Hz; while
    /// trotting, identification (and the raw peak of an event) also read the low-passed force
    /// (Paper 2 Sec. IV-C: "we add an LPF to the estimated forces during trotting for all the
    /// methods").
    pub trot_lowpass_hz: f64,
    /// Constant thresholds per mode (also the trotting set of the dynamic thresholds).
    pub thresholds: ModeThresholds,
    /// Threshold kind.
    pub threshold: ThresholdChoice,
    /// Detector kind.
    pub detector_kind: DetectorChoice,
    /// Time-span detector (its warm-up also applies to the conventional detector).
    pub detector: TimeSpanConfig,
    /// Isolation (groups of joints); the group names must be hypothesis names, or the default.
    pub isolation: IsolationConfig,
    /// Identification low-pass (Hz), 0.5 in the thesis.
    pub identification_hz: f64,
    /// Identification look-back (s) in stance and arm motion, and while trotting: `F_dis` is
    /// frozen at its value this long before the detection ([`crate::identify`]; 0 in the thesis).
    pub identification_lookback_s: [f64; 2],
    /// Cut-off (Hz) of the low-pass on `F_c` before its magnitude, direction and peak
    /// ([`crate::identify`]; 0 = off, the thesis).
    pub identification_force_lowpass_hz: f64,
    /// The mode when [`TickInput::mode`] is `None`.
    pub mode_rule: ModeRuleConfig,
}

impl PipelineConfig {
    /// Whether a pipeline with this configuration reads [`TickInput::vdes`]: for the
    /// velocity-based thresholds (Eq. (15)), and for the mode rule when the ticks carry no mode
    /// (`mode_given` false).
    pub fn reads_vdes(&self, mode_given: bool) -> bool {
        !mode_given || matches!(self.threshold, ThresholdChoice::Velocity { .. })
    }

    /// The thesis's parameters (Tables D-6, D-9, D-10) for the bundled anymal-kinova.
    pub fn anymal_kinova(model: &Model, ts: f64) -> Result<PipelineConfig, ConfigError> {
        let roles: DofRoles = defaults::anymal_roles(model)?;
        Ok(PipelineConfig {
            ts,
            estimator: EstimatorConfig::ContinuousMbo(defaults::mbo(&roles, ts)),
            trot_gains: Vec::new(),
            ft: None,
            wrench: defaults::anymal_wrench(),
            detect: Vec::new(),
            contact_hold: defaults::CONTACT_HOLD_S,
            filter: FilterChoice::BandPass,
            band: BandPassConfig::stance(ts),
            band_trot: BandPassConfig::trot(ts),
            trot_lowpass_hz: defaults::TROT_LOWPASS_HZ,
            thresholds: defaults::THRESHOLDS,
            threshold: ThresholdChoice::Constant,
            detector_kind: DetectorChoice::TimeSpan,
            detector: TimeSpanConfig::thesis(ts),
            isolation: IsolationConfig {
                band: BandPassConfig::stance(ts),
                groups: vec![BodyGroup { name: "arm".into(), joints: defaults::anymal_arm_joints() }],
                thresholds: defaults::ISOLATION_THRESHOLDS.to_vec(),
                default_group: "base".into(),
                method: crate::isolate::IsolationMethod::JointTorques,
            },
            identification_hz: defaults::IDENTIFICATION_HZ,
            identification_lookback_s: [0.0; 2],
            identification_force_lowpass_hz: 0.0,
            mode_rule: ModeRuleConfig {
                arm_dofs: roles.of(Role::Arm),
                vdes_bound: defaults::MODE_VDES_BOUND,
                trot_hold: defaults::MODE_HOLD_S,
                arm_hold: defaults::MODE_HOLD_S,
            },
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
    /// Peak |F_ext| of the isolated body's hypothesis during the collision, without
    /// identification (the raw observer force; N). With
    /// [`PipelineConfig::identification_force_lowpass_hz`] set, through the same low-pass as
    /// `F_c`, so that the two differ by `F_dis` only.
    pub peak_raw: f64,
    /// Peak |F_ext| of the isolated body's hypothesis during the collision as the thesis's
    /// baselines read it (Paper 2 Sec. IV-B-3, the conventional momentum observers through
    /// Eq. (3)): unfiltered, but for the low-pass "for all the methods" while trotting (N).
    /// Equal to [`CollisionEvent::peak_raw`] when the identification's force low-pass is off.
    pub peak_observer: f64,
}

/// What the last [`Pipeline::step`] made of its input, for the loop around the pipeline: a
/// safety layer has to know when the virtual bumper cannot detect (a skipped tick's outputs are
/// the last used tick's, held). [`Pipeline::unused_ticks`] counts how long it has been so.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TickStatus {
    /// No tick yet.
    #[default]
    NotStarted,
    /// Used; a collision that starts now is detected.
    Armed,
    /// Used, within the detectors' warm-up after the first tick ([`TimeSpanConfig::warmup`]):
    /// nothing is detected yet.
    WarmingUp,
    /// Used after missing ticks (lost, or skipped for their state) over at most
    /// [`defaults::BRIDGE_MAX_S`] (and [`defaults::BRIDGE_MAX_TICKS`] of them), which the
    /// estimator stepped through on inputs interpolated between this tick and the last used
    /// one: it saw the momentum change across the hole.
    Bridged,
    /// Used after a longer time gap, `TickInput::gap` or a jump backwards: the observers
    /// re-anchored so that `τ̂_ext` continues from its last value. A force that changed while
    /// ticks were missing is not seen; one that starts from here on is. The observers then
    /// converge from that value with their own time constants (1/K_O: 25–330 ms with the
    /// thesis's gains), and a detection in that time can come from the re-anchoring itself
    /// (test `short_gaps_are_bridged_without_false_detections` shows some after 21 lost ticks).
    Reanchored,
    /// Not used: the time was not finite.
    SkippedTime,
    /// Not used: the time equals the last tick's (a duplicated tick).
    Duplicate,
    /// Not used: `q`, `v` or `τ` held a non-finite entry or one beyond
    /// [`defaults::INPUT_LIMIT`], had the wrong length, or the dynamics failed at that state.
    SkippedInput,
}

impl TickStatus {
    /// The tick's input was used (its outputs are fresh).
    pub fn used(self) -> bool {
        matches!(self, TickStatus::Armed | TickStatus::WarmingUp | TickStatus::Bridged | TickStatus::Reanchored)
    }

    /// A collision starting at this tick would be detected: used and past the warm-up.
    pub fn detecting(self) -> bool {
        matches!(self, TickStatus::Armed | TickStatus::Bridged | TickStatus::Reanchored)
    }
}

/// Counters. `#[repr(C)]`: the C interface hands it out as `bumper_stats` (bumper-ffi).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(C)]
pub struct PipelineStats {
    /// Ticks.
    pub ticks: u64,
    /// Ticks skipped for non-finite inputs (or entries beyond [`defaults::INPUT_LIMIT`]).
    pub skipped_nonfinite: u64,
    /// Ticks after a time gap (flagged by the caller, a time step above 1.5 T_s, or backwards):
    /// bridged up to [`defaults::BRIDGE_MAX_S`] (see `bridged`), else the integrating observers
    /// re-anchor there.
    pub gaps: u64,
    /// Ticks with the same time as the previous one (skipped).
    pub duplicates: u64,
    /// Ticks with a time before the previous one (the stream restarts there: re-anchored).
    pub time_backwards: u64,
    /// Ticks whose F/T reading was not finite or beyond [`defaults::INPUT_LIMIT`] (the sensor is
    /// ignored for that tick).
    pub ft_nonfinite: u64,
    /// Ticks at which the contact flags changed, as given (before the hold of
    /// [`PipelineConfig::contact_hold`]: a lift-off counts when its flag clears, and the foot
    /// leaves [`Pipeline::contact_set`] later).
    pub contact_changes: u64,
    /// Ticks with a rank-deficient hypothesis.
    pub rank_deficient: u64,
    /// Collisions detected.
    pub collisions: u64,
    /// First peaks taken for the release of the last collision
    /// ([`TimeSpanConfig::release_window`]).
    pub releases: u64,
    /// Missing ticks the estimator was stepped through on interpolated inputs
    /// ([`defaults::BRIDGE_MAX_S`]).
    pub bridged: u64,
}

impl PipelineStats {
    /// One line for humans: the non-zero counters.
    pub fn summary(&self) -> String {
        let mut parts = Vec::new();
        for (n, v) in [
            ("non-finite or corrupt ticks skipped", self.skipped_nonfinite),
            ("time gaps", self.gaps),
            ("duplicated ticks", self.duplicates),
            ("time jumps backwards", self.time_backwards),
            ("non-finite or corrupt F/T readings", self.ft_nonfinite),
            ("contact changes", self.contact_changes),
            ("rank-deficient ticks", self.rank_deficient),
            ("releases taken for second peaks", self.releases),
            ("missing ticks bridged", self.bridged),
        ] {
            if v > 0 {
                parts.push(format!("{v} {n}"));
            }
        }
        parts.join(", ")
    }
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
    /// Desired velocities `q̇_des` (nv; empty when unknown): the mode rule and Eq. (15).
    pub vdes: &'a [f64],
    /// Contact flags of the configured feet (empty: all in contact).
    pub contact: &'a [bool],
    /// Mode; `None`: the configured [`ModeRule`] decides.
    pub mode: Option<Mode>,
    /// Raw F/T reading, if any.
    pub ft: Option<&'a [f64; 6]>,
    /// Re-anchor the observers at this tick: the caller knows the state stream was interrupted
    /// (a restart, a replayed segment). Lost ticks need no flag: they show in `t`, and the
    /// pipeline bridges up to [`defaults::BRIDGE_MAX_S`] of them and re-anchors after longer
    /// gaps.
    pub gap: bool,
}

// One per hypothesis, built once: the size difference does not matter, and the band-pass
// (the common choice) stays inline.
#[allow(clippy::large_enum_variant)]
#[derive(Clone)]
enum HypFilter {
    Band { band: BandPass<3>, band_trot: BandPass<3> },
    Spectral(Box<SpectralFilter<3>>),
}

#[derive(Clone)]
enum HypDetector {
    TimeSpan(TimeSpanDetector),
    Conventional(ConventionalDetector),
}

#[derive(Clone)]
struct Hyp {
    /// Whether this hypothesis's detection counts in the collision flag.
    detect: bool,
    /// Release fraction of the time-span detector, and the peak |F_c| of the current collision.
    release: f64,
    peak_fc: f64,
    filter: HypFilter,
    trot_lp: LowPass<3>,
    /// The force identification reads (N): `F_ext`, low-passed while trotting.
    id_force: [f64; 3],
    detector: HypDetector,
    sigma: Option<SigmaThreshold>,
    identifier: Identifier,
    /// The identification look-back in ticks: stance and arm motion, trotting.
    lookback: [usize; 2],
    /// The identification's force low-pass applied to `id_force` for the raw peak (so that
    /// identification and raw differ by `F_dis` only), when configured.
    raw_lp: Option<LowPass<3>>,
    /// `id_force`, through `raw_lp` when configured (N).
    raw_force: [f64; 3],
    /// This tick's forces were finite (the detector stepped).
    fresh: bool,
    /// `F_dis` as frozen during the last collision (N): the level before that push.
    dis_frozen: [f64; 3],
}

impl Hyp {
    fn new(cfg: &PipelineConfig) -> Result<Hyp, ConfigError> {
        let filter = match &cfg.filter {
            FilterChoice::BandPass => {
                HypFilter::Band { band: BandPass::new(&cfg.band)?, band_trot: BandPass::new(&cfg.band_trot)? }
            }
            FilterChoice::Spectral(s) => {
                if cfg.detector_kind == DetectorChoice::TimeSpan {
                    return Err(ConfigError::Incompatible {
                        what: "filter = spectral with detector = time_span".into(),
                        problem: "the frequency-domain filter gives a magnitude without sign, the time-span \
                                  detector needs the band-passed force's two peaks of opposite sign; use \
                                  detector = conventional"
                            .into(),
                    });
                }
                HypFilter::Spectral(Box::new(SpectralFilter::new(s)?))
            }
        };
        let detector = match cfg.detector_kind {
            DetectorChoice::TimeSpan => HypDetector::TimeSpan(TimeSpanDetector::new(&cfg.detector)?),
            DetectorChoice::Conventional => {
                HypDetector::Conventional(ConventionalDetector::new(cfg.ts, cfg.detector.warmup)?)
            }
        };
        let sigma = match &cfg.threshold {
            ThresholdChoice::Sigma(s) => Some(SigmaThreshold::new(s)?),
            _ => None,
        };
        Ok(Hyp {
            detect: true,
            release: cfg.detector.release_fraction,
            peak_fc: 0.0,
            filter,
            trot_lp: LowPass::new(cfg.ts, cfg.trot_lowpass_hz)?,
            id_force: [0.0; 3],
            detector,
            sigma,
            identifier: Identifier::with_lookback(
                cfg.ts,
                cfg.identification_hz,
                cfg.identification_lookback_s[0].max(cfg.identification_lookback_s[1]),
            )?
            .with_force_lowpass(cfg.ts, cfg.identification_force_lowpass_hz)?,
            lookback: cfg.identification_lookback_s.map(|s| (s / cfg.ts).round() as usize),
            raw_lp: LowPass::optional(cfg.ts, cfg.identification_force_lowpass_hz)?,
            raw_force: [0.0; 3],
            fresh: false,
            dis_frozen: [0.0; 3],
        })
    }
}

/// Steps 2–4 on the outputs of step 1: per hypothesis force filter → threshold → detector (the
/// collision flag is the OR over hypotheses) → isolation on the band-passed joint torques →
/// identification → collision events. Allocation-free per tick; built by [`EventStage::new`].
#[derive(Clone)]
pub struct EventStage {
    /// Sampling time (s) and the last tick's time: lost ticks count in the detectors' durations.
    ts: f64,
    last_t: Option<f64>,
    hyps: Vec<Hyp>,
    out: Vec<HypothesisOutput>,
    thresholds: ModeThresholds,
    velocity: Option<(VelocityThreshold, Vec<usize>, Vec<f64>)>,
    isolator: Isolator,
    /// Hypothesis index per isolation group.
    group_hyp: Vec<usize>,
    /// [`IsolationMethod::Residual`]: this tick's residual per hypothesis (set by the pipeline
    /// before [`EventStage::step`]), its low-pass outside collisions, the sum over the collision.
    method: IsolationMethod,
    residuals: Vec<f64>,
    residuals_set: bool,
    residual_lp: Vec<LowPass<1>>,
    residual_dis: Vec<f64>,
    residual_sum: Vec<f64>,
    in_collision: bool,
    peaks: Vec<(f64, [f64; 3])>,
    /// Per hypothesis: the peak of `raw_force` and of `id_force` in this collision (N).
    raw_peaks: Vec<[f64; 2]>,
    current: CollisionEvent,
    body: Option<usize>,
    last_event: Option<CollisionEvent>,
    started: Option<CollisionEvent>,
    collisions: u64,
    /// [`TimeSpanConfig::release_window`] in ticks (0: off), the ticks so far, and per
    /// hypothesis the tick its last collision ended with that collision's first peak (axis,
    /// sign), for the detecting hypotheses with the time-span detector.
    release_ticks: u64,
    ticks: u64,
    last_end: Vec<Option<(u64, usize, f64)>>,
    releases: u64,
}

impl EventStage {
    /// Validates steps 2–4 of `cfg` for `model`.
    pub fn new(cfg: &PipelineConfig, model: &Model) -> Result<EventStage, ConfigError> {
        let nh = cfg.wrench.hypotheses.len();
        if !cfg.detect.is_empty() && (cfg.detect.len() != nh || !cfg.detect.contains(&true)) {
            return Err(ConfigError::OutOfRange {
                what: "hypotheses that detect".into(),
                value: cfg.detect.iter().filter(|&&d| d).count() as f64,
                requirement: format!("one flag per hypothesis ({nh}), at least one of them true"),
            });
        }
        let mut hyps = cfg.wrench.hypotheses.iter().map(|_| Hyp::new(cfg)).collect::<Result<Vec<_>, _>>()?;
        for (h, &d) in hyps.iter_mut().zip(&cfg.detect) {
            h.detect = d;
        }
        for (what, b) in [
            ("stance", cfg.thresholds.stance),
            ("arm motion", cfg.thresholds.arm_motion),
            ("trot", cfg.thresholds.trot),
        ] {
            crate::detect::threshold::positive3(&format!("{what} thresholds"), &b)?;
        }
        let velocity = match &cfg.threshold {
            ThresholdChoice::Velocity { cfg: v, dofs } => {
                if dofs.len() != v.qdot_max.len() {
                    return Err(ConfigError::Length {
                        what: "velocity threshold joints (one q̇_max per joint)".into(),
                        expected: dofs.len(),
                        found: v.qdot_max.len(),
                    });
                }
                if let Some(&k) = dofs.iter().find(|&&k| k >= model.nv) {
                    return Err(ConfigError::OutOfRange {
                        what: "velocity threshold joint index".into(),
                        value: k as f64,
                        requirement: format!("must be < nv = {}", model.nv),
                    });
                }
                Some((VelocityThreshold::new(v)?, dofs.clone(), vec![0.0; dofs.len()]))
            }
            _ => None,
        };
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
        let residual_lp =
            (0..hyps.len()).map(|_| LowPass::new(cfg.ts, cfg.identification_hz)).collect::<Result<Vec<_>, _>>()?;
        Ok(EventStage {
            method: cfg.isolation.method,
            residuals: vec![0.0; hyps.len()],
            residuals_set: false,
            residual_lp,
            residual_dis: vec![0.0; hyps.len()],
            residual_sum: vec![0.0; hyps.len()],
            out: vec![HypothesisOutput::default(); hyps.len()],
            peaks: vec![(0.0, [0.0; 3]); hyps.len()],
            raw_peaks: vec![[0.0; 2]; hyps.len()],
            hyps,
            thresholds: cfg.thresholds,
            velocity,
            isolator,
            group_hyp,
            in_collision: false,
            current: CollisionEvent::default(),
            body: None,
            last_event: None,
            started: None,
            collisions: 0,
            release_ticks: (cfg.detector.release_window / cfg.ts).round() as u64,
            ticks: 0,
            ts: cfg.ts,
            last_t: None,
            last_end: vec![None; cfg.wrench.hypotheses.len()],
            releases: 0,
        })
    }

    /// First peaks taken for a release so far ([`TimeSpanConfig::release_window`]).
    pub fn releases(&self) -> u64 {
        self.releases
    }

    /// [`TimeSpanConfig::release_window`] on this tick's detections: the ends first (a
    /// hypothesis's second peak can be another's first), then each new start whose first peak
    /// is opposite to that of a collision that ended within the window on the same axis, on any
    /// detecting hypothesis, and whose force moves back towards its level before that push
    /// (`dis_frozen`), is absorbed as that collision's release. Not called while trotting.
    fn absorb_releases(&mut self) {
        for ((h, o), last) in self.hyps.iter().zip(&self.out).zip(self.last_end.iter_mut()) {
            if let HypDetector::TimeSpan(d) = &h.detector {
                if h.fresh && h.detect && o.detection.edge == Some(Edge::End) {
                    let (axis, sign) = d.first_peak();
                    *last = Some((self.ticks, axis, sign));
                }
            }
        }
        for (h, o) in self.hyps.iter_mut().zip(self.out.iter_mut()) {
            if let HypDetector::TimeSpan(d) = &mut h.detector {
                if h.fresh && o.detection.edge == Some(Edge::Start) {
                    let (axis, sign) = d.first_peak();
                    let window = self.release_ticks;
                    // ... and the force moves back towards its level before the last push
                    // (a new push moves away from it).
                    let back = sign * (o.force[axis] - h.dis_frozen[axis]) < 0.0;
                    let release = back
                        && self
                            .last_end
                            .iter()
                            .flatten()
                            .any(|&(end, a, s)| self.ticks - end <= window && a == axis && s == -sign);
                    if release {
                        o.detection = d.absorb_release(o.detection);
                        self.releases += 1;
                    }
                }
            }
        }
    }

    /// Names of the isolation body groups (the `body` of events indexes this).
    pub fn body_names(&self) -> &[String] {
        self.isolator.group_names()
    }

    /// The residual `‖τ̂ - A x̂‖²` of each hypothesis for the next [`EventStage::step`]
    /// ([`crate::wrench::WrenchDiagnostics::residual`]), which [`IsolationMethod::Residual`]
    /// reads; without them that method falls back to the joint-torque rule. Non-finite values
    /// are ignored.
    pub fn set_residuals(&mut self, residuals: &[f64]) {
        for (r, x) in self.residuals.iter_mut().zip(residuals) {
            if x.is_finite() {
                *r = *x;
            }
        }
        self.residuals_set = true;
    }

    /// One tick: `forces[h]` the force of hypothesis h (N, world; as many as configured, extra
    /// ignored, missing ones keep their last value), `tau_hat` = τ̂_ext (nv), `vdes` = q̇_des (nv
    /// or empty). Returns whether a collision is detected at this tick. `t` (s) tells lost ticks:
    /// a step of k T_s since the last call (rounded) lost k - 1, which count in the detectors'
    /// durations ([`TimeSpanDetector::skip`]) and in the release window.
    pub fn step(&mut self, t: f64, mode: Mode, forces: &[[f64; 3]], tau_hat: &[f64], vdes: &[f64]) -> bool {
        // Ticks lost since the last step (from the times: a step of k T_s lost k - 1) count in
        // the detectors' durations and in the release window.
        if let Some(lt) = self.last_t {
            let steps = ((t - lt) / self.ts).round();
            if steps >= 2.0 {
                // `as` saturates: an infinite `t` gives u64::MAX - 1, which the counters saturate at.
                let lost = steps as u64 - 1;
                for h in self.hyps.iter_mut() {
                    match &mut h.detector {
                        HypDetector::TimeSpan(d) => d.skip(lost),
                        HypDetector::Conventional(d) => d.skip(lost),
                    }
                }
                self.ticks = self.ticks.saturating_add(lost);
            }
        }
        if t.is_finite() {
            self.last_t = Some(t);
        }
        let constant = self.thresholds.of(mode);
        let b_vel = match self.velocity.as_mut() {
            Some((v, dofs, buf)) => {
                for (x, &k) in buf.iter_mut().zip(dofs.iter()) {
                    *x = vdes.get(k).copied().unwrap_or(0.0);
                }
                Some(v.step(buf))
            }
            None => None,
        };
        let mut collision = false;
        for ((h, o), f) in self.hyps.iter_mut().zip(self.out.iter_mut()).zip(forces) {
            let f = *f;
            if f.iter().any(|x| !x.is_finite()) {
                continue;
            }
            let lp = h.trot_lp.step(&f);
            h.id_force = if mode == Mode::Trot { lp } else { f };
            let filtered = match &mut h.filter {
                HypFilter::Band { band, band_trot } => {
                    let fb = band.step(&f);
                    let ft = band_trot.step(&lp);
                    if mode == Mode::Trot { ft } else { fb }
                }
                HypFilter::Spectral(s) => s.step(if mode == Mode::Trot { &lp } else { &f }),
            };
            let b_sigma = h.sigma.as_mut().map(|s| s.step(&f));
            let b = match (mode, b_vel, b_sigma) {
                (Mode::Trot, _, _) => constant,
                (_, Some(b), _) | (_, _, Some(b)) => b,
                _ => constant,
            };
            let det = match &mut h.detector {
                HypDetector::TimeSpan(d) => {
                    // Release guard: |F_c| of the last tick against its peak in this collision.
                    let released = h.release == 0.0 || o.identification.magnitude <= h.release * h.peak_fc;
                    d.step_guarded(&filtered, &b, released)
                }
                HypDetector::Conventional(d) => d.step(&filtered, &b),
            };
            h.fresh = true;
            o.force = f;
            o.filtered = filtered;
            o.threshold = b;
            o.detection = det;
        }
        self.ticks += 1;
        if self.release_ticks > 0 && mode != Mode::Trot {
            self.absorb_releases();
        }
        for (h, o) in self.hyps.iter_mut().zip(&self.out) {
            collision |= h.fresh && h.detect && o.detection.collision;
            h.fresh = false;
        }
        for (h, o) in self.hyps.iter_mut().zip(self.out.iter_mut()) {
            let lookback = h.lookback[usize::from(mode == Mode::Trot)];
            o.identification = h.identifier.step_lookback(&h.id_force, collision, lookback);
            h.raw_force = match h.raw_lp.as_mut() {
                Some(lp) => lp.step(&h.id_force),
                None => h.id_force,
            };
            h.peak_fc = if collision { h.peak_fc.max(o.identification.magnitude) } else { 0.0 };
            if collision {
                h.dis_frozen = o.identification.f_dis;
            }
        }
        self.body = self.isolator.step(tau_hat, collision);
        let by_residual = matches!(self.method, IsolationMethod::Residual | IsolationMethod::ResidualChain);
        if by_residual && self.residuals_set {
            // Outside collisions the residuals' low-pass (their model-error level); during one,
            // the sum of each hypothesis's residual above that level; the body is the group of
            // the hypothesis with the smallest sum.
            for h in 0..self.residuals.len() {
                if collision {
                    if !self.in_collision {
                        self.residual_sum[h] = 0.0;
                    }
                    self.residual_sum[h] += self.residuals[h] - self.residual_dis[h];
                } else {
                    self.residual_dis[h] = self.residual_lp[h].step(&[self.residuals[h]])[0];
                }
            }
            // While trotting the feet's impacts dominate the residuals (their low-pass is no
            // level to compare against): the joint-torque rule decides there.
            if collision && mode != Mode::Trot {
                let sums = &self.residual_sum;
                // Groups as bits (at most 64, validated by the isolator).
                let all = u64::MAX >> (64 - self.group_hyp.len().clamp(1, 64));
                let mut allowed =
                    if self.method == IsolationMethod::ResidualChain { all & !self.isolator.excluded() } else { all };
                if allowed == 0 {
                    allowed = all;
                }
                self.body = (0..self.group_hyp.len())
                    .filter(|&g| allowed & (1 << g) != 0)
                    .min_by(|&a, &b| sums[self.group_hyp[a]].total_cmp(&sums[self.group_hyp[b]]));
            }
        }
        // Events: peaks are tracked for every hypothesis; the event reports the isolated body's.
        if collision && !self.in_collision {
            self.current = CollisionEvent { start: t, end: t, ..Default::default() };
            for p in self.peaks.iter_mut() {
                *p = (0.0, [0.0; 3]);
            }
            self.raw_peaks.fill([0.0; 2]);
            self.collisions += 1;
        }
        if collision {
            for (((p, r), o), h) in self.peaks.iter_mut().zip(self.raw_peaks.iter_mut()).zip(&self.out).zip(&self.hyps)
            {
                if o.identification.magnitude > p.0 {
                    *p = (o.identification.magnitude, o.identification.direction);
                }
                let norm = |f: [f64; 3]| (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
                *r = [r[0].max(norm(h.raw_force)), r[1].max(norm(h.id_force))];
            }
            self.current.body = self.body.unwrap_or(0);
            self.current.end = t;
            let h = self.group_hyp[self.current.body];
            let (peak, dir) = self.peaks[h];
            self.current.peak_force = peak;
            self.current.direction = dir;
            [self.current.peak_raw, self.current.peak_observer] = self.raw_peaks[h];
            if !self.in_collision {
                self.started = Some(self.current);
            }
        } else if self.in_collision {
            self.current.end = t;
            self.last_event = Some(self.current);
        }
        self.in_collision = collision;
        collision
    }

    /// Per-hypothesis outputs of the last tick.
    pub fn outputs(&self) -> &[HypothesisOutput] {
        &self.out
    }

    /// True while a detecting hypothesis is within its detector's warm-up
    /// ([`TimeSpanConfig::warmup`]): no collision can start yet.
    pub fn warming_up(&self) -> bool {
        self.hyps.iter().filter(|h| h.detect).any(|h| match &h.detector {
            HypDetector::TimeSpan(d) => d.warming_up(),
            HypDetector::Conventional(d) => d.warming_up(),
        })
    }

    /// The collision that ended most recently, once.
    pub fn take_event(&mut self) -> Option<CollisionEvent> {
        self.last_event.take()
    }
}

/// Ticks [`Pipeline::warm_up`] runs: the first tick, an ordinary one, and the σ refresh of
/// the wrench stage's diagnostics (every fourth).
pub const WARM_UP_TICKS: usize = 4;

/// The composed pipeline.
#[derive(Clone)]
pub struct Pipeline {
    model: Model,
    terms: Terms,
    estimator: Estimator,
    ft: Option<FtSensor>,
    tau: DVector<f64>,
    wrench: WrenchEstimator,
    forces: Vec<[f64; 3]>,
    rank: Vec<bool>,
    residual_buf: Vec<f64>,
    events: EventStage,
    rule: ModeRule,
    mode: Mode,
    ts: f64,
    last_t: Option<f64>,
    /// The time of the last used tick, its terms and known forces (the left end of a bridge
    /// across at most `bridge_ticks` missing ticks, [`defaults::BRIDGE_MAX_S`]), and the
    /// bridge's own buffers.
    last_used_t: Option<f64>,
    bridge_ticks: u32,
    prev_terms: Terms,
    prev_tau: DVector<f64>,
    bridge_terms: Terms,
    bridge_tau: DVector<f64>,
    last_contact: Vec<bool>,
    /// Ticks each foot stays in the contact set after its flag cleared ([`PipelineConfig::contact_hold`]).
    hold_ticks: u32,
    hold_left: Vec<u32>,
    contact_held: Vec<bool>,
    stats: PipelineStats,
    status: TickStatus,
    unused_ticks: u64,
}

impl Pipeline {
    /// Builds every stage (all validation happens here).
    pub fn new(cfg: &PipelineConfig, model: &Model) -> Result<Pipeline, ConfigError> {
        let estimator = Estimator::new(&cfg.estimator, model.nv)?;
        Self::with_estimator(cfg, model, estimator)
    }

    /// As [`Pipeline::new`] with an estimator built elsewhere (`cfg.estimator` is ignored;
    /// `cfg.trot_gains`, when set, are added to it and need a continuous MBO).
    pub fn with_estimator(
        cfg: &PipelineConfig,
        model: &Model,
        mut estimator: Estimator,
    ) -> Result<Pipeline, ConfigError> {
        if !cfg.trot_gains.is_empty() {
            estimator = estimator.with_alternate_gains(&cfg.trot_gains, cfg.ts)?;
        }
        crate::error::check_ts(cfg.ts)?;
        let wrench = WrenchEstimator::new(&cfg.wrench, model)?;
        let events = EventStage::new(cfg, model)?;
        let ft = match &cfg.ft {
            Some(f) => Some(FtSensor::new(f, model)?),
            None => None,
        };
        let r = &cfg.mode_rule;
        if let Some(&k) = r.arm_dofs.iter().find(|&&k| k >= model.nv) {
            return Err(ConfigError::OutOfRange {
                what: "mode rule arm joint index".into(),
                value: k as f64,
                requirement: format!("must be < nv = {}", model.nv),
            });
        }
        let rule = ModeRule::new(r.arm_dofs.clone(), r.vdes_bound, r.trot_hold, r.arm_hold, cfg.ts)?;
        if !(cfg.contact_hold.is_finite() && (0.0..=10.0).contains(&cfg.contact_hold)) {
            return Err(ConfigError::OutOfRange {
                what: "contact hold (s)".into(),
                value: cfg.contact_hold,
                requirement: "must be in [0, 10]".into(),
            });
        }
        let nfeet = cfg.wrench.feet.len();
        let estimator_need = estimator.terms_need();
        Ok(Pipeline {
            terms: Terms::with_need(model, estimator_need),
            estimator,
            ft,
            tau: DVector::zeros(model.nv),
            forces: vec![[0.0; 3]; cfg.wrench.hypotheses.len()],
            rank: vec![false; cfg.wrench.hypotheses.len()],
            residual_buf: vec![0.0; cfg.wrench.hypotheses.len()],
            wrench,
            events,
            rule,
            mode: Mode::Stance,
            ts: cfg.ts,
            last_t: None,
            last_used_t: None,
            bridge_ticks: ((defaults::BRIDGE_MAX_S / cfg.ts).round() as u32).min(defaults::BRIDGE_MAX_TICKS),
            prev_terms: Terms::with_need(model, estimator_need),
            prev_tau: DVector::zeros(model.nv),
            bridge_terms: Terms::with_need(model, estimator_need),
            bridge_tau: DVector::zeros(model.nv),
            last_contact: vec![true; nfeet],
            hold_ticks: (cfg.contact_hold / cfg.ts).round() as u32,
            hold_left: vec![0; nfeet],
            contact_held: vec![true; nfeet],
            stats: PipelineStats::default(),
            status: TickStatus::NotStarted,
            unused_ticks: 0,
            model: model.clone(),
        })
    }

    /// Runs [`WARM_UP_TICKS`] ticks of `input` (at `input.t`, `input.t + T_s`, ...) and then
    /// puts the pipeline back as it was: afterwards it gives the same outputs, to the bit, as
    /// one that never ran them (test `warm_up_changes_no_output`).
    ///
    /// What it is for: a process's first `step` also pays for the code's first run (its pages
    /// faulted in, cold caches and branch predictors) and for the first contact set's
    /// factorisations: 60–85 us on the bundled robot on this project's AMD VM, 17–21 us (once
    /// 38 us) after this warm-up, against a median tick of 3.2 us (`bumper bench --log LOG`
    /// against `bumper bench --log LOG --warm-up`, README *Speed*). Call it once after construction, with a representative
    /// state (the robot's state at start-up: a singular pose such as straight legs would warm
    /// the rank-deficient path instead), before a deadline watchdog is armed. It allocates (a
    /// copy of the pipeline, whose buffers, written by the copy, are the ones kept); it is not
    /// for the control loop.
    pub fn warm_up(&mut self, input: &TickInput) {
        let pristine = self.clone();
        for k in 0..WARM_UP_TICKS {
            self.step(&TickInput { t: input.t + k as f64 * self.ts, gap: false, ..*input });
        }
        *self = pristine;
    }

    /// Names of the isolation body groups (the `body` of events indexes this).
    pub fn body_names(&self) -> &[String] {
        self.events.body_names()
    }

    /// The robot model the pipeline was built for (its sizes nq, nv and names).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Sampling time T_s (s).
    pub fn ts(&self) -> f64 {
        self.ts
    }

    /// Counters.
    pub fn stats(&self) -> PipelineStats {
        PipelineStats { collisions: self.events.collisions, releases: self.events.releases, ..self.stats }
    }

    /// What the last [`Pipeline::step`] made of its input ([`TickStatus`]).
    pub fn status(&self) -> TickStatus {
        self.status
    }

    /// Consecutive calls of [`Pipeline::step`], up to the last one, whose input was not used
    /// (0 after a used tick): how long the outputs have been held, in ticks. A safety layer
    /// stops trusting the bumper when this exceeds its budget.
    pub fn unused_ticks(&self) -> u64 {
        self.unused_ticks
    }

    /// The contact set of the last used tick (Eq. (3) of Paper 2, one flag per configured foot):
    /// the feet the wrench estimate took as supporting, each held for
    /// [`PipelineConfig::contact_hold`] after its flag cleared. It changes at a touchdown and when
    /// a lifted foot's hold runs out — the ticks at which the wrench stage meets a new set.
    pub fn contact_set(&self) -> &[bool] {
        &self.contact_held
    }

    /// The torque estimator (its state, e.g. the Kalman covariance).
    pub fn estimator(&self) -> &Estimator {
        &self.estimator
    }

    /// The current estimate `τ̂_ext` (nv, N / N·m in the model's velocity coordinates).
    pub fn tau_ext(&self) -> &DVector<f64> {
        self.estimator.estimate()
    }

    /// The per-hypothesis outputs of the last tick.
    pub fn outputs(&self) -> &[HypothesisOutput] {
        self.events.outputs()
    }

    /// Index of the hypothesis whose force identifies collisions on body group `body`.
    pub fn group_hypothesis(&self, body: usize) -> usize {
        self.events.group_hyp.get(body).copied().unwrap_or(0)
    }

    /// The mode used at the last tick (given or from the rule).
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The isolation stage's band-passed joint torques τ̂'_j of the last tick (N·m), in the order
    /// of the configuration's isolation thresholds.
    pub fn isolation_torques(&self) -> &[f64] {
        self.events.isolator.filtered()
    }

    /// The isolated body while in collision.
    pub fn isolated_body(&self) -> Option<usize> {
        self.events.body
    }

    /// One tick. Returns the per-hypothesis outputs; a collision that ended at this tick is
    /// available from [`Pipeline::take_event`], one that started from [`Pipeline::take_start`].
    pub fn step(&mut self, input: &TickInput) -> &[HypothesisOutput] {
        self.status = self.step_status(input);
        if self.status.used() {
            self.unused_ticks = 0;
        } else {
            self.unused_ticks += 1;
        }
        self.events.outputs()
    }

    /// [`Pipeline::step`] but for the status bookkeeping: the tick's status.
    fn step_status(&mut self, input: &TickInput) -> TickStatus {
        self.stats.ticks += 1;
        // Time: duplicates are skipped; a jump backwards re-anchors, and so does a step above
        // 1.5 T_s unless it is short enough to bridge (below).
        let (mut gap, mut time_gap) = (input.gap, false);
        if !input.t.is_finite() {
            self.stats.skipped_nonfinite += 1;
            return TickStatus::SkippedTime;
        }
        if let Some(lt) = self.last_t {
            let dt = input.t - lt;
            if dt == 0.0 {
                self.stats.duplicates += 1;
                return TickStatus::Duplicate;
            }
            if dt < 0.0 {
                self.stats.time_backwards += 1;
                gap = true;
            }
            time_gap = dt > 1.5 * self.ts;
        }
        // A time gap, counted here; bridged or re-anchored below.
        self.stats.gaps += u64::from(gap || time_gap);
        self.last_t = Some(input.t);
        if input.contact.len() == self.last_contact.len() && input.contact != self.last_contact.as_slice() {
            self.stats.contact_changes += 1;
            self.last_contact.copy_from_slice(input.contact);
        }
        // The mode rule sees every tick (its hold timers count ticks).
        let ruled = self.rule.step(input.contact, input.vdes);
        self.mode = input.mode.unwrap_or(ruled);
        // Non-finite entries, and finite ones beyond any robot's range (corrupt values), skip the tick.
        let lim = defaults::INPUT_LIMIT;
        let finite = all_within(input.q, lim) && all_within(input.v, lim) && all_within(input.tau, lim);
        if !finite
            || input.q.len() != self.model.nq
            || input.v.len() != self.model.nv
            || input.tau.len() != self.model.nv
        {
            self.stats.skipped_nonfinite += 1;
            return TickStatus::SkippedInput;
        }
        if self.terms.update(&self.model, input.q, input.v).is_err() {
            self.stats.skipped_nonfinite += 1;
            return TickStatus::SkippedInput;
        }

        self.tau.copy_from_slice(input.tau);
        if let (Some(ft), Some(raw)) = (self.ft.as_mut(), input.ft) {
            if all_within(raw, defaults::INPUT_LIMIT) {
                let tft = ft.step(&self.model, self.terms.data(), raw);
                self.tau += tft;
            } else {
                self.stats.ft_nonfinite += 1;
            }
        }
        self.estimator.use_alternate(self.mode == Mode::Trot);
        // Ticks missing since the last used one (lost, or skipped for their state): up to
        // `bridge_ticks` of them (defaults::BRIDGE_MAX_S) the estimator steps through, on
        // interpolated inputs; more are a gap, where it re-anchors.
        let mut bridged = false;
        if let (false, Some(lu)) = (gap, self.last_used_t) {
            let steps = ((input.t - lu) / self.ts).round();
            if steps > f64::from(self.bridge_ticks) + 1.0 {
                gap = true;
            } else if steps >= 2.0 {
                let missing = steps as u32 - 1;
                for i in 1..=missing {
                    let s = f64::from(i) / f64::from(missing + 1);
                    self.bridge_terms.lerp_values(&self.prev_terms, &self.terms, s);
                    crate::linalg::lerp(
                        self.bridge_tau.as_mut_slice(),
                        self.prev_tau.as_slice(),
                        self.tau.as_slice(),
                        s,
                    );
                    let input =
                        EstimatorInput { terms: &self.bridge_terms, tau: self.bridge_tau.as_slice(), gap: false };
                    self.estimator.step_bridged(&input);
                }
                self.stats.bridged += u64::from(missing);
                bridged = true;
            }
        }
        self.last_used_t = Some(input.t);
        self.prev_terms.copy_values_from(&self.terms);
        self.prev_tau.copy_from(&self.tau);
        let tau_hat = self.estimator.step(&EstimatorInput { terms: &self.terms, tau: self.tau.as_slice(), gap });
        // The contact set of Eq. (3): the flags, each foot held for `contact_hold` after it lifts.
        // (With no hold the set is the flags: a cleared flag's count is 0 at once.)
        let contact: &[bool] = if input.contact.len() == self.contact_held.len() {
            for ((held, left), &c) in self.contact_held.iter_mut().zip(self.hold_left.iter_mut()).zip(input.contact) {
                *left = if c { self.hold_ticks } else { left.saturating_sub(1) };
                *held = c || *left > 0;
            }
            &self.contact_held
        } else {
            input.contact
        };
        let est = self.wrench.step(&self.model, self.terms.data(), tau_hat.as_slice(), contact);
        let mut rank_deficient = false;
        for (((f, r), res), e) in
            self.forces.iter_mut().zip(self.rank.iter_mut()).zip(self.residual_buf.iter_mut()).zip(est)
        {
            *f = e.force;
            *r = e.diag.rank_deficient;
            *res = e.diag.residual;
            rank_deficient |= e.diag.rank_deficient;
        }
        self.stats.rank_deficient += u64::from(rank_deficient);
        self.events.set_residuals(&self.residual_buf);
        self.events.step(input.t, self.mode, &self.forces, self.estimator.estimate().as_slice(), input.vdes);
        for (o, r) in self.events.out.iter_mut().zip(&self.rank) {
            o.rank_deficient = *r;
        }
        if self.events.warming_up() {
            TickStatus::WarmingUp
        } else if gap {
            TickStatus::Reanchored
        } else if bridged {
            TickStatus::Bridged
        } else {
            TickStatus::Armed
        }
    }

    /// The collision that ended most recently, once.
    pub fn take_event(&mut self) -> Option<CollisionEvent> {
        self.events.take_event()
    }

    /// The collision that started most recently (a start notification), once.
    pub fn take_start(&mut self) -> Option<CollisionEvent> {
        self.events.started.take()
    }

    /// In collision at the last tick, and the event so far.
    pub fn ongoing(&self) -> Option<CollisionEvent> {
        self.events.in_collision.then_some(self.events.current)
    }

    /// Edges of the hypotheses' detectors at the last tick (for diagnostics).
    pub fn edges(&self) -> impl Iterator<Item = Option<Edge>> + '_ {
        self.events.out.iter().map(|o| o.detection.edge)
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
