//! The reachability table (C §4.2, E §3.3.2, E §6.1): configurations sampled uniformly within
//! the joint limits, kept when adaptable enough, indexed by the affine-invariant code of the
//! grasp fingertips; a versioned binary cache; and the `hfts::HandModel` implementation with
//! grasp realisation (C §4.4).
//!
//! Samples are kept only when self-collision-free ([`crate::collision`]); a realisation's
//! verdict is true when the hand collides with itself or with the object's cloud away from the
//! fingertip contact patches.
//!
//! Files: the table and the `HandModel` implementation here, `span.rs` (which objects a hand
//! can span), `plan.rs` (the planning pipeline on a mesh), `cache.rs` (the binary cache, the hand's fingerprint, the user's cache folder).

mod cache;
mod plan;
mod span;

pub use cache::{TableSource, cache_file, default_cache_dir, fingerprint};
pub use plan::{MeshInput, MeshPlan, plan_on_mesh, prepare_mesh};
pub use span::{Fit, Span};

use crate::HandError;
use crate::collision::CollisionModel;
use crate::hand::Hand;
use crate::object::ObjectModel;
use crate::realise::{AcceptParams, RealiseParams, Realiser};
use grasp_wrench::sampling::task_rng;
use hfts::hand::{
    Failure, HandModel, MoveOracle, Reach, ReachTable, Realisation, Target, code_into,
    oriented_code_into, oriented_dims_of,
};
use hfts::{HftsError, PointCloud, Vector3};
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Code length for 3 fingertips.
pub const K3: usize = 6;

/// The contact code (D Eq. 1) of three contacts: their pads (positions, inward normals). Errors:
/// not three contacts, a non-finite one.
pub fn code_of_targets(targets: &[Target]) -> Result<[f64; K3], HftsError> {
    targets_code(targets, code_into, None)
}

/// The code of `hand`'s three grasp fingertips (pad positions and pad normals) at the forward
/// kinematics in `ws`: what the table stores for a configuration. Errors: a hand without three
/// grasp fingertips, degenerate pads.
pub fn code_of_pads(hand: &Hand, ws: &crate::Workspace) -> Result<[f64; K3], HftsError> {
    pads_code(hand, ws, code_into, false)
}

/// A code function: points, normals, output buffer.
type CodeFn = fn(&[Vector3], &[Vector3], &mut [f64]) -> Result<(), HftsError>;

/// `code` of three contacts' pads; with `anchors`, each at the point where that hand's grasp
/// fingertip is anchored touching it ([`crate::hand::Fingertip::anchor_at`]: a round
/// fingertip's sphere centre).
fn targets_code<const K: usize>(
    targets: &[Target],
    code: CodeFn,
    anchors: Option<&Hand>,
) -> Result<[f64; K], HftsError> {
    if let Some(h) = anchors.filter(|h| h.grasp.len() != 3) {
        return Err(HftsError::Hand(format!(
            "{} grasp fingertips; the code is for three",
            h.grasp.len()
        )));
    }
    if targets.len() != 3 {
        return Err(HftsError::Hand(format!(
            "{} contacts for a 3-fingertip grasp",
            targets.len()
        )));
    }
    let mut pts = [Vector3::zeros(); 3];
    let mut ns = [Vector3::zeros(); 3];
    hfts::hand::pads_of(targets, &mut pts, &mut ns)?;
    if let Some(h) = anchors {
        for (k, &t) in h.grasp.iter().enumerate() {
            pts[k] = h.tips[t].anchor_at(&targets[k].position, &targets[k].normal);
        }
    }
    let mut c = [0.0; K];
    code(&pts, &ns, &mut c)?;
    Ok(c)
}

/// `code` of `hand`'s three grasp fingertips at the forward kinematics in `ws`: at their pads, or
/// with `anchors` at [`crate::hand::Fingertip::anchor`] (a round fingertip's sphere centre).
fn pads_code<const K: usize>(
    hand: &Hand,
    ws: &crate::Workspace,
    code: CodeFn,
    anchors: bool,
) -> Result<[f64; K], HftsError> {
    if hand.grasp.len() != 3 {
        return Err(HftsError::Hand(format!(
            "{} grasp fingertips; the code is for three",
            hand.grasp.len()
        )));
    }
    let mut pts = [Vector3::zeros(); 3];
    let mut ns = [Vector3::zeros(); 3];
    for (k, &t) in hand.grasp.iter().enumerate() {
        let tip = &hand.tips[t];
        let pose = &ws.links[tip.link];
        let p = if anchors { tip.anchor() } else { tip.point };
        pts[k] = (pose * p).coords;
        ns[k] = pose.rotation * tip.normal;
    }
    let mut c = [0.0; K];
    code(&pts, &ns, &mut c)?;
    Ok(c)
}

