//! Momentum-based observers: continuous-time (Eq. (4), (B-7)), discrete-time (Eq. (5), (B-16))
//! and r-th order (Eq. (B-17)..(B-19)).
//!
//! With `u = Sᵀτ_m + τ_ft - n(q, v)` and `p = M(q) v`, the momentum obeys `ṗ = u + τ_ext`
//! (Eq. (B-5)); every observer filters `τ_ext` out of this relation.

use super::{EstimatorInput, EstimatorStats, TorqueEstimator};
use crate::error::{ConfigError, check_len, check_positive, check_ts};
use crate::terms::TermsNeed;
use nalgebra::{DMatrix, DVector};

/// `γ = exp(-k T_s)`: the discrete-time pole with the same time constant as a continuous gain
/// `k` (1/s) (Paper 1 Sec. VI-A).
pub fn gamma_from_gain(k: f64, ts: f64) -> f64 {
    (-k * ts).exp()
}

/// Configuration of the first-order observers.
#[derive(Clone, Debug, PartialEq)]
pub struct MboConfig {
    /// Sampling time T_s (s).
    pub ts: f64,
    /// Diagonal of `K_O` (1/s), one per velocity entry (Table D-6: base [15, 15, 3, 15, 3, 15],
    /// legs 40, arm 10).
    pub gains: Vec<f64>,
}

/// Continuous-time momentum observer, Eq. (4):
/// `τ̂_ext(t) = K_O (p(t) - p(0) - ∫₀ᵗ (u + τ̂_ext) ds)`.
///
/// The integral is discretised with the trapezoidal rule (Eq. (B-8)) over the whole integrand,
/// `τ̂` included, which makes the update implicit but solvable in closed form per DoF:
/// `τ̂_k = K (p_k - p_0 - I_{k-1} - T_s/2 (f_{k-1} + u_k)) / (1 + K T_s/2)`,
/// `I_k = I_{k-1} + T_s/2 (f_{k-1} + u_k + τ̂_k)`, `f_k = u_k + τ̂_k` — the bilinear
/// discretisation of `K / (s + K)` (Eq. (B-10)). `p(0)` is the momentum at the first tick, so a
/// robot that is already moving gives no start-up transient (the author's code starts at zero).
#[derive(Clone, Debug)]
pub struct ContinuousMbo {
    ts: f64,
    k: DVector<f64>,
    integral: DVector<f64>,
    f_prev: DVector<f64>,
    p0: DVector<f64>,
    out: DVector<f64>,
    started: bool,
    resync: bool,
    stats: EstimatorStats,
    /// The other gain set (1/s) and whether it is the one in `k` now
    /// ([`ContinuousMbo::use_alternate`]).
    k_alt: Option<DVector<f64>>,
    alternate: bool,
}

impl ContinuousMbo {
    /// Validates `cfg` for a model with `nv` velocity entries.
    pub fn new(cfg: &MboConfig, nv: usize) -> Result<Self, ConfigError> {
        check_ts(cfg.ts)?;
        check_len("MBO gains K_O", &cfg.gains, nv)?;
        check_positive("MBO gains K_O", &cfg.gains)?;
        Ok(ContinuousMbo {
            ts: cfg.ts,
            k: DVector::from_column_slice(&cfg.gains),
            integral: DVector::zeros(nv),
            f_prev: DVector::zeros(nv),
            p0: DVector::zeros(nv),
            out: DVector::zeros(nv),
            started: false,
            resync: false,
            stats: EstimatorStats::default(),
            k_alt: None,
            alternate: false,
        })
    }

    /// Adds a second gain set (1/s, one per velocity entry), e.g. a uniform gain while trotting,
    /// selected by [`ContinuousMbo::use_alternate`].
    pub fn with_alternate_gains(mut self, gains: &[f64]) -> Result<Self, ConfigError> {
        check_len("MBO alternate gains K_O", gains, self.k.len())?;
        check_positive("MBO alternate gains K_O", gains)?;
        self.k_alt = Some(DVector::from_column_slice(gains));
        Ok(self)
    }

