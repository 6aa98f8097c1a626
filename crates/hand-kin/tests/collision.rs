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
    kin.forward(&[0.0, 0.0], &mut ws);
    assert!(!cm.self_collides(&ws));
    // Tilt them toward each other (a about +y toward +x, b toward −x): the tips meet.
    kin.forward(&[0.6, -0.6], &mut ws);
    assert!(cm.self_collides(&ws));
    kin.forward(&[-0.6, 0.6], &mut ws);
    assert!(!cm.self_collides(&ws));
}

#[test]
fn the_hand_hits_a_cloud_except_at_its_contacts() {
    let kin = Kinematics::from_str(TWO_FINGERS, Path::new("two.urdf"), &[], &[]).unwrap();
    let cm = CollisionModel::new(&kin).unwrap();
    let mut ws = kin.workspace();
    kin.forward(&[0.0, 0.0], &mut ws);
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
    let cm = CollisionModel::new(&h.kin).unwrap();
    assert!(!cm.pairs().is_empty());
    let mut ws = h.workspace();
    let q: Vec<f64> = h
        .kin
        .dofs
        .iter()
        .map(|d| 0f64.clamp(d.lower, d.upper))
        .collect();
    h.forward(&q, &mut ws);
    assert!(!cm.self_collides(&ws));
    // Index spread fully toward the middle finger and middle toward the index, both flexed: they cross.
    let mut q2 = q.clone();
    q2[h.kin.dof("joint_0.0").unwrap()] = -0.47;
    q2[h.kin.dof("joint_4.0").unwrap()] = 0.47;
    q2[h.kin.dof("joint_1.0").unwrap()] = 1.0;
    q2[h.kin.dof("joint_5.0").unwrap()] = 1.0;
    h.forward(&q2, &mut ws);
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
