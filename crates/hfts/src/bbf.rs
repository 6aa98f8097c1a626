//! A static k-d tree with best-bin-first nearest-neighbour search (Beis & Lowe 1997, the search
//! FLANN and OpenCV use): exact when unbounded, or stopped after a budget of leaves for an
//! approximate answer in bounded time.
//!
//! Written here because kiddo (used everywhere else) has no budgeted search: its exact search of
//! a query far from every stored code visits most of a large table (tens of µs on 10⁶ codes in
//! 6-D), while its one-leaf `approx_nearest_one` is often far from the nearest. The
//! best-bin-first order visits cells by their true distance to the query (Arya & Mount's
//! incremental cell distance), so a small budget already finds the exact nearest code for most
//! queries; the search reports whether it proved its answer.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

const LEAF: usize = 16;

/// An axis-aligned bounding box (`lo`, `hi`).
type Aabb<const K: usize> = ([f32; K], [f32; K]);

#[derive(Debug, Clone)]
enum Node<const K: usize> {
    Split {
        dim: u8,
        value: f32,
        left: u32,
        right: u32,
        /// The bounding boxes of the left and right children's points, stored with the split
        /// that descends into them: the search reads a child's box where it reads the split
        /// (one record, not a second random access per visited cell).
        boxes: [Aabb<K>; 2],
    },
    Leaf {
        start: u32,
        end: u32,
    },
}

/// A best-bin-first k-d tree over `K`-dimensional f32 points.
#[derive(Debug, Clone)]
pub struct BbfTree<const K: usize> {
    /// Nodes in depth-first (pre-)order, the root first.
    nodes: Vec<Node<K>>,
    /// Points in leaf order.
    points: Vec<[f32; K]>,
    /// Original index of each point in leaf order.
    index: Vec<u32>,
    /// The root's bounding box (every other node's is stored in its parent).
    root_box: Aabb<K>,
}

/// A search answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Found {
    /// Index of the nearest point found (into the slice the tree was built from).
    pub item: usize,
    /// Its squared distance (f32).
    pub dist2: f32,
    /// Whether the search proved it the nearest (no unvisited cell could hold a nearer point).
    pub exact: bool,
    /// Leaves visited.
    pub leaves: usize,
}

/// A queued cell: 16 bytes, so that the heap's sifts move little (its per-coordinate offsets
/// from the query, Arya & Mount's incremental distance, live in the search's [`Offsets`]).
#[derive(Clone, Copy)]
struct Pending {
    bound: f32,
    node: u32,
    /// Index of the cell's offsets in the search's [`Offsets`].
    off: u32,
    /// The squared distance from the query to the node's bounding box.
    box_d2: f32,
}

/// The per-coordinate offsets of the queued cells, by [`Pending::off`] (appended as cells are
/// queued, dropped with the search).
type Offsets<const K: usize> = Vec<[f32; K]>;

impl PartialEq for Pending {
    fn eq(&self, o: &Self) -> bool {
        self.bound == o.bound && self.node == o.node
    }
}
impl Eq for Pending {}
impl PartialOrd for Pending {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Pending {
    // Min-heap on the bound, ties by node for determinism.
    fn cmp(&self, o: &Self) -> Ordering {
        o.bound
            .total_cmp(&self.bound)
            .then_with(|| o.node.cmp(&self.node))
    }
}

impl<const K: usize> BbfTree<K> {
    /// Builds the tree (median splits on the widest dimension; leaves of at most 16 points).
    /// `points` must be finite and non-empty.
    pub fn new(points: &[[f32; K]]) -> Result<Self, crate::HftsError> {
        if points.is_empty() || points.len() >= u32::MAX as usize {
            return Err(crate::HftsError::param(
                "points",
                points.len(),
                "a best-bin-first tree needs 1 to 2³² − 1 points",
            ));
        }
        let mut order: Vec<u32> = (0..points.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * points.len() / LEAF + 1);
        let mut boxes = Vec::with_capacity(2 * points.len() / LEAF + 1);
        Self::build(points, &mut order, 0, &mut nodes, &mut boxes);
        for node in &mut nodes {
            if let Node::Split {
                left,
                right,
                boxes: b,
                ..
            } = node
            {
                *b = [boxes[*left as usize], boxes[*right as usize]];
            }
        }
        let pts = order.iter().map(|&i| points[i as usize]).collect();
        Ok(Self {
            nodes,
            points: pts,
            index: order,
            root_box: boxes[0],
        })
    }