    /// Selects the alternate gain set (`true`) or the configured one, bumplessly: `τ̂` is
    /// `K (p - p(0) - I)` after every tick (the trapezoidal update keeps this exactly), so the
    /// integral is re-anchored by `I += τ̂ / K_old - τ̂ / K_new` and `τ̂` continues from its value.
    /// Without an alternate set, or when already selected, nothing changes. No allocation.
    pub fn use_alternate(&mut self, on: bool) {
        if on == self.alternate {
            return;
        }
        let Some(k_alt) = self.k_alt.as_mut() else { return };
        std::mem::swap(&mut self.k, k_alt);
        self.alternate = on;
        if self.started {
            for i in 0..self.out.len() {
                self.integral[i] += self.out[i] / k_alt[i] - self.out[i] / self.k[i];
            }
        }
    }

    /// Whether the alternate gain set is selected.
    pub fn alternate(&self) -> bool {
        self.alternate
    }
}

impl TorqueEstimator for ContinuousMbo {
    fn step(&mut self, input: &EstimatorInput) -> &DVector<f64> {
        self.stats.ticks += 1;
        if !input.is_finite() || input.tau.len() != self.out.len() {
            self.stats.skipped_nonfinite += 1;
            self.resync = self.started;
            return &self.out;
        }
        let (p, n) = (&input.terms.p, &input.terms.n);
        let h = 0.5 * self.ts;
        if !self.started {
            self.p0.copy_from(p);
            self.integral.fill(0.0);
            self.out.fill(0.0);
            for i in 0..self.out.len() {
                self.f_prev[i] = input.tau[i] - n[i];
            }
            self.started = true;
            return &self.out;
        }
        if self.resync || input.gap {
            // Ticks are missing: re-anchor the integral so that τ̂ continues from its last value.
            self.stats.resyncs += 1;
            self.resync = false;
            for i in 0..self.out.len() {
                self.integral[i] = p[i] - self.p0[i] - self.out[i] / self.k[i];
                self.f_prev[i] = input.tau[i] - n[i] + self.out[i];
            }
            return &self.out;
        }
        for i in 0..self.out.len() {
            let u = input.tau[i] - n[i];
            let k = self.k[i];
            let t = k * (p[i] - self.p0[i] - self.integral[i] - h * (self.f_prev[i] + u)) / (1.0 + k * h);
            self.integral[i] += h * (self.f_prev[i] + u + t);
            self.f_prev[i] = u + t;
            self.out[i] = t;
        }
        &self.out
    }

    fn estimate(&self) -> &DVector<f64> {
        &self.out
    }

    fn reset(&mut self) {
        self.started = false;
        self.use_alternate(false);
        self.resync = false;
        self.out.fill(0.0);
        self.stats = EstimatorStats::default();
    }

    fn stats(&self) -> EstimatorStats {
        self.stats
    }

    fn terms_need(&self) -> TermsNeed {
        TermsNeed::Momentum
    }
}

/// Discrete-time momentum observer, Eq. (5):
/// `τ̂_ext(k) = B p(k) - (I - Γ)/(I - Γ z⁻¹) [u + B p]`, diagonal `Γ` (entries γ_i in (0, 1))
/// and `B` with `β_i = (1 - γ_i)/(γ_i T_s)`. Implemented as `y_k = γ y_{k-1} + (1 - γ)(u_k + β p_k)`,
/// `τ̂_k = β p_k - y_k`, with `y_0 = β p_0` (no start-up spike: the author's code starts from zero).
/// Its response to a constant external torque is exactly `1 - γ^(k+1)` (z-domain `(1-γ)/(1-γz⁻¹)`).
#[derive(Clone, Debug)]
pub struct DiscreteMbo {
    gamma: DVector<f64>,
    beta: DVector<f64>,
    y: DVector<f64>,
    out: DVector<f64>,
    started: bool,
    resync: bool,
    stats: EstimatorStats,
    /// The other (γ, β) and whether it is the one in use ([`DiscreteMbo::use_alternate`]), and
    /// the last tick's momentum that a switch re-anchors with.
    alt: Option<(DVector<f64>, DVector<f64>)>,
    alternate: bool,
    p_prev: DVector<f64>,
}

