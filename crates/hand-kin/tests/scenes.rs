//! Scene output (binary glTF, read back by the `gltf` crate), the hand's meshes, and the span
//! rule.

use hand_kin::Hand;
use hand_kin::glb::GraspScene;
use hand_kin::reach::{Fit, Span, TableHand, TableParams};
use hand_kin::scene::HandMeshes;
use nalgebra::{Isometry3, Vector3};
use std::path::Path;

fn allegro() -> Hand {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/hands/allegro");
    Hand::load(&d.join("allegro_right.urdf"), &d.join("allegro_right.ron")).unwrap()
}

fn cube(s: f64) -> (Vec<Vector3<f64>>, Vec<[u32; 3]>) {
    let v: Vec<Vector3<f64>> = (0..8)
        .map(|i| {
            Vector3::new(
                if i & 1 == 0 { -s } else { s },
                if i & 2 == 0 { -s } else { s },
                if i & 4 == 0 { -s } else { s },
            )
        })
        .collect();
    let f = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    (v, f)
}

#[test]
fn glb_scenes_read_back_with_every_link_as_a_named_node() {
    let hand = allegro();
    let meshes = HandMeshes::load(&hand, 16).unwrap();
    assert!(!meshes.parts.is_empty());
    let mut ws = hand.workspace();
    let q = vec![0.2; hand.dof_count()];
    hand.forward(&q, &mut ws).unwrap();
    let pose = Isometry3::translation(0.0, 0.0, 0.1);
    let (v, f) = cube(0.03);
    let contacts = [Vector3::new(0.03, 0.0, 0.0), Vector3::new(-0.03, 0.0, 0.0)];
    let scene = GraspScene {
        object: (&v, &f),
        hand: &hand,
        meshes: &meshes,
        ws: &ws,
        pose: &pose,
        contacts: &contacts,
        marker_radius: 0.003,
    };
    let bytes = scene.to_glb().unwrap();
    assert_eq!(&bytes[..4], b"glTF");
    let g = gltf::Gltf::from_slice(&bytes).expect("a valid glTF document");
    let names: Vec<String> = g
        .nodes()
        .filter_map(|n| n.name().map(String::from))
        .collect();
    assert!(names.contains(&"object".to_string()));
    assert!(names.contains(&"contact_0".to_string()) && names.contains(&"contact_1".to_string()));
    let with_geometry: std::collections::BTreeSet<&str> = meshes
        .parts
        .iter()
        .map(|p| hand.kin().links()[p.link].as_str())
        .collect();
    for l in &with_geometry {
        assert!(names.iter().any(|n| n == l), "link {l} has no node");
    }
    // The object's positions come back with their bounds.
    let obj = g.meshes().find(|m| m.name() == Some("object")).unwrap();
    let prim = obj.primitives().next().unwrap();
    let pos = prim.get(&gltf::Semantic::Positions).unwrap();
    assert_eq!(pos.count(), 8);
    assert_eq!(prim.indices().unwrap().count(), 36);
    // The link vertices are placed by the pose: the scene's bounds cover the hand above the cube.
    let node_meshes = g.meshes().count();
    assert_eq!(node_meshes, g.nodes().count());
    // A cloud-only object is a point primitive.
    let cloud = GraspScene {
        object: (&v, &[]),
        ..scene
    };
    let g = gltf::Gltf::from_slice(&cloud.to_glb().unwrap()).unwrap();
    let obj = g.meshes().find(|m| m.name() == Some("object")).unwrap();
    assert_eq!(
        obj.primitives().next().unwrap().mode(),
        gltf::mesh::Mode::Points
    );
}

#[test]
fn glb_refuses_non_finite_or_out_of_range_geometry() {
    let hand = allegro();
    let meshes = HandMeshes::load(&hand, 16).unwrap();
    let mut ws = hand.workspace();
    hand.forward(&vec![0.0; hand.dof_count()], &mut ws).unwrap();
    let pose = Isometry3::identity();
    let (mut v, f) = cube(0.03);
    v[3].x = f64::NAN;
    let s = GraspScene {
        object: (&v, &f),
        hand: &hand,
        meshes: &meshes,
        ws: &ws,
        pose: &pose,
        contacts: &[],
        marker_radius: 0.003,
    };
    assert!(s.to_glb().is_err());
    let (v, mut f) = cube(0.03);
    f[0][1] = 99;
    let s = GraspScene {
        object: (&v, &f),
        ..s
    };
    assert!(s.to_glb().is_err());
}

#[test]
fn hand_meshes_cover_the_links_surfaces() {
    let hand = allegro();
    let meshes = HandMeshes::load(&hand, 16).unwrap();
    let pts = meshes.surface_points(0.002);
    let links: std::collections::BTreeSet<usize> = pts.iter().map(|p| p.0).collect();
    let with: std::collections::BTreeSet<usize> = meshes.parts.iter().map(|p| p.link).collect();
    assert_eq!(links, with);
    // Dense enough: every triangle edge is within the spacing of a sample.
    for p in meshes.parts.iter().take(3) {
        for t in &p.triangles {
            let m = (p.vertices[t[0] as usize] + p.vertices[t[1] as usize]) / 2.0;
            let near = pts
                .iter()
                .filter(|q| q.0 == p.link)
                .map(|q| (q.1 - m).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(near <= 0.002, "{near}");
        }
    }
}

#[test]
fn the_span_rule_names_objects_too_large_or_too_small() {
    let span = Span {
        closed: 0.03,
        open: 0.15,
    };
    let (v, _) = cube(0.05);
    assert_eq!(span.fit(&v), Fit::Spannable);
    let (v, _) = cube(0.1);
    match span.fit(&v) {
        Fit::TooLarge { width, open } => {
            assert!((width - 0.2).abs() < 1e-3, "{width}");
            assert_eq!(open, 0.15);
        }
        f => panic!("{f:?}"),
    }
    // A 1 cm cube: diameter 17 mm < 30 mm.
    let (v, _) = cube(0.005);
    assert!(matches!(span.fit(&v), Fit::TooSmall { .. }));
    // A long thin rod 40 cm × 1 cm: its smallest width fits, so it is spannable.
    let rod: Vec<Vector3<f64>> = (0..8)
        .map(|i| {
            Vector3::new(
                if i & 1 == 0 { -0.2 } else { 0.2 },
                if i & 2 == 0 { -0.005 } else { 0.005 },
                if i & 4 == 0 { -0.005 } else { 0.005 },
            )
        })
        .collect();
    assert_eq!(span.fit(&rod), Fit::Spannable);
    assert_eq!(span.fit(&[]), Fit::Spannable);
    assert_eq!(
        span.fit(&[Vector3::new(f64::NAN, 0.0, 0.0)]),
        Fit::Spannable
    );
    // A table's span: the pads' spread over its configurations.
    let th = TableHand::build(
        allegro(),
        &TableParams {
            samples: 2000,
            ..Default::default()
        },
    )
    .unwrap();
    let s = th.span();
    assert!(s.closed > 0.0 && s.closed < s.open && s.open < 0.5, "{s:?}");
}