/// Weight of a round fingertip's normal components in the oriented code. Inside its cap a
/// normal the pad does not face costs the realisation nothing (the contact rolls), so the table
/// is asked for the sphere centres' triangle at full weight and the normals at less. Measured,
/// not derived: the matrix's three rolling rows at full size, run alone (`cargo xtask
/// reproduce-paper --only matrix` with the other rows of `fixtures/experiments/matrix.ron`
/// replaced by absent URDFs, so the tables keep their seeds), cells with an accepted grasp of 19 for our
/// Allegro / the third-party Allegro / the Shadow and their median first grasp (one core):
/// weight 1: 17 / 18 / 19 (the tennis ball missed by both Allegros: its grasps' residuals sit at
/// the 0.4 bound), 98 / 76 / 465 ms; 0.75: 18 / 19 / 19, 105 / 114 / 541 ms; 0.5: 18 / 19 / 18,
/// 226 / 282 / 540 ms (a lower weight lets the same bound cover more entries: slower queries).
/// `grasp plan` on the 15 scans × 2 seeds with our Allegro: 30 of 30 runs at 1, 0.75 and 0.5
/// (median 83 / 134 / 170 ms), 28 at 0.3.
pub const ROLL_WEIGHT: f64 = 0.75;

/// Multiplies the normal components of `hand`'s round grasp fingertips in oriented code `c` by
/// [`ROLL_WEIGHT`].
fn weigh_rolling(hand: &Hand, c: &mut [f64; K_ORIENTED]) {
    for (k, &t) in hand.grasp.iter().enumerate() {
        if hand.tips[t].roll.is_some() {
            for d in [3 + 2 * k, 4 + 2 * k, 9 + k] {
                c[d] *= ROLL_WEIGHT;
            }
        }
    }
}

/// Code length of the oriented code ([`hfts::hand::oriented_code_into`]).
pub const K_ORIENTED: usize = hfts::hand::ORIENTED_LEN;

/// Residuals of the oriented index are exact up to this (see `hfts::hand::ReachTable::query`;
/// D Eq. 1's tables use [`TableParams::cap`]): the oriented code's default bound on the
/// residual of a planned grasp ([`CodeKind::default_max_residual`]); beyond it an answer is the
/// best code met, an upper bound. Its residuals are larger than D Eq. 1's for the same grasps
/// (they count the normals' misalignment, which D Eq. 1 cannot see): on the third-party
/// Allegro's 10⁶-sample table, force-closed random triples of a YCB bottle's fingertip units
/// have a median oriented residual of 0.54, a 1 % quantile of 0.20 and a minimum of 0.11
/// (`cargo run --release -p hand-kin --example code_diag`). Queries take 18–25 µs near
/// planned grasps on our Allegro's table (D Eq. 1: 3 µs; `--example query_time -- TABLE
/// oriented`).
pub const ORIENTED_CAP: f64 = 0.4;

/// The contact code a [`TableHand`] is queried with: which stored configuration answers a
/// grasp and what its residual `R` is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CodeKind {
    /// D Eq. 1 (pairwise distances and pairwise normal differences), the thesis's code: blind
    /// to a common rotation of the three normals, so an answer can hold its pads far from the
    /// contacts' normals.
    #[default]
    Paper,
    /// The oriented code ([`hfts::hand::oriented_code_into`]): distances and each normal's
    /// components in the contacts' triangle, complete under rigid motions. The planner then
    /// looks for grasps whose normals the hand can match, not only their spacing. An index
    /// over the same stored configurations, built from their forward kinematics when chosen
    /// ([`TableHand::with_code`]); not part of the cache.
    Oriented,
}

