//! `bumper tune`: thresholds chosen from data instead of by hand.
//!
//! The thesis tunes its thresholds by hand, "as low as possible with no false positives or
//! negatives" on a tuning set (Appendix D-4-2/D-4-3). Automatically, per mode and force
//! component: the lowest constant threshold that the filtered force `F'` of any hypothesis never
//! reaches on the tuning logs' collision-free ticks — the largest |F'_i| there — times a margin
//! (default 1.25). Collision-free: outside every ground-truth collision widened by `pre` before
//! and `post` after (the band-pass rings for ~T_no2peaks after a push, which the time-span
//! detector already treats as the same collision), and after the detector's warm-up.
//! Isolation thresholds: the thesis sets them "such that none of the base pushes are detected"
//! (D-4-3) as arm collisions; when base pushes are much stronger than arm pushes (as in bumper's
//! world) that leaves no arm collision isolated, so instead the thresholds maximise the balanced
//! isolation accuracy (mean of base and arm accuracy) over the tuning collisions' peak
//! band-passed |τ̂'_j|, by coordinate search over the observed peaks (times the margin).
//! With `isolation.method = "residual_chain"` a joint's threshold only has to say whether the
//! joint responded, ruling out the groups proximal to it
//! ([`bumper_pipeline::isolate::IsolationMethod::ResidualChain`]): the same rule as for the
//! forces, the lowest threshold no tuning collision on a group it rules out reaches — the
//! largest peak |τ̂'_j| of those collisions — times the margin (a joint that rules out no group
//! with a tuning collision keeps its threshold).

use crate::batch::LogSource;
use crate::runner::RunError;
use crate::stats::Welford;
use bumper_dynamics::Model;
use bumper_io::{GtIntervals, ReadOptions};
use bumper_pipeline::pipeline::{Mode, Pipeline, PipelineConfig};
use serde::Serialize;

/// Options of the tuning.
#[derive(Clone, Debug)]
pub struct TuneOptions {
    /// Factor on the largest collision-free |F'| (> 1).
    pub margin: f64,
    /// Excluded before a true collision's start (s).
    pub pre: f64,
    /// Excluded after a true collision's end (s).
    pub post: f64,
    /// Ground truth threshold (N).
    pub gt_threshold: f64,
    /// Minimum threshold (N), so that a mode barely seen in the logs is not tuned to ~0.
    pub floor: f64,
}

impl Default for TuneOptions {
    fn default() -> Self {
        TuneOptions { margin: 1.25, pre: 0.3, post: 2.5, gt_threshold: 1.0, floor: 0.3 }
    }
}

/// What the tuning logs showed, per mode (stance, arm motion, trot) and component.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TuneStats {
    /// Largest collision-free |F'| over the hypotheses (N).
    pub quiet_max: [[f64; 3]; 3],
    /// Collision-free ticks seen.
    pub quiet_ticks: [u64; 3],
    /// Std of F' on collision-free ticks (N), for the report.
    #[serde(skip)]
    pub quiet_std: [[Welford; 3]; 3],
    /// Per isolation joint: largest band-passed |τ̂'| during collisions on the default group.
    pub iso_default_max: Vec<f64>,
    /// Collisions on the default group seen.
    pub default_collisions: usize,
    /// Per true collision with a known body group: (on the default group, peak band-passed |τ̂'|
    /// per isolation joint from its start to 0.5 s after its end).
    #[serde(skip)]
    pub iso_peaks: Vec<(bool, Vec<f64>)>,
    /// The body group of each of `iso_peaks` (index into the isolation stage's group names).
    #[serde(skip)]
    pub iso_groups: Vec<usize>,
}

impl TuneStats {
    fn merge(&mut self, o: &TuneStats) {
        for m in 0..3 {
            for j in 0..3 {
                self.quiet_max[m][j] = self.quiet_max[m][j].max(o.quiet_max[m][j]);
                self.quiet_std[m][j].merge(&o.quiet_std[m][j]);
            }
            self.quiet_ticks[m] += o.quiet_ticks[m];
        }
        if self.iso_default_max.len() < o.iso_default_max.len() {
            self.iso_default_max.resize(o.iso_default_max.len(), 0.0);
        }
        for (a, b) in self.iso_default_max.iter_mut().zip(&o.iso_default_max) {
            *a = a.max(*b);
        }
        self.default_collisions += o.default_collisions;
        self.iso_peaks.extend(o.iso_peaks.iter().cloned());
        self.iso_groups.extend(&o.iso_groups);
    }
}

