//! The object as a hand needs it, prepared once per plan: a signed distance to its surface for
//! the realisation's penetration term, and — when the mesh is known — the exact signed distance
//! and surface normals for acceptance.
//!
//! Two distances are offered:
//! - [`ObjectModel::local_distance`]: the distance to the local tangent plane of the nearest
//!   surface sample (a k-d tree over the cloud, or over the mesh sampled densely), blending to
//!   the Euclidean distance away from the surface. Fast (one nearest-neighbour query) and smooth
//!   enough for Gauss–Newton steps; what the optimisation uses.
//! - [`ObjectModel::distance`]: with a mesh, the exact signed distance to the triangles (parry's
//!   BVH projection; inside/outside from the oriented mesh's pseudo-normals); without one, the
//!   local distance. What acceptance uses.
//!
//! Signs: positive outside, negative inside; normals point outward.

use crate::HandError;
use crate::collision::ObjectMesh;
use hfts::{PointCloud, Vector3};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::query::PointQuery;
use rand::SeedableRng;
use rayon::prelude::*;
use std::num::NonZero;

/// Most surface samples [`ObjectModel::from_mesh`] draws.
pub const MAX_SAMPLES: usize = 10_000_000;

/// Cells per block side of the distance lattice.
const B: usize = 8;

/// Blocks farther than this (plus their half-diagonal) from the surface keep only their
/// centre's distance, continued linearly: no point in them is within 4 mm of the surface, more
/// than every clearance and tolerance of the realisation (at most 3 mm).
const NEAR: f64 = 0.004;

/// Within this of the surface (by the linear continuation), [`ObjectModel::pad_distance`] asks
/// the nearest sample instead.
const EXACT_WITHIN: f64 = 0.02;

/// Most candidates a lattice sub-block scans directly; beyond, one k-d query per point.
const MAX_CANDIDATES: usize = 1500;

/// The sample distance on a regular lattice, filled a block at a time on first use (blocks are
/// `OnceLock`s: threads share them, and every value is a pure function of the lattice point,
/// so results do not depend on who filled a block).
struct Field {
    origin: Vector3,
    cell: f64,
    /// 1 / `cell`.
    inv_cell: f64,
    /// Cells per axis (`dims` × B).
    cells: [f64; 3],
    /// Blocks per axis.
    dims: [usize; 3],
    blocks: Vec<std::sync::OnceLock<Block>>,
    /// Bounding box of the samples.
    lo: Vector3,
    hi: Vector3,
}

/// A block of the lattice.
enum Block {
    /// Values at its (B + 1)³ lattice points.
    Near(Box<[f32]>),
    /// Farther from the surface than its own size: the sample distance at its centre `c`,
    /// continued linearly along that sample's normal.
    Far { c: Vector3, d: f64, n: Vector3 },
}

/// A point's place in the lattice ([`ObjectModel::lookup`]).
pub(crate) enum Lookup<'a> {
    Beyond,
    /// In a far block: the linear continuation's value and normal.
    Far(f64, &'a Vector3),
    /// In a near block's cell: its corner values (x, then y, then z slowest to fastest:
    /// index 4i + 2j + k) and the position in the cell (each in [0, 1)).
    Near {
        corners: [f64; 8],
        t: [f64; 3],
    },
}

/// Trilinear interpolation of a cell's corner values (`Lookup::Near`'s order).
#[inline]
fn trilinear(c: &[f64; 8], t: &[f64; 3]) -> f64 {
    let c00 = c[0] + t[2] * (c[1] - c[0]);
    let c01 = c[2] + t[2] * (c[3] - c[2]);
    let c10 = c[4] + t[2] * (c[5] - c[4]);
    let c11 = c[6] + t[2] * (c[7] - c[6]);
    let c0 = c00 + t[1] * (c01 - c00);
    let c1 = c10 + t[1] * (c11 - c10);
    c0 + t[0] * (c1 - c0)
}

