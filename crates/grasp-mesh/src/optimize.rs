//! Multilevel contact optimisation (B §3–4): the objective θ (Eq. 1–2), hill climbing over the
//! Cartesian product of η-rings with memoisation (Alg. 3), extension by face matching, and the
//! multilevel paradigm (Alg. 2); initialisations and the two baselines of B §5.

use crate::{Hierarchy, Mesh, MeshError, Vector3};
use grasp_wrench::{ActiveFacet, Contact, Evaluator, Grasp, Point3, QualityParams};
use rand::Rng;
use rustc_hash::FxHashMap as HashMap;
use serde::{Deserialize, Serialize};

/// How large a neighbourhood hill climbing searches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Neighbourhood {
    /// The η-th order ring for every contact.
    Fixed(usize),
    /// η = 2 while the current grasp is not force-closed, else 1 (B §4.3, "adaptive").
    Adaptive,
}

/// Parameters of the objective and the search. `Default` is B §5's: m = 3, r = 0.5, α = 4,
/// µ = 1, η = 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlanParams {
    /// Number of contacts m ≥ 2.
    pub contacts: usize,
    /// Reachability bound r (normalised units: the farthest vertex is at distance 1).
    pub reach: f64,
    /// Penalty factor α.
    pub alpha: f64,
    /// Friction coefficient µ.
    pub mu: f64,
    /// Friction-cone edges.
    pub edges: usize,
    /// Neighbourhood rule.
    pub neighbourhood: Neighbourhood,
    /// Safety cap on hill-climbing steps per level.
    pub max_steps: usize,
}

impl Default for PlanParams {
    fn default() -> Self {
        Self {
            contacts: 3,
            reach: 0.5,
            alpha: 4.0,
            mu: 1.0,
            edges: 8,
            neighbourhood: Neighbourhood::Fixed(1),
            max_steps: 500,
        }
    }
}

impl PlanParams {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), MeshError> {
        let bad = |name, value: String, reason| {
            Err(MeshError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        if self.contacts < 2 || self.contacts > MAX_CONTACTS {
            return bad("contacts", self.contacts.to_string(), "must be 2 … 8");
        }
        if !(self.reach.is_finite() && self.reach > 0.0) {
            return bad("reach", self.reach.to_string(), "must be finite and > 0");
        }
        if !(self.alpha.is_finite() && self.alpha >= 0.0) {
            return bad("alpha", self.alpha.to_string(), "must be finite and ≥ 0");
        }
        if let Neighbourhood::Fixed(0) = self.neighbourhood {
            return bad("eta", "0".into(), "must be ≥ 1");
        }
        self.quality().validate()?;
        Ok(())
    }

    fn quality(&self) -> QualityParams {
        QualityParams {
            mu: self.mu,
            edges: self.edges,
            torque_scale: 1.0,
        }
    }
}

/// B Eq. 1: `R(g) = 1/m Σ ‖p_i − ψ‖`, ψ the centroid of the contacts.
pub fn reachability(points: &[Vector3]) -> f64 {
    let c: Vector3 = points.iter().sum::<Vector3>() / points.len() as f64;
    points.iter().map(|p| (p - c).norm()).sum::<f64>() / points.len() as f64
}

/// B Eq. 2: `θ = Q − (e^{α(R − r)} − 1)` if `R > r`, else `Q`.
pub fn theta(q: f64, reach: f64, r: f64, alpha: f64) -> f64 {
    if reach > r {
        q - ((alpha * (reach - r)).exp() - 1.0)
    } else {
        q
    }
}

/// Most contacts a grasp may have ([`PlanParams::validate`]).
pub const MAX_CONTACTS: usize = 8;
/// How many directions that recently certified a loss the bound tries.
const KILLERS: usize = 32;
/// How many of the weakest facets of the last exactly evaluated grasp the bound tries.
const WEAK: usize = 32;

/// The value of one candidate grasp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Value {
    /// θ.
    pub theta: f64,
    /// Qµ.
    pub q: f64,
    /// R.
    pub reach: f64,
}

