//! Wrench estimation and the F/T sensor path against constructed ground truth.
#![allow(clippy::needless_range_loop)]

mod common;

use bumper_dynamics::{Matrix6xX, ReferenceFrame, frame_jacobian, frame_placement, point_jacobian};
use bumper_pipeline::ft::{FtConfig, FtSensor, calibrate};
use bumper_pipeline::wrench::{HypothesisConfig, WrenchConfig, WrenchEstimator};
use bumper_pipeline::{Terms, defaults};
use common::{anymal, anymal_stand};
use nalgebra::{DVector, Matrix3, Vector3, Vector6};

fn tau_of(
    model: &bumper_dynamics::Model,
    terms: &Terms,
    feet: &[(usize, [f64; 3])],
    link: usize,
    point: [f64; 3],
    f: [f64; 3],
) -> Vec<f64> {
    let mut jac = Matrix6xX::zeros(model.nv);
    let mut tau = DVector::zeros(model.nv);
    for (fr, ff) in feet {
        frame_jacobian(model, terms.data(), *fr, ReferenceFrame::LocalWorldAligned, &mut jac).expect("j");
        tau += jac.transpose() * Vector6::new(ff[0], ff[1], ff[2], 0.0, 0.0, 0.0);
    }
    point_jacobian(model, terms.data(), link, &Vector3::from(point), ReferenceFrame::LocalWorldAligned, &mut jac)
        .expect("pj");
    tau += jac.transpose() * Vector6::new(f[0], f[1], f[2], 0.0, 0.0, 0.0);
    tau.as_slice().to_vec()
}

#[test]
fn wrench_recovers_a_known_force_with_all_feet_in_contact() {
    let model = anymal();
    let (_, terms) = standing(&model);
    let mut w = WrenchEstimator::new(&defaults::anymal_wrench(), &model).expect("wrench");
    let feet: Vec<(usize, [f64; 3])> = defaults::ANYMAL_FEET
        .iter()
        .enumerate()
        .map(|(k, f)| (model.frame_id(f).expect("foot"), [1.0 + k as f64, -2.0, 80.0 + 3.0 * k as f64]))
        .collect();
    let ee = model.frame_id(defaults::ANYMAL_ARM_TIP).expect("ee");
    let point = [0.02, -0.01, 0.05];
    let force = [12.0, -25.0, 7.5];
    let tau = tau_of(&model, &terms, &feet, ee, point, force);
    let est = w.step(&model, terms.data(), &tau, &[true; 4]).to_vec();
    let arm = &est[0];
    assert!(!arm.diag.rank_deficient && arm.diag.rank == 18, "{:?}", arm.diag);
    for k in 0..3 {
        assert!((arm.force[k] - force[k]).abs() < 1e-8, "F[{k}] {} vs {}", arm.force[k], force[k]);
    }
    // The moment about the hypothesis point (the frame origin) is that of F at the contact point.
    let pl = frame_placement(&model, terms.data(), ee);
    let r = pl.rot * Vector3::from(point);
    let m = r.cross(&Vector3::from(force));
    for k in 0..3 {
        assert!((arm.moment[k] - m[k]).abs() < 1e-8, "m[{k}]");
    }
    for (j, (_, ff)) in feet.iter().enumerate() {
        for k in 0..3 {
            assert!((arm.foot_forces[j][k] - ff[k]).abs() < 1e-8, "foot {j}");
        }
    }
    assert!(arm.diag.sigma_min > 0.0 && arm.diag.condition.is_finite() && arm.diag.condition >= 1.0);
    // Diagnostics agree with an SVD of the stacked matrix.
    let mut a = nalgebra::DMatrix::zeros(model.nv, 18);
    let mut jac = Matrix6xX::zeros(model.nv);
    for (k, (fr, _)) in feet.iter().enumerate() {
        frame_jacobian(&model, terms.data(), *fr, ReferenceFrame::LocalWorldAligned, &mut jac).expect("j");
        for r in 0..3 {
            a.column_mut(3 * k + r).copy_from(&jac.row(r).transpose());
        }
    }
    point_jacobian(&model, terms.data(), ee, &Vector3::zeros(), ReferenceFrame::LocalWorldAligned, &mut jac)
        .expect("pj");
    for r in 0..6 {
        a.column_mut(12 + r).copy_from(&jac.row(r).transpose());
    }
    let sv = a.svd(false, false).singular_values;
    assert!((arm.diag.sigma_max - sv.max()).abs() < 1e-9 * sv.max());
    assert!((arm.diag.sigma_min - sv.min()).abs() < 1e-9 * sv.max(), "{} vs {}", arm.diag.sigma_min, sv.min());
    // A foot in the air: its columns are dropped, its force reported as zero.
    let feet3: Vec<(usize, [f64; 3])> = feet.iter().take(3).cloned().collect();
    let tau = tau_of(&model, &terms, &feet3, ee, point, force);
    let est = w.step(&model, terms.data(), &tau, &[true, true, true, false]).to_vec();
    assert_eq!(est[0].diag.columns, 15);
    assert_eq!(est[0].foot_forces[3], [0.0; 3]);
    for k in 0..3 {
        assert!((est[0].force[k] - force[k]).abs() < 1e-8);
    }
}

