//! Torque estimators against their theoretical responses on perfect-model simulations (RK4 of
//! `M v̇ + h = τ_m + τ_ext` with the dynamics crate), and their handling of bad input.

mod common;

use bumper_pipeline::estimate::{
    ContinuousMbo, CovarianceUpdate, DirectConfig, DirectEstimator, DiscreteMbo, Estimator, HigherOrderMbo,
    HigherOrderMboConfig, Mbko, MbkoConfig, MboConfig,
};
use bumper_pipeline::simd::{self, SimdLevel};
use bumper_pipeline::{ConfigError, EstimatorInput, Terms, TorqueEstimator};
use common::{Sim, anymal, anymal_stand, panda};
use nalgebra::{DMatrix, DVector};

#[allow(clippy::too_many_arguments)]
/// A constant external torque step applied at `t0` to a robot moving under constant motor torques
/// (so that the zero-order hold of the simulation is exact). Returns, per tick, (t, τ̂ of each
/// estimator) and the step vector.
fn run_step(
    model: &bumper_dynamics::Model,
    q0: Vec<f64>,
    ts: f64,
    t0: f64,
    t_end: f64,
    tau_ext: &[f64],
    estimators: &mut [Estimator],
    amp: f64,
) -> Vec<(f64, Vec<DVector<f64>>)> {
    let nv = model.nv;
    let mut terms = Terms::new(model);
    terms.update(model, &q0, &vec![0.0; nv]).expect("terms");
    // Motor torque: gravity compensation at q0 plus a small offset so that the robot moves.
    let mut tau_m: Vec<f64> = terms.g.iter().enumerate().map(|(i, g)| g + amp * ((i % 3) as f64 - 1.0)).collect();
    if model.nv > model.n_actuated() {
        for x in tau_m.iter_mut().take(6) {
            *x = 0.0; // no actuation on the floating base: it falls freely
        }
    }
    let mut sim = Sim::new(model, q0, vec![0.0; nv]);
    let n = (t_end / ts).round() as usize;
    let mut out = Vec::with_capacity(n);
    for k in 0..=n {
        let t = k as f64 * ts;
        terms.update(model, &sim.q, &sim.v).expect("terms");
        let input = EstimatorInput { terms: &terms, tau: &tau_m, gap: false };
        let est: Vec<DVector<f64>> = estimators.iter_mut().map(|e| e.step(&input).clone()).collect();
        out.push((t, est));
        let on = t >= t0 - 1e-12;
        let total: Vec<f64> = (0..nv).map(|i| tau_m[i] + if on { tau_ext[i] } else { 0.0 }).collect();
        sim.step(ts, &total);
    }
    out
}

fn step_vector(nv: usize) -> Vec<f64> {
    (0..nv).map(|i| 0.5 + 0.1 * (i % 5) as f64).collect()
}

#[test]
fn continuous_mbo_is_first_order_on_a_moving_robot() {
    // The trapezoidal rule makes an O(T_s²) error on fast motion: 1e-4 s suffices for the arm,
    // the falling, spinning floating base needs 1e-5 s for 1e-6.
    for (model, ts, amp) in [(panda(), 1e-4, 0.3), (anymal(), 1e-5, 0.1)] {
        let nv = model.nv;
        let k = 20.0;
        let cfg = MboConfig { ts, gains: vec![k; nv] };
        let mut est = vec![Estimator::ContinuousMbo(ContinuousMbo::new(&cfg, nv).expect("mbo"))];
        let q0 = if nv == 24 { anymal_stand(&model) } else { model.neutral() };
        let tau_ext = step_vector(nv);
        let t0 = 0.02;
        let res = run_step(&model, q0, ts, t0, 0.25, &tau_ext, &mut est, amp);
        let mut worst: f64 = 0.0;
        for (t, e) in &res {
            for i in 0..nv {
                let want = if *t >= t0 { tau_ext[i] * (1.0 - (-k * (t - t0)).exp()) } else { 0.0 };
                worst = worst.max((e[0][i] - want).abs() / tau_ext[i]);
            }
        }
        assert!(worst < 1e-6, "{}: continuous MBO deviates from 1 - exp(-k t) by {worst:e} (relative)", model.name);
        // It moved: the momentum observer was not tested at rest only.
        assert!(res.len() > 1000);
    }
}

