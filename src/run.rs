//! `bumper run` and the demo: the composed pipeline over logs.

use anyhow::Result;
use bumper_dynamics::Model;
use bumper_io::{GtCollision, GtIntervals, LogReader};
use bumper_pipeline::pipeline::{CollisionEvent, Mode as PMode, Pipeline, PipelineConfig, TickInput};
use std::io::Write;

/// What one log gave.
pub struct LogResult {
    /// Detected collisions (an ongoing one at the end of the log included).
    pub events: Vec<CollisionEvent>,
    /// Ground-truth collisions, when the log has ground truth.
    pub ground_truth: Option<Vec<GtCollision>>,
    /// Body group names (events index it).
    pub bodies: Vec<String>,
    /// Rows read.
    pub ticks: u64,
    /// Ticks skipped (non-finite inputs) and gaps.
    pub skipped: u64,
    /// Time gaps.
    pub gaps: u64,
}

/// Appends `x` with `decimals` fixed decimals (`0` for non-finite values, which the pipeline
/// does not emit). Much faster than `format!` for the per-tick CSV.
pub fn push_fixed(buf: &mut String, x: f64, decimals: u32) {
    let scale = 10f64.powi(decimals as i32);
    let y = (x * scale).round();
    if !y.is_finite() || y.abs() >= 9.0e18 {
        if x.is_finite() {
            buf.push_str(&format!("{x:e}"));
        } else {
            buf.push('0');
        }
        return;
    }
    let mut n = y as i64;
    if n < 0 {
        buf.push('-');
        n = -n;
    }
    let n = n as u64;
    let p = 10u64.pow(decimals);
    let (int, frac) = (n / p, n % p);
    let mut digits = [0u8; 20];
    let mut k = 0;
    let mut v = int;
    loop {
        digits[k] = b'0' + (v % 10) as u8;
        k += 1;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    for i in (0..k).rev() {
        buf.push(digits[i] as char);
    }
    if decimals > 0 {
        buf.push('.');
        let mut d = p / 10;
        while d > 0 {
            buf.push((b'0' + ((frac / d) % 10) as u8) as char);
            d /= 10;
        }
    }
}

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

/// Runs the pipeline over one log; with `timeseries`, writes one CSV row per tick.
pub fn run_log(
    mut reader: LogReader,
    model: &Model,
    cfg: &PipelineConfig,
    mut timeseries: Option<&mut dyn Write>,
) -> Result<LogResult> {
    let mut s = reader.new_sample(model);
    let mut pipe = Pipeline::new(cfg, model)?;
    let has_mode = reader.has_mode();
    let mut gt = GtIntervals::new(1.0, 0.1);
    let mut events = Vec::new();
    let names: Vec<String> = cfg.wrench.hypotheses.iter().map(|h| h.name.clone()).collect();
    if let Some(w) = timeseries.as_mut() {
        writeln!(w, "{}", timeseries_header(model, &names))?;
    }
    let mut row = String::with_capacity(4096);
    while reader.next_into(&mut s)? {
        // The log's mode column, or the configured rule (contacts, arm commands) without one.
        let mode = match s.mode {
            bumper_io::Mode::ArmMotion => Some(PMode::ArmMotion),
            bumper_io::Mode::Trot => Some(PMode::Trot),
            bumper_io::Mode::Stance => Some(PMode::Stance),
            bumper_io::Mode::Unknown if has_mode => Some(PMode::Stance),
            bumper_io::Mode::Unknown => None,
        };
        pipe.step(&TickInput {
            t: s.t,
            q: &s.q,
            v: &s.v,
            tau: &s.tau,
            vdes: if s.has_vdes { &s.vdes } else { &[] },
            contact: &s.contact,
            mode,
            ft: s.ft.as_ref(),
            gap: s.flags.gap,
        });
        if let Some(w) = timeseries.as_mut() {
            row.clear();
            push_fixed(&mut row, s.t, 4);
            let out = pipe.outputs();
            row.push(',');
            row.push_str(pipe.mode().name());
            row.push_str(if out.iter().any(|o| o.detection.collision) { ",1," } else { ",0," });
            row.push_str(pipe.isolated_body().map_or("", |b| pipe.body_names()[b].as_str()));
            for x in pipe.tau_ext().iter() {
                row.push(',');
                push_fixed(&mut row, *x, 4);
            }
            for o in pipe.outputs() {
                let id = &o.identification;
                for v in o.force.iter().chain(&o.filtered).chain(&o.threshold).chain(&id.f_dis).chain(&id.f_c) {
                    row.push(',');
                    push_fixed(&mut row, *v, 4);
                }
                row.push(',');
                row.push((b'0' + o.detection.phase) as char);
                row.push(',');
                push_fixed(&mut row, o.detection.epsilon, 4);
                row.push(',');
                push_fixed(&mut row, id.magnitude, 4);
                row.push_str(if o.rank_deficient { ",1" } else { ",0" });
            }
            row.push('\n');
            w.write_all(row.as_bytes())?;
        }
        if let Some(e) = pipe.take_event() {
            events.push(e);
        }
        if let Some(g) = &s.gt {
            gt.push(s.t, g);
        }
    }
    if let Some(e) = pipe.ongoing() {
        events.push(e);
    }
    let st = pipe.stats();
    Ok(LogResult {
        events,
        ground_truth: reader.has_ground_truth().then(|| gt.finish()),
        bodies: pipe.body_names().to_vec(),
        ticks: reader.stats().rows,
        skipped: st.skipped_nonfinite,
        gaps: st.gaps,
    })
}

/// `events.json`: `[{"start", "end", "body", "peak_force", "direction"}]`.
pub fn events_json(r: &LogResult) -> serde_json::Value {
    serde_json::Value::Array(
        r.events
            .iter()
            .map(|e| {
                serde_json::json!({
                    "start": e.start,
                    "end": e.end,
                    "body": r.bodies[e.body],
                    "peak_force": e.peak_force,
                    "direction": e.direction,
                })
            })
            .collect(),
    )
}