#[test]
fn rank_flag_trips_in_singular_configurations() {
    // (a) The arm of anymal-kinova welded to the world (fixed base, as a 6-DoF arm): its wrist
    // singularity (axes of joints 4 and 6 aligned) makes the end-effector Jacobian lose rank.
    // With a floating base the base rows always determine the hypothesis wrench (they see it
    // through an invertible transform), so there the arm's singularity costs accuracy, not rank.
    let fixed = bumper_dynamics::Model::from_urdf_file(
        common::root().join("robots/anymal_kinova/anymal-kinova.urdf"),
        bumper_dynamics::RootJoint::Fixed,
    )
    .expect("fixed anymal");
    let arm_only = WrenchConfig {
        feet: vec![],
        hypotheses: vec![HypothesisConfig {
            name: "arm".into(),
            frame: defaults::ANYMAL_ARM_TIP.into(),
            offset: [0.0; 3],
        }],
        rank_tolerance: 1e-4,
        damping: 0.0,
    };
    let stand_fixed: Vec<f64> = anymal_stand(&anymal())[7..].to_vec();
    let mut w = WrenchEstimator::new(&arm_only, &fixed).expect("wrench");
    let mut terms = Terms::new(&fixed);
    let zero = vec![0.0; fixed.nv];
    let j5 = fixed.joints[fixed.joint_id("j2s6s200_joint_5").expect("j5")].idx_q;
    let mut best = (f64::INFINITY, 0.0);
    for k in 0..=4000 {
        let (lo, hi) = (std::f64::consts::FRAC_PI_6, 11.0 * std::f64::consts::FRAC_PI_6);
        let x = lo + (hi - lo) * k as f64 / 4000.0;
        let mut q = stand_fixed.clone();
        q[j5] = x;
        terms.update(&fixed, &q, &zero).expect("terms");
        let d = w.step(&fixed, terms.data(), &zero, &[]).to_vec()[0].diag;
        if d.sigma_min / d.sigma_max < best.0 {
            best = (d.sigma_min / d.sigma_max, x);
        }
    }
    terms.update(&fixed, &stand_fixed, &zero).expect("terms");
    let d = w.step(&fixed, terms.data(), &zero, &[]).to_vec()[0].diag;
    assert!(!d.rank_deficient && d.rank == 6, "standing arm pose: {d:?}");
    assert!(best.0 < 1e-4, "no wrist singularity found: best σ_min/σ_max {} at joint_5 = {}", best.0, best.1);
    let mut q = stand_fixed.clone();
    q[j5] = best.1;
    terms.update(&fixed, &q, &zero).expect("terms");
    let est = w.step(&fixed, terms.data(), &vec![1.0; fixed.nv], &[]).to_vec();
    assert!(est[0].diag.rank_deficient && est[0].diag.rank < 6, "singular wrist: {:?}", est[0].diag);
    assert!(est[0].force.iter().chain(&est[0].moment).all(|x| x.is_finite()));
    // The floating-base robot at the same arm pose keeps full rank.
    let model = anymal();
    let mut qf = anymal_stand(&model);
    qf[7..].copy_from_slice(&q);
    let mut wf = WrenchEstimator::new(&defaults::anymal_wrench(), &model).expect("wrench");
    let mut tf = Terms::new(&model);
    tf.update(&model, &qf, &vec![0.0; model.nv]).expect("terms");
    assert!(!wf.step(&model, tf.data(), &vec![0.0; model.nv], &[]).to_vec()[0].diag.rank_deficient);

    // (b) Fixed-base arm, hypothesis on a proximal link: a force in the null space of its
    // Jacobian (5 joints for 6 wrench components) — structural lack of rank.
    let panda = common::panda();
    let cfg = WrenchConfig {
        feet: vec![],
        hypotheses: vec![
            HypothesisConfig { name: "hand".into(), frame: "panda_hand".into(), offset: [0.0; 3] },
            HypothesisConfig { name: "link5".into(), frame: "panda_link5".into(), offset: [0.0; 3] },
        ],
        rank_tolerance: 1e-4,
        damping: 0.0,
    };
    let mut w = WrenchEstimator::new(&cfg, &panda).expect("wrench");
    let mut terms = Terms::new(&panda);
    let mut qp = panda.neutral();
    qp[1] = 0.3;
    qp[3] = -1.5;
    qp[5] = 1.2;
    terms.update(&panda, &qp, &vec![0.0; panda.nv]).expect("terms");
    let est = w.step(&panda, terms.data(), &vec![0.5; panda.nv], &[]).to_vec();
    assert!(!est[0].diag.rank_deficient && est[0].diag.rank == 6, "hand: {:?}", est[0].diag);
    assert!(est[1].diag.rank_deficient && est[1].diag.rank == 5, "link5: {:?}", est[1].diag);
    // No feet (m = 6, the smallest stack): σ on this first tick come from the extreme eigenpairs
    // of G, as for any other size (their scratch is sized by m; too little gave NaN, read as 0).
    let hand = stacked(&panda, &terms, &[], panda.frame_id("panda_hand").expect("hand"));
    let sv = hand.svd(false, false).singular_values;
    let d = est[0].diag;
    assert!((d.sigma_min - sv.min()).abs() <= 1e-10 * sv.max(), "hand σ_min {} vs {}", d.sigma_min, sv.min());
    assert!((d.sigma_max - sv.max()).abs() <= 1e-10 * sv.max(), "hand σ_max {} vs {}", d.sigma_max, sv.max());

    // Bad configuration: unknown frames, no hypothesis, bad tolerance or damping.
    let good = defaults::anymal_wrench();
    let mut bad = good.clone();
    bad.feet[0] = "NO_FOOT".into();
    let e = WrenchEstimator::new(&bad, &model).expect_err("unknown foot");
    assert!(e.to_string().contains("NO_FOOT"), "{e}");
    let mut bad = good.clone();
    bad.hypotheses[0].frame = "nowhere".into();
    assert!(WrenchEstimator::new(&bad, &model).expect_err("frame").to_string().contains("nowhere"));
    let mut bad = good.clone();
    bad.hypotheses.clear();
    assert!(WrenchEstimator::new(&bad, &model).is_err());
    let mut bad = good.clone();
    bad.rank_tolerance = 0.0;
    assert!(WrenchEstimator::new(&bad, &model).is_err());
    let mut bad = good.clone();
    bad.damping = f64::NAN;
    assert!(WrenchEstimator::new(&bad, &model).is_err());
}

