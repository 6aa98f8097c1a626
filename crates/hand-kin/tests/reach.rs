//! The reachability table, its cache, realisation, and HFTS planning with our Allegro.

use hand_kin::Hand;
use hand_kin::object::ObjectModel;
use hand_kin::reach::{TableHand, TableParams};
use hand_kin::realise::{AcceptParams, RealiseParams, Realiser};
use hfts::hand::{HandModel, Target};
use hfts::planner::{Planner, PlannerParams};
use hfts::{FingertipHierarchy, FingertipSpace, HierarchyParams, PointCloud, UnitParams};
use nalgebra::{Isometry3, Point3, Vector3};
use rand::{Rng, SeedableRng};
use std::path::Path;

mod common;
use common::discs;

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
    h.forward(q, &mut ws).unwrap();
    h.grasp()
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
        let (_, q, _) = th.table().entry(i).unwrap();
        let q: Vec<f64> = q.iter().map(|&x| x as f64).collect();
        let t = targets_of(th.hand(), &q, &iso);
        let r = th.reachability(&t).unwrap();
        assert!(r.residual < 1e-5, "{}", r.residual);
        let real = th.realise(&t, &r, &discs(&t)).unwrap();
        assert!(
            real.position_errors.iter().all(|e| *e < 5e-4),
            "{:?}",
            real.position_errors
        );
    }
}

#[test]
fn realisation_reduces_the_error_of_a_nearby_configuration() {
    let h = allegro();
    let th = table(2_000);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let iso = Isometry3::new(Vector3::new(0.0, 0.1, 0.0), Vector3::new(0.2, 0.0, 0.1));
    let mut improved = 0;
    for _ in 0..10 {
        let q: Vec<f64> = h
            .kin()
            .dofs()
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
        let object = discs(&t);
        let once = Realiser::new(
            &h,
            th.collision(),
            RealiseParams {
                iterations: 1,
                ..Default::default()
            },
            AcceptParams::default(),
        )
        .unwrap();
        let r1 = once.realise(&h, &object, &t, &start).unwrap();
        let some = th.realiser().realise(&h, &object, &t, &start).unwrap();
        let e0: f64 = r1.position_errors.iter().sum();
        let e1: f64 = some.position_errors.iter().sum();
        if e1 < 0.5 * e0 || e1 < 1e-3 {
            improved += 1;
        }
        assert!(some.cost <= r1.cost + 1e-12);
    }
    assert!(improved >= 8, "{improved}/10");
}

/// A sphere mesh of radius `r` about `c`.
fn sphere(c: Vector3<f64>, r: f64) -> grasp_mesh::Mesh {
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
    grasp_mesh::Mesh::from_triangles("sphere", &v, m.faces())
        .unwrap()
        .0
}

/// Stored configuration 3 of `th` as a realisation at the identity pose with its pads on their
/// own targets, the pads' errors reported as `miss`; and those targets.
fn stored_realisation(th: &TableHand, miss: f64) -> (hand_kin::realise::Realised, Vec<Target>) {
    let (_, q, _) = th.table().entry(3).unwrap();
    let q: Vec<f64> = q.iter().map(|&x| x as f64).collect();
    let t = targets_of(th.hand(), &q, &Isometry3::identity());
    let r = hand_kin::realise::Realised {
        q,
        pose: Isometry3::identity(),
        position_errors: vec![miss; 3],
        normal_errors: vec![0.0; 3],
        fingertips: t.iter().map(|x| x.position).collect(),
        cost: 0.0,
        iterations: 0,
    };
    (r, t)
}

