//! The pipeline over one log (what `bumper run`, `eval`, `compare`, `tune` and `demo` share):
//! streaming, so memory is bounded by the pipeline's windows and not by the log's length (the
//! optional plot trace is capped at [`RunOptions::trace_ticks`]).

use crate::stats::Welford;
use bumper_dynamics::Model;
use bumper_io::{GtCollision, GtIntervals, LogError, LogReader};
use bumper_pipeline::ConfigError;
use bumper_pipeline::pipeline::{CollisionEvent, Mode as PMode, Pipeline, PipelineConfig, TickInput};
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use thiserror::Error;

/// A log could not be processed.
#[derive(Debug, Error)]
pub enum RunError {
    /// The log (file, line, column named).
    #[error(transparent)]
    Log(#[from] LogError),
    /// The configuration does not build a pipeline for the model.
    #[error("configuration: {0}")]
    Config(#[from] ConfigError),
    /// Writing the per-tick CSV.
    #[error("{file}: cannot write: {source}")]
    Write {
        /// Output file.
        file: String,
        /// Cause.
        source: std::io::Error,
    },
}

/// Options of a run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Ground truth: a collision is a maximal interval with |gt.f| >= this (N).
    pub gt_threshold: f64,
    /// Ground-truth intervals closer than this are merged (s).
    pub gt_merge: f64,
    /// Keep a per-tick trace for plots, at most this many ticks (0: none).
    pub trace_ticks: usize,
    /// Ticks after the start excluded from the noise statistics (the detector's warm-up), s.
    pub noise_skip: f64,
    /// A tick is "between collisions" for the noise statistics when no ground-truth force above
    /// the threshold occurred within this time before it (s).
    pub noise_quiet: f64,
    /// The false-alarm time counts ticks more than this long after any ground-truth force (s;
    /// 2.5 = T_no2peaks: a detection may end that long after its collision).
    pub alarm_quiet: f64,
    /// When set (by a signal handler, `run --live`'s Ctrl-C), the run stops before its next row
    /// as if the log had ended there: an ongoing collision ends at the last tick read and the
    /// results are complete up to it.
    pub stop: Option<&'static AtomicBool>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            gt_threshold: 1.0,
            gt_merge: 0.1,
            trace_ticks: 0,
            noise_skip: 2.5,
            noise_quiet: 1.0,
            alarm_quiet: 2.5,
            stop: None,
        }
    }
}

/// A detected collision with what the evaluation needs about it.
#[derive(Clone, Debug, PartialEq)]
pub struct DetectedEvent {
    /// The pipeline's event.
    pub event: CollisionEvent,
    /// Name of the isolated body group.
    pub body: String,
    /// |gt.f| at the detection tick (N; NaN without ground truth).
    pub gt_force_at_start: f64,
}

/// Per-tick values kept for plots (hypothesis-major vectors, f32 to halve the memory).
#[derive(Clone, Debug, Default)]
pub struct Trace {
    /// Time (s).
    pub t: Vec<f64>,
    /// |gt.f| (N; NaN without ground truth).
    pub gt: Vec<f32>,
    /// Collision detected.
    pub collision: Vec<bool>,
    /// Hypothesis of the isolated body while in collision (-1: none).
    pub isolated: Vec<i8>,
    /// Per hypothesis: |F_ext| (N).
    pub force: Vec<Vec<f32>>,
    /// Per hypothesis: |F_c| (N).
    pub fc: Vec<Vec<f32>>,
    /// Per hypothesis and component: filtered force F' (N).
    pub filtered: Vec<[Vec<f32>; 3]>,
    /// Per hypothesis and component: threshold (N).
    pub threshold: Vec<[Vec<f32>; 3]>,
    /// Hypothesis names.
    pub hypotheses: Vec<String>,
    /// Cut-off (Hz) of identification's force low-pass on `fc` (0: none).
    pub fc_lowpass_hz: f64,
}

