//! Isolation (chain rule over body groups) and identification (Eq. (6)) on synthetic signals.

mod common;

use bumper_pipeline::detect::BandPassConfig;
use bumper_pipeline::identify::Identifier;
use bumper_pipeline::isolate::{BodyGroup, IsolationConfig, Isolator};
use std::f64::consts::PI;

const TS: f64 = 0.0025;

fn push(t: f64, t0: f64, mag: f64) -> f64 {
    let s = t - t0;
    if !(0.0..=2.6).contains(&s) {
        0.0
    } else if s < 0.3 {
        mag * (0.5 - 0.5 * (PI * s / 0.3).cos())
    } else if s < 2.3 {
        mag
    } else {
        mag * (0.5 + 0.5 * (PI * (s - 2.3) / 0.3).cos())
    }
}

#[test]
fn identification_removes_the_disturbance_and_freezes_it_during_a_collision() {
    let mut id = Identifier::new(TS, 0.5).expect("id");
    let offset = [3.0, -2.0, 1.0];
    let mut peak: f64 = 0.0;
    for k in 0..4000 {
        let t = k as f64 * TS;
        let f = [offset[0], offset[1] + push(t, 5.0, 20.0), offset[2]];
        let in_collision = (5.0..7.6).contains(&t);
        let r = id.step(&f, in_collision);
        if in_collision {
            peak = peak.max(r.magnitude);
            for (d, o) in r.f_dis.iter().zip(&offset) {
                assert!((d - o).abs() < 1e-6, "frozen disturbance {:?}", r.f_dis);
            }
        }
        if (2.0..4.9).contains(&t) {
            assert!(r.magnitude < 1e-2, "before the collision F_c ~ 0: {}", r.magnitude);
        }
    }
    assert!((peak - 20.0).abs() < 1e-6, "peak |F_c| {peak}");
    // The low-pass constant is the author's a = exp(-2π f_c T_s) on the previous value.
    let mut id = Identifier::new(TS, 0.5).expect("id");
    id.step(&[0.0; 3], false);
    let r = id.step(&[1.0, 0.0, 0.0], false);
    let a = (-2.0 * PI * 0.5 * TS).exp();
    assert!((r.f_dis[0] - (1.0 - a)).abs() < 1e-15);
    assert!(Identifier::new(TS, 0.0).is_err());
}

#[test]
fn lookback_freezes_the_disturbance_from_before_the_push_began() {
    // A step push of X on a constant disturbance D from tick n0, detected d ticks later. Without a
    // look-back Eq. (6) has absorbed X (1 - a^d) of it (a = exp(-2π f_c T_s)), so |F_c| = X a^d;
    // with a look-back of at least d ticks F_dis is D and |F_c| = X.
    let (x, d_off, n0, d) = (20.0, [3.0, -2.0, 1.0], 2000usize, 40usize);
    let a = (-2.0 * PI * 0.5 * TS).exp();
    for (lookback_s, expect) in [(0.0, x * a.powi(d as i32)), (0.1, x), (0.5, x)] {
        let mut id = Identifier::with_lookback(TS, 0.5, lookback_s).expect("id");
        let mut last = 0.0;
        for k in 0..3000 {
            let f = if k >= n0 { [d_off[0] + x, d_off[1], d_off[2]] } else { d_off };
            last = id.step(&f, k >= n0 + d).magnitude;
        }
        assert!((last - expect).abs() < 1e-9 * x, "look-back {lookback_s} s: |F_c| {last}, expected {expect}");
    }
    // A look-back between: the estimate that many ticks before the tick before the detection.
    let mut id = Identifier::with_lookback(TS, 0.5, 0.5).expect("id");
    let mut last = 0.0;
    for k in 0..3000 {
        let f = if k >= n0 { [d_off[0] + x, d_off[1], d_off[2]] } else { d_off };
        last = id.step_lookback(&f, k >= n0 + d, 15).magnitude;
    }
    let expect = x * a.powi((d - 15) as i32);
    assert!((last - expect).abs() < 1e-9 * x, "15 ticks: |F_c| {last}, expected {expect}");
    // After the collision tracking resumes from the rewound estimate: F_dis moves by at most one
    // low-pass step, (1 - a) X, on every tick but the detection's (where it is rewound).
    let mut id = Identifier::with_lookback(TS, 0.5, 0.2).expect("id");
    let mut prev = [0.0; 3];
    for k in 0..4000 {
        let f = if (n0..n0 + 400).contains(&k) { [d_off[0] + x, d_off[1], d_off[2]] } else { d_off };
        let r = id.step(&f, (n0 + d..n0 + 400).contains(&k));
        if k > 10 && k != n0 + d {
            let jump = (0..3).map(|i| (r.f_dis[i] - prev[i]).abs()).fold(0.0, f64::max);
            assert!(jump <= (1.0 - a) * x + 1e-12, "F_dis jumped by {jump} N at tick {k}");
        }
        prev = r.f_dis;
    }
    // Detected on the first ticks: the oldest estimate there is.
    let mut id = Identifier::with_lookback(TS, 0.5, 1.0).expect("id");
    id.step(&d_off, false);
    let r = id.step(&[d_off[0] + x, d_off[1], d_off[2]], true);
    assert!((r.magnitude - x).abs() < 1e-12);
    for bad in [-0.1, 10.5, f64::NAN, f64::INFINITY] {
        assert!(Identifier::with_lookback(TS, 0.5, bad).is_err(), "look-back {bad} accepted");
    }
}

