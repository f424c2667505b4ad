//! A small in-repo mutation fuzzer for bumper's parsers of untrusted input: the URDF loader, the
//! log reader, the TOML configuration and the whole-file gzip decoder (no nightly toolchain or
//! cargo-fuzz needed).
//!
//! Each input is a mutation of a seed (byte flips, insertions, deletions, duplicated or swapped
//! ranges, numbers replaced by NaN / ±inf / 1e308 / -0 / huge integers, truncation), fed to the
//! parser under `catch_unwind`; a panic or an input slower than one second is a failure. Runs are
//! deterministic for a seed. `cargo run --release -p bumper-io --example fuzz -- all 1000000`
//! runs a million inputs per target; the test suite runs a short smoke.

use crate::config::ConfigFile;
use crate::log::{LogReader, ReadOptions};
use bumper_dynamics::{Model, RootJoint};
use std::time::{Duration, Instant};

/// The parser under test.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// `Model::from_urdf_str` (floating and fixed root).
    Urdf,
    /// `LogReader` over the whole input, against the bundled anymal-kinova.
    Log,
    /// `ConfigFile::from_toml`, `to_pipeline` and `column_map` (`[log]`) against the bundled
    /// anymal-kinova.
    Config,
    /// [`crate::inflate::gunzip_whole`] (libdeflate) on mutated gzip files, against flate2's
    /// streaming decoder: whatever it decodes must be exactly what flate2 decodes (a mismatch
    /// counts as a panic); "accepted" counts the inputs it decoded.
    Gzip,
}

/// What a run found.
#[derive(Clone, Debug, Default)]
pub struct FuzzReport {
    /// Inputs tried.
    pub inputs: u64,
    /// Inputs the parser accepted (the rest were rejected with an error, as they should be).
    pub accepted: u64,
    /// Inputs that panicked (with the first few inputs, lossy UTF-8).
    pub panics: Vec<String>,
    /// Inputs slower than one second.
    pub slow: Vec<String>,
    /// The slowest input's time.
    pub slowest: Duration,
}

static LAST_PANIC: std::sync::Mutex<String> = std::sync::Mutex::new(String::new());

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 { 0 } else { (self.next() % n as u64) as usize }
    }
}

const SPECIAL: [&str; 12] =
    ["NaN", "nan", "inf", "-inf", "1e308", "-1e308", "-0", "99999999999999999999", "0x1p3", "", "1e-320", "+"];

fn mutate(rng: &mut Rng, seed: &[u8]) -> Vec<u8> {
    let mut v = seed.to_vec();
    for _ in 0..1 + rng.below(4) {
        let n = v.len();
        match rng.below(8) {
            0 if n > 0 => {
                let i = rng.below(n);
                v[i] ^= 1 << rng.below(8);
            }
            1 => {
                let i = rng.below(n + 1);
                let b = (rng.next() & 0xff) as u8;
                v.insert(i, b);
            }
            2 if n > 0 => {
                let i = rng.below(n);
                let len = 1 + rng.below(16.min(n - i));
                v.drain(i..i + len);
            }
            3 if n > 0 => {
                let i = rng.below(n);
                let len = 1 + rng.below(64.min(n - i));
                let chunk: Vec<u8> = v[i..i + len].to_vec();
                let j = rng.below(v.len() + 1);
                v.splice(j..j, chunk);
            }
            4 => {
                // Replace a number with a special value.
                let starts: Vec<usize> =
                    (0..n).filter(|&i| v[i].is_ascii_digit() && (i == 0 || !v[i - 1].is_ascii_digit())).collect();
                if !starts.is_empty() {
                    let i = starts[rng.below(starts.len())];
                    let mut e = i;
                    while e < n && (v[e].is_ascii_digit() || v[e] == b'.' || v[e] == b'e' || v[e] == b'-') {
                        e += 1;
                    }
                    let s = SPECIAL[rng.below(SPECIAL.len())].as_bytes();
                    v.splice(i..e, s.iter().copied());
                }
            }
            5 if n > 0 => v.truncate(rng.below(n)),
            6 if n > 1 => {
                let (i, j) = (rng.below(n), rng.below(n));
                v.swap(i, j);
            }
            _ => {
                // A structural byte somewhere.
                let b = b"<>/\"=,\n[]{}#.\r\t"[rng.below(15)];
                let i = rng.below(n + 1);
                v.insert(i, b);
            }
        }
    }
    v
}

fn seed(target: Target) -> Vec<u8> {
    const LOG: &[u8] = include_bytes!("../tests/data/fuzz_seed.csv");
    match target {
        Target::Urdf => include_bytes!("../../bumper-dynamics/tests/data/testbot.urdf").to_vec(),
        Target::Log => LOG.to_vec(),
        Target::Config => include_bytes!("../tests/data/fuzz_seed.toml").to_vec(),
        Target::Gzip => {
            // The log seed as two gzip members (the second one stored, not compressed), so that
            // mutations reach the member boundary and both block kinds.
            use std::io::Write;
            let mut out = Vec::new();
            for (part, level) in [(&LOG[..LOG.len() / 2], 6), (&LOG[LOG.len() / 2..], 0)] {
                let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::new(level));
                let _ = e.write_all(part);
                out.extend(e.finish().unwrap_or_default());
            }
            out
        }
    }
}

