//! What the planner needs from a hand, the affine-invariant contact code, a generic
//! reachability table, and a hand-free model for tests and benchmarks.
//!
//! The planner is hand-agnostic: [`HandModel`] asks for the reachability residual and stored
//! configuration of an m-tuple of contacts (C Eq. 5, E Eq. 10–11) and for a realisation step.
//! `hand-kin` implements it for URDF hands; [`TriangleHand`] here is **not a hand**: a table of
//! sampled fingertip triangles (opposable "thumb against fingers" placements) whose
//! realisation is the rigid fit of the stored triangle onto the contacts, with no body to
//! collide. It exists so the planner, the gaiting search and their benchmarks run without a
//! kinematic model.
//!
//! Files: the trait and its types here, `code.rs` (the contact code), `table.rs` (the
//! reachability table), `subset.rs` (the part of a table a one-fingertip move reaches), `fit.rs` (contact errors and the Kabsch fit), `triangle.rs` (the hand-free
//! model).

mod code;
mod fit;
mod subset;
mod table;
mod triangle;

pub(crate) use code::code_unchecked;
pub use code::{
    ORIENTED_LEN, code_dims_of, code_into, code_len, oriented_code_into, oriented_dims_of, pads_of,
};
pub use fit::{contact_errors, rigid_fit};
pub use subset::Subset;
pub use table::ReachTable;
pub use triangle::{Placement, TriangleHand, TriangleHandParams};

use crate::{HftsError, PointCloud, Vector3};
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};
use std::fmt::Debug;

/// A contact target: position and the object's outward unit normal, in the object frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// Position.
    pub position: Vector3,
    /// Outward unit normal of the object surface.
    pub normal: Vector3,
}

/// The answer of a reachability query.
#[derive(Debug, Clone, PartialEq)]
pub struct Reach<C> {
    /// `R(λ) = ‖C(λ) − C(λ*)‖`.
    pub residual: f64,
    /// The stored configuration of `λ*`.
    pub config: C,
    /// Its adaptability `A` (E Eq. 12); 0 when the hand has none.
    pub adaptability: f64,
}

/// The result of realising a grasp with a hand.
#[derive(Debug, Clone, PartialEq)]
pub struct Realisation<C> {
    /// Final configuration (joints).
    pub config: C,
    /// Hand base pose in the object frame.
    pub pose: Isometry3<f64>,
    /// Per fingertip: distance from its contact (the planned target; the realised contact
    /// when [`Realisation::retargeted`]).
    pub position_errors: Vec<f64>,
    /// Per fingertip: angle (rad) between the fingertip normal and the inward target normal.
    pub normal_errors: Vec<f64>,
    /// Fingertip positions reached, object frame.
    pub fingertips: Vec<Vector3>,
    /// Whether the hand collides with the object or itself (`false` when the hand's test did
    /// not get that far: see [`Realisation::failure`]).
    pub collides: bool,
    /// Why the hand cannot execute this grasp; `None` when it can (the hand's own acceptance
    /// test: for `hand-kin`, pads on their contacts and on the surface, force closure at the
    /// realised contacts, no penetration, no self-collision).
    pub failure: Option<Failure>,
    /// The contacts the realised pads make (surface point nearest each pad and its outward
    /// normal); the planned targets when the hand does not measure them.
    pub contacts: Vec<Target>,
    /// The hand moved the grasp's contacts to where its pads touch ([`Realisation::contacts`]):
    /// they missed the planned ones by more than its tolerance but by little, on the surface.
    /// The planner then reports the realised contacts and their Qµ.
    pub retargeted: bool,
    /// Qµ at [`Realisation::contacts`] as the hand's acceptance test measured it; `None` when
    /// not measured (no test, or it stopped at a pad off its contact).
    pub contact_quality: Option<f64>,
}

