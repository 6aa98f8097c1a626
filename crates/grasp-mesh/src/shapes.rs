//! Procedural meshes for tests and fixtures.

use crate::{Mesh, MeshError};

/// A closed ellipsoid with semi-axes `a`, lat/long tessellation (`rings` × `segments`), poles
/// included; about `2·rings·segments` faces.
pub fn ellipsoid(a: [f64; 3], rings: usize, segments: usize) -> Result<Mesh, MeshError> {
    let rings = rings.max(2);
    let segments = segments.max(3);
    let mut v = vec![[0.0, 0.0, a[2]]];
    for i in 1..rings {
        let th = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let ph = std::f64::consts::TAU * j as f64 / segments as f64;
            v.push([
                a[0] * th.sin() * ph.cos(),
                a[1] * th.sin() * ph.sin(),
                a[2] * th.cos(),
            ]);
        }
    }
    v.push([0.0, 0.0, -a[2]]);
    let south = (v.len() - 1) as u32;
    let idx = |i: usize, j: usize| (1 + (i - 1) * segments + j % segments) as u32;
    let mut f = Vec::new();
    for j in 0..segments {
        f.push([0, idx(1, j), idx(1, j + 1)]);
    }
    for i in 1..rings - 1 {
        for j in 0..segments {
            f.push([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)]);
            f.push([idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)]);
        }
    }
    for j in 0..segments {
        f.push([idx(rings - 1, j), south, idx(rings - 1, j + 1)]);
    }
    Mesh::from_triangles("ellipsoid", &v, &f).map(|(m, _)| m)
}

/// A signed distance-like function: negative inside, positive outside.
pub trait Implicit: Sync {
    /// The value at `p`.
    fn value(&self, p: [f64; 3]) -> f64;
}

impl<F: Fn([f64; 3]) -> f64 + Sync> Implicit for F {
    fn value(&self, p: [f64; 3]) -> f64 {
        self(p)
    }
}

