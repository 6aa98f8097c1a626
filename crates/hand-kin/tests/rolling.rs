//! Round fingertips (`roll` in a hand description): the pad that faces a surface, the oriented
//! code of sphere centres, and realisations whose contacts roll over the cap.

use hand_kin::reach::{CodeKind, TableHand, TableParams};
use hand_kin::{Hand, HandError};
use hfts::hand::HandModel;
use nalgebra::{Isometry3, Point3, Vector3};
use std::path::Path;

mod common;
use common::{discs, tilted_targets};

fn dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/hands/allegro")
}

fn hand(ron: &str) -> Hand {
    Hand::load(&dir().join("allegro_right.urdf"), &dir().join(ron)).unwrap()
}

#[test]
fn a_round_fingertip_faces_directions_within_its_cap_and_clamps_beyond() {
    let h = hand("allegro_right_rolling.ron");
    let tip = &h.tips()[h.thumb()];
    let r = tip.roll.expect("the thumb rolls");
    assert!(
        (r.centre - Point3::origin()).norm() < 1e-12,
        "{:?}",
        r.centre
    );
    assert!((r.radius - 0.012).abs() < 1e-15 && (r.angle - 1.0).abs() < 1e-15);
    // The nominal direction: the fixed pad.
    let p = tip.pad_toward(&tip.normal);
    assert!(p.rolling && (p.point - tip.point).norm() < 1e-12);
    // 30° toward +z: the sphere's point facing it, the normal exactly it (any length of dir).
    let d = Vector3::new(30f64.to_radians().cos(), 0.0, 30f64.to_radians().sin());
    let p = tip.pad_toward(&(d * 3.0));
    assert!(p.rolling);
    assert!((p.normal - d).norm() < 1e-12);
    assert!((p.point.coords - d * 0.012).norm() < 1e-12);
    // 80° toward −y: clamped to the cap's edge (1 rad) in the same plane.
    let d = Vector3::new(80f64.to_radians().cos(), -80f64.to_radians().sin(), 0.0);
    let p = tip.pad_toward(&d);
    assert!(!p.rolling);
    assert!((p.normal.angle(&tip.normal) - 1.0).abs() < 1e-12);
    assert!(p.normal.z.abs() < 1e-12 && p.normal.y < 0.0);
    assert!((p.point.coords - p.normal * 0.012).norm() < 1e-12);
    // Opposite the pad, zero or NaN: the nominal pad.
    for d in [
        -tip.normal,
        Vector3::zeros(),
        Vector3::new(f64::NAN, 0.0, 1.0),
    ] {
        let p = tip.pad_toward(&d);
        assert!(!p.rolling && p.point == tip.point && p.normal == tip.normal);
    }
    // A fixed pad never moves.
    let f = hand("allegro_right.ron");
    let tip = &f.tips()[f.thumb()];
    assert!(tip.roll.is_none() && !f.rolls() && h.rolls());
    let p = tip.pad_toward(&Vector3::new(0.8, 0.6, 0.0));
    assert!(!p.rolling && p.point == tip.point && p.normal == tip.normal);
}

