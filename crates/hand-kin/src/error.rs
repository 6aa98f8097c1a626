//! The crate's error type: every variant names the file and the element.

use std::path::PathBuf;
use thiserror::Error;

/// Why a hand could not be loaded or used.
#[derive(Debug, Error)]
pub enum HandError {
    /// A file could not be read.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        error: std::io::Error,
    },
    /// The URDF is not valid XML/URDF.
    #[error("{path}: cannot parse the URDF: {reason}")]
    Urdf {
        /// The file.
        path: PathBuf,
        /// What urdf-rs said.
        reason: String,
    },
    /// The hand description (RON) cannot be parsed.
    #[error("{path}: cannot parse the hand description: {reason}")]
    Description {
        /// The file.
        path: PathBuf,
        /// What ron said.
        reason: String,
    },
    /// A joint names a link the URDF does not have.
    #[error("{path}: joint `{joint}` names {role} link `{link}`, which does not exist")]
    MissingLink {
        /// The file.
        path: PathBuf,
        /// The joint.
        joint: String,
        /// `parent` or `child`.
        role: &'static str,
        /// The link.
        link: String,
    },
    /// Two links or two joints share a name.
    #[error("{path}: two {what}s are named `{name}`")]
    Duplicate {
        /// The file.
        path: PathBuf,
        /// `link` or `joint`.
        what: &'static str,
        /// The name.
        name: String,
    },
    /// The links do not form one tree.
    #[error("{path}: the kinematic graph is not a tree: {reason}")]
    NotATree {
        /// The file.
        path: PathBuf,
        /// Cycle, several roots, a link with two parents.
        reason: String,
    },
    /// A mimic joint follows a joint that does not exist, or mimic joints form a cycle.
    #[error("{path}: joint `{joint}` mimics `{leader}`: {reason}")]
    Mimic {
        /// The file.
        path: PathBuf,
        /// The follower.
        joint: String,
        /// The leader.
        leader: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// A number of the URDF or the description is NaN or infinite, or an axis is zero.
    #[error("{path}: {element} has an invalid {field}: {value}")]
    InvalidValue {
        /// The file.
        path: PathBuf,
        /// The element (`joint foo`, `link bar`).
        element: String,
        /// The field (`origin`, `axis`, `limit`).
        field: &'static str,
        /// The value.
        value: String,
    },
    /// A joint type we do not model (floating, planar, spherical).
    #[error("{path}: joint `{joint}` has unsupported type {kind}")]
    UnsupportedJoint {
        /// The file.
        path: PathBuf,
        /// The joint.
        joint: String,
        /// Its type.
        kind: String,
    },
    /// A collision mesh could not be found on the search path.
    #[error("{path}: link `{link}`: collision mesh `{uri}` not found (looked in {looked})")]
    MissingMesh {
        /// The URDF.
        path: PathBuf,
        /// The link.
        link: String,
        /// The URI as written.
        uri: String,
        /// The places searched.
        looked: String,
    },
    /// A collision mesh could not be read.
    #[error("{path}: link `{link}`: collision mesh {mesh}: {reason}")]
    BadMesh {
        /// The URDF.
        path: PathBuf,
        /// The link.
        link: String,
        /// The mesh file.
        mesh: PathBuf,
        /// Why.
        reason: String,
    },
    /// The description names something the URDF lacks, or is inconsistent.
    #[error("{path}: hand description: {reason}")]
    BadDescription {
        /// The description file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A joint vector or joint name is wrong for this hand.
    #[error("{0}")]
    BadJoints(String),
    /// The object (mesh or cloud) cannot be prepared for the hand.
    #[error("object {name}: {reason}")]
    BadObject {
        /// The object's name.
        name: String,
        /// Why.
        reason: String,
    },
    /// A realisation or acceptance parameter is out of its domain.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: String,
        /// Why.
        reason: &'static str,
    },
    /// The planner refused its parameters or its input.
    #[error(transparent)]
    Planning(#[from] hfts::HftsError),
}

impl HandError {
    /// A parameter error.
    pub fn param(name: &'static str, value: impl ToString, reason: &'static str) -> Self {
        Self::InvalidParameter {
            name,
            value: value.to_string(),
            reason,
        }
    }
}
