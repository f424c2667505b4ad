//! Time-domain filters of the detection step (Paper 1 Sec. IV-A, Paper 2 Sec. III-A).
// Per-component recurrences read clearest with an index over the N components.
#![allow(clippy::needless_range_loop)]
//!
//! [`BandPass`]: the first-order band-pass of Eq. (9),
//! `G(s) = ω_max s / (s² + (ω_min + ω_max) s + ω_min ω_max)` — the product of a high-pass
//! `s / (s + ω_min)` and a low-pass `ω_max / (s + ω_max)` — applied per component.
//!
//! Discretisation ("pole-matched with a magnitude-corrected zero", documented choice): each
//! section keeps its exact discrete pole `p = exp(-ω_c T_s)` (so time constants are exact), the
//! high-pass has its zero at z = 1 (exact DC rejection) and unity gain at Nyquist, and the
//! low-pass has unity DC gain and its zero at `z = -b` with `b = 5 - √24 ≈ 0.101`, the value that
//! cancels the second-order term of the magnitude error `|H(e^{jωT})| / |G(jω)| - 1`. The result
//! matches the analytic magnitude to 0.2 % up to 0.3 × Nyquist at 400 Hz (the bilinear transform,
//! zero at b = 1, is 7.5 % off there because of frequency warping).
//!
//! [`LowPass`]: `y_k = a y_{k-1} + (1 - a) x_k`, `a = exp(-2π f_c T_s)` (used for trotting forces,
//! Paper 2 Sec. IV-C, inside the dynamic thresholds and by the identification of Eq. (6)).

use crate::error::{ConfigError, check_ts};
use std::f64::consts::PI;

/// `b` of the low-pass zero (see the module docs).
pub const LOWPASS_ZERO: f64 = 0.101_020_514_433_643_86; // 5 - sqrt(24)

/// A band-passed constant input decays geometrically towards zero and would reach subnormal
/// numbers after some minutes, where every multiply-add costs ~100 cycles: a robot standing still
/// would slow the control loop down. States below this magnitude (far under any force or torque
/// resolution) are set to zero.
const SUBNORMAL_GUARD: f64 = 1e-200;

#[inline(always)]
pub(crate) fn flush_subnormal(x: f64) -> f64 {
    if x.abs() < SUBNORMAL_GUARD { 0.0 } else { x }
}

/// Configuration of [`BandPass`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BandPassConfig {
    /// Sampling time (s).
    pub ts: f64,
    /// Lower cut-off ω_min, in Hz (converted to rad/s).
    pub f_min_hz: f64,
    /// Upper cut-off ω_max, in Hz.
    pub f_max_hz: f64,
}

impl BandPassConfig {
    /// The thesis's stance/arm-motion band, 0.4–3.0 Hz (Table D-9).
    pub fn stance(ts: f64) -> Self {
        BandPassConfig { ts, f_min_hz: 0.4, f_max_hz: 3.0 }
    }

    /// The thesis's trotting band, 0.1–1.5 Hz.
    pub fn trot(ts: f64) -> Self {
        BandPassConfig { ts, f_min_hz: 0.1, f_max_hz: 1.5 }
    }
}

/// Per-component state of one band-pass (N components, fixed at construction).
#[derive(Clone, Debug)]
pub struct BandPass<const N: usize> {
    // High-pass: h_k = ph h_{k-1} + kh (x_k - x_{k-1}).
    ph: f64,
    kh: f64,
    // Low-pass: y_k = pl y_{k-1} + kl (h_k + b h_{k-1}).
    pl: f64,
    kl: f64,
    x_prev: [f64; N],
    h: [f64; N],
    y: [f64; N],
    started: bool,
    skipped: u64,
}

impl<const N: usize> BandPass<N> {
    /// Validates `0 < f_min < f_max < Nyquist` and `T_s > 0`.
    pub fn new(cfg: &BandPassConfig) -> Result<Self, ConfigError> {
        check_ts(cfg.ts)?;
        let nyq = 0.5 / cfg.ts;
        if !(cfg.f_min_hz.is_finite() && cfg.f_min_hz > 0.0) {
            return Err(ConfigError::OutOfRange {
                what: "band-pass ω_min (Hz)".into(),
                value: cfg.f_min_hz,
                requirement: "must be positive".into(),
            });
        }
        if !(cfg.f_max_hz.is_finite() && cfg.f_max_hz > cfg.f_min_hz) {
            return Err(ConfigError::OutOfRange {
                what: "band-pass ω_max (Hz)".into(),
                value: cfg.f_max_hz,
                requirement: format!("must exceed ω_min = {} Hz", cfg.f_min_hz),
            });
        }
        if cfg.f_max_hz >= nyq {
            return Err(ConfigError::OutOfRange {
                what: "band-pass ω_max (Hz)".into(),
                value: cfg.f_max_hz,
                requirement: format!("must lie below the Nyquist frequency {nyq} Hz"),
            });
        }
        let ph = (-2.0 * PI * cfg.f_min_hz * cfg.ts).exp();
        let pl = (-2.0 * PI * cfg.f_max_hz * cfg.ts).exp();
        Ok(BandPass {
            ph,
            kh: 0.5 * (1.0 + ph),
            pl,
            kl: (1.0 - pl) / (1.0 + LOWPASS_ZERO),
            x_prev: [0.0; N],
            h: [0.0; N],
            y: [0.0; N],
            started: false,
            skipped: 0,
        })
    }

