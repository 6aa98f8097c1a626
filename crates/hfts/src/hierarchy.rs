//! The fingertip hierarchy `G_Φ`: levels of partitions of the fingertip space with
//! parent–child and hop-distance edges (C §3.2, E §3.1, E Eq. 3–5).
//!
//! Two builders:
//! * [`Builder::Agglomerative`] — paper C: agglomerative clustering with complete linkage on
//!   `d_Φ(ϕᵢ, ϕⱼ) = ‖(pᵢ − pⱼ) + η(nᵢ − nⱼ)‖` (kodama), the dendrogram cut into levels of
//!   `|Φ| = z₀ > z₁ > … > 20 > 1` cells with a fixed ratio between levels; a cell's
//!   representative has the median position (component-wise) and the mean normal.
//! * [`Builder::TopDown`] — paper E: 20 partitions under the root, 4 below, a node of at most
//!   `Tp` units split straight into single units, single units copied down so every level is
//!   complete; a node's representative has the mean position and the mean normal. **Paper E
//!   partitions with a Gaussian-process filter (thin-plate-spline kernel); we use k-means in
//!   the (position, η·normal) space instead**, seeded k-means++ style with seeds drawn more
//!   often where the units' curvature score is higher (E places more GP centres there), and
//!   followed by a connectivity repair: a part of a cluster that is not connected to the
//!   cluster's largest component on the units' neighbourhood graph (units within one
//!   fingertip radius) moves to the adjacent cluster it touches most. Reason: k-means is
//!   deterministic given the seed, needs no kernel hyper-parameters, and meets E §3.1's three
//!   requirements directly — (a) similarity from positions and normals, (b) it minimises the
//!   within-cluster variance so sibling cells have similar spread, (c) compact cells, made
//!   connected by the repair. [`FingertipHierarchy::properties`] measures (a)–(c) per level;
//!   the tests and the report show them.
//!
//! Edges (E Eq. 3): parent–child, and between nodes of one level whose hop distance along
//! parent–child edges is at most `h` (siblings are 2 hops apart, cousins 4). The distance is
//! taken literally on the expanded tree, copies included, as E defines it.

use crate::normals::tree;
use crate::{FingertipSpace, HftsError, Vector3};
use kiddo::SquaredEuclidean;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// How the hierarchy is built.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Builder {
    /// Paper C: complete-linkage agglomerative clustering cut into `levels` levels (root and
    /// units included), 20 cells under the root.
    Agglomerative {
        /// Levels including the root and the unit level (C: 4).
        levels: usize,
    },
    /// Paper E: top-down partitioning (20 under the root, 4 below) with threshold `Tp`.
    TopDown {
        /// `Tp`: a node of at most this many units splits straight into single units.
        tp: usize,
    },
}

/// Parameters of the hierarchy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HierarchyParams {
    /// The builder.
    pub builder: Builder,
    /// η, the weight of normals against positions, relative to the object's extent (the
    /// largest distance of a point from the centroid): `η_abs = eta · extent`.
    pub eta: f64,
    /// Partitions under the root (both papers: 20).
    pub top_partitions: usize,
    /// Partitions per node below (E: 4).
    pub branching: usize,
    /// Hop limit `h` (E: 4).
    pub hops: usize,
    /// Seed of the top-down clustering.
    pub seed: u64,
}

impl Default for HierarchyParams {
    fn default() -> Self {
        Self {
            builder: Builder::TopDown { tp: 10 },
            eta: 1.0,
            top_partitions: 20,
            branching: 4,
            hops: 4,
            seed: 0,
        }
    }
}

/// Largest fingertip space the agglomerative builder accepts (its distance matrix has n²/2
/// entries: 12,000 units take 576 MB).
pub const MAX_AGGLOMERATIVE_UNITS: usize = 12_000;

/// A node of `G_Φ`.
#[derive(Debug, Clone)]
pub struct Node {
    /// Level (0 = single units, `levels − 1` = root).
    pub level: usize,
    /// Parent node (`None` for the root).
    pub parent: Option<u32>,
    /// Children (one level down).
    pub children: Vec<u32>,
    /// Units of `Φ` in this partition.
    pub units: Vec<u32>,
    /// Representative position.
    pub position: Vector3,
    /// Representative outward unit normal.
    pub normal: Vector3,
    /// E Eq. 5: mean penalty of the units.
    pub penalty: f64,
}

