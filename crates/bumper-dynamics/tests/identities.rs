//! Identity tests in Pinocchio's style: each algorithm checked against another algorithm or
//! against finite differences, at seeded random states of the three test robots.

use bumper_dynamics::{
    Data, Matrix6xX, Model, ReferenceFrame, RootJoint, compute_joint_jacobians, coriolis_matrix,
    coriolis_transpose_times_v, crba, forward_kinematics, forward_kinematics_velocity, frame_jacobian, frame_placement,
    frame_velocity_world_aligned, gravity, integrate, jacobian_columns_at, mass_matrix_dot, nonlinear_effects, rnea,
};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().and_then(Path::parent).expect("workspace root")
}

fn robots() -> Vec<(Model, Vec<&'static str>)> {
    let a = Model::from_urdf_file(root().join("robots/anymal_kinova/anymal-kinova.urdf"), RootJoint::Floating)
        .expect("anymal");
    let p = Model::from_urdf_file(root().join("robots/panda/panda.urdf"), RootJoint::Fixed).expect("panda");
    let t = Model::from_urdf_file(root().join("crates/bumper-dynamics/tests/data/testbot.urdf"), RootJoint::Floating)
        .expect("testbot");
    vec![
        (a, vec!["LF_FOOT", "RH_FOOT", "j2s6s200_end_effector", "base"]),
        (p, vec!["panda_hand_tcp", "panda_leftfinger"]),
        (t, vec!["tool", "foot", "arm_mount"]),
    ]
}

/// Small deterministic generator (splitmix64) so that no dependency is needed.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn vec(&mut self, n: usize) -> Vec<f64> {
        (0..n).map(|_| self.next()).collect()
    }
    fn config(&mut self, model: &Model) -> Vec<f64> {
        let mut q = model.neutral();
        let mut dq = self.vec(model.nv);
        for x in dq.iter_mut() {
            *x *= 2.0;
        }
        let mut out = q.clone();
        integrate(model, &q, &dq, 1.0, &mut out).expect("integrate");
        q.copy_from_slice(&out);
        q
    }
}

fn assert_close(what: &str, a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64) {
    let d = (a - b).abs().max();
    let s = b.abs().max().max(1.0);
    assert!(d <= tol * s, "{what}: max diff {d:.3e} (scale {s:.3e})");
}

fn col(v: &DVector<f64>) -> DMatrix<f64> {
    DMatrix::from_column_slice(v.len(), 1, v.as_slice())
}

#[test]
fn rnea_identities() {
    let mut rng = Rng(7);
    for (model, _) in robots() {
        let mut data = Data::new(&model);
        let zero = vec![0.0; model.nv];
        for _ in 0..10 {
            let q = rng.config(&model);
            let v = rng.vec(model.nv);
            let a = rng.vec(model.nv);
            let h = nonlinear_effects(&model, &mut data, &q, &v).expect("h").clone();
            let h2 = rnea(&model, &mut data, &q, &v, &zero).expect("rnea").clone();
            assert_close("h == rnea(q, v, 0)", &col(&h), &col(&h2), 1e-12);
            let g = gravity(&model, &mut data, &q).expect("g").clone();
            let g2 = rnea(&model, &mut data, &q, &zero, &zero).expect("rnea").clone();
            assert_close("g == rnea(q, 0, 0)", &col(&g), &col(&g2), 1e-12);
            // M columns are rnea differences.
            let m = crba(&model, &mut data, &q).expect("crba").clone();
            assert_close("M symmetric", &m, &m.transpose(), 1e-14);
            for k in 0..model.nv {
                let mut e = zero.clone();
                e[k] = 1.0;
                let t = rnea(&model, &mut data, &q, &zero, &e).expect("rnea").clone() - &g;
                assert_close(&format!("{} M column {k}", model.name), &col(&t), &m.columns(k, 1).into_owned(), 1e-12);
            }
            // Full inverse dynamics = M a + h.
            let tau = rnea(&model, &mut data, &q, &v, &a).expect("rnea").clone();
            let ma = &m * DVector::from_column_slice(&a) + &h;
            assert_close("rnea == M a + h", &col(&tau), &col(&ma), 1e-12);
            // C v + g == h.
            let c = coriolis_matrix(&model, &mut data, &q, &v).expect("C").clone();
            let cv = &c * DVector::from_column_slice(&v) + &g;
            assert_close("C v + g == h", &col(&cv), &col(&h), 1e-12);
            // M is positive definite.
            assert!(m.clone().cholesky().is_some(), "{}: M not positive definite", model.name);
        }
    }
}