    /// Filters one sample (N components). The first sample initialises the state as if the
    /// input had been constant before (output 0). A non-finite sample is skipped (counted) and
    /// the last output returned.
    pub fn step(&mut self, x: &[f64; N]) -> [f64; N] {
        if x.iter().any(|v| !v.is_finite()) {
            self.skipped += 1;
            return self.y;
        }
        if !self.started {
            self.x_prev = *x;
            self.started = true;
            return self.y;
        }
        for i in 0..N {
            let h = flush_subnormal(self.ph * self.h[i] + self.kh * (x[i] - self.x_prev[i]));
            self.y[i] = flush_subnormal(self.pl * self.y[i] + self.kl * (h + LOWPASS_ZERO * self.h[i]));
            self.h[i] = h;
            self.x_prev[i] = x[i];
        }
        self.y
    }

    /// The last output.
    pub fn output(&self) -> [f64; N] {
        self.y
    }

    /// Samples skipped as non-finite.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    /// Back to the initial state.
    pub fn reset(&mut self) {
        self.started = false;
        self.h = [0.0; N];
        self.y = [0.0; N];
    }

    /// Complex frequency response `H(e^{jωT_s})` at `f_hz`, as (re, im).
    pub fn response(&self, f_hz: f64, ts: f64) -> (f64, f64) {
        let th = 2.0 * PI * f_hz * ts;
        let (c, s) = (th.cos(), -th.sin()); // z⁻¹ = e^{-jθ}
        let div = |(ar, ai): (f64, f64), (br, bi): (f64, f64)| {
            let d = br * br + bi * bi;
            ((ar * br + ai * bi) / d, (ai * br - ar * bi) / d)
        };
        let mul = |(ar, ai): (f64, f64), (br, bi): (f64, f64)| (ar * br - ai * bi, ar * bi + ai * br);
        let hh = div((self.kh * (1.0 - c), -self.kh * s), (1.0 - self.ph * c, -self.ph * s));
        let hl =
            div((self.kl * (1.0 + LOWPASS_ZERO * c), self.kl * LOWPASS_ZERO * s), (1.0 - self.pl * c, -self.pl * s));
        mul(hh, hl)
    }
}

/// First-order low-pass `y_k = a y_{k-1} + (1 - a) x_k`, `a = exp(-2π f_c T_s)`, per component.
#[derive(Clone, Debug)]
pub struct LowPass<const N: usize> {
    a: f64,
    y: [f64; N],
    started: bool,
    skipped: u64,
}

impl<const N: usize> LowPass<N> {
    /// Validates `0 < f_c < Nyquist`.
    pub fn new(ts: f64, f_c_hz: f64) -> Result<Self, ConfigError> {
        check_ts(ts)?;
        if !(f_c_hz.is_finite() && f_c_hz > 0.0 && f_c_hz < 0.5 / ts) {
            return Err(ConfigError::OutOfRange {
                what: "low-pass cut-off (Hz)".into(),
                value: f_c_hz,
                requirement: format!("must lie in (0, Nyquist = {} Hz)", 0.5 / ts),
            });
        }
        Ok(LowPass { a: (-2.0 * PI * f_c_hz * ts).exp(), y: [0.0; N], started: false, skipped: 0 })
    }

    /// As [`LowPass::new`], or `None` for `f_c_hz == 0` (a low-pass that an option switches off).
    pub fn optional(ts: f64, f_c_hz: f64) -> Result<Option<Self>, ConfigError> {
        if f_c_hz == 0.0 { Ok(None) } else { Self::new(ts, f_c_hz).map(Some) }
    }

    /// The filter constant `a`.
    pub fn coefficient(&self) -> f64 {
        self.a
    }

    /// Filters one sample; the first sample initialises the state to it. Non-finite samples are
    /// skipped and counted.
    pub fn step(&mut self, x: &[f64; N]) -> [f64; N] {
        if x.iter().any(|v| !v.is_finite()) {
            self.skipped += 1;
            return self.y;
        }
        if !self.started {
            self.y = *x;
            self.started = true;
            return self.y;
        }
        for i in 0..N {
            self.y[i] = flush_subnormal(self.a * self.y[i] + (1.0 - self.a) * x[i]);
        }
        self.y
    }

    /// The last output.
    pub fn output(&self) -> [f64; N] {
        self.y
    }

    /// Holds the state (used by identification while a collision is detected: Eq. (6)).
    pub fn set(&mut self, y: [f64; N]) {
        self.y = y;
        self.started = true;
    }

    /// Samples skipped as non-finite.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }
}
