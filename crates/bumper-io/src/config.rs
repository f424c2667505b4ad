//! The pipeline's TOML configuration file (`bumper config default > bumper.toml`).
//!
//! One file holds every parameter of steps 1–4 with the thesis's values as defaults. Unknown keys
//! are errors (a typo must not silently fall back to a default); TOML syntax errors name the line
//! and column; values are validated when the pipeline is built ([`ConfigFile::to_pipeline`]).

use crate::columns::{ColumnMap, ColumnsError, LogColumns};
use bumper_dynamics::Model;
use bumper_pipeline::defaults as d;
use bumper_pipeline::detect::{
    BandNorm, BandPassConfig, SigmaThresholdConfig, SpectralConfig, TimeSpanConfig, VelocityThresholdConfig, Window,
};
use bumper_pipeline::estimate::{
    CovarianceUpdate, DirectConfig, EstimatorConfig, HigherOrderMboConfig, MbkoConfig, MboConfig,
};
use bumper_pipeline::ft::FtConfig;
use bumper_pipeline::isolate::{BodyGroup, IsolationConfig};
use bumper_pipeline::pipeline::{DetectorChoice, FilterChoice, ModeRuleConfig, ModeThresholds, ThresholdChoice};
use bumper_pipeline::terms::{DofRoles, Role, RoleValues};
use bumper_pipeline::wrench::{HypothesisConfig, WrenchConfig};
use bumper_pipeline::{ConfigError, PipelineConfig};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use thiserror::Error;

/// A configuration file could not be used.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ConfigFileError {
    /// Not valid TOML, or not the documented keys (the message has line and column).
    #[error("{file}: {message}")]
    Parse {
        /// File.
        file: String,
        /// Parser message.
        message: String,
    },
    /// A value the pipeline refuses.
    #[error("{file}: {error}")]
    Invalid {
        /// File.
        file: String,
        /// What the pipeline said.
        error: ConfigError,
    },
    /// A `[log]` value the log reader refuses.
    #[error("{file}: {error}")]
    Log {
        /// File.
        file: String,
        /// What is wrong.
        error: ColumnsError,
    },
    /// The file could not be read.
    #[error("{file}: cannot read configuration: {message}")]
    Io {
        /// File.
        file: String,
        /// The I/O error.
        message: String,
    },
    /// No file given, and the robot is not the bundled one the built-in configuration is for.
    #[error(
        "no configuration for robot '{robot}': the built-in default applies to the bundled anymal-kinova only; \
         propose one with `bumper config init --urdf URDF > bumper.toml`, review it, and pass its path (--config bumper.toml)"
    )]
    NoDefault {
        /// The model's robot name.
        robot: String,
    },
}

/// How messages name the built-in configuration ([`ConfigFile::load`] without a file).
pub const DEFAULT_CONFIG_NAME: &str = "(default configuration)";

/// `[robot]`: which robot the file is for and its structure.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    /// Sampling time T_s (s).
    pub ts: f64,
    /// Foot frames (point contacts).
    pub feet: Vec<String>,
    /// Frame at the tip of the arm (defines the arm joints: those supporting it); "" for none.
    pub arm_tip: String,
    /// A foot stays in the wrench estimate's contact set this long after its contact flag
    /// clears (s; 0 = the flags as given).
    #[serde(default = "default_contact_hold")]
    pub contact_hold: f64,
}

fn default_contact_hold() -> f64 {
    d::CONTACT_HOLD_S
}

/// Which torque estimator (Paper 1 Sec. III).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKind {
    /// Direct estimation, Eq. (B-1).
    Direct,
    /// Static direct estimation (`g - Sᵀτ_m`).
    Static,
    /// Continuous-time momentum observer, Eq. (4) (the thesis's choice).
    #[default]
    Mbo,
    /// Discrete-time momentum observer, Eq. (5).
    DiscreteMbo,
    /// r-th order momentum observer, Eq. (B-17)..(B-19).
    HigherOrder,
    /// Momentum-based Kalman observer, Eq. (6)/(7).
    Mbko,
}

impl EstimatorKind {
    /// Whether `estimator.trot_gain` applies: the first-order momentum observers have gains that
    /// switch with the mode ([`bumper_pipeline::estimate::Estimator::with_alternate_gains`]).
    pub fn switches_gains(self) -> bool {
        matches!(self, EstimatorKind::Mbo | EstimatorKind::DiscreteMbo)
    }
}

/// Per-role values in a file: `{ base = [6 values], leg = x, arm = x, other = x }`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoleTable {
    /// Free-flyer entries (vx, vy, vz, wx, wy, wz).
    pub base: [f64; 6],
    /// Every leg joint.
    pub leg: f64,
    /// Every arm joint.
    pub arm: f64,
    /// Any other joint.
    pub other: f64,
}

impl From<RoleValues> for RoleTable {
    fn from(r: RoleValues) -> Self {
        RoleTable { base: r.base, leg: r.leg, arm: r.arm, other: r.other }
    }
}

impl From<RoleTable> for RoleValues {
    fn from(r: RoleTable) -> Self {
        RoleValues { base: r.base, leg: r.leg, arm: r.arm, other: r.other }
    }
}

