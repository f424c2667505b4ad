//! `bumper log info`: what a log contains.

use crate::log::{GtIntervals, LogError, LogReader, Mode, ReadOptions};
use bumper_dynamics::Model;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write;

/// Summary of one log.
#[derive(Serialize, Debug, Clone)]
pub struct LogInfo {
    /// File.
    pub file: String,
    /// Rows.
    pub ticks: u64,
    /// Last minus first `t` (s).
    pub duration_s: f64,
    /// Mean tick rate (Hz).
    pub rate_hz: f64,
    /// Smallest interval (s).
    pub min_dt_s: f64,
    /// Largest interval (s).
    pub max_dt_s: f64,
    /// Number of columns in the header.
    pub columns: usize,
    /// Optional column groups found.
    pub found: Vec<String>,
    /// Optional column groups absent.
    pub missing: Vec<String>,
    /// Columns bumper does not read.
    pub ignored: Vec<String>,
    /// Fraction of ticks per mode (`""` when the log has no mode).
    pub modes: BTreeMap<String, f64>,
    /// Rows with NaN/Inf/empty data fields.
    pub dropout_rows: u64,
    /// Time gaps.
    pub gaps: u64,
    /// Quaternions normalised.
    pub normalised_quaternions: u64,
    /// Ground-truth collisions (|gt.f| >= 1 N, merged within 0.1 s), when the log has ground truth.
    pub gt_collisions: Option<usize>,
    /// Hits per link.
    pub gt_links: BTreeMap<String, usize>,
    /// Smallest and largest peak force (N).
    pub gt_peak_range_n: Option<[f64; 2]>,
}

/// Reads a whole log (streaming) and summarises it.
/// [`crate::STDIN_ARG`] is standard input.
pub fn log_info(path: &str, model: &Model, opts: ReadOptions) -> Result<LogInfo, LogError> {
    let r = if path == crate::STDIN_ARG { LogReader::stdin(model, opts)? } else { LogReader::open(path, model, opts)? };
    summarize(r, model)
}

/// Summarises an opened log (reads it to the end).
pub fn summarize(mut r: LogReader, model: &Model) -> Result<LogInfo, LogError> {
    let path = r.file().to_string();
    let mut s = r.new_sample(model);
    let mut first = None;
    let (mut last, mut min_dt, mut max_dt) = (0.0, f64::INFINITY, 0.0_f64);
    let mut modes: BTreeMap<Mode, u64> = BTreeMap::new();
    let mut gt = GtIntervals::new(1.0, 0.1);
    while r.next_into(&mut s)? {
        if let Some(_t0) = first {
            let dt = s.t - last;
            min_dt = min_dt.min(dt);
            max_dt = max_dt.max(dt);
        } else {
            first = Some(s.t);
        }
        last = s.t;
        *modes.entry(s.mode).or_default() += 1;
        if let Some(g) = &s.gt {
            gt.push(s.t, g);
        }
    }
    let st = r.stats();
    let t0 = first.unwrap_or(0.0);
    let names = r.column_names();
    let mut found = Vec::new();
    let mut missing = Vec::new();
    for (group, present) in [
        ("vdes.*", s.has_vdes),
        ("contact.*", r.contact_frames().next().is_some()),
        ("mode", r.has_mode()),
        ("ft.*", r.has_ft()),
        ("gt.f*", r.has_ground_truth()),
        ("gt.link", names.iter().any(|n| n == "gt.link")),
        ("gt.label", names.iter().any(|n| n == "gt.label")),
    ] {
        if present { found.push(group.to_string()) } else { missing.push(group.to_string()) }
    }
    let has_gt = r.has_ground_truth();
    let cols = gt.finish();
    let mut gt_links = BTreeMap::new();
    for c in &cols {
        *gt_links.entry(c.link.clone()).or_default() += 1;
    }
    let peaks = cols.iter().map(|c| c.peak);
    let range = if cols.is_empty() {
        None
    } else {
        Some([peaks.clone().fold(f64::INFINITY, f64::min), peaks.fold(0.0, f64::max)])
    };
    let n = st.rows.max(1) as f64;
    Ok(LogInfo {
        file: path,
        ticks: st.rows,
        duration_s: last - t0,
        rate_hz: if last > t0 { (st.rows - 1) as f64 / (last - t0) } else { 0.0 },
        min_dt_s: if min_dt.is_finite() { min_dt } else { 0.0 },
        max_dt_s: max_dt,
        columns: names.len(),
        found,
        missing,
        ignored: names.iter().enumerate().filter(|&(c, _)| !r.reads_column(c)).map(|(_, n)| n.clone()).collect(),
        modes: modes.into_iter().map(|(m, k)| (m.as_str().to_string(), k as f64 / n)).collect(),
        dropout_rows: st.nonfinite_rows,
        gaps: st.gaps,
        normalised_quaternions: st.normalised_quaternions,
        gt_collisions: has_gt.then_some(cols.len()),
        gt_links,
        gt_peak_range_n: range,
    })
}

impl LogInfo {
    /// Human-readable report.
    pub fn to_text(&self) -> String {
        let mut o = String::new();
        let _ = writeln!(o, "{}", self.file);
        let _ = writeln!(
            o,
            "  {:.2} s, {} ticks, {:.1} Hz (dt {:.3}..{:.3} ms)",
            self.duration_s,
            self.ticks,
            self.rate_hz,
            self.min_dt_s * 1e3,
            self.max_dt_s * 1e3
        );
        let _ =
            writeln!(o, "  columns: {}; found {}; missing {}", self.columns, list(&self.found), list(&self.missing));
        if !self.ignored.is_empty() {
            let _ = writeln!(o, "  ignored: {}", self.ignored.join(", "));
        }
        let modes: Vec<String> = self
            .modes
            .iter()
            .map(|(m, f)| format!("{} {:.1} %", if m.is_empty() { "(none)" } else { m }, f * 100.0))
            .collect();
        let _ = writeln!(o, "  modes: {}", modes.join(", "));
        let _ = writeln!(
            o,
            "  dropout rows: {}, time gaps: {}, normalised quaternions: {}",
            self.dropout_rows, self.gaps, self.normalised_quaternions
        );
        match self.gt_collisions {
            None => {
                let _ = writeln!(o, "  ground truth: none");
            }
            Some(n) => {
                let links: Vec<String> = self.gt_links.iter().map(|(l, k)| format!("{l} x{k}")).collect();
                let range = self.gt_peak_range_n.map_or(String::new(), |[a, b]| format!(", peaks {a:.1}..{b:.1} N"));
                let _ = writeln!(o, "  ground truth: {n} collisions{range}; links: {}", links.join(", "));
            }
        }
        o
    }
}

fn list(v: &[String]) -> String {
    if v.is_empty() { "-".into() } else { v.join(" ") }
}