/// A grasp's faces, sorted, padded with `u32::MAX`: the memo key (no allocation per grasp).
type Key = [u32; MAX_CONTACTS];

/// Evaluates face-midpoint grasps on one level with memoisation (B §4.3's look-up table).
pub struct LevelObjective<'a> {
    mesh: &'a Mesh,
    params: PlanParams,
    eval: Evaluator,
    memo: HashMap<Key, Value>,
    bounds: HashMap<Key, f64>,
    killers: Vec<[f64; 6]>,
    weak: Vec<(ActiveFacet, u32)>,
    weak_faces: Vec<u32>,
    /// Grasps whose exact θ was computed (memo misses that may beat the best so far).
    pub evaluations: usize,
    /// Grasps dismissed by a support bound alone (no separation walk, no hull).
    pub pruned: usize,
    /// Grasps dismissed by the separation walk or by the hull stopped early, once θ ≤ the best
    /// so far was certain.
    pub bounded: usize,
    grasp: Grasp,
    pts: Vec<Vector3>,
    key: Key,
}

impl<'a> LevelObjective<'a> {
    /// An objective on `mesh`; errors when `params` are out of range ([`PlanParams::validate`]).
    pub fn new(mesh: &'a Mesh, params: PlanParams) -> Result<Self, MeshError> {
        params.validate()?;
        let contact = Contact::new(Point3::origin(), Vector3::z());
        Ok(Self {
            mesh,
            params,
            eval: Evaluator::new(),
            memo: HashMap::default(),
            bounds: HashMap::default(),
            killers: Vec::with_capacity(KILLERS + 1),
            weak: Vec::with_capacity(WEAK),
            weak_faces: Vec::new(),
            evaluations: 0,
            pruned: 0,
            bounded: 0,
            grasp: Grasp::new(vec![contact; params.contacts], Point3::origin()),
            pts: Vec::with_capacity(params.contacts),
            key: [u32::MAX; MAX_CONTACTS],
        })
    }

    /// Checks that `faces` holds one face of the mesh per contact.
    fn check(&self, faces: &[u32]) -> Result<(), MeshError> {
        if faces.len() != self.params.contacts {
            return Err(MeshError::InvalidParameter {
                name: "faces",
                value: faces.len().to_string(),
                reason: "one face per contact (PlanParams::contacts)",
            });
        }
        let n = self.mesh.faces().len();
        if let Some(f) = faces.iter().find(|&&f| f as usize >= n) {
            return Err(MeshError::InvalidParameter {
                name: "face",
                value: f.to_string(),
                reason: "not a face of this mesh level",
            });
        }
        Ok(())
    }

    /// θ of `faces` if it may exceed `threshold`, else `None` — exact: a grasp is skipped only
    /// when an upper bound of its θ is ≤ `threshold`. The bounds, cheapest first: the support of
    /// the wrenches in directions that recently certified a neighbour's loss, in the weakest
    /// facets of the last exactly evaluated grasp, then in the 12 coordinate directions (Qµ is at
    /// most the support of the wrench hull in any unit direction), then the nearest-facet-first
    /// hull stopped as soon as one of its facets certifies it ([`Evaluator::q_if_above_built`]).
    ///
    /// Errors: `faces` not one face of the mesh per contact.
    pub fn value_above(
        &mut self,
        faces: &[u32],
        threshold: f64,
    ) -> Result<Option<Value>, MeshError> {
        self.check(faces)?;
        Ok(self.value_above_unchecked(faces, threshold))
    }

