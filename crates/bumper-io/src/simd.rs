//! The log reader's row splitting and number parsing with SSE4.1 (x86-64 CPUs since 2008, checked
//! at run time): sixteen bytes per instruction where the portable path
//! ([`crate::rows::Rows::split_parse`]'s own loop) works on eight-byte words.
//!
//! A row's commas come from one comparison per sixteen bytes, so every field's start and end are
//! known before it is parsed and the fields' parses do not wait for one another. A field of at
//! most sixteen bytes of the shape loggers write, `[+-]digits[.digits]` with at least one digit,
//! is then valued in a few vector instructions: the dot and the sign are shuffled out
//! (`pshufb`), the digits right-aligned in a sixteen-byte register and combined pairwise by
//! multiply-adds (`pmaddubsw`, `pmaddwd`, `packusdw`) into one integer significand, and the
//! value is that significand over a power of ten, one correctly rounded division (Clinger's
//! fast path, taken only for significands up to 2^53, like [`crate::log::parse_prefix`]); the
//! row's divisions are done together after its last field, two or more per instruction. Any
//! other field (longer, with an exponent, a NaN spelling, a blank, a stray byte) takes the
//! portable parsers, so the numbers are those of the portable path bit for bit (test
//! `row_parsers_agree_with_std` in `rows`).
//!
//! This module holds the crate's `unsafe` apart from [`crate::inflate`]: the SSE4.1 function,
//! called after the CPU was checked for it, and its unaligned loads, which stay inside the row's
//! buffer because the caller checks it has [`LOOKAHEAD`] bytes past the row.
#![allow(unsafe_code)]

/// Bytes a row's buffer must hold past the row's end: the loads of sixteen bytes at any field
/// start, and of the 64-byte block of the row's last bytes.
pub(crate) const LOOKAHEAD: usize = 64;