impl CodeKind {
    /// The name used on the command line and in configuration files.
    pub fn name(self) -> &'static str {
        match self {
            CodeKind::Paper => "paper",
            CodeKind::Oriented => "oriented",
        }
    }

    /// Every code, by [`CodeKind::name`].
    pub const ALL: [CodeKind; 2] = [CodeKind::Oriented, CodeKind::Paper];

    /// α of the planner's `θ = Q − αR` with this code: C's 0.4 for D Eq. 1; 0.2 for the
    /// oriented code, whose residuals for the same grasps run two to three times larger (the
    /// same weight per unit of spread). On our Allegro over eight YCB scans (`grasp plan
    /// --code oriented`, one core, 10 s budget) 0.1, 0.2 and 0.3 find a grasp on 7, 8 and 8.
    pub fn default_alpha(self) -> f64 {
        match self {
            CodeKind::Paper => 0.4,
            CodeKind::Oriented => 0.2,
        }
    }

    /// The bound on a planned grasp's residual `grasp plan` uses with this code: 0.15 for D
    /// Eq. 1 (E's is 0.05; see the README), [`ORIENTED_CAP`] for the oriented code.
    pub fn default_max_residual(self) -> f64 {
        match self {
            CodeKind::Paper => 0.15,
            CodeKind::Oriented => ORIENTED_CAP,
        }
    }
}

impl std::fmt::Display for CodeKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for CodeKind {
    type Err = HandError;

    /// A code by its [`CodeKind::name`]; anything else is an error naming the choices.
    fn from_str(s: &str) -> Result<Self, HandError> {
        CodeKind::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| HandError::param("code", s, "expected \"oriented\" or \"paper\""))
    }
}

/// The oriented code ([`hfts::hand::oriented_code_into`]) of three contacts: their pads
/// (positions, inward normals). Errors: not three contacts, a non-finite one.
pub fn oriented_code_of_targets(targets: &[Target]) -> Result<[f64; K_ORIENTED], HftsError> {
    targets_code(targets, oriented_code_into, None)
}

/// The oriented code of `hand`'s three grasp fingertips at the forward kinematics in `ws`: what
/// the oriented index stores for a configuration. A round fingertip ([`crate::hand::RollSpec`])
/// enters with its sphere's centre and its nominal pad normal, the normal's components weighted
/// by [`ROLL_WEIGHT`] (see [`TableHand::oriented_code`]).
pub fn oriented_code_of_pads(
    hand: &Hand,
    ws: &crate::Workspace,
) -> Result<[f64; K_ORIENTED], HftsError> {
    let mut c = pads_code(hand, ws, oriented_code_into, true)?;
    weigh_rolling(hand, &mut c);
    Ok(c)
}

/// Parameters of the table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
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

/// Stored configurations a [`TableHand`] ranks by their start cost before it optimises its
/// alternatives (see [`TableHand::with_screening`]). Over the success matrix at quick size (9
/// hands × 19 objects) with the realisation's approach: 100 cells with a grasp unscreened, 105
/// screened; the Shadow hand 2 → 5 of 19.
pub const DEFAULT_SCREENING: usize = 32;

/// A URDF hand with its reachability table: the `hfts::HandModel` for real hands.
#[derive(Clone)]
pub struct TableHand {
    /// The hand.
    pub(crate) hand: Hand,
    /// Its collision model.
    pub(crate) collision: CollisionModel,
    /// Shared between clones (a clone queried with another code copies no entries).
    table: Arc<ReachTable<Vec<f32>, K3>>,
    /// The oriented index over the same entries (entry numbers of `table`), when queried with
    /// [`CodeKind::Oriented`].
    oriented: Option<Arc<ReachTable<u32, K_ORIENTED>>>,
    /// Samples drawn when the table was built.
    pub(crate) sampled: usize,
    fingerprint: u64,
    /// Every link but the grasp fingertips' links: what must not touch the object.
    body: Vec<usize>,
    /// Stored configurations a realisation tries (see [`TableHand::with_alternatives`]).
    alternatives: usize,
    /// Stored configurations ranked by their start cost before the `alternatives` are chosen
    /// (see [`TableHand::with_screening`]).
    screen: usize,
    /// Realisation and acceptance.
    realiser: Realiser,
    /// Realisations already computed ([`RealiseMemo`]).
    realised: RealiseMemo,
}

/// Realisations the memo holds before it starts afresh (estimated from their fields, under 1.5 kB
/// each with the key: about 12 MB).
const REALISE_MEMO_ENTRIES: usize = 1 << 13;