    fn value_above_unchecked(&mut self, faces: &[u32], threshold: f64) -> Option<Value> {
        self.load(faces);
        if let Some(v) = self.memo.get(&self.key) {
            return Some(*v);
        }
        if self.bounds.get(&self.key).is_some_and(|b| *b <= threshold) {
            return None;
        }
        let reach = reachability(&self.pts);
        let pen = theta(0.0, reach, self.params.reach, self.params.alpha);
        let Ok(w) = self
            .eval
            .build_wrenches(&self.grasp, &self.params.quality())
        else {
            return Some(Value {
                theta: pen,
                q: 0.0,
                reach,
            });
        };
        // θ ≤ threshold is certain once Qµ ≤ limit (and Qµ ≥ 0 always).
        let limit = threshold - pen;
        if limit >= 0.0 {
            // Is the support of the wrenches in `d` at most `limit`? Stops at the first wrench
            // beyond it.
            let below = |d: &[f64; 6]| {
                w.points()
                    .iter()
                    .all(|p| (0..6).map(|k| p[k] * d[k]).sum::<f64>() <= limit)
            };
            let killer = self.killers.iter().position(below);
            if let Some(i) = killer {
                // Most recently useful first.
                self.killers[..=i].rotate_right(1);
            }
            let cut = killer.is_some()
                || {
                    // The same facets rebuilt from this grasp's wrenches; facets whose contacts
                    // did not move keep their normal.
                    let changed = (0..faces.len())
                        .filter(|&i| self.weak_faces.get(i) != Some(&faces[i]))
                        .fold(0u32, |m, i| m | 1 << i);
                    let hit = self.weak.iter().position(|(f, mask)| {
                        let d = if mask & changed == 0 {
                            Some(f.normal)
                        } else {
                            f.direction_in(w)
                        };
                        d.is_some_and(|d| below(&d))
                    });
                    if let Some(i) = hit {
                        self.weak[..=i].rotate_right(1);
                    }
                    hit.is_some()
                }
                || (0..6).any(|k| {
                    let (mut hi, mut lo) = (f64::NEG_INFINITY, f64::INFINITY);
                    for p in w.points() {
                        hi = hi.max(p[k]);
                        lo = lo.min(p[k]);
                    }
                    hi <= limit || -lo <= limit
                });
            if cut {
                self.pruned += 1;
                self.bounds.insert(self.key, threshold);
                return None;
            }
        }
        // The wrenches are built: evaluate them in place.
        match self.eval.q_if_above_built(limit) {
            None => {
                self.bounded += 1;
                if let Some(d) = self.eval.bound_direction() {
                    // Killer directions: a neighbour that loses usually loses the same way.
                    self.killers.insert(0, d);
                    self.killers.truncate(KILLERS);
                }
                self.bounds.insert(self.key, threshold);
                None
            }
            Some(q) => Some(self.record(faces, q, reach)),
        }
    }

    /// θ, Q and R of the grasp on faces `faces` (contacts at the midpoints, inward normals,
    /// centre of mass at the normalised origin). Errors: `faces` not one face of the mesh per
    /// contact.
    pub fn value(&mut self, faces: &[u32]) -> Result<Value, MeshError> {
        self.check(faces)?;
        Ok(self.value_unchecked(faces))
    }

    fn value_unchecked(&mut self, faces: &[u32]) -> Value {
        self.load(faces);
        if let Some(v) = self.memo.get(&self.key) {
            return *v;
        }
        let q = self
            .eval
            .q(&self.grasp, &self.params.quality())
            .unwrap_or(0.0);
        let reach = reachability(&self.pts);
        self.record(faces, q, reach)
    }

    /// Sets the memo key, the contact points and the grasp for `faces`.
    fn load(&mut self, faces: &[u32]) {
        self.key = [u32::MAX; MAX_CONTACTS];
        self.key[..faces.len()].copy_from_slice(faces);
        self.key.sort_unstable();
        self.pts.clear();
        for (i, &f) in faces.iter().enumerate() {
            let p = self.mesh.midpoints()[f as usize];
            self.pts.push(p);
            self.grasp.contacts[i] =
                Contact::new(Point3::from(p), -self.mesh.normals()[f as usize]);
        }
    }