impl DiscreteMbo {
    /// From per-DoF poles `γ_i` in (0, 1).
    pub fn from_gammas(gammas: &[f64], ts: f64, nv: usize) -> Result<Self, ConfigError> {
        check_ts(ts)?;
        check_len("discrete MBO gammas Γ", gammas, nv)?;
        for (i, &g) in gammas.iter().enumerate() {
            if !(g > 0.0 && g < 1.0) {
                return Err(ConfigError::OutOfRange {
                    what: format!("discrete MBO gammas Γ[{i}]"),
                    value: g,
                    requirement: "must lie in (0, 1)".into(),
                });
            }
        }
        let gamma = DVector::from_column_slice(gammas);
        let beta = gamma.map(|g| (1.0 - g) / (g * ts));
        Ok(DiscreteMbo {
            gamma,
            beta,
            y: DVector::zeros(nv),
            out: DVector::zeros(nv),
            started: false,
            resync: false,
            stats: EstimatorStats::default(),
            alt: None,
            alternate: false,
            p_prev: DVector::zeros(nv),
        })
    }

    /// Adds a second gain set (continuous gains, 1/s, one per velocity entry; `γ = exp(-k T_s)`),
    /// selected by [`DiscreteMbo::use_alternate`].
    pub fn with_alternate_gains(mut self, gains: &[f64], ts: f64) -> Result<Self, ConfigError> {
        check_len("MBO alternate gains K_O", gains, self.out.len())?;
        check_positive("MBO alternate gains K_O", gains)?;
        let other = Self::new(&MboConfig { ts, gains: gains.to_vec() }, self.out.len())?;
        self.alt = Some((other.gamma, other.beta));
        Ok(self)
    }

    /// Selects the alternate gain set (`true`) or the configured one, bumplessly: `τ̂ = β p - y`
    /// after every tick, so `y += (β_new - β_old) p` with the last tick's `p` keeps `τ̂`. Without
    /// an alternate set, or when already selected, nothing changes. No allocation.
    pub fn use_alternate(&mut self, on: bool) {
        if on == self.alternate {
            return;
        }
        let Some((g_alt, b_alt)) = self.alt.as_mut() else { return };
        std::mem::swap(&mut self.gamma, g_alt);
        std::mem::swap(&mut self.beta, b_alt);
        self.alternate = on;
        if self.started {
            for i in 0..self.out.len() {
                self.y[i] += (self.beta[i] - b_alt[i]) * self.p_prev[i];
            }
        }
    }

    /// Whether the alternate gain set is selected.
    pub fn alternate(&self) -> bool {
        self.alternate
    }

    /// From continuous gains `k_i` (1/s) with `γ_i = exp(-k_i T_s)` (Paper 1 Sec. VI-A).
    pub fn new(cfg: &MboConfig, nv: usize) -> Result<Self, ConfigError> {
        check_ts(cfg.ts)?;
        check_len("MBO gains K_O", &cfg.gains, nv)?;
        check_positive("MBO gains K_O", &cfg.gains)?;
        let g: Vec<f64> = cfg.gains.iter().map(|&k| gamma_from_gain(k, cfg.ts)).collect();
        Self::from_gammas(&g, cfg.ts, nv)
    }
}

