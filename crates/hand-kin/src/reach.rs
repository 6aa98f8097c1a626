//! The reachability table (C §4.2, E §3.3.2, E §6.1): configurations sampled uniformly within
//! the joint limits, kept when adaptable enough, indexed by the affine-invariant code of the
//! grasp fingertips; a versioned binary cache; and the `hfts::HandModel` implementation with
//! grasp realisation (C §4.4).
//!
//! Samples are kept only when self-collision-free ([`crate::collision`]); a realisation's
//! verdict is true when the hand collides with itself or with the object's cloud away from the
//! fingertip contact patches.

use crate::HandError;
use crate::collision::CollisionModel;
use crate::hand::Hand;
use crate::object::ObjectModel;
use crate::realise::{AcceptParams, RealiseParams, Realiser};
use grasp_wrench::sampling::task_rng;
use hfts::hand::{
    Failure, HandModel, MoveOracle, Reach, ReachTable, Realisation, Target, code_into,
};
use hfts::{HftsError, PointCloud, Vector3};
use rand::Rng;
use rayon::prelude::*;
use std::io::{Read, Write};
use std::path::Path;

/// Code length for 3 fingertips.
pub const K3: usize = 6;

/// Parameters of the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableParams {
    /// Configurations sampled.
    pub samples: usize,
    /// Keep a sample only if its adaptability exceeds this (E: 0.02 for their units; ours are
    /// metres²).
    pub min_adaptability: f64,
    /// Seed.
    pub seed: u64,
    /// Near-tie tolerance of the prioritised lookup.
    pub tie: f64,
    /// Exactness cap of residuals (see `hfts::hand::ReachTable::query`).
    pub cap: f64,
    /// Reject self-colliding samples.
    pub self_collision: bool,
    /// Leaf budget of the best-bin-first lookup (`usize::MAX`: exact; see
    /// `hfts::hand::ReachTable::query`). A query-time setting, not stored in the cache.
    pub leaves: usize,
}

impl Default for TableParams {
    fn default() -> Self {
        Self {
            samples: 100_000,
            min_adaptability: 0.0,
            seed: 0,
            tie: 1e-3,
            cap: 0.2,
            self_collision: true,
            // Exact: on the 10⁶-sample Allegro table the exact best-bin-first search takes
            // 4–5.5 µs (`cargo run --release -p hand-kin --example query_time -- TABLE`).
            leaves: usize::MAX,
        }
    }
}

/// A URDF hand with its reachability table: the `hfts::HandModel` for real hands.
pub struct TableHand {
    /// The hand.
    pub(crate) hand: Hand,
    /// Its collision model.
    pub(crate) collision: CollisionModel,
    table: ReachTable<Vec<f32>, K3>,
    /// Samples drawn when the table was built.
    pub(crate) sampled: usize,
    fingerprint: u64,
    /// Every link but the grasp fingertips' links: what must not touch the object.
    body: Vec<usize>,
    /// Stored configurations a realisation tries (see [`TableHand::with_alternatives`]).
    alternatives: usize,
    /// Realisation and acceptance.
    realiser: Realiser,
}

/// Read access to the fields (their invariants are kept by the constructors).
impl TableHand {
    /// The hand.
    pub fn hand(&self) -> &Hand {
        &self.hand
    }

    /// Its collision model.
    pub fn collision(&self) -> &CollisionModel {
        &self.collision
    }

    /// Samples drawn when the table was built.
    pub fn sampled(&self) -> usize {
        self.sampled
    }
}

/// How far apart the grasp fingertips' pads can be, over the table's configurations: the
/// largest pairwise pad distance of each configuration, at its smallest (`closed`: the hand
/// cannot bring its pads nearer together than this) and at its largest (`open`: its widest
/// grip).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Span {
    /// Smallest, over configurations, of the largest pairwise pad distance.
    pub closed: f64,
    /// Largest pairwise pad distance of any configuration.
    pub open: f64,
}

