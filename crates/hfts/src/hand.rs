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

use crate::{HftsError, PointCloud, Vector3};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::fmt::Debug;
use std::num::NonZero;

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
    /// Per fingertip: distance from its contact target.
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

/// Indices of the code coordinates that involve contact `f` of `m` (its distances and normal
/// differences), in [`code_into`]'s order.
pub fn code_dims_of(m: usize, f: usize) -> Vec<usize> {
    let pairs = m * m.saturating_sub(1) / 2;
    let mut out = Vec::new();
    let mut k = 0;
    for i in 0..m {
        for j in i + 1..m {
            if i == f || j == f {
                out.push(k);
                out.push(pairs + k);
            }
            k += 1;
        }
    }
    out.sort_unstable();
    out
}

/// Fingertip positions and pad normals (the inward surface normals: pads press into the object)
/// of `targets`, written into the first `targets.len()` slots; non-finite targets are errors.
pub fn pads_of(
    targets: &[Target],
    pts: &mut [Vector3],
    ns: &mut [Vector3],
) -> Result<(), HftsError> {
    if targets.len() > pts.len() || targets.len() > ns.len() {
        return Err(HftsError::Hand(format!(
            "{} contacts: too many",
            targets.len()
        )));
    }
    for (k, t) in targets.iter().enumerate() {
        if !(t
            .position
            .iter()
            .chain(t.normal.iter())
            .all(|x| x.is_finite()))
        {
            return Err(HftsError::Hand(format!("contact {k} is not finite")));
        }
        pts[k] = t.position;
        ns[k] = -t.normal;
    }
    Ok(())
}

/// Length of the code of `m` contacts: pairwise distances and normal differences.
pub const fn code_len(m: usize) -> usize {
    m * m.saturating_sub(1)
}

/// The affine-invariant code of m contacts (D Eq. 1 for m = 3; pairwise distances then pairwise
/// normal differences for any m — 6 values for 3 contacts, 12 for 4, as E's `6 × (m − 2)`),
/// written into `out`. Pairs are taken in the order (0,1), (0,2), …, (1,2), ….
///
/// Errors: `normals` not as many as `points`, or `out` shorter than [`code_len`]`(m)`.
pub fn code_into(
    points: &[Vector3],
    normals: &[Vector3],
    out: &mut [f64],
) -> Result<(), HftsError> {
    let m = points.len();
    if normals.len() != m {
        return Err(HftsError::param(
            "normals",
            normals.len(),
            "one normal per contact point",
        ));
    }
    if out.len() < code_len(m) {
        return Err(HftsError::param(
            "code buffer",
            out.len(),
            "shorter than code_len(contacts) = contacts × (contacts − 1)",
        ));
    }
    code_unchecked(points, normals, out);
    Ok(())
}

/// [`code_into`] for buffers sized by the caller.
pub(crate) fn code_unchecked(points: &[Vector3], normals: &[Vector3], out: &mut [f64]) {
    let m = points.len();
    let mut k = 0;
    for i in 0..m {
        for j in i + 1..m {
            out[k] = (points[i] - points[j]).norm();
            k += 1;
        }
    }
    for i in 0..m {
        for j in i + 1..m {
            out[k] = (normals[i] - normals[j]).norm();
            k += 1;
        }
    }
}

/// A reachability table: stored configurations with their contact codes (dimension `K =
/// m(m−1)`) in a k-d tree, queried for the nearest code; among codes within `tie` of the
/// nearest, the most adaptable wins (E's prioritised lookup).
#[derive(Debug, Clone)]
pub struct ReachTable<C, const K: usize> {
    tree: ImmutableKdTree<f32, K>,
    codes: Vec<[f64; K]>,
    configs: Vec<C>,
    adaptability: Vec<f64>,
    /// Near-tie tolerance on the residual.
    pub(crate) tie: f64,
    /// Residuals are exact up to this; beyond it the query is bounded (see [`ReachTable::query`]).
    pub(crate) cap: f64,
    /// Leaf budget of [`ReachTable::query`]'s best-bin-first search (`usize::MAX`: exact).
    pub(crate) leaves: usize,
    bbf: crate::bbf::BbfTree<K>,
    uniform_adaptability: bool,
    /// Per coordinate: the values sorted ascending and the entries in that order.
    sorted: Vec<(Vec<f64>, Vec<u32>)>,
}

