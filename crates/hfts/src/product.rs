//! The Hierarchical Fingertip Space `Λ_Φ` (E Eq. 6–9): the product of m copies of `G_Φ`,
//! never materialised. A node is an m-tuple of distinct nodes of one level of `G_Φ`; its
//! same-level neighbours are the tuples whose every component is equal to or a neighbour of
//! the original's (E Eq. 8); its children are the tuples of children.

use crate::FingertipHierarchy;
use rand::Rng;

/// The product graph over a hierarchy, for m fingertips.
#[derive(Debug, Clone, Copy)]
pub struct Hfts<'a> {
    /// The single-fingertip hierarchy.
    pub graph: &'a FingertipHierarchy,
    /// Fingertips.
    pub m: usize,
}

/// Whether all components are distinct.
pub fn distinct(t: &[u32]) -> bool {
    (0..t.len()).all(|i| (0..i).all(|j| t[i] != t[j]))
}

impl<'a> Hfts<'a> {
    /// The product of `m` copies of `graph`.
    pub fn new(graph: &'a FingertipHierarchy, m: usize) -> Self {
        Self { graph, m }
    }

    /// Number of tuples of level `l` (with repeated components, as an upper bound; f64 because
    /// it overflows integers quickly).
    pub fn level_size(&self, l: usize) -> f64 {
        (self.graph.level(l).len() as f64).powi(self.m as i32)
    }

    /// A uniformly random tuple of distinct nodes of level `l`, or `None` when the level has
    /// fewer than m nodes.
    pub fn random_tuple<R: Rng + ?Sized>(&self, l: usize, rng: &mut R) -> Option<Vec<u32>> {
        let nodes = self.graph.level(l);
        if nodes.len() < self.m {
            return None;
        }
        let idx = rand::seq::index::sample(rng, nodes.len(), self.m);
        Some(idx.iter().map(|i| nodes[i]).collect())
    }

    /// The choices for component `k` of a neighbour: the node itself and its neighbours.
    fn choices(&self, node: u32) -> impl Iterator<Item = u32> + Clone + '_ {
        std::iter::once(node).chain(self.graph.neighbours(node).iter().copied())
    }

    /// A uniformly random neighbour tuple (each component uniform over itself and its
    /// neighbours, the tuple itself and tuples with repeated components rejected), or `None`
    /// when 64 draws found none.
    pub fn random_neighbour<R: Rng + ?Sized>(&self, t: &[u32], rng: &mut R) -> Option<Vec<u32>> {
        let mut out = vec![0u32; t.len()];
        for _ in 0..64 {
            for (k, &c) in t.iter().enumerate() {
                let nb = self.graph.neighbours(c);
                let i = rng.random_range(0..=nb.len());
                out[k] = if i == 0 { c } else { nb[i - 1] };
            }
            if out != t && distinct(&out) {
                return Some(out);
            }
        }
        None
    }

    /// Every neighbour tuple, in odometer order (lazily).
    pub fn neighbours<'b>(&'b self, t: &'b [u32]) -> impl Iterator<Item = Vec<u32>> + 'b {
        let lists: Vec<Vec<u32>> = t.iter().map(|&c| self.choices(c).collect()).collect();
        Odometer::new(lists).filter(move |c| c.as_slice() != t && distinct(c))
    }

    /// Number of neighbour tuples with repeats, as f64 (an upper bound of the distinct ones).
    pub fn neighbour_bound(&self, t: &[u32]) -> f64 {
        t.iter()
            .map(|&c| (self.graph.neighbours(c).len() + 1) as f64)
            .product::<f64>()
            - 1.0
    }

    /// Every child tuple, in odometer order (lazily).
    pub fn children<'b>(&'b self, t: &'b [u32]) -> impl Iterator<Item = Vec<u32>> + 'b {
        let lists: Vec<Vec<u32>> = t
            .iter()
            .map(|&c| self.graph.node(c).children.clone())
            .collect();
        Odometer::new(lists).filter(|c| distinct(c))
    }

    /// Number of child tuples (with repeats).
    pub fn child_count(&self, t: &[u32]) -> f64 {
        t.iter()
            .map(|&c| self.graph.node(c).children.len() as f64)
            .product()
    }

    /// A random child tuple of distinct components (64 draws), or `None`.
    pub fn random_child<R: Rng + ?Sized>(&self, t: &[u32], rng: &mut R) -> Option<Vec<u32>> {
        let mut out = vec![0u32; t.len()];
        for _ in 0..64 {
            for (k, &c) in t.iter().enumerate() {
                let ch = &self.graph.node(c).children;
                if ch.is_empty() {
                    return None;
                }
                out[k] = ch[rng.random_range(0..ch.len())];
            }
            if distinct(&out) {
                return Some(out);
            }
        }
        None
    }
}

/// Iterates the Cartesian product of lists.
struct Odometer {
    lists: Vec<Vec<u32>>,
    idx: Vec<usize>,
    done: bool,
}

impl Odometer {
    fn new(lists: Vec<Vec<u32>>) -> Self {
        let done = lists.iter().any(Vec::is_empty);
        let idx = vec![0; lists.len()];
        Self { lists, idx, done }
    }
}

impl Iterator for Odometer {
    type Item = Vec<u32>;
    fn next(&mut self) -> Option<Vec<u32>> {
        if self.done {
            return None;
        }
        let out: Vec<u32> = self
            .idx
            .iter()
            .zip(&self.lists)
            .map(|(&i, l)| l[i])
            .collect();
        let mut k = 0;
        loop {
            if k == self.idx.len() {
                self.done = true;
                break;
            }
            self.idx[k] += 1;
            if self.idx[k] < self.lists[k].len() {
                break;
            }
            self.idx[k] = 0;
            k += 1;
        }
        Some(out)
    }
}
