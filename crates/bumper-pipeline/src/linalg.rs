//! Small allocation-free kernels shared by the stages.

/// Dot product with four independent accumulators (a plain fold is bound by the latency of
/// dependent floating-point additions).
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// `out = a + s (b - a)` entry by entry (linear interpolation; all of one length).
pub(crate) fn lerp(out: &mut [f64], a: &[f64], b: &[f64], s: f64) {
    for ((o, x), y) in out.iter_mut().zip(a).zip(b) {
        *o = x + s * (y - x);
    }
}

/// Whether every entry of `xs` is finite, without an early exit, so the loop vectorises:
/// `x · 0` is ±0 for a finite `x` and NaN for ±∞ or NaN, and a NaN anywhere makes the sum NaN.
#[inline]
pub(crate) fn all_finite(xs: &[f64]) -> bool {
    let mut acc = [0.0f64; 4];
    let mut chunks = xs.chunks_exact(4);
    for c in &mut chunks {
        for (a, x) in acc.iter_mut().zip(c) {
            *a += x * 0.0;
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for x in chunks.remainder() {
        s += x * 0.0;
    }
    !s.is_nan()
}

/// Whether every entry of `xs` is within ±`limit` (false for NaN and ±∞), without an early exit.
#[inline]
pub(crate) fn all_within(xs: &[f64], limit: f64) -> bool {
    xs.iter().fold(true, |ok, x| ok & (x.abs() <= limit))
}

/// In-place Cholesky factorisation `A = Uᵀ U` of the symmetric positive definite row-major
/// m x m `a` (the result depends on its upper triangle only); false if it is not positive
/// definite.
///
/// The factor is stored as `U = Lᵀ` in the upper triangle with its *reciprocal* diagonal
/// (`1 / U[i][i]`), so that divisions (serial, ~15 cycles each) become multiplications. Each
/// row is formed whole in registers from the rows above it ([`cholesky_k`]); the strict lower
/// triangle is left as it was. Only [`chol_solve`] and [`chol_solve_rows`] read the factor.
pub(crate) fn cholesky(a: &mut [f64], m: usize) -> bool {
    // The wrench estimate's sizes (feet blocks of 1..4 feet, the 6 x 6 Schur complement, the
    // whole G of 3 or 4 feet) with the size a compile-time constant: the loops unrolled.
    match m {
        3 => cholesky_n::<3>(a),
        6 => cholesky_n::<6>(a),
        9 => cholesky_n::<9>(a),
        12 => cholesky_n::<12>(a),
        15 => cholesky_n::<15>(a),
        18 => cholesky_n::<18>(a),
        _ => cholesky_k::<false>(a, m),
    }
}

fn cholesky_n<const N: usize>(a: &mut [f64]) -> bool {
    match a.get_mut(..N * N) {
        Some(a) => cholesky_k::<false>(a, N),
        None => false,
    }
}

/// [`cholesky`], fused multiply-adds when `FMA` (for [`crate::simd::LevelChooser`]).
///
/// Row by row (left-looking, [`combine_rows`]): row i's entries i..m are `a_i - Σ_{k<i} U_ki U_k`
/// (k ascending), then scaled by the reciprocal of the square root of the pivot — the same
/// operations in the same order as the right-looking form, which adds each finished row to all
/// later rows, but with each row held in registers and stored once.
#[inline(always)]
pub(crate) fn cholesky_k<const FMA: bool>(a: &mut [f64], m: usize) -> bool {
    if a.len() < m * m {
        return false;
    }
    for i in 0..m {
        combine_rows::<FMA>(a, m, i, i, 0..i, |a, k| -a.get(k * m + i).copied().unwrap_or(0.0), 1.0);
        let d = a[i * m + i];
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let inv = 1.0 / d.sqrt();
        a[i * m + i] = inv;
        for x in a[i * m + i + 1..(i + 1) * m].iter_mut() {
            *x *= inv;
        }
    }
    true
}

/// Solves `A x = b` in place with the factor of [`cholesky`].
pub(crate) fn chol_solve(u: &[f64], m: usize, x: &mut [f64]) {
    // The sizes of the wrench estimate (feet blocks of 1..4 feet, the 6 x 6 Schur complement,
    // the whole G of 3 or 4 feet) with the size known at compile time: unrolled, the vector
    // held in registers.
    match m {
        3 => chol_solve_n::<3>(u, x),
        6 => chol_solve_n::<6>(u, x),
        9 => chol_solve_n::<9>(u, x),
        12 => chol_solve_n::<12>(u, x),
        15 => chol_solve_n::<15>(u, x),
        18 => chol_solve_n::<18>(u, x),
        _ => chol_solve_dyn(u, m, x),
    }
}

fn chol_solve_n<const N: usize>(u: &[f64], x: &mut [f64]) {
    let (Some(u), Some(xs)) = (u.get(..N * N), x.get_mut(..N)) else {
        return;
    };
    let mut y = [0.0; N];
    y.copy_from_slice(xs);
    for k in 0..N {
        let yk = y[k] * u[k * N + k];
        y[k] = yk;
        for i in k + 1..N {
            y[i] -= u[k * N + i] * yk;
        }
    }
    for i in (0..N).rev() {
        let mut s = y[i];
        for j in i + 1..N {
            s -= u[i * N + j] * y[j];
        }
        y[i] = s * u[i * N + i];
    }
    xs.copy_from_slice(&y);
}

fn chol_solve_dyn(u: &[f64], m: usize, x: &mut [f64]) {
    // Uᵀ y = b, axpy form over the rows of U.
    for k in 0..m {
        let row = &u[k * m..(k + 1) * m];
        let yk = x[k] * row[k];
        x[k] = yk;
        for (xi, uki) in x[k + 1..m].iter_mut().zip(&row[k + 1..m]) {
            *xi -= uki * yk;
        }
    }
    // U x = y, dot form over the rows of U.
    for i in (0..m).rev() {
        let row = &u[i * m..(i + 1) * m];
        let s = x[i] - dot(&row[i + 1..m], &x[i + 1..m]);
        x[i] = s * row[i];
    }
}

/// Solves `A Y = B` in place for the n x w row-major `x` (w right-hand sides side by side, rows
/// contiguous), with the factor of [`cholesky`]: every step is an axpy over a whole row, so the
/// work vectorises and has no chain of dependent additions.
pub(crate) fn chol_solve_rows(u: &[f64], n: usize, x: &mut [f64], w: usize) {
    // The wrench estimate's shapes (1..4 feet, a floating base's six coupling rows) unrolled.
    match (n, w) {
        (3, 6) => chol_solve_rows_n::<3, 6>(u, x),
        (6, 6) => chol_solve_rows_n::<6, 6>(u, x),
        (9, 6) => chol_solve_rows_n::<9, 6>(u, x),
        (12, 6) => chol_solve_rows_n::<12, 6>(u, x),
        _ => chol_solve_rows_k::<false>(u, n, x, w),
    }
}

fn chol_solve_rows_n<const N: usize, const W: usize>(u: &[f64], x: &mut [f64]) {
    if let (Some(u), Some(x)) = (u.get(..N * N), x.get_mut(..N * W)) {
        chol_solve_rows_k::<false>(u, N, x, W);
    }
}

/// [`chol_solve_rows`], fused multiply-adds when `FMA` (for [`crate::simd::LevelChooser`]).
#[inline(always)]
pub(crate) fn chol_solve_rows_k<const FMA: bool>(u: &[f64], n: usize, x: &mut [f64], w: usize) {
    chol_forward_rows_k::<FMA>(u, n, x, w);
    // U Y = Z: row i is b_i - Σ_{j>i} U_ij y_j (j ascending), times 1 / U_ii.
    for i in (0..n).rev() {
        let scale = u.get(i * n + i).copied().unwrap_or(0.0);
        combine_rows::<FMA>(x, w, i, 0, i + 1..n, |_, j| -u.get(i * n + j).copied().unwrap_or(0.0), scale);
    }
}

/// The forward half of [`chol_solve_rows_k`]: solves `Uᵀ Z = B` in place for the n x w
/// row-major `x` (w right-hand sides side by side), with the factor of [`cholesky`].
#[inline(always)]
pub(crate) fn chol_forward_rows_k<const FMA: bool>(u: &[f64], n: usize, x: &mut [f64], w: usize) {
    // Row i is b_i - Σ_{k<i} U_ki z_k (k ascending), times 1 / U_ii.
    for i in 0..n {
        let scale = u.get(i * n + i).copied().unwrap_or(0.0);
        combine_rows::<FMA>(x, w, i, 0, 0..i, |_, k| -u.get(k * n + i).copied().unwrap_or(0.0), scale);
    }
}

/// Columns `lo..w` of row `i` of the n x w row-major `x` become `(x_i + Σ_k c_k x_k) · scale`
/// for the rows k of `ks`, in their order, with `c_k = coef(x, k)` (terms with `c_k = 0`
/// skipped), every row `k` read as it is now.
///
/// Left-looking: the row is held in registers, up to 48 columns at a time, while the other rows
/// are added to it, and stored once; a right-looking order (each finished row added to all later
/// rows) loads and stores every later row once per term instead, which the store port limits.
/// The additions happen in the same order either way, so the result is the same to the bit.
/// The work starts at the multiple of 4 at or below `lo` (whole vectors); the columns before
/// `lo` are computed and not stored.
#[inline(always)]
fn combine_rows<const FMA: bool>(
    x: &mut [f64],
    w: usize,
    i: usize,
    lo: usize,
    ks: std::ops::Range<usize>,
    coef: impl Fn(&[f64], usize) -> f64 + Copy,
    scale: f64,
) {
    // Rows of at most 8 columns (the wrench's six coupling rows as right-hand sides) in one
    // pass, all of the row's accumulators side by side (with the width a compile-time constant
    // there, the match folds away).
    if lo == 0 {
        match w {
            1 => return combine_columns::<1, FMA>(x, w, i, 0, 0, ks, coef, scale),
            2 => return combine_columns::<2, FMA>(x, w, i, 0, 0, ks, coef, scale),
            3 => return combine_columns::<3, FMA>(x, w, i, 0, 0, ks, coef, scale),
            4 => return combine_columns::<4, FMA>(x, w, i, 0, 0, ks, coef, scale),
            5 => return combine_columns::<5, FMA>(x, w, i, 0, 0, ks, coef, scale),
            6 => return combine_columns::<6, FMA>(x, w, i, 0, 0, ks, coef, scale),
            7 => return combine_columns::<7, FMA>(x, w, i, 0, 0, ks, coef, scale),
            8 => return combine_columns::<8, FMA>(x, w, i, 0, 0, ks, coef, scale),
            _ => {}
        }
    }
    let mut c0 = lo & !3;
    // Twelve (or eight) independent 4-wide accumulators with AVX2 hide the latency of the
    // multiply-adds (four would wait on it; with AVX-512, six 8-wide); the baseline's sixteen
    // 2-wide registers hold 16 columns.
    if FMA {
        while c0 + 48 <= w {
            combine_columns::<48, FMA>(x, w, i, c0, lo, ks.clone(), coef, scale);
            c0 += 48;
        }
        if c0 + 32 <= w {
            combine_columns::<32, FMA>(x, w, i, c0, lo, ks.clone(), coef, scale);
            c0 += 32;
        }
    }
    while c0 + 16 <= w {
        combine_columns::<16, FMA>(x, w, i, c0, lo, ks.clone(), coef, scale);
        c0 += 16;
    }
    if c0 + 8 <= w {
        combine_columns::<8, FMA>(x, w, i, c0, lo, ks.clone(), coef, scale);
        c0 += 8;
    }
    if c0 + 4 <= w {
        combine_columns::<4, FMA>(x, w, i, c0, lo, ks.clone(), coef, scale);
        c0 += 4;
    }
    // The last 1–3 columns in one pass.
    match w - c0 {
        0 => {}
        1 => combine_columns::<1, FMA>(x, w, i, c0, lo, ks, coef, scale),
        2 => combine_columns::<2, FMA>(x, w, i, c0, lo, ks, coef, scale),
        _ => combine_columns::<3, FMA>(x, w, i, c0, lo, ks, coef, scale),
    }
}

/// Columns `c0..c0 + V` of [`combine_rows`] (those at `lo` or after stored).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn combine_columns<const V: usize, const FMA: bool>(
    x: &mut [f64],
    w: usize,
    i: usize,
    c0: usize,
    lo: usize,
    ks: std::ops::Range<usize>,
    coef: impl Fn(&[f64], usize) -> f64,
    scale: f64,
) {
    use crate::simd::madd;
    let at = |r: usize| r * w + c0..r * w + c0 + V;
    let Some(Ok(row)) = x.get(at(i)).map(<[f64; V]>::try_from) else {
        return;
    };
    let mut acc = row;
    // Row k's columns from exact chunks of w: the same bounds at every k, checked before the loop.
    let cols = c0..c0 + V;
    for (k, xk) in ks.clone().zip(x.chunks_exact(w).skip(ks.start)) {
        let c = coef(x, k);
        if c != 0.0 {
            let Some(Ok(xk)) = xk.get(cols.clone()).map(<&[f64; V]>::try_from) else {
                continue;
            };
            for t in 0..V {
                acc[t] = madd::<FMA>(c, xk[t], acc[t]);
            }
        }
    }
    for v in acc.iter_mut() {
        *v *= scale;
    }
    if let Some(out) = x.get_mut(at(i)) {
        if c0 >= lo {
            out.copy_from_slice(&acc);
        } else {
            for (t, (o, v)) in out.iter_mut().zip(acc).enumerate() {
                if c0 + t >= lo {
                    *o = v;
                }
            }
        }
    }
}

/// Eigen-decomposition of the symmetric row-major m x m `a` (its contents are destroyed: its
/// first m entries are scratch): eigenvalues in `w` (ascending), orthonormal eigenvectors as the
/// rows of `v` (row k belongs to `w[k]`). Householder reduction to tridiagonal form, then the
/// implicit QL iteration with Wilkinson-type shifts (EISPACK's `tred2` and `tql2`, as in JAMA).
/// About 9 m³ operations, against the ~30 m³ of a cyclic Jacobi decomposition's ~8 sweeps, and
/// unit-stride inner loops: the storage below is `V` column-major, so that the eigenvectors
/// (`V`'s columns) come out as rows. Each eigenvalue gets at most 64 QL steps (the iteration
/// converges in 2–3 per eigenvalue; the cap only bounds the time for non-finite input, whose
/// output is then not finite but is never an infinite loop).
pub(crate) fn sym_eigen(a: &mut [f64], m: usize, v: &mut [f64], w: &mut [f64]) {
    if m == 0 {
        return;
    }
    // V(i, j) at v[j * m + i]; A is symmetric, so copying it row-major is the same.
    v[..m * m].copy_from_slice(&a[..m * m]);
    let e = &mut a[..m];
    let d = &mut w[..m];
    let ix = |i: usize, j: usize| j * m + i;
    tred2_reduce(v, d, e, m);
    tred2_accumulate(v, d, e, m, ix);
    tql(v, d, e, m, ix);
}

/// The smallest and the largest eigenvalue of the symmetric row-major m x m `a` (destroyed) and a
/// unit eigenvector of each (`v_lo`, `v_hi`); `work` (at least 7 m) is scratch.
/// - The Householder reduction of [`sym_eigen`] to a tridiagonal `T = Qᵀ A Q`, scaled to norm ~1
///   (no overflow below).
/// - The eigenvalues: Laguerre's iteration on T's characteristic polynomial (its three-term
///   recurrence, with the first and second derivatives) from outside T's Gershgorin interval.
///   For a polynomial whose roots are all real it converges monotonically to the adjacent root,
///   cubically for a simple one: a few steps of O(m) multiply-adds each instead of the QL
///   iteration's m² rotations (two dependent divisions and a square root each). T is split where
///   a subdiagonal entry is negligible (a repeated eigenvalue makes it reducible).
/// - The vectors: inverse iteration on T shifted `δ = 1e-10` (relative) beyond each eigenvalue, so
///   that `T - (λ - δ) I` (or `(λ + δ) I - T`) is positive definite: its LDLᵀ needs no pivoting,
///   and each iteration shrinks the other components by `δ / (δ + gap)` (three iterations from a
///   fixed start; a cluster closer than δ gives a vector of its span); then `x = Q y` from the
///   stored Householder vectors, O(m²).
///
/// Returns NaNs for non-finite input (and the first unit vectors).
pub(crate) fn sym_extremes(
    a: &mut [f64],
    m: usize,
    work: &mut [f64],
    v_lo: &mut [f64],
    v_hi: &mut [f64],
) -> (f64, f64) {
    if m == 0 || work.len() < 7 * m || v_lo.len() < m || v_hi.len() < m || a.len() < m * m {
        return (f64::NAN, f64::NAN);
    }
    let (t, rest) = work.split_at_mut(3 * m);
    let (piv_lo, rest) = rest.split_at_mut(m);
    let (piv_hi, rest) = rest.split_at_mut(m);
    let (mult_lo, rest) = rest.split_at_mut(m);
    let mult_hi = &mut rest[..m];
    let scale = match Tridiagonal::reduce(a, m, t) {
        Ok(scale) => scale,
        Err(x) => {
            for v in [&mut v_lo[..m], &mut v_hi[..m]] {
                unit(v);
            }
            return (x, x);
        }
    };
    let tri = Tridiagonal::of(t, m);
    let (lo, hi) = tri.extreme_eigenvalues();
    // The two vectors side by side (each a chain of dependent operations, so two take about the
    // time of one; each gets the operations it would alone).
    tri.factor_shifted(lo - 1e-10, 1.0, piv_lo, mult_lo);
    tri.factor_shifted(hi + 1e-10, -1.0, piv_hi, mult_hi);
    let (v_lo, v_hi) = (&mut v_lo[..m], &mut v_hi[..m]);
    for (i, (x, y)) in v_lo.iter_mut().zip(v_hi.iter_mut()).enumerate() {
        *x = 1.0 + (i as f64 * 0.618_033_988_749_895).fract();
        *y = *x;
    }
    for _ in 0..3 {
        solve_shifted_pair([piv_lo, piv_hi], [mult_lo, mult_hi], [v_lo, v_hi]);
        normalize(v_lo);
        normalize(v_hi);
    }
    tri.back_transform_pair(a, [v_lo, v_hi]);
    normalize(v_lo);
    normalize(v_hi);
    (lo * scale, hi * scale)
}

/// What [`sym_low_space`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Truncation {
    /// `k` eigenvalues below the cut, an orthonormal basis of their invariant subspace in the
    /// first k rows of `basis`; λ_min and λ_max.
    Low { lo: f64, hi: f64, k: usize },
    /// The whole eigen-decomposition, as [`sym_eigen`] gives it: the eigenvalues ascending in
    /// `eval`, the eigenvectors as the rows of `basis` (m x m).
    Whole,
    /// Non-finite or zero input, or too little scratch: nothing computed.
    Failed,
}