/// Triangulates the zero level set of `f` inside the box `[lo, hi]` on a grid of `n` cells
/// along the longest side, by marching tetrahedra (six tetrahedra per cube along its main
/// diagonal, so no lookup tables and no ambiguous cases). Vertices on shared edges are shared.
/// Returns vertices and triangles wound outward (towards positive values).
pub fn marching_tetrahedra(
    f: &dyn Implicit,
    lo: [f64; 3],
    hi: [f64; 3],
    n: usize,
) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let h = ext.iter().cloned().fold(0.0f64, f64::max) / n as f64;
    let dims = [
        (ext[0] / h).ceil() as usize + 1,
        (ext[1] / h).ceil() as usize + 1,
        (ext[2] / h).ceil() as usize + 1,
    ];
    let id = |i: usize, j: usize, k: usize| (i * dims[1] + j) * dims[2] + k;
    let pos = |i: usize, j: usize, k: usize| {
        [
            lo[0] + i as f64 * h,
            lo[1] + j as f64 * h,
            lo[2] + k as f64 * h,
        ]
    };
    let mut vals = vec![0.0f64; dims[0] * dims[1] * dims[2]];
    for i in 0..dims[0] {
        for j in 0..dims[1] {
            for k in 0..dims[2] {
                let v = f.value(pos(i, j, k));
                // Nudge exact zeros so that no vertex sits on the surface.
                vals[id(i, j, k)] = if v == 0.0 { 1e-12 } else { v };
            }
        }
    }
    let corners = [
        [0, 0, 0],
        [1, 0, 0],
        [1, 1, 0],
        [0, 1, 0],
        [0, 0, 1],
        [1, 0, 1],
        [1, 1, 1],
        [0, 1, 1],
    ];
    // Six tetrahedra sharing the diagonal 0–6.
    let tets = [
        [0, 1, 2, 6],
        [0, 2, 3, 6],
        [0, 3, 7, 6],
        [0, 7, 4, 6],
        [0, 4, 5, 6],
        [0, 5, 1, 6],
    ];
    let mut verts: Vec<[f64; 3]> = Vec::new();
    let mut edge_vertex: std::collections::HashMap<(usize, usize), u32> =
        std::collections::HashMap::new();
    let mut tris = Vec::new();
    for i in 0..dims[0] - 1 {
        for j in 0..dims[1] - 1 {
            for k in 0..dims[2] - 1 {
                let g: Vec<usize> = corners
                    .iter()
                    .map(|c| id(i + c[0], j + c[1], k + c[2]))
                    .collect();
                let p: Vec<[f64; 3]> = corners
                    .iter()
                    .map(|c| pos(i + c[0], j + c[1], k + c[2]))
                    .collect();
                for t in &tets {
                    let inside: Vec<usize> =
                        t.iter().copied().filter(|&c| vals[g[c]] < 0.0).collect();
                    if inside.is_empty() || inside.len() == 4 {
                        continue;
                    }
                    let outside: Vec<usize> =
                        t.iter().copied().filter(|&c| vals[g[c]] >= 0.0).collect();
                    let mut vertex = |a: usize, b: usize| -> u32 {
                        let key = (g[a].min(g[b]), g[a].max(g[b]));
                        *edge_vertex.entry(key).or_insert_with(|| {
                            let (va, vb) = (vals[g[a]], vals[g[b]]);
                            let s = va / (va - vb);
                            verts.push([
                                p[a][0] + s * (p[b][0] - p[a][0]),
                                p[a][1] + s * (p[b][1] - p[a][1]),
                                p[a][2] + s * (p[b][2] - p[a][2]),
                            ]);
                            (verts.len() - 1) as u32
                        })
                    };
                    let mut emit: Vec<[u32; 3]> = Vec::new();
                    match inside.len() {
                        1 => emit.push([
                            vertex(inside[0], outside[0]),
                            vertex(inside[0], outside[1]),
                            vertex(inside[0], outside[2]),
                        ]),
                        3 => emit.push([
                            vertex(outside[0], inside[0]),
                            vertex(outside[0], inside[1]),
                            vertex(outside[0], inside[2]),
                        ]),
                        _ => {
                            let (a, b, c, d) = (
                                vertex(inside[0], outside[0]),
                                vertex(inside[0], outside[1]),
                                vertex(inside[1], outside[1]),
                                vertex(inside[1], outside[0]),
                            );
                            emit.push([a, b, c]);
                            emit.push([a, c, d]);
                        }
                    }
                    // Orient each triangle from the inside corners towards the outside ones.
                    let ci = centroid(&inside.iter().map(|&c| p[c]).collect::<Vec<_>>());
                    let co = centroid(&outside.iter().map(|&c| p[c]).collect::<Vec<_>>());
                    let dir = [co[0] - ci[0], co[1] - ci[1], co[2] - ci[2]];
                    for mut tri in emit {
                        if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
                            continue;
                        }
                        let [a, b, c] = tri.map(|v| verts[v as usize]);
                        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                        let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
                        let nrm = [
                            e1[1] * e2[2] - e1[2] * e2[1],
                            e1[2] * e2[0] - e1[0] * e2[2],
                            e1[0] * e2[1] - e1[1] * e2[0],
                        ];
                        if nrm[0] * dir[0] + nrm[1] * dir[1] + nrm[2] * dir[2] < 0.0 {
                            tri.swap(1, 2);
                        }
                        tris.push(tri);
                    }
                }
            }
        }
    }
    (verts, tris)
}

fn centroid(p: &[[f64; 3]]) -> [f64; 3] {
    let n = p.len() as f64;
    [
        p.iter().map(|q| q[0]).sum::<f64>() / n,
        p.iter().map(|q| q[1]).sum::<f64>() / n,
        p.iter().map(|q| q[2]).sum::<f64>() / n,
    ]
}

/// Polynomial smooth minimum (smooth union) with blend radius `k`.
pub fn smin(a: f64, b: f64, k: f64) -> f64 {
    let h = (0.5 + 0.5 * (b - a) / k).clamp(0.0, 1.0);
    b + (a - b) * h - k * h * (1.0 - h)
}