/// The switched step of the two first-order observers: on a moving arm (T_s = 1e-4 s), a torque
/// step at t0 = 0.02 s observed with k1 = 20 /s; at tick K_SW the alternate gains k2 = 60 /s are
/// selected (`select(true)`), at tick K_BACK the first ones again. The update into tick K_SW
/// integrates over [t_sw, t_sw + T_s] with k2, t_sw = (K_SW - 1) T_s, so
/// τ̂ = τ_ext (1 - e^{-k1 (t_sw - t0)} e^{-k2 (t - t_sw)}) after it: continuous at the switch,
/// then first order with the new gain. Returns the largest deviation from that response,
/// absolute (N m) and relative to τ_ext.
fn switched_step(
    model: &bumper_dynamics::Model,
    mut step: impl FnMut(bool, &EstimatorInput) -> DVector<f64>,
) -> (f64, f64) {
    const K_SW: usize = 1000;
    const K_BACK: usize = 1800;
    let nv = model.nv;
    let (ts, k1, k2, t0) = (SWITCH_TS, SWITCH_GAINS.0, SWITCH_GAINS.1, 0.02);
    let tau_ext = step_vector(nv);
    let mut terms = Terms::new(model);
    let q0 = model.neutral();
    terms.update(model, &q0, &vec![0.0; nv]).expect("terms");
    let tau_m: Vec<f64> = terms.g.iter().enumerate().map(|(i, g)| g + 0.3 * ((i % 3) as f64 - 1.0)).collect();
    let mut sim = common::Sim::new(model, q0, vec![0.0; nv]);
    let t_sw = (K_SW - 1) as f64 * ts;
    let t_back = (K_BACK - 1) as f64 * ts;
    let e_back = (-k1 * (t_sw - t0)).exp() * (-k2 * (t_back - t_sw)).exp();
    let (mut worst_abs, mut worst_rel): (f64, f64) = (0.0, 0.0);
    for k in 0..=2500usize {
        let t = k as f64 * ts;
        terms.update(model, &sim.q, &sim.v).expect("terms");
        let out = step((K_SW..K_BACK).contains(&k), &EstimatorInput { terms: &terms, tau: &tau_m, gap: false });
        let left = if t < t0 - 1e-12 {
            1.0
        } else if k < K_SW {
            (-k1 * (t - t0)).exp()
        } else if k < K_BACK {
            (-k1 * (t_sw - t0)).exp() * (-k2 * (t - t_sw)).exp()
        } else {
            e_back * (-k1 * (t - t_back)).exp()
        };
        for i in 0..nv {
            let d = (out[i] - tau_ext[i] * (1.0 - left)).abs();
            worst_abs = worst_abs.max(d);
            worst_rel = worst_rel.max(d / tau_ext[i]);
        }
        let on = t >= t0 - 1e-12;
        let total: Vec<f64> = (0..nv).map(|i| tau_m[i] + if on { tau_ext[i] } else { 0.0 }).collect();
        sim.step(ts, &total);
    }
    (worst_abs, worst_rel)
}

const SWITCH_TS: f64 = 1e-4;
const SWITCH_GAINS: (f64, f64) = (20.0, 60.0);

#[test]
fn continuous_mbo_switches_gains_bumplessly_and_follows_the_new_bandwidth() {
    let model = panda();
    let nv = model.nv;
    let (ts, (k1, k2)) = (SWITCH_TS, SWITCH_GAINS);
    let mut mbo = ContinuousMbo::new(&MboConfig { ts, gains: vec![k1; nv] }, nv)
        .expect("mbo")
        .with_alternate_gains(&vec![k2; nv])
        .expect("alternate");
    let (_, worst) = switched_step(&model, |alt, input| {
        mbo.use_alternate(alt);
        mbo.step(input).clone()
    });
    assert!(worst < 1e-6, "deviation from the switched first-order response {worst:e} (relative)");
    assert!(!mbo.alternate());
    // Alternate gains are validated like the gains.
    let base = || ContinuousMbo::new(&MboConfig { ts, gains: vec![k1; nv] }, nv).expect("mbo");
    assert!(base().with_alternate_gains(&vec![k2; nv - 1]).is_err());
    assert!(base().with_alternate_gains(&vec![-1.0; nv]).is_err());
    assert!(base().with_alternate_gains(&vec![f64::NAN; nv]).is_err());
}

#[test]
fn discrete_mbo_switches_gains_bumplessly() {
    // Up to its first-order discretisation error (the unswitched test's 2e-3 N m at this T_s);
    // without re-anchoring y the switch would jump by (β2 - β1) p, several N m here.
    let model = panda();
    let nv = model.nv;
    let (ts, (k1, k2)) = (SWITCH_TS, SWITCH_GAINS);
    let mut mbo = DiscreteMbo::new(&MboConfig { ts, gains: vec![k1; nv] }, nv)
        .expect("dmbo")
        .with_alternate_gains(&vec![k2; nv], ts)
        .expect("alternate");
    let (worst, _) = switched_step(&model, |alt, input| {
        mbo.use_alternate(alt);
        mbo.step(input).clone()
    });
    assert!(worst < 2e-3, "deviation from the switched first-order response {worst:e} N m");
    assert!(!mbo.alternate());
    let base = || DiscreteMbo::new(&MboConfig { ts, gains: vec![k1; nv] }, nv).expect("dmbo");
    assert!(base().with_alternate_gains(&vec![k2; nv + 1], ts).is_err());
    assert!(base().with_alternate_gains(&vec![0.0; nv], ts).is_err());
}