fn anymal() -> Model {
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    // The bundled file loads (tested elsewhere); a fallback keeps the fuzzer itself panic-free.
    Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Floating)
        .or_else(|_| {
            Model::from_urdf_str(include_str!("../../bumper-dynamics/tests/data/testbot.urdf"), "t", RootJoint::Fixed)
        })
        .unwrap_or_else(|e| panic!("no model for the fuzzer: {e}"))
}

/// Every sample of a log reader as its debug text (NaN there equals NaN), or its error's text.
fn drain_log(r: Result<LogReader, crate::LogError>, model: &Model) -> Result<Vec<String>, String> {
    let mut r = r.map_err(|e| e.to_string())?;
    let mut s = r.new_sample(model);
    let mut out = Vec::new();
    while r.next_into(&mut s).map_err(|e| e.to_string())? {
        out.push(format!("{s:?}"));
    }
    Ok(out)
}

/// Runs `n` inputs against `target` from the RNG seed `seed_value`.
pub fn run(target: Target, n: u64, seed_value: u64) -> FuzzReport {
    let model = anymal();
    let base = &seed(target)[..];
    let mut rng = Rng(seed_value | 1);
    let mut rep = FuzzReport::default();
    let prev = std::panic::take_hook();
    std::panic::set_hook(Box::new(|info| {
        if let Ok(mut m) = LAST_PANIC.lock() {
            *m = info.to_string();
        }
    }));
    for _ in 0..n {
        let input = mutate(&mut rng, base);
        let clock = Instant::now();
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| -> bool {
            match target {
                Target::Urdf => {
                    let text = String::from_utf8_lossy(&input);
                    let a = Model::from_urdf_str(&text, "fuzz.urdf", RootJoint::Floating).is_ok();
                    let b = Model::from_urdf_str(&text, "fuzz.urdf", RootJoint::Fixed).is_ok();
                    a || b
                }
                Target::Log => {
                    // Differential: streamed, in memory (rows in place), and in memory with the
                    // portable row parser instead of the SSE4.1 one: the same samples and the
                    // same error.
                    let opts = ReadOptions::default;
                    let streamed = drain_log(
                        LogReader::from_reader(
                            Box::new(std::io::Cursor::new(input.clone())),
                            "fuzz.csv",
                            &model,
                            opts(),
                        ),
                        &model,
                    );
                    let in_memory = drain_log(LogReader::from_bytes(input.clone(), "fuzz.csv", &model, opts()), &model);
                    crate::simd::FORCE_PORTABLE.store(true, std::sync::atomic::Ordering::Relaxed);
                    let portable = drain_log(LogReader::from_bytes(input.clone(), "fuzz.csv", &model, opts()), &model);
                    crate::simd::FORCE_PORTABLE.store(false, std::sync::atomic::Ordering::Relaxed);
                    assert!(streamed == in_memory, "streamed {streamed:?}\nin memory {in_memory:?}");
                    assert!(portable == in_memory, "portable {portable:?}\nSSE4.1 {in_memory:?}");
                    streamed.is_ok()
                }
                Target::Config => {
                    let text = String::from_utf8_lossy(&input);
                    ConfigFile::from_toml(&text, "fuzz.toml").is_ok_and(|c| {
                        c.to_pipeline(&model, "fuzz.toml").is_ok() && c.column_map(&model, "fuzz.toml").is_ok()
                    })
                }
                Target::Gzip => {
                    let Some(whole) = crate::inflate::gunzip_whole(&input, 1 << 24) else {
                        return false;
                    };
                    let mut streamed = Vec::new();
                    let flate2 =
                        std::io::Read::read_to_end(&mut flate2::read::MultiGzDecoder::new(&input[..]), &mut streamed);
                    assert!(
                        flate2.is_ok() && streamed == whole,
                        "libdeflate decoded {} bytes, flate2 {:?} ({} bytes)",
                        whole.len(),
                        flate2.map_err(|e| e.to_string()),
                        streamed.len()
                    );
                    true
                }
            }
        }));
        let dt = clock.elapsed();
        rep.slowest = rep.slowest.max(dt);
        rep.inputs += 1;
        match result {
            Ok(ok) => rep.accepted += u64::from(ok),
            Err(_) => {
                if rep.panics.len() < 5 {
                    let msg = LAST_PANIC.lock().map(|m| m.clone()).unwrap_or_default();
                    // The input's difference from the seed: the first differing region.
                    let text = String::from_utf8_lossy(&input);
                    let seed_text = String::from_utf8_lossy(base);
                    let at = text.chars().zip(seed_text.chars()).take_while(|(a, b)| a == b).count();
                    let from = at.saturating_sub(80);
                    let region: String = text.chars().skip(from).take(240).collect();
                    rep.panics.push(format!("{msg}\n  input near char {at}: {region:?}"));
                } else {
                    rep.panics.push(String::new());
                }
            }
        }
        if dt > Duration::from_secs(1) && rep.slow.len() < 5 {
            rep.slow.push(String::from_utf8_lossy(&input).chars().take(2000).collect());
        }
    }
    std::panic::set_hook(prev);
    rep
}
