//! Growing one regression tree: randomised node optimisation (Criminisi et al. 2012 §2.3) with
//! the information gain of Gaussian outputs (their Eq. 4.2 with a constant model per child).
//!
//! At a node with samples `S`, `features` candidate input coordinates are drawn (all by
//! default) and, for each, `thresholds` thresholds uniform between its least and greatest value
//! in `S`. A split `x_f < τ` scores `I = H(S) − Σ_{i∈{l,r}} |S_i|/|S| · H(S_i)` with the
//! differential entropy of a Gaussian fitted to the outputs, `H = ½ ln det(Σ + εI)` up to a
//! constant. **Simplification, stated:** Criminisi's regression gain measures each child with
//! the predictive variance of its probabilistic *linear* fit; we score children with their
//! output covariance (the constant model), which costs `O(|S| q²)` per feature instead of a
//! linear fit per candidate, and keep the Bayesian linear regression for the leaves. The best
//! split must leave `min_leaf` samples on each side and gain more than 10⁻¹²; else (or at
//! `max_depth`, or below `min_split` samples) the node is a leaf.

use super::leaf::Leaf;
use super::{ForestParams, cholesky, half_log_det};
use rand::Rng;
use rand::seq::index::sample;
use serde::{Deserialize, Serialize};

/// A node of a tree.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Node {
    /// `x[feature] < threshold` goes left.
    Split {
        /// Input coordinate (standardised).
        feature: u32,
        /// Threshold (standardised units).
        threshold: f64,
        /// Left child's node index.
        left: u32,
        /// Right child's node index.
        right: u32,
    },
    /// A leaf, by index into the tree's leaves.
    Leaf(u32),
}

/// One regression tree (standardised units); node 0 is the root.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tree {
    /// Nodes.
    pub nodes: Vec<Node>,
    /// Leaf models.
    pub leaves: Vec<Leaf>,
}

impl Tree {
    /// The leaf `x` (standardised, of the forest's input length) falls in.
    pub(crate) fn leaf(&self, x: &[f64]) -> &Leaf {
        &self.leaves[self.leaf_index(x)]
    }

    /// Index into [`Self::leaves`] of the leaf `x` falls in.
    pub(crate) fn leaf_index(&self, x: &[f64]) -> usize {
        let mut n = 0usize;
        loop {
            match self.nodes[n] {
                Node::Split {
                    feature,
                    threshold,
                    left,
                    right,
                } => {
                    n = if x[feature as usize] < threshold {
                        left as usize
                    } else {
                        right as usize
                    };
                }
                Node::Leaf(l) => return l as usize,
            }
        }
    }

    /// Depth of the deepest leaf (root alone: 0).
    pub fn depth(&self) -> usize {
        fn go(t: &Tree, n: usize) -> usize {
            match t.nodes[n] {
                Node::Split { left, right, .. } => {
                    1 + go(t, left as usize).max(go(t, right as usize))
                }
                Node::Leaf(_) => 0,
            }
        }
        go(self, 0)
    }
}

/// Packed upper triangle size of a `q × q` matrix.
fn packed(q: usize) -> usize {
    q * (q + 1) / 2
}

/// `½ ln det(Σ + εI)` of the covariance with sums `s1`, packed `s2` over `n` samples.
fn entropy(n: f64, s1: &[f64], s2: &[f64], q: usize, eps: f64, full: &mut [f64]) -> f64 {
    let mut k = 0;
    for i in 0..q {
        for j in i..q {
            let v = s2[k] / n - (s1[i] / n) * (s1[j] / n);
            full[i * q + j] = v;
            full[j * q + i] = v;
            k += 1;
        }
        full[i * q + i] += eps;
    }
    let mut extra = eps;
    // Centred, standardised, finite sums: a few steps suffice; the cap only bounds the loop (a
    // set that never factors scores as the worst possible entropy).
    for _ in 0..40 {
        if let Some(l) = cholesky(full, q) {
            return half_log_det(&l, q);
        }
        for i in 0..q {
            full[i * q + i] += extra;
        }
        extra *= 10.0;
    }
    f64::INFINITY
}

/// Grows a tree on samples `idx` of standardised inputs `x` (dimension `p`) and outputs `y`
/// (dimension `q`).
pub(crate) fn grow<R: Rng>(
    x: &[f64],
    p: usize,
    y: &[f64],
    q: usize,
    mut idx: Vec<u32>,
    params: &ForestParams,
    rng: &mut R,
) -> Tree {
    let mut nodes = vec![Node::Leaf(0)];
    let mut leaves = Vec::new();
    // (node, start, end, depth)
    let mut stack = vec![(0usize, 0usize, idx.len(), 0usize)];
    let pq = packed(q);
    let mut full = vec![0.0; q * q];
    let mut centred = vec![0.0; q];
    while let Some((node, a, b, depth)) = stack.pop() {
        let n = b - a;
        let split = if depth >= params.max_depth || n < params.min_split.max(2) {
            None
        } else {
            best_split(
                x,
                p,
                y,
                q,
                &idx[a..b],
                params,
                rng,
                pq,
                &mut full,
                &mut centred,
            )
        };
        match split {
            None => {
                nodes[node] = Node::Leaf(leaves.len() as u32);
                leaves.push(Leaf::fit(
                    x,
                    p,
                    y,
                    q,
                    &idx[a..b],
                    params.ridge,
                    params.covariance_floor,
                ));
            }
            Some((f, t)) => {
                // Partition idx[a..b] so that x_f < t comes first (order-preserving on each side).
                let (mut left, mut right): (Vec<u32>, Vec<u32>) = idx[a..b]
                    .iter()
                    .copied()
                    .partition(|&i| x[i as usize * p + f] < t);
                let nl = left.len();
                left.append(&mut right);
                idx[a..b].copy_from_slice(&left);
                let (l, r) = (nodes.len(), nodes.len() + 1);
                nodes.push(Node::Leaf(0));
                nodes.push(Node::Leaf(0));
                nodes[node] = Node::Split {
                    feature: f as u32,
                    threshold: t,
                    left: l as u32,
                    right: r as u32,
                };
                // Right pushed first so the left subtree is grown first (depth-first, in order).
                stack.push((r, a + nl, b, depth + 1));
                stack.push((l, a, a + nl, depth + 1));
            }
        }
    }
    Tree { nodes, leaves }
}

