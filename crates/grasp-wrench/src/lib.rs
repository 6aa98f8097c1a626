//! # grasp-wrench
//!
//! Contact wrenches, the Ferrari–Canny L1 grasp quality `Qµ`, force closure, and the friction
//! sensitivity analysis of K. Hang's thesis *Dexterous Grasping – Representation and
//! Optimization* (KTH 2016), Paper A: "Friction coefficients and grasp synthesis".
//!
//! * [`Grasp`], [`Contact`] and [`QualityParams`] (friction µ, `l` cone edges, torque scale)
//!   describe a grasp; [`WrenchSpace`] holds its primitive wrenches (A §2.1).
//! * [`Evaluator`] computes `Qµ`, the signed `Q̃µ` (A §3.3) and the [`ForceClosure`] verdict
//!   with reusable scratch space; the hull is our own six-dimensional quickhull
//!   ([`hull`]), the cheap separation test a minimum-norm-point walk ([`closure`]). For search
//!   code that prunes candidates by upper bounds (`grasp-mesh`'s hill climbing), the evaluator
//!   also exposes its hull's weakest facets and bound directions ([`quality::ActiveFacet`],
//!   [`Evaluator::q_if_above`]).
//! * [`critical`]: the critical friction coefficient (least µ with force closure) by
//!   bisection.
//! * [`mod@sensitivity`]: `Sⁿ_{a,b}` (A Def. 3.1) and the score `Φ`.
//! * [`record`]: grasps as JSON records (one per line), the format of `grasp quality`.
//! * [`sampling`]: the generic grasp distribution `D(r)` and seeded parallel streams.
//! * [`surface`]: parametric surfaces (A §3.3) and four of our own objects.
//! * [`ascent`]: fixed-step gradient ascent and Alg. 1 (synthesis at low friction).
//! * [`dirichlet`]: the enclosing-triangle map and Dirichlet fit of A §4.2, with a Pearson
//!   χ² test.
//!
//! ```
//! use grasp_wrench::{Evaluator, Grasp, Point3, QualityParams, Vector3};
//!
//! // Three fingers pushing towards the centre of a unit sphere, 120° apart.
//! let positions: Vec<Point3> = (0..3)
//!     .map(|i| {
//!         let a = i as f64 * std::f64::consts::TAU / 3.0;
//!         Point3::new(a.cos(), a.sin(), 0.0)
//!     })
//!     .collect();
//! let normals: Vec<Vector3> = positions.iter().map(|p| -p.coords).collect();
//! let grasp = Grasp::from_points(&positions, &normals, Point3::origin());
//!
//! let mut eval = Evaluator::new();
//! let q = eval.q(&grasp, &QualityParams::with_mu(0.5)).unwrap();
//! assert!(q > 0.0, "a symmetric three-finger grasp with friction is force-closed");
//! let frictionless = eval.q(&grasp, &QualityParams::with_mu(0.0)).unwrap();
//! assert_eq!(frictionless, 0.0);
//! ```
#![warn(missing_docs)]
// Numeric kernels index small fixed-size arrays by position, and `!(x > t)` is used on purpose
// so that NaN fails every threshold test.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

pub mod ascent;
pub mod bounds;
mod carry;
pub mod closure;
pub mod cone;
pub mod contact;
pub mod critical;
pub mod dirichlet;
mod error;
pub mod hull;
mod outside;
pub mod quality;
pub mod record;
pub mod sampling;
pub mod sensitivity;
pub mod stats;
pub mod surface;
pub mod wrench;

pub use closure::ForceClosure;
pub use cone::{FrictionCone, QualityParams};
pub use contact::{Contact, Grasp, tangent_basis};
pub use error::WrenchError;
pub use quality::{Evaluator, QualityReport, force_closure, quality, signed_quality};
pub use sensitivity::{SensitivityParams, phi, sensitivity};
pub use wrench::WrenchSpace;

/// A point in R³.
pub type Point3 = nalgebra::Point3<f64>;
/// A vector in R³.
pub type Vector3 = nalgebra::Vector3<f64>;

/// The largest friction coefficient accepted: beyond it the cone is a half-space for any
/// purpose, and cone edges of size µ overflow the hull's arithmetic (µ = 10¹⁰¹ used to turn
/// into a silent Q = 0).
pub const MAX_MU: f64 = 100.0;

/// The most friction-cone edges accepted: the wrench hull of m contacts has m·l points in R⁶,
/// and its cost grows steeply with l (1000 edges used to hang `grasp quality`).
pub const MAX_EDGES: usize = 64;
