//! The crate's error type.

use hfts::HftsError;
use manifold_learn::LearnError;
use thiserror::Error;

/// Everything that can go wrong in `adapt-ctl`; bad input is an error, never a panic.
#[derive(Debug, Error)]
pub enum AdaptError {
    /// A parameter outside its domain (non-positive stiffness, density, time step, …).
    #[error("{name} = {value}: {why}")]
    Param {
        /// The parameter.
        name: &'static str,
        /// Its value, printed.
        value: String,
        /// What it must satisfy.
        why: &'static str,
    },
    /// A mesh that encloses no volume has no mass.
    #[error("the mesh encloses no volume ({volume:e} m³): it has no mass")]
    NoVolume {
        /// Its (absolute) signed volume.
        volume: f64,
    },
    /// The initial grasp cannot hold the object within the friction cones and force limits
    /// (reported, not simulated).
    #[error("the grasp does not hold at t = 0: {why}")]
    DoesNotHold {
        /// Why, with the numbers.
        why: String,
    },
    /// The scenario cannot start with this hand and grasp.
    #[error("the scenario cannot start: {why}")]
    CannotStart {
        /// Why.
        why: String,
    },
    /// The convex solver did not reach a verdict.
    #[error("quasi-static check: {0}")]
    Solver(String),
    /// From the stability model's mixture.
    #[error(transparent)]
    Learn(#[from] LearnError),
    /// From the HFTS (gaiting search, planning).
    #[error(transparent)]
    Planner(#[from] HftsError),
    /// A saved model that does not parse or does not validate.
    #[error("model file: {0}")]
    Format(String),
    /// Reading or writing a file.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

impl AdaptError {
    pub(crate) fn param(
        name: &'static str,
        value: impl std::fmt::Display,
        why: &'static str,
    ) -> Self {
        AdaptError::Param {
            name,
            value: value.to_string(),
            why,
        }
    }
}

/// Checks `x` is finite and positive.
pub(crate) fn positive(name: &'static str, x: f64) -> Result<f64, AdaptError> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(AdaptError::param(name, x, "must be finite and > 0"))
    }
}

/// Checks `x` is finite and ≥ 0.
pub(crate) fn non_negative(name: &'static str, x: f64) -> Result<f64, AdaptError> {
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(AdaptError::param(name, x, "must be finite and ≥ 0"))
    }
}
