//! Leg elimination: the least-squares solution of Eq. (3) of Paper 2 (Paper 1 Eq. (8)) with the
//! feet's private rows eliminated first, for a floating base whose feet each hang on a leg of
//! three joints that no other column depends on (the thesis's quadruped) — the same solution as
//! the block Cholesky factor of `G = AᵀA` in the parent module, with about half its work.
//!
//! Rows of `A` (nv x (3c + 6)) by blocks, for the c feet in contact (k = 0..c) and one
//! hypothesis link with wrench `w` (N, N·m; world axes):
//! - the leg of foot k, its three private velocity entries `P_k`: `M_k` (3 x 3) in foot k's
//!   columns, zero in all others;
//! - the coupling rows R (the base's six): `B_k` (6 x 3) per foot, `H` (6 x 6) for the link;
//! - the link's other supporting rows O (the arm's joints): `H_o` in the link's columns.
//!
//! With every `M_k` invertible, `f_k = M_k⁻¹ (τ_Pk + g_k)` makes the leg rows' residual `g_k` the
//! unknown: with `C_k = B_k M_k⁻¹`, `c = Σ C_k τ_Pk` and `r = τ_R - c - H w` the problem is
//! `min ‖g‖² + ‖C g - r‖² + ‖H_o w - τ_O‖²`, whose minimum over g is at `g = Cᵀ K r`, with
//! `K = E⁻¹`, `E = I + C Cᵀ` (6 x 6, factored once per tick for all hypotheses), where it is
//! `rᵀ K r`. What remains are the 6 x 6 normal equations of the link,
//! `S w = Hᵀ K (τ_R - c) + H_oᵀ τ_O`, `S = Hᵀ K H + H_oᵀ H_o`.
//! `S` is the Schur complement of G's feet block (the parent's `S`), so its factor's pivots
//! bound λ_min(G) from above exactly as there. The feet block itself satisfies
//! `G_ff = Mᵀ (I + Cᵀ C) M ⪰ Mᵀ M`, so `λ_min(G_ff) >= min_k σ_min(M_k)²`; a leg whose bound
//! `σ_min(M_k) >= 2 |det M_k| / ‖M_k‖_F²` comes near the rank tolerance hands the tick to the
//! parent's block factor (whose feet pivots then watch it), as does every rank-deficient or
//! first-seen contact set.
//!
//! Products and solves with G for the singular-value diagnostics, without forming G:
//! `G x = Aᵀ (A x)` block by block, and `G⁻¹ r` from `(G_ff)⁻¹ = M⁻¹ (I - Cᵀ K C) M⁻ᵀ`,
//! `(G_ff)⁻¹ Bᵀ = M⁻¹ Cᵀ K` and the Schur complement.

use bumper_dynamics::Matrix6xX;

/// The per-tick blocks of the feet in contact and the shared factor of `E`.
#[derive(Clone, Debug)]
pub(super) struct Legs {
    /// Per configured foot, its three private velocity entries `P_k` (the leg's joints).
    private: Vec<[usize; 3]>,
    /// Per hypothesis, its supporting velocity entries outside the coupling rows (O).
    other: Vec<Vec<usize>>,
    /// Per foot in contact (this tick's order): `M_k`, `M_k⁻¹`, `B_k`, `C_k` (row-major) and
    /// `f0_k = M_k⁻¹ τ_Pk`.
    m: Vec<[f64; 9]>,
    minv: Vec<[f64; 9]>,
    b: Vec<[f64; 18]>,
    c: Vec<[f64; 18]>,
    f0: Vec<[f64; 3]>,
    /// `b_f = A_fᵀ τ̂` (3 per foot in contact), for the residual.
    pub(super) bf: Vec<f64>,
    /// Factor of `E = I + Σ C_k C_kᵀ` ([`ldl6`]: `E = Uᵀ D U`).
    e: [f64; 36],
    /// `τ_R`, `τ_R - c` and `z = U⁻ᵀ (τ_R - c)`.
    tau_r: [f64; 6],
    tr: [f64; 6],
    z: [f64; 6],
    /// `min_k` of the lower bound of `σ_min(M_k)²`.
    pub(super) floor: f64,
    /// Per hypothesis this tick: `Y = U⁻ᵀ H` (E's U), the factor of `S` ([`ldl6`]), and
    /// `b_w = A_wᵀ τ̂`.
    y: [f64; 36],
    s: [f64; 36],
    pub(super) bw: [f64; 6],
    rhs: [f64; 6],
}