/// The realisations a table hand has computed, by object ([`ObjectModel::id`]), execution,
/// targets and starting configuration (their bits). A realisation is a deterministic function
/// of those and of the hand's settings, and the planner asks the same ones again: its rounds
/// and attempts on one object converge on the same fingertip tuples and table answers (counted
/// in a run of the report's full hands section: 11,340 of the first 18,000 calls, C-fig6's, and
/// about a third of E-fig13's repeated an earlier one). Emptied by every setter of the hand ([`TableHand::with_alternatives`] and the
/// rest) and on clone, so an answer is always the one the current settings compute; shared by
/// the threads that plan with the hand (a mutex held for a map lookup, not for a
/// realisation), so what a thread is answered does not depend on the others. It starts afresh
/// once it holds [`REALISE_MEMO_ENTRIES`].
#[derive(Default)]
struct RealiseMemo(std::sync::Mutex<std::collections::HashMap<Vec<u64>, Realisation<Vec<f32>>>>);

impl Clone for RealiseMemo {
    /// An empty memo: a clone may get other settings.
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl RealiseMemo {
    fn lock(
        &self,
    ) -> std::sync::MutexGuard<'_, std::collections::HashMap<Vec<u64>, Realisation<Vec<f32>>>> {
        // The map holds only finished realisations, so a panic elsewhere cannot leave it wrong.
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The key of one realisation.
    fn key(
        targets: &[Target],
        start: &[f32],
        object: &ObjectModel,
        execution: Execution,
    ) -> Vec<u64> {
        let mut k = Vec::with_capacity(2 + 6 * targets.len() + start.len());
        k.push(object.id());
        k.push(execution as u64);
        for t in targets {
            k.extend(
                [t.position, t.normal]
                    .iter()
                    .flat_map(|v| v.iter().map(|x| x.to_bits())),
            );
        }
        k.extend(start.iter().map(|x| u64::from(x.to_bits())));
        k
    }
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

impl std::fmt::Debug for TableHand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TableHand")
            .field("hand", &self.hand.kin.name)
            .field("entries", &self.table.len())
            .field("sampled", &self.sampled)
            .field("code", &self.code())
            .finish()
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
            let c = code_of_pads(&hand, &ws).ok()?;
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
            table: Arc::new(table),
            oriented: None,
            sampled,
            fingerprint,
            body,
            alternatives: 1,
            screen: DEFAULT_SCREENING,
            realiser,
            realised: RealiseMemo::default(),
        })
    }

    /// Entries kept.
    pub fn len(&self) -> usize {
        self.table.len()
    }

    /// Sets the lookup's leaf budget (0 or `usize::MAX`: exact).
    pub fn with_leaf_budget(mut self, leaves: usize) -> Self {
        self.realised = RealiseMemo::default();
        self.table = Arc::new(Arc::unwrap_or_clone(self.table).with_leaf_budget(leaves));
        self.oriented = self
            .oriented
            .map(|o| Arc::new(Arc::unwrap_or_clone(o).with_leaf_budget(leaves)));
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

    /// Sets the code the table is queried with (D Eq. 1's by default). [`CodeKind::Oriented`]
    /// builds its index from the stored configurations' forward kinematics, in parallel (1.3 s
    /// for our Allegro's 713,579 entries on 2 cores, `--example query_time -- TABLE oriented`);
    /// choosing it again keeps the index built. Clones share the table and the index.
    pub fn with_code(mut self, code: CodeKind) -> Result<Self, HandError> {
        self.realised = RealiseMemo::default();
        match code {
            CodeKind::Paper => self.oriented = None,
            CodeKind::Oriented => {
                if self.oriented.is_none() {
                    self.oriented = Some(Arc::new(self.build_oriented()?));
                }
            }
        }
        Ok(self)
    }

    /// The code the table is queried with.
    pub fn code(&self) -> CodeKind {
        if self.oriented.is_some() {
            CodeKind::Oriented
        } else {
            CodeKind::Paper
        }
    }

    /// The oriented index, when queried with it.
    pub fn oriented_table(&self) -> Option<&ReachTable<u32, K_ORIENTED>> {
        self.oriented.as_deref()
    }

    fn build_oriented(&self) -> Result<ReachTable<u32, K_ORIENTED>, HandError> {
        let entries = (0..self.table.len())
            .into_par_iter()
            .with_min_len(1024)
            .map_init(
                || self.hand.workspace(),
                |ws, i| {
                    let (_, cfg, a) = self.table.entry(i).expect("in range");
                    let q: Vec<f64> = cfg.iter().map(|&x| x as f64).collect();
                    self.hand.forward_unchecked(&q, ws);
                    oriented_code_of_pads(&self.hand, ws).map(|c| (c, i as u32, a))
                },
            )
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| HandError::BadJoints(format!("oriented code: {e}")))?;
        Ok(ReachTable::new(entries, self.table.tie())
            .map_err(|e| HandError::BadJoints(format!("oriented index: {e}")))?
            .with_cap(ORIENTED_CAP)
            .with_leaf_budget(self.table.leaves()))
    }

    /// The [`Reach`] of entry `i` of the oriented index at residual `r`.
    fn oriented_reach(
        &self,
        o: &ReachTable<u32, K_ORIENTED>,
        i: usize,
        r: f64,
    ) -> Result<Reach<Vec<f32>>, HftsError> {
        o.entry(i)
            .and_then(|(_, &e, _)| self.table.reach(e as usize, r))
            .ok_or_else(|| {
                HftsError::Hand(format!(
                    "the oriented index answered entry {i} of {}",
                    o.len()
                ))
            })
    }

    /// The oriented code of `targets` as this hand's index is queried with it: the contacts'
    /// pads ([`oriented_code_of_targets`]); for a round fingertip the centre its sphere takes
    /// touching the contact (the contact moved its radius out along the outward normal) and its
    /// normal's components weighted by [`ROLL_WEIGHT`], as [`oriented_code_of_pads`] stores them.
    pub fn oriented_code(&self, targets: &[Target]) -> Result<[f64; K_ORIENTED], HftsError> {
        let mut c = targets_code(targets, oriented_code_into, Some(&self.hand))?;
        weigh_rolling(&self.hand, &mut c);
        Ok(c)
    }

    /// Entry numbers of the `k` stored configurations with the nearest codes to `targets`'
    /// (in the code the table is queried with), nearest first.
    fn nearest_entries(&self, targets: &[Target], k: usize) -> Result<Vec<usize>, HftsError> {
        Ok(match &self.oriented {
            Some(o) => {
                let c = self.oriented_code(targets)?;
                o.nearest_k(&c, k)
                    .into_iter()
                    .filter_map(|(i, _)| o.entry(i).map(|(_, &e, _)| e as usize))
                    .collect()
            }
            None => {
                let c = code_of_targets(targets)?;
                self.table
                    .nearest_k(&c, k)
                    .into_iter()
                    .map(|(i, _)| i)
                    .collect()
            }
        })
    }
}