#[test]
fn ft_calibration_recovers_offset_mass_and_com() {
    let offset = [1.5, -0.7, 2.2, 0.05, -0.12, 0.03];
    let mass = 0.58;
    let com = Vector3::new(0.01, -0.02, 0.06);
    let g = Vector3::new(0.0, 0.0, -9.81);
    let mut samples = Vec::new();
    for k in 0..8 {
        let a = k as f64;
        let r = nalgebra::Rotation3::from_euler_angles(0.7 * a, 0.4 * a - 1.0, 0.3 * a).into_inner();
        let f = r.transpose() * g * mass;
        let m = com.cross(&f);
        samples.push((
            [f.x + offset[0], f.y + offset[1], f.z + offset[2], m.x + offset[3], m.y + offset[4], m.z + offset[5]],
            r,
        ));
    }
    let c = calibrate(&samples).expect("calibration");
    for k in 0..6 {
        assert!((c.offset[k] - offset[k]).abs() < 1e-9, "offset[{k}]");
    }
    assert!((c.mass - mass).abs() < 1e-9);
    for k in 0..3 {
        assert!((c.com[k] - com[k]).abs() < 1e-9, "com[{k}]");
    }
    assert!(c.rms_residual < 1e-9);
    // Degenerate pose sets are refused.
    let same: Vec<_> = (0..5).map(|_| samples[0]).collect();
    assert!(calibrate(&same).is_err());
    assert!(calibrate(&samples[..2]).is_err());
    let _ = Matrix3::<f64>::identity();
}

#[test]
fn ft_path_compensates_the_gripper_and_maps_the_rest_to_joint_torques() {
    let model = anymal();
    let (_, terms) = standing(&model);
    let frame = defaults::ANYMAL_ARM_TIP;
    let fid = model.frame_id(frame).expect("frame");
    let r = frame_placement(&model, terms.data(), fid).rot;
    let (mass, com) = (0.58, Vector3::new(0.0, 0.0, 0.06));
    let offset = [0.3, -0.2, 1.0, 0.01, 0.02, -0.03];
    let cfg =
        FtConfig { frame: frame.into(), alpha: 1.0, offset, gripper_mass: mass, gripper_com: [com.x, com.y, com.z] };
    let mut ft = FtSensor::new(&cfg, &model).expect("ft");
    // Gripper weight plus an extra wrench W (world) acting at the sensor.
    let w_ext = Vector6::new(3.0, -4.0, 5.0, 0.1, 0.2, -0.3);
    let weight = Vector3::new(0.0, 0.0, -9.81 * mass);
    let f_world = weight + w_ext.fixed_rows::<3>(0);
    let m_world = (r * com).cross(&weight) + w_ext.fixed_rows::<3>(3);
    let fl = r.transpose() * f_world;
    let ml = r.transpose() * m_world;
    let raw =
        [fl.x + offset[0], fl.y + offset[1], fl.z + offset[2], ml.x + offset[3], ml.y + offset[4], ml.z + offset[5]];
    let tau = ft.step(&model, terms.data(), &raw).clone();
    let got = ft.wrench_world();
    for k in 0..6 {
        assert!((got[k] - w_ext[k]).abs() < 1e-12, "wrench[{k}] {} vs {}", got[k], w_ext[k]);
    }
    let mut jac = Matrix6xX::zeros(model.nv);
    frame_jacobian(&model, terms.data(), fid, ReferenceFrame::LocalWorldAligned, &mut jac).expect("j");
    let want = jac.transpose() * w_ext;
    assert!((&tau - &want).amax() < 1e-12);
    // The low-pass of Eq. (D-2): a step in the reading approaches with (1 - (1 - α)^k).
    let mut ft = FtSensor::new(&FtConfig::at(frame), &model).expect("ft");
    ft.step(&model, terms.data(), &[0.0; 6]);
    for k in 1..5 {
        ft.step(&model, terms.data(), &[0.0, 0.0, 10.0, 0.0, 0.0, 0.0]);
        let w = ft.wrench_world();
        let f = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        assert!((f - 10.0 * (1.0 - (1.0f64 - 0.4398).powi(k))).abs() < 1e-12);
    }
    // Non-finite readings are skipped and counted.
    ft.step(&model, terms.data(), &[f64::NAN; 6]);
    assert_eq!(ft.skipped(), 1);
    assert!(ft.wrench_world().iter().all(|x| x.is_finite()));
    // Bad configuration.
    assert!(FtSensor::new(&FtConfig::at("no_such_frame"), &model).is_err());
    assert!(FtSensor::new(&FtConfig { alpha: 0.0, ..FtConfig::at(frame) }, &model).is_err());
    assert!(FtSensor::new(&FtConfig { gripper_mass: -1.0, ..FtConfig::at(frame) }, &model).is_err());
}

/// The standing pose (SRDF) and its dynamics terms at rest (v = 0).
fn standing(model: &bumper_dynamics::Model) -> (Vec<f64>, Terms) {
    let q = anymal_stand(model);
    let mut terms = Terms::new(model);
    terms.update(model, &q, &vec![0.0; model.nv]).expect("terms");
    (q, terms)
}

/// The stage's estimate `e` is the solution `x` = (feet in contact, then F, m) to 1e-9 of its
/// largest entry.
fn assert_solution(e: &bumper_pipeline::wrench::WrenchEstimate, x: &DVector<f64>, contact: &[bool; 4], name: &str) {
    let c = contact.iter().filter(|&&on| on).count();
    let scale = x.amax().max(1.0);
    for k in 0..3 {
        assert!((e.force[k] - x[3 * c + k]).abs() < 1e-9 * scale, "{name} {contact:?} F[{k}]");
        assert!((e.moment[k] - x[3 * c + 3 + k]).abs() < 1e-9 * scale, "{name} {contact:?} m[{k}]");
    }
    for (k, j) in (0..4).filter(|&j| contact[j]).enumerate() {
        for r in 0..3 {
            assert!((e.foot_forces[j][r] - x[3 * k + r]).abs() < 1e-9 * scale, "{name} {contact:?} foot {j}");
        }
    }
}

