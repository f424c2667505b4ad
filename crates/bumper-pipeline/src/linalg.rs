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

/// In-place Cholesky factorisation `A = Uᵀ U` of the symmetric positive definite row-major
/// m x m `a` (only its upper triangle is read); false if it is not positive definite.
///
/// The factor is stored as `U = Lᵀ` in the upper triangle with its *reciprocal* diagonal
/// (`1 / U[i][i]`), so that divisions (serial, ~15 cycles each) become multiplications. The
/// order is right-looking: after each pivot the trailing rows are updated by contiguous,
/// independent axpys, so the only serial chain is one square root per pivot (an up-looking
/// order chains every entry of a row through the one before). The strict lower triangle is
/// left as it was. Only [`chol_solve`] and [`chol_solve_rows`] read the factor.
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

/// [`cholesky`], fused multiply-adds when `FMA` (for [`crate::simd::dispatch`]).
#[inline(always)]
pub(crate) fn cholesky_k<const FMA: bool>(a: &mut [f64], m: usize) -> bool {
    for k in 0..m {
        let (head, tail) = a.split_at_mut((k + 1) * m);
        let rk = &mut head[k * m..];
        let d = rk[k];
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let inv = 1.0 / d.sqrt();
        rk[k] = inv;
        for x in rk[k + 1..].iter_mut() {
            *x *= inv;
        }
        for (i, ri) in (k + 1..m).zip(tail.chunks_exact_mut(m)) {
            let uki = -rk[i];
            for (x, y) in ri[i..].iter_mut().zip(&rk[i..]) {
                *x = crate::simd::madd::<FMA>(uki, *y, *x);
            }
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

/// [`chol_solve_rows`], fused multiply-adds when `FMA` (for [`crate::simd::dispatch`]).
#[inline(always)]
pub(crate) fn chol_solve_rows_k<const FMA: bool>(u: &[f64], n: usize, x: &mut [f64], w: usize) {
    use crate::simd::madd;
    chol_forward_rows_k::<FMA>(u, n, x, w);
    // U Y = Z.
    for i in (0..n).rev() {
        let (head, tail) = x.split_at_mut((i + 1) * w);
        let xi = &mut head[i * w..];
        for (j, xj) in (i + 1..n).zip(tail.chunks_exact(w)) {
            let uij = -u[i * n + j];
            if uij != 0.0 {
                for (a, b) in xi.iter_mut().zip(xj) {
                    *a = madd::<FMA>(uij, *b, *a);
                }
            }
        }
        let inv = u[i * n + i];
        for v in xi.iter_mut() {
            *v *= inv;
        }
    }
}

/// The forward half of [`chol_solve_rows_k`]: solves `Uᵀ Z = B` in place for the n x w
/// row-major `x` (w right-hand sides side by side), with the factor of [`cholesky`].
#[inline(always)]
pub(crate) fn chol_forward_rows_k<const FMA: bool>(u: &[f64], n: usize, x: &mut [f64], w: usize) {
    use crate::simd::madd;
    for k in 0..n {
        let (head, tail) = x.split_at_mut((k + 1) * w);
        let xk = &mut head[k * w..];
        let inv = u[k * n + k];
        for v in xk.iter_mut() {
            *v *= inv;
        }
        for (i, xi) in (k + 1..n).zip(tail.chunks_exact_mut(w)) {
            let uki = -u[k * n + i];
            if uki != 0.0 {
                for (a, b) in xi.iter_mut().zip(xk.iter()) {
                    *a = madd::<FMA>(uki, *b, *a);
                }
            }
        }
    }
}