#[test]
fn isolation_bounds_the_hit_body_by_the_most_distal_responding_joint() {
    let model = common::anymal();
    let cfg = IsolationConfig {
        band: BandPassConfig::stance(TS),
        groups: vec![
            BodyGroup { name: "upperarm".into(), joints: vec!["j2s6s200_joint_1".into(), "j2s6s200_joint_2".into()] },
            BodyGroup { name: "forearm".into(), joints: vec!["j2s6s200_joint_3".into(), "j2s6s200_joint_4".into()] },
        ],
        thresholds: vec![1.30, 3.50, 1.70, 0.075],
        default_group: "base".into(),
        method: Default::default(),
    };
    let idx = |n: &str| model.joints[model.joint_id(n).expect("joint")].idx_v;
    let cases: [(&str, &[(&str, f64)]); 3] = [
        (
            "forearm",
            &[
                ("j2s6s200_joint_1", 4.0),
                ("j2s6s200_joint_2", 8.0),
                ("j2s6s200_joint_3", 5.0),
                ("j2s6s200_joint_4", 0.5),
            ],
        ),
        ("upperarm", &[("j2s6s200_joint_1", 4.0), ("j2s6s200_joint_2", 9.0)]),
        ("base", &[("LF_HAA", 10.0)]),
    ];
    for (want, torques) in cases {
        let mut iso = Isolator::new(&cfg, &model).expect("iso");
        let mut got = None;
        for k in 0..3600 {
            let t = k as f64 * TS;
            let mut tau = vec![0.0; model.nv];
            for (j, a) in torques {
                tau[idx(j)] = push(t, 4.0, *a);
            }
            tau[0] = push(t, 4.0, 20.0); // the base always feels the collision
            let in_collision = (4.1..6.8).contains(&t);
            if let Some(g) = iso.step(&tau, in_collision) {
                got = Some(iso.group_names()[g].clone());
            }
        }
        assert_eq!(got.as_deref(), Some(want), "torques {torques:?}");
    }
    // The chain rule's exclusions: joints 3 and 4 (distal to the upper arm's joints 1 and 2)
    // rule the upper arm out; joints 1 and 2 rule nothing out. During the forearm case the
    // upper arm is ruled out, outside collisions nothing is.
    let mut iso = Isolator::new(&cfg, &model).expect("iso");
    assert_eq!(iso.rules_out(), [0, 0, 0b01, 0b01]);
    let mut tau = vec![0.0; model.nv];
    for k in 0..400 {
        tau[idx("j2s6s200_joint_3")] = if k < 200 { 0.0 } else { 5.0 };
        iso.step(&tau, k >= 200);
    }
    assert_eq!(iso.excluded(), 0b01);
    iso.step(&tau, false);
    assert_eq!(iso.excluded(), 0);
    // A leg joint is on another chain: a group of it is never ruled out by the arm's joints.
    let mut legs = cfg.clone();
    legs.groups.push(BodyGroup { name: "leg".into(), joints: vec!["LF_HAA".into()] });
    legs.thresholds.push(1.0);
    assert_eq!(Isolator::new(&legs, &model).expect("iso").rules_out(), [0, 0, 0b001, 0b001, 0]);
    let mut bad = cfg.clone();
    bad.groups[0].joints[0] = "no_joint".into();
    assert!(Isolator::new(&bad, &model).expect_err("unknown").to_string().contains("no_joint"));
    let mut bad = cfg.clone();
    bad.thresholds.pop();
    assert!(Isolator::new(&bad, &model).is_err());
    let mut bad = cfg.clone();
    bad.thresholds[1] = 0.0;
    assert!(Isolator::new(&bad, &model).is_err());
}

