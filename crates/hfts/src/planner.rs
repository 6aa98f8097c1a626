//! Grasp optimisation in the HFTS: the objective (E Eq. 15), stochastic hill climbing
//! (C Eq. 6, E Eq. 16), Alg. 7 (random-child extension, stopCondition) and Alg. 4
//! (best-child extension), with restarts.

use crate::hand::{HandModel, Reach, Realisation, Target};
use crate::product::Hfts;
use crate::{FingertipHierarchy, FingertipSpace, HftsError, Vector3};
use grasp_wrench::bounds::SupportBounds;
use grasp_wrench::{Contact, Evaluator, Grasp, QualityParams};
use nalgebra::Point3;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// How a level's solution is carried to the level below.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Extension {
    /// Alg. 7 (paper E): a random child tuple.
    RandomChild,
    /// Alg. 4 (paper C): the best child tuple by the objective (an exhaustive argmax when the
    /// children's product has at most `best_child_limit` tuples, else the best of that many
    /// random child tuples — a cap of ours, reported in the result).
    BestChild,
}

/// Parameters of the planner.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlannerParams {
    /// Friction coefficient µ.
    pub mu: f64,
    /// Friction-cone edges.
    pub edges: usize,
    /// α of θ = Q − αR (C: 0.4).
    pub alpha: f64,
    /// ζ of the acceptance probability.
    pub zeta: f64,
    /// Proposals per level (E: 100).
    pub max_iter: usize,
    /// E Fig. 12's stopCondition: leave a level as soon as the grasp is stable and its residual
    /// is below this (E: 0.006); `None` is `stopCondition = false`.
    pub stop_residual: Option<f64>,
    /// Extension rule.
    pub extension: Extension,
    /// Most child tuples the best-child argmax evaluates.
    pub best_child_limit: usize,
    /// Weight θ by the tuple penalty (E Eq. 16); C's Eq. 6 has no penalty.
    pub use_penalty: bool,
    /// Restarts allowed (rounds = restarts + 1 at most).
    pub max_rounds: usize,
    /// Accept only grasps whose residual is at most this.
    pub max_residual: f64,
    /// Accept only realisations whose fingertips are all within this distance of their
    /// targets (`None`: not checked).
    pub max_position_error: Option<f64>,
    /// Score a proposal that is not force-closed by minus the origin's distance from its wrench
    /// hull instead of `Qµ = 0` (our extension, in the spirit of paper A's `Q̃µ`): on the
    /// plateau of unstable grasps the search then climbs towards closure instead of being
    /// driven by the residual alone. Force-closed proposals score `Qµ` as before; acceptance
    /// still requires `Qµ > 0`. `false` is papers C and E's objective.
    pub closure_gap: bool,
    /// End a round on the units' level with the best state it visited that the planner's own
    /// tests pass (force-closed, residual within `max_residual`), when the walk has left it for
    /// one of lower weighted score (our extension: the stochastic climb of E Eq. 16 accepts
    /// worse proposals, and an unstable final state costs the round). A final state of higher
    /// score is kept even when it fails those tests. `false` is papers C and E's Alg. 4/7.
    pub keep_best: bool,
}

impl Default for PlannerParams {
    fn default() -> Self {
        Self {
            mu: 0.5,
            edges: 8,
            alpha: 0.4,
            zeta: 0.002,
            max_iter: 100,
            stop_residual: None,
            extension: Extension::RandomChild,
            best_child_limit: 4096,
            use_penalty: true,
            max_rounds: 10,
            max_residual: 0.05,
            max_position_error: None,
            closure_gap: false,
            keep_best: false,
        }
    }
}

impl PlannerParams {
    /// Paper C's planner: Alg. 4 (best-child extension), no penalties (C Eq. 6).
    pub fn paper_c() -> Self {
        Self {
            extension: Extension::BestChild,
            use_penalty: false,
            ..Self::default()
        }
    }

