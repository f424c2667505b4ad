//! Momentum-based Kalman observer (MBKO), Paper 1 Eq. (6), (7) and Appendix B-2-5.
//!
//! State `x = [p; τ_ext]` (2N), `ẋ = A x + B u + w` with `A = [[0, I], [0, A_τ]]`, `B = [I; 0]`,
//! `u = Sᵀτ_m + τ_ft - n`, output `y = p = C x + v_p`, `C = [I, 0]`.
//! - Discretisation (once, at construction): `[A_d B_d; 0 I] = exp([A B; 0 0] T_s)` (Eq. (B-20)),
//!   and Van Loan's method for `Q_d` (Eq. (B-23)): `exp([[A, Q], [0, -Aᵀ]] T_s) = [[M11, M12], [0, M22]]`,
//!   `Q_d = M12 M11ᵀ` — the *matrix* product (the author's MATLAB multiplies element-wise, which is
//!   wrong). Both use the dense matrix exponential; the results are checked to have the block
//!   structure that `A` implies (diagonal blocks), which the per-tick code then exploits.
//! - Per tick: `R = M Q_q̇ Mᵀ` (Eq. (D-5)), `R_d = R / T_s` (Eq. (B-22)); prediction (B-24), (B-25)
//!   in O(N²) using the diagonal blocks of `A_d`; gain (B-26) by a Cholesky solve; correction
//!   (B-27); Joseph-form covariance update (B-28) written out in N x N blocks; output (B-29).
//!   The input over a tick is trapezoidal by default (see [`MbkoConfig::trapezoidal_input`]).
//!   The covariance is re-symmetrised every tick.
//! - Across lost ticks that the pipeline bridges (inputs interpolated), the state is predicted
//!   and corrected with the last measured tick's gain, in O(N²) ([`Mbko`]'s `step_bridged`).
//! - Start: `P(0) = I` (thesis); `x(0) = [p(0); 0]` (the thesis takes `x(0) = 0`, which gives a
//!   start-up transient for a moving robot).

use super::{EstimatorInput, EstimatorStats, TorqueEstimator};
use crate::error::{ConfigError, check_len, check_ts};
use crate::linalg::{chol_forward_rows_k, chol_solve_rows_k, cholesky_k};
use crate::simd::{Kernel, madd};
use nalgebra::{DMatrix, DVector};

/// Configuration of [`Mbko`] (Table D-6).
#[derive(Clone, Debug, PartialEq)]
pub struct MbkoConfig {
    /// Sampling time T_s (s).
    pub ts: f64,
    /// Diagonal of `A_τ` (1/s, <= 0; 0 by default).
    pub a_tau: Vec<f64>,
    /// Diagonal of `Q_p` (process noise of the momentum dynamics).
    pub q_p: Vec<f64>,
    /// Diagonal of `Q_τ` (process noise of the external torques).
    pub q_tau: Vec<f64>,
    /// Diagonal of `Q_q̇` (variances of the measured velocities, (rad/s)² or (m/s)²).
    pub q_qdot: Vec<f64>,
    /// Input over a tick: `false` holds `u(k-1)` as Eq. (B-24) (zero-order hold: an O(T_s)
    /// error on a moving robot); `true` (default) uses `(u(k-1) + u(k)) / 2`, the trapezoidal
    /// rule of the other observers (O(T_s²)).
    pub trapezoidal_input: bool,
    /// Form of the covariance update, Eq. (B-28).
    pub covariance_update: CovarianceUpdate,
}

/// How the corrected covariance of Eq. (B-28) is formed. Both equal
/// `P⁺ = P - Bᵀ S⁻¹ B` (`B = C P = [P11 P12]`, `S = P11 + R_d`) in exact arithmetic when `K`
/// is the gain of Eq. (B-26): expanding the Joseph form with `K = Bᵀ S⁻¹` gives
/// `P - K B - Bᵀ Kᵀ + K S Kᵀ = P - Bᵀ S⁻¹ B`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CovarianceUpdate {
    /// `P⁺ = (I - K C) P (I - K C)ᵀ + K R_d Kᵀ` as written in Eq. (B-28): six N x N products
    /// per tick. The default (the thesis's form).
    #[default]
    Joseph,
    /// `P⁺ = P - Zᵀ Z` with `Z = U⁻ᵀ B` and `S = Uᵀ U` (Cholesky): the symmetric downdate,
    /// formed without `K` (so, like the Joseph form, free of first-order errors in the gain;
    /// symmetric by construction); half a triangular solve fewer and two products instead of
    /// six. The correction of the state is `K e = Zᵀ (U⁻ᵀ e)`. About 60 % of the time of
    /// [`CovarianceUpdate::Joseph`].
    Downdate,
}

