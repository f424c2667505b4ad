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
/// m x m `a`; false if it is not positive definite.
///
/// The factor is stored as `U = Lᵀ` in the upper triangle with its *reciprocal* diagonal
/// (`1 / U[i][i]`), so that divisions (serial, ~15 cycles each) become multiplications and every
/// inner loop runs over a contiguous row with independent updates. The strict lower triangle is
/// scratch afterwards. Only [`chol_solve`] reads the factor.
pub(crate) fn cholesky(a: &mut [f64], m: usize) -> bool {
    cholesky_rows(a, m, 0, m)
}

/// The factorisation of [`cholesky`] continued: assumes the leading `from` x `from` block of `a`
/// already holds its factor (the feet block shared by the wrench hypotheses, whose remaining
/// rows and columns still hold the original matrix) and factors rows/columns `from..to`.
pub(crate) fn cholesky_rows(a: &mut [f64], m: usize, from: usize, to: usize) -> bool {
    for i in from..to {
        // Row i's lower part (still the original A[i][..=i]) is the working vector r.
        let (done, rest) = a.split_at_mut(i * m);
        let r = &mut rest[..=i];
        for j in 0..i {
            let uj = &mut done[j * m..(j + 1) * m];
            let lij = r[j] * uj[j];
            uj[i] = lij;
            for (rk, ujk) in r[j + 1..=i].iter_mut().zip(&uj[j + 1..=i]) {
                *rk -= lij * ujk;
            }
        }
        let d = r[i];
        if d.is_nan() || d <= 0.0 || !d.is_finite() {
            return false;
        }
        r[i] = 1.0 / d.sqrt();
    }
    true
}

/// Solves `A x = b` in place with the factor of [`cholesky`] / [`cholesky_rows`].
pub(crate) fn chol_solve(u: &[f64], m: usize, x: &mut [f64]) {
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
    // Uᵀ Z = B.
    for k in 0..n {
        let (head, tail) = x.split_at_mut((k + 1) * w);
        let xk = &mut head[k * w..];
        let inv = u[k * n + k];
        for v in xk.iter_mut() {
            *v *= inv;
        }
        for (i, xi) in (k + 1..n).zip(tail.chunks_exact_mut(w)) {
            let uki = u[k * n + i];
            if uki != 0.0 {
                for (a, b) in xi.iter_mut().zip(xk.iter()) {
                    *a -= uki * b;
                }
            }
        }
    }
    // U Y = Z.
    for i in (0..n).rev() {
        let (head, tail) = x.split_at_mut((i + 1) * w);
        let xi = &mut head[i * w..];
        for (j, xj) in (i + 1..n).zip(tail.chunks_exact(w)) {
            let uij = u[i * n + j];
            if uij != 0.0 {
                for (a, b) in xi.iter_mut().zip(xj) {
                    *a -= uij * b;
                }
            }
        }
        let inv = u[i * n + i];
        for v in xi.iter_mut() {
            *v *= inv;
        }
    }
}