/// Eigenvalues of the symmetric row-major m x m `a` (destroyed) below `rel_cut` times the
/// largest, and an orthonormal basis of their invariant subspace ([`Truncation::Low`]); `work`
/// (at least 6 m) is scratch. This is what a truncated pseudo-inverse needs,
/// `A⁺ = (A + λ_max V Vᵀ)⁻¹ (I - V Vᵀ)` ([`deflated_solve`]: the eigenvalues below the cut moved
/// above all the others, their directions projected out), without the whole eigen-decomposition
/// of [`sym_eigen`]:
/// - the reduction and the extreme eigenvalues of [`sym_extremes`];
/// - k by the Sturm sequence of T at the cut (the signs of the pivots of `T - cut I = L D Lᵀ`,
///   Sylvester's law of inertia);
/// - the subspace by inverse iteration on k vectors at once with T shifted just below its
///   spectrum (`T - (λ_min - 1e-12) I`, positive definite: LDLᵀ without pivoting), orthonormalised
///   after each step, until its invariance residual `‖T W - W Wᵀ T W‖` stops shrinking below
///   1e-14 (T scaled to norm ~1; the angle to the invariant subspace is about residual / gap):
///   each step shrinks the components outside it by `(λ_k - λ_min + δ) / (λ_{k+1} - λ_min + δ)`,
///   so a structural lack of rank (λ ≈ 0) takes two or three steps;
/// - `W` transformed back by the Householder vectors.
///
/// When an eigenvalue lies within 4x above the cut, or the iteration would not converge within
/// [`LOW_SPACE_STEPS`] steps (the two sides barely separate), or more than half the eigenvalues
/// are below the cut, the same reduction is carried on to the whole decomposition (`tred2`'s accumulation
/// and `tql2`: [`Truncation::Whole`], `eval` at least m).
pub(crate) fn sym_low_space(
    a: &mut [f64],
    m: usize,
    rel_cut: f64,
    work: &mut [f64],
    basis: &mut [f64],
    eval: &mut [f64],
) -> Truncation {
    if m == 0
        || work.len() < 6 * m
        || a.len() < m * m
        || basis.len() < m * m
        || eval.len() < m
        || rel_cut.is_nan()
        || rel_cut < 0.0
    {
        return Truncation::Failed;
    }
    let (t, rest) = work.split_at_mut(3 * m);
    let (piv, rest) = rest.split_at_mut(m);
    let (mult, rest) = rest.split_at_mut(m);
    let tw = &mut rest[..m];
    let Ok(scale) = Tridiagonal::reduce(a, m, t) else {
        return Truncation::Failed;
    };
    let tri = Tridiagonal::of(t, m);
    let (lo, hi) = tri.extreme_eigenvalues();
    let k = tri.count_below(rel_cut * hi);
    if k == 0 {
        return Truncation::Low { lo: lo * scale, hi: hi * scale, k: 0 };
    }
    // More than half below, or an eigenvalue within 4x above the cut (each step would shrink
    // the rest by 1/4 at best): the whole decomposition at once.
    if 2 * k > m || tri.count_below(4.0 * rel_cut * hi) > k {
        whole_from_reduced(a, m, t, scale, basis, eval);
        return Truncation::Whole;
    }
    let w = &mut basis[..k * m];
    tri.factor_shifted(lo - 1e-12, 1.0, piv, mult);
    for (j, row) in w.chunks_exact_mut(m).enumerate() {
        for (i, x) in row.iter_mut().enumerate() {
            *x = 1.0 + ((i + 7 * j) as f64 * 0.618_033_988_749_895).fract();
        }
    }
    orthonormalize(w, m);
    let (mut converged, mut prev) = (false, f64::INFINITY);
    for step in 0..LOW_SPACE_STEPS {
        for row in w.chunks_exact_mut(m) {
            solve_shifted(piv, mult, row);
        }
        orthonormalize(w, m);
        // ‖T W - W Wᵀ T W‖_F² column by column.
        let mut res = 0.0;
        for j in 0..k {
            tri.mul(&w[j * m..(j + 1) * m], tw);
            for l in 0..k {
                let c = dot(&w[l * m..(l + 1) * m], tw);
                for (y, x) in tw.iter_mut().zip(&w[l * m..(l + 1) * m]) {
                    *y -= c * x;
                }
            }
            res += dot(tw, tw);
        }
        // Until the residual stops shrinking (rounding's floor, ~1e-15) below 1e-14: the
        // subspace's angle to the invariant one is about residual / gap.
        converged = res <= 1e-28;
        if converged && (res == 0.0 || res > 0.25 * prev) {
            break;
        }
        // Shrinking too slowly to get there (an eigenvalue close above the cut): give up early,
        // the caller's whole decomposition then costs the same as without this attempt.
        if !converged && step >= 1 && res > 1e-28 * (prev / res).powi((LOW_SPACE_STEPS - 1 - step) as i32) {
            break;
        }
        prev = res;
    }
    if !converged {
        whole_from_reduced(a, m, t, scale, basis, eval);
        return Truncation::Whole;
    }
    for row in w.chunks_exact_mut(m) {
        tri.back_transform(a, row);
    }
    orthonormalize(w, m);
    Truncation::Low { lo: lo * scale, hi: hi * scale, k }
}

