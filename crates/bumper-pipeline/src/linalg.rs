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

/// In-place Cholesky (lower, row-major m x m); false if not positive definite.
pub(crate) fn cholesky(a: &mut [f64], m: usize) -> bool {
    cholesky_rows(a, m, 0, m)
}

/// Row-oriented Cholesky–Banachiewicz (row stride m) that assumes rows `0..from` already hold
/// their factor (the feet block, shared by the hypotheses) and factors rows `from..to` in place.
pub(crate) fn cholesky_rows(a: &mut [f64], m: usize, from: usize, to: usize) -> bool {
    for i in from..to {
        for j in 0..=i {
            let (ri, rj) = (&a[i * m..i * m + j], &a[j * m..j * m + j]);
            let s = a[i * m + j] - dot(ri, rj);
            if i == j {
                if s.is_nan() || s <= 0.0 || !s.is_finite() {
                    return false;
                }
                a[i * m + i] = s.sqrt();
            } else {
                a[i * m + j] = s / a[j * m + j];
            }
        }
    }
    true
}

/// Solves `L Lᵀ x = b` in place.
pub(crate) fn chol_solve(l: &[f64], m: usize, x: &mut [f64]) {
    for i in 0..m {
        let s = x[i] - dot(&l[i * m..i * m + i], &x[..i]);
        x[i] = s / l[i * m + i];
    }
    for i in (0..m).rev() {
        let mut s = x[i];
        for k in i + 1..m {
            s -= l[k * m + i] * x[k];
        }
        x[i] = s / l[i * m + i];
    }
}