/// Whether a hand can span an object at all (see [`Span::fit`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fit {
    /// The object's size is within the hand's span.
    Spannable,
    /// The object's smallest width (over all directions) exceeds the hand's widest grip.
    TooLarge {
        /// The object's smallest width.
        width: f64,
        /// [`Span::open`].
        open: f64,
    },
    /// The object's largest extent (its diameter) is below the hand's closest pad spread.
    TooSmall {
        /// The object's diameter.
        extent: f64,
        /// [`Span::closed`].
        closed: f64,
    },
}

impl Span {
    /// The rule for objects a hand cannot span. Three contacts on an object lie within its
    /// diameter of each other, so an object whose diameter is below `closed` cannot be grasped
    /// with the three pads (*too small*, strict). An object whose smallest width exceeds `open`
    /// cannot be held across any of its widths (*too large*): near-strict for convex objects
    /// (three contacts in a patch narrower than the object face nearly the same way), a
    /// heuristic for non-convex ones (a handle thinner than the body can still be pinched) —
    /// which is why the report still plans in such cells and says when a grasp was found
    /// anyway. Widths are measured along the face normals of the points' convex hull and 2000
    /// directions of a half-sphere: the smallest width is exact for boxes and most polytopes
    /// (it can lie between two edges, then within about 2 % above), the diameter within 0.2 %.
    /// Fewer than two finite points give `Spannable`.
    pub fn fit(&self, points: &[Vector3]) -> Fit {
        let pts: Vec<&Vector3> = points
            .iter()
            .filter(|p| p.iter().all(|x| x.is_finite()))
            .collect();
        if pts.len() < 2 {
            return Fit::Spannable;
        }
        // Directions: the face normals of the points' convex hull (where the smallest width of
        // a polytope is found, unless between two edges) and 2000 of a Fibonacci half-sphere.
        let mut dirs: Vec<Vector3> = Vec::new();
        let pv: Vec<parry3d_f64::math::Vector> = pts
            .iter()
            .map(|p| parry3d_f64::math::Vector::new(p.x, p.y, p.z))
            .collect();
        if let Some(h) = parry3d_f64::shape::ConvexPolyhedron::from_convex_hull(&pv) {
            dirs.extend(
                h.faces()
                    .iter()
                    .map(|f| Vector3::new(f.normal.x, f.normal.y, f.normal.z)),
            );
        }
        let n = 2000;
        for k in 0..n {
            let z = 1.0 - (k as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let t = k as f64 * 2.399_963_229_728_653;
            dirs.push(Vector3::new(r * t.cos(), r * t.sin(), z));
        }
        let mut width = f64::INFINITY;
        let mut extent: f64 = 0.0;
        for d in &dirs {
            let (lo, hi) = pts
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                    let v = p.dot(d);
                    (lo.min(v), hi.max(v))
                });
            width = width.min(hi - lo);
            extent = extent.max(hi - lo);
        }
        if width > self.open {
            Fit::TooLarge {
                width,
                open: self.open,
            }
        } else if extent < self.closed {
            Fit::TooSmall {
                extent,
                closed: self.closed,
            }
        } else {
            Fit::Spannable
        }
    }
}

/// FNV-1a offset basis.
const FNV_BASIS: u64 = 0xcbf2_9ce4_8422_2325;

/// One FNV-1a step over `bytes`.
fn fnv1a(h: u64, bytes: &[u8]) -> u64 {
    bytes
        .iter()
        .fold(h, |h, b| (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3))
}

