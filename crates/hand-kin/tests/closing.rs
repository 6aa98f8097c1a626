//! Paper C's execution (C §4.4): the Barrett closed onto an object, judged at the contacts it
//! makes.

use hand_kin::Hand;
use hand_kin::collision::CollisionModel;
use hand_kin::object::ObjectModel;
use hand_kin::realise::{AcceptParams, RealiseParams, Realiser};
use hfts::hand::{Failure, Target};
use nalgebra::{Point3, Vector3};
use std::path::Path;

fn barrett() -> Hand {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/hands/barrett");
    Hand::load(&d.join("bh8_282.urdf"), &d.join("bh8_282.ron")).unwrap()
}

fn sphere(c: Vector3<f64>, r: f64) -> ObjectModel {
    let m = grasp_mesh::shapes::ellipsoid([r, r, r], 40, 60).unwrap();
    let t = m.transform();
    let v: Vec<[f64; 3]> = m
        .vertices()
        .iter()
        .map(|v| {
            let p = t.to_input(v) + c;
            [p.x, p.y, p.z]
        })
        .collect();
    let (mesh, _) = grasp_mesh::Mesh::from_triangles("sphere", &v, m.faces()).unwrap();
    ObjectModel::from_mesh(&mesh, 20_000, 0).unwrap()
}

/// Joint values with every finger's inner joint at `flex` and the spread at `spread`.
fn posture(h: &Hand, flex: f64, spread: f64) -> Vec<f64> {
    h.kin()
        .dofs()
        .iter()
        .map(|d| {
            let v = if d.name.contains("spread") {
                spread
            } else {
                flex
            };
            v.clamp(d.lower, d.upper)
        })
        .collect()
}

/// The pads of `q` (hand frame) and their centroid.
fn pads(h: &Hand, q: &[f64]) -> (Vec<Vector3<f64>>, Vector3<f64>) {
    let mut ws = h.workspace();
    h.forward(q, &mut ws).unwrap();
    let p: Vec<Vector3<f64>> = h.grasp().iter().map(|&t| h.tip(t, &ws).position).collect();
    let c = p.iter().sum::<Vector3<f64>>() / p.len() as f64;
    (p, c)
}

fn realiser(h: &Hand) -> (CollisionModel, Realiser) {
    let cm = CollisionModel::new(h.kin()).unwrap();
    let r = Realiser::new(h, &cm, RealiseParams::default(), AcceptParams::default()).unwrap();
    (cm, r)
}

/// A ball between the fingers of a half-closed Barrett: starting more open, every finger
/// closes until it touches the ball; the contacts lie on the ball, on the fingers, with no link
/// inside it, and the three of them hold it.
#[test]
fn the_barrett_closes_onto_a_ball_between_its_fingers() {
    let h = barrett();
    let (cm, r) = realiser(&h);
    let mid = posture(&h, 1.0, 0.6);
    let (p, c) = pads(&h, &mid);
    let radius = 0.8
        * p.iter()
            .map(|x| (x - c).norm())
            .fold(f64::INFINITY, f64::min);
    let ball = sphere(c, radius);
    // The planned contacts: where the pads' rays from the centre meet the ball.
    let targets: Vec<Target> = p
        .iter()
        .map(|x| {
            let u = (x - c).normalize();
            Target {
                position: c + u * radius,
                normal: u,
            }
        })
        .collect();
    let start = posture(&h, 0.6, 0.6);
    let closed = r.close(&h, &cm, &ball, &targets, &start).unwrap();
    assert!(closed.failure.is_none(), "{closed:?}");
    assert!(closed.q_contacts > 0.0, "{closed:?}");
    for (k, t) in closed.contacts.iter().enumerate() {
        let on_ball = ((t.position - c).norm() - radius).abs();
        assert!(on_ball < 1e-3, "contact {k} {on_ball} off the ball");
        assert!(
            closed.gaps[k].abs() <= 2e-3,
            "finger {k} gap {}",
            closed.gaps[k]
        );
    }
    let (pen, tip_pen) = closed.penetration.expect("measured when the contacts hold");
    assert!(pen.depth <= 1e-3 && tip_pen.depth <= 3e-3);
    // The fingers closed: each inner joint went past where it started.
    let d = |name: &str| h.kin().dof(name).unwrap();
    for f in [
        "finger_1_inner_joint",
        "finger_2_inner_joint",
        "finger_3_inner_joint",
    ] {
        assert!(closed.q[d(f)] > start[d(f)] + 0.05, "{f}: {:?}", closed.q);
    }
    // The planner's form: re-targeted onto those contacts, errors from the planned ones.
    let start32: Vec<f32> = start.iter().map(|&x| x as f32).collect();
    let rl = r.close_judged(&h, &cm, &ball, &targets, &start32).unwrap();
    // (From the start rounded to f32, as the table stores it: the same grasp to rounding.)
    assert!(rl.retargeted && rl.failure.is_none());
    for (a, b) in rl.contacts.iter().zip(&closed.contacts) {
        assert!((a.position - b.position).norm() < 1e-6, "{a:?} {b:?}");
    }
    assert!((rl.contact_quality.unwrap() - closed.q_contacts).abs() < 1e-6);
    for (e, (c, t)) in rl
        .position_errors
        .iter()
        .zip(rl.contacts.iter().zip(&targets))
    {
        assert!((e - (c.position - t.position).norm()).abs() < 1e-12);
    }
}

/// Nothing within the fingers' reach: they close to their limits and the closing says which
/// finger never touched; a ball inside the palm is a penetration; bad input is an error.
#[test]
fn closing_names_what_went_wrong() {
    let h = barrett();
    let (cm, r) = realiser(&h);
    let mid = posture(&h, 1.0, 0.6);
    let (p, c) = pads(&h, &mid);
    let targets: Vec<Target> = p
        .iter()
        .map(|x| Target {
            position: *x,
            normal: (x - c).normalize(),
        })
        .collect();
    let far = sphere(Vector3::new(3.0, 0.0, 0.0), 0.05);
    let closed = r.close(&h, &cm, &far, &targets, &mid).unwrap();
    assert!(
        matches!(closed.failure, Some(Failure::OffSurface { .. })),
        "{:?}",
        closed.failure
    );
    assert_eq!(closed.q_contacts, 0.0);
    // A ball swallowing the palm.
    let mut ws = h.workspace();
    h.forward(&mid, &mut ws).unwrap();
    let palm = (ws.links[h.kin().root()] * Point3::new(0.0, 0.0, 0.036)).coords;
    let inside = sphere(palm, 0.06);
    let closed = r.close(&h, &cm, &inside, &targets, &mid).unwrap();
    assert!(closed.failure.is_some(), "{closed:?}");
    // Penetration is measured only when the contacts pass the earlier checks; when it is, the
    // palm is deep in the ball.
    match closed.penetration {
        Some((pen, _)) => assert!(pen.depth > 0.01, "{closed:?}"),
        None => assert!(
            matches!(
                closed.failure,
                Some(Failure::OffSurface { .. } | Failure::NotForceClosed { .. })
            ),
            "{closed:?}"
        ),
    }
    // Bad input.
    assert!(r.close(&h, &cm, &far, &targets[..2], &mid).is_err());
    assert!(r.close(&h, &cm, &far, &targets, &mid[..1]).is_err());
    let mut nan = targets.clone();
    nan[0].position.x = f64::NAN;
    assert!(r.close(&h, &cm, &far, &nan, &mid).is_err());
}