impl Node {
    /// The node's representative as a contact target.
    pub fn target(&self) -> crate::hand::Target {
        crate::hand::Target {
            position: self.position,
            normal: self.normal,
        }
    }
}

/// Per-level measurements of E §3.1's requirements.
#[derive(Debug, Clone, Serialize)]
pub struct LevelProperties {
    /// Level.
    pub level: usize,
    /// Nodes with at least two units.
    pub cells: usize,
    /// (a) Mean distance, in the (p, η n) space, of units to their own cell's centre over the
    /// mean distance to the nearest other cell centre of the level (< 1: cells group similar
    /// units).
    pub similarity_ratio: f64,
    /// (b) Coefficient of variation of the cells' mean squared spread (0 = equal).
    pub spread_cv: f64,
    /// (c) Fraction of cells connected on the units' neighbourhood graph.
    pub connected: f64,
}

/// The hierarchy `G_Φ`.
#[derive(Debug, Clone)]
pub struct FingertipHierarchy {
    nodes: Vec<Node>,
    levels: Vec<Vec<u32>>,
    neighbours: Vec<Vec<u32>>,
    leaf_of_unit: Vec<u32>,
    params: HierarchyParams,
    eta_abs: f64,
    /// Per node, over the unit-level nodes of its units: the largest distance from the
    /// node's position, and the least and largest penalty ([`FingertipHierarchy::subtree_bounds`]).
    subtree: Vec<SubtreeBounds>,
}

/// What a node's subtree spans ([`FingertipHierarchy::subtree_bounds`]): the unit-level nodes
/// of its units lie within `radius` of its position, their penalties in
/// `[min_penalty, max_penalty]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubtreeBounds {
    /// Largest distance from the node's position to one of its unit-level nodes.
    pub radius: f64,
    /// Least penalty of its unit-level nodes.
    pub min_penalty: f64,
    /// Largest penalty of its unit-level nodes.
    pub max_penalty: f64,
}

impl FingertipHierarchy {
    /// Builds the hierarchy of `space`.
    pub fn build(space: &FingertipSpace, params: &HierarchyParams) -> Result<Self, HftsError> {
        if !(params.eta.is_finite() && params.eta >= 0.0) {
            return Err(HftsError::param(
                "eta",
                params.eta,
                "must be finite and ≥ 0",
            ));
        }
        if params.top_partitions < 2 || params.branching < 2 {
            return Err(HftsError::param(
                "partitions",
                format!("{}/{}", params.top_partitions, params.branching),
                "need at least 2 partitions per node",
            ));
        }
        if params.hops < 2 {
            return Err(HftsError::param(
                "hops",
                params.hops,
                "must be at least 2 (siblings are 2 hops apart)",
            ));
        }
        let n = space.len();
        let eta_abs = params.eta * space.extent.max(f64::MIN_POSITIVE);
        // Levels top-down: each a list of (units, parent index in the level above).
        let top_down: Vec<Vec<(Vec<u32>, Option<u32>)>> = match params.builder {
            Builder::Agglomerative { levels } => {
                if levels < 3 {
                    return Err(HftsError::param(
                        "levels",
                        levels,
                        "the agglomerative builder needs at least 3 levels (root, 20 cells, units)",
                    ));
                }
                if n > MAX_AGGLOMERATIVE_UNITS {
                    return Err(HftsError::param(
                        "units",
                        n,
                        "too many units for agglomerative clustering (n² memory); use the top-down builder",
                    ));
                }
                agglomerative(space, eta_abs, levels, params.top_partitions)
            }
            Builder::TopDown { tp } => {
                if tp < 1 {
                    return Err(HftsError::param("tp", tp, "must be at least 1"));
                }
                top_down(space, eta_abs, tp, params)
            }
        };
        let median = matches!(params.builder, Builder::Agglomerative { .. });
        Ok(Self::assemble(space, top_down, median, params, eta_abs))
    }