/// FNV-1a of the URDF's kinematics, its collision geometry (the table keeps only
/// self-collision-free samples; meshes by file name and scale) and the description, to tie a
/// cache to its hand.
pub fn fingerprint(hand: &Hand) -> u64 {
    let mut h = FNV_BASIS;
    let mut eat = |b: &[u8]| h = fnv1a(h, b);
    let iso_bytes = |iso: &nalgebra::Isometry3<f64>| -> Vec<u8> {
        iso.translation
            .vector
            .iter()
            .chain(iso.rotation.coords.iter())
            .flat_map(|v| v.to_le_bytes())
            .collect()
    };
    for j in &hand.kin.joints {
        eat(j.name.as_bytes());
        eat(&iso_bytes(&j.origin));
        for v in j.axis.iter() {
            eat(&v.to_le_bytes());
        }
        if let Some(d) = j.drive {
            eat(&(d.dof as u64).to_le_bytes());
            eat(&d.multiplier.to_le_bytes());
            eat(&d.offset.to_le_bytes());
        }
    }
    for d in &hand.kin.dofs {
        eat(&d.lower.to_le_bytes());
        eat(&d.upper.to_le_bytes());
    }
    for (l, cols) in hand.kin.collisions.iter().enumerate() {
        eat(&(l as u64).to_le_bytes());
        for c in cols {
            eat(&iso_bytes(&c.origin));
            let dims: Vec<f64> = match &c.shape {
                crate::model::Shape::Box(d) => d.to_vec(),
                crate::model::Shape::Cylinder(r, len) => vec![1.0, *r, *len],
                crate::model::Shape::Capsule(r, len) => vec![2.0, *r, *len],
                crate::model::Shape::Sphere(r) => vec![3.0, *r],
                crate::model::Shape::Mesh(path, scale) => {
                    if let Some(n) = path.file_name() {
                        eat(n.as_encoded_bytes());
                    }
                    scale.to_vec()
                }
            };
            for v in dims {
                eat(&v.to_le_bytes());
            }
        }
    }
    for &t in &hand.grasp {
        let tip = &hand.tips[t];
        eat(tip.name.as_bytes());
        for v in tip.point.iter().chain(tip.normal.iter()) {
            eat(&v.to_le_bytes());
        }
    }
    h
}

impl std::fmt::Debug for TableHand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TableHand")
            .field("hand", &self.hand.kin.name)
            .field("entries", &self.table.len())
            .field("sampled", &self.sampled)
            .finish()
    }
}

const MAGIC: &[u8; 8] = b"HKREACH1";
/// Version 2 appends an FNV-1a checksum of everything before it.
const VERSION: u32 = 2;

/// A writer that keeps the FNV-1a hash of what passes through.
struct Hashing<W> {
    inner: W,
    hash: u64,
}

