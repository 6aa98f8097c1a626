//! A validated, repaired, normalised triangle mesh with face adjacency (B §4.1–4.3).

use crate::io::{RawMesh, read_raw};
use crate::{MeshError, MeshWarning, Vector3};
use rand::Rng;
use std::collections::HashMap;
use std::path::Path;

/// The similarity transform of the paper's normalisation: `normalised = (input − centre) / scale`.
/// Centroid (area-weighted, of the surface) at the origin, farthest vertex at distance 1.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Normalisation {
    /// Surface centroid of the input mesh, in input units.
    pub centre: [f64; 3],
    /// Distance of the farthest vertex from the centre, in input units.
    pub scale: f64,
}

impl Normalisation {
    /// A point from the normalised frame back to the input frame.
    pub fn to_input(&self, p: &Vector3) -> Vector3 {
        p * self.scale + Vector3::from(self.centre)
    }

    /// A point from the input frame to the normalised frame.
    pub fn to_normalised(&self, p: &Vector3) -> Vector3 {
        (p - Vector3::from(self.centre)) / self.scale
    }
}

/// A triangle mesh in the normalised frame: vertices, faces wound counter-clockwise seen from
/// outside, per-face unit outward normals, midpoints and areas, and vertex-sharing face
/// adjacency.
#[derive(Debug, Clone)]
pub struct Mesh {
    name: String,
    vertices: Vec<Vector3>,
    faces: Vec<[u32; 3]>,
    normals: Vec<Vector3>,
    midpoints: Vec<Vector3>,
    areas: Vec<f64>,
    /// Faces sharing at least one vertex with face `f` (itself included): CSR.
    ring_offsets: Vec<u32>,
    ring: Vec<u32>,
    transform: Normalisation,
}

fn cross_area(a: &Vector3, b: &Vector3, c: &Vector3) -> (Vector3, f64) {
    let n = (b - a).cross(&(c - a));
    let len = n.norm();
    (n, 0.5 * len)
}

impl Mesh {
    /// Loads, validates, repairs and normalises a mesh file. Repairs are returned as warnings.
    pub fn load(path: &Path) -> Result<(Mesh, Vec<MeshWarning>), MeshError> {
        let raw = read_raw(path)?;
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("mesh")
            .to_string();
        Self::from_raw(&name, raw, path)
    }

    /// Loads, validates, repairs and normalises a mesh held in memory (`name` names it in
    /// errors and becomes its name).
    pub fn from_bytes(
        name: &str,
        bytes: &[u8],
        format: crate::io::MeshFormat,
    ) -> Result<(Mesh, Vec<MeshWarning>), MeshError> {
        let origin = Path::new(name);
        let raw = crate::io::read_raw_bytes(bytes, format, origin)?;
        Self::from_raw(name, raw, origin)
    }