impl Legs {
    /// The elimination for `feet_support` (each foot's supporting entries, sorted), the
    /// `coupling` rows and the hypotheses' supports, or None when a foot's entries outside the
    /// coupling rows are not exactly three of its own or the coupling rows are not six.
    pub(super) fn new(feet_support: &[Vec<usize>], coupling: &[usize], hyp_support: &[&[usize]]) -> Option<Legs> {
        if coupling.len() != 6 || feet_support.is_empty() {
            return None;
        }
        let mut private = Vec::with_capacity(feet_support.len());
        for (j, s) in feet_support.iter().enumerate() {
            let own: Vec<usize> = s.iter().copied().filter(|i| !coupling.contains(i)).collect();
            let shared = feet_support.iter().enumerate().any(|(k, t)| k != j && own.iter().any(|i| t.contains(i)));
            match <[usize; 3]>::try_from(own.as_slice()) {
                Ok(p) if !shared => private.push(p),
                _ => return None,
            }
        }
        let other = hyp_support.iter().map(|s| s.iter().copied().filter(|i| !coupling.contains(i)).collect()).collect();
        let nf = feet_support.len();
        Some(Legs {
            private,
            other,
            m: vec![[0.0; 9]; nf],
            minv: vec![[0.0; 9]; nf],
            b: vec![[0.0; 18]; nf],
            c: vec![[0.0; 18]; nf],
            f0: vec![[0.0; 3]; nf],
            bf: vec![0.0; 3 * nf],
            e: [0.0; 36],
            tau_r: [0.0; 6],
            tr: [0.0; 6],
            z: [0.0; 6],
            floor: 0.0,
            y: [0.0; 36],
            s: [0.0; 36],
            bw: [0.0; 6],
            rhs: [0.0; 6],
        })
    }

    /// The feet's part of one tick: `cols` the feet in contact (configuration indices),
    /// `afr` = `A_f,R` (6 x f row-major), `coupling` the rows R. False when a leg's `M_k` is
    /// singular or not finite (the parent's block factor takes the tick).
    pub(super) fn prepare(
        &mut self,
        foot_jac: &[Matrix6xX],
        cols: &[usize],
        afr: &[f64],
        coupling: &[usize],
        tau: &[f64],
    ) -> bool {
        let f = 3 * cols.len();
        let mut tr = [0.0; 6];
        for (t, &i) in tr.iter_mut().zip(coupling) {
            *t = tau.get(i).copied().unwrap_or(0.0);
        }
        let tau_r = tr;
        let mut e = [0.0; 36];
        for i in 0..6 {
            e[i * 6 + i] = 1.0;
        }
        let mut floor = f64::INFINITY;
        for (k, &j) in cols.iter().enumerate() {
            let (Some(jac), Some(p)) = (foot_jac.get(j), self.private.get(j)) else {
                return false;
            };
            let js = jac.as_slice();
            // M_k[a][c] = A[P_k[a], 3k + c]: translational row c of the foot's Jacobian.
            let mut m = [0.0; 9];
            let mut tp = [0.0; 3];
            for a in 0..3 {
                let Some(col) = js.get(6 * p[a]..6 * p[a] + 3) else {
                    return false;
                };
                m[3 * a..3 * a + 3].copy_from_slice(col);
                tp[a] = tau.get(p[a]).copied().unwrap_or(0.0);
            }
            let Some((minv, det)) = inverse3(&m) else {
                return false;
            };
            let fro2: f64 = m.iter().map(|x| x * x).sum();
            let low = 2.0 * det.abs() / fro2;
            floor = floor.min(low * low);
            let mut b = [0.0; 18];
            for r in 0..6 {
                b[3 * r..3 * r + 3].copy_from_slice(&afr[r * f + 3 * k..r * f + 3 * k + 3]);
            }
            // C_k = B_k M_k⁻¹, f0_k = M_k⁻¹ τ_Pk, τ_R - c with c = B_k f0_k summed.
            let mut c = [0.0; 18];
            for r in 0..6 {
                for col in 0..3 {
                    c[3 * r + col] = (0..3).map(|a| b[3 * r + a] * minv[3 * a + col]).sum();
                }
            }
            let mut f0 = [0.0; 3];
            for (a, x) in f0.iter_mut().enumerate() {
                *x = (0..3).map(|col| minv[3 * a + col] * tp[col]).sum();
            }
            for (r, t) in tr.iter_mut().enumerate() {
                *t -= (0..3).map(|a| b[3 * r + a] * f0[a]).sum::<f64>();
            }
            // E += C_k C_kᵀ (upper triangle).
            for r in 0..6 {
                for s in r..6 {
                    e[r * 6 + s] += (0..3).map(|a| c[3 * r + a] * c[3 * s + a]).sum::<f64>();
                }
            }
            // b_k = M_kᵀ τ_Pk + B_kᵀ τ_R.
            for a in 0..3 {
                let leg: f64 = (0..3).map(|row| m[3 * row + a] * tp[row]).sum();
                let base: f64 = (0..6).map(|r| b[3 * r + a] * tau_r[r]).sum();
                self.bf[3 * k + a] = leg + base;
            }
            self.m[k] = m;
            self.minv[k] = minv;
            self.b[k] = b;
            self.c[k] = c;
            self.f0[k] = f0;
        }
        if !ldl6(&mut e) {
            return false;
        }
        let mut z = tr;
        forward_unit6(&e, &mut z);
        self.e = e;
        self.tau_r = tau_r;
        self.tr = tr;
        self.z = z;
        self.floor = floor;
        true
    }