/// [`sym_eigen`]'s result from the reduction of [`Tridiagonal::reduce`] (`a` reduced, `t` its
/// `[d | e | hs]` scaled by 1 / `scale`): `tred2`'s accumulation and `tql2`, vectors as the rows
/// of `v`, eigenvalues ascending in `w`.
fn whole_from_reduced(a: &[f64], m: usize, t: &mut [f64], scale: f64, v: &mut [f64], w: &mut [f64]) {
    let ix = |i: usize, j: usize| j * m + i;
    let (d, rest) = t.split_at_mut(m);
    let (e, hs) = rest.split_at_mut(m);
    v[..m * m].copy_from_slice(&a[..m * m]);
    d.copy_from_slice(&hs[..m]);
    for x in e.iter_mut() {
        *x *= scale;
    }
    tred2_accumulate(v, d, e, m, ix);
    tql(v, d, e, m, ix);
    w[..m].copy_from_slice(d);
}

/// The truncated pseudo-inverse's solution `x = G⁺ b` of the symmetric positive semi-definite
/// row-major m x m `g` from the basis `V` (k rows of length m, orthonormal) of its eigenvalues
/// below the cut ([`sym_low_space`]): `x = (G + c V Vᵀ)⁻¹ (I - V Vᵀ) b` with `c` = λ_max, so that
/// the matrix factored has its eigenvalues in `[cut, 2 λ_max]` (condition at most 2 / rel_cut);
/// `x` holds `b` on entry. `l` (m x m) is scratch. False (x unspecified) if that matrix is not
/// positive definite, which `V` from [`sym_low_space`] rules out but for rounding.
pub(crate) fn deflated_solve(g: &[f64], m: usize, c: f64, basis: &[f64], l: &mut [f64], x: &mut [f64]) -> bool {
    let l = &mut l[..m * m];
    l.copy_from_slice(&g[..m * m]);
    let x = &mut x[..m];
    for v in basis.chunks_exact(m) {
        for (i, &vi) in v.iter().enumerate() {
            let cv = c * vi;
            for (y, &vj) in l[i * m..(i + 1) * m].iter_mut().zip(v) {
                *y += cv * vj;
            }
        }
        let p = dot(v, x);
        for (y, &vi) in x.iter_mut().zip(v) {
            *y -= p * vi;
        }
    }
    if !cholesky(l, m) {
        return false;
    }
    chol_solve(l, m, x);
    all_finite(x)
}

/// Steps of the subspace iteration of [`sym_low_space`] before it gives up.
pub(crate) const LOW_SPACE_STEPS: usize = 16;

/// The first unit vector.
fn unit(v: &mut [f64]) {
    v.fill(0.0);
    if let Some(x) = v.first_mut() {
        *x = 1.0;
    }
}

/// Modified Gram–Schmidt on the rows (length m) of `w`, in order.
fn orthonormalize(w: &mut [f64], m: usize) {
    for j in 0..w.len() / m {
        let (done, rest) = w.split_at_mut(j * m);
        let row = &mut rest[..m];
        for prev in done.chunks_exact(m) {
            let c = dot(prev, row);
            for (x, p) in row.iter_mut().zip(prev) {
                *x -= c * p;
            }
        }
        normalize(row);
    }
}

/// [`solve_shifted`] for two factors and two vectors, interleaved (the same operations for each).
#[inline(always)]
fn solve_shifted_pair(piv: [&[f64]; 2], mult: [&[f64]; 2], v: [&mut [f64]; 2]) {
    let [v0, v1] = v;
    let m = v0.len();
    let ([p0, p1], [l0, l1]) = (piv, mult);
    if v1.len() != m || [p0.len(), p1.len(), l0.len(), l1.len()].iter().any(|&l| l < m) {
        return;
    }
    for k in 1..m {
        v0[k] -= l0[k] * v0[k - 1];
        v1[k] -= l1[k] * v1[k - 1];
    }
    for k in 0..m {
        v0[k] /= p0[k];
        v1[k] /= p1[k];
    }
    for k in (0..m.saturating_sub(1)).rev() {
        v0[k] -= l0[k + 1] * v0[k + 1];
        v1[k] -= l1[k + 1] * v1[k + 1];
    }
}