/// What one log gave.
#[derive(Clone, Debug)]
pub struct LogResult {
    /// The log's name.
    pub file: String,
    /// Detected collisions (an ongoing one at the end of the log included).
    pub events: Vec<DetectedEvent>,
    /// Ground-truth collisions, when the log has ground truth.
    pub ground_truth: Option<Vec<GtCollision>>,
    /// Body group names.
    pub bodies: Vec<String>,
    /// Rows read.
    pub ticks: u64,
    /// Ticks skipped (non-finite inputs).
    pub skipped: u64,
    /// Time gaps.
    pub gaps: u64,
    /// Ticks with a rank-deficient hypothesis.
    pub rank_deficient: u64,
    /// All of the pipeline's fault counters.
    pub stats: bumper_pipeline::pipeline::PipelineStats,
    /// Std of the first hypothesis's F_ext components between collisions.
    pub noise: [Welford; 3],
    /// Collision-free ticks for the false-alarm time: after the warm-up and more than
    /// `RunOptions::alarm_quiet` after any ground-truth force.
    pub quiet_ticks: u64,
    /// Of `quiet_ticks`, those in collision.
    pub quiet_alarm_ticks: u64,
    /// Wall time spent in `Pipeline::step` (ns).
    pub step_ns: u64,
    /// Plot trace, when asked for.
    pub trace: Option<Trace>,
    /// Configured feet without a `contact.*` column although the log has such columns (a naming
    /// mismatch, most likely; they counted as always in contact).
    pub feet_without_contact: Vec<String>,
}

impl LogResult {
    /// The scenario of an event or collision-free part of this log: the label prefix (before
    /// the first '/') of its ground truth, else the file name before `__`, else the file stem.
    pub fn scenario(&self) -> String {
        if let Some(g) = self.ground_truth.as_ref().and_then(|g| g.iter().find(|c| !c.label.is_empty())) {
            return g.label.split('/').next().unwrap_or("").to_string();
        }
        let name =
            std::path::Path::new(&self.file).file_name().map_or(self.file.clone(), |s| s.to_string_lossy().into());
        let stem = name.trim_end_matches(".gz").trim_end_matches(".csv");
        stem.split("__").next().unwrap_or(stem).to_string()
    }
}

/// Appends `x` with `decimals` fixed decimals (at most 9; `0` for non-finite values, which the
/// pipeline does not emit), rounded half away from zero. Much faster than `format!` for the
/// per-tick CSV: the rounding is a truncating conversion (`round` is a library call on the
/// x86-64 baseline) of |x|·10^d to one integer, split into integer and fraction parts. The
/// timeseries' 4 decimals with an integer part below 10^8 make all their digits at once in a
/// word (`push_fixed4`: ~7 ns a number against ~13 ns written two digits at a time from a
/// table, `cargo run --release -p bumper-eval --example push_fixed`); other numbers take the
/// table.
#[inline]
pub fn push_fixed(buf: &mut Vec<u8>, x: f64, decimals: u32) {
    const POW10: [f64; 10] = [1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9];
    const POW10U: [u64; 10] = [1, 10, 100, 1_000, 10_000, 100_000, 1_000_000, 10_000_000, 100_000_000, 1_000_000_000];
    let d = decimals.min(9) as usize;
    let y = x * POW10[d];
    if y.is_nan() || y.abs() >= 9.0e18 {
        if x.is_finite() {
            buf.extend_from_slice(format!("{x:e}").as_bytes());
        } else {
            buf.push(b'0');
        }
        return;
    }
    // Below 9.0e18 + 0.5 < 2^63 (checked above): one signed conversion, no saturation logic.
    let n = (y.abs() + 0.5) as i64 as u64;
    let neg = y < 0.0 && n > 0;
    if d == 4 && n < 1_000_000_000_000 {
        push_fixed4(buf, n, neg);
        return;
    }
    let (mut int, mut frac) = (n / POW10U[d], n % POW10U[d]);
    // The length first (sign, up to 19 integer digits, point, up to 9 decimals: <= 30), then the
    // digits right to left straight into a fixed 32-byte extension of `buf`, cut to the length:
    // constant-size copies only (a variable-length copy is a `memcpy` call per number).
    let int_len = int.checked_ilog10().map_or(1, |l| l as usize + 1);
    let len = usize::from(neg) + int_len + if d > 0 { d + 1 } else { 0 };
    let at = buf.len();
    buf.extend_from_slice(&[0u8; 32]);
    let Ok(out) = <&mut [u8; 32]>::try_from(&mut buf[at..at + 32]) else {
        return;
    };
    // The sign first, always: the digits, written right to left, end at byte 1 for a negative
    // number and overwrite it otherwise (no branch on the sign, a coin flip for a signal).
    out[0] = b'-';
    let mut k = len;
    if d > 0 {
        let mut left = d;
        while left >= 2 {
            let r = (frac % 100) as usize;
            frac /= 100;
            k -= 2;
            out[k..k + 2].copy_from_slice(&DIGIT_PAIRS[2 * r..2 * r + 2]);
            left -= 2;
        }
        if left == 1 {
            k -= 1;
            out[k] = b'0' + frac as u8;
        }
        k -= 1;
        out[k] = b'.';
    }
    while int >= 100 {
        let r = (int % 100) as usize;
        int /= 100;
        k -= 2;
        out[k..k + 2].copy_from_slice(&DIGIT_PAIRS[2 * r..2 * r + 2]);
    }
    if int >= 10 {
        let r = int as usize;
        out[k - 2..k].copy_from_slice(&DIGIT_PAIRS[2 * r..2 * r + 2]);
    } else {
        out[k - 1] = b'0' + int as u8;
    }
    buf.truncate(at + len);
}