    /// The link's part for hypothesis `hi`: `aw` = `H` (6 x 6, row r = coupling row r), `hj` the
    /// link's Jacobian (column-major 6 x nv). Factors `S` into `self.s`; false when it is not
    /// positive definite.
    pub(super) fn factor_link(&mut self, hi: usize, aw: &[f64], hj: &[f64], tau: &[f64]) -> bool {
        let Some(other) = self.other.get(hi) else {
            return false;
        };
        // H_oᵀ H_o and H_oᵀ τ_O over the link's other rows, accumulated in locals.
        let (mut s, mut bo) = ([0.0; 36], [0.0; 6]);
        for &i in other {
            let Some(Ok(col)) = hj.get(6 * i..6 * i + 6).map(<&[f64; 6]>::try_from) else {
                continue;
            };
            let ti = tau[i];
            for h in 0..6 {
                bo[h] += col[h] * ti;
                for k in h..6 {
                    s[h * 6 + k] += col[h] * col[k];
                }
            }
        }
        // Y = U⁻ᵀ H (six right-hand sides; E = Uᵀ D U), S += Yᵀ D⁻¹ Y, rhs = Yᵀ D⁻¹ z + H_oᵀ τ_O,
        // b_w = Hᵀ τ_R + H_oᵀ τ_O.
        let mut y = [0.0; 36];
        y.copy_from_slice(&aw[..36]);
        for k in 0..6 {
            for i in k + 1..6 {
                let u = self.e[k * 6 + i];
                for h in 0..6 {
                    y[i * 6 + h] -= u * y[k * 6 + h];
                }
            }
        }
        let mut rhs = bo;
        let mut bw = bo;
        for r in 0..6 {
            let (yr, hr) = (&y[6 * r..6 * r + 6], &aw[6 * r..6 * r + 6]);
            let dinv = self.e[r * 6 + r];
            let (zr, tr) = (self.z[r] * dinv, self.tau_r[r]);
            for h in 0..6 {
                let yd = yr[h] * dinv;
                rhs[h] += yr[h] * zr;
                bw[h] += hr[h] * tr;
                for k in h..6 {
                    s[h * 6 + k] += yd * yr[k];
                }
            }
        }
        self.y = y;
        self.rhs = rhs;
        self.bw = bw;
        self.s = s;
        ldl6(&mut self.s)
    }

    /// The smallest pivot of `S`'s factor (an upper bound of λ_min(G), as every pivot of the
    /// full factor is), after [`Legs::factor_link`].
    pub(super) fn pivot_min(&self) -> f64 {
        1.0 / (0..6).map(|i| self.s[i * 6 + i]).fold(0.0, f64::max)
    }

    /// The solution after [`Legs::factor_link`]: `x` = (f_0 .. f_{c-1}, w) for c feet in
    /// contact (length 3c + 6).
    pub(super) fn solve(&self, ncontact: usize, x: &mut [f64]) {
        let mut w = self.rhs;
        ldl_solve6(&self.s, &mut w);
        // K r = U⁻¹ D⁻¹ (z - Y w); g_k = C_kᵀ K r; f_k = f0_k + M_k⁻¹ g_k.
        let mut kr = self.z;
        for (r, k) in kr.iter_mut().enumerate() {
            *k -= (0..6).map(|h| self.y[6 * r + h] * w[h]).sum::<f64>();
            *k *= self.e[r * 6 + r];
        }
        back_unit6(&self.e, &mut kr);
        for k in 0..ncontact {
            let d = m_mul(&self.minv[k], &ct_mul(&self.c[k], &kr));
            for a in 0..3 {
                x[3 * k + a] = self.f0[k][a] + d[a];
            }
        }
        x[3 * ncontact..3 * ncontact + 6].copy_from_slice(&w);
    }