/// `[estimator.mbko]`: the Kalman observer's covariances (Table D-6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MbkoSection {
    /// Diagonal of Q_p (momentum process noise).
    pub q_p: RoleTable,
    /// Diagonal of Q_τ (external-torque process noise).
    pub q_tau: RoleTable,
    /// Diagonal of Q_q̇ (velocity measurement variances), R = M Q_q̇ Mᵀ (Eq. (D-5)).
    pub q_qdot: RoleTable,
    /// Diagonal entry of A_τ for every DoF (1/s, <= 0).
    pub a_tau: f64,
    /// Trapezoidal input over a tick (true) or zero-order hold as Eq. (B-24) (false).
    pub trapezoidal_input: bool,
    /// Covariance update, Eq. (B-28): "joseph" (default, the thesis's form) or "downdate"
    /// (P - Zᵀ Z, 1.6x faster on the 24-DoF robot); equal in exact arithmetic.
    #[serde(default)]
    pub covariance_update: CovarianceUpdateKind,
}

/// `[estimator.mbko] covariance_update` (see `bumper_pipeline::estimate::CovarianceUpdate`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CovarianceUpdateKind {
    /// `P⁺ = (I - K C) P (I - K C)ᵀ + K R_d Kᵀ`.
    #[default]
    Joseph,
    /// `P⁺ = P - Zᵀ Z`, `Z = U⁻ᵀ C P`.
    Downdate,
}

impl Default for MbkoSection {
    fn default() -> Self {
        MbkoSection {
            q_p: d::MBKO_Q_P.into(),
            q_tau: d::MBKO_Q_TAU.into(),
            q_qdot: d::MBKO_Q_QDOT.into(),
            a_tau: 0.0,
            trapezoidal_input: true,
            covariance_update: CovarianceUpdateKind::Joseph,
        }
    }
}

/// `[estimator]`: which estimator and its parameters (Table D-6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorSection {
    /// "mbo" (default), "discrete_mbo", "higher_order", "mbko", "direct" or "static".
    #[serde(default)]
    pub kind: EstimatorKind,
    /// MBO gains K_O of the six base entries (vx, vy, vz, wx, wy, wz), 1/s (also the discrete MBO's,
    /// γ = exp(-K_O T_s)).
    pub gains_base: [f64; 6],
    /// MBO gain of every leg joint, 1/s.
    pub gains_leg: f64,
    /// MBO gain of every arm joint, 1/s.
    pub gains_arm: f64,
    /// MBO gain of any other joint, 1/s.
    pub gains_other: f64,
    /// Momentum observers (kind = mbo, discrete_mbo) while trotting: one gain K_O (1/s) for every DoF, switched
    /// bumplessly with the mode (bumper's option; 0 = the gains above in every mode).
    #[serde(default)]
    pub trot_gain: f64,
    /// Higher-order observer: K_1..K_r (1/s) for every DoF; r = the number of values.
    #[serde(default = "default_higher_order")]
    pub higher_order_gains: Vec<f64>,
    /// Direct estimation: cut-off of the low-pass on the differentiated velocity (Hz; 0 = none).
    #[serde(default = "default_accel_cutoff")]
    pub direct_accel_cutoff_hz: f64,
    /// `[estimator.mbko]`.
    #[serde(default)]
    pub mbko: MbkoSection,
}

fn default_higher_order() -> Vec<f64> {
    d::THIRD_ORDER_GAINS.to_vec()
}

fn default_accel_cutoff() -> f64 {
    20.0
}

/// `[ft_sensor]`: an F/T sensor in the loop (Appendix D-2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FtSection {
    /// URDF frame of the sensor (its axes are the sensor's).
    pub frame: String,
    /// Low-pass constant α of Eq. (D-2), in (0, 1].
    pub alpha: f64,
    /// Offset: force (N) then moment (N·m), sensor frame.
    pub offset: [f64; 6],
    /// Gripper mass beyond the sensor (kg).
    pub gripper_mass: f64,
    /// Gripper COM in the sensor frame (m).
    pub gripper_com: [f64; 3],
}

/// One `[[hypothesis]]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HypothesisSection {
    /// Name ("arm", "base"); isolation groups refer to it.
    pub name: String,
    /// Frame whose Jacobian is used.
    pub frame: String,
    /// Whether its detection counts in the collision flag (default true); false: it only
    /// takes part in isolation and identification.
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub detect: bool,
}

fn yes() -> bool {
    true
}

fn is_true(b: &bool) -> bool {
    *b
}

/// Which filter (Paper 1 Sec. IV-A).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FilterKind {
    /// Band-pass, Eq. (9) (the thesis's choice).
    #[default]
    BandPass,
    /// Frequency-domain filter, Eq. (11)–(13) (needs `detector.kind = "conventional"`).
    Spectral,
}

/// Window of the frequency-domain filter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WindowKind {
    /// Rectangular.
    Rectangular,
    /// Rising half of a 2 N_w Hann window (Eq. (C-1)).
    HalfHann,
}

/// Reduction over the band.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NormKind {
    /// 1-norm, Eq. (13).
    L1,
    /// 2-norm (the author's MATLAB).
    L2,
}

/// `[filter.spectral]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpectralSection {
    /// Band [ω_min, ω_max] (Hz).
    pub band_hz: [f64; 2],
    /// Frequency resolution Δω (Hz), N_w = 1 / (T_s Δω) (Eq. (12)).
    pub resolution_hz: f64,
    /// Round N_w down to a power of two.
    pub power_of_two: bool,
    /// "half_hann" or "rectangular".
    pub window: WindowKind,
    /// "l1" (Eq. (13)) or "l2".
    pub norm: NormKind,
    /// Ticks between exact resynchronisations of the sliding DFT.
    pub resync_period: usize,
}

impl Default for SpectralSection {
    fn default() -> Self {
        let t = SpectralConfig::thesis(0.0025);
        SpectralSection {
            band_hz: [t.f_min_hz, t.f_max_hz],
            resolution_hz: t.resolution_hz,
            power_of_two: t.power_of_two,
            window: WindowKind::HalfHann,
            norm: NormKind::L1,
            resync_period: t.resync_period,
        }
    }
}