    fn assemble(
        space: &FingertipSpace,
        top_down: Vec<Vec<(Vec<u32>, Option<u32>)>>,
        median: bool,
        params: &HierarchyParams,
        eta_abs: f64,
    ) -> Self {
        let nl = top_down.len();
        let mut nodes: Vec<Node> = Vec::new();
        let mut levels: Vec<Vec<u32>> = vec![Vec::new(); nl];
        let mut prev: Vec<u32> = Vec::new();
        for (depth, lvl) in top_down.into_iter().enumerate() {
            let level = nl - 1 - depth;
            let mut ids = Vec::with_capacity(lvl.len());
            for (units, parent) in lvl {
                let id = nodes.len() as u32;
                let parent = parent.map(|p| prev[p as usize]);
                if let Some(p) = parent {
                    nodes[p as usize].children.push(id);
                }
                let (position, normal) = representative(space, &units, median);
                let penalty = units
                    .iter()
                    .map(|&u| space.penalties[u as usize])
                    .sum::<f64>()
                    / units.len() as f64;
                nodes.push(Node {
                    level,
                    parent,
                    children: Vec::new(),
                    units,
                    position,
                    normal,
                    penalty,
                });
                ids.push(id);
            }
            levels[level] = ids.clone();
            prev = ids;
        }
        let mut leaf_of_unit = vec![u32::MAX; space.len()];
        for &id in &levels[0] {
            let u = nodes[id as usize].units[0];
            leaf_of_unit[u as usize] = id;
        }
        let mut h = Self {
            nodes,
            levels,
            neighbours: Vec::new(),
            leaf_of_unit,
            params: *params,
            eta_abs,
            subtree: Vec::new(),
        };
        h.neighbours = h.hop_neighbours(params.hops);
        h.subtree = h
            .nodes
            .iter()
            .map(|node| {
                let mut b = SubtreeBounds {
                    radius: 0.0,
                    min_penalty: f64::INFINITY,
                    max_penalty: f64::NEG_INFINITY,
                };
                for &u in &node.units {
                    let Some(leaf) = h.nodes.get(h.leaf_of_unit[u as usize] as usize) else {
                        continue;
                    };
                    b.radius = b.radius.max((leaf.position - node.position).norm());
                    b.min_penalty = b.min_penalty.min(leaf.penalty);
                    b.max_penalty = b.max_penalty.max(leaf.penalty);
                }
                b
            })
            .collect();
        h
    }

    /// The extent of node `id`'s subtree: how far its unit-level nodes lie from its position
    /// and the range of their penalties — what a best-first search bounds a subtree by
    /// ([`crate::gaiting::GaitScope::BestFirst`]). Panics when `id` is not a node, as
    /// [`FingertipHierarchy::node`] does.
    pub fn subtree_bounds(&self, id: u32) -> SubtreeBounds {
        self.subtree[id as usize]
    }

    /// Same-level nodes within `hops` hops along parent–child edges (BFS on the tree).
    fn hop_neighbours(&self, hops: usize) -> Vec<Vec<u32>> {
        let n = self.nodes.len();
        let mut mark = vec![u32::MAX; n];
        let mut out = Vec::with_capacity(n);
        let mut frontier: Vec<u32> = Vec::new();
        let mut next: Vec<u32> = Vec::new();
        for x in 0..n as u32 {
            let level = self.nodes[x as usize].level;
            let mut nb = Vec::new();
            frontier.clear();
            frontier.push(x);
            mark[x as usize] = x;
            for _ in 0..hops {
                next.clear();
                for &y in &frontier {
                    let node = &self.nodes[y as usize];
                    let adj = node.parent.iter().chain(node.children.iter());
                    for &z in adj {
                        if mark[z as usize] != x {
                            mark[z as usize] = x;
                            next.push(z);
                            if self.nodes[z as usize].level == level {
                                nb.push(z);
                            }
                        }
                    }
                }
                std::mem::swap(&mut frontier, &mut next);
            }
            nb.sort_unstable();
            out.push(nb);
        }
        out
    }

    /// Number of levels, root and unit level included.
    pub fn levels(&self) -> usize {
        self.levels.len()
    }

    /// Node ids of level `l` (0 = units).
    pub fn level(&self, l: usize) -> &[u32] {
        &self.levels[l]
    }

