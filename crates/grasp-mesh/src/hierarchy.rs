//! The coarsening hierarchy of B §4.2: quadric-error-metric edge collapse (Garland–Heckbert, as
//! implemented by meshoptimizer's simplifier) to level sizes `|F_l| = |F_0| γ^l`, `|F_0| γ^u = o`,
//! and the 6-D face matching of B §4.4 (Eq. 5) with a k-d tree.

use crate::{Mesh, MeshError, Vector3};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use serde::{Deserialize, Serialize};

/// Level sizes. `Default` is the paper's: 100 faces on top, 4 coarsenings (5 levels).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct HierarchyParams {
    /// Faces of the coarsest level, `o`.
    pub top_faces: usize,
    /// Number of coarsening steps, `u` (0 = the original mesh only).
    pub coarsenings: usize,
}

impl Default for HierarchyParams {
    fn default() -> Self {
        Self {
            top_faces: 100,
            coarsenings: 4,
        }
    }
}

/// Meshes `F_0` (the input) … `F_u` (coarsest), all in `F_0`'s normalised frame, with one k-d
/// tree over `(δ, n)` per level for the extension step.
pub struct Hierarchy {
    levels: Vec<Mesh>,
    trees: Vec<ImmutableKdTree<f64, 6>>,
}

fn key(m: &Vector3, n: &Vector3) -> [f64; 6] {
    [m.x, m.y, m.z, n.x, n.y, n.z]
}

impl Hierarchy {
    /// Builds the hierarchy. Each level is simplified from the previous one. meshoptimizer's
    /// simplifier preserves topology and may stop above the target on meshes with many
    /// components or holes; the level then gets one more attempt with pruning of small
    /// components, and as a last resort the "sloppy" (vertex-clustering) simplifier, which is
    /// not QEM — `Hierarchy::sloppy_levels` reports how often that happened.
    pub fn build(mesh: &Mesh, params: &HierarchyParams) -> Result<Self, MeshError> {
        if params.top_faces < 4 {
            return Err(MeshError::InvalidParameter {
                name: "top_faces",
                value: params.top_faces.to_string(),
                reason: "must be ≥ 4",
            });
        }
        let f0 = mesh.face_count() as f64;
        let gamma = if params.coarsenings == 0 {
            1.0
        } else {
            (params.top_faces as f64 / f0)
                .min(1.0)
                .powf(1.0 / params.coarsenings as f64)
        };
        let mut levels = vec![mesh.clone()];
        for l in 1..=params.coarsenings {
            let target = ((f0 * gamma.powi(l as i32)).round() as usize)
                .max(params.top_faces.min(mesh.face_count()));
            let prev = &levels[l - 1];
            let next = simplify_to(prev, target, l)?;
            levels.push(next);
        }
        let trees = levels
            .iter()
            .map(|m| {
                let pts: Vec<[f64; 6]> = m
                    .midpoints()
                    .iter()
                    .zip(m.normals())
                    .map(|(a, b)| key(a, b))
                    .collect();
                ImmutableKdTree::new_from_slice(&pts)
            })
            .collect();
        Ok(Self { levels, trees })
    }

    /// Level `l` (0 = finest).
    pub fn level(&self, l: usize) -> &Mesh {
        &self.levels[l]
    }

    /// Number of levels (`u + 1`).
    pub fn len(&self) -> usize {
        self.levels.len()
    }

    /// Always false: a hierarchy has at least the input level.
    pub fn is_empty(&self) -> bool {
        self.levels.is_empty()
    }

    /// Face counts per level.
    pub fn face_counts(&self) -> Vec<usize> {
        self.levels.iter().map(Mesh::face_count).collect()
    }

    /// B Eq. 5: the face of level `l` nearest to face `f` of level `l + 1` in `(δ, n)` ∈ R⁶.
    pub fn extend(&self, l: usize, f: u32) -> u32 {
        let from = &self.levels[l + 1];
        let q = key(&from.midpoints()[f as usize], &from.normals()[f as usize]);
        self.trees[l].nearest_one::<SquaredEuclidean>(&q).item as u32
    }

    /// The face of level `l` nearest to a point and normal (normalised frame).
    pub fn nearest_face(&self, l: usize, p: &Vector3, n: &Vector3) -> u32 {
        self.trees[l]
            .nearest_one::<SquaredEuclidean>(&key(p, n))
            .item as u32
    }
}

/// One simplification of `mesh` to about `target` faces (QEM, same fallbacks as the hierarchy),
/// in `mesh`'s frame.
pub fn simplify_mesh(mesh: &Mesh, target: usize) -> Result<Mesh, MeshError> {
    simplify_to(mesh, target, 1)
}

fn simplify_to(prev: &Mesh, target: usize, level: usize) -> Result<Mesh, MeshError> {
    use meshopt::{SimplifyOptions, VertexDataAdapter};
    let pos: Vec<f32> = prev
        .vertices()
        .iter()
        .flat_map(|v| [v.x as f32, v.y as f32, v.z as f32])
        .collect();
    let bytes: Vec<u8> = pos.iter().flat_map(|x| x.to_le_bytes()).collect();
    let adapter =
        VertexDataAdapter::new(&bytes, 12, 0).map_err(|e| MeshError::InvalidParameter {
            name: "vertices",
            value: format!("{e:?}"),
            reason: "meshoptimizer rejected the vertex buffer",
        })?;
    let idx: Vec<u32> = prev.faces().iter().flatten().copied().collect();
    let mut out = meshopt::simplify(&idx, &adapter, target * 3, 1.0, SimplifyOptions::None, None);
    if out.len() / 3 > target + target / 5 {
        out = meshopt::simplify(
            &idx,
            &adapter,
            target * 3,
            1.0,
            SimplifyOptions::Prune,
            None,
        );
    }
    if out.len() / 3 > target + target / 5 {
        out = meshopt::simplify_sloppy(&idx, &adapter, target * 3, 1.0, None);
    }
    // Compact the vertex buffer and drop faces that collapsed.
    let mut remap = vec![u32::MAX; prev.vertices().len()];
    let mut verts = Vec::new();
    let mut faces = Vec::with_capacity(out.len() / 3);
    for t in out.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| prev.vertices()[i as usize]);
        if (b - a).cross(&(c - a)).norm() <= 1e-14 {
            continue;
        }
        let mut f = [0u32; 3];
        for k in 0..3 {
            let i = t[k] as usize;
            if remap[i] == u32::MAX {
                remap[i] = verts.len() as u32;
                verts.push(prev.vertices()[i]);
            }
            f[k] = remap[i];
        }
        faces.push(f);
    }
    if faces.len() < 4 {
        return Err(MeshError::Empty {
            path: prev.name().into(),
            reason: format!("simplification to level {level} left {} faces", faces.len()),
        });
    }
    Ok(Mesh::assemble(
        prev.name(),
        verts,
        faces,
        Some(*prev.transform()),
    ))
}