/// [`push_fixed`] with 4 decimals of `n` = |x|·10^4 rounded, below 10^12 (an integer part of
/// at most 8 digits; the timeseries' numbers), `neg` for a '-': without a loop or a branch on
/// the digits. The 8 integer and the 4 fraction digits are each made at once in a 64-bit word
/// ([`digit_bytes`]); the integer's leading zeros are shifted out (its length found by
/// comparisons), and the sign, the digits, the point and the fraction are stored at their
/// offsets.
#[inline]
fn push_fixed4(buf: &mut Vec<u8>, n: u64, neg: bool) {
    let (int, frac) = (n / 10_000, n % 10_000);
    let at = buf.len();
    buf.extend_from_slice(&[0u8; 32]);
    let Ok(out) = <&mut [u8; 32]>::try_from(&mut buf[at..at + 32]) else {
        return;
    };
    let s = usize::from(neg);
    out[0] = b'-';
    // The integer part's length from comparisons, not from its digits: the next number's place
    // (the vector's length) does not wait for the digit splitting (7.9 -> 6.9 ns a number in
    // the push_fixed example).
    let len = if int < 10_000 {
        // Both parts in one word: the integer's 4 digits in bytes 0..4, the fraction's in 4..8.
        let w = four_digit_pairs(int | (frac << 32)) | 0x3030_3030_3030_3030;
        let int_len = 1 + usize::from(int >= 10) + usize::from(int >= 100) + usize::from(int >= 1000);
        let zeros = 4 - int_len;
        out[s..s + 4].copy_from_slice(&((w as u32) >> (8 * zeros)).to_le_bytes());
        out[s + int_len] = b'.';
        out[s + int_len + 1..s + int_len + 5].copy_from_slice(&((w >> 32) as u32).to_le_bytes());
        s + int_len + 5
    } else {
        let int_digits = digit_bytes(int);
        let int_len = 5 + usize::from(int >= 100_000) + usize::from(int >= 1_000_000) + usize::from(int >= 10_000_000);
        let zeros = 8 - int_len;
        // Digit values are below 16: OR-ing '0' in is adding it (bytes past the digits are
        // overwritten or cut).
        let int_ascii = (int_digits >> (8 * zeros)) | 0x3030_3030_3030_3030;
        let frac_ascii = ((digit_bytes(frac) >> 32) as u32) | 0x3030_3030;
        out[s..s + 8].copy_from_slice(&int_ascii.to_le_bytes());
        out[s + int_len] = b'.';
        out[s + int_len + 1..s + int_len + 5].copy_from_slice(&frac_ascii.to_le_bytes());
        s + int_len + 5
    };
    buf.truncate(at + len);
}

/// The digits of two numbers below 10^4 in the 32-bit lanes of `v`, each most significant
/// first in memory, as byte values 0..=9 (the last two steps of [`digit_bytes`]).
#[inline]
fn four_digit_pairs(v: u64) -> u64 {
    let q = ((v * 10_486) >> 20) & 0x0000_007F_0000_007F;
    let v = q | ((v - q * 100) << 16);
    let q = ((v * 103) >> 10) & 0x000F_000F_000F_000F;
    q | ((v - q * 10) << 8)
}

