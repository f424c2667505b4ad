//! Detection thresholds per force component x, y, z (Paper 1 Sec. IV-B, Eq. (14)..(16)).
//!
//! - constant `b` (Eq. (14));
//! - dynamic on desired joint velocity (Eq. (15)):
//!   `b_dyn,q̇ = b_stat + Σ_i k_i |q̇_des,i| / q̇_max,i`, low-passed;
//! - dynamic on standard deviation (Eq. (16)):
//!   `b_dyn,σ = b_stat + min(c σ / σ_max, F_σ)`, with σ the rolling standard deviation of the
//!   *unfiltered* force over `N_σ` samples (Eq. (C-2), (C-3)), low-passed.
//!
//! The detector compares `ε = max_j |F'_j| / b_j` with 1.

// Per-component loops over x, y, z read clearest with an index.
#![allow(clippy::needless_range_loop)]

use crate::detect::filter::LowPass;
use crate::error::{ConfigError, check_ts};

pub(crate) fn positive3(what: &str, v: &[f64; 3]) -> Result<(), ConfigError> {
    for (j, &x) in v.iter().enumerate() {
        if !(x.is_finite() && x > 0.0) {
            return Err(ConfigError::OutOfRange {
                what: format!("{what}[{}]", ["x", "y", "z"][j]),
                value: x,
                requirement: "must be positive and finite".into(),
            });
        }
    }
    Ok(())
}

fn nonneg3(what: &str, v: &[f64; 3]) -> Result<(), ConfigError> {
    for (j, &x) in v.iter().enumerate() {
        if !(x.is_finite() && x >= 0.0) {
            return Err(ConfigError::OutOfRange {
                what: format!("{what}[{}]", ["x", "y", "z"][j]),
                value: x,
                requirement: "must be finite and >= 0".into(),
            });
        }
    }
    Ok(())
}

/// Constant threshold (N), Eq. (14).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstantThreshold {
    /// `b_x, b_y, b_z` (N).
    pub b: [f64; 3],
}

impl ConstantThreshold {
    /// Validates positive thresholds.
    pub fn new(b: [f64; 3]) -> Result<Self, ConfigError> {
        positive3("constant threshold b", &b)?;
        Ok(ConstantThreshold { b })
    }
}

/// Eq. (14): `ε = max_j |F'_j| / b_j` (collision when > 1).
#[inline]
pub fn epsilon(filtered: &[f64; 3], b: &[f64; 3]) -> f64 {
    let mut e: f64 = 0.0;
    for j in 0..3 {
        e = e.max(filtered[j].abs() / b[j]);
    }
    e
}

/// Configuration of [`VelocityThreshold`] (Table D-7).
#[derive(Clone, Debug, PartialEq)]
pub struct VelocityThresholdConfig {
    /// Sampling time (s).
    pub ts: f64,
    /// Static part per component (N).
    pub b_stat: [f64; 3],
    /// `k_i` per joint and component (N), one row per entry of `q̇_des`.
    pub gains: Vec<[f64; 3]>,
    /// `q̇_max,i` per joint (rad/s), > 0.
    pub qdot_max: Vec<f64>,
    /// Cut-off of the low-pass on the threshold (Hz), above the band-pass's ω_max.
    pub lowpass_hz: f64,
}

/// Dynamic threshold on desired joint velocity, Eq. (15).
#[derive(Clone, Debug)]
pub struct VelocityThreshold {
    b_stat: [f64; 3],
    gains: Vec<[f64; 3]>,
    inv_qmax: Vec<f64>,
    lp: LowPass<3>,
}

impl VelocityThreshold {
    /// Validates lengths and signs.
    pub fn new(cfg: &VelocityThresholdConfig) -> Result<Self, ConfigError> {
        check_ts(cfg.ts)?;
        positive3("velocity threshold b_stat", &cfg.b_stat)?;
        if cfg.gains.len() != cfg.qdot_max.len() {
            return Err(ConfigError::Length {
                what: "velocity threshold gains k (one row per joint of q̇_max)".into(),
                expected: cfg.qdot_max.len(),
                found: cfg.gains.len(),
            });
        }
        for (i, k) in cfg.gains.iter().enumerate() {
            nonneg3(&format!("velocity threshold k[{i}]"), k)?;
        }
        crate::error::check_positive("velocity threshold q̇_max", &cfg.qdot_max)?;
        Ok(VelocityThreshold {
            b_stat: cfg.b_stat,
            gains: cfg.gains.clone(),
            inv_qmax: cfg.qdot_max.iter().map(|q| 1.0 / q).collect(),
            lp: LowPass::new(cfg.ts, cfg.lowpass_hz)?,
        })
    }

    /// One tick with the desired joint velocities (same order as the configuration).
    /// Non-finite entries count as zero velocity for this tick.
    pub fn step(&mut self, qdot_des: &[f64]) -> [f64; 3] {
        let mut b = self.b_stat;
        for ((k, inv), q) in self.gains.iter().zip(&self.inv_qmax).zip(qdot_des) {
            // A non-finite or corrupt desired velocity counts as 0.
            let r = if q.abs() <= crate::defaults::INPUT_LIMIT { q.abs() * inv } else { 0.0 };
            for j in 0..3 {
                b[j] += k[j] * r;
            }
        }
        self.lp.step(&b)
    }
}