    fn build(
        points: &[[f32; K]],
        order: &mut [u32],
        start: usize,
        nodes: &mut Vec<Node<K>>,
        boxes: &mut Vec<Aabb<K>>,
    ) -> u32 {
        let id = nodes.len() as u32;
        let n = order.len();
        let (mut lo, mut hi) = ([f32::INFINITY; K], [f32::NEG_INFINITY; K]);
        for &i in order.iter() {
            let p = &points[i as usize];
            for k in 0..K {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        boxes.push((lo, hi));
        if n <= LEAF {
            nodes.push(Node::Leaf {
                start: start as u32,
                end: (start + n) as u32,
            });
            return id;
        }
        let dim = (0..K)
            .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
            .unwrap_or(0);
        if hi[dim] <= lo[dim] {
            // All points equal: one (large) leaf.
            nodes.push(Node::Leaf {
                start: start as u32,
                end: (start + n) as u32,
            });
            return id;
        }
        let mid = n / 2;
        order.select_nth_unstable_by(mid, |&a, &b| {
            points[a as usize][dim]
                .total_cmp(&points[b as usize][dim])
                .then(a.cmp(&b))
        });
        let value = points[order[mid] as usize][dim];
        nodes.push(Node::Split {
            dim: dim as u8,
            value,
            left: 0,
            right: 0,
            // Filled in once every node's box is known.
            boxes: [([0.0; K], [0.0; K]); 2],
        });
        let (l, r) = order.split_at_mut(mid);
        let left = Self::build(points, l, start, nodes, boxes);
        let right = Self::build(points, r, start + mid, nodes, boxes);
        if let Node::Split {
            left: ll,
            right: rr,
            ..
        } = &mut nodes[id as usize]
        {
            *ll = left;
            *rr = right;
        }
        id
    }

    /// The `n` nearest points to `q` by (squared distance, index), and every other point within
    /// `rel · d + abs` of the `n`-th's distance `d` (distances, not squared), as `(squared distance, index)`
    /// ascending — exact (a best-bin-first search that skips every cell whose box lies beyond
    /// the `n`-th nearest met so far, + the slack), so the answer does not depend on the visiting
    /// order. The slack lets a caller re-rank the candidates in higher precision without
    /// missing one that f32 rounding put just beyond the `n`-th. Empty when `n` is 0 or `q`
    /// has a NaN coordinate; a negative or NaN `rel` or `abs` counts as 0.
    pub fn nearest_n(&self, q: &[f32; K], n: usize, rel: f32, abs: f32) -> Vec<(f32, u32)> {
        if n == 0 || q.iter().any(|x| x.is_nan()) {
            return Vec::new();
        }
        let (rel, abs) = (rel.max(0.0), abs.max(0.0));
        // The n best by (squared distance, index), the worst on top (distances are ≥ 0, so
        // their bits order as they do).
        let mut best: BinaryHeap<(u32, u32)> = BinaryHeap::with_capacity(n + 1);
        let mut limit = f32::INFINITY;
        let mut near: Vec<(f32, u32)> = Vec::with_capacity(n + 8);
        let mut heap: BinaryHeap<Pending> = BinaryHeap::with_capacity(64);
        let mut offs: Offsets<K> = Vec::with_capacity(64);
        offs.push([0.0; K]);
        heap.push(Pending {
            bound: 0.0,
            node: 0,
            off: 0,
            box_d2: Self::box_distance(&self.root_box, q),
        });
        while let Some(Pending {
            bound,
            node,
            off,
            box_d2,
        }) = heap.pop()
        {
            if bound > limit {
                break;
            }
            if box_d2 > limit {
                continue;
            }
            let cell = Pending {
                bound,
                node,
                off,
                box_d2,
            };
            let Some((_, start, end, _)) =
                self.descend(q, &cell, limit, limit, &mut heap, &mut offs)
            else {
                continue;
            };
            for i in start..end {
                let d2 = dist2(&self.points[i], q);
                if d2 > limit {
                    continue;
                }
                let id = self.index[i];
                let key = (d2.to_bits(), id);
                if best.len() < n || best.peek().is_some_and(|w| key < *w) {
                    best.push(key);
                    if best.len() > n {
                        best.pop();
                    }
                    if best.len() == n
                        && let Some(&(w, _)) = best.peek()
                    {
                        // Never below the n-th itself (√ then ² may round down).
                        let w = f32::from_bits(w);
                        let r = w.sqrt() * (1.0 + rel) + abs;
                        limit = (r * r).max(w);
                    }
                }
                near.push((d2, id));
            }
        }
        near.retain(|&(d2, _)| d2 <= limit);
        near.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        near
    }

    /// Points stored.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Never true.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The nearest point to `q` (squared Euclidean), visiting at most `max_leaves` leaves
    /// (`usize::MAX`: exact). Ties go to the lower original index. `None` when no point has a
    /// distance to compare (a NaN coordinate in `q`).
    pub fn nearest(&self, q: &[f32; K], max_leaves: usize) -> Option<Found> {
        self.search(q, max_leaves, 0.0, f32::INFINITY, None)
    }

    /// Best-bin-first search for the nearest point to `q` that also collects into `ties`
    /// every visited point within `tie` (distance, not squared) of the nearest, as
    /// `(squared distance, index)` (the nearest included). The search stops when it has proved
    /// its answer (no unvisited cell is within the nearest distance + `tie`), after
    /// `max_leaves` leaves, or once nothing unvisited lies within `cap` (distance) while the
    /// best point lies beyond it — then the answer is only an upper bound (`exact` false).
    /// A negative or NaN `tie` counts as 0, a negative or NaN `cap` as 0; `None` when no point
    /// has a distance to compare (a NaN coordinate in `q`).
    ///
    /// Subtrees are skipped by their bounding boxes where that cannot change the answer (see
    /// [`BbfTree::search_within`]): a leaf whose box is farther than every point that could
    /// still change the answer is counted but not read, and with no leaf budget subtrees
    /// whose boxes are that far are not visited at all (not counted in [`Found::leaves`];
    /// a search that runs out of cells that way reports `exact`, which is then proved, where
    /// the plain search would have stopped at the cap unproved).
    pub fn search(
        &self,
        q: &[f32; K],
        max_leaves: usize,
        tie: f32,
        cap: f32,
        ties: Option<&mut Vec<(f32, u32)>>,
    ) -> Option<Found> {
        self.run(q, max_leaves, tie, cap, false, ties)
    }

    /// The exact nearest point to `q` and its ties (as [`BbfTree::search`]) if some point lies
    /// within `bound` (squared distance ≤ `bound²` in f32), else `None`: a proof that every
    /// point is farther. Never approximate, so it does not depend on the visiting order, and it
    /// skips every subtree whose bounding box lies beyond the bound (+ `tie`) or beyond the
    /// best point met (+ `tie`) — a box's distance is summed in the same order and f32
    /// operations as a point's, so it is never above any of its points' distances. A negative
    /// or NaN `bound` holds no point (`None`).
    pub fn search_within(
        &self,
        q: &[f32; K],
        tie: f32,
        bound: f32,
        ties: Option<&mut Vec<(f32, u32)>>,
    ) -> Option<Found> {
        if bound.is_nan() || bound < 0.0 {
            return None;
        }
        self.run(q, usize::MAX, tie, bound, true, ties)
            .filter(|f| f.dist2 <= bound * bound)
    }

    /// From the popped cell `cell` down to a leaf along the near children, queueing each far
    /// child whose cell bound (Arya & Mount's incremental distance; the near child's cell is as
    /// far as its parent's) is at most `queue` and whose box is at most `skip`; `None` at a near
    /// child whose box lies beyond `skip` (it would be skipped when popped, `skip` never grows,
    /// and a leaf under it would go unread). Else the leaf's node, point range and box
    /// distance.
    #[inline(always)]
    fn descend(
        &self,
        q: &[f32; K],
        cell: &Pending,
        queue: f32,
        skip: f32,
        heap: &mut BinaryHeap<Pending>,
        offs: &mut Offsets<K>,
    ) -> Option<(u32, usize, usize, f32)> {
        let (mut node, mut node_box) = (cell.node, cell.box_d2);
        let cell_off = cell.off as usize;
        loop {
            match &self.nodes[node as usize] {
                Node::Split {
                    dim,
                    value,
                    left,
                    right,
                    boxes,
                } => {
                    let d = *dim as usize;
                    let diff = q[d] - value;
                    let (near, far, near_box, far_box) = if diff < 0.0 {
                        (*left, *right, &boxes[0], &boxes[1])
                    } else {
                        (*right, *left, &boxes[1], &boxes[0])
                    };
                    self.prefetch(near);
                    let o = offs[cell_off][d];
                    let far_bound = cell.bound - o * o + diff * diff;
                    if far_bound <= queue {
                        let far_d2 = Self::box_distance(far_box, q);
                        // Not `<=`: a NaN distance (a NaN query) is queued, as before.
                        if far_d2.partial_cmp(&skip) != Some(Ordering::Greater) {
                            let mut off = offs[cell_off];
                            off[d] = diff;
                            offs.push(off);
                            heap.push(Pending {
                                bound: far_bound,
                                node: far,
                                off: (offs.len() - 1) as u32,
                                box_d2: far_d2,
                            });
                        }
                    }
                    node_box = Self::box_distance(near_box, q);
                    if node_box > skip {
                        return None;
                    }
                    node = near;
                }
                &Node::Leaf { start, end } => {
                    return Some((node, start as usize, end as usize, node_box));
                }
            }
        }
    }

    /// Asks the CPU to start loading node `id`'s record (a hint: no effect on results). The
    /// search is bound by memory latency — a visited cell's record and a leaf's points are
    /// mostly cache misses on a 10⁶-code table — so loading the next node while the current
    /// one's box distances are summed hides part of it.
    #[inline(always)]
    fn prefetch(&self, id: u32) {
        #[cfg(target_arch = "x86_64")]
        if let Some(n) = self.nodes.get(id as usize) {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            let p = (n as *const Node<K>).cast::<i8>();
            for off in (0..std::mem::size_of::<Node<K>>()).step_by(64) {
                // SAFETY: a prefetch never faults or reads memory architecturally, and the
                // address stays inside the node's record.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(p.add(off)) };
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = id;
    }

    /// The squared distance from `q` to the bounding box `(lo, hi)`, summed as a point's:
    /// per coordinate the gap `lo − q` or `q − hi` (whichever is positive; the other term is
    /// an exact 0), the same f32 operations as a point's `p − q`, so it is never above the
    /// distance of any point in the box. Branch-free, so the compiler vectorises it.
    #[inline(always)]
    fn box_distance((lo, hi): &Aabb<K>, q: &[f32; K]) -> f32 {
        let mut d2 = 0.0f32;
        for k in 0..K {
            let t = (lo[k] - q[k]).max(0.0) + (q[k] - hi[k]).max(0.0);
            d2 += t * t;
        }
        d2
    }

    /// The search. With a leaf budget the pops are exactly the plain best-bin-first search's
    /// and only whole leaves farther than the best point (+ tie) go unread (they are still
    /// counted), so budgets mean what they meant. With none, subtrees whose boxes lie beyond
    /// the best point (+ tie) — or, `within`, beyond the cap (+ tie) — are skipped: the points
    /// read are the plain search's minus points that cannot become the best or a tie, and
    /// the search stops where the plain one would (a skipped cell would only have been popped
    /// after every cell the plain search reads before its stop), so the answer and the ties
    /// are the plain search's. Only [`Found::leaves`] and, when the cap stopped the plain
    /// search, [`Found::exact`] can differ: running out of cells after skips is a proof.
    fn run(
        &self,
        q: &[f32; K],
        max_leaves: usize,
        tie: f32,
        cap: f32,
        within: bool,
        mut ties: Option<&mut Vec<(f32, u32)>>,
    ) -> Option<Found> {
        // `max` drops a NaN: both count as 0.
        let (tie, cap) = (tie.max(0.0), cap.max(0.0));
        let cap2 = cap * cap;
        let reach = |best: f32| {
            let r = best.sqrt() + tie;
            r * r
        };
        let cap_reach = if cap2.is_finite() {
            reach(cap2)
        } else {
            f32::INFINITY
        };
        let may_skip = max_leaves == usize::MAX;
        let collect = ties.is_some();
        // Points farther than this (squared) cannot change the answer: the best point's reach
        // when collecting ties, else the best point itself.
        let wanted = |best: f32, limit: f32| if collect { best.max(limit) } else { best };
        // Subtrees whose boxes are farther than this are skipped.
        let far = |best: f32, limit: f32| {
            if !may_skip {
                f32::INFINITY
            } else if within {
                wanted(best, limit).min(cap_reach)
            } else {
                wanted(best, limit)
            }
        };
        let mut best = (f32::INFINITY, u32::MAX);
        let mut limit = f32::INFINITY;
        let mut heap: BinaryHeap<Pending> = BinaryHeap::with_capacity(64);
        let mut offs: Offsets<K> = Vec::with_capacity(64);
        offs.push([0.0; K]);
        heap.push(Pending {
            bound: 0.0,
            node: 0,
            off: 0,
            box_d2: Self::box_distance(&self.root_box, q),
        });
        let mut leaves = 0;
        let mut exact = true;
        while let Some(Pending {
            bound,
            node,
            off,
            box_d2,
        }) = heap.pop()
        {
            if bound > limit {
                // Every remaining cell is farther than the best point (+ tie): proved.
                break;
            }
            if let Some(next) = heap.peek() {
                self.prefetch(next.node);
            }
            if leaves >= max_leaves || (bound > cap2 && best.0 > cap2) {
                exact = false;
                break;
            }
            // With a finite `skip`, the popped node's box passes here or is skipped; a popped
            // leaf then needs no second test below.
            let skip = far(best.0, limit);
            if skip.is_finite() && box_d2 > skip {
                continue;
            }
            let passed = skip.is_finite();
            let cell = Pending {
                bound,
                node,
                off,
                box_d2,
            };
            let Some((leaf, start, end, leaf_box)) =
                self.descend(q, &cell, limit, skip, &mut heap, &mut offs)
            else {
                continue;
            };
            leaves += 1;
            // A leaf beyond every point that could still matter goes unread (still counted):
            // `far` with no leaf budget (never above `wanted`), else `wanted`.
            let unread = far(best.0, limit).min(wanted(best.0, limit));
            if !(passed && leaf == node) && leaf_box > unread {
                continue;
            }
            for i in start..end {
                let d2 = dist2(&self.points[i], q);
                let id = self.index[i];
                if d2 < best.0 || (d2 == best.0 && id < best.1) {
                    best = (d2, id);
                    limit = reach(d2);
                }
                if let Some(t) = ties.as_deref_mut()
                    && d2 <= limit
                {
                    t.push((d2, id));
                }
            }
        }
        if let Some(t) = ties {
            t.retain(|&(d2, _)| d2 <= limit);
        }
        self.found(best, exact, leaves)
    }

    /// The answer, `None` when no point was ever best (`u32::MAX` is no point's index: `new`
    /// refuses that many).
    fn found(&self, best: (f32, u32), exact: bool, leaves: usize) -> Option<Found> {
        (best.1 != u32::MAX).then_some(Found {
            item: best.1 as usize,
            dist2: best.0,
            exact,
            leaves,
        })
    }
}

/// The squared distance between `p` and `q`, summed in coordinate order (the order
/// [`BbfTree`]'s box distances use).
#[inline(always)]
fn dist2<const K: usize>(p: &[f32; K], q: &[f32; K]) -> f32 {
    let mut d2 = 0.0f32;
    for k in 0..K {
        let t = p[k] - q[k];
        d2 += t * t;
    }
    d2
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn exact_search_matches_brute_force_and_budgets_bound_the_work() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let pts: Vec<[f32; 6]> = (0..20_000)
            .map(|_| std::array::from_fn(|k| rng.random_range(0.0..if k < 3 { 0.2 } else { 2.0 })))
            .collect();
        let tree = BbfTree::new(&pts).unwrap();
        let mut hits = 0;
        for _ in 0..300 {
            let q: [f32; 6] =
                std::array::from_fn(|k| rng.random_range(0.0..if k < 3 { 0.2 } else { 2.0 }));
            let brute = pts
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    (
                        p.iter()
                            .zip(&q)
                            .map(|(a, b)| (a - b) * (a - b))
                            .sum::<f32>(),
                        i,
                    )
                })
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
                .unwrap();
            let f = tree.nearest(&q, usize::MAX).unwrap();
            assert!(f.exact);
            assert_eq!((f.dist2, f.item), brute);
            let b = tree.nearest(&q, 8).unwrap();
            assert!(b.leaves <= 8 && b.dist2 >= brute.0);
            if b.exact {
                assert_eq!(b.item, brute.1);
            }
            hits += usize::from(b.item == brute.1);
        }
        // Best-bin-first finds the true nearest within 8 leaves most of the time.
        assert!(hits > 150, "{hits}");
        // Duplicates and a single point.
        let one = BbfTree::new(&[[1.0f32; 6]; 40]).unwrap();
        assert!(BbfTree::<6>::new(&[]).is_err());
        assert_eq!(one.nearest(&[0.0; 6], usize::MAX).unwrap().item, 0);
    }

    #[test]
    fn bad_queries_and_bounds_answer_none() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let pts = manifold(2_000, &mut rng);
        let tree = BbfTree::new(&pts).unwrap();
        let mut bad = pts[5];
        bad[3] = f32::NAN;
        assert!(tree.nearest(&bad, usize::MAX).is_none());
        assert!(tree.search(&bad, 8, 0.01, 0.2, None).is_none());
        assert!(tree.search_within(&bad, 0.01, 0.2, None).is_none());
        // Infinitely far from every point: an answer, at an infinite distance.
        bad[3] = f32::INFINITY;
        assert_eq!(tree.nearest(&bad, usize::MAX).unwrap().dist2, f32::INFINITY);
        let q = pts[7];
        assert_eq!(tree.search_within(&q, 0.0, 0.0, None).unwrap().dist2, 0.0);
        for b in [-0.5, f32::NAN] {
            assert!(tree.search_within(&q, 0.0, b, None).is_none());
            // A negative or NaN tie or cap counts as 0.
            let zero = tree.search(&q, usize::MAX, 0.0, 0.0, None).unwrap();
            assert_eq!(tree.search(&q, usize::MAX, b, b, None), Some(zero));
        }
    }