/// The acceptance test names the failure: a ball inside the palm is a penetration, a ball far
/// away leaves the pads off the surface, the realised grasp's own pads on discs are accepted
/// as far as the surface goes.
#[test]
fn acceptance_names_penetration_and_pads_off_the_surface() {
    let th = table(3_000);
    let (realised, t) = stored_realisation(&th, 0.0);
    let mut ws = th.hand().workspace();
    th.hand().forward(&realised.q, &mut ws).unwrap();
    let palm = (ws.links[th.hand().kin().root()] * Point3::new(-0.0093, 0.0, -0.0475)).coords;
    let ball = ObjectModel::from_mesh(&sphere(palm, 0.02), 20_000, 1).unwrap();
    let v = th
        .realiser()
        .judge(th.hand(), th.collision(), &ball, &t, &realised, 10.0);
    assert!(v.measured.unwrap().penetration.depth > 0.01, "{v:?}");
    let far = ObjectModel::from_mesh(&sphere(Vector3::new(5.0, 0.0, 0.0), 0.05), 5_000, 1).unwrap();
    let v = th
        .realiser()
        .judge(th.hand(), th.collision(), &far, &t, &realised, 10.0);
    assert!(
        matches!(v.failure, Some(hfts::hand::Failure::OffSurface { .. })),
        "{v:?}"
    );
    assert_eq!(v.measured.unwrap().penetration.depth, 0.0);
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
        assert_eq!(
            back.table().entry(i).unwrap().0,
            th.table().entry(i).unwrap().0
        );
    }
    // Another description: the fingerprint differs.
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/hands/allegro");
    let (urdf, ron) = (d.join("allegro_right.urdf"), d.join("allegro_right.ron"));
    let mut desc = hand_kin::Description::load(&ron).unwrap();
    desc.grasp.swap(1, 2);
    let kin = hand_kin::Kinematics::load(&urdf, &[], &desc.couplings).unwrap();
    let other = Hand::new(kin, desc, &ron).unwrap();
    assert!(
        TableHand::load(other, &p)
            .unwrap_err()
            .to_string()
            .contains("another hand")
    );
    // Other collision geometry (self-collision decided which samples were kept): rejected too.
    let text = std::fs::read_to_string(&urdf).unwrap();
    let fat_text = text.replacen(
        r#"<geometry><box size="0.0408 0.113 0.095"/></geometry>"#,
        r#"<geometry><sphere radius="0.05"/></geometry>"#,
        1,
    );
    assert_ne!(fat_text, text);
    let desc = hand_kin::Description::load(&ron).unwrap();
    let kin = hand_kin::Kinematics::from_str(&fat_text, &urdf, &[], &desc.couplings).unwrap();
    let fat = Hand::new(kin, desc, &ron).unwrap();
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
    // A flipped byte in an entry (it would still parse: a changed joint value) fails the
    // checksum; so does a count field that would wrap the size test.
    let mut flipped = bytes.clone();
    let k = flipped.len() / 2;
    flipped[k] ^= 0x10;
    std::fs::write(dir.join("flipped.reach"), &flipped).unwrap();
    let e = TableHand::load(allegro(), &dir.join("flipped.reach")).unwrap_err();
    assert!(e.to_string().contains("checksum"), "{e}");
    let mut huge = bytes.clone();
    // The entry count sits after magic (8), version (4), fingerprint (8), DOFs (4), sampled (8).
    huge[32..40].copy_from_slice(&(u64::MAX / 3).to_le_bytes());
    std::fs::write(dir.join("huge.reach"), &huge).unwrap();
    assert!(TableHand::load(allegro(), &dir.join("huge.reach")).is_err());
    // Same seed, same table.
    let again = table(2_000);
    assert_eq!(
        again.table().entry(1234).unwrap().0,
        th.table().entry(1234).unwrap().0
    );
}

/// A 6 × 5.6 × 12 cm ellipsoid's cloud, fingertip space (1 cm units) and hierarchy: an object
/// the Allegro spans.
fn ellipsoid_hfts() -> (PointCloud, FingertipSpace, FingertipHierarchy) {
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
    (cloud, space, graph)
}

#[test]
fn hfts_plans_with_the_allegro_table() {
    // As `grasp plan` plans: 8 realisation starts, the residual bound 0.15.
    let th = table(200_000).with_alternatives(8);
    let (cloud, space, graph) = ellipsoid_hfts();
    // α weighs reachability against quality; for a hand the size of the Allegro, R must count
    // about as much as Q (E: "α accounts for the hand size").
    let params = PlannerParams {
        alpha: 1.0,
        max_residual: 0.15,
        ..Default::default()
    };
    let object = th.prepare_object(&cloud, None).unwrap();
    let mut pl = Planner::new(&space, &graph, &th, &object, params).unwrap();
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
        assert_eq!(a.table().entry(i).unwrap().0, b.table().entry(i).unwrap().0);
        assert_eq!(a.table().entry(i).unwrap().1, b.table().entry(i).unwrap().1);
    }
}

