//! The realisation's polish stage (`RealiseParams::polish_within`): pads that the normal term
//! holds a few millimetres off their contacts are brought onto them.

use hand_kin::Hand;
use hand_kin::collision::CollisionModel;
use hand_kin::reach::{TableHand, TableParams};
use hand_kin::realise::{AcceptParams, RealiseParams, Realised, Realiser};
use nalgebra::{Isometry3, Vector3};
use std::path::Path;

mod common;
use common::{discs, tilted_targets};

fn allegro() -> Hand {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/hands/allegro");
    Hand::load(&d.join("allegro_right.urdf"), &d.join("allegro_right.ron")).unwrap()
}

fn worst(r: &Realised) -> f64 {
    r.position_errors.iter().fold(0.0, |a, &e| a.max(e))
}

#[test]
fn polish_brings_pads_held_off_by_the_normal_term_onto_their_contacts() {
    let h = allegro();
    let table = TableHand::build(
        allegro(),
        &TableParams {
            samples: 3_000,
            ..Default::default()
        },
    )
    .unwrap();
    let cm = CollisionModel::new(h.kin()).unwrap();
    // Off by default (papers C and E's realisation), on in the toolkit's.
    assert_eq!(RealiseParams::default().polish_within, 0.0);
    let with = RealiseParams::default().extended();
    assert!(with.polish_within > AcceptParams::default().max_pad_error);
    assert_eq!(
        table
            .clone()
            .with_polish()
            .realiser()
            .params()
            .polish_within,
        with.polish_within
    );
    let without = RealiseParams::default();
    let r_with = Realiser::new(&h, &cm, with, AcceptParams::default()).unwrap();
    let r_without = Realiser::new(&h, &cm, without, AcceptParams::default()).unwrap();
    let iso = Isometry3::new(Vector3::new(0.3, -0.1, 0.2), Vector3::new(0.5, 0.1, -0.4));
    let tol = AcceptParams::default().max_pad_error;
    let mut polished = 0;
    for i in [2, 40, 300, 1000, 2000] {
        let (_, q, _) = table.table().entry(i).unwrap();
        let q: Vec<f64> = q.iter().map(|&x| x as f64).collect();
        for tilt in [20f64, 35.0, 50.0] {
            let t = tilted_targets(&h, &q, &iso, tilt.to_radians());
            let object = discs(&t);
            let a = r_without.realise(&h, &object, &t, &q).unwrap();
            let b = r_with.realise(&h, &object, &t, &q).unwrap();
            let case = format!(
                "entry {i}, tilt {tilt}°: without {:.2} mm ({} it), with {:.2} mm ({} it)",
                worst(&a) * 1e3,
                a.iterations,
                worst(&b) * 1e3,
                b.iterations
            );
            if worst(&a) <= tol {
                // Within the tolerance already: the polish does not run.
                assert_eq!(a.q, b.q, "{case}");
                assert_eq!(a.position_errors, b.position_errors, "{case}");
            } else {
                assert!(worst(&a) <= with.polish_within, "{case}");
                assert!(worst(&b) <= tol, "{case}");
                assert!(b.iterations > a.iterations, "{case}");
                polished += 1;
            }
        }
    }
    // The normal term held pads off on several of these (20–50° tilts): 2.7–7.4 mm.
    assert!(polished >= 2, "{polished}");
}

#[test]
fn bad_polish_parameters_are_typed_errors() {
    for (within, weight) in [
        (-0.001, 0.002),
        (f64::NAN, 0.002),
        (0.01, -1.0),
        (0.01, f64::INFINITY),
    ] {
        let p = RealiseParams {
            polish_within: within,
            polish_normal_weight: weight,
            ..RealiseParams::default()
        };
        assert!(p.validate().is_err(), "{within} {weight}");
        let h = allegro();
        let cm = CollisionModel::new(h.kin()).unwrap();
        let mut r =
            Realiser::new(&h, &cm, RealiseParams::default(), AcceptParams::default()).unwrap();
        assert!(r.set_polish(within, weight).is_err(), "{within} {weight}");
        assert_eq!(r.params().polish_within, 0.0);
    }
}