    /// `y = G x` (length 3c + 6) from the blocks, for the link `aw` / `hj` of hypothesis `hi`.
    pub(super) fn mul(&self, hi: usize, ncontact: usize, aw: &[f64], hj: &[f64], x: &[f64], y: &mut [f64]) {
        let xw = &x[3 * ncontact..3 * ncontact + 6];
        // t_R = Σ B_k x_k + H x_w.
        let mut t = [0.0; 6];
        for (r, tr) in t.iter_mut().enumerate() {
            *tr = (0..6).map(|h| aw[6 * r + h] * xw[h]).sum::<f64>();
        }
        for k in 0..ncontact {
            let (m, b) = (&self.m[k], &self.b[k]);
            let xk = &x[3 * k..3 * k + 3];
            for (r, tr) in t.iter_mut().enumerate() {
                *tr += (0..3).map(|a| b[3 * r + a] * xk[a]).sum::<f64>();
            }
            // y_k = M_kᵀ (M_k x_k) + B_kᵀ t_R once t_R is complete (below).
            y[3 * k..3 * k + 3].copy_from_slice(&mt_mul(m, &m_mul(m, xk)));
        }
        for k in 0..ncontact {
            let b = &self.b[k];
            for a in 0..3 {
                y[3 * k + a] += (0..6).map(|r| b[3 * r + a] * t[r]).sum::<f64>();
            }
        }
        let yw = &mut y[3 * ncontact..3 * ncontact + 6];
        for (h, v) in yw.iter_mut().enumerate() {
            *v = (0..6).map(|r| aw[6 * r + h] * t[r]).sum();
        }
        for &i in self.other.get(hi).map_or(&[][..], |o| o.as_slice()) {
            let col = &hj[6 * i..6 * i + 6];
            let to: f64 = (0..6).map(|h| col[h] * xw[h]).sum();
            for (v, c) in yw.iter_mut().zip(col) {
                *v += c * to;
            }
        }
    }

    /// `x ← G⁻¹ x` (length 3c + 6) after [`Legs::factor_link`], for the link `aw` of the
    /// hypothesis factored last.
    pub(super) fn solve_g(&self, ncontact: usize, aw: &[f64], x: &mut [f64]) {
        // x_f' = M⁻¹ (I - Cᵀ K C) M⁻ᵀ r_f.
        let mut t = [0.0; 6];
        for k in 0..ncontact {
            let s = mt_mul(&self.minv[k], &x[3 * k..3 * k + 3]);
            x[3 * k..3 * k + 3].copy_from_slice(&s);
            let c = &self.c[k];
            for (r, tr) in t.iter_mut().enumerate() {
                *tr += (0..3).map(|a| c[3 * r + a] * s[a]).sum::<f64>();
            }
        }
        ldl_solve6(&self.e, &mut t);
        let mut v = [0.0; 6];
        for k in 0..ncontact {
            let g = ct_mul(&self.c[k], &t);
            let s: [f64; 3] = std::array::from_fn(|a| x[3 * k + a] - g[a]);
            let xk = m_mul(&self.minv[k], &s);
            x[3 * k..3 * k + 3].copy_from_slice(&xk);
            let b = &self.b[k];
            for (r, vr) in v.iter_mut().enumerate() {
                *vr += (0..3).map(|a| b[3 * r + a] * xk[a]).sum::<f64>();
            }
        }
        // x_w = S⁻¹ (r_w - Hᵀ B x_f'); x_f = x_f' - M⁻¹ Cᵀ K H x_w.
        let xw = &mut x[3 * ncontact..3 * ncontact + 6];
        for (h, xh) in xw.iter_mut().enumerate() {
            *xh -= (0..6).map(|r| aw[6 * r + h] * v[r]).sum::<f64>();
        }
        let mut w = [0.0; 6];
        w.copy_from_slice(xw);
        ldl_solve6(&self.s, &mut w);
        xw.copy_from_slice(&w);
        let mut q = [0.0; 6];
        for (r, qr) in q.iter_mut().enumerate() {
            *qr = (0..6).map(|h| aw[6 * r + h] * w[h]).sum();
        }
        ldl_solve6(&self.e, &mut q);
        for k in 0..ncontact {
            let g = ct_mul(&self.c[k], &q);
            let d = m_mul(&self.minv[k], &g);
            for a in 0..3 {
                x[3 * k + a] -= d[a];
            }
        }
    }
}

