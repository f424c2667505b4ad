//! Markdown reports: `report.md` of `bumper eval`, the comparison tables of `bumper compare`.

use crate::metrics::{Evaluation, Metrics};
use crate::stats::Summary;
use std::fmt::Write;

fn pct(x: Option<f64>) -> String {
    x.map_or("–".into(), |v| format!("{:.1} %", 100.0 * v))
}

fn num(x: Option<f64>, unit: &str) -> String {
    x.map_or("–".into(), |v| format!("{v:.1}{unit}"))
}

fn med(s: &Summary, unit: &str) -> String {
    num(s.median, unit)
}

/// The cells both tables share: N, FP, success, success at onset, precision, and the medians of delay,
/// time-span error, identification error, raw observer error (like for like) and the thesis's
/// baseline's error (the observer force unfiltered but while trotting).
fn cells(m: &Metrics) -> [String; 10] {
    [
        m.collisions.to_string(),
        m.false_positives.to_string(),
        pct(m.success_rate),
        pct(m.onset_success_rate),
        pct(m.precision),
        med(&m.delay_ms, " ms"),
        med(&m.time_span_error_pct, " %"),
        med(&m.force_error_pct, " %"),
        med(&m.raw_force_error_pct, " %"),
        med(&m.observer_force_error_pct, " %"),
    ]
}

/// One row of the per-scenario table.
fn row(name: &str, m: &Metrics) -> String {
    format!(
        "| {name} | {} | {} | {} | {} | {} | {} |",
        cells(m).join(" | "),
        med(&m.force_rise_pct, " %"),
        pct(m.isolation_accuracy),
        pct(m.false_alarm_time),
        m.noise_n.iter().map(|x| num(*x, "")).collect::<Vec<_>>().join(" / "),
        num(m.offset_n, ""),
    )
}

const HEADER: &str = "| scenario | N | FP | success | success at onset | precision | delay (median) | time-span error | identification error | raw observer error | thesis's baseline error | force rise at detection | isolation | false-alarm time | noise x/y/z (N) | static offset (N) |\n\
|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|";

/// `report.md` of an evaluation: what was run, the metrics per scenario, every missed collision
/// and every false positive.
pub fn eval_report(ev: &Evaluation, title: &str, context: &[String]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# {title}\n");
    for c in context {
        let _ = writeln!(s, "- {c}");
    }
    let _ = writeln!(s, "\n## Metrics (Paper 1 Sec. VI, Paper 2 Sec. IV)\n");
    let _ = writeln!(s, "{HEADER}");
    for (k, m) in &ev.scenarios {
        let _ = writeln!(s, "{}", row(k, m));
    }
    let _ = writeln!(s, "{}", row("**all**", &ev.overall));
    let o = &ev.overall;
    let _ = writeln!(
        s,
        "\nOverall: delay median {} / mean {} / p90 {}; identification error median {} / mean {} / p90 {}; \
         precision TP/(TP+FP) {}; isolation accuracy default group vs the others {}; {} ticks, {} per pipeline tick.\n",
        med(&o.delay_ms, " ms"),
        num(o.delay_ms.mean, " ms"),
        num(o.delay_ms.p90, " ms"),
        med(&o.force_error_pct, " %"),
        num(o.force_error_pct.mean, " %"),
        num(o.force_error_pct.p90, " %"),
        pct(o.precision_tp),
        pct(o.isolation_accuracy_default),
        o.ticks,
        num(o.cpu_us_per_tick, " µs"),
    );
    let _ = writeln!(
        s,
        "Definitions: success = (N − N_FN)/N, a collision detected when an event overlaps it; success at onset: \
         the same without the collisions whose every overlapping event started before them (an event still running \
         from earlier); precision = N/(N + N_FP); delay = detected − true start; \
         identification error = |peak |F_c| − true peak| / true peak; raw observer error: the same with the \
         wrench estimate's |F_ext|; time-span error = |span/true span − 1|; force rise = |F_gt| at detection / \
         true peak; noise = std of the arm hypothesis's force between collisions; static offset = per log the magnitude \
         of its mean there, median over the logs.\n"
    );
    let missed: Vec<_> = ev.collisions.iter().filter(|c| !c.detected).collect();
    let _ = writeln!(s, "## Missed collisions ({})\n", missed.len());
    if !missed.is_empty() {
        let _ = writeln!(s, "| log | label | start (s) | end (s) | peak (N) | link |\n|---|---|---:|---:|---:|---|");
        for c in missed {
            let _ = writeln!(
                s,
                "| {} | {} | {:.2} | {:.2} | {:.1} | {} |",
                c.file, c.label, c.start, c.end, c.peak, c.link
            );
        }
    }
    let _ = writeln!(s, "\n## False positives ({})\n", ev.false_positives.len());
    if !ev.false_positives.is_empty() {
        let _ = writeln!(s, "| log | start (s) | end (s) | body | peak |F_c| (N) |\n|---|---:|---:|---|---:|");
        for f in &ev.false_positives {
            let _ = writeln!(s, "| {} | {:.2} | {:.2} | {} | {:.1} |", f.file, f.start, f.end, f.body, f.peak_force);
        }
    }
    s
}

