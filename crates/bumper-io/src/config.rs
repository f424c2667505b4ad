//! The pipeline's TOML configuration file (`bumper config default > bumper.toml`).
//!
//! One file holds every parameter of steps 1–4 with the thesis's values as defaults. Unknown keys
//! are errors (a typo must not silently fall back to a default); TOML syntax errors name the line
//! and column; values are validated when the pipeline is built ([`ConfigFile::to_pipeline`]).

use bumper_dynamics::Model;
use bumper_pipeline::detect::{BandPassConfig, TimeSpanConfig};
use bumper_pipeline::estimate::MboConfig;
use bumper_pipeline::isolate::{BodyGroup, IsolationConfig};
use bumper_pipeline::pipeline::ModeThresholds;
use bumper_pipeline::terms::{DofRoles, RoleValues};
use bumper_pipeline::wrench::{HypothesisConfig, WrenchConfig};
use bumper_pipeline::{ConfigError, PipelineConfig};
use serde::{Deserialize, Serialize};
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
}

/// `[robot]`: which robot the file is for and its structure.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    /// Sampling time T_s (s).
    pub ts: f64,
    /// Foot frames (point contacts).
    pub feet: Vec<String>,
    /// Frame at the tip of the arm (defines the arm joints: those supporting it).
    pub arm_tip: String,
}

/// `[estimator]`: the continuous momentum observer's gains per role (Table D-6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorSection {
    /// Gains of the six base entries (vx, vy, vz, wx, wy, wz), 1/s.
    pub gains_base: [f64; 6],
    /// Gain of every leg joint, 1/s.
    pub gains_leg: f64,
    /// Gain of every arm joint, 1/s.
    pub gains_arm: f64,
    /// Gain of any other joint, 1/s.
    pub gains_other: f64,
}

/// One `[[hypothesis]]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HypothesisSection {
    /// Name ("arm", "base"); isolation groups refer to it.
    pub name: String,
    /// Frame whose Jacobian is used.
    pub frame: String,
}

/// `[filter]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilterSection {
    /// Band-pass [ω_min, ω_max] for stance and arm motion (Hz).
    pub band_hz: [f64; 2],
    /// Band-pass while trotting (Hz).
    pub band_trot_hz: [f64; 2],
    /// Low-pass before the trotting band-pass (Hz).
    pub trot_lowpass_hz: f64,
}

/// `[thresholds]`: constant thresholds per mode (N, x/y/z), Table D-9.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThresholdSection {
    /// Stance.
    pub stance: [f64; 3],
    /// Arm motion.
    pub arm_motion: [f64; 3],
    /// Trotting.
    pub trot: [f64; 3],
}

/// `[detector]`: the time-span detector.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectorSection {
    /// T_no2peaks (s).
    pub t_no2peaks: f64,
    /// T_rippling (s).
    pub t_rippling: f64,
    /// Warm-up after start (s).
    pub warmup: f64,
}

/// One `[[isolation.group]]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroupSection {
    /// Name: a hypothesis name.
    pub name: String,
    /// URDF joints whose response isolates a collision to this group.
    pub joints: Vec<String>,
    /// Threshold per joint (N·m).
    pub thresholds: Vec<f64>,
}

/// `[isolation]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IsolationSection {
    /// Group when no configured joint responds (a hypothesis name).
    pub default_group: String,
    /// Groups.
    pub group: Vec<GroupSection>,
}

/// `[identification]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdentificationSection {
    /// Cut-off of the disturbance low-pass (Hz).
    pub cutoff_hz: f64,
}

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
}

impl ConfigFile {
    /// The thesis's parameters for the bundled anymal-kinova.
    pub fn anymal_kinova() -> ConfigFile {
        let d = bumper_pipeline::defaults::MBO_GAINS;
        ConfigFile {
            robot: RobotSection {
                ts: 0.0025,
                feet: bumper_pipeline::defaults::ANYMAL_FEET.iter().map(|s| s.to_string()).collect(),
                arm_tip: bumper_pipeline::defaults::ANYMAL_ARM_TIP.into(),
            },
            estimator: EstimatorSection {
                gains_base: d.base,
                gains_leg: d.leg,
                gains_arm: d.arm,
                gains_other: d.other,
            },
            hypothesis: vec![
                HypothesisSection { name: "arm".into(), frame: bumper_pipeline::defaults::ANYMAL_ARM_TIP.into() },
                HypothesisSection { name: "base".into(), frame: "base".into() },
            ],
            filter: FilterSection { band_hz: [0.4, 3.0], band_trot_hz: [0.1, 1.5], trot_lowpass_hz: 1.0 },
            thresholds: ThresholdSection { stance: [1.8; 3], arm_motion: [4.0, 3.0, 6.5], trot: [12.7, 10.0, 7.5] },
            detector: DetectorSection { t_no2peaks: 2.5, t_rippling: 0.6, warmup: 2.5 },
            isolation: IsolationSection {
                default_group: "base".into(),
                group: vec![GroupSection {
                    name: "arm".into(),
                    joints: (1..=6).map(|i| format!("j2s6s200_joint_{i}")).collect(),
                    thresholds: vec![1.30, 3.50, 1.70, 0.075, 0.95, 0.16],
                }],
            },
            identification: IdentificationSection { cutoff_hz: 0.5 },
        }
    }

