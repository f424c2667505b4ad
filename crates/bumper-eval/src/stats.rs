//! Small statistics: Welford's running mean/variance (mergeable) and order statistics.

use serde::Serialize;

/// Running mean and variance (Welford), mergeable across logs (Chan et al.).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Welford {
    /// Samples.
    pub n: u64,
    mean: f64,
    m2: f64,
}

impl Welford {
    /// Adds a sample (non-finite ones are ignored).
    pub fn push(&mut self, x: f64) {
        if !x.is_finite() {
            return;
        }
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }

    /// Merges another accumulator.
    pub fn merge(&mut self, o: &Welford) {
        if o.n == 0 {
            return;
        }
        let n = self.n + o.n;
        let d = o.mean - self.mean;
        self.m2 += o.m2 + d * d * (self.n as f64 * o.n as f64) / n as f64;
        self.mean += d * o.n as f64 / n as f64;
        self.n = n;
    }

    /// Sample standard deviation (NaN below two samples).
    pub fn std(&self) -> f64 {
        if self.n < 2 { f64::NAN } else { (self.m2 / (self.n - 1) as f64).sqrt() }
    }

    /// Mean.
    pub fn mean(&self) -> f64 {
        if self.n == 0 { f64::NAN } else { self.mean }
    }
}

/// Median, mean and 90th percentile of a sample (`null` in JSON when empty).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Summary {
    /// Median.
    pub median: Option<f64>,
    /// Mean.
    pub mean: Option<f64>,
    /// 90th percentile (linear interpolation between order statistics).
    pub p90: Option<f64>,
}

/// The q-quantile (0..1) of sorted values, linear interpolation (NumPy's default).
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let pos = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let (i, frac) = (pos.floor() as usize, pos - pos.floor());
    let hi = sorted[(i + 1).min(sorted.len() - 1)];
    Some(sorted[i] + frac * (hi - sorted[i]))
}

impl Summary {
    /// Of the finite values of `xs`.
    pub fn of(xs: &[f64]) -> Summary {
        let mut v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return Summary::default();
        }
        v.sort_by(f64::total_cmp);
        Summary {
            median: quantile(&v, 0.5),
            mean: Some(v.iter().sum::<f64>() / v.len() as f64),
            p90: quantile(&v, 0.9),
        }
    }
}
