//! The crate's error and warning types.

use std::path::PathBuf;
use thiserror::Error;

/// Why a mesh could not be read or used. Every variant names the file.
#[derive(Debug, Error)]
pub enum MeshError {
    /// The file could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The extension is none of obj, stl, ply.
    #[error("{path}: unsupported mesh format (expected .obj, .stl or .ply)")]
    UnsupportedFormat {
        /// The file.
        path: PathBuf,
    },
    /// The file is not valid in its format.
    #[error("{path}: cannot parse: {reason}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What the parser said.
        reason: String,
    },
    /// A vertex coordinate is NaN or infinite.
    #[error("{path}: vertex {vertex} has a non-finite coordinate")]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// Index of the vertex.
        vertex: usize,
    },
    /// A face refers to a vertex that does not exist.
    #[error("{path}: face {face} refers to vertex {index}, but there are only {vertices} vertices")]
    IndexOutOfRange {
        /// The file.
        path: PathBuf,
        /// Index of the face.
        face: usize,
        /// The bad vertex index.
        index: u64,
        /// Number of vertices.
        vertices: usize,
    },
    /// Nothing usable is left (no faces, or all faces degenerate).
    #[error("{path}: {reason}")]
    Empty {
        /// The file.
        path: PathBuf,
        /// What is missing.
        reason: String,
    },
    /// A parameter of an algorithm is out of range.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Its value, printed.
        value: String,
        /// The allowed range.
        reason: &'static str,
    },
    /// A grasp-quality computation failed.
    #[error(transparent)]
    Wrench(#[from] grasp_wrench::WrenchError),
}

/// Something that was wrong with a mesh and repaired (or tolerated) on load.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MeshWarning {
    /// Coincident vertices were merged.
    WeldedVertices(usize),
    /// Faces with (near) zero area or repeated vertices were dropped.
    DroppedDegenerateFaces(usize),
    /// Faces that repeat another face's vertices were dropped.
    DroppedDuplicateFaces(usize),
    /// Polygons with more than three vertices were split into triangles (fan).
    TriangulatedPolygons(usize),
    /// Edges shared by more than two faces (kept; orientation is not propagated across them).
    NonManifoldEdges(usize),
    /// Edges on an open boundary (holes; kept).
    BoundaryEdges(usize),
    /// Faces whose winding disagreed with their neighbours' and were flipped.
    ReorientedFaces(usize),
    /// Connected components whose winding pointed inward and were flipped as a whole.
    FlippedComponents(usize),
    /// Vertices no face uses (ignored).
    UnreferencedVertices(usize),
    /// The mesh lies more than 10⁶ of its sizes from the origin: its coordinates keep only
    /// about this many significant decimal digits of its shape (welding, degenerate faces and
    /// normals then work at that resolution). Move it near the origin before saving.
    FarFromOrigin(u32),
}

impl std::fmt::Display for MeshWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MeshWarning::WeldedVertices(n) => write!(f, "welded {n} coincident vertices"),
            MeshWarning::DroppedDegenerateFaces(n) => write!(f, "dropped {n} zero-area faces"),
            MeshWarning::DroppedDuplicateFaces(n) => write!(f, "dropped {n} duplicate faces"),
            MeshWarning::TriangulatedPolygons(n) => write!(f, "triangulated {n} polygons"),
            MeshWarning::NonManifoldEdges(n) => write!(f, "{n} non-manifold edges (kept)"),
            MeshWarning::BoundaryEdges(n) => write!(f, "{n} open boundary edges (kept)"),
            MeshWarning::ReorientedFaces(n) => {
                write!(f, "flipped {n} faces with inconsistent winding")
            }
            MeshWarning::FlippedComponents(n) => write!(f, "flipped {n} inward-facing components"),
            MeshWarning::UnreferencedVertices(n) => write!(f, "{n} unreferenced vertices ignored"),
            MeshWarning::FarFromOrigin(d) => write!(
                f,
                "the mesh lies more than 10⁶ of its sizes from the origin: its coordinates keep \
                 about {d} significant digits of its shape"
            ),
        }
    }
}
