//! Runtime dispatch of the dense kernels (the MBKO's products and solves) to code compiled for
//! AVX-512 or AVX2 + FMA when the running CPU has them, so that a portable `x86-64` build still
//! uses the wide units; everything else (and every other CPU) runs the same source compiled for
//! the baseline. Results are identical on one machine from run to run; the paths differ by
//! rounding only (FMA rounds once; the AVX-512 tiles sum in the same order as the AVX2 ones).
//!
//! This module holds the crate's only `unsafe`: calling a `#[target_feature]` function, after
//! checking that the CPU has the features.
#![allow(unsafe_code)]

use std::sync::atomic::{AtomicU8, Ordering};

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

/// Runs `k` at [`level`] (its `run` must be `#[inline(always)]`, and so must what it calls,
/// for the features to reach the loops).
#[inline]
pub(crate) fn dispatch<K: Kernel>(k: K) -> K::Out {
    match level() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `level` returned Avx512 only after detecting AVX-512F on this CPU, which
        // `run_avx512` requires (AVX-512F implies AVX2 and FMA).
        SimdLevel::Avx512 => unsafe { run_avx512(k) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `level` returned Avx2 only after detecting AVX2 and FMA on this CPU, which
        // `run_avx2` requires.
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