impl TorqueEstimator for DiscreteMbo {
    fn step(&mut self, input: &EstimatorInput) -> &DVector<f64> {
        self.stats.ticks += 1;
        if !input.is_finite() || input.tau.len() != self.out.len() {
            self.stats.skipped_nonfinite += 1;
            self.resync = self.started;
            return &self.out;
        }
        let (p, n) = (&input.terms.p, &input.terms.n);
        if !self.started || self.resync || input.gap {
            if self.started {
                self.stats.resyncs += 1;
            }
            for i in 0..self.out.len() {
                self.y[i] = self.beta[i] * p[i] - self.out[i];
            }
            self.started = true;
            self.resync = false;
            if self.alt.is_some() {
                self.p_prev.copy_from(p);
            }
            return &self.out;
        }
        for i in 0..self.out.len() {
            let (g, b) = (self.gamma[i], self.beta[i]);
            self.y[i] = g * self.y[i] + (1.0 - g) * (input.tau[i] - n[i] + b * p[i]);
            self.out[i] = b * p[i] - self.y[i];
        }
        if self.alt.is_some() {
            self.p_prev.copy_from(p);
        }
        &self.out
    }

    fn estimate(&self) -> &DVector<f64> {
        &self.out
    }

    fn reset(&mut self) {
        self.started = false;
        self.use_alternate(false);
        self.resync = false;
        self.out.fill(0.0);
        self.stats = EstimatorStats::default();
    }

    fn stats(&self) -> EstimatorStats {
        self.stats
    }

    fn terms_need(&self) -> TermsNeed {
        TermsNeed::Momentum
    }
}

/// Configuration of [`HigherOrderMbo`].
#[derive(Clone, Debug, PartialEq)]
pub struct HigherOrderMboConfig {
    /// Sampling time T_s (s).
    pub ts: f64,
    /// `gains[h][i]`: diagonal of `K_{O,h+1}` (1/s), h = 0..r, i over velocity entries.
    pub gains: Vec<Vec<f64>>,
}

/// r-th order momentum observer, Eq. (B-18)/(B-19) as printed:
/// `δ_1 = K_1 (p - p(0) - ∫(u + τ̂))`, `δ_h = K_h ∫(δ_{h-1} - τ̂)` for h = 2..r, `τ̂ = δ_r`.
///
/// Per DoF this is the linear system with states `x = [∫(u + τ̂), z_2, .., z_r]` and transfer
/// function `τ̂/τ_ext = K_1⋯K_r / (s^r + K_r s^(r-1) + K_{r-1}K_r s^(r-2) + … + K_1⋯K_r)` — unity DC
/// gain (Eq. (B-17) with `c_j` products of gains). The integrals are discretised with the
/// trapezoidal rule over the whole state (bilinear, `(1 - A T_s/2) x_k = (1 + A T_s/2) x_{k-1} + …`),
/// precomputed per DoF; for r = 1 this is exactly [`ContinuousMbo`].
///
/// The constructor rejects gains that make this polynomial unstable. Note: the thesis's
/// Table D-6 values (K_1 = 15, K_2 = K_3 = 0.8) are unstable for Eq. (B-18)/(B-19) as printed
/// (Hurwitz needs K_3 > K_1 for r = 3); bumper's default is a triple pole at -15 rad/s instead.
#[derive(Clone, Debug)]
pub struct HigherOrderMbo {
    /// r = 1 is the continuous MBO itself (same arithmetic, bit for bit).
    first: Option<ContinuousMbo>,
    r: usize,
    nv: usize,
    /// Per DoF: Φ (r x r), Γ_e (r), Γ_u (r), output row C (r), feed-through D, K_1.
    phi: Vec<f64>,
    gam_e: Vec<f64>,
    gam_u: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
    k1: Vec<f64>,
    x: Vec<f64>,
    xn: Vec<f64>,
    e_prev: DVector<f64>,
    u_prev: DVector<f64>,
    p0: DVector<f64>,
    out: DVector<f64>,
    started: bool,
    resync: bool,
    stats: EstimatorStats,
}

