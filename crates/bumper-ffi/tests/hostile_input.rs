//! The C interface under hostile input: 20,000 ticks of random states, one in eight with NaN,
//! ±Inf, huge or subnormal entries, with wrong lengths, unknown modes, backward and repeated
//! times and arbitrary contact bytes mixed in. No call may panic (`BUMPER_ERR_INTERNAL`), every
//! accepted tick returns the hypotheses' count with finite outputs, every rejected one the code
//! its argument calls for, and the counters add up.

use bumper_ffi::*;
use std::ffi::CString;

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    /// A uniform value in (-scale/2, scale/2).
    fn value(&mut self, scale: f64) -> f64 {
        scale * ((self.next() >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
    }
    /// A poison value: NaN, ±Inf, ±1e300 or a subnormal.
    fn poison(&mut self) -> f64 {
        [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300, f64::MIN_POSITIVE / 4.0][self.below(6) as usize]
    }
}

/// A pipeline for the bundled quadruped and its sizes `(nq, nv, feet, hypotheses)`.
fn anymal_pipeline() -> (*mut BumperPipeline, usize, usize, usize, usize) {
    let robot = CString::new("builtin:anymal-kinova").expect("no NUL");
    // SAFETY: a NUL-terminated string; no error buffer.
    let p = unsafe { bumper_pipeline_new(robot.as_ptr(), 1, std::ptr::null(), std::ptr::null_mut(), 0) };
    assert!(!p.is_null());
    // SAFETY: `p` is live.
    let (nq, nv, feet, nh) = unsafe {
        (bumper_pipeline_nq(p), bumper_pipeline_nv(p), bumper_pipeline_feet(p), bumper_pipeline_hypotheses(p))
    };
    (p, nq, nv, feet, nh)
}

#[test]
fn hostile_ticks_never_panic_and_never_give_non_finite_outputs() {
    let (p, nq, nv, feet, nh) = anymal_pipeline();
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let (mut q, mut v, mut tau, mut vdes) =
        (vec![0.0; nq + 2], vec![0.0; nv + 2], vec![0.0; nv + 2], vec![0.0; nv + 2]);
    let mut contact = vec![1u8; feet + 2];
    let mut out = vec![BumperHypothesisOutput::default(); nh];
    let mut tau_ext = vec![0.0; nv];
    let (mut accepted, mut t) = (0u64, 0.0);
    for k in 0..20_000 {
        // Time: mostly forward by T_s, sometimes repeated, backwards, a gap or not finite.
        t = match rng.below(50) {
            0 => t,
            1 => t - 1.0,
            2 => t + 0.7,
            3 => f64::NAN,
            _ => t + 0.0025,
        };
        if !t.is_finite() {
            t = k as f64 * 0.0025;
        }
        for x in q.iter_mut() {
            *x = rng.value(2.0);
        }
        // A mostly unit quaternion, so that most ticks exercise the whole pipeline.
        if rng.below(4) != 0 {
            q[3..7].copy_from_slice(&[0.0, 0.0, 0.0, 1.0]);
        }
        for x in v.iter_mut().chain(tau.iter_mut()).chain(vdes.iter_mut()) {
            *x = rng.value(20.0);
        }
        // One tick in eight: one to three entries of q, v, tau or vdes poisoned.
        if rng.below(8) == 0 {
            for _ in 0..1 + rng.below(3) {
                let x = rng.poison();
                match rng.below(4) {
                    0 => q[rng.below(nq as u64) as usize] = x,
                    1 => v[rng.below(nv as u64) as usize] = x,
                    2 => tau[rng.below(nv as u64) as usize] = x,
                    _ => vdes[rng.below(nv as u64) as usize] = x,
                }
            }
        }
        for c in contact.iter_mut() {
            *c = rng.below(256) as u8;
        }
        let nq_k = if rng.below(30) == 0 { nq + 1 } else { nq };
        let ncontact = [0, feet, feet, feet, feet - 1][rng.below(5) as usize];
        let nvdes = [0, nv, nv, nv + 1][rng.below(4) as usize];
        let mode =
            [BUMPER_MODE_RULE, BUMPER_MODE_STANCE, BUMPER_MODE_ARM_MOTION, BUMPER_MODE_TROT, 9][rng.below(5) as usize];
        let ft = [rng.value(30.0), rng.value(30.0), if rng.below(20) == 0 { rng.poison() } else { 0.0 }, 0.0, 0.0, 0.0];
        let tick = BumperTickInput {
            t,
            q: q.as_ptr(),
            nq: nq_k,
            v: v.as_ptr(),
            nv,
            tau: tau.as_ptr(),
            ntau: nv,
            vdes: vdes.as_ptr(),
            nvdes,
            contact: contact.as_ptr(),
            ncontact,
            ft: if rng.below(2) == 0 { ft.as_ptr() } else { std::ptr::null() },
            mode,
            gap: (rng.below(100) == 0) as u8,
        };
        let want = if nq_k != nq || nvdes == nv + 1 || ncontact == feet - 1 {
            BUMPER_ERR_LENGTH
        } else if mode == 9 {
            BUMPER_ERR_MODE
        } else {
            nh as i32
        };
        // SAFETY: `p` live; every array has at least the length given; `out` has nh entries.
        let got = unsafe { bumper_pipeline_step(p, &tick, out.as_mut_ptr(), out.len()) };
        assert_eq!(got, want, "tick {k}");
        if got >= 0 {
            accepted += 1;
            for o in &out {
                let all = o.force.iter().chain(&o.filtered).chain(&o.threshold).chain(&o.f_dis).chain(&o.f_c);
                assert!(all.chain([&o.epsilon, &o.f_c_magnitude]).all(|x| x.is_finite()), "tick {k}: {o:?}");
            }
            // SAFETY: `p` live; `tau_ext` has nv entries.
            assert_eq!(unsafe { bumper_pipeline_tau_ext(p, tau_ext.as_mut_ptr(), nv) }, BUMPER_OK);
            assert!(tau_ext.iter().all(|x| x.is_finite()), "tick {k}: τ̂_ext");
            // The contact set: bytes 0 or 1; after a used tick it holds every foot whose flag is
            // set (all of them without flags), and the feet held after their flags cleared.
            let mut set = vec![7u8; feet + 1];
            // SAFETY: `p` live; `set` has feet + 1 bytes; a NULL pipeline is refused.
            unsafe {
                assert_eq!(bumper_pipeline_contact_set(p, set.as_mut_ptr(), feet + 1), BUMPER_ERR_LENGTH);
                assert_eq!(bumper_pipeline_contact_set(std::ptr::null(), set.as_mut_ptr(), feet), BUMPER_ERR_NULL);
                assert_eq!(bumper_pipeline_contact_set(p, set.as_mut_ptr(), feet), BUMPER_OK);
            }
            assert!(set[..feet].iter().all(|&b| b <= 1) && set[feet] == 7, "tick {k}: {set:?}");
            // SAFETY: `p` live.
            let status = unsafe { bumper_pipeline_status(p, std::ptr::null_mut()) };
            if (BUMPER_STATUS_ARMED..=BUMPER_STATUS_REANCHORED).contains(&status) {
                for j in 0..feet {
                    let flag = ncontact == 0 || contact[j] != 0;
                    assert!(!flag || set[j] == 1, "tick {k}: foot {j} flagged but not in the set {set:?}");
                }
            }
            let mut ev = BumperEvent::default();
            // SAFETY: `p` live, `ev` writable.
            unsafe {
                assert!(bumper_pipeline_take_start(p, &mut ev) >= 0);
                assert!(bumper_pipeline_take_event(p, &mut ev) >= 0);
            }
        }
    }
    let mut st = BumperStats::default();
    // SAFETY: `p` live, `st` writable; `p` freed once.
    unsafe {
        assert_eq!(bumper_pipeline_stats(p, &mut st), BUMPER_OK);
        bumper_pipeline_free(p);
    }
    assert_eq!(st.ticks, accepted, "every accepted tick is counted, no rejected one");
    assert!(st.skipped_nonfinite > 0 && st.duplicates > 0 && st.time_backwards > 0 && st.gaps > 0, "{st:?}");
    // About one tick in ten carries a NaN/Inf (poisoned q, v or tau, or a non-finite time); the
    // others ran the whole pipeline.
    assert!(st.skipped_nonfinite > accepted / 40 && st.skipped_nonfinite < accepted / 5, "{st:?}");
}

/// `bumper_pipeline_contact_set` against the hold: a foot whose flag clears stays in the set for
/// `contact_hold` (0.1 s, 40 ticks with the clearing one) and then leaves it; the others stay.
#[test]
fn the_contact_set_holds_a_lifted_foot_for_the_hold_then_drops_it() {
    let (p, nq, nv, feet, nh) = anymal_pipeline();
    let mut q = vec![0.0; nq];
    q[6] = 1.0;
    let (v, tau) = (vec![0.0; nv], vec![0.0; nv]);
    let mut out = vec![BumperHypothesisOutput::default(); nh];
    let mut set = vec![0u8; feet];
    let mut left = None;
    for k in 0..200 {
        let mut contact = vec![1u8; feet];
        if k >= 100 {
            contact[0] = 0;
        }
        let tick = BumperTickInput {
            t: k as f64 * 0.0025,
            q: q.as_ptr(),
            nq,
            v: v.as_ptr(),
            nv,
            tau: tau.as_ptr(),
            ntau: nv,
            vdes: std::ptr::null(),
            nvdes: 0,
            contact: contact.as_ptr(),
            ncontact: feet,
            ft: std::ptr::null(),
            mode: BUMPER_MODE_STANCE,
            gap: 0,
        };
        // SAFETY: `p` live; the arrays have the lengths given; `out` has nh entries, `set` feet.
        unsafe {
            assert_eq!(bumper_pipeline_step(p, &tick, out.as_mut_ptr(), nh), nh as i32, "tick {k}");
            assert_eq!(bumper_pipeline_contact_set(p, set.as_mut_ptr(), feet), BUMPER_OK);
        }
        assert!(set[1..].iter().all(|&b| b == 1), "tick {k}: {set:?}");
        if set[0] == 0 && left.is_none() {
            left = Some(k);
        }
        if left.is_some() {
            assert_eq!(set[0], 0, "tick {k}: the foot came back");
        }
    }
    // SAFETY: `p` live, freed once.
    unsafe { bumper_pipeline_free(p) };
    assert_eq!(left, Some(139), "the lifted foot leaves the set after its hold");
}
