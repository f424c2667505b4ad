//! Step-1 benchmarks on the 24-DoF anymal-kinova, dynamics terms computed outside the timed
//! loop (they are timed separately as `terms_update`): `cargo bench -p bumper-pipeline`.
//! `BUMPER_BENCH_SIMD=avx512|avx2` pins the MBKO's dense kernels to that level (default: the
//! MBKO's own choice, the faster of the two on its first ticks).

use bumper_dynamics::{Model, RootJoint};
use bumper_pipeline::detect::{BandPass, BandPassConfig, SpectralConfig, SpectralFilter};
use bumper_pipeline::estimate::{
    ContinuousMbo, CovarianceUpdate, DirectConfig, DirectEstimator, DiscreteMbo, HigherOrderMbo, Mbko, MbkoConfig,
};
use bumper_pipeline::ft::{FtConfig, FtSensor};
use bumper_pipeline::wrench::WrenchEstimator;
use bumper_pipeline::{EstimatorInput, Terms, TorqueEstimator, defaults};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;

const URDF: &str = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");

fn bench(c: &mut Criterion) {
    let model = Model::from_urdf_str(URDF, "anymal-kinova.urdf", RootJoint::Floating).expect("model");
    let nv = model.nv;
    let ts = 0.0025;
    let roles = defaults::anymal_roles(&model).expect("roles");
    // Standing pose (SRDF standing_with_arm_up): legs bent, arm up.
    let mut q = model.neutral();
    q[2] = 0.5;
    let stand = [
        ("LF_HAA", -0.1),
        ("LF_HFE", 0.7),
        ("LF_KFE", -1.0),
        ("RF_HAA", 0.1),
        ("RF_HFE", 0.7),
        ("RF_KFE", -1.0),
        ("LH_HAA", -0.1),
        ("LH_HFE", -0.7),
        ("LH_KFE", 1.0),
        ("RH_HAA", 0.1),
        ("RH_HFE", -0.7),
        ("RH_KFE", 1.0),
        ("j2s6s200_joint_1", 4.712),
        ("j2s6s200_joint_2", 3.665),
        ("j2s6s200_joint_3", 1.047),
        ("j2s6s200_joint_4", 0.0),
        ("j2s6s200_joint_5", 2.094),
        ("j2s6s200_joint_6", 0.0),
    ];
    for (name, x) in stand {
        q[model.joints[model.joint_id(name).expect("joint")].idx_q] = x;
    }
    let v: Vec<f64> = (0..nv).map(|k| ((k * 13 % 7) as f64 - 3.0) * 0.05).collect();
    let tau: Vec<f64> = (0..nv).map(|k| if k < 6 { 0.0 } else { ((k * 5 % 9) as f64 - 4.0) * 2.0 }).collect();
    let mut terms = Terms::new(&model);
    terms.update(&model, &q, &v).expect("terms");
    let input = EstimatorInput { terms: &terms, tau: &tau, gap: false };
    let mut g = c.benchmark_group("step1_anymal_kinova");
    let mut cm = ContinuousMbo::new(&defaults::mbo(&roles, ts), nv).expect("c");
    g.bench_function("continuous_mbo", |b| b.iter(|| black_box(cm.step(black_box(&input)))[0]));
    let mut dm = DiscreteMbo::new(&defaults::mbo(&roles, ts), nv).expect("d");
    g.bench_function("discrete_mbo", |b| b.iter(|| black_box(dm.step(black_box(&input)))[0]));
    let mut h3 = HigherOrderMbo::new(&defaults::third_order(&roles, ts), nv).expect("h");
    g.bench_function("third_order_mbo", |b| b.iter(|| black_box(h3.step(black_box(&input)))[0]));
    let mut de = DirectEstimator::new(&DirectConfig::default(), nv).expect("de");
    g.bench_function("direct", |b| b.iter(|| black_box(de.step(black_box(&input)))[0]));
    match std::env::var("BUMPER_BENCH_SIMD").as_deref() {
        Ok("avx512") => bumper_pipeline::simd::set_adaptive(false),
        Ok("avx2") => bumper_pipeline::simd::limit_level(bumper_pipeline::simd::SimdLevel::Avx2),
        _ => {}
    }
    let mut k = Mbko::new(&defaults::mbko(&roles, ts), nv).expect("k");
    g.bench_function("mbko", |b| b.iter(|| black_box(k.step(black_box(&input)))[0]));
    let downdate = MbkoConfig { covariance_update: CovarianceUpdate::Downdate, ..defaults::mbko(&roles, ts) };
    let mut k = Mbko::new(&downdate, nv).expect("k");
    g.bench_function("mbko_downdate", |b| b.iter(|| black_box(k.step(black_box(&input)))[0]));
    let mut w = WrenchEstimator::new(&defaults::anymal_wrench(), &model).expect("w");
    let tau_hat: Vec<f64> = (0..nv).map(|k| (k as f64 * 0.37).sin()).collect();
    g.bench_function("wrench_two_hypotheses", |b| {
        b.iter(|| black_box(w.step(&model, terms.data(), black_box(&tau_hat), &[true; 4]))[0].force[0])
    });
    let mut ft = FtSensor::new(&FtConfig::at(defaults::ANYMAL_ARM_TIP), &model).expect("ft");
    let raw = [0.1, 0.2, -5.0, 0.0, 0.01, 0.0];
    g.bench_function("ft_sensor", |b| b.iter(|| black_box(ft.step(&model, terms.data(), black_box(&raw)))[0]));
    let mut bpf = BandPass::<3>::new(&BandPassConfig::stance(ts)).expect("bpf");
    let mut x = [1.0, 2.0, 3.0];
    g.bench_function("band_pass_3", |b| {
        b.iter(|| {
            x[0] += 1e-3;
            black_box(bpf.step(black_box(&x)))[0]
        })
    });
    for (label, res) in [("spectral_3_nw512", 0.78), ("spectral_3_nw2048", 0.195)] {
        let mut sf =
            SpectralFilter::<3>::new(&SpectralConfig { resolution_hz: res, ..SpectralConfig::thesis(ts) }).expect("sf");
        g.bench_function(label, |b| {
            b.iter(|| {
                x[1] += 1e-3;
                black_box(sf.step(black_box(&x)))[0]
            })
        });
    }
    {
        use bumper_pipeline::pipeline::{Mode, Pipeline, PipelineConfig, TickInput};
        let cfg = PipelineConfig::anymal_kinova(&model, ts).expect("cfg");
        let mut pipe = Pipeline::new(&cfg, &model).expect("pipeline");
        let contact = [true; 4];
        let mut k = 0u64;
        g.bench_function("pipeline_tick", |b| {
            b.iter(|| {
                k += 1;
                let input = TickInput {
                    t: k as f64 * ts,
                    q: &q,
                    v: &v,
                    tau: &tau,
                    contact: &contact,
                    mode: Some(Mode::Stance),
                    vdes: &[],
                    ft: None,
                    gap: false,
                };
                black_box(pipe.step(black_box(&input)))[0].force[0]
            })
        });
    }
    {
        // Steps 2-4 alone (filters, thresholds, detector, isolation, identification) for the two
        // hypotheses and 24 torques, on a force with a push every 4 s.
        use bumper_pipeline::pipeline::{EventStage, Mode, PipelineConfig};
        let cfg = PipelineConfig::anymal_kinova(&model, ts).expect("cfg");
        let mut ev = EventStage::new(&cfg, &model).expect("events");
        let mut tau_hat = vec![0.0; model.nv];
        let mut k = 0u64;
        g.bench_function("steps_2_to_4", |b| {
            b.iter(|| {
                k += 1;
                let t = k as f64 * ts;
                let push = if (t % 4.0) < 0.5 { 20.0 * (std::f64::consts::PI * (t % 4.0) / 0.5).sin() } else { 0.0 };
                let forces = [[push, 0.3, -0.2], [0.1, -push * 0.2, 0.05]];
                tau_hat[19] = 0.1 * push;
                black_box(ev.step(t, Mode::Stance, black_box(&forces), &tau_hat, &[]))
            })
        });
    }
    g.bench_function("terms_update", |b| b.iter(|| terms.update(&model, black_box(&q), &v).map(|_| terms.p[0])));
    let mut mterms = bumper_pipeline::Terms::with_need(&model, bumper_pipeline::TermsNeed::Momentum);
    g.bench_function("terms_update_momentum", |b| {
        b.iter(|| mterms.update(&model, black_box(&q), &v).map(|_| mterms.p[0]))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1)).sample_size(30);
    targets = bench
}
criterion_main!(benches);
