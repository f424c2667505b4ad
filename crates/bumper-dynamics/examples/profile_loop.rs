//! Runs one dynamics algorithm in a loop, for profilers (callgrind, perf):
//! `cargo run --release -p bumper-dynamics --example profile_loop -- crba 100000`.
use bumper_dynamics::*;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map(String::as_str).unwrap_or("crba");
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    let model = Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Floating).expect("model");
    let mut data = Data::new(&model);
    let q0 = model.neutral();
    let mut q = q0.clone();
    let dq: Vec<f64> = (0..model.nv).map(|k| ((k * 37 % 11) as f64 - 5.0) * 0.1).collect();
    integrate(&model, &q0, &dq, 1.0, &mut q).expect("integrate");
    let v = vec![0.2; model.nv];
    let mut jac = Matrix6xX::zeros(model.nv);
    let foot = model.frame_id("LF_FOOT").expect("foot");
    let t = std::time::Instant::now();
    let mut acc = 0.0;
    for _ in 0..n {
        acc += match which {
            "crba" => crba(&model, &mut data, &q).expect("crba")[(0, 0)],
            "rnea" => rnea(&model, &mut data, &q, &v, &v).expect("rnea")[0],
            "coriolis" => coriolis_matrix(&model, &mut data, &q, &v).expect("c")[(0, 0)],
            _ => {
                compute_joint_jacobians(&model, &mut data, &q).expect("j");
                frame_jacobian(&model, &data, foot, ReferenceFrame::LocalWorldAligned, &mut jac).expect("fj");
                jac[(0, 0)]
            }
        };
    }
    println!("{which}: {:.3} us/call ({acc})", t.elapsed().as_secs_f64() * 1e6 / n as f64);
}
