//! Figures like the thesis's, as SVG and PNG, with no system library: plotters' SVG backend and
//! its bitmap backend with the DejaVu Sans font embedded (registered at first use).
//!
//! - [`force_figure`]: estimated vs ground-truth collision-force magnitude with the detected
//!   intervals shaded (Fig. 4, Fig. E-6);
//! - [`filtered_figure`]: band-passed force components with ±thresholds and the detected
//!   start/end markers (Fig. 3, Fig. 10);
//! - [`lines_figure`]: several estimators' force magnitudes over one collision (Fig. 7);
//! - [`boxplot_figure`]: delay / error / time-span error per scenario and method (Figs. 6, 8, 9).

use crate::runner::{DetectedEvent, Trace};
use bumper_io::GtCollision;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::Once;

/// A figure could not be written.
#[derive(Debug, thiserror::Error)]
#[error("{file}: cannot draw the figure: {message}")]
pub struct PlotError {
    /// Output file.
    pub file: String,
    /// Cause.
    pub message: String,
}

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

const SIZE: (u32, u32) = (1100, 520);
const GT: RGBColor = RGBColor(20, 20, 20);
const EST: RGBColor = RGBColor(31, 119, 180);
const IDENT: RGBColor = RGBColor(214, 39, 40);
const AXES: [RGBColor; 3] = [RGBColor(31, 119, 180), RGBColor(44, 160, 44), RGBColor(214, 39, 40)];
const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

type DrawResult = Result<(), Box<dyn std::error::Error>>;

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A chart over time: caption, axes labelled with units, no minor grid.
fn time_chart<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, Shift>,
    title: &str,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    y_desc: &str,
) -> Result<Chart<'a, DB>, Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(y_desc)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    Ok(chart)
}

