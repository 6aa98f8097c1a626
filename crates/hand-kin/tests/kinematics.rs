//! URDF loading, forward kinematics, Jacobians, mimic folding, adaptability and bad input.

use hand_kin::hand::{Jacobian, MAX_DOFS};
use hand_kin::{Coupling, Description, Hand, HandError, Kinematics};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn allegro() -> Hand {
    let d = root().join("fixtures/hands/allegro");
    Hand::load(&d.join("allegro_right.urdf"), &d.join("allegro_right.ron")).unwrap()
}

fn random_q<R: Rng>(h: &Hand, rng: &mut R) -> Vec<f64> {
    h.kin()
        .dofs()
        .iter()
        .map(|d| rng.random_range(d.lower..=d.upper))
        .collect()
}

fn check_jacobians(h: &Hand, seed: u64) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut ws = h.workspace();
    let mut j = Jacobian::zeros();
    let eps = 1e-6;
    for _ in 0..20 {
        let q = random_q(h, &mut rng);
        h.forward(&q, &mut ws).unwrap();
        for t in 0..h.tips().len() {
            h.jacobian(t, &ws, &mut j);
            for d in 0..h.dof_count() {
                let (mut a, mut b) = (q.clone(), q.clone());
                a[d] += eps;
                b[d] -= eps;
                let mut w2 = h.workspace();
                h.forward(&a, &mut w2).unwrap();
                let pa = h.tip(t, &w2).position;
                h.forward(&b, &mut w2).unwrap();
                let pb = h.tip(t, &w2).position;
                let fd = (pa - pb) / (2.0 * eps);
                for r in 0..3 {
                    assert!(
                        (fd[r] - j[(r, d)]).abs() < 1e-7,
                        "{}: tip {t} dof {d}: {} vs {}",
                        h.kin().name(),
                        fd[r],
                        j[(r, d)]
                    );
                }
            }
            for d in h.dof_count()..MAX_DOFS {
                assert_eq!(j.column(d).norm(), 0.0);
            }
        }
    }
}

#[test]
fn our_allegro_loads_with_published_geometry() {
    let h = allegro();
    assert_eq!(h.dof_count(), 16);
    assert_eq!(h.tips().len(), 4);
    assert_eq!(h.grasp().len(), 3);
    let mut ws = h.workspace();
    h.forward(&[0.0; 16], &mut ws).unwrap();
    // Middle finger straight: joint 4 at (0, 0, 0.0007), segments 16.4 + 54 + 38.4 + 26.7 mm
    // along z, pad 12 mm toward +x.
    let m = h.tip(1, &ws);
    assert!(
        (m.position - Vector3::new(0.012, 0.0, 0.0007 + 0.1355)).norm() < 1e-12,
        "{}",
        m.position
    );
    assert!((m.normal - Vector3::x()).norm() < 1e-12);
    // Flexing joint 5 (about +y) swings the tip toward +x, the palm side.
    let mut q = vec![0.0; 16];
    q[h.kin().dof("joint_5.0").unwrap()] = 0.5;
    h.forward(&q, &mut ws).unwrap();
    assert!(h.tip(1, &ws).position.x > 0.05);
    check_jacobians(&h, 1);
}

#[test]
fn thumb_opposes_the_fingers_in_a_grasping_pose() {
    let h = allegro();
    let mut ws = h.workspace();
    let mut q = vec![0.0; 16];
    for (name, v) in [
        ("joint_12.0", 1.3),
        ("joint_13.0", 0.3),
        ("joint_14.0", 0.3),
        ("joint_15.0", 0.3),
    ] {
        q[h.kin().dof(name).unwrap()] = v;
    }
    for k in [1, 2, 3, 5, 6, 7] {
        q[h.kin().dof(&format!("joint_{k}.0")).unwrap()] = 0.4;
    }
    h.forward(&q, &mut ws).unwrap();
    let thumb = h.tip(h.thumb(), &ws);
    let index = h.tip(h.grasp()[1], &ws);
    assert!(
        thumb.normal.dot(&index.normal) < 0.0,
        "{} vs {}",
        thumb.normal,
        index.normal
    );
    assert!(h.adaptability(h.grasp(), &ws) > 0.0);
}

