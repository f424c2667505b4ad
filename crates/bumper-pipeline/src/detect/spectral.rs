//! Frequency-domain filter (Paper 1 Eq. (11)..(13), Appendix C-1-1) as a sliding DFT.
//!
//! At tick k the window holds the last N_w samples `x_0 (oldest) … x_{N_w-1} (newest)` of each
//! component. With window weights `w_n` the spectrum is (normalised by N_w, as the author's code)
//! `X_m = (1/N_w) Σ_n w_n x_n e^{-2πi m n / N_w}`, and the filtered value is the 1-norm (Eq. (13))
//! or, selectable, the 2-norm (what the author's MATLAB computes) of `|X_m|` over the bins
//! `m` with `f_min <= m Δf <= f_max`, `Δf = 1 / (N_w T_s)`. The output is a magnitude (N), >= 0.
//!
//! Windows: rectangular (`w_n = 1`) or half-Hann, the rising half of a Hann window of length
//! 2 N_w (Eq. (C-1)): `w_n = ½ (1 - cos(2π n / (2 N_w - 1)))`, newest sample weighted most.
//!
//! Cost per tick does not depend on N_w: the half-Hann window is `½ - ¼ e^{iφn} - ¼ e^{-iφn}`
//! (φ = 2π/(2N_w - 1)), so each in-band bin is three sums `S_ω = Σ_n x_n e^{-iωn}` at
//! `ω = ω_m, ω_m ∓ φ`, and each slides in O(1): `S_ω ← e^{iω} (S_ω - x_out + x_in e^{-iω N_w})`.
//! Rounding drift is removed by an exact resynchronisation that is itself spread over ticks:
//! every `resync_period` ticks the sums of the current window are recomputed from the ring buffer,
//! two samples per tick (always ahead of the samples being overwritten), while a second recursion
//! accumulates what arrives meanwhile; when done, `S = e^{iω Δk} S_exact + R`. The worst-case
//! tick therefore stays O(bins), independent of N_w.

// Per-component loops over the N force components read clearest with an index.
#![allow(clippy::needless_range_loop)]

use crate::error::{ConfigError, check_ts};
use std::f64::consts::PI;

/// Window of the frequency-domain filter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Window {
    /// `w_n = 1`.
    Rectangular,
    /// Rising half of a 2 N_w Hann window (Eq. (C-1)).
    HalfHann,
}

/// Reduction of the in-band magnitudes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BandNorm {
    /// `Σ |X_m|` (Eq. (13)).
    L1,
    /// `sqrt(Σ |X_m|²)` (the author's MATLAB).
    L2,
}

/// Configuration of [`SpectralFilter`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpectralConfig {
    /// Sampling time (s).
    pub ts: f64,
    /// Desired frequency resolution Δω (Hz); N_w = 1/(T_s Δω) (Eq. (12)).
    pub resolution_hz: f64,
    /// Round N_w down to a power of two (the author's code).
    pub power_of_two: bool,
    /// Band (Hz).
    pub f_min_hz: f64,
    /// Band (Hz).
    pub f_max_hz: f64,
    /// Window.
    pub window: Window,
    /// Norm over the band.
    pub norm: BandNorm,
    /// Ticks between exact resynchronisations (>= N_w / 2).
    pub resync_period: usize,
}

impl SpectralConfig {
    /// The thesis's setting (Paper 1 Sec. VI-B): Δω ≈ 0.8 Hz, N_w = 512 at 400 Hz (power of two),
    /// band 0.8–3.2 Hz, half-Hann, 1-norm.
    pub fn thesis(ts: f64) -> Self {
        SpectralConfig {
            ts,
            resolution_hz: 0.78,
            power_of_two: true,
            f_min_hz: 0.8,
            f_max_hz: 3.2,
            window: Window::HalfHann,
            norm: BandNorm::L1,
            resync_period: 4096,
        }
    }
}

#[derive(Clone, Copy, Debug, Default)]
struct C64 {
    re: f64,
    im: f64,
}

impl C64 {
    #[inline]
    fn mul(self, o: C64) -> C64 {
        C64 { re: self.re * o.re - self.im * o.im, im: self.re * o.im + self.im * o.re }
    }
    #[inline]
    fn add(self, o: C64) -> C64 {
        C64 { re: self.re + o.re, im: self.im + o.im }
    }
    #[inline]
    fn scale(self, s: f64) -> C64 {
        C64 { re: self.re * s, im: self.im * s }
    }
    fn expi(x: f64) -> C64 {
        let (s, c) = x.sin_cos();
        C64 { re: c, im: s }
    }
}

