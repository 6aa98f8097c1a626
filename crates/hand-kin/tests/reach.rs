//! The reachability table, its cache, realisation, and HFTS planning with our Allegro.

use hand_kin::Hand;
use hand_kin::reach::{RealiseParams, TableHand, TableParams, realise};
use hfts::hand::{HandModel, Target};
use hfts::planner::{Planner, PlannerParams};
use hfts::{FingertipHierarchy, FingertipSpace, HierarchyParams, PointCloud, UnitParams};
use nalgebra::{Isometry3, Point3, Vector3};
use rand::{Rng, SeedableRng};
use std::path::Path;

fn allegro() -> Hand {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/hands/allegro");
    Hand::load(&d.join("allegro_right.urdf"), &d.join("allegro_right.ron")).unwrap()
}

fn table(samples: usize) -> TableHand {
    TableHand::build(
        allegro(),
        &TableParams {
            samples,
            ..Default::default()
        },
    )
    .unwrap()
}

/// Targets of the grasp fingertips of configuration `q`, moved by `iso`.
fn targets_of(h: &Hand, q: &[f64], iso: &Isometry3<f64>) -> Vec<Target> {
    let mut ws = h.workspace();
    h.forward(q, &mut ws);
    h.grasp
        .iter()
        .map(|&t| {
            let tp = h.tip(t, &ws);
            Target {
                position: (iso * Point3::from(tp.position)).coords,
                normal: -(iso.rotation * tp.normal),
            }
        })
        .collect()
}

#[test]
fn stored_configurations_are_reachable_and_realised_exactly() {
    let th = table(5_000);
    assert!(th.len() > 2_000 && th.len() <= 5_000, "{}", th.len());
    let iso = Isometry3::new(Vector3::new(0.3, -0.1, 0.2), Vector3::new(0.5, 0.1, -0.4));
    for i in [0, 17, th.len() - 1] {
        let (_, q, _) = th.table().entry(i);
        let q: Vec<f64> = q.iter().map(|&x| x as f64).collect();
        let t = targets_of(&th.hand, &q, &iso);
        let r = th.reachability(&t).unwrap();
        assert!(r.residual < 1e-5, "{}", r.residual);
        let cloud = PointCloud::new("x", vec![Vector3::zeros()], None).unwrap();
        let real = th.realise(&t, &r, &cloud).unwrap();
        assert!(
            real.position_errors.iter().all(|e| *e < 1e-4),
            "{:?}",
            real.position_errors
        );
    }
}

#[test]
fn realisation_reduces_the_error_of_a_nearby_configuration() {
    let h = allegro();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let iso = Isometry3::new(Vector3::new(0.0, 0.1, 0.0), Vector3::new(0.2, 0.0, 0.1));
    let mut improved = 0;
    for _ in 0..10 {
        let q: Vec<f64> = h
            .kin
            .dofs
            .iter()
            .map(|d| {
                rng.random_range(
                    d.lower * 0.5 + d.upper * 0.5 - 0.3..=d.lower * 0.5 + d.upper * 0.5 + 0.3,
                )
            })
            .collect();
        let t = targets_of(&h, &q, &iso);
        let start: Vec<f64> = q
            .iter()
            .map(|x| x + rng.random_range(-0.15..0.15))
            .collect();
        let none = realise(
            &h,
            &t,
            start.clone(),
            &RealiseParams {
                iterations: 0,
                ..Default::default()
            },
        )
        .unwrap();
        let some = realise(&h, &t, start, &RealiseParams::default()).unwrap();
        let e0: f64 = none.position_errors.iter().sum();
        let e1: f64 = some.position_errors.iter().sum();
        if e1 < 0.5 * e0 {
            improved += 1;
        }
        assert!(e1 <= e0 + 1e-9);
    }
    assert!(improved >= 8, "{improved}/10");
}

