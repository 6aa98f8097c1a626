//! # hand-kin
//!
//! Real robot hands for the HFTS planner of K. Hang's thesis (*Dexterous Grasping –
//! Representation and Optimization*, KTH 2016): URDF kinematics with mimic joints and
//! couplings folded into the actuated DOFs ([`model`]), fingertip forward kinematics,
//! positional Jacobians and the adaptability of E Eq. 12 ([`hand`]).
//!
//! Work in progress (issue 5): collision checking, the reachability table, grasp realisation
//! and the `hfts::HandModel` implementation land next.
#![warn(missing_docs)]
#![allow(clippy::needless_range_loop)]

mod error;
pub mod hand;
pub mod model;

pub use error::HandError;
pub use hand::{Description, Hand, TipPose};
pub use model::{Coupling, Kinematics, Workspace};