/// The legend box, upper right.
fn draw_legend<'a, DB: DrawingBackend + 'a>(chart: &mut Chart<'a, DB>) -> DrawResult
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// Draws with `f` into `<stem>.svg` and `<stem>.png`.
fn both(
    stem: &Path,
    f: impl Fn(&DrawingArea<SVGBackend, Shift>) -> DrawResult + Copy,
    g: impl Fn(&DrawingArea<BitMapBackend, Shift>) -> DrawResult,
) -> Result<(), PlotError> {
    register_font();
    let err =
        |p: &Path, e: Box<dyn std::error::Error>| PlotError { file: p.display().to_string(), message: e.to_string() };
    let with = |ext: &str| {
        let mut p = stem.as_os_str().to_owned();
        p.push(".");
        p.push(ext);
        std::path::PathBuf::from(p)
    };
    let svg = with("svg");
    {
        let root = SVGBackend::new(&svg, SIZE).into_drawing_area();
        f(&root).map_err(|e| err(&svg, e))?;
        root.present().map_err(|e| err(&svg, Box::new(e)))?;
    }
    let png = with("png");
    {
        let root = BitMapBackend::new(&png, SIZE).into_drawing_area();
        g(&root).map_err(|e| err(&png, e))?;
        root.present().map_err(|e| err(&png, Box::new(e)))?;
    }
    Ok(())
}

/// Indices of at most ~`max` evenly spaced samples.
fn stride(n: usize, max: usize) -> usize {
    n.div_ceil(max.max(1)).max(1)
}

/// Contiguous runs of finite points.
fn runs(t: &[f64], y: &[f32], step: usize) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for k in (0..t.len().min(y.len())).step_by(step) {
        if y[k].is_finite() {
            cur.push((t[k], f64::from(y[k])));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

fn range(vals: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-9 {
        hi = lo + 1.0;
    }
    let d = (hi - lo) * pad;
    (lo - d, hi + d)
}

/// Fig. 4 / E-6: |F_gt|, the arm hypothesis's wrench estimate |F_ext| and, during detected
/// collisions, the identified |F_c| of the isolated body's hypothesis; detected collisions shaded
/// red, true collisions grey.
pub fn force_figure(
    stem: &Path,
    title: &str,
    trace: &Trace,
    events: &[DetectedEvent],
    gts: &[GtCollision],
) -> Result<(), PlotError> {
    let ident: Vec<f32> = (0..trace.t.len())
        .map(|k| match trace.isolated.get(k) {
            Some(&h) if h >= 0 => trace.fc.get(h as usize).and_then(|v| v.get(k)).copied().unwrap_or(f32::NAN),
            _ => f32::NAN,
        })
        .collect();
    fn draw<DB: DrawingBackend>(
        root: &DrawingArea<DB, Shift>,
        title: &str,
        trace: &Trace,
        ident: &[f32],
        events: &[DetectedEvent],
        gts: &[GtCollision],
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let hyp = 0;
        root.fill(&WHITE)?;
        let t = &trace.t;
        let (t0, t1) = (
            t.first().copied().unwrap_or(0.0),
            t.last().copied().unwrap_or(1.0).max(t.first().copied().unwrap_or(0.0) + 1.0),
        );
        let (_, ymax) = range(trace.gt.iter().chain(&trace.force[hyp]).chain(ident).map(|&v| f64::from(v)), 0.08);
        // Headroom above the data for the five-entry legend (upper right), so that it hides none.
        let ymax = 1.4 * ymax;
        let mut chart = time_chart(root, title, t0..t1, 0.0..ymax, "force magnitude (N)")?;
        chart
            .draw_series(
                gts.iter().map(|g| {
                    Rectangle::new([(g.start, 0.0), (g.end, ymax)], RGBColor(150, 150, 150).mix(0.25).filled())
                }),
            )?
            .label("true collision")
            .legend(|(x, y)| Rectangle::new([(x, y - 6), (x + 20, y + 6)], RGBColor(150, 150, 150).mix(0.4).filled()));
        chart
            .draw_series(
                events.iter().map(|e| {
                    Rectangle::new([(e.event.start, 0.0), (e.event.end, ymax * 0.97)], IDENT.mix(0.15).filled())
                }),
            )?
            .label("detected collision")
            .legend(|(x, y)| Rectangle::new([(x, y - 6), (x + 20, y + 6)], IDENT.mix(0.3).filled()));
        let step = stride(t.len(), 4000);
        let mut first = true;
        for run in runs(t, &trace.gt, step) {
            let s = chart.draw_series(LineSeries::new(run, GT.stroke_width(2)))?;
            if std::mem::take(&mut first) {
                s.label("ground truth |F|")
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GT.stroke_width(2)));
            }
        }
        let mut first = true;
        for run in runs(t, &trace.force[hyp], step) {
            let s = chart.draw_series(LineSeries::new(run, EST.mix(0.8).stroke_width(1)))?;
            if std::mem::take(&mut first) {
                s.label(format!(
                    "wrench estimate |F_ext| ({} hypothesis)",
                    trace.hypotheses.first().map_or("", String::as_str)
                ))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], EST.stroke_width(2)));
            }
        }
        let mut first = true;
        for run in runs(t, ident, 1) {
            let s = chart.draw_series(LineSeries::new(run, IDENT.stroke_width(2)))?;
            if std::mem::take(&mut first) {
                s.label(if trace.fc_lowpass_hz > 0.0 {
                    format!("identified |F_c| = |F_ext - F_dis|, {} Hz low-pass (isolated body)", trace.fc_lowpass_hz)
                } else {
                    "identified |F_c| = |F_ext - F_dis| (isolated body)".to_string()
                })
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], IDENT.stroke_width(2)));
            }
        }
        draw_legend(&mut chart)?;
        Ok(())
    }
    both(stem, |r| draw(r, title, trace, &ident, events, gts), |r| draw(r, title, trace, &ident, events, gts))
}