/// Trying the next-nearest stored configurations never does worse than the table's first answer,
/// by the acceptance ranking (executable first, then by the largest pad error).
#[test]
fn alternatives_never_do_worse() {
    let th = table(20_000).with_alternatives(4);
    let single = table(20_000);
    let mesh = grasp_mesh::shapes::ellipsoid([0.04, 0.035, 0.07], 50, 70).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let cloud = PointCloud::sample_mesh(&mesh, 20_000, &mut rng).unwrap();
    let object = th.prepare_object(&cloud, Some(&mesh)).unwrap();
    let space = FingertipSpace::extract(&cloud, &UnitParams::default()).unwrap();
    let graph = FingertipHierarchy::build(&space, &HierarchyParams::default()).unwrap();
    let (mut good1, mut good4) = (0, 0);
    let hf = hfts::product::Hfts::new(&graph, 3);
    for _ in 0..12 {
        let tuple = hf.random_tuple(0, &mut rng).unwrap();
        let t: Vec<Target> = tuple.iter().map(|&id| graph.node(id).target()).collect();
        let r = th.reachability(&t).unwrap();
        let a = single.realise(&t, &r, &object).unwrap();
        let b = th.realise(&t, &r, &object).unwrap();
        good1 += usize::from(a.failure.is_none());
        good4 += usize::from(b.failure.is_none());
        if a.failure.is_none() {
            assert!(b.failure.is_none());
        }
    }
    eprintln!("executable: {good1}/12 alone, {good4}/12 with alternatives");
    assert!(good4 >= good1);
}

