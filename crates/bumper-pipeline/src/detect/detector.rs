//! Collision detectors on band-pass filtered forces (Paper 1 Eq. (14); Paper 2 Sec. III-A,
//! flowchart Fig. C-3).
//!
//! [`ConventionalDetector`]: collision while `ε = max_j |F'_j| / b_j > 1`.
//!
//! [`TimeSpanDetector`], the thesis's two-peak detector. A push seen through the band-pass gives
//! a first peak of one sign when it starts and a second peak of the opposite sign when it ends:
//! - phase 0: a collision starts when a component crosses `+b` or `-b` (checked x, y, z for `+b`,
//!   then x, y, z for `-b`, as the author's code); that axis and sign are remembered;
//! - phase 1: in collision until the same axis crosses the *opposite* threshold (the second peak)
//!   → phase 2; or, when all components have stayed inside their thresholds for longer than
//!   `T_no2peaks` without a second peak, the collision ends → phase 0 (with
//!   [`TimeSpanConfig::no2peaks_on_axis`], bumper's option: when the collision's own axis has);
//! - phase 2: not in collision, and no new collision may start until all components have stayed
//!   inside for longer than `T_rippling` → phase 0.
//!
//! Lost ticks ([`TimeSpanDetector::skip`], called by [`crate::EventStage`] from the tick times)
//! count in the warm-up and, in a collision, in `T_no2peaks`; `T_rippling` counts only ticks
//! seen.
//!
//! Nothing is detected during a warm-up after start (the author's code: 1000 samples). The
//! detector starts in phase 2, so that after the warm-up a collision can only start once all
//! components have been inside their thresholds for `T_rippling` (a start-up transient of the
//! observer that outlasts the warm-up is not taken for a collision that would then last until a
//! second peak).

use crate::error::{ConfigError, check_ts};

/// Configuration of [`TimeSpanDetector`] (Table D-9 and the author's code).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeSpanConfig {
    /// Sampling time (s).
    pub ts: f64,
    /// `T_no2peaks` (s), 2.5 in the thesis.
    pub t_no2peaks: f64,
    /// `T_rippling` (s), 0.6 in the thesis.
    pub t_rippling: f64,
    /// Warm-up after start (s); 1000 samples at 400 Hz in the author's code.
    pub warmup: f64,
    /// Release guard (bumper's addition; 0 = the thesis's detector): the second peak ends a
    /// collision only once the identified |F_c| has fallen below this fraction of its peak in the
    /// collision (see [`TimeSpanDetector::step_guarded`]). In [0, 1).
    pub release_fraction: f64,
    /// Bumper's option (false = the thesis's detector): without a second peak, phase 1 ends once
    /// the collision's own axis (the one whose crossing started it) has stayed inside its
    /// threshold for `T_no2peaks`, whatever the other two do. With the author's rule — all three
    /// inside — noise or ripple on another axis that grazes its threshold now and then keeps a
    /// collision open indefinitely, until it merges with the next push.
    pub no2peaks_on_axis: bool,
    /// Release window (s; bumper's option, 0 = the thesis's detector), applied by the pipeline's
    /// event stage across hypotheses: within this time after a collision ended, a new first peak
    /// on that collision's axis with the *opposite* sign of its first peak, while the force moves
    /// back towards its level before the push (a new push the other way moves away from it), is
    /// taken for the release of the push — the second peak that a collision ended without one
    /// (after `T_no2peaks`), or one ended early by a ripple of a varying push, was still owed —
    /// and starts no collision ([`TimeSpanDetector::absorb_release`]). Not applied while
    /// trotting.
    pub release_window: f64,
}

impl TimeSpanConfig {
    /// The thesis's values at sampling time `ts`.
    pub fn thesis(ts: f64) -> Self {
        TimeSpanConfig {
            ts,
            t_no2peaks: 2.5,
            t_rippling: 0.6,
            warmup: 1000.0 * ts,
            release_fraction: 0.0,
            no2peaks_on_axis: false,
            release_window: 0.0,
        }
    }
}

/// A start or end of a detected collision.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Edge {
    /// The collision starts at this tick.
    Start,
    /// The collision ended at this tick (the tick is no longer in collision).
    End,
}

