//! Wrench estimation from external joint torques (Paper 1 Eq. (8), Paper 2 Eq. (3)):
//! `[F_f,1; …; F_f,c; F_ext,i; m_ext,i] = [J_f,1ᵀ … J_f,cᵀ J_iᵀ]^# τ̂_ext`
//! with `J_f,j` the 3 x nv translational Jacobian of each foot *in contact* and `J_i` the 6 x nv
//! spatial Jacobian (LOCAL_WORLD_ALIGNED: world axes, about a point of the hypothesis link) of
//! a hypothesis link; all forces in the world frame, N and N·m.
//!
//! Solving `A x = τ̂` (A = nv x m, m = 3c + 6): with `G = AᵀA`,
//! - when `σ_min / σ_max >= rank_tolerance` the Moore–Penrose solution is computed through the
//!   Cholesky factor of `G` (identical to the pseudo-inverse for full column rank, and several
//!   times cheaper than an SVD at the thesis's sizes);
//! - otherwise (a singular arm, a force in the null space) the stacked Jacobian is flagged
//!   rank-deficient and the solution is the truncated pseudo-inverse `V Σ⁺² Vᵀ Aᵀ τ̂` from the
//!   eigen-decomposition of `G` (its eigenvectors are A's right singular vectors, its eigenvalues
//!   σ²), dropping `σ_i < rank_tolerance · σ_max`;
//! - with `damping λ > 0`, damped least squares `(G + λ² I)⁻¹ Aᵀ τ̂` instead.
//!
//! Diagnostics per tick: σ_min and σ_max of A (inverse and power iteration on G: converged on the
//! first tick and whenever the contact set changes, then refreshed every 4th tick with two
//! iterations warm-started from the previous vectors, which tracks a robot moving at control
//! rate; in between, every Cholesky pivot — an upper bound of λ_min(G) — is checked at every tick,
//! so a collapse of the smallest singular value is flagged at once), condition number, rank (m
//! unless flagged, else the exact count of σ_i above the tolerance from the eigen-decomposition).
//! `G = AᵀA` is formed by rank-1 updates over the velocity entries the feet and the hypothesis
//! link depend on (their supporting joints), skipping structural zeros.

use crate::error::ConfigError;
use crate::linalg::{chol_solve, cholesky, cholesky_rows, dot};
use bumper_dynamics::{Data, Matrix6xX, Model, ReferenceFrame, frame_jacobian, point_jacobian};
use nalgebra::Vector3;

/// A collision hypothesis: the link (frame) the collision is assumed on.
#[derive(Clone, Debug, PartialEq)]
pub struct HypothesisConfig {
    /// Name used in outputs ("arm", "base").
    pub name: String,
    /// URDF frame whose Jacobian is used (the thesis: an arm link, e.g. the end effector; the base).
    pub frame: String,
    /// Point on the frame (m, frame axes) at which the wrench is expressed.
    pub offset: [f64; 3],
}

/// Configuration of [`WrenchEstimator`].
#[derive(Clone, Debug, PartialEq)]
pub struct WrenchConfig {
    /// Foot frames (point contacts).
    pub feet: Vec<String>,
    /// Hypotheses, each solved every tick.
    pub hypotheses: Vec<HypothesisConfig>,
    /// Relative singular-value tolerance `σ_min/σ_max` below which the stacked Jacobian counts as
    /// rank-deficient.
    pub rank_tolerance: f64,
    /// Damped-least-squares factor λ (N·m... units of σ); 0 = pseudo-inverse.
    pub damping: f64,
}

/// Per-tick diagnostics of one hypothesis.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WrenchDiagnostics {
    /// Rank of the stacked matrix (columns = 3 x feet in contact + 6).
    pub rank: usize,
    /// Number of columns.
    pub columns: usize,
    /// Smallest singular value.
    pub sigma_min: f64,
    /// Largest singular value.
    pub sigma_max: f64,
    /// σ_max / σ_min.
    pub condition: f64,
    /// True when σ_min / σ_max < rank_tolerance.
    pub rank_deficient: bool,
}

/// The estimate of one hypothesis.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WrenchEstimate {
    /// Collision force on the link, world frame (N).
    pub force: [f64; 3],
    /// Moment about the hypothesis point, world frame (N·m).
    pub moment: [f64; 3],
    /// Ground forces on each configured foot (zeros for feet not in contact), world frame (N).
    pub foot_forces: Vec<[f64; 3]>,
    /// Diagnostics.
    pub diag: WrenchDiagnostics,
}

/// Counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WrenchStats {
    /// Ticks.
    pub ticks: u64,
    /// Ticks skipped (non-finite τ̂).
    pub skipped_nonfinite: u64,
    /// Hypothesis solves flagged rank-deficient.
    pub rank_deficient: u64,
}

#[derive(Clone, Debug)]
struct Hyp {
    /// Column count the eigenvector estimates belong to (0: none yet).
    warm: usize,
    /// Ticks since σ_min² / σ_max² were refreshed, and their last values.
    since_refresh: usize,
    lmin: f64,
    lmax: f64,
    /// Velocity entries on which the link's Jacobian can be non-zero (its supporting joints).
    support: Vec<usize>,
    frame: usize,
    offset: Vector3<f64>,
    jac: Matrix6xX,
    v_min: Vec<f64>,
    v_max: Vec<f64>,
}

/// The wrench estimation stage.
#[derive(Clone, Debug)]
pub struct WrenchEstimator {
    feet: Vec<usize>,
    foot_jac: Vec<Matrix6xX>,
    hyps: Vec<Hyp>,
    tol: f64,
    damping: f64,
    nv: usize,
    // Scratch (m_max = 3 feet + 6).
    g: Vec<f64>,
    l: Vec<f64>,
    l_feet: Vec<f64>,
    feet_ok: bool,
    /// Velocity entries any foot's Jacobian depends on (sorted).
    feet_rows: Vec<usize>,
    /// Row stride of `at` (3 x feet + 6).
    m_max: usize,
    /// A row-major, nv x m_max.
    at: Vec<f64>,
    b: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    evec: Vec<f64>,
    eval: Vec<f64>,
    cols: Vec<usize>,
    out: Vec<WrenchEstimate>,
    stats: WrenchStats,
}

impl WrenchEstimator {
    /// Validates `cfg` against `model`.
    pub fn new(cfg: &WrenchConfig, model: &Model) -> Result<Self, ConfigError> {
        let frame = |what: &str, name: &str| {
            model.frame_id(name).ok_or_else(|| ConfigError::UnknownName {
                what: what.into(),
                kind: "frame",
                name: name.into(),
            })
        };
        let feet = cfg.feet.iter().map(|f| frame("wrench estimation: foot", f)).collect::<Result<Vec<_>, _>>()?;
        if cfg.hypotheses.is_empty() {
            return Err(ConfigError::OutOfRange {
                what: "wrench estimation: number of hypotheses".into(),
                value: 0.0,
                requirement: "needs at least one hypothesis link".into(),
            });
        }
        if !(cfg.rank_tolerance > 0.0 && cfg.rank_tolerance < 1.0) {
            return Err(ConfigError::OutOfRange {
                what: "wrench estimation: rank tolerance".into(),
                value: cfg.rank_tolerance,
                requirement: "must lie in (0, 1)".into(),
            });
        }
        if !(cfg.damping.is_finite() && cfg.damping >= 0.0) {
            return Err(ConfigError::OutOfRange {
                what: "wrench estimation: damping λ".into(),
                value: cfg.damping,
                requirement: "must be finite and >= 0".into(),
            });
        }
        let m_max = 3 * feet.len() + 6;
        let nv = model.nv;
        let support = |frame: usize| -> Vec<usize> {
            let mut out = Vec::new();
            let mut j = model.frames[frame].parent_joint;
            while j > 0 {
                let jm = &model.joints[j];
                out.extend(jm.idx_v..jm.idx_v + jm.nv);
                j = jm.parent;
            }
            out.sort_unstable();
            out
        };
        let mut hyps = Vec::new();
        for h in &cfg.hypotheses {
            let f = frame(&format!("wrench hypothesis '{}'", h.name), &h.frame)?;
            let mut v0 = vec![0.0; m_max];
            v0[0] = 1.0;
            hyps.push(Hyp {
                warm: 0,
                since_refresh: 0,
                lmin: 0.0,
                lmax: 0.0,
                support: support(f),
                frame: f,
                offset: Vector3::from(h.offset),
                jac: Matrix6xX::zeros(nv),
                v_min: (0..m_max).map(|i| 1.0 / (1.0 + i as f64)).collect(),
                v_max: v0,
            });
        }
        // Sparsity of the stacked Jacobian: the rows any foot can touch (the feet's supports).
        let mut feet_rows: Vec<usize> = feet.iter().flat_map(|&f| support(f)).collect();
        feet_rows.sort_unstable();
        feet_rows.dedup();
        let out = cfg
            .hypotheses
            .iter()
            .map(|_| WrenchEstimate { foot_forces: vec![[0.0; 3]; feet.len()], ..Default::default() })
            .collect();
        Ok(WrenchEstimator {
            foot_jac: vec![Matrix6xX::zeros(nv); feet.len()],
            feet,
            hyps,
            tol: cfg.rank_tolerance,
            damping: cfg.damping,
            nv,
            g: vec![0.0; m_max * m_max],
            l: vec![0.0; m_max * m_max],
            l_feet: vec![0.0; m_max * m_max],
            feet_ok: true,
            feet_rows,
            m_max,
            at: vec![0.0; nv * m_max],
            b: vec![0.0; m_max],
            x: vec![0.0; m_max],
            y: vec![0.0; m_max],
            evec: vec![0.0; m_max * m_max],
            eval: vec![0.0; m_max],
            cols: Vec::with_capacity(m_max),
            out,
            stats: WrenchStats::default(),
        })
    }