/// The 8 decimal digits of `v` (< 10^8), most significant first in memory (lowest byte), as
/// byte values 0..=9 of a little-endian word: two 4-digit halves in 32-bit lanes, each split
/// into two 2-digit 16-bit lanes and those into bytes, every split a multiply-shift exact in
/// its range (x·10486 >> 20 = x / 100 for x < 10^4; x·103 >> 10 = x / 10 for x < 100).
#[inline]
fn digit_bytes(v: u64) -> u64 {
    four_digit_pairs((v / 10_000) | ((v % 10_000) << 32))
}

/// "00" "01" .. "99".
const DIGIT_PAIRS: &[u8; 200] = b"0001020304050607080910111213141516171819\
2021222324252627282930313233343536373839\
4041424344454647484950515253545556575859\
6061626364656667686970717273747576777879\
8081828384858687888990919293949596979899";

/// Header of `timeseries.csv` for a model and hypotheses.
pub fn timeseries_header(model: &Model, hypotheses: &[String]) -> String {
    let mut h = String::from("t,mode,collision,body");
    for n in &model.dof_names {
        h.push_str(",tau_ext.");
        h.push_str(n);
    }
    for n in hypotheses {
        for q in ["f", "filt", "b", "fdis", "fc"] {
            for a in ["x", "y", "z"] {
                h.push_str(&format!(",{n}.{q}{a}"));
            }
        }
        h.push_str(&format!(",{n}.phase,{n}.epsilon,{n}.fc,{n}.rank_deficient"));
    }
    h
}

/// Maps a log's `contact.FRAME` columns (in the log's order) onto the configured feet (in the
/// wrench configuration's order), by name: a foot without a column counts as in contact, a column
/// for a frame that is not a configured foot is ignored.
#[derive(Clone, Debug)]
pub struct ContactMap {
    /// For each configured foot, the index of its column in `Sample::contact`.
    cols: Vec<Option<usize>>,
    out: Vec<bool>,
}

impl ContactMap {
    /// For `reader`'s columns and `cfg`'s feet.
    pub fn new(reader: &LogReader, cfg: &PipelineConfig) -> ContactMap {
        let frames: Vec<&str> = reader.contact_frames().collect();
        let cols = cfg.wrench.feet.iter().map(|f| frames.iter().position(|c| c == f)).collect();
        ContactMap { cols, out: vec![true; cfg.wrench.feet.len()] }
    }

    /// Configured feet without a `contact.*` column (they count as always in contact).
    pub fn missing<'a>(&self, cfg: &'a PipelineConfig) -> Vec<&'a str> {
        cfg.wrench.feet.iter().zip(&self.cols).filter(|(_, c)| c.is_none()).map(|(f, _)| f.as_str()).collect()
    }

    /// The flags of one sample in the feet's order.
    pub fn apply(&mut self, contact: &[bool]) -> &[bool] {
        for (o, c) in self.out.iter_mut().zip(&self.cols) {
            *o = c.and_then(|k| contact.get(k).copied()).unwrap_or(true);
        }
        &self.out
    }
}

/// The pipeline's mode of a tick: the log's `mode` column (a blank entry in a log that has the
/// column counts as stance), or `None` — the configured mode rule decides — without the column.
pub fn log_mode(mode: bumper_io::Mode, has_mode_column: bool) -> Option<PMode> {
    match mode {
        bumper_io::Mode::ArmMotion => Some(PMode::ArmMotion),
        bumper_io::Mode::Trot => Some(PMode::Trot),
        bumper_io::Mode::Stance => Some(PMode::Stance),
        bumper_io::Mode::Unknown if has_mode_column => Some(PMode::Stance),
        bumper_io::Mode::Unknown => None,
    }
}

/// Has `reader` parse only the columns `cfg` reads (the others are extra columns); whether the
/// log has a `mode` column (for [`tick_input`]).
pub fn select_columns(reader: &mut LogReader, cfg: &PipelineConfig) -> bool {
    let has_mode = reader.has_mode();
    reader.select(bumper_io::Wanted { vdes: cfg.reads_vdes(has_mode), ft: cfg.ft.is_some(), gt_point: false });
    has_mode
}