#[test]
fn adaptability_does_not_depend_on_the_tangent_basis() {
    let h = allegro();
    let mut ws = h.workspace();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut j = Jacobian::zeros();
    for _ in 0..10 {
        let q = random_q(&h, &mut rng);
        h.forward(&q, &mut ws).unwrap();
        let a = h.adaptability(h.grasp(), &ws);
        let mut b = 0.0;
        for &t in h.grasp() {
            h.jacobian(t, &ws, &mut j);
            let n = h.tip(t, &ws).normal;
            // Another tangent basis: rotate by 1 rad about the normal.
            let u = n.cross(&Vector3::new(0.3, -0.7, 0.2)).normalize();
            let v = n.cross(&u);
            let (c, s) = (1f64.cos(), 1f64.sin());
            let (t1, t2) = (u * c + v * s, v * c - u * s);
            let r1 = t1.transpose() * j;
            let r2 = t2.transpose() * j;
            let det = r1.dot(&r1) * r2.dot(&r2) - r1.dot(&r2).powi(2);
            b += det.max(0.0).sqrt();
        }
        assert!((a - b).abs() < 1e-12 * (1.0 + a), "{a} vs {b}");
    }
}

const MIMIC: &str = r#"<robot name="m">
  <link name="base"/><link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0 0 0.05"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
    <mimic joint="j1" multiplier="0.5" offset="0.1"/></joint>
  <joint name="j3" type="prismatic"><parent link="b"/><child link="c"/>
    <origin xyz="0 0 0.03"/><axis xyz="0 0 1"/><limit lower="0" upper="0.02" effort="1" velocity="1"/>
    <mimic joint="j2" multiplier="0.01"/></joint>
</robot>"#;

fn desc(link: &str) -> Description {
    ron::from_str(&format!(
        r#"(name: "t", fingertips: [(name: "f", link: "{link}", point: (0.01, 0, 0), normal: (1, 0, 0)),
            (name: "g", link: "a", point: (0, 0, 0), normal: (0, 0, 1))],
            radius: 0.01, grasp: ["f", "g"], thumb: "g")"#
    ))
    .unwrap()
}

