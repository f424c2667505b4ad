//! Fixed-size spatial algebra (Featherstone / Pinocchio conventions).
//!
//! Every 6-vector is stored **linear part first, angular part second**, as in Pinocchio:
//! a [`Motion`] is `(v, ω)` (m/s, rad/s), a [`Force`] is `(f, n)` (N, N·m). Both are expressed in
//! some frame and taken about that frame's origin; the frame is stated wherever one is stored.
//!
//! An [`Se3`] `aMb` maps coordinates of frame `b` into frame `a`: `p_a = R p_b + t`, where `R` is
//! the orientation of `b` in `a` and `t` the position of `b`'s origin in `a` (m).

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

// --- Hand-unrolled 3 x 3 kernels. nalgebra's generic fixed-size products are not inlined into
// the recursions and cost several times more; these are the hot path of every algorithm. ---

/// `a b` for 3 x 3 matrices.
#[inline(always)]
pub fn mat3_mul(a: &Matrix3<f64>, b: &Matrix3<f64>) -> Matrix3<f64> {
    let (a, b) = (&a.data.0, &b.data.0);
    let mut o = [[0.0; 3]; 3];
    for c in 0..3 {
        for r in 0..3 {
            o[c][r] = a[0][r] * b[c][0] + a[1][r] * b[c][1] + a[2][r] * b[c][2];
        }
    }
    Matrix3::from_data(nalgebra::ArrayStorage(o))
}

/// `a bᵀ` for 3 x 3 matrices.
#[inline(always)]
pub fn mat3_mul_tr(a: &Matrix3<f64>, b: &Matrix3<f64>) -> Matrix3<f64> {
    let (a, b) = (&a.data.0, &b.data.0);
    let mut o = [[0.0; 3]; 3];
    for c in 0..3 {
        for r in 0..3 {
            o[c][r] = a[0][r] * b[0][c] + a[1][r] * b[1][c] + a[2][r] * b[2][c];
        }
    }
    Matrix3::from_data(nalgebra::ArrayStorage(o))
}

/// `a v` for a 3 x 3 matrix and a 3-vector.
#[inline(always)]
pub fn mat3_vec(a: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    let a = &a.data.0;
    Vector3::new(
        a[0][0] * v.x + a[1][0] * v.y + a[2][0] * v.z,
        a[0][1] * v.x + a[1][1] * v.y + a[2][1] * v.z,
        a[0][2] * v.x + a[1][2] * v.y + a[2][2] * v.z,
    )
}

/// `aᵀ v` for a 3 x 3 matrix and a 3-vector.
#[inline(always)]
pub fn mat3_tr_vec(a: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    let a = &a.data.0;
    Vector3::new(
        a[0][0] * v.x + a[0][1] * v.y + a[0][2] * v.z,
        a[1][0] * v.x + a[1][1] * v.y + a[1][2] * v.z,
        a[2][0] * v.x + a[2][1] * v.y + a[2][2] * v.z,
    )
}

/// `a + b`, `a - b`, `s a` for 3 x 3 matrices, element-wise.
#[inline(always)]
pub fn mat3_axpby(alpha: f64, a: &Matrix3<f64>, beta: f64, b: &Matrix3<f64>) -> Matrix3<f64> {
    let (a, b) = (&a.data.0, &b.data.0);
    let mut o = [[0.0; 3]; 3];
    for c in 0..3 {
        for r in 0..3 {
            o[c][r] = alpha * a[c][r] + beta * b[c][r];
        }
    }
    Matrix3::from_data(nalgebra::ArrayStorage(o))
}

/// Outer product `a bᵀ`.
#[inline(always)]
pub fn outer(a: &Vector3<f64>, b: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(a.x * b.x, a.x * b.y, a.x * b.z, a.y * b.x, a.y * b.y, a.y * b.z, a.z * b.x, a.z * b.y, a.z * b.z)
}