    /// Parses TOML text (`file` names it in messages).
    pub fn from_toml(text: &str, file: &str) -> Result<ConfigFile, ConfigFileError> {
        toml::from_str(text).map_err(|e| ConfigFileError::Parse { file: file.into(), message: e.to_string() })
    }

    /// The file as TOML with a comment header per section (what `bumper config default` prints).
    pub fn to_commented_toml(&self) -> String {
        let body = toml::to_string(self).unwrap_or_default();
        let notes: [(&str, &str); 9] = [
            ("[robot]", "# Robot structure: sampling time T_s (s), foot frames (point contacts), the arm's tip frame."),
            (
                "[estimator]",
                "# Continuous momentum observer gains K_O (1/s) per DoF role, Table D-6 (Paper 1 Eq. (4)).",
            ),
            ("[[hypothesis]]", "# Collision hypotheses of the wrench estimate (Paper 2 Eq. (3)): name and frame."),
            (
                "[filter]",
                "# Band-pass of Eq. (9) (Hz): stance/arm motion, trotting, and the 1 Hz pre-low-pass when trotting.",
            ),
            ("[thresholds]", "# Constant thresholds per mode, x/y/z (N), Table D-9 (Paper 1 Eq. (14))."),
            ("[detector]", "# Time-span detector (Paper 2 Sec. III-A): T_no2peaks, T_rippling, warm-up (s)."),
            (
                "[isolation]",
                "# Isolation (Paper 2 Sec. III-B): body groups of joints with thresholds (N m); default group.",
            ),
            ("[[isolation.group]]", "# A body group: a hypothesis name, its joints and their thresholds (N m)."),
            ("[identification]", "# Identification (Paper 2 Eq. (6)): cut-off of the disturbance low-pass (Hz)."),
        ];
        let mut out = String::from(
            "# bumper pipeline configuration (defaults: the thesis's parameters for the bundled anymal-kinova).\n\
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
        out
    }

    /// Builds the pipeline configuration for `model` (names resolved; numbers validated by
    /// [`bumper_pipeline::Pipeline::new`]).
    pub fn to_pipeline(&self, model: &Model, file: &str) -> Result<PipelineConfig, ConfigFileError> {
        let inv = |error: ConfigError| ConfigFileError::Invalid { file: file.into(), error };
        let ts = self.robot.ts;
        let feet: Vec<&str> = self.robot.feet.iter().map(String::as_str).collect();
        let roles: DofRoles = DofRoles::from_tree(model, &feet, Some(&self.robot.arm_tip)).map_err(inv)?;
        let e = &self.estimator;
        let gains = RoleValues { base: e.gains_base, leg: e.gains_leg, arm: e.gains_arm, other: e.gains_other };
        let mut thresholds = Vec::new();
        let mut groups = Vec::new();
        for g in &self.isolation.group {
            if g.thresholds.len() != g.joints.len() {
                return Err(inv(ConfigError::Length {
                    what: format!("isolation.group '{}' thresholds (one per joint)", g.name),
                    expected: g.joints.len(),
                    found: g.thresholds.len(),
                }));
            }
            thresholds.extend(&g.thresholds);
            groups.push(BodyGroup { name: g.name.clone(), joints: g.joints.clone() });
        }
        let cfg = PipelineConfig {
            ts,
            mbo: MboConfig { ts, gains: gains.expand(&roles) },
            ft: None,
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
            band: BandPassConfig { ts, f_min_hz: self.filter.band_hz[0], f_max_hz: self.filter.band_hz[1] },
            band_trot: BandPassConfig {
                ts,
                f_min_hz: self.filter.band_trot_hz[0],
                f_max_hz: self.filter.band_trot_hz[1],
            },
            trot_lowpass_hz: self.filter.trot_lowpass_hz,
            thresholds: ModeThresholds {
                stance: self.thresholds.stance,
                arm_motion: self.thresholds.arm_motion,
                trot: self.thresholds.trot,
            },
            detector: TimeSpanConfig {
                ts,
                t_no2peaks: self.detector.t_no2peaks,
                t_rippling: self.detector.t_rippling,
                warmup: self.detector.warmup,
            },
            isolation: IsolationConfig {
                band: BandPassConfig { ts, f_min_hz: self.filter.band_hz[0], f_max_hz: self.filter.band_hz[1] },
                groups,
                thresholds,
                default_group: self.isolation.default_group.clone(),
            },
            identification_hz: self.identification.cutoff_hz,
        };
        // Validate everything now, with the file named.
        bumper_pipeline::Pipeline::new(&cfg, model).map_err(inv)?;
        Ok(cfg)
    }
}
