//! The timeseries' number formatting alone ([`bumper_eval::runner::push_fixed`], 4 decimals):
//! 65,000 values of the magnitudes a timeseries holds (0.1 to 100), formatted 20 times a round,
//! nanoseconds per number for a few rounds:
//! `cargo run --release -p bumper-eval --example push_fixed -- [ROUNDS]`.

use std::time::Instant;

fn main() {
    let rounds: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let xs: Vec<f64> = (0..65_000)
        .map(|_| ((next() >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * 10f64.powi((next() % 4) as i32 - 1))
        .collect();
    let mut buf = Vec::with_capacity(1 << 21);
    for r in 1..=rounds {
        let clock = Instant::now();
        for _ in 0..20 {
            buf.clear();
            for &x in &xs {
                bumper_eval::runner::push_fixed(&mut buf, x, 4);
                buf.push(b',');
            }
        }
        let secs = clock.elapsed().as_secs_f64();
        println!("round {r}: {:.2} ns per number ({} bytes a pass)", secs / (20.0 * xs.len() as f64) * 1e9, buf.len());
    }
}
