//! Every algorithm is allocation-free after `Data::new` (checked with a counting global allocator)
//! and fits the smallest thread stack (`bumper_alloc_counter::TICK_STACK`, 16 KiB).

use bumper_dynamics::{
    Data, Matrix6xX, Model, ReferenceFrame, RootJoint, compute_joint_jacobians, coriolis_matrix,
    coriolis_transpose_times_v, crba, forward_kinematics, forward_kinematics_velocity, frame_jacobian, gravity,
    integrate, mass_matrix_dot, nonlinear_effects, point_jacobian, rnea, update_frame_placements,
};

#[global_allocator]
static GLOBAL: bumper_alloc_counter::Counting = bumper_alloc_counter::Counting;

#[test]
fn algorithms_do_not_allocate() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/anymal_kinova/anymal-kinova.urdf");
    let model = Model::from_urdf_file(path, RootJoint::Floating).expect("model");
    let mut data = Data::new(&model);
    let mut q = model.neutral();
    let mut q2 = q.clone();
    let v = vec![0.3; model.nv];
    let a = vec![-0.2; model.nv];
    let mut jac = Matrix6xX::zeros(model.nv);
    let foot = model.frame_id("LF_FOOT").expect("foot");
    let off = nalgebra::Vector3::new(0.01, 0.0, 0.02);
    // On the smallest thread stack (16 KiB): the per-tick calls fit it too.
    bumper_alloc_counter::on_tick_stack(|| {
        let before = bumper_alloc_counter::allocations();
        for _ in 0..100 {
            forward_kinematics(&model, &mut data, &q).expect("fk");
            forward_kinematics_velocity(&model, &mut data, &q, &v).expect("fkv");
            update_frame_placements(&model, &mut data);
            crba(&model, &mut data, &q).expect("crba");
            rnea(&model, &mut data, &q, &v, &a).expect("rnea");
            nonlinear_effects(&model, &mut data, &q, &v).expect("nle");
            gravity(&model, &mut data, &q).expect("g");
            coriolis_matrix(&model, &mut data, &q, &v).expect("c");
            bumper_dynamics::momentum_terms(&model, &mut data, &q, &v).expect("momentum");
            coriolis_transpose_times_v(&model, &mut data, &q, &v).expect("ctv");
            mass_matrix_dot(&model, &mut data, &q, &v).expect("mdot");
            compute_joint_jacobians(&model, &mut data, &q).expect("j");
            frame_jacobian(&model, &data, foot, ReferenceFrame::LocalWorldAligned, &mut jac).expect("fj");
            frame_jacobian(&model, &data, foot, ReferenceFrame::Local, &mut jac).expect("fj");
            point_jacobian(&model, &data, foot, &off, ReferenceFrame::LocalWorldAligned, &mut jac).expect("pj");
            integrate(&model, &q, &v, 1e-3, &mut q2).expect("int");
            q.copy_from_slice(&q2);
        }
        let after = bumper_alloc_counter::allocations();
        assert_eq!(after - before, 0, "heap allocations during per-tick calls");
    });
}
