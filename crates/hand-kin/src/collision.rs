//! Collision checking with parry3d-f64 0.31 (glamx types converted at this boundary): the
//! hand's self-collisions between non-adjacent links, and the hand against an object's point
//! cloud with the fingertip contact patches excluded.
//!
//! Collision meshes (OBJ, STL, PLY through `grasp-mesh`'s readers; COLLADA `.dae` through
//! mesh-loader, with the document's `<unit>` and node transforms applied; then the URDF
//! `scale`) are used through their convex hulls, the usual simplification for hand links.

use crate::HandError;
use crate::model::{Kinematics, Shape, Workspace};
use hfts::Vector3;
use nalgebra::{Isometry3, Point3};
use parry3d_f64::math::{Pose, Rotation, Vector as PVec};
use parry3d_f64::shape::{
    Ball, Capsule, ConvexPolyhedron, Cuboid, Cylinder, SharedShape, SupportMap,
};

/// A link's collision shape, ready for parry.
#[derive(Clone)]
struct Part {
    link: usize,
    /// Pose of the shape in its link frame (including the URDF-cylinder-to-parry-axis turn).
    origin: Isometry3<f64>,
    shape: SharedShape,
    /// Centre (in the shape frame) and radius of a sphere that contains the shape: the
    /// bounding-volume prefilter of the pair tests.
    centre: PVec,
    reach: f64,
    /// The shape's bounding box in its frame (centre, half-extents): the separating-axis
    /// prefilter of the pair tests.
    box_mid: nalgebra::Vector3<f64>,
    box_half: nalgebra::Vector3<f64>,
    /// The hull's support function by hill climbing, for meshes.
    hull: Option<ClimbingHull>,
}

impl Part {
    /// The part of link `link` at `origin` in the link frame; `reach` bounds a primitive's
    /// extent from its centre (hulls measure their own).
    fn new(link: usize, origin: Isometry3<f64>, shape: SharedShape, reach: f64) -> Self {
        let (centre, reach, hull) = match shape.as_convex_polyhedron() {
            Some(poly) => {
                let pts = poly.points();
                let (lo, hi) = pts.iter().fold(
                    (PVec::splat(f64::INFINITY), PVec::splat(f64::NEG_INFINITY)),
                    |(lo, hi), p| (lo.min(*p), hi.max(*p)),
                );
                let centre = (lo + hi) * 0.5;
                let r = pts
                    .iter()
                    .map(|p| (*p - centre).length())
                    .fold(0.0, f64::max);
                (centre, r, Some(ClimbingHull::new(poly)))
            }
            None => (PVec::ZERO, reach, None),
        };
        let aabb = shape.compute_local_aabb();
        let (lo, hi) = (aabb.mins, aabb.maxs);
        Part {
            link,
            origin,
            shape,
            centre,
            reach,
            box_mid: nalgebra::Vector3::new(
                (lo.x + hi.x) * 0.5,
                (lo.y + hi.y) * 0.5,
                (lo.z + hi.z) * 0.5,
            ),
            box_half: nalgebra::Vector3::new(
                (hi.x - lo.x) * 0.5,
                (hi.y - lo.y) * 0.5,
                (hi.z - lo.z) * 0.5,
            ),
            hull,
        }
    }

    /// Whether the shape contains `lp` (shape frame): GJK on the climbing hull for meshes.
    fn contains(&self, lp: PVec) -> bool {
        match &self.hull {
            Some(h) => {
                parry3d_f64::query::details::local_point_projection_on_support_map(
                    h,
                    &mut parry3d_f64::query::gjk::VoronoiSimplex::new(),
                    lp,
                    true,
                )
                .is_inside
            }
            None => self.shape.as_ref().contains_local_point(lp),
        }
    }

    /// The shape's support map: the hill-climbing hull for meshes, parry's own otherwise.
    fn support(&self) -> &dyn SupportMap {
        match &self.hull {
            Some(h) => h,
            None => self
                .shape
                .as_ref()
                .as_support_map()
                .expect("hand parts are convex primitives or hulls"),
        }
    }
}

/// A convex hull's support function by hill climbing over its vertex graph, exact (on a convex
/// polytope a vertex no edge improves on is a maximum) and sublinear: parry's
/// `ConvexPolyhedron` scans every vertex per call, and scanned fingertip meshes give hulls of
/// thousands of vertices (the LEAP's fingertips: 6254), where the scan was 90 % of a table
/// build. The climb starts from the best of the support vertices of 26 fixed directions.
#[derive(Clone)]
struct ClimbingHull {
    points: Vec<PVec>,
    /// Neighbours of vertex `i`: `adj[start[i]..start[i + 1]]`.
    start: Vec<u32>,
    adj: Vec<u32>,
    seeds: Vec<u32>,
}