/// The momentum-based Kalman observer.
#[derive(Clone, Debug)]
pub struct Mbko {
    n: usize,
    trapezoidal: bool,
    update: CovarianceUpdate,
    ts: f64,
    d12: DVector<f64>,
    d22: DVector<f64>,
    bd: DVector<f64>,
    q_pp: DVector<f64>,
    q_pt: DVector<f64>,
    q_tt: DVector<f64>,
    q_qdot: DVector<f64>,
    xp: DVector<f64>,
    xt: DVector<f64>,
    u_prev: DVector<f64>,
    innov: DVector<f64>,
    p11: DMatrix<f64>,
    p12: DMatrix<f64>,
    p21: DMatrix<f64>,
    p22: DMatrix<f64>,
    r: DMatrix<f64>,
    mq: DMatrix<f64>,
    chol: DMatrix<f64>,
    /// K (2N x N, column-major): the rows of Kᵀ, solved together.
    kc: DMatrix<f64>,
    x11: DMatrix<f64>,
    x21: DMatrix<f64>,
    x22: DMatrix<f64>,
    kr: DMatrix<f64>,
    started: bool,
    /// `kc` and `chol` hold the gain of the last measured tick ([`TorqueEstimator::step_bridged`]).
    gain_ready: bool,
    stats: EstimatorStats,
    /// AVX-512 or AVX2 for the dense kernels, whichever times faster on the first ticks (the
    /// two give the same bits).
    chooser: crate::simd::LevelChooser,
}

fn check_diag(what: &str, v: &[f64], n: usize, allow_neg: bool) -> Result<(), ConfigError> {
    check_len(what, v, n)?;
    for (i, &x) in v.iter().enumerate() {
        if !x.is_finite() || (!allow_neg && x < 0.0) || (allow_neg && x > 0.0) {
            return Err(ConfigError::Covariance {
                what: format!("{what}[{i}]"),
                problem: if allow_neg {
                    format!("{x} must be finite and <= 0 (a stable or integrating disturbance model)")
                } else {
                    format!("{x} must be finite and >= 0 (a covariance diagonal)")
                },
            });
        }
    }
    Ok(())
}

impl Mbko {
    /// Validates `cfg` and discretises the model for `nv` velocity entries.
    pub fn new(cfg: &MbkoConfig, nv: usize) -> Result<Self, ConfigError> {
        check_ts(cfg.ts)?;
        check_diag("MBKO A_τ", &cfg.a_tau, nv, true)?;
        check_diag("MBKO Q_p", &cfg.q_p, nv, false)?;
        check_diag("MBKO Q_τ", &cfg.q_tau, nv, false)?;
        check_diag("MBKO Q_q̇", &cfg.q_qdot, nv, false)?;
        let n = nv;
        let ts = cfg.ts;
        // Eq. (B-20): exp([[A, B], [0, 0]] T_s), A = [[0, I], [0, A_τ]], B = [I; 0].
        let mut h = DMatrix::zeros(3 * n, 3 * n);
        for i in 0..n {
            h[(i, n + i)] = 1.0;
            h[(n + i, n + i)] = cfg.a_tau[i];
            h[(i, 2 * n + i)] = 1.0;
        }
        let e = (h * ts).exp();
        let mut d12 = DVector::zeros(n);
        let mut d22 = DVector::zeros(n);
        let mut bd = DVector::zeros(n);
        for i in 0..n {
            d12[i] = e[(i, n + i)];
            d22[i] = e[(n + i, n + i)];
            bd[i] = e[(i, 2 * n + i)];
        }
        // Eq. (B-23): Van Loan with Q = diag(Q_p, Q_τ).
        let mut vl = DMatrix::zeros(4 * n, 4 * n);
        for i in 0..n {
            vl[(i, n + i)] = 1.0;
            vl[(n + i, n + i)] = cfg.a_tau[i];
            vl[(i, 2 * n + i)] = cfg.q_p[i];
            vl[(n + i, 3 * n + i)] = cfg.q_tau[i];
            // -Aᵀ
            vl[(3 * n + i, 2 * n + i)] = -1.0;
            vl[(3 * n + i, 3 * n + i)] = -cfg.a_tau[i];
        }
        let ev = (vl * ts).exp();
        let m11 = ev.view((0, 0), (2 * n, 2 * n)).into_owned();
        let m12 = ev.view((0, 2 * n), (2 * n, 2 * n)).into_owned();
        let qd = &m12 * m11.transpose(); // matrix product (Eq. (B-23c))
        let mut q_pp = DVector::zeros(n);
        let mut q_pt = DVector::zeros(n);
        let mut q_tt = DVector::zeros(n);
        for i in 0..n {
            q_pp[i] = qd[(i, i)];
            q_pt[i] = qd[(i, n + i)];
            q_tt[i] = qd[(n + i, n + i)];
        }
        // The per-tick code relies on the block-diagonal structure: check it.
        let scale = qd.abs().max().max(1e-300);
        for a in 0..2 * n {
            for b in 0..2 * n {
                let same = a % n == b % n;
                if !same && qd[(a, b)].abs() > 1e-12 * scale {
                    return Err(ConfigError::Covariance {
                        what: "MBKO Q_d".into(),
                        problem: format!("unexpected coupling Q_d[{a},{b}] = {}", qd[(a, b)]),
                    });
                }
            }
        }
        Ok(Mbko {
            n,
            trapezoidal: cfg.trapezoidal_input,
            update: cfg.covariance_update,
            ts,
            d12,
            d22,
            bd,
            q_pp,
            q_pt,
            q_tt,
            q_qdot: DVector::from_column_slice(&cfg.q_qdot),
            xp: DVector::zeros(n),
            xt: DVector::zeros(n),
            u_prev: DVector::zeros(n),
            innov: DVector::zeros(n),
            p11: DMatrix::identity(n, n),
            p12: DMatrix::zeros(n, n),
            p21: DMatrix::zeros(n, n),
            p22: DMatrix::identity(n, n),
            r: DMatrix::zeros(n, n),
            mq: DMatrix::zeros(n, n),
            chol: DMatrix::zeros(n, n),
            kc: DMatrix::zeros(2 * n, n),
            x11: DMatrix::zeros(n, n),
            x21: DMatrix::zeros(n, n),
            x22: DMatrix::zeros(n, n),
            kr: DMatrix::zeros(n, n),
            started: false,
            gain_ready: false,
            stats: EstimatorStats::default(),
            chooser: crate::simd::LevelChooser::default(),
        })
    }