/// Set: [`split_parse`] declines, so the portable path parses every row (the fuzzer's
/// differential `log` target reads each input both ways).
pub(crate) static FORCE_PORTABLE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Splits the row `buf[..n]` at its commas into `ends` (each field's end offset) and parses each
/// field `c` with `numeric[c]` into `vals[c]`, listing in `slow` those for the general parser,
/// like the portable loop; `false` (nothing done) when the CPU lacks SSE4.1 or `buf` holds fewer
/// than [`LOOKAHEAD`] bytes past `n`. `divisors` is scratch kept by the caller between rows
/// (sized to `vals` here on first use, every entry 1 between calls).
pub(crate) fn split_parse(
    buf: &[u8],
    n: usize,
    numeric: &[bool],
    vals: &mut [f64],
    slow: &mut Vec<usize>,
    ends: &mut Vec<usize>,
    divisors: &mut Vec<f64>,
) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        if buf.len() >= n + LOOKAHEAD
            && !FORCE_PORTABLE.load(std::sync::atomic::Ordering::Relaxed)
            && std::arch::is_x86_feature_detected!("sse4.1")
            && std::arch::is_x86_feature_detected!("popcnt")
        {
            // SAFETY: the CPU has SSE4.1 and POPCNT (checked above), and `buf` extends LOOKAHEAD
            // bytes past `n`, which is all the function's loads need.
            unsafe { x86::split_parse_sse41(buf, n, numeric, vals, slow, ends, divisors) };
            return true;
        }
    }
    let _ = (buf, n, numeric, vals, slow, ends, divisors);
    false
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use crate::log::POW10;
    use crate::rows::{field_value, store};
    use std::arch::x86_64::*;

    /// For a field with sign byte `sg` (0 or 1) and dot at offset `d` (0..=16; 16: none in the
    /// sixteen bytes), the `pshufb` indices that move its digits to the front: output byte `i`
    /// takes input byte `i + sg`, one further from the dot on (0x80 past the register: zero).
    const COMPACT: [[[u8; 16]; 17]; 2] = {
        let mut t = [[[0x80u8; 16]; 17]; 2];
        let mut sg = 0;
        while sg < 2 {
            let mut d = 0;
            while d <= 16 {
                let mut i = 0;
                while i < 16 {
                    let j = i + sg + if i + sg >= d { 1 } else { 0 };
                    if j < 16 {
                        t[sg][d][i] = j as u8;
                    }
                    i += 1;
                }
                d += 1;
            }
            sg += 1;
        }
        t
    };

    /// For `nd` (0..=16) digits at the front, the `pshufb` indices that right-align them in
    /// sixteen bytes, zeros (0x80) before them.
    const RIGHT: [[u8; 16]; 17] = {
        let mut t = [[0x80u8; 16]; 17];
        let mut nd = 0;
        while nd <= 16 {
            let mut j = 16 - nd;
            while j < 16 {
                t[nd][j] = (j + nd - 16) as u8;
                j += 1;
            }
            nd += 1;
        }
        t
    };

    /// The field `buf[s..end]` on the vector fast path as its signed significand and the power
    /// of ten to divide it by (the value is their correctly rounded quotient, which the caller
    /// forms for the whole row at once), or None (the portable parsers decide). The caller
    /// guarantees `s + 16 <= buf.len()`.
    #[inline]
    #[target_feature(enable = "sse2,ssse3,sse4.1,popcnt")]
    unsafe fn field16(buf: &[u8], s: usize, end: usize) -> Option<(f64, f64)> {
        let len = end - s;
        if len > 16 {
            return None;
        }
        // SAFETY: s + 16 <= buf.len() (caller), an unaligned load.
        let v = unsafe { _mm_loadu_si128(buf.as_ptr().add(s).cast()) };
        let lenmask = (1u32 << len) - 1;
        let t = _mm_sub_epi8(v, _mm_set1_epi8(b'0' as i8));
        let digit = _mm_cmpeq_epi8(_mm_min_epu8(t, _mm_set1_epi8(9)), t);
        let dm = _mm_movemask_epi8(digit) as u32 & lenmask;
        let dotm = _mm_movemask_epi8(_mm_cmpeq_epi8(v, _mm_set1_epi8(b'.' as i8))) as u32 & lenmask;
        let c0 = buf[s];
        let neg = c0 == b'-';
        let sg = usize::from(neg | (c0 == b'+'));
        let ok = ((dm | dotm | sg as u32) == lenmask) & (dotm & dotm.wrapping_sub(1) == 0) & (dm != 0);
        let d = (dotm | (1 << len)).trailing_zeros() as usize;
        let nd = dm.count_ones() as usize;
        // SAFETY: the tables' rows are 16 bytes, unaligned loads.
        let (compact, right) = unsafe {
            (
                _mm_loadu_si128(COMPACT[sg][d.min(16)].as_ptr().cast()),
                _mm_loadu_si128(RIGHT[nd.min(16)].as_ptr().cast()),
            )
        };
        let digits = _mm_shuffle_epi8(_mm_shuffle_epi8(t, compact), right);
        let pairs = _mm_maddubs_epi16(digits, _mm_set1_epi16(0x010A));
        let quads = _mm_madd_epi16(pairs, _mm_set1_epi32(0x0001_0064));
        let quads = _mm_packus_epi32(quads, quads);
        let octs = _mm_madd_epi16(quads, _mm_set1_epi32(0x0001_2710));
        let hi = _mm_cvtsi128_si32(octs) as u32 as u64;
        let lo = _mm_extract_epi32::<1>(octs) as u32 as u64;
        let mant = hi * 100_000_000 + lo;
        let frac = (len - d).saturating_sub(1);
        // Exact (mant <= 2^53); the sign before the division, as round-to-nearest is symmetric.
        let m = f64::from_bits((mant as f64).to_bits() | (u64::from(neg) << 63));
        (ok & (mant <= 1u64 << 53)).then_some((m, POW10[frac]))
    }

    /// [`super::split_parse`] with SSE4.1. The caller guarantees the CPU has it and
    /// `buf.len() >= n + LOOKAHEAD`.
    #[target_feature(enable = "sse2,ssse3,sse4.1,popcnt")]
    pub(super) unsafe fn split_parse_sse41(
        buf: &[u8],
        n: usize,
        numeric: &[bool],
        vals: &mut [f64],
        slow: &mut Vec<usize>,
        ends: &mut Vec<usize>,
        divisors: &mut Vec<f64>,
    ) {
        // Every entry of `divisors` is 1 between rows; a field on the fast path leaves its
        // significand in `vals[c]` and its power of ten in `divisors[c]`, and the row's
        // divisions are done together at the end. (One division per field, in line, was a third
        // of the parse: each field's retirement waited for its division.)
        if divisors.len() < vals.len() {
            divisors.resize(vals.len(), 1.0);
        }
        // Field `c`, `buf[start..end]`: its end, and its value or its place in the slow list
        // (a macro, not a closure or a function: inlined at both places for certain).
        macro_rules! field {
            ($c:expr, $start:expr, $end:expr) => {{
                let (c, start, end) = ($c, $start, $end);
                ends.push(end);
                if numeric.get(c) == Some(&true) {
                    // SAFETY: start <= n and buf.len() >= n + 64 (caller).
                    match unsafe { field16(buf, start, end) } {
                        Some((m, p)) => {
                            if let (Some(v), Some(d)) = (vals.get_mut(c), divisors.get_mut(c)) {
                                *v = m;
                                *d = p;
                            }
                        }
                        None => store(c, field_value(buf, start, end), vals, slow),
                    }
                }
            }};
        }
        let commas = _mm_set1_epi8(b',' as i8);
        let mask16 = |at: usize| {
            // SAFETY: at < n + 48 and buf.len() >= n + 64 (caller): 16 bytes from `at` are in it.
            let v = unsafe { _mm_loadu_si128(buf.as_ptr().add(at).cast()) };
            u64::from(_mm_movemask_epi8(_mm_cmpeq_epi8(v, commas)) as u16)
        };
        let (mut c, mut start, mut base) = (0, 0, 0);
        // 64 bytes a step: a row's ~100 fields take ~14 exits of the inner loop, each a likely
        // mispredicted branch, instead of ~54 with a step of 16.
        while base < n {
            let mut m = mask16(base) | mask16(base + 16) << 16 | mask16(base + 32) << 32 | mask16(base + 48) << 48;
            if n - base < 64 {
                m &= (1u64 << (n - base)) - 1;
            }
            while m != 0 {
                let end = base + m.trailing_zeros() as usize;
                field!(c, start, end);
                c += 1;
                start = end + 1;
                m &= m - 1;
            }
            base += 64;
        }
        field!(c, start, n);
        let k = ends.len().min(vals.len()).min(divisors.len());
        for (v, d) in vals[..k].iter_mut().zip(divisors[..k].iter_mut()) {
            // A value not on the fast path has divisor 1 and keeps its bits exactly.
            let q = *v / *d;
            *v = if *d != 1.0 { q } else { *v };
            *d = 1.0;
        }
    }
}