struct TableOracle<'s> {
    table: &'s ReachTable<Vec<f32>, K3>,
    sub: std::sync::Arc<hfts::hand::Subset<K3>>,
}

impl MoveOracle<Vec<f32>> for TableOracle<'_> {
    fn within(&mut self, targets: &[Target]) -> Result<Option<Reach<Vec<f32>>>, HftsError> {
        let c = code_of_targets(targets)?;
        Ok(self
            .table
            .query_subset(&self.sub, &c)
            .and_then(|(i, r)| self.table.reach(i, r)))
    }

    fn residual_within(&mut self, targets: &[Target]) -> Result<Option<f64>, HftsError> {
        let c = code_of_targets(targets)?;
        Ok(self.table.query_subset(&self.sub, &c).map(|(_, r)| r))
    }

    fn residual_below(&mut self, targets: &[Target], bound: f64) -> Result<Option<f64>, HftsError> {
        let c = code_of_targets(targets)?;
        Ok(self
            .table
            .query_subset_below(&self.sub, &c, bound)
            .map(|(_, r)| r))
    }

    fn reaches(&mut self, targets: &[Target]) -> Result<bool, HftsError> {
        let c = code_of_targets(targets)?;
        Ok(self.table.subset_reaches(&self.sub, &c))
    }
}

/// [`TableOracle`] on the oriented index.
struct OrientedOracle<'s> {
    hand: &'s TableHand,
    index: &'s ReachTable<u32, K_ORIENTED>,
    sub: std::sync::Arc<hfts::hand::Subset<K_ORIENTED>>,
}

