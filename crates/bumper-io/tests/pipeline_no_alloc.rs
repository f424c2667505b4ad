//! The composed pipeline allocates nothing per tick, for every estimator x filter x threshold x
//! detector choice of the configuration file (counting global allocator), on a MuJoCo log with
//! collisions, a missing mode column (the mode rule decides) and desired velocities; the counted
//! ticks run on the smallest thread stack (`bumper_alloc_counter::TICK_STACK`, 16 KiB).

use bumper_dynamics::{Model, RootJoint};
use bumper_io::Sample;
use bumper_io::config::ConfigFile;
use bumper_io::demo::DEMO_LOGS;
use bumper_pipeline::pipeline::{Pipeline, TickInput};

#[global_allocator]
static GLOBAL: bumper_alloc_counter::Counting = bumper_alloc_counter::Counting;

#[test]
fn every_configuration_steps_without_allocating() {
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    let model = Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Floating).expect("model");
    // 4 s of the arm-motion demo log around its first collision, held in memory.
    let log = DEMO_LOGS.iter().find(|l| l.name.contains("arm")).unwrap_or(&DEMO_LOGS[0]);
    let mut r = log.reader(&model).expect("reader");
    let mut s = r.new_sample(&model);
    let mut rows = Vec::new();
    while rows.len() < 1600 && r.next_into(&mut s).expect("row") {
        rows.push(s.clone());
    }
    let mut base = ConfigFile::anymal_kinova();
    base.detector.warmup = 0.2;
    let mut checked = 0;
    // Every kind combination, and the options that add per-tick work: isolation by residual, the
    // MBKO's downdate form, the release guard.
    let mut configs = base.kind_combinations();
    let mut residual = base.clone();
    residual.isolation.method = bumper_io::config::IsolationMethodKind::Residual;
    residual.detector.release_fraction = 0.3;
    residual.detector.no2peaks_on_axis = true;
    residual.identification.lookback_s = 0.2;
    residual.identification.lookback_trot_s = 0.5;
    residual.identification.force_lowpass_hz = 10.0;
    residual.detector.release_window = 2.5;
    residual.estimator.trot_gain = 25.0;
    configs.push((
        "residual isolation + release guard + T_no2peaks on the axis + look-back + force low-pass + release window + trotting gain"
            .into(),
        residual,
    ));
    let mut chain = base.clone();
    chain.isolation.method = bumper_io::config::IsolationMethodKind::ResidualChain;
    chain.hypothesis.push(bumper_io::config::HypothesisSection {
        name: "upperarm".into(),
        frame: "j2s6s200_link_2".into(),
        detect: false,
    });
    configs.push(("chain-rule isolation + a hypothesis that does not detect".into(), chain));
    let mut discrete = base.clone();
    discrete.estimator.kind = bumper_io::config::EstimatorKind::DiscreteMbo;
    discrete.estimator.trot_gain = 25.0;
    configs.push(("discrete MBO + trotting gain".into(), discrete));
    let mut downdate = base.clone();
    downdate.estimator.kind = bumper_io::config::EstimatorKind::Mbko;
    downdate.estimator.mbko.covariance_update = bumper_io::config::CovarianceUpdateKind::Downdate;
    configs.push(("MBKO downdate".into(), downdate));
    for (label, c) in configs {
        let cfg = c.to_pipeline(&model, "c.toml").expect("cfg");
        let mut pipe = Pipeline::new(&cfg, &model).expect("pipeline");
        let step = |pipe: &mut Pipeline, row: &Sample, k: usize| {
            let out = pipe.step(&TickInput {
                t: row.t,
                q: &row.q,
                v: &row.v,
                tau: &row.tau,
                vdes: &row.vdes,
                contact: &row.contact,
                mode: None,
                ft: None,
                gap: k == 900,
            });
            let ok = out.iter().all(|o| {
                o.force.iter().chain(&o.filtered).chain(&o.threshold).all(|x| x.is_finite())
                    && o.detection.epsilon.is_finite()
            });
            let _ = pipe.take_event();
            let _ = pipe.take_start();
            ok && pipe.tau_ext().iter().all(|x| x.is_finite())
        };
        for (k, row) in rows.iter().enumerate().take(100) {
            assert!(step(&mut pipe, row, k));
        }
        // The counted ticks run on the smallest thread stack (16 KiB): they fit it too.
        bumper_alloc_counter::on_tick_stack(|| {
            let before = bumper_alloc_counter::allocations();
            for (k, row) in rows.iter().enumerate().skip(100) {
                // Three lost ticks: the estimator is stepped through them (the bridge).
                if (1200..1203).contains(&k) {
                    continue;
                }
                assert!(step(&mut pipe, row, k), "{label}: non-finite output at tick {k}");
                assert!(pipe.status().used(), "{label}: tick {k}");
            }
            let allocs = bumper_alloc_counter::allocations() - before;
            assert_eq!(allocs, 0, "{label}: {allocs} allocations");
        });
        assert_eq!(pipe.stats().bridged, 3, "{label}");
        checked += 1;
    }
    assert_eq!(checked, 58);
}
