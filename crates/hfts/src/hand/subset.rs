//! The part of a reachability table a one-fingertip move can reach (the gaiting search's
//! oracle): the entries whose fixed coordinates (those of the fingertips that stay) are within
//! the bound of the start's, in a k-d tree over the *free* coordinates only.
//!
//! Every query of a gaiting search agrees with the start outside the free coordinates, so the
//! fixed part of an entry's squared distance is the same for every query: it is computed once
//! (the entry's offset) and a cell's lower bound is its least offset plus the free coordinates'
//! box distance. A tree over all `K` coordinates (kiddo's, before 2026-12-24) splits on the
//! fixed ones too, whose spread is only the bound, and cannot use the offsets. Distances of
//! candidate entries are summed over all coordinates in coordinate order, as kiddo's
//! `SquaredEuclidean` does; the bounds only prune (with a relative slack far above rounding),
//! so the answers are the exact nearest in f64. A query that disagrees with the start on a
//! fixed coordinate is still answered exactly, with the offsets left out of the bounds.
//!
//! Nothing is selected before the first query (many searches ask none: every neighbour of the
//! moving fingertip's unit is taken by another fingertip), and the tree is built on the
//! [`LAZY`]-th: a search that asks a few codes (the paper's scope of Alg. 8 explores a handful of
//! nodes) is answered by scans of the entries, cheaper than building a tree it would hardly use.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicUsize, Ordering};

const LEAF: usize = 8;
/// Queries answered by scanning before the tree is built.
pub(super) const LAZY: usize = 16;
/// Relative slack on a pruning bound (a bound summed in another order may exceed a distance it
/// bounds by a few ulps).
const SLACK: f64 = 1e-12;

/// An entry: table index, code, and the fixed coordinates' squared distance to the start's.
#[derive(Debug, Clone, Copy)]
struct Item<const K: usize> {
    idx: u32,
    code: [f64; K],
    offset: f64,
}

#[derive(Debug, Clone, Copy)]
enum Node {
    Split { left: u32, right: u32 },
    Leaf { start: u32, end: u32 },
}

/// The k-d tree over the free coordinates: nodes in pre-order, the items in leaf order.
#[derive(Debug, Clone)]
struct Tree<const K: usize> {
    nodes: Vec<Node>,
    /// Per node, `free.len()` pairs (lo, hi) of its entries' free coordinates.
    boxes: Vec<(f64, f64)>,
    /// Per node, the least offset of its entries.
    min_offset: Vec<f64>,
    items: Vec<Item<K>>,
}

/// A pre-selected part of a [`super::ReachTable`] (see [`super::ReachTable::subset`]).
#[derive(Debug)]
pub struct Subset<const K: usize> {
    /// The start's code (its fixed coordinates define the offsets).
    code: [f64; K],
    free: Vec<usize>,
    fixed: Vec<usize>,
    /// The entries in selection order (what the scans read), selected on the first query.
    items: OnceLock<Vec<Item<K>>>,
    tree: OnceLock<Tree<K>>,
    queries: AtomicUsize,
    pub(super) bound: f64,
}

/// Squared distance summed over every coordinate in order (kiddo's `SquaredEuclidean`).
#[inline]
fn dist2<const K: usize>(a: &[f64; K], b: &[f64; K]) -> f64 {
    let mut d = 0.0;
    for k in 0..K {
        let t = a[k] - b[k];
        d += t * t;
    }
    d
}

