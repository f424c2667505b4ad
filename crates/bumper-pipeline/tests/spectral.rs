//! The sliding-DFT frequency-domain filter against a direct windowed FFT (rustfft).

use bumper_pipeline::detect::{BandNorm, SpectralConfig, SpectralFilter, Window};
use rustfft::{FftPlanner, num_complex::Complex};
use std::collections::VecDeque;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// Band norm of the windowed, N_w-normalised FFT of `win` (oldest first).
fn reference(cfg: &SpectralConfig, nw: usize, win: &VecDeque<f64>, planner: &mut FftPlanner<f64>) -> f64 {
    let fft = planner.plan_fft_forward(nw);
    let mut buf: Vec<Complex<f64>> = win
        .iter()
        .enumerate()
        .map(|(n, x)| {
            let w = match cfg.window {
                Window::Rectangular => 1.0,
                Window::HalfHann => 0.5 * (1.0 - (2.0 * std::f64::consts::PI * n as f64 / (2 * nw - 1) as f64).cos()),
            };
            Complex::new(w * x, 0.0)
        })
        .collect();
    fft.process(&mut buf);
    let df = 1.0 / (nw as f64 * cfg.ts);
    let mags: Vec<f64> = (0..nw)
        .filter(|&m| m as f64 * df >= cfg.f_min_hz - 1e-9 * df && m as f64 * df <= cfg.f_max_hz + 1e-9 * df)
        .map(|m| buf[m].norm() / nw as f64)
        .collect();
    match cfg.norm {
        BandNorm::L1 => mags.iter().sum(),
        BandNorm::L2 => mags.iter().map(|x| x * x).sum::<f64>().sqrt(),
    }
}

fn check(cfg: SpectralConfig, ticks: usize, check_every: usize, seed: u64) {
    let mut f = SpectralFilter::<1>::new(&cfg).expect("filter");
    let nw = f.window_len();
    let mut win: VecDeque<f64> = std::iter::repeat_n(0.0, nw).collect();
    let mut rng = Rng(seed);
    let mut planner = FftPlanner::new();
    let mut worst: f64 = 0.0;
    for k in 0..ticks {
        // A random signal with a slow offset and an in-band oscillation.
        let x = 5.0 + 3.0 * (k as f64 * 0.02).sin() + rng.next();
        let y = f.step(&[x])[0];
        win.pop_front();
        win.push_back(x);
        if k % check_every == check_every - 1 || k == ticks - 1 {
            let r = reference(&cfg, nw, &win, &mut planner);
            worst = worst.max((y - r).abs() / r.abs().max(1e-12));
        }
    }
    assert!(worst < 1e-9, "{cfg:?}: worst relative difference to the FFT {worst:e} over {ticks} ticks");
}

#[test]
fn sliding_dft_equals_a_windowed_fft() {
    let ts = 0.0025;
    for window in [Window::HalfHann, Window::Rectangular] {
        for norm in [BandNorm::L1, BandNorm::L2] {
            let cfg = SpectralConfig { window, norm, ..SpectralConfig::thesis(ts) };
            check(cfg, 20_000, 97, 1);
            // A window that is not a power of two, a wider band, frequent resynchronisation.
            let cfg = SpectralConfig {
                resolution_hz: 0.3,
                power_of_two: false,
                f_min_hz: 0.4,
                f_max_hz: 5.0,
                resync_period: 700,
                ..cfg
            };
            check(cfg, 20_000, 101, 2);
        }
    }
}

#[test]
fn sliding_dft_stays_exact_after_ten_million_ticks() {
    let cfg = SpectralConfig { resync_period: 100_000, ..SpectralConfig::thesis(0.0025) };
    check(cfg, 10_000_000, 1_000_003, 3);
}

#[test]
fn spectral_filter_configuration_is_validated() {
    let ts = 0.0025;
    let good = SpectralConfig::thesis(ts);
    assert_eq!(SpectralFilter::<3>::new(&good).expect("ok").window_len(), 512);
    // A band narrower than the bin spacing: the window is too short for it.
    let e = SpectralFilter::<3>::new(&SpectralConfig { resolution_hz: 5.0, f_min_hz: 0.4, f_max_hz: 3.0, ..good })
        .expect_err("short");
    assert!(e.to_string().contains("shorter than the band needs"), "{e}");
    assert!(SpectralFilter::<3>::new(&SpectralConfig { f_min_hz: 3.0, f_max_hz: 1.0, ..good }).is_err());
    assert!(SpectralFilter::<3>::new(&SpectralConfig { f_max_hz: 250.0, ..good }).is_err());
    assert!(SpectralFilter::<3>::new(&SpectralConfig { resync_period: 10, ..good }).is_err());
    assert!(SpectralFilter::<3>::new(&SpectralConfig { resolution_hz: 0.0, ..good }).is_err());
    let mut f = SpectralFilter::<3>::new(&good).expect("ok");
    f.step(&[1.0, 2.0, 3.0]);
    let y = f.output();
    assert_eq!(f.step(&[f64::NAN, 0.0, 0.0]), y);
    assert_eq!(f.skipped(), 1);
}
