//! Sines and cosines of many angles at once, for the joint transforms of a forward pass.
//!
//! `f64::sin_cos` is a libm call per joint: 24 calls per forward pass of the 24-DoF robot.
//! [`sin_cos_batch`] computes them for a whole configuration in one loop without branches or
//! calls, which the compiler vectorizes (two angles per SSE2 instruction on the x86-64 baseline):
//! Cody–Waite reduction by π/2 in three parts, then Cephes's minimax polynomials for sin and cos
//! on [-π/4, π/4] (S. Moshier, `sin.c`; the cosine with fdlibm's compensation of `1 - r²/2`),
//! both evaluated for every angle, swapped and negated by the quadrant. Within 1 ulp of libm's
//! result for |x| <= [`BATCH_LIMIT`] (test `sin_cos_batch_matches_libm`); larger magnitudes and
//! non-finite angles go to `f64::sin_cos`. What it saves: docs/speed-history.md, session 15
//! (in two alternated runs of `bumper bench`: the pipeline's tick 6–8 %, the dynamics 5–12 %).

/// Largest |x| (rad) reduced by the batch (160 turns); beyond it `f64::sin_cos` (exact
/// reduction). Further out the rounding of the reduced angle adds up to a second ulp (seen from
/// about 5,000 rad on).
pub const BATCH_LIMIT: f64 = 1.0e3;

// π/2 = P1 + P2 + P3 to ~2^-150 (fdlibm's `pio2_1`, `pio2_2`, `pio2_2t`): P1 and P2 have 33
// significant bits, so their products with a quadrant below 2^20 are exact.
const P1: f64 = f64::from_bits(0x3FF9_21FB_5440_0000); // 1.57079632673412561417
const P2: f64 = f64::from_bits(0x3DD0_B461_1A60_0000); // 6.07710050630396597660e-11
const P3: f64 = f64::from_bits(0x3BA3_198A_2E03_7073); // 2.02226624879595063154e-21

/// sin(r) = r + r³ S(r²) on [-π/4, π/4] (Cephes `sincof`, highest power first; the decimals as
/// published, which round to the doubles used).
#[allow(clippy::excessive_precision)]
const S: [f64; 6] = [
    1.589_623_015_765_465_7e-10,
    -2.505_074_776_285_780_7e-8,
    2.755_731_362_138_572_5e-6,
    -1.984_126_982_958_953_9e-4,
    8.333_333_333_322_118_6e-3,
    -1.666_666_666_666_663_1e-1,
];

/// cos(r) = 1 - r²/2 + r⁴ C(r²) on [-π/4, π/4] (Cephes `coscof`, highest power first).
#[allow(clippy::excessive_precision)]
const C: [f64; 6] = [
    -1.135_853_652_138_768_2e-11,
    2.087_570_084_197_473_2e-9,
    -2.755_731_417_929_673_9e-7,
    2.480_158_728_885_170_5e-5,
    -1.388_888_888_887_305_6e-3,
    4.166_666_666_666_659_3e-2,
];

/// Adding and subtracting 1.5·2⁵² rounds a double of magnitude below 2⁵¹ to an integer (ties to
/// even), which then sits in the low bits of the sum's mantissa.
const ROUND: f64 = 6_755_399_441_055_744.0;

/// `s[k], c[k] = sin(x[k]), cos(x[k])` for every k (the three slices of equal length; a shorter
/// `s` or `c` leaves the rest of `x` out).
pub fn sin_cos_batch(x: &[f64], s: &mut [f64], c: &mut [f64]) {
    let mut far = false;
    for ((&x, s), c) in x.iter().zip(s.iter_mut()).zip(c.iter_mut()) {
        far |= !near(x);
        let (sk, ck) = sin_cos_near(x);
        *s = sk;
        *c = ck;
    }
    if far {
        for ((&x, s), c) in x.iter().zip(s.iter_mut()).zip(c.iter_mut()) {
            if !near(x) {
                (*s, *c) = x.sin_cos();
            }
        }
    }
}

/// |x| <= [`BATCH_LIMIT`] (false for NaN).
#[inline(always)]
fn near(x: f64) -> bool {
    x.abs() <= BATCH_LIMIT
}