    /// One tick: `tau_hat` (nv) from an estimator, `contact[j]` for the configured feet (all in
    /// contact when empty), `data` with the Jacobian columns of this tick's q
    /// ([`crate::Terms::data`]). Returns one estimate per hypothesis, in configuration order.
    pub fn step(&mut self, model: &Model, data: &Data, tau_hat: &[f64], contact: &[bool]) -> &[WrenchEstimate] {
        self.stats.ticks += 1;
        if tau_hat.len() != self.nv || tau_hat.iter().any(|x| !x.is_finite()) {
            self.stats.skipped_nonfinite += 1;
            return &self.out;
        }
        for (j, f) in self.feet.iter().enumerate() {
            let _ = frame_jacobian(model, data, *f, ReferenceFrame::LocalWorldAligned, &mut self.foot_jac[j]);
        }
        self.cols.clear();
        for j in 0..self.feet.len() {
            if contact.get(j).copied().unwrap_or(true) {
                self.cols.push(j);
            }
        }
        // The feet columns of A and their block of G = AᵀA are shared by all hypotheses.
        let nv = self.nv;
        let c = self.cols.len();
        let m = 3 * c + 6;
        // A row-major (nv rows, stride m_max): row i holds the i-th velocity entry of every column
        // (feet's translational Jacobian rows, then the hypothesis's six, filled per hypothesis).
        // G = AᵀA by rank-1 updates over the rows that can be non-zero, skipping zero entries:
        // contiguous, independent multiply-adds (the foot block is shared by all hypotheses).
        let mm = self.m_max;
        let f = 3 * c;
        for i in 0..nv {
            let row = &mut self.at[i * mm..i * mm + f];
            for (k, &j) in self.cols.iter().enumerate() {
                let jac = &self.foot_jac[j];
                row[3 * k] = jac[(0, i)];
                row[3 * k + 1] = jac[(1, i)];
                row[3 * k + 2] = jac[(2, i)];
            }
        }
        for p in 0..f {
            self.g[p * m..p * m + f].fill(0.0);
        }
        self.b[..m].fill(0.0);
        for &i in &self.feet_rows {
            let row = &self.at[i * mm..i * mm + f];
            let ti = tau_hat[i];
            for p in 0..f {
                let x = row[p];
                if x != 0.0 {
                    self.b[p] += x * ti;
                    for (gq, rq) in self.g[p * m + p..p * m + f].iter_mut().zip(&row[p..f]) {
                        *gq += x * rq;
                    }
                }
            }
        }
        for p in 0..f {
            for q in 0..p {
                self.g[p * m + q] = self.g[q * m + p];
            }
        }
        // Factor the feet block once (rows 0..3c of L); each hypothesis continues from there.
        self.l_feet[..m * m].fill(0.0);
        for p in 0..f {
            self.l_feet[p * m..p * m + f].copy_from_slice(&self.g[p * m..p * m + f]);
        }
        self.feet_ok = cholesky_rows(&mut self.l_feet[..m * m], m, 0, f);
        for hi in 0..self.hyps.len() {
            let h = &mut self.hyps[hi];
            let _ = point_jacobian(model, data, h.frame, &h.offset, ReferenceFrame::LocalWorldAligned, &mut h.jac);
            self.solve(hi, tau_hat);
        }
        &self.out
    }

    /// The last estimates.
    pub fn estimates(&self) -> &[WrenchEstimate] {
        &self.out
    }

    /// Counters.
    pub fn stats(&self) -> WrenchStats {
        self.stats
    }