/// Why a realised grasp is not executable, most basic cause first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Failure {
    /// A pad is farther than the tolerance from its planned contact.
    OffTarget {
        /// Fingertip (grasp order).
        fingertip: usize,
        /// Its distance from the contact (object units).
        error: f64,
    },
    /// A pad is off the surface (above it or sunk in) by more than the tolerance.
    OffSurface {
        /// Fingertip (grasp order).
        fingertip: usize,
        /// Its signed height over the surface.
        height: f64,
    },
    /// The realised contacts (pads on the true surface, its normals) are not force-closed.
    NotForceClosed {
        /// Qµ at the realised contacts.
        q: f64,
    },
    /// A link other than the grasp fingertips' penetrates the object beyond the tolerance.
    Penetration {
        /// The link.
        link: String,
        /// Penetration depth.
        depth: f64,
    },
    /// A grasp fingertip's own link sinks into the object beyond its (looser) tolerance.
    FingertipPenetration {
        /// The link.
        link: String,
        /// Penetration depth.
        depth: f64,
    },
    /// Two links of the hand collide.
    SelfCollision {
        /// One link.
        a: String,
        /// The other.
        b: String,
    },
}

impl Failure {
    /// A short category name (`off_target`, `off_surface`, `not_force_closed`, `penetration`,
    /// `fingertip_penetration`, `self_collision`).
    pub fn category(&self) -> &'static str {
        match self {
            Failure::OffTarget { .. } => "off_target",
            Failure::OffSurface { .. } => "off_surface",
            Failure::NotForceClosed { .. } => "not_force_closed",
            Failure::Penetration { .. } => "penetration",
            Failure::FingertipPenetration { .. } => "fingertip_penetration",
            Failure::SelfCollision { .. } => "self_collision",
        }
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::OffTarget { fingertip, error } => {
                write!(
                    f,
                    "fingertip {fingertip} is {:.1} mm off its contact",
                    error * 1e3
                )
            }
            Failure::OffSurface { fingertip, height } => write!(
                f,
                "fingertip {fingertip} is {:.1} mm {} the surface",
                height.abs() * 1e3,
                if *height > 0.0 { "above" } else { "below" }
            ),
            Failure::NotForceClosed { q } => {
                write!(f, "the realised contacts are not force-closed (Q = {q:.4})")
            }
            Failure::Penetration { link, depth } => {
                write!(
                    f,
                    "link {link} penetrates the object by {:.1} mm",
                    depth * 1e3
                )
            }
            Failure::FingertipPenetration { link, depth } => write!(
                f,
                "fingertip link {link} sinks {:.1} mm into the object",
                depth * 1e3
            ),
            Failure::SelfCollision { a, b } => write!(f, "links {a} and {b} collide"),
        }
    }
}

/// What the HFTS planner needs from a hand.
pub trait HandModel: Send + Sync {
    /// A hand configuration (joint values, for a real hand).
    type Config: Clone + Debug + Send + Sync;

    /// The object as this hand needs it for realisation, prepared once per plan by
    /// [`HandModel::prepare_object`] (e.g. a distance structure over its surface).
    type Object: Send + Sync;

    /// Prepares the object once: its cloud (object frame, outward normals) and, when known, its
    /// mesh (a `grasp-mesh` mesh; results in its input frame), which makes acceptance exact.
    fn prepare_object(
        &self,
        cloud: &PointCloud,
        mesh: Option<&grasp_mesh::Mesh>,
    ) -> Result<Self::Object, HftsError>;

    /// Fingertips a grasp uses (m).
    fn fingertips(&self) -> usize;

    /// Reachability of contacts (fingertip k at `targets[k]`): the residual of the nearest
    /// stored code and its configuration (E Eq. 11), the most adaptable among near-ties.
    fn reachability(&self, targets: &[Target]) -> Result<Reach<Self::Config>, HftsError>;

    /// The reachability of `targets` if its residual is at most `bound`, else `None` — what the
    /// gaiting search needs (it prunes branches beyond `R_o + ε_R`). Exact; the default asks
    /// [`HandModel::reachability`], tables answer it faster with a bounded search.
    fn reachability_within(
        &self,
        targets: &[Target],
        bound: f64,
    ) -> Result<Option<Reach<Self::Config>>, HftsError> {
        let r = self.reachability(targets)?;
        Ok((r.residual <= bound).then_some(r))
    }

    /// [`HandModel::reachability`]'s answer, or `None` when the hand can tell cheaply that its
    /// residual exceeds `bound` — what the planner asks of a proposal that can only win with a
    /// small residual. An answer must be exactly `reachability`'s (the planner's path may not
    /// depend on which of the two it asked); `None` only when that residual is certainly above
    /// `bound` (never for a NaN bound). The default always answers; tables stop their search
    /// early.
    fn reachability_below(
        &self,
        targets: &[Target],
        bound: f64,
    ) -> Result<Option<Reach<Self::Config>>, HftsError> {
        let _ = bound;
        self.reachability(targets).map(Some)
    }

