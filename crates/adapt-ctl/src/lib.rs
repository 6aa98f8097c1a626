//! In-hand grasp adaptation (Hang 2016, Paper E §4–6).
//!
//! A grasp planned by the HFTS (`hfts`, `hand-kin`) is held by an object-level impedance
//! controller in the virtual frame of its three fingertips ([`vf`], [`impedance`]). A
//! Gaussian mixture Θ over grasp states `(K, L, S)`, trained offline on simulated grasps
//! labelled by outcome ([`train`], [`stability`]), watches the grasp: when it predicts
//! "unstable" the controller adapts its stiffness by Gaussian mixture regression `E[K | L, S]`,
//! or, when the state is far from every stable component, gaits F1 or F2 to a new fingertip
//! unit found by the HFTS search towards that component's rest lengths ([`gait`]).
//!
//! The world is simulated in rapier3d ([`sim`]: the object as a rigid body with the mass
//! properties of its mesh, [`body`]; force-driven fingertips; Coulomb friction; filling and a
//! shaking hand base) with simulated tactile readings ([`tactile`]); beside it, a quasi-static
//! check by second-order cone programming with clarabel ([`statics`]). [`trial`] runs Paper
//! E's experiments: filling (E-fig15) and shaking (E-fig20).

pub mod body;
pub mod error;
pub mod gait;
pub mod impedance;
pub mod plan;
pub mod session;
pub mod sim;
pub mod stability;
pub mod statics;
pub mod tactile;
pub mod train;
pub mod trial;
pub mod vf;

pub use error::AdaptError;

/// 3-vectors (nalgebra).
pub type Vector3 = nalgebra::Vector3<f64>;
/// 3 × 3 matrices.
pub type Matrix3 = nalgebra::Matrix3<f64>;

/// nalgebra → rapier's glam vector.
pub(crate) fn to_glam(v: &Vector3) -> rapier3d_f64::math::Vector {
    rapier3d_f64::math::Vector::new(v.x, v.y, v.z)
}

/// rapier's glam vector → nalgebra.
pub(crate) fn to_na(v: rapier3d_f64::math::Vector) -> Vector3 {
    Vector3::new(v.x, v.y, v.z)
}