impl ClimbingHull {
    fn new(poly: &ConvexPolyhedron) -> Self {
        let points = poly.points().to_vec();
        let n = points.len();
        let mut nb: Vec<Vec<u32>> = vec![Vec::new(); n];
        for e in poly.edges() {
            let [a, b] = e.vertices;
            nb[a as usize].push(b);
            nb[b as usize].push(a);
        }
        let mut start = Vec::with_capacity(n + 1);
        let mut adj = Vec::new();
        for v in &mut nb {
            v.sort_unstable();
            v.dedup();
            start.push(adj.len() as u32);
            adj.extend_from_slice(v);
        }
        start.push(adj.len() as u32);
        let mut seeds: Vec<u32> = Vec::new();
        for x in -1i32..=1 {
            for y in -1i32..=1 {
                for z in -1i32..=1 {
                    if x == 0 && y == 0 && z == 0 {
                        continue;
                    }
                    let d = PVec::new(x as f64, y as f64, z as f64);
                    let best = (0..n)
                        .max_by(|&i, &j| points[i].dot(d).total_cmp(&points[j].dot(d)))
                        .unwrap_or(0) as u32;
                    if !seeds.contains(&best) {
                        seeds.push(best);
                    }
                }
            }
        }
        Self {
            points,
            start,
            adj,
            seeds,
        }
    }
}

impl SupportMap for ClimbingHull {
    fn local_support_point(&self, dir: PVec) -> PVec {
        let mut at = self.seeds[0] as usize;
        let mut best = self.points[at].dot(dir);
        for &s in &self.seeds[1..] {
            let v = self.points[s as usize].dot(dir);
            if v > best {
                best = v;
                at = s as usize;
            }
        }
        // Each step strictly increases the support value, so the climb ends.
        loop {
            let mut next = at;
            for &j in &self.adj[self.start[at] as usize..self.start[at + 1] as usize] {
                let v = self.points[j as usize].dot(dir);
                if v > best {
                    best = v;
                    next = j as usize;
                }
            }
            if next == at {
                return self.points[at];
            }
            at = next;
        }
    }
}

/// Vertices and triangles (vertex indices).
pub type MeshData = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// The vertices and triangles of a mesh file, scaled by the URDF `scale`: OBJ, STL and PLY
/// through `grasp-mesh`'s readers (polygons fanned into triangles), COLLADA (`.dae`) through
/// mesh-loader (every geometry of the document, with its `<unit>` and the instancing nodes'
/// transforms applied — mesh-loader 0.1 scales the vertices by the unit but not the nodes'
/// translations, which matters only for documents in units other than metres that also
/// translate their nodes). Triangles touching a non-finite vertex or out of range are dropped.
/// The error is a reason for [`HandError::BadMesh`].
pub fn mesh_triangles(path: &std::path::Path, scale: &[f64; 3]) -> Result<MeshData, String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let (raw, tris): MeshData = if ext == "dae" {
        let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
        let scene =
            mesh_loader::collada::from_slice(&bytes).map_err(|e| format!("COLLADA: {e}"))?;
        let mut v = Vec::new();
        let mut t = Vec::new();
        for m in &scene.meshes {
            let base = v.len() as u32;
            v.extend(
                m.vertices
                    .iter()
                    .map(|p| [p[0] as f64, p[1] as f64, p[2] as f64]),
            );
            t.extend(
                m.faces
                    .iter()
                    .map(|f| [f[0] + base, f[1] + base, f[2] + base]),
            );
        }
        (v, t)
    } else {
        let r = grasp_mesh::io::read_raw(path).map_err(|e| e.to_string())?;
        let mut t = Vec::new();
        for poly in &r.polygons {
            for k in 1..poly.len().saturating_sub(1) {
                let idx = [poly[0], poly[k], poly[k + 1]];
                if idx.iter().all(|&i| i <= u32::MAX as u64) {
                    t.push(idx.map(|i| i as u32));
                }
            }
        }
        (r.positions, t)
    };
    let finite: Vec<bool> = raw
        .iter()
        .map(|p| p.iter().all(|x| x.is_finite()))
        .collect();
    if !finite.iter().any(|&f| f) {
        return Err("the mesh has no finite vertices".into());
    }
    let v: Vec<[f64; 3]> = raw
        .iter()
        .map(|p| [p[0] * scale[0], p[1] * scale[1], p[2] * scale[2]])
        .collect();
    if let Some(p) = v.iter().find(|p| {
        p.iter()
            .any(|x| x.is_finite() && x.abs() > crate::model::MAX_EXTENT)
    }) {
        return Err(format!(
            "a vertex at {p:?} (scaled) lies beyond {} m of the mesh's origin",
            crate::model::MAX_EXTENT
        ));
    }
    let t = tris
        .into_iter()
        .filter(|t| t.iter().all(|&i| finite.get(i as usize) == Some(&true)))
        .collect();
    Ok((v, t))
}