impl MoveOracle<Vec<f32>> for OrientedOracle<'_> {
    fn within(&mut self, targets: &[Target]) -> Result<Option<Reach<Vec<f32>>>, HftsError> {
        let c = self.hand.oriented_code(targets)?;
        match self.index.query_subset(&self.sub, &c) {
            Some((i, r)) => self.hand.oriented_reach(self.index, i, r).map(Some),
            None => Ok(None),
        }
    }

    fn residual_below(&mut self, targets: &[Target], bound: f64) -> Result<Option<f64>, HftsError> {
        let c = self.hand.oriented_code(targets)?;
        Ok(self
            .index
            .query_subset_below(&self.sub, &c, bound)
            .map(|(_, r)| r))
    }

    fn reaches(&mut self, targets: &[Target]) -> Result<bool, HftsError> {
        let c = self.hand.oriented_code(targets)?;
        Ok(self.index.subset_reaches(&self.sub, &c))
    }
}

impl HandModel for TableHand {
    type Config = Vec<f32>;
    type Object = ObjectModel;

    fn fingertips(&self) -> usize {
        3
    }

    fn reachability(&self, targets: &[Target]) -> Result<Reach<Vec<f32>>, HftsError> {
        self.reachability_below(targets, f64::INFINITY)?
            .ok_or_else(|| HftsError::Hand("an unbounded lookup gave no answer".into()))
    }

    /// Worth it with the oriented index (12-D codes: 18–25 µs per lookup near planned grasps,
    /// much more for far ones); D Eq. 1's 6-D lookups (3–5 µs) cost about what bounding them
    /// would.
    fn bounded_lookups_pay(&self) -> bool {
        self.oriented.is_some()
    }

    fn reachability_below(
        &self,
        targets: &[Target],
        bound: f64,
    ) -> Result<Option<Reach<Vec<f32>>>, HftsError> {
        if let Some(o) = &self.oriented {
            return match o.query_below(&self.oriented_code(targets)?, bound) {
                Some((i, r)) => self.oriented_reach(o, i, r).map(Some),
                None => Ok(None),
            };
        }
        let c = code_of_targets(targets)?;
        match self.table.query_below(&c, bound) {
            Some((i, r)) => self.table.reach(i, r).map(Some).ok_or_else(|| {
                HftsError::Hand(format!(
                    "the table answered entry {i} of {}",
                    self.table.len()
                ))
            }),
            None => Ok(None),
        }
    }

    fn reachability_within(
        &self,
        targets: &[Target],
        bound: f64,
    ) -> Result<Option<Reach<Vec<f32>>>, HftsError> {
        if let Some(o) = &self.oriented {
            return match o.query_within(&self.oriented_code(targets)?, bound) {
                Some((i, r)) => self.oriented_reach(o, i, r).map(Some),
                None => Ok(None),
            };
        }
        let c = code_of_targets(targets)?;
        Ok(self
            .table
            .query_within(&c, bound)
            .and_then(|(i, r)| self.table.reach(i, r)))
    }

    fn prepare_moving_oracle(&self) {
        match &self.oriented {
            Some(o) => o.prepare_subsets(),
            None => self.table.prepare_subsets(),
        }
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
        if let Some(o) = &self.oriented {
            let c = self.oriented_code(targets)?;
            return Ok(Box::new(OrientedOracle {
                hand: self,
                index: o,
                sub: o.shared_subset(&c, &oriented_dims_of(moving), bound),
            }));
        }
        let c = code_of_targets(targets)?;
        let free = hfts::hand::code_dims_of(3, moving);
        Ok(Box::new(TableOracle {
            table: &self.table,
            sub: self.table.shared_subset(&c, &free, bound),
        }))
    }

    fn prepare_object(
        &self,
        cloud: &PointCloud,
        mesh: Option<&grasp_mesh::Mesh>,
    ) -> Result<ObjectModel, HftsError> {
        prepare_object_model(cloud, mesh)
    }

    fn realise(
        &self,
        targets: &[Target],
        start: &Reach<Vec<f32>>,
        object: &ObjectModel,
    ) -> Result<Realisation<Vec<f32>>, HftsError> {
        self.realise_with(targets, start, object, Execution::Realise)
    }
}

/// How a planned grasp is turned into a hand configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Execution {
    /// The whole-hand realisation: pads onto the planned contacts ([`Realiser::realise`]), then
    /// the strict acceptance test ([`Realiser::judge`]). What `grasp plan` and the matrix use.
    #[default]
    Realise,
    /// Paper C's execution (C §4.4): align, open the colliding fingers, close every grasp finger
    /// until it touches; judged at the contacts the closed hand makes ([`Realiser::close`]).
    Close,
}