/// One angle of [`sin_cos_batch`] (|x| <= [`BATCH_LIMIT`]; garbage, never a panic, otherwise).
#[inline(always)]
fn sin_cos_near(x: f64) -> (f64, f64) {
    const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
    let t = x * FRAC_2_PI + ROUND;
    let quadrant = t.to_bits();
    let q = t - ROUND;
    let r = ((x - q * P1) - q * P2) - q * P3;
    let z = r * r;
    // (r itself at r = ±0: the sum would turn -0 into +0.)
    let ps = if r == 0.0 { r } else { r + r * z * horner(&S, z) };
    // 1 - z/2 rounded, plus what that rounding lost (fdlibm's `__kernel_cos`): below 1 ulp.
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let pc = w + (((1.0 - w) - hz) + z * z * horner(&C, z));
    // Quadrant k: (sin, cos) = (ps, pc), (pc, -ps), (-ps, -pc), (-pc, ps) for k = 0, 1, 2, 3.
    let swap = quadrant & 1 == 1;
    let (a, b) = if swap { (pc, ps) } else { (ps, pc) };
    let sign_s = (quadrant & 2) << 62;
    let sign_c = (quadrant.wrapping_add(1) & 2) << 62;
    (f64::from_bits(a.to_bits() ^ sign_s), f64::from_bits(b.to_bits() ^ sign_c))
}

#[inline(always)]
fn horner(p: &[f64; 6], z: f64) -> f64 {
    ((((p[0] * z + p[1]) * z + p[2]) * z + p[3]) * z + p[4]) * z + p[5]
}

#[cfg(test)]
mod tests {
    use super::{BATCH_LIMIT, sin_cos_batch};

    /// Distance in units in the last place of `want` (sign-aware: 0 and -0 are 0 apart).
    fn ulps(got: f64, want: f64) -> f64 {
        if got == want {
            return 0.0;
        }
        let ulp = f64::from_bits(want.abs().to_bits() + 1) - want.abs();
        ((got - want) / ulp).abs()
    }

    #[test]
    fn sin_cos_batch_matches_libm() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut x: Vec<f64> = Vec::new();
        // Joint-like angles, angles near multiples of π/4, tiny and huge magnitudes, specials.
        for _ in 0..200_000 {
            x.push((next() - 0.5) * 4.0 * std::f64::consts::PI);
        }
        for k in -400..=400 {
            let m = f64::from(k) * std::f64::consts::FRAC_PI_4;
            for d in [-1e-12, -1e-15, 0.0, 1e-15, 1e-12] {
                x.push(m + d);
            }
        }
        for e in -320..=5 {
            x.push(10f64.powi(e) * (1.0 + next()));
            x.push(-(10f64.powi(e)));
        }
        for _ in 0..400_000 {
            x.push((next() - 0.5) * 2.0 * BATCH_LIMIT);
        }
        x.extend([
            0.0,
            -0.0,
            BATCH_LIMIT,
            -BATCH_LIMIT,
            1.5e3,
            -3e7,
            1e5,
            1e300,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ]);
        let (mut s, mut c) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        sin_cos_batch(&x, &mut s, &mut c);
        let mut worst = 0.0f64;
        for (k, &xk) in x.iter().enumerate() {
            let (ws, wc) = xk.sin_cos();
            if !xk.is_finite() {
                assert!(s[k].is_nan() && c[k].is_nan(), "{xk}: {} {}", s[k], c[k]);
                continue;
            }
            // Relative to the result's own ulp, and absolute near a zero crossing (where the
            // result is tiny and libm's own error is relative to the argument's reduction).
            let (es, ec) = (ulps(s[k], ws), ulps(c[k], wc));
            let abs_ok = |got: f64, want: f64| (got - want).abs() <= f64::EPSILON * 0.5;
            assert!(es <= 1.0 || abs_ok(s[k], ws), "sin({xk:e}) = {:e}, libm {ws:e} ({es} ulp)", s[k]);
            assert!(ec <= 1.0 || abs_ok(c[k], wc), "cos({xk:e}) = {:e}, libm {wc:e} ({ec} ulp)", c[k]);
            if ws.abs() > 1e-3 && wc.abs() > 1e-3 {
                worst = worst.max(es).max(ec);
            }
            if ws == 0.0 {
                assert_eq!(s[k].to_bits(), ws.to_bits(), "sin({xk:e})");
            }
        }
        assert!(worst <= 1.0, "{worst} ulp");
        // Signed zeros as libm gives them.
        let (mut s, mut c) = ([1.0; 2], [1.0; 2]);
        sin_cos_batch(&[0.0, -0.0], &mut s, &mut c);
        assert_eq!((s[0].to_bits(), s[1].to_bits(), c[0], c[1]), (0.0f64.to_bits(), (-0.0f64).to_bits(), 1.0, 1.0));
    }
}