/// The finite vertices of a mesh file, scaled by the URDF `scale` (read as
/// [`mesh_triangles`]). The error is a reason for [`HandError::BadMesh`].
pub fn mesh_vertices(path: &std::path::Path, scale: &[f64; 3]) -> Result<Vec<[f64; 3]>, String> {
    let (v, _) = mesh_triangles(path, scale)?;
    Ok(v.into_iter()
        .filter(|p| p.iter().all(|x| x.is_finite()))
        .collect())
}

/// How deep `lp` (in the part's shape frame) lies inside the part's shape (its distance to the
/// boundary), `None` when outside. parry projects a point inside a convex polyhedron onto itself
/// even when asked for the boundary, so there the depth is measured to the nearest face plane.
fn inside_depth(p: &Part, lp: PVec) -> Option<f64> {
    if !p.contains(lp) {
        return None;
    }
    if let Some(poly) = p.shape.as_convex_polyhedron() {
        let pts = poly.points();
        let adj = poly.vertices_adj_to_face();
        let d = poly
            .faces()
            .iter()
            .map(|f| {
                let v = pts[adj[f.first_vertex_or_edge as usize] as usize];
                f.normal.dot(v - lp)
            })
            .fold(f64::INFINITY, f64::min);
        return Some(d.max(0.0));
    }
    let q = p.shape.as_ref().project_local_point(lp, false).point;
    Some((q - lp).length())
}

/// The collision model of a hand.
#[derive(Clone)]
pub struct CollisionModel {
    parts: Vec<Part>,
    /// Indices into `parts` of each link's shapes.
    by_link: Vec<Vec<usize>>,
    /// Link pairs checked for self-collision.
    pairs: Vec<(usize, usize)>,
    /// Per link, a sphere (centre in the link frame, radius) holding its parts' bounding
    /// spheres: a pair of links whose spheres are apart skips its part pairs.
    link_spheres: Vec<(Point3<f64>, f64)>,
}

/// The centre of `p`'s bounding sphere at shape pose `w`.
fn centre_of(w: &Isometry3<f64>, p: &Part) -> nalgebra::Point3<f64> {
    w * nalgebra::Point3::new(p.centre.x, p.centre.y, p.centre.z)
}

/// Whether the bounding boxes of `a` (at the identity) and `b` (at `rel` in `a`'s frame) are
/// apart by more than a micrometre along one of the 15 separating axes of two oriented boxes
/// (Gottschalk et al. 1996; Ericson, *Real-Time Collision Detection* §4.4.1). Rounding is
/// covered by that margin and by 10⁻¹² added to the rotation's absolute entries, so a pair
/// it separates is one the support-map test would find apart: a prefilter, not a verdict.
fn boxes_apart(a: &Part, rel: &Isometry3<f64>, b: &Part) -> bool {
    const MARGIN: f64 = 1e-6;
    let r = rel.rotation.to_rotation_matrix().into_inner();
    let t = (rel * Point3::from(b.box_mid)).coords - a.box_mid;
    let abs = r.abs().add_scalar(1e-12);
    let (ea, eb) = (&a.box_half, &b.box_half);
    for i in 0..3 {
        let rb = eb[0] * abs[(i, 0)] + eb[1] * abs[(i, 1)] + eb[2] * abs[(i, 2)];
        if t[i].abs() > ea[i] + rb + MARGIN {
            return true;
        }
    }
    for j in 0..3 {
        let ra = ea[0] * abs[(0, j)] + ea[1] * abs[(1, j)] + ea[2] * abs[(2, j)];
        let tj = t[0] * r[(0, j)] + t[1] * r[(1, j)] + t[2] * r[(2, j)];
        if tj.abs() > ra + eb[j] + MARGIN {
            return true;
        }
    }
    for i in 0..3 {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        for j in 0..3 {
            let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
            let ra = ea[i1] * abs[(i2, j)] + ea[i2] * abs[(i1, j)];
            let rb = eb[j1] * abs[(i, j2)] + eb[j2] * abs[(i, j1)];
            let tl = t[i2] * r[(i1, j)] - t[i1] * r[(i2, j)];
            if tl.abs() > ra + rb + MARGIN {
                return true;
            }
        }
    }
    false
}

fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation;
    Pose::from_parts(
        PVec::new(t.x, t.y, t.z),
        Rotation::from_xyzw(q.i, q.j, q.k, q.w),
    )
}