/// A [`TableHand`] whose grasps are executed by closing the hand ([`Execution::Close`],
/// C §4.4) instead of realised onto the planned contacts; everything else is the table hand's.
pub struct Closing<'a>(pub &'a TableHand);

impl HandModel for Closing<'_> {
    type Config = Vec<f32>;
    type Object = ObjectModel;

    fn prepare_object(
        &self,
        cloud: &PointCloud,
        mesh: Option<&grasp_mesh::Mesh>,
    ) -> Result<ObjectModel, HftsError> {
        self.0.prepare_object(cloud, mesh)
    }

    fn fingertips(&self) -> usize {
        self.0.fingertips()
    }

    fn reachability(&self, targets: &[Target]) -> Result<Reach<Vec<f32>>, HftsError> {
        self.0.reachability(targets)
    }

    fn bounded_lookups_pay(&self) -> bool {
        self.0.bounded_lookups_pay()
    }

    fn reachability_below(
        &self,
        targets: &[Target],
        bound: f64,
    ) -> Result<Option<Reach<Vec<f32>>>, HftsError> {
        self.0.reachability_below(targets, bound)
    }

    fn reachability_within(
        &self,
        targets: &[Target],
        bound: f64,
    ) -> Result<Option<Reach<Vec<f32>>>, HftsError> {
        self.0.reachability_within(targets, bound)
    }

    fn moving_oracle<'s>(
        &'s self,
        targets: &[Target],
        moving: usize,
        bound: f64,
    ) -> Result<Box<dyn MoveOracle<Vec<f32>> + 's>, HftsError> {
        self.0.moving_oracle(targets, moving, bound)
    }

    fn prepare_moving_oracle(&self) {
        self.0.prepare_moving_oracle()
    }

    fn realise(
        &self,
        targets: &[Target],
        start: &Reach<Vec<f32>>,
        object: &ObjectModel,
    ) -> Result<Realisation<Vec<f32>>, HftsError> {
        self.0
            .realise_with(targets, start, object, Execution::Close)
    }
}

impl TableHand {
    /// [`HandModel::realise`] with the given execution: the table's configuration first, then
    /// the next-nearest stored ones ([`TableHand::with_alternatives`]), the first executable
    /// (or the nearest to it) kept.
    pub fn realise_with(
        &self,
        targets: &[Target],
        start: &Reach<Vec<f32>>,
        object: &ObjectModel,
        execution: Execution,
    ) -> Result<Realisation<Vec<f32>>, HftsError> {
        let key = RealiseMemo::key(targets, &start.config, object, execution);
        if let Some(r) = self.realised.lock().get(&key) {
            return Ok(r.clone());
        }
        let r = self.realise_uncached(targets, start, object, execution)?;
        let mut memo = self.realised.lock();
        if memo.len() >= REALISE_MEMO_ENTRIES {
            memo.clear();
        }
        memo.insert(key, r.clone());
        Ok(r)
    }

