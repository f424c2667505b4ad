//! # bumper-io
//!
//! What enters and leaves bumper: the robots bundled in the binary ([`robots`]), robot state files
//! ([`state`], the `STATE.json` of `bumper model --state`), and machine-readable model reports
//! ([`report`], the JSON that `bumper model` prints), and the CSV logs of docs/log-format.md
//! ([`log`]), also in other recorders' layouts ([`columns`], the configuration's `[log]`).

#![deny(unsafe_code)]
// Load-time errors carry file, line and value; never on a per-tick path.
#![allow(clippy::result_large_err)]

pub mod columns;
pub mod config;
pub mod demo;
pub mod fuzz;
pub mod inflate;
pub mod info;
pub mod log;
pub mod prefetch;
pub mod propose;
pub mod report;
pub mod robots;
mod rows;
mod simd;
pub mod state;

pub use columns::{AngleUnit, ColumnMap, ColumnsError, LogColumns, VelocityFrame};
pub use log::{
    GroundTruth, GtCollision, GtIntervals, LogError, LogReader, Mode, ReadOptions, ReadStats, STDIN_ARG, STDIN_NAME,
    Sample, Wanted, parse_number,
};
pub use report::{ModelReport, ModelSummary, model_report, model_summary};
pub use robots::{BUNDLED, BundledRobot, RobotSource, load_robot};
pub use state::{RobotState, StateError, parse_state};