/// Read access to the fields (their invariants are kept by the constructors).
impl<C, const K: usize> ReachTable<C, K> {
    /// Near-tie tolerance on the residual.
    pub fn tie(&self) -> f64 {
        self.tie
    }

    /// Residuals are exact up to this; beyond it the query is bounded (see [`ReachTable::query`]).
    pub fn cap(&self) -> f64 {
        self.cap
    }

    /// Leaf budget of [`ReachTable::query`]'s best-bin-first search (`usize::MAX`: exact).
    pub fn leaves(&self) -> usize {
        self.leaves
    }
}

impl<C: Clone, const K: usize> ReachTable<C, K> {
    /// A table from `(code, config, adaptability)` entries.
    pub fn new(entries: Vec<([f64; K], C, f64)>, tie: f64) -> Result<Self, HftsError> {
        if entries.is_empty() {
            return Err(HftsError::Hand("the reachability table is empty".into()));
        }
        if let Some(i) = entries
            .iter()
            .position(|(c, _, a)| !c.iter().all(|x| x.is_finite()) || !a.is_finite())
        {
            return Err(HftsError::Hand(format!(
                "reachability entry {i} has a non-finite code or adaptability"
            )));
        }
        let mut codes = Vec::with_capacity(entries.len());
        let mut configs = Vec::with_capacity(entries.len());
        let mut adaptability = Vec::with_capacity(entries.len());
        for (c, cfg, a) in entries {
            codes.push(c);
            configs.push(cfg);
            adaptability.push(a);
        }
        let uniform_adaptability = adaptability.iter().all(|a| *a == adaptability[0]);
        let codes32: Vec<[f32; K]> = codes.iter().map(|c| c.map(|x| x as f32)).collect();
        let sorted = (0..K)
            .map(|k| {
                let mut order: Vec<u32> = (0..codes.len() as u32).collect();
                order.sort_by(|&a, &b| codes[a as usize][k].total_cmp(&codes[b as usize][k]));
                let vals = order.iter().map(|&i| codes[i as usize][k]).collect();
                (vals, order)
            })
            .collect();
        Ok(Self {
            tree: ImmutableKdTree::new_from_slice(&codes32),
            bbf: crate::bbf::BbfTree::new(&codes32)?,
            codes,
            configs,
            adaptability,
            tie,
            cap: f64::INFINITY,
            leaves: usize::MAX,
            uniform_adaptability,
            sorted,
        })
    }

    /// Sets the exactness cap of residuals (NaN or ≤ 0 means none).
    pub fn with_cap(mut self, cap: f64) -> Self {
        self.cap = if cap > 0.0 { cap } else { f64::INFINITY };
        self
    }

    /// Sets the leaf budget of [`ReachTable::query`] (0 or `usize::MAX`: exact search).
    pub fn with_leaf_budget(mut self, leaves: usize) -> Self {
        self.leaves = if leaves == 0 { usize::MAX } else { leaves };
        self
    }

    /// Entries.
    pub fn len(&self) -> usize {
        self.codes.len()
    }

    /// The stored codes (see [`code_into`]), in entry order.
    pub fn codes(&self) -> &[[f64; K]] {
        &self.codes
    }

    /// Never true (construction rejects empty tables).
    pub fn is_empty(&self) -> bool {
        self.codes.is_empty()
    }

    /// Entry `i`: code, configuration, adaptability; `None` beyond [`ReachTable::len`].
    pub fn entry(&self, i: usize) -> Option<(&[f64; K], &C, f64)> {
        Some((self.codes.get(i)?, &self.configs[i], self.adaptability[i]))
    }

