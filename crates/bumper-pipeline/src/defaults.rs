//! The thesis's parameters (Table D-6) mapped onto a model's DoFs by role (base / leg / arm),
//! not by index: any robot whose feet and arm tip are named gets the same gains per role.

use crate::error::ConfigError;
use crate::estimate::{HigherOrderMboConfig, MbkoConfig, MboConfig};
use crate::pipeline::ModeThresholds;
use crate::terms::{DofRoles, RoleValues};
use crate::wrench::{HypothesisConfig, WrenchConfig};
use bumper_dynamics::Model;

/// Largest magnitude an input entry may have (q in m and rad, v in m/s and rad/s, `Sᵀ τ_m` in N
/// and N·m, q̇_des, the F/T reading in N and N·m): no robot comes near 10⁹ in any of these, so an
/// entry beyond it (finite or not) is a corrupt value, and the pipeline treats it like NaN — the
/// tick (or the F/T reading, or that desired velocity) is skipped and counted. Within it, no
/// product or square of the pipeline can overflow.
pub const INPUT_LIMIT: f64 = 1e9;

/// The longest stretch of missing ticks (s) the pipeline bridges for the torque estimator (50 ms:
/// 20 ticks at 400 Hz). After lost ticks, or ticks skipped for their state, it steps the
/// estimator through the missing ones on inputs interpolated linearly between the ticks on
/// either side, so that the observers' integrals see the momentum change across the hole; after
/// a longer gap they re-anchor. With ticks dropped every 2 s from the demo logs
/// (`short_gaps_are_bridged_without_false_detections` in tests/faults.rs), re-anchoring after a
/// single lost tick leaves 6.3–9.0 N·m of error in `τ̂_ext` (one noisy sample carried forward),
/// false detections and a missed collision; bridged, 0.17–0.32 N·m after one lost tick and
/// 1.7–2.9 N·m after 20, with the detections of the complete log. A bridged tick costs one
/// estimator step more per missing tick, on top of the interpolation of its terms (`bumper
/// bench`: ~0.1 us for the momentum observers; 0.5 us for the MBKO, which keeps its last gain
/// across the hole instead of forming a new one in ~10 us), so the tick after 50 ms of holes
/// takes up to 20 of them (`bumper bench`, row `pipeline (the tick after 20 lost ticks:
/// bridged)`).
pub const BRIDGE_MAX_S: f64 = 0.05;

/// At most this many missing ticks are bridged, whatever [`BRIDGE_MAX_S`] is at a fast control
/// rate (32: 32 ms at 1 kHz), which bounds the cost of the tick after a hole.
pub const BRIDGE_MAX_TICKS: u32 = 32;

/// Feet of the bundled anymal-kinova.
pub const ANYMAL_FEET: [&str; 4] = ["LF_FOOT", "LH_FOOT", "RF_FOOT", "RH_FOOT"];
/// Arm tip of the bundled anymal-kinova (the thesis's arm hypothesis is the end effector).
pub const ANYMAL_ARM_TIP: &str = "j2s6s200_end_effector";

/// Constant thresholds per mode (N, x/y/z), Table D-9 (stance's row is lost in the thesis text;
/// 1.8 N is the value of the author's public code).
pub const THRESHOLDS: ModeThresholds =
    ModeThresholds { stance: [1.8; 3], arm_motion: [4.0, 3.0, 6.5], trot: [12.7, 10.0, 7.5] };
/// Isolation thresholds of the six arm joints (N·m), Appendix D-4-3.
pub const ISOLATION_THRESHOLDS: [f64; 6] = [1.30, 3.50, 1.70, 0.075, 0.95, 0.16];
/// Low-pass before the trotting band-pass (Hz), the author's code.
pub const TROT_LOWPASS_HZ: f64 = 1.0;
/// Identification low-pass cut-off f_c (Hz), Paper 2 Sec. III-C.
pub const IDENTIFICATION_HZ: f64 = 0.5;
/// Mode rule: arm motion while an arm joint's |q̇_des| exceeds this (rad/s).
pub const MODE_VDES_BOUND: f64 = 0.05;
/// Mode rule: hold time of trot and arm motion after the last evidence (s).
pub const MODE_HOLD_S: f64 = 0.5;
/// A foot stays in the wrench estimate's contact set this long after its contact flag clears
/// (s; bumper's addition, see [`crate::PipelineConfig::contact_hold`]): four time constants of
/// the legs' momentum-observer gain (K_O = 40 /s, Table D-6), after which 2 % of the foot's
/// force is left in τ̂.
pub const CONTACT_HOLD_S: f64 = 0.1;
/// Velocity threshold (Table D-7): static part (N).
pub const VELOCITY_B_STAT: [f64; 3] = [2.0, 1.1, 3.0];
/// Velocity threshold (Table D-7): gains k per leg joint (N, x/y/z).
pub const VELOCITY_K_LEG: [f64; 3] = [2.0, 2.0, 2.0];
/// Velocity threshold (Table D-7): gains k per arm joint (N, x/y/z).
pub const VELOCITY_K_ARM: [f64; 3] = [5.0, 5.0, 20.0];
/// Velocity threshold: q̇_max of leg and arm joints (rad/s) — Table D-7 lists measured per-joint
/// maxima of the thesis's datasets (0.13–0.70 rad/s); bumper's default is one value per role.
pub const VELOCITY_QDOT_MAX: (f64, f64) = (0.3, 0.3);
/// Velocity and σ thresholds: low-pass cut-off on the threshold (Hz), Table D-7/D-8.
pub const DYNAMIC_THRESHOLD_LOWPASS_HZ: f64 = 3.0;
/// σ threshold (Table D-8): static part (N).
pub const SIGMA_B_STAT: [f64; 3] = [1.0, 0.7, 3.0];
/// σ threshold (Table D-8): σ_max (N).
pub const SIGMA_MAX: [f64; 3] = [22.3234, 24.7723, 17.0872];
/// σ threshold (Table D-8): cap F_σ (N).
pub const SIGMA_F_CAP: [f64; 3] = [3.0, 3.0, 4.0];
/// σ threshold (Table D-8): constant c (N).
pub const SIGMA_C: [f64; 3] = [45.0, 35.0, 20.0];
/// σ threshold (Table D-8): window (s).
pub const SIGMA_WINDOW_S: f64 = 1.0;