/// Where a query finds the entries: a scan of them all or the tree.
enum Source<'a, const K: usize> {
    Scan(&'a [Item<K>]),
    Tree(&'a Tree<K>, bool),
}

impl<const K: usize> Subset<K> {
    /// The subset of a table around `code`: the entries whose fixed coordinates (those not in
    /// `free`: sorted, distinct, < K) are within `bound` of `code`'s, selected by the caller on
    /// the first query (the `select` argument of the queries).
    pub(super) fn new(code: &[f64; K], free: &[usize], bound: f64) -> Self {
        Self {
            code: *code,
            free: free.to_vec(),
            fixed: (0..K).filter(|k| !free.contains(k)).collect(),
            items: OnceLock::new(),
            tree: OnceLock::new(),
            queries: AtomicUsize::new(0),
            bound,
        }
    }

    /// The start's code, the free coordinates and the bound the subset was made with.
    pub(super) fn spec(&self) -> (&[f64; K], &[usize], f64) {
        (&self.code, &self.free, self.bound)
    }

    /// The squared bound the queries use; NaN (nothing within) for a negative or NaN bound.
    pub(super) fn bound2(&self) -> f64 {
        if self.bound >= 0.0 {
            self.bound * self.bound
        } else {
            f64::NAN
        }
    }

    /// Entries selected: `None` before the first query.
    pub fn selected(&self) -> Option<usize> {
        self.items.get().map(Vec::len)
    }

    /// The entries, selected by `select` (table index, code) on the first call.
    fn items(&self, select: impl FnOnce() -> Vec<(u32, [f64; K])>) -> &[Item<K>] {
        self.items.get_or_init(|| {
            select()
                .into_iter()
                .map(|(idx, c)| Item {
                    idx,
                    code: c,
                    offset: self
                        .fixed
                        .iter()
                        .map(|&k| (c[k] - self.code[k]).powi(2))
                        .sum(),
                })
                .collect()
        })
    }

    /// The entries to search for `q`: scanned for the first [`LAZY`] queries, then the tree.
    fn source(&self, q: &[f64; K], select: impl FnOnce() -> Vec<(u32, [f64; K])>) -> Source<'_, K> {
        let items = self.items(select);
        if self.tree.get().is_none() && self.queries.fetch_add(1, Ordering::Relaxed) < LAZY {
            return Source::Scan(items);
        }
        if items.is_empty() {
            return Source::Scan(items);
        }
        let tree = self.tree.get_or_init(|| Tree::new(items, &self.free));
        Source::Tree(tree, self.fixed.iter().all(|&k| q[k] == self.code[k]))
    }

    /// The nearest entry within squared distance `r2` (inclusive): (table index, squared
    /// distance); the least table index among equal distances, so the answer does not depend
    /// on whether the entries were scanned or the tree searched.
    pub(super) fn nearest_within(
        &self,
        q: &[f64; K],
        r2: f64,
        select: impl FnOnce() -> Vec<(u32, [f64; K])>,
    ) -> Option<(usize, f64)> {
        if r2.is_nan() {
            return None;
        }
        let mut best: Option<(u32, f64)> = None;
        match self.source(q, select) {
            Source::Scan(items) => nearest_in(items, q, r2, &mut best),
            Source::Tree(t, off) => {
                let mut stack: Vec<(u32, f64)> = Vec::with_capacity(64);
                stack.push((0, t.lower_bound(0, q, &self.free, off)));
                while let Some((n, lb)) = stack.pop() {
                    if lb > best.map_or(r2, |b| b.1) * (1.0 + SLACK) {
                        continue;
                    }
                    match t.nodes[n as usize] {
                        Node::Leaf { start, end } => {
                            nearest_in(&t.items[start as usize..end as usize], q, r2, &mut best)
                        }
                        Node::Split { left, right } => {
                            let a = t.lower_bound(left as usize, q, &self.free, off);
                            let b = t.lower_bound(right as usize, q, &self.free, off);
                            // The nearer child is popped first.
                            if a <= b {
                                stack.push((right, b));
                                stack.push((left, a));
                            } else {
                                stack.push((left, a));
                                stack.push((right, b));
                            }
                        }
                    }
                }
            }
        }
        best.map(|(i, d)| (i as usize, d))
    }

    /// Whether some entry is within squared distance `r2` (inclusive); stops at the first.
    pub(super) fn any_within(
        &self,
        q: &[f64; K],
        r2: f64,
        select: impl FnOnce() -> Vec<(u32, [f64; K])>,
    ) -> bool {
        if r2.is_nan() {
            return false;
        }
        let hit = |items: &[Item<K>]| items.iter().any(|it| dist2(&it.code, q) <= r2);
        match self.source(q, select) {
            Source::Scan(items) => hit(items),
            Source::Tree(t, off) => {
                let mut stack: Vec<u32> = Vec::with_capacity(64);
                stack.push(0);
                while let Some(n) = stack.pop() {
                    if t.lower_bound(n as usize, q, &self.free, off) > r2 * (1.0 + SLACK) {
                        continue;
                    }
                    match t.nodes[n as usize] {
                        Node::Leaf { start, end } => {
                            if hit(&t.items[start as usize..end as usize]) {
                                return true;
                            }
                        }
                        Node::Split { left, right } => {
                            stack.push(right);
                            stack.push(left);
                        }
                    }
                }
                false
            }
        }
    }

    /// Calls `visit(table index, squared distance)` for every entry within squared distance
    /// `r2` (inclusive), in no particular order.
    pub(super) fn all_within(
        &self,
        q: &[f64; K],
        r2: f64,
        mut visit: impl FnMut(usize, f64),
        select: impl FnOnce() -> Vec<(u32, [f64; K])>,
    ) {
        if r2.is_nan() {
            return;
        }
        let mut take = |items: &[Item<K>]| {
            for it in items {
                let d = dist2(&it.code, q);
                if d <= r2 {
                    visit(it.idx as usize, d);
                }
            }
        };
        match self.source(q, select) {
            Source::Scan(items) => take(items),
            Source::Tree(t, off) => {
                let mut stack: Vec<u32> = vec![0];
                while let Some(n) = stack.pop() {
                    if t.lower_bound(n as usize, q, &self.free, off) > r2 * (1.0 + SLACK) {
                        continue;
                    }
                    match t.nodes[n as usize] {
                        Node::Leaf { start, end } => take(&t.items[start as usize..end as usize]),
                        Node::Split { left, right } => {
                            stack.push(right);
                            stack.push(left);
                        }
                    }
                }
            }
        }
    }
}

