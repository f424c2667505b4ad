//! The F/T sensor path (Appendix D-2, Eq. (D-1)..(D-4)) and `τ_ft = J_ftᵀ F_ft` (Paper 1 Eq. (3)).
//!
//! Convention (docs/log-format.md): the raw reading `(f, m)` is the wrench that the tool or load
//! beyond the sensor exerts **on the robot**, in the sensor frame, about the sensor origin, with
//! a constant offset. Per tick:
//! 1. offset removal (D-1): `f ← f - f_off`, `m ← m - m_off`;
//! 2. first-order low-pass (D-2): `f' ← f' + α (f - f')` (α = 0.4398 by default);
//! 3. rotation to the world (D-3): `ᵂf = ᵂR_L f'`, `ᵂm = ᵂR_L m'` with the model's kinematics;
//! 4. gravity compensation of the gripper (D-4): its weight `w = (0, 0, -9.81 m_grip)` pulls the
//!    robot at the gripper's COM `d` (sensor frame), so `F_ft = ᵂf - w`, `m_ft = ᵂm - (ᵂR_L d) × w`
//!    (the thesis adds `w` because its sensor reports the opposite sign).
//!
//! What remains is the wrench of anything *else* acting on the tool (a payload it holds, a
//! collision with it), which enters the observers as the known torque `τ_ft = J_ftᵀ [F_ft; m_ft]`
//! with `J_ft` the LOCAL_WORLD_ALIGNED Jacobian of the sensor frame.

use crate::error::ConfigError;
use bumper_dynamics::{Data, Matrix6xX, Model, ReferenceFrame, frame_jacobian, frame_placement};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Configuration of [`FtSensor`].
#[derive(Clone, Debug, PartialEq)]
pub struct FtConfig {
    /// URDF frame (link or joint) of the sensor; its axes are the sensor's.
    pub frame: String,
    /// Low-pass constant α of Eq. (D-2), in (0, 1].
    pub alpha: f64,
    /// Force offset (N) and moment offset (N·m), sensor frame.
    pub offset: [f64; 6],
    /// Gripper (tool) mass beyond the sensor (kg).
    pub gripper_mass: f64,
    /// Gripper COM in the sensor frame (m).
    pub gripper_com: [f64; 3],
}

impl FtConfig {
    /// The thesis's filter constant, no offset, no gripper, at `frame`.
    pub fn at(frame: &str) -> Self {
        FtConfig { frame: frame.into(), alpha: 0.4398, offset: [0.0; 6], gripper_mass: 0.0, gripper_com: [0.0; 3] }
    }
}

/// The preprocessing stage; [`FtSensor::step`] returns `τ_ft` (nv).
#[derive(Clone, Debug)]
pub struct FtSensor {
    cfg: FtConfig,
    frame: usize,
    filtered: [f64; 6],
    started: bool,
    world: [f64; 6],
    jac: Matrix6xX,
    tau: DVector<f64>,
    skipped: u64,
}

impl FtSensor {
    /// Validates `cfg` against `model`.
    pub fn new(cfg: &FtConfig, model: &Model) -> Result<Self, ConfigError> {
        let frame = model.frame_id(&cfg.frame).ok_or_else(|| ConfigError::UnknownName {
            what: "F/T sensor frame".into(),
            kind: "frame",
            name: cfg.frame.clone(),
        })?;
        if !(cfg.alpha > 0.0 && cfg.alpha <= 1.0) {
            return Err(ConfigError::OutOfRange {
                what: "F/T low-pass α".into(),
                value: cfg.alpha,
                requirement: "must lie in (0, 1]".into(),
            });
        }
        if !(cfg.gripper_mass.is_finite() && cfg.gripper_mass >= 0.0) {
            return Err(ConfigError::OutOfRange {
                what: "F/T gripper mass (kg)".into(),
                value: cfg.gripper_mass,
                requirement: "must be finite and >= 0".into(),
            });
        }
        if let Some(x) = cfg.offset.iter().chain(&cfg.gripper_com).find(|x| !x.is_finite()) {
            return Err(ConfigError::OutOfRange {
                what: "F/T offset / gripper COM".into(),
                value: *x,
                requirement: "must be finite".into(),
            });
        }
        Ok(FtSensor {
            cfg: cfg.clone(),
            frame,
            filtered: [0.0; 6],
            started: false,
            world: [0.0; 6],
            jac: Matrix6xX::zeros(model.nv),
            tau: DVector::zeros(model.nv),
            skipped: 0,
        })
    }

