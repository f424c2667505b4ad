//! Step 1a of the pipeline: estimators of the external joint torques `τ̂_ext` (dim nv).
//!
//! Every estimator is a stage: built once from a validated configuration ([`crate::ConfigError`]
//! on bad input), then stepped once per tick with [`EstimatorInput`] — allocation-free, never
//! failing. A tick whose inputs are not finite is skipped and counted ([`EstimatorStats`]); the
//! state continues from the last valid tick, and integrating observers re-anchor their
//! integrals after a skipped tick or a time gap so that the output continues where it was.
//!
//! | type | paper |
//! |---|---|
//! | [`DirectEstimator`] | direct estimation, Eq. (B-1), and its static variant `g(q) - Sᵀτ_m` |
//! | [`ContinuousMbo`] | continuous-time momentum observer, Eq. (4) / (B-7), trapezoidal (B-8) |
//! | [`DiscreteMbo`] | discrete-time momentum observer, Eq. (5) / (B-16) (Bledt et al.) |
//! | [`HigherOrderMbo`] | r-th order momentum observer, Eq. (B-17)..(B-19) |
//! | [`Mbko`] | momentum-based Kalman observer, Eq. (6), (7), (B-20)..(B-29) |
//!
//! Sign convention: `τ̂_ext` is the generalised force that the environment applies to the robot,
//! so that `M v̇ + C v + g = Sᵀ τ_m + τ_ft + τ_ext` (Paper 1 Eq. (1)).

mod direct;
mod kalman;
mod mbo;

pub use direct::{DirectConfig, DirectEstimator};
pub use kalman::{CovarianceUpdate, Mbko, MbkoConfig};
pub use mbo::{ContinuousMbo, DiscreteMbo, HigherOrderMbo, HigherOrderMboConfig, MboConfig, gamma_from_gain};

use crate::terms::{Terms, TermsNeed};
use nalgebra::DVector;

/// What an estimator needs at one tick.
#[derive(Clone, Copy, Debug)]
pub struct EstimatorInput<'a> {
    /// Dynamics terms of this tick ([`Terms::update`]).
    pub terms: &'a Terms,
    /// Known generalised forces (nv): `Sᵀ τ_m` (measured joint torques, zeros on the base) plus
    /// `τ_ft = J_ftᵀ F_ft` when an F/T sensor is configured (Paper 1 Eq. (3)).
    pub tau: &'a [f64],
    /// True when ticks were lost just before this one (a time gap in the log).
    pub gap: bool,
}

impl EstimatorInput<'_> {
    pub(crate) fn is_finite(&self) -> bool {
        self.terms.is_finite() && crate::linalg::all_finite(self.tau)
    }
}

/// Counters of an estimator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EstimatorStats {
    /// Ticks processed.
    pub ticks: u64,
    /// Ticks skipped because an input was NaN/Inf.
    pub skipped_nonfinite: u64,
    /// Re-anchorings after a skipped tick or a gap.
    pub resyncs: u64,
    /// Kalman covariance updates that needed regularisation.
    pub regularised: u64,
}

/// Common interface of the torque estimators.
pub trait TorqueEstimator {
    /// One tick: returns `τ̂_ext` (nv). Never fails; see the module docs for non-finite inputs.
    fn step(&mut self, input: &EstimatorInput) -> &DVector<f64>;
    /// One tick across lost ticks (a bridge): `input` is interpolated between the ticks on
    /// either side of the hole, not measured. Every estimator but the MBKO steps as at a
    /// measured tick; the MBKO, a Kalman filter, predicts and corrects with the gain of its last
    /// measured tick and keeps that tick's covariance (O(N²) instead of O(N³); [`Mbko`]).
    fn step_bridged(&mut self, input: &EstimatorInput) -> &DVector<f64> {
        self.step(input)
    }
    /// The last estimate.
    fn estimate(&self) -> &DVector<f64>;
    /// Back to the state before the first tick.
    fn reset(&mut self);
    /// Counters.
    fn stats(&self) -> EstimatorStats;
    /// The dynamics terms this estimator reads ([`TermsNeed::Full`] unless it needs only `p`,
    /// `n`, `g` and `v`, which [`Terms`] then computes in O(n) without `M` and `C`).
    fn terms_need(&self) -> TermsNeed {
        TermsNeed::Full
    }
}

/// Any of the estimators, for static dispatch in the pipeline (no boxing).
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
pub enum Estimator {
    /// Direct or static direct estimation.
    Direct(DirectEstimator),
    /// Continuous-time MBO.
    ContinuousMbo(ContinuousMbo),
    /// Discrete-time MBO.
    DiscreteMbo(DiscreteMbo),
    /// Higher-order MBO.
    HigherOrderMbo(HigherOrderMbo),
    /// Momentum-based Kalman observer.
    Mbko(Mbko),
}