/// The stacked matrix `[J_f,1ᵀ … J_f,cᵀ J_iᵀ]` (nv x (3c + 6)) built independently of the stage.
fn stacked(model: &bumper_dynamics::Model, terms: &Terms, feet: &[usize], link: usize) -> nalgebra::DMatrix<f64> {
    let mut a = nalgebra::DMatrix::zeros(model.nv, 3 * feet.len() + 6);
    let mut jac = Matrix6xX::zeros(model.nv);
    for (k, fr) in feet.iter().enumerate() {
        frame_jacobian(model, terms.data(), *fr, ReferenceFrame::LocalWorldAligned, &mut jac).expect("j");
        for r in 0..3 {
            a.column_mut(3 * k + r).copy_from(&jac.row(r).transpose());
        }
    }
    point_jacobian(model, terms.data(), link, &Vector3::zeros(), ReferenceFrame::LocalWorldAligned, &mut jac)
        .expect("pj");
    for r in 0..6 {
        a.column_mut(3 * feet.len() + r).copy_from(&jac.row(r).transpose());
    }
    a
}

#[test]
fn wrench_is_the_svd_pseudo_inverse_solution_for_inconsistent_torques() {
    // τ̂ not in the range of the stacked matrix (noise on every joint): the estimate must be the
    // least-squares solution A⁺ τ̂ (nalgebra's SVD), for every hypothesis, for contact subsets,
    // for a hypothesis on a leg link (which couples with the feet through more than the base
    // rows), and for damped least squares (Aᵀ A + λ² I)⁻¹ Aᵀ τ̂.
    let model = anymal();
    let mut q = anymal_stand(&model);
    q[3..7].copy_from_slice(&[0.05, -0.03, 0.2, 0.978]);
    let qn = nalgebra::Vector4::new(q[3], q[4], q[5], q[6]).normalize();
    q[3..7].copy_from_slice(qn.as_slice());
    let mut terms = Terms::new(&model);
    terms.update(&model, &q, &vec![0.0; model.nv]).expect("terms");
    // The thesis's two hypotheses (six coupling rows: the shapes with compile-time sizes) and
    // the three with the shank (nine coupling rows: the general code).
    let thesis = defaults::anymal_wrench();
    let mut with_shank = thesis.clone();
    with_shank.hypotheses.push(HypothesisConfig { name: "shank".into(), frame: "LF_SHANK".into(), offset: [0.0; 3] });
    let feet: Vec<usize> = defaults::ANYMAL_FEET.iter().map(|f| model.frame_id(f).expect("foot")).collect();
    for (cfg, damping) in [(&thesis, 0.0), (&with_shank, 0.0), (&thesis, 0.05), (&with_shank, 0.05)] {
        let mut w = WrenchEstimator::new(&WrenchConfig { damping, ..cfg.clone() }, &model).expect("wrench");
        let subsets = [
            [true; 4],
            [true, false, true, true],
            [false, true, true, false],
            [false, false, true, false],
            [false; 4],
            [true; 4],
        ];
        for (t, contact) in subsets.iter().enumerate() {
            let tau: Vec<f64> = (0..model.nv).map(|k| 5.0 * ((k * 7 + t) as f64 * 0.61).sin()).collect();
            let est = w.step(&model, terms.data(), &tau, contact).to_vec();
            let on: Vec<usize> = (0..4).filter(|&j| contact[j]).map(|j| feet[j]).collect();
            for (h, e) in cfg.hypotheses.iter().zip(&est) {
                let a = stacked(&model, &terms, &on, model.frame_id(&h.frame).expect("frame"));
                let tv = DVector::from_column_slice(&tau);
                let x = if damping > 0.0 {
                    let g = a.transpose() * &a + nalgebra::DMatrix::identity(a.ncols(), a.ncols()) * damping * damping;
                    g.cholesky().expect("spd").solve(&(a.transpose() * &tv))
                } else {
                    a.clone().svd(true, true).pseudo_inverse(1e-12).expect("pinv") * &tv
                };
                assert_solution(e, &x, contact, &h.name);
                if damping == 0.0 {
                    // The residual of Eq. (3): ‖τ̂ - A A⁺ τ̂‖².
                    let r2 = (&tv - &a * &x).norm_squared();
                    let tol = 1e-9 * tv.norm_squared();
                    assert!(
                        (e.diag.residual - r2).abs() < tol,
                        "{} {contact:?}: residual {} vs {r2}",
                        h.name,
                        e.diag.residual
                    );
                    // A force on the LF foot is also a wrench on the LF shank: with that foot in
                    // contact the shank hypothesis has three dependent columns.
                    let sv = a.svd(false, false).singular_values;
                    let deficient = h.name == "shank" && contact[0];
                    assert_eq!(e.diag.rank_deficient, deficient, "{} {contact:?}: {:?}", h.name, e.diag);
                    let rank = sv.iter().filter(|&&s| s > 1e-4 * sv.max()).count();
                    assert_eq!(e.diag.rank, rank, "{} {contact:?}", h.name);
                    assert!(
                        (e.diag.sigma_min - sv.min()).abs() < 1e-7 * sv.max(),
                        "{} {contact:?} σ_min {} vs {} (σ {:?})",
                        h.name,
                        e.diag.sigma_min,
                        sv.min(),
                        sv.as_slice()
                    );
                }
            }
        }
    }
}