/// The six arm joints of the bundled anymal-kinova.
pub fn anymal_arm_joints() -> Vec<String> {
    (1..=6).map(|i| format!("j2s6s200_joint_{i}")).collect()
}

/// Continuous/discrete MBO gains K_O (1/s), Table D-6.
pub const MBO_GAINS: RoleValues =
    RoleValues { base: [15.0, 15.0, 3.0, 15.0, 3.0, 15.0], leg: 40.0, arm: 10.0, other: 10.0 };
/// MBKO Q_p diagonal, Table D-6.
pub const MBKO_Q_P: RoleValues = RoleValues { base: [10.0; 6], leg: 1.0, arm: 20.0, other: 1.0 };
/// MBKO Q_τ diagonal, Table D-6.
pub const MBKO_Q_TAU: RoleValues = RoleValues { base: [5.0e3; 6], leg: 0.5e3, arm: 5.0e3, other: 0.5e3 };
/// MBKO Q_q̇ (velocity variances). Table D-6's values did not survive in the thesis text; this is
/// the variance of the velocity noise of bumper's MuJoCo world ((5e-3 rad/s)²).
pub const MBKO_Q_QDOT: RoleValues = RoleValues { base: [2.5e-5; 6], leg: 2.5e-5, arm: 2.5e-5, other: 2.5e-5 };
/// Third-order MBO default gains: a triple pole at -15 rad/s, (K_1, K_2, K_3) = (5, 15, 45).
/// (Table D-6's 15, 0.8, 0.8 make Eq. (B-18)/(B-19) as printed unstable; see [`crate::estimate::HigherOrderMbo`].)
pub const THIRD_ORDER_GAINS: [f64; 3] = [5.0, 15.0, 45.0];

/// Roles of the bundled robot's DoFs.
pub fn anymal_roles(model: &Model) -> Result<DofRoles, ConfigError> {
    DofRoles::from_tree(model, &ANYMAL_FEET, Some(ANYMAL_ARM_TIP))
}

/// Continuous/discrete MBO configuration with the thesis's gains.
pub fn mbo(roles: &DofRoles, ts: f64) -> MboConfig {
    MboConfig { ts, gains: MBO_GAINS.expand(roles) }
}

/// Third-order MBO configuration.
pub fn third_order(roles: &DofRoles, ts: f64) -> HigherOrderMboConfig {
    let n = roles.roles.len();
    HigherOrderMboConfig { ts, gains: THIRD_ORDER_GAINS.iter().map(|&k| vec![k; n]).collect() }
}

/// MBKO configuration with the thesis's covariances.
pub fn mbko(roles: &DofRoles, ts: f64) -> MbkoConfig {
    MbkoConfig {
        ts,
        a_tau: vec![0.0; roles.roles.len()],
        q_p: MBKO_Q_P.expand(roles),
        q_tau: MBKO_Q_TAU.expand(roles),
        q_qdot: MBKO_Q_QDOT.expand(roles),
        trapezoidal_input: true,
        covariance_update: crate::estimate::CovarianceUpdate::Joseph,
    }
}

/// Wrench estimation with the thesis's two hypotheses: the arm (end effector) and the base.
pub fn anymal_wrench() -> WrenchConfig {
    WrenchConfig {
        feet: ANYMAL_FEET.iter().map(|s| s.to_string()).collect(),
        hypotheses: vec![
            HypothesisConfig { name: "arm".into(), frame: ANYMAL_ARM_TIP.into(), offset: [0.0; 3] },
            HypothesisConfig { name: "base".into(), frame: "base".into(), offset: [0.0; 3] },
        ],
        rank_tolerance: 1e-4,
        damping: 0.0,
    }
}
