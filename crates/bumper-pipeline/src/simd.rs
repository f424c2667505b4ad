//! Runtime dispatch of the dense kernels (the MBKO's products and solves) to code compiled for
//! AVX-512 or AVX2 + FMA when the running CPU has them, so that a portable `x86-64` build still
//! uses the wide units; everything else (and every other CPU) runs the same source compiled for
//! the baseline. Results are identical on one machine from run to run; the paths differ by
//! rounding only (FMA rounds once; the AVX-512 tiles sum in the same order as the AVX2 ones).
//!
//! AVX-512 was up to 2x slower than AVX2 on the Intel Xeon VM of sessions 12–13 (the MBKO
//! 17–23 us against 10.2–10.7 us in `cargo run --release -p bumper-pipeline --example mbko_loop
//! -- 40000 avx512|avx2`, and in `bumper bench`), though not in criterion's bench: the product
//! kernel's 16 x 12 AVX-512 tile was compiled with its loop over the 12 columns rolled in those
//! binaries, so its accumulators lived on the stack (session 13 found it with `perf annotate`;
//! the tiles are now 16 x 6, see `estimate::kalman`'s product kernel). Since the two paths give
//! bit-identical results (test `mbko_is_bit_identical_with_avx2_and_avx512`), a
//! [`LevelChooser`] still times both on a kernel's first ticks and keeps the faster: the choice
//! changes the speed, never the numbers, and guards against such compiler-dependent slowdowns.
//!
//! This module holds the crate's only `unsafe`: calling a `#[target_feature]` function, after
//! checking that the CPU has the features.
#![allow(unsafe_code)]

use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};

/// The instruction sets the dense kernels may use, narrowest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum SimdLevel {
    /// The target's baseline (SSE2 on x86-64).
    Baseline,
    /// AVX2 + FMA: 16 registers of 4 doubles.
    Avx2,
    /// AVX-512F: 32 registers of 8 doubles (wider product tiles).
    Avx512,
}

static MAX_LEVEL: AtomicU8 = AtomicU8::new(SimdLevel::Avx512 as u8);
static ADAPTIVE: AtomicBool = AtomicBool::new(true);

/// Whether [`LevelChooser`]s may pick AVX2 over AVX-512 when it measures faster (`true`, the
/// default) or always run [`level`] (`false`: for tests and for comparing the paths).
pub fn set_adaptive(on: bool) {
    ADAPTIVE.store(on, Ordering::Relaxed);
}

/// Ticks timed per level before a [`LevelChooser`] decides.
pub const CHOOSER_SAMPLES: u32 = 16;

/// Chooses, for one kernel instance, between AVX-512 and AVX2 (bit-identical paths) by the
/// fastest of [`CHOOSER_SAMPLES`] timed ticks of each, alternated over its first ticks; then
/// keeps that choice. Within the cap of [`limit_level`]; below AVX-512 there is nothing to
/// choose (the baseline rounds differently) and nothing is timed. No allocation.
#[derive(Clone, Copy, Debug)]
pub struct LevelChooser {
    /// Fastest tick seen (ns) with AVX-512, with AVX2.
    best: [u64; 2],
    /// Ticks timed so far.
    timed: u32,
    /// The choice, once made.
    chosen: Option<SimdLevel>,
}

impl Default for LevelChooser {
    fn default() -> Self {
        LevelChooser { best: [u64::MAX; 2], timed: 0, chosen: None }
    }
}

impl LevelChooser {
    /// Runs `k` at this instance's level (timing it while the choice is open).
    #[inline]
    pub(crate) fn dispatch<K: Kernel>(&mut self, k: K) -> K::Out {
        let widest = level();
        if widest != SimdLevel::Avx512 || !ADAPTIVE.load(Ordering::Relaxed) || !avx2_fma() {
            return dispatch_at(widest, k);
        }
        if let Some(l) = self.chosen {
            return dispatch_at(l, k);
        }
        let slot = (self.timed % 2) as usize;
        let l = if slot == 0 { SimdLevel::Avx512 } else { SimdLevel::Avx2 };
        let clock = std::time::Instant::now();
        let out = dispatch_at(l, k);
        let ns = u64::try_from(clock.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.best[slot] = self.best[slot].min(ns);
        self.timed += 1;
        if self.timed >= 2 * CHOOSER_SAMPLES {
            self.chosen = Some(if self.best[1] < self.best[0] { SimdLevel::Avx2 } else { SimdLevel::Avx512 });
        }
        out
    }

    /// The level chosen, once the first ticks are timed (None before, or without AVX-512).
    pub fn chosen(&self) -> Option<SimdLevel> {
        self.chosen
    }
}

/// Caps the level the kernels may use (the CPU's features still decide below the cap); the
/// default is no cap. For tests and for comparing the paths; not needed in normal use.
pub fn limit_level(max: SimdLevel) {
    MAX_LEVEL.store(max as u8, Ordering::Relaxed);
}

/// Forces the baseline code path (`true`) or lets the CPU's features choose (`false`, the
/// default): [`limit_level`] with the baseline or with no cap.
pub fn force_baseline(on: bool) {
    limit_level(if on { SimdLevel::Baseline } else { SimdLevel::Avx512 });
}

/// The level the kernels run at now: the widest the CPU has, within the cap.
pub fn level() -> SimdLevel {
    let cap = MAX_LEVEL.load(Ordering::Relaxed);
    #[cfg(target_arch = "x86_64")]
    {
        if cap >= SimdLevel::Avx512 as u8 && std::arch::is_x86_feature_detected!("avx512f") {
            return SimdLevel::Avx512;
        }
        if cap >= SimdLevel::Avx2 as u8
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            return SimdLevel::Avx2;
        }
    }
    let _ = cap;
    SimdLevel::Baseline
}