/// The 3 x 3 cross-product matrix `[a]x`, with `[a]x b = a × b`.
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Rotation matrix of a quaternion given as `(x, y, z, w)`; the quaternion must be unit.
#[inline]
pub fn rotation_from_xyzw(x: f64, y: f64, z: f64, w: f64) -> Matrix3<f64> {
    let (xx, yy, zz) = (x * x, y * y, z * z);
    let (xy, xz, yz) = (x * y, x * z, y * z);
    let (wx, wy, wz) = (w * x, w * y, w * z);
    Matrix3::new(
        1.0 - 2.0 * (yy + zz),
        2.0 * (xy - wz),
        2.0 * (xz + wy),
        2.0 * (xy + wz),
        1.0 - 2.0 * (xx + zz),
        2.0 * (yz - wx),
        2.0 * (xz - wy),
        2.0 * (yz + wx),
        1.0 - 2.0 * (xx + yy),
    )
}

/// Rotation matrix of the URDF roll-pitch-yaw angles: `R = Rz(yaw) Ry(pitch) Rx(roll)` (rad).
pub fn rotation_from_rpy(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sy, cy) = yaw.sin_cos();
    Matrix3::new(
        cy * cp,
        cy * sp * sr - sy * cr,
        cy * sp * cr + sy * sr,
        sy * cp,
        sy * sp * sr + cy * cr,
        sy * sp * cr - cy * sr,
        -sp,
        cp * sr,
        cp * cr,
    )
}

/// Rotation by `angle` (rad) about the unit `axis` (Rodrigues' formula,
/// `R = cos θ 1 + sin θ [a]x + (1 - cos θ) a aᵀ`).
#[inline]
pub fn rotation_about_axis(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    let (x, y, z) = (axis.x, axis.y, axis.z);
    Matrix3::new(
        c + t * x * x,
        t * x * y - s * z,
        t * x * z + s * y,
        t * x * y + s * z,
        c + t * y * y,
        t * y * z - s * x,
        t * x * z - s * y,
        t * y * z + s * x,
        c + t * z * z,
    )
}

/// A rigid transform `aMb` (see the module docs for the convention).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Se3 {
    /// Orientation of frame `b` in frame `a` (3 x 3, orthonormal).
    pub rot: Matrix3<f64>,
    /// Position of the origin of `b` in `a` (m).
    pub trans: Vector3<f64>,
}

impl Default for Se3 {
    fn default() -> Self {
        Self::identity()
    }
}

impl Se3 {
    /// The identity transform.
    pub fn identity() -> Self {
        Self { rot: Matrix3::identity(), trans: Vector3::zeros() }
    }

    /// A transform from its rotation and translation.
    pub fn new(rot: Matrix3<f64>, trans: Vector3<f64>) -> Self {
        Self { rot, trans }
    }

    /// Composition `aMc = aMb * bMc`.
    #[inline]
    pub fn mul(&self, other: &Se3) -> Se3 {
        Se3 { rot: mat3_mul(&self.rot, &other.rot), trans: mat3_vec(&self.rot, &other.trans) + self.trans }
    }

    /// The inverse `bMa`.
    #[inline]
    pub fn inverse(&self) -> Se3 {
        let rt = self.rot.transpose();
        Se3 { rot: rt, trans: -mat3_vec(&rt, &self.trans) }
    }

    /// Maps a point given in `b` into `a`.
    #[inline]
    pub fn act_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        mat3_vec(&self.rot, p) + self.trans
    }

    /// Motion given in `b` (about `b`'s origin) expressed in `a` (about `a`'s origin).
    #[inline]
    pub fn act_motion(&self, m: &Motion) -> Motion {
        let w = mat3_vec(&self.rot, &m.ang);
        Motion { lin: mat3_vec(&self.rot, &m.lin) + self.trans.cross(&w), ang: w }
    }

    /// Motion given in `a` expressed in `b` (inverse action).
    #[inline]
    pub fn act_inv_motion(&self, m: &Motion) -> Motion {
        Motion { lin: mat3_tr_vec(&self.rot, &(m.lin - self.trans.cross(&m.ang))), ang: mat3_tr_vec(&self.rot, &m.ang) }
    }

    /// Force given in `b` (about `b`'s origin) expressed in `a` (about `a`'s origin).
    #[inline]
    pub fn act_force(&self, f: &Force) -> Force {
        let lin = mat3_vec(&self.rot, &f.lin);
        Force { lin, ang: mat3_vec(&self.rot, &f.ang) + self.trans.cross(&lin) }
    }

    /// Force given in `a` expressed in `b` (inverse action).
    #[inline]
    pub fn act_inv_force(&self, f: &Force) -> Force {
        Force { lin: mat3_tr_vec(&self.rot, &f.lin), ang: mat3_tr_vec(&self.rot, &(f.ang - self.trans.cross(&f.lin))) }
    }

    /// Spatial inertia given in `b` expressed in `a`.
    #[inline]
    pub fn act_inertia(&self, y: &Inertia) -> Inertia {
        Inertia {
            mass: y.mass,
            com: self.act_point(&y.com),
            rot_inertia: mat3_mul_tr(&mat3_mul(&self.rot, &y.rot_inertia), &self.rot),
        }
    }
}

