//! Golden tests: bumper's dynamics against Pinocchio 4.1 (fixtures written by
//! tools/golden/generate.py), to 1e-9 absolute, scaled by the entry's magnitude where it exceeds 1.

use bumper_dynamics::{
    Data, Matrix6xX, Model, ReferenceFrame, RootJoint, compute_joint_jacobians, coriolis_matrix, crba, frame_jacobian,
    frame_placement, gravity, nonlinear_effects, point_jacobian, rnea,
};
use nalgebra::Vector3;
use serde::Deserialize;
use std::collections::HashMap;
use std::path::Path;

const TOL: f64 = 1e-9;

#[derive(Deserialize)]
struct Fixture {
    urdf: String,
    floating_base: bool,
    nv: usize,
    total_mass: f64,
    dof_names: Vec<String>,
    states: Vec<State>,
}

#[derive(Deserialize)]
struct FrameValues {
    position: Vec<f64>,
    rotation: Vec<Vec<f64>>,
    jacobian_local_world_aligned: Vec<Vec<f64>>,
    jacobian_local: Option<Vec<Vec<f64>>>,
    link: Option<String>,
    offset: Option<Vec<f64>>,
}

#[derive(Deserialize)]
struct State {
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    mass_matrix: Vec<Vec<f64>>,
    nonlinear_effects: Vec<f64>,
    gravity: Vec<f64>,
    coriolis: Vec<Vec<f64>>,
    rnea: Vec<f64>,
    frames: HashMap<String, FrameValues>,
    point: FrameValues,
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().and_then(Path::parent).expect("workspace root")
}

fn close(what: &str, got: f64, want: f64) {
    let tol = TOL * want.abs().max(1.0);
    assert!((got - want).abs() <= tol, "{what}: bumper {got:.17e} vs pinocchio {want:.17e} (diff {:.3e})", got - want);
}

struct Case {
    model: Model,
    fx: Fixture,
    /// bumper velocity index of each Pinocchio velocity index.
    perm: Vec<usize>,
}

fn load(name: &str) -> Case {
    let path = root().join(format!("crates/bumper-dynamics/tests/fixtures/{name}.json"));
    let text = std::fs::read_to_string(&path).expect("fixture");
    let fx: Fixture = serde_json::from_str(&text).expect("fixture json");
    let rj = if fx.floating_base { RootJoint::Floating } else { RootJoint::Fixed };
    let model = Model::from_urdf_file(root().join(&fx.urdf), rj).expect("model");
    assert_eq!(model.nv, fx.nv);
    let perm: Vec<usize> =
        fx.dof_names.iter().map(|n| model.dof_index(n).unwrap_or_else(|| panic!("dof {n} missing"))).collect();
    Case { model, fx, perm }
}

impl Case {
    /// bumper's q from the fixture's q (base 7 in both, joints in Pinocchio order there).
    fn q(&self, s: &State) -> Vec<f64> {
        let mut q = vec![0.0; self.model.nq];
        let nb = if self.fx.floating_base { 7 } else { 0 };
        q[..nb].copy_from_slice(&s.q[..nb]);
        let mut k = nb;
        for name in &self.fx.dof_names {
            if name.starts_with("base.") {
                continue;
            }
            let j = &self.model.joints[self.model.joint_id(name).expect("joint")];
            q[j.idx_q] = s.q[k];
            k += 1;
        }
        q
    }

    fn vec(&self, x: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; x.len()];
        for (kp, &kb) in self.perm.iter().enumerate() {
            out[kb] = x[kp];
        }
        out
    }

    fn check_jacobian(&self, what: &str, got: &Matrix6xX, want: &[Vec<f64>]) {
        for (r, row) in want.iter().enumerate() {
            for (cp, &w) in row.iter().enumerate() {
                close(&format!("{what}[{r},{}]", self.fx.dof_names[cp]), got[(r, self.perm[cp])], w);
            }
        }
    }
}