/// Accepted grasps pass a check that shares none of the acceptance test's geometry code: pads by
/// the `k` crate's forward kinematics, distances and normals from `hfts::scanner::Scene`'s BVH
/// projection (sign from the nearest triangle's plane), link surfaces sampled by
/// `hand_kin::scene::hand_points`, force closure by `grasp-wrench` at the surface points under
/// the pads — the issue's thresholds: pads within 2 mm of their contacts and of the surface,
/// force-closed at µ = 0.5, body links at most 1 mm and grasp fingertip links at most 3 mm deep.
#[test]
fn accepted_grasps_pass_an_independent_check() {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
    let urdf = d.join("hands/allegro/allegro_right.urdf");
    let th = table(50_000).with_alternatives(8);
    let (mesh, _) = grasp_mesh::Mesh::load(&d.join("objects/pebble.obj")).unwrap();
    // The fixture pebble is in normalised units; scale it to a 12 cm stone.
    let t = mesh.transform();
    let v: Vec<[f64; 3]> = mesh
        .vertices()
        .iter()
        .map(|p| {
            let p = t.to_input(p);
            let s = 0.06
                / mesh
                    .vertices()
                    .iter()
                    .map(|q| t.to_input(q).norm())
                    .fold(0.0, f64::max);
            [p.x * s, p.y * s, p.z * s]
        })
        .collect();
    let (mesh, _) = grasp_mesh::Mesh::from_triangles("stone", &v, mesh.faces()).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let cloud = PointCloud::sample_mesh(&mesh, 30_000, &mut rng).unwrap();
    let object = th.prepare_object(&cloud, Some(&mesh)).unwrap();
    let space = FingertipSpace::extract(
        &cloud,
        &UnitParams {
            radius: th.hand().desc().radius,
            ..Default::default()
        },
    )
    .unwrap();
    let graph = FingertipHierarchy::build(&space, &HierarchyParams::default()).unwrap();
    let mut pl = Planner::new(&space, &graph, &th, &object, PlannerParams::default()).unwrap();
    let scene = hfts::scanner::Scene::new(&mesh).unwrap();
    let signed = |p: &Vector3<f64>| -> (f64, Vector3<f64>, Vector3<f64>) {
        let (q, n) = scene.nearest_point(p).unwrap();
        let d = (p - q).norm();
        (if (p - q).dot(&n) < 0.0 { -d } else { d }, q, n)
    };
    // Crossings of three fixed rays with the mesh (repeated first-hit casts), by majority.
    let inside_by_parity = |p: &Vector3<f64>| -> bool {
        let dirs = [
            Vector3::new(0.577, 0.577, 0.579).normalize(),
            Vector3::new(-0.71, 0.33, -0.62).normalize(),
            Vector3::new(0.21, -0.93, 0.30).normalize(),
        ];
        let odd = dirs
            .iter()
            .filter(|d| {
                let (mut o, mut n) = (*p, 0usize);
                while let Some((t, _)) = scene.cast(&o, d) {
                    n += 1;
                    o += *d * (t + 1e-7);
                    if n > 1000 {
                        break;
                    }
                }
                n % 2 == 1
            })
            .count();
        odd >= 2
    };
    let chain = k::Chain::<f64>::from_urdf_file(&urdf).unwrap();
    let names: Vec<String> = chain.iter_joints().map(|j| j.name.clone()).collect();
    let tips: Vec<usize> = th
        .hand()
        .grasp()
        .iter()
        .map(|&t| th.hand().tips()[t].link)
        .collect();
    let mut accepted = 0;
    for seed in 0..8 {
        let o = pl
            .plan(&mut rand_chacha::ChaCha8Rng::seed_from_u64(seed))
            .unwrap();
        if !o.accepted {
            continue;
        }
        accepted += 1;
        let q: Vec<f64> = o.realisation.config.iter().map(|&x| x as f64).collect();
        let pose = o.realisation.pose;
        // Pads by k's forward kinematics.
        let joint_values = th.hand().kin().joint_values(&q);
        let kq: Vec<f64> = names
            .iter()
            .map(|n| {
                let ji = th
                    .hand()
                    .kin()
                    .joints()
                    .iter()
                    .position(|j| &j.name == n)
                    .unwrap();
                joint_values[ji]
            })
            .collect();
        chain.set_joint_positions_clamped(&kq);
        chain.update_transforms();
        let mut contacts = Vec::new();
        for (k, &t) in th.hand().grasp().iter().enumerate() {
            let tip = &th.hand().tips()[t];
            let link = &th.hand().kin().links()[tip.link];
            let node = chain
                .iter()
                .find(|n| n.link().as_ref().is_some_and(|l| &l.name == link))
                .unwrap_or_else(|| panic!("link {link} in k's chain"));
            let w = node.world_transform().unwrap();
            let pk = w * k::nalgebra::Point3::new(tip.point.x, tip.point.y, tip.point.z);
            let pad = (pose * nalgebra::Point3::new(pk.x, pk.y, pk.z)).coords;
            assert!(
                (pad - o.contacts[k]).norm() <= 0.002,
                "pad {k} {:.4} m off its contact",
                (pad - o.contacts[k]).norm()
            );
            let (h, s, n) = signed(&pad);
            assert!(h.abs() <= 0.002, "pad {k} {h:.4} m off the surface");
            contacts.push(grasp_wrench::Contact::new(nalgebra::Point3::from(s), -n));
        }
        let g = grasp_wrench::Grasp::new(contacts, nalgebra::Point3::from(object.centroid()));
        let qp = grasp_wrench::QualityParams {
            mu: 0.5,
            edges: 8,
            torque_scale: 1.0 / object.extent(),
        };
        assert!(
            grasp_wrench::quality(&g, &qp).unwrap() > 0.0,
            "not force-closed"
        );
        // Link surfaces against the true surface.
        let mut ws = th.hand().workspace();
        th.hand().forward(&q, &mut ws).unwrap();
        for (p, l) in hand_kin::scene::hand_points(th.hand(), &ws, &pose, 0.0015) {
            let depth = -signed(&p).0;
            let limit = if tips.contains(&l) { 0.003 } else { 0.001 };
            // The nearest face's sign flips near edges of a scan: a deep point must be inside
            // by ray parity too (as xtask's independent check confirms it).
            if depth > limit && !inside_by_parity(&p) {
                continue;
            }
            assert!(
                depth <= limit,
                "link {} {depth:.4} m deep (limit {limit})",
                th.hand().kin().links()[l]
            );
        }
    }
    eprintln!("{accepted}/8 accepted, all pass the independent check");
    assert!(accepted >= 1, "{accepted}/8");
}

