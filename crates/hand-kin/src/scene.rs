//! The hand as points for scene files: its collision shapes' surfaces sampled at a spacing and
//! placed by forward kinematics and the hand pose.

use crate::Hand;
use crate::model::{Shape, Workspace};
use hfts::Vector3;
use nalgebra::{Isometry3, Point3};

/// Points on every collision shape of the hand (surfaces of boxes, spheres, cylinders,
/// capsules; the vertices of meshes) about `spacing` apart, in the object frame, with the link
/// index of each point.
pub fn hand_points(
    hand: &Hand,
    ws: &Workspace,
    pose: &Isometry3<f64>,
    spacing: f64,
) -> Vec<(Vector3, usize)> {
    let s = spacing.max(1e-4);
    let mut out = Vec::new();
    for (l, cols) in hand.kin.collisions.iter().enumerate() {
        let frame = pose * ws.links[l];
        for c in cols {
            let f = frame * c.origin;
            // At most about `MAX_SHAPE_POINTS` per shape: the spacing widens for shapes too
            // large to sample at the one asked for.
            let area = match &c.shape {
                Shape::Box(d) => 2.0 * (d[0] * d[1] + d[1] * d[2] + d[0] * d[2]),
                Shape::Sphere(r) => 4.0 * std::f64::consts::PI * r * r,
                Shape::Cylinder(r, len) | Shape::Capsule(r, len) => {
                    std::f64::consts::TAU * r * (len + 2.0 * r)
                }
                Shape::Mesh(..) => 0.0,
            };
            let s = s.max((area / MAX_SHAPE_POINTS).sqrt());
            let mut push = |p: Vector3| out.push(((f * Point3::from(p)).coords, l));
            match &c.shape {
                Shape::Box(d) => {
                    let n: Vec<usize> = d
                        .iter()
                        .map(|x| ((x / s).ceil() as usize).clamp(1, 1000))
                        .collect();
                    for i in 0..=n[0] {
                        for j in 0..=n[1] {
                            for k in 0..=n[2] {
                                let on = i == 0
                                    || i == n[0]
                                    || j == 0
                                    || j == n[1]
                                    || k == 0
                                    || k == n[2];
                                if on {
                                    push(Vector3::new(
                                        d[0] * (i as f64 / n[0] as f64 - 0.5),
                                        d[1] * (j as f64 / n[1] as f64 - 0.5),
                                        d[2] * (k as f64 / n[2] as f64 - 0.5),
                                    ));
                                }
                            }
                        }
                    }
                }
                Shape::Sphere(r) => sphere(*r, s, Vector3::zeros(), &mut push),
                Shape::Cylinder(r, len) | Shape::Capsule(r, len) => {
                    let rings = ((len / s).ceil() as usize).clamp(1, 1000);
                    let around = ((std::f64::consts::TAU * r / s).ceil() as usize).clamp(6, 1000);
                    for i in 0..=rings {
                        let z = len * (i as f64 / rings as f64 - 0.5);
                        for k in 0..around {
                            let a = std::f64::consts::TAU * k as f64 / around as f64;
                            push(Vector3::new(r * a.cos(), r * a.sin(), z));
                        }
                    }
                    if matches!(c.shape, Shape::Capsule(..)) {
                        sphere(*r, s, Vector3::new(0.0, 0.0, len / 2.0), &mut push);
                        sphere(*r, s, Vector3::new(0.0, 0.0, -len / 2.0), &mut push);
                    }
                }
                Shape::Mesh(path, scale) => {
                    if let Ok(v) = crate::collision::mesh_vertices(path, scale) {
                        for p in v {
                            push(Vector3::new(p[0], p[1], p[2]));
                        }
                    }
                }
            }
        }
    }
    out
}

/// The number of points a primitive shape is sampled with at most (about).
const MAX_SHAPE_POINTS: f64 = 20_000.0;

/// Points on a sphere (a Fibonacci lattice at about `spacing`).
fn sphere(r: f64, spacing: f64, c: Vector3, push: &mut impl FnMut(Vector3)) {
    let n = ((4.0 * std::f64::consts::PI * r * r / (spacing * spacing)).ceil() as usize)
        .clamp(12, MAX_SHAPE_POINTS as usize);
    for i in 0..n {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
        let rr = (1.0 - z * z).sqrt();
        let a = i as f64 * 2.399_963_229_728_653;
        push(c + Vector3::new(rr * a.cos(), rr * a.sin(), z) * r);
    }
}

/// One collision shape of a link as a triangle mesh, in the link's frame.
#[derive(Debug, Clone)]
pub struct LinkMesh {
    /// The link's index.
    pub link: usize,
    /// Vertices in the link frame (the URDF collision origin applied).
    pub vertices: Vec<Vector3>,
    /// Triangles (vertex indices, counter-clockwise seen from outside where the file is).
    pub triangles: Vec<[u32; 3]>,
}

/// The hand's collision geometry as triangle meshes (mesh files as they are, primitives
/// tessellated), for pictures, scene files and surface checks; read once.
#[derive(Debug, Clone)]
pub struct HandMeshes {
    /// Every collision shape of every link.
    pub parts: Vec<LinkMesh>,
}