#[test]
fn mass_matrix_dot_is_c_plus_ct_by_finite_differences() {
    let mut rng = Rng(11);
    let eps = 1e-6;
    for (model, _) in robots() {
        let mut data = Data::new(&model);
        for _ in 0..5 {
            let q = rng.config(&model);
            let v = rng.vec(model.nv);
            let mut qp = q.clone();
            let mut qm = q.clone();
            integrate(&model, &q, &v, eps, &mut qp).expect("int");
            integrate(&model, &q, &v, -eps, &mut qm).expect("int");
            let mp = crba(&model, &mut data, &qp).expect("crba").clone();
            let mm = crba(&model, &mut data, &qm).expect("crba").clone();
            let fd = (mp - mm) / (2.0 * eps);
            let mdot = mass_matrix_dot(&model, &mut data, &q, &v).expect("mdot").clone();
            assert_close(&format!("{} dM/dt", model.name), &mdot, &fd, 1e-7);
            let c = coriolis_matrix(&model, &mut data, &q, &v).expect("C").clone();
            assert_close("C + C^T", &(&c + c.transpose()), &mdot, 1e-14);
            // dM/dt - 2C is skew-symmetric (the passivity property the observer relies on).
            let n = &mdot - &c * 2.0;
            assert_close("dM/dt - 2C skew", &n, &(-n.transpose()), 1e-12);
            let ctv = coriolis_transpose_times_v(&model, &mut data, &q, &v).expect("ctv").clone();
            let want = c.transpose() * DVector::from_column_slice(&v);
            assert_close("C^T v", &col(&ctv), &col(&want), 1e-14);
        }
    }
}

/// Rotation vector of a small rotation from its skew part (accurate to O(angle^3); acos-based logs
/// lose half the digits at the angles of a finite difference).
fn rot_log(r: &Matrix3<f64>) -> Vector3<f64> {
    let s = (r - r.transpose()) * 0.5;
    Vector3::new(s[(2, 1)], s[(0, 2)], s[(1, 0)])
}