    /// The plain best-bin-first search without box skipping (the search before boxes): the
    /// reference [`BbfTree::search`] must agree with.
    fn plain(
        t: &BbfTree<12>,
        q: &[f32; 12],
        max_leaves: usize,
        tie: f32,
        cap: f32,
    ) -> (Found, Vec<(f32, u32)>) {
        let cap2 = cap * cap;
        let reach = |best: f32| {
            let r = best.sqrt() + tie;
            r * r
        };
        let mut ties = Vec::new();
        let (mut best, mut limit) = ((f32::INFINITY, u32::MAX), f32::INFINITY);
        let mut heap: BinaryHeap<Pending> = BinaryHeap::new();
        let mut offs: Offsets<12> = vec![[0.0; 12]];
        heap.push(Pending {
            bound: 0.0,
            node: 0,
            off: 0,
            box_d2: 0.0,
        });
        let (mut leaves, mut exact) = (0, true);
        while let Some(Pending {
            bound, node, off, ..
        }) = heap.pop()
        {
            if bound > limit {
                break;
            }
            if leaves >= max_leaves || (bound > cap2 && best.0 > cap2) {
                exact = false;
                break;
            }
            let off = offs[off as usize];
            let mut node = node;
            loop {
                match t.nodes[node as usize] {
                    Node::Split {
                        dim,
                        value,
                        left,
                        right,
                        ..
                    } => {
                        let d = dim as usize;
                        let diff = q[d] - value;
                        let (near, far) = if diff < 0.0 {
                            (left, right)
                        } else {
                            (right, left)
                        };
                        let far_bound = bound - off[d] * off[d] + diff * diff;
                        if far_bound <= limit {
                            let mut far_off = off;
                            far_off[d] = diff;
                            offs.push(far_off);
                            heap.push(Pending {
                                bound: far_bound,
                                node: far,
                                off: (offs.len() - 1) as u32,
                                box_d2: 0.0,
                            });
                        }
                        node = near;
                    }
                    Node::Leaf { start, end } => {
                        leaves += 1;
                        for i in start as usize..end as usize {
                            let p = &t.points[i];
                            let mut d2 = 0.0f32;
                            for k in 0..12 {
                                let x = p[k] - q[k];
                                d2 += x * x;
                            }
                            let id = t.index[i];
                            if d2 < best.0 || (d2 == best.0 && id < best.1) {
                                best = (d2, id);
                                limit = reach(d2);
                            }
                            if d2 <= limit {
                                ties.push((d2, id));
                            }
                        }
                        break;
                    }
                }
            }
        }
        ties.retain(|&(d2, _)| d2 <= limit);
        ties.sort_by_key(|a| a.1);
        (t.found(best, exact, leaves).unwrap(), ties)
    }