/// The best `(feature, threshold)` at a node, if any split gains.
#[allow(clippy::too_many_arguments)]
fn best_split<R: Rng>(
    x: &[f64],
    p: usize,
    y: &[f64],
    q: usize,
    s: &[u32],
    params: &ForestParams,
    rng: &mut R,
    pq: usize,
    full: &mut [f64],
    centred: &mut [f64],
) -> Option<(usize, f64)> {
    let n = s.len();
    let eps = params.covariance_floor;
    // Node mean, to centre the outputs (stable one-pass covariances below).
    let mut mu = vec![0.0; q];
    for &i in s {
        let yi = &y[i as usize * q..(i as usize + 1) * q];
        mu.iter_mut().zip(yi).for_each(|(m, v)| *m += v);
    }
    mu.iter_mut().for_each(|m| *m /= n as f64);
    let mut tot1 = vec![0.0; q];
    let mut tot2 = vec![0.0; pq];
    let add = |i: u32, c: &mut [f64], s1: &mut [f64], s2: &mut [f64]| {
        let yi = &y[i as usize * q..(i as usize + 1) * q];
        for j in 0..q {
            c[j] = yi[j] - mu[j];
            s1[j] += c[j];
        }
        let mut k = 0;
        for r in 0..q {
            for cc in r..q {
                s2[k] += c[r] * c[cc];
                k += 1;
            }
        }
    };
    for &i in s {
        add(i, centred, &mut tot1, &mut tot2);
    }
    let h = entropy(n as f64, &tot1, &tot2, q, eps, full);
    let feats: Vec<usize> = match params.features {
        Some(m) if m < p => sample(rng, p, m).into_vec(),
        _ => (0..p).collect(),
    };
    let nt = params.thresholds.max(1);
    let mut best: Option<(f64, usize, f64)> = None;
    let mut ts = Vec::with_capacity(nt);
    let mut cnt = vec![0usize; nt + 1];
    let mut b1 = vec![0.0; (nt + 1) * q];
    let mut b2 = vec![0.0; (nt + 1) * pq];
    let mut l1 = vec![0.0; q];
    let mut l2 = vec![0.0; pq];
    let mut r1 = vec![0.0; q];
    let mut r2 = vec![0.0; pq];
    for f in feats {
        let (lo, hi) = s
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &i| {
                let v = x[i as usize * p + f];
                (lo.min(v), hi.max(v))
            });
        if hi <= lo {
            continue;
        }
        ts.clear();
        for _ in 0..nt {
            let t = lo + (hi - lo) * rng.random::<f64>();
            if t > lo {
                ts.push(t);
            }
        }
        ts.sort_by(f64::total_cmp);
        ts.dedup();
        if ts.is_empty() {
            continue;
        }
        let nb = ts.len() + 1;
        cnt[..nb].iter_mut().for_each(|c| *c = 0);
        b1[..nb * q].iter_mut().for_each(|c| *c = 0.0);
        b2[..nb * pq].iter_mut().for_each(|c| *c = 0.0);
        for &i in s {
            let v = x[i as usize * p + f];
            let bin = ts.partition_point(|t| *t <= v);
            cnt[bin] += 1;
            let (s1, s2) = (
                &mut b1[bin * q..(bin + 1) * q],
                &mut b2[bin * pq..(bin + 1) * pq],
            );
            add(i, centred, s1, s2);
        }
        l1.iter_mut().for_each(|c| *c = 0.0);
        l2.iter_mut().for_each(|c| *c = 0.0);
        let mut nl = 0usize;
        for (j, &t) in ts.iter().enumerate() {
            nl += cnt[j];
            l1.iter_mut()
                .zip(&b1[j * q..(j + 1) * q])
                .for_each(|(a, b)| *a += b);
            l2.iter_mut()
                .zip(&b2[j * pq..(j + 1) * pq])
                .for_each(|(a, b)| *a += b);
            let nr = n - nl;
            if nl < params.min_leaf.max(1) || nr < params.min_leaf.max(1) {
                continue;
            }
            for k in 0..q {
                r1[k] = tot1[k] - l1[k];
            }
            for k in 0..pq {
                r2[k] = tot2[k] - l2[k];
            }
            let hl = entropy(nl as f64, &l1, &l2, q, eps, full);
            let hr = entropy(nr as f64, &r1, &r2, q, eps, full);
            let gain = h - (nl as f64 * hl + nr as f64 * hr) / n as f64;
            if gain > 1e-12 && best.is_none_or(|b| gain > b.0) {
                best = Some((gain, f, t));
            }
        }
    }
    best.map(|(_, f, t)| (f, t))
}
