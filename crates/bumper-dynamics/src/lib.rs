//! # bumper-dynamics
//!
//! Rigid-body dynamics of a URDF robot, floating- or fixed-base, for bumper's collision pipeline:
//! the joint-space inertia matrix `M(q)`, the Coriolis matrix `C(q, v)` (with `dM/dt = C + Cᵀ`),
//! gravity `g(q)`, nonlinear effects `h = C v + g`, inverse dynamics (RNEA), frame placements and
//! geometric Jacobians — the terms of the equation of motion of Paper 1 Eq. (1),
//! `M(q) v̇ + C(q,v) v + g(q) = Sᵀ τ_m + τ_ext`.
//!
//! The design follows Pinocchio: an immutable [`Model`] built once from URDF, a preallocated
//! [`Data`] workspace, and algorithms as free functions of `(model, data, inputs)` that write into
//! `data` and return a reference to the result. No algorithm allocates after [`Data::new`]; each
//! checks its argument sizes and returns [`DynamicsError`] instead of panicking.
//!
//! Conventions (q, v layout, joint order, frames) are those of Pinocchio's free-flyer and are
//! documented in [`model`]; golden tests compare against Pinocchio 4.1 to 1e-9.
//!
//! ```
//! use bumper_dynamics::{Data, Model, RootJoint, ReferenceFrame, Matrix6xX};
//! # let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
//! let model = Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Floating)?;
//! assert_eq!((model.nq, model.nv), (25, 24));
//! let mut data = Data::new(&model);
//! let q = model.neutral();
//! let v = vec![0.1; model.nv];
//! let m = bumper_dynamics::crba(&model, &mut data, &q)?.clone();
//! let h = bumper_dynamics::nonlinear_effects(&model, &mut data, &q, &v)?;
//! assert_eq!(h.len(), 24);
//! // Mass of the whole robot on the base's translational diagonal.
//! assert!((m[(0, 0)] - model.total_mass).abs() < 1e-9);
//! // Jacobian of the left-front foot in world-aligned axes.
//! bumper_dynamics::compute_joint_jacobians(&model, &mut data, &q)?;
//! let mut j = Matrix6xX::zeros(model.nv);
//! let foot = model.frame_id("LF_FOOT").expect("a frame of the URDF");
//! bumper_dynamics::frame_jacobian(&model, &data, foot, ReferenceFrame::LocalWorldAligned, &mut j)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![forbid(unsafe_code)]
// UrdfError carries file, line, element and value for the message; it is returned only while
// loading a model, never on the per-tick path, so its size does not matter.
#![allow(clippy::result_large_err)]

pub mod coriolis;
pub mod crba;
pub mod data;
pub mod error;
pub mod jacobian;
pub mod kinematics;
pub mod model;
pub mod momentum;
pub mod rnea;
pub mod spatial;
pub mod trig;
pub mod urdf;

pub use coriolis::{coriolis_matrix, coriolis_transpose_times_v, mass_coriolis_gravity, mass_matrix_dot};
pub use crba::crba;
pub use data::{Data, Matrix6xX};
pub use error::{DynamicsError, Location, UrdfError};
pub use jacobian::{
    ReferenceFrame, compute_joint_jacobians, frame_jacobian, jacobian_at, jacobian_columns_at, point_jacobian,
};
pub use kinematics::{
    forward_kinematics, forward_kinematics_velocity, frame_placement, frame_velocity_world_aligned, integrate,
    update_frame_placements,
};
pub use model::{Frame, FrameKind, JointKind, JointModel, Model, RootJoint};
pub use momentum::momentum_terms;
pub use rnea::{gravity, nonlinear_effects, rnea};
pub use spatial::{Force, Inertia, Motion, Se3};
