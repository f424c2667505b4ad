//! The thesis's evaluation metrics (Paper 1 Sec. VI, Paper 2 Sec. IV) from detected events and
//! ground-truth collisions.
//!
//! Matching: a detected event matches a ground-truth collision when their intervals overlap; an
//! unmatched detection is a false positive, an unmatched collision a false negative. Per detected
//! collision (its matching events):
//! - delay = start of the first matching event − true start (ms);
//! - force error = |peak |F_c| − true peak| / true peak (Eq. (7) of Paper 1, Eq. (18) of the
//!   thesis), with the largest identified peak among the matching events; the *raw* error uses the
//!   peak |F_ext| of the observer's wrench instead (what identification improves on);
//! - time-span error = |span_hat / span − 1| with span_hat from the first start to the last end;
//! - force rise = |F_gt(t_det)| / |F_gt*| (how far the push had risen when it was detected);
//! - isolation: the first matching event's body vs the body group of `gt.link` (the group of the
//!   nearest joint carrying that link, the default group when none — the chain rule of isolation).
//!
//! Success rate = (N − N_FN) / N; precision = N / (N + N_FP) (the thesis's definition) and
//! precision_tp = TP / (TP + FP) with TP the matched events.
//!
//! Matching by overlap counts a collision as detected when an event that started before it
//! (an earlier collision's, still running, or a false start's) lasts into it; such a collision
//! is *carried*, and the onset success rate = (N − N_FN − N_carried) / N counts only the
//! collisions an event started for (bumper's addition: the thesis does not say how it matched).

use crate::runner::LogResult;
use crate::stats::{Summary, Welford};
use bumper_dynamics::{FrameKind, Model};
use bumper_pipeline::isolate::IsolationConfig;
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};

/// Maps URDF links to the isolation body groups.
#[derive(Clone, Debug)]
pub struct BodyMap {
    links: HashMap<String, String>,
    default_group: String,
}

impl BodyMap {
    /// From a model and the isolation configuration.
    pub fn new(model: &Model, iso: &IsolationConfig) -> BodyMap {
        let mut joint_group: HashMap<usize, &str> = HashMap::new();
        for g in &iso.groups {
            for j in &g.joints {
                if let Some(id) = model.joint_id(j) {
                    joint_group.insert(id, &g.name);
                }
            }
        }
        let mut links = HashMap::new();
        for f in model.frames.iter().filter(|f| f.kind == FrameKind::Link) {
            let mut j = f.parent_joint;
            let group = loop {
                if let Some(g) = joint_group.get(&j) {
                    break g.to_string();
                }
                if j == 0 {
                    break iso.default_group.clone();
                }
                j = model.joints[j].parent;
            };
            links.insert(f.name.clone(), group);
        }
        BodyMap { links, default_group: iso.default_group.clone() }
    }

    /// The group of a link (`None` for an unknown or empty name).
    pub fn group_of(&self, link: &str) -> Option<&str> {
        self.links.get(link).map(String::as_str)
    }

    /// The default group.
    pub fn default_group(&self) -> &str {
        &self.default_group
    }
}

/// One ground-truth collision and what the pipeline made of it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CollisionRecord {
    /// Log.
    pub file: String,
    /// Scenario (label prefix).
    pub scenario: String,
    /// Label.
    pub label: String,
    /// True start, end (s), peak (N), link.
    pub start: f64,
    /// True end (s).
    pub end: f64,
    /// True peak |F| (N).
    pub peak: f64,
    /// Link hit.
    pub link: String,
    /// Detected.
    pub detected: bool,
    /// Detected only by events that started before the collision did (its delay is negative):
    /// an event still running from earlier lasted into it.
    pub carried: bool,
    /// Delay (ms).
    pub delay_ms: Option<f64>,
    /// Identified peak error (%).
    pub force_error_pct: Option<f64>,
    /// Raw observer peak error (%): `peak_raw`, through identification's force low-pass when
    /// that is set (like for like with identification).
    pub raw_force_error_pct: Option<f64>,
    /// The thesis's baseline's peak error (%): `peak_observer`, the observer force unfiltered
    /// but while trotting (Paper 2 Sec. IV-B-3).
    pub observer_force_error_pct: Option<f64>,
    /// Time-span error (%).
    pub time_span_error_pct: Option<f64>,
    /// Force rise at detection (%).
    pub force_rise_pct: Option<f64>,
    /// Body group of the link.
    pub body_true: Option<String>,
    /// Isolated body.
    pub body: Option<String>,
}

/// A detection matching no collision.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FalsePositive {
    /// Log.
    pub file: String,
    /// Scenario of the log.
    pub scenario: String,
    /// Start, end (s).
    pub start: f64,
    /// End (s).
    pub end: f64,
    /// Isolated body.
    pub body: String,
    /// Peak |F_c| (N).
    pub peak_force: f64,
}