    /// Paper E's planner: Alg. 7 (random-child extension), penalty-weighted acceptance (E Eq.
    /// 16), with E Fig. 12's stopCondition (stable and R < 0.006).
    pub fn paper_e() -> Self {
        Self {
            extension: Extension::RandomChild,
            use_penalty: true,
            stop_residual: Some(0.006),
            ..Self::default()
        }
    }

    /// The toolkit's search on top of these settings (`grasp plan`'s default): unstable
    /// proposals scored by their distance from force closure ([`Self::closure_gap`]) and each
    /// round ending with its best plannable state ([`Self::keep_best`]). Measured on five real
    /// hands × six objects (README): more cells with an accepted grasp and a shorter time to the
    /// first one than with papers C and E's objective.
    pub fn extended(self) -> Self {
        Self {
            closure_gap: true,
            keep_best: true,
            ..self
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), HftsError> {
        if !(self.mu.is_finite() && self.mu > 0.0) {
            return Err(HftsError::param("mu", self.mu, "µ must be positive"));
        }
        if self.edges < 3 {
            return Err(HftsError::param("edges", self.edges, "need at least 3"));
        }
        if !(self.alpha.is_finite() && self.alpha >= 0.0) {
            return Err(HftsError::param("alpha", self.alpha, "must be ≥ 0"));
        }
        if !(self.zeta.is_finite() && self.zeta > 0.0) {
            return Err(HftsError::param("zeta", self.zeta, "must be positive"));
        }
        if self.max_rounds == 0 {
            return Err(HftsError::param("max_rounds", 0, "must be at least 1"));
        }
        if !(self.max_residual.is_finite() && self.max_residual >= 0.0) {
            return Err(HftsError::param(
                "max_residual",
                self.max_residual,
                "must be ≥ 0",
            ));
        }
        Ok(())
    }
}

/// One planned grasp.
#[derive(Debug, Clone)]
pub struct PlanOutcome<C> {
    /// Units of `Φ` per fingertip.
    pub units: Vec<u32>,
    /// Contact positions (object frame): the planned ones, or where the pads touch when the
    /// hand re-targeted them ([`Realisation::retargeted`]; `units` stay the planned units).
    pub contacts: Vec<Vector3>,
    /// Outward surface normals at the contacts.
    pub normals: Vec<Vector3>,
    /// The contacts the planner chose and the hand was asked to realise (the same as
    /// `contacts` unless the hand re-targeted them).
    pub planned_contacts: Vec<Vector3>,
    /// Qµ of the contacts (the hand's learned estimate instead, when it gives one:
    /// [`HandModel::quality_estimate`]).
    pub q: f64,
    /// Reachability residual R.
    pub residual: f64,
    /// θ = Q − αR (with [`PlannerParams::closure_gap`], Q of an unstable plan is minus its
    /// wrench hull's distance from the origin, while [`Self::q`] reports 0).
    pub theta: f64,
    /// Adaptability of the stored configuration.
    pub adaptability: f64,
    /// The configuration the table returned.
    pub reach: Reach<C>,
    /// The realisation.
    pub realisation: Realisation<C>,
    /// Whether the grasp met every acceptance check (stable, reachable, collision-free, within
    /// the position tolerance, and executable by the hand's own test,
    /// [`Realisation::failure`]); when `false` after `max_rounds`, this is the last round's
    /// grasp.
    pub accepted: bool,
    /// Levels visited, top first.
    pub levels: Vec<usize>,
    /// Proposals evaluated over all rounds.
    pub iterations: usize,
    /// Rounds (1 = no restart).
    pub rounds: usize,
    /// Wall time of the whole call, seconds.
    pub seconds: f64,
}

/// Why a grasp was not accepted, in the order the checks run.
#[derive(Debug, Clone, PartialEq)]
pub enum Rejection {
    /// The planned contacts are not force-closed (Qµ ≤ 0).
    UnstablePlan,
    /// The reachability residual exceeds the bound.
    Unreachable {
        /// The residual R.
        residual: f64,
        /// The bound.
        bound: f64,
    },
    /// The hand's acceptance test failed.
    Hand(crate::hand::Failure),
    /// The hand reported a collision (`Realisation::collides`) without a finer reason.
    Collides,
    /// A pad is farther from its contact than the planner's own tolerance.
    OffTarget,
}

impl Rejection {
    /// A short machine-readable name (`unstable_plan`, `unreachable`, the hand failure's
    /// [`crate::hand::Failure::category`], `collides`, `off_target`).
    pub fn category(&self) -> &'static str {
        match self {
            Rejection::UnstablePlan => "unstable_plan",
            Rejection::Unreachable { .. } => "unreachable",
            Rejection::Hand(f) => f.category(),
            Rejection::Collides => "collides",
            Rejection::OffTarget => "off_target",
        }
    }
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Rejection::UnstablePlan => write!(f, "the planned contacts are not force-closed"),
            Rejection::Unreachable { residual, bound } => {
                write!(
                    f,
                    "reachability residual {residual:.4} over the bound {bound}"
                )
            }
            Rejection::Hand(h) => write!(f, "{h}"),
            Rejection::Collides => write!(f, "the hand collides with the object"),
            Rejection::OffTarget => write!(f, "a pad is off its contact"),
        }
    }
}

