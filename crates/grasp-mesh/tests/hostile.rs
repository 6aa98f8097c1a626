//! Hostile meshes through the public API: mutations of OBJ, ASCII/binary STL and PLY files,
//! and extreme coordinates. Loading returns a mesh or a typed error; a loaded mesh is finite and
//! normalised, and a hierarchy and a short optimisation on it finish without a panic. Longer
//! run: `PROPTEST_CASES=100000 PROPTEST_RNG_SEED=7 cargo test --release -p grasp-mesh --test hostile`.

#[path = "../../grasp-wrench/tests/support/seeded.rs"]
mod seeded;

#[path = "../../grasp-wrench/tests/support/mutate.rs"]
mod mutate;

use grasp_mesh::io::MeshFormat;
use grasp_mesh::shapes::ellipsoid;
use grasp_mesh::{Hierarchy, HierarchyParams, Mesh, PlanParams, multilevel};
use proptest::prelude::*;

/// A small ellipsoid in each format.
fn bases() -> Vec<(MeshFormat, Vec<u8>)> {
    let e = ellipsoid([0.05, 0.03, 0.02], 5, 8).unwrap();
    let t = e.transform();
    let v: Vec<[f64; 3]> = e
        .vertices()
        .iter()
        .map(|p| {
            let q = t.to_input(p);
            [q.x, q.y, q.z]
        })
        .collect();
    let mut obj = String::new();
    for p in &v {
        obj.push_str(&format!("v {} {} {}\n", p[0], p[1], p[2]));
    }
    for f in e.faces() {
        obj.push_str(&format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1));
    }
    let mut ascii = String::from("solid e\n");
    let mut bin = vec![0u8; 80];
    bin.extend_from_slice(&(e.faces().len() as u32).to_le_bytes());
    for f in e.faces() {
        ascii.push_str(" facet normal 0 0 0\n  outer loop\n");
        bin.extend_from_slice(&[0u8; 12]);
        for &i in f {
            let p = v[i as usize];
            ascii.push_str(&format!("   vertex {} {} {}\n", p[0], p[1], p[2]));
            for x in p {
                bin.extend_from_slice(&(x as f32).to_le_bytes());
            }
        }
        bin.extend_from_slice(&[0u8; 2]);
        ascii.push_str("  endloop\n endfacet\n");
    }
    ascii.push_str("endsolid e\n");
    let mut ply = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        v.len(),
        e.faces().len()
    );
    for p in &v {
        ply.push_str(&format!("{} {} {}\n", p[0], p[1], p[2]));
    }
    for f in e.faces() {
        ply.push_str(&format!("3 {} {} {}\n", f[0], f[1], f[2]));
    }
    let mut plyb = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        v.len(),
        e.faces().len()
    )
    .into_bytes();
    for p in &v {
        for x in p {
            plyb.extend_from_slice(&(*x as f32).to_le_bytes());
        }
    }
    for f in e.faces() {
        plyb.push(3);
        for &i in f {
            plyb.extend_from_slice(&(i as i32).to_le_bytes());
        }
    }
    vec![
        (MeshFormat::Obj, obj.into_bytes()),
        (MeshFormat::Stl, ascii.into_bytes()),
        (MeshFormat::Stl, bin),
        (MeshFormat::Ply, ply.into_bytes()),
        (MeshFormat::Ply, plyb),
    ]
}

/// Loads `bytes`; a mesh that loads must be usable.
fn exercise(format: MeshFormat, bytes: &[u8]) {
    let Ok((mesh, _)) = Mesh::from_bytes("hostile", bytes, format) else {
        return;
    };
    assert!(mesh.face_count() > 0);
    for v in mesh.vertices() {
        assert!(
            v.iter().all(|x| x.is_finite()) && v.norm() <= 1.0 + 1e-9,
            "{v}"
        );
    }
    assert!(mesh.normals().iter().all(|n| (n.norm() - 1.0).abs() < 1e-6));
    assert!(mesh.areas().iter().all(|a| a.is_finite() && *a > 0.0));
    let t = mesh.transform();
    assert!(t.scale.is_finite() && t.scale > 0.0 && t.centre.iter().all(|c| c.is_finite()));
    let params = HierarchyParams {
        top_faces: 8,
        coarsenings: 1,
    };
    if let Ok(h) = Hierarchy::build(&mesh, &params) {
        let top = h.level(h.len() - 1);
        if top.face_count() >= 3 {
            let p = PlanParams {
                max_steps: 5,
                ..Default::default()
            };
            if let Ok(r) = multilevel(&h, &[0, 1, 2], &p) {
                assert!(r.q.is_finite() && r.q >= 0.0);
            }
        }
    }
}

proptest! {
    #![proptest_config(seeded::config(192))]

    #[test]
    fn mutated_mesh_files(which in 0usize..5, edits in mutate::edits(8)) {
        let bases = bases();
        let (format, base) = &bases[which];
        exercise(*format, &mutate::apply(base, &edits));
    }

    #[test]
    fn extreme_coordinates(
        scale in prop_oneof![Just(1e-300), Just(1e-150), Just(1e150), Just(1e300), 1e-6..1e6f64],
        offset in prop_oneof![Just(0.0), Just(2e9), Just(1e12), Just(-1e15), Just(1e300), -10.0..10.0f64],
    ) {
        let e = ellipsoid([0.05, 0.03, 0.02], 5, 8).unwrap();
        let v: Vec<[f64; 3]> = e
            .vertices()
            .iter()
            .map(|p| [p.x * scale + offset, p.y * scale + offset, p.z * scale + offset])
            .collect();
        if let Ok((mesh, _)) = Mesh::from_triangles("extreme", &v, e.faces()) {
            assert!(mesh.vertices().iter().all(|p| p.iter().all(|x| x.is_finite())));
            assert!(mesh.transform().scale.is_finite());
        }
    }
}
