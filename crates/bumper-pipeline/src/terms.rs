//! Per-tick dynamics terms shared by all torque estimators, and DoF roles for mapping gains.
//!
//! The observers of Paper 1 Sec. III need, at every tick k: the generalised momentum
//! `p = M(q) v` (Eq. (4)), the nonlinear terms `n = g - Cᵀ v` (Eq. (B-4)), the mass matrix itself
//! (MBKO's `R = M Q_q̇ Mᵀ`, Eq. (D-5)) and, for direct estimation, `h = C v + g`. [`Terms::update`]
//! computes them once per tick from the dynamics crate; every estimator reads them.
//!
//! What is computed depends on [`TermsNeed`]: the momentum observers (and the static direct
//! estimate) read only `p`, `n`, `g` and `v`, which [`bumper_dynamics::momentum_terms`] gives in
//! O(n) without forming `M` or `C` (about 3x cheaper on the 24-DoF robot); the MBKO and the
//! direct estimate need `M` (and `h`), from [`bumper_dynamics::mass_coriolis_gravity`].

use bumper_dynamics::{Data, DynamicsError, Model, mass_coriolis_gravity, momentum_terms};
use nalgebra::{DMatrix, DVector, DVectorView};

/// Which dynamics terms a [`Terms`] computes per tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TermsNeed {
    /// `p`, `n`, `g`, `v` (and the Jacobian columns) in O(n); `m` and `h` stay zero.
    Momentum,
    /// Everything, `M(q)` and `h` included.
    Full,
}

/// The dynamics terms of one tick (all dims nv; frames and units of bumper-dynamics).
#[derive(Clone, Debug)]
pub struct Terms {
    /// Mass matrix `M(q)` (nv x nv); zero with [`TermsNeed::Momentum`].
    pub m: DMatrix<f64>,
    /// Generalised momentum `p = M v`.
    pub p: DVector<f64>,
    /// `n = g - Cᵀ v` (Eq. (B-4)).
    pub n: DVector<f64>,
    /// `h = C v + g` (nonlinear effects, for direct estimation Eq. (B-1)); zero with
    /// [`TermsNeed::Momentum`].
    pub h: DVector<f64>,
    /// `g(q)`.
    pub g: DVector<f64>,
    /// Joint velocity `v` of this tick.
    pub v: DVector<f64>,
    need: TermsNeed,
    data: Data,
}

impl Terms {
    /// Buffers for `model`, computing every term ([`TermsNeed::Full`]).
    pub fn new(model: &Model) -> Terms {
        Terms::with_need(model, TermsNeed::Full)
    }

    /// Buffers for `model`, computing what `need` says (see [`crate::TorqueEstimator::terms_need`]).
    pub fn with_need(model: &Model, need: TermsNeed) -> Terms {
        let nv = model.nv;
        Terms {
            need,
            m: DMatrix::zeros(nv, nv),
            p: DVector::zeros(nv),
            n: DVector::zeros(nv),
            h: DVector::zeros(nv),
            g: DVector::zeros(nv),
            v: DVector::zeros(nv),
            data: Data::new(model),
        }
    }

    /// Computes the terms at `(q, v)` (dims nq, nv); allocation-free.
    pub fn update(&mut self, model: &Model, q: &[f64], v: &[f64]) -> Result<(), DynamicsError> {
        if self.need == TermsNeed::Momentum {
            momentum_terms(model, &mut self.data, q, v)?;
            self.v.copy_from_slice(v);
            self.p.copy_from(&self.data.momentum);
            self.g.copy_from(&self.data.g);
            // n = g - Cᵀ v (Eq. (B-4)).
            for ((n, g), c) in self.n.iter_mut().zip(self.data.g.iter()).zip(self.data.ctv.iter()) {
                *n = g - c;
            }
            return Ok(());
        }
        // M, C and g in one pass over the tree (one forward kinematics).
        mass_coriolis_gravity(model, &mut self.data, q, v)?;
        self.m.copy_from(&self.data.m);
        let vv = DVectorView::from_slice(v, v.len());
        self.v.copy_from(&vv);
        self.m.mul_to(&vv, &mut self.p);
        self.g.copy_from(&self.data.g);
        let c = &self.data.c;
        c.tr_mul_to(&vv, &mut self.n); // Cᵀ v
        c.mul_to(&vv, &mut self.h); // C v
        self.n.neg_mut();
        self.n += &self.g; // n = g - Cᵀ v
        self.h += &self.g; // h = C v + g
        Ok(())
    }

    /// The values of `other` (`m` with [`TermsNeed::Full`], `p`, `n`, `h`, `g`, `v`; not the
    /// workspace); allocation-free for buffers of the same model.
    pub fn copy_values_from(&mut self, other: &Terms) {
        if self.need == TermsNeed::Full {
            self.m.copy_from(&other.m);
        }
        self.p.copy_from(&other.p);
        self.n.copy_from(&other.n);
        self.h.copy_from(&other.h);
        self.g.copy_from(&other.g);
        self.v.copy_from(&other.v);
    }