/// Continuous per-DoF matrices (A r x r, B_e, B_u, C, D) of the r-th order observer.
fn continuous_system(k: &[f64]) -> (DMatrix<f64>, Vec<f64>, Vec<f64>, Vec<f64>, f64) {
    let r = k.len();
    let mut a = DMatrix::zeros(r, r);
    let mut be = vec![0.0; r];
    let mut bu = vec![0.0; r];
    let mut c = vec![0.0; r];
    bu[0] = 1.0;
    if r == 1 {
        // İ = u + K1 (e - I)
        a[(0, 0)] = -k[0];
        be[0] = k[0];
        c[0] = -k[0];
        return (a, be, bu, c, k[0]);
    }
    let kr = k[r - 1];
    // İ = u + K_r z_r
    a[(0, r - 1)] += kr;
    // ż_2 = K1 (e - I) - K_r z_r
    a[(1, 0)] -= k[0];
    be[1] = k[0];
    a[(1, r - 1)] -= kr;
    // ż_h = K_{h-1} z_{h-1} - K_r z_r, h = 3..r (state index h-1)
    for h in 3..=r {
        a[(h - 1, h - 2)] += k[h - 2];
        a[(h - 1, r - 1)] -= kr;
    }
    c[r - 1] = kr;
    (a, be, bu, c, 0.0)
}

impl HigherOrderMbo {
    /// Validates `cfg` (order r = gains.len() >= 1, positive gains, a stable observer).
    pub fn new(cfg: &HigherOrderMboConfig, nv: usize) -> Result<Self, ConfigError> {
        check_ts(cfg.ts)?;
        let r = cfg.gains.len();
        if !(1..=16).contains(&r) {
            return Err(ConfigError::OutOfRange {
                what: "higher-order MBO order r".into(),
                value: r as f64,
                requirement: "needs r >= 1 and r <= 16 (one gain vector per order)".into(),
            });
        }
        for (h, g) in cfg.gains.iter().enumerate() {
            check_len(&format!("higher-order MBO gains K_{}", h + 1), g, nv)?;
            check_positive(&format!("higher-order MBO gains K_{}", h + 1), g)?;
        }
        let hs = 0.5 * cfg.ts;
        let first = if r == 1 {
            Some(ContinuousMbo::new(&MboConfig { ts: cfg.ts, gains: cfg.gains[0].clone() }, nv)?)
        } else {
            None
        };
        let mut s = HigherOrderMbo {
            first,
            r,
            nv,
            phi: vec![0.0; nv * r * r],
            gam_e: vec![0.0; nv * r],
            gam_u: vec![0.0; nv * r],
            c: vec![0.0; nv * r],
            d: vec![0.0; nv],
            k1: vec![0.0; nv],
            x: vec![0.0; nv * r],
            xn: vec![0.0; r],
            e_prev: DVector::zeros(nv),
            u_prev: DVector::zeros(nv),
            p0: DVector::zeros(nv),
            out: DVector::zeros(nv),
            started: false,
            resync: false,
            stats: EstimatorStats::default(),
        };
        for i in 0..nv {
            let k: Vec<f64> = cfg.gains.iter().map(|g| g[i]).collect();
            let (a, be, bu, c, d) = continuous_system(&k);
            let eig = a.clone().complex_eigenvalues();
            if let Some(bad) = eig.iter().find(|z| z.re >= 0.0) {
                return Err(ConfigError::Unstable {
                    what: format!("higher-order MBO gains {k:?} of DoF {i}"),
                    problem: format!(
                        "the observer of Eq. (B-18)/(B-19) has a pole at {:.4} + {:.4}i (needs Re < 0; for r = 3 K_3 > K_1)",
                        bad.re, bad.im
                    ),
                });
            }
            let id = DMatrix::<f64>::identity(r, r);
            let lhs = (&id - &a * hs).try_inverse().ok_or_else(|| ConfigError::Unstable {
                what: format!("higher-order MBO gains {k:?}"),
                problem: "the trapezoidal discretisation is singular".into(),
            })?;
            let phi = &lhs * (&id + &a * hs);
            let ge = &lhs * DMatrix::from_column_slice(r, 1, &be) * hs;
            let gu = &lhs * DMatrix::from_column_slice(r, 1, &bu) * hs;
            for a_ in 0..r {
                for b_ in 0..r {
                    s.phi[i * r * r + a_ * r + b_] = phi[(a_, b_)];
                }
                s.gam_e[i * r + a_] = ge[a_];
                s.gam_u[i * r + a_] = gu[a_];
                s.c[i * r + a_] = c[a_];
            }
            s.d[i] = d;
            s.k1[i] = k[0];
        }
        Ok(s)
    }