/// An object prepared for a hand (see the module docs).
pub struct ObjectModel {
    field: Field,
    samples: Vec<Vector3>,
    normals: Vec<Vector3>,
    /// Over the samples relative to `origin`, in f32 (sub-micrometre at object sizes; half the
    /// query time of f64).
    tree: ImmutableKdTree<f32, 3>,
    /// The tree's points (the samples relative to `origin`, in f32), by index.
    points_f32: Vec<[f32; 3]>,
    /// Where the tree's coordinates start.
    origin: Vector3,
    /// Mean spacing of the samples.
    spacing: f64,
    /// The exact mesh (input frame and units), when known.
    exact: Option<ObjectMesh>,
    name: String,
    centroid: Vector3,
    extent: f64,
    /// Unique to this preparation (clones share it: their contents are the same), so a memo
    /// keyed by it never answers for another object ([`ObjectModel::id`]).
    id: u64,
}

/// The next [`ObjectModel::id`].
static NEXT_OBJECT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

impl std::fmt::Debug for ObjectModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ObjectModel")
            .field("name", &self.name)
            .field("samples", &self.samples.len())
            .field("spacing", &self.spacing)
            .field("exact", &self.exact.is_some())
            .finish()
    }
}

fn bad(name: &str, reason: impl Into<String>) -> HandError {
    HandError::BadObject {
        name: name.to_string(),
        reason: reason.into(),
    }
}

impl ObjectModel {
    /// From a point cloud with outward normals (a scan: the local distance is all there is).
    pub fn from_cloud(cloud: &PointCloud) -> Result<Self, HandError> {
        let normals = cloud.normals().ok_or_else(|| {
            bad(
                cloud.name(),
                "the cloud has no normals (estimate them first)",
            )
        })?;
        Self::from_samples(
            cloud.name().to_string(),
            cloud.points().to_vec(),
            normals.to_vec(),
            None,
        )
    }

    /// From a mesh (`grasp-mesh`, repaired and oriented outward; input frame and units): the
    /// exact surface, and `samples` area-uniform surface samples (seeded) for the local
    /// distance — about one per square millimetre is plenty for fingertip-sized features.
    pub fn from_mesh(
        mesh: &grasp_mesh::Mesh,
        samples: usize,
        seed: u64,
    ) -> Result<Self, HandError> {
        let name = mesh.name().to_string();
        if !(4..=MAX_SAMPLES).contains(&samples) {
            return Err(bad(
                &name,
                format!("{samples} surface samples: need 4 to {MAX_SAMPLES}"),
            ));
        }
        let t = mesh.transform();
        let verts: Vec<Vector3> = mesh.vertices().iter().map(|v| t.to_input(v)).collect();
        let exact = ObjectMesh::new(verts, mesh.faces().to_vec())
            .ok_or_else(|| bad(&name, "the mesh cannot be oriented for exact checks"))?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (pts, ns): (Vec<Vector3>, Vec<Vector3>) = mesh
            .sample_surface(&mut rng, samples)
            .into_iter()
            .map(|(p, n)| (t.to_input(&p), n))
            .unzip();
        Self::from_samples(name, pts, ns, Some(exact))
    }

