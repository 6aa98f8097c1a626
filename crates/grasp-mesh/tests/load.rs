//! Loading and repairing meshes: real scans (when ../shared is present) and malformed files.
#![allow(clippy::needless_range_loop)]

use grasp_mesh::{Mesh, MeshError, MeshWarning};
use std::path::{Path, PathBuf};

fn shared_objects() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/fixtures/objects");
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!(
            "skipping: {} not found (the third-party scans live in ../shared)",
            p.display()
        );
        None
    }
}

#[test]
fn every_real_scan_loads_and_normalises() {
    let Some(dir) = shared_objects() else { return };
    let mut n = 0;
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    entries.sort();
    for path in entries {
        if !matches!(
            path.extension().and_then(|e| e.to_str()),
            Some("obj" | "stl" | "ply")
        ) {
            continue;
        }
        let (mesh, warnings) =
            Mesh::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(mesh.face_count() > 100, "{}", path.display());
        let far = mesh
            .vertices()
            .iter()
            .map(|v| v.norm())
            .fold(0.0f64, f64::max);
        assert!(
            (far - 1.0).abs() < 1e-9,
            "{}: farthest vertex at {far}",
            path.display()
        );
        let c: nalgebra::Vector3<f64> = mesh
            .midpoints()
            .iter()
            .zip(mesh.areas())
            .map(|(m, a)| m * *a)
            .sum::<nalgebra::Vector3<f64>>()
            / mesh.area();
        assert!(c.norm() < 1e-9, "{}: centroid at {c:?}", path.display());
        for nrm in mesh.normals() {
            assert!((nrm.norm() - 1.0).abs() < 1e-9);
        }
        if path.file_name().unwrap() == "stanford_bunny.obj" {
            assert!(
                warnings
                    .iter()
                    .any(|w| matches!(w, MeshWarning::BoundaryEdges(_))),
                "the bunny has holes: {warnings:?}"
            );
        }
        eprintln!(
            "{}: {} faces, warnings: {:?}",
            path.file_name().unwrap().to_string_lossy(),
            mesh.face_count(),
            warnings
        );
        n += 1;
    }
    assert!(n >= 10);
}