#[test]
fn frame_jacobians_match_finite_differences_and_velocities() {
    let mut rng = Rng(5);
    let eps = 1e-6;
    for (model, frames) in robots() {
        let mut data = Data::new(&model);
        let mut jac = Matrix6xX::zeros(model.nv);
        for _ in 0..5 {
            let q = rng.config(&model);
            let mut qp = q.clone();
            let mut qm = q.clone();
            for name in &frames {
                let fid = model.frame_id(name).expect("frame");
                compute_joint_jacobians(&model, &mut data, &q).expect("jac");
                frame_jacobian(&model, &data, fid, ReferenceFrame::LocalWorldAligned, &mut jac).expect("fj");
                let lwa = jac.clone();
                frame_jacobian(&model, &data, fid, ReferenceFrame::Local, &mut jac).expect("fj");
                let local = jac.clone();
                // jacobian_columns_at writes the same supporting columns and leaves the others.
                let f = &model.frames[fid];
                for (rf, full) in [(ReferenceFrame::LocalWorldAligned, &lwa), (ReferenceFrame::Local, &local)] {
                    let mut cols = Matrix6xX::from_element(model.nv, 7.0);
                    jacobian_columns_at(&model, &data, f.parent_joint, &f.placement, rf, &mut cols).expect("cols");
                    let mut written = 0;
                    for k in 0..model.nv {
                        if cols.column(k).iter().all(|&x| x == 7.0) {
                            assert!(full.column(k).iter().all(|&x| x == 0.0), "{name}: column {k} not written");
                        } else {
                            assert_eq!(cols.column(k), full.column(k), "{name}: column {k}");
                            written += 1;
                        }
                    }
                    assert!(written > 0, "{name}: no column written");
                }
                let r0 = frame_placement(&model, &data, fid).rot;
                for k in 0..model.nv {
                    let mut e = vec![0.0; model.nv];
                    e[k] = 1.0;
                    integrate(&model, &q, &e, eps, &mut qp).expect("int");
                    integrate(&model, &q, &e, -eps, &mut qm).expect("int");
                    forward_kinematics(&model, &mut data, &qp).expect("fk");
                    let fp = frame_placement(&model, &data, fid);
                    forward_kinematics(&model, &mut data, &qm).expect("fk");
                    let fm = frame_placement(&model, &data, fid);
                    let dp = (fp.trans - fm.trans) / (2.0 * eps);
                    let w = rot_log(&(fp.rot * fm.rot.transpose())) / (2.0 * eps);
                    for r in 0..3 {
                        assert!(
                            (lwa[(r, k)] - dp[r]).abs() < 1e-7,
                            "{name} J_lwa lin [{r},{k}]: {} vs fd {}",
                            lwa[(r, k)],
                            dp[r]
                        );
                        assert!((lwa[(r + 3, k)] - w[r]).abs() < 1e-7, "{name} J_lwa ang [{r},{k}]");
                    }
                    // LOCAL is the same twist in the frame's axes.
                    let ll = r0.transpose() * dp;
                    let la = r0.transpose() * w;
                    for r in 0..3 {
                        assert!((local[(r, k)] - ll[r]).abs() < 1e-7, "{name} J_local lin [{r},{k}]");
                        assert!((local[(r + 3, k)] - la[r]).abs() < 1e-7, "{name} J_local ang [{r},{k}]");
                    }
                }
                // J v equals the frame velocity from the velocity recursion.
                let v = rng.vec(model.nv);
                forward_kinematics_velocity(&model, &mut data, &q, &v).expect("fkv");
                let tw = frame_velocity_world_aligned(&model, &data, fid).to_vector();
                let jv = &lwa * DVector::from_column_slice(&v);
                for r in 0..6 {
                    assert!((tw[r] - jv[r]).abs() < 1e-12, "{name} J v vs twist [{r}]");
                }
            }
        }
    }
}

/// Kinetic energy from M equals the sum over bodies of ½ vᵢᵀ Iᵢ vᵢ from the velocity recursion.
#[test]
fn kinetic_energy_two_ways() {
    let mut rng = Rng(3);
    for (model, _) in robots() {
        let mut data = Data::new(&model);
        for _ in 0..5 {
            let q = rng.config(&model);
            let v = rng.vec(model.nv);
            let m = crba(&model, &mut data, &q).expect("crba").clone();
            let vv = DVector::from_column_slice(&v);
            let e1 = 0.5 * vv.dot(&(&m * &vv));
            forward_kinematics_velocity(&model, &mut data, &q, &v).expect("fkv");
            let e2: f64 = (1..model.njoints())
                .map(|i| 0.5 * data.v[i].dot(&model.joints[i].inertia.mul_motion(&data.v[i])))
                .sum();
            assert!((e1 - e2).abs() < 1e-12 * e1.max(1.0), "{}: {e1} vs {e2}", model.name);
        }
    }
}