#[test]
fn discrete_mbo_has_its_z_domain_response() {
    // Robot held at rest by its motors against a constant external torque from tick k0: then
    // p = 0, u = -τ_ext and the observer is exactly (1-γ)/(1-γ z⁻¹): τ̂_k = τ_ext (1 - γ^(k-k0+1)).
    let model = panda();
    let nv = model.nv;
    let ts = 0.0025;
    let cfg = MboConfig { ts, gains: (0..nv).map(|i| 5.0 + 5.0 * i as f64).collect() };
    let mut mbo = DiscreteMbo::new(&cfg, nv).expect("dmbo");
    let q = model.neutral();
    let mut terms = Terms::new(&model);
    terms.update(&model, &q, &vec![0.0; nv]).expect("terms");
    let tau_ext = step_vector(nv);
    let k0 = 10;
    for k in 0..400 {
        let tau: Vec<f64> = (0..nv).map(|i| terms.g[i] - if k >= k0 { tau_ext[i] } else { 0.0 }).collect();
        let out = mbo.step(&EstimatorInput { terms: &terms, tau: &tau, gap: false }).clone();
        for i in 0..nv {
            let g = (-cfg.gains[i] * ts).exp();
            let want = if k >= k0 { tau_ext[i] * (1.0 - g.powi(k - k0 + 1)) } else { 0.0 };
            assert!((out[i] - want).abs() < 1e-12, "tick {k} dof {i}: {} vs {want}", out[i]);
        }
    }
    // On a moving robot it follows 1 - exp(-k t) up to its first-order discretisation error
    // (it differences the momentum: error ~ T_s/2 |du/dt|), which halves with T_s.
    let mut errs = Vec::new();
    for ts in [2e-4, 1e-4] {
        let cfg = MboConfig { ts, gains: vec![20.0; nv] };
        let mut est = vec![Estimator::DiscreteMbo(DiscreteMbo::new(&cfg, nv).expect("dmbo"))];
        let res = run_step(&model, model.neutral(), ts, 0.02, 0.3, &tau_ext, &mut est, 0.3);
        let mut worst: f64 = 0.0;
        for (t, e) in &res {
            for i in 0..nv {
                let want = if *t >= 0.02 { tau_ext[i] * (1.0 - (-20.0 * (t - 0.02)).exp()) } else { 0.0 };
                worst = worst.max((e[0][i] - want).abs());
            }
        }
        errs.push(worst);
    }
    assert!(errs[1] < 2e-3, "discrete MBO error {errs:?}");
    let ratio = errs[0] / errs[1];
    assert!((1.6..2.4).contains(&ratio), "first-order discretisation error expected: {errs:?}");
}

/// Step response of K1⋯Kr/(s^r + K_r s^(r-1) + … + K1⋯Kr) from the matrix exponential of its
/// companion form (independent of the observer's discretisation).
fn analytic_step(gains: &[f64], t: f64) -> f64 {
    let r = gains.len();
    // Denominator coefficients a_j of s^j: a_r = 1, a_{r-1} = K_r, a_{r-2} = K_{r-1}K_r, …
    let mut a = vec![0.0; r + 1];
    a[r] = 1.0;
    let mut prod = 1.0;
    for j in (0..r).rev() {
        prod *= gains[j];
        a[j] = prod;
    }
    let num = prod;
    // Companion: x' = Ax + B u, y = C x; step response y(t) = C A⁻¹ (e^{At} - I) B.
    let mut am = DMatrix::zeros(r, r);
    for i in 0..r - 1 {
        am[(i, i + 1)] = 1.0;
    }
    for j in 0..r {
        am[(r - 1, j)] = -a[j];
    }
    let mut b = DVector::zeros(r);
    b[r - 1] = 1.0;
    let mut c = DMatrix::zeros(1, r);
    c[(0, 0)] = num;
    let e = (am.clone() * t).exp();
    let ainv = am.try_inverse().expect("invertible");
    (c * ainv * (e - DMatrix::identity(r, r)) * b)[0]
}