    /// The root node id.
    pub fn root(&self) -> u32 {
        self.levels[self.levels.len() - 1][0]
    }

    /// All nodes.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// Node `id`.
    pub fn node(&self, id: u32) -> &Node {
        &self.nodes[id as usize]
    }

    /// Total nodes (copies included, as E-fig13 counts them).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Nodes per level, unit level first.
    pub fn nodes_per_level(&self) -> Vec<usize> {
        self.levels.iter().map(Vec::len).collect()
    }

    /// Same-level neighbours of `id` (E Eq. 3's extra edges), sorted, without `id`.
    pub fn neighbours(&self, id: u32) -> &[u32] {
        &self.neighbours[id as usize]
    }

    /// The unit-level node of unit `u`.
    pub fn leaf_of_unit(&self, u: u32) -> u32 {
        self.leaf_of_unit[u as usize]
    }

    /// The parameters used.
    pub fn params(&self) -> &HierarchyParams {
        &self.params
    }

    /// For each unit, the index (within level `l`) of the node containing it.
    pub fn partition_labels(&self, l: usize, units: usize) -> Vec<u32> {
        let mut lab = vec![u32::MAX; units];
        for (k, &id) in self.levels[l].iter().enumerate() {
            for &u in &self.nodes[id as usize].units {
                lab[u as usize] = k as u32;
            }
        }
        lab
    }

    /// Measures E §3.1's requirements (a)–(c) on every level with cells of ≥ 2 units.
    pub fn properties(&self, space: &FingertipSpace) -> Vec<LevelProperties> {
        let feat = |u: u32| -> [f64; 6] {
            let p = space.points[u as usize];
            let n = space.normals[u as usize] * self.eta_abs;
            [p.x, p.y, p.z, n.x, n.y, n.z]
        };
        let adj = unit_graph(space);
        let mut out = Vec::new();
        for l in 0..self.levels.len() {
            let cells: Vec<&Node> = self.levels[l]
                .iter()
                .map(|&i| &self.nodes[i as usize])
                .filter(|n| n.units.len() >= 2)
                .collect();
            if cells.is_empty() {
                continue;
            }
            let centres: Vec<[f64; 6]> = cells
                .iter()
                .map(|c| {
                    let mut m = [0.0; 6];
                    for &u in &c.units {
                        let f = feat(u);
                        for k in 0..6 {
                            m[k] += f[k];
                        }
                    }
                    m.map(|x| x / c.units.len() as f64)
                })
                .collect();
            let d = |a: &[f64; 6], b: &[f64; 6]| {
                a.iter()
                    .zip(b)
                    .map(|(x, y)| (x - y) * (x - y))
                    .sum::<f64>()
                    .sqrt()
            };
            let (mut own, mut other) = (0.0, 0.0);
            let mut spreads = Vec::with_capacity(cells.len());
            let mut connected = 0usize;
            for (ci, c) in cells.iter().enumerate() {
                let mut s = 0.0;
                for &u in &c.units {
                    let f = feat(u);
                    let dc = d(&f, &centres[ci]);
                    s += dc * dc;
                    own += dc;
                    if cells.len() > 1 {
                        other += centres
                            .iter()
                            .enumerate()
                            .filter(|(k, _)| *k != ci)
                            .map(|(_, m)| d(&f, m))
                            .fold(f64::INFINITY, f64::min);
                    }
                }
                spreads.push(s / c.units.len() as f64);
                if components(&c.units, &adj).len() == 1 {
                    connected += 1;
                }
            }
            let mean = spreads.iter().sum::<f64>() / spreads.len() as f64;
            let var =
                spreads.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / spreads.len() as f64;
            out.push(LevelProperties {
                level: l,
                cells: cells.len(),
                similarity_ratio: if cells.len() > 1 && other > 0.0 {
                    own / other
                } else {
                    f64::NAN
                },
                spread_cv: if mean > 0.0 { var.sqrt() / mean } else { 0.0 },
                connected: connected as f64 / cells.len() as f64,
            });
        }
        out
    }
}