impl<W: std::io::Write> std::io::Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hash = fnv1a(self.hash, &buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl TableHand {
    /// Samples the table (sequentially; each sample from its own seeded stream, so the table
    /// does not depend on how it is split across threads — see [`TableHand::build_parallel`]).
    pub fn build(hand: Hand, params: &TableParams) -> Result<Self, HandError> {
        Self::build_with(hand, params, None)
    }

    /// Samples the table on rayon's threads, calling `on_sample` after each sample (e.g. a
    /// progress bar's `inc(1)`); the table is identical to [`TableHand::build`]'s.
    pub fn build_parallel(
        hand: Hand,
        params: &TableParams,
        on_sample: impl Fn() + Sync,
    ) -> Result<Self, HandError> {
        Self::build_with(hand, params, Some(&on_sample))
    }

    fn build_with(
        hand: Hand,
        params: &TableParams,
        parallel: Option<&(dyn Fn() + Sync)>,
    ) -> Result<Self, HandError> {
        if hand.grasp.len() != 3 {
            return Err(HandError::BadJoints(format!(
                "the reachability table is built for 3 grasp fingertips; the description names {}",
                hand.grasp.len()
            )));
        }
        if params.samples == 0 {
            return Err(HandError::BadJoints(
                "the table needs at least one sample".into(),
            ));
        }
        let collision = CollisionModel::new(&hand.kin)?;
        let check = params.self_collision;
        // One seeded stream per sample: order-independent.
        let sample = |i: usize| -> Option<([f64; K3], Vec<f32>, f64)> {
            let mut rng = task_rng(params.seed, i as u64);
            let q: Vec<f64> = hand
                .kin
                .dofs
                .iter()
                .map(|d| rng.random_range(d.lower..=d.upper))
                .collect();
            let mut ws = hand.workspace();
            hand.forward_unchecked(&q, &mut ws);
            let a = hand.adaptability(&hand.grasp, &ws);
            if a <= params.min_adaptability || (check && collision.self_collides(&ws)) {
                return None;
            }
            let mut pts = [Vector3::zeros(); 3];
            let mut ns = [Vector3::zeros(); 3];
            for (k, &t) in hand.grasp.iter().enumerate() {
                let tp = hand.tip(t, &ws);
                pts[k] = tp.position;
                ns[k] = tp.normal;
            }
            let mut c = [0.0; K3];
            code_into(&pts, &ns, &mut c).ok()?;
            Some((c, q.iter().map(|&x| x as f32).collect(), a))
        };
        let entries: Vec<_> = match parallel {
            Some(on_sample) => (0..params.samples)
                .into_par_iter()
                .filter_map(|i| {
                    let e = sample(i);
                    on_sample();
                    e
                })
                .collect(),
            None => (0..params.samples).filter_map(sample).collect(),
        };
        let fp = fingerprint(&hand);
        Self::from_entries(hand, collision, entries, params.samples, params, fp)
    }

    fn from_entries(
        hand: Hand,
        collision: CollisionModel,
        entries: Vec<([f64; K3], Vec<f32>, f64)>,
        sampled: usize,
        params: &TableParams,
        fingerprint: u64,
    ) -> Result<Self, HandError> {
        let table = ReachTable::new(entries, params.tie)
            .map_err(|e| HandError::BadJoints(format!("reachability table: {e}")))?
            .with_cap(params.cap)
            .with_leaf_budget(params.leaves);
        let realiser = Realiser::new(
            &hand,
            &collision,
            RealiseParams::default(),
            AcceptParams::default(),
        )?;
        let tips: Vec<usize> = hand.grasp.iter().map(|&t| hand.tips[t].link).collect();
        let body = (0..hand.kin.links.len())
            .filter(|l| !tips.contains(l))
            .collect();
        Ok(Self {
            hand,
            collision,
            table,
            sampled,
            fingerprint,
            body,
            alternatives: 1,
            realiser,
        })
    }

    /// Entries kept.
    pub fn len(&self) -> usize {
        self.table.len()
    }

    /// Sets the lookup's leaf budget (0 or `usize::MAX`: exact).
    pub fn with_leaf_budget(mut self, leaves: usize) -> Self {
        self.table = self.table.with_leaf_budget(leaves);
        self
    }

    /// Never true.
    pub fn is_empty(&self) -> bool {
        self.table.is_empty()
    }

    /// The underlying table.
    pub fn table(&self) -> &ReachTable<Vec<f32>, K3> {
        &self.table
    }

    /// Writes the versioned binary cache.
    pub fn save(&self, path: &Path) -> Result<(), HandError> {
        let io = |e| HandError::Io {
            path: path.to_path_buf(),
            error: e,
        };
        let f = std::fs::File::create(path).map_err(io)?;
        let mut w = Hashing {
            inner: std::io::BufWriter::new(f),
            hash: FNV_BASIS,
        };
        let dofs = self.hand.dof_count();
        let res = (|| -> std::io::Result<()> {
            w.write_all(MAGIC)?;
            w.write_all(&VERSION.to_le_bytes())?;
            w.write_all(&self.fingerprint.to_le_bytes())?;
            w.write_all(&(dofs as u32).to_le_bytes())?;
            w.write_all(&(self.sampled as u64).to_le_bytes())?;
            w.write_all(&(self.table.len() as u64).to_le_bytes())?;
            w.write_all(&self.table.tie().to_le_bytes())?;
            w.write_all(&self.table.cap().to_le_bytes())?;
            for (c, q, a) in (0..self.table.len()).filter_map(|i| self.table.entry(i)) {
                for v in c {
                    w.write_all(&v.to_le_bytes())?;
                }
                for v in q {
                    w.write_all(&v.to_le_bytes())?;
                }
                w.write_all(&a.to_le_bytes())?;
            }
            let sum = w.hash;
            w.inner.write_all(&sum.to_le_bytes())?;
            w.flush()
        })();
        res.map_err(io)
    }

    /// Reads a cache written by [`TableHand::save`] for this very hand; anything else (another
    /// hand, another version, a truncated or corrupt file) is an error.
    pub fn load(hand: Hand, path: &Path) -> Result<Self, HandError> {
        let mut bytes = Vec::new();
        std::fs::File::open(path)
            .and_then(|mut f| f.read_to_end(&mut bytes))
            .map_err(|e| HandError::Io {
                path: path.to_path_buf(),
                error: e,
            })?;
        Self::from_bytes(hand, &bytes, path)
    }

    /// [`TableHand::load`] from memory; `path` names the cache in errors.
    pub fn from_bytes(hand: Hand, bytes: &[u8], path: &Path) -> Result<Self, HandError> {
        let bad = |reason: String| HandError::BadDescription {
            path: path.to_path_buf(),
            reason: format!("reachability cache: {reason}"),
        };
        // The checksum first: flipped bytes anywhere are refused before anything is parsed.
        if bytes.len() < 16 {
            return Err(bad("truncated".into()));
        }
        let (body, sum) = bytes.split_at(bytes.len() - 8);
        if body.get(..8) == Some(MAGIC.as_slice())
            && body.get(8..12) == Some(VERSION.to_le_bytes().as_slice())
            && fnv1a(FNV_BASIS, body) != u64::from_le_bytes(sum.try_into().unwrap())
        {
            return Err(bad("checksum mismatch: the file is damaged".into()));
        }
        let bytes = body;
        let mut pos = 0usize;
        let mut take = |n: usize| -> Result<&[u8], HandError> {
            let s = bytes
                .get(pos..pos + n)
                .ok_or_else(|| bad("truncated".into()))?;
            pos += n;
            Ok(s)
        };
        if take(8)? != MAGIC {
            return Err(bad("not a reachability cache".into()));
        }
        let version = u32::from_le_bytes(take(4)?.try_into().unwrap());
        if version != VERSION {
            return Err(bad(format!("version {version}, expected {VERSION}")));
        }
        let fp = u64::from_le_bytes(take(8)?.try_into().unwrap());
        if fp != fingerprint(&hand) {
            return Err(bad(
                "built for another hand or description (fingerprint differs)".into(),
            ));
        }
        let dofs = u32::from_le_bytes(take(4)?.try_into().unwrap()) as usize;
        if dofs != hand.dof_count() {
            return Err(bad(format!(
                "{dofs} DOFs, the hand has {}",
                hand.dof_count()
            )));
        }
        let sampled = u64::from_le_bytes(take(8)?.try_into().unwrap()) as usize;
        let n = u64::from_le_bytes(take(8)?.try_into().unwrap()) as usize;
        let tie = f64::from_le_bytes(take(8)?.try_into().unwrap());
        let cap = f64::from_le_bytes(take(8)?.try_into().unwrap());
        let entry = K3 * 8 + dofs * 4 + 8;
        // Untrusted count: checked, so a huge `n` cannot wrap the size test.
        let expected = n
            .checked_mul(entry)
            .and_then(|x| x.checked_add(8 + 4 + 8 + 4 + 8 + 8 + 8 + 8));
        if n == 0 || expected != Some(bytes.len()) {
            return Err(bad(format!("size does not match {n} entries")));
        }
        if !(tie.is_finite() && tie >= 0.0 && !cap.is_nan() && cap > 0.0) {
            return Err(bad(format!(
                "lookup parameters tie {tie}, cap {cap} are invalid"
            )));
        }
        let mut entries = Vec::with_capacity(n);
        for _ in 0..n {
            let mut c = [0.0; K3];
            for v in &mut c {
                *v = f64::from_le_bytes(take(8)?.try_into().unwrap());
            }
            let mut q = Vec::with_capacity(dofs);
            for _ in 0..dofs {
                q.push(f32::from_le_bytes(take(4)?.try_into().unwrap()));
            }
            let a = f64::from_le_bytes(take(8)?.try_into().unwrap());
            if !c.iter().all(|x| x.is_finite())
                || !q.iter().all(|x| x.is_finite())
                || !a.is_finite()
            {
                return Err(bad("non-finite entry".into()));
            }
            entries.push((c, q, a));
        }
        let params = TableParams {
            tie,
            cap,
            ..Default::default()
        };
        let collision = CollisionModel::new(&hand.kin)?;
        Self::from_entries(hand, collision, entries, sampled, &params, fp)
    }

    fn code_of(targets: &[Target]) -> Result<[f64; K3], HftsError> {
        if targets.len() != 3 {
            return Err(HftsError::Hand(format!(
                "{} contacts for a 3-fingertip grasp",
                targets.len()
            )));
        }
        let mut pts = [Vector3::zeros(); 3];
        let mut ns = [Vector3::zeros(); 3];
        hfts::hand::pads_of(targets, &mut pts, &mut ns)?;
        let mut c = [0.0; K3];
        code_into(&pts, &ns, &mut c)?;
        Ok(c)
    }
}

struct TableOracle<'s> {
    table: &'s ReachTable<Vec<f32>, K3>,
    sub: hfts::hand::Subset<K3>,
}

