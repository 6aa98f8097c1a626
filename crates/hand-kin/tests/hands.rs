//! Our hand fixtures (Barrett BH8-282, Schunk SDH, Allegro) against the manufacturers' published
//! kinematics, and every description (ours and those of the third-party URDFs in ../shared):
//! pads on their links' surfaces, facing the thumb in a grasping pose, limits and couplings.

use hand_kin::collision::CollisionModel;
use hand_kin::{Description, Hand, HandError, Kinematics};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn shared() -> Option<PathBuf> {
    let s = root().join("../shared/fixtures/hands");
    if s.is_dir() {
        Some(s)
    } else {
        eprintln!("skipping the third-party hands: {} not found", s.display());
        None
    }
}

fn ours(dir: &str, name: &str) -> Hand {
    let d = root().join("fixtures/hands").join(dir);
    Hand::load(
        &d.join(format!("{name}.urdf")),
        &d.join(format!("{name}.ron")),
    )
    .unwrap()
}

fn q_of(h: &Hand, values: &[(&str, f64)]) -> Vec<f64> {
    let names: Vec<(String, f64)> = values.iter().map(|(n, v)| (n.to_string(), *v)).collect();
    let mut q = h.kin().dofs_from_names(&names).unwrap();
    h.clamp(&mut q);
    q
}

/// Craig's modified DH transform.
fn dh(a: f64, alpha: f64, d: f64, theta: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_euler_angles(alpha, 0.0, 0.0),
    ) * Isometry3::translation(a, 0.0, 0.0)
        * Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_euler_angles(0.0, 0.0, theta),
        )
        * Isometry3::translation(0.0, 0.0, d)
}

/// The BH8-282 fingertip frames match the manual's D-H chain (Aw 25, A1 50, A2 70, A3 50,
/// Dw 84, D3 9.5 mm, Φ3 42°; r = −1, 1, 0 and j = 1, 1, −1) at random configurations, with the
/// outer joints at a third of the inner ones.
#[test]
fn our_barrett_matches_the_published_dh_chain() {
    let h = ours("barrett", "bh8_282");
    assert_eq!(h.dof_count(), 4);
    let mut ws = h.workspace();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let (aw, a1, a2, a3, dw, d3) = (0.025, 0.05, 0.07, 0.05, 0.084, 0.0095);
    let phi3 = 42f64.to_radians();
    for _ in 0..50 {
        let spread = rng.random_range(0.0..std::f64::consts::PI);
        let inner: Vec<f64> = (0..3).map(|_| rng.random_range(0.0..2.44)).collect();
        let q = q_of(
            &h,
            &[
                ("finger_1_spread", spread),
                ("finger_1_inner_joint", inner[0]),
                ("finger_2_inner_joint", inner[1]),
                ("finger_3_inner_joint", inner[2]),
            ],
        );
        h.forward(&q, &mut ws).unwrap();
        for (k, (r, j)) in [(-1.0, 1.0), (1.0, 1.0), (0.0, -1.0)]
            .into_iter()
            .enumerate()
        {
            let th = inner[k];
            let s = if k == 2 { 0.0 } else { spread };
            let t = dh(r * aw, 0.0, dw, r * s - j * std::f64::consts::FRAC_PI_2)
                * dh(a1, std::f64::consts::FRAC_PI_2, 0.0, th)
                * dh(a2, 0.0, 0.0, th / 3.0 + phi3)
                * dh(a3, -std::f64::consts::FRAC_PI_2, d3, 0.0);
            let link = h.kin().link(&format!("finger_{}_tip", k + 1)).unwrap();
            let got = ws.links[link];
            assert!(
                (got.translation.vector - t.translation.vector).norm() < 1e-8,
                "finger {}: {} vs {}",
                k + 1,
                got.translation.vector,
                t.translation.vector
            );
            // The URDF carries 9 significant digits.
            assert!(got.rotation.angle_to(&t.rotation) < 1e-7);
        }
    }
}

