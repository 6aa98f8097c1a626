//! Pure manifold-based planning (D §3.4): `R*` as the planner's hand model, its posterior in
//! place of the analytic quality.
//!
//! `R* : (r, C(γ)) ↦ (Θ_γ, R*(γ))` is a forest trained on executed grasps only, so its density is
//! high where grasps like the ones that held lie. The planner's objective `θ = Q − αR` needs a
//! quality on Q's scale; **our normalisation** (D gives none): `Q̂(γ) = Q_ref · exp((ln R*(γ) −
//! L_ref) / d)`, with `L_ref` the median log density of the training grasps at their own inputs,
//! `Q_ref` their median analytic Qµ and `d` the hand's DOFs — a typical executed grasp scores its
//! typical quality, and the score falls with the per-DOF density ratio away from the experiences;
//! it is capped at `4 Q_ref`. The configuration `Θ_γ` comes from `R*` too. Acceptance stays
//! hand-kin's, force closure at the realised contacts included. An `R*` hand is bound to one object
//! (`r` needs its centre of mass).
//!
//! **Fall-back to R (D §3.4: "R* is not generative for new types of objects").** D does not say
//! how a new type is recognised; ours: an object is unfamiliar when fewer than half of the
//! planner's proposals on it reach `L_5`, the 5th percentile of R*'s log density on its own
//! training grasps; [`plan_with_fallback`] then plans with `R` instead.

use crate::evolve::Object;
use crate::execute::{Trial, trials};
use crate::forest::{ForestParams, Scratch};
use crate::hand::{LearnedHand, code_residual};
use crate::heuristic::{CODE, Heuristic, code_of_config};
use crate::{LearnError, Samples};
use grasp_wrench::stats::{median, quantile};
use hand_kin::Hand;
use hand_kin::object::ObjectModel;
use hand_kin::reach::code_of_targets;
use hfts::hand::{HandModel, Reach, Realisation, Target, pads_of};
use hfts::planner::PlannerParams;
use hfts::{HftsError, PointCloud, Vector3};
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicUsize, Ordering};

/// `R*` with its calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Star {
    heuristic: Heuristic,
    /// `L_ref`.
    pub log_density_ref: f64,
    /// `Q_ref`.
    pub quality_ref: f64,
    /// `L_5`: the 5th percentile of the training grasps' log densities.
    pub log_density_floor: f64,
}

impl Star {
    /// Trains `R*` on executed grasps: configurations, their `r` and their analytic Qµ.
    pub fn train(
        hand: &Hand,
        configs: &Samples,
        r: &[f64],
        q: &[f64],
        params: &ForestParams,
    ) -> Result<Star, LearnError> {
        if q.len() != configs.len() {
            return Err(LearnError::Dimension {
                what: "qualities (one per experience)",
                got: q.len(),
                expected: configs.len(),
            });
        }
        let heuristic = Heuristic::train_star(hand, configs, r, params)?;
        let mut s = Scratch::default();
        let mut out = vec![0.0; hand.dof_count()];
        let mut logs = Vec::with_capacity(configs.len());
        for (c, &ri) in configs.rows().zip(r) {
            let mut input = vec![ri];
            input.extend(code_of_config(hand, c)?);
            logs.push(heuristic.query_into(&input, &mut out, &mut s)?);
        }
        Ok(Star {
            heuristic,
            log_density_ref: median(&logs).unwrap_or(0.0),
            quality_ref: median(q).unwrap_or(0.0).max(1e-6),
            log_density_floor: quantile(&logs, 0.05).unwrap_or(f64::NEG_INFINITY),
        })
    }

    /// The forest.
    pub fn heuristic(&self) -> &Heuristic {
        &self.heuristic
    }
}

/// A hand planning one object with `R*` (configuration and quality), realised by `base`.
pub struct StarHand<'a> {
    base: &'a LearnedHand,
    star: &'a Star,
    com: Vector3,
    /// Proposals scored, and those at or above `L_5`.
    scored: AtomicUsize,
    familiar: AtomicUsize,
}

impl<'a> StarHand<'a> {
    /// `R*` for the object whose centre of mass is `com` (object frame).
    pub fn new(base: &'a LearnedHand, star: &'a Star, com: Vector3) -> Result<Self, LearnError> {
        if star.heuristic.dofs() != base.hand().dof_count() {
            return Err(LearnError::Dimension {
                what: "R* DOFs",
                got: star.heuristic.dofs(),
                expected: base.hand().dof_count(),
            });
        }
        Ok(StarHand {
            base,
            star,
            com,
            scored: AtomicUsize::new(0),
            familiar: AtomicUsize::new(0),
        })
    }

