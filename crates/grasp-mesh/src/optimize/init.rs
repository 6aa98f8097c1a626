//! Initialisations: random faces, k-means of `(δ, n)`, B's heuristic cluster combinations.

use super::objective::LevelObjective;
use super::*;
use crate::{Mesh, MeshError};
use rand::Rng;
/// `m` distinct faces of `mesh`, uniformly (all of its faces when it has fewer than `m`).
pub fn random_faces<R: Rng + ?Sized>(mesh: &Mesh, m: usize, rng: &mut R) -> Vec<u32> {
    let n = mesh.face_count() as u32;
    let mut out: Vec<u32> = Vec::with_capacity(m);
    while out.len() < m.min(n as usize) {
        let f = rng.random_range(0..n);
        if !out.contains(&f) {
            out.push(f);
        }
    }
    out
}

/// k-means (k-means++ seeding, Lloyd iterations) of the faces' `(δ, n)` ∈ R⁶. Returns the
/// cluster of every face.
pub fn kmeans_faces<R: Rng + ?Sized>(mesh: &Mesh, k: usize, rng: &mut R) -> Vec<usize> {
    let pts: Vec<[f64; 6]> = mesh
        .midpoints()
        .iter()
        .zip(mesh.normals())
        .map(|(a, b)| [a.x, a.y, a.z, b.x, b.y, b.z])
        .collect();
    let d2 = |a: &[f64; 6], b: &[f64; 6]| (0..6).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>();
    let k = k.min(pts.len()).max(1);
    let mut centres = vec![pts[rng.random_range(0..pts.len())]];
    while centres.len() < k {
        let w: Vec<f64> = pts
            .iter()
            .map(|p| {
                centres
                    .iter()
                    .map(|c| d2(p, c))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        let total: f64 = w.iter().sum();
        let mut t = rng.random::<f64>() * total;
        let mut pick = pts.len() - 1;
        for (i, wi) in w.iter().enumerate() {
            t -= wi;
            if t <= 0.0 {
                pick = i;
                break;
            }
        }
        centres.push(pts[pick]);
    }
    let mut assign = vec![0usize; pts.len()];
    for _ in 0..100 {
        let mut changed = false;
        for (i, p) in pts.iter().enumerate() {
            let best = (0..k)
                .min_by(|&a, &b| d2(p, &centres[a]).total_cmp(&d2(p, &centres[b])))
                .unwrap_or(0);
            if best != assign[i] {
                assign[i] = best;
                changed = true;
            }
        }
        for (c, centre) in centres.iter_mut().enumerate() {
            let members: Vec<&[f64; 6]> = pts
                .iter()
                .zip(&assign)
                .filter(|(_, a)| **a == c)
                .map(|(p, _)| p)
                .collect();
            if !members.is_empty() {
                for d in 0..6 {
                    centre[d] = members.iter().map(|p| p[d]).sum::<f64>() / members.len() as f64;
                }
            }
        }
        if !changed {
            break;
        }
    }
    assign
}

/// Most grasps [`heuristic_inits`] evaluates per combination of clusters: beyond it, that many
/// seeded random tuples of the combination's product stand in for the exhaustive search (five
/// contacts over clusters of 20 faces would otherwise be 3.2 million evaluations per
/// combination).
pub const HEURISTIC_PRODUCT_CAP: usize = 20_000;

/// The heuristic initialisation of B §5.6: k-means (k clusters, B: 6) on the top level's
/// `(δ, n)`, and for every combination of m clusters the best grasp (by θ) with one face from
/// each cluster — exhaustively while the combination's product has at most
/// [`HEURISTIC_PRODUCT_CAP`] grasps, else the best of that many seeded random ones (our cap;
/// B's meshes were small enough not to need one). `m` contacts need `k ≥ m` clusters.
pub fn heuristic_inits<R: Rng + ?Sized>(
    mesh: &Mesh,
    params: &PlanParams,
    k: usize,
    rng: &mut R,
) -> Result<Vec<Vec<u32>>, MeshError> {
    let m = params.contacts;
    if m == 0 || k < m || k > 64 {
        return Err(MeshError::InvalidParameter {
            name: "clusters",
            value: format!("{k} for {m} contacts"),
            reason: "the heuristic initialisation needs at least as many clusters as contacts (and at most 64)",
        });
    }
    let assign = kmeans_faces(mesh, k, rng);
    let clusters: Vec<Vec<u32>> = (0..k)
        .map(|c| {
            (0..mesh.face_count() as u32)
                .filter(|&f| assign[f as usize] == c)
                .collect()
        })
        .collect();
    let mut obj = LevelObjective::new(mesh, *params)?;
    let mut out = Vec::new();
    let mut combo: Vec<usize> = (0..m).collect();
    loop {
        if combo.iter().all(|&c| !clusters[c].is_empty()) {
            let product = combo
                .iter()
                .try_fold(1usize, |acc, &c| acc.checked_mul(clusters[c].len()));
            let mut best: Option<(f64, Vec<u32>)> = None;
            let mut cand = vec![0u32; m];
            let mut consider = |cand: &[u32], best: &mut Option<(f64, Vec<u32>)>| {
                let v = obj.value_unchecked(cand).theta;
                if best.as_ref().is_none_or(|b| v > b.0) {
                    *best = Some((v, cand.to_vec()));
                }
            };
            if product.is_some_and(|p| p <= HEURISTIC_PRODUCT_CAP) {
                let mut idx = vec![0usize; m];
                'p: loop {
                    for i in 0..m {
                        cand[i] = clusters[combo[i]][idx[i]];
                    }
                    consider(&cand, &mut best);
                    let mut j = 0;
                    loop {
                        idx[j] += 1;
                        if idx[j] < clusters[combo[j]].len() {
                            break;
                        }
                        idx[j] = 0;
                        j += 1;
                        if j == m {
                            break 'p;
                        }
                    }
                }
            } else {
                for _ in 0..HEURISTIC_PRODUCT_CAP {
                    for i in 0..m {
                        let c = &clusters[combo[i]];
                        cand[i] = c[rng.random_range(0..c.len())];
                    }
                    consider(&cand, &mut best);
                }
            }
            if let Some((_, g)) = best {
                out.push(g);
            }
        }
        // Next combination of m out of k.
        let mut i = m;
        loop {
            if i == 0 {
                return Ok(out);
            }
            i -= 1;
            if combo[i] < k - m + i {
                combo[i] += 1;
                for j in i + 1..m {
                    combo[j] = combo[j - 1] + 1;
                }
                break;
            }
        }
    }
}
