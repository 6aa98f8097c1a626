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
//! The object a hand grasps is prepared once ([`object`]: its cloud, and its mesh when known,
//! for exact acceptance); [`realise`] turns planned contacts into joints and a wrist pose and
//! judges them ([`hfts::hand::Failure`] says why a grasp was refused); [`glb`] writes the grasp
//! as a glTF scene; [`database`] plans a folder of objects into one result file per object
//! (`grasp batch`, the Python bindings and their Ray example write the same files).
//!
//! Our URDFs of the thesis's hands (Barrett BH8-282, Schunk SDH-2, Allegro) and descriptions of
//! third-party URDFs are in the repository's `fixtures/hands/`.
//!
//! A first program: load a hand, pose it, build a (small) reachability table and plan grasps
//! on an object with the HFTS planner.
//!
//! ```
//! use hand_kin::Hand;
//! use hand_kin::reach::{TableHand, TableParams};
//! use hfts::hand::HandModel;
//! use hfts::planner::PlannerParams;
//! use hfts::search::{SearchParams, search};
//! use hfts::{FingertipHierarchy, FingertipSpace, HierarchyParams, PointCloud, UnitParams};
//! use rand::SeedableRng;
//! use std::path::Path;
//!
//! let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/hands/allegro");
//! let hand = Hand::load(&dir.join("allegro_right.urdf"), &dir.join("allegro_right.ron"))?;
//!
//! // Forward kinematics at the middle of every joint range.
//! let q: Vec<f64> = hand.kin().dofs().iter().map(|d| 0.5 * (d.lower + d.upper)).collect();
//! let mut ws = hand.workspace();
//! hand.forward(&q, &mut ws)?;
//! let thumb = hand.tip(hand.thumb(), &ws);
//! assert!(thumb.position.norm() < 0.3, "the thumb tip is within 30 cm of the palm");
//!
//! // A reachability table (10⁶ samples for real use; `TableHand::load_or_build` caches it).
//! let table = TableHand::build(hand, &TableParams { samples: 3_000, ..Default::default() })?;
//!
//! // An object: a 7 cm ellipsoid as a cloud with normals, its fingertip space and hierarchy.
//! let mesh = grasp_mesh::shapes::ellipsoid([0.035, 0.03, 0.05], 30, 40)?;
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let cloud = PointCloud::sample_mesh(&mesh, 5_000, &mut rng)?;
//! let space = FingertipSpace::extract(&cloud, &UnitParams { radius: 0.014, ..Default::default() })?;
//! let graph = FingertipHierarchy::build(&space, &HierarchyParams::default())?;
//! let object = table.prepare_object(&cloud, Some(&mesh))?;
//!
//! // Plan: a few attempts, each realised and judged on the true mesh.
//! let params = SearchParams { wanted: 1, max_attempts: Some(4), ..Default::default() };
//! let out = search(&space, &graph, &table, &object, PlannerParams::default(), &params)?;
//! for a in &out.attempts {
//!     match &a.outcome.realisation.failure {
//!         None if a.outcome.accepted => println!("grasp: joints {:?}", a.outcome.realisation.config),
//!         why => println!("refused: {why:?}"),
//!     }
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]
#![allow(clippy::needless_range_loop)]

pub mod collision;
pub mod database;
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