/// Contact re-targeting: pads a few millimetres from their planned contacts but on the surface
/// move the contacts there (the grasp is judged at the realised contacts); farther, or with
/// re-targeting off, the grasp is off target.
#[test]
fn pads_near_their_contacts_on_the_surface_retarget_the_grasp() {
    let th = table(3_000);
    let (_, t) = stored_realisation(&th, 0.0);
    let object = discs(&t);
    let realised = |miss: f64| stored_realisation(&th, miss).0;
    let judge = |r: &AcceptParams, miss: f64| {
        let realiser =
            Realiser::new(th.hand(), th.collision(), RealiseParams::default(), *r).unwrap();
        realiser.judge(
            th.hand(),
            th.collision(),
            &object,
            &t,
            &realised(miss),
            10.0,
        )
    };
    assert_eq!(AcceptParams::default().max_retarget, 0.0, "off by default");
    let on = AcceptParams {
        max_retarget: 0.008,
        ..Default::default()
    };
    let v = judge(&on, 0.004);
    assert!(v.retargeted && v.measured.is_some(), "{v:?}");
    assert!(
        !matches!(v.failure, Some(hfts::hand::Failure::OffTarget { .. })),
        "{v:?}"
    );
    for (c, p) in v.contacts.iter().zip(&t) {
        assert!(
            (c.position - p.position).norm() < 1e-3,
            "the contacts are where the pads touch"
        );
    }
    let exact = judge(&on, 0.0);
    assert!(!exact.retargeted && exact.failure == v.failure);
    let far = judge(&on, on.max_retarget + 1e-3);
    assert!(!far.retargeted && matches!(far.failure, Some(hfts::hand::Failure::OffTarget { .. })));
    let off = AcceptParams::default();
    let v = judge(&off, 0.004);
    assert!(!v.retargeted && matches!(v.failure, Some(hfts::hand::Failure::OffTarget { .. })));
    assert!(
        AcceptParams {
            max_retarget: f64::NAN,
            ..on
        }
        .validate()
        .is_err()
    );
}

/// The approach (pads hovering over the contacts first, then moved in) ends on the contacts as
/// the direct realisation does, from a configuration near the one that reaches them; its
/// parameters are checked.
#[test]
fn the_approach_ends_on_the_contacts() {
    let h = allegro();
    let th = table(2_000);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let iso = Isometry3::new(Vector3::new(0.05, 0.0, 0.1), Vector3::new(-0.3, 0.2, 0.1));
    let direct = Realiser::new(
        &h,
        th.collision(),
        RealiseParams {
            approach: 0.0,
            ..Default::default()
        },
        AcceptParams::default(),
    )
    .unwrap();
    assert!(RealiseParams::default().approach > 0.0, "on by default");
    let (mut on, mut off) = (0, 0);
    for _ in 0..8 {
        let q: Vec<f64> = h
            .kin()
            .dofs()
            .iter()
            .map(|d| {
                rng.random_range(d.lower * 0.7 + d.upper * 0.3..=d.lower * 0.3 + d.upper * 0.7)
            })
            .collect();
        let t = targets_of(&h, &q, &iso);
        let start: Vec<f64> = q.iter().map(|x| x + rng.random_range(-0.1..0.1)).collect();
        let object = discs(&t);
        let a = th.realiser().realise(&h, &object, &t, &start).unwrap();
        let b = direct.realise(&h, &object, &t, &start).unwrap();
        let worst = |e: &[f64]| e.iter().fold(0.0f64, |m, x| m.max(*x));
        on += usize::from(worst(&a.position_errors) < 1e-3);
        off += usize::from(worst(&b.position_errors) < 1e-3);
    }
    assert!(
        on >= 6 && on + 1 >= off,
        "within 1 mm: {on}/8 approaching, {off}/8 direct"
    );
    for bad in [
        RealiseParams {
            approach: -0.01,
            ..Default::default()
        },
        RealiseParams {
            approach: f64::NAN,
            ..Default::default()
        },
        RealiseParams {
            approach: 0.01,
            approach_steps: 0,
            ..Default::default()
        },
        RealiseParams {
            approach: 0.01,
            approach_iterations: 0,
            ..Default::default()
        },
        RealiseParams {
            approach: 0.01,
            approach_steps: usize::MAX,
            ..Default::default()
        },
    ] {
        assert!(bad.validate().is_err(), "{bad:?}");
        assert!(Realiser::new(&h, th.collision(), bad, AcceptParams::default()).is_err());
    }
}

/// The start-cost tests' case: stored configuration 5 of a 2,000-entry table placed at a fixed
/// pose, its pads' targets, and discs under them as the object.
fn start_cost_case(th: &TableHand) -> (Vec<f64>, Vec<Target>, ObjectModel) {
    let (_, q, _) = th.table().entry(5).unwrap();
    let q: Vec<f64> = q.iter().map(|&x| x as f64).collect();
    let iso = Isometry3::new(Vector3::new(0.1, 0.2, 0.0), Vector3::new(0.1, -0.4, 0.3));
    let t = targets_of(th.hand(), &q, &iso);
    let object = discs(&t);
    (q, t, object)
}