fn mode_index(m: Mode) -> usize {
    match m {
        Mode::Stance => 0,
        Mode::ArmMotion => 1,
        Mode::Trot => 2,
    }
}

/// Collects the statistics of one log (two passes: ground-truth intervals first, then the
/// pipeline; both streaming).
pub fn collect(
    src: &LogSource,
    model: &Model,
    cfg: &PipelineConfig,
    read: &ReadOptions,
    opts: &TuneOptions,
    group_of: &dyn Fn(&str) -> Option<usize>,
    default_group: usize,
) -> Result<TuneStats, RunError> {
    // Pass 1: the true collisions.
    let mut r = src.open(model, read)?;
    let mut s = r.new_sample(model);
    let mut gt = GtIntervals::new(opts.gt_threshold, 0.1);
    while r.next_into(&mut s)? {
        if let Some(g) = &s.gt {
            gt.push(s.t, g);
        }
    }
    let gts = gt.finish();
    // Pass 2: the pipeline's filtered forces and the band-passed isolation torques.
    let mut r = src.open(model, read)?;
    let has_mode = r.has_mode();
    let mut pipe = Pipeline::new(cfg, model)?;
    let mut contacts = crate::runner::ContactMap::new(&r, cfg);
    // The isolation stage's own band-passed joint torques (one per configured joint).
    let n_iso = cfg.isolation.thresholds.len();
    let mut st = TuneStats { iso_default_max: vec![0.0; n_iso], ..Default::default() };
    let mut t0 = None;
    let groups: Vec<Option<usize>> = gts.iter().map(|g| group_of(&g.link)).collect();
    let default_gts: Vec<bool> = groups.iter().map(|g| *g == Some(default_group)).collect();
    let mut peaks: Vec<Vec<f64>> = gts.iter().map(|_| vec![0.0; n_iso]).collect();
    st.default_collisions = default_gts.iter().filter(|d| **d).count();
    let mut gi = 0;
    while r.next_into(&mut s)? {
        let contact = contacts.apply(&s.contact);
        pipe.step(&crate::runner::tick_input(&s, contact, has_mode));
        let t = s.t;
        let start = *t0.get_or_insert(t);
        while gi < gts.len() && gts[gi].end + opts.post < t {
            gi += 1;
        }
        // Inside (or near) a true collision?
        let near = gts[gi.min(gts.len())..].iter().take(2).any(|g| t >= g.start - opts.pre && t <= g.end + opts.post);
        let inside_default =
            gts.iter().zip(&default_gts).skip(gi).take(2).any(|(g, d)| *d && t >= g.start && t <= g.end + 0.5);
        let iso = pipe.isolation_torques();
        if inside_default {
            for (mx, y) in st.iso_default_max.iter_mut().zip(iso) {
                *mx = mx.max(y.abs());
            }
        }
        for c in gi..gts.len().min(gi + 2) {
            if t >= gts[c].start && t <= gts[c].end + 0.5 {
                for (p, y) in peaks[c].iter_mut().zip(iso) {
                    *p = p.max(y.abs());
                }
            }
        }
        if near || t - start < cfg.detector.warmup || s.flags.nonfinite {
            continue;
        }
        let m = mode_index(pipe.mode());
        st.quiet_ticks[m] += 1;
        // The hypotheses whose detection counts (PipelineConfig::detect).
        for (_, o) in pipe.outputs().iter().enumerate().filter(|(h, _)| cfg.detect.get(*h).copied().unwrap_or(true)) {
            for j in 0..3 {
                let x = o.filtered[j];
                if x.is_finite() {
                    st.quiet_max[m][j] = st.quiet_max[m][j].max(x.abs());
                    st.quiet_std[m][j].push(x);
                }
            }
        }
    }
    for ((d, p), g) in default_gts.into_iter().zip(peaks).zip(groups) {
        if let Some(g) = g {
            st.iso_peaks.push((d, p));
            st.iso_groups.push(g);
        }
    }
    Ok(st)
}