impl<C> PlanOutcome<C> {
    /// Why this grasp was not accepted under `params` (the planner's), `None` when it was.
    pub fn rejection(&self, params: &PlannerParams) -> Option<Rejection> {
        if self.accepted {
            None
        } else if self.q <= 0.0 {
            Some(Rejection::UnstablePlan)
        } else if self.residual > params.max_residual {
            Some(Rejection::Unreachable {
                residual: self.residual,
                bound: params.max_residual,
            })
        } else if let Some(f) = &self.realisation.failure {
            Some(Rejection::Hand(f.clone()))
        } else if self.realisation.collides {
            Some(Rejection::Collides)
        } else {
            Some(Rejection::OffTarget)
        }
    }
}

/// The planner: a fingertip space, its hierarchy, a hand and the object's cloud.
pub struct Planner<'a, H: HandModel> {
    space: &'a FingertipSpace,
    hfts: Hfts<'a>,
    hand: &'a H,
    object: &'a H::Object,
    params: PlannerParams,
    eval: Evaluator,
    support: SupportBounds,
    quality: QualityParams,
    grasp: Grasp,
    targets: Vec<Target>,
    /// Proposals dismissed by a support bound alone (no separation walk, no hull): they lose
    /// the comparison they were made for (the annealing step rejects them, or a better child is
    /// already known).
    pub pruned: usize,
    /// Proposals dismissed by the separation walk or by the hull stopped once their loss was
    /// certain.
    pub bounded: usize,
    /// Proposals whose exact Qµ was computed (from the hand's estimate or the hull).
    pub evaluated: usize,
    /// Proposals dismissed before or during their reachability lookup: a support bound on Qµ
    /// left them a chance only with a residual below some bound, and the hand showed theirs
    /// is above it ([`HandModel::reachability_below`]).
    pub unreached: usize,
}

/// A round's final tuple, the levels visited and the proposals made.
type RoundResult<C> = (Scored<C>, Vec<usize>, usize);

/// Value of one tuple.
#[derive(Debug, Clone)]
struct Scored<C> {
    tuple: Vec<u32>,
    q: f64,
    theta: f64,
    weighted: f64,
    reach: Reach<C>,
}