/// One tracked frequency: weight in the window expansion, its bin, and rotation factors.
#[derive(Clone, Debug)]
struct Term {
    bin: usize,
    weight: f64,
    omega: f64,
    rot: C64,  // e^{iω}
    tail: C64, // e^{-iω N_w}
    step: C64, // e^{-iω} (phasor of the exact resummation)
}

/// The sliding-DFT band filter for N components.
#[derive(Clone, Debug)]
pub struct SpectralFilter<const N: usize> {
    nw: usize,
    norm: BandNorm,
    terms: Vec<Term>,
    nbins: usize,
    buf: Vec<[f64; N]>,
    head: usize,
    s: Vec<[C64; N]>,
    r: Vec<[C64; N]>,
    e: Vec<[C64; N]>,
    phase: Vec<C64>,
    bins: Vec<[C64; N]>,
    resync_period: usize,
    since: usize,
    resync: Option<(usize, usize, usize)>, // (start head, samples summed, ticks since start)
    out: [f64; N],
    skipped: u64,
    ticks: u64,
}

impl<const N: usize> SpectralFilter<N> {
    /// Validates the configuration (band inside (0, Nyquist), at least one bin in the band,
    /// N_w >= 4, resync period >= N_w / 2).
    pub fn new(cfg: &SpectralConfig) -> Result<Self, ConfigError> {
        check_ts(cfg.ts)?;
        let nyq = 0.5 / cfg.ts;
        if !(cfg.resolution_hz.is_finite() && cfg.resolution_hz > 0.0 && cfg.resolution_hz < nyq) {
            return Err(ConfigError::OutOfRange {
                what: "frequency-domain filter: resolution Δω (Hz)".into(),
                value: cfg.resolution_hz,
                requirement: format!("must lie in (0, Nyquist = {nyq} Hz)"),
            });
        }
        let mut nw = (1.0 / (cfg.ts * cfg.resolution_hz)).floor() as usize;
        if cfg.power_of_two && nw > 0 {
            nw = 1 << (usize::BITS - 1 - nw.leading_zeros());
        }
        if !(4..=1 << 22).contains(&nw) {
            return Err(ConfigError::OutOfRange {
                what: "frequency-domain filter: window N_w (samples)".into(),
                value: nw as f64,
                requirement: "must lie in [4, 4194304]: choose the resolution Δω accordingly".into(),
            });
        }
        if !(cfg.f_min_hz >= 0.0 && cfg.f_max_hz > cfg.f_min_hz && cfg.f_max_hz < nyq) {
            return Err(ConfigError::OutOfRange {
                what: "frequency-domain filter: band [f_min, f_max] (Hz)".into(),
                value: cfg.f_max_hz,
                requirement: format!("needs 0 <= f_min ({}) < f_max < Nyquist ({nyq})", cfg.f_min_hz),
            });
        }
        let df = 1.0 / (nw as f64 * cfg.ts);
        let m0 = (cfg.f_min_hz / df - 1e-9).ceil().max(0.0) as usize;
        let m1 = (cfg.f_max_hz / df + 1e-9).floor() as usize;
        if m1 < m0 {
            return Err(ConfigError::OutOfRange {
                what: "frequency-domain filter: band width (Hz)".into(),
                value: cfg.f_max_hz - cfg.f_min_hz,
                requirement: format!(
                    "the window (N_w = {nw}, bins every {df:.3} Hz) has no bin in [{}, {}] Hz: the window is shorter than the band needs",
                    cfg.f_min_hz, cfg.f_max_hz
                ),
            });
        }
        if cfg.resync_period < nw / 2 + 1 {
            return Err(ConfigError::OutOfRange {
                what: "frequency-domain filter: resync period (ticks)".into(),
                value: cfg.resync_period as f64,
                requirement: format!("must be at least N_w / 2 + 1 = {}", nw / 2 + 1),
            });
        }
        let phi = 2.0 * PI / (2 * nw - 1) as f64;
        let mut terms = Vec::new();
        for (k, m) in (m0..=m1).enumerate() {
            let wm = 2.0 * PI * m as f64 / nw as f64;
            let parts: &[(f64, f64)] = match cfg.window {
                Window::Rectangular => &[(1.0, 0.0)],
                Window::HalfHann => &[(0.5, 0.0), (-0.25, -1.0), (-0.25, 1.0)],
            };
            for &(weight, sgn) in parts {
                let omega = wm + sgn * phi;
                terms.push(Term {
                    bin: k,
                    weight,
                    omega,
                    rot: C64::expi(omega),
                    tail: C64::expi(-omega * nw as f64),
                    step: C64::expi(-omega),
                });
            }
        }
        let nt = terms.len();
        Ok(SpectralFilter {
            nw,
            norm: cfg.norm,
            nbins: m1 - m0 + 1,
            terms,
            buf: vec![[0.0; N]; nw],
            head: 0,
            s: vec![[C64::default(); N]; nt],
            r: vec![[C64::default(); N]; nt],
            e: vec![[C64::default(); N]; nt],
            phase: vec![C64 { re: 1.0, im: 0.0 }; nt],
            bins: vec![[C64::default(); N]; m1 - m0 + 1],
            resync_period: cfg.resync_period,
            since: 0,
            resync: None,
            out: [0.0; N],
            skipped: 0,
            ticks: 0,
        })
    }