    /// Nearest stored code to `code`: `(index, residual)`, the most adaptable among entries
    /// within `tie` of the nearest. The residual is always the true f64 distance to the
    /// returned entry's code.
    ///
    /// The search is best-bin-first ([`crate::bbf`]): cells in order of their distance to the
    /// query, so the nearest code is usually met within a few leaves and the rest of the search
    /// only proves it. Two bounds make it approximate, both documented on the table:
    /// * [`ReachTable::leaves`] (default exact): stop after that many leaves of 16 codes and
    ///   answer the best code met. FLANN's `checks`; what the thesis's k-d tree lookups used.
    ///   Measured on the 10⁶-sample Allegro table (`cargo run --release -p hand-kin --example
    ///   query_time`), the budget our tables use finds the exact nearest code for most queries
    ///   and a residual within a few per cent of it for the rest (see the table's docs).
    /// * [`ReachTable::cap`]: once no unvisited cell is within `cap` and the best code met lies
    ///   beyond it, stop — such grasps are unreachable anyway, and proving their nearest code
    ///   visits most of the table (45 µs on 10⁵ codes in 6-D with an exact search).
    ///
    /// Near-ties are taken among the codes the search met.
    pub fn query(&self, code: &[f64; K]) -> (usize, f64) {
        let q = code.map(|x| x as f32);
        let use_tie = self.tie > 0.0 && !self.uniform_adaptability;
        // Slack for f32 rounding so no f64 tie is missed.
        let tie = if use_tie {
            self.tie as f32 * (1.0 + 1e-4) + 1e-6
        } else {
            1e-6
        };
        let cap = if self.cap.is_finite() {
            self.cap as f32 * (1.0 + 1e-4)
        } else {
            f32::INFINITY
        };
        let mut ties = Vec::with_capacity(8);
        let found = self.bbf.search(&q, self.leaves, tie, cap, Some(&mut ties));
        // The nearest in f64 among the f32 candidates, then E's tie rule.
        let mut nearest = (found.item, self.distance(found.item, code));
        for &(_, i) in &ties {
            let d = self.distance(i as usize, code);
            if d < nearest.1 || (d == nearest.1 && (i as usize) < nearest.0) {
                nearest = (i as usize, d);
            }
        }
        if !use_tie {
            return nearest;
        }
        let mut pick = nearest;
        for &(_, i) in &ties {
            let i = i as usize;
            let d = self.distance(i, code);
            if d > nearest.1 + self.tie {
                continue;
            }
            let a = (self.adaptability[i], std::cmp::Reverse(i));
            if a > (self.adaptability[pick.0], std::cmp::Reverse(pick.0)) {
                pick = (i, d);
            }
        }
        pick
    }

    /// The `k` entries with the nearest codes to `code`, nearest first: `(index, residual)`.
    /// Exact (a k-d tree search; slower than [`ReachTable::query`] for far codes — for
    /// occasional use such as trying alternative configurations in a realisation).
    pub fn nearest_k(&self, code: &[f64; K], k: usize) -> Vec<(usize, f64)> {
        let Some(k) = NonZero::new(k.min(self.codes.len())) else {
            return Vec::new();
        };
        let q = code.map(|x| x as f32);
        let mut v: Vec<(usize, f64)> = self
            .tree
            .nearest_n::<SquaredEuclidean>(&q, k)
            .into_iter()
            .map(|n| (n.item as usize, self.distance(n.item as usize, code)))
            .collect();
        v.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        v
    }

    /// Residual against entry `i`, in f64.
    fn distance(&self, i: usize, code: &[f64; K]) -> f64 {
        self.codes[i]
            .iter()
            .zip(code)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt()
    }

    /// E's prioritised lookup: the most adaptable entry within `tie` of the nearest (and within
    /// `bound`).
    fn prefer_adaptable(&self, code: &[f64; K], nearest: (usize, f64), bound: f64) -> (usize, f64) {
        let mut pick = nearest;
        if self.tie > 0.0 && !self.uniform_adaptability {
            let r = (nearest.1 + self.tie).min(bound) as f32 * (1.0 + 1e-4);
            let q = code.map(|x| x as f32);
            for c in self.tree.within_unsorted::<SquaredEuclidean>(&q, r * r) {
                let i = c.item as usize;
                let d = self.distance(i, code);
                if d > nearest.1 + self.tie || d > bound {
                    continue;
                }
                let a = (self.adaptability[i], std::cmp::Reverse(i));
                if a > (self.adaptability[pick.0], std::cmp::Reverse(pick.0)) {
                    pick = (i, d);
                }
            }
        }
        pick
    }

