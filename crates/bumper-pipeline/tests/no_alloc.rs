//! Every stage of step 1 is allocation-free per tick (counting global allocator), and its
//! per-tick calls fit the smallest thread stack (`bumper_alloc_counter::TICK_STACK`, 16 KiB).

mod common;

use bumper_pipeline::estimate::{
    ContinuousMbo, DirectConfig, DirectEstimator, DiscreteMbo, Estimator, HigherOrderMbo, Mbko,
};
use bumper_pipeline::ft::{FtConfig, FtSensor};
use bumper_pipeline::wrench::WrenchEstimator;
use bumper_pipeline::{EstimatorInput, Terms, TorqueEstimator, defaults};

#[global_allocator]
static GLOBAL: bumper_alloc_counter::Counting = bumper_alloc_counter::Counting;

#[test]
fn step_one_stages_do_not_allocate() {
    let model = common::anymal();
    let nv = model.nv;
    let ts = 0.0025;
    let roles = defaults::anymal_roles(&model).expect("roles");
    let mbo = defaults::mbo(&roles, ts);
    let mut ests = [
        Estimator::Direct(DirectEstimator::new(&DirectConfig::default(), nv).expect("d")),
        Estimator::Direct(
            DirectEstimator::new(&DirectConfig { static_only: true, ..Default::default() }, nv).expect("s"),
        ),
        Estimator::ContinuousMbo(ContinuousMbo::new(&mbo, nv).expect("c")),
        Estimator::DiscreteMbo(DiscreteMbo::new(&mbo, nv).expect("dd")),
        Estimator::HigherOrderMbo(HigherOrderMbo::new(&defaults::third_order(&roles, ts), nv).expect("h")),
        Estimator::Mbko(Mbko::new(&defaults::mbko(&roles, ts), nv).expect("k")),
    ];
    let mut wrench = WrenchEstimator::new(&defaults::anymal_wrench(), &model).expect("w");
    let mut ft = FtSensor::new(&FtConfig::at(defaults::ANYMAL_ARM_TIP), &model).expect("ft");
    let mut terms = Terms::new(&model);
    let mut q = common::anymal_stand(&model);
    let v = vec![0.01; nv];
    let mut tau = vec![0.5; nv];
    let contact = [true, true, false, true];
    let raw = [0.1, 0.2, -5.0, 0.0, 0.01, 0.0];
    // Warm-up (first ticks initialise states).
    for _ in 0..3 {
        terms.update(&model, &q, &v).expect("terms");
        for e in ests.iter_mut() {
            e.step(&EstimatorInput { terms: &terms, tau: &tau, gap: false });
        }
    }
    // Rank-deficient stacks: the LF knee straight (the base hypothesis loses a rank: the
    // truncated pseudo-inverse from the Gram matrix's eigenvalues below the cut), and a rank
    // tolerance so high that most eigenvalues are below it (the whole eigen-decomposition).
    let kfe = model.joints[model.joint_id("LF_KFE").expect("kfe")].idx_q;
    let ratio = |terms: &mut Terms, qs: &[f64]| {
        terms.update(&model, qs, &v).expect("terms");
        let mut w = WrenchEstimator::new(&defaults::anymal_wrench(), &model).expect("w");
        let e = w.step(&model, terms.data(), &tau, &[true; 4]);
        e[1].diag.sigma_min / e[1].diag.sigma_max
    };
    let mut straight = (f64::INFINITY, q.clone());
    for (lo, width) in [(-3.2, 6.4), (-0.004, 0.008)] {
        let mut qs = straight.1.clone();
        let start = if lo < 0.0 && straight.0.is_finite() { straight.1[kfe] + lo } else { lo };
        for i in 0..=2000 {
            qs[kfe] = start + width * i as f64 / 2000.0;
            let r = ratio(&mut terms, &qs);
            if r < straight.0 {
                straight = (r, qs.clone());
            }
        }
    }
    assert!(straight.0 < 1e-4, "no straight knee: σ_min / σ_max {}", straight.0);
    let mut deficient = WrenchEstimator::new(&defaults::anymal_wrench(), &model).expect("w");
    let mut whole_cfg = defaults::anymal_wrench();
    whole_cfg.rank_tolerance = 0.9;
    let mut whole = WrenchEstimator::new(&whole_cfg, &model).expect("w");
    let mut straight_terms = Terms::new(&model);
    straight_terms.update(&model, &straight.1, &v).expect("terms");
    for w in [&mut deficient, &mut whole] {
        w.step(&model, straight_terms.data(), &tau, &[true; 4]);
    }
    // The counted ticks run on the smallest thread stack (16 KiB): they fit it too.
    bumper_alloc_counter::on_tick_stack(|| {
        let before = bumper_alloc_counter::allocations();
        for k in 0..200 {
            for w in [&mut deficient, &mut whole] {
                let e = w.step(&model, straight_terms.data(), &tau, &[true; 4]);
                assert!(e[1].diag.rank_deficient && e[1].force.iter().all(|x| x.is_finite()), "tick {k}");
            }
            q[7] += 1e-4;
            terms.update(&model, &q, &v).expect("terms");
            let tau_ft = ft.step(&model, terms.data(), &raw);
            for (t, f) in tau.iter_mut().zip(tau_ft.iter()) {
                *t = 0.5 + f;
            }
            if k == 100 {
                tau[3] = f64::NAN; // a dropout
            }
            for e in ests.iter_mut() {
                let out = e.step(&EstimatorInput { terms: &terms, tau: &tau, gap: k == 150 });
                let est = out.as_slice();
                let w = wrench.step(&model, terms.data(), est, &contact);
                assert!(w[0].force[0].is_finite());
            }
        }
        assert_eq!(bumper_alloc_counter::allocations() - before, 0, "heap allocations in per-tick calls");
    });
}

