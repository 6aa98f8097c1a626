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
//! * [`Hierarchy`]: quadric-error coarsening to `|F_l| = |F_0| γ^l` (B §4.2) and 6-D face
//!   matching with a k-d tree (B §4.4).
//! * [`optimize`]: θ (B Eq. 1–2), hill climbing over products of η-rings with memoisation
//!   (Alg. 3), the multilevel paradigm (Alg. 2), random and k-means initialisation, and the
//!   best-of-N-random and fingertip-closing baselines.
//!
//! ```
//! use grasp_mesh::optimize::random_faces;
//! use grasp_mesh::{Hierarchy, HierarchyParams, PlanParams, multilevel, shapes::ellipsoid};
//! use rand::SeedableRng;
//!
//! let mesh = ellipsoid([0.6, 0.4, 1.0], 30, 40).unwrap();
//! let h = Hierarchy::build(&mesh, &HierarchyParams { top_faces: 100, coarsenings: 2 }).unwrap();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let init = random_faces(h.level(h.len() - 1), 3, &mut rng);
//! let grasp = multilevel(&h, &init, &PlanParams::default()).unwrap();
//! assert_eq!(grasp.contacts.len(), 3);
//! assert_eq!(grasp.levels, vec![2, 1, 0]);
//! ```
#![warn(missing_docs)]
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

mod error;
pub mod hierarchy;
pub mod io;
mod mesh;
pub mod optimize;
pub mod ply;
pub mod shapes;

pub use error::{MeshError, MeshWarning};
pub use hierarchy::{Hierarchy, HierarchyParams};
pub use mesh::{Mesh, Normalisation};
pub use optimize::{Neighbourhood, PlanParams, PlanResult, multilevel};

/// A vector in R³.
pub type Vector3 = nalgebra::Vector3<f64>;