/// The inverse of the row-major 3 x 3 `m` by its adjugate, and its determinant; None when the
/// determinant is zero or not finite.
#[inline(always)]
fn inverse3(m: &[f64; 9]) -> Option<([f64; 9], f64)> {
    let c00 = m[4] * m[8] - m[5] * m[7];
    let c01 = m[5] * m[6] - m[3] * m[8];
    let c02 = m[3] * m[7] - m[4] * m[6];
    let det = m[0] * c00 + m[1] * c01 + m[2] * c02;
    if !(det.is_finite() && det != 0.0) {
        return None;
    }
    let d = 1.0 / det;
    Some((
        [
            c00 * d,
            (m[2] * m[7] - m[1] * m[8]) * d,
            (m[1] * m[5] - m[2] * m[4]) * d,
            c01 * d,
            (m[0] * m[8] - m[2] * m[6]) * d,
            (m[2] * m[3] - m[0] * m[5]) * d,
            c02 * d,
            (m[1] * m[6] - m[0] * m[7]) * d,
            (m[0] * m[4] - m[1] * m[3]) * d,
        ],
        det,
    ))
}

/// `m x` for the row-major 3 x 3 `m`.
#[inline(always)]
fn m_mul(m: &[f64; 9], x: &[f64]) -> [f64; 3] {
    std::array::from_fn(|a| m[3 * a] * x[0] + m[3 * a + 1] * x[1] + m[3 * a + 2] * x[2])
}

/// `mᵀ x` for the row-major 3 x 3 `m`.
#[inline(always)]
fn mt_mul(m: &[f64; 9], x: &[f64]) -> [f64; 3] {
    std::array::from_fn(|a| m[a] * x[0] + m[3 + a] * x[1] + m[6 + a] * x[2])
}

/// `cᵀ x` for the row-major 6 x 3 `c`.
#[inline(always)]
fn ct_mul(c: &[f64; 18], x: &[f64; 6]) -> [f64; 3] {
    std::array::from_fn(|a| (0..6).map(|r| c[3 * r + a] * x[r]).sum())
}

/// In-place `A = Uᵀ D U` (U unit upper triangular) of the symmetric positive definite 6 x 6
/// row-major `a` (its upper triangle read): U's strict upper triangle and `1 / D` on the
/// diagonal. False if a pivot is not positive (or not finite). One division per pivot and no
/// square root on the serial chain (Cholesky's `U_ii = √D_ii`; the pivots `D_ii` are the same).
#[inline(always)]
fn ldl6(a: &mut [f64; 36]) -> bool {
    // t: the rows of D U (unscaled), so that row i's entries are a_ij - Σ_k U_ki (D U)_kj.
    let mut t = [0.0; 36];
    for i in 0..6 {
        for j in i..6 {
            let mut s = a[i * 6 + j];
            for k in 0..i {
                s -= a[k * 6 + i] * t[k * 6 + j];
            }
            t[i * 6 + j] = s;
        }
        let d = t[i * 6 + i];
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let inv = 1.0 / d;
        a[i * 6 + i] = inv;
        for j in i + 1..6 {
            a[i * 6 + j] = t[i * 6 + j] * inv;
        }
    }
    true
}

/// `x ← U⁻ᵀ x` for the unit upper U of [`ldl6`].
#[inline(always)]
fn forward_unit6(u: &[f64; 36], x: &mut [f64; 6]) {
    for k in 0..6 {
        let xk = x[k];
        for i in k + 1..6 {
            x[i] -= u[k * 6 + i] * xk;
        }
    }
}

/// `x ← U⁻¹ x` for the unit upper U of [`ldl6`].
#[inline(always)]
fn back_unit6(u: &[f64; 36], x: &mut [f64; 6]) {
    for i in (0..6).rev() {
        let mut s = x[i];
        for j in i + 1..6 {
            s -= u[i * 6 + j] * x[j];
        }
        x[i] = s;
    }
}

/// `x ← A⁻¹ x` for the factor of [`ldl6`].
#[inline(always)]
fn ldl_solve6(u: &[f64; 36], x: &mut [f64; 6]) {
    forward_unit6(u, x);
    for (i, xi) in x.iter_mut().enumerate() {
        *xi *= u[i * 6 + i];
    }
    back_unit6(u, x);
}
