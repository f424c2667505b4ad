//! Every stage of step 1 is allocation-free per tick (counting global allocator).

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
    let before = bumper_alloc_counter::allocations();
    for k in 0..200 {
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
}
