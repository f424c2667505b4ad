//! Many logs at once: one log per worker thread (all cores), per-file failures collected rather
//! than fatal, an optional progress line on a terminal, per-tick CSVs written as the logs stream.

use crate::runner::{LogResult, RunError, RunOptions, run_log};
use bumper_dynamics::Model;
use bumper_io::demo::DemoLog;
use bumper_io::{LogReader, ReadOptions};
use bumper_pipeline::PipelineConfig;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Where a log comes from.
#[derive(Clone, Copy, Debug)]
pub enum LogSource<'a> {
    /// A file (.csv or .csv.gz).
    File(&'a str),
    /// An embedded demo log.
    Demo(&'a DemoLog),
    /// Standard input (`-` on the command line): a log streamed by another program, read once.
    Stdin,
}

impl<'a> LogSource<'a> {
    /// A log named on the command line: [`bumper_io::STDIN_ARG`] is standard input.
    pub fn from_arg(arg: &'a str) -> LogSource<'a> {
        if arg == bumper_io::STDIN_ARG { LogSource::Stdin } else { LogSource::File(arg) }
    }

    /// Its name in messages and outputs.
    pub fn name(&self) -> &str {
        match self {
            LogSource::File(p) => p,
            LogSource::Demo(d) => d.name,
            LogSource::Stdin => bumper_io::STDIN_NAME,
        }
    }

    /// A streaming reader of the log.
    pub fn open(&self, model: &Model, opts: &ReadOptions) -> Result<LogReader, RunError> {
        Ok(match self {
            LogSource::File(p) => LogReader::open(p, model, opts.clone())?,
            LogSource::Demo(d) => d.reader(model)?,
            LogSource::Stdin => LogReader::stdin(model, opts.clone())?,
        })
    }

    /// The stem used for per-log output files (`a.csv.gz` → `a`).
    pub fn stem(&self) -> String {
        let name = Path::new(self.name()).file_name().map_or("log".into(), |s| s.to_string_lossy().to_string());
        name.trim_end_matches(".gz").trim_end_matches(".csv").to_string()
    }
}

/// A consumer of collisions as they are detected ([`run_log`]'s `live`), shared by the workers.
#[derive(Clone)]
pub struct LiveOut(pub std::sync::Arc<crate::runner::LiveSink>);

impl std::fmt::Debug for LiveOut {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("LiveOut")
    }
}

/// Options of a batch.
#[derive(Clone, Debug, Default)]
pub struct BatchOptions {
    /// Per-log options.
    pub run: RunOptions,
    /// Log reader options.
    pub read: ReadOptions,
    /// Write per-tick CSVs here (`timeseries.csv` for one log, `<stem>.timeseries.csv` for several).
    pub timeseries_dir: Option<PathBuf>,
    /// Worker threads (0: all cores).
    pub workers: usize,
    /// Show a progress line on stderr when it is a terminal.
    pub progress: bool,
    /// Keep the plot trace (`run.trace_ticks`) for the first this-many logs only (memory).
    pub trace_logs: usize,
    /// Collisions as they are detected, as well as in the results (`bumper run --live`).
    pub live: Option<LiveOut>,
}

/// Runs the pipeline over every log; results in the order of `logs`.
pub fn run_all(
    logs: &[LogSource],
    model: &Model,
    cfg: &PipelineConfig,
    opts: &BatchOptions,
) -> Vec<Result<LogResult, RunError>> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let allowed = if opts.workers == 0 { cores } else { opts.workers };
    let workers = allowed.min(logs.len()).max(1);
    // Fewer logs than threads allowed: each worker's gzip decompression runs on a thread of its
    // own (the same rows; `--jobs 1` stays one thread).
    let read = ReadOptions { read_ahead: opts.read.read_ahead || allowed >= 2 * workers, ..opts.read.clone() };
    let rows = AtomicU64::new(0);
    let done = AtomicUsize::new(0);
    let single = logs.len() == 1;
    let live = opts.live.as_ref().map(|l| &*l.0);
    let one = |i: usize, src: &LogSource| -> Result<LogResult, RunError> {
        let reader = src.open(model, &read)?;
        let mut run = opts.run.clone();
        if i >= opts.trace_logs {
            run.trace_ticks = 0;
        }
        let mut last = 0u64;
        let mut progress = |_t: f64, n: u64| {
            rows.fetch_add(n - last, Ordering::Relaxed);
            last = n;
        };
        let r = match &opts.timeseries_dir {
            Some(dir) => {
                let path = if single {
                    dir.join("timeseries.csv")
                } else {
                    dir.join(format!("{}.timeseries.csv", src.stem()))
                };
                let name = path.display().to_string();
                let f = std::fs::File::create(&path).map_err(|e| RunError::Write { file: name.clone(), source: e })?;
                let mut w = std::io::BufWriter::with_capacity(1 << 16, f);
                let r = run_log(reader, model, cfg, &run, Some((&mut w, &name)), &mut progress, live)?;
                w.flush().map_err(|e| RunError::Write { file: name, source: e })?;
                r
            }
            None => run_log(reader, model, cfg, &run, None, &mut progress, live)?,
        };
        rows.fetch_add(r.ticks.saturating_sub(last), Ordering::Relaxed);
        Ok(r)
    };
    let show = opts.progress && std::io::stderr().is_terminal();
    let indexed: Vec<(usize, &LogSource)> = logs.iter().enumerate().collect();
    std::thread::scope(|sc| {
        if show {
            sc.spawn(|| {
                let start = Instant::now();
                while done.load(Ordering::Relaxed) < logs.len() {
                    std::thread::sleep(Duration::from_millis(200));
                    let n = rows.load(Ordering::Relaxed);
                    let el = start.elapsed().as_secs_f64().max(1e-3);
                    eprint!(
                        "\r{} of {} logs done, {} ticks ({:.0} ticks/s)   ",
                        done.load(Ordering::Relaxed),
                        logs.len(),
                        n,
                        n as f64 / el
                    );
                }
                eprint!("\r{:70}\r", "");
            });
        }
        let out = par_map(&indexed, workers, |(i, src)| {
            let r = one(*i, src);
            done.fetch_add(1, Ordering::Relaxed);
            r
        });
        // Count every log as done even if one failed to report, so the progress thread ends.
        done.store(logs.len(), Ordering::Relaxed);
        out.into_iter()
            .zip(logs)
            .map(|(r, src)| {
                r.unwrap_or_else(|| {
                    Err(RunError::Write {
                        file: src.name().into(),
                        source: std::io::Error::other("worker thread failed"),
                    })
                })
            })
            .collect()
    })
}

/// `f` over `items` on up to `workers` threads (0: all cores), results in order (`None` where a
/// worker thread died).
pub fn par_map<T: Sync, R: Send>(items: &[T], workers: usize, f: impl Fn(&T) -> R + Sync) -> Vec<Option<R>> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let workers = if workers == 0 { cores } else { workers }.min(items.len()).max(1);
    let next = AtomicUsize::new(0);
    let mut slots: Vec<Option<R>> = (0..items.len()).map(|_| None).collect();
    std::thread::scope(|sc| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                sc.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= items.len() {
                            break;
                        }
                        mine.push((i, f(&items[i])));
                    }
                    mine
                })
            })
            .collect();
        for h in handles {
            if let Ok(list) = h.join() {
                for (i, r) in list {
                    slots[i] = Some(r);
                }
            }
        }
    });
    slots
}