impl CollisionModel {
    /// Builds the shapes of every link (meshes read and hulled) and the self-collision pairs:
    /// link pairs that are not parent and child (links without geometry are skipped over when
    /// deciding adjacency), and that do not already touch in the neutral configuration (joint
    /// values nearest 0 within the limits) — such pairs touch by design, as MoveIt's default
    /// disabled pairs.
    pub fn new(kin: &Kinematics) -> Result<Self, HandError> {
        let mut parts = Vec::new();
        for (l, cols) in kin.collisions.iter().enumerate() {
            for c in cols {
                let (shape, turn, reach): (SharedShape, Isometry3<f64>, f64) = match &c.shape {
                    Shape::Box(s) => (
                        SharedShape::new(Cuboid::new(PVec::new(
                            s[0] / 2.0,
                            s[1] / 2.0,
                            s[2] / 2.0,
                        ))),
                        Isometry3::identity(),
                        0.5 * (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt(),
                    ),
                    Shape::Sphere(r) => {
                        (SharedShape::new(Ball::new(*r)), Isometry3::identity(), *r)
                    }
                    // URDF cylinders run along z, parry's along y.
                    Shape::Cylinder(r, len) => (
                        SharedShape::new(Cylinder::new(len / 2.0, *r)),
                        Isometry3::rotation(nalgebra::Vector3::x() * std::f64::consts::FRAC_PI_2),
                        (r * r + len * len / 4.0).sqrt(),
                    ),
                    Shape::Capsule(r, len) => (
                        SharedShape::new(Capsule::new_z(len / 2.0, *r)),
                        Isometry3::identity(),
                        r + len / 2.0,
                    ),
                    Shape::Mesh(path, scale) => {
                        let bad = |reason: String| HandError::BadMesh {
                            path: kin.path.clone(),
                            link: kin.links[l].clone(),
                            mesh: path.clone(),
                            reason,
                        };
                        let pts: Vec<PVec> = mesh_vertices(path, scale)
                            .map_err(bad)?
                            .iter()
                            .map(|p| PVec::new(p[0], p[1], p[2]))
                            .collect();
                        let hull = ConvexPolyhedron::from_convex_hull(&pts).ok_or_else(|| {
                            bad("no convex hull (fewer than 4 points not on a plane)".into())
                        })?;
                        (SharedShape::new(hull), Isometry3::identity(), 0.0)
                    }
                };
                parts.push(Part::new(l, c.origin * turn, shape, reach));
            }
        }
        let mut by_link = vec![Vec::new(); kin.links.len()];
        for (i, p) in parts.iter().enumerate() {
            by_link[p.link].push(i);
        }
        let link_spheres = by_link
            .iter()
            .map(|ps| {
                let cs: Vec<Point3<f64>> = ps
                    .iter()
                    .map(|&i| centre_of(&parts[i].origin, &parts[i]))
                    .collect();
                let c = Point3::from(
                    cs.iter().map(|c| c.coords).sum::<nalgebra::Vector3<f64>>()
                        / cs.len().max(1) as f64,
                );
                let r = ps
                    .iter()
                    .zip(&cs)
                    .map(|(&i, ci)| (ci - c).norm() + parts[i].reach)
                    .fold(0.0, f64::max);
                (c, r)
            })
            .collect();
        let mut model = Self {
            parts,
            by_link,
            pairs: Vec::new(),
            link_spheres,
        };
        // Geometric parent: the nearest ancestor with geometry.
        let has: Vec<bool> = (0..kin.links.len())
            .map(|l| !kin.collisions[l].is_empty())
            .collect();
        let gparent = |mut l: usize| -> Option<usize> {
            while let Some(j) = kin.parent_joint[l] {
                l = kin.joints[j].parent;
                if has[l] {
                    return Some(l);
                }
            }
            None
        };
        let geo: Vec<usize> = (0..kin.links.len()).filter(|&l| has[l]).collect();
        let q0: Vec<f64> = kin
            .dofs
            .iter()
            .map(|d| 0f64.clamp(d.lower, d.upper))
            .collect();
        let mut ws = kin.workspace();
        kin.forward_unchecked(&q0, &mut ws);
        let centres = model.part_centres(&ws.links);
        for (i, &a) in geo.iter().enumerate() {
            for &b in &geo[i + 1..] {
                if gparent(a) == Some(b) || gparent(b) == Some(a) {
                    continue;
                }
                if model.links_touch(a, b, &ws.links, &centres) {
                    continue;
                }
                model.pairs.push((a, b));
            }
        }
        Ok(model)
    }

    /// Distance from `point` (in `link`'s frame) to the surface of the link's collision
    /// geometry (meshes as their hulls); `None` when the link has none. A description check:
    /// a fingertip pad should lie on its link's surface.
    pub fn surface_distance(&self, link: usize, point: &nalgebra::Point3<f64>) -> Option<f64> {
        self.parts
            .iter()
            .filter(|p| p.link == link)
            .map(|p| {
                let l = p.origin.inverse() * point;
                let lp = PVec::new(l.x, l.y, l.z);
                inside_depth(p, lp).unwrap_or_else(|| {
                    (p.shape.as_ref().project_local_point(lp, false).point - lp).length()
                })
            })
            .min_by(f64::total_cmp)
    }

    /// Whether the shapes of `links` (all when `None`) at hand pose `pose` (object frame)
    /// intersect the triangles of `object` — ignoring triangles with a vertex within
    /// `exclude_radius` of any of `contacts` (the contact patches) — or sit inside it (a shape
    /// whose origin the oriented mesh contains, away from the contacts). Exact shape–triangle
    /// tests (parry), so thin parts a sampled cloud may miss are caught; slower than
    /// [`CollisionModel::hits_cloud_links`] (a BVH of the kept triangles is built per call).
    pub fn hits_mesh(
        &self,
        ws: &Workspace,
        pose: &Isometry3<f64>,
        object: &ObjectMesh,
        contacts: &[Vector3],
        exclude_radius: f64,
        links: Option<&[usize]>,
    ) -> bool {
        let e2 = exclude_radius * exclude_radius;
        let near = |v: &Vector3| contacts.iter().any(|c| (v - c).norm_squared() < e2);
        let tris: Vec<[u32; 3]> = object
            .triangles
            .iter()
            .filter(|t| !t.iter().any(|&i| near(&object.vertices[i as usize])))
            .copied()
            .collect();
        if tris.is_empty() {
            return false;
        }
        let verts: Vec<PVec> = object
            .vertices
            .iter()
            .map(|v| PVec::new(v.x, v.y, v.z))
            .collect();
        let Ok(mesh) = parry3d_f64::shape::TriMesh::new(verts, tris) else {
            return false;
        };
        let id = to_pose(&Isometry3::identity());
        self.parts
            .iter()
            .filter(|p| links.is_none_or(|l| l.contains(&p.link)))
            .any(|p| {
                let w = pose * ws.links[p.link] * p.origin;
                let c = w.translation.vector;
                let inside = !near(&c)
                    && parry3d_f64::query::PointQuery::project_local_point(
                        &object.solid,
                        PVec::new(c.x, c.y, c.z),
                        true,
                    )
                    .is_inside;
                inside
                    || parry3d_f64::query::intersection_test(
                        &to_pose(&w),
                        p.shape.as_ref(),
                        &id,
                        &mesh,
                    )
                    .map(|r| r.intersecting)
                    .unwrap_or(false)
            })
    }

    /// Points on the surface of every link's collision shapes (meshes as their hulls), about
    /// `spacing` apart (the shapes' triangulations subdivided, vertices included), in their
    /// link's frame: `(link, points)` for every link with geometry.
    pub fn surface_samples(&self, spacing: f64) -> Vec<(usize, Vec<Vector3>)> {
        let s = if spacing.is_finite() && spacing > 1e-5 {
            spacing
        } else {
            1e-3
        };
        let mut out: Vec<(usize, Vec<Vector3>)> = Vec::new();
        for p in &self.parts {
            let around = |r: f64| ((std::f64::consts::TAU * r / s).ceil() as u32).clamp(8, 256);
            let sh = p.shape.as_ref();
            let (v, idx) = if let Some(c) = sh.as_cuboid() {
                c.to_trimesh()
            } else if let Some(b) = sh.as_ball() {
                b.to_trimesh(around(b.radius), around(b.radius) / 2)
            } else if let Some(c) = sh.as_cylinder() {
                c.to_trimesh(around(c.radius))
            } else if let Some(c) = sh.as_capsule() {
                c.to_trimesh(around(c.radius), around(c.radius) / 2)
            } else if let Some(c) = sh.as_convex_polyhedron() {
                c.to_trimesh()
            } else {
                continue;
            };
            let v: Vec<Vector3> = v.iter().map(|q| Vector3::new(q.x, q.y, q.z)).collect();
            let mut pts: Vec<Vector3> = v.clone();
            // Area-uniform: each triangle gets area / s² points (the fractions carried over)
            // from a low-discrepancy sequence folded into the triangle, and each edge a point
            // every `s` (shared edges twice: harmless).
            let mut carry = 0.0;
            let mut k = 0u64;
            for t in &idx {
                let [a, b, c] = t.map(|i| v[i as usize]);
                for (x, y) in [(a, b), (b, c), (c, a)] {
                    let n = (((y - x).norm() / s).ceil() as usize).min(1000);
                    for i in 1..n {
                        pts.push(x + (y - x) * (i as f64 / n as f64));
                    }
                }
                let want = 0.5 * (b - a).cross(&(c - a)).norm() / (s * s) + carry;
                let count = want.floor();
                carry = want - count;
                for _ in 0..count as usize {
                    k += 1;
                    // R2 sequence (Roberts 2018).
                    let (mut u, mut w) = (
                        (0.5 + 0.754_877_666_246_692_7 * k as f64).fract(),
                        (0.5 + 0.569_840_290_998_053_3 * k as f64).fract(),
                    );
                    if u + w > 1.0 {
                        (u, w) = (1.0 - u, 1.0 - w);
                    }
                    pts.push(a + (b - a) * u + (c - a) * w);
                }
            }
            let o = p.origin;
            let placed = pts
                .into_iter()
                .map(|q| (o * nalgebra::Point3::from(q)).coords);
            match out.iter_mut().find(|(l, _)| *l == p.link) {
                Some((_, v)) => v.extend(placed),
                None => out.push((p.link, placed.collect())),
            }
        }
        out
    }

    /// How deep `point` (object frame) lies inside the collision shapes of `link` with the
    /// hand at `pose` after forward kinematics `ws` (its distance to the nearest face of the
    /// shape containing it); `None` when no shape of the link contains it.
    pub fn depth_in_link(
        &self,
        link: usize,
        ws: &Workspace,
        pose: &Isometry3<f64>,
        point: &Vector3,
    ) -> Option<f64> {
        let mut best: Option<f64> = None;
        for p in self
            .by_link
            .get(link)
            .into_iter()
            .flatten()
            .map(|&i| &self.parts[i])
        {
            let w = pose * ws.links[link] * p.origin;
            if (centre_of(&w, p).coords - point).norm() > p.reach {
                continue;
            }
            let l = w.inverse() * nalgebra::Point3::from(*point);
            let Some(depth) = inside_depth(p, PVec::new(l.x, l.y, l.z)) else {
                continue;
            };
            best = Some(best.map_or(depth, |b: f64| b.max(depth)));
        }
        best
    }

    /// The first self-colliding link pair after `kin.forward`, if any.
    pub fn self_collision(&self, ws: &Workspace) -> Option<(usize, usize)> {
        let centres = self.part_centres(&ws.links);
        self.pairs.iter().copied().find(|&(a, b)| {
            let ((ca, ra), (cb, rb)) = (self.link_spheres[a], self.link_spheres[b]);
            // Apart by more than rounding: every part pair's spheres are apart too.
            if (ws.links[a] * ca - ws.links[b] * cb).norm() > (ra + rb) * (1.0 + 1e-9) + 1e-12 {
                return false;
            }
            self.links_touch(a, b, &ws.links, &centres)
        })
    }

    /// The self-collision pairs checked.
    pub fn pairs(&self) -> &[(usize, usize)] {
        &self.pairs
    }

    /// The centre of every part's bounding sphere with the links at `links`, by part: the
    /// sphere tests of all link pairs share them.
    fn part_centres(&self, links: &[Isometry3<f64>]) -> Vec<Point3<f64>> {
        let mut centres = vec![Point3::origin(); self.parts.len()];
        for (l, ps) in self.by_link.iter().enumerate() {
            for &i in ps {
                centres[i] = centre_of(&(links[l] * self.parts[i].origin), &self.parts[i]);
            }
        }
        centres
    }

    /// Whether links `a` and `b` touch (a support-map intersection test per pair of their
    /// parts whose bounding spheres, at `centres` from [`Self::part_centres`], overlap).
    fn links_touch(
        &self,
        a: usize,
        b: usize,
        links: &[Isometry3<f64>],
        centres: &[Point3<f64>],
    ) -> bool {
        for &ia in &self.by_link[a] {
            let pa = &self.parts[ia];
            let mut wa_inv = None;
            for &ib in &self.by_link[b] {
                let pb = &self.parts[ib];
                // The sphere test first: the pose products only for pairs that may touch.
                if (centres[ia] - centres[ib]).norm() > pa.reach + pb.reach {
                    continue;
                }
                let wa_inv: &Isometry3<f64> =
                    wa_inv.get_or_insert_with(|| (links[a] * pa.origin).inverse());
                let wb = links[b] * pb.origin;
                let rel = wa_inv * wb;
                // The boxes apart along a separating axis: so are the shapes inside them.
                if boxes_apart(pa, &rel, pb) {
                    continue;
                }
                let pos12 = to_pose(&rel);
                if parry3d_f64::query::details::intersection_test_support_map_support_map(
                    &pos12,
                    pa.support(),
                    pb.support(),
                ) {
                    return true;
                }
            }
        }
        false
    }

    /// Whether the hand collides with itself after `kin.forward`.
    pub fn self_collides(&self, ws: &Workspace) -> bool {
        self.self_collision(ws).is_some()
    }

    /// Whether the hand at `pose` (object frame) collides with cloud points `tree`/`points`,
    /// ignoring points within `exclude_radius` of any of `contacts` (object frame).
    pub fn hits_cloud(
        &self,
        ws: &Workspace,
        pose: &Isometry3<f64>,
        points: &[Vector3],
        tree: &grid::Grid,
        contacts: &[Vector3],
        exclude_radius: f64,
    ) -> bool {
        self.hits_cloud_links(ws, pose, points, tree, contacts, exclude_radius, None)
    }

    /// [`CollisionModel::hits_cloud`] restricted to the shapes of `links` (all when `None`).
    #[allow(clippy::too_many_arguments)]
    pub fn hits_cloud_links(
        &self,
        ws: &Workspace,
        pose: &Isometry3<f64>,
        points: &[Vector3],
        tree: &grid::Grid,
        contacts: &[Vector3],
        exclude_radius: f64,
        links: Option<&[usize]>,
    ) -> bool {
        let e2 = exclude_radius * exclude_radius;
        for p in self
            .parts
            .iter()
            .filter(|p| links.is_none_or(|l| l.contains(&p.link)))
        {
            let w = pose * ws.links[p.link] * p.origin;
            let c = centre_of(&w, p).coords;
            let inv = w.inverse();
            let mut hit = false;
            tree.within(points, &c, p.reach, |i| {
                let q = points[i];
                if contacts.iter().any(|k| (q - k).norm_squared() < e2) {
                    return false;
                }
                let l = inv * nalgebra::Point3::from(q);
                if p.contains(PVec::new(l.x, l.y, l.z)) {
                    hit = true;
                    return true;
                }
                false
            });
            if hit {
                return true;
            }
        }
        false
    }
}

/// An object mesh for [`CollisionModel::hits_mesh`]: triangles in the object frame, and the
/// whole mesh as an oriented parry `TriMesh` for inside tests.
pub struct ObjectMesh {
    vertices: Vec<Vector3>,
    triangles: Vec<[u32; 3]>,
    /// The whole mesh, oriented (pseudo-normals: inside tests and signed distances).
    pub(crate) solid: parry3d_f64::shape::TriMesh,
}

impl ObjectMesh {
    /// A mesh from vertices and triangles (object frame); `None` when it has no triangle or an
    /// index is out of range or a coordinate is not finite.
    pub fn new(vertices: Vec<Vector3>, triangles: Vec<[u32; 3]>) -> Option<Self> {
        let n = vertices.len() as u32;
        let ok = !triangles.is_empty()
            && triangles.iter().all(|t| t.iter().all(|&i| i < n))
            && vertices.iter().all(|v| v.iter().all(|x| x.is_finite()));
        if !ok {
            return None;
        }
        let pv: Vec<PVec> = vertices.iter().map(|v| PVec::new(v.x, v.y, v.z)).collect();
        let solid = parry3d_f64::shape::TriMesh::with_flags(
            pv,
            triangles.clone(),
            parry3d_f64::shape::TriMeshFlags::ORIENTED,
        )
        .ok()?;
        Some(Self {
            vertices,
            triangles,
            solid,
        })
    }