impl MoveOracle<Vec<f32>> for TableOracle<'_> {
    fn within(&mut self, targets: &[Target]) -> Result<Option<Reach<Vec<f32>>>, HftsError> {
        let c = TableHand::code_of(targets)?;
        Ok(self
            .table
            .query_subset(&self.sub, &c)
            .and_then(|(i, r)| self.table.reach(i, r)))
    }
}

impl HandModel for TableHand {
    type Config = Vec<f32>;
    type Object = ObjectModel;

    fn fingertips(&self) -> usize {
        3
    }

    fn reachability(&self, targets: &[Target]) -> Result<Reach<Vec<f32>>, HftsError> {
        let c = Self::code_of(targets)?;
        let (i, r) = self.table.query(&c);
        self.table.reach(i, r).ok_or_else(|| {
            HftsError::Hand(format!(
                "the table answered entry {i} of {}",
                self.table.len()
            ))
        })
    }

    fn reachability_within(
        &self,
        targets: &[Target],
        bound: f64,
    ) -> Result<Option<Reach<Vec<f32>>>, HftsError> {
        let c = Self::code_of(targets)?;
        Ok(self
            .table
            .query_within(&c, bound)
            .and_then(|(i, r)| self.table.reach(i, r)))
    }

    fn moving_oracle<'s>(
        &'s self,
        targets: &[Target],
        moving: usize,
        bound: f64,
    ) -> Result<Box<dyn MoveOracle<Vec<f32>> + 's>, HftsError> {
        if moving >= 3 {
            return Err(HftsError::param("moving", moving, "no such fingertip"));
        }
        let c = Self::code_of(targets)?;
        let free = hfts::hand::code_dims_of(3, moving);
        Ok(Box::new(TableOracle {
            table: &self.table,
            sub: self.table.subset(&c, &free, bound),
        }))
    }

    fn prepare_object(
        &self,
        cloud: &PointCloud,
        mesh: Option<&grasp_mesh::Mesh>,
    ) -> Result<ObjectModel, HftsError> {
        match mesh {
            Some(m) => ObjectModel::from_mesh(m, MESH_SAMPLES, 0),
            None => ObjectModel::from_cloud(cloud),
        }
        .map_err(|e| HftsError::HandModel(Box::new(e)))
    }

    fn realise(
        &self,
        targets: &[Target],
        start: &Reach<Vec<f32>>,
        object: &ObjectModel,
    ) -> Result<Realisation<Vec<f32>>, HftsError> {
        // The table's configuration first, then the next-nearest stored codes: configurations
        // with nearly the same fingertip geometry can hold the palm and the other links quite
        // differently, and one of them may clear the object where the first does not.
        let mut starts = vec![start.config.clone()];
        if self.alternatives > 1 {
            let c = Self::code_of(targets)?;
            for (i, _) in self.table.nearest_k(&c, self.alternatives) {
                let Some((_, cfg, _)) = self.table.entry(i) else {
                    continue;
                };
                if starts.len() < self.alternatives && !starts.contains(cfg) {
                    starts.push(cfg.clone());
                }
            }
        }
        type Ranked = ((usize, f64), Realisation<Vec<f32>>);
        let mut best: Option<Ranked> = None;
        for cfg in &starts {
            let r = self.realise_from(targets, cfg, object)?;
            let rank = (
                r.failure.as_ref().map_or(0, failure_rank),
                r.position_errors.iter().copied().fold(0.0, f64::max),
            );
            let done = r.failure.is_none();
            if best.as_ref().is_none_or(|(b, _)| rank < *b) {
                best = Some((rank, r));
            }
            if done {
                break;
            }
        }
        Ok(best.expect("at least one start").1)
    }
}