fn write(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("grasp-mesh-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const TETRA_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n";

#[test]
fn a_clean_tetrahedron_has_outward_normals_and_no_warnings() {
    let (m, w) = Mesh::load(&write("tetra.obj", TETRA_OBJ)).unwrap();
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(m.face_count(), 4);
    for (n, c) in m.normals().iter().zip(m.midpoints()) {
        assert!(n.dot(c) > 0.0, "outward");
    }
    assert_eq!(
        m.ring1(0).len(),
        4,
        "every face of a tetrahedron shares a vertex with every other"
    );
}

#[test]
fn inconsistent_winding_and_inward_orientation_are_repaired() {
    // Two faces flipped relative to the rest, then everything inward.
    let bad = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 2 3 4\nf 1 3 4\n";
    let (m, w) = Mesh::load(&write("flip.obj", bad)).unwrap();
    assert!(
        w.iter().any(|x| matches!(
            x,
            MeshWarning::ReorientedFaces(_) | MeshWarning::FlippedComponents(_)
        )),
        "{w:?}"
    );
    for (n, c) in m.normals().iter().zip(m.midpoints()) {
        assert!(n.dot(c) > 0.0);
    }
}

#[test]
fn malformed_files_give_typed_errors_naming_the_file() {
    let p = write("nan.obj", "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    let e = Mesh::load(&p).unwrap_err();
    assert!(
        matches!(e, MeshError::NonFinite { .. } | MeshError::Parse { .. }),
        "{e}"
    );
    assert!(e.to_string().contains("nan.obj"));
    let p = write(
        "range.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
    );
    let e = Mesh::load(&p).unwrap_err();
    assert!(
        matches!(
            e,
            MeshError::IndexOutOfRange {
                face: 0,
                index: 7,
                ..
            }
        ),
        "{e}"
    );
    let p = write(
        "negative.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 -5\n",
    );
    let e = Mesh::load(&p).unwrap_err().to_string();
    assert!(e.contains("negative vertex index -5"), "{e}");
    let p = write("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
    assert!(matches!(
        Mesh::load(&p).unwrap_err(),
        MeshError::Empty { .. }
    ));
    let p = write("none.obj", "# nothing\n");
    assert!(matches!(
        Mesh::load(&p).unwrap_err(),
        MeshError::Empty { .. }
    ));
    assert!(matches!(
        Mesh::load(&write("x.off", "OFF\n")).unwrap_err(),
        MeshError::UnsupportedFormat { .. }
    ));
    assert!(matches!(
        Mesh::load(Path::new("/no/such/mesh.stl")).unwrap_err(),
        MeshError::Io { .. }
    ));
    let p = write(
        "garbage.stl",
        "solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0\n",
    );
    assert!(Mesh::load(&p).is_err());
    let p = write(
        "garbage.ply",
        "ply\nformat ascii 1.0\nelement vertex 2\nend_header\n1 2\n",
    );
    assert!(Mesh::load(&p).is_err());
}

#[test]
fn stl_and_ply_ascii_and_binary_agree_with_obj() {
    let (obj, _) = Mesh::load(&write("t.obj", TETRA_OBJ)).unwrap();
    let v = [
        [0.0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let f = [[0usize, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]];
    // ASCII STL.
    let mut s = String::from("solid t\n");
    for t in &f {
        s.push_str(" facet normal 0 0 0\n  outer loop\n");
        for &i in t {
            s.push_str(&format!("   vertex {} {} {}\n", v[i][0], v[i][1], v[i][2]));
        }
        s.push_str("  endloop\n endfacet\n");
    }
    s.push_str("endsolid t\n");
    let (a, _) = Mesh::load(&write("t.stl", &s)).unwrap();
    // Binary STL.
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&(f.len() as u32).to_le_bytes());
    for t in &f {
        b.extend_from_slice(&[0u8; 12]);
        for &i in t {
            for k in 0..3 {
                b.extend_from_slice(&v[i][k].to_le_bytes());
            }
        }
        b.extend_from_slice(&[0u8; 2]);
    }
    let dir = std::env::temp_dir().join(format!("grasp-mesh-test-{}", std::process::id()));
    std::fs::write(dir.join("tb.stl"), &b).unwrap();
    let (bs, _) = Mesh::load(&dir.join("tb.stl")).unwrap();
    // A header count that disagrees with the file's size is refused, naming both.
    for count in [2u32, 5, 0, u32::MAX] {
        let mut bad = b.clone();
        bad[80..84].copy_from_slice(&count.to_le_bytes());
        std::fs::write(dir.join("tb_bad.stl"), &bad).unwrap();
        let e = Mesh::load(&dir.join("tb_bad.stl")).unwrap_err().to_string();
        assert!(
            e.contains(&format!("counts {count} triangles")) && e.contains("4.0"),
            "{e}"
        );
    }
    // So is a truncated file.
    std::fs::write(dir.join("tb_cut.stl"), &b[..b.len() - 7]).unwrap();
    assert!(Mesh::load(&dir.join("tb_cut.stl")).is_err());
    // Binary little-endian PLY.
    let mut p = b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    for q in &v {
        for k in 0..3 {
            p.extend_from_slice(&q[k].to_le_bytes());
        }
    }
    for t in &f {
        p.push(3);
        for &i in t {
            p.extend_from_slice(&(i as i32).to_le_bytes());
        }
    }
    std::fs::write(dir.join("tb.ply"), &p).unwrap();
    let (bp, _) = Mesh::load(&dir.join("tb.ply")).unwrap();
    for m in [&a, &bs, &bp] {
        assert_eq!(m.face_count(), obj.face_count());
        assert!((m.area() - obj.area()).abs() < 1e-6);
        assert!((m.transform().scale - obj.transform().scale).abs() < 1e-6);
    }
}

/// An ellipsoid scaled by `s` and translated by `t`, through `from_triangles`.
fn scaled_ellipsoid(s: f64, t: f64) -> Result<(Mesh, Vec<MeshWarning>), MeshError> {
    let e = grasp_mesh::shapes::ellipsoid([0.06, 0.04, 0.03], 12, 24).unwrap();
    let tr = e.transform();
    let v: Vec<[f64; 3]> = e
        .vertices()
        .iter()
        .map(|p| {
            let q = tr.to_input(p);
            [q.x * s + t, q.y * s + t, q.z * s + t]
        })
        .collect();
    Mesh::from_triangles("scaled", &v, e.faces())
}

/// Meshes in any units load to the same normalised shape: huge and tiny coordinates neither
/// overflow (areas of a mesh in 1e80 units were inf and its centre NaN) nor underflow; a mesh
/// far from the origin is welded correctly (absolute weld keys saturated at ~2e9 units) and
/// warned about.
#[test]
fn scale_and_translation_do_not_change_the_mesh() {
    let (base, w) = scaled_ellipsoid(1.0, 0.0).unwrap();
    assert!(w.is_empty(), "{w:?}");
    for s in [1e-150, 1e-20, 1e3, 1e80, 1e300] {
        let (m, w) = scaled_ellipsoid(s, 0.0).unwrap();
        assert!(w.is_empty(), "scale {s}: {w:?}");
        assert_eq!(m.faces(), base.faces(), "scale {s}");
        for (a, b) in m.vertices().iter().zip(base.vertices()) {
            assert!((a - b).norm() < 1e-12, "scale {s}");
        }
        assert!((m.transform().scale / (s * base.transform().scale) - 1.0).abs() < 1e-12);
        assert!(m.areas().iter().all(|a| a.is_finite() && *a > 0.0));
    }
    let (m, w) = scaled_ellipsoid(1.0, 2e9).unwrap();
    assert_eq!(m.face_count(), base.face_count(), "{w:?}");
    assert!(
        !w.iter()
            .any(|w| matches!(w, MeshWarning::WeldedVertices(_))),
        "{w:?}"
    );
    assert!(
        w.iter().any(|w| matches!(w, MeshWarning::FarFromOrigin(_))),
        "{w:?}"
    );
    let far = w
        .iter()
        .find(|w| matches!(w, MeshWarning::FarFromOrigin(_)))
        .unwrap();
    assert!(far.to_string().contains("significant digits"), "{far}");
    // A span beyond f64's range (3.4e308) still loads: the work happens at a power-of-two scale.
    let v = [[-1.7e308, 0.0, 0.0], [1.7e308, 0.0, 0.0], [0.0, 1e308, 0.0]];
    let (m, _) = Mesh::from_triangles("wide", &v, &[[0, 1, 2]]).unwrap();
    assert!(m.transform().scale.is_finite() && m.areas()[0] > 0.0);
}