    /// The instruction set of the dense kernels: the one the [`crate::simd::LevelChooser`]
    /// kept (AVX-512 or AVX2, after the first 32 ticks), else the widest the CPU has.
    pub fn kernel_level(&self) -> crate::simd::SimdLevel {
        self.chooser.chosen().unwrap_or_else(crate::simd::level)
    }

    /// The covariance blocks `(P11, P12, P22)` (N x N each).
    pub fn covariance(&self) -> (&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>) {
        (&self.p11, &self.p12, &self.p22)
    }

    /// The diagonals of `Q_d` (p-p, p-τ, τ-τ blocks) from Van Loan's method.
    pub fn discrete_process_noise(&self) -> (&DVector<f64>, &DVector<f64>, &DVector<f64>) {
        (&self.q_pp, &self.q_pt, &self.q_tt)
    }

    /// Gain (B-26), correction (B-27) and covariance update (B-28) given this tick's `M`
    /// (column-major n x n) and momentum `p`; false (state untouched) when `P11 + R_d` is not
    /// positive definite.
    #[inline(always)]
    fn correct<const FMA: bool, const WIDE: bool>(&mut self, m: &[f64], p: &[f64]) -> bool {
        let n = self.n;
        // R_d = M Q_q̇ Mᵀ / T_s (Eq. (D-5), (B-22)); M is symmetric.
        for ((mqc, mc), q) in self.mq.as_mut_slice().chunks_exact_mut(n).zip(m.chunks_exact(n)).zip(self.q_qdot.iter())
        {
            let s = q / self.ts;
            for (x, m) in mqc.iter_mut().zip(mc) {
                *x = m * s;
            }
        }
        // S = P11 + R_d = Uᵀ U (Eq. (B-26)); its factorisation reads the lower triangle only.
        // The Joseph form needs R_d whole; the downdate adds the product to P11 directly (the
        // same rounding: the product is summed, then added once).
        let (mq, chol) = ((self.mq.as_slice(), n, 0), self.chol.as_mut_slice());
        chol.copy_from_slice(self.p11.as_slice());
        if self.update == CovarianceUpdate::Joseph {
            let r = self.r.as_mut_slice();
            gemm_lower::<FMA, WIDE>(r, Addend::Zero, 1.0, mq, (m, n, 0), n);
            mirror_lower(r, n);
            for (c, r) in chol.iter_mut().zip(r.iter()) {
                *c += r;
            }
        } else {
            gemm_lower::<FMA, WIDE>(chol, Addend::Itself, 1.0, mq, (m, n, 0), n);
        }
        // S is symmetric, so its column-major buffer reads as row-major for the factorisation.
        // B = C P = [P11 P12] (N x 2N) in `kc`, row by row (contiguous rows of length 2N, for
        // the vectorised axpys of the triangular solves): row i of B is [P11[:, i]; P21[:, i]]
        // (P11 symmetric, P12 = P21ᵀ).
        {
            let (p11, p21, kc) = (self.p11.as_slice(), self.p21.as_slice(), self.kc.as_mut_slice());
            for i in 0..n {
                kc[2 * n * i..2 * n * i + n].copy_from_slice(&p11[i * n..(i + 1) * n]);
                kc[2 * n * i + n..2 * n * (i + 1)].copy_from_slice(&p21[i * n..(i + 1) * n]);
            }
        }
        if !cholesky_k::<FMA>(self.chol.as_mut_slice(), n) {
            return false;
        }
        self.innovation(p);
        match self.update {
            CovarianceUpdate::Joseph => self.joseph::<FMA, WIDE>(),
            CovarianceUpdate::Downdate => self.downdate::<FMA, WIDE>(),
        }
        true
    }