/// A kernel compiled three times: `run::<true, _>` may use fused multiply-adds ([`madd`]),
/// `run::<true, true>` runs with AVX-512 (32 vector registers of 8 lanes: wider tiles).
pub(crate) trait Kernel {
    type Out;
    fn run<const FMA: bool, const WIDE: bool>(self) -> Self::Out;
}

/// True when the CPU has AVX2 and FMA.
fn avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Runs `k` at `l`, which must not exceed [`level`] (the CPU's features). Its `run` must be
/// `#[inline(always)]`, and so must what it calls, for the features to reach the loops.
#[inline]
fn dispatch_at<K: Kernel>(l: SimdLevel, k: K) -> K::Out {
    match l {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: callers pass Avx512 only when `level` returned it, after detecting
        // AVX-512F on this CPU, which `run_avx512` requires (AVX-512F implies AVX2 and FMA).
        SimdLevel::Avx512 => unsafe { run_avx512(k) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: callers pass Avx2 only when `level` returned it (after detecting AVX2 and
        // FMA) or, from a LevelChooser, after `avx2_fma` detected them; `run_avx2` needs them.
        SimdLevel::Avx2 => unsafe { run_avx2(k) },
        _ => k.run::<false, false>(),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn run_avx512<K: Kernel>(k: K) -> K::Out {
    k.run::<true, true>()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn run_avx2<K: Kernel>(k: K) -> K::Out {
    k.run::<true, false>()
}

/// `a b + c`, fused when `FMA`.
#[inline(always)]
pub(crate) fn madd<const FMA: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FMA { a.mul_add(b, c) } else { a * b + c }
}

#[cfg(test)]
mod tests {
    use super::{CHOOSER_SAMPLES, Kernel, LevelChooser, SimdLevel, level};
    use std::time::{Duration, Instant};

    /// Spins for `wide` with AVX-512 and `narrow` otherwise, and says which path ran.
    struct Spin {
        wide: Duration,
        narrow: Duration,
    }

    impl Kernel for Spin {
        type Out = bool;
        #[inline(always)]
        fn run<const FMA: bool, const WIDE: bool>(self) -> bool {
            let until = Instant::now() + if WIDE { self.wide } else { self.narrow };
            while Instant::now() < until {}
            WIDE
        }
    }

    #[test]
    fn the_chooser_keeps_the_faster_path_after_timing_both() {
        // The slower path spins 25x longer than the faster: its fastest tick cannot come out
        // below the faster path's unless every one of the faster path's ticks stalled that long.
        let (fast, slow) = (Duration::from_micros(2), Duration::from_micros(50));
        for (wide, narrow, want) in [(slow, fast, SimdLevel::Avx2), (fast, slow, SimdLevel::Avx512)] {
            let mut c = LevelChooser::default();
            let mut wide_runs = 0;
            for _ in 0..2 * CHOOSER_SAMPLES + 10 {
                wide_runs += u32::from(c.dispatch(Spin { wide, narrow }));
            }
            if level() != SimdLevel::Avx512 {
                // Nothing to choose on this CPU: the widest level every time.
                assert_eq!(c.chosen(), None);
                continue;
            }
            assert_eq!(c.chosen(), Some(want));
            // Half the timed ticks ran each path, then the chosen one only.
            let after = if want == SimdLevel::Avx512 { 10 } else { 0 };
            assert_eq!(wide_runs, CHOOSER_SAMPLES + after);
        }
    }
}
