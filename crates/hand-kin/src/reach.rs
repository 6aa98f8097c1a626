//! The reachability table (C §4.2, E §3.3.2, E §6.1): configurations sampled uniformly within
//! the joint limits, kept when adaptable enough, indexed by the affine-invariant code of the
//! grasp fingertips; a versioned binary cache; and the `hfts::HandModel` implementation with
//! grasp realisation (C §4.4).
//!
//! Samples are kept only when self-collision-free ([`crate::collision`]); a realisation's
//! verdict is true when the hand collides with itself or with the object's cloud away from the
//! fingertip contact patches.

use crate::HandError;
use crate::collision::{CollisionModel, grid::Grid};
use crate::hand::{Hand, Jacobian};
use grasp_wrench::sampling::task_rng;
use hfts::hand::{HandModel, MoveOracle, Reach, ReachTable, Realisation, Target, code_into};
use hfts::{HftsError, PointCloud, Vector3};
use nalgebra::{DMatrix, DVector, Isometry3, Point3};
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
    pub hand: Hand,
    /// Its collision model.
    pub collision: CollisionModel,
    table: ReachTable<Vec<f32>, K3>,
    /// Samples drawn when the table was built.
    pub sampled: usize,
    fingerprint: u64,
    /// DOFs no grasp fingertip depends on (e.g. the Allegro's ring finger), and the links they
    /// move: the realisation parks them out of the object's way.
    idle: (Vec<usize>, Vec<usize>),
    /// Every link but the grasp fingertips' links: what must not touch the object.
    body: Vec<usize>,
    /// Stored configurations a realisation tries (see [`TableHand::with_alternatives`]).
    alternatives: usize,
    /// The hash grid of the last object cloud realised against (keyed by a hash of its points).
    #[allow(clippy::type_complexity)]
    grid: std::sync::Mutex<
        Option<(
            usize,
            usize,
            std::sync::Arc<Vec<Vector3>>,
            std::sync::Arc<Grid>,
        )>,
    >,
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
fn fingerprint(hand: &Hand) -> u64 {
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
const VERSION: u32 = 1;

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
            hand.forward(&q, &mut ws);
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
            code_into(&pts, &ns, &mut c);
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
        let idle = idle_parts(&hand);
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
            idle,
            body,
            alternatives: 1,
            grid: std::sync::Mutex::new(None),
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
        let mut w = std::io::BufWriter::new(f);
        let dofs = self.hand.dof_count();
        let res = (|| -> std::io::Result<()> {
            w.write_all(MAGIC)?;
            w.write_all(&VERSION.to_le_bytes())?;
            w.write_all(&self.fingerprint.to_le_bytes())?;
            w.write_all(&(dofs as u32).to_le_bytes())?;
            w.write_all(&(self.sampled as u64).to_le_bytes())?;
            w.write_all(&(self.table.len() as u64).to_le_bytes())?;
            w.write_all(&self.table.tie.to_le_bytes())?;
            w.write_all(&self.table.cap.to_le_bytes())?;
            for i in 0..self.table.len() {
                let (c, q, a) = self.table.entry(i);
                for v in c {
                    w.write_all(&v.to_le_bytes())?;
                }
                for v in q {
                    w.write_all(&v.to_le_bytes())?;
                }
                w.write_all(&a.to_le_bytes())?;
            }
            w.flush()
        })();
        res.map_err(io)
    }

    /// Reads a cache written by [`TableHand::save`] for this very hand; anything else (another
    /// hand, another version, a truncated or corrupt file) is an error.
    pub fn load(hand: Hand, path: &Path) -> Result<Self, HandError> {
        let bad = |reason: String| HandError::BadDescription {
            path: path.to_path_buf(),
            reason: format!("reachability cache: {reason}"),
        };
        let mut bytes = Vec::new();
        std::fs::File::open(path)
            .and_then(|mut f| f.read_to_end(&mut bytes))
            .map_err(|e| HandError::Io {
                path: path.to_path_buf(),
                error: e,
            })?;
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
        if n == 0 || bytes.len() != 8 + 4 + 8 + 4 + 8 + 8 + 8 + 8 + n * entry {
            return Err(bad(format!("size does not match {n} entries")));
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
        code_into(&pts, &ns, &mut c);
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
            .map(|(i, r)| self.table.reach(i, r)))
    }
}

impl HandModel for TableHand {
    type Config = Vec<f32>;

    fn fingertips(&self) -> usize {
        3
    }