#[test]
fn higher_order_mbo_matches_its_transfer_function_and_r1_is_the_mbo() {
    let model = panda();
    let nv = model.nv;
    let ts = 1e-4;
    let mut est = vec![
        Estimator::ContinuousMbo(ContinuousMbo::new(&MboConfig { ts, gains: vec![20.0; nv] }, nv).expect("mbo")),
        Estimator::HigherOrderMbo(
            HigherOrderMbo::new(&HigherOrderMboConfig { ts, gains: vec![vec![20.0; nv]] }, nv).expect("r1"),
        ),
        Estimator::HigherOrderMbo(
            HigherOrderMbo::new(&HigherOrderMboConfig { ts, gains: vec![vec![10.0; nv], vec![30.0; nv]] }, nv)
                .expect("r2"),
        ),
        Estimator::HigherOrderMbo(
            HigherOrderMbo::new(
                &HigherOrderMboConfig { ts, gains: vec![vec![5.0; nv], vec![15.0; nv], vec![45.0; nv]] },
                nv,
            )
            .expect("r3"),
        ),
    ];
    let tau_ext = step_vector(nv);
    let t0 = 0.02;
    let res = run_step(&model, model.neutral(), ts, t0, 0.4, &tau_ext, &mut est, 0.3);
    let (mut w1, mut w2, mut w3) = (0.0_f64, 0.0_f64, 0.0_f64);
    for (t, e) in &res {
        let s2 = if *t >= t0 { analytic_step(&[10.0, 30.0], t - t0) } else { 0.0 };
        let s3 = if *t >= t0 { analytic_step(&[5.0, 15.0, 45.0], t - t0) } else { 0.0 };
        for i in 0..nv {
            w1 = w1.max((e[1][i] - e[0][i]).abs());
            w2 = w2.max((e[2][i] - tau_ext[i] * s2).abs() / tau_ext[i]);
            w3 = w3.max((e[3][i] - tau_ext[i] * s3).abs() / tau_ext[i]);
        }
    }
    assert!(w1 == 0.0, "r = 1 differs from the continuous MBO by {w1:e}");
    assert!(w2 < 1e-5, "r = 2 deviates from its transfer function by {w2:e}");
    assert!(w3 < 1e-5, "r = 3 deviates from its transfer function by {w3:e}");
    // Unity DC gain: after ~1 s the estimate is the step.
    assert!((analytic_step(&[5.0, 15.0, 45.0], 3.0) - 1.0).abs() < 1e-6);
    // The thesis's Table D-6 gains are unstable for Eq. (B-18)/(B-19) as printed: refused.
    let bad = HigherOrderMbo::new(
        &HigherOrderMboConfig { ts, gains: vec![vec![15.0; nv], vec![0.8; nv], vec![0.8; nv]] },
        nv,
    );
    assert!(matches!(bad, Err(ConfigError::Unstable { .. })), "{bad:?}");
}

#[test]
fn mbko_converges_to_the_true_torque() {
    // With the trapezoidal input the discretisation error on a moving robot is O(T_s²) and below
    // the filter's own tracking error; with Eq. (B-24)'s zero-order hold of u(k-1) it is O(T_s).
    let model = panda();
    let nv = model.nv;
    let tau_ext = step_vector(nv);
    let run = |ts: f64, trapezoidal: bool| {
        let cfg = MbkoConfig {
            ts,
            a_tau: vec![0.0; nv],
            q_p: vec![1.0; nv],
            q_tau: vec![5e3; nv],
            q_qdot: vec![1e-6; nv],
            trapezoidal_input: trapezoidal,
            covariance_update: CovarianceUpdate::default(),
        };
        let mut est = vec![Estimator::Mbko(Mbko::new(&cfg, nv).expect("mbko"))];
        let res = run_step(&model, model.neutral(), ts, 0.05, 0.4, &tau_ext, &mut est, 0.05);
        // Near zero before the step, converged after 0.15 s.
        let before = res.iter().filter(|(t, _)| *t < 0.05).map(|(_, e)| e[0].amax()).fold(0.0, f64::max);
        assert!(before < 1e-3, "{before}");
        res.iter()
            .filter(|(t, _)| *t > 0.2)
            .flat_map(|(_, e)| (0..nv).map(|i| (e[0][i] - tau_ext[i]).abs() / tau_ext[i]).collect::<Vec<_>>())
            .fold(0.0, f64::max)
    };
    let trap = [run(2e-4, true), run(1e-4, true)];
    let zoh = [run(2e-4, false), run(1e-4, false)];
    println!("MBKO relative error, T_s = 2e-4 / 1e-4 s: trapezoidal input {trap:?}, zero-order hold {zoh:?}");
    assert!(trap.iter().all(|&e| e < 1e-4), "MBKO relative error after convergence {trap:?}");
    assert!((1.6..2.4).contains(&(zoh[0] / zoh[1])), "zero-order hold is first order in T_s: {zoh:?}");
    assert!(zoh[1] > 10.0 * trap[1]);
}

#[test]
fn mbko_van_loan_matches_the_closed_form() {
    // For A = [[0, 1], [0, 0]] per DoF, Q_d = [[q_p T + q_τ T³/3, q_τ T²/2], [q_τ T²/2, q_τ T]].
    let nv = 3;
    let ts = 0.0025;
    let cfg = MbkoConfig {
        ts,
        a_tau: vec![0.0; nv],
        q_p: vec![10.0, 1.0, 20.0],
        q_tau: vec![5e3, 500.0, 5e3],
        q_qdot: vec![1e-4; nv],
        trapezoidal_input: false,
        covariance_update: CovarianceUpdate::default(),
    };
    let m = Mbko::new(&cfg, nv).expect("mbko");
    let (pp, pt, tt) = m.discrete_process_noise();
    for i in 0..nv {
        let (qp, qt) = (cfg.q_p[i], cfg.q_tau[i]);
        assert!((pp[i] - (qp * ts + qt * ts.powi(3) / 3.0)).abs() < 1e-12 * pp[i]);
        assert!((pt[i] - qt * ts * ts / 2.0).abs() < 1e-12 * pt[i]);
        assert!((tt[i] - qt * ts).abs() < 1e-12 * tt[i]);
    }
}