/// Distance-like value of an axis-aligned ellipsoid centred at `c` with semi-axes `r`
/// (exact on the surface, scaled by the smallest semi-axis elsewhere).
pub fn ellipsoid_sdf(p: [f64; 3], c: [f64; 3], r: [f64; 3]) -> f64 {
    let q = [
        (p[0] - c[0]) / r[0],
        (p[1] - c[1]) / r[1],
        (p[2] - c[2]) / r[2],
    ];
    let len = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
    (len - 1.0) * r.iter().cloned().fold(f64::INFINITY, f64::min)
}

/// Exact distance to a capsule (segment `a`–`b`, radius `r`).
pub fn capsule_sdf(p: [f64; 3], a: [f64; 3], b: [f64; 3], r: f64) -> f64 {
    let pa = [p[0] - a[0], p[1] - a[1], p[2] - a[2]];
    let ba = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let t = ((pa[0] * ba[0] + pa[1] * ba[1] + pa[2] * ba[2])
        / (ba[0] * ba[0] + ba[1] * ba[1] + ba[2] * ba[2]))
        .clamp(0.0, 1.0);
    let d = [pa[0] - ba[0] * t, pa[1] - ba[1] * t, pa[2] - ba[2] * t];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() - r
}

/// Our four fixture objects, standing in for Paper B's bunny, plane, dinopet and homer (which
/// we cannot ship): each is an implicit shape, its grid resolution, and the face count the
/// mesh is simplified to.
pub struct FixtureObject {
    /// File stem.
    pub name: &'static str,
    /// What it stands in for.
    pub role: &'static str,
    /// The implicit surface.
    pub shape: fn([f64; 3]) -> f64,
    /// Bounding box.
    pub bounds: ([f64; 3], [f64; 3]),
    /// Grid cells along the longest side.
    pub resolution: usize,
    /// Faces after simplification.
    pub faces: usize,
}

fn pebble(p: [f64; 3]) -> f64 {
    // A smooth convex superellipsoid-like pebble.
    let q = [p[0] / 1.0, p[1] / 0.7, p[2] / 0.45];
    (q[0].powi(4) + q[1].powi(4) + q[2].powi(4)).powf(0.25) - 1.0
}

fn quadruped(p: [f64; 3]) -> f64 {
    // Body, four legs, neck, head and tail: deeply concave between the limbs (dinopet-like).
    let mut d = ellipsoid_sdf(p, [0.0, 0.0, 0.0], [0.9, 0.38, 0.35]);
    for (x, y) in [(0.55, 0.22), (0.55, -0.22), (-0.55, 0.22), (-0.55, -0.22)] {
        d = smin(
            d,
            capsule_sdf(p, [x, y, -0.1], [x * 1.05, y * 1.2, -0.85], 0.11),
            0.08,
        );
    }
    d = smin(
        d,
        capsule_sdf(p, [0.7, 0.0, 0.15], [1.05, 0.0, 0.7], 0.13),
        0.1,
    );
    d = smin(
        d,
        ellipsoid_sdf(p, [1.2, 0.0, 0.82], [0.3, 0.17, 0.17]),
        0.08,
    );
    d = smin(
        d,
        capsule_sdf(p, [-0.8, 0.0, 0.05], [-1.5, 0.0, 0.35], 0.08),
        0.08,
    );
    d
}

fn airplane(p: [f64; 3]) -> f64 {
    // Fuselage, thin swept wings, tailplane and fin (plane-like thin features).
    let mut d = ellipsoid_sdf(p, [0.0, 0.0, 0.0], [1.3, 0.14, 0.14]);
    let wing = |p: [f64; 3], x0: f64, span: f64, chord: f64, thick: f64, sweep: f64| {
        let y = p[1].abs();
        let xs = p[0] - (x0 - sweep * y);
        ellipsoid_sdf([xs, y, p[2]], [0.0, 0.0, 0.0], [chord, span, thick])
    };
    d = smin(d, wing(p, 0.1, 1.25, 0.28, 0.045, 0.35), 0.05);
    d = smin(d, wing(p, -1.05, 0.45, 0.14, 0.035, 0.3), 0.04);
    d = smin(
        d,
        ellipsoid_sdf(p, [-1.1, 0.0, 0.25], [0.2, 0.035, 0.28]),
        0.04,
    );
    d
}