    /// The values `a + s (b - a)` of the terms (as [`Terms::copy_values_from`]): a tick between
    /// two, by linear interpolation, for the observers across missing ticks.
    pub fn lerp_values(&mut self, a: &Terms, b: &Terms, s: f64) {
        use crate::linalg::lerp;
        if self.need == TermsNeed::Full {
            lerp(self.m.as_mut_slice(), a.m.as_slice(), b.m.as_slice(), s);
        }
        lerp(self.p.as_mut_slice(), a.p.as_slice(), b.p.as_slice(), s);
        lerp(self.n.as_mut_slice(), a.n.as_slice(), b.n.as_slice(), s);
        lerp(self.h.as_mut_slice(), a.h.as_slice(), b.h.as_slice(), s);
        lerp(self.g.as_mut_slice(), a.g.as_slice(), b.g.as_slice(), s);
        lerp(self.v.as_mut_slice(), a.v.as_slice(), b.v.as_slice(), s);
    }

    /// What this instance computes.
    pub fn need(&self) -> TermsNeed {
        self.need
    }

    /// The dynamics workspace (frame placements and Jacobian columns of the last update).
    pub fn data(&self) -> &Data {
        &self.data
    }

    /// Mutable access to the workspace (for frame Jacobians after an update).
    pub fn data_mut(&mut self) -> &mut Data {
        &mut self.data
    }

    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        use crate::linalg::all_finite;
        all_finite(self.p.as_slice()) && all_finite(self.n.as_slice()) && all_finite(self.h.as_slice())
    }
}

/// What a velocity entry belongs to, for per-role gains (Table D-6 lists base, legs, arm).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// One of the six free-flyer entries; the index 0..6 is (vx, vy, vz, wx, wy, wz).
    Base(usize),
    /// A joint of a leg.
    Leg,
    /// A joint of the arm.
    Arm,
    /// Any other joint.
    Other,
}

/// The role of every velocity entry of a model.
#[derive(Clone, Debug, PartialEq)]
pub struct DofRoles {
    /// One role per velocity entry (nv).
    pub roles: Vec<Role>,
}

/// Per-role values (base: six; legs, arm, other: one each) expanded to per-DoF vectors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoleValues {
    /// Free-flyer entries (vx, vy, vz, wx, wy, wz).
    pub base: [f64; 6],
    /// Leg joints.
    pub leg: f64,
    /// Arm joints.
    pub arm: f64,
    /// Other joints.
    pub other: f64,
}

impl RoleValues {
    /// One value everywhere.
    pub fn uniform(x: f64) -> Self {
        RoleValues { base: [x; 6], leg: x, arm: x, other: x }
    }

    /// Per-DoF vector for `roles`.
    pub fn expand(&self, roles: &DofRoles) -> Vec<f64> {
        roles
            .roles
            .iter()
            .map(|r| match r {
                Role::Base(i) => self.base[*i],
                Role::Leg => self.leg,
                Role::Arm => self.arm,
                Role::Other => self.other,
            })
            .collect()
    }
}

impl DofRoles {
    /// Velocity indices with role `role` (for `Role::Base(_)`: all six base entries).
    pub fn of(&self, role: Role) -> Vec<usize> {
        self.roles
            .iter()
            .enumerate()
            .filter(|(_, r)| match (role, r) {
                (Role::Base(_), Role::Base(_)) => true,
                (a, b) => a == **b,
            })
            .map(|(k, _)| k)
            .collect()
    }

    /// Roles from the model's tree: the free-flyer entries are `Base`, joints supporting one of
    /// `feet` are `Leg`, joints supporting `arm_tip` are `Arm`, the rest `Other`.
    pub fn from_tree(model: &Model, feet: &[&str], arm_tip: Option<&str>) -> Result<DofRoles, crate::ConfigError> {
        let mut roles: Vec<Role> = (0..model.nv).map(|_| Role::Other).collect();
        let mut mark = |frame: &str, role: Role| -> Result<(), crate::ConfigError> {
            let f = model.frame_id(frame).ok_or_else(|| crate::ConfigError::UnknownName {
                what: "DoF roles".into(),
                kind: "frame",
                name: frame.into(),
            })?;
            let mut j = model.frames[f].parent_joint;
            while j > 0 {
                let jm = &model.joints[j];
                if jm.nv == 1 {
                    roles[jm.idx_v] = role;
                }
                j = jm.parent;
            }
            Ok(())
        };
        for f in feet {
            mark(f, Role::Leg)?;
        }
        if let Some(a) = arm_tip {
            mark(a, Role::Arm)?;
        }
        for (k, name) in model.dof_names.iter().enumerate() {
            if let Some(i) =
                ["base.vx", "base.vy", "base.vz", "base.wx", "base.wy", "base.wz"].iter().position(|b| b == name)
            {
                roles[k] = Role::Base(i);
            }
        }
        Ok(DofRoles { roles })
    }
}