    /// Counts and memoises an exact evaluation of the loaded grasp on `faces`; when it is
    /// force-closed, its weakest facets become the bound's facets, each with the mask of the
    /// contacts (slots of `faces`) its vertices belong to.
    fn record(&mut self, faces: &[u32], q: f64, reach: f64) -> Value {
        if q > 0.0 {
            let per = (self.eval.wrench_space().points().len() / faces.len()).max(1);
            self.weak.clear();
            self.weak.extend(self.eval.weak_facets(WEAK).map(|f| {
                let mask = f
                    .verts
                    .iter()
                    .fold(0u32, |m, &v| m | 1 << (v as usize / per));
                (f, mask)
            }));
            self.weak_faces.clear();
            self.weak_faces.extend_from_slice(faces);
        }
        let v = Value {
            theta: theta(q, reach, self.params.reach, self.params.alpha),
            q,
            reach,
        };
        self.evaluations += 1;
        self.memo.insert(self.key, v);
        v
    }
}

/// Most candidate grasps one hill-climbing step enumerates (the product of the contacts'
/// η-rings). A vertex of high valence (a cone's apex) or a large η makes the rings' product
/// explode; beyond this cap each ring is cut to its faces nearest the current face (rings are
/// in breadth-first order, so the cut keeps the inner rings), evenly, until the product fits.
/// On B's meshes and ours the products stay far below it (η = 1–2, m ≤ 4).
pub const MAX_NEIGHBOURHOOD: usize = 1 << 21;

/// Alg. 3: hill climbing until no grasp of the neighbourhood improves θ. Returns the final faces
/// and the number of improving steps. Errors: `start` not one face of the mesh per contact.
///
/// The neighbourhood is the product of the contacts' η-rings, capped at [`MAX_NEIGHBOURHOOD`]
/// candidates per step.
pub fn hill_climb(
    obj: &mut LevelObjective<'_>,
    start: &[u32],
) -> Result<(Vec<u32>, usize), MeshError> {
    obj.check(start)?;
    Ok(hill_climb_unchecked(obj, start))
}

/// Cuts the longest rings until their product is at most [`MAX_NEIGHBOURHOOD`].
fn cap_rings(rings: &mut [Vec<u32>]) {
    let product = |rings: &[Vec<u32>]| {
        rings
            .iter()
            .try_fold(1usize, |p, r| p.checked_mul(r.len().max(1)))
            .unwrap_or(usize::MAX)
    };
    while product(rings) > MAX_NEIGHBOURHOOD {
        let Some(longest) = rings.iter_mut().max_by_key(|r| r.len()) else {
            return;
        };
        let cut = (longest.len() * 3 / 4).max(1);
        longest.truncate(cut);
    }
}

fn hill_climb_unchecked(obj: &mut LevelObjective<'_>, start: &[u32]) -> (Vec<u32>, usize) {
    let mesh = obj.mesh;
    let m = start.len();
    let mut cur = start.to_vec();
    let mut cur_v = obj.value_unchecked(&cur);
    let mut steps = 0;
    let (mut mark, mut epoch) = (Vec::new(), 0u32);
    let mut rings: Vec<Vec<u32>> = vec![Vec::new(); m];
    let mut cand = vec![0u32; m];
    let mut idx = vec![0usize; m];
    loop {
        let eta = match obj.params.neighbourhood {
            Neighbourhood::Fixed(e) => e,
            Neighbourhood::Adaptive => {
                if cur_v.q > 0.0 {
                    1
                } else {
                    2
                }
            }
        };
        for i in 0..m {
            mesh.ring_into(cur[i], eta, &mut mark, &mut epoch, &mut rings[i]);
        }
        cap_rings(&mut rings);
        let (mut best, mut best_v) = (cur.clone(), cur_v);
        idx.iter_mut().for_each(|x| *x = 0);
        'product: loop {
            for i in 0..m {
                cand[i] = rings[i][idx[i]];
            }
            let distinct = (0..m).all(|i| (0..i).all(|j| cand[i] != cand[j]));
            if distinct {
                if let Some(v) = obj.value_above_unchecked(&cand, best_v.theta) {
                    if v.theta > best_v.theta {
                        best_v = v;
                        best.copy_from_slice(&cand);
                    }
                }
            }
            // Odometer over the Cartesian product.
            let mut k = 0;
            loop {
                idx[k] += 1;
                if idx[k] < rings[k].len() {
                    break;
                }
                idx[k] = 0;
                k += 1;
                if k == m {
                    break 'product;
                }
            }
        }
        if best == cur || steps >= obj.params.max_steps {
            return (cur, steps);
        }
        cur = best;
        cur_v = best_v;
        steps += 1;
    }
}