impl<'a, H: HandModel> Planner<'a, H> {
    /// A planner. `object` is what the hand is checked against (from
    /// [`HandModel::prepare_object`], once per object).
    pub fn new(
        space: &'a FingertipSpace,
        graph: &'a FingertipHierarchy,
        hand: &'a H,
        object: &'a H::Object,
        params: PlannerParams,
    ) -> Result<Self, HftsError> {
        params.validate()?;
        let m = hand.fingertips();
        if m < 2 {
            return Err(HftsError::param("fingertips", m, "need at least 2"));
        }
        if graph.levels() < 2 || graph.level(graph.levels() - 2).len() < m {
            return Err(HftsError::param(
                "hierarchy",
                graph.levels(),
                "the level under the root has fewer nodes than fingertips",
            ));
        }
        let quality = QualityParams {
            mu: params.mu,
            edges: params.edges,
            torque_scale: 1.0 / space.extent.max(1e-12),
        };
        quality
            .validate()
            .map_err(|e| HftsError::Hand(e.to_string()))?;
        let c = Contact::new(Point3::origin(), Vector3::z());
        Ok(Self {
            space,
            hfts: Hfts::new(graph, m),
            hand,
            object,
            params,
            eval: Evaluator::new(),
            support: SupportBounds::new(),
            quality,
            grasp: Grasp::new(vec![c; m], Point3::from(space.centroid)),
            targets: Vec::with_capacity(m),
            pruned: 0,
            bounded: 0,
            unreached: 0,
            evaluated: 0,
        })
    }

