//! Step 2 of the pipeline: collision detection (Paper 1 Sec. IV, Paper 2 Sec. III-A).
//!
//! Done so far: the time-domain filters ([`filter`]). Frequency-domain filter, thresholds and
//! the time-span detector follow (issue 5).

pub mod filter;

pub use filter::{BandPass, BandPassConfig, LowPass};