/// The start cost ranks starts: the configuration that reaches the targets starts cheaper than
/// perturbed ones, and bad input is an error, not a panic.
#[test]
fn start_costs_rank_starts_and_reject_bad_input() {
    let th = table(2_000);
    let h = th.hand();
    let (q, t, object) = start_cost_case(&th);
    let r = th.realiser();
    let exact = r.start_cost(h, &object, &t, &q).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    for _ in 0..5 {
        let p: Vec<f64> = q.iter().map(|x| x + rng.random_range(-0.3..0.3)).collect();
        let c = r.start_cost(h, &object, &t, &p).unwrap();
        assert!(c.is_finite() && c >= 0.0);
        assert!(exact <= c + 1e-12, "exact {exact} > perturbed {c}");
    }
    assert!(r.start_cost(h, &object, &t[..2], &q).is_err());
    assert!(r.start_cost(h, &object, &t, &q[1..]).is_err());
    let mut nan = q.clone();
    nan[3] = f64::NAN;
    assert!(r.start_cost(h, &object, &t, &nan).is_err());
    let mut bent = t.clone();
    bent[0].normal = Vector3::new(f64::NAN, 0.0, 0.0);
    assert!(r.start_cost(h, &object, &bent, &q).is_err());
}

/// `best_starts` (evaluations cut once a start cannot make the first `keep`) ranks exactly as
/// sorting every start's full cost does, ties in the given order.
#[test]
fn best_starts_equal_the_exact_ranking() {
    let th = table(2_000);
    let h = th.hand();
    let (q, t, object) = start_cost_case(&th);
    let r = th.realiser();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let mut starts: Vec<Vec<f64>> = (0..40)
        .map(|i| {
            let (_, c, _) = th.table().entry(i * 37).unwrap();
            c.iter().map(|&x| x as f64).collect()
        })
        .collect();
    // Near the answer (cheap starts late in the list, so that early bounds are loose), and
    // repeated starts (exact ties).
    for _ in 0..6 {
        starts.push(
            q.iter()
                .map(|x| x + rng.random_range(-0.05..0.05))
                .collect(),
        );
    }
    starts.push(starts[3].clone());
    starts.push(q.clone());
    starts.push(q.clone());
    let exact: Vec<f64> = starts
        .iter()
        .map(|s| r.start_cost(h, &object, &t, s).unwrap())
        .collect();
    let mut order: Vec<usize> = (0..starts.len()).collect();
    order.sort_by(|&a, &b| exact[a].total_cmp(&exact[b]).then(a.cmp(&b)));
    for keep in [0, 1, 2, 7, 31, starts.len(), starts.len() + 5] {
        let best = r.best_starts(h, &object, &t, &starts, keep).unwrap();
        let want: Vec<usize> = order.iter().copied().take(keep).collect();
        assert_eq!(best, want, "keep {keep}");
    }
    assert!(r.best_starts(h, &object, &t[..2], &starts, 3).is_err());
}