/// Isolation accuracy of thresholds `thr` on the collisions' peaks: a collision is put on the
/// arm groups when any joint's peak exceeds its threshold, else on the default group.
fn iso_accuracy(peaks: &[(bool, Vec<f64>)], thr: &[f64]) -> f64 {
    let ok = peaks.iter().filter(|(on_default, p)| p.iter().zip(thr).any(|(x, t)| x > t) != *on_default).count();
    ok as f64 / peaks.len().max(1) as f64
}

/// Thresholds maximising the isolation accuracy (balanced over default-group and other
/// collisions), by coordinate search over the observed peaks, from `start`.
fn tune_isolation(peaks: &[(bool, Vec<f64>)], start: &[f64], margin: f64) -> Vec<f64> {
    let (def, other): (Vec<_>, Vec<_>) = peaks.iter().cloned().partition(|(d, _)| *d);
    let score = |thr: &[f64]| {
        if def.is_empty() || other.is_empty() {
            iso_accuracy(peaks, thr)
        } else {
            0.5 * (iso_accuracy(&def, thr) + iso_accuracy(&other, thr))
        }
    };
    let mut thr = start.to_vec();
    let mut best = score(&thr);
    for _round in 0..4 {
        let mut improved = false;
        for j in 0..thr.len() {
            let mut cands: Vec<f64> = peaks.iter().map(|(_, p)| p[j] * margin).collect();
            cands.push(f64::INFINITY);
            for c in cands {
                let old = thr[j];
                thr[j] = c;
                let s = score(&thr);
                if s > best + 1e-12 {
                    best = s;
                    improved = true;
                } else {
                    thr[j] = old;
                }
            }
        }
        if !improved {
            break;
        }
    }
    // An "infinite" threshold (joint never used) is written as a large finite value.
    thr.iter().map(|t| if t.is_finite() { *t } else { 1e6 }).collect()
}

/// The tuned values.
#[derive(Clone, Debug, Serialize)]
pub struct Tuned {
    /// Thresholds per mode (stance, arm motion, trot), x/y/z (N); `None`: mode not seen, kept.
    pub thresholds: [Option<[f64; 3]>; 3],
    /// Isolation thresholds in configuration order; `None` when no default-group collision was
    /// seen (kept).
    pub isolation: Option<Vec<f64>>,
    /// Isolation accuracy on the tuning collisions before and after (balanced).
    pub isolation_accuracy: (f64, f64),
    /// With the chain rule: the tuning collisions it wrongly rules out (their own group ruled out
    /// by a joint), with the configured and with the tuned thresholds.
    pub wrongly_ruled_out: Option<(usize, usize)>,
    /// The statistics they come from.
    pub stats: TuneStats,
}

/// Collisions whose own group a joint crossing its threshold `thr` rules out (`rules_out[j]`:
/// bit g set when joint j's response rules out group g).
fn wrongly_ruled_out(st: &TuneStats, rules_out: &[u64], thr: &[f64]) -> usize {
    st.iso_peaks
        .iter()
        .zip(&st.iso_groups)
        .filter(|((_, p), g)| p.iter().zip(thr).zip(rules_out).any(|((x, t), m)| x > t && m & (1 << **g) != 0))
        .count()
}

/// The chain rule's thresholds: per joint, the margin times the largest peak of the collisions
/// on a group it rules out; joints that rule out no such collision keep `start`.
fn tune_chain(st: &TuneStats, rules_out: &[u64], start: &[f64], margin: f64) -> Vec<f64> {
    (0..start.len())
        .map(|j| {
            let m = rules_out.get(j).copied().unwrap_or(0);
            st.iso_peaks
                .iter()
                .zip(&st.iso_groups)
                .filter(|(_, g)| m & (1 << **g) != 0)
                .map(|((_, p), _)| p[j] * margin)
                .reduce(f64::max)
                .unwrap_or(start[j])
        })
        .collect()
}