/// Solves `L D Lᵀ v = v` in place for the factor of [`Tridiagonal::factor_shifted`].
#[inline(always)]
fn solve_shifted(piv: &[f64], mult: &[f64], v: &mut [f64]) {
    let m = v.len();
    for k in 1..m {
        v[k] -= mult[k] * v[k - 1];
    }
    for (x, p) in v.iter_mut().zip(piv.iter()) {
        *x /= p;
    }
    for k in (0..m.saturating_sub(1)).rev() {
        v[k] -= mult[k + 1] * v[k + 1];
    }
}

/// The symmetric tridiagonal `T = Qᵀ A Q / scale` of the Householder reduction of
/// [`sym_extremes`] and [`sym_low_space`]: diagonal `d`, subdiagonal `e[1..]` (`e[0] = 0`), and
/// the reflectors' scalars `hs` (their vectors stay in the reduced matrix's storage).
struct Tridiagonal<'t> {
    d: &'t [f64],
    e: &'t [f64],
    hs: &'t [f64],
}

impl<'t> Tridiagonal<'t> {
    /// Reduces the symmetric row-major m x m `a` in place, into `t = [d | e | hs]` (3 m), and
    /// scales T to norm ~1 (its largest Gershgorin row sum); the scale, or `Err` with the value
    /// of every eigenvalue when there is nothing to scale: 0 for a zero matrix, NaN for
    /// non-finite input.
    fn reduce(a: &mut [f64], m: usize, t: &mut [f64]) -> Result<f64, f64> {
        let (d, rest) = t.split_at_mut(m);
        let (e, hs) = rest.split_at_mut(m);
        let hs = &mut hs[..m];
        let ix = |i: usize, j: usize| j * m + i;
        tred2_reduce(a, d, e, m);
        // The reflectors' scalars (d[i] = h_i after step i), then T's diagonal (left on V's: step
        // i transforms the leading i x i block only).
        hs.copy_from_slice(d);
        for (i, x) in d.iter_mut().enumerate() {
            *x = a[ix(i, i)];
        }
        e[0] = 0.0;
        // (`f64::max` drops NaN: a non-finite entry is looked for first.)
        let finite = all_finite(d) && all_finite(e);
        let scale = (0..m).map(|i| d[i].abs() + e[i].abs() + e.get(i + 1).map_or(0.0, |x| x.abs())).fold(0.0, f64::max);
        if !(finite && scale > 0.0 && scale.is_finite()) {
            return Err(if finite && scale == 0.0 { 0.0 } else { f64::NAN });
        }
        let inv = 1.0 / scale;
        for x in d.iter_mut().chain(e.iter_mut()) {
            *x *= inv;
        }
        Ok(scale)
    }

    /// The reduction's result in `t` ([`Tridiagonal::reduce`]).
    fn of(t: &'t [f64], m: usize) -> Self {
        Tridiagonal { d: &t[..m], e: &t[m..2 * m], hs: &t[2 * m..3 * m] }
    }

    /// The smallest and the largest eigenvalue (Laguerre's iteration per unreduced block).
    fn extreme_eigenvalues(&self) -> (f64, f64) {
        let (d, e, m) = (self.d, self.e, self.d.len());
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut start = 0;
        for i in 1..=m {
            if i < m && e[i].abs() > f64::EPSILON * (d[i - 1].abs() + d[i].abs()).max(f64::EPSILON) {
                continue;
            }
            // The unreduced block start..i (its e[start] couples it to nothing).
            let (bd, be) = (&d[start..i], &e[start..i]);
            let (glo, ghi) = (0..bd.len()).fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), k| {
                let r = if k > 0 { be[k].abs() } else { 0.0 } + be.get(k + 1).map_or(0.0, |x| x.abs());
                (l.min(bd[k] - r), h.max(bd[k] + r))
            });
            let [l, h] = laguerre_pair(bd, be, [glo, ghi]);
            lo = lo.min(l);
            hi = hi.max(h);
            start = i;
        }
        (lo, hi)
    }

    /// The number of eigenvalues below `x`: the negative pivots of `T - x I = L D Lᵀ` (a zero
    /// pivot replaced by a tiny negative one, as in LAPACK's `dstebz`).
    fn count_below(&self, x: f64) -> usize {
        let (d, e) = (self.d, self.e);
        let pivmin = f64::MIN_POSITIVE / f64::EPSILON;
        let mut count = 0;
        let mut q = 1.0;
        for (k, &dk) in d.iter().enumerate() {
            let c = if k > 0 { e[k] * e[k] / q } else { 0.0 };
            q = dk - x - c;
            if q.abs() < pivmin {
                q = -pivmin;
            }
            count += usize::from(q < 0.0);
        }
        count
    }

    /// `B = sign (T - shift I) = L D Lᵀ` (no pivoting: the caller shifts B to be positive
    /// definite): pivots `D_k` in `piv`, multipliers `l_k = c_k / D_{k-1}` in `mult`.
    fn factor_shifted(&self, shift: f64, sign: f64, piv: &mut [f64], mult: &mut [f64]) {
        let (d, e) = (self.d, self.e);
        piv[0] = sign * (d[0] - shift);
        mult[0] = 0.0;
        for k in 1..d.len() {
            let c = sign * e[k];
            mult[k] = c / piv[k - 1];
            piv[k] = sign * (d[k] - shift) - mult[k] * c;
        }
    }

    /// `y = T x`.
    fn mul(&self, x: &[f64], y: &mut [f64]) {
        let (d, e, m) = (self.d, self.e, self.d.len());
        for k in 0..m {
            let mut s = d[k] * x[k];
            if k > 0 {
                s += e[k] * x[k - 1];
            }
            if k + 1 < m {
                s += e[k + 1] * x[k + 1];
            }
            y[k] = s;
        }
    }

    /// [`Tridiagonal::back_transform`] of two vectors, interleaved (each reflector read once; the
    /// same operations for each vector).
    fn back_transform_pair(&self, a: &[f64], v: [&mut [f64]; 2]) {
        let m = self.d.len();
        let [v0, v1] = v;
        if v0.len() < m || v1.len() < m || a.len() < m * m {
            return;
        }
        for i in 1..m {
            let h = self.hs[i];
            if h != 0.0 {
                let u = &a[i * m..i * m + i];
                let (g0, g1) = (dot(u, &v0[..i]) / h, dot(u, &v1[..i]) / h);
                for ((x, y), u) in v0[..i].iter_mut().zip(v1[..i].iter_mut()).zip(u) {
                    *x -= g0 * u;
                    *y -= g1 * u;
                }
            }
        }
    }

    /// `x = Q y` in place, `Q = P_{m-1} ⋯ P_1`, `P_i = I - u_i u_iᵀ / h_i` with `u_i` in column i
    /// (rows < i) of the reduced `a`.
    fn back_transform(&self, a: &[f64], v: &mut [f64]) {
        let m = self.d.len();
        for i in 1..m {
            let h = self.hs[i];
            if h != 0.0 {
                let u = &a[i * m..i * m + i];
                let g = dot(u, &v[..i]) / h;
                for (x, u) in v[..i].iter_mut().zip(u) {
                    *x -= g * u;
                }
            }
        }
    }
}

/// `v / ‖v‖` in place, or the first unit vector when the norm is zero or not finite; returns the
/// norm. One division, then multiplications (a division per entry costs as much as the rest).
#[inline(always)]
pub(crate) fn normalize(v: &mut [f64]) -> f64 {
    let n = dot(v, v).sqrt();
    if n > 0.0 && n.is_finite() {
        let inv = 1.0 / n;
        for x in v.iter_mut() {
            *x *= inv;
        }
    } else {
        v.fill(0.0);
        v[0] = 1.0;
    }
    n
}

/// [`char_poly`] at two points in one pass (two independent chains side by side; each point's
/// operations are those of [`char_poly`]).
#[inline(always)]
fn char_poly_pair(d: &[f64], e: &[f64], x: [f64; 2]) -> [(f64, f64, f64); 2] {
    let (mut p0, mut p1) = ([1.0; 2], [d[0] - x[0], d[0] - x[1]]);
    let (mut q0, mut q1) = ([0.0; 2], [-1.0; 2]);
    let (mut r0, mut r1) = ([0.0; 2], [0.0; 2]);
    for k in 1..d.len() {
        let b = e[k] * e[k];
        for s in 0..2 {
            let a = d[k] - x[s];
            let p2 = a * p1[s] - b * p0[s];
            let q2 = a * q1[s] - p1[s] - b * q0[s];
            let r2 = a * r1[s] - 2.0 * q1[s] - b * r0[s];
            (p0[s], p1[s], q0[s], q1[s], r0[s], r1[s]) = (p1[s], p2, q1[s], q2, r1[s], r2);
        }
    }
    [(p1[0], q1[0], r1[0]), (p1[1], q1[1], r1[1])]
}

/// [`laguerre`] from two starting points at once (for T's smallest and largest eigenvalue from
/// below and above its spectrum), the two iterations interleaved: each is latency-bound, a chain
/// of dependent multiply-adds, so two take about the time of one. Each point gets the steps
/// [`laguerre`] gives it (the same operations: the same bits).
#[inline(always)]
fn laguerre_pair(d: &[f64], e: &[f64], x0: [f64; 2]) -> [f64; 2] {
    if d.len() == 1 {
        return [d[0]; 2];
    }
    let n = d.len() as f64;
    let mut x = x0;
    let mut live = [true; 2];
    for _ in 0..64 {
        if live == [false; 2] {
            break;
        }
        let polys = char_poly_pair(d, e, x);
        for ((x, live), poly) in x.iter_mut().zip(live.iter_mut()).zip(polys) {
            if !*live {
                continue;
            }
            match laguerre_step(n, poly) {
                Some(step) => {
                    *x -= step;
                    if step.abs() <= 2.0 * f64::EPSILON {
                        *live = false;
                    }
                }
                None => *live = false,
            }
        }
    }
    x
}