    /// [`CovarianceUpdate::Downdate`]: `Z = U⁻ᵀ B`, `x += Zᵀ (U⁻ᵀ e)` (Eq. (B-27)),
    /// `P⁺ = P - Zᵀ Z` (Eq. (B-28) with the gain of Eq. (B-26)), by N x N blocks
    /// `P11 -= Z1ᵀ Z1`, `P21 -= Z2ᵀ Z1`, `P22 -= Z2ᵀ Z2` for `Z = [Z1 Z2]`.
    #[inline(always)]
    fn downdate<const FMA: bool, const WIDE: bool>(&mut self) {
        let n = self.n;
        let u = self.chol.as_slice();
        chol_forward_rows_k::<FMA>(u, n, self.kc.as_mut_slice(), 2 * n);
        // Correction (Eq. (B-27)): x += Zᵀ w with w = U⁻ᵀ e. The products read Z in place: row
        // k of the row-major Z is column k of Z1ᵀ (entries 0..N) and of Z2ᵀ (N..2N).
        self.apply_gain::<FMA>();
        let (z1, z2) = halves(self.kc.as_slice(), n);
        gemm_lower::<FMA, WIDE>(self.p11.as_mut_slice(), Addend::Itself, -1.0, z1, z1, n);
        gemm::<FMA, WIDE>(self.p21.as_mut_slice(), Addend::Itself, -1.0, z2, z1, n);
        gemm_lower::<FMA, WIDE>(self.p22.as_mut_slice(), Addend::Itself, -1.0, z2, z2, n);
        self.p12.tr_copy_from(&self.p21);
        mirror_lower(self.p11.as_mut_slice(), n);
        mirror_lower(self.p22.as_mut_slice(), n);
    }

    /// [`CovarianceUpdate::Joseph`]: `Kᵀ = S⁻¹ B` (Eq. (B-26)), `x += K e` (Eq. (B-27)), and
    /// the Joseph form of Eq. (B-28) written out in N x N blocks.
    #[inline(always)]
    fn joseph<const FMA: bool, const WIDE: bool>(&mut self) {
        let n = self.n;
        // Kᵀ = S⁻¹ B is solved for all 2N right-hand sides at once, row by row; row i of Kᵀ
        // is column i of K.
        chol_solve_rows_k::<FMA>(self.chol.as_slice(), n, self.kc.as_mut_slice(), 2 * n);
        // Correction x += K e (Eq. (B-27)). The products read Kᵀ in place: row k of the
        // row-major Kᵀ is column k of K1ᵀ (entries 0..N) and of K2ᵀ (N..2N), that is row k of K1
        // and of K2 — the operands `k1 = (kc, 2N, 0)`, `k2 = (kc, 2N, N)` below ([`halves`]), as
        // left factors (column k of K_i) or as the right factors' transposes.
        self.correct_state();
        let (k1, k2) = halves(self.kc.as_slice(), n);
        // Joseph form (Eq. (B-28)) with I - K C = [[I - K1, 0], [-K2, I]].
        let (p11, p21, p22) = (self.p11.as_slice(), self.p21.as_slice(), self.p22.as_slice());
        let (x11, x21, x22, kr) =
            (self.x11.as_mut_slice(), self.x21.as_mut_slice(), self.x22.as_mut_slice(), self.kr.as_mut_slice());
        let r = self.r.as_slice();
        gemm::<FMA, WIDE>(x11, Addend::Of(p11), -1.0, k1, (p11, n, 0), n); // X11 = P11 - K1 P11 (P11ᵀ = P11)
        gemm::<FMA, WIDE>(x21, Addend::Of(p21), -1.0, k2, (p11, n, 0), n); // X21 = P21 - K2 P11
        // X22 = P22 - K2 P12 (P12ᵀ = P21), lower triangle
        gemm_lower::<FMA, WIDE>(x22, Addend::Of(p22), -1.0, k2, (p21, n, 0), n);
        // With W1 = X11 - K1 R and W2 = X21 - K2 R (the same algebra, grouped: 6 products
        // instead of 9 for the second half of the Joseph form):
        // P11 = X11 (I - K1)ᵀ + K1 R K1ᵀ = X11 - W1 K1ᵀ
        // P21 = X21 (I - K1)ᵀ + K2 R K1ᵀ = X21 - W2 K1ᵀ
        // P22 = X22 - X21 K2ᵀ + K2 R K2ᵀ = X22 - W2 K2ᵀ
        // The new blocks are formed in the X buffers, which then swap places with P.
        gemm::<FMA, WIDE>(kr, Addend::Of(x11), -1.0, k1, (r, n, 0), n); // W1 (Rᵀ = R)
        // P11, symmetric: the lower triangle, mirrored below
        gemm_lower::<FMA, WIDE>(x11, Addend::Itself, -1.0, (kr, n, 0), k1, n);
        gemm::<FMA, WIDE>(kr, Addend::Of(x21), -1.0, k2, (r, n, 0), n); // W2
        gemm::<FMA, WIDE>(x21, Addend::Itself, -1.0, (kr, n, 0), k1, n); // P21
        gemm_lower::<FMA, WIDE>(x22, Addend::Itself, -1.0, (kr, n, 0), k2, n); // P22
        std::mem::swap(&mut self.p11, &mut self.x11);
        std::mem::swap(&mut self.p21, &mut self.x21);
        std::mem::swap(&mut self.p22, &mut self.x22);
        self.p12.tr_copy_from(&self.p21);
        mirror_lower(self.p11.as_mut_slice(), n);
        mirror_lower(self.p22.as_mut_slice(), n);
    }