    fn reachability(&self, targets: &[Target]) -> Result<Reach<Vec<f32>>, HftsError> {
        let c = Self::code_of(targets)?;
        let (i, r) = self.table.query(&c);
        Ok(self.table.reach(i, r))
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
            .map(|(i, r)| self.table.reach(i, r)))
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

    fn realise(
        &self,
        targets: &[Target],
        start: &Reach<Vec<f32>>,
        object: &PointCloud,
    ) -> Result<Realisation<Vec<f32>>, HftsError> {
        let pts = object.points();
        // Keyed by the cloud's contents, not its address: a word-at-a-time multiply–xor hash of
        // the coordinates' bits (byte-wise FNV-1a cost ~1 ms per realisation on 60k points).
        let key = (
            pts.iter().flat_map(|p| p.iter()).fold(FNV_BASIS, |h, x| {
                (h.rotate_left(5) ^ x.to_bits()).wrapping_mul(0x517c_c1b7_2722_0a95)
            }) as usize,
            pts.len(),
        );
        // Collisions are checked against the cloud thinned to a quarter of the pad radius
        // (3 mm for the Allegro): finer detail does not change a verdict about hand links.
        let (pts, grid) = {
            let mut g = self.grid.lock().unwrap_or_else(|e| e.into_inner());
            match &*g {
                Some((a, n, thin, grid)) if (*a, *n) == key => (thin.clone(), grid.clone()),
                _ => {
                    let thin: std::sync::Arc<Vec<Vector3>> = std::sync::Arc::new(
                        object
                            .subsample(self.hand.desc.radius / 4.0)
                            .map(|c| c.points().to_vec())
                            .unwrap_or_else(|_| pts.to_vec()),
                    );
                    let grid = std::sync::Arc::new(Grid::new(&thin, self.hand.desc.radius));
                    *g = Some((key.0, key.1, thin.clone(), grid.clone()));
                    (thin, grid)
                }
            }
        };
        let pts: &[Vector3] = &pts;
        // The table's configuration first, then the next-nearest stored codes: configurations
        // with nearly the same fingertip geometry can hold the palm and the other links quite
        // differently, and one of them may clear the object where the first does not.
        let mut starts = vec![start.config.clone()];
        if self.alternatives > 1 {
            let c = Self::code_of(targets)?;
            for (i, _) in self.table.nearest_k(&c, self.alternatives) {
                let cfg = self.table.entry(i).1;
                if starts.len() < self.alternatives && !starts.contains(cfg) {
                    starts.push(cfg.clone());
                }
            }
        }
        let good = 2.0 * self.hand.desc.radius;
        let mut best: Option<(bool, f64, Realisation<Vec<f32>>)> = None;
        for cfg in &starts {
            let r = self.realise_from(targets, cfg, pts, &grid)?;
            let worst = r.position_errors.iter().copied().fold(0.0, f64::max);
            let done = !r.collides && worst <= good;
            let better = best
                .as_ref()
                .is_none_or(|(c, w, _)| (r.collides, worst) < (*c, *w));
            if better {
                best = Some((r.collides, worst, r));
            }
            if done {
                break;
            }
        }
        Ok(best.expect("at least one start").2)
    }
}

