//! Wrench estimation from external joint torques (Paper 1 Eq. (8), Paper 2 Eq. (3)):
//! `[F_f,1; …; F_f,c; F_ext,i; m_ext,i] = [J_f,1ᵀ … J_f,cᵀ J_iᵀ]^# τ̂_ext`
//! with `J_f,j` the 3 x nv translational Jacobian of each foot *in contact* and `J_i` the 6 x nv
//! spatial Jacobian (LOCAL_WORLD_ALIGNED: world axes, about a point of the hypothesis link) of
//! a hypothesis link; all forces in the world frame, N and N·m.
//!
//! Solving `A x = τ̂` (A = nv x m, m = 3c + 6): with `G = AᵀA`,
//! - when `σ_min / σ_max >= rank_tolerance` the Moore–Penrose solution is computed through the
//!   Cholesky factor of `G` (identical to the pseudo-inverse for full column rank, and several
//!   times cheaper than an SVD at the thesis's sizes). The factor is built by blocks. Once per
//!   tick for all hypotheses: the feet block `G_ff` (3c x 3c, by 3 x 3 blocks over the velocity
//!   entries two feet share), its factor, `y_f = G_ff⁻¹ b_f`, `W = G_ff⁻¹ A_f,Rᵀ` and
//!   `P = A_f,R W`, with R the coupling rows (the entries both a foot and a hypothesis link depend
//!   on: a floating base's six), so that `G_fw = A_f,Rᵀ A_w,R`. Per hypothesis: `G_ww` and the
//!   6 x 6 Schur complement `S = G_ww - A_w,Rᵀ P A_w,R`, whose factor continues that of `G_ff`.
//!   For a floating base whose feet each hang on a leg of three joints of their own (the
//!   thesis's quadruped), the same solution comes cheaper by *leg elimination* (module `legs`):
//!   each leg's 3 x 3 block is inverted, the feet's part reduces to one 6 x 6 factor per tick,
//!   and each hypothesis to its 6 x 6 normal equations (`WrenchStats::eliminated` counts these
//!   solves). The block factor above takes a contact set's first tick, rank-deficient stacks,
//!   near-singular legs and damping;
//! - otherwise (a singular arm, a straight stance leg, a force in the null space) the stacked
//!   Jacobian is flagged rank-deficient and the solution is the truncated pseudo-inverse
//!   `V Σ⁺² Vᵀ Aᵀ τ̂` (G's eigenvectors are A's right singular vectors, its eigenvalues σ²),
//!   dropping `σ_i < rank_tolerance · σ_max`: from the eigenvalues of G below the cut and an
//!   orthonormal basis `V_s` of their subspace (`linalg::sym_low_space`) as
//!   `(G + λ_max V_s V_sᵀ)⁻¹ (I - V_s V_sᵀ) b` (`linalg::deflated_solve`), or from the whole
//!   eigen-decomposition when the two sides of the cut barely separate;
//! - with `damping λ > 0`, damped least squares `(G + λ² I)⁻¹ Aᵀ τ̂` instead.
//!
//! Diagnostics per tick: σ_min and σ_max of A (exact the first time a contact set is seen, from
//! G's extreme eigenvalues — Householder tridiagonalisation, then Laguerre's iteration on the
//! tridiagonal matrix's characteristic polynomial, `linalg::sym_extremes` — with the two extreme
//! eigenvectors by inverse iteration on it shifted to them; then inverse and power
//! iteration on G's blocks, warm-started from that set's last vectors, refreshed every 4th tick
//! and whenever the set changes, which tracks a robot moving at control rate; in between, every
//! Cholesky pivot — an upper bound of λ_min(G) — is checked at every tick, so a collapse of the
//! smallest singular value is flagged at once), condition number, rank (m unless flagged, else
//! the exact count of σ_i above the tolerance, by the Sturm sequence of G's tridiagonal form).

mod legs;

use crate::error::ConfigError;
use crate::linalg::{
    Truncation, chol_solve, chol_solve_rows, cholesky, deflated_solve, dot, normalize, sym_eigen, sym_extremes,
    sym_low_space,
};
use bumper_dynamics::{Data, Matrix6xX, Model, ReferenceFrame, Se3, jacobian_columns_at};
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
    /// Squared residual of Eq. (3) of Paper 2 over all nv rows, `‖τ̂ - A x̂‖²` (mixed units:
    /// N² on the base's linear rows, (N·m)² elsewhere): how much of τ̂ the hypothesis and the
    /// feet leave unexplained ([`crate::isolate::IsolationMethod::Residual`]).
    pub residual: f64,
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
    /// Hypothesis solves by leg elimination ([`WrenchEstimator`]'s module docs); the others
    /// went through the block factor of `G`.
    pub eliminated: u64,
}