/// A spatial motion vector (twist): `lin` (m/s) of the point at the frame origin, `ang` (rad/s).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    /// Linear part (m/s, or m/s² for accelerations).
    pub lin: Vector3<f64>,
    /// Angular part (rad/s, or rad/s²).
    pub ang: Vector3<f64>,
}

impl Motion {
    /// The zero motion.
    #[inline]
    pub fn zero() -> Self {
        Self { lin: Vector3::zeros(), ang: Vector3::zeros() }
    }

    /// From linear and angular parts.
    #[inline]
    pub fn new(lin: Vector3<f64>, ang: Vector3<f64>) -> Self {
        Self { lin, ang }
    }

    /// As a 6-vector `[lin; ang]`.
    #[inline]
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(self.lin.x, self.lin.y, self.lin.z, self.ang.x, self.ang.y, self.ang.z)
    }

    /// From a 6-vector `[lin; ang]`.
    #[inline]
    pub fn from_vector(v: &Vector6<f64>) -> Self {
        Self { lin: Vector3::new(v[0], v[1], v[2]), ang: Vector3::new(v[3], v[4], v[5]) }
    }

    /// Motion cross product `self × m` (Featherstone's `crm(self) m`).
    #[inline]
    pub fn cross(&self, m: &Motion) -> Motion {
        Motion { lin: self.ang.cross(&m.lin) + self.lin.cross(&m.ang), ang: self.ang.cross(&m.ang) }
    }

    /// Dual cross product `self ×* f` (Featherstone's `crf(self) f`).
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force { lin: self.ang.cross(&f.lin), ang: self.ang.cross(&f.ang) + self.lin.cross(&f.lin) }
    }

    /// Power pairing `self · f` (W, or the generalised-force entry for a joint axis).
    #[inline]
    pub fn dot(&self, f: &Force) -> f64 {
        self.lin.dot(&f.lin) + self.ang.dot(&f.ang)
    }

    /// `self * s` for a scalar `s`.
    #[inline]
    pub fn scale(&self, s: f64) -> Motion {
        Motion { lin: self.lin * s, ang: self.ang * s }
    }

    /// `self + other`.
    #[inline]
    pub fn add(&self, other: &Motion) -> Motion {
        Motion { lin: self.lin + other.lin, ang: self.ang + other.ang }
    }
}

/// A spatial force vector (wrench): `lin` force (N), `ang` moment about the frame origin (N·m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force {
    /// Force (N).
    pub lin: Vector3<f64>,
    /// Moment about the frame origin (N·m).
    pub ang: Vector3<f64>,
}

impl Force {
    /// The zero force.
    #[inline]
    pub fn zero() -> Self {
        Self { lin: Vector3::zeros(), ang: Vector3::zeros() }
    }

    /// `self + other`.
    #[inline]
    pub fn add(&self, other: &Force) -> Force {
        Force { lin: self.lin + other.lin, ang: self.ang + other.ang }
    }

    /// Pairing with a motion, `m · self`.
    #[inline]
    pub fn dot_motion(&self, m: &Motion) -> f64 {
        m.dot(self)
    }

    /// As a 6-vector `[f; n]`.
    #[inline]
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(self.lin.x, self.lin.y, self.lin.z, self.ang.x, self.ang.y, self.ang.z)
    }
}

/// A rigid-body spatial inertia: mass (kg), centre of mass (m, in the frame it is expressed in)
/// and rotational inertia about the centre of mass (kg·m², same frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    /// Mass (kg), >= 0.
    pub mass: f64,
    /// Centre of mass (m).
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass (kg·m²), symmetric.
    pub rot_inertia: Matrix3<f64>,
}