/// Failures from worst to nearly executable (lower is better when choosing among starts).
fn failure_rank(f: &Failure) -> usize {
    match f {
        Failure::OffTarget { .. } => 6,
        Failure::OffSurface { .. } => 5,
        Failure::SelfCollision { .. } => 4,
        Failure::Penetration { .. } => 3,
        Failure::FingertipPenetration { .. } => 2,
        Failure::NotForceClosed { .. } => 1,
    }
}

/// Surface samples of a mesh object (about 1.3 mm apart on a 20 cm box).
pub const MESH_SAMPLES: usize = 60_000;

impl TableHand {
    /// The exact check of a realised grasp against the object's mesh
    /// ([`CollisionModel::hits_mesh`]): whether any link but the grasp fingertips' own touches
    /// or sits inside the object away from the contact patches (1.5 pad radii), or the hand
    /// collides with itself. A coarser, older test than [`Realiser::judge`] (which measures
    /// penetration depths); kept for reports that compare the two.
    pub fn mesh_collides(
        &self,
        realised: &Realisation<Vec<f32>>,
        object: &crate::collision::ObjectMesh,
        contacts: &[Vector3],
    ) -> bool {
        let q: Vec<f64> = realised.config.iter().map(|&x| x as f64).collect();
        let mut ws = self.hand.workspace();
        self.hand.forward_unchecked(&q, &mut ws);
        self.collision.self_collides(&ws)
            || self.collision.hits_mesh(
                &ws,
                &realised.pose,
                object,
                contacts,
                1.5 * self.hand.desc.radius,
                Some(&self.body),
            )
    }

