//! Fuzz the URDF loader, the log reader, the configuration loader and the whole-file gzip decoder
//! (see `bumper_io::fuzz`):
//! `cargo run --release -p bumper-io --example fuzz -- [urdf|log|config|gzip|all] [N] [SEED]`.
//! Exits 1 when an input panicked or took more than a second.

use bumper_io::fuzz::{Target, run};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map_or("all", String::as_str);
    let n: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let seed: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let targets: Vec<Target> = match which {
        "urdf" => vec![Target::Urdf],
        "log" => vec![Target::Log],
        "config" => vec![Target::Config],
        "gzip" => vec![Target::Gzip],
        _ => vec![Target::Urdf, Target::Log, Target::Config, Target::Gzip],
    };
    let mut failed = false;
    for t in targets {
        let clock = std::time::Instant::now();
        let r = run(t, n, seed);
        println!(
            "{t:?}: {} inputs in {:.1} s, {} accepted, {} panics, {} slower than 1 s (slowest {:.1} ms)",
            r.inputs,
            clock.elapsed().as_secs_f64(),
            r.accepted,
            r.panics.len(),
            r.slow.len(),
            r.slowest.as_secs_f64() * 1e3
        );
        for p in r.panics.iter().filter(|p| !p.is_empty()) {
            println!("--- panicking input ---\n{p}\n---");
        }
        failed |= !r.panics.is_empty() || !r.slow.is_empty();
    }
    std::process::exit(i32::from(failed));
}
