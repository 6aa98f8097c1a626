//! The learned heuristic as the planner's hand: `hfts::HandModel` for a URDF hand whose
//! reachability comes from a [`Heuristic`] instead of the k-d table.
//!
//! A query encodes the contacts (D Eq. 1), asks the forest for `Θ_γ = E[Θ | C(γ)]` (clamped to
//! the joint limits) and answers the residual `‖C(F(Θ_γ)) − C(γ)‖` of that configuration — the
//! table's residual (C Eq. 5), so the planner's thresholds mean the same with either heuristic —
//! with `Θ_γ` as the configuration to realise from. The forest's density `R(γ)` is available
//! beside it ([`LearnedHand::predict`]). Realisation and acceptance are `hand-kin`'s
//! ([`hand_kin::realise::Realiser::realise_judged`]): the same test of executability as for
//! table hands.

use crate::LearnError;
use crate::forest::Scratch;
use crate::heuristic::{CODE, Heuristic, Kind, code_of_config};
use hand_kin::Hand;
use hand_kin::collision::CollisionModel;
use hand_kin::object::ObjectModel;
use hand_kin::reach::{code_of_targets, prepare_object_model};
use hand_kin::realise::{AcceptParams, RealiseParams, Realiser};
use hfts::hand::{HandModel, Reach, Realisation, Target};
use hfts::{HftsError, PointCloud};

/// A hand planned with a learned heuristic.
pub struct LearnedHand {
    hand: Hand,
    collision: CollisionModel,
    realiser: Realiser,
    heuristic: Heuristic,
}

/// What the heuristic says about a grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// `Θ_γ`, clamped to the joint limits.
    pub config: Vec<f64>,
    /// `ln R(γ)`: the forest's log density at `Θ_γ`.
    pub log_density: f64,
    /// `‖C(F(Θ_γ)) − C(γ)‖`.
    pub residual: f64,
}

impl std::fmt::Debug for LearnedHand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LearnedHand")
            .field("hand", &self.hand.kin().name())
            .field("heuristic", &self.heuristic.kind())
            .finish()
    }
}

/// `‖C(F(q)) − c‖`: how far configuration `q`'s grasp fingertips are from code `c`.
pub(crate) fn code_residual(hand: &Hand, q: &[f64], c: &[f64; CODE]) -> Result<f64, LearnError> {
    let got = code_of_config(hand, q)?;
    Ok(got
        .iter()
        .zip(c)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        .sqrt())
}

impl LearnedHand {
    /// The hand with heuristic `R` (an `R*` heuristic needs the object: not a hand model).
    pub fn new(hand: Hand, heuristic: Heuristic) -> Result<Self, LearnError> {
        if heuristic.kind() != Kind::Reach {
            return Err(LearnError::param(
                "heuristic",
                "R*",
                "the planner's hand model takes R (R* also needs the object's centre of mass)",
            ));
        }
        if heuristic.dofs() != hand.dof_count() {
            return Err(LearnError::Dimension {
                what: "heuristic DOFs",
                got: heuristic.dofs(),
                expected: hand.dof_count(),
            });
        }
        let collision = CollisionModel::new(hand.kin())?;
        let realiser = Realiser::new(
            &hand,
            &collision,
            RealiseParams::default(),
            AcceptParams::default(),
        )?;
        Ok(LearnedHand {
            hand,
            collision,
            realiser,
            heuristic,
        })
    }

    /// The hand.
    pub fn hand(&self) -> &Hand {
        &self.hand
    }

    /// Its collision model.
    pub fn collision(&self) -> &CollisionModel {
        &self.collision
    }

    /// The heuristic.
    pub fn heuristic(&self) -> &Heuristic {
        &self.heuristic
    }

    /// Replaces the heuristic (a new generation), keeping the hand.
    pub fn set_heuristic(&mut self, heuristic: Heuristic) -> Result<(), LearnError> {
        if heuristic.kind() != Kind::Reach || heuristic.dofs() != self.hand.dof_count() {
            return Err(LearnError::param(
                "heuristic",
                format!("{:?} with {} DOFs", heuristic.kind(), heuristic.dofs()),
                "an R heuristic for this hand",
            ));
        }
        self.heuristic = heuristic;
        Ok(())
    }

    /// Sets the acceptance parameters (e.g. the planner's µ).
    pub fn with_accept_params(mut self, accept: AcceptParams) -> Result<Self, LearnError> {
        self.realiser.set_accept_params(accept)?;
        Ok(self)
    }

    /// The heuristic's answer for contacts `targets`.
    pub fn predict(&self, targets: &[Target]) -> Result<Prediction, LearnError> {
        let c = code_of_targets(targets)?;
        let mut q = vec![0.0; self.hand.dof_count()];
        let lp = self
            .heuristic
            .query_into(&c, &mut q, &mut Scratch::default())?;
        self.hand.clamp(&mut q);
        let residual = code_residual(&self.hand, &q, &c)?;
        Ok(Prediction {
            config: q,
            log_density: lp,
            residual,
        })
    }
}

impl HandModel for LearnedHand {
    type Config = Vec<f32>;
    type Object = ObjectModel;

    fn prepare_object(
        &self,
        cloud: &PointCloud,
        mesh: Option<&grasp_mesh::Mesh>,
    ) -> Result<ObjectModel, HftsError> {
        prepare_object_model(cloud, mesh)
    }

    fn fingertips(&self) -> usize {
        3
    }

    fn reachability(&self, targets: &[Target]) -> Result<Reach<Vec<f32>>, HftsError> {
        let p = self.predict(targets).map_err(|e| match e {
            LearnError::Planner(e) => e,
            e => HftsError::Hand(e.to_string()),
        })?;
        Ok(Reach {
            residual: p.residual,
            config: p.config.iter().map(|&x| x as f32).collect(),
            adaptability: 0.0,
        })
    }

    fn realise(
        &self,
        targets: &[Target],
        start: &Reach<Vec<f32>>,
        object: &ObjectModel,
    ) -> Result<Realisation<Vec<f32>>, HftsError> {
        self.realiser
            .realise_judged(&self.hand, &self.collision, object, targets, &start.config)
    }
}