    /// Builds a mesh from raw data (`origin` names the source in errors).
    pub fn from_raw(
        name: &str,
        raw: RawMesh,
        origin: &Path,
    ) -> Result<(Mesh, Vec<MeshWarning>), MeshError> {
        let path = origin.to_path_buf();
        let mut warnings = Vec::new();
        if let Some(vertex) = raw
            .positions
            .iter()
            .position(|p| p.iter().any(|x| !x.is_finite()))
        {
            return Err(MeshError::NonFinite { path, vertex });
        }
        // Work in coordinates scaled by a power of two (exact: the same bits as the input up to
        // the exponent) so that squares and cross products of huge or tiny coordinates neither
        // overflow nor underflow (areas of a mesh in 1e80 units used to be inf, its centre NaN).
        let s = pow2_scale(
            raw.positions
                .iter()
                .flatten()
                .fold(0.0f64, |m, x| m.max(x.abs())),
        );
        let positions: Vec<[f64; 3]> = raw.positions.iter().map(|p| p.map(|x| x / s)).collect();
        let nv = positions.len();
        let mut tris: Vec<[u32; 3]> = Vec::with_capacity(raw.polygons.len());
        let mut triangulated = 0;
        for (face, poly) in raw.polygons.iter().enumerate() {
            if let Some(&index) = poly.iter().find(|&&i| i as usize >= nv) {
                return Err(MeshError::IndexOutOfRange {
                    path,
                    face,
                    index,
                    vertices: nv,
                });
            }
            if poly.len() < 3 {
                continue;
            }
            if poly.len() > 3 {
                triangulated += 1;
            }
            for k in 1..poly.len() - 1 {
                tris.push([poly[0] as u32, poly[k] as u32, poly[k + 1] as u32]);
            }
        }
        if triangulated > 0 {
            warnings.push(MeshWarning::TriangulatedPolygons(triangulated));
        }
        if tris.is_empty() {
            return Err(MeshError::Empty {
                path,
                reason: "the file has no faces".into(),
            });
        }
        // Weld vertices on a grid of 1e-9 of the bounding-box diagonal.
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in &positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let diag =
            ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt();
        if !(diag > 0.0) {
            return Err(MeshError::Empty {
                path,
                reason: "all vertices coincide".into(),
            });
        }
        let offset = lo
            .iter()
            .zip(&hi)
            .map(|(a, b)| a.abs().max(b.abs()))
            .fold(0.0f64, f64::max);
        if offset > 1e6 * diag {
            let digits = (f64::EPSILON.log10().abs() - (offset / diag).log10()).max(0.0);
            warnings.push(MeshWarning::FarFromOrigin(digits.floor() as u32));
        }
        let cell = diag * 1e-9;
        let mut remap = vec![u32::MAX; nv];
        let mut welded: Vec<Vector3> = Vec::new();
        let mut grid: HashMap<[i64; 3], u32> = HashMap::new();
        let used: Vec<bool> = {
            let mut u = vec![false; nv];
            for t in &tris {
                for &i in t {
                    u[i as usize] = true;
                }
            }
            u
        };
        let unreferenced = used.iter().filter(|u| !**u).count();
        if unreferenced > 0 {
            warnings.push(MeshWarning::UnreferencedVertices(unreferenced));
        }
        for (i, p) in positions.iter().enumerate() {
            if !used[i] {
                continue;
            }
            // Relative to the box corner: at most 1e9 cells per axis, so the key never
            // saturates (absolute keys of a mesh translated to 2e9 units did, welding
            // unrelated vertices).
            let key = [
                ((p[0] - lo[0]) / cell).round() as i64,
                ((p[1] - lo[1]) / cell).round() as i64,
                ((p[2] - lo[2]) / cell).round() as i64,
            ];
            let id = *grid.entry(key).or_insert_with(|| {
                welded.push(Vector3::new(p[0], p[1], p[2]));
                (welded.len() - 1) as u32
            });
            remap[i] = id;
        }
        let merged = (nv - unreferenced) - welded.len();
        if merged > 0 {
            warnings.push(MeshWarning::WeldedVertices(merged));
        }
        // Drop degenerate and duplicate faces.
        let min_area = 1e-14 * diag * diag;
        let mut seen: HashMap<[u32; 3], ()> = HashMap::new();
        let (mut degenerate, mut duplicate) = (0, 0);
        let mut faces = Vec::with_capacity(tris.len());
        for t in &tris {
            let f = [
                remap[t[0] as usize],
                remap[t[1] as usize],
                remap[t[2] as usize],
            ];
            if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
                degenerate += 1;
                continue;
            }
            let (_, area) = cross_area(
                &welded[f[0] as usize],
                &welded[f[1] as usize],
                &welded[f[2] as usize],
            );
            if !(area > min_area) {
                degenerate += 1;
                continue;
            }
            let mut key = f;
            key.sort_unstable();
            if seen.insert(key, ()).is_some() {
                duplicate += 1;
                continue;
            }
            faces.push(f);
        }
        if degenerate > 0 {
            warnings.push(MeshWarning::DroppedDegenerateFaces(degenerate));
        }
        if duplicate > 0 {
            warnings.push(MeshWarning::DroppedDuplicateFaces(duplicate));
        }
        if faces.is_empty() {
            return Err(MeshError::Empty {
                path,
                reason: "every face is degenerate".into(),
            });
        }
        orient(&welded, &mut faces, &mut warnings);
        let mut mesh = Self::assemble(name, welded, faces, None);
        // Back to the input's units (exact: a power of two).
        mesh.transform.centre = mesh.transform.centre.map(|c| c * s);
        mesh.transform.scale *= s;
        if !(mesh.transform.scale.is_finite()
            && mesh.transform.centre.iter().all(|c| c.is_finite()))
        {
            return Err(MeshError::Empty {
                path,
                reason: "the mesh's size overflows in its units".into(),
            });
        }
        Ok((mesh, warnings))
    }

    /// Builds the derived data and normalises (unless `transform` is given, in which case the
    /// vertices are taken as already normalised by it).
    pub(crate) fn assemble(
        name: &str,
        mut vertices: Vec<Vector3>,
        faces: Vec<[u32; 3]>,
        transform: Option<Normalisation>,
    ) -> Mesh {
        let transform = transform.unwrap_or_else(|| {
            let (mut c, mut total) = (Vector3::zeros(), 0.0);
            for f in &faces {
                let (a, b, d) = (
                    &vertices[f[0] as usize],
                    &vertices[f[1] as usize],
                    &vertices[f[2] as usize],
                );
                let (_, area) = cross_area(a, b, d);
                c += (a + b + d) / 3.0 * area;
                total += area;
            }
            let c = if total > 0.0 {
                c / total
            } else {
                Vector3::zeros()
            };
            let scale = vertices
                .iter()
                .map(|v| (v - c).norm())
                .fold(0.0f64, f64::max)
                .max(f64::MIN_POSITIVE);
            let t = Normalisation {
                centre: [c.x, c.y, c.z],
                scale,
            };
            for v in vertices.iter_mut() {
                *v = t.to_normalised(v);
            }
            t
        });
        let mut normals = Vec::with_capacity(faces.len());
        let mut midpoints = Vec::with_capacity(faces.len());
        let mut areas = Vec::with_capacity(faces.len());
        for f in &faces {
            let (a, b, c) = (
                &vertices[f[0] as usize],
                &vertices[f[1] as usize],
                &vertices[f[2] as usize],
            );
            let (n, area) = cross_area(a, b, c);
            let len = n.norm();
            normals.push(if len > 0.0 { n / len } else { Vector3::z() });
            midpoints.push((a + b + c) / 3.0);
            areas.push(area);
        }
        // Vertex → faces, then face → faces sharing a vertex.
        let mut vf_count = vec![0u32; vertices.len() + 1];
        for f in &faces {
            for &v in f {
                vf_count[v as usize + 1] += 1;
            }
        }
        for i in 0..vertices.len() {
            vf_count[i + 1] += vf_count[i];
        }
        let mut vf = vec![0u32; vf_count[vertices.len()] as usize];
        let mut fill = vf_count.clone();
        for (fi, f) in faces.iter().enumerate() {
            for &v in f {
                vf[fill[v as usize] as usize] = fi as u32;
                fill[v as usize] += 1;
            }
        }
        let mut ring_offsets = Vec::with_capacity(faces.len() + 1);
        let mut ring = Vec::with_capacity(faces.len() * 13);
        ring_offsets.push(0);
        let mut scratch: Vec<u32> = Vec::new();
        for f in &faces {
            scratch.clear();
            for &v in f {
                scratch.extend_from_slice(
                    &vf[vf_count[v as usize] as usize..vf_count[v as usize + 1] as usize],
                );
            }
            scratch.sort_unstable();
            scratch.dedup();
            ring.extend_from_slice(&scratch);
            ring_offsets.push(ring.len() as u32);
        }
        Mesh {
            name: name.to_string(),
            vertices,
            faces,
            normals,
            midpoints,
            areas,
            ring_offsets,
            ring,
            transform,
        }
    }

    /// A mesh from vertices and triangles given in any frame (validated like a file).
    pub fn from_triangles(
        name: &str,
        vertices: &[[f64; 3]],
        faces: &[[u32; 3]],
    ) -> Result<(Mesh, Vec<MeshWarning>), MeshError> {
        let raw = RawMesh {
            positions: vertices.to_vec(),
            polygons: faces
                .iter()
                .map(|f| f.iter().map(|&i| i as u64).collect())
                .collect(),
        };
        Self::from_raw(name, raw, Path::new(name))
    }

    /// The mesh's name (file stem).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Vertices (normalised frame).
    pub fn vertices(&self) -> &[Vector3] {
        &self.vertices
    }
    /// Triangles.
    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }
    /// Number of faces.
    pub fn face_count(&self) -> usize {
        self.faces.len()
    }
    /// Unit outward face normals.
    pub fn normals(&self) -> &[Vector3] {
        &self.normals
    }
    /// Face midpoints δ_i (centroids).
    pub fn midpoints(&self) -> &[Vector3] {
        &self.midpoints
    }
    /// Face areas.
    pub fn areas(&self) -> &[f64] {
        &self.areas
    }
    /// The normalisation from the input frame.
    pub fn transform(&self) -> &Normalisation {
        &self.transform
    }

    /// Faces sharing at least one vertex with `f`, `f` included (the 1-ring, η = 1); empty
    /// when `f` is not a face.
    pub fn ring1(&self, f: u32) -> &[u32] {
        let f = f as usize;
        match (self.ring_offsets.get(f), self.ring_offsets.get(f + 1)) {
            (Some(&a), Some(&b)) => &self.ring[a as usize..b as usize],
            _ => &[],
        }
    }

    /// The η-ring `N_η(f)`: faces reachable from `f` in at most η vertex-sharing steps,
    /// `f` included, in breadth-first order (empty when `f` is not a face). `mark` is scratch of
    /// length `face_count()`.
    pub fn ring_into(
        &self,
        f: u32,
        eta: usize,
        mark: &mut Vec<u32>,
        epoch: &mut u32,
        out: &mut Vec<u32>,
    ) {
        if mark.len() != self.faces.len() {
            mark.clear();
            mark.resize(self.faces.len(), 0);
            *epoch = 0;
        }
        *epoch = epoch.wrapping_add(1);
        if *epoch == 0 {
            mark.iter_mut().for_each(|m| *m = 0);
            *epoch = 1;
        }
        out.clear();
        if f as usize >= self.faces.len() {
            return;
        }
        out.push(f);
        mark[f as usize] = *epoch;
        let mut start = 0;
        for _ in 0..eta {
            let end = out.len();
            // The ring stopped growing (the whole component is in it): larger η adds nothing,
            // so a huge η ends here instead of looping.
            if start == end {
                break;
            }
            for i in start..end {
                let g = out[i];
                for &h in self.ring1(g) {
                    if mark[h as usize] != *epoch {
                        mark[h as usize] = *epoch;
                        out.push(h);
                    }
                }
            }
            start = end;
        }
    }

    /// The η-ring of `f` (allocating convenience form of [`Mesh::ring_into`]).
    pub fn ring(&self, f: u32, eta: usize) -> Vec<u32> {
        let (mut mark, mut epoch, mut out) = (Vec::new(), 0, Vec::new());
        self.ring_into(f, eta, &mut mark, &mut epoch, &mut out);
        out
    }

    /// `count` points uniform with respect to area, with their face's outward normal.
    pub fn sample_surface<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        count: usize,
    ) -> Vec<(Vector3, Vector3)> {
        let mut cdf = Vec::with_capacity(self.areas.len());
        let mut acc = 0.0;
        for a in &self.areas {
            acc += a;
            cdf.push(acc);
        }
        (0..count)
            .map(|_| {
                let t = rng.random::<f64>() * acc;
                let f = cdf.partition_point(|&c| c < t).min(self.faces.len() - 1);
                let [a, b, c] = self.faces[f].map(|i| self.vertices[i as usize]);
                let (r1, r2): (f64, f64) = (rng.random(), rng.random());
                let s = r1.sqrt();
                let p = a * (1.0 - s) + b * (s * (1.0 - r2)) + c * (s * r2);
                (p, self.normals[f])
            })
            .collect()
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        self.areas.iter().sum()
    }
}