#[test]
fn mbko_covariance_stays_symmetric_positive_definite_over_a_million_ticks() {
    // Both forms of Eq. (B-28) side by side: each stays symmetric positive definite, and their
    // estimates agree (they are equal in exact arithmetic) after 10^6 ticks.
    let model = panda();
    let nv = model.nv;
    let mut terms = Terms::new(&model);
    let q = model.neutral();
    let joseph = bumper_pipeline::defaults::mbko(
        &bumper_pipeline::DofRoles { roles: vec![bumper_pipeline::Role::Arm; nv] },
        0.0025,
    );
    assert_eq!(joseph.covariance_update, CovarianceUpdate::Joseph);
    let downdate = MbkoConfig { covariance_update: CovarianceUpdate::Downdate, ..joseph.clone() };
    let mut mbko = [Mbko::new(&joseph, nv).expect("mbko"), Mbko::new(&downdate, nv).expect("mbko")];
    // A slowly varying configuration and pseudo-random torques.
    let mut seed = 1u64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    let mut tau = vec![0.0; nv];
    let mut qq = q.clone();
    let mut worst_diff: f64 = 0.0;
    for k in 0..1_000_000u32 {
        if k % 1000 == 0 {
            for (i, x) in qq.iter_mut().enumerate() {
                *x = q[i] + 0.3 * ((k as f64) * 1e-5 + i as f64).sin();
            }
            terms.update(&model, &qq, &vec![0.0; nv]).expect("terms");
        }
        for (i, t) in tau.iter_mut().enumerate() {
            *t = terms.g[i] + rnd();
        }
        for m in mbko.iter_mut() {
            let out = m.step(&EstimatorInput { terms: &terms, tau: &tau, gap: false });
            assert!(out.iter().all(|x| x.is_finite()));
        }
        let (a, b) = (mbko[0].estimate(), mbko[1].estimate());
        worst_diff = worst_diff.max((a - b).amax() / a.amax().max(1e-3));
        if k % 200_000 == 0 || k == 999_999 {
            for m in &mbko {
                let (p11, p12, p22) = m.covariance();
                let mut p = DMatrix::zeros(2 * nv, 2 * nv);
                p.view_mut((0, 0), (nv, nv)).copy_from(p11);
                p.view_mut((0, nv), (nv, nv)).copy_from(p12);
                p.view_mut((nv, 0), (nv, nv)).copy_from(&p12.transpose());
                p.view_mut((nv, nv), (nv, nv)).copy_from(p22);
                assert!((&p - p.transpose()).amax() <= 1e-12 * p.amax(), "tick {k}: P not symmetric");
                let eig = p.symmetric_eigenvalues();
                assert!(eig.min() > 0.0, "tick {k}: P not positive definite (min eigenvalue {})", eig.min());
            }
        }
    }
    println!("Joseph vs downdate over 10^6 ticks: max relative difference of the estimates {worst_diff:e}");
    assert!(worst_diff < 1e-9, "Joseph and downdate estimates differ by {worst_diff:e}");
    assert_eq!(mbko[0].stats().regularised, 0);
    assert_eq!(mbko[1].stats().regularised, 0);
}

#[test]
fn direct_estimation_is_exact_up_to_the_differentiation_error() {
    let model = panda();
    let nv = model.nv;
    let tau_ext = step_vector(nv);
    let mut errs = Vec::new();
    for ts in [2e-4, 1e-4] {
        let cfg = DirectConfig { ts, static_only: false, accel_cutoff_hz: None };
        let mut est = vec![Estimator::Direct(DirectEstimator::new(&cfg, nv).expect("direct"))];
        let res = run_step(&model, model.neutral(), ts, 0.0, 0.2, &tau_ext, &mut est, 0.3);
        let te = &tau_ext;
        let worst =
            res[5..].iter().flat_map(|(_, e)| (0..nv).map(move |i| (e[0][i] - te[i]).abs())).fold(0.0, f64::max);
        errs.push(worst);
    }
    assert!(errs[1] < 1e-2, "direct estimation error {}", errs[1]);
    let ratio = errs[0] / errs[1];
    assert!((1.6..2.4).contains(&ratio), "error should halve with T_s (first order): {errs:?}");
    // Static direct estimation is exact at rest.
    let mut st = DirectEstimator::new(&DirectConfig { ts: 0.0025, static_only: true, accel_cutoff_hz: None }, nv)
        .expect("static");
    let mut terms = Terms::new(&model);
    terms.update(&model, &model.neutral(), &vec![0.0; nv]).expect("terms");
    let tau: Vec<f64> = (0..nv).map(|i| terms.g[i] - tau_ext[i]).collect();
    let out = st.step(&EstimatorInput { terms: &terms, tau: &tau, gap: false });
    for i in 0..nv {
        assert!((out[i] - tau_ext[i]).abs() < 1e-12);
    }
}