/// `[filter]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilterSection {
    /// "band_pass" (default) or "spectral".
    #[serde(default)]
    pub kind: FilterKind,
    /// Band-pass [ω_min, ω_max] for stance and arm motion (Hz).
    pub band_hz: [f64; 2],
    /// Band-pass while trotting (Hz).
    pub band_trot_hz: [f64; 2],
    /// Low-pass before the trotting band-pass (Hz).
    pub trot_lowpass_hz: f64,
    /// `[filter.spectral]`.
    #[serde(default)]
    pub spectral: SpectralSection,
}

/// Which threshold (Paper 1 Sec. IV-B).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ThresholdKind {
    /// Constant per mode, Eq. (14) (the thesis's choice).
    #[default]
    Constant,
    /// Dynamic on desired joint velocity, Eq. (15) (needs `vdes.*` in the log).
    Velocity,
    /// Dynamic on the force's standard deviation, Eq. (16).
    Sigma,
}

/// `[thresholds.velocity]`, Table D-7.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VelocitySection {
    /// Static part b_stat (N).
    pub b_stat: [f64; 3],
    /// k per leg joint (N, x/y/z).
    pub k_leg: [f64; 3],
    /// k per arm joint (N, x/y/z).
    pub k_arm: [f64; 3],
    /// q̇_max of every leg joint (rad/s).
    pub qdot_max_leg: f64,
    /// q̇_max of every arm joint (rad/s).
    pub qdot_max_arm: f64,
    /// Low-pass on the threshold (Hz).
    pub lowpass_hz: f64,
}

impl Default for VelocitySection {
    fn default() -> Self {
        VelocitySection {
            b_stat: d::VELOCITY_B_STAT,
            k_leg: d::VELOCITY_K_LEG,
            k_arm: d::VELOCITY_K_ARM,
            qdot_max_leg: d::VELOCITY_QDOT_MAX.0,
            qdot_max_arm: d::VELOCITY_QDOT_MAX.1,
            lowpass_hz: d::DYNAMIC_THRESHOLD_LOWPASS_HZ,
        }
    }
}

/// `[thresholds.sigma]`, Table D-8.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SigmaSection {
    /// Static part b_stat (N).
    pub b_stat: [f64; 3],
    /// Gain c (N).
    pub c: [f64; 3],
    /// σ_max (N).
    pub sigma_max: [f64; 3],
    /// Cap F_σ (N).
    pub f_sigma: [f64; 3],
    /// Window N_σ (s).
    pub window_s: f64,
    /// Low-pass on the threshold (Hz).
    pub lowpass_hz: f64,
}

impl Default for SigmaSection {
    fn default() -> Self {
        SigmaSection {
            b_stat: d::SIGMA_B_STAT,
            c: d::SIGMA_C,
            sigma_max: d::SIGMA_MAX,
            f_sigma: d::SIGMA_F_CAP,
            window_s: d::SIGMA_WINDOW_S,
            lowpass_hz: d::DYNAMIC_THRESHOLD_LOWPASS_HZ,
        }
    }
}

/// `[thresholds]`: per mode (N, x/y/z), Table D-9; the dynamic kinds replace the stance and
/// arm-motion sets (trotting keeps its constant set).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThresholdSection {
    /// "constant" (default), "velocity" or "sigma".
    #[serde(default)]
    pub kind: ThresholdKind,
    /// Stance.
    pub stance: [f64; 3],
    /// Arm motion.
    pub arm_motion: [f64; 3],
    /// Trotting.
    pub trot: [f64; 3],
    /// `[thresholds.velocity]`.
    #[serde(default)]
    pub velocity: VelocitySection,
    /// `[thresholds.sigma]`.
    #[serde(default)]
    pub sigma: SigmaSection,
}

/// Which detector.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DetectorKind {
    /// Paper 2's two-peak time-span detector (the thesis's choice).
    #[default]
    TimeSpan,
    /// ε > 1 (Eq. (14)).
    Conventional,
}

/// `[detector]`: the time-span detector.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectorSection {
    /// "time_span" (default) or "conventional".
    #[serde(default)]
    pub kind: DetectorKind,
    /// T_no2peaks (s).
    pub t_no2peaks: f64,
    /// T_rippling (s).
    pub t_rippling: f64,
    /// Warm-up after start (s).
    pub warmup: f64,
    /// Release guard (bumper's addition, 0 = the thesis's detector): the second peak ends a
    /// collision only once |F_c| fell below this fraction of its peak.
    #[serde(default)]
    pub release_fraction: f64,
    /// Bumper's option (false = the thesis's detector): without a second peak a collision ends
    /// once its own axis has stayed inside its threshold for T_no2peaks.
    #[serde(default)]
    pub no2peaks_on_axis: bool,
    /// Bumper's option (0 = the thesis's detector): within this time (s) after a collision
    /// ended, an opposite first peak on its axis is its release, not a new collision.
    #[serde(default)]
    pub release_window: f64,
}

/// `[mode]`: the rule for the mode when a log has no `mode` column.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModeSection {
    /// Arm motion while any arm joint's |q̇_des| exceeds this (rad/s).
    pub arm_vdes_bound: f64,
    /// Trotting while a foot left the ground within this time (s).
    pub trot_hold: f64,
    /// Arm motion held this long after the arm stops (s).
    pub arm_hold: f64,
}