/// Representative of a set of units: median or mean position, mean normal (falling back to
/// the normal of the unit nearest that position when the normals cancel).
fn representative(space: &FingertipSpace, units: &[u32], median: bool) -> (Vector3, Vector3) {
    let pos = if median && units.len() > 2 {
        let mut c = [Vec::new(), Vec::new(), Vec::new()];
        for &u in units {
            let p = space.points[u as usize];
            for k in 0..3 {
                c[k].push(p[k]);
            }
        }
        let med = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        Vector3::new(med(&mut c[0]), med(&mut c[1]), med(&mut c[2]))
    } else {
        units
            .iter()
            .map(|&u| space.points[u as usize])
            .sum::<Vector3>()
            / units.len() as f64
    };
    let ns: Vector3 = units.iter().map(|&u| space.normals[u as usize]).sum();
    let normal = if ns.norm() > 1e-6 * units.len() as f64 {
        ns.normalize()
    } else {
        let near = units
            .iter()
            .min_by(|&&a, &&b| {
                (space.points[a as usize] - pos)
                    .norm_squared()
                    .total_cmp(&(space.points[b as usize] - pos).norm_squared())
            })
            .expect("non-empty");
        space.normals[*near as usize]
    };
    (pos, normal)
}

/// The units' neighbourhood graph: units within one fingertip radius.
fn unit_graph(space: &FingertipSpace) -> Vec<Vec<u32>> {
    let t = tree(&space.points);
    let r = space.params.radius;
    let r2 = (r * r).max(1e-300);
    space
        .points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mut v: Vec<u32> = t
                .within_unsorted::<SquaredEuclidean>(&[p.x, p.y, p.z], r2)
                .iter()
                .map(|n| n.item as u32)
                .filter(|&j| j as usize != i)
                .collect();
            v.sort_unstable();
            v
        })
        .collect()
}

/// Connected components of `set` on `adj`, largest first (ties by smallest unit).
fn components(set: &[u32], adj: &[Vec<u32>]) -> Vec<Vec<u32>> {
    let mut inset: std::collections::HashMap<u32, bool> = set.iter().map(|&u| (u, false)).collect();
    let mut comps = Vec::new();
    for &s in set {
        if inset[&s] {
            continue;
        }
        let mut comp = vec![s];
        inset.insert(s, true);
        let mut k = 0;
        while k < comp.len() {
            let u = comp[k];
            k += 1;
            for &v in &adj[u as usize] {
                if let Some(seen) = inset.get_mut(&v)
                    && !*seen
                {
                    *seen = true;
                    comp.push(v);
                }
            }
        }
        comps.push(comp);
    }
    comps.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
    comps
}