    /// Nearest stored code within `bound` of `code` (tie rule as in [`ReachTable::query`]), or
    /// `None`. Exact, and fast when `bound` is small.
    pub fn query_within(&self, code: &[f64; K], bound: f64) -> Option<(usize, f64)> {
        let q = code.map(|x| x as f32);
        let b = bound as f32 * (1.0 + 1e-4);
        let nn = self.tree.nearest_n_within::<SquaredEuclidean>(
            &q,
            b * b,
            NonZero::new(1).expect("1"),
            false,
        );
        let i = nn.first()?.item as usize;
        let d = self.distance(i, code);
        if d > bound {
            return None;
        }
        Some(self.prefer_adaptable(code, (i, d), bound))
    }

    /// The entries whose coordinates outside `free` are all within `bound` of `code`'s: the
    /// only candidates for `query_within(c, bound)` of any code `c` that agrees with `code`
    /// outside `free`.
    pub fn subset(&self, code: &[f64; K], free: &[usize], bound: f64) -> Subset<K> {
        let fixed: Vec<usize> = (0..K).filter(|k| !free.contains(k)).collect();
        let b2 = bound * bound;
        // Scan only the entries whose most selective fixed coordinate is within the bound
        // (a range of that coordinate's sorted order).
        let range = |k: usize| {
            let (vals, order) = &self.sorted[k];
            let lo = vals.partition_point(|v| *v < code[k] - bound);
            let hi = vals.partition_point(|v| *v <= code[k] + bound);
            (lo, hi, order)
        };
        let (lo, hi, order) = fixed
            .iter()
            .map(|&k| range(k))
            .min_by_key(|(lo, hi, _)| hi - lo)
            .unwrap_or((0, self.codes.len(), &self.sorted[0].1));
        let mut idx = Vec::new();
        let mut codes = Vec::new();
        for &i in &order[lo..hi] {
            let c = &self.codes[i as usize];
            let f: f64 = fixed
                .iter()
                .map(|&k| (c[k] - code[k]) * (c[k] - code[k]))
                .sum();
            if f <= b2 {
                idx.push(i);
                codes.push(*c);
            }
        }
        Subset {
            tree: (!codes.is_empty()).then(|| ImmutableKdTree::new_from_slice(&codes)),
            idx,
            bound,
        }
    }

    /// [`ReachTable::query_within`] restricted to a [`Subset`] (its own small k-d tree, f64).
    /// Exact for codes that agree with the subset's code outside its free coordinates.
    pub fn query_subset(&self, sub: &Subset<K>, code: &[f64; K]) -> Option<(usize, f64)> {
        let tree = sub.tree.as_ref()?;
        let nn = tree.nearest_n_within::<SquaredEuclidean>(
            code,
            sub.bound * sub.bound,
            NonZero::new(1).expect("1"),
            false,
        );
        let first = nn.first()?;
        let nearest = first.distance.sqrt();
        let mut pick = (sub.idx[first.item as usize] as usize, nearest);
        if self.tie > 0.0 && !self.uniform_adaptability {
            let lim = (nearest + self.tie).min(sub.bound);
            for c in tree.within_unsorted::<SquaredEuclidean>(code, lim * lim) {
                let i = sub.idx[c.item as usize] as usize;
                if (self.adaptability[i], std::cmp::Reverse(i))
                    > (self.adaptability[pick.0], std::cmp::Reverse(pick.0))
                {
                    pick = (i, c.distance.sqrt());
                }
            }
        }
        Some(pick)
    }

    /// The [`Reach`] of entry `i` at residual `r`; `None` beyond [`ReachTable::len`].
    pub fn reach(&self, i: usize, r: f64) -> Option<Reach<C>> {
        Some(Reach {
            residual: r,
            config: self.configs.get(i)?.clone(),
            adaptability: self.adaptability[i],
        })
    }
}

/// A pre-selected part of a [`ReachTable`] (see [`ReachTable::subset`]).
#[derive(Debug)]
pub struct Subset<const K: usize> {
    tree: Option<ImmutableKdTree<f64, K>>,
    idx: Vec<u32>,
    bound: f64,
}

