//! # grasp-mesh
//!
//! Triangle meshes for grasping and the multilevel contact optimisation of Paper B of K. Hang's
//! thesis (*Dexterous Grasping – Representation and Optimization*, KTH 2016): "Combinatorial
//! optimization for hierarchical contact-level grasping".
//!
//! * [`io`] reads OBJ, STL (ASCII and binary) and PLY (ASCII and binary); [`Mesh`] validates,
//!   repairs (welding, degenerate and duplicate faces, winding) and normalises as the paper does
//!   (centroid at the origin, farthest vertex at distance 1), keeping the transform.
//! * Face adjacency, η-rings (B §4.3) and area-uniform surface sampling.
#![warn(missing_docs)]
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

mod error;
pub mod hierarchy;
pub mod io;
mod mesh;
pub mod optimize;
pub mod shapes;

pub use error::{MeshError, MeshWarning};
pub use hierarchy::{Hierarchy, HierarchyParams};
pub use mesh::{Mesh, Normalisation};
pub use optimize::{Neighbourhood, PlanParams, PlanResult, multilevel};

/// A vector in R³.
pub type Vector3 = nalgebra::Vector3<f64>;