    /// [`TableHand::realise_with`] without the memo.
    fn realise_uncached(
        &self,
        targets: &[Target],
        start: &Reach<Vec<f32>>,
        object: &ObjectModel,
        execution: Execution,
    ) -> Result<Realisation<Vec<f32>>, HftsError> {
        // The table's configuration first, then the next-nearest stored codes: configurations
        // with nearly the same fingertip geometry can hold the palm and the other links quite
        // differently, and one of them may clear the object where the first does not. With
        // screening, more of them are ranked by where their optimisation would start (pads off
        // their contacts, links inside the object) and the best `alternatives - 1` follow the
        // table's answer, best first.
        let mut starts = vec![start.config.clone()];
        // One start is the table's answer alone: nothing to rank.
        let pool = if self.alternatives > 1 {
            self.alternatives.max(self.screen)
        } else {
            self.alternatives
        };
        if pool > 1 {
            for i in self.nearest_entries(targets, pool)? {
                let Some((_, cfg, _)) = self.table.entry(i) else {
                    continue;
                };
                if starts.len() < pool && !starts.contains(cfg) {
                    starts.push(cfg.clone());
                }
            }
        }
        if starts.len() > self.alternatives {
            // The table's answer stays first; the other alternatives are the best-ranked rest
            // (stable in the table's order among equal costs).
            let mut rest = starts.split_off(1);
            let qs: Vec<Vec<f64>> = rest
                .iter()
                .map(|cfg| cfg.iter().map(|&x| x as f64).collect())
                .collect();
            let best = self
                .realiser
                .best_starts(&self.hand, object, targets, &qs, self.alternatives - 1)
                .map_err(|e| HftsError::HandModel(Box::new(e)))?;
            // Distinct indices: each configuration is moved out once.
            starts.extend(best.into_iter().map(|k| std::mem::take(&mut rest[k])));
        }
        type Ranked = ((usize, f64), Realisation<Vec<f32>>);
        let mut best: Option<Ranked> = None;
        for cfg in &starts {
            let r = match execution {
                Execution::Realise => self.realise_from(targets, cfg, object)?,
                Execution::Close => {
                    self.realiser
                        .close_judged(&self.hand, &self.collision, object, targets, cfg)?
                }
            };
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

/// The object as every URDF hand model checks grasps against it: the exact mesh with
/// [`MESH_SAMPLES`] surface samples when known, the cloud's local surface otherwise.
pub fn prepare_object_model(
    cloud: &PointCloud,
    mesh: Option<&grasp_mesh::Mesh>,
) -> Result<ObjectModel, HftsError> {
    match mesh {
        Some(m) => ObjectModel::from_mesh(m, MESH_SAMPLES, 0),
        None => ObjectModel::from_cloud(cloud),
    }
    .map_err(|e| HftsError::HandModel(Box::new(e)))
}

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
        self.realised = RealiseMemo::default();
        self.alternatives = n.max(1);
        self
    }

    /// Sets how many stored configurations (the table's answer and the next-nearest codes')
    /// a realisation considers ([`DEFAULT_SCREENING`] unless set): the table's answer is
    /// optimised first, then the [`TableHand::with_alternatives`] − 1 others with the lowest
    /// [`Realiser::start_cost`], best first. 0 or anything up to the alternatives ranks
    /// nothing: the next-nearest are tried in code order. So one start (alternatives 1) is
    /// always the table's answer, and screening never drops it. Ranking costs one objective
    /// evaluation per idle-finger posture and configuration, 0.1–0.2 ms per configuration on
    /// the Allegro bench (`cargo bench -p hand-kin --bench table -- realisation`).
    pub fn with_screening(mut self, n: usize) -> Self {
        self.realised = RealiseMemo::default();
        self.screen = n;
        self
    }

    /// The realisation and acceptance of this hand.
    pub fn realiser(&self) -> &Realiser {
        &self.realiser
    }

    /// The toolkit's realisation ([`RealiseParams::extended`]: the polish stage on), as
    /// `grasp plan` and the success matrix use it; the default is papers C and E's.
    ///
    /// [`RealiseParams::extended`]: crate::realise::RealiseParams::extended
    pub fn with_polish(mut self) -> Self {
        self.realised = RealiseMemo::default();
        let p = self.realiser.params().extended();
        self.realiser
            .set_polish(p.polish_within, p.polish_normal_weight)
            .expect("the extended polish parameters are valid");
        self
    }

    /// Sets the acceptance parameters (e.g. the planner's µ).
    pub fn with_accept_params(mut self, accept: AcceptParams) -> Result<Self, HandError> {
        self.realised = RealiseMemo::default();
        self.realiser.set_accept_params(accept)?;
        Ok(self)
    }

    /// The acceptance test ([`Realiser::judge`]) of a realisation against `object` — e.g. a
    /// grasp planned on a partial scan, judged on the true mesh. Pad errors are measured from
    /// `targets` (the realisation's own are relative to its contacts, which may have been
    /// re-targeted on another model of the object).
    pub fn judge_on(
        &self,
        targets: &[Target],
        realisation: &Realisation<Vec<f32>>,
        object: &ObjectModel,
    ) -> crate::realise::Verdict {
        let r = crate::realise::Realised {
            q: realisation.config.iter().map(|&x| x as f64).collect(),
            pose: realisation.pose,
            position_errors: realisation
                .fingertips
                .iter()
                .zip(targets)
                .map(|(p, t)| (p - t.position).norm())
                .collect(),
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
        self.realiser
            .realise_judged(&self.hand, &self.collision, object, targets, start)
    }
}