/// Fig. 3 / 10: the band-passed force components of hypothesis `hyp` with ± thresholds and the
/// detected start (▲) and end (●) markers.
pub fn filtered_figure(
    stem: &Path,
    title: &str,
    trace: &Trace,
    hyp: usize,
    events: &[DetectedEvent],
) -> Result<(), PlotError> {
    fn draw<DB: DrawingBackend>(
        root: &DrawingArea<DB, Shift>,
        title: &str,
        trace: &Trace,
        hyp: usize,
        events: &[DetectedEvent],
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let t = &trace.t;
        let (t0, t1) = (
            t.first().copied().unwrap_or(0.0),
            t.last().copied().unwrap_or(1.0).max(t.first().copied().unwrap_or(0.0) + 1.0),
        );
        let f = &trace.filtered[hyp];
        let b = &trace.threshold[hyp];
        let (lo, hi) = range(
            f.iter()
                .flatten()
                .map(|&v| f64::from(v))
                .chain(b.iter().flatten().flat_map(|&v| [f64::from(v), -f64::from(v)])),
            0.05,
        );
        let mut chart = time_chart(root, title, t0..t1, lo..hi, "filtered force F' (N)")?;
        let step = stride(t.len(), 4000);
        for (j, name) in ["x", "y", "z"].iter().enumerate() {
            let c = AXES[j];
            let pts: Vec<(f64, f64)> = (0..t.len()).step_by(step).map(|k| (t[k], f64::from(f[j][k]))).collect();
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))?
                .label(format!("F'_{name}"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
            for sign in [1.0, -1.0] {
                let pts: Vec<(f64, f64)> =
                    (0..t.len()).step_by(step).map(|k| (t[k], sign * f64::from(b[j][k]))).collect();
                let s = chart.draw_series(DashedLineSeries::new(pts, 6, 4, c.mix(0.7).stroke_width(1)))?;
                if sign > 0.0 {
                    s.label(format!("±threshold b_{name}"))
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.mix(0.7).stroke_width(1)));
                }
            }
        }
        let at = |time: f64| -> (f64, f64) {
            let k = t.partition_point(|&x| x < time).min(t.len().saturating_sub(1));
            let v = (0..3).map(|j| f64::from(f[j][k])).fold(0.0, |a: f64, x| if x.abs() > a.abs() { x } else { a });
            (time, v)
        };
        chart
            .draw_series(events.iter().map(|e| TriangleMarker::new(at(e.event.start), 9, BLACK.filled())))?
            .label("detected start")
            .legend(|(x, y)| TriangleMarker::new((x + 10, y), 7, BLACK.filled()));
        chart
            .draw_series(events.iter().map(|e| Circle::new(at(e.event.end), 6, BLACK.filled())))?
            .label("detected end")
            .legend(|(x, y)| Circle::new((x + 10, y), 5, BLACK.filled()));
        draw_legend(&mut chart)?;
        Ok(())
    }
    both(stem, |r| draw(r, title, trace, hyp, events), |r| draw(r, title, trace, hyp, events))
}

/// One named series of a line figure.
pub struct Series<'a> {
    /// Legend.
    pub name: &'a str,
    /// Time (s).
    pub t: &'a [f64],
    /// Values.
    pub y: &'a [f32],
}

