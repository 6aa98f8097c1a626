//! Finger gaiting inside the controller (E §5): the HFTS search (hfts Alg. 8) for F1 and F2
//! in parallel, the smaller objective kept; and the baseline of \[32\], which relocates a
//! fingertip from the rest lengths alone, without the object's shape.

use crate::{AdaptError, Vector3};
use hfts::FingertipHierarchy;
use hfts::gaiting::{GaitParams, GaitScope, gait};
use hfts::hand::HandModel;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Parameters of the gaiting search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitSettings {
    /// ε_R: how much the reachability residual may grow.
    pub epsilon_r: f64,
    /// β of E Eq. 19: metres of `‖L − L*‖` one unit of reachability residual R is worth.
    pub beta: f64,
    /// Divide θ* by the tuple's penalty (E Alg. 8 line 9).
    pub use_penalty: bool,
    /// The search's scope: the paper's `Λ_Φ` (a neighbourhood of the contact) or ours through
    /// the whole hierarchy (see [`hfts::gaiting`]).
    #[serde(default)]
    pub scope: GaitScope,
}

impl Default for GaitSettings {
    fn default() -> Self {
        Self {
            epsilon_r: 0.005,
            beta: 0.05,
            use_penalty: true,
            scope: GaitScope::Paper,
        }
    }
}

/// A planned relocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitPlan {
    /// The moving finger: 0 = F1, 1 = F2.
    pub finger: usize,
    /// New contact location (object frame) on the surface: a fingertip unit.
    pub position: Vector3,
    /// Outward normal there.
    pub normal: Vector3,
    /// `θ*/w` after the move.
    pub objective: f64,
    /// `θ*/w` before.
    pub start_objective: f64,
    /// `‖L − L*‖` after the move, m.
    pub rest_residual: f64,
    /// Nodes explored (both searches).
    pub explored: usize,
    /// Explored nodes over all nodes of `G_Φ` (the larger of the two searches).
    pub explored_fraction: f64,
    /// Time of the two searches run in parallel, s (see [`Gaiter::plan_timed`]).
    pub seconds: f64,
}

/// The HFTS gaiting planner for a three-fingered grasp.
pub struct Gaiter<'a, H> {
    graph: &'a FingertipHierarchy,
    hand: &'a H,
    order: [usize; 3],
    leaves: Vec<(u32, Vector3)>,
    settings: GaitSettings,
}

impl<'a, H: HandModel + Sync> Gaiter<'a, H> {
    /// `order[i]` is the hand's fingertip index of the paper's finger `i` (F1, F2, F3 = thumb).
    pub fn new(
        graph: &'a FingertipHierarchy,
        hand: &'a H,
        order: [usize; 3],
        settings: GaitSettings,
    ) -> Result<Self, AdaptError> {
        let m = hand.fingertips();
        let mut sorted = order;
        sorted.sort_unstable();
        if m != 3 || sorted != [0, 1, 2] {
            return Err(AdaptError::CannotStart {
                why: format!(
                    "gaiting needs a three-fingertip hand model and a permutation of 0..3, got {m} fingertips and {order:?}"
                ),
            });
        }
        if !(settings.epsilon_r.is_finite()
            && settings.epsilon_r >= 0.0
            && settings.beta.is_finite())
        {
            return Err(AdaptError::param(
                "epsilon_r",
                settings.epsilon_r,
                "ε_R ≥ 0, β finite",
            ));
        }
        // The table's orders for the searches' subsets now, not in the first controller step
        // that gaits.
        hand.prepare_moving_oracle();
        let leaves = (0..graph.node_count() as u32)
            .filter(|&id| graph.node(id).level == 0)
            .map(|id| (id, graph.node(id).position))
            .collect();
        Ok(Self {
            graph,
            hand,
            order,
            leaves,
            settings,
        })
    }

    /// The hierarchy.
    pub fn graph(&self) -> &FingertipHierarchy {
        self.graph
    }

    /// The level-0 node nearest to each contact (object frame), in the hand's order.
    pub fn tuple_of(&self, contacts: &[Vector3; 3]) -> Vec<u32> {
        let mut t = vec![0u32; 3];
        for (i, c) in contacts.iter().enumerate() {
            let best = self
                .leaves
                .iter()
                .min_by(|a, b| {
                    (a.1 - c)
                        .norm_squared()
                        .total_cmp(&(b.1 - c).norm_squared())
                })
                .map_or(0, |l| l.0);
            t[self.order[i]] = best;
        }
        t
    }