/// The leg elimination (each foot's three leg rows eliminated first, then the 6 x 6 system of
/// the link) is the pseudo-inverse solution too: for every contact subset once it has been seen
/// (the first tick of a set goes through the block factor, for the exact singular values), with
/// the same diagnostics. A straight leg (its 3 x 3 block singular) hands the tick to the block
/// factor, which still gives the pseudo-inverse solution; a hypothesis on a leg link (rows the
/// foot shares) turns the elimination off.
#[test]
fn leg_elimination_is_the_pseudo_inverse_solution_and_hands_straight_legs_on() {
    let model = anymal();
    let feet: Vec<usize> = defaults::ANYMAL_FEET.iter().map(|f| model.frame_id(f).expect("foot")).collect();
    let cfg = defaults::anymal_wrench();
    let check = |w: &mut WrenchEstimator, q: &[f64], contact: &[bool; 4], t: usize| {
        let mut terms = Terms::new(&model);
        terms.update(&model, q, &vec![0.0; model.nv]).expect("terms");
        let tau: Vec<f64> = (0..model.nv).map(|k| 5.0 * ((k * 7 + t) as f64 * 0.61).sin() + 20.0).collect();
        let before = w.stats().eliminated;
        let est = w.step(&model, terms.data(), &tau, contact).to_vec();
        let on: Vec<usize> = (0..4).filter(|&j| contact[j]).map(|j| feet[j]).collect();
        for (h, e) in cfg.hypotheses.iter().zip(&est) {
            let a = stacked(&model, &terms, &on, model.frame_id(&h.frame).expect("frame"));
            let tv = DVector::from_column_slice(&tau);
            // The stage's truncation: σ_i below 1e-4 σ_max dropped (none at full rank).
            let sv = a.clone().svd(false, false).singular_values;
            let x = a.clone().svd(true, true).pseudo_inverse(1e-4 * sv.max()).expect("pinv") * &tv;
            assert_solution(e, &x, contact, &h.name);
            let r2 = (&tv - &a * &x).norm_squared();
            assert!((e.diag.residual - r2).abs() < 1e-9 * tv.norm_squared(), "{} residual", h.name);
            let rank = sv.iter().filter(|&&s| s > 1e-4 * sv.max()).count();
            assert_eq!((e.diag.rank, e.diag.rank_deficient), (rank, rank < a.ncols()), "{} {contact:?}", h.name);
            let (smin, smax) = (sv.min(), sv.max());
            assert!((e.diag.sigma_min - smin).abs() < 1e-3 * smin + 1e-6 * smax, "{} σ_min {}", h.name, smin);
            assert!((e.diag.sigma_max - smax).abs() < 1e-3 * smax, "{} σ_max", h.name);
        }
        w.stats().eliminated - before
    };
    let q = anymal_stand(&model);
    let mut w = WrenchEstimator::new(&cfg, &model).expect("wrench");
    let subsets =
        [[true; 4], [true, false, true, true], [false, true, true, false], [false, false, true, false], [false; 4]];
    for (t, contact) in subsets.iter().enumerate() {
        // First tick of the set: the block factor; then the elimination, with the diagnostics
        // refreshed (the set switched back) and not (the next tick).
        assert_eq!(check(&mut w, &q, contact, t), 0, "{contact:?}: first tick");
        for s in 0..3 {
            assert_eq!(check(&mut w, &q, contact, t + s), 2, "{contact:?}: tick {s}");
        }
    }
    // A straight LF leg (the knee angle where the leg's 3 x 3 block is singular, found from the
    // foot's Jacobian): the block factor takes every tick LF is in contact (the base hypothesis
    // is rank-deficient there: the foot's null direction pushes on the base rows only, as the
    // base's wrench does); without LF the elimination applies.
    let kfe = model.joints[model.joint_id("LF_KFE").expect("joint")].clone();
    let leg_sigma_min = |x: f64| {
        let mut qs = q.clone();
        qs[kfe.idx_q] = x;
        let mut terms = Terms::new(&model);
        terms.update(&model, &qs, &vec![0.0; model.nv]).expect("terms");
        let mut jac = Matrix6xX::zeros(model.nv);
        frame_jacobian(&model, terms.data(), feet[0], ReferenceFrame::LocalWorldAligned, &mut jac).expect("j");
        let m = Matrix3::from_fn(|r, c| jac[(r, kfe.idx_v - 2 + c)]);
        m.singular_values().min()
    };
    let (mut best, mut step) = (0.0, 0.01);
    for _ in 0..4 {
        let centre = best;
        for i in -100..=100 {
            let x = centre + i as f64 * step;
            if leg_sigma_min(x) < leg_sigma_min(best) {
                best = x;
            }
        }
        step /= 100.0;
    }
    assert!(leg_sigma_min(best) < 1e-6, "LF leg at its singularity: σ_min {}", leg_sigma_min(best));
    let mut straight = q.clone();
    straight[kfe.idx_q] = best;
    let mut w = WrenchEstimator::new(&cfg, &model).expect("wrench");
    for t in 0..3 {
        assert_eq!(check(&mut w, &straight, &[true; 4], t), 0, "straight leg, tick {t}");
    }
    check(&mut w, &straight, &[false, true, true, true], 0);
    assert_eq!(check(&mut w, &straight, &[false, true, true, true], 1), 2, "straight leg lifted");
    // A hypothesis on the LF shank: no elimination at all.
    let mut with_shank = cfg.clone();
    with_shank.hypotheses.push(HypothesisConfig { name: "shank".into(), frame: "LF_SHANK".into(), offset: [0.0; 3] });
    let mut w = WrenchEstimator::new(&with_shank, &model).expect("wrench");
    let mut terms = Terms::new(&model);
    terms.update(&model, &q, &vec![0.0; model.nv]).expect("terms");
    for _ in 0..3 {
        w.step(&model, terms.data(), &vec![1.0; model.nv], &[true; 4]);
    }
    assert_eq!(w.stats().eliminated, 0);
}