fn figure(p: [f64; 3]) -> f64 {
    // A detailed humanoid figure (homer-like) with ridged surface detail.
    let mut d = ellipsoid_sdf(p, [0.0, 0.0, 0.0], [0.42, 0.32, 0.55]);
    d = smin(
        d,
        ellipsoid_sdf(p, [0.0, 0.0, 0.78], [0.25, 0.24, 0.28]),
        0.08,
    );
    for s in [1.0, -1.0] {
        d = smin(
            d,
            capsule_sdf(p, [0.0, 0.36 * s, 0.3], [0.25, 0.75 * s, -0.15], 0.09),
            0.07,
        );
        d = smin(
            d,
            capsule_sdf(p, [0.0, 0.16 * s, -0.4], [0.05, 0.2 * s, -1.25], 0.12),
            0.07,
        );
    }
    // Fine ridges: many small-scale features for a dense mesh.
    let ridge = 0.008 * ((p[0] * 40.0).sin() * (p[1] * 40.0).sin() + (p[2] * 37.0).sin());
    d + ridge
}

/// The four fixture objects.
pub fn fixture_objects() -> Vec<FixtureObject> {
    vec![
        FixtureObject {
            name: "pebble",
            role: "smooth convex",
            shape: pebble,
            bounds: ([-1.1, -0.8, -0.55], [1.1, 0.8, 0.55]),
            resolution: 90,
            faces: 10_000,
        },
        FixtureObject {
            name: "quadruped",
            role: "highly concave with limbs (dinopet-like)",
            shape: quadruped,
            bounds: ([-1.65, -0.55, -1.05], [1.6, 0.55, 1.1]),
            resolution: 140,
            faces: 9_000,
        },
        FixtureObject {
            name: "airplane",
            role: "thin features with wings (plane-like)",
            shape: airplane,
            bounds: ([-1.45, -1.45, -0.4], [1.45, 1.45, 0.6]),
            resolution: 230,
            faces: 17_354,
        },
        FixtureObject {
            name: "figure",
            role: "detailed, ≥ 50k faces (homer/bunny-like)",
            shape: figure,
            bounds: ([-0.6, -1.0, -1.45], [0.6, 1.0, 1.15]),
            resolution: 230,
            faces: 52_000,
        },
    ]
}

/// Exact distance to a capped cylinder along z (`z0 ≤ z ≤ z1`, radius `r`, axis through
/// `(cx, cy)`).
pub fn cylinder_sdf(p: [f64; 3], c: [f64; 2], z0: f64, z1: f64, r: f64) -> f64 {
    let radial = ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)).sqrt() - r;
    let axial = (z0 - p[2]).max(p[2] - z1);
    let outside = (radial.max(0.0).powi(2) + axial.max(0.0).powi(2)).sqrt();
    outside + radial.max(axial).min(0.0)
}

/// Exact distance to an axis-aligned box with half-sizes `h` centred at `c`, edges rounded by
/// `round` (the box grows by it).
pub fn box_sdf(p: [f64; 3], c: [f64; 3], h: [f64; 3], round: f64) -> f64 {
    let q = [
        (p[0] - c[0]).abs() - h[0],
        (p[1] - c[1]).abs() - h[1],
        (p[2] - c[2]).abs() - h[2],
    ];
    let outside = (q[0].max(0.0).powi(2) + q[1].max(0.0).powi(2) + q[2].max(0.0).powi(2)).sqrt();
    outside + q[0].max(q[1]).max(q[2]).min(0.0) - round
}

/// Exact distance to a torus in the xz-plane (axis y) centred at `c`, radii `big`, `small`.
pub fn torus_y_sdf(p: [f64; 3], c: [f64; 3], big: f64, small: f64) -> f64 {
    let (x, y, z) = (p[0] - c[0], p[1] - c[1], p[2] - c[2]);
    let ring = (x * x + z * z).sqrt() - big;
    (ring * ring + y * y).sqrt() - small
}