    /// The innovation `e = p - x_p` (Eq. (B-27); the measurement is the momentum) in `innov`.
    #[inline(always)]
    fn innovation(&mut self, p: &[f64]) {
        for ((e, pi), xi) in self.innov.iter_mut().zip(p).zip(self.xp.iter()) {
            *e = pi - xi;
        }
    }

    /// The correction `x += K e` (Eq. (B-27)) with the gain in `kc` and `e` in `innov` (which it
    /// overwrites): `Kᵀ` for the Joseph form; for the downdate `Z`, with `U` in `chol`, as
    /// `K e = Zᵀ (U⁻ᵀ e)`.
    #[inline(always)]
    fn apply_gain<const FMA: bool>(&mut self) {
        if self.update == CovarianceUpdate::Downdate {
            chol_forward_rows_k::<FMA>(self.chol.as_slice(), self.n, self.innov.as_mut_slice(), 1);
        }
        self.correct_state();
    }

    /// `u(k) = Sᵀτ_m + τ_ft - n` of this tick, kept for the next tick's input (Eq. (B-24)).
    #[inline(always)]
    fn hold_input(&mut self, tau: &[f64], nn: &[f64]) {
        for ((u, t), n) in self.u_prev.iter_mut().zip(tau).zip(nn) {
            *u = t - n;
        }
    }

    /// `x += Mᵀ innov` for the N x 2N row-major `M` in `kc`: `K e` for the Joseph form
    /// (`M = Kᵀ`), `Zᵀ (U⁻ᵀ e)` for the downdate (Eq. (B-27)); a sum of `kc`'s rows.
    #[inline(always)]
    fn correct_state(&mut self) {
        let n = self.n;
        let (xp, xt) = (self.xp.as_mut_slice(), self.xt.as_mut_slice());
        for (row, &e) in self.kc.as_slice().chunks_exact(2 * n).zip(self.innov.iter()) {
            let (m1, m2) = row.split_at(n);
            for (x, m) in xp.iter_mut().zip(m1) {
                *x += m * e;
            }
            for (x, m) in xt.iter_mut().zip(m2) {
                *x += m * e;
            }
        }
    }

    /// The state's time update (Eq. (B-24)): `x = A_d x + B_d u`, `A_d = [[I, D12], [0, D22]]`.
    #[inline(always)]
    fn predict_state(&mut self, tau: &[f64], nn: &[f64]) {
        for i in 0..self.n {
            let u = if self.trapezoidal { 0.5 * (self.u_prev[i] + tau[i] - nn[i]) } else { self.u_prev[i] };
            self.xp[i] += self.d12[i] * self.xt[i] + self.bd[i] * u;
            self.xt[i] *= self.d22[i];
        }
    }

    /// The time update (Eq. (B-24), (B-25)): `x = A_d x + B_d u`, `P = A_d P A_dᵀ + Q_d` with
    /// `A_d = [[I, D12], [0, D22]]`, D diagonal — by N x N blocks, P21 formed as P12ᵀ entry by
    /// entry (the same operations on the same values: P21 = P12ᵀ and P22 = P22ᵀ exactly).
    #[inline(always)]
    fn predict(&mut self, tau: &[f64], nn: &[f64]) {
        let n = self.n;
        self.predict_state(tau, nn);
        let (d12, d22) = (self.d12.as_slice(), self.d22.as_slice());
        let (p11, p12, p21, p22) =
            (self.p11.as_mut_slice(), self.p12.as_mut_slice(), self.p21.as_mut_slice(), self.p22.as_mut_slice());
        for b in 0..n {
            let (d12b, d22b) = (d12[b], d22[b]);
            let col = b * n..(b + 1) * n;
            let (Some(c11), Some(c12), Some(c21), Some(c22)) =
                (p11.get_mut(col.clone()), p12.get_mut(col.clone()), p21.get_mut(col.clone()), p22.get_mut(col))
            else {
                return;
            };
            let cols = c11.iter_mut().zip(c12).zip(c21).zip(c22);
            for ((((c11, c12), c21), c22), (&d12a, &d22a)) in cols.zip(d12.iter().zip(d22)) {
                let (x11, x12, x21, x22) = (*c11, *c12, *c21, *c22);
                *c11 = x11 + d12a * x21 + x12 * d12b + d12a * x22 * d12b;
                *c12 = (x12 + d12a * x22) * d22b;
                // Entry (b, a) of the new P12: x12(b, a) = x21 and x22(b, a) = x22.
                *c21 = (x21 + d12b * x22) * d22a;
                *c22 = d22a * x22 * d22b;
            }
        }
        for i in 0..n {
            self.p11[(i, i)] += self.q_pp[i];
            self.p12[(i, i)] += self.q_pt[i];
            self.p21[(i, i)] += self.q_pt[i];
            self.p22[(i, i)] += self.q_tt[i];
        }
    }
}