/// The SDH's finger bases stand on a 66 mm equilateral triangle; the rotary axis turns fingers
/// 1 and 3 oppositely, to face each other at 90°.
#[test]
fn our_sdh_has_the_published_geometry() {
    let h = ours("sdh", "sdh");
    assert_eq!(h.dof_count(), 7);
    let mut ws = h.workspace();
    let base = |ws: &hand_kin::Workspace, n: &str| {
        ws.links[h.kin().link(&format!("{n}_proximal")).unwrap()]
            .translation
            .vector
    };
    h.forward(&[0.0; 7], &mut ws).unwrap();
    let b: Vec<Vector3<f64>> = ["finger_1", "thumb", "finger_3"]
        .iter()
        .map(|n| base(&ws, n))
        .collect();
    for i in 0..3 {
        // The URDF carries 6 significant digits.
        assert!(((b[i] - b[(i + 1) % 3]).norm() - 0.066).abs() < 1e-6);
        assert!((b[i].z - 0.091).abs() < 1e-9);
    }
    let q = q_of(&h, &[("knuckle", std::f64::consts::FRAC_PI_2)]);
    h.forward(&q, &mut ws).unwrap();
    let (f1, f3) = (h.tip(1, &ws), h.tip(2, &ws));
    assert!(f1.normal.dot(&(f3.position - f1.position).normalize()) > 0.99);
    assert!(f3.normal.dot(&(f1.position - f3.position).normalize()) > 0.99);
    let total = 0.0165 + 0.0865 + 0.0685;
    let tip = h.kin().link("finger_1_distal").unwrap();
    h.forward(&[0.0; 7], &mut ws).unwrap();
    let end = ws.links[tip] * Point3::new(0.0, 0.0, 0.0685);
    assert!((end.z - (0.0745 + total)).abs() < 1e-9);
}