#[test]
fn cache_round_trips_and_rejects_other_hands_and_damage() {
    let th = table(2_000);
    let dir = std::env::temp_dir().join(format!("hand-kin-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("allegro.reach");
    th.save(&p).unwrap();
    let back = TableHand::load(allegro(), &p).unwrap();
    assert_eq!(back.len(), th.len());
    for i in [0, 999] {
        assert_eq!(back.table().entry(i).0, th.table().entry(i).0);
    }
    // Another description: the fingerprint differs.
    let mut other = allegro();
    other.desc.grasp.swap(1, 2);
    other.grasp.swap(1, 2);
    assert!(
        TableHand::load(other, &p)
            .unwrap_err()
            .to_string()
            .contains("another hand")
    );
    // Other collision geometry (self-collision decided which samples were kept): rejected too.
    let mut fat = allegro();
    if let Some(c) = fat.kin.collisions.iter_mut().flatten().next() {
        c.shape = hand_kin::model::Shape::Sphere(0.05);
    }
    assert!(
        TableHand::load(fat, &p)
            .unwrap_err()
            .to_string()
            .contains("another hand")
    );
    // Truncated and foreign files.
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(dir.join("short.reach"), &bytes[..bytes.len() - 3]).unwrap();
    assert!(TableHand::load(allegro(), &dir.join("short.reach")).is_err());
    std::fs::write(dir.join("junk.reach"), b"not a table").unwrap();
    assert!(TableHand::load(allegro(), &dir.join("junk.reach")).is_err());
    // Same seed, same table.
    let again = table(2_000);
    assert_eq!(again.table().entry(1234).0, th.table().entry(1234).0);
}

#[test]
fn hfts_plans_with_the_allegro_table() {
    let th = table(200_000);
    let mesh = grasp_mesh::shapes::ellipsoid([0.03, 0.028, 0.06], 50, 70).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
    let cloud = PointCloud::sample_mesh(&mesh, 30_000, &mut rng).unwrap();
    let space = FingertipSpace::extract(
        &cloud,
        &UnitParams {
            radius: 0.01,
            ..Default::default()
        },
    )
    .unwrap();
    let graph = FingertipHierarchy::build(&space, &HierarchyParams::default()).unwrap();
    // α weighs reachability against quality; for a hand the size of the Allegro, R must count
    // about as much as Q (E: "α accounts for the hand size").
    let params = PlannerParams {
        alpha: 1.0,
        ..Default::default()
    };
    let mut pl = Planner::new(&space, &graph, &th, &cloud, params).unwrap();
    let mut accepted = 0;
    for k in 0..5 {
        let o = pl
            .plan(&mut rand_chacha::ChaCha8Rng::seed_from_u64(k))
            .unwrap();
        eprintln!(
            "q {:.4} R {:.4} collides {} errors {:?} rounds {}",
            o.q, o.residual, o.realisation.collides, o.realisation.position_errors, o.rounds
        );
        if o.accepted {
            accepted += 1;
            assert!(o.q > 0.0);
            assert_eq!(o.realisation.config.len(), 16);
        }
    }
    // End-to-end smoke test; success rates are measured with the 10⁶ table in the report's
    // real-hands section (`cargo xtask reproduce-paper --only hands`).
    assert!(accepted >= 1, "{accepted}/5");
}

#[test]
fn parallel_and_sequential_tables_are_identical() {
    let params = TableParams {
        samples: 3_000,
        seed: 5,
        ..Default::default()
    };
    let a = TableHand::build(allegro(), &params).unwrap();
    let b = TableHand::build_parallel(allegro(), &params, || ()).unwrap();
    assert_eq!(a.len(), b.len());
    for i in 0..a.len() {
        assert_eq!(a.table().entry(i).0, b.table().entry(i).0);
        assert_eq!(a.table().entry(i).1, b.table().entry(i).1);
    }
}

/// The realisation's collision verdict: the grasp fingertips' own links may touch the object
/// (C §4.4: "anywhere but at the fingertips"), the palm may not; trying the next-nearest stored
/// configurations never does worse than the table's first answer.
#[test]
fn realisation_collisions_spare_the_fingertips_and_alternatives_help() {
    let th = table(20_000).with_alternatives(8);
    let iso = Isometry3::new(Vector3::new(0.1, 0.0, 0.0), Vector3::new(0.0, 0.3, 0.0));
    let (_, q, _) = th.table().entry(5);
    let q: Vec<f64> = q.iter().map(|&x| x as f64).collect();
    let t = targets_of(&th.hand, &q, &iso);
    let r = th.reachability(&t).unwrap();
    // A cloud of points inside the thumb's tip sphere only: touching at a fingertip is fine.
    let mut ws = th.hand.workspace();
    th.hand.forward(&q, &mut ws);
    let thumb = th.hand.tips[th.hand.thumb].link;
    let centre = (iso * ws.links[thumb] * Point3::origin()).coords;
    let pts: Vec<Vector3<f64>> = (0..50)
        .map(|i| centre + Vector3::new(0.0, 0.0, 0.0002 * i as f64))
        .collect();
    let cloud = PointCloud::new("tip", pts, None).unwrap();
    assert!(!th.realise(&t, &r, &cloud).unwrap().collides);
    // Points inside the palm: a collision (for this configuration; another stored one may hold
    // the palm elsewhere).
    let single = table(20_000);
    let palm = (iso * ws.links[th.hand.kin.root] * Point3::new(-0.0093, 0.0, -0.0475)).coords;
    let pts: Vec<Vector3<f64>> = (0..50)
        .map(|i| palm + Vector3::new(0.0, 0.0005 * i as f64, 0.0))
        .collect();
    let cloud = PointCloud::new("palm", pts, None).unwrap();
    assert!(single.realise(&t, &r, &cloud).unwrap().collides);
    // On a planned object: the realisation with alternatives is collision-free and on target at
    // least as often as with the table's answer alone.
    let mesh = grasp_mesh::shapes::ellipsoid([0.04, 0.035, 0.07], 50, 70).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let cloud = PointCloud::sample_mesh(&mesh, 20_000, &mut rng).unwrap();
    let space = FingertipSpace::extract(&cloud, &UnitParams::default()).unwrap();
    let graph = FingertipHierarchy::build(&space, &HierarchyParams::default()).unwrap();
    let (mut good1, mut good8) = (0, 0);
    let ok = |r: &hfts::hand::Realisation<Vec<f32>>| {
        !r.collides && r.position_errors.iter().all(|e| *e <= 0.024)
    };
    let hf = hfts::product::Hfts::new(&graph, 3);
    for _ in 0..40 {
        let tuple = hf.random_tuple(0, &mut rng).unwrap();
        let t: Vec<Target> = tuple.iter().map(|&id| graph.node(id).target()).collect();
        let r = th.reachability(&t).unwrap();
        let a = single.realise(&t, &r, &cloud).unwrap();
        let b = th.realise(&t, &r, &cloud).unwrap();
        good1 += usize::from(ok(&a));
        good8 += usize::from(ok(&b));
        // The first candidate is the same, so the best of eight is never worse.
        let worst = |r: &hfts::hand::Realisation<Vec<f32>>| {
            (
                r.collides,
                r.position_errors.iter().copied().fold(0.0, f64::max),
            )
        };
        assert!(worst(&b) <= worst(&a));
    }
    eprintln!("on target and collision-free: {good1}/40 alone, {good8}/40 with alternatives");
    assert!(good8 >= good1);
}