    /// Whether [`HandModel::reachability_below`] is worth asking: it saves more time on far
    /// proposals than bounding their quality costs the planner (a few µs each). `false` by
    /// default (and for lookups of a few µs); tables searching a high-dimensional code say
    /// `true`.
    fn bounded_lookups_pay(&self) -> bool {
        false
    }

    /// Whether [`HandModel::quality_estimate`] may replace Qµ (the planner then cannot bound a
    /// proposal's quality before its reachability answer). `false` by default; a hand that
    /// overrides `quality_estimate` must say `true`.
    fn estimates_quality(&self) -> bool {
        false
    }

    /// Builds now what [`HandModel::moving_oracle`] would build on its first call (a table's
    /// per-coordinate orders), so that first call inside a time-critical loop — a controller
    /// step — does not pay for it. The default does nothing.
    fn prepare_moving_oracle(&self) {}

    /// An oracle for [`HandModel::reachability_within`] with `bound` fixed and only fingertip
    /// `moving` changing between calls, the others staying at `targets` — what the gaiting
    /// search asks hundreds of times. The default forwards to `reachability_within`; tables
    /// pre-select the entries whose fixed code coordinates are within `bound` (exact: every
    /// coordinate of a code within `bound` is within `bound`).
    fn moving_oracle<'s>(
        &'s self,
        targets: &[Target],
        moving: usize,
        bound: f64,
    ) -> Result<Box<dyn MoveOracle<Self::Config> + 's>, HftsError> {
        let _ = (targets, moving);
        Ok(Box::new(Forward { hand: self, bound }))
    }

    /// A learned estimate of the grasp's quality that replaces Qµ in the planner's objective
    /// `θ = Q − αR` (D §3.4's `R*`), given the contacts and their reachability answer; `None`
    /// (the default) keeps the analytic Qµ. Acceptance is not affected: the hand's own test
    /// still checks force closure at the realised contacts.
    fn quality_estimate(
        &self,
        targets: &[Target],
        reach: &Reach<Self::Config>,
    ) -> Result<Option<f64>, HftsError> {
        let _ = (targets, reach);
        Ok(None)
    }

    /// Realises the grasp from the configuration a query returned: hand pose, joints, errors,
    /// the collision verdict against `object` and, in [`Realisation::failure`], whether the hand
    /// can execute it.
    fn realise(
        &self,
        targets: &[Target],
        start: &Reach<Self::Config>,
        object: &Self::Object,
    ) -> Result<Realisation<Self::Config>, HftsError>;
}

/// Reachability queries of a one-fingertip move (see [`HandModel::moving_oracle`]).
pub trait MoveOracle<C> {
    /// The reachability of `targets` (all fingertips, only the moving one differing from the
    /// oracle's start) if within the bound.
    fn within(&mut self, targets: &[Target]) -> Result<Option<Reach<C>>, HftsError>;

    /// The residual of [`MoveOracle::within`]'s answer, without the configuration (an oracle
    /// can skip copying it).
    fn residual_within(&mut self, targets: &[Target]) -> Result<Option<f64>, HftsError> {
        Ok(self.within(targets)?.map(|r| r.residual))
    }

    /// [`MoveOracle::residual_within`]'s answer, or `None` when it has none or the oracle can
    /// tell cheaply that it exceeds `bound` (an answer, when given, is exactly
    /// `residual_within`'s and may exceed `bound`). The default ignores `bound`; tables stop
    /// their search early.
    fn residual_below(&mut self, targets: &[Target], bound: f64) -> Result<Option<f64>, HftsError> {
        let _ = bound;
        self.residual_within(targets)
    }

    /// Whether [`MoveOracle::within`] would answer; an oracle can stop at the first stored
    /// configuration within the bound instead of finding the nearest.
    fn reaches(&mut self, targets: &[Target]) -> Result<bool, HftsError> {
        Ok(self.within(targets)?.is_some())
    }
}

struct Forward<'s, H: ?Sized> {
    hand: &'s H,
    bound: f64,
}

impl<H: HandModel + ?Sized> MoveOracle<H::Config> for Forward<'_, H> {
    fn within(&mut self, targets: &[Target]) -> Result<Option<Reach<H::Config>>, HftsError> {
        self.hand.reachability_within(targets, self.bound)
    }
}