    /// A `grasp-mesh` mesh in its input frame and units.
    pub fn from_mesh(mesh: &grasp_mesh::Mesh) -> Option<Self> {
        let t = mesh.transform();
        Self::new(
            mesh.vertices().iter().map(|v| t.to_input(v)).collect(),
            mesh.faces().to_vec(),
        )
    }
}

/// A small uniform hash grid over a point cloud (radius queries for the hand–cloud test).
pub mod grid {
    use hfts::Vector3;
    use std::collections::HashMap;

    /// Points bucketed in cubes of side `cell`.
    pub struct Grid {
        cell: f64,
        cells: HashMap<[i64; 3], Vec<u32>>,
    }

    impl Grid {
        /// Buckets `points`.
        pub fn new(points: &[Vector3], cell: f64) -> Self {
            let cell = if cell > 0.0 && cell.is_finite() {
                cell
            } else {
                0.01
            };
            let mut cells: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
            for (i, p) in points.iter().enumerate() {
                cells.entry(Self::key(p, cell)).or_default().push(i as u32);
            }
            Self { cell, cells }
        }

        fn key(p: &Vector3, cell: f64) -> [i64; 3] {
            [
                (p.x / cell).floor() as i64,
                (p.y / cell).floor() as i64,
                (p.z / cell).floor() as i64,
            ]
        }

