//! # bumper-eval
//!
//! Running bumper's pipeline over logs and evaluating it against ground truth the way the thesis
//! does (Paper 1 Sec. VI, Paper 2 Sec. IV):
//!
//! - [`runner`]: the pipeline over one streaming log (events, per-tick CSV, noise statistics,
//!   an optional bounded trace for plots);
//! - [`metrics`]: matching detections to ground-truth collisions and the thesis's metrics
//!   (success rate, precision, delay, identification and time-span errors, force rise, noise,
//!   isolation accuracy), per scenario;
//! - [`report`]: `report.md` and the comparison tables;
//! - [`plot`]: the thesis's figures as SVG and PNG without system libraries;
//! - [`stats`]: running variance and quantiles.

#![forbid(unsafe_code)]

pub mod batch;
pub mod bench;
pub mod compare;
pub mod metrics;
pub mod plot;
pub mod report;
pub mod runner;
pub mod stats;
pub mod tune;

pub use metrics::{BodyMap, Evaluation, Metrics, evaluate};
pub use runner::{DetectedEvent, Live, LiveSink, LogResult, RunError, RunOptions, Trace, run_log};