impl Default for Inertia {
    fn default() -> Self {
        Self::zero()
    }
}

impl Inertia {
    /// The inertia of nothing (a massless link).
    pub fn zero() -> Self {
        Self { mass: 0.0, com: Vector3::zeros(), rot_inertia: Matrix3::zeros() }
    }

    /// Momentum `I v` of a body moving with twist `v` (both in the same frame).
    #[inline]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        let lin = (v.lin - self.com.cross(&v.ang)) * self.mass;
        Force { lin, ang: mat3_vec(&self.rot_inertia, &v.ang) + self.com.cross(&lin) }
    }

    /// Sum of two inertias expressed in the same frame (parallel-axis theorem).
    pub fn add(&self, other: &Inertia) -> Inertia {
        let m = self.mass + other.mass;
        if m <= 0.0 {
            return Inertia { mass: 0.0, com: Vector3::zeros(), rot_inertia: self.rot_inertia + other.rot_inertia };
        }
        let com = (self.com * self.mass + other.com * other.mass) / m;
        let d = self.com - other.com;
        let sd = skew(&d);
        Inertia {
            mass: m,
            com,
            rot_inertia: self.rot_inertia + other.rot_inertia - sd * sd * (self.mass * other.mass / m),
        }
    }

    /// The 6 x 6 matrix of this inertia (linear rows/columns first).
    pub fn matrix(&self) -> Matrix6<f64> {
        let c = skew(&self.com);
        let m = self.mass;
        let mut out = Matrix6::zeros();
        out.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Matrix3::identity() * m));
        out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-c * m));
        out.fixed_view_mut::<3, 3>(3, 0).copy_from(&(c * m));
        out.fixed_view_mut::<3, 3>(3, 3).copy_from(&(self.rot_inertia - c * c * m));
        out
    }
}

/// A spatial inertia stored about the origin of the frame it is expressed in: mass `m` (kg), first
/// moment `h = m c` (kg·m) and rotational inertia about the origin `I_o = I_c - m [c]x²` (kg·m²).
/// Sums of such inertias (composite bodies) are plain sums of the three parts, which makes it the
/// representation of the world-frame recursions (CRBA, Coriolis).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InertiaAtOrigin {
    /// Mass (kg).
    pub mass: f64,
    /// First moment of mass `m c` (kg·m).
    pub h: Vector3<f64>,
    /// Rotational inertia about the frame origin (kg·m²).
    pub io: Matrix3<f64>,
}

impl InertiaAtOrigin {
    /// The inertia `y` (given in frame `b`) expressed in frame `a` through `a_m_b`, about `a`'s origin.
    #[inline]
    pub fn from_transformed(a_m_b: &Se3, y: &Inertia) -> Self {
        let c = a_m_b.act_point(&y.com);
        let ic = mat3_mul_tr(&mat3_mul(&a_m_b.rot, &y.rot_inertia), &a_m_b.rot);
        // I_o = I_c - m [c]x² = I_c + m (|c|² I - c cᵀ).
        let mut io = mat3_axpby(1.0, &ic, -y.mass, &outer(&c, &c));
        let cc = c.norm_squared() * y.mass;
        io[(0, 0)] += cc;
        io[(1, 1)] += cc;
        io[(2, 2)] += cc;
        Self { mass: y.mass, h: c * y.mass, io }
    }

    /// Momentum `I v` (force units) of a body moving with twist `v`.
    #[inline]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        Force { lin: v.lin * self.mass - self.h.cross(&v.ang), ang: mat3_vec(&self.io, &v.ang) + self.h.cross(&v.lin) }
    }

    /// `self += other` (both in the same frame).
    #[inline]
    pub fn add_assign(&mut self, other: &Self) {
        self.mass += other.mass;
        self.h += other.h;
        self.io = mat3_axpby(1.0, &self.io, 1.0, &other.io);
    }
}

/// Matrix of `x -> v × x` (motion cross product), 6 x 6.
#[inline]
pub fn motion_cross_matrix(v: &Motion) -> Matrix6<f64> {
    let w = skew(&v.ang);
    let l = skew(&v.lin);
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&w);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&l);
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&w);
    out
}

