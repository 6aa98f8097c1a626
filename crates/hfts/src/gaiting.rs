//! Finger gaiting by optimisation in `Λ_Φ` (E §5, Alg. 8): a breadth-first search from the
//! current grasp that moves one fingertip `f_o` (the Prune rule, E Eq. 20), stops expanding a
//! branch whose reachability residual exceeds `R_o + ε_R`, and keeps the tuple minimising
//! `θ*/w` with `θ* = ‖L − L*‖ + βR` (E Eq. 19).
//!
//! Three scopes ([`GaitScope`]). The paper's ([`GaitScope::Paper`], the default) searches `Λ_Φ`
//! itself: a node of `Λ_Φ` is a tuple of same-level nodes, so the parent of the current
//! (level-0) tuple changes every fingertip and the Prune rule rejects it; what stays is
//! `f_o`'s moves along same-level edges (E Eq. 3: units within `h` hops along parent–child
//! edges — siblings and cousins), a neighbourhood of the current contact. Ours
//! ([`GaitScope::Hierarchy`]) lets `f_o`'s component alone also go up and down `G_Φ` (tuples of
//! mixed levels, not nodes of `Λ_Φ`), which reaches the whole object within the residual bound
//! at the price of exploring most of `G_Φ`; [`GaitScope::BestFirst`] finds the best unit
//! within the bound over the whole object exactly, a branch-and-bound down `G_Φ`'s tree that
//! asks the residual of the few units whose objective bound beats the best found. Every way
//! the other components stay at their current nodes, so tuples the Prune rule rejects are
//! never generated, and the new location is a single fingertip unit (a level-0 node): a
//! coarser node's mean position need not lie on the surface.

use crate::hand::{HandModel, Target};
use crate::{FingertipHierarchy, HftsError, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::{BinaryHeap, VecDeque};

/// Which tuples Alg. 8's breadth-first search walks through (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum GaitScope {
    /// Nodes of `Λ_Φ` only (E §5): `f_o` moves along same-level edges of the level-0 graph.
    #[default]
    Paper,
    /// `f_o`'s component also along parent–child edges of `G_Φ` (mixed-level tuples).
    Hierarchy,
    /// Ours, exact over the whole object: the unit minimising the objective among every unit
    /// `f_o` can move to within the residual bound (the others staying), found best-first
    /// down `G_Φ`'s tree. A subtree is entered in the order of a lower bound of the objective
    /// over its units and skipped once that bound reaches the best found: `‖L − L*‖` moves by
    /// at most `√((m − 1)/m)` times the distance `f_o` moves (the centroid moves by `1/m` of
    /// it), so over units within `r` of a node's position it is at least its value there minus
    /// `√((m − 1)/m) · r`; the residual term is ≥ 0, and with penalties the bound is divided by
    /// the largest penalty the tuple can have. Only units' residuals are asked (a coarse node's
    /// representative is no contact), so unlike [`GaitScope::Hierarchy`] no unit is out of
    /// reach because the route to it passes an unreachable coarse node, and the explored
    /// nodes are the units whose bound was below the best found.
    BestFirst,
}

/// Parameters of one gaiting search.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitParams {
    /// Index of the fingertip to move.
    pub finger: usize,
    /// Target rest lengths `L*` (fingertip to the fingertips' centroid), one per fingertip.
    pub target_rest: Vec<f64>,
    /// ε_R.
    pub epsilon_r: f64,
    /// β.
    pub beta: f64,
    /// Divide θ* by the tuple penalty (E Alg. 8 line 9).
    pub use_penalty: bool,
    /// The search's scope.
    #[serde(default)]
    pub scope: GaitScope,
}

/// The outcome of a gaiting search.
#[derive(Debug, Clone, PartialEq)]
pub struct GaitResult {
    /// The grasp with `f_o` moved (level-0 node ids per fingertip); equal to the input when no
    /// better tuple was found.
    pub tuple: Vec<u32>,
    /// The new location `p` for `f_o`.
    pub position: Vector3,
    /// Outward normal there.
    pub normal: Vector3,
    /// `θ*/w` of the result.
    pub objective: f64,
    /// `θ*/w` of the starting grasp.
    pub start_objective: f64,
    /// Residual of the result.
    pub residual: f64,
    /// Nodes whose residual was computed.
    pub explored: usize,
    /// Explored nodes over all nodes of `G_Φ`.
    pub explored_fraction: f64,
}

