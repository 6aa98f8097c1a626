//! # hand-kin
//!
//! Real robot hands for the HFTS planner of K. Hang's thesis (*Dexterous Grasping –
//! Representation and Optimization*, KTH 2016): URDF kinematics with mimic joints and
//! couplings folded into the actuated DOFs ([`model`]), fingertip forward kinematics,
//! positional Jacobians and the adaptability of E Eq. 12 ([`hand`]); self-collision and
//! hand–cloud collision with parry ([`collision`]); the reachability table, its cache, grasp
//! realisation and the `hfts::HandModel` implementation ([`reach`]); the hand as points for
//! scene files ([`scene`]).
//!
//! Our URDFs of the thesis's hands (Barrett BH8-282, Schunk SDH-2, Allegro) and descriptions of
//! third-party URDFs are in the repository's `fixtures/hands/`.
#![warn(missing_docs)]
#![allow(clippy::needless_range_loop)]

pub mod collision;
mod error;
pub mod glb;
pub mod hand;
pub mod model;
pub mod object;
pub mod reach;
pub mod realise;
pub mod scene;

pub use error::HandError;
pub use hand::{Description, Hand, LimitOverride, TipPose};
pub use model::{Coupling, Kinematics, Workspace};

/// The largest joint limit accepted, radians or metres: a wider range is a typo (and its width
/// overflows sampling for values near `f64::MAX`).
pub const MAX_JOINT_RANGE: f64 = 100.0;