/// A planned grasp.
#[derive(Debug, Clone, Serialize)]
pub struct PlanResult {
    /// Faces of `F_0`.
    pub faces: Vec<u32>,
    /// Contact positions (face midpoints) in the input frame and units.
    pub contacts: Vec<[f64; 3]>,
    /// Inward unit normals in the input frame.
    pub normals: Vec<[f64; 3]>,
    /// Qµ (normalised frame, as in the paper).
    pub q: f64,
    /// R (normalised units).
    pub reach: f64,
    /// θ.
    pub theta: f64,
    /// Levels visited, coarsest first.
    pub levels: Vec<usize>,
    /// Hill-climbing steps per visited level, coarsest first.
    pub steps_per_level: Vec<usize>,
    /// Quality evaluations over all levels, counted as B counts them: distinct grasps whose θ was
    /// decided (memo hits are not counted). Each is decided exactly, most of them by a bound
    /// that proves they cannot beat the best so far.
    pub evaluations: usize,
    /// Of those, the grasps that went past the support bounds to the separation walk and,
    /// unless it separated the origin, the (possibly early-stopped) wrench hull.
    pub hull_evaluations: usize,
    /// Contact positions (normalised frame) after each level, coarsest first — the paths of
    /// B-fig12.
    pub path: Vec<Vec<[f64; 3]>>,
}

/// Alg. 2: refine on the top level, then extend and refine level by level down to `F_0`.
pub fn multilevel(
    h: &Hierarchy,
    init: &[u32],
    params: &PlanParams,
) -> Result<PlanResult, MeshError> {
    params.validate()?;
    let top = h.len() - 1;
    if h.level(top).face_count() < params.contacts {
        return Err(MeshError::InvalidParameter {
            name: "contacts",
            value: params.contacts.to_string(),
            reason: "the coarsest level has fewer faces than contacts",
        });
    }
    if init.len() != params.contacts
        || init
            .iter()
            .any(|&f| f as usize >= h.level(top).face_count())
    {
        return Err(MeshError::InvalidParameter {
            name: "init",
            value: format!("{init:?}"),
            reason: "needs one top-level face per contact",
        });
    }
    let mut cur = init.to_vec();
    let (mut levels, mut steps, mut path) = (Vec::new(), Vec::new(), Vec::new());
    let (mut evaluations, mut hulls) = (0, 0);
    let mut last = None;
    for l in (0..=top).rev() {
        if l < top {
            for f in cur.iter_mut() {
                *f = h.extend(l, *f);
            }
            // Two contacts may land on the same face; nudge duplicates to a ring neighbour.
            dedupe(h.level(l), &mut cur);
        }
        let mut obj = LevelObjective::new(h.level(l), *params)?;
        let (c, s) = hill_climb_unchecked(&mut obj, &cur);
        cur = c;
        hulls += obj.evaluations + obj.bounded;
        evaluations += obj.evaluations + obj.bounded + obj.pruned;
        levels.push(l);
        steps.push(s);
        path.push(
            cur.iter()
                .map(|&f| h.level(l).midpoints()[f as usize])
                .map(|p| [p.x, p.y, p.z])
                .collect(),
        );
        last = Some(obj.value_unchecked(&cur));
    }
    let v = last.unwrap_or(Value {
        theta: f64::NEG_INFINITY,
        q: 0.0,
        reach: f64::INFINITY,
    });
    Ok(result(
        h.level(0),
        cur,
        v,
        levels,
        steps,
        [evaluations, hulls],
        path,
    ))
}

fn dedupe(mesh: &Mesh, faces: &mut [u32]) {
    for i in 1..faces.len() {
        if faces[..i].contains(&faces[i]) {
            if let Some(&g) = mesh.ring(faces[i], 2).iter().find(|g| !faces.contains(g)) {
                faces[i] = g;
            }
        }
    }
}

