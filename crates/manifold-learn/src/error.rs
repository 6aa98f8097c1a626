//! The crate's typed error.

use thiserror::Error;

/// Everything `manifold-learn` can refuse, each naming the value at fault.
#[derive(Debug, Error)]
pub enum LearnError {
    /// A data set with no samples where samples are needed.
    #[error("{what} is empty")]
    Empty {
        /// What was empty (e.g. "the sample set", "the memory").
        what: &'static str,
    },
    /// A non-finite value (NaN or ±∞) in the data, or one beyond
    /// ±[`crate::MAX_MAGNITUDE`] (whose squares and products would overflow).
    #[error(
        "{what}: sample {row}, coordinate {col} is {value} (not finite, or beyond ±{:e})",
        crate::MAX_MAGNITUDE
    )]
    NonFinite {
        /// Which data.
        what: &'static str,
        /// Sample index.
        row: usize,
        /// Coordinate index.
        col: usize,
        /// The value.
        value: f64,
    },
    /// Two things that must have the same dimension do not.
    #[error("{what}: dimension {got}, expected {expected}")]
    Dimension {
        /// What disagreed.
        what: &'static str,
        /// Its dimension.
        got: usize,
        /// The dimension it must have.
        expected: usize,
    },
    /// A mixture asked for more components than there are samples.
    #[error("{components} mixture components asked for only {samples} samples")]
    TooManyComponents {
        /// Components asked for.
        components: usize,
        /// Samples available.
        samples: usize,
    },
    /// A parameter outside its domain.
    #[error("{name} = {value}: {expected}")]
    Param {
        /// Parameter name.
        name: &'static str,
        /// Its value, printed.
        value: String,
        /// What it must be.
        expected: &'static str,
    },
    /// A covariance that is not symmetric positive definite even after the floor.
    #[error("component {component}: covariance not positive definite ({detail})")]
    NotPositiveDefinite {
        /// Component index.
        component: usize,
        /// What was found.
        detail: String,
    },
    /// A persisted file that is foreign, from another version or hand, or truncated.
    #[error("{path}: {detail}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong with it.
        detail: String,
    },
    /// The hand refused (its model, a configuration, a realisation).
    #[error(transparent)]
    Hand(#[from] hand_kin::HandError),
    /// The planner refused (its input, a parameter).
    #[error(transparent)]
    Planner(#[from] hfts::HftsError),
    /// An I/O error, with the file it concerns.
    #[error("{path}: {detail}")]
    Io {
        /// The file.
        path: String,
        /// The operating system's message.
        detail: String,
    },
}

impl LearnError {
    /// A [`LearnError::Param`] from any printable value.
    pub fn param(
        name: &'static str,
        value: impl std::fmt::Display,
        expected: &'static str,
    ) -> Self {
        LearnError::Param {
            name,
            value: value.to_string(),
            expected,
        }
    }
}