#[derive(Clone, Debug)]
struct Hyp {
    /// Per contact set (slot): the column count its eigenvector estimates belong to (0: none yet).
    seen: Vec<usize>,
    /// The slot of the last tick.
    slot: usize,
    /// The last σ_min², σ_max² (refreshed on every DIAGNOSTICS_EVERY-th tick).
    lmin: f64,
    lmax: f64,
    /// Velocity entries on which the link's Jacobian can be non-zero (its supporting joints).
    support: Vec<usize>,
    /// The joint whose body carries the link, and the wrench point's placement in its frame
    /// (the link frame's placement, moved by the configured offset).
    joint: usize,
    at: Se3,
    jac: Matrix6xX,
    /// Eigenvector estimates of λ_min and λ_max of G, one per slot (stride m_max).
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
    /// ‖τ̂‖² of this tick.
    tau2: f64,
    // Scratch (m_max = 3 feet + 6; f = 3 x feet in contact).
    /// Feet block `G_ff` (f x f, both triangles) and its factor.
    gff: Vec<f64>,
    lff: Vec<f64>,
    feet_ok: bool,
    /// `y_f = G_ff⁻¹ b_f`, shared by the hypotheses.
    yf: Vec<f64>,
    /// Coupling rows R (sorted): the velocity entries on which both a foot's and a hypothesis
    /// link's Jacobian can be non-zero (a floating base's six), so that `G_fw = A_f,Rᵀ A_w,R`.
    coupling: Vec<usize>,
    /// Shared by the hypotheses: `W = G_ff⁻¹ A_f,Rᵀ` (f x r), `P = A_f,R W` (r x r),
    /// `u = A_f,R y_f` (r).
    w: Vec<f64>,
    p: Vec<f64>,
    u: Vec<f64>,
    /// Per hypothesis: `A_w,R` (r x 6), row-major.
    aw: Vec<f64>,
    /// `G_fw` (f x 6), only to assemble the whole G.
    gfw: Vec<f64>,
    /// Link block `G_ww` (6 x 6) and the factor of its Schur complement
    /// `S = G_ww - G_fwᵀ G_ff⁻¹ G_fw = G_ww - A_w,Rᵀ P A_w,R`.
    gww: [f64; 36],
    ls: [f64; 36],
    /// Velocity entries each foot's Jacobian depends on (its supporting joints, sorted), and for
    /// each pair of feet (j < k, index j * feet + k) the entries both depend on.
    foot_support: Vec<Vec<usize>>,
    pair_rows: Vec<Vec<usize>>,
    /// This tick's contact set as a slot index (bit j: foot j in contact; 0 with many feet).
    slot: usize,
    /// 3 x feet + 6.
    m_max: usize,
    /// `A_f,R` (r x f, row-major): the feet's columns of A on the coupling rows.
    afr: Vec<f64>,
    /// Full `G` and its factor, assembled only for the rank-deficient and damped paths.
    g: Vec<f64>,
    l: Vec<f64>,
    b: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    y2: Vec<f64>,
    evec: Vec<f64>,
    eval: Vec<f64>,
    /// Scratch of `linalg::sym_extremes` and `linalg::sym_low_space` (7 m_max).
    work: Vec<f64>,
    cols: Vec<usize>,
    out: Vec<WrenchEstimate>,
    stats: WrenchStats,
    /// The leg elimination, when the feet's structure allows it (see `legs`).
    legs: Option<legs::Legs>,
    /// Whether this tick's feet block of the block factor is computed.
    feet_done: bool,
    /// Trial copies of the eigenvector estimates (2 m_max).
    vtmp: Vec<f64>,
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
        let slots = if feet.len() <= MAX_SLOT_FEET { 1 << feet.len() } else { 1 };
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
        // Sparsity of the stacked Jacobian: the rows any foot can touch (the feet's supports).
        let foot_support: Vec<Vec<usize>> = feet.iter().map(|&f| support(f)).collect();
        let mut pair_rows = vec![Vec::new(); feet.len() * feet.len()];
        for j in 0..feet.len() {
            for k in j + 1..feet.len() {
                pair_rows[j * feet.len() + k] =
                    foot_support[j].iter().copied().filter(|i| foot_support[k].binary_search(i).is_ok()).collect();
            }
        }
        let mut feet_rows: Vec<usize> = foot_support.iter().flatten().copied().collect();
        feet_rows.sort_unstable();
        feet_rows.dedup();
        let mut hyps = Vec::new();
        let mut coupling = Vec::new();
        for h in &cfg.hypotheses {
            let f = frame(&format!("wrench hypothesis '{}'", h.name), &h.frame)?;
            let support = support(f);
            coupling.extend(support.iter().copied().filter(|i| feet_rows.binary_search(i).is_ok()));
            hyps.push(Hyp {
                seen: vec![0; slots],
                slot: 0,
                lmin: 0.0,
                lmax: 0.0,
                support,
                joint: model.frames[f].parent_joint,
                at: model.frames[f].placement.mul(&Se3::new(nalgebra::Matrix3::identity(), Vector3::from(h.offset))),
                jac: Matrix6xX::zeros(nv),
                v_min: vec![0.0; slots * m_max],
                v_max: vec![0.0; slots * m_max],
            });
        }
        let out = cfg
            .hypotheses
            .iter()
            .map(|_| WrenchEstimate { foot_forces: vec![[0.0; 3]; feet.len()], ..Default::default() })
            .collect();
        coupling.sort_unstable();
        coupling.dedup();
        let fmax = 3 * feet.len();
        let nr = coupling.len();
        let hyp_support: Vec<&[usize]> = hyps.iter().map(|h| h.support.as_slice()).collect();
        let legs = legs::Legs::new(&foot_support, &coupling, &hyp_support);
        Ok(WrenchEstimator {
            foot_jac: vec![Matrix6xX::zeros(nv); feet.len()],
            feet,
            hyps,
            tol: cfg.rank_tolerance,
            damping: cfg.damping,
            nv,
            gff: vec![0.0; fmax * fmax],
            lff: vec![0.0; fmax * fmax],
            feet_ok: true,
            yf: vec![0.0; fmax],
            coupling,
            w: vec![0.0; fmax * nr],
            p: vec![0.0; nr * nr],
            u: vec![0.0; nr],
            aw: vec![0.0; nr * 6],
            gfw: vec![0.0; fmax * 6],
            gww: [0.0; 36],
            ls: [0.0; 36],
            foot_support,
            pair_rows,
            slot: 0,
            m_max,
            afr: vec![0.0; nr * fmax],
            g: vec![0.0; m_max * m_max],
            l: vec![0.0; m_max * m_max],
            b: vec![0.0; m_max],
            x: vec![0.0; m_max],
            y: vec![0.0; m_max],
            y2: vec![0.0; nr + 6],
            evec: vec![0.0; m_max * m_max],
            eval: vec![0.0; m_max],
            work: vec![0.0; 7 * m_max],
            cols: Vec::with_capacity(m_max),
            out,
            stats: WrenchStats::default(),
            tau2: 0.0,
            legs,
            feet_done: false,
            vtmp: vec![0.0; 2 * m_max],
        })
    }

    /// One tick: `tau_hat` (nv) from an estimator, `contact[j]` for the configured feet (all in
    /// contact when empty), `data` with the Jacobian columns of this tick's q
    /// ([`crate::Terms::data`]). Returns one estimate per hypothesis, in configuration order.
    pub fn step(&mut self, model: &Model, data: &Data, tau_hat: &[f64], contact: &[bool]) -> &[WrenchEstimate] {
        self.stats.ticks += 1;
        if tau_hat.len() != self.nv || !crate::linalg::all_finite(tau_hat) {
            self.stats.skipped_nonfinite += 1;
            return &self.out;
        }
        self.tau2 = dot(tau_hat, tau_hat);
        self.cols.clear();
        self.slot = 0;
        let slotted = self.feet.len() <= MAX_SLOT_FEET;
        for j in 0..self.feet.len() {
            if contact.get(j).copied().unwrap_or(true) {
                self.cols.push(j);
                if slotted {
                    self.slot |= 1 << j;
                }
                // Only the supporting columns: the others stay zero from construction.
                if let Some(f) = model.frames.get(self.feet[j]) {
                    let lwa = ReferenceFrame::LocalWorldAligned;
                    let _ = jacobian_columns_at(model, data, f.parent_joint, &f.placement, lwa, &mut self.foot_jac[j]);
                }
            }
        }
        // The shapes of a quadruped on a floating base (1..4 feet in contact, six coupling rows)
        // get their own copy of the solve with the sizes compile-time constants (the small loops
        // unrolled); any other shape runs the same code with the sizes as variables.
        let (f, nr) = (3 * self.cols.len(), self.coupling.len());
        match (f, nr) {
            (12, 6) => self.solve_all(model, data, tau_hat, 12, 6),
            (9, 6) => self.solve_all(model, data, tau_hat, 9, 6),
            (6, 6) => self.solve_all(model, data, tau_hat, 6, 6),
            (3, 6) => self.solve_all(model, data, tau_hat, 3, 6),
            _ => self.solve_all(model, data, tau_hat, f, nr),
        }
        &self.out
    }

    /// The rest of [`WrenchEstimator::step`] for `f` = 3 x feet in contact and `nr` coupling rows.
    #[inline(always)]
    fn solve_all(&mut self, model: &Model, data: &Data, tau_hat: &[f64], f: usize, nr: usize) {
        // The feet columns of A, their block G_ff of G = AᵀA, its factor and G_ff⁻¹ b_f are shared
        // by all hypotheses; each hypothesis adds its six columns through the Schur complement.
        // A's entries are read from the Jacobians' columns (velocity entry i of a foot's
        // translational Jacobian: entries 6 i .. 6 i + 3 of its column-major storage).
        for (r, &i) in self.coupling.iter().enumerate() {
            for (k, &j) in self.cols.iter().enumerate() {
                self.afr[r * f + 3 * k..r * f + 3 * k + 3]
                    .copy_from_slice(&self.foot_jac[j].as_slice()[6 * i..6 * i + 3]);
            }
        }
        // The leg elimination when it applies (undamped, every leg in contact invertible); the
        // block factor's feet part otherwise, or later for a hypothesis the elimination hands on.
        let ready = match self.legs.as_mut() {
            Some(l) if self.damping == 0.0 => {
                l.prepare(&self.foot_jac, &self.cols, &self.afr[..nr * f], &self.coupling, tau_hat)
            }
            _ => false,
        };
        self.feet_done = false;
        if !ready {
            self.feet_block(tau_hat, f, nr);
        }
        for hi in 0..self.hyps.len() {
            let h = &mut self.hyps[hi];
            let _ = jacobian_columns_at(model, data, h.joint, &h.at, ReferenceFrame::LocalWorldAligned, &mut h.jac);
            if ready && self.solve_legs(hi, tau_hat, f) {
                continue;
            }
            if !self.feet_done {
                self.feet_block(tau_hat, f, nr);
            }
            self.solve(hi, tau_hat, f, nr);
        }
    }

    /// The feet's part of the block factor of `G`, shared by the hypotheses that use it.
    #[inline(always)]
    fn feet_block(&mut self, tau_hat: &[f64], f: usize, nr: usize) {
        self.feet_done = true;
        let nf = self.feet.len();
        let (jacs, gff) = (&self.foot_jac, &mut self.gff[..f * f]);
        // G_ff by 3 x 3 blocks J_f,j J_f,kᵀ over the velocity entries both feet depend on.
        for (ka, &ja) in self.cols.iter().enumerate() {
            let sa = jacs[ja].as_slice();
            let mut bf = [0.0; 3];
            for &i in &self.foot_support[ja] {
                let ti = tau_hat[i];
                for (x, y) in bf.iter_mut().zip(&sa[6 * i..6 * i + 3]) {
                    *x += y * ti;
                }
            }
            self.b[3 * ka..3 * ka + 3].copy_from_slice(&bf);
            for (kb, &jb) in self.cols.iter().enumerate().skip(ka) {
                let rows = if ja == jb { &self.foot_support[ja] } else { &self.pair_rows[ja * nf + jb] };
                let sb = jacs[jb].as_slice();
                let mut acc = [[0.0; 3]; 3];
                for &i in rows {
                    let (x, y) = (&sa[6 * i..6 * i + 3], &sb[6 * i..6 * i + 3]);
                    for (acc_a, xa) in acc.iter_mut().zip(x) {
                        for (v, yb) in acc_a.iter_mut().zip(y) {
                            *v += xa * yb;
                        }
                    }
                }
                for (a, acc_a) in acc.iter().enumerate() {
                    for (bb, v) in acc_a.iter().enumerate() {
                        gff[(3 * ka + a) * f + 3 * kb + bb] = *v;
                        gff[(3 * kb + bb) * f + 3 * ka + a] = *v;
                    }
                }
            }
        }
        self.lff[..f * f].copy_from_slice(gff);
        self.feet_ok = cholesky(&mut self.lff[..f * f], f);
        self.yf[..f].copy_from_slice(&self.b[..f]);
        if self.feet_ok {
            chol_solve(&self.lff[..f * f], f, &mut self.yf[..f]);
            // W = G_ff⁻¹ A_f,Rᵀ (r right-hand sides side by side), P = A_f,R W, u = A_f,R y_f.
            let w = &mut self.w[..f * nr];
            for r in 0..nr {
                for p in 0..f {
                    w[p * nr + r] = self.afr[r * f + p];
                }
            }
            chol_solve_rows(&self.lff[..f * f], f, w, nr);
            self.p.fill(0.0);
            for r in 0..nr {
                let af = &self.afr[r * f..(r + 1) * f];
                self.u[r] = dot(af, &self.yf[..f]);
                let pr = &mut self.p[r * nr..(r + 1) * nr];
                for (p, &a) in af.iter().enumerate() {
                    if a != 0.0 {
                        for (x, y) in pr.iter_mut().zip(&w[p * nr..(p + 1) * nr]) {
                            *x += a * y;
                        }
                    }
                }
            }
        }
    }

    /// The last estimates.
    pub fn estimates(&self) -> &[WrenchEstimate] {
        &self.out
    }

    /// Counters.
    pub fn stats(&self) -> WrenchStats {
        self.stats
    }

    /// The whole `G` (m x m, row-major) in `self.g`, from its blocks.
    fn assemble_g(&mut self, f: usize) {
        let m = f + 6;
        // G_fw = A_f,Rᵀ A_w,R.
        self.gfw[..f * 6].fill(0.0);
        for r in 0..self.coupling.len() {
            let af = &self.afr[r * f..(r + 1) * f];
            let aw = &self.aw[r * 6..r * 6 + 6];
            for (p, &a) in af.iter().enumerate() {
                for (g, y) in self.gfw[p * 6..p * 6 + 6].iter_mut().zip(aw) {
                    *g += a * y;
                }
            }
        }
        for p in 0..f {
            self.g[p * m..p * m + f].copy_from_slice(&self.gff[p * f..p * f + f]);
            self.g[p * m + f..p * m + m].copy_from_slice(&self.gfw[p * 6..p * 6 + 6]);
            for h in 0..6 {
                self.g[(f + h) * m + p] = self.gfw[p * 6 + h];
            }
        }
        for h in 0..6 {
            self.g[(f + h) * m + f..(f + h) * m + m].copy_from_slice(&self.gww[h * 6..h * 6 + 6]);
        }
    }

    /// One hypothesis by leg elimination, after `Legs::prepare` succeeded this tick. False
    /// (nothing changed) when the block factor must take it: a contact set seen the first time
    /// (exact σ from the eigenvalues of G), `S` not positive definite, a rank-deficient stack,
    /// or a leg whose σ_min bound comes within 10x of the rank tolerance (the block factor's
    /// feet pivots watch that).
    #[inline(always)]
    fn solve_legs(&mut self, hi: usize, tau: &[f64], f: usize) -> bool {
        let (c, m) = (f / 3, f + 6);
        let (slot, mm) = (self.slot, self.m_max);
        let Some(legs) = self.legs.as_mut() else {
            return false;
        };
        let h = &self.hyps[hi];
        // (Legs exist only with six coupling rows: `aw` below is 6 x 6.)
        if h.seen[slot] != m {
            return false;
        }
        let js = h.jac.as_slice();
        for (r, &i) in self.coupling.iter().enumerate() {
            self.aw[r * 6..r * 6 + 6].copy_from_slice(&js[6 * i..6 * i + 6]);
        }
        let aw = &self.aw[..36];
        if !legs.factor_link(hi, aw, js, tau) {
            return false;
        }
        // σ² as in the block factor's path: refreshed on the same ticks from trial copies of the
        // eigenvector estimates (kept only if this path takes the tick), the pivots of S (those
        // of the full factor's link block) checked at every tick.
        let switched = h.slot != slot;
        let refresh = switched || self.stats.ticks % DIAGNOSTICS_EVERY as u64 == 0;
        let iters = if switched { SWITCH_ITERATIONS } else { WARM_ITERATIONS };
        let vs = slot * mm..slot * mm + m;
        let (mut lmin, mut lmax) = (h.lmin, h.lmax);
        let (vmax, vmin) = self.vtmp.split_at_mut(mm);
        let (vmax, vmin) = (&mut vmax[..m], &mut vmin[..m]);
        if refresh {
            vmax.copy_from_slice(&h.v_max[vs.clone()]);
            vmin.copy_from_slice(&h.v_min[vs.clone()]);
            let legs = &*legs;
            lmax = power_iteration(|x, y| legs.mul(hi, c, aw, js, x, y), vmax, &mut self.y[..m], iters);
            lmin = inverse_iteration(|y| legs.solve_g(c, aw, y), vmin, &mut self.y[..m], iters);
        }
        let pivot_min = legs.pivot_min();
        let tol2 = self.tol * self.tol;
        if lmin.min(pivot_min) < tol2 * lmax || legs.floor < 100.0 * tol2 * lmax {
            return false;
        }
        let h = &mut self.hyps[hi];
        h.slot = slot;
        if refresh {
            h.lmax = lmax;
            h.lmin = lmin;
            h.v_max[vs.clone()].copy_from_slice(vmax);
            h.v_min[vs].copy_from_slice(vmin);
        }
        legs.solve(c, &mut self.x[..m]);
        self.b[..f].copy_from_slice(&legs.bf[..f]);
        self.b[f..m].copy_from_slice(&legs.bw);
        self.stats.eliminated += 1;
        self.write_estimate(hi, c, lmin.min(pivot_min), lmax, m, false);
        true
    }

    /// One hypothesis (`f` = 3 x feet in contact, `nr` coupling rows).
    #[inline(always)]
    fn solve(&mut self, hi: usize, tau: &[f64], f: usize, nr: usize) {
        let c = f / 3;
        let m = f + 6;
        // The hypothesis's columns of A (its 6 Jacobian rows, read from the Jacobian's columns):
        // G_ww and b_w over its supporting rows, A_w,R over the coupling rows.
        let hj = &self.hyps[hi].jac;
        // Accumulated in locals (registers), stored once.
        let (mut gww, mut bw) = ([0.0; 36], [0.0; 6]);
        let js = hj.as_slice();
        for &i in &self.hyps[hi].support {
            let Some(Ok(col)) = js.get(6 * i..6 * i + 6).map(<&[f64; 6]>::try_from) else {
                continue;
            };
            let ti = tau[i];
            for h in 0..6 {
                let y = col[h];
                bw[h] += y * ti;
                for k in h..6 {
                    gww[h * 6 + k] += y * col[k];
                }
            }
        }
        for h in 0..6 {
            for k in 0..h {
                gww[h * 6 + k] = gww[k * 6 + h];
            }
        }
        self.gww = gww;
        self.b[f..m].copy_from_slice(&bw);
        for (r, &i) in self.coupling.iter().enumerate() {
            self.aw[r * 6..r * 6 + 6].copy_from_slice(&js[6 * i..6 * i + 6]);
        }
        // Block Cholesky: the factor of G is that of G_ff continued by that of the Schur
        // complement S = G_ww - A_w,Rᵀ P A_w,R (its pivots are theirs).
        let mut schur_ok = false;
        if self.feet_ok {
            // S = G_ww - Σ_r A_w,R[r]ᵀ (P A_w,R)[r], row r of P A_w,R formed in a local.
            let aw = &self.aw[..nr * 6];
            let mut ls = gww;
            for r in 0..nr {
                let mut qr = [0.0; 6];
                for (s, &prs) in self.p[r * nr..(r + 1) * nr].iter().enumerate() {
                    for (x, y) in qr.iter_mut().zip(&aw[s * 6..s * 6 + 6]) {
                        *x += prs * y;
                    }
                }
                for (h, &a) in aw[r * 6..r * 6 + 6].iter().enumerate() {
                    for (s, q) in ls[h * 6..h * 6 + 6].iter_mut().zip(&qr) {
                        *s -= a * q;
                    }
                }
            }
            self.ls = ls;
            schur_ok = cholesky(&mut self.ls, 6);
        }
        // σ² are refreshed every DIAGNOSTICS_EVERY ticks and whenever the contact set changes
        // (warm-started from the estimates of the last tick with the same set); the first time a
        // set is seen they come exact from the eigenvalues of G. Between refreshes the factor's
        // pivots still flag a collapse at every tick.
        let (slot, mm) = (self.slot, self.m_max);
        let h = &mut self.hyps[hi];
        let cold = h.seen[slot] != m;
        let switched = h.slot != slot;
        // All hypotheses on the same ticks: three ticks in four carry no diagnostics work (the
        // median tick stays short; spreading them would lengthen every other tick instead).
        let periodic = self.stats.ticks % DIAGNOSTICS_EVERY as u64 == 0;
        let refresh = cold || switched || periodic;
        let iters = if switched { SWITCH_ITERATIONS } else { WARM_ITERATIONS };
        h.seen[slot] = m;
        h.slot = slot;
        let lambda2 = self.damping * self.damping;
        let assembled = cold || !schur_ok || lambda2 > 0.0;
        if assembled {
            self.assemble_g(f);
        }
        let vs = slot * mm..slot * mm + m;
        let blocks = schur_ok.then_some(Blocks {
            f,
            nr,
            gff: &self.gff[..f * f],
            gww: &self.gww,
            lff: &self.lff[..f * f],
            afr: &self.afr[..nr * f],
            w: &self.w[..f * nr],
            aw: &self.aw[..nr * 6],
            ls: &self.ls,
        });
        let h = &mut self.hyps[hi];
        if cold {
            // σ exact from G's extreme eigenvalues, with the two eigenvectors the refreshes start
            // from.
            self.l[..m * m].copy_from_slice(&self.g[..m * m]);
            let (lo, hi) = sym_extremes(
                &mut self.l[..m * m],
                m,
                &mut self.work,
                &mut h.v_min[vs.clone()],
                &mut h.v_max[vs.clone()],
            );
            h.lmin = lo.max(0.0);
            h.lmax = hi.max(0.0);
        } else if refresh {
            let v = &mut h.v_max[vs.clone()];
            h.lmax = match &blocks {
                // G v by blocks, without forming G.
                Some(bl) if !assembled => {
                    let s = &mut self.y2;
                    power_iteration(|x, y| bl.mul(x, y, s), v, &mut self.y[..m], iters)
                }
                _ => {
                    let g = &self.g[..m * m];
                    power_iteration(|x, y| dense_mul(g, m, x, y), v, &mut self.y[..m], iters)
                }
            };
        }
        let lmax = h.lmax;
        let mut deficient = true;
        let mut lmin = 0.0;
        if let Some(blocks) = &blocks {
            if refresh && !cold {
                let s = &mut self.y2;
                h.lmin = inverse_iteration(|y| blocks.solve(y, s), &mut h.v_min[vs], &mut self.y[..m], iters);
            }
            // Every pivot U_ii² (a Schur complement's diagonal) bounds λ_min from above.
            let pivot_min = (0..f)
                .map(|i| self.lff[i * f + i])
                .chain((0..6).map(|i| self.ls[i * 6 + i]))
                .map(|r| 1.0 / (r * r))
                .fold(f64::INFINITY, f64::min);
            lmin = h.lmin.min(pivot_min);
            deficient = lmin < (self.tol * self.tol) * lmax;
            if !deficient && lambda2 == 0.0 {
                // x_f' = G_ff⁻¹ b_f is y_f, and A_f,R y_f is u: only the link's part remains.
                self.x[..f].copy_from_slice(&self.yf[..f]);
                self.x[f..m].copy_from_slice(&self.b[f..m]);
                self.y2[..nr].copy_from_slice(&self.u[..nr]);
                blocks.finish(&mut self.x[..m], &mut self.y2);
            }
        }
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
        }
        if deficient {
            // The truncated pseudo-inverse: the exact rank, σ_min and the solution from the
            // eigenvalues of G below the cut and their subspace (`linalg::sym_low_space`), or
            // from the whole eigen-decomposition when that declines.
            if !assembled {
                self.assemble_g(f);
            }
            let rel_cut = self.tol * self.tol;
            self.l[..m * m].copy_from_slice(&self.g[..m * m]);
            let found = sym_low_space(&mut self.l[..m * m], m, rel_cut, &mut self.work, &mut self.evec, &mut self.eval);
            let mut solved = false;
            if let Truncation::Low { lo, hi, k } = found {
                lmin = lo.max(0.0);
                rank = m - k;
                solved = lambda2 > 0.0 || {
                    self.x[..m].copy_from_slice(&self.b[..m]);
                    deflated_solve(&self.g[..m * m], m, hi, &self.evec[..k * m], &mut self.l, &mut self.x)
                };
            }
            if !solved {
                if found != Truncation::Whole {
                    self.l[..m * m].copy_from_slice(&self.g[..m * m]);
                    sym_eigen(&mut self.l[..m * m], m, &mut self.evec[..m * m], &mut self.eval[..m]);
                }
                let emax = self.eval[..m].iter().cloned().fold(0.0, f64::max);
                lmin = self.eval[..m].iter().cloned().fold(f64::INFINITY, f64::min).max(0.0);
                let cut = rel_cut * emax;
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
            }
            self.stats.rank_deficient += 1;
        }
        self.write_estimate(hi, c, lmin, lmax, rank, deficient);
    }

    /// Output `hi` from the solution in `self.x` (feet in contact, then the link's wrench) with
    /// `b = Aᵀ τ̂` in `self.b`, for `c` feet in contact.
    #[inline(always)]
    fn write_estimate(&mut self, hi: usize, c: usize, lmin: f64, lmax: f64, rank: usize, deficient: bool) {
        let m = 3 * c + 6;
        let est = &mut self.out[hi];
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
            // For the least-squares x̂, A x̂ is the projection of τ̂: ‖τ̂ - A x̂‖² = ‖τ̂‖² - bᵀx̂.
            residual: (self.tau2 - dot(&self.b[..m], &self.x[..m])).max(0.0),
        };
    }
}

