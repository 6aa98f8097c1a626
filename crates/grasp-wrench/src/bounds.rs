//! Exact, cheap upper bounds on `Qµ` for a search that evaluates many similar grasps and only
//! needs to know whether each one beats a threshold (B's hill climbing, E's annealing).
//!
//! For a force-closed wrench set, `Qµ = min_j λ_j` is the largest radius of a ball about the
//! origin inside the hull, so it is at most the support `max_i ⟨u, w_i⟩` of the wrenches in
//! *any* unit direction `u`. A direction in which a similar grasp was weak is likely to be one in
//! which this grasp is weak too; testing a handful of them costs a few dot products per wrench
//! and settles most losers without the separation walk or a hull. [`SupportBounds`] keeps those
//! directions: the ones that recently certified a loss ("killer" directions, most recently
//! useful first), the weakest facets of the last grasp evaluated exactly (rebuilt from the new
//! grasp's wrenches when a contact they touch moved), and the 12 coordinate directions.

use crate::quality::ActiveFacet;
use crate::{Evaluator, WrenchSpace};

/// How many directions that recently certified a loss are tried.
pub const KILLERS: usize = 32;
/// How many of the weakest facets of the last exactly evaluated grasp are tried.
pub const WEAK: usize = 32;

/// Directions whose support bounds `Qµ` of similar grasps from above.
///
/// The grasps are described by one identifier per contact (a mesh face, a fingertip-space
/// node): the weakest facets keep their normal for a grasp whose contacts under the facet's
/// vertices are the same, and are rebuilt from the new wrenches otherwise. Wrench spaces must
/// have the layout of [`WrenchSpace::build`] (contact-major, the same edges per contact).
#[derive(Debug, Clone, Default)]
pub struct SupportBounds {
    killers: Vec<[f64; 6]>,
    weak: Vec<(ActiveFacet, u32)>,
    weak_ids: Vec<u32>,
}

impl SupportBounds {
    /// No directions yet.
    pub fn new() -> Self {
        Self {
            killers: Vec::with_capacity(KILLERS + 1),
            weak: Vec::with_capacity(WEAK),
            weak_ids: Vec::new(),
        }
    }

    /// Whether `Qµ` of the grasp with wrenches `w` and contact identifiers `ids` is certainly
    /// `≤ limit` by the support of `w` in a kept direction or a coordinate direction. `false`
    /// means "not shown", never "above". Directions that settle it move to the front.
    pub fn certifies_at_most(&mut self, w: &WrenchSpace, ids: &[u32], limit: f64) -> bool {
        if !(limit >= 0.0) {
            // Qµ ≥ 0 always; a negative (or NaN) limit is never certified.
            return false;
        }
        // Is the support of the wrenches in `d` at most `limit`? Stops at the first wrench
        // beyond it.
        let below = |d: &[f64; 6]| {
            w.points()
                .iter()
                .all(|p| (0..6).map(|k| p[k] * d[k]).sum::<f64>() <= limit)
        };
        if let Some(i) = self.killers.iter().position(below) {
            // Most recently useful first.
            self.killers[..=i].rotate_right(1);
            return true;
        }
        // The weakest facets rebuilt from this grasp's wrenches; facets whose contacts did not
        // move keep their normal.
        let changed = self.changed(ids);
        // Measured once for every rebuilt direction (it was once per facet).
        let mut scale = None;
        let hit = self.weak.iter().position(|(f, mask)| {
            let d = if mask & changed == 0 {
                Some(f.normal)
            } else {
                f.direction_in_scaled(w, *scale.get_or_insert_with(|| w.scale()))
            };
            d.is_some_and(|d| below(&d))
        });
        if let Some(i) = hit {
            self.weak[..=i].rotate_right(1);
            return true;
        }
        coordinate_bound(w) <= limit
    }

    /// The contacts (bits, up to 32) whose identifiers differ from the weak facets' grasp's.
    fn changed(&self, ids: &[u32]) -> u32 {
        (0..ids.len().min(32))
            .filter(|&i| self.weak_ids.get(i) != Some(&ids[i]))
            .fold(0u32, |m, i| m | 1 << i)
    }

    /// The least support of `w` over the killer directions, the weak facets whose contacts did
    /// not move and the coordinate directions: an upper bound on `Qµ` of the grasp with
    /// wrenches `w` and contact identifiers `ids` (directions [`SupportBounds::certifies_at_most`]
    /// compares with its limit; nothing is reordered).
    pub fn upper_bound(&self, w: &WrenchSpace, ids: &[u32]) -> f64 {
        let support = |d: &[f64; 6]| {
            w.points()
                .iter()
                .map(|p| (0..6).map(|k| p[k] * d[k]).sum::<f64>())
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let mut best = self
            .killers
            .iter()
            .map(support)
            .fold(f64::INFINITY, f64::min);
        let changed = self.changed(ids);
        // Only the weak facets whose contacts did not move (rebuilding the others costs more
        // than the bound saves).
        for (f, mask) in &self.weak {
            if mask & changed == 0 {
                best = best.min(support(&f.normal));
            }
        }
        best.min(coordinate_bound(w))
    }

    /// After [`Evaluator::q_if_above`] (or `_built`) returned `None`: keeps the direction that
    /// certified the loss, if the evaluator has one ([`Evaluator::bound_direction`]).
    pub fn learn_loss(&mut self, eval: &Evaluator) {
        if let Some(d) = eval.bound_direction() {
            // A neighbour that loses usually loses the same way.
            self.killers.insert(0, d);
            self.killers.truncate(KILLERS);
        }
    }

    /// After an exact, positive `Qµ` of the grasp with contact identifiers `ids`: its weakest
    /// facets become the rebuilt bounds, each with the mask of the contacts its vertices belong
    /// to.
    pub fn learn_exact(&mut self, eval: &Evaluator, ids: &[u32]) {
        let per = (eval.wrench_space().points().len() / ids.len().max(1)).max(1);
        self.weak.clear();
        self.weak.extend(eval.weak_facets(WEAK).map(|f| {
            let mask = f.verts.iter().fold(0u32, |m, &v| {
                m | 1u32.checked_shl((v as usize / per) as u32).unwrap_or(0)
            });
            (f, mask)
        }));
        self.weak_ids.clear();
        self.weak_ids.extend_from_slice(ids);
    }
}

/// The least support of `w` over the 12 coordinate directions `±e_k`.
fn coordinate_bound(w: &WrenchSpace) -> f64 {
    (0..6)
        .map(|k| {
            let (mut hi, mut lo) = (f64::NEG_INFINITY, f64::INFINITY);
            for p in w.points() {
                hi = hi.max(p[k]);
                lo = lo.min(p[k]);
            }
            hi.min(-lo)
        })
        .fold(f64::INFINITY, f64::min)
}