/// A subtree to enter in [`GaitScope::BestFirst`]'s search, by its bound.
#[derive(PartialEq)]
struct Open {
    bound: f64,
    id: u32,
}

impl Eq for Open {}

impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}

impl Ord for Open {
    /// A min-heap on the bound, ties by node id.
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        o.bound
            .total_cmp(&self.bound)
            .then_with(|| o.id.cmp(&self.id))
    }
}

/// E Eq. 20: a candidate changes a fingertip other than `fo`.
pub fn prune(current: &[u32], candidate: &[u32], fo: usize) -> bool {
    current
        .iter()
        .zip(candidate)
        .enumerate()
        .any(|(i, (a, b))| i != fo && a != b)
}

/// Rest lengths: distance of each fingertip from the fingertips' centroid (the virtual frame's
/// centre, E Eq. 17).
pub fn rest_lengths(points: &[Vector3]) -> Vec<f64> {
    let c = points.iter().sum::<Vector3>() / points.len() as f64;
    points.iter().map(|p| (p - c).norm()).collect()
}

/// Alg. 8 from `current` (level-0 node ids, one per fingertip).
pub fn gait<H: HandModel>(
    graph: &FingertipHierarchy,
    hand: &H,
    current: &[u32],
    params: &GaitParams,
) -> Result<GaitResult, HftsError> {
    let m = current.len();
    if m != hand.fingertips() {
        return Err(HftsError::param(
            "current",
            m,
            "needs one node per fingertip of the hand",
        ));
    }
    if params.finger >= m {
        return Err(HftsError::param(
            "finger",
            params.finger,
            "no such fingertip",
        ));
    }
    if params.target_rest.len() != m || !params.target_rest.iter().all(|x| x.is_finite()) {
        return Err(HftsError::param(
            "target_rest",
            params.target_rest.len(),
            "needs one finite rest length per fingertip",
        ));
    }
    if !(params.epsilon_r.is_finite() && params.epsilon_r >= 0.0 && params.beta.is_finite()) {
        return Err(HftsError::param(
            "epsilon_r",
            params.epsilon_r,
            "ε_R must be ≥ 0 and β finite",
        ));
    }
    if let Some(&bad) = current
        .iter()
        .find(|&&id| id as usize >= graph.node_count() || graph.node(id).level != 0)
    {
        return Err(HftsError::param(
            "current",
            bad,
            "every fingertip must be at a level-0 node",
        ));
    }
    let fo = params.finger;
    let mut targets: Vec<Target> = current.iter().map(|&id| graph.node(id).target()).collect();
    let mut pts: Vec<Vector3> = targets.iter().map(|t| t.position).collect();
    // ‖L − L*‖ of fingertips at `pts`.
    let deviation = |pts: &[Vector3]| -> f64 {
        let c = pts.iter().sum::<Vector3>() / pts.len() as f64;
        pts.iter()
            .zip(&params.target_rest)
            .map(|(p, b)| ((p - c).norm() - b).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let objective = |pts: &[Vector3], r: f64, w: f64| -> f64 {
        let theta = deviation(pts) + params.beta * r;
        if params.use_penalty { theta / w } else { theta }
    };
    let fixed_w = current
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != fo)
        .map(|(_, &id)| graph.node(id).penalty)
        .fold(f64::INFINITY, f64::min);
    let r0 = hand.reachability(&targets)?.residual;
    let w0 = fixed_w.min(graph.node(current[fo]).penalty);
    let start_objective = objective(&pts, r0, w0);
    let (mut best_node, mut best_obj, mut best_r) = (current[fo], start_objective, r0);
    let n = graph.node_count();
    let mut seen = vec![false; n];
    seen[current[fo] as usize] = true;
    let mut queue: VecDeque<u32> = VecDeque::new();
    let vertical = params.scope == GaitScope::Hierarchy;
    let push_neighbours = |id: u32, queue: &mut VecDeque<u32>, seen: &mut [bool]| {
        let node = graph.node(id);
        let up_down = node
            .parent
            .iter()
            .chain(node.children.iter())
            .filter(|_| vertical);
        for &z in up_down.chain(graph.neighbours(id).iter()) {
            if !seen[z as usize] {
                seen[z as usize] = true;
                queue.push_back(z);
            }
        }
    };
    if params.scope != GaitScope::BestFirst {
        push_neighbours(current[fo], &mut queue, &mut seen);
    }
    let mut oracle = hand.moving_oracle(&targets, fo, r0 + params.epsilon_r)?;
    let mut explored = 0;
    let mut cand = current.to_vec();
    // Two fingertips on one unit is no grasp.
    let taken =
        |id: u32| (0..m).any(|i| i != fo && graph.node(current[i]).units == graph.node(id).units);
    while let Some(id) = queue.pop_front() {
        cand[fo] = id;
        if taken(id) {
            continue;
        }
        debug_assert!(!prune(current, &cand, fo));
        let node = graph.node(id);
        targets[fo] = node.target();
        pts[fo] = node.position;
        explored += 1;
        // A leaf's residual enters the objective; a node above the leaves (the hierarchy
        // scope) only needs to be within the bound for the search to pass through it.
        if node.level == 0 {
            let Some(r) = oracle.residual_within(&targets)? else {
                continue;
            };
            let o = objective(&pts, r, fixed_w.min(node.penalty));
            if o < best_obj {
                (best_node, best_obj, best_r) = (id, o, r);
            }
        } else if !oracle.reaches(&targets)? {
            continue;
        }
        push_neighbours(id, &mut queue, &mut seen);
    }
    if params.scope == GaitScope::BestFirst {
        // A lower bound of the objective over the units of `id`'s subtree (see the scope's
        // docs); −∞ where it cannot bound (a penalty ≤ 0 or NaN).
        let k = ((m as f64 - 1.0) / m as f64).sqrt();
        let lower = |id: u32, pts: &mut [Vector3]| -> f64 {
            let b = graph.subtree_bounds(id);
            pts[fo] = graph.node(id).position;
            let d = deviation(pts);
            // A relative margin for the rounding of the sums above.
            let lb = ((d - k * b.radius) * (1.0 - 1e-9) - 1e-12).max(0.0);
            if !params.use_penalty {
                return lb;
            }
            let w = fixed_w.min(b.max_penalty);
            if b.min_penalty > 0.0 && w > 0.0 {
                lb / w
            } else {
                f64::NEG_INFINITY
            }
        };
        let mut heap = BinaryHeap::new();
        let root = graph.root();
        heap.push(Open {
            bound: lower(root, &mut pts),
            id: root,
        });
        while let Some(Open { bound, id }) = heap.pop() {
            if bound >= best_obj {
                break;
            }
            let node = graph.node(id);
            if node.level > 0 {
                for &c in &node.children {
                    let bound = lower(c, &mut pts);
                    if bound < best_obj {
                        heap.push(Open { bound, id: c });
                    }
                }
                continue;
            }
            if seen[id as usize] || taken(id) {
                continue;
            }
            targets[fo] = node.target();
            pts[fo] = node.position;
            explored += 1;
            // The residual can only matter below (best · w − ‖L − L*‖)/β: the lookup stops
            // early beyond it (with a relative margin for rounding).
            let w = if params.use_penalty {
                fixed_w.min(node.penalty)
            } else {
                1.0
            };
            let limit = if params.beta > 0.0 && w > 0.0 && best_obj.is_finite() {
                let l = (best_obj * w - deviation(&pts)) / params.beta;
                l + 1e-9 * (1.0 + l.abs())
            } else {
                f64::INFINITY
            };
            if let Some(r) = oracle.residual_below(&targets, limit)? {
                let o = objective(&pts, r, fixed_w.min(node.penalty));
                if o < best_obj {
                    (best_node, best_obj, best_r) = (id, o, r);
                }
            }
        }
    }
    let mut tuple = current.to_vec();
    tuple[fo] = best_node;
    let b = graph.node(best_node);
    Ok(GaitResult {
        tuple,
        position: b.position,
        normal: b.normal,
        objective: best_obj,
        start_objective,
        residual: best_r,
        explored,
        explored_fraction: explored as f64 / n as f64,
    })
}