    fn from_samples(
        name: String,
        samples: Vec<Vector3>,
        normals: Vec<Vector3>,
        exact: Option<ObjectMesh>,
    ) -> Result<Self, HandError> {
        if samples.len() < 4 || samples.len() != normals.len() {
            return Err(bad(
                &name,
                format!("{} surface points: too few", samples.len()),
            ));
        }
        if let Some(i) = samples
            .iter()
            .chain(&normals)
            .position(|v| !v.iter().all(|x| x.is_finite()))
        {
            return Err(bad(&name, format!("surface point {i} is not finite")));
        }
        let normals: Vec<Vector3> = normals
            .iter()
            .map(|n| {
                let l = n.norm();
                if l > 0.0 { n / l } else { Vector3::z() }
            })
            .collect();
        let centroid = samples.iter().sum::<Vector3>() / samples.len() as f64;
        let origin = centroid;
        let rel = |p: &Vector3| -> [f32; 3] {
            let d = p - origin;
            [d.x as f32, d.y as f32, d.z as f32]
        };
        let arr: Vec<[f32; 3]> = samples.iter().map(rel).collect();
        let tree = ImmutableKdTree::new_from_slice(&arr);
        let extent = samples
            .iter()
            .map(|p| (p - centroid).norm())
            .fold(0.0, f64::max);
        if !(extent > 0.0 && extent.is_finite()) {
            return Err(bad(&name, "all surface points coincide"));
        }
        // Mean nearest-neighbour spacing over a deterministic subset.
        let step = (samples.len() / 256).max(1);
        let (mut sum, mut n) = (0.0, 0usize);
        for p in samples.iter().step_by(step) {
            let nn = tree.nearest_n::<SquaredEuclidean>(&rel(p), NonZero::new(2).unwrap());
            if let Some(d) = nn.get(1) {
                sum += (d.distance as f64).sqrt();
                n += 1;
            }
        }
        let spacing = if n > 0 {
            (sum / n as f64).max(1e-6)
        } else {
            1e-3
        };
        // The lattice: cells of 1.5 mm (coarser for large objects: at most 2¹⁸ blocks), over the
        // bounding box grown by 3 cm (beyond it the samples are queried directly).
        let (mut lo, mut hi) = (samples[0], samples[0]);
        for p in &samples {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let margin = 0.03f64.max(0.1 * extent);
        lo -= Vector3::repeat(margin);
        hi += Vector3::repeat(margin);
        let size = hi - lo;
        let mut cell = 0.0015f64.max(spacing);
        while (0..3)
            .map(|a| (size[a] / (cell * B as f64)).ceil())
            .product::<f64>()
            > (1u64 << 18) as f64
        {
            cell *= 1.25;
        }
        let dims = [0, 1, 2].map(|a| ((size[a] / (cell * B as f64)).ceil() as usize).max(1));
        let field = Field {
            origin: lo,
            cell,
            inv_cell: 1.0 / cell,
            cells: dims.map(|d| (d * B) as f64),
            dims,
            lo: lo + Vector3::repeat(margin),
            hi: hi - Vector3::repeat(margin),
            blocks: (0..dims[0] * dims[1] * dims[2])
                .map(|_| std::sync::OnceLock::new())
                .collect(),
        };
        let model = Self {
            field,
            samples,
            normals,
            tree,
            points_f32: arr,
            origin,
            spacing,
            exact,
            name,
            centroid,
            extent,
            id: NEXT_OBJECT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        };
        // Fill the lattice now, on every thread: a block's values depend on the samples only,
        // so the result is the same whatever the thread count, and no planning attempt pays
        // for the blocks the first attempts would otherwise fill.
        let [_, d1, d2] = model.field.dims;
        (0..model.field.blocks.len())
            .into_par_iter()
            .with_min_len(8)
            .for_each(|id| {
                model.block([id / (d1 * d2), (id / d2) % d1, id % d2]);
            });
        Ok(model)
    }

    /// The object's name (file stem or cloud name).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Whether the exact mesh is known.
    pub fn has_mesh(&self) -> bool {
        self.exact.is_some()
    }

    /// An identifier unique to this preparation of an object (shared by its clones, which
    /// hold the same contents): what memos of results on the object are keyed by.
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Mean spacing of the surface samples.
    pub fn spacing(&self) -> f64 {
        self.spacing
    }

    /// Centroid of the surface samples.
    pub fn centroid(&self) -> Vector3 {
        self.centroid
    }

    /// Largest distance of a surface sample from the centroid.
    pub fn extent(&self) -> f64 {
        self.extent
    }

    /// The surface samples (the cloud's points, or the mesh's samples).
    pub fn samples(&self) -> &[Vector3] {
        &self.samples
    }

    /// The exact mesh for [`crate::collision::CollisionModel::hits_mesh`], when known.
    pub fn mesh(&self) -> Option<&ObjectMesh> {
        self.exact.as_ref()
    }

    /// Where `p` falls in the lattice: beyond it, in a far block, or in a near block's cell
    /// (its eight corner values and the position in it).
    #[inline]
    pub(crate) fn lookup(&self, p: &Vector3) -> Lookup<'_> {
        let f = &self.field;
        let u = (p - f.origin) * f.inv_cell;
        if !(0..3).all(|a| u[a] >= 0.0 && u[a] < f.cells[a]) {
            return Lookup::Beyond;
        }
        // `u` is non-negative here: truncation is the floor (without a libm call).
        let c = [0, 1, 2].map(|a| (u[a] as usize).min(f.dims[a] * B - 1));
        let b = [0, 1, 2].map(|a| c[a] / B);
        let block = match self.block(b) {
            Block::Near(v) => v,
            Block::Far { c, d, n } => return Lookup::Far(*d + (p - c).dot(n), n),
        };
        let l = [0, 1, 2].map(|a| c[a] - b[a] * B);
        const S: usize = B + 1;
        let base = (l[0] * S + l[1]) * S + l[2];
        let v = &block[base..base + S * S + S + 2];
        Lookup::Near {
            corners: [
                v[0],
                v[1],
                v[S],
                v[S + 1],
                v[S * S],
                v[S * S + 1],
                v[S * S + S],
                v[S * S + S + 1],
            ]
            .map(f64::from),
            t: [0, 1, 2].map(|a| u[a] - c[a] as f64),
        }
    }