    fn solve(&mut self, hi: usize, tau: &[f64]) {
        let nv = self.nv;
        let c = self.cols.len();
        let m = 3 * c + 6;
        // The hypothesis's columns of A (its 6 Jacobian rows) and its blocks of G and b.
        let mm = self.m_max;
        let f = 3 * c;
        let hj = &self.hyps[hi].jac;
        for i in 0..nv {
            for r in 0..6 {
                self.at[i * mm + f + r] = hj[(r, i)];
            }
        }
        for p in 0..f {
            self.g[p * m + f..p * m + m].fill(0.0);
        }
        for p in f..m {
            self.g[p * m..p * m + m].fill(0.0);
            self.b[p] = 0.0;
        }
        for &i in &self.hyps[hi].support {
            let row = &self.at[i * mm..i * mm + m];
            let ti = tau[i];
            for h in 0..6 {
                let y = row[f + h];
                if y == 0.0 {
                    continue;
                }
                self.b[f + h] += y * ti;
                for (p, rp) in row[..f].iter().enumerate() {
                    self.g[p * m + f + h] += rp * y;
                }
                for (gq, rq) in self.g[(f + h) * m + f + h..(f + h) * m + m].iter_mut().zip(&row[f + h..m]) {
                    *gq += y * rq;
                }
            }
        }
        for p in f..m {
            for q in 0..p {
                self.g[p * m + q] = self.g[q * m + p];
            }
        }
        // σ² are refreshed every DIAGNOSTICS_EVERY ticks (and at once when the columns change);
        // between refreshes the factor's pivots still flag a collapse at every tick.
        let h = &mut self.hyps[hi];
        let cold = h.warm != m;
        let refresh = cold || h.since_refresh + 1 >= DIAGNOSTICS_EVERY;
        h.since_refresh = if refresh { 0 } else { h.since_refresh + 1 };
        let iters = if cold { 500 } else { WARM_ITERATIONS };
        h.warm = m;
        let lmax = if refresh {
            let l = power_iteration(&self.g[..m * m], m, &mut h.v_max[..m], &mut self.y[..m], iters);
            h.lmax = l;
            l
        } else {
            h.lmax
        };
        let lambda2 = self.damping * self.damping;
        let mut deficient = true;
        let mut lmin = 0.0;
        let f = 3 * c;
        self.l[..m * m].copy_from_slice(&self.g[..m * m]);
        for p in 0..f {
            self.l[p * m..p * m + f].copy_from_slice(&self.l_feet[p * m..p * m + f]);
        }
        if self.feet_ok && cholesky_rows(&mut self.l[..m * m], m, f, m) {
            let h = &mut self.hyps[hi];
            if refresh {
                h.lmin = inverse_iteration(&self.l[..m * m], m, &mut h.v_min[..m], &mut self.y[..m], iters);
            }
            // Every pivot U_ii² (a Schur complement's diagonal) bounds λ_min from above.
            let pivot_min = (0..m).map(|i| 1.0 / (self.l[i * m + i] * self.l[i * m + i])).fold(f64::INFINITY, f64::min);
            lmin = h.lmin.min(pivot_min);
            deficient = lmin < (self.tol * self.tol) * lmax;
        }
        let est = &mut self.out[hi];
        let mut rank = m;
        if lambda2 > 0.0 {
            // Damped least squares.
            self.l[..m * m].copy_from_slice(&self.g[..m * m]);
            for i in 0..m {
                self.l[i * m + i] += lambda2;
            }
            let _ = cholesky(&mut self.l[..m * m], m);
            self.x[..m].copy_from_slice(&self.b[..m]);
            chol_solve(&self.l[..m * m], m, &mut self.x[..m]);
        } else if !deficient {
            self.x[..m].copy_from_slice(&self.b[..m]);
            chol_solve(&self.l[..m * m], m, &mut self.x[..m]);
        }
        if deficient {
            // Eigen-decomposition of G: exact rank and σ_min; truncated pseudo-inverse.
            self.l[..m * m].copy_from_slice(&self.g[..m * m]);
            jacobi_eigen(&mut self.l[..m * m], m, &mut self.evec[..m * m], &mut self.eval[..m]);
            let emax = self.eval[..m].iter().cloned().fold(0.0, f64::max);
            lmin = self.eval[..m].iter().cloned().fold(f64::INFINITY, f64::min).max(0.0);
            let cut = self.tol * self.tol * emax;
            rank = self.eval[..m].iter().filter(|&&e| e > cut).count();
            if lambda2 == 0.0 {
                self.x[..m].fill(0.0);
                for k in 0..m {
                    if self.eval[k] > cut {
                        let vk = &self.evec[k * m..(k + 1) * m];
                        let coef = vk.iter().zip(&self.b[..m]).map(|(v, b)| v * b).sum::<f64>() / self.eval[k];
                        for (xi, vi) in self.x[..m].iter_mut().zip(vk) {
                            *xi += coef * vi;
                        }
                    }
                }
            }
            self.stats.rank_deficient += 1;
        }
        for f in est.foot_forces.iter_mut() {
            *f = [0.0; 3];
        }
        for (k, &j) in self.cols.iter().enumerate() {
            est.foot_forces[j] = [self.x[3 * k], self.x[3 * k + 1], self.x[3 * k + 2]];
        }
        est.force = [self.x[3 * c], self.x[3 * c + 1], self.x[3 * c + 2]];
        est.moment = [self.x[3 * c + 3], self.x[3 * c + 4], self.x[3 * c + 5]];
        let smax = lmax.max(0.0).sqrt();
        let smin = lmin.max(0.0).sqrt();
        est.diag = WrenchDiagnostics {
            rank,
            columns: m,
            sigma_min: smin,
            sigma_max: smax,
            condition: if smin > 0.0 { smax / smin } else { f64::MAX },
            rank_deficient: deficient,
        };
    }
}