impl TorqueEstimator for Mbko {
    fn step(&mut self, input: &EstimatorInput) -> &DVector<f64> {
        self.stats.ticks += 1;
        let n = self.n;
        if !input.is_finite() || input.tau.len() != n {
            self.stats.skipped_nonfinite += 1;
            return &self.xt;
        }
        let t = input.terms;
        if !self.started || input.gap {
            if self.started {
                self.stats.resyncs += 1;
            }
            self.xp.copy_from(&t.p);
            self.hold_input(input.tau, t.n.as_slice());
            self.started = true;
            return &self.xt;
        }
        let mut chooser = self.chooser;
        let tick = MbkoTick { k: self, tau: input.tau, nn: t.n.as_slice(), m: t.m.as_slice(), p: t.p.as_slice() };
        let ok = chooser.dispatch(tick);
        self.chooser = chooser;
        self.gain_ready = ok;
        if !ok {
            // Not positive definite (cannot happen with exact arithmetic): skip the correction.
            self.stats.regularised += 1;
        }
        self.hold_input(input.tau, t.n.as_slice());
        &self.xt
    }

    /// A bridged tick (inputs interpolated across lost ticks): the state is predicted
    /// (Eq. (B-24)) and corrected (Eq. (B-27)) with the gain of the last measured tick, and the
    /// covariance is left as that tick's. `A_d` and `Q_d` are constant and `R_d` follows `M(q)`,
    /// which changes little over a hole of at most [`crate::defaults::BRIDGE_MAX_S`], so the
    /// covariance and the gain are at their steady state, where a full tick's prediction and
    /// correction leave `P` as it was. This is that tick in O(N²) instead of O(N³): about a
    /// twentieth of a measured tick's time, so that the tick after a hole of 20 costs about two
    /// measured ticks instead of 21 (`bumper bench`, row `estimator.mbko (bridged tick)`). On the
    /// demo logs with 1 to 20 ticks lost every 2 s, `τ̂_ext` agrees with full ticks on the
    /// interpolated inputs to 0.002 N·m (test `an_mbko_bridge_keeps_its_gain`).
    fn step_bridged(&mut self, input: &EstimatorInput) -> &DVector<f64> {
        if !self.gain_ready || input.gap || !input.is_finite() || input.tau.len() != self.n {
            return self.step(input);
        }
        self.stats.ticks += 1;
        let t = input.terms;
        self.predict_state(input.tau, t.n.as_slice());
        self.innovation(t.p.as_slice());
        // The last measured tick's gain (its Kᵀ, or Z and U, are still in `kc` and `chol`).
        self.apply_gain::<false>();
        self.hold_input(input.tau, t.n.as_slice());
        &self.xt
    }

    fn estimate(&self) -> &DVector<f64> {
        &self.xt
    }

    fn reset(&mut self) {
        self.started = false;
        self.gain_ready = false;
        self.xt.fill(0.0);
        self.p11.fill_with_identity();
        self.p22.fill_with_identity();
        self.p12.fill(0.0);
        self.p21.fill(0.0);
        self.stats = EstimatorStats::default();
    }

    fn stats(&self) -> EstimatorStats {
        self.stats
    }
}

/// One MBKO tick after the first, prediction and correction, as a [`Kernel`] (compiled for
/// AVX-512 or AVX2 + FMA when the CPU has them).
struct MbkoTick<'a> {
    k: &'a mut Mbko,
    tau: &'a [f64],
    nn: &'a [f64],
    m: &'a [f64],
    p: &'a [f64],
}

impl Kernel for MbkoTick<'_> {
    type Out = bool;
    #[inline(always)]
    fn run<const FMA: bool, const WIDE: bool>(self) -> bool {
        self.k.predict(self.tau, self.nn);
        self.k.correct::<FMA, WIDE>(self.m, self.p)
    }
}

/// An operand of the product kernel: `(data, ld, off)`, the n x n matrix whose column k is
/// `data[k * ld + off..k * ld + off + n]` (column-major with leading dimension `ld`: a matrix of
/// its own with `ld = n, off = 0`, or N of the 2N columns of a row-major N x 2N buffer read as
/// its transpose, `off` = 0 or N). `data` holds whole columns of `ld` (n * ld entries).
type Operand<'a> = (&'a [f64], usize, usize);

/// The two N x N operands of the row-major N x 2N `kc` (Kᵀ or Z): columns 0..N and N..2N of its
/// rows, i.e. the matrices whose column k is the first or the second half of row k.
#[inline(always)]
fn halves(kc: &[f64], n: usize) -> (Operand<'_>, Operand<'_>) {
    ((kc, 2 * n, 0), (kc, 2 * n, n))
}

/// `c = d + alpha A Bᵀ` ([`Addend`]) on the lower triangle (rows >= column) of the
/// column-major n x n `c`, for results known to be symmetric; entries above the diagonal that
/// share a tile with it are formed too (with their own values of the product) and the others
/// left as they were — callers mirror the lower triangle afterwards.
#[inline(always)]
fn gemm_lower<const FMA: bool, const WIDE: bool>(
    c: &mut [f64],
    d: Addend,
    alpha: f64,
    a: Operand,
    b: Operand,
    n: usize,
) {
    gemm_kernel::<true, FMA, WIDE>(c, d, alpha, a, b, n);
}