impl<const K: usize> Subset<K> {
    /// Entries selected.
    pub fn len(&self) -> usize {
        self.idx.len()
    }

    /// Whether none was selected.
    pub fn is_empty(&self) -> bool {
        self.idx.is_empty()
    }
}

/// Per fingertip: distance from its target, and angle (rad) between its pad normal and the
/// inward target normal — the errors a [`Realisation`] reports.
pub fn contact_errors(
    tips: &[Vector3],
    pad_normals: &[Vector3],
    targets: &[Target],
) -> (Vec<f64>, Vec<f64>) {
    let pos = tips
        .iter()
        .zip(targets)
        .map(|(p, t)| (p - t.position).norm())
        .collect();
    let ang = pad_normals
        .iter()
        .zip(targets)
        .map(|(n, t)| n.dot(&(-t.normal)).clamp(-1.0, 1.0).acos())
        .collect();
    (pos, ang)
}

/// Least-squares rigid transform `T` minimising `Σ ‖T aᵢ − bᵢ‖²` (Kabsch, with the reflection
/// fix).
pub fn rigid_fit(a: &[Vector3], b: &[Vector3]) -> Isometry3<f64> {
    let n = a.len() as f64;
    let ca = a.iter().sum::<Vector3>() / n;
    let cb = b.iter().sum::<Vector3>() / n;
    let mut h = Matrix3::zeros();
    for (x, y) in a.iter().zip(b) {
        h += (x - ca) * (y - cb).transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u.expect("u"), svd.v_t.expect("v"));
    let mut d = Matrix3::identity();
    if (vt.transpose() * u.transpose()).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = vt.transpose() * d * u.transpose();
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let t = cb - rot * ca;
    Isometry3::from_parts(Translation3::from(t), rot)
}

/// A stored fingertip placement of the hand-free model: positions and fingertip (pad) normals
/// in the hand frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Placement {
    /// Fingertip positions.
    pub points: Vec<Vector3>,
    /// Fingertip pad normals (pointing out of the pad, toward the object).
    pub normals: Vec<Vector3>,
}

/// Parameters of the hand-free model's sampled placements.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TriangleHandParams {
    /// Fingertips (3 or 4: one thumb against 2 or 3 fingers).
    pub fingertips: usize,
    /// Range of the thumb-to-fingers aperture.
    pub aperture: (f64, f64),
    /// Largest spread between neighbouring fingers.
    pub spread: f64,
    /// Largest tilt of a pad normal away from the grasp centre (rad).
    pub tilt: f64,
    /// Placements sampled.
    pub samples: usize,
    /// Residuals are exact up to this (see [`ReachTable::query`]); `f64::INFINITY` for always.
    pub cap: f64,
}

impl Default for TriangleHandParams {
    fn default() -> Self {
        Self {
            fingertips: 3,
            aperture: (0.03, 0.16),
            spread: 0.08,
            tilt: 0.6,
            samples: 100_000,
            cap: 0.1,
        }
    }
}

enum Table {
    Three(ReachTable<Placement, 6>),
    Four(ReachTable<Placement, 12>),
}

/// The hand-free [`HandModel`]: sampled fingertip triangles (or quadrilaterals), no
/// kinematics, no body. See the module documentation.
pub struct TriangleHand {
    params: TriangleHandParams,
    table: Table,
}

