//! The log reader alone on one file of the bundled 24-DoF robot, the file decompressed in memory
//! first: rows per second and nanoseconds per row of [`bumper_io::log::LogReader::next_into`]
//! (splitting, number parsing, the checks; the rows in place, [`LogReader::from_bytes`]), for a
//! few rounds:
//! `cargo run --release -p bumper-io --example read -- LOG.csv[.gz] [ROUNDS]`.

use bumper_io::log::{LogReader, ReadOptions};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).ok_or("usage: read LOG.csv[.gz] [ROUNDS]")?;
    let rounds: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(3);
    let raw = std::fs::read(&path)?;
    let bytes = bumper_io::inflate::gunzip_whole(&raw, usize::MAX).unwrap_or(raw);
    let (model, _) = bumper_io::robots::load_robot("builtin:anymal-kinova", true)?;
    for r in 1..=rounds {
        let mut copy = Vec::with_capacity(bytes.len() + 64);
        copy.extend_from_slice(&bytes);
        let clock = Instant::now();
        let mut reader = LogReader::from_bytes(copy, &path, &model, ReadOptions::default())?;
        let mut s = reader.new_sample(&model);
        let (mut rows, mut sum) = (0u64, 0.0);
        while reader.next_into(&mut s)? {
            rows += 1;
            sum += s.tau[6] + s.q[7];
        }
        let secs = clock.elapsed().as_secs_f64();
        println!(
            "round {r}: {rows} rows of {} bytes in {:.1} ms: {:.0} ns per row ({:.0} rows/s; checksum {sum:.6})",
            bytes.len(),
            secs * 1e3,
            secs / rows.max(1) as f64 * 1e9,
            rows as f64 / secs
        );
    }
    Ok(())
}