    /// Codes on a 4-D manifold in 12-D (like a 4-DOF hand's), quantised so that exact ties
    /// occur, and queries near and far from it.
    fn manifold(n: usize, rng: &mut impl Rng) -> Vec<[f32; 12]> {
        (0..n)
            .map(|_| {
                let u: [f32; 4] = std::array::from_fn(|_| rng.random_range(-1.0..1.0f32));
                std::array::from_fn(|k| {
                    let x = (u[k % 4] * (1.0 + k as f32 * 0.3)).sin() * 0.5 + u[(k + 1) % 4] * 0.2;
                    (x * 64.0).round() / 64.0
                })
            })
            .collect()
    }

    #[test]
    fn nearest_n_is_the_brute_force_ranking() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let pts = manifold(20_000, &mut rng);
        let tree = BbfTree::new(&pts).unwrap();
        for i in 0..200 {
            let q: [f32; 12] = if i % 2 == 0 {
                let p = pts[rng.random_range(0..pts.len())];
                std::array::from_fn(|k| p[k] + rng.random_range(-0.05..0.05f32))
            } else {
                std::array::from_fn(|_| rng.random_range(-0.8..0.8f32))
            };
            let mut all: Vec<(f32, u32)> = pts
                .iter()
                .enumerate()
                .map(|(j, p)| {
                    let d2 = (0..12).map(|k| (p[k] - q[k]) * (p[k] - q[k])).sum::<f32>();
                    (d2, j as u32)
                })
                .collect();
            all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            for (n, rel, abs) in [
                (1, 0.0, 0.0),
                (32, 0.0, 0.0),
                (32, 0.0, 0.01),
                (7, 1e-4, 1e-6),
            ] {
                let got = tree.nearest_n(&q, n, rel, abs);
                let r = all[n - 1].0.sqrt() * (1.0 + rel) + abs;
                let lim = (r * r).max(all[n - 1].0);
                let want: Vec<_> = all.iter().copied().filter(|x| x.0 <= lim).collect();
                assert!(want.len() >= n);
                assert_eq!(got, want, "query {i}, n {n}, slack {rel} {abs}");
            }
        }
        // Quantised codes tie exactly: ties go by index, and the slack keeps the tied rest.
        assert!(tree.nearest_n(&[f32::NAN; 12], 3, 0.0, 0.0).is_empty());
        assert!(tree.nearest_n(&pts[0], 0, 0.0, 0.0).is_empty());
        assert_eq!(tree.nearest_n(&pts[0], 40_000, 0.0, 0.0).len(), 20_000);
        // A NaN slack counts as none.
        assert_eq!(
            tree.nearest_n(&pts[3], 5, f32::NAN, f32::NAN),
            tree.nearest_n(&pts[3], 5, 0.0, 0.0)
        );
    }

