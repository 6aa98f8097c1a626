//! # manifold-learn — learned grasping manifolds (Hang 2016, Paper D)
//!
//! Building blocks, each usable alone:
//! * [`gmm`] — Gaussian mixtures: EM with full covariances from a k-means++ start (batched
//!   through faer), BIC and D's Alg. 6 model selection, sampling, the closed-form overlap with
//!   an isotropic Gaussian (D Eq. 6), Gaussian mixture regression.
//! * [`forest`] — the regression forest of D §3.3 (Criminisi et al. 2012): information-gain
//!   splits on Gaussian outputs, Bayesian linear regression in the leaves, the forest posterior
//!   as the mean of the trees'.
//!
//! Data comes in as [`Samples`] (finite, row-major); errors are [`LearnError`]s naming the value
//! at fault. Every random step takes a seed and gives the same result on any thread count.

#![warn(missing_docs)]
#![allow(clippy::needless_range_loop)]

pub mod dream;
mod error;
pub mod evolve;
pub mod execute;
pub mod forest;
pub mod gmm;
pub mod hand;
pub mod heuristic;
pub mod memory;
mod persist;
mod samples;
pub mod star;

pub use dream::{DreamParams, dream};
pub use error::LearnError;
pub use forest::{Forest, ForestParams};
pub use gmm::Gmm;
pub use hand::LearnedHand;
pub use heuristic::Heuristic;
pub use memory::Memory;
pub use samples::{MAX_MAGNITUDE, Samples};
