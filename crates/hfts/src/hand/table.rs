//! A generic reachability table: codes in a best-bin-first k-d tree, E's prioritised lookup.

use super::*;
use crate::HftsError;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use std::fmt::Debug;
use std::num::NonZero;
use std::sync::OnceLock;

/// A reachability table: stored configurations with their contact codes (dimension `K =
/// m(m−1)`) in a k-d tree, queried for the nearest code; among codes within `tie` of the
/// nearest, the most adaptable wins (E's prioritised lookup).
#[derive(Debug, Clone)]
pub struct ReachTable<C, const K: usize> {
    /// A kiddo tree of the f32 codes for the bounded lookups of [`ReachTable::query_within`],
    /// built on first use (planning alone never needs it).
    tree: OnceLock<ImmutableKdTree<f32, K>>,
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
    /// Per coordinate: the values sorted ascending and the entries in that order, for
    /// [`ReachTable::subset`] (the gaiting search); built on first use.
    sorted: OnceLock<Vec<(Vec<f64>, Vec<u32>)>>,
    /// What earlier queries proved about codes asked again ([`Memo`]).
    memo: Memo<K>,
    /// The subsets recent gaiting searches made ([`ReachTable::shared_subset`]).
    subsets: Subsets<K>,
}

/// Subsets [`ReachTable::shared_subset`] keeps.
const SHARED_SUBSETS: usize = 32;

/// The key of a shared subset: the start's code, the free coordinates and the bound, by bits.
type SubsetKey<const K: usize> = ([u64; K], Vec<usize>, u64);

/// The subsets of recent gaiting searches, newest last: searches from one start (the same
/// contacts, fingertip and bound — every target E-fig17 draws for a grasp, the replans of a
/// controller whose contacts stay on their units) share one selection and one tree. A subset
/// answers every query exactly whatever it was asked before (its scans and its tree find the
/// same entry), so sharing it changes no answer.
#[derive(Default)]
struct Subsets<const K: usize>(std::sync::Mutex<Vec<(SubsetKey<K>, std::sync::Arc<Subset<K>>)>>);

impl<const K: usize> Clone for Subsets<K> {
    /// None kept: a clone's subsets are its own.
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl<const K: usize> Debug for Subsets<K> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.0.lock().map_or(0, |v| v.len());
        write!(f, "Subsets({n})")
    }
}

/// Entries the lookup memo holds before it starts afresh (for the oriented code, by its key's
/// 96 bytes and its value's 32, about 17 MB).
const MEMO_ENTRIES: usize = 1 << 17;

/// What a query proved about one code's nearest stored code (f32 squared distances, as the
/// search measures them).
#[derive(Debug, Clone, Copy)]
enum Known {
    /// The nearest code lies at `d2`; `answer` is the answer of every query of this code whose
    /// bound holds it (the full query's included: the same best code and the same near-ties).
    Exact { answer: (usize, f64), d2: f32 },
    /// Every stored code lies farther than `floor`; `full`, when the full query ran, its answer
    /// (the best code met before the cap stopped the search).
    Beyond {
        floor: f32,
        full: Option<(usize, f64)>,
    },
}

/// The lookup memo: the planner asks the same codes again and again (the same fingertip
/// tuples, within a round, across rounds and across attempts on one object: 21–30 % of the
/// lookups of 24 Allegro attempts on the mug, the bleach bottle and the bunny, counted with
/// `plan_time`), and a query is a pure function of the code, its
/// bound and the table. So an answer found once is reused, and a proof that nothing lies
/// within one bound answers every smaller bound. Only with an exact search (no leaf budget),
/// where that reasoning holds; shared by the threads that query the table (a mutex held for a
/// hash lookup, not for a search), so what a thread is answered does not depend on what the
/// others asked. It starts afresh once it holds [`MEMO_ENTRIES`] codes.
#[derive(Default)]
struct Memo<const K: usize>(std::sync::Mutex<std::collections::HashMap<[u64; K], Known>>);

impl<const K: usize> Clone for Memo<K> {
    /// An empty memo: a clone may get another cap or leaf budget.
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl<const K: usize> Debug for Memo<K> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Memo({} codes)", self.lock().len())
    }
}