/// One tick of a detector.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Detection {
    /// In collision at this tick.
    pub collision: bool,
    /// Phase of the time-span detector (0, 1, 2); the conventional detector reports 1/0.
    pub phase: u8,
    /// `ε` of Eq. (14).
    pub epsilon: f64,
    /// A start or end at this tick.
    pub edge: Option<Edge>,
}

/// Collision while `ε > 1` (after the warm-up).
#[derive(Clone, Debug)]
pub struct ConventionalDetector {
    warmup_ticks: u64,
    ticks: u64,
    active: bool,
}

impl ConventionalDetector {
    /// Warm-up in seconds at sampling time `ts`.
    pub fn new(ts: f64, warmup: f64) -> Result<Self, ConfigError> {
        check_ts(ts)?;
        if !(warmup.is_finite() && warmup >= 0.0) {
            return Err(ConfigError::OutOfRange {
                what: "detector warm-up (s)".into(),
                value: warmup,
                requirement: "must be finite and >= 0".into(),
            });
        }
        Ok(ConventionalDetector { warmup_ticks: (warmup / ts).round() as u64, ticks: 0, active: false })
    }

    /// True while the ticks stepped so far are within the warm-up (no collision can start).
    pub fn warming_up(&self) -> bool {
        self.ticks <= self.warmup_ticks
    }

    /// `n` ticks lost before the next [`ConventionalDetector::step`]: the warm-up counts them.
    pub fn skip(&mut self, n: u64) {
        self.ticks = self.ticks.saturating_add(n);
    }

    /// One tick with the filtered force and the threshold.
    pub fn step(&mut self, f: &[f64; 3], b: &[f64; 3]) -> Detection {
        self.ticks += 1;
        let eps = crate::detect::threshold::epsilon(f, b);
        let now = self.ticks > self.warmup_ticks && eps > 1.0;
        let edge = match (self.active, now) {
            (false, true) => Some(Edge::Start),
            (true, false) => Some(Edge::End),
            _ => None,
        };
        self.active = now;
        Detection { collision: now, phase: u8::from(now), epsilon: if eps.is_finite() { eps } else { 0.0 }, edge }
    }
}

/// The thesis's time-span detector (see the module docs).
#[derive(Clone, Debug)]
pub struct TimeSpanDetector {
    no2peaks_ticks: u64,
    rippling_ticks: u64,
    warmup_ticks: u64,
    ticks: u64,
    phase: u8,
    axis: usize,
    sign: f64,
    inside: u64,
    /// Phase 1: the opposite threshold was crossed, the end waits for the release.
    crossed: bool,
    /// [`TimeSpanConfig::no2peaks_on_axis`], and the ticks the collision's axis has been inside.
    on_axis: bool,
    inside_axis: u64,
}

