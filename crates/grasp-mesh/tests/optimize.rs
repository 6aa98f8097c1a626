//! The hierarchy and the multilevel optimisation on procedural meshes.

use grasp_mesh::optimize::{
    LevelObjective, best_of_random, fingertip_closing, heuristic_inits, hill_climb, random_faces,
    ray_cast, reachability, theta,
};
use grasp_mesh::shapes::ellipsoid;
use grasp_mesh::{
    Hierarchy, HierarchyParams, MeshError, Neighbourhood, PlanParams, Vector3, multilevel,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn egg() -> grasp_mesh::Mesh {
    ellipsoid([0.6, 0.4, 1.0], 60, 80).unwrap()
}

#[test]
fn level_sizes_follow_the_geometric_schedule() {
    let m = egg();
    let h = Hierarchy::build(
        &m,
        &HierarchyParams {
            top_faces: 100,
            coarsenings: 4,
        },
    )
    .unwrap();
    let counts = h.face_counts();
    assert_eq!(counts.len(), 5);
    let gamma = (100.0 / counts[0] as f64).powf(0.25);
    for (l, &c) in counts.iter().enumerate().skip(1) {
        let want = counts[0] as f64 * gamma.powi(l as i32);
        assert!(
            (c as f64 - want).abs() <= 0.2 * want + 4.0,
            "level {l}: {c} faces, want ≈ {want}"
        );
    }
    // Matching a face of a level to itself.
    for f in [0u32, 17, 99] {
        let l = 0;
        let p = h.level(l).midpoints()[f as usize];
        let n = h.level(l).normals()[f as usize];
        assert_eq!(h.nearest_face(l, &p, &n), f);
    }
}

#[test]
fn multilevel_finds_reachable_force_closed_grasps() {
    let m = egg();
    let h = Hierarchy::build(&m, &HierarchyParams::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for nb in [Neighbourhood::Fixed(1), Neighbourhood::Adaptive] {
        let params = PlanParams {
            neighbourhood: nb,
            ..Default::default()
        };
        let mut stable = 0;
        for _ in 0..6 {
            let init = random_faces(h.level(h.len() - 1), 3, &mut rng);
            let r = multilevel(&h, &init, &params).unwrap();
            // Hill climbing can stop on a plateau of unstable grasps (θ = 0 everywhere around):
            // the paper's "not always possible". Most runs must succeed.
            if r.q > 0.0 && r.reach <= params.reach + 0.01 {
                stable += 1;
            }
            assert_eq!(r.levels, vec![4, 3, 2, 1, 0]);
            assert_eq!(r.steps_per_level.len(), 5);
            assert!(r.evaluations > 100);
            // Contacts are face midpoints of F0, given in the input frame.
            for (c, &f) in r.contacts.iter().zip(&r.faces) {
                let back = m.transform().to_normalised(&Vector3::from(*c));
                assert!((back - m.midpoints()[f as usize]).norm() < 1e-12);
            }
            let pts: Vec<Vector3> = r.faces.iter().map(|&f| m.midpoints()[f as usize]).collect();
            assert!((reachability(&pts) - r.reach).abs() < 1e-12);
            assert!((theta(r.q, r.reach, params.reach, params.alpha) - r.theta).abs() < 1e-12);
        }
        assert!(
            stable >= 4,
            "{nb:?}: only {stable} of 6 runs stable and reachable"
        );
    }
}

#[test]
fn four_contacts_and_other_parameters_work() {
    let h = Hierarchy::build(
        &egg(),
        &HierarchyParams {
            top_faces: 80,
            coarsenings: 2,
        },
    )
    .unwrap();
    let params = PlanParams {
        contacts: 4,
        reach: 0.33,
        ..Default::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let init = random_faces(h.level(h.len() - 1), 4, &mut rng);
    let r = multilevel(&h, &init, &params).unwrap();
    assert_eq!(r.faces.len(), 4);
    assert!(r.theta.is_finite());
}

#[test]
fn bad_parameters_are_typed_errors() {
    let h = Hierarchy::build(
        &egg(),
        &HierarchyParams {
            top_faces: 50,
            coarsenings: 1,
        },
    )
    .unwrap();
    let bad = [
        PlanParams {
            contacts: 1,
            ..Default::default()
        },
        PlanParams {
            reach: -1.0,
            ..Default::default()
        },
        PlanParams {
            reach: f64::NAN,
            ..Default::default()
        },
        PlanParams {
            mu: -0.5,
            ..Default::default()
        },
        PlanParams {
            neighbourhood: Neighbourhood::Fixed(0),
            ..Default::default()
        },
    ];
    for p in bad {
        assert!(multilevel(&h, &[0, 1, 2], &p).is_err(), "{p:?}");
    }
    assert!(matches!(
        multilevel(&h, &[0, 1, 999_999], &PlanParams::default()),
        Err(MeshError::InvalidParameter { .. })
    ));
    assert!(
        Hierarchy::build(
            &egg(),
            &HierarchyParams {
                top_faces: 2,
                coarsenings: 1
            }
        )
        .is_err()
    );
}

#[test]
fn heuristic_initialisation_and_baselines() {
    let m = egg();
    let h = Hierarchy::build(&m, &HierarchyParams::default()).unwrap();
    let params = PlanParams {
        reach: 0.33,
        ..Default::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let inits = heuristic_inits(h.level(h.len() - 1), &params, 6, &mut rng).unwrap();
    assert_eq!(inits.len(), 20, "C(6,3) cluster triples");
    // More contacts than clusters is an error, not an index out of bounds; five contacts over
    // six clusters stay bounded (seeded sampling past the product cap).
    let five = PlanParams {
        contacts: 5,
        ..params
    };
    assert!(heuristic_inits(h.level(h.len() - 1), &five, 4, &mut rng).is_err());
    let t = std::time::Instant::now();
    let inits5 = heuristic_inits(h.level(h.len() - 1), &five, 6, &mut rng).unwrap();
    assert_eq!(inits5.len(), 6, "C(6,5)");
    assert!(inits5.iter().all(|g| g.len() == 5));
    eprintln!("five contacts: {:.2} s", t.elapsed().as_secs_f64());
    let closing = fingertip_closing(h.level(h.len() - 1), h.level(0), &inits[0], &params).unwrap();
    assert_eq!(closing.faces.len(), 3, "every fingertip touches the egg");
    let (best, draws) = best_of_random(h.level(0), &params, 2000, &mut rng).unwrap();
    assert!(best.reach <= params.reach && draws >= 2000);
    // A ray from outside along −x hits the egg at x ≈ 0.6 (normalised: 0.6).
    let (f, t) = ray_cast(
        &m,
        &Vector3::new(3.0, 0.0, 0.0),
        &Vector3::new(-1.0, 0.0, 0.0),
    )
    .unwrap();
    assert!((t - (3.0 - 0.6)).abs() < 0.01, "t = {t}");
    assert!(m.normals()[f as usize].x > 0.9);
    assert!(
        ray_cast(
            &m,
            &Vector3::new(3.0, 0.0, 0.0),
            &Vector3::new(1.0, 0.0, 0.0)
        )
        .is_none()
    );
}

#[test]
fn rings_grow_and_sampling_is_area_uniform() {
    let m = egg();
    let f = 1234;
    let r1 = m.ring(f, 1);
    let r2 = m.ring(f, 2);
    assert_eq!(r1[0], f, "a ring starts with its face");
    assert!(r1.len() >= 7 && r2.len() > r1.len());
    assert!(r1.iter().all(|g| r2.contains(g)));
    // Every face of the 1-ring shares a vertex with f.
    for &g in &r1 {
        assert!(
            m.faces()[g as usize]
                .iter()
                .any(|v| m.faces()[f as usize].contains(v))
        );
    }
    // Area-uniform: the share of samples above z = 0 matches the share of area above z = 0.
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let s = m.sample_surface(&mut rng, 40_000);
    let frac = s.iter().filter(|(p, _)| p.z > 0.3).count() as f64 / s.len() as f64;
    let area: f64 = m
        .midpoints()
        .iter()
        .zip(m.areas())
        .filter(|(c, _)| c.z > 0.3)
        .map(|(_, a)| a)
        .sum::<f64>()
        / m.area();
    assert!((frac - area).abs() < 0.01, "{frac} vs {area}");
    for (p, n) in s.iter().take(100) {
        assert!((n.norm() - 1.0).abs() < 1e-9 && p.norm() <= 1.0 + 1e-9);
    }
}

/// Alg. 3 as the paper states it, without any bound: every distinct grasp of the product is
/// evaluated exactly and the first strictly best one is taken (the odometer order of
/// `hill_climb`, first contact fastest).
fn plain_hill_climb(
    mesh: &grasp_mesh::Mesh,
    params: PlanParams,
    start: &[u32],
) -> (Vec<u32>, usize) {
    let mut obj = LevelObjective::new(mesh, params).unwrap();
    let mut cur = start.to_vec();
    let mut cur_v = obj.value(&cur).unwrap();
    let mut steps = 0;
    loop {
        let eta = match params.neighbourhood {
            Neighbourhood::Fixed(e) => e,
            Neighbourhood::Adaptive => {
                if cur_v.q > 0.0 {
                    1
                } else {
                    2
                }
            }
        };
        let rings: Vec<Vec<u32>> = cur.iter().map(|&f| mesh.ring(f, eta)).collect();
        let (mut best, mut best_v) = (cur.clone(), cur_v);
        let mut idx = vec![0usize; cur.len()];
        'product: loop {
            let cand: Vec<u32> = (0..cur.len()).map(|i| rings[i][idx[i]]).collect();
            if (0..cand.len()).all(|i| (0..i).all(|j| cand[i] != cand[j])) {
                let v = obj.value(&cand).unwrap();
                if v.theta > best_v.theta {
                    best_v = v;
                    best = cand;
                }
            }
            let mut k = 0;
            loop {
                idx[k] += 1;
                if idx[k] < rings[k].len() {
                    break;
                }
                idx[k] = 0;
                k += 1;
                if k == cur.len() {
                    break 'product;
                }
            }
        }
        if best == cur || steps >= params.max_steps {
            return (cur, steps);
        }
        cur = best;
        cur_v = best_v;
        steps += 1;
    }
}

/// The bounds (support in killer, weakest-facet and axis directions; the separation walk; the
/// early-stopped hull) only dismiss grasps that provably cannot beat the best so far, so hill
/// climbing with them takes exactly the steps of the plain algorithm — on a concave object,
/// with and without the reachability penalty, for 3 and 4 contacts.
#[test]
fn bounded_hill_climbing_equals_the_plain_algorithm() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/objects/quadruped.obj");
    let (m, _) = grasp_mesh::Mesh::load(&path).unwrap();
    let h = Hierarchy::build(&m, &HierarchyParams::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(29);
    let mut pruned = 0;
    let cases = [
        (h.len() - 1, 3, 0.5, Neighbourhood::Adaptive),
        (h.len() - 1, 3, 0.2, Neighbourhood::Fixed(1)),
        (2, 3, 0.5, Neighbourhood::Fixed(1)),
        (h.len() - 1, 4, 0.5, Neighbourhood::Fixed(1)),
    ];
    for (level, contacts, reach, neighbourhood) in cases {
        let mesh = h.level(level);
        let params = PlanParams {
            contacts,
            reach,
            neighbourhood,
            ..Default::default()
        };
        for _ in 0..3 {
            let start = random_faces(mesh, contacts, &mut rng);
            let mut obj = LevelObjective::new(mesh, params).unwrap();
            let fast = hill_climb(&mut obj, &start).unwrap();
            let plain = plain_hill_climb(mesh, params, &start);
            assert_eq!(fast, plain, "level {level}, m = {contacts}, r = {reach}");
            pruned += obj.pruned;
        }
    }
    // The bounds did the work (otherwise the test would not test them).
    assert!(
        pruned > 1000,
        "only {pruned} grasps dismissed by support bounds"
    );
}

/// A cone whose apex is shared by `n` faces, with a fan base: every face touches the apex or
/// the base centre, so each 1-ring holds about half the mesh.
fn cone(n: usize) -> grasp_mesh::Mesh {
    let mut v = vec![[0.0, 0.0, 1.0], [0.0, 0.0, 0.0]];
    for i in 0..n {
        let a = i as f64 * std::f64::consts::TAU / n as f64;
        v.push([0.5 * a.cos(), 0.5 * a.sin(), 0.0]);
    }
    let mut f = Vec::new();
    for i in 0..n as u32 {
        let (a, b) = (2 + i, 2 + (i + 1) % n as u32);
        f.push([0, a, b]);
        f.push([1, b, a]);
    }
    grasp_mesh::Mesh::from_triangles("cone", &v, &f).unwrap().0
}

/// High-valence vertices cap the neighbourhood instead of enumerating ring products of
/// hundreds of faces per contact (a 600-face cone used to take minutes with η = 2).
#[test]
fn high_valence_vertices_keep_hill_climbing_bounded() {
    let mesh = cone(300);
    assert_eq!(mesh.face_count(), 600);
    let ring = mesh.ring(0, 1).len();
    assert!(ring > 250, "the apex ring holds {ring} faces");
    // One step (`max_steps: 0` evaluates the start's neighbourhood once): the rings' product
    // is about 300³ without the cap.
    let params = PlanParams {
        neighbourhood: Neighbourhood::Fixed(1),
        max_steps: 0,
        ..Default::default()
    };
    let mut obj = LevelObjective::new(&mesh, params).unwrap();
    let (faces, steps) = hill_climb(&mut obj, &[0, 200, 401]).unwrap();
    assert_eq!((faces, steps), (vec![0, 200, 401], 0));
    let evaluated = obj.evaluations + obj.bounded + obj.pruned;
    assert!(
        evaluated <= grasp_mesh::optimize::MAX_NEIGHBOURHOOD,
        "{evaluated} candidates in one step"
    );
    assert!(evaluated > 1000, "{evaluated} candidates in one step");
}

/// The objective and the hill climbing refuse faces that are not one face of the mesh per
/// contact.
#[test]
fn objectives_refuse_bad_faces() {
    let mesh = egg();
    let n = mesh.face_count() as u32;
    assert!(
        LevelObjective::new(
            &mesh,
            PlanParams {
                contacts: 9,
                ..Default::default()
            }
        )
        .is_err()
    );
    let mut obj = LevelObjective::new(&mesh, PlanParams::default()).unwrap();
    for faces in [
        vec![0, 1],
        vec![0, 1, 2, 3],
        vec![0, 1, n],
        vec![u32::MAX, 0, 1],
    ] {
        assert!(obj.value(&faces).is_err(), "{faces:?}");
        assert!(obj.value_above(&faces, 0.0).is_err(), "{faces:?}");
        assert!(hill_climb(&mut obj, &faces).is_err(), "{faces:?}");
    }
    assert!(obj.value(&[0, 1, 2]).is_ok());
    assert!(mesh.ring(n, 2).is_empty());
    assert!(mesh.ring1(n).is_empty());
    let coarse = egg();
    assert!(fingertip_closing(&coarse, &mesh, &[0, 1, n + 5], &PlanParams::default()).is_err());
}