fn all_estimators(nv: usize, ts: f64) -> Vec<Estimator> {
    let roles = bumper_pipeline::DofRoles { roles: vec![bumper_pipeline::Role::Arm; nv] };
    let mbo = bumper_pipeline::defaults::mbo(&roles, ts);
    vec![
        Estimator::Direct(DirectEstimator::new(&DirectConfig { ts, ..Default::default() }, nv).expect("d")),
        Estimator::Direct(
            DirectEstimator::new(&DirectConfig { ts, static_only: true, accel_cutoff_hz: None }, nv).expect("s"),
        ),
        Estimator::ContinuousMbo(ContinuousMbo::new(&mbo, nv).expect("c")),
        Estimator::DiscreteMbo(DiscreteMbo::new(&mbo, nv).expect("d")),
        Estimator::HigherOrderMbo(
            HigherOrderMbo::new(&bumper_pipeline::defaults::third_order(&roles, ts), nv).expect("h"),
        ),
        Estimator::Mbko(Mbko::new(&bumper_pipeline::defaults::mbko(&roles, ts), nv).expect("k")),
    ]
}

#[test]
fn non_finite_ticks_are_skipped_and_gaps_resynchronised() {
    let model = panda();
    let nv = model.nv;
    let ts = 0.0025;
    let mut ests = all_estimators(nv, ts);
    let mut terms = Terms::new(&model);
    let q = model.neutral();
    terms.update(&model, &q, &vec![0.0; nv]).expect("terms");
    let tau_ext = step_vector(nv);
    let good: Vec<f64> = (0..nv).map(|i| terms.g[i] - tau_ext[i]).collect();
    let mut bad = good.clone();
    bad[2] = f64::NAN;
    for e in ests.iter_mut() {
        for _ in 0..2000 {
            e.step(&EstimatorInput { terms: &terms, tau: &good, gap: false });
        }
        let before = e.estimate().clone();
        for _ in 0..50 {
            let out = e.step(&EstimatorInput { terms: &terms, tau: &bad, gap: false });
            assert_eq!(out, &before, "the state must not move during a dropout");
        }
        assert_eq!(e.stats().skipped_nonfinite, 50);
        // A gap in time: the output continues from where it was.
        let out = e.step(&EstimatorInput { terms: &terms, tau: &good, gap: true }).clone();
        assert!((&out - &before).amax() < 1e-6 * before.amax().max(1.0), "{out} vs {before}");
        for _ in 0..200 {
            let out = e.step(&EstimatorInput { terms: &terms, tau: &good, gap: false });
            assert!(out.iter().all(|x| x.is_finite()));
        }
        // Still tracking the (constant) external torque.
        let out = e.estimate();
        for i in 0..nv {
            assert!((out[i] - tau_ext[i]).abs() < 1e-2, "dof {i}: {} vs {}", out[i], tau_ext[i]);
        }
    }
}

#[test]
fn bad_configurations_are_refused_at_construction() {
    let nv = 9;
    let ok = MboConfig { ts: 0.0025, gains: vec![10.0; nv] };
    let e = ContinuousMbo::new(&MboConfig { gains: vec![10.0; 8], ..ok.clone() }, nv).expect_err("length");
    assert!(e.to_string().contains("8 values given") && e.to_string().contains("9"), "{e}");
    let e = ContinuousMbo::new(
        &MboConfig {
            gains: {
                let mut g = vec![10.0; nv];
                g[3] = -1.0;
                g
            },
            ..ok.clone()
        },
        nv,
    )
    .expect_err("neg");
    assert!(e.to_string().contains("K_O[3] = -1"), "{e}");
    let e = DiscreteMbo::new(&MboConfig { ts: 0.0, ..ok.clone() }, nv).expect_err("ts");
    assert!(e.to_string().contains("T_s"), "{e}");
    let e = DiscreteMbo::new(&MboConfig { ts: -1.0, ..ok.clone() }, nv).expect_err("ts");
    assert!(e.to_string().contains("positive"), "{e}");
    let e = DiscreteMbo::from_gammas(&[0.5, 1.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5], 0.0025, nv).expect_err("gamma");
    assert!(e.to_string().contains("Γ[1] = 1") && e.to_string().contains("(0, 1)"), "{e}");
    let good = MbkoConfig {
        ts: 0.0025,
        a_tau: vec![0.0; nv],
        q_p: vec![1.0; nv],
        q_tau: vec![1.0; nv],
        q_qdot: vec![1e-4; nv],
        trapezoidal_input: true,
        covariance_update: CovarianceUpdate::default(),
    };
    let e = Mbko::new(
        &MbkoConfig {
            q_p: {
                let mut v = vec![1.0; nv];
                v[0] = f64::NAN;
                v
            },
            ..good.clone()
        },
        nv,
    )
    .expect_err("nan");
    assert!(e.to_string().contains("Q_p[0]"), "{e}");
    let e = Mbko::new(
        &MbkoConfig {
            q_tau: {
                let mut v = vec![1.0; nv];
                v[4] = -2.0;
                v
            },
            ..good.clone()
        },
        nv,
    )
    .expect_err("neg");
    assert!(e.to_string().contains("Q_τ[4]") && e.to_string().contains(">= 0"), "{e}");
    let e = Mbko::new(&MbkoConfig { a_tau: vec![1.0; nv], ..good.clone() }, nv).expect_err("a_tau");
    assert!(e.to_string().contains("A_τ[0]"), "{e}");
    let e = HigherOrderMbo::new(&HigherOrderMboConfig { ts: 0.0025, gains: vec![] }, nv).expect_err("r0");
    assert!(e.to_string().contains("r >= 1"), "{e}");
    let e = DirectEstimator::new(&DirectConfig { ts: 0.0025, static_only: false, accel_cutoff_hz: Some(500.0) }, nv)
        .expect_err("fc");
    assert!(e.to_string().contains("Nyquist"), "{e}");
}