/// Paper D's rivella bottle (metres): a 0.5 l PET bottle, body Ø 66 mm, 230 mm tall with its
/// shoulder, neck and cap.
fn rivella(p: [f64; 3]) -> f64 {
    let body = cylinder_sdf(p, [0.0, 0.0], 0.004, 0.150, 0.029) - 0.004;
    let shoulder = capsule_sdf(p, [0.0, 0.0, 0.150], [0.0, 0.0, 0.185], 0.018);
    let neck = cylinder_sdf(p, [0.0, 0.0], 0.180, 0.230, 0.0135) - 0.001;
    // A blend of 8 mm widens the body by at most 2 mm at the shoulder.
    smin(smin(body, shoulder, 0.008), neck, 0.006)
}

fn rivella_big(p: [f64; 3]) -> f64 {
    4.0 * rivella([p[0] / 4.0, p[1] / 4.0, p[2] / 4.0])
}

/// A cereal-box-like box, 60 × 95 × 150 mm, 3 mm edge rounding.
fn d_box(p: [f64; 3]) -> f64 {
    box_sdf(p, [0.0, 0.0, 0.075], [0.027, 0.0445, 0.072], 0.003)
}

/// A pen: Ø 11 mm, 145 mm long, rounded ends.
fn pen(p: [f64; 3]) -> f64 {
    capsule_sdf(p, [-0.067, 0.0, 0.0], [0.067, 0.0, 0.0], 0.0055)
}

/// A jug: Ø 110 mm body 150 mm tall, a rolled lip and a handle ring on its side.
fn jug(p: [f64; 3]) -> f64 {
    let body = cylinder_sdf(p, [0.0, 0.0], 0.005, 0.150, 0.050) - 0.005;
    let lip = torus_y_sdf([p[0], p[2] - 0.150, p[1]], [0.0, 0.0, 0.0], 0.052, 0.006);
    let handle = torus_y_sdf(p, [0.068, 0.0, 0.085], 0.038, 0.009);
    smin(smin(body, lip, 0.006), handle, 0.012)
}

/// A ball, Ø 70 mm.
fn ball(p: [f64; 3]) -> f64 {
    (p[0] * p[0] + p[1] * p[1] + (p[2] - 0.035).powi(2)).sqrt() - 0.035
}

/// A door key, 4 mm thick: a Ø 28 mm bow and a 45 mm blade with three teeth, every edge
/// rounded by 1 mm (no hole through the bow: the simplifier tore the thin ring around it).
fn key(p: [f64; 3]) -> f64 {
    let (t, r) = (0.0005, 0.001);
    let bow = cylinder_sdf(p, [-0.02, 0.0], -t, t, 0.013);
    let blade = box_sdf(p, [0.0165, 0.0, 0.0], [0.0225, 0.003, t], 0.0);
    let mut d = smin(bow, blade, 0.003);
    for x in [0.012, 0.022, 0.032] {
        d = smin(
            d,
            box_sdf(p, [x, -0.0065, 0.0], [0.0015, 0.002, t], 0.0),
            0.0015,
        );
    }
    d - r
}

/// A large disk: Ø 240 mm, 25 mm thick (the SDH must spread its coupled joint to span it).
fn disk(p: [f64; 3]) -> f64 {
    cylinder_sdf(p, [0.0, 0.0], 0.0, 0.025, 0.117) - 0.003
}