/// Which estimator, with its configuration (what [`Estimator::new`] builds).
#[derive(Clone, Debug, PartialEq)]
pub enum EstimatorConfig {
    /// Direct or static direct estimation, Eq. (B-1).
    Direct(DirectConfig),
    /// Continuous-time MBO, Eq. (4).
    ContinuousMbo(MboConfig),
    /// Discrete-time MBO, Eq. (5), its Γ from the continuous gains (`γ = exp(-k T_s)`).
    DiscreteMbo(MboConfig),
    /// r-th order MBO, Eq. (B-17)..(B-19).
    HigherOrderMbo(HigherOrderMboConfig),
    /// Momentum-based Kalman observer, Eq. (6)/(7).
    Mbko(MbkoConfig),
}

impl EstimatorConfig {
    /// Short name ("direct", "static", "mbo", "discrete_mbo", "mbo_r3", "mbko").
    pub fn name(&self) -> String {
        match self {
            EstimatorConfig::Direct(c) if c.static_only => "static".into(),
            EstimatorConfig::Direct(_) => "direct".into(),
            EstimatorConfig::ContinuousMbo(_) => "mbo".into(),
            EstimatorConfig::DiscreteMbo(_) => "discrete_mbo".into(),
            EstimatorConfig::HigherOrderMbo(c) => format!("mbo_r{}", c.gains.len()),
            EstimatorConfig::Mbko(_) => "mbko".into(),
        }
    }

    /// Sampling time of the configuration (s).
    pub fn ts(&self) -> f64 {
        match self {
            EstimatorConfig::Direct(c) => c.ts,
            EstimatorConfig::ContinuousMbo(c) | EstimatorConfig::DiscreteMbo(c) => c.ts,
            EstimatorConfig::HigherOrderMbo(c) => c.ts,
            EstimatorConfig::Mbko(c) => c.ts,
        }
    }
}

impl Estimator {
    /// Builds the configured estimator for a model with `nv` velocity entries.
    pub fn new(cfg: &EstimatorConfig, nv: usize) -> Result<Estimator, crate::ConfigError> {
        Ok(match cfg {
            EstimatorConfig::Direct(c) => Estimator::Direct(DirectEstimator::new(c, nv)?),
            EstimatorConfig::ContinuousMbo(c) => Estimator::ContinuousMbo(ContinuousMbo::new(c, nv)?),
            EstimatorConfig::DiscreteMbo(c) => Estimator::DiscreteMbo(DiscreteMbo::new(c, nv)?),
            EstimatorConfig::HigherOrderMbo(c) => Estimator::HigherOrderMbo(HigherOrderMbo::new(c, nv)?),
            EstimatorConfig::Mbko(c) => Estimator::Mbko(Mbko::new(c, nv)?),
        })
    }

    /// Adds a second gain set (1/s, one per velocity entry; `ts` the sampling time) to a momentum
    /// observer (continuous or discrete), selected by [`Estimator::use_alternate`]; the other
    /// estimators have no gains to switch and are refused.
    pub fn with_alternate_gains(self, gains: &[f64], ts: f64) -> Result<Estimator, crate::ConfigError> {
        let refuse = |name: &str| crate::ConfigError::Incompatible {
            what: format!("trotting gains with estimator {name}"),
            problem: "gains that switch with the mode are implemented for the continuous and the discrete \
                      MBO (kind = mbo, discrete_mbo) only"
                .into(),
        };
        Ok(match self {
            Estimator::ContinuousMbo(m) => Estimator::ContinuousMbo(m.with_alternate_gains(gains)?),
            Estimator::DiscreteMbo(m) => Estimator::DiscreteMbo(m.with_alternate_gains(gains, ts)?),
            Estimator::Direct(_) => return Err(refuse("direct")),
            Estimator::HigherOrderMbo(_) => return Err(refuse("higher_order")),
            Estimator::Mbko(_) => return Err(refuse("mbko")),
        })
    }

    /// Selects the alternate gain set of a momentum observer (`true`) or its configured one,
    /// bumplessly ([`ContinuousMbo::use_alternate`], [`DiscreteMbo::use_alternate`]); nothing for
    /// the other estimators or without an alternate set. No allocation.
    pub fn use_alternate(&mut self, on: bool) {
        match self {
            Estimator::ContinuousMbo(m) => m.use_alternate(on),
            Estimator::DiscreteMbo(m) => m.use_alternate(on),
            _ => {}
        }
    }
}

macro_rules! dispatch {
    ($self:ident, $e:ident => $body:expr) => {
        match $self {
            Estimator::Direct($e) => $body,
            Estimator::ContinuousMbo($e) => $body,
            Estimator::DiscreteMbo($e) => $body,
            Estimator::HigherOrderMbo($e) => $body,
            Estimator::Mbko($e) => $body,
        }
    };
}

impl TorqueEstimator for Estimator {
    fn step(&mut self, input: &EstimatorInput) -> &DVector<f64> {
        dispatch!(self, e => e.step(input))
    }
    fn step_bridged(&mut self, input: &EstimatorInput) -> &DVector<f64> {
        dispatch!(self, e => e.step_bridged(input))
    }
    fn estimate(&self) -> &DVector<f64> {
        dispatch!(self, e => e.estimate())
    }
    fn reset(&mut self) {
        dispatch!(self, e => e.reset())
    }
    fn stats(&self) -> EstimatorStats {
        dispatch!(self, e => e.stats())
    }
    fn terms_need(&self) -> TermsNeed {
        dispatch!(self, e => e.terms_need())
    }
}
