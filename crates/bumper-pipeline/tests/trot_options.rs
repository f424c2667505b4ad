//! The trotting options of the composed pipeline (`trot_gains`, `identification_lookback_s`) act
//! while trotting only: in stance the outputs are bit-identical to the thesis's configuration,
//! while trotting τ̂ follows the other gains, and the pipeline survives the mode switches.

mod common;

use bumper_dynamics::Model;
use bumper_io::demo::DEMO_LOGS;
use bumper_pipeline::pipeline::{Mode, Pipeline, PipelineConfig, TickInput};

/// τ̂ and the first hypothesis's F_c per tick of the stance demo log, with `mode(t)`.
fn run(model: &Model, cfg: &PipelineConfig, mode: impl Fn(f64) -> Mode) -> (Vec<Vec<f64>>, Vec<[f64; 3]>, Vec<f64>) {
    let mut pipe = Pipeline::new(cfg, model).expect("pipeline");
    let mut r = DEMO_LOGS[0].reader(model).expect("reader");
    let mut s = r.new_sample(model);
    let (mut taus, mut fcs, mut starts) = (Vec::new(), Vec::new(), Vec::new());
    while r.next_into(&mut s).expect("row") {
        let out = pipe.step(&TickInput {
            t: s.t,
            q: &s.q,
            v: &s.v,
            tau: &s.tau,
            vdes: &[],
            contact: &s.contact,
            mode: Some(mode(s.t)),
            ft: None,
            gap: false,
        });
        let fc = out[0].identification.f_c;
        assert!(fc.iter().all(|x| x.is_finite()), "non-finite F_c at {} s", s.t);
        fcs.push(fc);
        taus.push(pipe.tau_ext().as_slice().to_vec());
        if let Some(e) = pipe.take_start() {
            starts.push(e.start);
        }
    }
    (taus, fcs, starts)
}

#[test]
fn trotting_options_change_the_trot_only() {
    let model = common::anymal();
    let thesis = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    let mut opts = thesis.clone();
    opts.trot_gains = vec![25.0; model.nv];
    opts.identification_lookback_s = [0.0, 0.5];
    // Stance throughout: bit-identical.
    let a = run(&model, &thesis, |_| Mode::Stance);
    let b = run(&model, &opts, |_| Mode::Stance);
    assert_eq!(a.0, b.0, "τ̂ differs in stance");
    assert_eq!(a.1, b.1, "F_c differs in stance");
    // "Trotting" from 2 to 8 s (the arm push at 4.08-5.82 s inside), stance after.
    let trot = |t: f64| if (2.0..8.0).contains(&t) { Mode::Trot } else { Mode::Stance };
    let a = run(&model, &thesis, trot);
    let b = run(&model, &opts, trot);
    let k = |t: f64| (t / 0.0025).round() as usize;
    let differs = |i: usize| a.0[i].iter().zip(&b.0[i]).any(|(x, y)| x != y);
    assert!(!differs(k(1.9)), "τ̂ differs before the trot");
    assert!(differs(k(5.0)), "the trotting gains did not act");
    // Back in stance the thesis's gains again: both observers converge to the same τ̂ by the end
    // of the log (their difference decays with the slowest gain, 10 /s).
    let last = a.0.len() - 1;
    let gap = a.0[last].iter().zip(&b.0[last]).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(gap < 1e-6, "τ̂ still {gap} apart at the end of the log");
    // The base push after the trot (11.73-15.28 s) is detected with the options.
    assert!(b.2.iter().any(|s| (11.7..15.28).contains(s)), "no detection of the base push: {:?}", b.2);
}