/// Paper D's objects (§4, Fig. 5 and 8), in metres: the two the manifold evolves on (rivella,
/// box), four it is evaluated on (pen, jug, ball, key) and the two that continue the evolution
/// (rivellabig = rivella × 4, disk). D gives no dimensions; these are everyday sizes, stated in
/// each shape's comment.
pub fn paper_d_objects() -> Vec<FixtureObject> {
    vec![
        FixtureObject {
            name: "rivella",
            role: "Paper D's rivella bottle (Ø 66 mm, 230 mm)",
            shape: rivella,
            bounds: ([-0.04, -0.04, -0.005], [0.04, 0.04, 0.24]),
            resolution: 150,
            faces: 4_000,
        },
        FixtureObject {
            name: "box",
            role: "Paper D's box (60 × 95 × 150 mm)",
            shape: d_box,
            bounds: ([-0.036, -0.054, -0.006], [0.036, 0.054, 0.156]),
            resolution: 120,
            faces: 2_000,
        },
        FixtureObject {
            name: "pen",
            role: "Paper D's pen (Ø 11 mm, 145 mm)",
            shape: pen,
            bounds: ([-0.08, -0.01, -0.01], [0.08, 0.01, 0.01]),
            resolution: 240,
            faces: 3_000,
        },
        FixtureObject {
            name: "jug",
            role: "Paper D's jug (Ø 117 mm at the lip, 157 mm tall, with a handle)",
            shape: jug,
            bounds: ([-0.065, -0.065, -0.002], [0.125, 0.065, 0.165]),
            resolution: 160,
            faces: 6_000,
        },
        FixtureObject {
            name: "ball",
            role: "Paper D's ball (Ø 70 mm)",
            shape: ball,
            bounds: ([-0.04, -0.04, -0.005], [0.04, 0.04, 0.075]),
            resolution: 100,
            faces: 3_000,
        },
        FixtureObject {
            name: "key",
            role: "Paper D's key (74 × 28 mm, 4 mm thick)",
            shape: key,
            bounds: ([-0.038, -0.016, -0.004], [0.044, 0.016, 0.004]),
            resolution: 330,
            faces: 8_000,
        },
        FixtureObject {
            name: "rivellabig",
            role: "Paper D's rivellabig (the rivella bottle × 4)",
            shape: rivella_big,
            bounds: ([-0.16, -0.16, -0.02], [0.16, 0.16, 0.96]),
            resolution: 150,
            faces: 4_000,
        },
        FixtureObject {
            name: "disk",
            role: "Paper D's large disk (Ø 240 mm, 31 mm)",
            shape: disk,
            bounds: ([-0.125, -0.125, -0.008], [0.125, 0.125, 0.033]),
            resolution: 200,
            faces: 2_400,
        },
    ]
}

/// Generates a fixture object: marching tetrahedra, then quadric simplification to its face
/// count. Deterministic.
pub fn generate(obj: &FixtureObject) -> Result<Mesh, MeshError> {
    let (v, f) = marching_tetrahedra(&obj.shape, obj.bounds.0, obj.bounds.1, obj.resolution);
    let (dense, _) = Mesh::from_triangles(obj.name, &v, &f)?;
    let simplified = crate::hierarchy::simplify_mesh(&dense, obj.faces)?;
    // Back to the object's own frame, so the file is in "input" units.
    let t = *simplified.transform();
    let verts: Vec<[f64; 3]> = simplified
        .vertices()
        .iter()
        .map(|p| t.to_input(p))
        .map(|p| [p.x, p.y, p.z])
        .collect();
    Mesh::from_triangles(obj.name, &verts, simplified.faces()).map(|(m, _)| m)
}

/// Writes a mesh (input frame) as OBJ with six decimals: byte-identical for identical meshes.
pub fn write_obj(path: &std::path::Path, mesh: &Mesh, header: &str) -> Result<(), MeshError> {
    write_obj_with(path, mesh, header, 6)
}

/// [`write_obj`] with `decimals` decimals (objects in metres need more than six: rounding a
/// millimetre-sized feature to 1 µm can collapse its thinnest triangles).
pub fn write_obj_with(
    path: &std::path::Path,
    mesh: &Mesh,
    header: &str,
    decimals: usize,
) -> Result<(), MeshError> {
    use std::fmt::Write as _;
    let t = mesh.transform();
    let mut s = String::new();
    for line in header.lines() {
        let _ = writeln!(s, "# {line}");
    }
    for v in mesh.vertices() {
        let p = t.to_input(v);
        let _ = writeln!(
            s,
            "v {:.*} {:.*} {:.*}",
            decimals, p.x, decimals, p.y, decimals, p.z
        );
    }
    for f in mesh.faces() {
        let _ = writeln!(s, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    std::fs::write(path, s).map_err(|e| MeshError::Io {
        path: path.to_path_buf(),
        source: e,
    })
}