        /// The point nearest `c` within `r`, if any.
        pub fn nearest(&self, points: &[Vector3], c: &Vector3, r: f64) -> Option<usize> {
            let mut best: Option<(usize, f64)> = None;
            self.within(points, c, r, |i| {
                let d = (points[i] - c).norm_squared();
                if best.is_none_or(|(_, b)| d < b) {
                    best = Some((i, d));
                }
                false
            });
            best.map(|b| b.0)
        }

        /// Calls `f` on every point within `r` of `c` until it returns true.
        pub fn within(
            &self,
            points: &[Vector3],
            c: &Vector3,
            r: f64,
            mut f: impl FnMut(usize) -> bool,
        ) {
            let lo = Self::key(&(c - Vector3::repeat(r)), self.cell);
            let hi = Self::key(&(c + Vector3::repeat(r)), self.cell);
            let r2 = r * r;
            // A ball spanning more cells than the grid holds (a huge `r`, far coordinates):
            // visit the occupied cells instead of the ball's.
            let span = (0..3).try_fold(1u64, |n, k| {
                let w = hi[k].checked_sub(lo[k])?.checked_add(1)?;
                n.checked_mul(u64::try_from(w).ok()?)
            });
            if span.is_none_or(|n| n > self.cells.len() as u64) {
                for v in self.cells.values() {
                    for &i in v {
                        if (points[i as usize] - c).norm_squared() <= r2 && f(i as usize) {
                            return;
                        }
                    }
                }
                return;
            }
            for x in lo[0]..=hi[0] {
                for y in lo[1]..=hi[1] {
                    for z in lo[2]..=hi[2] {
                        if let Some(v) = self.cells.get(&[x, y, z]) {
                            for &i in v {
                                if (points[i as usize] - c).norm_squared() <= r2 && f(i as usize) {
                                    return;
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn separated_boxes_mean_separated_shapes() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let hull = ConvexPolyhedron::from_convex_hull(&bumpy(300, 3)).unwrap();
        let shapes = [
            Part::new(
                0,
                Isometry3::identity(),
                SharedShape::new(Cuboid::new(PVec::new(0.01, 0.03, 0.005))),
                0.0,
            ),
            Part::new(
                0,
                Isometry3::identity(),
                SharedShape::new(Cylinder::new(0.02, 0.008)),
                0.0,
            ),
            Part::new(
                0,
                Isometry3::identity(),
                SharedShape::new(Ball::new(0.01)),
                0.0,
            ),
            Part::new(
                0,
                Isometry3::identity(),
                SharedShape::new(Capsule::new_z(0.015, 0.006)),
                0.0,
            ),
            Part::new(0, Isometry3::identity(), SharedShape::new(hull), 0.0),
        ];
        let (mut apart, mut touching) = (0, 0);
        for _ in 0..20_000 {
            let (a, b) = (
                &shapes[rng.random_range(0..5)],
                &shapes[rng.random_range(0..5)],
            );
            let axis = nalgebra::Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let rel = Isometry3::new(
                nalgebra::Vector3::new(
                    rng.random_range(-0.035..0.035),
                    rng.random_range(-0.035..0.035),
                    rng.random_range(-0.035..0.035),
                ),
                axis * rng.random_range(0.0..3.2),
            );
            let hit = parry3d_f64::query::details::intersection_test_support_map_support_map(
                &to_pose(&rel),
                a.support(),
                b.support(),
            );
            if boxes_apart(a, &rel, b) {
                assert!(!hit, "boxes apart but the shapes touch at {rel:?}");
                apart += 1;
            }
            touching += usize::from(hit);
        }
        // Both cases are common, and the prefilter catches many separated pairs.
        assert!(
            touching > 2_000 && apart > 5_000,
            "{touching} touching, {apart} apart"
        );
    }

    /// Points on a bumpy closed surface: a hull with many vertices and near-coplanar faces.
    fn bumpy(n: usize, seed: u64) -> Vec<PVec> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let d = PVec::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                )
                .normalize();
                d * PVec::new(0.01, 0.02, 0.012) * (1.0 + 0.01 * rng.random_range(-1.0..1.0))
            })
            .collect()
    }

    #[test]
    fn climbing_support_is_the_exact_hull_support() {
        for seed in 0..4 {
            let hull = ConvexPolyhedron::from_convex_hull(&bumpy(3000, seed)).unwrap();
            let climb = ClimbingHull::new(&hull);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(100 + seed);
            for _ in 0..2000 {
                let d = PVec::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                let a = climb.local_support_point(d).dot(d);
                let b = hull.local_support_point(d).dot(d);
                assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()), "{a} vs {b}");
            }
        }
    }