impl Default for ModeSection {
    fn default() -> Self {
        ModeSection { arm_vdes_bound: d::MODE_VDES_BOUND, trot_hold: d::MODE_HOLD_S, arm_hold: d::MODE_HOLD_S }
    }
}

/// One `[[isolation.group]]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroupSection {
    /// Name: a hypothesis name.
    pub name: String,
    /// URDF joints whose response isolates a collision to this group.
    pub joints: Vec<String>,
    /// URDF links of the group, as an alternative to joints: each stands for the movable joint
    /// that carries it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub links: Vec<String>,
    /// Threshold per joint, then per link (N·m).
    pub thresholds: Vec<f64>,
}

/// `[isolation]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IsolationSection {
    /// Group when no configured joint responds (a hypothesis name).
    pub default_group: String,
    /// "joint_torques" (default, the thesis's rule) or "residual" (the group whose hypothesis
    /// leaves the least of τ̂ unexplained).
    #[serde(default)]
    pub method: IsolationMethodKind,
    /// Groups.
    pub group: Vec<GroupSection>,
}

/// `[isolation] method` (see `bumper_pipeline::isolate::IsolationMethod`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IsolationMethodKind {
    /// The most distal joint whose band-passed τ̂' crosses its threshold (Paper 2 Sec. III-B).
    #[default]
    JointTorques,
    /// The smallest residual of the wrench estimate over the collision.
    Residual,
    /// The smallest residual among the groups the chain rule allows (groups proximal to a
    /// joint that crossed its threshold are ruled out).
    ResidualChain,
}

/// `[identification]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdentificationSection {
    /// Cut-off of the disturbance low-pass (Hz).
    pub cutoff_hz: f64,
    /// Look-back (s) in stance and arm motion: `F_dis` is frozen at its value this long before
    /// the detection (bumper's option; 0 = the thesis).
    #[serde(default)]
    pub lookback_s: f64,
    /// Look-back (s) while trotting.
    #[serde(default)]
    pub lookback_trot_s: f64,
    /// Cut-off (Hz) of the low-pass on `F_c` before its magnitude and peak (bumper's option;
    /// 0 = the thesis).
    #[serde(default)]
    pub force_lowpass_hz: f64,
}

/// The comment over `[log]` in [`ConfigFile::to_commented_toml`].
const LOG_NOTE: &str = "# Logs (docs/log-format.md, *Other logs*): column names, {joint} / {frame} standing for a URDF joint's (log)\n\
     # name / a contact frame; time_scale = seconds per unit of the time column (1e-9: nanosecond stamps);\n\
     # base_orientation = the quaternion's x y z w columns; base_velocity_frame = base | world (both base velocities);\n\
     # angle_unit = rad | deg (revolute joints' q, v, vdes and the base's angular velocity).";

/// The whole file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigFile {
    /// `[robot]`.
    pub robot: RobotSection,
    /// `[estimator]`.
    pub estimator: EstimatorSection,
    /// `[[hypothesis]]`.
    pub hypothesis: Vec<HypothesisSection>,
    /// `[filter]`.
    pub filter: FilterSection,
    /// `[thresholds]`.
    pub thresholds: ThresholdSection,
    /// `[detector]`.
    pub detector: DetectorSection,
    /// `[isolation]`.
    pub isolation: IsolationSection,
    /// `[identification]`.
    pub identification: IdentificationSection,
    /// `[mode]`.
    #[serde(default)]
    pub mode: ModeSection,
    /// `[ft_sensor]` (absent: no sensor).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ft_sensor: Option<FtSection>,
    /// `[log]`: the logs' column names and conventions (absent: bumper's format,
    /// docs/log-format.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log: Option<LogColumns>,
}

impl ConfigFile {
    /// The thesis's parameters for the bundled anymal-kinova.
    pub fn anymal_kinova() -> ConfigFile {
        let g = d::MBO_GAINS;
        ConfigFile {
            robot: RobotSection {
                ts: 0.0025,
                feet: d::ANYMAL_FEET.iter().map(|s| s.to_string()).collect(),
                arm_tip: d::ANYMAL_ARM_TIP.into(),
                contact_hold: d::CONTACT_HOLD_S,
            },
            estimator: EstimatorSection {
                kind: EstimatorKind::Mbo,
                gains_base: g.base,
                gains_leg: g.leg,
                gains_arm: g.arm,
                gains_other: g.other,
                trot_gain: 0.0,
                higher_order_gains: default_higher_order(),
                direct_accel_cutoff_hz: default_accel_cutoff(),
                mbko: MbkoSection::default(),
            },
            hypothesis: vec![
                HypothesisSection { name: "arm".into(), frame: d::ANYMAL_ARM_TIP.into(), detect: true },
                HypothesisSection { name: "base".into(), frame: "base".into(), detect: true },
            ],
            filter: FilterSection {
                kind: FilterKind::BandPass,
                band_hz: [0.4, 3.0],
                band_trot_hz: [0.1, 1.5],
                trot_lowpass_hz: d::TROT_LOWPASS_HZ,
                spectral: SpectralSection::default(),
            },
            thresholds: ThresholdSection {
                kind: ThresholdKind::Constant,
                stance: d::THRESHOLDS.stance,
                arm_motion: d::THRESHOLDS.arm_motion,
                trot: d::THRESHOLDS.trot,
                velocity: VelocitySection::default(),
                sigma: SigmaSection::default(),
            },
            detector: DetectorSection {
                kind: DetectorKind::TimeSpan,
                t_no2peaks: 2.5,
                t_rippling: 0.6,
                warmup: 2.5,
                release_fraction: 0.0,
                no2peaks_on_axis: false,
                release_window: 0.0,
            },
            isolation: IsolationSection {
                default_group: "base".into(),
                method: IsolationMethodKind::JointTorques,
                group: vec![GroupSection {
                    name: "arm".into(),
                    joints: d::anymal_arm_joints(),
                    links: Vec::new(),
                    thresholds: d::ISOLATION_THRESHOLDS.to_vec(),
                }],
            },
            identification: IdentificationSection {
                cutoff_hz: d::IDENTIFICATION_HZ,
                lookback_s: 0.0,
                lookback_trot_s: 0.0,
                force_lowpass_hz: 0.0,
            },
            mode: ModeSection::default(),
            ft_sensor: None,
            log: None,
        }
    }