    /// Order r.
    pub fn order(&self) -> usize {
        self.r
    }
}

impl TorqueEstimator for HigherOrderMbo {
    fn step(&mut self, input: &EstimatorInput) -> &DVector<f64> {
        if let Some(f) = &mut self.first {
            return f.step(input);
        }
        self.stats.ticks += 1;
        if !input.is_finite() || input.tau.len() != self.nv {
            self.stats.skipped_nonfinite += 1;
            self.resync = self.started;
            return &self.out;
        }
        let (p, n) = (&input.terms.p, &input.terms.n);
        let r = self.r;
        if !self.started {
            self.p0.copy_from(p);
            self.x.fill(0.0);
            self.out.fill(0.0);
            for i in 0..self.nv {
                self.e_prev[i] = 0.0;
                self.u_prev[i] = input.tau[i] - n[i];
            }
            self.started = true;
            return &self.out;
        }
        if self.resync || input.gap {
            // Re-anchor the first integral so that δ_1 (and so τ̂) continues from its last value.
            self.stats.resyncs += 1;
            self.resync = false;
            for i in 0..self.nv {
                let x = &mut self.x[i * r..(i + 1) * r];
                let e = p[i] - self.p0[i];
                let delta1 = if r == 1 { self.out[i] } else { self.k1[i] * (self.e_prev[i] - x[0]) };
                x[0] = e - delta1 / self.k1[i];
                self.e_prev[i] = e;
                self.u_prev[i] = input.tau[i] - n[i];
            }
            return &self.out;
        }
        for i in 0..self.nv {
            let e = p[i] - self.p0[i];
            let u = input.tau[i] - n[i];
            let (se, su) = (self.e_prev[i] + e, self.u_prev[i] + u);
            let x = &self.x[i * r..(i + 1) * r];
            let phi = &self.phi[i * r * r..(i + 1) * r * r];
            for a in 0..r {
                let mut acc = self.gam_e[i * r + a] * se + self.gam_u[i * r + a] * su;
                for b in 0..r {
                    acc += phi[a * r + b] * x[b];
                }
                self.xn[a] = acc;
            }
            let x = &mut self.x[i * r..(i + 1) * r];
            x.copy_from_slice(&self.xn);
            let mut t = self.d[i] * e;
            for (c, xa) in self.c[i * r..(i + 1) * r].iter().zip(x.iter()) {
                t += c * xa;
            }
            self.out[i] = t;
            self.e_prev[i] = e;
            self.u_prev[i] = u;
        }
        &self.out
    }

    fn estimate(&self) -> &DVector<f64> {
        match &self.first {
            Some(f) => f.estimate(),
            None => &self.out,
        }
    }

    fn reset(&mut self) {
        if let Some(f) = &mut self.first {
            f.reset();
        }
        self.started = false;
        self.resync = false;
        self.out.fill(0.0);
        self.stats = EstimatorStats::default();
    }

    fn terms_need(&self) -> TermsNeed {
        TermsNeed::Momentum
    }

    fn stats(&self) -> EstimatorStats {
        match &self.first {
            Some(f) => f.stats(),
            None => self.stats,
        }
    }
}
