//! `bumper compare`: the thesis's method comparisons (Paper 1 Sec. VI, Table II; Paper 2
//! Table II; Figs. 6–9) on the same logs.
//!
//! Every variant changes one choice of the base configuration: the torque estimator (with the
//! thesis's detection), the filter (band-pass vs the frequency-domain filter with a rectangular
//! or half-Hann window, with the conventional detector as in Paper 1), the threshold kind
//! (constant, Eq. (15), Eq. (16)), and the detector (conventional vs time-span). Identification
//! vs the raw observer force is reported in every row (`raw` columns). Fairness: the constant
//! thresholds of each variant are tuned by the same rule ([`crate::tune`]) on the tuning logs and
//! the metrics come from the held-apart validation logs; the dynamic thresholds keep their
//! Table D-7/D-8 parameters.

use bumper_io::config::{ConfigFile, DetectorKind, EstimatorKind, FilterKind, ThresholdKind, WindowKind};

/// A named configuration.
#[derive(Clone, Debug)]
pub struct Variant {
    /// Group ("estimator", "filter", "threshold", "detector").
    pub group: &'static str,
    /// Label.
    pub name: String,
    /// The configuration.
    pub file: ConfigFile,
    /// Whether its constant thresholds are tuned.
    pub tune: bool,
}

/// The variants of `base`.
pub fn variants(base: &ConfigFile) -> Vec<Variant> {
    let mut out = Vec::new();
    let mk = |group: &'static str, name: &str, f: &dyn Fn(&mut ConfigFile)| {
        let mut file = base.clone();
        f(&mut file);
        let tune = file.thresholds.kind == ThresholdKind::Constant;
        Variant { group, name: name.into(), file, tune }
    };
    for (name, k) in [
        ("continuous MBO", EstimatorKind::Mbo),
        ("discrete MBO", EstimatorKind::DiscreteMbo),
        ("3rd-order MBO", EstimatorKind::HigherOrder),
        ("MBKO", EstimatorKind::Mbko),
        ("direct", EstimatorKind::Direct),
        ("static direct", EstimatorKind::Static),
    ] {
        out.push(mk("estimator", name, &|f| f.estimator.kind = k));
    }
    out.push(mk("filter", "band-pass + conventional", &|f| f.detector.kind = DetectorKind::Conventional));
    for (name, w) in [
        ("DFT half-Hann + conventional", WindowKind::HalfHann),
        ("DFT rectangular + conventional", WindowKind::Rectangular),
    ] {
        out.push(mk("filter", name, &|f| {
            f.filter.kind = FilterKind::Spectral;
            f.filter.spectral.window = w;
            f.detector.kind = DetectorKind::Conventional;
        }));
    }
    out.push(mk("threshold", "dynamic on q̇_des (Eq. 15)", &|f| f.thresholds.kind = ThresholdKind::Velocity));
    out.push(mk("threshold", "dynamic on σ (Eq. 16)", &|f| f.thresholds.kind = ThresholdKind::Sigma));
    out
}
