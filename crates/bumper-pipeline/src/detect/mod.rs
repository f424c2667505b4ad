//! Step 2 of the pipeline: collision detection (Paper 1 Sec. IV, Paper 2 Sec. III-A).
//!
//! Done so far: the time-domain filters ([`filter`]) and the frequency-domain filter
//! ([`spectral`]), the thresholds ([`threshold`]), the conventional and time-span detectors
//! ([`detector`]). Isolation, identification and the composed pipeline follow (issue 5).

pub mod detector;
pub mod filter;
pub mod spectral;
pub mod threshold;

pub use detector::{ConventionalDetector, Detection, Edge, TimeSpanConfig, TimeSpanDetector};
pub use filter::{BandPass, BandPassConfig, LowPass};
pub use spectral::{BandNorm, SpectralConfig, SpectralFilter, Window};
pub use threshold::{
    ConstantThreshold, RollingStats, SigmaThreshold, SigmaThresholdConfig, VelocityThreshold, VelocityThresholdConfig,
    epsilon,
};