    #[test]
    fn climbing_containment_and_pair_tests_match_parry() {
        let hull = ConvexPolyhedron::from_convex_hull(&bumpy(2000, 7)).unwrap();
        let shape = SharedShape::new(hull.clone());
        let part = Part {
            centre: PVec::ZERO,
            reach: 0.03,
            ..Part::new(0, Isometry3::identity(), shape.clone(), 0.03)
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        let mut inside = 0;
        for _ in 0..3000 {
            let p = PVec::new(
                rng.random_range(-0.012..0.012),
                rng.random_range(-0.022..0.022),
                rng.random_range(-0.014..0.014),
            );
            let ours = part.contains(p);
            assert_eq!(ours, shape.as_ref().contains_local_point(p), "{p:?}");
            inside += usize::from(ours);
        }
        assert!(inside > 300 && inside < 2700, "{inside}");
        // Pair tests against a ball at random poses: GJK on the climbing support agrees with
        // parry's dispatch.
        let ball = Ball::new(0.006);
        for _ in 0..2000 {
            let t = PVec::new(
                rng.random_range(-0.02..0.02),
                rng.random_range(-0.03..0.03),
                rng.random_range(-0.02..0.02),
            );
            let pos12 = Pose::from_parts(t, Rotation::IDENTITY);
            let ours = parry3d_f64::query::details::intersection_test_support_map_support_map(
                &pos12,
                part.support(),
                &ball,
            );
            let theirs = parry3d_f64::query::intersection_test(
                &Pose::IDENTITY,
                shape.as_ref(),
                &pos12,
                &ball,
            )
            .unwrap()
            .intersecting;
            assert_eq!(ours, theirs, "{t:?}");
        }
    }
}