/// Matrix of `x -> x ×* h` for a fixed force `h` (Pinocchio's `addForceCrossMatrix`), 6 x 6,
/// skew-symmetric: `[[0, -[f]x], [-[f]x, -[n]x]]`.
#[inline]
pub fn force_cross_matrix(h: &Force) -> Matrix6<f64> {
    let f = skew(&h.lin);
    let n = skew(&h.ang);
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-f));
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-f));
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-n));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Vector6<f64>, b: &Vector6<f64>) -> bool {
        (a - b).norm() < 1e-12 * (1.0 + b.norm())
    }

    fn sample() -> (Se3, Motion, Force, Inertia) {
        let m = Se3::new(rotation_from_rpy(0.3, -0.7, 1.1), Vector3::new(0.2, -0.4, 0.9));
        let v = Motion::new(Vector3::new(1.0, -2.0, 0.5), Vector3::new(-0.3, 0.8, 1.7));
        let f = Force { lin: Vector3::new(3.0, 1.0, -2.0), ang: Vector3::new(0.4, -0.1, 0.6) };
        let y = Inertia {
            mass: 2.5,
            com: Vector3::new(0.1, -0.05, 0.2),
            rot_inertia: Matrix3::new(0.3, 0.01, -0.02, 0.01, 0.2, 0.03, -0.02, 0.03, 0.25),
        };
        (m, v, f, y)
    }

    #[test]
    fn actions_match_plucker_matrices() {
        let (m, v, f, y) = sample();
        // Plücker transform of motions: X = [[R, [t]x R], [0, R]].
        let mut x = Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&m.rot);
        x.fixed_view_mut::<3, 3>(0, 3).copy_from(&(skew(&m.trans) * m.rot));
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&m.rot);
        assert!(close(&m.act_motion(&v).to_vector(), &(x * v.to_vector())));
        // Forces transform with X^{-T}.
        let xf = x.try_inverse().expect("invertible").transpose();
        assert!(close(&m.act_force(&f).to_vector(), &(xf * f.to_vector())));
        assert!(close(&m.act_inv_motion(&m.act_motion(&v)).to_vector(), &v.to_vector()));
        assert!(close(&m.act_inv_force(&m.act_force(&f)).to_vector(), &f.to_vector()));
        // Inertia transforms as X^{-T} I X^{-1}.
        let xi = x.try_inverse().expect("invertible");
        let moved = xf * y.matrix() * xi;
        assert!((m.act_inertia(&y).matrix() - moved).norm() < 1e-12);
        // Power is invariant.
        assert!((m.act_motion(&v).dot(&m.act_force(&f)) - v.dot(&f)).abs() < 1e-12);
    }

    #[test]
    fn cross_products_match_matrices() {
        let (_, v, f, y) = sample();
        let u = Motion::new(Vector3::new(0.2, 0.1, -0.4), Vector3::new(1.0, 0.0, 0.3));
        assert!(close(&v.cross(&u).to_vector(), &(motion_cross_matrix(&v) * u.to_vector())));
        let crf = -motion_cross_matrix(&v).transpose();
        assert!(close(&v.cross_force(&f).to_vector(), &(crf * f.to_vector())));
        assert!(close(&u.cross_force(&f).to_vector(), &(force_cross_matrix(&f) * u.to_vector())));
        assert!(close(&y.mul_motion(&v).to_vector(), &(y.matrix() * v.to_vector())));
    }

    #[test]
    fn inertia_addition_is_matrix_addition() {
        let (m, _, _, y) = sample();
        let y2 = m.act_inertia(&y);
        assert!((y.add(&y2).matrix() - (y.matrix() + y2.matrix())).norm() < 1e-12);
    }

    #[test]
    fn rpy_is_z_y_x() {
        let r = rotation_from_rpy(0.3, -0.7, 1.1);
        let z = Vector3::z();
        let y = Vector3::y();
        let x = Vector3::x();
        let expect = rotation_about_axis(&z, 1.1) * rotation_about_axis(&y, -0.7) * rotation_about_axis(&x, 0.3);
        assert!((r - expect).norm() < 1e-14);
    }
}