/// The q and v conventions: quaternion (x, y, z, w) orients the base in the world; base velocities
/// are in the base frame; a floating base has the whole robot's mass on M's translational block.
#[test]
fn floating_base_conventions() {
    let (model, _) = robots().swap_remove(0);
    let mut data = Data::new(&model);
    let th = 0.7_f64;
    let mut q = model.neutral();
    q[0..3].copy_from_slice(&[1.0, -2.0, 0.5]);
    q[3..7].copy_from_slice(&[0.0, 0.0, (th / 2.0).sin(), (th / 2.0).cos()]);
    forward_kinematics(&model, &mut data, &q).expect("fk");
    let base = model.frame_id("base").expect("base");
    let pl = frame_placement(&model, &data, base);
    let rz = Matrix3::new(th.cos(), -th.sin(), 0.0, th.sin(), th.cos(), 0.0, 0.0, 0.0, 1.0);
    assert!((pl.rot - rz).norm() < 1e-14);
    assert!((pl.trans - Vector3::new(1.0, -2.0, 0.5)).norm() < 1e-14);
    // v = e_x (base.vx): the base moves along its own x axis, i.e. world direction (cos, sin, 0).
    let mut v = vec![0.0; model.nv];
    v[0] = 1.0;
    forward_kinematics_velocity(&model, &mut data, &q, &v).expect("fkv");
    let tw = frame_velocity_world_aligned(&model, &data, base);
    assert!((tw.lin - Vector3::new(th.cos(), th.sin(), 0.0)).norm() < 1e-14);
    // v = e_wz: yaw rate about the base z axis.
    let mut v = vec![0.0; model.nv];
    v[5] = 1.0;
    forward_kinematics_velocity(&model, &mut data, &q, &v).expect("fkv");
    let tw = frame_velocity_world_aligned(&model, &data, base);
    assert!((tw.ang - Vector3::z()).norm() < 1e-14);
    let m = crba(&model, &mut data, &q).expect("crba");
    for i in 0..3 {
        assert!((m[(i, i)] - model.total_mass).abs() < 1e-12);
    }
    assert!((model.total_mass - 35.7).abs() < 0.1, "anymal-kinova mass {}", model.total_mass);
    assert_eq!(model.dof_names[..6], ["base.vx", "base.vy", "base.vz", "base.wx", "base.wy", "base.wz"]);
    // Joint order: LF, LH, RF, RH legs, then the arm.
    let legs: Vec<&str> = model.dof_names[6..18].iter().map(|s| &s[..2]).collect();
    assert_eq!(legs, ["LF", "LF", "LF", "LH", "LH", "LH", "RF", "RF", "RF", "RH", "RH", "RH"]);
    assert!(model.dof_names[18..].iter().all(|n| n.starts_with("j2s6s200_joint_")));
}

#[test]
fn size_errors_instead_of_panics() {
    let (model, _) = robots().swap_remove(1);
    let mut data = Data::new(&model);
    let q = model.neutral();
    assert!(crba(&model, &mut data, &q[..3]).is_err());
    assert!(nonlinear_effects(&model, &mut data, &q, &[0.0; 2]).is_err());
    let other = robots().swap_remove(0).0;
    let mut wrong = Data::new(&other);
    assert!(crba(&model, &mut wrong, &q).is_err());
    let mut j = Matrix6xX::zeros(3);
    compute_joint_jacobians(&model, &mut data, &q).expect("jac");
    assert!(frame_jacobian(&model, &data, 0, ReferenceFrame::Local, &mut j).is_err());
    assert!(frame_jacobian(&model, &data, 10_000, ReferenceFrame::Local, &mut Matrix6xX::zeros(model.nv)).is_err());
    let id = bumper_dynamics::Se3::identity();
    assert!(jacobian_columns_at(&model, &data, 1, &id, ReferenceFrame::Local, &mut j).is_err());
    let mut full = Matrix6xX::zeros(model.nv);
    assert!(jacobian_columns_at(&model, &data, 10_000, &id, ReferenceFrame::Local, &mut full).is_err());
}