/// Ticks between refreshes of σ_min, σ_max (power and inverse iteration).
const DIAGNOSTICS_EVERY: usize = 4;

/// Power/inverse iterations per refresh once warm (σ estimates track a slowly moving robot).
const WARM_ITERATIONS: usize = 2;

fn normalize(v: &mut [f64]) -> f64 {
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    if n > 0.0 && n.is_finite() {
        for x in v.iter_mut() {
            *x /= n;
        }
    } else {
        v.fill(0.0);
        v[0] = 1.0;
    }
    n
}

/// Largest eigenvalue of the symmetric G by power iteration from `v` (updated).
fn power_iteration(g: &[f64], m: usize, v: &mut [f64], y: &mut [f64], iters: usize) -> f64 {
    normalize(v);
    let mut lam = 0.0;
    for _ in 0..iters {
        for i in 0..m {
            y[i] = dot(&g[i * m..(i + 1) * m], v);
        }
        let new = dot(v, y);
        v.copy_from_slice(y);
        normalize(v);
        if (new - lam).abs() <= 1e-12 * new.abs() {
            lam = new;
            break;
        }
        lam = new;
    }
    lam
}

/// Smallest eigenvalue of G = L Lᵀ by inverse iteration from `v` (updated).
fn inverse_iteration(l: &[f64], m: usize, v: &mut [f64], y: &mut [f64], iters: usize) -> f64 {
    normalize(v);
    let mut lam = f64::INFINITY;
    for _ in 0..iters {
        y.copy_from_slice(v);
        chol_solve(l, m, y);
        // Rayleigh quotient of G⁻¹: vᵀ G⁻¹ v.
        let r = dot(v, y);
        let new = if r > 0.0 { 1.0 / r } else { 0.0 };
        v.copy_from_slice(y);
        normalize(v);
        if (new - lam).abs() <= 1e-12 * new.abs() {
            return new;
        }
        lam = new;
    }
    lam
}

/// Cyclic Jacobi eigen-decomposition of the symmetric row-major `a` (destroyed): eigenvalues in
/// `w`, eigenvectors as rows of `v` (row k belongs to w[k]).
fn jacobi_eigen(a: &mut [f64], m: usize, v: &mut [f64], w: &mut [f64]) {
    v.fill(0.0);
    for i in 0..m {
        v[i * m + i] = 1.0;
    }
    for _sweep in 0..60 {
        let off: f64 = (0..m)
            .flat_map(|i| (0..m).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i * m + j].powi(2))
            .sum();
        let diag: f64 = (0..m).map(|i| a[i * m + i].powi(2)).sum();
        if off <= 1e-30 * diag.max(1e-300) {
            break;
        }
        for p in 0..m {
            for q in p + 1..m {
                let apq = a[p * m + q];
                if apq.abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q * m + q] - a[p * m + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..m {
                    let akp = a[k * m + p];
                    let akq = a[k * m + q];
                    a[k * m + p] = c * akp - s * akq;
                    a[k * m + q] = s * akp + c * akq;
                }
                for k in 0..m {
                    let apk = a[p * m + k];
                    let aqk = a[q * m + k];
                    a[p * m + k] = c * apk - s * aqk;
                    a[q * m + k] = s * apk + c * aqk;
                }
                for k in 0..m {
                    let vpk = v[p * m + k];
                    let vqk = v[q * m + k];
                    v[p * m + k] = c * vpk - s * vqk;
                    v[q * m + k] = s * vpk + c * vqk;
                }
            }
        }
    }
    for i in 0..m {
        w[i] = a[i * m + i];
    }
}
