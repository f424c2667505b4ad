//! Runtime dispatch of the dense kernels (the MBKO's products and solves) to code compiled for
//! AVX2 + FMA when the running CPU has them, so that a portable `x86-64` build still uses the
//! wide units; everything else (and every other CPU) runs the same source compiled for the
//! baseline. Results are identical on one machine from run to run; the two paths differ by
//! rounding only (FMA rounds once).
//!
//! This module holds the crate's only `unsafe`: calling a `#[target_feature]` function, after
//! checking that the CPU has the features.
#![allow(unsafe_code)]

use std::sync::atomic::{AtomicBool, Ordering};

static SCALAR_ONLY: AtomicBool = AtomicBool::new(false);

/// Forces the baseline code path (`true`) or lets the CPU's features choose (`false`, the
/// default). For tests and for comparing the paths; not needed in normal use.
pub fn force_baseline(on: bool) {
    SCALAR_ONLY.store(on, Ordering::Relaxed);
}

/// A kernel compiled twice: `run::<true>` may use fused multiply-adds ([`madd`]).
pub(crate) trait Kernel {
    type Out;
    fn run<const FMA: bool>(self) -> Self::Out;
}

/// Runs `k` with AVX2 + FMA when available (its `run` must be `#[inline(always)]`, and so must
/// what it calls, for the features to reach the loops).
#[inline]
pub(crate) fn dispatch<K: Kernel>(k: K) -> K::Out {
    #[cfg(target_arch = "x86_64")]
    {
        if !SCALAR_ONLY.load(Ordering::Relaxed)
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: `run_avx2` requires AVX2 and FMA, which were detected on this CPU just above.
            return unsafe { run_avx2(k) };
        }
    }
    k.run::<false>()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn run_avx2<K: Kernel>(k: K) -> K::Out {
    k.run::<true>()
}

/// `a b + c`, fused when `FMA`.
#[inline(always)]
pub(crate) fn madd<const FMA: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FMA { a.mul_add(b, c) } else { a * b + c }
}
