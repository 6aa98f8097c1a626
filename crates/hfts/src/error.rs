//! The crate's error type.

use std::path::PathBuf;
use thiserror::Error;

/// Why a point cloud, a fingertip space or a planning request could not be used.
#[derive(Debug, Error)]
pub enum HftsError {
    /// The file could not be opened or read.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        error: std::io::Error,
    },
    /// The extension is none of ply, pcd, xyz (or a mesh format where a mesh is accepted).
    #[error("{path}: unsupported point-cloud format (expected .ply, .pcd, .xyz or .txt)")]
    UnsupportedFormat {
        /// The file.
        path: PathBuf,
    },
    /// The file is not valid in its format.
    #[error("{path}: cannot parse: {reason}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What went wrong, with the line or field.
        reason: String,
    },
    /// A mesh could not be read (for `--mesh` inputs).
    #[error(transparent)]
    Mesh(#[from] grasp_mesh::MeshError),
    /// The cloud has no points (after dropping NaN points, if any).
    #[error("{what}: the point cloud is empty")]
    EmptyCloud {
        /// The file or source.
        what: String,
    },
    /// A point or normal is NaN or infinite.
    #[error("{what}: point {index} has a non-finite {field}")]
    NonFinite {
        /// The file or source.
        what: String,
        /// Index of the point.
        index: usize,
        /// `position` or `normal`.
        field: &'static str,
    },
    /// A normal has zero length.
    #[error("{what}: point {index} has a zero normal")]
    ZeroNormal {
        /// The file or source.
        what: String,
        /// Index of the point.
        index: usize,
    },
    /// Too few points to estimate normals or hold a fingertip.
    #[error("{what}: {points} points are too few ({reason})")]
    TooFewPoints {
        /// The file or source.
        what: String,
        /// Points in the cloud.
        points: usize,
        /// What needs more.
        reason: &'static str,
    },
    /// All points lie on a line or at one spot: no surface to estimate.
    #[error("{what}: the point cloud is degenerate ({reason})")]
    Degenerate {
        /// The file or source.
        what: String,
        /// How.
        reason: &'static str,
    },
    /// No point of the cloud can hold a fingertip of the given radius.
    #[error(
        "{what}: no fingertip unit: no neighbourhood of radius {radius} passes the {criterion} criterion (threshold {threshold}); the cloud is too rough, too sparse or too small for this fingertip"
    )]
    NoFingertipUnits {
        /// The file or source.
        what: String,
        /// The fingertip radius.
        radius: f64,
        /// `variance` or `curvature`.
        criterion: &'static str,
        /// λ or κ.
        threshold: f64,
    },
    /// A parameter is out of its domain.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: String,
        /// Why it is invalid.
        reason: &'static str,
    },
    /// The hand model failed (reachability or realisation).
    #[error("hand: {0}")]
    Hand(String),
    /// The hand model's own typed error (e.g. `hand_kin::HandError`; downcast to inspect it).
    #[error("hand: {0}")]
    HandModel(#[source] Box<dyn std::error::Error + Send + Sync>),
}

impl HftsError {
    /// A parameter error.
    pub fn param(name: &'static str, value: impl ToString, reason: &'static str) -> Self {
        Self::InvalidParameter {
            name,
            value: value.to_string(),
            reason,
        }
    }
}

pub(crate) fn io_err(path: &std::path::Path, e: std::io::Error) -> HftsError {
    HftsError::Io {
        path: path.to_path_buf(),
        error: e,
    }
}

pub(crate) fn parse_err(path: &std::path::Path, reason: impl ToString) -> HftsError {
    HftsError::Parse {
        path: path.to_path_buf(),
        reason: reason.to_string(),
    }
}