impl TableHand {
    /// The exact check of a realised grasp against the object's mesh
    /// ([`CollisionModel::hits_mesh`]): whether any link but the grasp fingertips' own touches
    /// or sits inside the object away from the contact patches (1.5 pad radii), or the hand
    /// collides with itself. The planner judges against the cloud; this is for when the mesh is
    /// known.
    pub fn mesh_collides(
        &self,
        realised: &Realisation<Vec<f32>>,
        object: &crate::collision::ObjectMesh,
        contacts: &[Vector3],
    ) -> bool {
        let q: Vec<f64> = realised.config.iter().map(|&x| x as f64).collect();
        let mut ws = self.hand.workspace();
        self.hand.forward(&q, &mut ws);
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

    /// Sets how many stored configurations a realisation tries (the table's, then the
    /// next-nearest codes') until one is collision-free with every fingertip within two pad
    /// radii of its contact. The default, 1, is C §4.4's single realisation from the table's
    /// answer (2.4 ms on the Allegro, `cargo bench -p hand-kin --bench table`); 8 realises far
    /// more grasps collision-free and on target (3/40 → 14/40 in the tests) at up to 8 times the
    /// cost (16.5 ms per realisation of planner neighbourhoods).
    pub fn with_alternatives(mut self, n: usize) -> Self {
        self.alternatives = n.max(1);
        self
    }

    /// One realisation from stored configuration `start`: DLS onto the targets, idle fingers
    /// parked, fingers opened off collisions and closed onto the surface, collision verdict.
    fn realise_from(
        &self,
        targets: &[Target],
        start: &[f32],
        pts: &[Vector3],
        grid: &Grid,
    ) -> Result<Realisation<Vec<f32>>, HftsError> {
        let r = realise(
            &self.hand,
            targets,
            start.iter().map(|&x| x as f64).collect(),
            &RealiseParams::default(),
        )
        .map_err(|e| HftsError::Hand(e.to_string()))?;
        let contacts: Vec<Vector3> = targets.iter().map(|t| t.position).collect();
        let mut r = r;
        park_idle(
            &self.hand,
            &self.collision,
            &self.idle,
            &mut r,
            pts,
            grid,
            &contacts,
        );
        let r = open_and_close(&self.hand, &self.collision, r, pts, grid, targets);
        let mut ws = self.hand.workspace();
        self.hand.forward(&r.q, &mut ws);
        // C §4.4: reject if the hand touches the object anywhere but at the fingertips — the
        // grasp fingertips' own links are the contact elements and are not checked.
        let collides = self.collision.self_collides(&ws)
            || self.collision.hits_cloud_links(
                &ws,
                &r.pose,
                pts,
                grid,
                &contacts,
                1.5 * self.hand.desc.radius,
                Some(&self.body),
            );
        Ok(Realisation {
            config: r.q.iter().map(|&x| x as f32).collect(),
            pose: r.pose,
            position_errors: r.position_errors,
            normal_errors: r.normal_errors,
            fingertips: r.fingertips,
            collides,
        })
    }
}

/// The DOFs no grasp fingertip's chain uses, and every link they move.
fn idle_parts(hand: &Hand) -> (Vec<usize>, Vec<usize>) {
    let used: Vec<usize> = hand
        .grasp
        .iter()
        .flat_map(|&t| hand.tips[t].chain.iter())
        .filter_map(|&ji| hand.kin.joints[ji].drive.map(|d| d.dof))
        .collect();
    let idle: Vec<usize> = (0..hand.dof_count())
        .filter(|d| !used.contains(d))
        .collect();
    // Joints are in topological order: a link moves with an idle DOF if its joint is driven
    // by one or its parent link moves.
    let mut moves = vec![false; hand.kin.links.len()];
    for j in &hand.kin.joints {
        let driven = j.drive.is_some_and(|d| idle.contains(&d.dof));
        if driven || moves[j.parent] {
            moves[j.child] = true;
        }
    }
    let links = (0..moves.len()).filter(|&l| moves[l]).collect();
    (idle, links)
}

/// Parks the fingers no grasp fingertip uses (the table leaves them anywhere): straight
/// (the joint values nearest 0), else fully flexed, else fully extended — the first posture in
/// which their links neither touch the object nor the rest of the hand.
fn park_idle(
    hand: &Hand,
    collision: &CollisionModel,
    idle: &(Vec<usize>, Vec<usize>),
    r: &mut Realised,
    points: &[Vector3],
    grid: &Grid,
    contacts: &[Vector3],
) {
    let (dofs, links) = idle;
    if dofs.is_empty() {
        return;
    }
    let mut ws = hand.workspace();
    let postures = [
        |d: &crate::model::Dof| 0.0f64.clamp(d.lower, d.upper),
        |d: &crate::model::Dof| d.upper,
        |d: &crate::model::Dof| d.lower,
    ];
    let mut q = r.q.clone();
    for (k, posture) in postures.iter().enumerate() {
        for &d in dofs {
            q[d] = posture(&hand.kin.dofs[d]);
        }
        hand.forward(&q, &mut ws);
        let clear = !collision.hits_cloud_links(
            &ws,
            &r.pose,
            points,
            grid,
            contacts,
            1.5 * hand.desc.radius,
            Some(links),
        ) && !collision.self_collides(&ws);
        if clear || k == 0 {
            r.q.clone_from(&q);
        }
        if clear {
            return;
        }
    }
}

/// C §4.4's last step, with the hand base fixed: every grasp finger whose links (but its
/// fingertip link) hit the cloud (away from the contact patches) or whose pad sinks into the
/// surface opens, and every pad off
/// the surface closes, along the joint direction `J_fᵀ n_f` of that finger's own DOFs, until
/// each pad rests on the surface (within 1 mm) or 40 steps have passed.
pub fn open_and_close(
    hand: &Hand,
    collision: &CollisionModel,
    mut r: Realised,
    points: &[Vector3],
    grid: &Grid,
    targets: &[Target],
) -> Realised {
    let contacts: Vec<Vector3> = targets.iter().map(|t| t.position).collect();
    let contacts = &contacts[..];
    let tol = 1e-3;
    let exclude = 1.5 * hand.desc.radius;
    let mut ws = hand.workspace();
    let mut j = Jacobian::zeros();
    let n = hand.dof_count();
    // Each finger's own DOFs and links (not shared with another grasp finger).
    let own: Vec<(Vec<usize>, Vec<usize>)> = hand
        .grasp
        .iter()
        .map(|&t| {
            let mine: Vec<usize> = hand.tips[t]
                .chain
                .iter()
                .filter_map(|&ji| hand.kin.joints[ji].drive.map(|d| d.dof))
                .collect();
            let others: Vec<usize> = hand
                .grasp
                .iter()
                .filter(|&&o| o != t)
                .flat_map(|&o| {
                    hand.tips[o]
                        .chain
                        .iter()
                        .filter_map(|&ji| hand.kin.joints[ji].drive.map(|d| d.dof))
                })
                .collect();
            let dofs: Vec<usize> = mine.into_iter().filter(|d| !others.contains(d)).collect();
            // The finger's links but its fingertip link (the contact element, whose sinking
            // into the surface the pad height below catches).
            let links: Vec<usize> = hand.tips[t]
                .chain
                .iter()
                .map(|&ji| hand.kin.joints[ji].child)
                .filter(|&l| l != hand.tips[t].link)
                .collect();
            (dofs, links)
        })
        .collect();
    for _ in 0..40 {
        hand.forward(&r.q, &mut ws);
        let mut moved = false;
        for (k, &t) in hand.grasp.iter().enumerate() {
            let (dofs, links) = &own[k];
            if dofs.is_empty() {
                continue;
            }
            let tp = hand.tip(t, &ws);
            let pad = (r.pose * nalgebra::Point3::from(tp.position)).coords;
            let npad = r.pose.rotation * tp.normal;
            // Signed height of the pad over the surface (the nearest cloud point), along the
            // object's outward normal −n_pad.
            let d = grid
                .nearest(points, &pad, 3.0 * hand.desc.radius)
                .map_or(f64::INFINITY, |i| (pad - points[i]).dot(&(-npad)));
            let hit = collision.hits_cloud_links(
                &ws,
                &r.pose,
                points,
                grid,
                contacts,
                exclude,
                Some(links),
            );
            // Open when colliding or sunk in; close only onto surface found under the pad
            // (within 3 pad radii), never blindly.
            let sign = if hit || d < -tol {
                -1.0
            } else if d.is_finite() && d > tol {
                1.0
            } else {
                continue;
            };
            hand.jacobian(t, &ws, &mut j);
            let nh = tp.normal;
            let mut dq = vec![0.0; n];
            for &dd in dofs {
                dq[dd] = (0..3).map(|r| j[(r, dd)] * nh[r]).sum::<f64>();
            }
            // Pad speed along its normal per unit step.
            let speed: f64 = (0..3)
                .map(|row| nh[row] * dofs.iter().map(|&dd| j[(row, dd)] * dq[dd]).sum::<f64>())
                .sum();
            if speed <= 1e-12 {
                continue;
            }
            let step = if d.is_finite() {
                d.abs().clamp(tol, 0.005)
            } else {
                0.005
            } / speed;
            let before = r.q.clone();
            for &dd in dofs {
                r.q[dd] += sign * step * dq[dd];
            }
            hand.clamp(&mut r.q);
            if r.q != before {
                moved = true;
            }
        }
        if !moved {
            break;
        }
    }
    hand.forward(&r.q, &mut ws);
    r.fingertips = hand
        .grasp
        .iter()
        .map(|&t| (r.pose * nalgebra::Point3::from(hand.tip(t, &ws).position)).coords)
        .collect();
    let normals: Vec<Vector3> = hand
        .grasp
        .iter()
        .map(|&t| r.pose.rotation * hand.tip(t, &ws).normal)
        .collect();
    (r.position_errors, r.normal_errors) =
        hfts::hand::contact_errors(&r.fingertips, &normals, targets);
    r
}

/// Parameters of the realisation's joint-space refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RealiseParams {
    /// Damped-least-squares iterations (each re-fits the hand pose).
    pub iterations: usize,
    /// Damping λ².
    pub damping: f64,
    /// Weight of the normal alignment against position (metres per unit normal error).
    pub normal_weight: f64,
}

