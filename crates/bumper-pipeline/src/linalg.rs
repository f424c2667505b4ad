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
    // The wrench estimate's sizes (feet blocks of 1..4 feet, the 6 x 6 Schur complement) with
    // the size a compile-time constant: the loops unrolled.
    match m {
        3 => cholesky_n::<3>(a),
        6 => cholesky_n::<6>(a),
        9 => cholesky_n::<9>(a),
        12 => cholesky_n::<12>(a),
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
    // The sizes of the wrench estimate (feet blocks of 1..4 feet, the 6 x 6 Schur complement)
    // with the size known at compile time: unrolled, the vector held in registers.
    match m {
        3 => chol_solve_n::<3>(u, x),
        6 => chol_solve_n::<6>(u, x),
        9 => chol_solve_n::<9>(u, x),
        12 => chol_solve_n::<12>(u, x),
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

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
}