impl TriangleHand {
    /// Samples the placements with `rng`.
    pub fn sample<R: Rng + ?Sized>(
        params: &TriangleHandParams,
        rng: &mut R,
    ) -> Result<Self, HftsError> {
        let m = params.fingertips;
        if !(3..=4).contains(&m) {
            return Err(HftsError::param(
                "fingertips",
                m,
                "the hand-free model has 3 or 4 fingertips",
            ));
        }
        let (a0, a1) = params.aperture;
        if !(a0.is_finite() && a1.is_finite() && a0 > 0.0 && a1 >= a0) || params.samples == 0 {
            return Err(HftsError::param(
                "aperture",
                format!("{a0}..{a1}, {} samples", params.samples),
                "needs 0 < min ≤ max and at least one sample",
            ));
        }
        let mut placements = Vec::with_capacity(params.samples);
        for _ in 0..params.samples {
            placements.push(sample_placement(params, rng));
        }
        let table = match m {
            3 => {
                Table::Three(ReachTable::new(entries::<6>(&placements), 1e-3)?.with_cap(params.cap))
            }
            _ => {
                Table::Four(ReachTable::new(entries::<12>(&placements), 1e-3)?.with_cap(params.cap))
            }
        };
        Ok(Self {
            params: *params,
            table,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &TriangleHandParams {
        &self.params
    }
}

fn entries<const K: usize>(placements: &[Placement]) -> Vec<([f64; K], Placement, f64)> {
    placements
        .iter()
        .map(|p| {
            let mut c = [0.0; K];
            code_unchecked(&p.points, &p.normals, &mut c);
            (c, p.clone(), 0.0)
        })
        .collect()
}

fn sample_placement<R: Rng + ?Sized>(p: &TriangleHandParams, rng: &mut R) -> Placement {
    let m = p.fingertips;
    let aperture = rng.random_range(p.aperture.0..=p.aperture.1);
    let mut points = Vec::with_capacity(m);
    // Thumb at −z, fingers at +z spread along x, all with some slack in y.
    points.push(Vector3::new(
        rng.random_range(-0.2..0.2) * p.spread,
        rng.random_range(-0.2..0.2) * p.spread,
        -aperture / 2.0,
    ));
    let total = rng.random_range(0.1..1.0) * p.spread * (m - 2) as f64;
    for k in 0..m - 1 {
        let x = if m == 2 {
            0.0
        } else {
            -total / 2.0 + total * k as f64 / (m - 2) as f64
        };
        points.push(Vector3::new(
            x,
            rng.random_range(-0.2..0.2) * p.spread,
            aperture / 2.0 + rng.random_range(-0.2..0.2) * aperture,
        ));
    }
    let c = points.iter().sum::<Vector3>() / m as f64;
    let normals = points
        .iter()
        .map(|q| {
            let toward = (c - q).normalize();
            // Tilt by a random angle ≤ tilt about a random axis orthogonal to `toward`.
            let mut axis = toward.cross(&Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ));
            if axis.norm() < 1e-9 {
                axis = toward.cross(&Vector3::x());
            }
            let rot = Rotation3::from_axis_angle(
                &nalgebra::Unit::new_normalize(axis),
                rng.random_range(0.0..=p.tilt),
            );
            rot * toward
        })
        .collect();
    Placement { points, normals }
}

impl TriangleHand {
    /// Fingertip positions and pad normals (inward surface normals) of valid targets.
    fn prepare(&self, targets: &[Target]) -> Result<([Vector3; 4], [Vector3; 4]), HftsError> {
        let m = self.params.fingertips;
        if targets.len() != m {
            return Err(HftsError::Hand(format!(
                "{} contacts for a {m}-fingertip hand",
                targets.len()
            )));
        }
        let mut pts = [Vector3::zeros(); 4];
        let mut ns = [Vector3::zeros(); 4];
        pads_of(targets, &mut pts, &mut ns)?;
        Ok((pts, ns))
    }

    fn lookup(
        &self,
        targets: &[Target],
        bound: Option<f64>,
    ) -> Result<Option<Reach<Placement>>, HftsError> {
        let (pts, ns) = self.prepare(targets)?;
        fn ask<const K: usize>(
            t: &ReachTable<Placement, K>,
            pts: &[Vector3],
            ns: &[Vector3],
            bound: Option<f64>,
        ) -> Option<Reach<Placement>> {
            let mut c = [0.0; K];
            code_unchecked(pts, ns, &mut c);
            let (i, r) = match bound {
                None => Some(t.query(&c)),
                Some(b) => t.query_within(&c, b),
            }?;
            t.reach(i, r)
        }
        Ok(match &self.table {
            Table::Three(t) => ask(t, &pts[..3], &ns[..3], bound),
            Table::Four(t) => ask(t, &pts[..4], &ns[..4], bound),
        })
    }
}

enum SubsetOf {
    Three(Subset<6>),
    Four(Subset<12>),
}

struct TriangleOracle<'s> {
    hand: &'s TriangleHand,
    sub: SubsetOf,
}

impl MoveOracle<Placement> for TriangleOracle<'_> {
    fn within(&mut self, targets: &[Target]) -> Result<Option<Reach<Placement>>, HftsError> {
        let (pts, ns) = self.hand.prepare(targets)?;
        let m = targets.len();
        Ok(match (&self.hand.table, &self.sub) {
            (Table::Three(t), SubsetOf::Three(s)) => {
                let mut c = [0.0; 6];
                code_unchecked(&pts[..m], &ns[..m], &mut c);
                t.query_subset(s, &c).and_then(|(i, r)| t.reach(i, r))
            }
            (Table::Four(t), SubsetOf::Four(s)) => {
                let mut c = [0.0; 12];
                code_unchecked(&pts[..m], &ns[..m], &mut c);
                t.query_subset(s, &c).and_then(|(i, r)| t.reach(i, r))
            }
            _ => unreachable!("the oracle is built from its hand's table"),
        })
    }
}

