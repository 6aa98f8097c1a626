//! Self-collision and hand–cloud collision.

use hand_kin::collision::{CollisionModel, grid::Grid};
use hand_kin::{Hand, Kinematics};
use nalgebra::{Isometry3, Vector3};
use std::path::Path;

const TWO_FINGERS: &str = r#"<robot name="two">
  <link name="palm"><collision><origin xyz="0 0 -0.02"/><geometry><box size="0.08 0.02 0.04"/></geometry></collision></link>
  <link name="a"><collision><origin xyz="0 0 0.03"/><geometry><box size="0.01 0.01 0.06"/></geometry></collision></link>
  <link name="b"><collision><origin xyz="0 0 0.03"/><geometry><cylinder radius="0.005" length="0.06"/></geometry></collision></link>
  <joint name="ja" type="revolute"><parent link="palm"/><child link="a"/><origin xyz="-0.02 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="jb" type="revolute"><parent link="palm"/><child link="b"/><origin xyz="0.02 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#;

#[test]
fn fingers_that_cross_collide_and_parallel_ones_do_not() {
    let kin = Kinematics::from_str(TWO_FINGERS, Path::new("two.urdf"), &[], &[]).unwrap();
    let cm = CollisionModel::new(&kin).unwrap();
    // Palm–finger pairs are adjacent; only a–b is checked.
    assert_eq!(cm.pairs(), &[(1, 2)]);
    let mut ws = kin.workspace();
    kin.forward(&[0.0, 0.0], &mut ws).unwrap();
    assert!(!cm.self_collides(&ws));
    // Tilt them toward each other (a about +y toward +x, b toward −x): the tips meet.
    kin.forward(&[0.6, -0.6], &mut ws).unwrap();
    assert!(cm.self_collides(&ws));
    kin.forward(&[-0.6, 0.6], &mut ws).unwrap();
    assert!(!cm.self_collides(&ws));
}

#[test]
fn the_hand_hits_a_cloud_except_at_its_contacts() {
    let kin = Kinematics::from_str(TWO_FINGERS, Path::new("two.urdf"), &[], &[]).unwrap();
    let cm = CollisionModel::new(&kin).unwrap();
    let mut ws = kin.workspace();
    kin.forward(&[0.0, 0.0], &mut ws).unwrap();
    let pose = Isometry3::translation(1.0, 0.0, 0.0);
    // A point inside finger a (at x = −0.02 + 1, z = 0.03).
    let inside = vec![Vector3::new(0.98, 0.0, 0.03)];
    let g = Grid::new(&inside, 0.01);
    assert!(cm.hits_cloud(&ws, &pose, &inside, &g, &[], 0.01));
    // Excluded as a contact patch.
    assert!(!cm.hits_cloud(
        &ws,
        &pose,
        &inside,
        &g,
        &[Vector3::new(0.98, 0.0, 0.035)],
        0.01
    ));
    // Far away.
    let far = vec![Vector3::new(0.5, 0.5, 0.5)];
    let g = Grid::new(&far, 0.01);
    assert!(!cm.hits_cloud(&ws, &pose, &far, &g, &[], 0.01));
}

#[test]
fn our_allegro_is_free_in_its_neutral_pose_and_meshes_load() {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/hands/allegro");
    let h = Hand::load(&d.join("allegro_right.urdf"), &d.join("allegro_right.ron")).unwrap();
    let cm = CollisionModel::new(h.kin()).unwrap();
    assert!(!cm.pairs().is_empty());
    let mut ws = h.workspace();
    let q: Vec<f64> = h
        .kin()
        .dofs()
        .iter()
        .map(|d| 0f64.clamp(d.lower, d.upper))
        .collect();
    h.forward(&q, &mut ws).unwrap();
    assert!(!cm.self_collides(&ws));
    // Index spread fully toward the middle finger and middle toward the index, both flexed: they cross.
    let mut q2 = q.clone();
    q2[h.kin().dof("joint_0.0").unwrap()] = -0.47;
    q2[h.kin().dof("joint_4.0").unwrap()] = 0.47;
    q2[h.kin().dof("joint_1.0").unwrap()] = 1.0;
    q2[h.kin().dof("joint_5.0").unwrap()] = 1.0;
    h.forward(&q2, &mut ws).unwrap();
    assert!(cm.self_collides(&ws));
    // The third-party hands' meshes (OBJ/STL, scaled) hull and load.
    let shared = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/fixtures/hands");
    if !shared.is_dir() {
        eprintln!(
            "skipping the third-party hands: {} not found",
            shared.display()
        );
        return;
    }
    for (f, dir) in [
        ("allegro_right/allegro_hand_right.urdf", "allegro_right"),
        ("shadow_right/shadow_hand_right.urdf", "shadow_right"),
        (
            "schunk_sdh/schunk_description/urdf/sdh/sdh.urdf",
            "schunk_sdh",
        ),
        (
            "robotiq_3f/robotiq_3f_gripper_visualization/cfg/robotiq-3f-gripper_articulated.urdf",
            "robotiq_3f",
        ),
    ] {
        let kin = Kinematics::load(&shared.join(f), &[shared.join(dir)], &[]).unwrap();
        let cm = CollisionModel::new(&kin).unwrap_or_else(|e| panic!("{f}: {e}"));
        eprintln!("{f}: {} self-collision pairs", cm.pairs().len());
    }
}

