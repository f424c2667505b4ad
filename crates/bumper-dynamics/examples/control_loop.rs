//! The per-tick use of bumper-dynamics inside a control loop: everything is allocated before the
//! loop; each tick computes the terms a momentum observer needs (Paper 1 Eq. (4)):
//! `p = M(q) v`, `n = g(q) - C(q,v)ᵀ v`, and a foot Jacobian for the wrench estimate.
//! Run: `cargo run --release -p bumper-dynamics --example control_loop`.

use bumper_dynamics::{
    Data, Matrix6xX, Model, ReferenceFrame, RootJoint, compute_joint_jacobians, coriolis_transpose_times_v, crba,
    frame_jacobian, gravity,
};
use nalgebra::DVector;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Once, at start-up: model, workspace, buffers.
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    let model = Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Floating)?;
    let mut data = Data::new(&model);
    let foot = model.frame_id("LF_FOOT").ok_or("no LF_FOOT frame")?;
    let mut j_foot = Matrix6xX::zeros(model.nv);
    let mut p = DVector::zeros(model.nv);
    let mut n = DVector::zeros(model.nv);
    let mut q = model.neutral();
    q[2] = 0.5; // base height (m)
    let v = DVector::from_element(model.nv, 0.01); // joint-space velocity from the state estimator

    // Every tick (400 Hz in the thesis): no allocation, errors only for wrong sizes.
    for _tick in 0..400 {
        let m = crba(&model, &mut data, &q)?;
        m.mul_to(&v, &mut p); // p = M(q) v  (generalised momentum)
        n.copy_from(gravity(&model, &mut data, &q)?); // g(q)
        n -= coriolis_transpose_times_v(&model, &mut data, &q, v.as_slice())?; // n = g - Cᵀ v
        compute_joint_jacobians(&model, &mut data, &q)?;
        frame_jacobian(&model, &data, foot, ReferenceFrame::LocalWorldAligned, &mut j_foot)?;
        // ... hand p, n and J to the observer and the wrench estimator (issue 4).
    }
    println!(
        "p[base.vz] = {:.4} kg m/s, n[base.vz] = {:.2} N, J_foot[z, LF_KFE] = {:.4} m",
        p[2],
        n[2],
        j_foot[(2, 8)]
    );
    Ok(())
}