/// Foot lift-off seen through the momentum observer: a standing robot (v = 0) shifts the load of
/// its LF foot onto the other three within one tick, and the flag of LF clears. The true external
/// wrench on the arm is zero throughout. τ̂ still holds the lifted foot's force for a few observer
/// time constants, which Eq. (3) of Paper 2 without the foot's columns puts on the hypotheses;
/// holding the foot in the contact set for `contact_hold` absorbs it.
#[test]
fn contact_hold_absorbs_the_observer_lag_at_lift_off() {
    use bumper_pipeline::pipeline::{Mode, Pipeline, PipelineConfig, TickInput};
    let model = anymal();
    let (q, terms) = standing(&model);
    let v = vec![0.0; model.nv];
    let all = [true; 4];
    let lifted = [false, true, true, true];
    let (tau4, tau3) = (holding_torques(&model, &terms, &all, None), holding_torques(&model, &terms, &lifted, None));
    let run = |hold: f64| -> (f64, f64, f64, Option<usize>) {
        let mut cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
        cfg.contact_hold = hold;
        let mut pipe = Pipeline::new(&cfg, &model).expect("pipeline");
        let (mut before, mut after, mut late) = (0.0f64, 0.0f64, 0.0f64);
        // The first tick whose contact set (`Pipeline::contact_set`) no longer holds LF.
        let mut left = None;
        for k in 0..2400 {
            let t = k as f64 * 0.0025;
            let up = t >= 4.0;
            let out = pipe.step(&TickInput {
                t,
                q: &q,
                v: &v,
                tau: if up { &tau3 } else { &tau4 },
                vdes: &[],
                contact: if up { &lifted } else { &all },
                mode: Some(Mode::Stance),
                ft: None,
                gap: false,
            });
            let f = out[0].force;
            let mag = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
            let set = pipe.contact_set();
            assert_eq!(&set[1..], &[true; 3], "tick {k}");
            if !set[0] && left.is_none() {
                left = Some(k);
            }
            if (3.5..4.0).contains(&t) {
                before = before.max(mag);
            } else if (4.0..4.3).contains(&t) {
                after = after.max(mag);
            } else if t >= 5.0 {
                late = late.max(mag);
            }
        }
        (before, after, late, left)
    };
    let (b0, a0, l0, left0) = run(0.0);
    let (b1, a1, l1, left1) = run(0.1);
    // The flag clears at tick 1600 (t = 4 s): without the hold the foot leaves the set there;
    // held 0.1 s (40 ticks, the clearing tick included), at tick 1639.
    assert_eq!((left0, left1), (Some(1600), Some(1639)));
    println!("max |F_arm| (N): flags as given {b0:.3e} / {a0:.2} / {l0:.3}, held 0.1 s {b1:.3e} / {a1:.2} / {l1:.3}");
    assert!(b0 < 1e-2 && b1 < 1e-2, "converged before the lift-off: {b0}, {b1}");
    // Without the hold the residual of a ~100 N foot force shows on the arm.
    assert!(a0 > 10.0, "no spike without the hold: {a0}");
    assert!(a1 < 0.1 * a0, "the hold does not absorb the lag: {a1} vs {a0}");
    assert!(l0 < 0.5 && l1 < 0.5, "both settle: {l0}, {l1}");
}

/// Isolation by residual (`IsolationMethod::Residual`): a standing robot (v = 0) pushed on the base,
/// then on the forearm; the feet carry the rest. The hypothesis that explains τ̂ with the feet is
/// the pushed body's, and the events say so.
#[test]
fn residual_isolation_names_the_pushed_body() {
    use bumper_pipeline::isolate::IsolationMethod;
    use bumper_pipeline::pipeline::{Pipeline, PipelineConfig};
    let model = anymal();
    let (q, terms) = standing(&model);
    let v = vec![0.0; model.nv];
    let base = model.frame_id("base").expect("base");
    let forearm = model.frame_id("j2s6s200_link_3").expect("forearm");
    let all = [true; 4];
    let still = holding_torques(&model, &terms, &all, None);
    let on_base = holding_torques(&model, &terms, &all, Some((base, [0.2, 0.1, 0.1], [0.0, 40.0, -10.0])));
    let on_forearm = holding_torques(&model, &terms, &all, Some((forearm, [0.0, 0.0, -0.1], [0.0, -30.0, 5.0])));
    let mut cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    cfg.isolation.method = IsolationMethod::Residual;
    let mut pipe = Pipeline::new(&cfg, &model).expect("pipeline");
    let mut bodies = Vec::new();
    for k in 0..6400 {
        let t = k as f64 * 0.0025;
        let tau = if (4.0..5.5).contains(&t) {
            &on_base
        } else if (10.0..11.5).contains(&t) {
            &on_forearm
        } else {
            &still
        };
        pipe.step(&standing_tick(t, &q, &v, tau));
        if let Some(e) = pipe.take_event() {
            bodies.push((e.start, pipe.body_names()[e.body].clone()));
        }
    }
    let names: Vec<&str> = bodies.iter().map(|(_, b)| b.as_str()).collect();
    assert_eq!(names, ["base", "arm"], "events {bodies:?}");
    assert!((4.0..4.5).contains(&bodies[0].0) && (10.0..10.5).contains(&bodies[1].0), "{bodies:?}");
}