fn result(
    mesh: &Mesh,
    faces: Vec<u32>,
    v: Value,
    levels: Vec<usize>,
    steps: Vec<usize>,
    [evaluations, hull_evaluations]: [usize; 2],
    path: Vec<Vec<[f64; 3]>>,
) -> PlanResult {
    let t = mesh.transform();
    let contacts = faces
        .iter()
        .map(|&f| t.to_input(&mesh.midpoints()[f as usize]))
        .map(|p| [p.x, p.y, p.z])
        .collect();
    let normals = faces
        .iter()
        .map(|&f| -mesh.normals()[f as usize])
        .map(|n| [n.x, n.y, n.z])
        .collect();
    PlanResult {
        faces,
        contacts,
        normals,
        q: v.q,
        reach: v.reach,
        theta: v.theta,
        levels,
        steps_per_level: steps,
        evaluations,
        hull_evaluations,
        path,
    }
}

/// `m` distinct faces of `mesh`, uniformly (all of its faces when it has fewer than `m`).
pub fn random_faces<R: Rng + ?Sized>(mesh: &Mesh, m: usize, rng: &mut R) -> Vec<u32> {
    let n = mesh.face_count() as u32;
    let mut out: Vec<u32> = Vec::with_capacity(m);
    while out.len() < m.min(n as usize) {
        let f = rng.random_range(0..n);
        if !out.contains(&f) {
            out.push(f);
        }
    }
    out
}