    /// Every estimator x (filter, detector) x threshold combination of the kinds that go together
    /// (6 x 3 x 3 = 54; the frequency-domain filter only with the conventional detector), derived
    /// from this file, with a label "estimator/filter/threshold/detector".
    pub fn kind_combinations(&self) -> Vec<(String, ConfigFile)> {
        use EstimatorKind as E;
        let mut out = Vec::new();
        for est in [E::Mbo, E::DiscreteMbo, E::HigherOrder, E::Mbko, E::Direct, E::Static] {
            for (filter, detector) in [
                (FilterKind::BandPass, DetectorKind::TimeSpan),
                (FilterKind::BandPass, DetectorKind::Conventional),
                (FilterKind::Spectral, DetectorKind::Conventional),
            ] {
                for thr in [ThresholdKind::Constant, ThresholdKind::Velocity, ThresholdKind::Sigma] {
                    let mut c = self.clone();
                    c.estimator.kind = est;
                    c.filter.kind = filter;
                    c.detector.kind = detector;
                    c.thresholds.kind = thr;
                    out.push((format!("{est:?}/{filter:?}/{thr:?}/{detector:?}"), c));
                }
            }
        }
        out
    }

    /// True when `model` is the bundled anymal-kinova (by its URDF robot name and the link and
    /// joint names the default configuration uses), wherever its file lives.
    pub fn is_anymal_kinova(model: &Model) -> bool {
        let c = ConfigFile::anymal_kinova();
        model.name == "anymal"
            && c.robot.feet.iter().chain([&c.robot.arm_tip]).all(|f| model.frame_id(f).is_some())
            && c.hypothesis.iter().all(|h| model.frame_id(&h.frame).is_some())
            && c.isolation.group.iter().flat_map(|g| &g.joints).all(|j| model.joint_id(j).is_some())
    }

    /// The configuration that applies to `model` without a `--config`: the thesis's for the
    /// bundled robot; `None` for any other robot (propose one with [`crate::propose::propose`]).
    pub fn default_for(model: &Model) -> Option<ConfigFile> {
        Self::is_anymal_kinova(model).then(ConfigFile::anymal_kinova)
    }

    /// The configuration file at `path`, or without one the built-in configuration of the bundled
    /// robot ([`ConfigFile::default_for`]); messages name the file, or [`DEFAULT_CONFIG_NAME`].
    pub fn load(path: Option<&str>, model: &Model) -> Result<ConfigFile, ConfigFileError> {
        match path {
            None => Self::default_for(model).ok_or_else(|| ConfigFileError::NoDefault { robot: model.name.clone() }),
            Some(file) => {
                let text = std::fs::read_to_string(file)
                    .map_err(|e| ConfigFileError::Io { file: file.into(), message: e.to_string() })?;
                Self::from_toml(&text, file)
            }
        }
    }

    /// Parses TOML text (`file` names it in messages).
    pub fn from_toml(text: &str, file: &str) -> Result<ConfigFile, ConfigFileError> {
        toml::from_str(text).map_err(|e| ConfigFileError::Parse { file: file.into(), message: e.to_string() })
    }