/// The metrics of a set of collisions (the JSON shape of `metrics.json`).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Metrics {
    /// N.
    pub collisions: usize,
    /// N − N_FN.
    pub detected: usize,
    /// N_FP.
    pub false_positives: usize,
    /// N_FN.
    pub false_negatives: usize,
    /// (N − N_FN) / N.
    pub success_rate: Option<f64>,
    /// Detected collisions that are [`CollisionRecord::carried`].
    pub carried: usize,
    /// (N − N_FN − N_carried) / N: the collisions an event started for.
    pub onset_success_rate: Option<f64>,
    /// N / (N + N_FP) (Paper 2 Sec. IV).
    pub precision: Option<f64>,
    /// TP / (TP + FP).
    pub precision_tp: Option<f64>,
    /// Detection delay (ms).
    pub delay_ms: Summary,
    /// Identified peak error (%).
    pub force_error_pct: Summary,
    /// Time-span error (%).
    pub time_span_error_pct: Summary,
    /// Force rise at detection (%).
    pub force_rise_pct: Summary,
    /// Std of each force component between collisions (N).
    pub noise_n: [Option<f64>; 3],
    /// Static offset (N): per log, the magnitude of the mean force between collisions (the same
    /// ticks and hypothesis as `noise_n`), the median over the logs — the quasi-static
    /// disturbance `F_dis` that identification removes (Paper 1 Sec. VI: ~7 N on the thesis's
    /// robot standing).
    pub offset_n: Option<f64>,
    /// Share of the collision-free time (after the warm-up, more than 2.5 s = T_no2peaks after
    /// any ground-truth force) flagged as in collision:
    /// detections that overlap no collision and the parts of long detections that outlast one.
    /// Success and precision count events, not their length; this shows a pipeline that flags
    /// most of the time.
    pub false_alarm_time: Option<f64>,
    /// Isolated body = true body group (fraction of detected collisions with a known link).
    pub isolation_accuracy: Option<f64>,
    /// The same, with only the default group (the base) told from the others (the arm), as in
    /// Paper 2, however finely the configuration splits the arm.
    pub isolation_accuracy_default: Option<f64>,
    /// Raw observer peak error (%), for comparison with identification: through its force
    /// low-pass when that is set, so that the two differ by `F_dis` only.
    pub raw_force_error_pct: Summary,
    /// The thesis's baseline's peak error (%): the conventional observer's force through
    /// Eq. (3), unfiltered but for the trotting low-pass (Paper 2 Sec. IV-B-3). Equal to
    /// `raw_force_error_pct` when identification's force low-pass is off.
    pub observer_force_error_pct: Summary,
    /// Ticks processed.
    pub ticks: u64,
    /// Mean wall time of one pipeline tick (µs).
    pub cpu_us_per_tick: Option<f64>,
}

/// The evaluation of a set of logs.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Evaluation {
    /// All collisions.
    pub overall: Metrics,
    /// Per scenario (label prefix).
    pub scenarios: BTreeMap<String, Metrics>,
    /// Every ground-truth collision.
    #[serde(skip)]
    pub collisions: Vec<CollisionRecord>,
    /// Every false positive.
    #[serde(skip)]
    pub false_positives: Vec<FalsePositive>,
}

#[derive(Default)]
struct Acc {
    records: Vec<CollisionRecord>,
    fp: usize,
    tp_events: usize,
    noise: [Welford; 3],
    /// Per log with collision-free ticks: |mean force| between collisions (N).
    offsets: Vec<f64>,
    quiet_ticks: u64,
    quiet_alarm_ticks: u64,
    ticks: u64,
    step_ns: u64,
}

fn ratio(a: usize, b: usize) -> Option<f64> {
    (b > 0).then(|| a as f64 / b as f64)
}

impl Acc {
    fn metrics(&self, default_group: &str) -> Metrics {
        let n = self.records.len();
        let det: Vec<&CollisionRecord> = self.records.iter().filter(|r| r.detected).collect();
        let nd = det.len();
        let col =
            |f: fn(&CollisionRecord) -> Option<f64>| Summary::of(&det.iter().filter_map(|r| f(r)).collect::<Vec<_>>());
        let iso: Vec<bool> = det.iter().filter_map(|r| Some(r.body_true.as_ref()? == r.body.as_ref()?)).collect();
        let iso_default: Vec<bool> = det
            .iter()
            .filter_map(|r| Some((r.body_true.as_ref()? == default_group) == (r.body.as_ref()? == default_group)))
            .collect();
        Metrics {
            collisions: n,
            detected: nd,
            false_positives: self.fp,
            false_negatives: n - nd,
            success_rate: ratio(nd, n),
            carried: det.iter().filter(|r| r.carried).count(),
            onset_success_rate: ratio(det.iter().filter(|r| !r.carried).count(), n),
            precision: ratio(n, n + self.fp),
            precision_tp: ratio(self.tp_events, self.tp_events + self.fp),
            delay_ms: col(|r| r.delay_ms),
            force_error_pct: col(|r| r.force_error_pct),
            time_span_error_pct: col(|r| r.time_span_error_pct),
            force_rise_pct: col(|r| r.force_rise_pct),
            noise_n: [0, 1, 2].map(|j| Some(self.noise[j].std()).filter(|x| x.is_finite())),
            offset_n: {
                let mut o = self.offsets.clone();
                o.sort_by(f64::total_cmp);
                crate::stats::quantile(&o, 0.5)
            },
            false_alarm_time: (self.quiet_ticks > 0).then(|| self.quiet_alarm_ticks as f64 / self.quiet_ticks as f64),
            isolation_accuracy: ratio(iso.iter().filter(|x| **x).count(), iso.len()),
            isolation_accuracy_default: ratio(iso_default.iter().filter(|x| **x).count(), iso_default.len()),
            raw_force_error_pct: col(|r| r.raw_force_error_pct),
            observer_force_error_pct: col(|r| r.observer_force_error_pct),
            ticks: self.ticks,
            cpu_us_per_tick: (self.ticks > 0).then(|| self.step_ns as f64 / self.ticks as f64 / 1e3),
        }
    }
}