/// The block-structured covariance update (prediction on the diagonal blocks, Kᵀ for all
/// right-hand sides at once, the grouped Joseph products) equals the textbook dense 2N x 2N
/// Kalman filter: P = A P Aᵀ + Q_d, K = P Cᵀ (C P Cᵀ + R_d)⁻¹, P = (I - K C) P (I - K C)ᵀ + K R_d Kᵀ.
#[test]
fn mbko_covariance_equals_the_dense_textbook_kalman_filter() {
    let _level = LEVEL.lock().unwrap_or_else(|e| e.into_inner());
    // Every block size of the product kernel: Panda (N = 9), the fixed-base anymal-kinova
    // (N = 18) and the floating one (N = 24) — AVX-512 tiles 16 + 8 rows x 12 columns, AVX2
    // 8 x 6, baseline 4 x 6, with rows and columns left over — at each level the CPU offers.
    let fixed = bumper_dynamics::Model::from_urdf_file(
        common::root().join("robots/anymal_kinova/anymal-kinova.urdf"),
        bumper_dynamics::RootJoint::Fixed,
    )
    .expect("fixed anymal");
    // Each level as it is (no LevelChooser picking AVX2 for AVX-512).
    simd::set_adaptive(false);
    for level in [SimdLevel::Avx512, SimdLevel::Avx2, SimdLevel::Baseline] {
        simd::limit_level(level);
        for update in [CovarianceUpdate::Joseph, CovarianceUpdate::Downdate] {
            mbko_against_dense(&panda(), update);
            mbko_against_dense(&fixed, update);
            mbko_against_dense(&common::anymal(), update);
        }
    }
    simd::force_baseline(false);
    simd::set_adaptive(true);
}