    /// Window length N_w.
    pub fn window_len(&self) -> usize {
        self.nw
    }

    /// Number of bins in the band.
    pub fn band_bins(&self) -> usize {
        self.nbins
    }

    /// One tick: slides the window by the new sample, returns the band norm per component (N).
    /// The first N_w ticks see a window padded with zeros. Non-finite samples are skipped.
    pub fn step(&mut self, x: &[f64; N]) -> [f64; N] {
        if x.iter().any(|v| !v.is_finite()) {
            self.skipped += 1;
            return self.out;
        }
        self.ticks += 1;
        let old = self.buf[self.head];
        let resyncing = self.resync.is_some();
        for (t, term) in self.terms.iter().enumerate() {
            for c in 0..N {
                let d = term.tail.scale(x[c]).add(C64 { re: -old[c], im: 0.0 });
                self.s[t][c] = term.rot.mul(self.s[t][c].add(d));
                if resyncing {
                    self.r[t][c] = term.rot.mul(self.r[t][c].add(d));
                }
            }
        }
        self.buf[self.head] = *x;
        self.head = (self.head + 1) % self.nw;
        self.advance_resync();
        // Spectrum bins and band norm.
        for b in self.bins.iter_mut() {
            *b = [C64::default(); N];
        }
        for (t, term) in self.terms.iter().enumerate() {
            for c in 0..N {
                self.bins[term.bin][c] = self.bins[term.bin][c].add(self.s[t][c].scale(term.weight));
            }
        }
        let inv = 1.0 / self.nw as f64;
        for c in 0..N {
            let mut acc = 0.0;
            for b in &self.bins {
                let z = b[c].scale(inv);
                let mag2 = z.re * z.re + z.im * z.im;
                acc += match self.norm {
                    BandNorm::L1 => mag2.sqrt(),
                    BandNorm::L2 => mag2,
                };
            }
            self.out[c] = match self.norm {
                BandNorm::L1 => acc,
                BandNorm::L2 => acc.sqrt(),
            };
        }
        self.out
    }

    fn advance_resync(&mut self) {
        match self.resync {
            None => {
                self.since += 1;
                if self.since >= self.resync_period {
                    self.since = 0;
                    for t in 0..self.terms.len() {
                        self.r[t] = [C64::default(); N];
                        self.e[t] = [C64::default(); N];
                        self.phase[t] = C64 { re: 1.0, im: 0.0 };
                    }
                    self.resync = Some((self.head, 0, 0));
                    self.sum_chunk();
                }
            }
            Some(_) => self.sum_chunk(),
        }
    }

    /// Adds the next two samples of the resync snapshot; finishes the resync when complete.
    fn sum_chunk(&mut self) {
        let Some((start, mut n, ticks)) = self.resync else { return };
        for _ in 0..2 {
            if n == self.nw {
                break;
            }
            let xs = self.buf[(start + n) % self.nw];
            for (t, term) in self.terms.iter().enumerate() {
                let p = self.phase[t];
                for c in 0..N {
                    self.e[t][c] = self.e[t][c].add(p.scale(xs[c]));
                }
                self.phase[t] = p.mul(term.step);
            }
            n += 1;
        }
        if n == self.nw {
            // S(now) = e^{iω Δk} S_exact(start) + R(now), Δk = ticks since the snapshot.
            for (t, term) in self.terms.iter().enumerate() {
                let rot = C64::expi(term.omega * ticks as f64);
                for c in 0..N {
                    self.s[t][c] = rot.mul(self.e[t][c]).add(self.r[t][c]);
                }
            }
            self.resync = None;
        } else {
            self.resync = Some((start, n, ticks + 1));
        }
    }

    /// The last output.
    pub fn output(&self) -> [f64; N] {
        self.out
    }

    /// Samples skipped as non-finite.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }
}
