//! The two gzip decoders of the log reader side by side on one file: zlib-rs streaming (flate2's
//! `MultiGzDecoder`, 64 KiB reads) and libdeflate on the whole file
//! ([`bumper_io::inflate::gunzip_whole`]), alternated for a few rounds, the file already in
//! memory: `cargo run --release -p bumper-io --example inflate -- LOG.csv.gz [ROUNDS]`.

use std::io::Read;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).ok_or("usage: inflate LOG.csv.gz [ROUNDS]")?;
    let rounds: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(3);
    let gz = std::fs::read(&path)?;
    for r in 1..=rounds {
        let clock = Instant::now();
        let mut d = flate2::read::MultiGzDecoder::new(&gz[..]);
        let (mut buf, mut n) = (vec![0u8; 1 << 16], 0usize);
        loop {
            let k = d.read(&mut buf)?;
            if k == 0 {
                break;
            }
            n += k;
        }
        let zlib = clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let whole = bumper_io::inflate::gunzip_whole(&gz, usize::MAX).ok_or("libdeflate refused the file")?;
        let libdeflate = clock.elapsed().as_secs_f64();
        if whole.len() != n {
            return Err(format!("the decoders disagree: {n} and {} bytes", whole.len()).into());
        }
        println!(
            "round {r}: {} -> {n} bytes; zlib-rs {:.1} ms ({:.0} MB/s), libdeflate {:.1} ms ({:.0} MB/s)",
            gz.len(),
            zlib * 1e3,
            n as f64 / zlib / 1e6,
            libdeflate * 1e3,
            n as f64 / libdeflate / 1e6
        );
    }
    Ok(())
}