#[test]
fn the_oriented_index_finds_configurations_whose_normals_match() {
    use hand_kin::reach::CodeKind;
    let th = table(5_000);
    assert_eq!(th.code(), CodeKind::Paper);
    let th = th.with_code(CodeKind::Oriented).unwrap();
    assert_eq!(th.code(), CodeKind::Oriented);
    assert_eq!(th.oriented_table().unwrap().len(), th.len());
    let iso = Isometry3::new(Vector3::new(0.3, -0.1, 0.2), Vector3::new(0.5, 0.1, -0.4));
    let normal_error = |h: &Hand, q: &[f32], t: &[Target]| {
        // Largest pad-normal error after the least-squares rigid fit of the pads onto `t`.
        let q: Vec<f64> = q.iter().map(|&x| x as f64).collect();
        let own = targets_of(h, &q, &Isometry3::identity());
        let a: Vec<_> = own.iter().map(|x| x.position).collect();
        let b: Vec<_> = t.iter().map(|x| x.position).collect();
        let fit = hfts::hand::rigid_fit(&a, &b);
        own.iter()
            .zip(t)
            .map(|(o, t)| (fit.rotation * o.normal).angle(&t.normal))
            .fold(0.0, f64::max)
    };
    for i in [0, 17, th.len() - 1] {
        let (_, q, _) = th.table().entry(i).unwrap();
        let q64: Vec<f64> = q.iter().map(|&x| x as f64).collect();
        let t = targets_of(th.hand(), &q64, &iso);
        let r = th.reachability(&t).unwrap();
        assert!(r.residual < 1e-5, "{}", r.residual);
        assert!(normal_error(th.hand(), &r.config, &t) < 1e-3);
        // The bounded and the moving-fingertip queries agree with the plain one.
        let w = th.reachability_within(&t, 0.1).unwrap().unwrap();
        assert_eq!(w.config, r.config);
        let mut moved = t.clone();
        moved[1].position += Vector3::new(0.004, -0.002, 0.003);
        let mut oracle = th.moving_oracle(&t, 1, 0.3).unwrap();
        let a = oracle.within(&moved).unwrap();
        let b = th.reachability_within(&moved, 0.3).unwrap();
        assert_eq!(a.map(|x| x.config), b.map(|x| x.config));
    }
    // Turn all three contact normals together about the contacts' plane normal: D Eq. 1's
    // residual stays 0 with the stored answer, whose pads are then 40° off; the oriented index
    // answers a configuration that matches them better.
    let paper = table(5_000);
    let (_, q, _) = paper.table().entry(5).unwrap();
    let q64: Vec<f64> = q.iter().map(|&x| x as f64).collect();
    let t = targets_of(paper.hand(), &q64, &iso);
    let (p0, p1, p2) = (t[0].position, t[1].position, t[2].position);
    let axis = nalgebra::Unit::new_normalize((p1 - p0).cross(&(p2 - p0)));
    let turn = nalgebra::Rotation3::from_axis_angle(&axis, 40f64.to_radians());
    let turned: Vec<Target> = t
        .iter()
        .map(|x| Target {
            position: x.position,
            normal: turn * x.normal,
        })
        .collect();
    let rp = paper.reachability(&turned).unwrap();
    let ro = th.reachability(&turned).unwrap();
    assert!(rp.residual < 1e-5, "{}", rp.residual);
    let (ep, eo) = (
        normal_error(paper.hand(), &rp.config, &turned),
        normal_error(th.hand(), &ro.config, &turned),
    );
    assert!(ep > 35f64.to_radians(), "{}", ep.to_degrees());
    assert!(eo < ep, "{} vs {}", eo.to_degrees(), ep.to_degrees());
    // Back to D Eq. 1.
    let back = th.with_code(CodeKind::Paper).unwrap();
    assert_eq!(back.code(), CodeKind::Paper);
    assert!(back.oriented_table().is_none());
    assert_eq!(back.reachability(&turned).unwrap().config, rp.config);
}

/// The table hand with the planner's residual bound turned off: every proposal gets its full
/// lookup (`bounded_lookups_pay` is false by default, and `estimates_quality` true would keep
/// the planner from bounding Qµ before the lookup too).
struct FullLookups<'a>(&'a TableHand);

impl HandModel for FullLookups<'_> {
    type Config = Vec<f32>;
    type Object = ObjectModel;

    fn prepare_object(
        &self,
        cloud: &PointCloud,
        mesh: Option<&grasp_mesh::Mesh>,
    ) -> Result<ObjectModel, hfts::HftsError> {
        self.0.prepare_object(cloud, mesh)
    }

    fn fingertips(&self) -> usize {
        self.0.fingertips()
    }

    fn reachability(
        &self,
        targets: &[Target],
    ) -> Result<hfts::hand::Reach<Vec<f32>>, hfts::HftsError> {
        self.0.reachability(targets)
    }

    fn estimates_quality(&self) -> bool {
        true
    }

    fn realise(
        &self,
        targets: &[Target],
        start: &hfts::hand::Reach<Vec<f32>>,
        object: &ObjectModel,
    ) -> Result<hfts::hand::Realisation<Vec<f32>>, hfts::HftsError> {
        self.0.realise(targets, start, object)
    }
}