/// Held by the tests that set the (process-wide) kernel level.
static LEVEL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The AVX-512 and AVX2 kernels add the same products in the same order (tiles of different
/// sizes, each entry summed over the same index in the same order, fused alike), so the
/// estimates and covariances agree to the bit. On a CPU without AVX-512 both runs use AVX2.
/// That is what lets the MBKO's `LevelChooser` take the faster of the two: a third run, with
/// the chooser on (it switches paths on the first ticks), gives the same bits.
#[test]
fn mbko_is_bit_identical_with_avx2_and_avx512() {
    let _level = LEVEL.lock().unwrap_or_else(|e| e.into_inner());
    let model = common::anymal();
    let n = model.nv;
    let roles = bumper_pipeline::defaults::anymal_roles(&model).expect("roles");
    for update in [CovarianceUpdate::Joseph, CovarianceUpdate::Downdate] {
        let cfg = MbkoConfig { covariance_update: update, ..bumper_pipeline::defaults::mbko(&roles, 0.0025) };
        let mut runs = Vec::new();
        for (level, adaptive) in [(SimdLevel::Avx512, false), (SimdLevel::Avx2, false), (SimdLevel::Avx512, true)] {
            simd::limit_level(level);
            simd::set_adaptive(adaptive);
            let mut k = Mbko::new(&cfg, n).expect("mbko");
            let mut terms = Terms::new(&model);
            let mut q = model.neutral();
            let v: Vec<f64> = (0..n).map(|i| 0.1 * (i as f64).sin()).collect();
            let mut out = Vec::new();
            for step in 0..200 {
                q[7 + step % (n - 6)] += 0.002;
                let tau: Vec<f64> = (0..n).map(|i| ((i * 7 + step) as f64 * 0.1).cos()).collect();
                terms.update(&model, &q, &v).expect("terms");
                out.extend(
                    k.step(&EstimatorInput { terms: &terms, tau: &tau, gap: false }).iter().map(|x| x.to_bits()),
                );
            }
            let (p11, p12, p22) = k.covariance();
            out.extend(p11.iter().chain(p12.iter()).chain(p22.iter()).map(|x| x.to_bits()));
            runs.push(out);
        }
        simd::force_baseline(false);
        assert!(runs[0] == runs[1], "{update:?}: AVX-512 and AVX2 differ");
        assert!(runs[0] == runs[2], "{update:?}: the chooser's run differs");
    }
}

fn mbko_against_dense(model: &bumper_dynamics::Model, update: CovarianceUpdate) {
    let model = model.clone();
    let n = model.nv;
    let ts = 0.0025;
    let cfg = MbkoConfig {
        ts,
        a_tau: vec![0.0; n],
        q_p: (0..n).map(|i| 1.0 + i as f64).collect(),
        q_tau: (0..n).map(|i| 500.0 * (1.0 + (i % 3) as f64)).collect(),
        q_qdot: vec![2.5e-5; n],
        trapezoidal_input: true,
        covariance_update: update,
    };
    let mut k = Mbko::new(&cfg, n).expect("mbko");
    let mut terms = Terms::new(&model);
    let mut q = model.neutral();
    let v = vec![0.05; n];
    let mut tau = vec![0.3; n];
    // Dense reference state.
    let nn = 2 * n;
    let mut x = DVector::<f64>::zeros(nn);
    let mut u_prev = DVector::<f64>::zeros(n);
    let mut p = DMatrix::<f64>::identity(nn, nn);
    let mut a = DMatrix::<f64>::identity(nn, nn);
    let mut qd = DMatrix::<f64>::zeros(nn, nn);
    for i in 0..n {
        a[(i, n + i)] = ts;
        let (qp, qt) = (cfg.q_p[i], cfg.q_tau[i]);
        qd[(i, i)] = qp * ts + qt * ts.powi(3) / 3.0;
        qd[(i, n + i)] = qt * ts * ts / 2.0;
        qd[(n + i, i)] = qt * ts * ts / 2.0;
        qd[(n + i, n + i)] = qt * ts;
    }
    let mut c = DMatrix::<f64>::zeros(n, nn);
    for i in 0..n {
        c[(i, i)] = 1.0;
    }
    for step in 0..6 {
        q[0] += 0.01;
        tau[step % n] += 1.5; // an external torque the state has to pick up
        terms.update(&model, &q, &v).expect("terms");
        k.step(&EstimatorInput { terms: &terms, tau: &tau, gap: false });
        let u = DVector::from_iterator(n, (0..n).map(|i| tau[i] - terms.n[i]));
        if step == 0 {
            // The first tick initialises the state: x = [p; 0], P stays the identity.
            x.rows_mut(0, n).copy_from(&terms.p);
            u_prev = u;
            continue;
        }
        let m = &terms.m;
        let r = m * DMatrix::from_diagonal(&DVector::from_vec(cfg.q_qdot.clone())) * m.transpose() / ts;
        // x = A_d x + B_d (u(k-1) + u(k)) / 2, B_d = [T_s I; 0] for A_τ = 0.
        x = &a * &x;
        for i in 0..n {
            x[i] += ts * 0.5 * (u_prev[i] + u[i]);
        }
        u_prev = u;
        p = &a * &p * a.transpose() + &qd;
        let s = &c * &p * c.transpose() + &r;
        let kk = &p * c.transpose() * s.try_inverse().expect("S invertible");
        x += &kk * (&terms.p - &c * &x);
        let l = DMatrix::<f64>::identity(nn, nn) - &kk * &c;
        p = &l * &p * l.transpose() + &kk * &r * kk.transpose();
    }
    let est = k.estimate();
    let xscale = x.rows(n, n).amax();
    let xerr = (0..n).map(|i| (est[i] - x[n + i]).abs()).fold(0.0, f64::max);
    assert!(xscale > 0.05, "the reference picked up the external torque: {xscale}");
    assert!(xerr < 1e-9 * xscale, "{update:?}, N = {n}: max |τ̂ - τ̂_dense| = {xerr:e} (scale {xscale:e})");
    let (p11, p12, p22) = k.covariance();
    let scale = p.amax();
    let mut worst: f64 = 0.0;
    for i in 0..n {
        for j in 0..n {
            worst = worst.max((p11[(i, j)] - p[(i, j)]).abs());
            worst = worst.max((p12[(i, j)] - p[(i, n + j)]).abs());
            worst = worst.max((p22[(i, j)] - p[(n + i, n + j)]).abs());
        }
    }
    assert!(worst < 1e-9 * scale, "{update:?}, N = {n}: max |P_block - P_dense| = {worst:e} (scale {scale:e})");
}