impl Default for RealiseParams {
    fn default() -> Self {
        Self {
            iterations: 30,
            damping: 1e-4,
            normal_weight: 0.01,
        }
    }
}

/// A realised grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct Realised {
    /// Joint values (DOFs).
    pub q: Vec<f64>,
    /// Hand base pose in the object frame.
    pub pose: Isometry3<f64>,
    /// Per grasp fingertip: distance to its target.
    pub position_errors: Vec<f64>,
    /// Per grasp fingertip: angle between the pad normal and the inward target normal.
    pub normal_errors: Vec<f64>,
    /// Fingertip positions (object frame).
    pub fingertips: Vec<Vector3>,
}

/// C §4.4: the least-squares rigid transform of the hand onto the targets, then damped least
/// squares on the fingertip Jacobians (positions and, weighted, normals) within the joint
/// limits, re-fitting the pose each iteration.
pub fn realise(
    hand: &Hand,
    targets: &[Target],
    mut q: Vec<f64>,
    params: &RealiseParams,
) -> Result<Realised, HandError> {
    let m = hand.grasp.len();
    if targets.len() != m || q.len() != hand.dof_count() {
        return Err(HandError::BadJoints(format!(
            "{} targets and {} joints for a hand with {m} grasp fingertips and {} DOFs",
            targets.len(),
            q.len(),
            hand.dof_count()
        )));
    }
    let n = hand.dof_count();
    let mut ws = hand.workspace();
    let mut j = Jacobian::zeros();
    let mut jn = Jacobian::zeros();
    let goal: Vec<Vector3> = targets.iter().map(|t| t.position).collect();
    let fit = |ws: &crate::Workspace| -> Isometry3<f64> {
        let tips: Vec<Vector3> = hand
            .grasp
            .iter()
            .map(|&t| hand.tip(t, ws).position)
            .collect();
        hfts::hand::rigid_fit(&tips, &goal)
    };
    hand.clamp(&mut q);
    hand.forward(&q, &mut ws);
    let mut pose = fit(&ws);
    for _ in 0..params.iterations {
        // Targets in the hand frame.
        let inv = pose.inverse();
        let rows = 6 * m;
        let mut a = DMatrix::<f64>::zeros(rows, n);
        let mut b = DVector::<f64>::zeros(rows);
        for (k, (&t, tg)) in hand.grasp.iter().zip(targets).enumerate() {
            let tp = hand.tip(t, &ws);
            let goal_h = (inv * Point3::from(tg.position)).coords;
            let goal_n = inv.rotation * (-tg.normal);
            hand.jacobian(t, &ws, &mut j);
            for r in 0..3 {
                for c in 0..n {
                    a[(6 * k + r, c)] = j[(r, c)];
                }
                b[6 * k + r] = goal_h[r] - tp.position[r];
            }
            hand.normal_jacobian(t, &ws, &mut jn);
            for r in 0..3 {
                for c in 0..n {
                    a[(6 * k + 3 + r, c)] = params.normal_weight * jn[(r, c)];
                }
            }
            for r in 0..3 {
                b[6 * k + 3 + r] = params.normal_weight * (goal_n[r] - tp.normal[r]);
            }
        }
        let at = a.transpose();
        let mut h = &at * &a;
        for d in 0..n {
            h[(d, d)] += params.damping;
        }
        let Some(dq) = h.lu().solve(&(&at * &b)) else {
            break;
        };
        for d in 0..n {
            q[d] += dq[d];
        }
        hand.clamp(&mut q);
        hand.forward(&q, &mut ws);
        pose = fit(&ws);
        if dq.norm() < 1e-9 {
            break;
        }
    }
    let fingertips: Vec<Vector3> = hand
        .grasp
        .iter()
        .map(|&t| (pose * Point3::from(hand.tip(t, &ws).position)).coords)
        .collect();
    let normals: Vec<Vector3> = hand
        .grasp
        .iter()
        .map(|&t| pose.rotation * hand.tip(t, &ws).normal)
        .collect();
    let (position_errors, normal_errors) =
        hfts::hand::contact_errors(&fingertips, &normals, targets);
    Ok(Realised {
        q,
        pose,
        position_errors,
        normal_errors,
        fingertips,
    })
}
