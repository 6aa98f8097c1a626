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
