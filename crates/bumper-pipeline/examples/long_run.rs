//! Long run: a standing robot with sensor noise for N ticks (default 10⁷, ~7 hours at 400 Hz)
//! through the whole pipeline; reports drift of the observer output, the Kalman covariance and
//! the sliding-DFT filter, and every (false) collision.
//! `cargo run --release -p bumper-pipeline --example long_run -- [TICKS] [mbo|mbko]`

use bumper_dynamics::{Data, Model, RootJoint, gravity};
use bumper_pipeline::defaults;
use bumper_pipeline::detect::{SpectralConfig, SpectralFilter};
use bumper_pipeline::estimate::{Estimator, EstimatorConfig};
use bumper_pipeline::pipeline::{Mode, Pipeline, PipelineConfig, TickInput};

/// xorshift64* uniform in [0, 1), and a Box–Muller normal.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let ticks: u64 = args.get(1).map_or(Ok(10_000_000), |s| s.parse())?;
    let kind = args.get(2).map_or("mbo", String::as_str);
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    let model = Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Floating)?;
    let ts = 0.0025;
    let mut cfg = PipelineConfig::anymal_kinova(&model, ts)?;
    if kind == "mbko" {
        cfg.estimator = EstimatorConfig::Mbko(defaults::mbko(&defaults::anymal_roles(&model)?, ts));
    }
    let mut pipe = Pipeline::new(&cfg, &model)?;
    let mut spectral = SpectralFilter::<3>::new(&SpectralConfig::thesis(ts))?;
    // The standing pose (the thesis's stand) and the torques that hold it.
    let mut q0 = model.neutral();
    q0[2] = 0.6;
    for (name, x) in [
        ("LF_HFE", 0.7),
        ("LF_KFE", -1.0),
        ("RF_HFE", 0.7),
        ("RF_KFE", -1.0),
        ("LH_HFE", -0.7),
        ("LH_KFE", 1.0),
        ("RH_HFE", -0.7),
        ("RH_KFE", 1.0),
    ] {
        q0[model.joints[model.joint_id(name).ok_or("joint")?].idx_q] = x;
    }
    // The torques that hold it: τ = g - J_cᵀ λ with foot forces λ carrying the weight (minimum
    // norm solution of the base rows g_base = J_c,baseᵀ λ).
    let mut data = Data::new(&model);
    let g = gravity(&model, &mut data, &q0)?.clone();
    bumper_dynamics::compute_joint_jacobians(&model, &mut data, &q0)?;
    let mut jc = nalgebra::DMatrix::<f64>::zeros(12, model.nv);
    let mut jf = bumper_dynamics::Matrix6xX::zeros(model.nv);
    for (k, foot) in defaults::ANYMAL_FEET.iter().enumerate() {
        let f = model.frame_id(foot).ok_or("foot")?;
        bumper_dynamics::frame_jacobian(&model, &data, f, bumper_dynamics::ReferenceFrame::LocalWorldAligned, &mut jf)?;
        for r in 0..3 {
            for c in 0..model.nv {
                jc[(3 * k + r, c)] = jf[(r, c)];
            }
        }
    }
    let jb = jc.columns(0, 6).transpose(); // 6 x 12
    let lambda = jb.clone().pseudo_inverse(1e-12)? * g.rows(0, 6);
    let g0 = &g - jc.transpose() * lambda;
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let (mut q, mut v, mut tau) = (q0.clone(), vec![0.0; model.nv], vec![0.0; model.nv]);
    let contact = [true; 4];
    let mut first_window = 0.0_f64;
    let mut last_window = 0.0_f64;
    let mut events = Vec::new();
    let window = 400_000u64.min(ticks / 4);
    let (mut cov0, mut cov1) = (0.0, 0.0);
    let mut spec_max = 0.0_f64;
    let clock = std::time::Instant::now();
    for k in 0..ticks {
        for (i, x) in q.iter_mut().enumerate().skip(7) {
            *x = q0[i] + 1e-4 * rng.normal();
        }
        for x in v.iter_mut() {
            *x = 5e-3 * rng.normal();
        }
        for (i, x) in tau.iter_mut().enumerate() {
            *x = if i < 6 { 0.0 } else { g0[i] + 0.1 * rng.normal() };
        }
        let t = k as f64 * ts;
        let out = pipe.step(&TickInput {
            t,
            q: &q,
            v: &v,
            tau: &tau,
            vdes: &[],
            contact: &contact,
            mode: Some(Mode::Stance),
            ft: None,
            gap: false,
        });
        let f = out[0].force;
        let mag = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        if k >= 4000 && k < 4000 + window {
            first_window = first_window.max(mag);
        }
        if k >= ticks - window {
            last_window = last_window.max(mag);
        }
        let s = spectral.step(&f);
        spec_max = spec_max.max(s[0].abs());
        if let Some(e) = pipe.take_event() {
            events.push(e);
        }
        if k == 1000 || k == ticks - 1 {
            if let Estimator::Mbko(m) = pipe.estimator() {
                let (p11, _, p22) = m.covariance();
                let tr = p11.trace() + p22.trace();
                if k == 1000 { cov0 = tr } else { cov1 = tr }
            }
        }
        if k % 1_000_000 == 0 && k > 0 {
            eprintln!("{k} ticks ({:.0} s)", clock.elapsed().as_secs_f64());
        }
    }
    let st = pipe.stats();
    println!(
        "{ticks} ticks ({:.1} h at 400 Hz) with the {kind} in {:.0} s",
        ticks as f64 * ts / 3600.0,
        clock.elapsed().as_secs_f64()
    );
    println!(
        "largest |F_ext| (arm hypothesis): first {window} ticks {first_window:.3} N, last {window} ticks {last_window:.3} N"
    );
    println!("largest |DFT filter output| over the run: {spec_max:.3} N");
    if kind == "mbko" {
        println!("Kalman covariance trace: {cov0:.6e} after 1000 ticks, {cov1:.6e} at the end");
    }
    println!("collisions detected (all false): {}; counters: {:?}", events.len(), st);
    Ok(())
}