impl<const K: usize> Memo<K> {
    fn lock(&self) -> std::sync::MutexGuard<'_, std::collections::HashMap<[u64; K], Known>> {
        // The map holds only proved facts, so a panic elsewhere cannot leave it wrong.
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn get(&self, key: &[u64; K]) -> Option<Known> {
        self.lock().get(key).copied()
    }

    /// Records what one query proved, merged with what was known.
    fn learn(&self, key: [u64; K], fact: Known) {
        let mut m = self.lock();
        if m.len() >= MEMO_ENTRIES && !m.contains_key(&key) {
            m.clear();
        }
        let merged = match (m.get(&key).copied(), fact) {
            (_, e @ Known::Exact { .. }) | (Some(e @ Known::Exact { .. }), _) => e,
            (Some(Known::Beyond { floor: a, full: fa }), Known::Beyond { floor: b, full: fb }) => {
                Known::Beyond {
                    floor: a.max(b),
                    full: fb.or(fa),
                }
            }
            (None, f) => f,
        };
        m.insert(key, merged);
    }
}

/// What the search of one query proved, for the memo.
enum Proved {
    /// The nearest code's f32 squared distance.
    Nearest(f32),
    /// Every code is farther than this (f32 squared distance).
    Beyond(f32),
    /// Nothing (a code with a NaN coordinate).
    Nothing,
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
        let bbf = crate::bbf::BbfTree::new(&codes32)?;
        Ok(Self {
            tree: OnceLock::new(),
            bbf,
            codes,
            configs,
            adaptability,
            tie,
            cap: f64::INFINITY,
            leaves: usize::MAX,
            uniform_adaptability,
            sorted: OnceLock::new(),
            memo: Memo::default(),
            subsets: Subsets::default(),
        })
    }

    /// Sets the exactness cap of residuals (NaN or ≤ 0 means none).
    pub fn with_cap(mut self, cap: f64) -> Self {
        self.cap = if cap > 0.0 { cap } else { f64::INFINITY };
        self.memo = Memo::default();
        self
    }

    /// Sets the leaf budget of [`ReachTable::query`] (0 or `usize::MAX`: exact search).
    pub fn with_leaf_budget(mut self, leaves: usize) -> Self {
        self.leaves = if leaves == 0 { usize::MAX } else { leaves };
        self.memo = Memo::default();
        self
    }

    /// Codes the lookup memo holds: the distinct codes queried since the table was built (or
    /// its cap or leaf budget set), up to the memo's size, when it starts afresh; 0 with a leaf
    /// budget (answers then depend on the visiting order, so nothing is remembered).
    pub fn memo_codes(&self) -> usize {
        self.memo.lock().len()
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
    /// Near-ties are taken among the codes the search met. A code with a NaN coordinate has no
    /// nearest code: an error (an infinite one is answered, at an infinite residual).
    pub fn query(&self, code: &[f64; K]) -> Result<(usize, f64), HftsError> {
        self.query_capped(code, self.cap).ok_or_else(|| {
            HftsError::param(
                "code",
                format!("{code:?}"),
                "a reachability query needs a code without NaN",
            )
        })
    }

    /// [`ReachTable::query`]'s answer if the nearest code may lie within `bound`, `None` when
    /// the search proves that every stored code is farther than `bound` from `code` (then the
    /// query's residual exceeds `bound` too). An answer is the query's exactly; far codes cost
    /// a fraction of a full query: with no leaf budget the search skips every subtree whose
    /// bounding box lies beyond `bound` ([`crate::bbf::BbfTree::search_within`]), and answers
    /// `None` exactly when no code lies within `bound` (in f32, with the query's rounding
    /// slack; before 2026-12-24 a search that ran out of cells within the bound could answer
    /// its best code beyond it instead — the quick report's values did not change). What the
    /// planner asks when a proposal can only win with a small residual. A code with a NaN
    /// coordinate gives `None` too ([`ReachTable::query`] says why).
    pub fn query_below(&self, code: &[f64; K], bound: f64) -> Option<(usize, f64)> {
        if bound < 0.0 {
            return None;
        }
        // A NaN bound proves nothing: the full answer.
        if bound.is_nan() || bound >= self.cap {
            return self.query_capped(code, self.cap);
        }
        self.query_capped(code, bound)
    }

    /// The query with the search's cap at `cap` (≤ the table's): `None` when the search stopped
    /// at the cap with nothing within it and `cap` is below the table's own. Answered from the
    /// [`Memo`] when an earlier query of the same code proved the answer.
    fn query_capped(&self, code: &[f64; K], cap: f64) -> Option<(usize, f64)> {
        let memo = self.leaves == usize::MAX && !code.iter().any(|x| x.is_nan());
        if !memo {
            return self.search_capped(code, cap).0;
        }
        // Below the table's cap the search is bounded at `cap32` (`search_capped`).
        let full = cap >= self.cap;
        let cap32 = cap as f32 * (1.0 + 1e-4);
        let key = code.map(f64::to_bits);
        match self.memo.get(&key) {
            Some(Known::Exact { answer, d2 }) => {
                // The bounded search answers exactly when its bound holds the nearest code.
                return (full || d2 <= cap32 * cap32).then_some(answer);
            }
            Some(Known::Beyond { full: Some(a), .. }) if full => return Some(a),
            Some(Known::Beyond { floor, .. }) if !full && cap32 * cap32 <= floor => return None,
            _ => {}
        }
        let (answer, proved) = self.search_capped(code, cap);
        let fact = match (proved, answer) {
            (Proved::Nearest(d2), Some(answer)) => Known::Exact { answer, d2 },
            (Proved::Beyond(floor), full_answer) => Known::Beyond {
                floor,
                full: if full { full_answer } else { None },
            },
            _ => return answer,
        };
        self.memo.learn(key, fact);
        answer
    }

    /// [`Self::query_capped`] without the memo, and what its search proved about the nearest
    /// code.
    fn search_capped(&self, code: &[f64; K], cap: f64) -> (Option<(usize, f64)>, Proved) {
        let q = code.map(|x| x as f32);
        let use_tie = self.tie > 0.0 && !self.uniform_adaptability;
        // Slack for f32 rounding so no f64 tie is missed.
        let tie = if use_tie {
            self.tie as f32 * (1.0 + 1e-4) + 1e-6
        } else {
            1e-6
        };
        let cap32 = if cap.is_finite() {
            cap as f32 * (1.0 + 1e-4)
        } else {
            f32::INFINITY
        };
        let mut ties = Vec::with_capacity(8);
        let (found, proved) = if cap < self.cap && self.leaves == usize::MAX {
            // Only codes within the cap matter: the search skips every subtree beyond it and
            // answers `None` exactly when no code lies within it.
            match self.bbf.search_within(&q, tie, cap32, Some(&mut ties)) {
                Some(f) => (f, Proved::Nearest(f.dist2)),
                None if q.iter().any(|x| x.is_nan()) => return (None, Proved::Nothing),
                None => return (None, Proved::Beyond(cap32 * cap32)),
            }
        } else {
            // `None`: a code with no distance to compare (a NaN).
            let Some(found) = self
                .bbf
                .search(&q, self.leaves, tie, cap32, Some(&mut ties))
            else {
                return (None, Proved::Nothing);
            };
            // Stopped at the cap (not by the leaf budget, which proves nothing): nothing
            // unvisited within it and the best met beyond it, so the nearest code is farther
            // than `cap`.
            let at_cap = !found.exact && found.leaves < self.leaves;
            if cap < self.cap && at_cap {
                return (None, Proved::Beyond(cap32 * cap32));
            }
            let proved = if found.exact {
                Proved::Nearest(found.dist2)
            } else if at_cap {
                Proved::Beyond(cap32 * cap32)
            } else {
                Proved::Nothing
            };
            (found, proved)
        };
        // The nearest in f64 among the f32 candidates, then E's tie rule.
        let mut nearest = (found.item, self.distance(found.item, code));
        for &(_, i) in &ties {
            let d = self.distance(i as usize, code);
            if d < nearest.1 || (d == nearest.1 && (i as usize) < nearest.0) {
                nearest = (i as usize, d);
            }
        }
        if !use_tie {
            return (Some(nearest), proved);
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
        (Some(pick), proved)
    }

    /// The `k` entries with the nearest codes to `code`, nearest first: `(index, residual)`,
    /// ties by index. Exact in f64: the best-bin-first tree's `k` nearest in f32 and every
    /// code within f32 rounding of the `k`-th ([`crate::bbf::BbfTree::nearest_n`]), re-ranked
    /// by their f64 residuals (before 2026-12-24 kiddo's f32 `k` nearest, re-sorted). Empty for
    /// a code with a NaN coordinate. What a realisation asks for its alternative starts.
    pub fn nearest_k(&self, code: &[f64; K], k: usize) -> Vec<(usize, f64)> {
        let k = k.min(self.codes.len());
        let q = code.map(|x| x as f32);
        // The same relative and absolute slack as the lookup's f32 rounding.
        let mut v: Vec<(usize, f64)> = self
            .bbf
            .nearest_n(&q, k, 1e-4, 1e-6)
            .into_iter()
            .map(|(_, i)| (i as usize, self.distance(i as usize, code)))
            .collect();
        v.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        v.truncate(k);
        v
    }

    /// The kiddo tree of the f32 codes, built on first use.
    fn kd(&self) -> &ImmutableKdTree<f32, K> {
        self.tree.get_or_init(|| {
            let codes32: Vec<[f32; K]> = self.codes.iter().map(|c| c.map(|x| x as f32)).collect();
            ImmutableKdTree::new_from_slice(&codes32)
        })
    }

    /// Per coordinate, the entries by value (ties in entry order), built on first use, on the
    /// calling thread alone: a rayon worker that waited inside the cell's initialisation for
    /// its parallel parts could steal a job asking the same cell — a re-entrant initialisation,
    /// which deadlocks — and any job it ran meanwhile (a whole simulated trial) counted in the
    /// first gaiting search's time.
    fn by_coordinate(&self) -> &[(Vec<f64>, Vec<u32>)] {
        let codes = &self.codes;
        self.sorted.get_or_init(|| {
            (0..K)
                .map(|k| {
                    let mut pairs: Vec<(f64, u32)> = codes
                        .iter()
                        .enumerate()
                        .map(|(i, c)| (c[k], i as u32))
                        .collect();
                    pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                    pairs.into_iter().unzip()
                })
                .collect()
        })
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
            for c in self.kd().within_unsorted::<SquaredEuclidean>(&q, r * r) {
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
        let nn = self.kd().nearest_n_within::<SquaredEuclidean>(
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

    /// Builds the per-coordinate orders [`ReachTable::subset`]'s selection reads (otherwise
    /// built on a subset's first query).
    pub fn prepare_subsets(&self) {
        self.by_coordinate();
    }

    /// The entries whose coordinates outside `free` are all within `bound` of `code`'s: the
    /// only candidates for `query_within(c, bound)` of any code `c` that agrees with `code`
    /// outside `free`. Selected on its first query ([`ReachTable::query_subset`],
    /// [`ReachTable::subset_reaches`]), which must be this table's.
    pub fn subset(&self, code: &[f64; K], free: &[usize], bound: f64) -> Subset<K> {
        Subset::new(code, &free_sorted::<K>(free), bound)
    }

    /// [`ReachTable::subset`], shared with the searches that asked for the same one lately (the
    /// last 32 kept): one selection and one tree for every search from one start. The table
    /// holds the kept subsets' selected entries until they are pushed out (a subset with a bound
    /// wide enough to select most of the table holds a copy of most of its codes); a clone of the
    /// table starts with none.
    pub fn shared_subset(
        &self,
        code: &[f64; K],
        free: &[usize],
        bound: f64,
    ) -> std::sync::Arc<Subset<K>> {
        let free = free_sorted::<K>(free);
        let key = (code.map(f64::to_bits), free, bound.to_bits());
        // The list holds only finished subsets, so a panic elsewhere cannot leave it wrong.
        let mut kept = self.subsets.0.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(i) = kept.iter().position(|(k, _)| *k == key) {
            let hit = kept.remove(i);
            let sub = hit.1.clone();
            kept.push(hit);
            return sub;
        }
        let sub = std::sync::Arc::new(Subset::new(code, &key.1, bound));
        if kept.len() >= SHARED_SUBSETS {
            kept.remove(0);
        }
        kept.push((key, sub.clone()));
        sub
    }

    /// The entries of `sub` (selected on its first query).
    fn select(&self, sub: &Subset<K>) -> Vec<(u32, [f64; K])> {
        let (code, free, bound) = sub.spec();
        // A negative or NaN bound holds nothing (and would give an inverted range below).
        if sub.bound2().is_nan() {
            return Vec::new();
        }
        let fixed: Vec<usize> = (0..K).filter(|k| !free.contains(k)).collect();
        let b2 = bound * bound;
        // Scan only the entries whose most selective fixed coordinate is within the bound
        // (a range of that coordinate's sorted order).
        let range = |k: usize| {
            let (vals, order) = &self.by_coordinate()[k];
            let lo = vals.partition_point(|v| *v < code[k] - bound);
            let hi = vals.partition_point(|v| *v <= code[k] + bound);
            (lo, hi, order)
        };
        let (lo, hi, order) = fixed
            .iter()
            .map(|&k| range(k))
            .min_by_key(|(lo, hi, _)| hi - lo)
            .unwrap_or((0, self.codes.len(), &self.by_coordinate()[0].1));
        let mut chosen = Vec::new();
        for &i in &order[lo..hi] {
            let c = &self.codes[i as usize];
            let f: f64 = fixed
                .iter()
                .map(|&k| (c[k] - code[k]) * (c[k] - code[k]))
                .sum();
            if f <= b2 {
                chosen.push((i, *c));
            }
        }
        chosen
    }

    /// [`ReachTable::query_within`] restricted to a [`Subset`] (its own small k-d tree over the
    /// free coordinates, f64). Exact for any code; fastest for codes that agree with the
    /// subset's code outside its free coordinates (what a one-fingertip move asks).
    pub fn query_subset(&self, sub: &Subset<K>, code: &[f64; K]) -> Option<(usize, f64)> {
        self.query_subset_below(sub, code, f64::INFINITY)
    }

    /// [`ReachTable::query_subset`]'s answer, or `None` when it has none or its nearest
    /// stored code is farther than `bound` (which then stops the search early). An answer is
    /// exactly `query_subset`'s: the most adaptable near-tie is chosen within the subset's own
    /// bound, so its residual can exceed `bound` by up to the tie tolerance.
    pub fn query_subset_below(
        &self,
        sub: &Subset<K>,
        code: &[f64; K],
        bound: f64,
    ) -> Option<(usize, f64)> {
        // A relative slack of 1e-9: the squared distances are summed in another order than
        // the caller's distance may be, so a code at exactly `bound` is still answered.
        let r2 = if bound < sub.bound {
            if bound >= 0.0 {
                (bound * (1.0 + 1e-9)).powi(2).min(sub.bound2())
            } else {
                f64::NAN
            }
        } else {
            sub.bound2()
        };
        let (i, d2) = sub.nearest_within(code, r2, || self.select(sub))?;
        let nearest = d2.sqrt();
        let mut pick = (i, nearest);
        if self.tie > 0.0 && !self.uniform_adaptability {
            let lim = (nearest + self.tie).min(sub.bound);
            sub.all_within(
                code,
                lim * lim,
                |i, d2| {
                    if (self.adaptability[i], std::cmp::Reverse(i))
                        > (self.adaptability[pick.0], std::cmp::Reverse(pick.0))
                    {
                        pick = (i, d2.sqrt());
                    }
                },
                || self.select(sub),
            );
        }
        Some(pick)
    }

    /// Whether [`ReachTable::query_subset`] would answer `code` (some entry of the subset
    /// within its bound), without finding the nearest: stops at the first.
    pub fn subset_reaches(&self, sub: &Subset<K>, code: &[f64; K]) -> bool {
        sub.any_within(code, sub.bound2(), || self.select(sub))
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

/// `free` sorted, without repeats or coordinates past `K`.
fn free_sorted<const K: usize>(free: &[usize]) -> Vec<usize> {
    let mut f: Vec<usize> = free.iter().copied().filter(|&k| k < K).collect();
    f.sort_unstable();
    f.dedup();
    f
}
