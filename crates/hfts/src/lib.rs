//! # hfts
//!
//! The Hierarchical Fingertip Space of K. Hang's thesis (*Dexterous Grasping – Representation
//! and Optimization*, KTH 2016), Papers C and E: fingertip grasp planning on point clouds for
//! multi-fingered hands, and the finger-gaiting search.
//!
//! * [`cloud`]: PLY, PCD (ASCII / binary / binary_compressed) and XYZ clouds; mesh sampling;
//!   subsampling. [`normals`]: PCA normals, oriented outward or toward the sensor.
//!   [`scanner`]: a virtual depth camera with noise along the view ray.
//! * [`units`]: fingertip units by the variance (C Eq. 2) or curvature (E Eq. 1) criterion,
//!   penalties (E Eq. 2).
//! * [`hierarchy`]: `G_Φ` by agglomerative clustering (C) or top-down partitioning (E), with
//!   parent–child and hop-distance edges (E Eq. 3). [`product`]: the implicit product graph
//!   `Λ_Φ` (E Eq. 6–9).
//! * [`hand`]: the [`HandModel`] trait the planner needs (reachability, realisation), the
//!   affine-invariant code, a generic reachability table, and a hand-free model for tests.
//! * [`planner`]: θ = Q − αR, stochastic hill climbing, Alg. 7 and Alg. 4 with restarts.
//!   [`gaiting`]: Alg. 8.
//!
//! ```
//! use hfts::{FingertipSpace, FingertipHierarchy, HierarchyParams, PointCloud, UnitParams};
//! use hfts::hand::{TriangleHand, TriangleHandParams};
//! use hfts::planner::{Planner, PlannerParams};
//! use rand::SeedableRng;
//!
//! let mesh = grasp_mesh::shapes::ellipsoid([0.05, 0.04, 0.08], 40, 60).unwrap();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let cloud = PointCloud::sample_mesh(&mesh, 20_000, &mut rng).unwrap();
//! let space = FingertipSpace::extract(&cloud, &UnitParams { radius: 0.01, ..Default::default() }).unwrap();
//! let graph = FingertipHierarchy::build(&space, &HierarchyParams::default()).unwrap();
//! let hand = TriangleHand::sample(&TriangleHandParams { samples: 20_000, ..Default::default() }, &mut rng).unwrap();
//! // The hand-free model needs no object (`()`); URDF hands take `hand.prepare_object(&cloud, …)`.
//! let mut planner = Planner::new(&space, &graph, &hand, &(), PlannerParams::default()).unwrap();
//! let grasp = planner.plan(&mut rng).unwrap();
//! assert_eq!(grasp.contacts.len(), 3);
//! ```
#![warn(missing_docs)]
#![allow(clippy::needless_range_loop)]

pub mod bbf;
pub mod cloud;
mod error;
pub mod gaiting;
pub mod hand;
pub mod hierarchy;
pub mod normals;
pub mod planner;
pub mod product;
pub mod scanner;
pub mod scene;
pub mod search;
pub mod units;

pub use cloud::{CloudFormat, NanPolicy, PointCloud};
pub use error::HftsError;
pub use hand::HandModel;
pub use hierarchy::{Builder, FingertipHierarchy, HierarchyParams};
pub use normals::{Orientation, estimate_normals};
pub use units::{Criterion, FingertipSpace, UnitParams};

/// A vector in R³.
pub type Vector3 = nalgebra::Vector3<f64>;