/// Laguerre's step `n / (G ± sqrt((n - 1)(n H - G²)))` for a polynomial of degree n from its
/// value and first two derivatives at x (`G = p'/p`, `H = G² - p''/p`, the sign that makes the
/// denominator largest); `None` at a root or where the step is not defined.
#[inline(always)]
fn laguerre_step(n: f64, (p, dp, ddp): (f64, f64, f64)) -> Option<f64> {
    if p == 0.0 || !p.is_finite() {
        return None;
    }
    let g = dp / p;
    let h = g * g - ddp / p;
    let disc = ((n - 1.0) * (n * h - g * g)).max(0.0).sqrt();
    let den = if g >= 0.0 { g + disc } else { g - disc };
    if den == 0.0 || !den.is_finite() {
        return None;
    }
    Some(n / den)
}

/// `sqrt(a² + b²)`: the direct formula where its sum is a normal number, else `f64::hypot`
/// (which scales against overflow and underflow, at ~10x the time: the QL iteration calls it
/// m² times).
#[inline(always)]
fn hypot(a: f64, b: f64) -> f64 {
    let s = a * a + b * b;
    if s.is_normal() { s.sqrt() } else { a.hypot(b) }
}

/// Householder reduction of the symmetric n x n `v` (column-major; only its lower triangle is
/// read) to tridiagonal form (the first half of EISPACK's `tred2`): the subdiagonal in `e[1..]`,
/// the Householder vectors in `v` (u_i in column i, rows < i), their scalars in `d[1..]`, T's
/// diagonal on `v`'s, and `v`'s row i zero left of the diagonal (what [`tred2_accumulate`] and
/// [`Tridiagonal::back_transform`] read).
///
/// The same operations in the same order as `tred2`, so the same bits, but with the active
/// block kept whole (both triangles, mirrored from the lower one first; the rank-2 update keeps
/// it exactly symmetric, since `u_j q_k + q_j u_k` is the same sum either way round): the product
/// `p = A u` is then a sum of A's columns, `p_j += A_jk u_k` for k ascending — `tred2`'s order,
/// which reads column j below the diagonal and row j left of it — with unit stride and no chain
/// of dependent additions, and the next step's row is the column above the diagonal.
#[inline(always)]
fn tred2_reduce(v: &mut [f64], d: &mut [f64], e: &mut [f64], n: usize) {
    if n == 0 || v.len() < n * n || d.len() < n || e.len() < n {
        return;
    }
    for j in 0..n {
        for k in j + 1..n {
            v[k * n + j] = v[j * n + k];
        }
    }
    for i in (1..n).rev() {
        let (head, tail) = v.split_at_mut(i * n);
        // Row i left of the diagonal, which is column i above it: u_i is formed in place.
        let x = &mut tail[..i];
        let scale: f64 = x.iter().map(|x| x.abs()).sum();
        let mut h = 0.0;
        if scale == 0.0 {
            e[i] = x[i - 1];
            x.fill(0.0);
        } else {
            let inv = 1.0 / scale;
            for x in x.iter_mut() {
                *x *= inv;
                h += *x * *x;
            }
            let f = x[i - 1];
            let mut g = h.sqrt();
            if f > 0.0 {
                g = -g;
            }
            e[i] = scale * g;
            h -= f * g;
            x[i - 1] = f - g;
            let u = &*x;
            // p = A u / h (in e[..i]), A the active i x i block, by columns.
            // Four rows at a time, held in registers over all i columns.
            let p = &mut e[..i];
            let mut r = 0;
            while r + 4 <= i {
                let mut acc = [0.0; 4];
                for (col, &uk) in head.chunks_exact(n).zip(u) {
                    for (acc, &a) in acc.iter_mut().zip(&col[r..r + 4]) {
                        *acc += a * uk;
                    }
                }
                p[r..r + 4].copy_from_slice(&acc);
                r += 4;
            }
            for (r, p) in p.iter_mut().enumerate().skip(r) {
                let mut acc = 0.0;
                for (col, &uk) in head.chunks_exact(n).zip(u) {
                    acc += col[r] * uk;
                }
                *p = acc;
            }
            let inv = 1.0 / h;
            let mut f = 0.0;
            for (p, &u) in p.iter_mut().zip(u) {
                *p *= inv;
                f += *p * u;
            }
            let hh = f / (h + h);
            for (p, &u) in p.iter_mut().zip(u) {
                *p -= hh * u;
            }
            // A -= u qᵀ + q uᵀ with q in e[..i].
            let q = &*p;
            for (col, (&uj, &qj)) in head.chunks_exact_mut(n).zip(u.iter().zip(q)) {
                for ((a, &qk), &uk) in col[..i].iter_mut().zip(q).zip(u) {
                    *a -= uj * qk + qj * uk;
                }
            }
        }
        for col in head.chunks_exact_mut(n) {
            col[i] = 0.0;
        }
        d[i] = h;
    }
    d[0] = v[0];
}

/// The second half of `tred2`: `V` becomes the accumulated orthogonal transformation, the
/// tridiagonal matrix's diagonal goes to `d`.
#[inline(always)]
fn tred2_accumulate(v: &mut [f64], d: &mut [f64], e: &mut [f64], n: usize, ix: impl Fn(usize, usize) -> usize) {
    for i in 0..n - 1 {
        v[ix(n - 1, i)] = v[ix(i, i)];
        v[ix(i, i)] = 1.0;
        let h = d[i + 1];
        if h != 0.0 {
            for k in 0..=i {
                d[k] = v[ix(k, i + 1)] / h;
            }
            for j in 0..=i {
                let g: f64 = (0..=i).map(|k| v[ix(k, i + 1)] * v[ix(k, j)]).sum();
                for k in 0..=i {
                    v[ix(k, j)] -= g * d[k];
                }
            }
        }
        for k in 0..=i {
            v[ix(k, i + 1)] = 0.0;
        }
    }
    for j in 0..n {
        d[j] = v[ix(n - 1, j)];
        v[ix(n - 1, j)] = 0.0;
    }
    v[ix(n - 1, n - 1)] = 1.0;
    e[0] = 0.0;
}

