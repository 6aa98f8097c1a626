//! Normal estimation by PCA over the k nearest neighbours, with a consistent orientation.

use crate::{HftsError, PointCloud, Vector3};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Matrix3, SymmetricEigen};
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::num::NonZero;

/// How estimated normals are oriented (PCA gives a line, not a direction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Orientation {
    /// Outward on closed or open surfaces: the orientation is propagated along a minimum
    /// spanning tree of the k-NN graph weighted by `1 − |nᵢ·nⱼ|` (Hoppe et al. 1992), each
    /// connected part seeded at its point farthest from the centroid, oriented away from it.
    Outward,
    /// Toward a sensor at this position (single views: every normal faces the camera).
    Toward(Vector3),
    /// Toward the cloud's own sensor position when known, else [`Orientation::Outward`].
    Auto,
}

/// PCA of a neighbourhood: centroid, eigenvalues ascending and the eigenvector of the smallest
/// (the normal line).
#[derive(Debug, Clone, Copy)]
pub struct LocalPca {
    /// Mean position.
    pub centroid: Vector3,
    /// Covariance eigenvalues, ascending.
    pub eigenvalues: [f64; 3],
    /// Unit eigenvector of the smallest eigenvalue.
    pub normal: Vector3,
}

impl LocalPca {
    /// PCA of `points[idx]`; `None` for fewer than 3 points.
    pub fn of(points: &[Vector3], idx: impl Iterator<Item = usize> + Clone) -> Option<Self> {
        let mut n = 0usize;
        let mut c = Vector3::zeros();
        for i in idx.clone() {
            c += points[i];
            n += 1;
        }
        if n < 3 {
            return None;
        }
        c /= n as f64;
        let mut m = Matrix3::zeros();
        for i in idx {
            let d = points[i] - c;
            m += d * d.transpose();
        }
        m /= n as f64;
        let e = SymmetricEigen::new(m);
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| e.eigenvalues[a].total_cmp(&e.eigenvalues[b]));
        let ev = order.map(|k| e.eigenvalues[k].max(0.0));
        let normal = e.eigenvectors.column(order[0]).into_owned();
        Some(Self {
            centroid: c,
            eigenvalues: ev,
            normal: normal.normalize(),
        })
    }

    /// Surface variation `λ₀ / (λ₀ + λ₁ + λ₂)` (Pauly et al.), PCL's curvature estimate:
    /// 0 on a plane, 1/3 for isotropic scatter.
    pub fn curvature(&self) -> f64 {
        let s: f64 = self.eigenvalues.iter().sum();
        if s <= 0.0 {
            0.0
        } else {
            self.eigenvalues[0] / s
        }
    }
}

/// A 3-D k-d tree over positions.
pub fn tree(points: &[Vector3]) -> ImmutableKdTree<f64, 3> {
    let pts: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
    ImmutableKdTree::new_from_slice(&pts)
}

/// Estimates unit normals from the `k` nearest neighbours (each point included) and orients
/// them; the cloud's previous normals, if any, are replaced.
pub fn estimate_normals(
    cloud: &PointCloud,
    k: usize,
    orientation: Orientation,
) -> Result<PointCloud, HftsError> {
    let pts = cloud.points();
    if k < 3 {
        return Err(HftsError::param("k", k, "needs at least 3 neighbours"));
    }
    if pts.len() < k {
        return Err(HftsError::TooFewPoints {
            what: cloud.name().to_string(),
            points: pts.len(),
            reason: "normal estimation needs at least k points",
        });
    }
    let (lo, hi) = crate::cloud::bounds(pts);
    let diag = (hi - lo).norm();
    let all = LocalPca::of(pts, 0..pts.len()).ok_or(HftsError::Degenerate {
        what: cloud.name().to_string(),
        reason: "fewer than 3 points",
    })?;
    if diag <= 0.0 || all.eigenvalues[1] <= 1e-18 * diag * diag {
        return Err(HftsError::Degenerate {
            what: cloud.name().to_string(),
            reason: "all points are on one line or at one spot",
        });
    }
    let t = tree(pts);
    let kk = NonZero::new(k).expect("k >= 3");
    let mut nbrs: Vec<Vec<u32>> = Vec::with_capacity(pts.len());
    let mut normals: Vec<Vector3> = Vec::with_capacity(pts.len());
    for p in pts {
        let nn = t.nearest_n::<SquaredEuclidean>(&[p.x, p.y, p.z], kk);
        let idx: Vec<u32> = nn.iter().map(|n| n.item as u32).collect();
        let pca = LocalPca::of(pts, idx.iter().map(|&i| i as usize));
        // Collinear neighbourhoods (a scan line) fall back to the global plane's normal.
        let n = match pca {
            Some(l) if l.eigenvalues[1] > 1e-12 * l.eigenvalues[2].max(1e-300) => l.normal,
            _ => all.normal,
        };
        normals.push(n);
        nbrs.push(idx);
    }
    let target = match orientation {
        Orientation::Auto => cloud
            .sensor()
            .map(Orientation::Toward)
            .unwrap_or(Orientation::Outward),
        o => o,
    };
    match target {
        Orientation::Toward(s) => {
            for (n, p) in normals.iter_mut().zip(pts) {
                if n.dot(&(s - p)) < 0.0 {
                    *n = -*n;
                }
            }
        }
        _ => orient_outward(pts, &nbrs, &mut normals),
    }
    cloud.clone().with_normals(normals)
}

/// Hoppe's propagation along a minimum spanning tree of the symmetric k-NN graph.
fn orient_outward(pts: &[Vector3], nbrs: &[Vec<u32>], normals: &mut [Vector3]) {
    let n = pts.len();
    // Symmetrise the k-NN graph.
    let mut adj: Vec<Vec<u32>> = nbrs.to_vec();
    for (i, l) in nbrs.iter().enumerate() {
        for &j in l {
            if j as usize != i && !nbrs[j as usize].contains(&(i as u32)) {
                adj[j as usize].push(i as u32);
            }
        }
    }
    let c = pts.iter().sum::<Vector3>() / n as f64;
    let mut done = vec![false; n];
    // Seeds in order of decreasing distance from the centroid: the farthest point of each
    // connected part is on its convex hull, where "away from the centroid" is outward.
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        (pts[b] - c)
            .norm_squared()
            .total_cmp(&(pts[a] - c).norm_squared())
            .then(a.cmp(&b))
    });
    let mut heap: BinaryHeap<(Reverse<u64>, u32, u32)> = BinaryHeap::new();
    for &s in &order {
        if done[s] {
            continue;
        }
        if normals[s].dot(&(pts[s] - c)) < 0.0 {
            normals[s] = -normals[s];
        }
        done[s] = true;
        let push = |heap: &mut BinaryHeap<_>, i: usize, normals: &[Vector3], done: &[bool]| {
            for &j in &adj[i] {
                if !done[j as usize] {
                    let w = 1.0 - normals[i].dot(&normals[j as usize]).abs();
                    // Weights in [0, 1] as ordered integers: deterministic ties.
                    let key = (w.clamp(0.0, 1.0) * 1e15) as u64;
                    heap.push((Reverse(key), j, i as u32));
                }
            }
        };
        push(&mut heap, s, normals, &done);
        while let Some((_, j, from)) = heap.pop() {
            let j = j as usize;
            if done[j] {
                continue;
            }
            if normals[j].dot(&normals[from as usize]) < 0.0 {
                normals[j] = -normals[j];
            }
            done[j] = true;
            push(&mut heap, j, normals, &done);
        }
    }
}