    /// The product graph.
    pub fn hfts(&self) -> &Hfts<'a> {
        &self.hfts
    }

    /// Contacts (position, outward normal) of a tuple: node representatives.
    pub fn targets_of(&self, tuple: &[u32]) -> Vec<Target> {
        tuple
            .iter()
            .map(|&id| self.hfts.graph.node(id).target())
            .collect()
    }

    /// Qµ of contacts with outward normals.
    pub fn quality(&mut self, targets: &[Target]) -> f64 {
        self.set_contacts(targets);
        self.eval.q(&self.grasp, &self.quality).unwrap_or(0.0)
    }

    /// The planner's grasp at `targets`, with outward normals.
    fn set_contacts(&mut self, targets: &[Target]) {
        for (c, t) in self.grasp.contacts.iter_mut().zip(targets) {
            *c = Contact::new(Point3::from(t.position), -t.normal);
        }
    }

    fn score(&mut self, tuple: &[u32]) -> Result<Scored<H::Config>, HftsError> {
        Ok(self
            .score_above(tuple, f64::NEG_INFINITY)?
            .expect("no floor: every proposal is scored"))
    }

    /// The score of `tuple`, or `None` when its weighted score is certainly `≤ floor` (it would
    /// lose the comparison it is made for): the reachability lookup always runs, but `Qµ` is
    /// bounded first — the support of the wrenches in directions where recent proposals were
    /// weak ([`SupportBounds`], as in grasp-mesh's hill climbing), then the hull stopped as soon
    /// as it certifies the loss. A dismissed proposal is one the exact comparison rejects too
    /// (the bound keeps a relative margin of 1e-9 below the floor), so the search path is the
    /// same as with every `Qµ` computed.
    fn score_above(
        &mut self,
        tuple: &[u32],
        floor: f64,
    ) -> Result<Option<Scored<H::Config>>, HftsError> {
        let mut targets = std::mem::take(&mut self.targets);
        targets.clear();
        targets.extend(tuple.iter().map(|&id| self.hfts.graph.node(id).target()));
        let scored = self.score_targets(&targets, tuple, floor);
        self.targets = targets;
        scored
    }

    /// [`Self::score_above`] with the targets of `tuple` given.
    fn score_targets(
        &mut self,
        targets: &[Target],
        tuple: &[u32],
        floor: f64,
    ) -> Result<Option<Scored<H::Config>>, HftsError> {
        let w = if self.params.use_penalty {
            tuple
                .iter()
                .map(|&id| self.hfts.graph.node(id).penalty)
                .fold(f64::INFINITY, f64::min)
        } else {
            1.0
        };
        // weighted = w·(Q − α·R) ≤ floor whenever R ≥ (Q_ub − floor/w)/α, Q_ub an upper bound
        // on the score's Q: a proposal whose residual certainly exceeds that is dismissed
        // without its exact lookup (the same decision the exact scores would make). Only for
        // hands whose lookups cost more than the bound.
        let alpha = self.params.alpha;
        // Whether this proposal's wrenches are built (`None`: not built yet).
        let mut built = None;
        let reach = if floor.is_finite()
            && w > 0.0
            && alpha > 0.0
            && self.hand.bounded_lookups_pay()
            && !self.hand.estimates_quality()
        {
            let need = floor / w;
            let ok = self.build_wrenches(targets);
            built = Some(ok);
            // An upper bound on the score's quality term (Qµ, or minus the closure gap): the
            // least support over the kept and the coordinate directions, at least 0 (an
            // unstable grasp scores ≤ 0 either way); 0 when the wrenches cannot be built.
            let q_ub = if ok {
                self.support
                    .upper_bound(self.eval.wrench_space(), tuple)
                    .max(0.0)
            } else {
                0.0
            };
            let bound = (q_ub - need) / alpha;
            // The same relative margin as the quality bound's: dismissed proposals lie strictly
            // below the floor.
            let bound = bound + 1e-9 * (1.0 + bound.abs() + need.abs() / alpha);
            if bound < 0.0 {
                self.unreached += 1;
                return Ok(None);
            }
            match self.hand.reachability_below(targets, bound)? {
                Some(r) => r,
                None => {
                    self.unreached += 1;
                    return Ok(None);
                }
            }
        } else {
            self.hand.reachability(targets)?
        };
        let q = match self.hand.quality_estimate(targets, &reach)? {
            Some(q) => q,
            None => {
                // weighted = w·(Qµ − α·residual) ≤ floor  ⟺  Qµ ≤ floor / w + α·residual (w > 0).
                let limit = if w > 0.0 && floor.is_finite() {
                    let l = floor / w + self.params.alpha * reach.residual;
                    l - 1e-9 * (1.0 + l.abs())
                } else {
                    f64::NEG_INFINITY
                };
                let built = match built {
                    Some(ok) => ok,
                    None => self.build_wrenches(targets),
                };
                let Some(q) = self.quality_above_built(built, tuple, limit) else {
                    return Ok(None);
                };
                q
            }
        };
        self.evaluated += 1;
        let theta = q - self.params.alpha * reach.residual;
        Ok(Some(Scored {
            tuple: tuple.to_vec(),
            q,
            theta,
            weighted: w * theta,
            reach,
        }))
    }

    /// Builds the wrenches of `targets` (outward normals) into the evaluator; `false` when they
    /// cannot be built (the grasp then has Qµ = 0, as in [`Self::quality`]).
    fn build_wrenches(&mut self, targets: &[Target]) -> bool {
        self.set_contacts(targets);
        self.eval.build_wrenches(&self.grasp, &self.quality).is_ok()
    }

    /// `Qµ` of the grasp whose wrenches were just built (`built`, from [`Self::build_wrenches`])
    /// if it may exceed `limit` (exact then), `None` when it is certainly `≤ limit`.
    fn quality_above_built(&mut self, built: bool, ids: &[u32], limit: f64) -> Option<f64> {
        if !built {
            return (0.0 > limit).then_some(0.0);
        }
        if self
            .support
            .certifies_at_most(self.eval.wrench_space(), ids, limit)
        {
            self.pruned += 1;
            return None;
        }
        let q = if self.params.closure_gap {
            self.eval.q_or_gap_if_above_built(limit)
        } else {
            self.eval.q_if_above_built(limit)
        };
        match q {
            None => {
                self.bounded += 1;
                self.support.learn_loss(&self.eval);
                None
            }
            Some(q) => {
                if q > 0.0 {
                    self.support.learn_exact(&self.eval, ids);
                }
                Some(q)
            }
        }
    }

    /// One round of Alg. 7 / Alg. 4 from the level under the root down to the units. Returns
    /// the final scored tuple, the levels and the proposals made.
    fn round<R: Rng + ?Sized>(&mut self, rng: &mut R) -> Result<RoundResult<H::Config>, HftsError> {
        let g = self.hfts.graph;
        let top = g.levels() - 2;
        let mut iters = 0;
        let mut levels = Vec::new();
        let mut cur: Option<Scored<H::Config>> = None;
        for l in (0..=top).rev() {
            levels.push(l);
            let start = match &cur {
                None => {
                    let t = self
                        .hfts
                        .random_tuple(l, rng)
                        .expect("checked: the top level has m nodes");
                    self.score(&t)?
                }
                Some(c) => self
                    .extend(&c.tuple.clone(), rng, &mut iters)?
                    .unwrap_or_else(|| c.clone()),
            };
            let mut s = start;
            // A tuple that could not be extended stays on its level: carry it down only when
            // it is on this level.
            if g.node(s.tuple[0]).level != l {
                cur = Some(s);
                continue;
            }
            // On the units' level, with `keep_best`: the best plannable state visited.
            let keep = self.params.keep_best && l == 0;
            let max_residual = self.params.max_residual;
            let plannable = |x: &Scored<H::Config>| x.q > 0.0 && x.reach.residual <= max_residual;
            let mut best: Option<Scored<H::Config>> = None;
            if keep && plannable(&s) {
                best = Some(s.clone());
            }
            for _ in 0..self.params.max_iter {
                let Some(t) = self.hfts.random_neighbour(&s.tuple, rng) else {
                    break;
                };
                iters += 1;
                // The draw first (scoring draws nothing, so the stream is the same): a proposal
                // whose score is certainly below the acceptance floor is not scored exactly.
                let r = rng.random::<f64>();
                let floor = accept_floor(s.weighted, r, self.params.zeta);
                if let Some(c) = self.score_above(&t, floor)? {
                    let p = accept_probability(s.weighted, c.weighted, self.params.zeta);
                    if p >= r {
                        s = c;
                        if keep
                            && plannable(&s)
                            && best.as_ref().is_none_or(|b| s.weighted > b.weighted)
                        {
                            best = Some(s.clone());
                        }
                    }
                }
                if let Some(r) = self.params.stop_residual
                    && s.q > 0.0
                    && s.reach.residual < r
                {
                    break;
                }
            }
            if let Some(b) = best
                && b.weighted >= s.weighted
            {
                s = b;
            }
            cur = Some(s);
        }
        Ok((cur.expect("at least one level"), levels, iters))
    }

    fn extend<R: Rng + ?Sized>(
        &mut self,
        t: &[u32],
        rng: &mut R,
        iters: &mut usize,
    ) -> Result<Option<Scored<H::Config>>, HftsError> {
        match self.params.extension {
            Extension::RandomChild => match self.hfts.random_child(t, rng) {
                Some(c) => {
                    *iters += 1;
                    Ok(Some(self.score(&c)?))
                }
                None => Ok(None),
            },
            Extension::BestChild => {
                let hfts = self.hfts;
                let mut best: Option<Scored<H::Config>> = None;
                let mut consider = |this: &mut Self, c: Vec<u32>| -> Result<(), HftsError> {
                    *iters += 1;
                    let floor = best.as_ref().map_or(f64::NEG_INFINITY, |b| b.weighted);
                    if let Some(s) = this.score_above(&c, floor)?
                        && best.as_ref().is_none_or(|b| s.weighted > b.weighted)
                    {
                        best = Some(s);
                    }
                    Ok(())
                };
                if hfts.child_count(t) <= self.params.best_child_limit as f64 {
                    for c in hfts.children(t) {
                        consider(self, c)?;
                    }
                } else {
                    for _ in 0..self.params.best_child_limit {
                        if let Some(c) = hfts.random_child(t, rng) {
                            consider(self, c)?;
                        }
                    }
                }
                Ok(best)
            }
        }
    }

    /// Plans one grasp: rounds of the multilevel search until a grasp is stable, within
    /// `max_residual`, collision-free and (optionally) within the position tolerance, or
    /// `max_rounds` rounds have run.
    pub fn plan<R: Rng + ?Sized>(
        &mut self,
        rng: &mut R,
    ) -> Result<PlanOutcome<H::Config>, HftsError> {
        let t0 = Instant::now();
        let mut iterations = 0;
        let mut rounds = 0;
        loop {
            rounds += 1;
            let (s, levels, it) = self.round(rng)?;
            iterations += it;
            // A round whose plan fails the planner's own tests is not realised (realisation is
            // the costly step and could not make it acceptable), except the last round's, which
            // is returned.
            let planned = s.q > 0.0 && s.reach.residual <= self.params.max_residual;
            if !planned && rounds < self.params.max_rounds {
                continue;
            }
            let targets = self.targets_of(&s.tuple);
            let realisation = self.hand.realise(&targets, &s.reach, self.object)?;
            let within = self
                .params
                .max_position_error
                .is_none_or(|tol| realisation.position_errors.iter().all(|e| *e <= tol));
            let accepted = s.q > 0.0
                && s.reach.residual <= self.params.max_residual
                && !realisation.collides
                && realisation.failure.is_none()
                && within;
            if accepted || rounds >= self.params.max_rounds {
                let g = self.hfts.graph;
                // A re-targeted grasp is the one at the realised contacts, with their quality.
                let (contacts, q) = match (realisation.retargeted, realisation.contact_quality) {
                    (true, Some(q)) => (&realisation.contacts, q),
                    // The objective's gap of an unstable plan is not a quality: Qµ = 0 there.
                    _ => (&targets, s.q.max(0.0)),
                };
                return Ok(PlanOutcome {
                    units: s.tuple.iter().map(|&id| g.node(id).units[0]).collect(),
                    contacts: contacts.iter().map(|t| t.position).collect(),
                    normals: contacts.iter().map(|t| t.normal).collect(),
                    planned_contacts: targets.iter().map(|t| t.position).collect(),
                    q,
                    residual: s.reach.residual,
                    theta: s.theta,
                    adaptability: s.reach.adaptability,
                    reach: s.reach,
                    realisation,
                    accepted,
                    levels,
                    iterations,
                    rounds,
                    seconds: t0.elapsed().as_secs_f64(),
                });
            }
        }
    }

    /// The fingertip space.
    pub fn space(&self) -> &FingertipSpace {
        self.space
    }
}

/// The weighted score below which a proposal is rejected by [`accept_probability`] against
/// `current` for the draw `r ∈ [0, 1)`: the probability is increasing in the candidate's score
/// and reaches `r` at `current − ζ·ln(1/r − 1)`. `−∞` for `r ≤ 0` (every proposal is accepted)
/// and for non-finite inputs (no floor).
pub fn accept_floor(current: f64, r: f64, zeta: f64) -> f64 {
    if !(r > 0.0 && r < 1.0 && current.is_finite() && zeta > 0.0 && zeta.is_finite()) {
        return f64::NEG_INFINITY;
    }
    let f = current - zeta * (1.0 / r - 1.0).ln();
    if f.is_finite() { f } else { f64::NEG_INFINITY }
}

/// E Eq. 16: `(1 + exp((w θ − w′ θ′)/ζ))⁻¹`, computed without overflow.
pub fn accept_probability(current: f64, candidate: f64, zeta: f64) -> f64 {
    let x = (current - candidate) / zeta;
    if x > 700.0 {
        0.0
    } else if x < -700.0 {
        1.0
    } else {
        1.0 / (1.0 + x.exp())
    }
}