    /// The file as TOML with a comment header per section (what `bumper config default` prints).
    pub fn to_commented_toml(&self) -> String {
        let body = toml::to_string(self).unwrap_or_default();
        let notes: [(&str, &str); 16] = [
            (
                "[robot]",
                "# Robot structure: sampling time T_s (s), foot frames (point contacts), the arm's tip frame (\"\" = none),\n\
                 # contact_hold (s): a foot stays in the wrench estimate's contact set this long after its flag clears (0: the flags as given).",
            ),
            (
                "[estimator]",
                "# Step 1, torque estimator (Paper 1 Sec. III): kind = mbo | discrete_mbo | higher_order | mbko | direct | static.\n\
                 # MBO gains K_O (1/s) per DoF role, Table D-6; higher_order_gains = K_1..K_r (r = their count);\n\
                 # trot_gain (kind = mbo, discrete_mbo): one K_O (1/s) on every DoF while trotting (0: the gains above in every mode).",
            ),
            (
                "[estimator.mbko]",
                "# Momentum-based Kalman observer (Eq. (6)/(7)): A_tau diagonal, input discretisation,\n\
                 # covariance_update = joseph (Eq. (B-28) as written) | downdate (P - Z^T Z: equal, 1.6x faster).",
            ),
            ("[estimator.mbko.q_p]", "# Q_p diagonal per role (Table D-6)."),
            ("[estimator.mbko.q_tau]", "# Q_tau diagonal per role (Table D-6)."),
            (
                "[estimator.mbko.q_qdot]",
                "# Q_qdot: velocity noise variances per role ((rad/s)^2), R = M Q_qdot M^T (Eq. (D-5)).",
            ),
            (
                "[[hypothesis]]",
                "# Collision hypotheses of the wrench estimate (Paper 2 Eq. (3)): name, frame;\n# detect = false: the hypothesis takes part in isolation and identification only, not in detection.",
            ),
            (
                "[filter]",
                "# Step 2, filter: kind = band_pass (Eq. (9)) | spectral (Eq. (11)-(13), needs detector kind = conventional).\n\
                 # Band-pass (Hz): stance/arm motion, trotting, and the 1 Hz pre-low-pass when trotting.",
            ),
            (
                "[filter.spectral]",
                "# Frequency-domain filter: band (Hz), resolution (Hz, Eq. (12)), window half_hann | rectangular, norm l1 | l2.",
            ),
            (
                "[thresholds]",
                "# Thresholds: kind = constant (Eq. (14), per mode, x/y/z in N, Table D-9) | velocity (Eq. (15)) | sigma (Eq. (16)).\n\
                 # The dynamic kinds replace the stance and arm-motion sets; trotting keeps its constant set.",
            ),
            (
                "[thresholds.velocity]",
                "# Eq. (15), Table D-7: b_stat (N), k per leg/arm joint (N), qdot_max (rad/s), low-pass (Hz).",
            ),
            (
                "[thresholds.sigma]",
                "# Eq. (16), Table D-8: b_stat, c, sigma_max, cap F_sigma (N), window (s), low-pass (Hz).",
            ),
            (
                "[detector]",
                "# Detector: kind = time_span (Paper 2 Sec. III-A) | conventional; T_no2peaks, T_rippling, warm-up (s);\n\
                 # release_fraction > 0: the second peak ends a collision only once |F_c| < fraction x its peak (0: thesis);\n\
                 # no2peaks_on_axis: without a second peak, end once the collision's own axis stayed inside for T_no2peaks (false: thesis, all three axes);\n\
                 # release_window (s): after a collision ended, an opposite first peak on its axis within this time is its release, not a new collision (0: thesis).",
            ),
            (
                "[isolation]",
                "# Step 3, isolation (Paper 2 Sec. III-B): body groups of joints with thresholds (N m); default group;\n\
                 # method = joint_torques (the thesis's rule) | residual (the group whose wrench hypothesis explains tau_ext best)\n\
                 # | residual_chain (residual among the groups not proximal to a joint that crossed its threshold).",
            ),
            ("[[isolation.group]]", "# A body group: a hypothesis name, its joints and their thresholds (N m)."),
            (
                "[identification]",
                "# Step 4, identification (Paper 2 Eq. (6)): cut-off of the disturbance low-pass (Hz);\n\
                 # lookback_s, lookback_trot_s (s): F_dis frozen at its value this long before the detection (0: the thesis);\n\
                 # force_lowpass_hz (Hz): F_c low-passed before its magnitude and peak (0: the thesis).",
            ),
        ];
        let extra = [
            (
                "[mode]",
                "# Mode when a log has no mode column: arm motion while an arm |qdot_des| > bound (rad/s), holds (s).",
            ),
            (
                "[ft_sensor]",
                "# F/T sensor (Appendix D-2): frame, low-pass alpha, offset (N, N m), gripper mass (kg) and COM (m).",
            ),
            ("[log]", LOG_NOTE),
            ("[log.joint_names]", "# A joint's name in the log's columns, by URDF joint name, where they differ."),
        ];
        let notes: Vec<(&str, &str)> = notes.into_iter().chain(extra).collect();
        let mut out = String::from(
            "# bumper pipeline configuration (parameters from J. van Dam's thesis, Tables D-6 to D-10).\n\
             # Unknown keys are errors. Values are validated when the pipeline is built.\n",
        );
        let mut seen: Vec<&str> = Vec::new();
        for line in body.lines() {
            if line.trim().is_empty() && out.ends_with("\n\n") {
                continue;
            }
            if let Some((h, note)) = notes.iter().find(|(h, _)| line.trim() == *h)
                && !seen.contains(h)
            {
                seen.push(h);
                if !out.ends_with("\n\n") {
                    out.push('\n');
                }
                out.push_str(note);
                out.push('\n');
            }
            out.push_str(line);
            out.push('\n');
        }
        if self.log.is_none() {
            // The section's keys with their defaults (bumper's format), commented out.
            let example = ConfigFile { log: Some(LogColumns::default()), ..self.clone() };
            let body = toml::to_string(&example).unwrap_or_default();
            if let Some(at) = body.find("[log]") {
                out.push('\n');
                out.push_str(LOG_NOTE);
                out.push_str(
                    "\n# Without it, bumper's format: the defaults below. Uncomment and edit to read other logs.\n",
                );
                for line in body[at..].lines() {
                    out.push_str(if line.is_empty() { "#" } else { "# " });
                    out.push_str(line);
                    out.push('\n');
                }
            }
        }
        out
    }

    /// The log reader's column map from `[log]` (None without the section: bumper's format),
    /// checked against `model`.
    pub fn column_map(&self, model: &Model, file: &str) -> Result<Option<Arc<ColumnMap>>, ConfigFileError> {
        self.log
            .as_ref()
            .map(|l| l.map_for(model).map(Arc::new).map_err(|error| ConfigFileError::Log { file: file.into(), error }))
            .transpose()
    }