struct Case {
    urdf: PathBuf,
    ron: PathBuf,
    /// A grasping pose (joint → value; the rest 0, clamped into the limits).
    pose: Vec<(&'static str, f64)>,
    dofs: usize,
}

fn cases() -> Vec<Case> {
    let f = root().join("fixtures/hands");
    let mut v = vec![
        Case {
            urdf: f.join("barrett/bh8_282.urdf"),
            ron: f.join("barrett/bh8_282.ron"),
            pose: vec![
                ("finger_1_inner_joint", 1.2),
                ("finger_2_inner_joint", 1.2),
                ("finger_3_inner_joint", 1.2),
            ],
            dofs: 4,
        },
        Case {
            urdf: f.join("sdh/sdh.urdf"),
            ron: f.join("sdh/sdh.ron"),
            pose: vec![],
            dofs: 7,
        },
        Case {
            urdf: f.join("allegro/allegro_right.urdf"),
            ron: f.join("allegro/allegro_right.ron"),
            pose: vec![
                ("joint_12.0", 1.3),
                ("joint_13.0", 0.3),
                ("joint_14.0", 0.3),
                ("joint_15.0", 0.3),
                ("joint_1.0", 0.6),
                ("joint_2.0", 0.4),
                ("joint_5.0", 0.6),
                ("joint_6.0", 0.4),
            ],
            dofs: 16,
        },
    ];
    if let Some(s) = shared() {
        let t = f.join("third_party");
        let mut add = |urdf: &str, ron: &str, pose: Vec<(&'static str, f64)>, dofs| {
            v.push(Case {
                urdf: s.join(urdf),
                ron: t.join(ron),
                pose,
                dofs,
            })
        };
        add(
            "barrett_bh8/bhand_model.urdf",
            "barrett_bh8.ron",
            vec![
                ("finger_1_med_joint", -1.2),
                ("finger_2_med_joint", -1.2),
                ("finger_3_med_joint", -1.2),
            ],
            4,
        );
        add(
            "schunk_sdh/schunk_description/urdf/sdh/sdh.urdf",
            "sdh.ron",
            vec![],
            7,
        );
        add(
            "allegro_right/allegro_hand_right.urdf",
            "allegro_right.ron",
            vec![
                ("joint_12.0", 1.3),
                ("joint_13.0", 0.3),
                ("joint_14.0", 0.3),
                ("joint_15.0", 0.3),
                ("joint_1.0", 0.6),
                ("joint_2.0", 0.4),
                ("joint_5.0", 0.6),
                ("joint_6.0", 0.4),
            ],
            16,
        );
        add(
            "leap_right/leap_hand_right.urdf",
            "leap_right.ron",
            vec![
                ("1", 0.6),
                ("2", 0.5),
                ("3", 0.5),
                ("5", 0.6),
                ("6", 0.5),
                ("7", 0.5),
                ("12", 1.5),
                ("14", 0.3),
                ("15", 0.3),
            ],
            16,
        );
        add(
            "shadow_right/shadow_hand_right.urdf",
            "shadow_right.ron",
            vec![
                ("FFJ3", 0.8),
                ("FFJ2", 0.5),
                ("MFJ3", 0.8),
                ("MFJ2", 0.5),
                ("THJ5", -0.46),
                ("THJ4", 1.13),
                ("THJ2", -0.16),
                ("THJ1", 0.86),
            ],
            20,
        );
        add(
            "robotiq_3f/robotiq_3f_gripper_visualization/cfg/robotiq-3f-gripper_articulated.urdf",
            "robotiq_3f.ron",
            vec![
                ("finger_1_joint_1", 0.3),
                ("finger_2_joint_1", 0.3),
                ("finger_middle_joint_1", 0.3),
            ],
            10,
        );
    }
    v
}

/// Every description's pads lie on their links' collision surfaces (within 1.5 mm) and, in a
/// grasping pose, the thumb's pad and every other grasp finger's pad face each other.
#[test]
fn pads_lie_on_their_links_and_oppose_the_thumb() {
    for c in cases() {
        let h = Hand::load(&c.urdf, &c.ron).unwrap_or_else(|e| panic!("{e}"));
        let name = &h.desc().name;
        assert_eq!(h.dof_count(), c.dofs, "{name}");
        let col = CollisionModel::new(h.kin()).unwrap();
        for t in h.tips() {
            let d = col
                .surface_distance(t.link, &t.point)
                .unwrap_or_else(|| panic!("{name}: `{}` has no collision geometry", t.name));
            assert!(d < 1.5e-3, "{name}: pad `{}` is {d} m off its link", t.name);
        }
        let q = q_of(&h, &c.pose);
        let mut ws = h.workspace();
        h.forward(&q, &mut ws).unwrap();
        let thumb = h.tip(h.thumb(), &ws);
        for &g in h.grasp().iter().filter(|&&g| g != h.thumb()) {
            let f = h.tip(g, &ws);
            let u = (f.position - thumb.position).normalize();
            let (a, b) = (thumb.normal.dot(&u), -f.normal.dot(&u));
            eprintln!("{name}: thumb–{} facing {a:.2} / {b:.2}", h.tips()[g].name);
            assert!(
                a > 0.3 && b > 0.3,
                "{name}: thumb and `{}` do not face each other ({a:.2}, {b:.2})",
                h.tips()[g].name
            );
        }
    }
}

/// Pairwise distances between the grasp pads, then between the grasp fingertip links' origins
/// (for the Barrett and SDH: the distal joints).
fn pad_distances(h: &Hand, q: &[f64], ws: &mut hand_kin::Workspace) -> Vec<f64> {
    h.forward(q, ws).unwrap();
    let o: Vec<Vector3<f64>> = h
        .grasp()
        .iter()
        .map(|&g| ws.links[h.tips()[g].link].translation.vector)
        .collect();
    let p: Vec<Vector3<f64>> = h.grasp().iter().map(|&g| h.tip(g, ws).position).collect();
    vec![
        (o[0] - o[1]).norm(),
        (o[1] - o[2]).norm(),
        (o[2] - o[0]).norm(),
        (p[0] - p[1]).norm(),
        (p[1] - p[2]).norm(),
        (p[2] - p[0]).norm(),
    ]
}

/// The third-party Barrett and SDH URDFs, with our descriptions, give the grasp geometry of our
/// own hands (pairwise pad distances, which no frame convention changes) at random
/// configurations mapped between the two joint conventions.
#[test]
fn third_party_barrett_and_sdh_agree_with_ours() {
    let Some(s) = shared() else { return };
    let t = root().join("fixtures/hands/third_party");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let ob = ours("barrett", "bh8_282");
    let tb = Hand::load(
        &s.join("barrett_bh8/bhand_model.urdf"),
        &t.join("barrett_bh8.ron"),
    )
    .unwrap();
    let sd = ours("sdh", "sdh");
    let ts = Hand::load(
        &s.join("schunk_sdh/schunk_description/urdf/sdh/sdh.urdf"),
        &t.join("sdh.ron"),
    )
    .unwrap();
    let (mut w1, mut w2, mut w3, mut w4) = (
        ob.workspace(),
        tb.workspace(),
        sd.workspace(),
        ts.workspace(),
    );
    // (Barrett joints, Barrett pads, SDH joints and pads)
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..200 {
        let s_ = rng.random_range(0.0..3.1);
        let th: Vec<f64> = (0..3).map(|_| rng.random_range(0.0..2.4)).collect();
        let a = pad_distances(
            &ob,
            &q_of(
                &ob,
                &[
                    ("finger_1_spread", s_),
                    ("finger_1_inner_joint", th[0]),
                    ("finger_2_inner_joint", th[1]),
                    ("finger_3_inner_joint", th[2]),
                ],
            ),
            &mut w1,
        );
        let b = pad_distances(
            &tb,
            &q_of(
                &tb,
                &[
                    ("finger_1_prox_joint", -s_),
                    ("finger_1_med_joint", -th[0]),
                    ("finger_2_med_joint", -th[1]),
                    ("finger_3_med_joint", -th[2]),
                ],
            ),
            &mut w2,
        );
        for (i, (x, y)) in a.iter().zip(&b).enumerate() {
            if i < 3 {
                worst.0 = worst.0.max((x - y).abs());
            } else {
                worst.1 = worst.1.max((x - y).abs());
            }
        }
        let k = rng.random_range(0.0..1.57);
        let j: Vec<f64> = (0..6).map(|_| rng.random_range(-1.5..1.5)).collect();
        let a = pad_distances(
            &sd,
            &q_of(
                &sd,
                &[
                    ("knuckle", k),
                    ("finger_1_proximal_joint", j[0]),
                    ("finger_1_distal_joint", j[1]),
                    ("thumb_proximal_joint", j[2]),
                    ("thumb_distal_joint", j[3]),
                    ("finger_3_proximal_joint", j[4]),
                    ("finger_3_distal_joint", j[5]),
                ],
            ),
            &mut w3,
        );
        let b = pad_distances(
            &ts,
            &q_of(
                &ts,
                &[
                    ("sdh_knuckle_joint", k),
                    ("sdh_finger_12_joint", j[0]),
                    ("sdh_finger_13_joint", j[1]),
                    ("sdh_thumb_2_joint", j[2]),
                    ("sdh_thumb_3_joint", j[3]),
                    ("sdh_finger_22_joint", j[4]),
                    ("sdh_finger_23_joint", j[5]),
                ],
            ),
            &mut w4,
        );
        for (x, y) in a.iter().zip(&b) {
            worst.2 = worst.2.max((x - y).abs());
        }
    }
    eprintln!(
        "worst distance differences: Barrett distal joints {:.2} mm, pads {:.1} mm; SDH {:.2} mm",
        worst.0 * 1e3,
        worst.1 * 1e3,
        worst.2 * 1e3
    );
    // Their distal joints sit 3 mm off the D-H line in each finger; our Barrett pad lies on the D-H outer
    // link, theirs on the mesh-derived distal box, so the pads differ by millimetres.
    assert!(worst.0 < 7e-3, "Barrett joints: {worst:?}");
    assert!(worst.1 < 1e-2, "Barrett pads: {worst:?}");
    assert!(worst.2 < 1e-3, "SDH: {worst:?}");
}

/// Description limits replace the URDF's; bad ones are typed errors naming the joint.
#[test]
fn description_limits_override_and_are_checked() {
    let d = root().join("fixtures/hands/allegro");
    let kin = || Kinematics::load(&d.join("allegro_right.urdf"), &[], &[]).unwrap();
    let mut desc = Description::load(&d.join("allegro_right.ron")).unwrap();
    desc.limits = vec![hand_kin::LimitOverride {
        joint: "joint_0.0".into(),
        lower: 0.0,
        upper: 0.0,
    }];
    let h = Hand::new(kin(), desc.clone(), Path::new("x.ron")).unwrap();
    let d0 = h.kin().dof("joint_0.0").unwrap();
    assert_eq!(
        (h.kin().dofs()[d0].lower, h.kin().dofs()[d0].upper),
        (0.0, 0.0)
    );
    for (joint, lo, hi, needle) in [
        ("joint_0.0_tip", 0.0, 1.0, "joint_0.0_tip"),
        ("nope", 0.0, 1.0, "nope"),
        ("joint_1.0", 1.0, 0.0, "joint_1.0"),
        ("joint_1.0", f64::NAN, 0.0, "joint_1.0"),
        ("joint_1.0", -1e308, 1e308, "joint_1.0"),
        ("joint_1.0", 0.0, 1e3, "joint_1.0"),
    ] {
        desc.limits = vec![hand_kin::LimitOverride {
            joint: joint.into(),
            lower: lo,
            upper: hi,
        }];
        match Hand::new(kin(), desc.clone(), Path::new("x.ron")) {
            Err(e @ HandError::BadDescription { .. }) => {
                assert!(e.to_string().contains(needle), "{e}")
            }
            other => panic!("{joint}: {:?}", other.err()),
        }
    }
}

/// A description with a typo'd field, or naming a grasp fingertip twice, is refused with the
/// reason; URDF limits of ±1e308, a missing <limit> and overflowing mimic chains too.
#[test]
fn typos_duplicates_and_absurd_values_are_refused() {
    let d = root().join("fixtures/hands/barrett");
    let text = std::fs::read_to_string(d.join("bh8_282.ron")).unwrap();
    let tmp = std::env::temp_dir().join(format!("hk-typo-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    // `coupling:` for `couplings:` used to be ignored silently (8 DOFs instead of 4).
    assert!(text.contains("grasp:"));
    let typo = tmp.join("typo.ron");
    std::fs::write(
        &typo,
        text.replacen("grasp:", "coupling: [],\n    grasp:", 1),
    )
    .unwrap();
    let e = Description::load(&typo).unwrap_err();
    assert!(
        e.to_string().contains("coupling") && e.to_string().contains("typo.ron"),
        "{e}"
    );
    let mut desc = Description::load(&d.join("bh8_282.ron")).unwrap();
    let first = desc.grasp[0].clone();
    desc.grasp[1] = first.clone();
    let kin = Kinematics::load(&d.join("bh8_282.urdf"), &[], &desc.couplings).unwrap();
    let e = Hand::new(kin, desc, Path::new("x.ron")).unwrap_err();
    assert!(
        e.to_string().contains("twice") && e.to_string().contains(&first),
        "{e}"
    );
    // URDF values.
    let urdf =
        std::fs::read_to_string(root().join("fixtures/hands/allegro/allegro_right.urdf")).unwrap();
    let p = Path::new("bad.urdf");
    let limit = regex_free_first_limit(&urdf);
    for (bad, needle) in [
        (
            urdf.replacen(
                &limit,
                r#"<limit lower="-1e308" upper="1e308" effort="1" velocity="1"/>"#,
                1,
            ),
            "limit",
        ),
        (urdf.replacen(&limit, "", 1), "limit"),
    ] {
        let e = Kinematics::from_str(&bad, p, &[], &[]).unwrap_err();
        assert!(
            e.to_string().contains(needle) && e.to_string().contains("bad.urdf"),
            "{e}"
        );
    }
    let chain = r#"<robot name="m"><link name="base"/><link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="j1" multiplier="1e200"/></joint>
  <joint name="j3" type="revolute"><parent link="b"/><child link="c"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="j2" multiplier="1e200"/></joint>
</robot>"#;
    let e = Kinematics::from_str(chain, p, &[], &[]).unwrap_err();
    assert!(e.to_string().contains("overflows"), "{e}");
}

/// The first `<limit .../>` element of a URDF text.
fn regex_free_first_limit(urdf: &str) -> String {
    let a = urdf.find("<limit").unwrap();
    let b = a + urdf[a..].find("/>").unwrap() + 2;
    urdf[a..b].to_string()
}