/// Makes the winding consistent across manifold edges (breadth-first per component) and then
/// points each component outward (positive signed volume).
/// The power of two nearest below `m` (1 for 0): dividing by it is exact.
fn pow2_scale(m: f64) -> f64 {
    if !(m > 0.0 && m.is_finite()) {
        return 1.0;
    }
    let e = m.log2().floor().clamp(-1022.0, 1023.0) as i64;
    f64::from_bits(((e + 1023) as u64) << 52)
}

fn orient(v: &[Vector3], faces: &mut [[u32; 3]], warnings: &mut Vec<MeshWarning>) {
    let mut edges: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
    for (fi, f) in faces.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            edges
                .entry((a.min(b), a.max(b)))
                .or_default()
                .push(fi as u32);
        }
    }
    let nonmanifold = edges.values().filter(|e| e.len() > 2).count();
    let boundary = edges.values().filter(|e| e.len() == 1).count();
    if nonmanifold > 0 {
        warnings.push(MeshWarning::NonManifoldEdges(nonmanifold));
    }
    if boundary > 0 {
        warnings.push(MeshWarning::BoundaryEdges(boundary));
    }
    let has_directed =
        |f: &[u32; 3], a: u32, b: u32| (0..3).any(|k| f[k] == a && f[(k + 1) % 3] == b);
    let mut comp = vec![u32::MAX; faces.len()];
    let (mut flipped, mut comps_flipped) = (0, 0);
    let mut ncomp = 0u32;
    for seed in 0..faces.len() {
        if comp[seed] != u32::MAX {
            continue;
        }
        let mut queue = vec![seed as u32];
        comp[seed] = ncomp;
        let mut members = Vec::new();
        while let Some(f) = queue.pop() {
            members.push(f);
            let tri = faces[f as usize];
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let Some(adj) = edges.get(&(a.min(b), a.max(b))) else {
                    continue;
                };
                if adj.len() != 2 {
                    continue;
                }
                let g = if adj[0] == f { adj[1] } else { adj[0] };
                if comp[g as usize] != u32::MAX {
                    continue;
                }
                // A consistent neighbour traverses the shared edge the other way round.
                if has_directed(&faces[g as usize], a, b) {
                    faces[g as usize].swap(1, 2);
                    flipped += 1;
                }
                comp[g as usize] = ncomp;
                queue.push(g);
            }
        }
        let vol: f64 = members
            .iter()
            .map(|&f| {
                let t = faces[f as usize];
                v[t[0] as usize].dot(&v[t[1] as usize].cross(&v[t[2] as usize]))
            })
            .sum();
        if vol < 0.0 {
            for &f in &members {
                faces[f as usize].swap(1, 2);
            }
            comps_flipped += 1;
        }
        ncomp += 1;
    }
    if flipped > 0 {
        warnings.push(MeshWarning::ReorientedFaces(flipped));
    }
    if comps_flipped > 0 {
        warnings.push(MeshWarning::FlippedComponents(comps_flipped));
    }
}