    /// Local signed distance of `p` and its gradient: [`ObjectModel::sample_distance`] on a
    /// lattice (1.5 mm cells for fingertip-sized objects), trilinearly interpolated, filled
    /// when the object is prepared; beyond the lattice (3 cm or more outside the samples' box) the distance to that
    /// box. A non-finite `p` gives a NaN distance.
    pub fn local_distance(&self, p: &Vector3) -> (f64, Vector3) {
        let look = self.lookup(p);
        (self.value_at(p, &look), self.normal_at(p, &look))
    }

    /// The value of [`ObjectModel::local_distance`] alone (the same number, bit for bit),
    /// without its gradient: what culling tests and penetration checks ask of most points.
    #[inline]
    pub fn local_value(&self, p: &Vector3) -> f64 {
        self.value_at(p, &self.lookup(p))
    }

    /// [`ObjectModel::local_value`] at `p` from its lattice lookup: callers that need the
    /// normal only for some points keep the lookup and ask [`ObjectModel::normal_at`] later
    /// (one lookup per point).
    #[inline]
    pub(crate) fn value_at(&self, p: &Vector3, look: &Lookup<'_>) -> f64 {
        match look {
            Lookup::Beyond => {
                let f = &self.field;
                (p - p.sup(&f.lo).inf(&f.hi)).norm()
            }
            Lookup::Far(d, _) => *d,
            Lookup::Near { corners, t } => trilinear(corners, t),
        }
    }

    /// [`ObjectModel::local_distance`]'s normal at `p` from its lattice lookup.
    pub(crate) fn normal_at(&self, p: &Vector3, look: &Lookup<'_>) -> Vector3 {
        match look {
            Lookup::Beyond => {
                // Beyond the lattice (3 cm or more outside the samples' box): the direction
                // from the box, whose distance is a lower bound of the distance to the object.
                let f = &self.field;
                let d = p - p.sup(&f.lo).inf(&f.hi);
                let l = d.norm();
                if l > 0.0 { d / l } else { Vector3::z() }
            }
            Lookup::Far(_, n) => **n,
            Lookup::Near { corners: c, t } => {
                let [tx, ty, tz] = *t;
                // The interpolant's gradient (per cell; only its direction is returned).
                let dz = [c[1] - c[0], c[3] - c[2], c[5] - c[4], c[7] - c[6]];
                let c00 = c[0] + tz * dz[0];
                let c01 = c[2] + tz * dz[1];
                let c10 = c[4] + tz * dz[2];
                let c11 = c[6] + tz * dz[3];
                let c0 = c00 + ty * (c01 - c00);
                let c1 = c10 + ty * (c11 - c10);
                let g = Vector3::new(
                    c1 - c0,
                    (1.0 - tx) * (c01 - c00) + tx * (c11 - c10),
                    (1.0 - tx) * ((1.0 - ty) * dz[0] + ty * dz[1])
                        + tx * ((1.0 - ty) * dz[2] + ty * dz[3]),
                );
                let n = g.norm();
                if n > 1e-9 * self.field.cell {
                    g / n
                } else {
                    self.sample_distance(p).1
                }
            }
        }
    }