/// The nearest of `items` within `r2` (inclusive) into `best` when nearer than it.
#[inline]
fn nearest_in<const K: usize>(
    items: &[Item<K>],
    q: &[f64; K],
    r2: f64,
    best: &mut Option<(u32, f64)>,
) {
    for it in items {
        let d = dist2(&it.code, q);
        if d <= r2 && best.is_none_or(|b| d < b.1 || (d == b.1 && it.idx < b.0)) {
            *best = Some((it.idx, d));
        }
    }
}

impl<const K: usize> Tree<K> {
    fn new(items: &[Item<K>], free: &[usize]) -> Self {
        let mut t = Self {
            nodes: Vec::new(),
            boxes: Vec::new(),
            min_offset: Vec::new(),
            items: items.to_vec(),
        };
        let mut items = std::mem::take(&mut t.items);
        let n = items.len();
        if n > 0 {
            t.build(&mut items, 0, n, free);
        }
        t.items = items;
        t
    }

    /// Builds the node over `items[lo..hi]` (pre-order), returning its index.
    fn build(&mut self, items: &mut [Item<K>], lo: usize, hi: usize, free: &[usize]) -> u32 {
        let me = self.nodes.len();
        let f = free.len();
        let b0 = self.boxes.len();
        self.boxes
            .extend(std::iter::repeat_n((f64::INFINITY, f64::NEG_INFINITY), f));
        let mut mo = f64::INFINITY;
        for it in &items[lo..hi] {
            for (b, &k) in self.boxes[b0..].iter_mut().zip(free) {
                b.0 = b.0.min(it.code[k]);
                b.1 = b.1.max(it.code[k]);
            }
            mo = mo.min(it.offset);
        }
        self.nodes.push(Node::Leaf {
            start: lo as u32,
            end: hi as u32,
        });
        self.min_offset.push(mo);
        if hi - lo <= LEAF || f == 0 {
            return me as u32;
        }
        // Split the widest free coordinate at the median (ties by table index: deterministic).
        let mut j = 0;
        for (i, b) in self.boxes[b0..].iter().enumerate() {
            let w = self.boxes[b0 + j];
            if b.1 - b.0 > w.1 - w.0 {
                j = i;
            }
        }
        let k = free[j];
        let mid = (lo + hi) / 2;
        items[lo..hi].select_nth_unstable_by(mid - lo, |a, b| {
            a.code[k].total_cmp(&b.code[k]).then(a.idx.cmp(&b.idx))
        });
        let left = self.build(items, lo, mid, free);
        let right = self.build(items, mid, hi, free);
        self.nodes[me] = Node::Split { left, right };
        me as u32
    }