/// k-means (k-means++ seeding, Lloyd iterations) of the faces' `(δ, n)` ∈ R⁶. Returns the
/// cluster of every face.
pub fn kmeans_faces<R: Rng + ?Sized>(mesh: &Mesh, k: usize, rng: &mut R) -> Vec<usize> {
    let pts: Vec<[f64; 6]> = mesh
        .midpoints()
        .iter()
        .zip(mesh.normals())
        .map(|(a, b)| [a.x, a.y, a.z, b.x, b.y, b.z])
        .collect();
    let d2 = |a: &[f64; 6], b: &[f64; 6]| (0..6).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>();
    let k = k.min(pts.len()).max(1);
    let mut centres = vec![pts[rng.random_range(0..pts.len())]];
    while centres.len() < k {
        let w: Vec<f64> = pts
            .iter()
            .map(|p| {
                centres
                    .iter()
                    .map(|c| d2(p, c))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        let total: f64 = w.iter().sum();
        let mut t = rng.random::<f64>() * total;
        let mut pick = pts.len() - 1;
        for (i, wi) in w.iter().enumerate() {
            t -= wi;
            if t <= 0.0 {
                pick = i;
                break;
            }
        }
        centres.push(pts[pick]);
    }
    let mut assign = vec![0usize; pts.len()];
    for _ in 0..100 {
        let mut changed = false;
        for (i, p) in pts.iter().enumerate() {
            let best = (0..k)
                .min_by(|&a, &b| d2(p, &centres[a]).total_cmp(&d2(p, &centres[b])))
                .unwrap_or(0);
            if best != assign[i] {
                assign[i] = best;
                changed = true;
            }
        }
        for (c, centre) in centres.iter_mut().enumerate() {
            let members: Vec<&[f64; 6]> = pts
                .iter()
                .zip(&assign)
                .filter(|(_, a)| **a == c)
                .map(|(p, _)| p)
                .collect();
            if !members.is_empty() {
                for d in 0..6 {
                    centre[d] = members.iter().map(|p| p[d]).sum::<f64>() / members.len() as f64;
                }
            }
        }
        if !changed {
            break;
        }
    }
    assign
}

/// Most grasps [`heuristic_inits`] evaluates per combination of clusters: beyond it, that many
/// seeded random tuples of the combination's product stand in for the exhaustive search (five
/// contacts over clusters of 20 faces would otherwise be 3.2 million evaluations per
/// combination).
pub const HEURISTIC_PRODUCT_CAP: usize = 20_000;

/// The heuristic initialisation of B §5.6: k-means (k clusters, B: 6) on the top level's
/// `(δ, n)`, and for every combination of m clusters the best grasp (by θ) with one face from
/// each cluster — exhaustively while the combination's product has at most
/// [`HEURISTIC_PRODUCT_CAP`] grasps, else the best of that many seeded random ones (our cap;
/// B's meshes were small enough not to need one). `m` contacts need `k ≥ m` clusters.
pub fn heuristic_inits<R: Rng + ?Sized>(
    mesh: &Mesh,
    params: &PlanParams,
    k: usize,
    rng: &mut R,
) -> Result<Vec<Vec<u32>>, MeshError> {
    let m = params.contacts;
    if m == 0 || k < m || k > 64 {
        return Err(MeshError::InvalidParameter {
            name: "clusters",
            value: format!("{k} for {m} contacts"),
            reason: "the heuristic initialisation needs at least as many clusters as contacts (and at most 64)",
        });
    }
    let assign = kmeans_faces(mesh, k, rng);
    let clusters: Vec<Vec<u32>> = (0..k)
        .map(|c| {
            (0..mesh.face_count() as u32)
                .filter(|&f| assign[f as usize] == c)
                .collect()
        })
        .collect();
    let mut obj = LevelObjective::new(mesh, *params)?;
    let mut out = Vec::new();
    let mut combo: Vec<usize> = (0..m).collect();
    loop {
        if combo.iter().all(|&c| !clusters[c].is_empty()) {
            let product = combo
                .iter()
                .try_fold(1usize, |acc, &c| acc.checked_mul(clusters[c].len()));
            let mut best: Option<(f64, Vec<u32>)> = None;
            let mut cand = vec![0u32; m];
            let mut consider = |cand: &[u32], best: &mut Option<(f64, Vec<u32>)>| {
                let v = obj.value_unchecked(cand).theta;
                if best.as_ref().is_none_or(|b| v > b.0) {
                    *best = Some((v, cand.to_vec()));
                }
            };
            if product.is_some_and(|p| p <= HEURISTIC_PRODUCT_CAP) {
                let mut idx = vec![0usize; m];
                'p: loop {
                    for i in 0..m {
                        cand[i] = clusters[combo[i]][idx[i]];
                    }
                    consider(&cand, &mut best);
                    let mut j = 0;
                    loop {
                        idx[j] += 1;
                        if idx[j] < clusters[combo[j]].len() {
                            break;
                        }
                        idx[j] = 0;
                        j += 1;
                        if j == m {
                            break 'p;
                        }
                    }
                }
            } else {
                for _ in 0..HEURISTIC_PRODUCT_CAP {
                    for i in 0..m {
                        let c = &clusters[combo[i]];
                        cand[i] = c[rng.random_range(0..c.len())];
                    }
                    consider(&cand, &mut best);
                }
            }
            if let Some((_, g)) = best {
                out.push(g);
            }
        }
        // Next combination of m out of k.
        let mut i = m;
        loop {
            if i == 0 {
                return Ok(out);
            }
            i -= 1;
            if combo[i] < k - m + i {
                combo[i] += 1;
                for j in i + 1..m {
                    combo[j] = combo[j - 1] + 1;
                }
                break;
            }
        }
    }
}

/// Baseline of B §5.5: the best (by Q) of `n` random *reachable* face-midpoint grasps on `F_0`.
/// A grasp is drawn as a uniform first face and partners uniform among the faces within `m·r`
/// of it (a necessary condition for `R ≤ r`), and kept if `R ≤ r`. Returns the best grasp and
/// the number of draws it took.
pub fn best_of_random<R: Rng + ?Sized>(
    mesh: &Mesh,
    params: &PlanParams,
    n: usize,
    rng: &mut R,
) -> Result<(PlanResult, usize), MeshError> {
    params.validate()?;
    let m = params.contacts;
    let radius = m as f64 * params.reach;
    let mut obj = LevelObjective::new(mesh, *params)?;
    let mut best: Option<(Value, Vec<u32>)> = None;
    let (mut kept, mut draws) = (0usize, 0usize);
    let mids = mesh.midpoints();
    let nf = mesh.face_count() as u32;
    while kept < n && draws < n.saturating_mul(1000) {
        draws += 1;
        let first = rng.random_range(0..nf);
        let mut faces = vec![first];
        let mut tries = 0;
        while faces.len() < m && tries < 10_000 {
            tries += 1;
            let g = rng.random_range(0..nf);
            if !faces.contains(&g) && (mids[g as usize] - mids[first as usize]).norm() <= radius {
                faces.push(g);
            }
        }
        if faces.len() < m {
            continue;
        }
        let pts: Vec<Vector3> = faces.iter().map(|&f| mids[f as usize]).collect();
        if reachability(&pts) > params.reach {
            continue;
        }
        kept += 1;
        let v = obj.value_unchecked(&faces);
        if best.as_ref().is_none_or(|b| v.q > b.0.q) {
            best = Some((v, faces));
        }
    }
    let (v, faces) = best.ok_or_else(|| MeshError::Empty {
        path: mesh.name().into(),
        reason: "no reachable grasp found".into(),
    })?;
    Ok((
        result(
            mesh,
            faces,
            v,
            vec![0],
            vec![0],
            [obj.evaluations; 2],
            vec![],
        ),
        draws,
    ))
}

/// The first intersection of the ray `o + t·d`, `t > 0`, with the mesh (Möller–Trumbore over all
/// faces): the face and the distance.
pub fn ray_cast(mesh: &Mesh, o: &Vector3, d: &Vector3) -> Option<(u32, f64)> {
    let mut best: Option<(u32, f64)> = None;
    for (fi, f) in mesh.faces().iter().enumerate() {
        let [a, b, c] = f.map(|i| mesh.vertices()[i as usize]);
        let (e1, e2) = (b - a, c - a);
        let p = d.cross(&e2);
        let det = e1.dot(&p);
        if det.abs() < 1e-14 {
            continue;
        }
        let inv = 1.0 / det;
        let s = o - a;
        let u = s.dot(&p) * inv;
        if !(0.0..=1.0).contains(&u) {
            continue;
        }
        let q = s.cross(&e1);
        let v = d.dot(&q) * inv;
        if v < 0.0 || u + v > 1.0 {
            continue;
        }
        let t = e2.dot(&q) * inv;
        if t > 1e-12 && best.is_none_or(|b| t < b.1) {
            best = Some((fi as u32, t));
        }
    }
    best
}

/// Baseline of B §5.6, "automatic fingertip closing": for each contact of an initial grasp on a
/// coarse level, a virtual fingertip starts on the approach line `δ + 2n` outside the object
/// and moves along `−n` until it touches `F_0`; the touched face becomes the contact. A
/// fingertip that touches nothing leaves the grasp without that contact, which then scores
/// Q = 0.
pub fn fingertip_closing(
    coarse: &Mesh,
    fine: &Mesh,
    init: &[u32],
    params: &PlanParams,
) -> Result<PlanResult, MeshError> {
    params.validate()?;
    if init.len() != params.contacts || init.iter().any(|&f| f as usize >= coarse.face_count()) {
        return Err(MeshError::InvalidParameter {
            name: "init",
            value: format!("{init:?}"),
            reason: "needs one face of the coarse mesh per contact",
        });
    }
    let mut faces = Vec::new();
    for &f in init {
        let (p, n) = (coarse.midpoints()[f as usize], coarse.normals()[f as usize]);
        if let Some((hit, _)) = ray_cast(fine, &(p + n * 2.0), &(-n)) {
            faces.push(hit);
        }
    }
    let mut obj = LevelObjective::new(fine, *params)?;
    let v = if faces.len() == params.contacts
        && (0..faces.len()).all(|i| (0..i).all(|j| faces[i] != faces[j]))
    {
        obj.value_unchecked(&faces)
    } else {
        Value {
            theta: f64::NEG_INFINITY,
            q: 0.0,
            reach: f64::NAN,
        }
    };
    Ok(result(
        fine,
        faces,
        v,
        vec![0],
        vec![0],
        [obj.evaluations; 2],
        vec![],
    ))
}
