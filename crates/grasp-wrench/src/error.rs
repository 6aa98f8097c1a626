//! The crate's error type.

use thiserror::Error;

/// Everything that can be wrong with the input of a `grasp-wrench` computation.
///
/// Every variant names the offending element so that a caller can point the user at it.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum WrenchError {
    /// A grasp must have at least one contact.
    #[error("the grasp has no contacts")]
    NoContacts,
    /// A contact position, normal or tangent contains NaN or infinity.
    #[error("contact {index}: {what} is not finite")]
    NonFinite {
        /// Index of the contact in the grasp.
        index: usize,
        /// Which field (`"position"`, `"normal"`, `"tangent"`).
        what: &'static str,
    },
    /// A contact normal has (numerically) zero length, so no direction can be inferred.
    #[error("contact {index}: the normal has zero length")]
    ZeroNormal {
        /// Index of the contact in the grasp.
        index: usize,
    },
    /// A user-supplied tangent basis is not orthonormal and orthogonal to the normal.
    #[error(
        "contact {index}: the tangents are not an orthonormal basis of the plane orthogonal to the normal (tolerance 1e-6)"
    )]
    BadTangents {
        /// Index of the contact in the grasp.
        index: usize,
    },
    /// A coordinate is finite but so large (beyond ±1e100) that squared distances overflow.
    #[error("{what} has a coordinate of magnitude {value:e}, beyond the supported 1e100")]
    OutOfRange {
        /// Which input (e.g. `"contact 3 position"`, `"centre of mass"`, `"wrench 5"`).
        what: String,
        /// The offending magnitude.
        value: f64,
    },
    /// The centre of mass contains NaN or infinity.
    #[error("the centre of mass is not finite")]
    NonFiniteCom,
    /// The friction coefficient is negative, not finite, or beyond [`crate::MAX_MU`].
    #[error(
        "friction coefficient µ = {mu} is invalid: it must be finite, ≥ 0 and at most {}",
        crate::MAX_MU
    )]
    InvalidFriction {
        /// The value given.
        mu: f64,
    },
    /// The friction cone needs at least three edges to be a cone, and at most
    /// [`crate::MAX_EDGES`] (the wrench hull's size grows with them).
    #[error(
        "a linearised friction cone needs 3 to {} edges, got {edges}",
        crate::MAX_EDGES
    )]
    TooFewEdges {
        /// The value given.
        edges: usize,
    },
    /// The torque scale must be finite and strictly positive.
    #[error("the torque scale must be finite and > 0, got {scale}")]
    InvalidTorqueScale {
        /// The value given.
        scale: f64,
    },
    /// More wrench points than the hull code indexes (65,535).
    #[error("{points} wrench points is more than the supported {max}")]
    TooManyPoints {
        /// Number of wrench points requested.
        points: usize,
        /// The supported maximum.
        max: usize,
    },
    /// A wrench point handed in directly is not finite.
    #[error("wrench point {index} is not finite")]
    NonFiniteWrench {
        /// Index of the point.
        index: usize,
    },
    /// A sensitivity interval `[a, b]` with `n` steps that makes no sense.
    #[error(
        "sensitivity interval [a, b] = [{a}, {b}] with n = {n} is invalid: need 0 ≤ a < b finite and n ≥ 1"
    )]
    InvalidInterval {
        /// Lower friction bound.
        a: f64,
        /// Upper friction bound.
        b: f64,
        /// Number of sub-intervals.
        n: usize,
    },
    /// A statistical fit was given no usable data.
    #[error("cannot fit: {reason}")]
    Fit {
        /// What was wrong with the data.
        reason: String,
    },
    /// A parameter of an algorithm is out of its range.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Its value, printed.
        value: String,
        /// What the allowed range is.
        reason: &'static str,
    },
    /// A grasp record (a JSON line) cannot be read.
    #[error("{reason}")]
    BadRecord {
        /// What is wrong with it.
        reason: String,
    },
}