impl TimeSpanDetector {
    /// Validates the durations.
    pub fn new(cfg: &TimeSpanConfig) -> Result<Self, ConfigError> {
        check_ts(cfg.ts)?;
        for (what, v) in [
            ("T_no2peaks", cfg.t_no2peaks),
            ("T_rippling", cfg.t_rippling),
            ("warm-up", cfg.warmup),
            ("release window", cfg.release_window),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::OutOfRange {
                    what: format!("time-span detector {what} (s)"),
                    value: v,
                    requirement: "must be finite and >= 0".into(),
                });
            }
        }
        Ok(TimeSpanDetector {
            no2peaks_ticks: (cfg.t_no2peaks / cfg.ts).round() as u64,
            rippling_ticks: (cfg.t_rippling / cfg.ts).round() as u64,
            warmup_ticks: (cfg.warmup / cfg.ts).round() as u64,
            ticks: 0,
            phase: 2,
            axis: 0,
            sign: 1.0,
            inside: 0,
            crossed: false,
            on_axis: cfg.no2peaks_on_axis,
            inside_axis: 0,
        })
    }

    /// The current phase (0, 1, 2).
    pub fn phase(&self) -> u8 {
        self.phase
    }

    /// The axis (0, 1, 2 = x, y, z) and sign (±1) of the crossing that started the current or
    /// last collision (its first peak).
    pub fn first_peak(&self) -> (usize, f64) {
        (self.axis, self.sign)
    }

    /// Takes the collision that started at this tick for a release instead (see
    /// [`TimeSpanConfig::release_window`]): phase 2, so that no collision starts before all
    /// components have stayed inside their thresholds for `T_rippling`, as after a second peak.
    /// Returns the corrected detection of this tick.
    pub fn absorb_release(&mut self, d: Detection) -> Detection {
        self.phase = 2;
        self.inside = 0;
        Detection { collision: false, phase: 2, edge: None, ..d }
    }

    /// `n` ticks lost before the next step (a time gap in the stream; [`crate::EventStage`]
    /// calls this from the tick times). The warm-up and `T_no2peaks` are durations: the hole
    /// counts in the warm-up, and in a collision (phase 1) in the time a component has been
    /// inside its threshold if it was inside before the hole (the next step sees whether it
    /// still is). Otherwise a hole would lengthen every collision it falls in by its own length,
    /// and merge it with the next. `T_rippling` (phase 2) counts only ticks seen: a new collision
    /// can start only after that long of observed quiet, so that the observers' transient after
    /// a long gap is not taken for a push.
    pub fn skip(&mut self, n: u64) {
        self.ticks = self.ticks.saturating_add(n);
        if self.phase == 1 {
            if self.inside > 0 {
                self.inside = self.inside.saturating_add(n);
            }
            if self.inside_axis > 0 {
                self.inside_axis = self.inside_axis.saturating_add(n);
            }
        }
    }

    /// One tick with the filtered force `f` and the threshold `b` (N). A non-finite force keeps
    /// the state and reports the current phase.
    pub fn step(&mut self, f: &[f64; 3], b: &[f64; 3]) -> Detection {
        self.step_guarded(f, b, true)
    }

    /// True while the ticks stepped so far are within the warm-up (no collision can start).
    pub fn warming_up(&self) -> bool {
        self.ticks <= self.warmup_ticks
    }

    /// As [`TimeSpanDetector::step`], with the release guard: in phase 1 the opposite crossing
    /// (the second peak) ends the collision at the first tick at which `released` holds — the
    /// contact force has actually dropped. During a long push whose force varies, the
    /// band-passed force can cross the opposite threshold while the push still holds; the thesis's
    /// detector ends the collision there. `released = true` at every tick is the thesis's detector.
    pub fn step_guarded(&mut self, f: &[f64; 3], b: &[f64; 3], released: bool) -> Detection {
        self.ticks += 1;
        let eps = crate::detect::threshold::epsilon(f, b);
        if !eps.is_finite() {
            return Detection { collision: self.phase == 1, phase: self.phase, epsilon: 0.0, edge: None };
        }
        let all_inside = (0..3).all(|j| f[j].abs() <= b[j]);
        self.inside = if all_inside { self.inside + 1 } else { 0 };
        let axis_inside = f[self.axis].abs() <= b[self.axis];
        self.inside_axis = if axis_inside { self.inside_axis + 1 } else { 0 };
        let mut edge = None;
        match self.phase {
            0 => {
                if self.ticks > self.warmup_ticks {
                    let hit = (0..3)
                        .find(|&j| f[j] > b[j])
                        .map(|j| (j, 1.0))
                        .or_else(|| (0..3).find(|&j| f[j] < -b[j]).map(|j| (j, -1.0)));
                    if let Some((j, s)) = hit {
                        self.phase = 1;
                        self.axis = j;
                        self.sign = s;
                        self.inside = 0;
                        self.inside_axis = 0;
                        self.crossed = false;
                        edge = Some(Edge::Start);
                    }
                }
            }
            1 => {
                let j = self.axis;
                self.crossed |= self.sign * f[j] < -b[j];
                if self.crossed && released {
                    // The second peak: the contact ended.
                    self.phase = 2;
                    self.inside = 0;
                    edge = Some(Edge::End);
                } else if (if self.on_axis { self.inside_axis } else { self.inside }) > self.no2peaks_ticks {
                    self.phase = 0;
                    edge = Some(Edge::End);
                }
            }
            _ => {
                if self.inside > self.rippling_ticks && self.ticks > self.warmup_ticks {
                    self.phase = 0;
                }
            }
        }
        Detection { collision: self.phase == 1, phase: self.phase, epsilon: eps, edge }
    }
}