/// Rolling mean and (sample) variance over a window of `n` samples, Eq. (C-2), (C-3); O(1) per
/// tick. While the window fills, Welford's update gives the same quantities over the samples seen.
#[derive(Clone, Debug)]
pub struct RollingStats<const N: usize> {
    n: usize,
    buf: Vec<[f64; N]>,
    head: usize,
    count: usize,
    mean: [f64; N],
    m2: [f64; N],
    var: [f64; N],
}

impl<const N: usize> RollingStats<N> {
    /// Window of `n` samples, 2 <= n <= 2²² (about 3 h at 400 Hz).
    pub fn new(n: usize) -> Result<Self, ConfigError> {
        if !(2..=1 << 22).contains(&n) {
            return Err(ConfigError::OutOfRange {
                what: "rolling standard deviation: window N_σ (samples)".into(),
                value: n as f64,
                requirement: "must lie in [2, 4194304]".into(),
            });
        }
        Ok(RollingStats { n, buf: vec![[0.0; N]; n], head: 0, count: 0, mean: [0.0; N], m2: [0.0; N], var: [0.0; N] })
    }

    /// Adds a sample (non-finite samples are ignored); returns the standard deviation.
    pub fn push(&mut self, x: &[f64; N]) -> [f64; N] {
        if x.iter().all(|v| v.is_finite()) {
            if self.count < self.n {
                self.count += 1;
                for c in 0..N {
                    let d = x[c] - self.mean[c];
                    self.mean[c] += d / self.count as f64;
                    self.m2[c] += d * (x[c] - self.mean[c]);
                    self.var[c] = if self.count > 1 { self.m2[c] / (self.count - 1) as f64 } else { 0.0 };
                }
            } else {
                let old = self.buf[self.head];
                let nn = self.n as f64;
                for c in 0..N {
                    // Eq. (C-2), (C-3).
                    let mean_new = self.mean[c] + (x[c] - old[c]) / nn;
                    self.var[c] += (x[c] - old[c]) * (x[c] - mean_new + old[c] - self.mean[c]) / (nn - 1.0);
                    self.mean[c] = mean_new;
                }
            }
            self.buf[self.head] = *x;
            self.head = (self.head + 1) % self.n;
        }
        self.std()
    }

    /// Current standard deviation per component.
    pub fn std(&self) -> [f64; N] {
        let mut s = [0.0; N];
        for c in 0..N {
            s[c] = self.var[c].max(0.0).sqrt();
        }
        s
    }

    /// Current mean.
    pub fn mean(&self) -> [f64; N] {
        self.mean
    }

    /// Current variance (sample, `1/(n-1)`).
    pub fn variance(&self) -> [f64; N] {
        self.var
    }
}

/// Configuration of [`SigmaThreshold`] (Table D-8).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SigmaThresholdConfig {
    /// Sampling time (s).
    pub ts: f64,
    /// Static part (N).
    pub b_stat: [f64; 3],
    /// Gain `c` (N).
    pub c: [f64; 3],
    /// `σ_max` (N).
    pub sigma_max: [f64; 3],
    /// Cap `F_σ` on the dynamic part (N).
    pub f_sigma: [f64; 3],
    /// Window `N_σ` (samples; the thesis: 1 s).
    pub window: usize,
    /// Low-pass cut-off on the threshold (Hz).
    pub lowpass_hz: f64,
}

/// Dynamic threshold on standard deviation, Eq. (16).
#[derive(Clone, Debug)]
pub struct SigmaThreshold {
    cfg: SigmaThresholdConfig,
    stats: RollingStats<3>,
    lp: LowPass<3>,
}

impl SigmaThreshold {
    /// Validates the configuration.
    pub fn new(cfg: &SigmaThresholdConfig) -> Result<Self, ConfigError> {
        check_ts(cfg.ts)?;
        positive3("σ threshold b_stat", &cfg.b_stat)?;
        nonneg3("σ threshold c", &cfg.c)?;
        positive3("σ threshold σ_max", &cfg.sigma_max)?;
        nonneg3("σ threshold F_σ", &cfg.f_sigma)?;
        Ok(SigmaThreshold {
            cfg: *cfg,
            stats: RollingStats::new(cfg.window)?,
            lp: LowPass::new(cfg.ts, cfg.lowpass_hz)?,
        })
    }

    /// One tick with the *unfiltered* force (N, 3 components).
    pub fn step(&mut self, force: &[f64; 3]) -> [f64; 3] {
        let s = self.stats.push(force);
        let mut b = self.cfg.b_stat;
        for j in 0..3 {
            b[j] += (self.cfg.c[j] * s[j] / self.cfg.sigma_max[j]).min(self.cfg.f_sigma[j]);
        }
        self.lp.step(&b)
    }
}