/// The block Cholesky factor of `G = [G_ff G_fw; G_fwᵀ G_ww]` with `G_fw = A_f,Rᵀ A_w,R`: the
/// factor of `G_ff` (f x f), `A_f,R` (rows `coupling` of `at`, first f columns),
/// `W = G_ff⁻¹ A_f,Rᵀ`, `A_w,R` and the factor of the Schur complement `S`.
struct Blocks<'a> {
    f: usize,
    nr: usize,
    gff: &'a [f64],
    gww: &'a [f64; 36],
    lff: &'a [f64],
    afr: &'a [f64],
    w: &'a [f64],
    aw: &'a [f64],
    ls: &'a [f64; 36],
}

impl Blocks<'_> {
    /// `y = G x` without forming G (`s` scratch of r): `y_f = G_ff x_f + A_f,Rᵀ (A_w,R x_w)`,
    /// `y_w = A_w,Rᵀ (A_f,R x_f) + G_ww x_w`.
    #[inline(always)]
    fn mul(&self, x: &[f64], y: &mut [f64], s: &mut [f64]) {
        let (f, nr) = (self.f, self.nr);
        let (xf, xw) = x.split_at(f);
        let (yf, yw) = y.split_at_mut(f);
        dense_mul(self.gff, f, xf, yf);
        dense_mul(self.gww, 6, xw, yw);
        for (r, sr) in s[..nr].iter_mut().enumerate() {
            *sr = dot(&self.aw[r * 6..r * 6 + 6], xw);
        }
        for (p, yp) in yf.iter_mut().enumerate() {
            *yp += (0..nr).map(|r| self.afr[r * f + p] * s[r]).sum::<f64>();
        }
        for (r, sr) in s[..nr].iter_mut().enumerate() {
            *sr = dot(&self.afr[r * f..(r + 1) * f], xf);
        }
        for (k, yk) in yw.iter_mut().enumerate() {
            *yk += (0..nr).map(|r| self.aw[r * 6 + k] * s[r]).sum::<f64>();
        }
    }

    /// Solves `G x = r` in place (`x` = r on entry, length f + 6; `s` scratch of r + 6):
    /// `x_f' = G_ff⁻¹ r_f`, `x_w = S⁻¹ (r_w - G_fwᵀ x_f')`, `x_f = x_f' - G_ff⁻¹ G_fw x_w`.
    #[inline(always)]
    fn solve(&self, x: &mut [f64], s: &mut [f64]) {
        let f = self.f;
        chol_solve(self.lff, f, &mut x[..f]);
        for (r, sr) in s[..self.nr].iter_mut().enumerate() {
            *sr = dot(&self.afr[r * f..(r + 1) * f], &x[..f]);
        }
        self.finish(x, s);
    }

    /// The rest of [`Blocks::solve`] once `x_f'` is in `x[..f]` and `A_f,R x_f'` in `s[..r]`.
    #[inline(always)]
    fn finish(&self, x: &mut [f64], s: &mut [f64]) {
        let (f, nr) = (self.f, self.nr);
        let (xf, xw) = x.split_at_mut(f);
        let xw = &mut xw[..6];
        for (r, &sr) in s[..nr].iter().enumerate() {
            for (x, a) in xw.iter_mut().zip(&self.aw[r * 6..r * 6 + 6]) {
                *x -= a * sr;
            }
        }
        chol_solve(self.ls, 6, xw);
        // t = A_w,R x_w; x_f -= W t.
        for (r, sr) in s[..nr].iter_mut().enumerate() {
            *sr = dot(&self.aw[r * 6..r * 6 + 6], xw);
        }
        for (p, xp) in xf.iter_mut().enumerate() {
            *xp -= dot(&self.w[p * nr..(p + 1) * nr], &s[..nr]);
        }
    }
}