    /// How far apart the grasp fingertips' pads can be over the stored configurations.
    pub fn span(&self) -> Span {
        let (mut closed, mut open) = (f64::INFINITY, 0.0f64);
        for c in self.table.codes() {
            let widest = c[0].max(c[1]).max(c[2]);
            closed = closed.min(widest);
            open = open.max(widest);
        }
        Span { closed, open }
    }

    /// Sets how many stored configurations a realisation tries (the table's, then the
    /// next-nearest codes') until one is executable. The default, 1, is C §4.4's single
    /// realisation from the table's answer.
    pub fn with_alternatives(mut self, n: usize) -> Self {
        self.alternatives = n.max(1);
        self
    }

    /// The realisation and acceptance of this hand.
    pub fn realiser(&self) -> &Realiser {
        &self.realiser
    }

    /// Sets the acceptance parameters (e.g. the planner's µ).
    pub fn with_accept_params(mut self, accept: AcceptParams) -> Result<Self, HandError> {
        self.realiser.set_accept_params(accept)?;
        Ok(self)
    }

    /// The acceptance test ([`Realiser::judge`]) of a realisation against `object` — e.g. a
    /// grasp planned on a partial scan, judged on the true mesh.
    pub fn judge_on(
        &self,
        targets: &[Target],
        realisation: &Realisation<Vec<f32>>,
        object: &ObjectModel,
    ) -> crate::realise::Verdict {
        let r = crate::realise::Realised {
            q: realisation.config.iter().map(|&x| x as f64).collect(),
            pose: realisation.pose,
            position_errors: realisation.position_errors.clone(),
            normal_errors: realisation.normal_errors.clone(),
            fingertips: realisation.fingertips.clone(),
            cost: 0.0,
            iterations: 0,
        };
        self.realiser.judge(
            &self.hand,
            &self.collision,
            object,
            targets,
            &r,
            1.0 / object.extent().max(1e-12),
        )
    }