/// Isolation by residual under the chain rule (`IsolationMethod::ResidualChain`) with a
/// hypothesis for the upper arm: a standing robot (v = 0) pushed on the base, the upper arm
/// (`j2s6s200_link_2`), the end effector and the forearm. The end-effector hypothesis cannot
/// represent the upper-arm push (joints 3–6 carry none of it); the upper-arm hypothesis can. A
/// push distal to joint 3 loads joint 3, which rules the upper arm out: the forearm push, which
/// no hypothesis represents exactly, must not be put on the upper arm. Identification reads the
/// isolated hypothesis, so the exactly represented pushes come out at their force. The upper-arm
/// hypothesis does not detect (`PipelineConfig::detect`): the collision flag comes from the arm
/// and base hypotheses alone, and so do the events' start times.
#[test]
fn chain_rule_keeps_an_upper_arm_push_on_the_upper_arm() {
    use bumper_pipeline::isolate::{BodyGroup, IsolationMethod};
    use bumper_pipeline::pipeline::{Pipeline, PipelineConfig};
    let model = anymal();
    let (q, terms) = standing(&model);
    let v = vec![0.0; model.nv];
    let link = |n: &str| model.frame_id(n).expect("link");
    let all = [true; 4];
    let still = holding_torques(&model, &terms, &all, None);
    let pushes = [
        (link("base"), [0.2, 0.1, 0.1], [0.0, 40.0, -10.0]),
        (link("j2s6s200_link_2"), [0.0, 0.0, 0.2], [25.0, 0.0, -20.0]),
        (link(defaults::ANYMAL_ARM_TIP), [0.0; 3], [20.0, 10.0, -15.0]),
        (link("j2s6s200_link_3"), [0.05, -0.15, -0.05], [0.0, -30.0, 5.0]),
    ];
    let torques: Vec<Vec<f64>> =
        pushes.iter().map(|&(l, p, f)| holding_torques(&model, &terms, &all, Some((l, p, f)))).collect();
    let run = |method: IsolationMethod, upperarm_detects: bool| {
        let mut cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
        cfg.wrench.hypotheses.push(HypothesisConfig {
            name: "upperarm".into(),
            frame: "j2s6s200_link_2".into(),
            offset: [0.0; 3],
        });
        cfg.detect = vec![true, true, upperarm_detects];
        let arm = defaults::anymal_arm_joints();
        cfg.isolation.groups = vec![
            BodyGroup { name: "upperarm".into(), joints: arm[..2].to_vec() },
            BodyGroup { name: "arm".into(), joints: arm[2..].to_vec() },
        ];
        cfg.isolation.thresholds = vec![1.0, 1.0, 0.05, 0.05, 0.05, 0.05];
        cfg.isolation.method = method;
        let mut pipe = Pipeline::new(&cfg, &model).expect("pipeline");
        let mut events = Vec::new();
        for k in 0..(22.0 / 0.0025) as usize {
            let t = k as f64 * 0.0025;
            let push = (0..pushes.len()).find(|&i| (4.0 + 4.5 * i as f64..5.5 + 4.5 * i as f64).contains(&t));
            let tau = push.map_or(&still, |i| &torques[i]);
            pipe.step(&standing_tick(t, &q, &v, tau));
            if let Some(e) = pipe.take_event() {
                events.push((e.start, pipe.body_names()[e.body].clone(), e.peak_force));
            }
        }
        events
    };
    let chain = run(IsolationMethod::ResidualChain, false);
    let plain = run(IsolationMethod::Residual, false);
    println!("chain rule {chain:?}\nresidual alone {plain:?}");
    let names: Vec<&str> = chain.iter().map(|(_, b, _)| b.as_str()).collect();
    assert_eq!(names.len(), 4, "{chain:?}");
    assert_eq!(names[..3], ["base", "upperarm", "arm"], "{chain:?}");
    assert_ne!(names[3], "upperarm", "the forearm push loads joint 3: {chain:?}");
    for (i, (start, body, peak)) in chain.iter().enumerate().take(3) {
        let f = pushes[i].2;
        let truth = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        assert!((4.0 + 4.5 * i as f64..4.5 + 4.5 * i as f64).contains(start), "{chain:?}");
        assert!((peak / truth - 1.0).abs() < 0.03, "{body}: peak {peak:.2} N vs {truth:.2} N");
    }
    // Without the chain rule the residual puts the forearm push on the upper arm.
    assert_eq!(plain[3].1, "upperarm", "{plain:?}");
}

/// `PipelineConfig::detect`: a hypothesis left out of detection raises no collision however
/// large its force, and still reports its filtered force; with it in, the same force is a
/// collision. Invalid flags (wrong count, none true) are configuration errors.
#[test]
fn a_hypothesis_that_does_not_detect_raises_no_collision() {
    use bumper_pipeline::pipeline::{EventStage, Mode, PipelineConfig};
    let model = anymal();
    let mut cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    let run = |detect: Vec<bool>| {
        let mut cfg = cfg.clone();
        cfg.detect = detect;
        let mut ev = EventStage::new(&cfg, &model).expect("stage");
        let tau = vec![0.0; model.nv];
        let (mut collided, mut peak) = (false, 0.0f64);
        for k in 0..4000 {
            let t = k as f64 * 0.0025;
            let f = if (4.0..5.0).contains(&t) { [0.0, 30.0, 0.0] } else { [0.0; 3] };
            collided |= ev.step(t, Mode::Stance, &[f, [0.0; 3]], &tau, &[]);
            peak = peak.max(ev.outputs()[0].filtered[1].abs());
        }
        (collided, peak)
    };
    let (with, p1) = run(vec![true, true]);
    let (without, p2) = run(vec![false, true]);
    assert!(with && !without, "{with} {without}");
    assert!(p1 > 5.0 && p1 == p2, "the filter runs either way: {p1} {p2}");
    for bad in [vec![true], vec![false, false], vec![true, true, true]] {
        cfg.detect = bad.clone();
        assert!(EventStage::new(&cfg, &model).is_err(), "{bad:?}");
    }
}

/// One tick of a robot standing on its four feet (stance mode given).
fn standing_tick<'a>(t: f64, q: &'a [f64], v: &'a [f64], tau: &'a [f64]) -> bumper_pipeline::pipeline::TickInput<'a> {
    bumper_pipeline::pipeline::TickInput {
        t,
        q,
        v,
        tau,
        vdes: &[],
        contact: &[true; 4],
        mode: Some(bumper_pipeline::pipeline::Mode::Stance),
        ft: None,
        gap: false,
    }
}

/// `Sᵀτ_m` that holds a standing robot still (v = 0) with the feet `on` (of the four) carrying it
/// and a push (link, point in the link frame, world force) if any: the feet forces are the
/// minimum-norm solution of the base rows (unactuated: `Sᵀτ_m` has zero base rows).
fn holding_torques(
    model: &bumper_dynamics::Model,
    terms: &Terms,
    on: &[bool],
    push: Option<(usize, [f64; 3], [f64; 3])>,
) -> Vec<f64> {
    let nv = model.nv;
    let feet: Vec<usize> = defaults::ANYMAL_FEET.iter().map(|f| model.frame_id(f).expect("foot")).collect();
    let mut jac = Matrix6xX::zeros(nv);
    let mut tau_push = DVector::zeros(nv);
    if let Some((link, point, f)) = push {
        point_jacobian(model, terms.data(), link, &Vector3::from(point), ReferenceFrame::LocalWorldAligned, &mut jac)
            .expect("pj");
        tau_push = jac.transpose() * Vector6::new(f[0], f[1], f[2], 0.0, 0.0, 0.0);
    }
    let cols: Vec<usize> = (0..4).filter(|&k| on[k]).collect();
    let mut a = nalgebra::DMatrix::zeros(nv, 3 * cols.len());
    for (c, &k) in cols.iter().enumerate() {
        frame_jacobian(model, terms.data(), feet[k], ReferenceFrame::LocalWorldAligned, &mut jac).expect("j");
        for r in 0..3 {
            a.column_mut(3 * c + r).copy_from(&jac.row(r).transpose());
        }
    }
    let ab = a.rows(0, 6).into_owned();
    let rhs = terms.g.rows(0, 6) - tau_push.rows(0, 6);
    let ff = ab.transpose() * (&ab * ab.transpose()).try_inverse().expect("invertible") * rhs;
    let tau_ext = &a * ff + tau_push;
    let mut tau: Vec<f64> = (0..nv).map(|i| terms.g[i] - tau_ext[i]).collect();
    tau[..6].fill(0.0);
    tau
}