/// A compact text table of the metrics per scenario (what `demo` and `eval` print).
pub fn text_table(ev: &Evaluation) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<20} {:>4} {:>4} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "scenario",
        "N",
        "FP",
        "success",
        "onset",
        "precision",
        "delay",
        "span err",
        "id. err",
        "raw err",
        "MBO err",
        "isolation",
        "alarm"
    );
    let line = |name: &str, m: &Metrics| {
        let c = cells(m);
        format!(
            "{:<20} {:>4} {:>4} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
            name,
            c[0],
            c[1],
            c[2],
            c[3],
            c[4],
            c[5],
            c[6],
            c[7],
            c[8],
            c[9],
            pct(m.isolation_accuracy),
            pct(m.false_alarm_time)
        )
    };
    for (k, m) in &ev.scenarios {
        let _ = writeln!(s, "{}", line(k, m));
    }
    let _ = writeln!(s, "{}", line("all", &ev.overall));
    s
}

/// One method's results in a comparison.
pub struct MethodResult<'a> {
    /// Method label.
    pub name: String,
    /// Its evaluation.
    pub eval: &'a Evaluation,
}

/// The comparison tables: Paper 1 Table II's layout (methods as rows: noise, delay, error,
/// success, precision, CPU time) overall, and Paper 2 Table II's (scenarios as rows) per method.
pub fn compare_report(methods: &[MethodResult], context: &[String]) -> String {
    let mut s = String::from("# Method comparison\n\n");
    for c in context {
        let _ = writeln!(s, "- {c}");
    }
    let _ = writeln!(s, "\n## All collisions (layout of Paper 1 Table II)\n");
    let _ = writeln!(
        s,
        "| method | noise x/y/z (N) | delay median (ms) | delay p90 (ms) | identification error median | raw error median | thesis's baseline error median | time-span error median | success | success at onset | precision | FP | CPU per tick |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for m in methods {
        let o = &m.eval.overall;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            m.name,
            o.noise_n.iter().map(|x| num(*x, "")).collect::<Vec<_>>().join(" / "),
            num(o.delay_ms.median, ""),
            num(o.delay_ms.p90, ""),
            med(&o.force_error_pct, " %"),
            med(&o.raw_force_error_pct, " %"),
            med(&o.observer_force_error_pct, " %"),
            med(&o.time_span_error_pct, " %"),
            pct(o.success_rate),
            pct(o.onset_success_rate),
            pct(o.precision),
            o.false_positives,
            num(o.cpu_us_per_tick, " µs"),
        );
    }
    for m in methods {
        let _ = writeln!(s, "\n## {} per scenario (layout of Paper 2 Table II)\n", m.name);
        let _ = writeln!(s, "{HEADER}");
        for (k, sm) in &m.eval.scenarios {
            let _ = writeln!(s, "{}", row(k, sm));
        }
        let _ = writeln!(s, "{}", row("**all**", &m.eval.overall));
    }
    s
}