fn agglomerative(
    space: &FingertipSpace,
    eta: f64,
    levels: usize,
    top: usize,
) -> Vec<Vec<(Vec<u32>, Option<u32>)>> {
    let n = space.len();
    let q: Vec<Vector3> = space
        .points
        .iter()
        .zip(&space.normals)
        .map(|(p, nn)| p + nn * eta)
        .collect();
    // Cell counts per level, unit level first: n, geometric..., top, 1.
    let mut z: Vec<usize> = Vec::with_capacity(levels);
    let zt = top.min(n);
    for i in 0..levels - 1 {
        let t = i as f64 / (levels - 2) as f64;
        let v = (n as f64) * (zt as f64 / n as f64).powf(t);
        z.push((v.round() as usize).clamp(zt, n));
    }
    z.push(1);
    z.dedup();
    if n == 1 {
        z = vec![1];
    }
    // Union-find over the dendrogram steps; labels per level.
    let mut labels_per_level: Vec<Vec<u32>> = Vec::new();
    if n > 1 {
        let mut cond = Vec::with_capacity(n * (n - 1) / 2);
        for i in 0..n {
            for j in i + 1..n {
                cond.push((q[i] - q[j]).norm());
            }
        }
        let dend = kodama::linkage(&mut cond, n, kodama::Method::Complete);
        let mut parent: Vec<usize> = (0..2 * n).collect();
        fn find(p: &mut [usize], mut x: usize) -> usize {
            while p[x] != x {
                p[x] = p[p[x]];
                x = p[x];
            }
            x
        }
        let mut clusters = n;
        let mut zi = 0;
        let snapshot = |parent: &mut Vec<usize>, out: &mut Vec<Vec<u32>>| {
            out.push((0..n).map(|u| find(parent, u) as u32).collect());
        };
        if z[zi] == n {
            snapshot(&mut parent, &mut labels_per_level);
            zi += 1;
        }
        for (s, step) in dend.steps().iter().enumerate() {
            let label = n + s;
            let a = find(&mut parent, step.cluster1);
            let b = find(&mut parent, step.cluster2);
            parent[a] = label;
            parent[b] = label;
            clusters -= 1;
            while zi < z.len() && clusters == z[zi] {
                snapshot(&mut parent, &mut labels_per_level);
                zi += 1;
            }
        }
    } else {
        labels_per_level.push(vec![0]);
    }
    // Build levels top-down from the label snapshots (unit level first in the snapshots).
    let mut out: Vec<Vec<(Vec<u32>, Option<u32>)>> = Vec::new();
    let mut prev_index: std::collections::HashMap<u32, u32> = std::collections::HashMap::new();
    let mut prev_labels: Option<&Vec<u32>> = None;
    for labels in labels_per_level.iter().rev() {
        let mut cells: std::collections::BTreeMap<u32, Vec<u32>> = Default::default();
        for (u, &l) in labels.iter().enumerate() {
            cells.entry(l).or_default().push(u as u32);
        }
        // Deterministic order: by smallest unit.
        let mut list: Vec<(u32, Vec<u32>)> = cells.into_iter().collect();
        list.sort_by_key(|(_, u)| u[0]);
        let mut lvl = Vec::with_capacity(list.len());
        let mut index = std::collections::HashMap::new();
        for (k, (lab, units)) in list.into_iter().enumerate() {
            let parent = prev_labels.map(|pl| prev_index[&pl[units[0] as usize]]);
            index.insert(lab, k as u32);
            lvl.push((units, parent));
        }
        out.push(lvl);
        prev_index = index;
        prev_labels = Some(labels);
    }
    out
}

fn top_down(
    space: &FingertipSpace,
    eta: f64,
    tp: usize,
    params: &HierarchyParams,
) -> Vec<Vec<(Vec<u32>, Option<u32>)>> {
    let feats: Vec<[f64; 6]> = space
        .points
        .iter()
        .zip(&space.normals)
        .map(|(p, n)| {
            let m = n * eta;
            [p.x, p.y, p.z, m.x, m.y, m.z]
        })
        .collect();
    let adj = unit_graph(space);
    let thr = space.params.criterion.threshold();
    let weights: Vec<f64> = space.scores.iter().map(|s| 1.0 + s / thr).collect();
    // Recursive partition tree, breadth-first: (units, parent index in previous depth).
    let all: Vec<u32> = (0..space.len() as u32).collect();
    let mut out: Vec<Vec<(Vec<u32>, Option<u32>)>> = vec![vec![(all, None)]];
    let mut node_counter: u64 = 0;
    loop {
        let cur = out.last().expect("root");
        if cur.iter().all(|(u, _)| u.len() == 1) {
            break;
        }
        let depth = out.len() - 1;
        let mut next = Vec::new();
        for (pi, (units, _)) in cur.iter().enumerate() {
            let pi = pi as u32;
            if units.len() == 1 {
                next.push((units.clone(), Some(pi)));
                continue;
            }
            let k = if depth == 0 {
                params.top_partitions
            } else {
                params.branching
            };
            let parts = if depth > 0 && units.len() <= tp || units.len() <= k {
                units.iter().map(|&u| vec![u]).collect()
            } else {
                node_counter += 1;
                let mut rng = grasp_wrench::sampling::task_rng(params.seed, node_counter);
                let mut p = kmeans(units, &feats, &weights, k, &mut rng);
                repair_connectivity(&mut p, &adj);
                p.retain(|c| !c.is_empty());
                if p.len() < 2 {
                    units.iter().map(|&u| vec![u]).collect()
                } else {
                    p
                }
            };
            for c in parts {
                next.push((c, Some(pi)));
            }
        }
        out.push(next);
    }
    out
}