    /// A lower bound on the squared distance from `q` to node `n`'s entries (with their least
    /// offset when `q` agrees with the start on the fixed coordinates).
    #[inline]
    fn lower_bound(&self, n: usize, q: &[f64; K], free: &[usize], use_offsets: bool) -> f64 {
        let f = free.len();
        let mut d = if use_offsets { self.min_offset[n] } else { 0.0 };
        for (&(lo, hi), &k) in self.boxes[n * f..(n + 1) * f].iter().zip(free) {
            let x = q[k];
            let t = if x < lo {
                lo - x
            } else if x > hi {
                x - hi
            } else {
                0.0
            };
            d += t * t;
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng, rngs::StdRng};

    fn brute(entries: &[(u32, [f64; 6])], q: &[f64; 6], r2: f64) -> Vec<(usize, f64)> {
        entries
            .iter()
            .map(|(i, c)| (*i as usize, dist2(c, q)))
            .filter(|e| e.1 <= r2)
            .collect()
    }

    #[test]
    fn the_subset_tree_answers_as_a_scan_does() {
        let mut rng = StdRng::seed_from_u64(7);
        for trial in 0..20 {
            let n = [0, 1, 5, 9, 40, 300, 2000][trial % 7];
            let code: [f64; 6] = std::array::from_fn(|_| rng.random::<f64>());
            let free = crate::hand::code_dims_of(3, trial % 3);
            let entries: Vec<(u32, [f64; 6])> = (0..n)
                .map(|i| {
                    let mut c: [f64; 6] = std::array::from_fn(|_| rng.random::<f64>());
                    for k in (0..6).filter(|k| !free.contains(k)) {
                        c[k] = code[k] + rng.random_range(-0.1..0.1);
                    }
                    // Some repeated coordinates, as a coarse table has.
                    if i % 7 == 3 {
                        c[free[0]] = 0.5;
                    }
                    (i as u32 * 3 + 1, c)
                })
                .collect();
            let sub = Subset::new(&code, &free, 0.3);
            assert_eq!(sub.selected(), None);
            let select = || entries.clone();
            // Any query may come first: the entries are selected by whichever does.
            let fresh = Subset::new(&code, &free, 0.3);
            let mut all = Vec::new();
            fresh.all_within(&code, 0.05, |i, d| all.push((i, d)), select);
            all.sort_by_key(|e| e.0);
            assert_eq!(all, brute(&entries, &code, 0.05));
            assert_eq!(fresh.selected(), Some(n));
            // Past LAZY queries the tree answers: both ways are checked.
            for t in 0..200 {
                let mut q = code;
                for &k in &free {
                    q[k] = rng.random::<f64>();
                }
                // Every fourth query disagrees on a fixed coordinate: answered without offsets.
                if t % 4 == 0 {
                    q[(0..6).find(|k| !free.contains(k)).unwrap()] += 0.05;
                }
                for r2 in [0.0, 0.01, 0.05, 0.2, f64::INFINITY] {
                    let want = brute(&entries, &q, r2);
                    let least = want.iter().map(|e| e.1).fold(f64::INFINITY, f64::min);
                    match sub.nearest_within(&q, r2, select) {
                        None => assert!(want.is_empty()),
                        Some((i, d)) => {
                            assert_eq!(d, least);
                            assert!(want.contains(&(i, d)));
                        }
                    }
                    assert_eq!(sub.any_within(&q, r2, select), !want.is_empty());
                    let mut all = Vec::new();
                    sub.all_within(&q, r2, |i, d| all.push((i, d)), select);
                    all.sort_by_key(|e| e.0);
                    assert_eq!(all, want);
                }
            }
            assert_eq!(sub.selected(), Some(n));
            assert_eq!(sub.tree.get().is_some(), n > 0);
            assert!(sub.nearest_within(&code, f64::NAN, select).is_none());
        }
        let empty = Subset::<6>::new(&[0.0; 6], &[0, 1], 1.0);
        assert!(empty.nearest_within(&[0.0; 6], 1.0, Vec::new).is_none());
        assert!(!empty.any_within(&[0.0; 6], 1.0, Vec::new));
        assert_eq!(empty.selected(), Some(0));
    }
}