    /// Builds the pipeline configuration for `model` (names resolved; numbers validated by
    /// [`bumper_pipeline::Pipeline::new`]).
    pub fn to_pipeline(&self, model: &Model, file: &str) -> Result<PipelineConfig, ConfigFileError> {
        let inv = |error: ConfigError| ConfigFileError::Invalid { file: file.into(), error };
        let ts = self.robot.ts;
        let feet: Vec<&str> = self.robot.feet.iter().map(String::as_str).collect();
        let tip = (!self.robot.arm_tip.is_empty()).then_some(self.robot.arm_tip.as_str());
        let roles: DofRoles = DofRoles::from_tree(model, &feet, tip).map_err(inv)?;
        let e = &self.estimator;
        let gains = RoleValues { base: e.gains_base, leg: e.gains_leg, arm: e.gains_arm, other: e.gains_other };
        let mbo = MboConfig { ts, gains: gains.expand(&roles) };
        // Every alternative is validated, not only the selected one: a bad value in a section
        // that is switched off today is still reported (by `bumper config check`).
        let alternatives = [
            EstimatorConfig::ContinuousMbo(mbo.clone()),
            EstimatorConfig::DiscreteMbo(mbo),
            EstimatorConfig::HigherOrderMbo(HigherOrderMboConfig {
                ts,
                gains: e.higher_order_gains.iter().map(|&k| vec![k; model.nv]).collect(),
            }),
            EstimatorConfig::Mbko(MbkoConfig {
                ts,
                a_tau: vec![e.mbko.a_tau; model.nv],
                q_p: RoleValues::from(e.mbko.q_p).expand(&roles),
                q_tau: RoleValues::from(e.mbko.q_tau).expand(&roles),
                q_qdot: RoleValues::from(e.mbko.q_qdot).expand(&roles),
                trapezoidal_input: e.mbko.trapezoidal_input,
                covariance_update: match e.mbko.covariance_update {
                    CovarianceUpdateKind::Joseph => CovarianceUpdate::Joseph,
                    CovarianceUpdateKind::Downdate => CovarianceUpdate::Downdate,
                },
            }),
            EstimatorConfig::Direct(DirectConfig {
                ts,
                static_only: e.kind == EstimatorKind::Static,
                accel_cutoff_hz: (e.direct_accel_cutoff_hz > 0.0).then_some(e.direct_accel_cutoff_hz),
            }),
        ];
        for a in &alternatives {
            bumper_pipeline::estimate::Estimator::new(a, model.nv).map_err(|err| {
                inv(ConfigError::Invalid { what: format!("[estimator] ({})", a.name()), error: Box::new(err) })
            })?;
        }
        if !(e.trot_gain.is_finite() && e.trot_gain >= 0.0) {
            return Err(inv(ConfigError::OutOfRange {
                what: "[estimator] trot_gain (1/s)".into(),
                value: e.trot_gain,
                requirement: "must be positive and finite (0: the same gains in every mode)".into(),
            }));
        }
        for (key, v) in
            [("lookback_s", self.identification.lookback_s), ("lookback_trot_s", self.identification.lookback_trot_s)]
        {
            let max = bumper_pipeline::identify::MAX_LOOKBACK_S;
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                return Err(inv(ConfigError::OutOfRange {
                    what: format!("[identification] {key} (s)"),
                    value: v,
                    requirement: format!("must lie in [0, {max}] s"),
                }));
            }
        }
        let fl = self.identification.force_lowpass_hz;
        if !(fl.is_finite() && fl >= 0.0 && fl < 0.5 / ts) {
            return Err(inv(ConfigError::OutOfRange {
                what: "[identification] force_lowpass_hz (Hz)".into(),
                value: fl,
                requirement: format!("must lie in [0, Nyquist = {} Hz) (0: off)", 0.5 / ts),
            }));
        }
        let [mbo, discrete, higher, mbko, direct] = alternatives;
        let estimator = match e.kind {
            EstimatorKind::Mbo => mbo,
            EstimatorKind::DiscreteMbo => discrete,
            EstimatorKind::HigherOrder => higher,
            EstimatorKind::Mbko => mbko,
            EstimatorKind::Direct | EstimatorKind::Static => direct,
        };
        let mut thresholds = Vec::new();
        let mut groups = Vec::new();
        for g in &self.isolation.group {
            if g.thresholds.len() != g.joints.len() + g.links.len() {
                return Err(inv(ConfigError::Length {
                    what: format!("isolation.group '{}' thresholds (one per joint, then per link)", g.name),
                    expected: g.joints.len() + g.links.len(),
                    found: g.thresholds.len(),
                }));
            }
            let mut joints = g.joints.clone();
            for l in &g.links {
                let joint = model
                    .frame_id(l)
                    .filter(|&f| model.frames[f].kind == bumper_dynamics::FrameKind::Link)
                    .map(|f| model.frames[f].parent_joint)
                    .filter(|&j| model.joints[j].nv == 1)
                    .ok_or_else(|| {
                        inv(ConfigError::UnknownName {
                            what: format!("isolation.group '{}' links (a link moved by a 1-DoF joint)", g.name),
                            kind: "link",
                            name: l.clone(),
                        })
                    })?;
                joints.push(model.joints[joint].name.clone());
            }
            thresholds.extend(&g.thresholds);
            groups.push(BodyGroup { name: g.name.clone(), joints });
        }
        let band = BandPassConfig { ts, f_min_hz: self.filter.band_hz[0], f_max_hz: self.filter.band_hz[1] };
        let sp = &self.filter.spectral;
        let spectral = SpectralConfig {
            ts,
            resolution_hz: sp.resolution_hz,
            power_of_two: sp.power_of_two,
            f_min_hz: sp.band_hz[0],
            f_max_hz: sp.band_hz[1],
            window: match sp.window {
                WindowKind::Rectangular => Window::Rectangular,
                WindowKind::HalfHann => Window::HalfHann,
            },
            norm: match sp.norm {
                NormKind::L1 => BandNorm::L1,
                NormKind::L2 => BandNorm::L2,
            },
            resync_period: sp.resync_period,
        };
        bumper_pipeline::detect::SpectralFilter::<3>::new(&spectral)
            .map_err(|err| inv(ConfigError::Invalid { what: "[filter.spectral]".into(), error: Box::new(err) }))?;
        let filter = match self.filter.kind {
            FilterKind::BandPass => FilterChoice::BandPass,
            FilterKind::Spectral => FilterChoice::Spectral(spectral),
        };
        let t = &self.thresholds;
        let v = &t.velocity;
        let mut dofs = Vec::new();
        let mut vgains = Vec::new();
        let mut qdot_max = Vec::new();
        for (k, r) in roles.roles.iter().enumerate() {
            let (g, q) = match r {
                Role::Leg => (v.k_leg, v.qdot_max_leg),
                Role::Arm => (v.k_arm, v.qdot_max_arm),
                _ => continue,
            };
            dofs.push(k);
            vgains.push(g);
            qdot_max.push(q);
        }
        let velocity =
            VelocityThresholdConfig { ts, b_stat: v.b_stat, gains: vgains, qdot_max, lowpass_hz: v.lowpass_hz };
        bumper_pipeline::detect::VelocityThreshold::new(&velocity)
            .map_err(|err| inv(ConfigError::Invalid { what: "[thresholds.velocity]".into(), error: Box::new(err) }))?;
        let sg = &t.sigma;
        if !(sg.window_s.is_finite() && sg.window_s >= 2.0 * ts) {
            return Err(inv(ConfigError::OutOfRange {
                what: "thresholds.sigma.window_s".into(),
                value: sg.window_s,
                requirement: format!("must be at least two samples ({} s)", 2.0 * ts),
            }));
        }
        let sigma = SigmaThresholdConfig {
            ts,
            b_stat: sg.b_stat,
            c: sg.c,
            sigma_max: sg.sigma_max,
            f_sigma: sg.f_sigma,
            window: (sg.window_s / ts).round() as usize,
            lowpass_hz: sg.lowpass_hz,
        };
        bumper_pipeline::detect::SigmaThreshold::new(&sigma)
            .map_err(|err| inv(ConfigError::Invalid { what: "[thresholds.sigma]".into(), error: Box::new(err) }))?;
        let threshold = match t.kind {
            ThresholdKind::Constant => ThresholdChoice::Constant,
            ThresholdKind::Velocity => ThresholdChoice::Velocity { cfg: velocity, dofs },
            ThresholdKind::Sigma => ThresholdChoice::Sigma(sigma),
        };
        let cfg = PipelineConfig {
            ts,
            estimator,
            trot_gains: if e.trot_gain == 0.0 { Vec::new() } else { vec![e.trot_gain; model.nv] },
            ft: self.ft_sensor.as_ref().map(|f| FtConfig {
                frame: f.frame.clone(),
                alpha: f.alpha,
                offset: f.offset,
                gripper_mass: f.gripper_mass,
                gripper_com: f.gripper_com,
            }),
            wrench: WrenchConfig {
                feet: self.robot.feet.clone(),
                hypotheses: self
                    .hypothesis
                    .iter()
                    .map(|h| HypothesisConfig { name: h.name.clone(), frame: h.frame.clone(), offset: [0.0; 3] })
                    .collect(),
                rank_tolerance: 1e-4,
                damping: 0.0,
            },
            detect: if self.hypothesis.iter().all(|h| h.detect) {
                Vec::new()
            } else {
                self.hypothesis.iter().map(|h| h.detect).collect()
            },
            contact_hold: self.robot.contact_hold,
            filter,
            band,
            band_trot: BandPassConfig {
                ts,
                f_min_hz: self.filter.band_trot_hz[0],
                f_max_hz: self.filter.band_trot_hz[1],
            },
            trot_lowpass_hz: self.filter.trot_lowpass_hz,
            thresholds: ModeThresholds { stance: t.stance, arm_motion: t.arm_motion, trot: t.trot },
            threshold,
            detector_kind: match self.detector.kind {
                DetectorKind::TimeSpan => DetectorChoice::TimeSpan,
                DetectorKind::Conventional => DetectorChoice::Conventional,
            },
            detector: TimeSpanConfig {
                ts,
                t_no2peaks: self.detector.t_no2peaks,
                t_rippling: self.detector.t_rippling,
                warmup: self.detector.warmup,
                release_fraction: self.detector.release_fraction,
                no2peaks_on_axis: self.detector.no2peaks_on_axis,
                release_window: self.detector.release_window,
            },
            isolation: IsolationConfig {
                band,
                groups,
                thresholds,
                default_group: self.isolation.default_group.clone(),
                method: match self.isolation.method {
                    IsolationMethodKind::JointTorques => bumper_pipeline::isolate::IsolationMethod::JointTorques,
                    IsolationMethodKind::Residual => bumper_pipeline::isolate::IsolationMethod::Residual,
                    IsolationMethodKind::ResidualChain => bumper_pipeline::isolate::IsolationMethod::ResidualChain,
                },
            },
            identification_hz: self.identification.cutoff_hz,
            identification_lookback_s: [self.identification.lookback_s, self.identification.lookback_trot_s],
            identification_force_lowpass_hz: self.identification.force_lowpass_hz,
            mode_rule: ModeRuleConfig {
                arm_dofs: roles.of(Role::Arm),
                vdes_bound: self.mode.arm_vdes_bound,
                trot_hold: self.mode.trot_hold,
                arm_hold: self.mode.arm_hold,
            },
        };
        // Validate everything now, with the file named.
        bumper_pipeline::Pipeline::new(&cfg, model).map_err(inv)?;
        Ok(cfg)
    }
}