/// Copies the lower triangle of the column-major n x n `c` onto its upper triangle.
fn mirror_lower(c: &mut [f64], n: usize) {
    for j in 0..n {
        for i in j + 1..n {
            c[i * n + j] = c[j * n + i];
        }
    }
}

/// `c = d + alpha A Bᵀ` ([`Addend`]) for the column-major n x n `c` (allocation-free;
/// nalgebra's gemm packs through a heap buffer at these sizes): a sum of outer products of the
/// columns of A and B, both read contiguously. `A Bᵀ` is `A B` for a symmetric B.
#[inline(always)]
fn gemm<const FMA: bool, const WIDE: bool>(c: &mut [f64], d: Addend, alpha: f64, a: Operand, b: Operand, n: usize) {
    gemm_kernel::<false, FMA, WIDE>(c, d, alpha, a, b, n);
}

/// What [`gemm`] and [`gemm_lower`] add the product to: `c`'s own entries, the entries of
/// another n x n column-major matrix (`c = D + alpha A Bᵀ`), or zero (`c = alpha A Bᵀ`).
#[derive(Clone, Copy)]
enum Addend<'a> {
    Itself,
    Of(&'a [f64]),
    Zero,
}

/// The product kernel: tiles of `c` held in registers over the whole inner dimension — with
/// AVX2, 8 rows x 6 columns (two 4-wide loads of a column of A and six broadcast entries of a
/// column of B per twelve multiply-adds: twelve accumulators, fifteen of the sixteen vector
/// registers, so nothing is spilled to the stack); with AVX-512 16 x 6 then 8 x 6 (twelve and
/// six 8-wide accumulators); on the baseline (2-wide) 4 rows x 6 columns, the same twelve
/// registers — then blocks of 4 rows and single rows; columns left over one by one. Six
/// columns, not more: LLVM unrolls the loop over a tile's columns at six, and where it does not
/// (12 or 8 columns, tried for AVX-512's 32 registers) the accumulators live on the stack, a
/// load and a store per column and step: in `mbko_loop` the MBKO took 17–23 us with session
/// 12's 16 x 12 tiles against ~10 us with 16 x 6 (16 x 8 was slower still). Which tile a product
/// uses changes no bit: each entry sums over k in the same order. With `LOWER`, only the tiles
/// that meet the lower triangle are computed (a tile may reach above the diagonal).
#[inline(always)]
fn gemm_kernel<const LOWER: bool, const FMA: bool, const WIDE: bool>(
    c: &mut [f64],
    d: Addend,
    alpha: f64,
    a: Operand,
    b: Operand,
    n: usize,
) {
    let mut r0 = 0;
    if WIDE {
        while r0 + 16 <= n {
            gemm_rows::<16, 6, LOWER, FMA>(c, d, alpha, a, b, n, r0);
            r0 += 16;
        }
        while r0 + 8 <= n {
            gemm_rows::<8, 6, LOWER, FMA>(c, d, alpha, a, b, n, r0);
            r0 += 8;
        }
    }
    if FMA {
        while r0 + 8 <= n {
            gemm_rows::<8, 6, LOWER, FMA>(c, d, alpha, a, b, n, r0);
            r0 += 8;
        }
    }
    while r0 + 4 <= n {
        gemm_rows::<4, 6, LOWER, FMA>(c, d, alpha, a, b, n, r0);
        r0 += 4;
    }
    while r0 < n {
        gemm_rows::<1, 6, LOWER, FMA>(c, d, alpha, a, b, n, r0);
        r0 += 1;
    }
}

/// Rows `r0..r0 + R` of the product of [`gemm_kernel`]: tiles of C columns, then the columns
/// left over one by one.
#[inline(always)]
fn gemm_rows<const R: usize, const C: usize, const LOWER: bool, const FMA: bool>(
    c: &mut [f64],
    d: Addend,
    alpha: f64,
    a: Operand,
    b: Operand,
    n: usize,
    r0: usize,
) {
    let jmax = if LOWER { (r0 + R).min(n) } else { n };
    let mut j = 0;
    while j < jmax && j + C <= n {
        gemm_tile::<R, C, FMA>(c, d, alpha, a, b, n, r0, j);
        j += C;
    }
    while j < jmax {
        gemm_tile::<R, 1, FMA>(c, d, alpha, a, b, n, r0, j);
        j += 1;
    }
}