#[test]
fn mode_rule_follows_contacts_and_arm_commands() {
    use bumper_pipeline::pipeline::{Mode, ModeRule};
    let model = common::anymal();
    let c = bumper_pipeline::PipelineConfig::anymal_kinova(&model, TS).expect("cfg").mode_rule;
    // The arm DoFs come from the tree (the joints supporting the end effector): 18..24.
    assert_eq!(c.arm_dofs, (18..24).collect::<Vec<_>>());
    let mut r = ModeRule::new(c.arm_dofs, c.vdes_bound, c.trot_hold, c.arm_hold, TS).expect("rule");
    let mut vdes = vec![0.0; model.nv];
    let all = [true; 4];
    assert_eq!(r.step(&all, &vdes), Mode::Stance);
    vdes[20] = 0.2;
    assert_eq!(r.step(&all, &vdes), Mode::ArmMotion);
    vdes[20] = 0.0;
    for _ in 0..100 {
        assert_eq!(r.step(&all, &vdes), Mode::ArmMotion, "held 0.5 s");
    }
    for _ in 0..200 {
        r.step(&all, &vdes);
    }
    assert_eq!(r.step(&all, &vdes), Mode::Stance);
    assert_eq!(r.step(&[true, false, false, true], &vdes), Mode::Trot);
    assert_eq!(r.step(&all, &vdes), Mode::Trot, "held between swing phases");
    assert!(ModeRule::new(vec![], -1.0, 0.5, 0.5, TS).is_err());
}

#[test]
fn force_lowpass_follows_the_first_order_response_and_cuts_white_noise() {
    // A step push X on a constant disturbance D from tick n0, detected at n0 (the tick before
    // holds F_dis = D exactly after 4000 ticks of D from the first sample): F_c jumps from 0 to X
    // and its low-pass b = exp(-2π f_s T_s) gives |F_c|(n0 + j) = X (1 - b^(j+1)).
    let (x, d_off, n0, f_s) = (20.0, [3.0, -2.0, 1.0], 4000usize, 10.0);
    let b = (-2.0 * PI * f_s * TS).exp();
    let mut id = Identifier::new(TS, 0.5).and_then(|i| i.with_force_lowpass(TS, f_s)).expect("id");
    for k in 0..n0 + 200 {
        let f = if k >= n0 { [d_off[0] + x, d_off[1], d_off[2]] } else { d_off };
        let r = id.step(&f, k >= n0);
        if k >= n0 {
            let expect = x * (1.0 - b.powi((k - n0 + 1) as i32));
            assert!(
                (r.magnitude - expect).abs() < 1e-9 * x,
                "tick {}: |F_c| {}, expected {expect}",
                k - n0,
                r.magnitude
            );
            assert!((r.direction[0] - 1.0).abs() < 1e-12 && r.f_dis == d_off);
        }
    }
    // White noise of variance σ² during a collision: the first-order low-pass keeps
    // (1 - b)/(1 + b) of it (0.0756 at 10 Hz, T_s = 2.5 ms).
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut id = Identifier::new(TS, 0.5).and_then(|i| i.with_force_lowpass(TS, f_s)).expect("id");
    id.step(&[0.0; 3], false);
    let (n, sigma) = (400_000, 2.0);
    let (mut s2_in, mut s2_out) = (0.0, 0.0);
    for k in 0..n {
        // Box–Muller: a normal sample on x, zero on y and z.
        let (u1, u2) = (uniform().max(1e-300), uniform());
        let w = sigma * (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos();
        let r = id.step(&[w, 0.0, 0.0], true);
        if k > 1000 {
            s2_in += w * w;
            s2_out += r.f_c[0] * r.f_c[0];
        }
    }
    let ratio = s2_out / s2_in;
    let expect = (1.0 - b) / (1.0 + b);
    assert!((ratio / expect - 1.0).abs() < 0.02, "variance ratio {ratio}, expected {expect}");
    // Off (0) is the thesis's identification, bit for bit; bad cut-offs are refused.
    let mut plain = Identifier::new(TS, 0.5).expect("id");
    let mut off = Identifier::new(TS, 0.5).and_then(|i| i.with_force_lowpass(TS, 0.0)).expect("id");
    for k in 0..500 {
        let f = [push(k as f64 * TS, 0.2, 20.0), 1.0, -1.0];
        assert_eq!(plain.step(&f, k > 100), off.step(&f, k > 100));
    }
    for bad in [-1.0, 200.0, 500.0, f64::NAN, f64::INFINITY] {
        assert!(
            Identifier::new(TS, 0.5).and_then(|i| i.with_force_lowpass(TS, bad)).is_err(),
            "cut-off {bad} accepted"
        );
    }
}