/// σ_min and σ_max of the stacked matrix are tracked between exact decompositions (warm-started
/// power and inverse iteration every few ticks, Cholesky pivots every tick): on a robot whose arm
/// sweeps at 1 rad/s per joint and whose base sways, at 400 Hz, they must stay close to the SVD's
/// at every tick (the rank flag compares their ratio with the tolerance).
#[test]
fn singular_values_track_a_moving_robot() {
    let model = anymal();
    let stand = anymal_stand(&model);
    let cfg = defaults::anymal_wrench();
    let feet: Vec<usize> = defaults::ANYMAL_FEET.iter().map(|f| model.frame_id(f).expect("foot")).collect();
    let arm: Vec<usize> = (0..model.njoints())
        .filter(|&j| model.joints[j].name.starts_with("j2s6s200_joint"))
        .map(|j| model.joints[j].idx_q)
        .collect();
    assert_eq!(arm.len(), 6);
    let mut w = WrenchEstimator::new(&cfg, &model).expect("wrench");
    let mut terms = Terms::new(&model);
    let tau = vec![1.0; model.nv];
    let (mut worst_min, mut worst_max) = (0.0f64, 0.0f64);
    for k in 0..800 {
        let t = k as f64 * 0.0025;
        let mut q = stand.clone();
        q[2] += 0.02 * (2.0 * t).sin();
        let h = 0.05 * (1.5 * t).sin() / 2.0;
        q[3..7].copy_from_slice(&[h.sin(), 0.0, 0.0, h.cos()]);
        for (i, &qi) in arm.iter().enumerate() {
            q[qi] += (1.0 / (1.0 + 0.3 * i as f64)) * (t * (1.0 + 0.3 * i as f64)).sin();
        }
        terms.update(&model, &q, &vec![0.0; model.nv]).expect("terms");
        let est = w.step(&model, terms.data(), &tau, &[true; 4]).to_vec();
        for (hc, e) in cfg.hypotheses.iter().zip(&est) {
            let a = stacked(&model, &terms, &feet, model.frame_id(&hc.frame).expect("frame"));
            let sv = a.svd(false, false).singular_values;
            worst_min = worst_min.max((e.diag.sigma_min - sv.min()).abs() / sv.min());
            worst_max = worst_max.max((e.diag.sigma_max - sv.max()).abs() / sv.max());
        }
    }
    println!("worst relative error over 800 ticks: sigma_min {worst_min:.2e}, sigma_max {worst_max:.2e}");
    assert!(worst_min < 1e-3 && worst_max < 1e-3, "sigma_min {worst_min:e}, sigma_max {worst_max:e}");
}

/// σ_min and σ_max on the tick a contact set changes: on a set's first tick they come from the
/// exact eigenvalues of G (here within 1e-10 of nalgebra's SVD of the stacked matrix; 7e-14
/// measured), on a return to a set seen before from six iterations warm-started from its last
/// vectors (3.0e-3 measured here, where every joint moves at up to 1.7 rad/s and a set returns
/// after up to 0.1 s away; within 1e-2 asserted). Every one of the 16 sets, including the empty
/// one, is entered first from a trot-like cycle of the others.
#[test]
fn singular_values_on_a_contact_change_match_the_svd() {
    let model = anymal();
    let stand = anymal_stand(&model);
    let cfg = defaults::anymal_wrench();
    let feet: Vec<usize> = defaults::ANYMAL_FEET.iter().map(|f| model.frame_id(f).expect("foot")).collect();
    let mut w = WrenchEstimator::new(&cfg, &model).expect("wrench");
    let mut terms = Terms::new(&model);
    let tau = vec![1.0; model.nv];
    let (mut first, mut again) = (0.0f64, 0.0f64);
    let mut seen = [false; 16];
    let mut k = 0usize;
    // Sets in an order that returns to earlier ones: 15, 9, 6, 15, 9, ... mixed with all others.
    let order: Vec<usize> = (0..48).map(|i| if i % 3 == 0 { (i / 3) % 16 } else { [9, 6][i % 2] }).collect();
    for set in order {
        let contact: Vec<bool> = (0..4).map(|j| (set >> j) & 1 == 1).collect();
        for tick in 0..3 {
            let t = k as f64 * 0.0025;
            k += 1;
            let mut q = stand.clone();
            q[2] += 0.02 * (2.0 * t).sin();
            let h = 0.1 * (1.5 * t).sin();
            q[3..7].copy_from_slice(&[h.sin(), 0.0, 0.0, h.cos()]);
            for (i, x) in q.iter_mut().enumerate().skip(7) {
                *x += 0.3 * (t * (1.0 + 0.2 * i as f64)).sin();
            }
            terms.update(&model, &q, &vec![0.0; model.nv]).expect("terms");
            let est = w.step(&model, terms.data(), &tau, &contact).to_vec();
            if tick > 0 {
                continue;
            }
            let in_contact: Vec<usize> = (0..4).filter(|&j| contact[j]).map(|j| feet[j]).collect();
            for (hc, e) in cfg.hypotheses.iter().zip(&est) {
                let a = stacked(&model, &terms, &in_contact, model.frame_id(&hc.frame).expect("frame"));
                let sv = a.svd(false, false).singular_values;
                let err = ((e.diag.sigma_min - sv.min()).abs() / sv.min())
                    .max((e.diag.sigma_max - sv.max()).abs() / sv.max());
                let worst = if seen[set] { &mut again } else { &mut first };
                *worst = worst.max(err);
            }
            seen[set] = true;
        }
    }
    println!("worst relative error of sigma_min, sigma_max: first ticks {first:.2e}, returns {again:.2e}");
    assert!(seen.iter().all(|&s| s));
    assert!(first < 1e-10, "first ticks: {first:e}");
    assert!(again < 1e-2, "returns: {again:e}");
}