/// A CSV field, quoted when it holds a comma, a quote or a line break (RFC 4180).
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

/// `collisions.csv` of an evaluation: one row per ground-truth collision (what was detected,
/// its delay and errors), then `false_positives.csv`'s rows: one per unmatched detection.
/// Empty cells where a value does not apply (an undetected collision has no delay).
pub fn collisions_csv(ev: &Evaluation) -> (String, String) {
    let opt = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v:.3}"));
    let mut c = String::from(
        "file,scenario,label,link,body_true,start_s,end_s,peak_n,detected,delay_ms,force_error_pct,\
         raw_force_error_pct,time_span_error_pct,force_rise_pct,body,observer_force_error_pct,carried\n",
    );
    for r in &ev.collisions {
        let fields = [
            csv_field(&r.file),
            csv_field(&r.scenario),
            csv_field(&r.label),
            csv_field(&r.link),
            csv_field(r.body_true.as_deref().unwrap_or("")),
            format!("{:.4}", r.start),
            format!("{:.4}", r.end),
            format!("{:.3}", r.peak),
            u8::from(r.detected).to_string(),
            opt(r.delay_ms),
            opt(r.force_error_pct),
            opt(r.raw_force_error_pct),
            opt(r.time_span_error_pct),
            opt(r.force_rise_pct),
            csv_field(r.body.as_deref().unwrap_or("")),
            opt(r.observer_force_error_pct),
            u8::from(r.carried).to_string(),
        ];
        c.push_str(&fields.join(","));
        c.push('\n');
    }
    let mut f = String::from("file,scenario,start_s,end_s,body,peak_force_n\n");
    for p in &ev.false_positives {
        let fields = [
            csv_field(&p.file),
            csv_field(&p.scenario),
            format!("{:.4}", p.start),
            format!("{:.4}", p.end),
            csv_field(&p.body),
            format!("{:.3}", p.peak_force),
        ];
        f.push_str(&fields.join(","));
        f.push('\n');
    }
    (c, f)
}

#[cfg(test)]
mod csv_tests {
    use super::*;
    use crate::metrics::{CollisionRecord, FalsePositive};

    #[test]
    fn collisions_csv_has_a_row_per_collision_and_quotes_labels() {
        let rec = CollisionRecord {
            file: "a.csv".into(),
            scenario: "stance".into(),
            label: "stance/push, \"hard\"".into(),
            start: 1.0,
            end: 2.5,
            peak: 30.0,
            link: "base".into(),
            detected: true,
            carried: false,
            delay_ms: Some(100.0),
            force_error_pct: Some(12.5),
            raw_force_error_pct: None,
            observer_force_error_pct: Some(20.0),
            time_span_error_pct: Some(3.0),
            force_rise_pct: Some(40.0),
            body_true: Some("base".into()),
            body: Some("base".into()),
        };
        let fp = FalsePositive {
            file: "a.csv".into(),
            scenario: "stance".into(),
            start: 5.0,
            end: 6.0,
            body: "arm".into(),
            peak_force: 9.0,
        };
        let ev = Evaluation { collisions: vec![rec.clone(), rec], false_positives: vec![fp], ..Default::default() };
        let (c, f) = collisions_csv(&ev);
        let lines: Vec<&str> = c.lines().collect();
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[0].split(',').count(), 17);
        assert_eq!(
            lines[1],
            "a.csv,stance,\"stance/push, \"\"hard\"\"\",base,base,1.0000,2.5000,30.000,1,100.000,12.500,,3.000,40.000,base,20.000,0"
        );
        assert_eq!(f.lines().nth(1), Some("a.csv,stance,5.0000,6.0000,arm,9.000"));
    }
}