impl HandMeshes {
    /// Reads the mesh files of `hand`'s collision shapes and tessellates its primitives
    /// (`segments` around circles, clamped to 8…512).
    pub fn load(hand: &Hand, segments: u32) -> Result<Self, crate::HandError> {
        use parry3d_f64::shape::{Ball, Capsule, Cuboid, Cylinder};
        let around = segments.clamp(8, 512);
        let kin = &hand.kin;
        let mut parts = Vec::new();
        for (l, cols) in kin.collisions.iter().enumerate() {
            for c in cols {
                let (v, t): (Vec<Vector3>, Vec<[u32; 3]>) = match &c.shape {
                    Shape::Mesh(path, scale) => {
                        let (v, t) =
                            crate::collision::mesh_triangles(path, scale).map_err(|reason| {
                                crate::HandError::BadMesh {
                                    path: kin.path.clone(),
                                    link: kin.links[l].clone(),
                                    mesh: path.clone(),
                                    reason,
                                }
                            })?;
                        (
                            v.iter().map(|p| Vector3::new(p[0], p[1], p[2])).collect(),
                            t,
                        )
                    }
                    Shape::Box(d) => from_parry(
                        Cuboid::new(parry3d_f64::math::Vector::new(d[0], d[1], d[2]) * 0.5)
                            .to_trimesh(),
                        None,
                    ),
                    Shape::Sphere(r) => {
                        from_parry(Ball::new(*r).to_trimesh(around, around / 2), None)
                    }
                    // parry's cylinders and this capsule constructor run along y; URDF's along z.
                    Shape::Cylinder(r, len) => from_parry(
                        Cylinder::new(len / 2.0, *r).to_trimesh(around),
                        Some(Isometry3::rotation(
                            nalgebra::Vector3::x() * std::f64::consts::FRAC_PI_2,
                        )),
                    ),
                    Shape::Capsule(r, len) => from_parry(
                        Capsule::new_z(len / 2.0, *r).to_trimesh(around, around / 2),
                        None,
                    ),
                };
                let vertices = v
                    .iter()
                    .map(|p| (c.origin * Point3::from(*p)).coords)
                    .collect();
                parts.push(LinkMesh {
                    link: l,
                    vertices,
                    triangles: t,
                });
            }
        }
        Ok(Self { parts })
    }

    /// Every part's vertices placed by forward kinematics (`ws`) and the hand pose (object
    /// frame), with its triangles.
    pub fn posed<'a>(
        &'a self,
        ws: &'a Workspace,
        pose: &'a Isometry3<f64>,
    ) -> impl Iterator<Item = (usize, Vec<Vector3>, &'a [[u32; 3]])> + 'a {
        self.parts.iter().map(move |p| {
            let f = pose * ws.links[p.link];
            (
                p.link,
                p.vertices
                    .iter()
                    .map(|v| (f * Point3::from(*v)).coords)
                    .collect(),
                p.triangles.as_slice(),
            )
        })
    }

    /// Points on every triangle at most about `spacing` apart (vertices, edge points and a
    /// triangular lattice inside), in the link frames: `(link, point)`.
    pub fn surface_points(&self, spacing: f64) -> Vec<(usize, Vector3)> {
        let s = if spacing.is_finite() && spacing > 1e-5 {
            spacing
        } else {
            1e-3
        };
        // At most about two million lattice points in all: the spacing widens for meshes too
        // large to sample at the one asked for.
        let area: f64 = self
            .parts
            .iter()
            .flat_map(|p| {
                p.triangles.iter().map(|t| {
                    let [a, b, c] = t.map(|i| p.vertices[i as usize]);
                    0.5 * (b - a).cross(&(c - a)).norm()
                })
            })
            .filter(|a| a.is_finite())
            .sum();
        let s = s.max((area / 2e6).sqrt());
        let mut out = Vec::new();
        for p in &self.parts {
            for v in &p.vertices {
                out.push((p.link, *v));
            }
            for t in &p.triangles {
                let [a, b, c] = t.map(|i| p.vertices[i as usize]);
                let longest = (b - a).norm().max((c - b).norm()).max((a - c).norm());
                let n = (longest / s).ceil() as usize;
                if n < 2 {
                    continue;
                }
                let n = n.min(200);
                for i in 0..=n {
                    for j in 0..=(n - i) {
                        let (u, w) = (i as f64 / n as f64, j as f64 / n as f64);
                        out.push((p.link, a + (b - a) * u + (c - a) * w));
                    }
                }
            }
        }
        out
    }
}

/// A parry tessellation (vertices, triangles) as ours, turned by `turn` when given.
fn from_parry(
    (v, t): (Vec<parry3d_f64::math::Vector>, Vec<[u32; 3]>),
    turn: Option<Isometry3<f64>>,
) -> (Vec<Vector3>, Vec<[u32; 3]>) {
    let v = v
        .iter()
        .map(|p| {
            let q = Point3::new(p.x, p.y, p.z);
            turn.map_or(q, |t| t * q).coords
        })
        .collect();
    (v, t)
}