    #[test]
    fn box_skipping_never_changes_an_answer() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let pts = manifold(30_000, &mut rng);
        let tree = BbfTree::new(&pts).unwrap();
        let mut within_none = 0;
        for i in 0..400 {
            let q: [f32; 12] = if i % 2 == 0 {
                let p = pts[rng.random_range(0..pts.len())];
                std::array::from_fn(|k| p[k] + rng.random_range(-0.05..0.05f32))
            } else {
                std::array::from_fn(|_| rng.random_range(-0.8..0.8f32))
            };
            for &(budget, tie, cap) in &[
                (usize::MAX, 0.0, f32::INFINITY),
                (usize::MAX, 0.02, f32::INFINITY),
                (usize::MAX, 0.02, 0.15),
                (usize::MAX, 0.0, 0.4),
                (8, 0.02, f32::INFINITY),
                (3, 0.0, 0.15),
            ] {
                let (want, mut want_ties) = plain(&tree, &q, budget, tie, cap);
                let mut ties = Vec::new();
                let got = tree.search(&q, budget, tie, cap, Some(&mut ties)).unwrap();
                let alone = tree.search(&q, budget, tie, cap, None).unwrap();
                for f in [got, alone] {
                    assert_eq!((f.item, f.dist2), (want.item, want.dist2));
                    // Skipping may prove what the plain search left at the cap, never less.
                    if budget != usize::MAX || cap.is_infinite() {
                        assert_eq!(f.exact, want.exact);
                    } else {
                        assert!(f.exact || !want.exact);
                    }
                }
                ties.sort_by_key(|a| a.1);
                assert_eq!(
                    ties, want_ties,
                    "query {i}, budget {budget}, tie {tie}, cap {cap}"
                );
                if budget != usize::MAX {
                    assert_eq!(got.leaves, want.leaves);
                }
                // Within the cap: the exact answer when a point lies within it, else none.
                if cap.is_finite() && budget == usize::MAX {
                    let (exact, _) = plain(&tree, &q, usize::MAX, tie, f32::INFINITY);
                    let mut wt = Vec::new();
                    match tree.search_within(&q, tie, cap, Some(&mut wt)) {
                        None => {
                            assert!(exact.dist2 > cap * cap);
                            within_none += 1;
                        }
                        Some(f) => {
                            assert!(exact.dist2 <= cap * cap);
                            assert_eq!((f.item, f.dist2), (exact.item, exact.dist2));
                            wt.sort_by_key(|a| a.1);
                            want_ties = plain(&tree, &q, usize::MAX, tie, f32::INFINITY).1;
                            assert_eq!(wt, want_ties);
                        }
                    }
                }
            }
        }
        // Both outcomes of the bounded search occur.
        assert!(within_none > 50 && within_none < 700, "{within_none}");
    }
}