    /// Alg. 8 for F1 and F2 (in parallel) towards `target` rest lengths (paper order, m) from
    /// `contacts` (object frame, paper order); the smaller objective is kept. `None` when
    /// neither search finds a better location.
    pub fn plan(
        &self,
        contacts: &[Vector3; 3],
        target: &[f64; 3],
    ) -> Result<Option<GaitPlan>, AdaptError> {
        Ok(self.plan_timed(contacts, target)?.0)
    }

    /// [`Gaiter::plan`] with the time it took, s (also when it plans nothing): the node lookup
    /// of the contacts plus the longer of the two searches, each timed on the thread that runs
    /// it — the wall time with a core per search, as on the robot. (Timing the `rayon::join`
    /// from outside would add whatever other work a waiting thread steals meanwhile when the
    /// planner runs inside a parallel batch of trials.)
    pub fn plan_timed(
        &self,
        contacts: &[Vector3; 3],
        target: &[f64; 3],
    ) -> Result<(Option<GaitPlan>, f64), AdaptError> {
        if !contacts.iter().all(|c| c.iter().all(|x| x.is_finite())) {
            return Err(AdaptError::param(
                "contacts",
                format!("{contacts:?}"),
                "must be finite",
            ));
        }
        if !target.iter().all(|x| x.is_finite() && *x > 0.0) {
            return Err(AdaptError::param(
                "target_rest",
                format!("{target:?}"),
                "finite and > 0",
            ));
        }
        let t0 = Instant::now();
        let cur = self.tuple_of(contacts);
        let mut rest = vec![0.0; 3];
        for i in 0..3 {
            rest[self.order[i]] = target[i];
        }
        let run = |finger: usize| {
            let t = Instant::now();
            let r = gait(
                self.graph,
                self.hand,
                &cur,
                &GaitParams {
                    finger: self.order[finger],
                    target_rest: rest.clone(),
                    epsilon_r: self.settings.epsilon_r,
                    beta: self.settings.beta,
                    use_penalty: self.settings.use_penalty,
                    scope: self.settings.scope,
                },
            );
            (r, t.elapsed().as_secs_f64())
        };
        let lookup = t0.elapsed().as_secs_f64();
        let ((a, ta), (b, tb)) = rayon::join(|| run(0), || run(1));
        let (a, b) = (a?, b?);
        let seconds = lookup + ta.max(tb);
        let explored = a.explored + b.explored;
        let fraction = a.explored_fraction.max(b.explored_fraction);
        let (finger, best) = if a.objective <= b.objective {
            (0, a)
        } else {
            (1, b)
        };
        if best.tuple == cur {
            return Ok((None, seconds));
        }
        let mut pts = *contacts;
        pts[finger] = best.position;
        let rest_residual = rest_residual(&pts, target);
        Ok((
            Some(GaitPlan {
                finger,
                position: best.position,
                normal: best.normal,
                objective: best.objective,
                start_objective: best.start_objective,
                rest_residual,
                explored,
                explored_fraction: fraction,
                seconds,
            }),
            seconds,
        ))
    }
}

/// `‖L − L*‖`: how far the rest lengths of `contacts` (to their centroid, E Eq. 17's frame
/// centre) are from `target`, m.
pub fn rest_residual(contacts: &[Vector3; 3], target: &[f64; 3]) -> f64 {
    let c = (contacts[0] + contacts[1] + contacts[2]) / 3.0;
    (0..3)
        .map(|i| ((contacts[i] - c).norm() - target[i]).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The baseline \[32\] (adaptation without shape knowledge): the finger among F1, F2 whose rest
/// length is farthest from its target is sent to the point at the target rest length along
/// its current direction from the frame's centre; the object's surface is not consulted, so
/// the point need not lie on it (E Fig. 16). Returns (finger, point).
pub fn baseline_target(contacts: &[Vector3; 3], target: &[f64; 3]) -> (usize, Vector3) {
    let c = (contacts[0] + contacts[1] + contacts[2]) / 3.0;
    let l: [f64; 3] = std::array::from_fn(|i| (contacts[i] - c).norm());
    let finger = if (l[0] - target[0]).abs() >= (l[1] - target[1]).abs() {
        0
    } else {
        1
    };
    let r = contacts[finger] - c;
    let n = r.norm();
    let u = if n > 0.0 { r / n } else { Vector3::x() };
    (finger, c + u * target[finger])
}
