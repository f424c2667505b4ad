//! The preallocated workspace of the algorithms ([`Data`]).
//!
//! Fields are grouped by the algorithm that fills them; each states its shape, unit and frame.
//! Indices `i` run over joints (0 = universe), `k` over velocity entries (dim nv).

use crate::model::Model;
use crate::spatial::{Force, InertiaAtOrigin, Motion, Se3};
use nalgebra::{DMatrix, DVector, Dyn, Matrix3, OMatrix, U6, Vector3};

/// A 6 x nv matrix (spatial Jacobians), linear rows first.
pub type Matrix6xX = OMatrix<f64, U6, Dyn>;

/// Workspace for one [`Model`]. Allocate once with [`Data::new`]; no algorithm allocates after.
#[derive(Clone, Debug)]
pub struct Data {
    pub(crate) nq: usize,
    pub(crate) nv: usize,
    // --- kinematics (forward_kinematics, every dynamics algorithm) ---
    /// Placement of joint `i` in its parent joint's frame at the current q (njoints).
    pub li_mi: Vec<Se3>,
    /// Placement of joint `i` in the world (njoints).
    pub o_mi: Vec<Se3>,
    /// Placement of frame `f` in the world, filled by [`crate::update_frame_placements`] (nframes).
    pub o_mf: Vec<Se3>,
    /// Twist of body `i` in its joint frame (m/s, rad/s) (njoints).
    pub v: Vec<Motion>,
    // --- RNEA ---
    /// Spatial acceleration of body `i` in its joint frame, gravity included as a base
    /// acceleration of `-g` (njoints).
    pub a: Vec<Motion>,
    /// Net spatial force transmitted by joint `i`, in its frame (N, N·m) (njoints).
    pub f: Vec<Force>,
    /// Joint torques of [`crate::rnea()`] (N·m or N) (nv).
    pub tau: DVector<f64>,
    /// Nonlinear effects `h = C(q,v) v + g(q)` of [`crate::nonlinear_effects`] (nv).
    pub nle: DVector<f64>,
    /// Generalised gravity `g(q)` of [`crate::gravity`] (nv).
    pub g: DVector<f64>,
    // --- CRBA and Coriolis (world frame, about the world origin) ---
    /// Composite inertia of the subtree of joint `i` in world axes about the world origin (njoints).
    pub o_ycrb: Vec<InertiaAtOrigin>,
    /// Joint-space inertia matrix `M(q)` (kg·m², full symmetric) (nv x nv).
    pub m: DMatrix<f64>,
    /// Motion subspace of each velocity entry in world axes about the world origin: the columns of
    /// the joint Jacobian (nv).
    pub s_world: Vec<Motion>,
    /// Time derivative of [`Data::s_world`], `v_i × S_k` (nv), filled by [`crate::coriolis_matrix`].
    pub ds_world: Vec<Motion>,
    /// Scratch forces per velocity entry (nv): `Ic S_k` (CRBA), `Ic dS_k + Bc S_k` (Coriolis).
    pub f_cols: Vec<Force>,
    /// Joint Jacobian `[S_1 .. S_nv]` as a 6 x nv matrix, filled by [`crate::compute_joint_jacobians`].
    pub j: Matrix6xX,
    /// Twist of body `i` in world axes about the world origin (njoints).
    pub ov: Vec<Motion>,
    /// Composite Coriolis operator of subtree `i`: `B = [[0, -[b_f]x], [0, b_ang]]`, its force part
    /// `b_f` (N) (njoints).
    pub b_f: Vec<Vector3<f64>>,
    /// Angular block `b_ang` (3 x 3) of the composite Coriolis operator (njoints).
    pub b_ang: Vec<Matrix3<f64>>,
    /// Coriolis matrix `C(q,v)` with `dM/dt = C + C^T` (Christoffel-consistent) (nv x nv).
    pub c: DMatrix<f64>,
    /// `C(q,v)^T v` (nv), as used by the momentum observer's `n = g - C^T v`.
    pub ctv: DVector<f64>,
    /// `dM/dt (q, v) = C + C^T` (nv x nv).
    pub mdot: DMatrix<f64>,
    // --- momentum_terms (world frame, about the world origin) ---
    /// Generalised momentum `p = M(q) v` (N·m·s or N·s) (nv).
    pub momentum: DVector<f64>,
    /// Composite spatial momentum of the subtree of joint `i` (N·s, N·m·s) (njoints).
    pub o_hc: Vec<Force>,
    /// Mass of the subtree of joint `i` (kg) (njoints).
    pub mass_c: Vec<f64>,
    /// First moment of mass `Σ m c` of the subtree of joint `i`, world frame (kg·m) (njoints).
    pub first_moment_c: Vec<Vector3<f64>>,
    /// `sin q_k` and `cos q_k` of every configuration entry (nq) of the last algorithm's forward
    /// pass, computed at once before it (a revolute joint reads its own; the others are unused).
    pub sin_q: Vec<f64>,
    /// See [`Data::sin_q`].
    pub cos_q: Vec<f64>,
}

impl Data {
    /// Allocates every buffer for `model`.
    pub fn new(model: &Model) -> Data {
        let nj = model.njoints();
        let nv = model.nv;
        Data {
            nq: model.nq,
            nv,
            li_mi: vec![Se3::identity(); nj],
            o_mi: vec![Se3::identity(); nj],
            o_mf: vec![Se3::identity(); model.frames.len()],
            v: vec![Motion::zero(); nj],
            a: vec![Motion::zero(); nj],
            f: vec![Force::zero(); nj],
            tau: DVector::zeros(nv),
            nle: DVector::zeros(nv),
            g: DVector::zeros(nv),
            o_ycrb: vec![InertiaAtOrigin::default(); nj],
            m: DMatrix::zeros(nv, nv),
            s_world: vec![Motion::zero(); nv],
            ds_world: vec![Motion::zero(); nv],
            f_cols: vec![Force::zero(); nv],
            j: Matrix6xX::zeros(nv),
            ov: vec![Motion::zero(); nj],
            b_f: vec![Vector3::zeros(); nj],
            b_ang: vec![Matrix3::zeros(); nj],
            c: DMatrix::zeros(nv, nv),
            ctv: DVector::zeros(nv),
            mdot: DMatrix::zeros(nv, nv),
            momentum: DVector::zeros(nv),
            o_hc: vec![Force::zero(); nj],
            mass_c: vec![0.0; nj],
            first_moment_c: vec![Vector3::zeros(); nj],
            sin_q: vec![0.0; model.nq],
            cos_q: vec![1.0; model.nq],
        }
    }
}
