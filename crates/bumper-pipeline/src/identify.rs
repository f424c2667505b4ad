//! Step 4: collision identification (Paper 2 Sec. III-C, Eq. (6)).
//!
//! The disturbance `F_dis` (model error, unmodeled payloads, noise) is tracked by a first-order
//! low-pass of the hypothesis force while no collision is detected,
//! `F_dis(k) = a F_dis(k-1) + (1 - a) F_ext(k)`, `a = exp(-2π f_c T_s)` (f_c = 0.5 Hz) — Eq. (6) as
//! printed swaps `a` and `1 - a`; this is the author's code. During a detected collision it is
//! frozen at its value of the tick before the detection, and the collision force is
//! `F_c = F_ext - F_dis` (N, world frame), reported with its magnitude and unit direction.

use crate::detect::filter::LowPass;
use crate::error::ConfigError;

/// The identified collision force of one tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Identification {
    /// Disturbance estimate `F_dis` (N).
    pub f_dis: [f64; 3],
    /// Collision force `F_c = F_ext - F_dis` (N).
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
}

impl Identifier {
    /// `f_c_hz`: cut-off of the disturbance low-pass (0.5 Hz in the thesis).
    pub fn new(ts: f64, f_c_hz: f64) -> Result<Self, ConfigError> {
        Ok(Identifier { lp: LowPass::new(ts, f_c_hz)?, last: Identification::default() })
    }

    /// One tick: `f_ext` the hypothesis force (N), `in_collision` the detector's output at this
    /// tick. Non-finite forces return the last identification.
    pub fn step(&mut self, f_ext: &[f64; 3], in_collision: bool) -> Identification {
        if f_ext.iter().any(|x| !x.is_finite()) {
            return self.last;
        }
        let dis = if in_collision { self.lp.output() } else { self.lp.step(f_ext) };
        let f_c = [f_ext[0] - dis[0], f_ext[1] - dis[1], f_ext[2] - dis[2]];
        let magnitude = (f_c[0] * f_c[0] + f_c[1] * f_c[1] + f_c[2] * f_c[2]).sqrt();
        let direction =
            if magnitude > 0.0 { [f_c[0] / magnitude, f_c[1] / magnitude, f_c[2] / magnitude] } else { [0.0; 3] };
        self.last = Identification { f_dis: dis, f_c, magnitude, direction };
        self.last
    }
}
