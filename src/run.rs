//! `bumper run` and the demo: the composed pipeline over logs.

use anyhow::Result;
use bumper_dynamics::Model;
use bumper_io::{GtCollision, GtIntervals, LogReader};
use bumper_pipeline::pipeline::{CollisionEvent, Mode as PMode, ModeRule, Pipeline, PipelineConfig, TickInput};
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

/// Runs the pipeline over one log; with `timeseries`, writes one CSV row per tick.
pub fn run_log(
    mut reader: LogReader,
    model: &Model,
    cfg: &PipelineConfig,
    mut timeseries: Option<&mut dyn Write>,
) -> Result<LogResult> {
    let mut s = reader.new_sample(model);
    let mut pipe = Pipeline::new(cfg, model)?;
    let mut rule = ModeRule::anymal_kinova(model, cfg.ts).ok();
    let has_mode = reader.has_mode();
    let mut gt = GtIntervals::new(1.0, 0.1);
    let mut events = Vec::new();
    let names: Vec<String> = cfg.wrench.hypotheses.iter().map(|h| h.name.clone()).collect();
    if let Some(w) = timeseries.as_mut() {
        let mut h = String::from("t,mode,collision,body");
        for n in &names {
            for q in ["f", "filt", "b"] {
                for a in ["x", "y", "z"] {
                    h.push_str(&format!(",{n}.{q}{a}"));
                }
            }
            h.push_str(&format!(",{n}.phase,{n}.epsilon,{n}.fc"));
        }
        writeln!(w, "{h}")?;
    }
    while reader.next_into(&mut s)? {
        // The log's mode column, or the documented rule (contacts, arm commands) without one.
        let mode = match s.mode {
            bumper_io::Mode::ArmMotion => PMode::ArmMotion,
            bumper_io::Mode::Trot => PMode::Trot,
            bumper_io::Mode::Stance => PMode::Stance,
            bumper_io::Mode::Unknown if has_mode => PMode::Stance,
            bumper_io::Mode::Unknown => match rule.as_mut() {
                Some(r) => r.step(&s.contact, if s.has_vdes { &s.vdes } else { &[] }),
                None => PMode::Stance,
            },
        };
        pipe.step(&TickInput {
            t: s.t,
            q: &s.q,
            v: &s.v,
            tau: &s.tau,
            contact: &s.contact,
            mode,
            ft: s.ft.as_ref(),
            gap: s.flags.gap,
        });
        if let Some(w) = timeseries.as_mut() {
            let out = pipe.outputs();
            let mut row = format!(
                "{},{},{},{}",
                s.t,
                match mode {
                    PMode::Stance => "stance",
                    PMode::ArmMotion => "arm_motion",
                    PMode::Trot => "trot",
                },
                u8::from(out.iter().any(|o| o.detection.collision)),
                pipe.isolated_body().map_or("", |b| pipe.body_names()[b].as_str())
            );
            for o in out {
                for v in o.force.iter().chain(&o.filtered).chain(&o.threshold) {
                    row.push_str(&format!(",{v:.5}"));
                }
                row.push_str(&format!(
                    ",{},{:.4},{:.4}",
                    o.detection.phase, o.detection.epsilon, o.identification.magnitude
                ));
            }
            writeln!(w, "{row}")?;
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
