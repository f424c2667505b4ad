//! Step 4: collision identification (Paper 2 Sec. III-C, Eq. (6)).
//!
//! The disturbance `F_dis` (model error, unmodeled payloads, noise) is tracked by a first-order
//! low-pass of the hypothesis force while no collision is detected,
//! `F_dis(k) = a F_dis(k-1) + (1 - a) F_ext(k)`, `a = exp(-2π f_c T_s)` (f_c = 0.5 Hz) — Eq. (6) as
//! printed swaps `a` and `1 - a`; this is the author's code. During a detected collision it is
//! frozen at its value of the tick before the detection, and the collision force is
//! `F_c = F_ext - F_dis` (N, world frame), reported with its magnitude and unit direction.
//!
//! Look-back (bumper's option, `identification.lookback_s`; 0 = the thesis): a collision is
//! detected some 0.1 s (stance) to 0.5 s (trot) after the push began, and until then the
//! low-pass has been absorbing the push into `F_dis`. With a look-back `T_lb` the disturbance is
//! frozen at its value `T_lb` before the tick before the detection instead (the low-pass rewound
//! to it, so tracking resumes from there after the collision). A ring of `T_lb / T_s + 1`
//! estimates, allocated by the constructor.
//!
//! Force low-pass (bumper's option, `identification.force_lowpass_hz`; 0 = the thesis): `F_c`
//! low-passed at `f_s` before its magnitude and direction, `F_c'(k) = b F_c'(k-1) + (1 - b) F_c(k)`,
//! `b = exp(-2π f_s T_s)`. The peak of |F_c| over a collision (Eq. (7)) picks the upper envelope of
//! the estimate's noise: the momentum observer passes the velocity noise through `p = M q̇` times
//! its gain, white up to Nyquist (on the simulated robot σ ≈ 0.5–2 N per hypothesis-force
//! component, 70 % of its power above 60 Hz: `tools/results/noise_spectrum.py`), so on a 20 N
//! push the peak reads up to ~15 % high. At 10 Hz the
//! low-pass keeps `(1 - b)/(1 + b)` ≈ 7.6 % of white noise's variance (T_s = 2.5 ms) and lags by
//! `1/(2π f_s)` ≈ 16 ms.

use crate::detect::filter::LowPass;
use crate::error::ConfigError;

/// The largest look-back [`Identifier::with_lookback`] accepts (s).
pub const MAX_LOOKBACK_S: f64 = 10.0;

/// The identified collision force of one tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Identification {
    /// Disturbance estimate `F_dis` (N).
    pub f_dis: [f64; 3],
    /// Collision force `F_c = F_ext - F_dis` (N; low-passed when
    /// [`Identifier::with_force_lowpass`] is set).
    pub f_c: [f64; 3],
    /// `|F_c|` (N).
    pub magnitude: f64,
    /// `F_c / |F_c|` (zero vector when |F_c| = 0).
    pub direction: [f64; 3],
}

/// The identification stage for one hypothesis force.
#[derive(Clone, Debug)]
pub struct Identifier {
    lp: LowPass<3>,
    last: Identification,
    /// `F_dis` of the last `history.len()` ticks (N), a ring; `head` the next slot.
    history: Vec<[f64; 3]>,
    head: usize,
    /// Slots written so far (up to `history.len()`).
    filled: usize,
    in_collision: bool,
    /// The force low-pass, when configured.
    smooth: Option<LowPass<3>>,
}

impl Identifier {
    /// `f_c_hz`: cut-off of the disturbance low-pass (0.5 Hz in the thesis).
    pub fn new(ts: f64, f_c_hz: f64) -> Result<Self, ConfigError> {
        Self::with_lookback(ts, f_c_hz, 0.0)
    }

    /// As [`Identifier::new`], freezing `F_dis` at its value `lookback_s` (s, `0 <= T_lb <= 10`)
    /// before the tick before a detection.
    pub fn with_lookback(ts: f64, f_c_hz: f64, lookback_s: f64) -> Result<Self, ConfigError> {
        let lp = LowPass::new(ts, f_c_hz)?;
        if !(lookback_s.is_finite() && (0.0..=MAX_LOOKBACK_S).contains(&lookback_s)) {
            return Err(ConfigError::OutOfRange {
                what: "identification look-back (s)".into(),
                value: lookback_s,
                requirement: format!("must lie in [0, {MAX_LOOKBACK_S}] s"),
            });
        }
        let ticks = (lookback_s / ts).round() as usize;
        Ok(Identifier {
            lp,
            last: Identification::default(),
            history: vec![[0.0; 3]; ticks + 1],
            head: 0,
            filled: 0,
            in_collision: false,
            smooth: None,
        })
    }

    /// Low-passes `F_c` at `f_s_hz` (Hz, `0 < f_s < Nyquist`; 0 = off, the thesis) before its
    /// magnitude and direction are formed.
    pub fn with_force_lowpass(mut self, ts: f64, f_s_hz: f64) -> Result<Self, ConfigError> {
        self.smooth = LowPass::optional(ts, f_s_hz)?;
        Ok(self)
    }

    /// The look-back in ticks.
    pub fn lookback_ticks(&self) -> usize {
        self.history.len() - 1
    }

    /// One tick: `f_ext` the hypothesis force (N), `in_collision` the detector's output at this
    /// tick, with the look-back given at construction. Non-finite forces return the last
    /// identification.
    pub fn step(&mut self, f_ext: &[f64; 3], in_collision: bool) -> Identification {
        self.step_lookback(f_ext, in_collision, self.lookback_ticks())
    }

    /// As [`Identifier::step`] with a look-back of `ticks` (at most the constructor's; larger
    /// values use that), e.g. one per mode.
    pub fn step_lookback(&mut self, f_ext: &[f64; 3], in_collision: bool, ticks: usize) -> Identification {
        if f_ext.iter().any(|x| !x.is_finite()) {
            return self.last;
        }
        if in_collision && !self.in_collision && self.filled > 0 {
            // The estimate `ticks` before the tick before the detection (or the first one, when
            // fewer ticks have passed).
            let len = self.history.len();
            let back = ticks.min(self.filled - 1);
            self.lp.set(self.history[(self.head + len - 1 - back) % len]);
        }
        self.in_collision = in_collision;
        let dis = if in_collision { self.lp.output() } else { self.lp.step(f_ext) };
        self.history[self.head] = dis;
        self.head = if self.head + 1 == self.history.len() { 0 } else { self.head + 1 };
        self.filled = (self.filled + 1).min(self.history.len());
        let mut f_c = [f_ext[0] - dis[0], f_ext[1] - dis[1], f_ext[2] - dis[2]];
        if let Some(lp) = self.smooth.as_mut() {
            f_c = lp.step(&f_c);
        }
        let magnitude = (f_c[0] * f_c[0] + f_c[1] * f_c[1] + f_c[2] * f_c[2]).sqrt();
        let direction =
            if magnitude > 0.0 { [f_c[0] / magnitude, f_c[1] / magnitude, f_c[2] / magnitude] } else { [0.0; 3] };
        self.last = Identification { f_dis: dis, f_c, magnitude, direction };
        self.last
    }
}