#[test]
fn a_bad_cap_is_a_description_error() {
    let text = std::fs::read_to_string(dir().join("allegro_right_rolling.ron")).unwrap();
    let tmp = std::env::temp_dir().join(format!("rolling-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    for bad in [
        "(radius: 0.0, angle: 1.0)",
        "(radius: -0.01, angle: 1.0)",
        "(radius: NaN, angle: 1.0)",
        "(radius: 0.012, angle: 1.6)",
        "(radius: 0.012, angle: -0.1)",
        "(radius: 0.012, angle: inf)",
    ] {
        let path = tmp.join("bad.ron");
        std::fs::write(&path, text.replacen("(radius: 0.012, angle: 1.0)", bad, 1)).unwrap();
        match Hand::load(&dir().join("allegro_right.urdf"), &path) {
            Err(HandError::BadDescription { reason, .. }) => {
                assert!(reason.contains("roll"), "{bad}: {reason}")
            }
            other => panic!("{bad}: {other:?}"),
        }
    }
    // An unknown field of the cap is refused too.
    let path = tmp.join("typo.ron");
    std::fs::write(
        &path,
        text.replacen(
            "(radius: 0.012, angle: 1.0)",
            "(radius: 0.012, angel: 1.0)",
            1,
        ),
    )
    .unwrap();
    assert!(matches!(
        Hand::load(&dir().join("allegro_right.urdf"), &path),
        Err(HandError::Description { .. })
    ));
    std::fs::remove_dir_all(&tmp).ok();
}

#[test]
fn rolling_contacts_are_indexed_by_centres_and_realised_where_fixed_pads_miss() {
    let params = TableParams {
        samples: 3_000,
        ..Default::default()
    };
    let rolling = TableHand::build(hand("allegro_right_rolling.ron"), &params)
        .unwrap()
        .with_code(CodeKind::Oriented)
        .unwrap();
    let fixed = TableHand::build(hand("allegro_right.ron"), &params)
        .unwrap()
        .with_code(CodeKind::Oriented)
        .unwrap();
    assert_eq!(rolling.len(), fixed.len());
    let iso = Isometry3::new(Vector3::new(0.3, -0.1, 0.2), Vector3::new(0.5, 0.1, -0.4));
    let mut rolled_better = 0;
    for i in [2, 40, 300] {
        let (_, q, _) = rolling.table().entry(i).unwrap();
        let q: Vec<f64> = q.iter().map(|&x| x as f64).collect();
        // Untilted, the contacts are the fixed pads: both indices answer them exactly.
        let t0 = tilted_targets(rolling.hand(), &q, &iso, 0.0);
        assert!(rolling.reachability(&t0).unwrap().residual < 1e-5);
        assert!(fixed.reachability(&t0).unwrap().residual < 1e-5);
        // Tilted 35°: the sphere centres stay where the stored ones are, so the rolling code's
        // distances are the stored ones.
        let t = tilted_targets(rolling.hand(), &q, &iso, 35f64.to_radians());
        let cr = rolling.oriented_code(&t).unwrap();
        let mut ws = rolling.hand().workspace();
        rolling.hand().forward(&q, &mut ws).unwrap();
        let stored = hand_kin::reach::oriented_code_of_pads(rolling.hand(), &ws).unwrap();
        assert!(
            (0..3).all(|d| (cr[d] - stored[d]).abs() < 1e-9),
            "{cr:?} {stored:?}"
        );
        // Realised from the configuration itself: the round fingertips touch the contacts
        // where they are; the fixed pads must turn and end off them.
        let object = discs(&t);
        let start: Vec<f32> = q.iter().map(|&x| x as f32).collect();
        let rr = rolling
            .realiser()
            .realise(rolling.hand(), &object, &t, &q)
            .unwrap();
        assert!(
            rr.position_errors.iter().all(|e| *e < 5e-4),
            "{:?}",
            rr.position_errors
        );
        assert!(
            rr.normal_errors.iter().all(|e| *e < 0.02),
            "{:?}",
            rr.normal_errors
        );
        let rf = fixed
            .realiser()
            .realise(fixed.hand(), &object, &t, &q)
            .unwrap();
        let worst = |r: &hand_kin::realise::Realised| {
            r.position_errors
                .iter()
                .zip(&r.normal_errors)
                .map(|(p, n)| p + 0.02 * n)
                .fold(0.0, f64::max)
        };
        if worst(&rr) < worst(&rf) {
            rolled_better += 1;
        }
        // Judged, the rolling realisation's pads lie on the balls at their contacts.
        let real = rolling
            .realise(
                &t,
                &hfts::hand::Reach {
                    config: start,
                    residual: 0.0,
                    adaptability: 0.0,
                },
                &object,
            )
            .unwrap();
        assert!(
            real.position_errors.iter().all(|e| *e < 5e-4),
            "{:?}",
            real.position_errors
        );
        for (c, tg) in real.contacts.iter().zip(&t) {
            assert!((c.position - tg.position).norm() < 1e-3);
        }
    }
    assert_eq!(rolled_better, 3);
}