/// Merges per-log statistics and applies the rule; `iso_start` are the configured isolation
/// thresholds; `chain`: the isolation stage's [`bumper_pipeline::isolate::Isolator::rules_out`]
/// when its method is the chain rule (its thresholds are then tuned by `tune_chain`).
pub fn choose(stats: &[TuneStats], opts: &TuneOptions, iso_start: &[f64], chain: Option<&[u64]>) -> Tuned {
    let mut all = TuneStats::default();
    for s in stats {
        all.merge(s);
    }
    let thresholds = [0, 1, 2]
        .map(|m| (all.quiet_ticks[m] > 400).then(|| all.quiet_max[m].map(|x| (x * opts.margin).max(opts.floor))));
    let before = iso_accuracy(&all.iso_peaks, iso_start);
    let (isolation, wrongly) = match chain {
        Some(rules_out) => {
            let t = tune_chain(&all, rules_out, iso_start, opts.margin);
            let w = (wrongly_ruled_out(&all, rules_out, iso_start), wrongly_ruled_out(&all, rules_out, &t));
            ((!all.iso_peaks.is_empty()).then_some(t), Some(w))
        }
        None => (
            (all.default_collisions > 0 && all.iso_peaks.len() > all.default_collisions)
                .then(|| tune_isolation(&all.iso_peaks, iso_start, opts.margin)),
            None,
        ),
    };
    let after = isolation.as_ref().map_or(before, |t| iso_accuracy(&all.iso_peaks, t));
    Tuned { thresholds, isolation, isolation_accuracy: (before, after), wrongly_ruled_out: wrongly, stats: all }
}

/// What [`tune_logs`] gives.
#[derive(Debug)]
pub struct TuneRun {
    /// The tuned values; `None` when no tuning log could be read.
    pub tuned: Option<Tuned>,
    /// The isolation default group (the base), whose collisions tune the isolation.
    pub default_group: String,
    /// Logs whose statistics were collected.
    pub logs: usize,
    /// Logs that failed, with why.
    pub failures: Vec<(String, RunError)>,
    /// [`bumper_pipeline::isolate::Isolator::rules_out`] when the isolation method is the chain
    /// rule (what [`choose`] takes to tune its thresholds), else `None`.
    pub chain: Option<Vec<u64>>,
}

/// [`collect`] over `sources` on all cores, then [`choose`] from the configured isolation
/// thresholds.
pub fn tune_logs(
    sources: &[LogSource],
    model: &Model,
    cfg: &PipelineConfig,
    read: &ReadOptions,
    opts: &TuneOptions,
) -> TuneRun {
    let bodies = crate::metrics::BodyMap::new(model, &cfg.isolation);
    let default_group = bodies.default_group().to_string();
    // The isolation stage's group indices (the configuration was validated by the caller; an
    // invalid one fails in `collect` with the pipeline's own error).
    let isolator = bumper_pipeline::isolate::Isolator::new(&cfg.isolation, model).ok();
    let names: Vec<String> = isolator.as_ref().map_or_else(Vec::new, |i| i.group_names().to_vec());
    let chain = isolator
        .as_ref()
        .filter(|_| cfg.isolation.method == bumper_pipeline::isolate::IsolationMethod::ResidualChain)
        .map(|i| i.rules_out().to_vec());
    let index = |name: &str| names.iter().position(|n| n == name);
    let group_of = |link: &str| bodies.group_of(link).and_then(index);
    let default_index = index(&default_group).unwrap_or(usize::MAX);
    let results = crate::batch::par_map(sources, 0, |s| collect(s, model, cfg, read, opts, &group_of, default_index));
    let mut stats = Vec::new();
    let mut failures = Vec::new();
    for (s, r) in sources.iter().zip(results) {
        let r = r.unwrap_or_else(|| {
            Err(RunError::Write { file: s.name().into(), source: std::io::Error::other("worker thread failed") })
        });
        match r {
            Ok(st) => stats.push(st),
            Err(e) => failures.push((s.name().to_string(), e)),
        }
    }
    let tuned = (!stats.is_empty()).then(|| choose(&stats, opts, &cfg.isolation.thresholds, chain.as_deref()));
    TuneRun { tuned, default_group, logs: stats.len(), failures, chain }
}