impl HandModel for TriangleHand {
    type Config = Placement;
    /// No body, nothing to collide: the object is not needed.
    type Object = ();

    fn prepare_object(
        &self,
        _cloud: &PointCloud,
        _mesh: Option<&grasp_mesh::Mesh>,
    ) -> Result<(), HftsError> {
        Ok(())
    }

    fn moving_oracle<'s>(
        &'s self,
        targets: &[Target],
        moving: usize,
        bound: f64,
    ) -> Result<Box<dyn MoveOracle<Placement> + 's>, HftsError> {
        let (pts, ns) = self.prepare(targets)?;
        let m = targets.len();
        if moving >= m {
            return Err(HftsError::param("moving", moving, "no such fingertip"));
        }
        let free = code_dims_of(m, moving);
        let sub = match &self.table {
            Table::Three(t) => {
                let mut c = [0.0; 6];
                code_unchecked(&pts[..m], &ns[..m], &mut c);
                SubsetOf::Three(t.subset(&c, &free, bound))
            }
            Table::Four(t) => {
                let mut c = [0.0; 12];
                code_unchecked(&pts[..m], &ns[..m], &mut c);
                SubsetOf::Four(t.subset(&c, &free, bound))
            }
        };
        Ok(Box::new(TriangleOracle { hand: self, sub }))
    }

    fn fingertips(&self) -> usize {
        self.params.fingertips
    }

    fn reachability(&self, targets: &[Target]) -> Result<Reach<Placement>, HftsError> {
        self.lookup(targets, None)
            .map(|r| r.expect("an unbounded lookup always answers"))
    }

    fn reachability_within(
        &self,
        targets: &[Target],
        bound: f64,
    ) -> Result<Option<Reach<Placement>>, HftsError> {
        self.lookup(targets, Some(bound))
    }

    fn realise(
        &self,
        targets: &[Target],
        start: &Reach<Placement>,
        _object: &(),
    ) -> Result<Realisation<Placement>, HftsError> {
        let pl = &start.config;
        if targets.len() != pl.points.len() {
            return Err(HftsError::Hand(format!(
                "{} contacts for a {}-fingertip placement",
                targets.len(),
                pl.points.len()
            )));
        }
        let goal: Vec<Vector3> = targets.iter().map(|t| t.position).collect();
        let pose = rigid_fit(&pl.points, &goal);
        let fingertips: Vec<Vector3> = pl
            .points
            .iter()
            .map(|p| pose * nalgebra::Point3::from(*p))
            .map(|p| p.coords)
            .collect();
        let normals: Vec<Vector3> = pl.normals.iter().map(|n| pose.rotation * n).collect();
        let (position_errors, normal_errors) = contact_errors(&fingertips, &normals, targets);
        Ok(Realisation {
            config: pl.clone(),
            pose,
            position_errors,
            normal_errors,
            fingertips,
            collides: false,
            failure: None,
            contacts: targets.to_vec(),
            contact_quality: None,
        })
    }
}