    /// The share of proposals scored so far whose R* density reached `L_5` (`None` before any).
    pub fn familiar_share(&self) -> Option<f64> {
        let n = self.scored.load(Ordering::Relaxed);
        (n > 0).then(|| self.familiar.load(Ordering::Relaxed) as f64 / n as f64)
    }

    /// `(Θ_γ, ln R*(γ), residual)` for contacts `targets`.
    fn query(&self, targets: &[Target]) -> Result<(Vec<f64>, f64, f64), HftsError> {
        let c = code_of_targets(targets)?;
        let mut pts = [Vector3::zeros(); 3];
        let mut ns = [Vector3::zeros(); 3];
        pads_of(targets, &mut pts, &mut ns)?;
        let centre = pts.iter().sum::<Vector3>() / 3.0;
        let mut input = [0.0; CODE + 1];
        input[0] = (centre - self.com).norm();
        input[1..].copy_from_slice(&c);
        let hand = self.base.hand();
        let mut q = vec![0.0; hand.dof_count()];
        let lp = self
            .star
            .heuristic
            .query_into(&input, &mut q, &mut Scratch::default())
            .map_err(|e| HftsError::Hand(e.to_string()))?;
        hand.clamp(&mut q);
        let residual = code_residual(hand, &q, &c).map_err(|e| HftsError::Hand(e.to_string()))?;
        Ok((q, lp, residual))
    }
}

impl HandModel for StarHand<'_> {
    type Config = Vec<f32>;
    type Object = ObjectModel;

    fn prepare_object(
        &self,
        cloud: &PointCloud,
        mesh: Option<&grasp_mesh::Mesh>,
    ) -> Result<ObjectModel, HftsError> {
        self.base.prepare_object(cloud, mesh)
    }

    fn fingertips(&self) -> usize {
        3
    }

    fn reachability(&self, targets: &[Target]) -> Result<Reach<Vec<f32>>, HftsError> {
        let (q, _, residual) = self.query(targets)?;
        Ok(Reach {
            residual,
            config: q.iter().map(|&x| x as f32).collect(),
            adaptability: 0.0,
        })
    }

    fn estimates_quality(&self) -> bool {
        true
    }

    fn quality_estimate(
        &self,
        targets: &[Target],
        _reach: &Reach<Vec<f32>>,
    ) -> Result<Option<f64>, HftsError> {
        let (_, lp, _) = self.query(targets)?;
        self.scored.fetch_add(1, Ordering::Relaxed);
        if lp >= self.star.log_density_floor {
            self.familiar.fetch_add(1, Ordering::Relaxed);
        }
        let d = self.base.hand().dof_count() as f64;
        let s = &self.star;
        let q = s.quality_ref * ((lp - s.log_density_ref) / d).exp();
        Ok(Some(if q.is_finite() {
            q.min(4.0 * s.quality_ref)
        } else {
            0.0
        }))
    }

    fn realise(
        &self,
        targets: &[Target],
        start: &Reach<Vec<f32>>,
        object: &ObjectModel,
    ) -> Result<Realisation<Vec<f32>>, HftsError> {
        self.base.realise(targets, start, object)
    }
}

/// Plans `attempts` grasps on `object` with R*, or — when the object is unfamiliar to R* (module
/// docs) — with `base`'s R. Returns the trials and whether it fell back.
pub fn plan_with_fallback(
    base: &LearnedHand,
    star: &Star,
    object: &Object,
    params: PlannerParams,
    attempts: usize,
    seed: u64,
) -> Result<(Vec<Trial>, bool), LearnError> {
    let sh = StarHand::new(base, star, object.com)?;
    let t = trials(
        &sh,
        base.hand(),
        &object.input,
        &object.com,
        params,
        attempts,
        attempts,
        seed,
    )?;
    if sh.familiar_share().is_some_and(|f| f >= 0.5) {
        return Ok((t, false));
    }
    let t = trials(
        base,
        base.hand(),
        &object.input,
        &object.com,
        params,
        attempts,
        attempts,
        seed,
    )?;
    Ok((t, true))
}