    /// One tick: `raw` reading (sensor frame), `data` with the placements and Jacobian columns of
    /// this tick's q (e.g. [`crate::Terms::data`] after an update). Returns `τ_ft` (nv).
    /// A non-finite reading is skipped (the last filtered value is reused) and counted.
    pub fn step(&mut self, model: &Model, data: &Data, raw: &[f64; 6]) -> &DVector<f64> {
        if raw.iter().any(|x| !x.is_finite()) {
            self.skipped += 1;
        } else {
            for (k, f) in self.filtered.iter_mut().enumerate() {
                let x = raw[k] - self.cfg.offset[k];
                *f = if self.started { *f + self.cfg.alpha * (x - *f) } else { x };
            }
            self.started = true;
        }
        let r = frame_placement(model, data, self.frame).rot;
        let f = r * Vector3::new(self.filtered[0], self.filtered[1], self.filtered[2]);
        let m = r * Vector3::new(self.filtered[3], self.filtered[4], self.filtered[5]);
        let w = Vector3::new(0.0, 0.0, -9.81 * self.cfg.gripper_mass);
        let d = r * Vector3::from(self.cfg.gripper_com);
        let fc = f - w;
        let mc = m - d.cross(&w);
        self.world = [fc.x, fc.y, fc.z, mc.x, mc.y, mc.z];
        if frame_jacobian(model, data, self.frame, ReferenceFrame::LocalWorldAligned, &mut self.jac).is_ok() {
            let wv = nalgebra::Vector6::from_column_slice(&self.world);
            self.jac.tr_mul_to(&wv, &mut self.tau);
        }
        &self.tau
    }

    /// The compensated wrench `[F_ft; m_ft]` of the last tick (world axes, sensor origin).
    pub fn wrench_world(&self) -> [f64; 6] {
        self.world
    }

    /// Readings skipped as non-finite.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }
}

/// Result of [`calibrate`].
#[derive(Clone, Debug, PartialEq)]
pub struct FtCalibration {
    /// Force and moment offsets (sensor frame).
    pub offset: [f64; 6],
    /// Gripper mass (kg).
    pub mass: f64,
    /// Gripper COM in the sensor frame (m).
    pub com: [f64; 3],
    /// RMS residual of the fit (N and N·m mixed).
    pub rms_residual: f64,
}

/// Calibrates offsets, gripper mass and COM from static poses (Appendix D-2): each sample is a
/// raw reading (sensor frame, robot at rest, nothing touching the tool) and the sensor's
/// orientation in the world `ᵂR_L`. Least squares on the linear model
/// `f = f_off + m R_Lᵀ g`, `m = m_off + (m d) × ... ` i.e. `m_meas = m_off - (R_Lᵀ g) × (m d)`,
/// with `g = (0, 0, -9.81)`. Needs at least three orientations that are not all about one axis.
pub fn calibrate(samples: &[([f64; 6], Matrix3<f64>)]) -> Result<FtCalibration, ConfigError> {
    let n = samples.len();
    if n < 3 {
        return Err(ConfigError::OutOfRange {
            what: "F/T calibration: number of static poses".into(),
            value: n as f64,
            requirement: "needs at least 3".into(),
        });
    }
    let g = Vector3::new(0.0, 0.0, -9.81);
    // Forces: [I3, R^T g] [f_off; m] = f.
    let mut a = DMatrix::zeros(3 * n, 4);
    let mut b = DVector::zeros(3 * n);
    // Moments: [I3, -[R^T g]x] [m_off; c] = m, c = m d.
    let mut am = DMatrix::zeros(3 * n, 6);
    let mut bm = DVector::zeros(3 * n);
    for (i, (raw, r)) in samples.iter().enumerate() {
        let gl = r.transpose() * g;
        let sk = bumper_dynamics::spatial::skew(&gl);
        for k in 0..3 {
            a[(3 * i + k, k)] = 1.0;
            a[(3 * i + k, 3)] = gl[k];
            b[3 * i + k] = raw[k];
            am[(3 * i + k, k)] = 1.0;
            for c in 0..3 {
                am[(3 * i + k, 3 + c)] = -sk[(k, c)];
            }
            bm[3 * i + k] = raw[3 + k];
        }
    }
    let solve = |a: DMatrix<f64>, b: &DVector<f64>| -> Result<DVector<f64>, ConfigError> {
        let svd = a.clone().svd(true, true);
        let smin = svd.singular_values.min();
        let smax = svd.singular_values.max();
        if smin < 1e-6 * smax {
            return Err(ConfigError::OutOfRange {
                what: "F/T calibration: pose set conditioning (σ_min/σ_max)".into(),
                value: smin / smax,
                requirement: "the static poses must span several orientations of the gravity vector".into(),
            });
        }
        svd.solve(b, 1e-12).map_err(|e| ConfigError::Covariance { what: "F/T calibration".into(), problem: e.into() })
    };
    let xf = solve(a.clone(), &b)?;
    let xm = solve(am.clone(), &bm)?;
    let mass = xf[3];
    let c = Vector3::new(xm[3], xm[4], xm[5]);
    let com = if mass.abs() > 1e-9 { c / mass } else { Vector3::zeros() };
    let res = (&a * &xf - &b).norm_squared() + (&am * &xm - &bm).norm_squared();
    Ok(FtCalibration {
        offset: [xf[0], xf[1], xf[2], xm[0], xm[1], xm[2]],
        mass,
        com: [com.x, com.y, com.z],
        rms_residual: (res / (6 * n) as f64).sqrt(),
    })
}