fn run(name: &str) {
    let case = load(name);
    let model = &case.model;
    close("total mass", model.total_mass, case.fx.total_mass);
    let mut data = Data::new(model);
    let mut jac = Matrix6xX::zeros(model.nv);
    assert!(case.fx.states.len() >= 20);
    for (si, s) in case.fx.states.iter().enumerate() {
        let q = case.q(s);
        let v = case.vec(&s.v);
        let a = case.vec(&s.a);
        let p = &case.perm;
        let m = crba(model, &mut data, &q).expect("crba").clone();
        let c = coriolis_matrix(model, &mut data, &q, &v).expect("coriolis").clone();
        for (i, row) in s.mass_matrix.iter().enumerate() {
            for (j, &w) in row.iter().enumerate() {
                close(&format!("{name} state {si} M[{i},{j}]"), m[(p[i], p[j])], w);
                close(&format!("{name} state {si} C[{i},{j}]"), c[(p[i], p[j])], s.coriolis[i][j]);
            }
        }
        // The fused per-tick pass (M, C, g at once) against the same Pinocchio values.
        let mut fused = Data::new(model);
        bumper_dynamics::mass_coriolis_gravity(model, &mut fused, &q, &v).expect("fused");
        for (i, row) in s.mass_matrix.iter().enumerate() {
            for (j, &w) in row.iter().enumerate() {
                close(&format!("{name} state {si} fused M[{i},{j}]"), fused.m[(p[i], p[j])], w);
                close(&format!("{name} state {si} fused C[{i},{j}]"), fused.c[(p[i], p[j])], s.coriolis[i][j]);
            }
            close(&format!("{name} state {si} fused g[{i}]"), fused.g[p[i]], s.gravity[i]);
        }
        // The O(n) momentum terms against p = M v, Cᵀ v and g formed from Pinocchio's M, C, g
        // (state velocity in Pinocchio's order), and the frame Jacobians after that pass.
        let mut mom = Data::new(model);
        bumper_dynamics::momentum_terms(model, &mut mom, &q, &v).expect("momentum");
        for (i, &pi) in p.iter().enumerate().take(model.nv) {
            let pm: f64 = (0..model.nv).map(|j| s.mass_matrix[i][j] * s.v[j]).sum();
            let ctv: f64 = (0..model.nv).map(|j| s.coriolis[j][i] * s.v[j]).sum();
            close(&format!("{name} state {si} momentum p[{i}]"), mom.momentum[pi], pm);
            close(&format!("{name} state {si} momentum Cᵀv[{i}]"), mom.ctv[pi], ctv);
            close(&format!("{name} state {si} momentum g[{i}]"), mom.g[pi], s.gravity[i]);
        }
        for (fname, fv) in &s.frames {
            let fid = model.frame_id(fname).unwrap_or_else(|| panic!("frame {fname}"));
            frame_jacobian(model, &mom, fid, ReferenceFrame::LocalWorldAligned, &mut jac).expect("jac");
            case.check_jacobian(
                &format!("{name} {si} {fname} J_lwa after momentum_terms"),
                &jac,
                &fv.jacobian_local_world_aligned,
            );
        }
        let h = nonlinear_effects(model, &mut data, &q, &v).expect("nle").clone();
        let g = gravity(model, &mut data, &q).expect("g").clone();
        let tau = rnea(model, &mut data, &q, &v, &a).expect("rnea").clone();
        for i in 0..model.nv {
            close(&format!("{name} state {si} h[{i}]"), h[p[i]], s.nonlinear_effects[i]);
            close(&format!("{name} state {si} g[{i}]"), g[p[i]], s.gravity[i]);
            close(&format!("{name} state {si} rnea[{i}]"), tau[p[i]], s.rnea[i]);
        }
        compute_joint_jacobians(model, &mut data, &q).expect("jacobians");
        for (fname, fv) in &s.frames {
            let fid = model.frame_id(fname).unwrap_or_else(|| panic!("frame {fname}"));
            let o_mf = frame_placement(model, &data, fid);
            for r in 0..3 {
                close(&format!("{name} {si} {fname} pos[{r}]"), o_mf.trans[r], fv.position[r]);
                for cc in 0..3 {
                    close(&format!("{name} {si} {fname} rot[{r},{cc}]"), o_mf.rot[(r, cc)], fv.rotation[r][cc]);
                }
            }
            frame_jacobian(model, &data, fid, ReferenceFrame::LocalWorldAligned, &mut jac).expect("jac");
            case.check_jacobian(&format!("{name} {si} {fname} J_lwa"), &jac, &fv.jacobian_local_world_aligned);
            if let Some(jl) = &fv.jacobian_local {
                frame_jacobian(model, &data, fid, ReferenceFrame::Local, &mut jac).expect("jac");
                case.check_jacobian(&format!("{name} {si} {fname} J_local"), &jac, jl);
            }
        }
        let pt = &s.point;
        let link = pt.link.as_deref().expect("point link");
        let off = pt.offset.as_ref().expect("offset");
        let fid = model.frame_id(link).expect("point frame");
        let off = Vector3::new(off[0], off[1], off[2]);
        point_jacobian(model, &data, fid, &off, ReferenceFrame::LocalWorldAligned, &mut jac).expect("pj");
        case.check_jacobian(&format!("{name} {si} point on {link} J_lwa"), &jac, &pt.jacobian_local_world_aligned);
        point_jacobian(model, &data, fid, &off, ReferenceFrame::Local, &mut jac).expect("pj");
        case.check_jacobian(
            &format!("{name} {si} point on {link} J_local"),
            &jac,
            pt.jacobian_local.as_ref().expect("local"),
        );
        let pw = frame_placement(model, &data, fid).act_point(&off);
        for r in 0..3 {
            close(&format!("{name} {si} point pos[{r}]"), pw[r], pt.position[r]);
        }
    }
}

#[test]
fn anymal_kinova_matches_pinocchio() {
    run("anymal_kinova");
}

#[test]
fn panda_fixed_base_matches_pinocchio() {
    run("panda");
}

#[test]
fn testbot_floating_matches_pinocchio() {
    run("testbot_floating");
}

#[test]
fn testbot_fixed_matches_pinocchio() {
    run("testbot_fixed");
}

/// Joint order is Pinocchio's (depth-first, children by name): compare the sequence itself.
#[test]
fn joint_order_is_pinocchios() {
    for name in ["anymal_kinova", "panda", "testbot_floating", "testbot_fixed"] {
        let case = load(name);
        assert_eq!(case.model.dof_names, case.fx.dof_names, "{name}");
    }
}
