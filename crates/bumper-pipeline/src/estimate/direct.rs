//! Direct estimation, Eq. (B-1): `τ̂_ext = M(q) v̇ + C(q,v) v + g(q) - Sᵀτ_m - τ_ft`,
//! and the static variant that neglects acceleration and velocity terms: `τ̂_ext = g(q) - Sᵀτ_m - τ_ft`.
//!
//! `v̇` comes from a backward difference `(v_k - v_{k-1}) / T_s`, optionally smoothed by a
//! first-order low-pass `a_k = α a_{k-1} + (1 - α) (v_k - v_{k-1}) / T_s` with
//! `α = exp(-2π f_c T_s)`. The first tick (no previous velocity) uses `v̇ = 0`.

use super::{EstimatorInput, EstimatorStats, TorqueEstimator};
use crate::error::{ConfigError, check_ts};
use crate::terms::TermsNeed;
use nalgebra::DVector;

/// Configuration of [`DirectEstimator`].
#[derive(Clone, Debug, PartialEq)]
pub struct DirectConfig {
    /// Sampling time T_s (s).
    pub ts: f64,
    /// Neglect `M v̇ + C v` (static direct estimation).
    pub static_only: bool,
    /// Cut-off (Hz) of the low-pass on the differentiated velocity; `None`: no filter.
    pub accel_cutoff_hz: Option<f64>,
}

impl Default for DirectConfig {
    fn default() -> Self {
        DirectConfig { ts: 0.0025, static_only: false, accel_cutoff_hz: Some(20.0) }
    }
}

/// Direct (or static direct) estimator.
#[derive(Clone, Debug)]
pub struct DirectEstimator {
    cfg: DirectConfig,
    alpha: f64,
    v_prev: DVector<f64>,
    vdot: DVector<f64>,
    tmp: DVector<f64>,
    out: DVector<f64>,
    started: bool,
    stats: EstimatorStats,
}

impl DirectEstimator {
    /// Validates the configuration for a model with `nv` velocity entries.
    pub fn new(cfg: &DirectConfig, nv: usize) -> Result<Self, ConfigError> {
        check_ts(cfg.ts)?;
        let alpha = match cfg.accel_cutoff_hz {
            None => 0.0,
            Some(fc) => {
                if !(fc.is_finite() && fc > 0.0 && fc < 0.5 / cfg.ts) {
                    return Err(ConfigError::OutOfRange {
                        what: "direct estimation: acceleration low-pass cut-off (Hz)".into(),
                        value: fc,
                        requirement: format!("must be in (0, Nyquist = {} Hz)", 0.5 / cfg.ts),
                    });
                }
                (-2.0 * std::f64::consts::PI * fc * cfg.ts).exp()
            }
        };
        Ok(DirectEstimator {
            cfg: cfg.clone(),
            alpha,
            v_prev: DVector::zeros(nv),
            vdot: DVector::zeros(nv),
            tmp: DVector::zeros(nv),
            out: DVector::zeros(nv),
            started: false,
            stats: EstimatorStats::default(),
        })
    }
}

impl TorqueEstimator for DirectEstimator {
    fn step(&mut self, input: &EstimatorInput) -> &DVector<f64> {
        self.stats.ticks += 1;
        if !input.is_finite() || input.tau.len() != self.out.len() {
            self.stats.skipped_nonfinite += 1;
            self.started = false; // the velocity difference across the hole is meaningless
            return &self.out;
        }
        let t = input.terms;
        if self.cfg.static_only {
            for i in 0..self.out.len() {
                self.out[i] = t.g[i] - input.tau[i];
            }
            return &self.out;
        }
        if self.started && !input.gap {
            for i in 0..self.out.len() {
                let raw = (t.v[i] - self.v_prev[i]) / self.cfg.ts;
                self.vdot[i] = self.alpha * self.vdot[i] + (1.0 - self.alpha) * raw;
            }
        } else {
            if self.started {
                self.stats.resyncs += 1;
            }
            self.vdot.fill(0.0);
        }
        self.v_prev.copy_from(&t.v);
        self.started = true;
        t.m.mul_to(&self.vdot, &mut self.tmp);
        for i in 0..self.out.len() {
            self.out[i] = self.tmp[i] + t.h[i] - input.tau[i];
        }
        &self.out
    }

    fn estimate(&self) -> &DVector<f64> {
        &self.out
    }

    fn reset(&mut self) {
        self.started = false;
        self.vdot.fill(0.0);
        self.out.fill(0.0);
        self.stats = EstimatorStats::default();
    }

    fn stats(&self) -> EstimatorStats {
        self.stats
    }

    /// The static variant reads `g` only; the full one `M` and `h`.
    fn terms_need(&self) -> TermsNeed {
        if self.cfg.static_only { TermsNeed::Momentum } else { TermsNeed::Full }
    }
}