/// Implicit QL on the tridiagonal `d`, `e` (EISPACK's `tql2`), accumulating into `V`; then
/// sorted by ascending eigenvalue.
#[inline(always)]
fn tql(v: &mut [f64], d: &mut [f64], e: &mut [f64], n: usize, ix: impl Fn(usize, usize) -> usize) {
    for i in 1..n {
        e[i - 1] = e[i];
    }
    e[n - 1] = 0.0;
    let mut f = 0.0;
    let mut tst1: f64 = 0.0;
    let eps = f64::EPSILON;
    for l in 0..n {
        tst1 = tst1.max(d[l].abs() + e[l].abs());
        // The first negligible subdiagonal entry at or after l (e[n-1] = 0 ends the search).
        let mut mm = l;
        while mm + 1 < n && (e[mm].abs() > eps * tst1 || e[mm].is_nan()) {
            mm += 1;
        }
        if mm > l {
            for _ in 0..64 {
                let mut g = d[l];
                let mut p = (d[l + 1] - g) / (2.0 * e[l]);
                let mut r = hypot(p, 1.0);
                if p < 0.0 {
                    r = -r;
                }
                d[l] = e[l] / (p + r);
                d[l + 1] = e[l] * (p + r);
                let dl1 = d[l + 1];
                let mut h = g - d[l];
                for x in d[l + 2..n].iter_mut() {
                    *x -= h;
                }
                f += h;
                p = d[mm];
                let (mut c, mut c2, mut c3) = (1.0, 1.0, 1.0);
                let el1 = e[l + 1];
                let (mut s, mut s2) = (0.0, 0.0);
                for i in (l..mm).rev() {
                    c3 = c2;
                    c2 = c;
                    s2 = s;
                    g = c * e[i];
                    h = c * p;
                    r = hypot(p, e[i]);
                    e[i + 1] = s * r;
                    let inv = 1.0 / r;
                    s = e[i] * inv;
                    c = p * inv;
                    p = c * d[i] - s * g;
                    d[i + 1] = h + s * (c * g + s * d[i]);
                    let (ci, ci1) = (ix(0, i), ix(0, i + 1));
                    for k in 0..n {
                        let h = v[ci1 + k];
                        v[ci1 + k] = s * v[ci + k] + c * h;
                        v[ci + k] = c * v[ci + k] - s * h;
                    }
                }
                p = -s * s2 * c3 * el1 * e[l] / dl1;
                e[l] = s * p;
                d[l] = c * p;
                if e[l].abs() <= eps * tst1 || e[l].is_nan() {
                    break;
                }
            }
        }
        d[l] += f;
        e[l] = 0.0;
    }
    // Selection sort of the eigenpairs (V's columns are contiguous).
    for i in 0..n.saturating_sub(1) {
        let mut k = i;
        for j in i + 1..n {
            if d[j] < d[k] {
                k = j;
            }
        }
        if k != i {
            d.swap(i, k);
            for r in 0..n {
                v.swap(ix(r, i), ix(r, k));
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// `tred2`'s reduction as EISPACK (and JAMA) write it, the lower triangle only: the order of
    /// operations [`tred2_reduce`] keeps.
    fn tred2_reduce_eispack(v: &mut [f64], d: &mut [f64], e: &mut [f64], n: usize, ix: impl Fn(usize, usize) -> usize) {
        for j in 0..n {
            d[j] = v[ix(n - 1, j)];
        }
        for i in (1..n).rev() {
            let scale: f64 = d[..i].iter().map(|x| x.abs()).sum();
            let mut h = 0.0;
            if scale == 0.0 {
                e[i] = d[i - 1];
                for j in 0..i {
                    d[j] = v[ix(i - 1, j)];
                    v[ix(i, j)] = 0.0;
                    v[ix(j, i)] = 0.0;
                }
            } else {
                let inv = 1.0 / scale;
                for x in d[..i].iter_mut() {
                    *x *= inv;
                    h += *x * *x;
                }
                let mut f = d[i - 1];
                let mut g = h.sqrt();
                if f > 0.0 {
                    g = -g;
                }
                e[i] = scale * g;
                h -= f * g;
                d[i - 1] = f - g;
                e[..i].fill(0.0);
                for j in 0..i {
                    f = d[j];
                    v[ix(j, i)] = f;
                    g = e[j] + v[ix(j, j)] * f;
                    for k in j + 1..i {
                        g += v[ix(k, j)] * d[k];
                        e[k] += v[ix(k, j)] * f;
                    }
                    e[j] = g;
                }
                f = 0.0;
                let inv = 1.0 / h;
                for j in 0..i {
                    e[j] *= inv;
                    f += e[j] * d[j];
                }
                let hh = f / (h + h);
                for j in 0..i {
                    e[j] -= hh * d[j];
                }
                for j in 0..i {
                    let (f, g) = (d[j], e[j]);
                    for k in j..i {
                        v[ix(k, j)] -= f * e[k] + g * d[k];
                    }
                    d[j] = v[ix(i - 1, j)];
                    v[ix(i, j)] = 0.0;
                }
            }
            d[i] = h;
        }
    }

    /// `det(T - x I)` and its first two derivatives for the symmetric tridiagonal `T` (diagonal `d`,
    /// subdiagonal `e[1..]`), by the three-term recurrence.
    fn char_poly(d: &[f64], e: &[f64], x: f64) -> (f64, f64, f64) {
        let (mut p0, mut p1) = (1.0, d[0] - x);
        let (mut q0, mut q1) = (0.0, -1.0);
        let (mut r0, mut r1) = (0.0, 0.0);
        for k in 1..d.len() {
            let (a, b) = (d[k] - x, e[k] * e[k]);
            let p2 = a * p1 - b * p0;
            let q2 = a * q1 - p1 - b * q0;
            let r2 = a * r1 - 2.0 * q1 - b * r0;
            (p0, p1, q0, q1, r0, r1) = (p1, p2, q1, q2, r1, r2);
        }
        (p1, q1, r1)
    }

    /// The eigenvalue of `T` ([`char_poly`]) adjacent to `x0`, for `x0` outside the spectrum:
    /// Laguerre's iteration, at most 64 steps, until a step is below 2 ε (T has norm ~1).
    fn laguerre(d: &[f64], e: &[f64], x0: f64) -> f64 {
        if d.len() == 1 {
            return d[0];
        }
        let n = d.len() as f64;
        let mut x = x0;
        for _ in 0..64 {
            let Some(step) = laguerre_step(n, char_poly(d, e, x)) else {
                break;
            };
            x -= step;
            if step.abs() <= 2.0 * f64::EPSILON {
                break;
            }
        }
        x
    }

    /// Uniform numbers in [-1, 1) from a fixed seed (xorshift64).
    pub(crate) fn numbers(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    /// A random symmetric positive definite m x m matrix `BᵀB + I`, row-major.
    fn spd(m: usize, seed: u64) -> Vec<f64> {
        let mut r = numbers(seed);
        let b: Vec<f64> = (0..m * m).map(|_| r()).collect();
        let mut a = vec![0.0; m * m];
        for i in 0..m {
            for j in 0..m {
                a[i * m + j] =
                    (0..m).map(|k| b[k * m + i] * b[k * m + j]).sum::<f64>() + if i == j { 1.0 } else { 0.0 };
            }
        }
        a
    }

    /// `U` (upper triangle, true diagonal) from the factor of [`cholesky`].
    fn factor_u(f: &[f64], m: usize) -> Vec<f64> {
        let mut u = vec![0.0; m * m];
        for i in 0..m {
            u[i * m + i] = 1.0 / f[i * m + i];
            for j in i + 1..m {
                u[i * m + j] = f[i * m + j];
            }
        }
        u
    }

    #[test]
    fn all_finite_finds_any_non_finite_entry() {
        for n in 0..=13 {
            let xs: Vec<f64> = (0..n).map(|i| (i as f64 - 6.0) * 1e300).collect();
            assert!(all_finite(&xs), "n = {n}");
            for k in 0..n {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut ys = xs.clone();
                    ys[k] = bad;
                    assert!(!all_finite(&ys), "n = {n}, entry {k} = {bad}");
                }
            }
        }
        assert!(all_finite(&[f64::MAX, -f64::MAX, f64::MIN_POSITIVE, 5e-324, -0.0]));
    }

    #[test]
    fn cholesky_reconstructs_the_matrix_and_leaves_the_lower_triangle() {
        for m in 1..=26 {
            let a = spd(m, 7 + m as u64);
            for fma in [false, true] {
                let mut f = a.clone();
                let ok = if fma { cholesky_k::<true>(&mut f, m) } else { cholesky(&mut f, m) };
                assert!(ok, "m = {m}");
                let u = factor_u(&f, m);
                for i in 0..m {
                    for j in 0..m {
                        let utu: f64 = (0..m).map(|k| u[k * m + i] * u[k * m + j]).sum();
                        assert!((utu - a[i * m + j]).abs() <= 1e-12 * (1.0 + a[i * m + i]), "m = {m} ({i}, {j})");
                        if j < i {
                            assert_eq!(f[i * m + j], a[i * m + j], "m = {m}: lower triangle changed at ({i}, {j})");
                        }
                    }
                }
            }
        }
        let mut not_pd = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky(&mut not_pd, 2));
        assert!(!cholesky_k::<true>(&mut [1.0, 0.0, 0.0, f64::NAN], 2));
    }

    #[test]
    fn row_solves_match_the_matrix_for_any_number_of_right_hand_sides() {
        for m in [1, 2, 3, 5, 6, 9, 12, 13, 24] {
            let a = spd(m, 100 + m as u64);
            let mut f = a.clone();
            assert!(cholesky(&mut f, m));
            let u = factor_u(&f, m);
            for w in [1, 2, 3, 4, 5, 6, 7, 8, 15, 16, 17, 31, 32, 33, 48, 50] {
                let mut r = numbers(1000 + (m * 100 + w) as u64);
                let b: Vec<f64> = (0..m * w).map(|_| r()).collect();
                // A X = B.
                for fma in [false, true] {
                    let mut x = b.clone();
                    if fma {
                        chol_solve_rows_k::<true>(&f, m, &mut x, w);
                    } else {
                        chol_solve_rows(&f, m, &mut x, w);
                    }
                    for i in 0..m {
                        for c in 0..w {
                            let ax: f64 = (0..m).map(|k| a[i * m + k] * x[k * w + c]).sum();
                            assert!((ax - b[i * w + c]).abs() <= 1e-11, "m = {m}, w = {w}, ({i}, {c})");
                        }
                    }
                }
                // Uᵀ Z = B.
                let mut z = b.clone();
                chol_forward_rows_k::<false>(&f, m, &mut z, w);
                for i in 0..m {
                    for c in 0..w {
                        let uz: f64 = (0..m).map(|k| u[k * m + i] * z[k * w + c]).sum();
                        assert!((uz - b[i * w + c]).abs() <= 1e-11, "m = {m}, w = {w}, ({i}, {c})");
                    }
                }
                // One right-hand side: chol_solve.
                if w == 1 {
                    let mut x = b.clone();
                    chol_solve(&f, m, &mut x);
                    for i in 0..m {
                        let ax: f64 = (0..m).map(|k| a[i * m + k] * x[k]).sum();
                        assert!((ax - b[i]).abs() <= 1e-11, "m = {m}, row {i}");
                    }
                }
            }
        }
    }
    /// A symmetric m x m matrix `Q diag(λ) Qᵀ` with given eigenvalues (Q from the QR of a random
    /// matrix: nalgebra's), row-major.
    fn with_eigenvalues(lambda: &[f64], seed: u64) -> Vec<f64> {
        let m = lambda.len();
        let mut r = numbers(seed);
        let q = nalgebra::DMatrix::<f64>::from_fn(m, m, |_, _| r()).qr().q();
        let a = &q * nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(lambda)) * q.transpose();
        let a = (&a + a.transpose()) * 0.5;
        (0..m * m).map(|k| a[(k / m, k % m)]).collect()
    }

    #[test]
    fn the_reduction_keeps_tred2s_bits() {
        // Symmetric matrices of every size up to 20 (full rank, rank-deficient, with zero rows
        // and columns: the branch that skips a step), and unsymmetric ones, of which both
        // reductions read the lower triangle only.
        let mut r = numbers(0x9e37_79b9_7f4a_7c15);
        for m in 1..=20 {
            for case in 0..6 {
                let mut a: Vec<f64> = match case {
                    0 => spd(m, 17 + m as u64),
                    1 => {
                        let k = m.div_ceil(2);
                        let b: Vec<f64> = (0..k * m).map(|_| r()).collect();
                        (0..m * m).map(|x| (0..k).map(|l| b[l * m + x / m] * b[l * m + x % m]).sum()).collect()
                    }
                    2 => {
                        let mut a = spd(m, 5 + m as u64);
                        for i in (0..m).step_by(3) {
                            for j in 0..m {
                                a[i * m + j] = 0.0;
                                a[j * m + i] = 0.0;
                            }
                        }
                        a
                    }
                    3 => (0..m * m).map(|_| r()).collect(),
                    4 => vec![0.0; m * m],
                    _ => (0..m * m).map(|x| if x % (m + 1) == 0 { r() } else { 1e-300 * r() }).collect(),
                };
                if case == 2 && m > 1 {
                    a[1] = -0.0;
                }
                let mut b = a.clone();
                let (mut d0, mut e0, mut d1, mut e1) = (vec![7.0; m], vec![7.0; m], vec![7.0; m], vec![7.0; m]);
                tred2_reduce_eispack(&mut a, &mut d0, &mut e0, m, |i, j| j * m + i);
                tred2_reduce(&mut b, &mut d1, &mut e1, m);
                let bits = |x: &[f64]| x.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&d0), bits(&d1), "m = {m}, case {case}: d");
                assert_eq!(bits(&e0[1..]), bits(&e1[1..]), "m = {m}, case {case}: e");
                // What the accumulation and the back-transformation read: the Householder vectors
                // (column i above the diagonal), the diagonal, row i left of it.
                for i in 0..m {
                    for j in 0..=i {
                        let (lo, up) = (j * m + i, i * m + j);
                        assert_eq!(a[lo].to_bits(), b[lo].to_bits(), "m = {m}, case {case}: ({i}, {j})");
                        assert_eq!(a[up].to_bits(), b[up].to_bits(), "m = {m}, case {case}: ({j}, {i})");
                    }
                }
            }
        }
    }

    #[test]
    fn paired_iterations_keep_the_single_ones_bits() {
        // Laguerre from both ends of the Gershgorin interval, against one point at a time, on
        // random tridiagonals (some with a negligible coupling, some of size 1 or 2).
        let mut r = numbers(0x5851_f42d_4c95_7f2d);
        for case in 0..400 {
            let m = 1 + case % 19;
            let d: Vec<f64> = (0..m).map(|_| r()).collect();
            let mut e: Vec<f64> = (0..m).map(|_| r()).collect();
            e[0] = 0.0;
            if case % 7 == 3 && m > 2 {
                e[m / 2] = 1e-20;
            }
            let (glo, ghi) = (-3.0, 3.0);
            let [lo, hi] = laguerre_pair(&d, &e, [glo, ghi]);
            assert_eq!(lo.to_bits(), laguerre(&d, &e, glo).to_bits(), "case {case}: smallest");
            assert_eq!(hi.to_bits(), laguerre(&d, &e, ghi).to_bits(), "case {case}: largest");
        }
        // The extreme pairs' vectors, interleaved in sym_extremes, against the steps one vector
        // at a time.
        for m in 1..=18 {
            let a = spd(m, 40 + m as u64);
            let (mut b, mut work) = (a.clone(), vec![0.0; 7 * m]);
            let (mut lo_v, mut hi_v) = (vec![0.0; m], vec![0.0; m]);
            let (lo, hi) = sym_extremes(&mut b, m, &mut work, &mut lo_v, &mut hi_v);
            let mut c = a.clone();
            let mut t = vec![0.0; 3 * m];
            let scale = Tridiagonal::reduce(&mut c, m, &mut t).expect("finite");
            let tri = Tridiagonal::of(&t, m);
            let (l, h) = tri.extreme_eigenvalues();
            assert_eq!(((l * scale).to_bits(), (h * scale).to_bits()), (lo.to_bits(), hi.to_bits()), "m = {m}");
            for (got, shift, sign) in [(&lo_v, l - 1e-10, 1.0), (&hi_v, h + 1e-10, -1.0)] {
                let (mut piv, mut mult, mut v) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
                tri.factor_shifted(shift, sign, &mut piv, &mut mult);
                for (i, x) in v.iter_mut().enumerate() {
                    *x = 1.0 + (i as f64 * 0.618_033_988_749_895).fract();
                }
                for _ in 0..3 {
                    solve_shifted(&piv, &mult, &mut v);
                    normalize(&mut v);
                }
                tri.back_transform(&c, &mut v);
                normalize(&mut v);
                let bits = |x: &[f64]| x.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(got), bits(&v), "m = {m}, sign {sign}");
            }
        }
    }

    #[test]
    fn sym_eigen_agrees_with_nalgebra_and_decomposes_the_matrix() {
        let mut cases: Vec<Vec<f64>> = Vec::new();
        for m in 1..=20 {
            cases.push(spd(m, 7 + m as u64));
            let mut r = numbers(99 + m as u64);
            let b: Vec<f64> = (0..m * m).map(|_| r()).collect();
            cases.push((0..m * m).map(|k| b[k] + b[(k % m) * m + k / m]).collect()); // indefinite
        }
        // Rank-deficient PSD (the stacked Jacobian's Gram matrix at a singularity), repeated
        // eigenvalues, a spread of 1e12, diagonal, zero.
        cases.push(with_eigenvalues(&[0.0, 0.0, 1.0, 2.0, 2.0, 2.0, 5.0, 1e-9, 3.0, 3.0, 0.0, 4.0], 5));
        cases.push(with_eigenvalues(
            &[1e-6, 1.0, 1e6, 1e3, 1e-3, 10.0, 0.1, 1e2, 1e5, 1e-5, 7.0, 1e4, 1e-4, 1.0, 1.0, 2.0, 3e5, 1e6],
            6,
        ));
        cases.push((0..36).map(|k| if k % 7 == 0 { (k / 7) as f64 - 2.0 } else { 0.0 }).collect());
        cases.push(vec![0.0; 81]);
        for a in &cases {
            let m = (a.len() as f64).sqrt().round() as usize;
            let (mut work, mut v, mut w) = (a.clone(), vec![f64::NAN; m * m], vec![f64::NAN; m]);
            sym_eigen(&mut work, m, &mut v, &mut w);
            let am = nalgebra::DMatrix::from_row_slice(m, m, a);
            let mut truth = am.clone().symmetric_eigen().eigenvalues.as_slice().to_vec();
            truth.sort_by(f64::total_cmp);
            let norm = am.norm().max(1e-300);
            // The extreme pairs alone: the eigenvalues within 1e-13 ‖A‖ (1.3e-15 measured); the
            // vectors' residuals far below the shift (δ = 1e-10 ‖A‖; at most 2e-11 ‖A‖ here, for
            // the cases whose extreme eigenvalues are closer than δ, where the vector is one of
            // their span).
            let (mut work3, mut scratch) = (a.clone(), vec![f64::NAN; 7 * m]);
            let (mut v_lo, mut v_hi) = (vec![f64::NAN; m], vec![f64::NAN; m]);
            let (lo, hi) = sym_extremes(&mut work3, m, &mut scratch, &mut v_lo, &mut v_hi);
            assert!((lo - truth[0]).abs() <= 1e-13 * norm, "m {m} smallest: {lo} vs {}", truth[0]);
            assert!((hi - truth[m - 1]).abs() <= 1e-13 * norm, "m {m} largest: {hi} vs {}", truth[m - 1]);
            for (x, lambda) in [(&v_lo, lo), (&v_hi, hi)] {
                let xv = nalgebra::DVector::from_column_slice(x);
                assert!((xv.norm() - 1.0).abs() < 1e-14, "m {m}: not unit");
                let res = (&am * &xv - &xv * lambda).norm();
                assert!(res <= 1e-10 * norm, "m {m}: residual {res} (norm {norm})");
            }
            for k in 0..m {
                assert!((w[k] - truth[k]).abs() <= 1e-13 * norm, "m {m} eigenvalue {k}: {} vs {}", w[k], truth[k]);
                if k > 0 {
                    assert!(w[k] >= w[k - 1], "m {m}: not ascending");
                }
                let vk = nalgebra::DVector::from_column_slice(&v[k * m..(k + 1) * m]);
                let res = (&am * &vk - &vk * w[k]).norm();
                assert!(res <= 1e-13 * norm || (norm == 1e-300 && res == 0.0), "m {m} pair {k}: residual {res}");
                for j in 0..m {
                    let vj = nalgebra::DVector::from_column_slice(&v[j * m..(j + 1) * m]);
                    let want = if j == k { 1.0 } else { 0.0 };
                    assert!((vk.dot(&vj) - want).abs() <= 1e-13, "m {m}: rows {k}, {j} not orthonormal");
                }
            }
        }
    }

    /// Gram matrices `AᵀA` as the wrench stage forms them (A: 24 x m, columns scaled over eight
    /// decades, some columns nearly dependent), 400 of them: the extreme eigenpairs of
    /// [`sym_extremes`] against nalgebra's eigenvalues.
    #[test]
    fn sym_extremes_agree_with_nalgebra_on_gram_matrices() {
        let mut r = numbers(2024);
        let mut worst = 0.0f64;
        for case in 0..400 {
            let m = 1 + case % 18;
            let mut a = nalgebra::DMatrix::<f64>::from_fn(24, m, |_, _| r());
            for j in 0..m {
                let s = 10f64.powf(4.0 * r());
                a.column_mut(j).scale_mut(s);
            }
            if m > 2 && case % 5 == 0 {
                // A nearly dependent column (a stack near a singularity).
                let c = a.column(0) * 0.7 + a.column(1) * 0.3 + a.column(2) * 1e-7;
                a.set_column(m - 1, &c);
            }
            let g = a.transpose() * &a;
            let flat: Vec<f64> = (0..m * m).map(|k| g[(k / m, k % m)]).collect();
            let mut truth = g.clone().symmetric_eigen().eigenvalues.as_slice().to_vec();
            truth.sort_by(f64::total_cmp);
            let norm = g.norm();
            let (mut work, mut scratch) = (flat, vec![0.0; 7 * m]);
            let (mut v_lo, mut v_hi) = (vec![0.0; m], vec![0.0; m]);
            let (lo, hi) = sym_extremes(&mut work, m, &mut scratch, &mut v_lo, &mut v_hi);
            let err = ((lo - truth[0]).abs()).max((hi - truth[m - 1]).abs()) / norm;
            worst = worst.max(err);
            assert!(err <= 1e-13, "case {case} (m {m}): {lo}, {hi} vs {}, {}", truth[0], truth[m - 1]);
            let vh = nalgebra::DVector::from_column_slice(&v_hi);
            assert!((&g * &vh - &vh * hi).norm() <= 1e-10 * norm, "case {case}: largest vector");
        }
        println!("worst extreme eigenvalue error {worst:.2e} of the norm");
    }

    /// The truncated pseudo-inverse's solution of [`sym_low_space`] and [`deflated_solve`]
    /// against the one from A's planted SVD (A = U Σ Vᵀ, 24 x m), for stacks with 1 to 4 singular values below the
    /// tolerance (structurally zero, or small: 1e-9 to 0.5 of it), the others from just above it
    /// (4x, where the subspace iteration needs its most steps) up to σ_max: the solution, the
    /// rank and the extreme eigenvalues; and the cases it declines (a value within 2x of the
    /// cut, more than half below) left to the whole decomposition.
    #[test]
    fn truncated_solutions_match_the_svd() {
        let mut r = numbers(77);
        let tol: f64 = 1e-4;
        let (mut worst, mut worst_whole, mut declined, mut declined_near, mut cases) = (0.0f64, 0.0f64, 0, 0, 0);
        for case in 0..900 {
            // The smallest singular value kept: 4x the tolerance, or for a third of the cases
            // 1.1x (where the subspace iteration may give up).
            let (floor, bound) = if case >= 600 { (1.1, 1e-7) } else { (4.0, 1e-8) };
            let m = 6 + case % 13;
            let k = 1 + case % 4;
            let u = nalgebra::DMatrix::<f64>::from_fn(24, m, |_, _| r()).qr().q();
            let v = nalgebra::DMatrix::<f64>::from_fn(m, m, |_, _| r()).qr().q();
            let smax = 10f64.powf(3.0 * r());
            let mut sv: Vec<f64> = (0..m)
                .map(|i| {
                    if i == 0 {
                        smax
                    } else if i < k {
                        // Below the tolerance: zero (structural) or a fraction of it.
                        if case % 3 == 0 { 0.0 } else { tol * smax * 10f64.powf(-9.0 * (r() + 1.0) / 2.0).min(0.5) }
                    } else {
                        // Above it: from 4x the tolerance to σ_max.
                        tol * smax * 10f64.powf(4.0 * (r() + 1.0) / 2.0).max(floor).min(1.0 / tol)
                    }
                })
                .collect();
            let deficient = k > 1;
            sv.sort_by(|a, b| b.total_cmp(a));
            let s = nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&sv));
            let a = &u * s * v.transpose();
            let tau = nalgebra::DVector::<f64>::from_fn(24, |_, _| r());
            // The truth from the planted factors (nalgebra's SVD of A was off by 1e-4 in some
            // small singular values here).
            let mut want = nalgebra::DVector::<f64>::zeros(m);
            let mut rank = 0;
            for (i, &si) in sv.iter().enumerate() {
                if si >= tol * smax {
                    rank += 1;
                    want += v.column(i) * (u.column(i).dot(&tau) / si);
                }
            }
            assert_eq!(rank, m - (k - 1), "case {case}: planted rank");
            let g = a.transpose() * &a;
            let flat: Vec<f64> = (0..m * m).map(|q| g[(q / m, q % m)]).collect();
            let b = a.transpose() * &tau;
            let (mut work, mut scratch, mut basis) = (flat.clone(), vec![0.0; 6 * m], vec![0.0; m * m]);
            cases += usize::from(case < 600);
            let mut eval = vec![0.0; m];
            let (lo, hi, below) = match sym_low_space(&mut work, m, tol * tol, &mut scratch, &mut basis, &mut eval) {
                Truncation::Low { lo, hi, k } => (lo, hi, k),
                Truncation::Whole => {
                    declined += usize::from(case < 600);
                    declined_near += usize::from(case >= 600);
                    // The whole decomposition instead: sym_eigen's eigenvalues, orthonormal
                    // eigenvectors.
                    let (mut wq, mut vq, mut eq) = (flat.clone(), vec![0.0; m * m], vec![0.0; m]);
                    sym_eigen(&mut wq, m, &mut vq, &mut eq);
                    for j in 0..m {
                        assert!((eval[j] - eq[j]).abs() <= 1e-14 * eq[m - 1], "case {case}: eigenvalue {j}");
                        let x = nalgebra::DVector::from_column_slice(&basis[j * m..(j + 1) * m]);
                        assert!((&g * &x - &x * eval[j]).norm() <= 1e-13 * eq[m - 1], "case {case}: eigenvector {j}");
                        for l in 0..m {
                            let want = if l == j { 1.0 } else { 0.0 };
                            assert!((dot(&basis[l * m..(l + 1) * m], x.as_slice()) - want).abs() <= 1e-13);
                        }
                    }
                    continue;
                }
                Truncation::Failed => panic!("case {case}: failed"),
            };
            assert_eq!(m - below, rank, "case {case} (m {m}): rank");
            assert!((hi - smax * smax).abs() <= 1e-13 * smax * smax, "case {case}: λ_max {hi}");
            let smin = sv[m - 1];
            assert!((lo - smin * smin).abs() <= 1e-13 * smax * smax, "case {case}: λ_min {lo}");
            let (mut l, mut x) = (vec![0.0; m * m], b.as_slice().to_vec());
            assert!(deflated_solve(&flat, m, hi, &basis[..below * m], &mut l, &mut x), "case {case}: not definite");
            let err = (nalgebra::DVector::from_column_slice(&x) - &want).norm() / want.norm();
            worst = worst.max(err);
            // The whole decomposition's truncated sum (the wrench stage's route before), for scale.
            let (mut wq, mut vq, mut eq) = (flat.clone(), vec![0.0; m * m], vec![0.0; m]);
            sym_eigen(&mut wq, m, &mut vq, &mut eq);
            let mut xq = nalgebra::DVector::<f64>::zeros(m);
            for (j, &lam) in eq.iter().enumerate() {
                if lam > tol * tol * eq[m - 1] {
                    let vj = nalgebra::DVector::from_column_slice(&vq[j * m..(j + 1) * m]);
                    xq += &vj * (vj.dot(&b) / lam);
                }
            }
            worst_whole = worst_whole.max((xq - &want).norm() / want.norm());
            // The normal equations' own error: ε κ(G) = ε / (floor tol)².
            assert!(
                err <= bound,
                "case {case} (m {m}, {} below, deficient {deficient}): relative error {err:.2e}",
                k - 1
            );
        }
        println!(
            "truncated solutions: worst relative error {worst:.2e} (the whole decomposition's: {worst_whole:.2e}); \
             {declined} of {cases} declined, and {declined_near} of 300 with a σ at 1.1x the tolerance"
        );
        assert!(declined * 20 <= cases, "{declined} of {cases} left to the whole decomposition");
    }

    #[test]
    fn sym_eigen_ends_on_non_finite_input() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut a = spd(12, 3);
            a[5] = bad;
            a[5 * 12] = bad;
            let (mut v, mut w) = (vec![0.0; 144], vec![0.0; 12]);
            sym_eigen(&mut a.clone(), 12, &mut v, &mut w);
            // The extreme pairs: NaN eigenvalues (the caller's checks then flag the stack), and
            // unit vectors all the same.
            let (mut scratch, mut lo_v, mut hi_v) = (vec![0.0; 84], vec![0.0; 12], vec![0.0; 12]);
            let (mut b, mut basis, mut eval) = (a.clone(), vec![0.0; 144], vec![0.0; 12]);
            let found = sym_low_space(&mut b, 12, 1e-8, &mut [0.0; 72], &mut basis, &mut eval);
            assert_eq!(found, Truncation::Failed, "{bad}");
            let (lo, hi) = sym_extremes(&mut a, 12, &mut scratch, &mut lo_v, &mut hi_v);
            assert!(lo.is_nan() && hi.is_nan(), "{bad}: {lo}, {hi}");
            for v in [&lo_v, &hi_v] {
                assert!((dot(v, v) - 1.0).abs() < 1e-12, "{bad}: not a unit vector");
            }
        }
        // Too little scratch: NaN, no panic.
        let mut a = spd(4, 1);
        let (lo, hi) = sym_extremes(&mut a, 4, &mut [0.0; 27], &mut [0.0; 4], &mut [0.0; 4]);
        assert!(lo.is_nan() && hi.is_nan());
    }
}