/// Ticks between refreshes of σ_min, σ_max (power and inverse iteration).
const DIAGNOSTICS_EVERY: usize = 4;

/// Contact sets are remembered one by one (2^feet slots) up to this many feet.
const MAX_SLOT_FEET: usize = 8;

/// Power/inverse iterations when the contact set changes back to one seen before.
const SWITCH_ITERATIONS: usize = 6;

/// Power/inverse iterations per refresh once warm (σ estimates track a moving robot: the test
/// `singular_values_track_a_moving_robot` measures a worst relative error of 9e-5 for σ_min and
/// 6e-4 for σ_max with one iteration, 7e-5 and 6e-4 with two: the staleness between refreshes
/// dominates; one iteration takes a tenth off the stage's time).
const WARM_ITERATIONS: usize = 1;

/// `y = G x` for the row-major m x m `g`.
#[inline(always)]
fn dense_mul(g: &[f64], m: usize, x: &[f64], y: &mut [f64]) {
    for (i, yi) in y.iter_mut().enumerate().take(m) {
        *yi = dot(&g[i * m..(i + 1) * m], x);
    }
}

/// Largest eigenvalue of the symmetric G (`mv(x, y)`: y = G x) by power iteration from `v` (updated).
#[inline(always)]
fn power_iteration(mut mv: impl FnMut(&[f64], &mut [f64]), v: &mut [f64], y: &mut [f64], iters: usize) -> f64 {
    normalize(v);
    let mut lam = 0.0;
    for _ in 0..iters {
        mv(v, y);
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

/// Smallest eigenvalue of G (`solve(y)`: y ← G⁻¹ y) by inverse iteration from `v` (updated).
#[inline(always)]
fn inverse_iteration(mut solve: impl FnMut(&mut [f64]), v: &mut [f64], y: &mut [f64], iters: usize) -> f64 {
    normalize(v);
    let mut lam = f64::INFINITY;
    for _ in 0..iters {
        y.copy_from_slice(v);
        solve(y);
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