/// A COLLADA box of 2 × 2 × 6 units in millimetres (`<unit meter="0.001">`), its long side
/// along z turned onto x by a node rotation of 90° about y.
const CUBE_DAE: &str = r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="millimeter" meter="0.001"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="cube" name="cube"><mesh>
      <source id="cube-pos">
        <float_array id="cube-pos-array" count="24">-1 -1 -3 1 -1 -3 1 1 -3 -1 1 -3 -1 -1 3 1 -1 3 1 1 3 -1 1 3</float_array>
        <technique_common><accessor source="#cube-pos-array" count="8" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
        </accessor></technique_common>
      </source>
      <vertices id="cube-vtx"><input semantic="POSITION" source="#cube-pos"/></vertices>
      <triangles count="12"><input semantic="VERTEX" source="#cube-vtx" offset="0"/>
        <p>0 2 1 0 3 2 4 5 6 4 6 7 0 1 5 0 5 4 1 2 6 1 6 5 2 3 7 2 7 6 3 0 4 3 4 7</p>
      </triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="scene"><node id="n"><rotate>0 1 0 90</rotate>
      <instance_geometry url="#cube"/></node></visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>"##;

/// COLLADA collision meshes load with their unit and node transforms, then the URDF scale;
/// a broken one is a typed error naming the mesh.
#[test]
fn collada_meshes_load_with_unit_transform_and_scale() {
    let dir = std::env::temp_dir().join(format!("hand-kin-dae-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("cube.dae"), CUBE_DAE).unwrap();
    std::fs::write(dir.join("broken.dae"), "<COLLADA><library_geometries>").unwrap();
    let urdf = |mesh: &str| {
        format!(
            r#"<robot name="d"><link name="a"><collision><geometry>
               <mesh filename="{mesh}" scale="2 2 2"/></geometry></collision></link></robot>"#
        )
    };
    let v = hand_kin::collision::mesh_vertices(&dir.join("cube.dae"), &[2.0, 2.0, 2.0]).unwrap();
    // ±3 mm along x (turned), ±1 mm otherwise, then doubled.
    let (lo, hi) = v.iter().fold(
        ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
        |(mut lo, mut hi), p| {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
            (lo, hi)
        },
    );
    for (k, (a, b)) in [(-0.006, 0.006), (-0.002, 0.002), (-0.002, 0.002)]
        .into_iter()
        .enumerate()
    {
        assert!(
            (lo[k] - a).abs() < 1e-6 && (hi[k] - b).abs() < 1e-6,
            "{lo:?} {hi:?}"
        );
    }
    let kin = Kinematics::from_str(&urdf("cube.dae"), &dir.join("d.urdf"), &[], &[]).unwrap();
    let cm = CollisionModel::new(&kin).unwrap();
    // The hull's surface is 2 mm from its centre across and 6 mm along x.
    let centre = nalgebra::Point3::new(0.0, 0.0, 0.0);
    let d = cm.surface_distance(0, &centre).unwrap();
    assert!((d - 0.002).abs() < 1e-6, "{d}");
    let kin = Kinematics::from_str(&urdf("broken.dae"), &dir.join("d.urdf"), &[], &[]).unwrap();
    match CollisionModel::new(&kin) {
        Err(e @ hand_kin::HandError::BadMesh { .. }) => {
            assert!(e.to_string().contains("broken.dae"), "{e}")
        }
        other => panic!("{:?}", other.err()),
    }
    std::fs::remove_dir_all(&dir).ok();
    // Primitives measure interior points to their boundary too: the palm box is 20 mm thick.
    let kin = Kinematics::from_str(TWO_FINGERS, Path::new("two.urdf"), &[], &[]).unwrap();
    let cm = CollisionModel::new(&kin).unwrap();
    let d = cm
        .surface_distance(0, &nalgebra::Point3::new(0.0, 0.0, -0.02))
        .unwrap();
    assert!((d - 0.01).abs() < 1e-9, "{d}");
    let d = cm
        .surface_distance(0, &nalgebra::Point3::new(0.0, 0.03, -0.02))
        .unwrap();
    assert!((d - 0.02).abs() < 1e-9, "{d}");
}

/// The hand against an object mesh: a thin plate through a finger is caught (a coarse cloud of
/// the same plate is not), a box swallowing the palm is caught (inside, no triangle crossed),
/// and triangles at the contact patches are ignored.
#[test]
fn the_hand_hits_a_mesh_exactly() {
    use hand_kin::collision::ObjectMesh;
    let kin = Kinematics::from_str(TWO_FINGERS, Path::new("two.urdf"), &[], &[]).unwrap();
    let cm = CollisionModel::new(&kin).unwrap();
    let mut ws = kin.workspace();
    kin.forward(&[0.0, 0.0], &mut ws).unwrap();
    let id = Isometry3::identity();
    // Finger `a` stands at x = −0.02 from z = 0 to 0.06, 10 mm square.
    let boxed = |c: Vector3<f64>, h: Vector3<f64>| {
        let v: Vec<Vector3<f64>> = (0..8)
            .map(|i| {
                c + Vector3::new(
                    if i & 1 == 0 { -h.x } else { h.x },
                    if i & 2 == 0 { -h.y } else { h.y },
                    if i & 4 == 0 { -h.z } else { h.z },
                )
            })
            .collect();
        let t = vec![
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
        ObjectMesh::new(v, t).unwrap()
    };
    // A 0.2 mm plate across finger a at z = 0.04, 4 cm wide: an exact hit.
    let plate = boxed(
        Vector3::new(-0.02, 0.0, 0.04),
        Vector3::new(0.02, 0.02, 0.0001),
    );
    assert!(cm.hits_mesh(&ws, &id, &plate, &[], 0.0, None));
    // Its corners as a cloud miss the finger.
    let corners: Vec<Vector3<f64>> = (0..8)
        .map(|i| {
            Vector3::new(
                -0.02 + if i & 1 == 0 { -0.02 } else { 0.02 },
                if i & 2 == 0 { -0.02 } else { 0.02 },
                0.04,
            )
        })
        .collect();
    let grid = Grid::new(&corners, 0.01);
    assert!(!cm.hits_cloud(&ws, &id, &corners, &grid, &[], 0.0));
    // Excluded as a contact patch.
    assert!(!cm.hits_mesh(
        &ws,
        &id,
        &plate,
        &[Vector3::new(-0.02, 0.0, 0.04)],
        0.05,
        None
    ));
    // A 40 cm box around the whole hand: no triangle touches it, but it is inside.
    let big = boxed(Vector3::zeros(), Vector3::new(0.2, 0.2, 0.2));
    assert!(cm.hits_mesh(&ws, &id, &big, &[], 0.0, None));
    // Far away: nothing.
    let far = boxed(Vector3::new(1.0, 0.0, 0.0), Vector3::new(0.05, 0.05, 0.05));
    assert!(!cm.hits_mesh(&ws, &id, &far, &[], 0.0, None));
    // Bad meshes are refused.
    assert!(ObjectMesh::new(vec![Vector3::zeros()], vec![[0, 1, 2]]).is_none());
    assert!(ObjectMesh::new(vec![Vector3::new(f64::NAN, 0.0, 0.0); 3], vec![[0, 1, 2]]).is_none());
}

/// Every real scan of ../shared becomes an `ObjectMesh` (oriented for inside tests).
#[test]
fn real_scans_become_object_meshes() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/fixtures/objects");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        eprintln!("skipping: {} not found", dir.display());
        return;
    };
    let mut n = 0;
    for e in entries.flatten() {
        let p = e.path();
        if p.extension()
            .is_some_and(|x| x == "obj" || x == "ply" || x == "stl")
        {
            let (m, _) = grasp_mesh::Mesh::load(&p).unwrap();
            let om = hand_kin::collision::ObjectMesh::from_mesh(&m);
            eprintln!("{}: {}", p.display(), om.is_some());
            assert!(om.is_some(), "{}", p.display());
            n += 1;
        }
    }
    assert!(n > 0);
}
