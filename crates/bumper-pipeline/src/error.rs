//! Configuration errors of the pipeline stages (returned by constructors; `step` never fails).

use thiserror::Error;

/// A stage's configuration is invalid for the model.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum ConfigError {
    /// A vector of per-DoF values has the wrong length.
    #[error("{what}: {found} values given, the model has {expected} degrees of freedom")]
    Length {
        /// Which parameter.
        what: String,
        /// nv.
        expected: usize,
        /// Count given.
        found: usize,
    },
    /// A value outside its valid range.
    #[error("{what} = {value}: {requirement}")]
    OutOfRange {
        /// Parameter (with index).
        what: String,
        /// Value given.
        value: f64,
        /// What is required.
        requirement: String,
    },
    /// An unknown link, frame or joint name.
    #[error("{what}: the model has no {kind} '{name}'")]
    UnknownName {
        /// Parameter.
        what: String,
        /// "frame", "joint".
        kind: &'static str,
        /// Name given.
        name: String,
    },
    /// A covariance matrix that is not symmetric positive (semi-)definite, or non-finite.
    #[error("{what}: {problem}")]
    Covariance {
        /// Parameter.
        what: String,
        /// What is wrong.
        problem: String,
    },
    /// A section's error, with the section named.
    #[error("{what}: {error}")]
    Invalid {
        /// Section.
        what: String,
        /// The error.
        error: Box<ConfigError>,
    },
    /// Choices that do not go together (e.g. the time-span detector on a magnitude-only filter).
    #[error("{what}: {problem}")]
    Incompatible {
        /// Parameter.
        what: String,
        /// Explanation.
        problem: String,
    },
    /// An observer whose gains make it unstable.
    #[error("{what}: {problem}")]
    Unstable {
        /// Parameter.
        what: String,
        /// Explanation.
        problem: String,
    },
}

pub(crate) fn check_ts(ts: f64) -> Result<(), ConfigError> {
    if !(ts.is_finite() && ts > 0.0) {
        return Err(ConfigError::OutOfRange {
            what: "sampling time T_s".into(),
            value: ts,
            requirement: "must be a positive, finite number of seconds".into(),
        });
    }
    Ok(())
}

pub(crate) fn check_len(what: &str, v: &[f64], nv: usize) -> Result<(), ConfigError> {
    if v.len() != nv {
        return Err(ConfigError::Length { what: what.into(), expected: nv, found: v.len() });
    }
    Ok(())
}

pub(crate) fn check_positive(what: &str, v: &[f64]) -> Result<(), ConfigError> {
    for (i, &x) in v.iter().enumerate() {
        if !(x.is_finite() && x > 0.0) {
            return Err(ConfigError::OutOfRange {
                what: format!("{what}[{i}]"),
                value: x,
                requirement: "must be positive and finite".into(),
            });
        }
    }
    Ok(())
}