    /// [`ObjectModel::local_distance`] for the few points whose distance must stay accurate
    /// several millimetres off the surface (the pads while the realisation brings them in): in
    /// a far block, the linear continuation is a plane through the block's centre, poor within
    /// a couple of centimetres of a curved surface, so there the nearest sample is asked (one
    /// k-d tree query).
    pub fn pad_distance(&self, p: &Vector3) -> (f64, Vector3) {
        let (d, n) = self.local_distance(p);
        if d.abs() > NEAR && d.abs() < EXACT_WITHIN {
            self.sample_distance(p)
        } else {
            (d, n)
        }
    }

    /// The lattice values of block `b`, computed on first use.
    fn block(&self, b: [usize; 3]) -> &Block {
        let f = &self.field;
        let id = (b[0] * f.dims[1] + b[1]) * f.dims[2] + b[2];
        f.blocks[id].get_or_init(|| {
            let half = f.cell * B as f64 / 2.0;
            let c = f.origin
                + Vector3::new(b[0] as f64, b[1] as f64, b[2] as f64) * (2.0 * half)
                + Vector3::repeat(half);
            let (d, n) = self.sample_distance(&c);
            // Half-diagonal plus NEAR: no point of the block is within NEAR of the surface,
            // where the linear continuation stays beyond every margin the realiser uses.
            if d.abs() > 3f64.sqrt() * half + NEAR {
                return Block::Far { c, d, n };
            }
            Block::Near(self.fill_near(b).into_boxed_slice())
        })
    }