/// k-means (Lloyd) on `units` with weighted k-means++ seeding; clusters are sorted lists,
/// in order of their smallest unit.
fn kmeans<R: Rng + ?Sized>(
    units: &[u32],
    feats: &[[f64; 6]],
    weights: &[f64],
    k: usize,
    rng: &mut R,
) -> Vec<Vec<u32>> {
    let d2 = |a: &[f64; 6], b: &[f64; 6]| -> f64 {
        a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
    };
    let mut centres: Vec<[f64; 6]> = Vec::with_capacity(k);
    let first = units[rng.random_range(0..units.len())];
    centres.push(feats[first as usize]);
    let mut best: Vec<f64> = units
        .iter()
        .map(|&u| d2(&feats[u as usize], &centres[0]))
        .collect();
    while centres.len() < k {
        let total: f64 = best
            .iter()
            .zip(units)
            .map(|(d, &u)| d * weights[u as usize])
            .sum();
        if total <= 0.0 {
            break;
        }
        let mut t = rng.random::<f64>() * total;
        let mut pick = units.len() - 1;
        for (i, (d, &u)) in best.iter().zip(units).enumerate() {
            t -= d * weights[u as usize];
            if t <= 0.0 {
                pick = i;
                break;
            }
        }
        let c = feats[units[pick] as usize];
        centres.push(c);
        for (b, &u) in best.iter_mut().zip(units) {
            *b = b.min(d2(&feats[u as usize], &c));
        }
    }
    let mut assign = vec![0usize; units.len()];
    for _ in 0..50 {
        let mut changed = false;
        for (i, &u) in units.iter().enumerate() {
            let f = &feats[u as usize];
            let mut bi = 0;
            let mut bd = f64::INFINITY;
            for (ci, c) in centres.iter().enumerate() {
                let d = d2(f, c);
                if d < bd {
                    bd = d;
                    bi = ci;
                }
            }
            if assign[i] != bi {
                assign[i] = bi;
                changed = true;
            }
        }
        let mut sums = vec![[0.0; 6]; centres.len()];
        let mut counts = vec![0usize; centres.len()];
        for (i, &u) in units.iter().enumerate() {
            let f = &feats[u as usize];
            for k in 0..6 {
                sums[assign[i]][k] += f[k];
            }
            counts[assign[i]] += 1;
        }
        for (c, (s, n)) in centres.iter_mut().zip(sums.iter().zip(&counts)) {
            if *n > 0 {
                *c = s.map(|x| x / *n as f64);
            }
        }
        if !changed {
            break;
        }
    }
    let mut clusters = vec![Vec::new(); centres.len()];
    for (i, &u) in units.iter().enumerate() {
        clusters[assign[i]].push(u);
    }
    clusters.retain(|c| !c.is_empty());
    for c in &mut clusters {
        c.sort_unstable();
    }
    clusters.sort_by_key(|c| c[0]);
    clusters
}

/// Moves every component of a cluster other than its largest to the adjacent cluster it has
/// most graph edges to (islands with no neighbour in any cluster of the set stay).
fn repair_connectivity(clusters: &mut [Vec<u32>], adj: &[Vec<u32>]) {
    let mut owner: std::collections::HashMap<u32, usize> = std::collections::HashMap::new();
    for (ci, c) in clusters.iter().enumerate() {
        for &u in c {
            owner.insert(u, ci);
        }
    }
    for ci in 0..clusters.len() {
        let comps = components(&clusters[ci], adj);
        for comp in comps.iter().skip(1) {
            let mut votes: std::collections::BTreeMap<usize, usize> = Default::default();
            for &u in comp {
                for &v in &adj[u as usize] {
                    if let Some(&o) = owner.get(&v)
                        && o != ci
                    {
                        *votes.entry(o).or_default() += 1;
                    }
                }
            }
            if let Some((&target, _)) = votes.iter().max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
            {
                for &u in comp {
                    owner.insert(u, target);
                }
            }
        }
    }
    for c in clusters.iter_mut() {
        c.clear();
    }
    let mut items: Vec<(u32, usize)> = owner.into_iter().collect();
    items.sort_unstable();
    for (u, o) in items {
        clusters[o].push(u);
    }
    for c in clusters.iter_mut() {
        c.sort_unstable();
    }
}