/// Fig. 7: several series over time (e.g. each estimator's |F_ext| over one collision), the first
/// drawn black and thick (the ground truth).
pub fn lines_figure(
    stem: &Path,
    title: &str,
    y_desc: &str,
    series: &[Series],
    window: (f64, f64),
) -> Result<(), PlotError> {
    fn draw<DB: DrawingBackend>(
        root: &DrawingArea<DB, Shift>,
        title: &str,
        y_desc: &str,
        series: &[Series],
        window: (f64, f64),
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let inside = |s: &Series| -> Vec<(f64, f64)> {
            s.t.iter()
                .zip(s.y)
                .filter(|(t, y)| **t >= window.0 && **t <= window.1 && y.is_finite())
                .map(|(t, y)| (*t, f64::from(*y)))
                .collect()
        };
        let all: Vec<Vec<(f64, f64)>> = series.iter().map(inside).collect();
        let (lo, hi) = range(all.iter().flatten().map(|p| p.1), 0.06);
        let mut chart = time_chart(root, title, window.0..window.1, lo.min(0.0)..hi, y_desc)?;
        // The reference (first series) is drawn last, on top.
        let mut order: Vec<_> = series.iter().zip(all).enumerate().collect();
        let first = 1.min(order.len());
        order.rotate_left(first);
        for (i, (s, pts)) in order {
            let style = if i == 0 { GT.stroke_width(3) } else { PALETTE[(i - 1) % PALETTE.len()].stroke_width(2) };
            chart
                .draw_series(LineSeries::new(pts, style))?
                .label(s.name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
        draw_legend(&mut chart)?;
        Ok(())
    }
    both(stem, |r| draw(r, title, y_desc, series, window), |r| draw(r, title, y_desc, series, window))
}

/// One box of a boxplot figure: a group on the x axis (e.g. a scenario), a method, its values.
pub struct BoxGroup {
    /// Category on the x axis.
    pub category: String,
    /// Method (colour, legend).
    pub method: String,
    /// Values.
    pub values: Vec<f64>,
}

/// Appends `f(record)` of every record to the box of its scenario for `method` (created when
/// missing), skipping records where `f` gives `None`.
pub fn push_by_scenario(
    boxes: &mut Vec<BoxGroup>,
    records: &[crate::metrics::CollisionRecord],
    method: &str,
    f: fn(&crate::metrics::CollisionRecord) -> Option<f64>,
) {
    for c in records {
        let Some(x) = f(c) else { continue };
        match boxes.iter_mut().find(|b| b.category == c.scenario && b.method == method) {
            Some(b) => b.values.push(x),
            None => boxes.push(BoxGroup { category: c.scenario.clone(), method: method.into(), values: vec![x] }),
        }
    }
}

/// Figs. 6, 8, 9: boxplots (quartiles; whiskers to the most extreme data within 1.5 IQR;
/// outliers as circles) per category, one colour per method.
pub fn boxplot_figure(stem: &Path, title: &str, y_desc: &str, boxes: &[BoxGroup]) -> Result<(), PlotError> {
    fn draw<DB: DrawingBackend>(
        root: &DrawingArea<DB, Shift>,
        title: &str,
        y_desc: &str,
        boxes: &[BoxGroup],
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let mut cats: Vec<&str> = Vec::new();
        let mut methods: Vec<&str> = Vec::new();
        for b in boxes {
            if !cats.contains(&b.category.as_str()) {
                cats.push(&b.category);
            }
            if !methods.contains(&b.method.as_str()) {
                methods.push(&b.method);
            }
        }
        let nm = methods.len().max(1) as f64;
        // [lower whisker, q1, median, q3, upper whisker] (whiskers: the most extreme data within
        // 1.5 IQR of the box) and the outliers beyond.
        let q: Vec<Option<([f64; 5], Vec<f64>)>> = boxes
            .iter()
            .map(|b| {
                let mut v: Vec<f64> = b.values.iter().copied().filter(|x| x.is_finite()).collect();
                v.sort_by(f64::total_cmp);
                let qq = |p: f64| crate::stats::quantile(&v, p);
                let (q1, q2, q3) = (qq(0.25)?, qq(0.5)?, qq(0.75)?);
                let iqr = q3 - q1;
                let lo = v.iter().copied().find(|x| *x >= q1 - 1.5 * iqr).unwrap_or(q1);
                let hi = v.iter().rev().copied().find(|x| *x <= q3 + 1.5 * iqr).unwrap_or(q3);
                let out = v.iter().copied().filter(|x| *x < lo || *x > hi).collect();
                Some(([lo, q1, q2, q3, hi], out))
            })
            .collect();
        let (lo, hi) =
            range(q.iter().flatten().flat_map(|(v, o)| [v[0], v[4]].into_iter().chain(o.iter().copied())), 0.08);
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(60)
            .y_label_area_size(65)
            .build_cartesian_2d(-0.5..cats.len() as f64 - 0.5, lo.min(0.0)..hi)?;
        let labels = cats.clone();
        chart
            .configure_mesh()
            .y_desc(y_desc)
            .x_desc("scenario")
            .x_labels(cats.len().max(1))
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 {
                    labels.get(i as usize).map_or(String::new(), |s| s.to_string())
                } else {
                    String::new()
                }
            })
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 17))
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        let width = 0.8 / nm;
        for (mi, m) in methods.iter().enumerate() {
            let c = PALETTE[mi % PALETTE.len()];
            let mut drawn = false;
            for (b, qb) in boxes.iter().zip(&q) {
                let (Some(qb), true) = (qb, b.method == *m) else { continue };
                let ci = cats.iter().position(|c| *c == b.category).unwrap_or(0) as f64;
                let x = ci - 0.4 + width * (mi as f64 + 0.5);
                let (v, outliers) = (qb.0, &qb.1);
                let half = width * 0.35;
                let els: Vec<PathElement<(f64, f64)>> = vec![
                    PathElement::new(
                        vec![(x - half, v[1]), (x + half, v[1]), (x + half, v[3]), (x - half, v[3]), (x - half, v[1])],
                        c.stroke_width(2),
                    ),
                    PathElement::new(vec![(x - half, v[2]), (x + half, v[2])], c.stroke_width(3)),
                    PathElement::new(vec![(x, v[3]), (x, v[4])], c.stroke_width(1)),
                    PathElement::new(vec![(x, v[1]), (x, v[0])], c.stroke_width(1)),
                    PathElement::new(vec![(x - half / 2.0, v[4]), (x + half / 2.0, v[4])], c.stroke_width(1)),
                    PathElement::new(vec![(x - half / 2.0, v[0]), (x + half / 2.0, v[0])], c.stroke_width(1)),
                ];
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x - half, v[1]), (x + half, v[3])],
                    c.mix(0.2).filled(),
                )))?;
                chart.draw_series(outliers.iter().map(|&y| Circle::new((x, y), 3, c.stroke_width(1))))?;
                let s = chart.draw_series(els)?;
                if !drawn {
                    drawn = true;
                    s.label(*m)
                        .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 20, y + 6)], c.mix(0.5).filled()));
                }
            }
        }
        if methods.len() > 1 {
            draw_legend(&mut chart)?;
        }
        Ok(())
    }
    both(stem, |r| draw(r, title, y_desc, boxes), |r| draw(r, title, y_desc, boxes))
}