    /// The (B + 1)³ lattice values of a near block: [`ObjectModel::sample_distance`] at each
    /// lattice point, with the nearest samples found a sub-block at a time. For each of the
    /// block's 3 × 3 × 3 sub-blocks (3³ lattice points each) one k-d query at its centre `c`
    /// (nearest distance `r`) bounds every lattice point's nearest sample to the ball of radius
    /// `r + 2h` around `c` (`h` the sub-block's half-diagonal); one range query collects those
    /// samples and each lattice point takes the nearest of them, in the tree's own f32
    /// arithmetic. Same values as one k-d query per point (up to exact f32 ties between two
    /// samples; none on the test ellipsoid's 177,876 lattice values); the whole preparation with
    /// 6·10⁴ samples takes a quarter to a third less time than with one query per point;
    /// sub-blocks with more than [`MAX_CANDIDATES`]
    /// candidates query the tree per point.
    fn fill_near(&self, b: [usize; 3]) -> Vec<f32> {
        let f = &self.field;
        let n = B + 1;
        let mut out = vec![0.0f32; n * n * n];
        let lattice = |i: usize, j: usize, k: usize| -> Vector3 {
            f.origin
                + Vector3::new(
                    (b[0] * B + i) as f64,
                    (b[1] * B + j) as f64,
                    (b[2] * B + k) as f64,
                ) * f.cell
        };
        let rel = |p: &Vector3| -> [f32; 3] {
            let d = p - self.origin;
            [d.x as f32, d.y as f32, d.z as f32]
        };
        // Lattice indices per axis in thirds (B = 8: 0..=2, 3..=5, 6..=8): 27 sub-blocks of
        // 3³ points, 2 cells across (measured against halves and other candidate caps: the
        // smaller balls pay for the extra range queries).
        let thirds = [(0, 2), (3, 5), (6, B)];
        // The candidates as separate coordinate arrays, so that the distance loop vectorises.
        let (mut ids, mut xs, mut ys, mut zs) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut dist = Vec::new();
        for hx in thirds {
            for hy in thirds {
                for hz in thirds {
                    let lo = lattice(hx.0, hy.0, hz.0);
                    let hi = lattice(hx.1, hy.1, hz.1);
                    let c = (lo + hi) / 2.0;
                    let h = (hi - lo).norm() / 2.0;
                    let nn = self.tree.nearest_one::<SquaredEuclidean>(&rel(&c));
                    // Generous in f32 terms (coordinates are relative to the samples' centroid).
                    let radius = (nn.distance as f64).sqrt() + 2.0 * h + 1e-5;
                    let found = self
                        .tree
                        .within_unsorted::<SquaredEuclidean>(&rel(&c), (radius * radius) as f32);
                    // A candidate costs a few vectorised flops per point, a k-d query about a
                    // thousand candidates' worth.
                    let brute = found.len() <= MAX_CANDIDATES;
                    ids.clear();
                    xs.clear();
                    ys.clear();
                    zs.clear();
                    if brute {
                        for m in &found {
                            let a = self.points_f32[m.item as usize];
                            ids.push(m.item as u32);
                            xs.push(a[0]);
                            ys.push(a[1]);
                            zs.push(a[2]);
                        }
                        dist.resize(ids.len(), 0.0f32);
                    }
                    for i in hx.0..=hx.1 {
                        for j in hy.0..=hy.1 {
                            for k in hz.0..=hz.1 {
                                let p = lattice(i, j, k);
                                let v = if brute && !ids.is_empty() {
                                    let q = rel(&p);
                                    for ((d, (&x, &y)), &z) in
                                        dist.iter_mut().zip(xs.iter().zip(&ys)).zip(&zs)
                                    {
                                        let d0 = q[0] - x;
                                        let d1 = q[1] - y;
                                        let d2 = q[2] - z;
                                        *d = d0 * d0 + d1 * d1 + d2 * d2;
                                    }
                                    let mut best = 0;
                                    for (t, &d) in dist.iter().enumerate() {
                                        if d < dist[best] {
                                            best = t;
                                        }
                                    }
                                    self.distance_from_sample(&p, ids[best] as usize).0
                                } else {
                                    self.sample_distance(&p).0
                                };
                                out[(i * n + j) * n + k] = v as f32;
                            }
                        }
                    }
                }
            }
        }
        out
    }

    /// Signed distance of `p` from the nearest surface sample's tangent plane and that
    /// sample's outward normal: the height over the plane near the surface, the Euclidean
    /// distance (signed by the side of the plane) farther than two sample spacings along it.
    pub fn sample_distance(&self, p: &Vector3) -> (f64, Vector3) {
        let d = p - self.origin;
        let nn = self
            .tree
            .nearest_one::<SquaredEuclidean>(&[d.x as f32, d.y as f32, d.z as f32]);
        self.distance_from_sample(p, nn.item as usize)
    }

    /// [`ObjectModel::sample_distance`] given the nearest sample `i`.
    fn distance_from_sample(&self, p: &Vector3, i: usize) -> (f64, Vector3) {
        let n = self.normals[i];
        let d = p - self.samples[i];
        let h = d.dot(&n);
        let t2 = (d.norm_squared() - h * h).max(0.0);
        let slack = 2.0 * self.spacing;
        let extra = (t2.sqrt() - slack).max(0.0);
        let mag = (h * h + extra * extra).sqrt();
        (if h < 0.0 { -mag } else { mag }, n)
    }