/// Rows `r0..r0 + R`, columns `j0..j0 + C` of the product of [`gemm_kernel`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn gemm_tile<const R: usize, const C: usize, const FMA: bool>(
    c: &mut [f64],
    d: Addend,
    alpha: f64,
    (a, lda, aoff): Operand,
    (b, ldb, boff): Operand,
    n: usize,
    r0: usize,
    j0: usize,
) {
    let mut acc = [[0.0f64; R]; C];
    // Column k of A is entries aoff..aoff + n of the k-th chunk of lda: with exact chunks the
    // bounds of the tile's slice are the same at every k, checked before the loop.
    let (ra, rb) = (aoff + r0..aoff + r0 + R, boff + j0..boff + j0 + C);
    for (ac, bc) in a.chunks_exact(lda).zip(b.chunks_exact(ldb)).take(n) {
        let ak = ac.get(ra.clone()).and_then(|x| <&[f64; R]>::try_from(x).ok());
        let bk = bc.get(rb.clone()).and_then(|x| <&[f64; C]>::try_from(x).ok());
        let (Some(ak), Some(bk)) = (ak, bk) else { return };
        for (accq, &s) in acc.iter_mut().zip(bk) {
            for t in 0..R {
                accq[t] = madd::<FMA>(s, ak[t], accq[t]);
            }
        }
    }
    for (q, accq) in acc.iter().enumerate() {
        let at = (j0 + q) * n + r0..(j0 + q) * n + r0 + R;
        let Some(Ok(cq)) = c.get_mut(at.clone()).map(<&mut [f64; R]>::try_from) else { return };
        let base: [f64; R] = match d {
            Addend::Itself => *cq,
            Addend::Of(d) => match d.get(at).map(<[f64; R]>::try_from) {
                Some(Ok(dq)) => dq,
                _ => return,
            },
            Addend::Zero => [0.0; R],
        };
        for t in 0..R {
            cq[t] = madd::<FMA>(alpha, accq[t], base[t]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_equal_the_triple_loop_for_every_size_and_stride() {
        let mut r = crate::linalg::tests::numbers(0x2545_f491_4f6c_dd1d);
        for n in 1..=35 {
            for ld in [n, 2 * n + 1] {
                let (a, b): (Vec<f64>, Vec<f64>) =
                    ((0..n * ld).map(|_| r()).collect(), (0..n * ld).map(|_| r()).collect());
                let c0: Vec<f64> = (0..n * n).map(|_| r()).collect();
                // c + alpha A Bᵀ, A(i, k) = a[k ld + i], B(j, k) = b[k ld + j].
                let want = |i: usize, j: usize| {
                    c0[j * n + i] - 0.5 * (0..n).map(|k| a[k * ld + i] * b[k * ld + j]).sum::<f64>()
                };
                for fma in [0, 1, 2] {
                    let (mut full, mut lower) = (c0.clone(), c0.clone());
                    let (a, b) = ((a.as_slice(), ld, 0), (b.as_slice(), ld, 0));
                    match fma {
                        0 => {
                            gemm::<false, false>(&mut full, Addend::Itself, -0.5, a, b, n);
                            gemm_lower::<false, false>(&mut lower, Addend::Itself, -0.5, a, b, n);
                        }
                        1 => {
                            gemm::<true, false>(&mut full, Addend::Itself, -0.5, a, b, n);
                            gemm_lower::<true, false>(&mut lower, Addend::Itself, -0.5, a, b, n);
                        }
                        _ => {
                            gemm::<true, true>(&mut full, Addend::Itself, -0.5, a, b, n);
                            gemm_lower::<true, true>(&mut lower, Addend::Itself, -0.5, a, b, n);
                        }
                    }
                    // The other addends: D (here c0) given separately, and zero.
                    let (mut of, mut zero) = (vec![7.0; n * n], vec![7.0; n * n]);
                    let (d, z) = (Addend::Of(&c0), Addend::Zero);
                    match fma {
                        0 => {
                            gemm::<false, false>(&mut of, d, -0.5, a, b, n);
                            gemm::<false, false>(&mut zero, z, -0.5, a, b, n);
                        }
                        1 => {
                            gemm::<true, false>(&mut of, d, -0.5, a, b, n);
                            gemm::<true, false>(&mut zero, z, -0.5, a, b, n);
                        }
                        _ => {
                            gemm::<true, true>(&mut of, d, -0.5, a, b, n);
                            gemm::<true, true>(&mut zero, z, -0.5, a, b, n);
                        }
                    }
                    for j in 0..n {
                        for i in 0..n {
                            let (w, at) = (want(i, j), j * n + i);
                            assert!((full[at] - w).abs() <= 1e-12, "n = {n}, ld = {ld}, level {fma}: ({i}, {j})");
                            assert_eq!(of[at], full[at], "n = {n}, ld = {ld}, level {fma}: D given, ({i}, {j})");
                            let wz = w - c0[at];
                            assert!(
                                (zero[at] - wz).abs() <= 1e-12,
                                "n = {n}, ld = {ld}, level {fma}: zero, ({i}, {j})"
                            );
                            if i >= j {
                                assert!(
                                    (lower[at] - w).abs() <= 1e-12,
                                    "n = {n}, ld = {ld}, level {fma}: lower ({i}, {j})"
                                );
                            } else {
                                // Above the diagonal: left alone or updated, nothing else.
                                let ok = lower[at] == c0[at] || (lower[at] - w).abs() <= 1e-12;
                                assert!(ok, "n = {n}, ld = {ld}, level {fma}: upper ({i}, {j})");
                            }
                        }
                    }
                }
            }
        }
    }
}