/// Evaluates logs that have ground truth (logs without are ignored: the caller reports them).
pub fn evaluate(results: &[LogResult], bodies: &BodyMap) -> Evaluation {
    let mut overall = Acc::default();
    let mut per: BTreeMap<String, Acc> = BTreeMap::new();
    let mut fps = Vec::new();
    for r in results {
        let Some(gts) = &r.ground_truth else { continue };
        let log_scenario = r.scenario();
        let mut matched = vec![false; r.events.len()];
        for g in gts {
            let scenario = match g.label.split('/').next() {
                Some(s) if !s.is_empty() => s.to_string(),
                _ => log_scenario.clone(),
            };
            let hits: Vec<usize> = (0..r.events.len())
                .filter(|&i| r.events[i].event.start <= g.end && r.events[i].event.end >= g.start)
                .collect();
            for &i in &hits {
                matched[i] = true;
            }
            let first = hits.first().map(|&i| &r.events[i]);
            let last = hits.last().map(|&i| &r.events[i]);
            let peak = hits.iter().map(|&i| r.events[i].event.peak_force).fold(f64::NAN, f64::max);
            let raw = hits.iter().map(|&i| r.events[i].event.peak_raw).fold(f64::NAN, f64::max);
            let observer = hits.iter().map(|&i| r.events[i].event.peak_observer).fold(f64::NAN, f64::max);
            let span = g.end - g.start;
            let pct = |x: f64| (g.peak > 0.0 && x.is_finite()).then(|| 100.0 * (x - g.peak).abs() / g.peak);
            let rec = CollisionRecord {
                file: r.file.clone(),
                scenario: scenario.clone(),
                label: g.label.clone(),
                start: g.start,
                end: g.end,
                peak: g.peak,
                link: g.link.clone(),
                detected: first.is_some(),
                carried: !hits.is_empty() && hits.iter().all(|&i| r.events[i].event.start < g.start),
                delay_ms: first.map(|e| 1e3 * (e.event.start - g.start)),
                force_error_pct: first.and(pct(peak)),
                raw_force_error_pct: first.and(pct(raw)),
                observer_force_error_pct: first.and(pct(observer)),
                time_span_error_pct: match (first, last) {
                    (Some(a), Some(b)) if span > 0.0 => {
                        Some(100.0 * ((b.event.end - a.event.start) / span - 1.0).abs())
                    }
                    _ => None,
                },
                force_rise_pct: first.and_then(|e| {
                    (g.peak > 0.0 && e.gt_force_at_start.is_finite()).then(|| 100.0 * e.gt_force_at_start / g.peak)
                }),
                body_true: bodies.group_of(&g.link).map(str::to_string),
                body: first.map(|e| e.body.clone()),
            };
            for acc in [&mut overall, per.entry(scenario).or_default()] {
                acc.records.push(rec.clone());
            }
        }
        let tp = matched.iter().filter(|m| **m).count();
        let fp: Vec<FalsePositive> = r
            .events
            .iter()
            .zip(&matched)
            .filter(|(_, m)| !**m)
            .map(|(e, _)| FalsePositive {
                file: r.file.clone(),
                scenario: log_scenario.clone(),
                start: e.event.start,
                end: e.event.end,
                body: e.body.clone(),
                peak_force: e.event.peak_force,
            })
            .collect();
        for acc in [&mut overall, per.entry(log_scenario.clone()).or_default()] {
            acc.fp += fp.len();
            acc.tp_events += tp;
            for j in 0..3 {
                acc.noise[j].merge(&r.noise[j]);
            }
            let mean = r.noise.each_ref().map(|w| w.mean());
            if mean.iter().all(|m| m.is_finite()) {
                acc.offsets.push(mean.iter().map(|m| m * m).sum::<f64>().sqrt());
            }
            acc.ticks += r.ticks;
            acc.step_ns += r.step_ns;
            acc.quiet_ticks += r.quiet_ticks;
            acc.quiet_alarm_ticks += r.quiet_alarm_ticks;
        }
        fps.extend(fp);
    }
    Evaluation {
        overall: overall.metrics(bodies.default_group()),
        scenarios: per.iter().map(|(k, a)| (k.clone(), a.metrics(bodies.default_group()))).collect(),
        collisions: overall.records,
        false_positives: fps,
    }
}