#[test]
fn the_residual_bound_leaves_the_search_path_unchanged() {
    use hand_kin::reach::CodeKind;
    let (cloud, space, graph) = ellipsoid_hfts();
    let mut unreached = 0;
    for code in [CodeKind::Paper, CodeKind::Oriented] {
        let th = table(50_000).with_code(code).unwrap();
        let object = th.prepare_object(&cloud, None).unwrap();
        let full = FullLookups(&th);
        for params in [
            PlannerParams {
                alpha: code.default_alpha(),
                max_residual: code.default_max_residual(),
                ..Default::default()
            },
            PlannerParams {
                alpha: code.default_alpha(),
                max_residual: code.default_max_residual(),
                ..Default::default()
            }
            .extended(),
        ] {
            let mut a = Planner::new(&space, &graph, &th, &object, params).unwrap();
            let mut b = Planner::new(&space, &graph, &full, &object, params).unwrap();
            for k in 0..4 {
                let oa = a
                    .plan(&mut rand_chacha::ChaCha8Rng::seed_from_u64(k))
                    .unwrap();
                let ob = b
                    .plan(&mut rand_chacha::ChaCha8Rng::seed_from_u64(k))
                    .unwrap();
                assert_eq!(oa.units, ob.units, "{code:?} seed {k}");
                assert_eq!(oa.iterations, ob.iterations);
                assert_eq!(oa.rounds, ob.rounds);
                assert_eq!(oa.accepted, ob.accepted);
                assert_eq!(oa.residual.to_bits(), ob.residual.to_bits());
                assert_eq!(oa.theta.to_bits(), ob.theta.to_bits());
                assert_eq!(oa.q.to_bits(), ob.q.to_bits());
            }
            assert_eq!(b.unreached, 0);
            unreached += a.unreached;
        }
    }
    eprintln!("proposals dismissed by the residual bound: {unreached}");
    // The bound did dismiss proposals (the comparison is not vacuous).
    assert!(unreached > 0);
}

/// `prepare_mesh` extracts its units at the plan's candidate spacing: paper E's density
/// (`MeshPlan::PAPER_E_SUBSAMPLE`) gives several times the units of paper C's r/2 on the same
/// cloud, and a spacing outside (0, 2] radii is a typed error.
#[test]
fn mesh_plans_extract_units_at_their_spacing() {
    use hand_kin::reach::{MeshPlan, prepare_mesh};
    let th = table(2_000);
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/objects/paper-d/rivella.obj");
    let (mesh, _) = grasp_mesh::Mesh::load(&path).unwrap();
    let radius = th.hand().desc().radius;
    let units = |subsample: f64| {
        prepare_mesh(
            &th,
            radius,
            &mesh,
            &MeshPlan {
                points: 8_000,
                subsample,
                ..Default::default()
            },
        )
        .map(|input| input.space.len())
    };
    assert_eq!(MeshPlan::default().subsample, 0.5);
    let sparse = units(0.5).unwrap();
    let dense = units(MeshPlan::PAPER_E_SUBSAMPLE).unwrap();
    assert!(
        sparse > 20 && dense > 5 * sparse,
        "{sparse} units at r/2, {dense} at 0.15 r"
    );
    for bad in [0.0, -0.1, f64::NAN, 2.5] {
        assert!(units(bad).is_err(), "subsample {bad}");
    }
}

/// The realisation memo: a hand asked the same realisation again — on two objects, with the
/// same targets and start — answers each as a hand asked it once (a clone starts with an empty
/// memo), and keeps the objects apart; a setter's new settings are not answered from the old.
#[test]
fn repeated_realisations_are_answered_as_computed() {
    let th = table(3_000).with_alternatives(3);
    let iso = Isometry3::new(Vector3::new(0.1, 0.0, 0.2), Vector3::new(0.3, -0.2, 0.1));
    let (_, q, _) = th.table().entry(11).unwrap();
    let q: Vec<f64> = q.iter().map(|&x| x as f64 + 0.05).collect();
    let t = targets_of(th.hand(), &q, &iso);
    let r = th.reachability(&t).unwrap();
    let centre = t.iter().map(|x| x.position).sum::<Vector3<f64>>() / t.len() as f64;
    let near = discs(&t);
    let ball = ObjectModel::from_mesh(&sphere(centre, 0.02), 20_000, 0).unwrap();
    assert_ne!(near.id(), ball.id());
    for object in [&near, &ball, &near, &ball] {
        let again = th.realise(&t, &r, object).unwrap();
        assert_eq!(again, th.clone().realise(&t, &r, object).unwrap());
    }
    // The objects' realisations differ: neither was answered from the other's.
    assert_ne!(
        th.realise(&t, &r, &near).unwrap(),
        th.realise(&t, &r, &ball).unwrap()
    );
    // Fewer alternatives after many were remembered: the answer of the new settings.
    let one = th.clone().with_alternatives(1);
    let th = th.with_alternatives(1);
    assert_eq!(
        th.realise(&t, &r, &ball).unwrap(),
        one.realise(&t, &r, &ball).unwrap()
    );
}