    /// Signed distance of `p` to the surface, the nearest surface point and its outward normal:
    /// exact with a mesh, the local distance (nearest sample) without.
    pub fn distance(&self, p: &Vector3) -> (f64, Vector3, Vector3) {
        match &self.exact {
            Some(e) => {
                let q = PVec::new(p.x, p.y, p.z);
                let (proj, _) = e.solid.project_local_point_and_get_feature(q);
                let s = Vector3::new(proj.point.x, proj.point.y, proj.point.z);
                let d = (p - s).norm();
                let tri = e.solid.triangle(proj.subshape);
                let nv = (tri.b - tri.a).cross(tri.c - tri.a);
                let mut n = Vector3::new(nv.x, nv.y, nv.z);
                n = if n.norm() > 0.0 {
                    n.normalize()
                } else {
                    self.sample_distance(p).1
                };
                (if proj.is_inside { -d } else { d }, s, n)
            }
            None => {
                let (d, n) = self.sample_distance(p);
                (d, p - n * d, n)
            }
        }
    }

    /// Surface samples within `r` of `c` (indices into [`ObjectModel::samples`]).
    pub fn samples_within(&self, c: &Vector3, r: f64) -> Vec<usize> {
        let d = c - self.origin;
        self.tree
            .within_unsorted::<SquaredEuclidean>(
                &[d.x as f32, d.y as f32, d.z as f32],
                (r * r) as f32,
            )
            .into_iter()
            .map(|n| n.item as usize)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sub-block fill gives the values of one k-d query per lattice point (up to exact f32
    /// ties between two samples), on every near block of an ellipsoid's lattice.
    #[test]
    fn near_blocks_equal_one_query_per_point() {
        let mesh = grasp_mesh::shapes::ellipsoid([0.05, 0.03, 0.02], 30, 40).unwrap();
        let m = ObjectModel::from_mesh(&mesh, 20_000, 3).unwrap();
        let f = &m.field;
        let (mut near, mut values, mut differ) = (0usize, 0usize, 0usize);
        for bx in 0..f.dims[0] {
            for by in 0..f.dims[1] {
                for bz in 0..f.dims[2] {
                    let Block::Near(v) = m.block([bx, by, bz]) else {
                        continue;
                    };
                    near += 1;
                    let n = B + 1;
                    for i in 0..n {
                        for j in 0..n {
                            for k in 0..n {
                                let p = f.origin
                                    + Vector3::new(
                                        (bx * B + i) as f64,
                                        (by * B + j) as f64,
                                        (bz * B + k) as f64,
                                    ) * f.cell;
                                let want = m.sample_distance(&p).0 as f32;
                                values += 1;
                                if v[(i * n + j) * n + k] != want {
                                    differ += 1;
                                }
                            }
                        }
                    }
                }
            }
        }
        assert!(near > 50, "{near} near blocks");
        assert!(
            differ * 10_000 <= values,
            "{differ} of {values} lattice values differ"
        );
    }

    /// `local_value` is `local_distance`'s value bit for bit, inside near and far blocks and
    /// beyond the lattice.
    #[test]
    fn local_value_is_the_local_distance() {
        let mesh = grasp_mesh::shapes::ellipsoid([0.05, 0.03, 0.02], 30, 40).unwrap();
        let m = ObjectModel::from_mesh(&mesh, 20_000, 3).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (mut inside, mut beyond) = (0, 0);
        for _ in 0..20_000 {
            let p = Vector3::new(
                rand::Rng::random_range(&mut rng, -0.12..0.12),
                rand::Rng::random_range(&mut rng, -0.1..0.1),
                rand::Rng::random_range(&mut rng, -0.1..0.1),
            );
            let (d, _) = m.local_distance(&p);
            assert_eq!(m.local_value(&p).to_bits(), d.to_bits(), "at {p:?}");
            if d < 0.0 {
                inside += 1;
            }
            if d > 0.04 {
                beyond += 1;
            }
        }
        assert!(
            inside > 100 && beyond > 100,
            "{inside} inside, {beyond} beyond"
        );
        assert!(m.local_value(&Vector3::new(f64::NAN, 0.0, 0.0)).is_nan());
    }
}