#[test]
fn mimic_chains_fold_into_the_leader() {
    let p = Path::new("mimic.urdf");
    let kin = Kinematics::from_str(MIMIC, p, &[], &[]).unwrap();
    assert_eq!(kin.dof_count(), 1);
    let v = kin.joint_values(&[0.4]);
    assert!((v[1] - (0.5 * 0.4 + 0.1)).abs() < 1e-15);
    assert!((v[2] - 0.01 * (0.5 * 0.4 + 0.1)).abs() < 1e-15);
    let h = Hand::new(kin, desc("c"), Path::new("d.ron")).unwrap();
    check_jacobians(&h, 2);
    // A coupling from the description makes an actuated joint follow another.
    let plain = MIMIC.replace(r#"<mimic joint="j1" multiplier="0.5" offset="0.1"/>"#, "");
    let free = Kinematics::from_str(&plain, p, &[], &[]).unwrap();
    assert_eq!(free.dof_count(), 2);
    let c = Coupling {
        joint: "j2".into(),
        leader: "j1".into(),
        multiplier: 1.0 / 3.0,
        offset: 0.0,
    };
    let coupled = Kinematics::from_str(&plain, p, &[], &[c]).unwrap();
    assert_eq!(coupled.dof_count(), 1);
    assert!((coupled.joint_values(&[0.3])[1] - 0.1).abs() < 1e-15);
    // Names.
    assert_eq!(
        coupled.dofs_from_names(&[("j1".into(), 0.2)]).unwrap(),
        vec![0.2]
    );
    assert!(coupled.dofs_from_names(&[("j2".into(), 0.2)]).is_err());
    assert!(coupled.dofs_from_names(&[("nope".into(), 0.2)]).is_err());
    assert!(coupled.dofs_from_names(&[("j1".into(), f64::NAN)]).is_err());
}

#[test]
fn bad_urdfs_are_typed_errors_naming_the_element() {
    let p = Path::new("bad.urdf");
    let cases: Vec<(String, &str)> = vec![
        (MIMIC.replace(r#"<parent link="a"/>"#, r#"<parent link="ghost"/>"#), "ghost"),
        (MIMIC.replace(r#"<mimic joint="j1""#, r#"<mimic joint="j9""#), "j9"),
        (MIMIC.replace(r#"<origin xyz="0 0 0.05"/>"#, r#"<origin xyz="0 nan 0.05"/>"#), "j2"),
        (MIMIC.replace(r#"<axis xyz="0 0 1"/>"#, r#"<axis xyz="0 0 0"/>"#), "axis"),
        (MIMIC.replace(r#"<link name="c"/>"#, r#"<link name="c"/><link name="d"/>"#), "roots"),
        (MIMIC.replace(r#"<child link="a"/>"#, r#"<child link="c"/>"#), "c"),
        (MIMIC.replace(r#"type="prismatic""#, r#"type="floating""#), "floating"),
        (MIMIC.replace(r#"<link name="b"/>"#, r#"<link name="b"/><link name="b"/>"#), "two links"),
        (MIMIC.replace(r#"<link name="c"/>"#, r#"<link name="c"><collision><geometry><mesh filename="package://nowhere/m.stl"/></geometry></collision></link>"#), "nowhere"),
        (MIMIC.replace(r#"<link name="c"/>"#, r#"<link name="c"><collision><geometry><sphere radius="-1"/></geometry></collision></link>"#), "sphere"),
        ("<robot name=\"x\"><link name=\"a\"/>".to_string(), "parse"),
        (MIMIC.replace(r#"<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2""#, r#"<limit lower="1" upper="-1" effort="1" velocity="1"/></joint>
  <joint name="j2""#), "limit"),
    ];
    for (text, what) in cases {
        let e = Kinematics::from_str(&text, p, &[], &[]).expect_err(what);
        let msg = e.to_string();
        assert!(
            msg.contains(what) && msg.contains("bad.urdf"),
            "`{msg}` lacks `{what}`"
        );
    }
    // A cycle: every link has a parent.
    let cyc = r#"<robot name="c"><link name="a"/><link name="b"/>
      <joint name="x" type="fixed"><parent link="a"/><child link="b"/></joint>
      <joint name="y" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#;
    assert!(matches!(
        Kinematics::from_str(cyc, p, &[], &[]),
        Err(HandError::NotATree { .. })
    ));
    // Mimic cycle.
    let mc = MIMIC.replace(
        r#"<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2""#,
        r#"<limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="j2"/></joint>
  <joint name="j2""#,
    );
    assert!(matches!(
        Kinematics::from_str(&mc, p, &[], &[]),
        Err(HandError::Mimic { .. })
    ));
    // Descriptions naming links the URDF lacks.
    let kin = Kinematics::from_str(MIMIC, p, &[], &[]).unwrap();
    let e = Hand::new(kin.clone(), desc("ghost"), Path::new("d.ron")).unwrap_err();
    assert!(e.to_string().contains("ghost"));
    let mut d = desc("c");
    d.thumb = "nobody".into();
    assert!(Hand::new(kin.clone(), d, Path::new("d.ron")).is_err());
    let mut d = desc("c");
    d.radius = 0.0;
    assert!(Hand::new(kin, d, Path::new("d.ron")).is_err());
    assert!(matches!(
        Kinematics::load(Path::new("/nonexistent.urdf"), &[], &[]),
        Err(HandError::Io { .. })
    ));
}

/// Link poses agree with the `k` crate's on the same URDFs.
#[test]
fn forward_kinematics_matches_the_k_crate() {
    let mut files = vec![root().join("fixtures/hands/allegro/allegro_right.urdf")];
    let shared = root().join("../shared/fixtures/hands");
    if shared.is_dir() {
        for f in [
            "allegro_right/allegro_hand_right.urdf",
            "barrett_bh8/bhand_model.urdf",
            "leap_right/leap_hand_right.urdf",
            "shadow_right/shadow_hand_right.urdf",
        ] {
            files.push(shared.join(f));
        }
    } else {
        eprintln!(
            "skipping the third-party hands: {} not found",
            shared.display()
        );
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    for f in files {
        let kin = Kinematics::load(&f, &[], &[]).unwrap_or_else(|e| panic!("{e}"));
        let chain = k::Chain::<f64>::from_urdf_file(&f).unwrap();
        for _ in 0..5 {
            let q: Vec<f64> = kin
                .dofs()
                .iter()
                .map(|d| rng.random_range(d.lower..=d.upper))
                .collect();
            let names: Vec<String> = chain.iter_joints().map(|j| j.name.clone()).collect();
            let kq: Vec<f64> = names
                .iter()
                .filter_map(|n| kin.dof(n).map(|d| q[d]))
                .collect();
            chain.set_joint_positions_clamped(&kq);
            chain.update_transforms();
            let desc: Description = ron::from_str(&format!(
                r#"(name: "x", fingertips: [(name: "a", link: "{}", point: (0, 0, 0), normal: (0, 0, 1)),
                   (name: "b", link: "{}", point: (0, 0, 0), normal: (0, 0, 1))],
                   radius: 0.01, grasp: ["a", "b"], thumb: "a")"#,
                kin.links()[0], kin.links()[0]
            ))
            .unwrap();
            let h = Hand::new(kin.clone(), desc, Path::new("x.ron")).unwrap();
            let mut ws = h.workspace();
            h.forward(&q, &mut ws).unwrap();
            for node in chain.iter() {
                // One guard at a time: k's nodes lock on every access.
                let name = node.joint().name.clone();
                let Some(ji) = kin.joints().iter().position(|x| x.name == name) else {
                    continue;
                };
                let ours = ws.links[kin.joints()[ji].child];
                let theirs = node.world_transform().unwrap();
                let dt = (ours.translation.vector
                    - Vector3::new(
                        theirs.translation.x,
                        theirs.translation.y,
                        theirs.translation.z,
                    ))
                .norm();
                assert!(dt < 1e-9, "{}: joint {name}: {dt}", f.display());
            }
        }
    }
}

/// Every third-party hand of ../shared loads, meshes resolved (`package://` included).
#[test]
fn shared_hands_load_with_their_meshes() {
    let shared = root().join("../shared/fixtures/hands");
    if !shared.is_dir() {
        eprintln!("skipping: {} not found", shared.display());
        return;
    }
    let hands = [
        ("allegro_right/allegro_hand_right.urdf", 16),
        ("barrett_bh8/bhand_model.urdf", 8),
        ("leap_right/leap_hand_right.urdf", 16),
        ("shadow_right/shadow_hand_right.urdf", 0),
        ("schunk_sdh/schunk_description/urdf/sdh/sdh.urdf", 0),
        (
            "robotiq_3f/robotiq_3f_gripper_visualization/cfg/robotiq-3f-gripper_articulated.urdf",
            0,
        ),
    ];
    for (f, dofs) in hands {
        let p = shared.join(f);
        let dir = shared.join(f.split('/').next().unwrap());
        let kin = Kinematics::load(&p, &[dir], &[]).unwrap_or_else(|e| panic!("{e}"));
        let meshes = kin
            .collisions()
            .iter()
            .flatten()
            .filter(|c| matches!(c.shape, hand_kin::model::Shape::Mesh(..)))
            .count();
        eprintln!(
            "{f}: {} DOFs, {} links, {meshes} collision meshes",
            kin.dof_count(),
            kin.links().len()
        );
        if dofs > 0 {
            assert_eq!(kin.dof_count(), dofs, "{f}");
        }
        assert!(kin.dof_count() >= 4);
    }
}

#[test]
fn normal_jacobians_match_finite_differences() {
    let h = allegro();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut ws = h.workspace();
    let mut w2 = h.workspace();
    let mut j = Jacobian::zeros();
    for _ in 0..10 {
        let q = random_q(&h, &mut rng);
        h.forward(&q, &mut ws).unwrap();
        for t in 0..h.tips().len() {
            h.normal_jacobian(t, &ws, &mut j);
            for d in 0..h.dof_count() {
                let (mut a, mut b) = (q.clone(), q.clone());
                a[d] += 1e-6;
                b[d] -= 1e-6;
                h.forward(&a, &mut w2).unwrap();
                let na = h.tip(t, &w2).normal;
                h.forward(&b, &mut w2).unwrap();
                let nb = h.tip(t, &w2).normal;
                let fd = (na - nb) / 2e-6;
                for r in 0..3 {
                    assert!((fd[r] - j[(r, d)]).abs() < 1e-7);
                }
            }
        }
    }
}

/// Our description of the third-party Allegro: its pads agree with our own Allegro's at random
/// configurations (both URDFs come from the same published kinematics).
#[test]
fn third_party_allegro_description_matches_our_allegro() {
    let shared = root().join("../shared/fixtures/hands/allegro_right/allegro_hand_right.urdf");
    if !shared.is_file() {
        eprintln!("skipping: {} not found", shared.display());
        return;
    }
    let theirs = Hand::load(
        &shared,
        &root().join("fixtures/hands/third_party/allegro_right.ron"),
    )
    .unwrap();
    let ours = allegro();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
    let (mut wa, mut wb) = (ours.workspace(), theirs.workspace());
    for _ in 0..20 {
        let q = random_q(&ours, &mut rng);
        let names: Vec<(String, f64)> = ours
            .kin()
            .dofs()
            .iter()
            .zip(&q)
            .map(|(d, v)| (d.name.clone(), *v))
            .collect();
        let q2 = theirs.kin().dofs_from_names(&names).unwrap();
        ours.forward(&q, &mut wa).unwrap();
        theirs.forward(&q2, &mut wb).unwrap();
        // Their base link is 0 here too (palm 65 mm further down is a separate fixed link).
        for t in 0..4 {
            let (a, b) = (ours.tip(t, &wa), theirs.tip(t, &wb));
            assert!((a.normal - b.normal).norm() < 1e-9, "tip {t}");
            // The thumb's distal segment differs by a millimetre between the two sources.
            assert!(
                (a.position - b.position).norm() < 2e-3,
                "tip {t}: {}",
                (a.position - b.position).norm()
            );
        }
    }
}

/// Forward kinematics refuses a joint vector of the wrong length, non-finite values and a
/// workspace built for another model, instead of indexing out of bounds or posing garbage.
#[test]
fn forward_refuses_bad_joint_vectors() {
    let h = allegro();
    let mut ws = h.workspace();
    let n = h.dof_count();
    for q in [vec![0.0; n - 1], vec![0.0; n + 1], Vec::new()] {
        let e = h.forward(&q, &mut ws).unwrap_err();
        assert!(matches!(e, HandError::BadJoints(_)), "{e}");
        assert!(e.to_string().contains("joint values"), "{e}");
    }
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut q = vec![0.0; n];
        q[3] = bad;
        let e = h.forward(&q, &mut ws).unwrap_err();
        assert!(e.to_string().contains("DOF 3"), "{e}");
    }
    let mut small = hand_kin::model::Workspace {
        links: Vec::new(),
        frames: Vec::new(),
    };
    assert!(h.forward(&vec![0.0; n], &mut small).is_err());
    h.forward(&vec![0.0; n], &mut ws).unwrap();
}