/// The pipeline's input for one log sample (contacts already in the feet's order).
pub fn tick_input<'a>(s: &'a bumper_io::Sample, contact: &'a [bool], has_mode_column: bool) -> TickInput<'a> {
    TickInput {
        t: s.t,
        q: &s.q,
        v: &s.v,
        tau: &s.tau,
        vdes: if s.has_vdes { &s.vdes } else { &[] },
        contact,
        mode: log_mode(s.mode, has_mode_column),
        ft: s.ft.as_ref(),
        // The log's gaps (`s.flags.gap`) are seen by the pipeline in `t` itself: it bridges the
        // short ones and re-anchors after the others. Flagging them here would re-anchor after
        // every one.
        gap: false,
    }
}

/// |f| of a 3-vector.
pub(crate) fn norm(f: &[f64; 3]) -> f64 {
    (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt()
}

/// A collision as [`run_log`] sees it happen.
#[derive(Clone, Copy, Debug)]
pub enum Live<'a> {
    /// Detected at this tick: its start, and the body isolated so far (`end` is the start).
    Start(&'a DetectedEvent),
    /// Ended (or the log ended during it): the event as in [`LogResult::events`].
    End(&'a DetectedEvent),
}

/// A consumer of [`Live`] reports: the log's name and the report.
pub type LiveSink = dyn Fn(&str, Live<'_>) + Send + Sync;

/// Runs the pipeline over one log; with `timeseries`, writes one CSV row per tick; `progress`
/// is called every 8192 ticks with the log time and the rows read; `live` hears of every
/// collision when it is detected and when it ends (after the tick's timeseries row is buffered).
pub fn run_log(
    mut reader: LogReader,
    model: &Model,
    cfg: &PipelineConfig,
    opts: &RunOptions,
    mut timeseries: Option<(&mut dyn Write, &str)>,
    progress: &mut dyn FnMut(f64, u64),
    live: Option<&LiveSink>,
) -> Result<LogResult, RunError> {
    let has_mode = select_columns(&mut reader, cfg);
    let mut s = reader.new_sample(model);
    let mut pipe = Pipeline::new(cfg, model)?;
    let has_gt = reader.has_ground_truth();
    let mut contacts = ContactMap::new(&reader, cfg);
    let feet_without_contact: Vec<String> = if reader.contact_frames().next().is_some() {
        contacts.missing(cfg).iter().map(|f| f.to_string()).collect()
    } else {
        Vec::new()
    };
    let mut gt = GtIntervals::new(opts.gt_threshold, opts.gt_merge);
    let mut events = Vec::new();
    let names: Vec<String> = cfg.wrench.hypotheses.iter().map(|h| h.name.clone()).collect();
    let nh = names.len();
    let write_err = |file: &str, source: std::io::Error| RunError::Write { file: file.into(), source };
    if let Some((w, file)) = timeseries.as_mut() {
        writeln!(w, "{}", timeseries_header(model, &names)).map_err(|e| write_err(file, e))?;
    }
    let mut trace = (opts.trace_ticks > 0).then(|| Trace {
        force: vec![Vec::new(); nh],
        fc: vec![Vec::new(); nh],
        filtered: vec![Default::default(); nh],
        threshold: vec![Default::default(); nh],
        hypotheses: names.clone(),
        fc_lowpass_hz: cfg.identification_force_lowpass_hz,
        ..Default::default()
    });
    let mut noise: [Welford; 3] = Default::default();
    let mut t0 = None;
    let mut last_gt_active = f64::NEG_INFINITY;
    let mut step_ns = 0u64;
    let mut row: Vec<u8> = Vec::with_capacity((1 << 16) + 4096);
    let mut pending_start: Option<f64> = None;
    let (mut quiet_ticks, mut quiet_alarm_ticks) = (0u64, 0u64);
    let mut n = 0u64;
    loop {
        if opts.stop.is_some_and(|stop| stop.load(Ordering::Relaxed)) {
            break;
        }
        match reader.next_into(&mut s) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => {
                // The rows before a bad one are still written.
                if let Some((w, _)) = timeseries.as_mut() {
                    let _ = w.write_all(&row);
                }
                return Err(e.into());
            }
        }
        n += 1;
        if n % 8192 == 0 {
            progress(s.t, n);
        }
        let contact = contacts.apply(&s.contact);
        let clock = Instant::now();
        pipe.step(&tick_input(&s, contact, has_mode));
        step_ns += clock.elapsed().as_nanos() as u64;
        let gt_mag = s.gt.as_ref().map_or(f64::NAN, |g| norm(&g.force));
        if gt_mag >= opts.gt_threshold {
            last_gt_active = s.t;
        }
        let t_start = *t0.get_or_insert(s.t);
        let out = pipe.outputs();
        // The pipeline's collision flag (the OR over the hypotheses that detect).
        let collision = pipe.ongoing().is_some();
        if s.t - t_start >= opts.noise_skip && s.t - last_gt_active > opts.noise_quiet && !s.flags.nonfinite {
            if let Some(o) = out.first() {
                for (w, x) in noise.iter_mut().zip(o.force) {
                    w.push(x);
                }
            }
        }
        if s.t - t_start >= opts.noise_skip && s.t - last_gt_active > opts.alarm_quiet && !s.flags.nonfinite {
            quiet_ticks += 1;
            quiet_alarm_ticks += u64::from(collision);
        }
        if let Some(tr) = trace.as_mut().filter(|tr| tr.t.len() < opts.trace_ticks) {
            tr.t.push(s.t);
            tr.gt.push(gt_mag as f32);
            tr.collision.push(collision);
            tr.isolated.push(pipe.isolated_body().map_or(-1, |b| pipe.group_hypothesis(b) as i8));
            for (h, o) in out.iter().enumerate() {
                tr.force[h].push(norm(&o.force) as f32);
                tr.fc[h].push(if collision { o.identification.magnitude as f32 } else { f32::NAN });
                for j in 0..3 {
                    tr.filtered[h][j].push(o.filtered[j] as f32);
                    tr.threshold[h][j].push(o.threshold[j] as f32);
                }
            }
        }
        if let Some((w, file)) = timeseries.as_mut() {
            // Rows accumulate in `row` and go to the writer 64 KiB at a time.
            if row.len() >= 1 << 16 {
                w.write_all(&row).map_err(|e| write_err(file, e))?;
                row.clear();
            }
            push_fixed(&mut row, s.t, 4);
            row.push(b',');
            row.extend_from_slice(pipe.mode().name().as_bytes());
            row.extend_from_slice(if collision { b",1," } else { b",0," });
            row.extend_from_slice(pipe.isolated_body().map_or("", |b| pipe.body_names()[b].as_str()).as_bytes());
            for x in pipe.tau_ext().iter() {
                row.push(b',');
                push_fixed(&mut row, *x, 4);
            }
            for o in out {
                let id = &o.identification;
                for v in o.force.iter().chain(&o.filtered).chain(&o.threshold).chain(&id.f_dis).chain(&id.f_c) {
                    row.push(b',');
                    push_fixed(&mut row, *v, 4);
                }
                row.push(b',');
                row.push(b'0' + o.detection.phase.min(9));
                row.push(b',');
                push_fixed(&mut row, o.detection.epsilon, 4);
                row.push(b',');
                push_fixed(&mut row, id.magnitude, 4);
                row.extend_from_slice(if o.rank_deficient { b",1" } else { b",0" });
            }
            row.push(b'\n');
        }
        if let Some(e) = pipe.take_start() {
            pending_start = Some(gt_mag);
            if let Some(l) = live {
                let d = DetectedEvent { body: pipe.body_names()[e.body].clone(), event: e, gt_force_at_start: gt_mag };
                l(reader.file(), Live::Start(&d));
            }
        }
        if let Some(e) = pipe.take_event() {
            record_end(&mut events, &pipe, e, pending_start.take(), live, reader.file());
        }
        if let Some(g) = &s.gt {
            gt.push(s.t, g);
        }
    }
    if let Some((w, file)) = timeseries.as_mut() {
        w.write_all(&row).map_err(|e| write_err(file, e))?;
    }
    if let Some(e) = pipe.ongoing() {
        record_end(&mut events, &pipe, e, pending_start.take(), live, reader.file());
    }
    let st = pipe.stats();
    Ok(LogResult {
        file: reader.file().to_string(),
        events,
        ground_truth: has_gt.then(|| gt.finish()),
        bodies: pipe.body_names().to_vec(),
        ticks: reader.stats().rows,
        skipped: st.skipped_nonfinite,
        gaps: st.gaps,
        rank_deficient: st.rank_deficient,
        stats: st,
        noise,
        quiet_ticks,
        quiet_alarm_ticks,
        step_ns,
        trace,
        feet_without_contact,
    })
}

/// Appends the collision `e` that ended (or was under way when the log ended), with |gt.f| at
/// its detection tick (`gt_at_start`, NaN if unknown), and tells `live` of it.
fn record_end(
    events: &mut Vec<DetectedEvent>,
    pipe: &Pipeline,
    e: CollisionEvent,
    gt_at_start: Option<f64>,
    live: Option<&LiveSink>,
    file: &str,
) {
    let d = DetectedEvent {
        body: pipe.body_names()[e.body].clone(),
        event: e,
        gt_force_at_start: gt_at_start.unwrap_or(f64::NAN),
    };
    if let Some(l) = live {
        l(file, Live::End(&d));
    }
    events.push(d);
}

/// `events.json` entries of a log: `{"file", "start", "end", "body", "peak_force", "direction",
/// "peak_force_raw", "peak_force_observer"}`.
pub fn events_json(r: &LogResult) -> Vec<serde_json::Value> {
    r.events.iter().map(|e| event_json(&r.file, e)).collect()
}

/// One `events.json` entry.
pub fn event_json(file: &str, e: &DetectedEvent) -> serde_json::Value {
    serde_json::json!({
        "file": file,
        "start": e.event.start,
        "end": e.event.end,
        "body": e.body,
        "peak_force": e.event.peak_force,
        "direction": e.event.direction,
        "peak_force_raw": e.event.peak_raw,
        "peak_force_observer": e.event.peak_observer,
    })
}

#[cfg(test)]
mod tests {
    use super::push_fixed;

    #[test]
    fn push_fixed_matches_std_formatting() {
        // Against `format!("{x:.d$}")`, away from rounding ties (where std rounds the exact
        // binary value and push_fixed the product x·10^d; both are within half a unit).
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut buf = Vec::new();
        for k in 0..200_000 {
            let mag = 10f64.powi((next() % 16) as i32 - 6);
            let x = ((next() >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * mag;
            let d = (k % 7) as u32;
            let scaled = x * 10f64.powi(d as i32);
            if (scaled - scaled.trunc()).abs() - 0.5 > -1e-6 && (scaled - scaled.trunc()).abs() - 0.5 < 1e-6 {
                continue;
            }
            buf.clear();
            push_fixed(&mut buf, x, d);
            let want = format!("{x:.*}", d as usize);
            // std writes "-0.00" for tiny negatives, push_fixed "0.00": the same number.
            let want = if want.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
                want.trim_start_matches('-').to_string()
            } else {
                want
            };
            assert_eq!(String::from_utf8_lossy(&buf), want, "x = {x:e}, {d} decimals");
        }
        for (x, d, want) in
            [(0.0, 3, "0.000"), (-1.5, 0, "-2"), (12.0, 0, "12"), (-0.04, 1, "0.0"), (3.25e6, 2, "3250000.00")]
                .into_iter()
                .chain([
                    // The 4-decimal path's length steps, each side.
                    (9.99994, 4, "9.9999"),
                    (9.99996, 4, "10.0000"),
                    (-99.99996, 4, "-100.0000"),
                    (999.9999, 4, "999.9999"),
                    (1000.0, 4, "1000.0000"),
                    (9999.99996, 4, "10000.0000"),
                    (99_999.5, 4, "99999.5000"),
                    (100_000.0, 4, "100000.0000"),
                    (-999_999.000_04, 4, "-999999.0000"),
                    (1e6, 4, "1000000.0000"),
                    (9_999_999.999_96, 4, "10000000.0000"),
                    (99_999_999.0, 4, "99999999.0000"),
                    (1e8, 4, "100000000.0000"),
                ])
        {
            buf.clear();
            push_fixed(&mut buf, x, d);
            assert_eq!(String::from_utf8_lossy(&buf), want);
        }
    }
}