    /// One realisation from stored configuration `start` ([`Realiser::realise`]) and its
    /// acceptance test ([`Realiser::judge`]).
    pub fn realise_from(
        &self,
        targets: &[Target],
        start: &[f32],
        object: &ObjectModel,
    ) -> Result<Realisation<Vec<f32>>, HftsError> {
        let q0: Vec<f64> = start.iter().map(|&x| x as f64).collect();
        let r = self
            .realiser
            .realise(&self.hand, object, targets, &q0)
            .map_err(|e| HftsError::HandModel(Box::new(e)))?;
        let v = self.realiser.judge(
            &self.hand,
            &self.collision,
            object,
            targets,
            &r,
            1.0 / object.extent().max(1e-12),
        );
        let a = self.realiser.accept_params();
        let collides = v.measured.is_some_and(|m| {
            m.penetration.depth > a.max_penetration
                || m.tip_penetration.depth > a.max_tip_penetration
                || m.self_collision.is_some()
        });
        Ok(Realisation {
            config: r.q.iter().map(|&x| x as f32).collect(),
            pose: r.pose,
            position_errors: r.position_errors,
            normal_errors: r.normal_errors,
            fingertips: r.fingertips,
            collides,
            failure: v.failure,
            contacts: v.contacts,
            contact_quality: v.measured.map(|m| m.q),
        })
    }
}

/// The user's cache folder for reachability tables: `$XDG_CACHE_HOME/dexgrasp/tables`, else
/// `$HOME/.cache/dexgrasp/tables`; `None` when neither variable is set.
pub fn default_cache_dir() -> Option<std::path::PathBuf> {
    let base = std::env::var_os("XDG_CACHE_HOME")
        .filter(|v| !v.is_empty())
        .map(std::path::PathBuf::from)
        .or_else(|| {
            std::env::var_os("HOME")
                .filter(|v| !v.is_empty())
                .map(|h| std::path::PathBuf::from(h).join(".cache"))
        })?;
    Some(base.join("dexgrasp").join("tables"))
}

/// The cache file of `hand`'s table with `params` in folder `dir`: named by the hand's
/// fingerprint, the sample count, the adaptability threshold and the seed (everything that
/// decides the table's entries).
pub fn cache_file(dir: &Path, hand: &Hand, params: &TableParams) -> std::path::PathBuf {
    let safe: String = hand
        .desc
        .name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    dir.join(format!(
        "{safe}-{:016x}-{}-{:x}-{}-{}.reach",
        fingerprint(hand),
        params.samples,
        params.min_adaptability.to_bits(),
        params.seed,
        u8::from(params.self_collision),
    ))
}

/// Where a table came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TableSource {
    /// Read from this cache file.
    Cache(std::path::PathBuf),
    /// Sampled now, and written to this cache file (`None`: not cached, or writing failed —
    /// the reason is in the `String`).
    Built(Option<std::path::PathBuf>, Option<String>),
}

impl TableHand {
    /// The table of `hand` with `params` from the cache folder `dir` when a valid cache is
    /// there, else sampled in parallel (`on_sample` after each sample) and written there
    /// (atomically: a temporary file renamed). A cache that cannot be read (corrupt, another
    /// version) is rebuilt and replaced. `dir = None` never caches.
    pub fn load_or_build(
        hand: Hand,
        params: &TableParams,
        dir: Option<&Path>,
        on_sample: impl Fn() + Sync,
    ) -> Result<(Self, TableSource), HandError> {
        let file = dir.map(|d| cache_file(d, &hand, params));
        if let Some(f) = &file
            && f.is_file()
            && let Ok(t) = Self::load(hand.clone(), f)
            && t.sampled == params.samples
        {
            return Ok((
                t.with_leaf_budget(params.leaves),
                TableSource::Cache(f.clone()),
            ));
        }
        let t = Self::build_parallel(hand, params, on_sample)?;
        let Some(f) = file else {
            return Ok((t, TableSource::Built(None, None)));
        };
        let write = || -> Result<(), HandError> {
            let dir = f.parent().unwrap_or(Path::new("."));
            std::fs::create_dir_all(dir).map_err(|e| HandError::Io {
                path: dir.to_path_buf(),
                error: e,
            })?;
            let tmp = f.with_extension(format!("tmp{}", std::process::id()));
            t.save(&tmp)?;
            std::fs::rename(&tmp, &f).map_err(|e| HandError::Io {
                path: f.clone(),
                error: e,
            })
        };
        match write() {
            Ok(()) => Ok((t, TableSource::Built(Some(f), None))),
            Err(e) => Ok((t, TableSource::Built(None, Some(e.to_string())))),
        }
    }
}
