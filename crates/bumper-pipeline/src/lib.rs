//! # bumper-pipeline
//!
//! The collision event pipeline of J. van Dam's thesis (Paper 1 Fig. 2, Paper 2 Fig. 2), as
//! allocation-free per-tick stages on top of [`bumper_dynamics`]:
//!
//! 1. [`estimate`]: external joint torques `τ̂_ext` — direct, static direct, continuous-time,
//!    discrete-time and r-th order momentum observers, and the momentum-based Kalman observer;
//!    [`ft`]: the F/T sensor path (Appendix D-2) giving `τ_ft = J_ftᵀ F_ft` (Eq. (3));
//!    [`wrench`]: the stacked-Jacobian wrench estimate of a hypothesis link (Eq. (8) / Paper 2 Eq. (3)).
//! 2. [`detect`]: detection — band-pass (Eq. (9)), frequency-domain filter (Eq. (11)–(13)),
//!    thresholds (Eq. (14)–(16)), the conventional and the time-span detector;
//! 3. [`isolate`]: isolation by the chain rule over body groups;
//! 4. [`identify`]: identification with the disturbance low-pass of Eq. (6).
//!
//!
//! [`pipeline::Pipeline`] composes them: one `step` per tick; [`pipeline::EventStage`] is steps 2–4 alone.
//!
//! Every stage is built from a validated configuration (`new(&Config, ..) -> Result<Self, ConfigError>`)
//! and then stepped without allocation; `step` never fails, non-finite inputs are skipped and
//! counted in the stage's statistics.

pub mod defaults;
pub mod detect;
pub mod error;
pub mod estimate;
pub mod ft;
pub mod identify;
pub mod isolate;
mod linalg;
pub mod pipeline;
pub mod simd;
pub mod terms;
pub mod wrench;

pub use error::ConfigError;
pub use estimate::{EstimatorConfig, EstimatorInput, EstimatorStats, TorqueEstimator};
pub use pipeline::{CollisionEvent, EventStage, Pipeline, PipelineConfig, TickInput, TickStatus};
pub use terms::{DofRoles, Role, RoleValues, Terms, TermsNeed};