#[test]
fn detection_isolation_identification_do_not_allocate() {
    use bumper_pipeline::detect::*;
    use bumper_pipeline::identify::Identifier;
    use bumper_pipeline::isolate::{BodyGroup, IsolationConfig, Isolator};
    let model = common::anymal();
    let ts = 0.0025;
    let mut bpf = BandPass::<3>::new(&BandPassConfig::stance(ts)).expect("bpf");
    let mut spec =
        SpectralFilter::<3>::new(&SpectralConfig { resync_period: 300, ..SpectralConfig::thesis(ts) }).expect("sf");
    let mut lp = LowPass::<3>::new(ts, 1.0).expect("lp");
    let mut vt = VelocityThreshold::new(&VelocityThresholdConfig {
        ts,
        b_stat: [4.0, 3.0, 6.5],
        gains: vec![[2.0; 3]; 18],
        qdot_max: vec![2.0; 18],
        lowpass_hz: 5.0,
    })
    .expect("vt");
    let mut st = SigmaThreshold::new(&SigmaThresholdConfig {
        ts,
        b_stat: [1.0; 3],
        c: [1.0; 3],
        sigma_max: [1.0; 3],
        f_sigma: [2.0; 3],
        window: 400,
        lowpass_hz: 5.0,
    })
    .expect("st");
    let mut conv = ConventionalDetector::new(ts, 0.0).expect("conv");
    let mut tsd = TimeSpanDetector::new(&TimeSpanConfig { warmup: 0.0, ..TimeSpanConfig::thesis(ts) }).expect("tsd");
    let mut id = Identifier::with_lookback(ts, 0.5, 0.3).expect("id");
    let mut iso = Isolator::new(
        &IsolationConfig {
            band: BandPassConfig::stance(ts),
            groups: vec![BodyGroup {
                name: "arm".into(),
                joints: (1..=4).map(|i| format!("j2s6s200_joint_{i}")).collect(),
            }],
            thresholds: vec![1.3, 3.5, 1.7, 0.075],
            default_group: "base".into(),
            method: Default::default(),
        },
        &model,
    )
    .expect("iso");
    let vdes = vec![0.3; 18];
    let mut tau = vec![0.0; model.nv];
    bumper_alloc_counter::on_tick_stack(|| {
        let before = bumper_alloc_counter::allocations();
        for k in 0..3000 {
            let t = k as f64 * ts;
            let f = [2.0 + (t * 3.0).sin() * 10.0, 1.0, if k == 1500 { f64::NAN } else { -1.0 }];
            let fb = bpf.step(&f);
            let fs = spec.step(&f);
            let _ = lp.step(&f);
            let b1 = vt.step(&vdes);
            let b2 = st.step(&f);
            let d1 = conv.step(&fb, &b1);
            let d2 = tsd.step(&fs, &b2);
            let r = id.step(&f, d1.collision || d2.collision);
            tau[18] = f[0];
            let g = iso.step(&tau, d1.collision);
            assert!(r.magnitude.is_finite() && g.is_none_or(|g| g < 2));
        }
        assert_eq!(bumper_alloc_counter::allocations() - before, 0, "heap allocations in per-tick calls");
    });
}

#[test]
fn the_composed_pipeline_does_not_allocate() {
    use bumper_pipeline::pipeline::{Mode, Pipeline, PipelineConfig, TickInput};
    let model = common::anymal();
    let cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    let mut pipe = Pipeline::new(&cfg, &model).expect("pipeline");
    let mut q = common::anymal_stand(&model);
    let v = vec![0.01; model.nv];
    let mut tau = vec![0.0; model.nv];
    for (t, x) in tau.iter_mut().enumerate().skip(6) {
        *x = (t as f64 * 0.3).sin();
    }
    let mut contact = [true; 4];
    for k in 0..50 {
        pipe.step(&TickInput {
            t: k as f64 * 0.0025,
            q: &q,
            v: &v,
            tau: &tau,
            contact: &contact,
            mode: Some(Mode::Stance),
            vdes: &[],
            ft: None,
            gap: false,
        });
    }
    bumper_alloc_counter::on_tick_stack(|| {
        let before = bumper_alloc_counter::allocations();
        for k in 50..3000 {
            q[7] += 1e-5;
            tau[20] = if (1200..1800).contains(&k) { 30.0 } else { 0.0 };
            let mode = if k > 2500 { Mode::Trot } else { Mode::Stance };
            // Contact sets change as in a trot, every set (all 16, flight phase included) is seen
            // for the first time inside the counted ticks, then again.
            if k >= 300 && k % 37 == 0 {
                let set = (k / 37) % 16;
                contact = std::array::from_fn(|j| (set >> j) & 1 == 1);
            }
            let out = pipe.step(&TickInput {
                t: k as f64 * 0.0025,
                q: &q,
                v: &v,
                tau: &tau,
                contact: &contact,
                mode: Some(mode),
                vdes: &[],
                ft: None,
                gap: k == 2000,
            });
            assert!(out[0].force.iter().all(|x| x.is_finite()));
            let _ = pipe.take_event();
        }
        assert_eq!(bumper_alloc_counter::allocations() - before, 0, "heap allocations in Pipeline::step");
    });
}
