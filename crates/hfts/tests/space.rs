//! Fingertip units, the hierarchy, the product graph, the planner and the gaiting search.

use grasp_mesh::Mesh;
use grasp_mesh::shapes::ellipsoid;
use hfts::gaiting::{GaitParams, GaitScope, gait, prune, rest_lengths};
use hfts::hand::{HandModel, Target, TriangleHand, TriangleHandParams, code_into, rigid_fit};
use hfts::planner::{Extension, Planner, PlannerParams, accept_floor, accept_probability};
use hfts::product::{Hfts, distinct};
use hfts::*;
use rand::SeedableRng;
use std::collections::HashSet;

fn rng(s: u64) -> rand_chacha::ChaCha8Rng {
    rand_chacha::ChaCha8Rng::seed_from_u64(s)
}

/// A cube of side `s` centred at the origin.
fn cube(s: f64) -> Mesh {
    let h = s / 2.0;
    let v: Vec<[f64; 3]> = (0..8)
        .map(|i| {
            [
                if i & 1 == 0 { -h } else { h },
                if i & 2 == 0 { -h } else { h },
                if i & 4 == 0 { -h } else { h },
            ]
        })
        .collect();
    let f = [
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
    Mesh::from_triangles("cube", &v, &f).unwrap().0
}

fn cloud(mesh: &Mesh, n: usize) -> PointCloud {
    PointCloud::sample_mesh(mesh, n, &mut rng(5)).unwrap()
}

fn params(radius: f64, criterion: Criterion) -> UnitParams {
    UnitParams {
        radius,
        criterion,
        ..Default::default()
    }
}

#[test]
fn units_avoid_edges_on_a_cube_for_both_criteria() {
    let c = cloud(&cube(0.1), 40_000);
    for crit in [
        Criterion::Curvature { kappa: 0.02 },
        Criterion::Variance { lambda: 0.1 },
    ] {
        let s = FingertipSpace::extract(&c, &params(0.01, crit)).unwrap();
        assert!(
            s.len() > 50 && !s.rejected().is_empty(),
            "{crit:?}: {}",
            s.len()
        );
        for (p, n) in s.points().iter().zip(s.normals()) {
            // Units sit on faces, at least most of a radius away from every edge, with the
            // face's normal.
            let k = (0..3)
                .max_by(|&a, &b| p[a].abs().total_cmp(&p[b].abs()))
                .unwrap();
            for j in 0..3 {
                if j != k {
                    assert!(
                        p[j].abs() < 0.05 - 0.004,
                        "{crit:?}: unit at {p} is near an edge"
                    );
                }
            }
            assert!(n[k].abs() > 0.999);
        }
        // Penalties: in [0.5, 1), larger away from rejected points.
        assert!(s.penalties().iter().all(|w| (0.5..=1.0).contains(w)));
        let centre = (0..s.len())
            .max_by(|&a, &b| {
                let ea = s.points()[a]
                    .abs()
                    .iter()
                    .copied()
                    .fold(f64::INFINITY, f64::min);
                let eb = s.points()[b]
                    .abs()
                    .iter()
                    .copied()
                    .fold(f64::INFINITY, f64::min);
                eb.total_cmp(&ea)
            })
            .unwrap();
        let w_min = s.penalties().iter().copied().fold(1.0, f64::min);
        assert!(s.penalties()[centre] > w_min);
    }
}

#[test]
fn smooth_objects_give_many_units_and_rough_ones_an_error() {
    let sphere = cloud(&ellipsoid([0.06; 3], 40, 60).unwrap(), 20_000);
    let s = FingertipSpace::extract(&sphere, &params(0.01, Criterion::Curvature { kappa: 0.02 }))
        .unwrap();
    assert!(s.len() as f64 > 0.9 * s.candidates() as f64);
    // A fingertip larger than the object's curvature allows: no unit, a typed error.
    let e = FingertipSpace::extract(&sphere, &params(0.05, Criterion::Variance { lambda: 0.05 }))
        .unwrap_err();
    assert!(matches!(e, HftsError::NoFingertipUnits { .. }), "{e}");
    // Random scatter has no surface.
    let mut r = rng(9);
    use rand::Rng;
    let pts: Vec<Vector3> = (0..20_000)
        .map(|_| Vector3::new(r.random(), r.random(), r.random()) * 0.1)
        .collect();
    let ns: Vec<Vector3> = (0..20_000)
        .map(|_| {
            Vector3::new(
                r.random::<f64>() - 0.5,
                r.random::<f64>() - 0.5,
                r.random::<f64>() - 0.5,
            )
        })
        .collect();
    let rough = PointCloud::new("rough", pts, Some(ns)).unwrap();
    assert!(matches!(
        FingertipSpace::extract(&rough, &params(0.01, Criterion::Curvature { kappa: 0.02 })),
        Err(HftsError::NoFingertipUnits { .. })
    ));
    // Bad parameters and a cloud without normals.
    for bad in [0.0, -1.0, f64::NAN] {
        assert!(
            FingertipSpace::extract(&sphere, &params(bad, Criterion::Curvature { kappa: 0.02 }))
                .is_err()
        );
        assert!(
            FingertipSpace::extract(&sphere, &params(0.01, Criterion::Curvature { kappa: bad }))
                .is_err()
        );
    }
    let bare = PointCloud::new("bare", sphere.points().to_vec(), None).unwrap();
    assert!(FingertipSpace::extract(&bare, &UnitParams::default()).is_err());
}

fn space() -> FingertipSpace {
    let m = ellipsoid([0.05, 0.035, 0.09], 50, 70).unwrap();
    FingertipSpace::extract(
        &cloud(&m, 30_000),
        &params(0.01, Criterion::Curvature { kappa: 0.02 }),
    )
    .unwrap()
}

fn check_hierarchy(s: &FingertipSpace, g: &FingertipHierarchy, tp: Option<usize>) {
    let n = s.len();
    assert_eq!(g.level(g.levels() - 1).len(), 1, "one root");
    assert_eq!(g.node(g.root()).units.len(), n);
    assert!(g.level(g.levels() - 2).len() <= 20);
    assert_eq!(g.level(0).len(), n, "level 0 is the units");
    for l in 0..g.levels() {
        // Every level partitions Φ.
        let mut seen = vec![0; n];
        for &id in g.level(l) {
            let node = g.node(id);
            assert_eq!(node.level, l);
            for &u in &node.units {
                seen[u as usize] += 1;
            }
            if l > 0 {
                let mut ch: Vec<u32> = node
                    .children
                    .iter()
                    .flat_map(|&c| g.node(c).units.clone())
                    .collect();
                ch.sort_unstable();
                let mut own = node.units.clone();
                own.sort_unstable();
                assert_eq!(ch, own, "children partition their parent");
                if let Some(tp) = tp
                    && l < g.levels() - 1
                    && node.units.len() <= tp
                {
                    assert!(node.children.iter().all(|&c| g.node(c).units.len() == 1));
                }
            }
            for &nb in g.neighbours(id) {
                assert_eq!(g.node(nb).level, l);
                assert!(g.neighbours(nb).contains(&id), "symmetric");
            }
            // Siblings are neighbours.
            if let Some(p) = node.parent {
                for &sib in &g.node(p).children {
                    if sib != id {
                        assert!(g.neighbours(id).contains(&sib));
                    }
                }
            }
            assert!((node.normal.norm() - 1.0).abs() < 1e-9);
            assert!((0.5..=1.0).contains(&node.penalty));
        }
        assert!(
            seen.iter().all(|&k| k == 1),
            "level {l} covers every unit once"
        );
    }
}

#[test]
fn top_down_hierarchy_meets_e_section_3_1() {
    let s = space();
    for tp in [10, 40] {
        let g = FingertipHierarchy::build(
            &s,
            &HierarchyParams {
                builder: Builder::TopDown { tp },
                ..Default::default()
            },
        )
        .unwrap();
        check_hierarchy(&s, &g, Some(tp));
        for p in g.properties(&s) {
            assert!(
                p.connected == 1.0,
                "tp {tp}: level {} has disconnected cells",
                p.level
            );
            if p.cells > 1 {
                assert!(p.similarity_ratio < 0.9, "{p:?}");
            }
        }
        // Determinism.
        let h = FingertipHierarchy::build(
            &s,
            &HierarchyParams {
                builder: Builder::TopDown { tp },
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(g.nodes_per_level(), h.nodes_per_level());
    }
    let g10 = FingertipHierarchy::build(&s, &HierarchyParams::default()).unwrap();
    let g40 = FingertipHierarchy::build(
        &s,
        &HierarchyParams {
            builder: Builder::TopDown { tp: 40 },
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        g10.levels() > g40.levels(),
        "a smaller Tp gives a deeper hierarchy"
    );
}

#[test]
fn agglomerative_hierarchy_has_the_requested_levels() {
    let s = space();
    let g = FingertipHierarchy::build(
        &s,
        &HierarchyParams {
            builder: Builder::Agglomerative { levels: 4 },
            ..Default::default()
        },
    )
    .unwrap();
    check_hierarchy(&s, &g, None);
    let per = g.nodes_per_level();
    assert_eq!(per.len(), 4);
    assert_eq!(per[2], 20);
    // Geometric ratio between the unit level and the 20 cells.
    let z1 = (20.0 * s.len() as f64).sqrt();
    assert!((per[1] as f64 - z1).abs() <= 1.0, "{per:?}");
    assert!(
        FingertipHierarchy::build(
            &s,
            &HierarchyParams {
                builder: Builder::Agglomerative { levels: 2 },
                ..Default::default()
            }
        )
        .is_err()
    );
}

#[test]
fn product_graph_neighbours_and_children() {
    let s = space();
    let g = FingertipHierarchy::build(&s, &HierarchyParams::default()).unwrap();
    let h = Hfts::new(&g, 3);
    let mut r = rng(1);
    let l = g.levels() - 3;
    let t = h.random_tuple(l, &mut r).unwrap();
    assert!(distinct(&t));
    for _ in 0..200 {
        let nb = h.random_neighbour(&t, &mut r).unwrap();
        assert!(distinct(&nb) && nb != t);
        for k in 0..3 {
            assert!(nb[k] == t[k] || g.neighbours(t[k]).contains(&nb[k]));
        }
    }
    // The lazy enumeration has exactly the distinct, non-identical tuples of the product.
    let all: Vec<Vec<u32>> = h.neighbours(&t).collect();
    let set: HashSet<Vec<u32>> = all.iter().cloned().collect();
    assert_eq!(set.len(), all.len());
    assert!(all.len() as f64 <= h.neighbour_bound(&t));
    let ch: Vec<Vec<u32>> = h.children(&t).collect();
    assert_eq!(ch.len() as f64, h.child_count(&t));
    for c in &ch {
        for k in 0..3 {
            assert_eq!(g.node(c[k]).parent, Some(t[k]));
        }
    }
    let c = h.random_child(&t, &mut r).unwrap();
    assert!(ch.contains(&c));
}

#[test]
fn hand_free_model_codes_and_fits() {
    let mut r = rng(2);
    let hand = TriangleHand::sample(
        &TriangleHandParams {
            samples: 5000,
            ..Default::default()
        },
        &mut r,
    )
    .unwrap();
    // The code is invariant under rigid motions.
    let p = [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(0.05, 0.0, 0.01),
        Vector3::new(0.02, 0.06, 0.0),
    ];
    let n = [Vector3::z(), Vector3::x(), Vector3::y()];
    let iso = nalgebra::Isometry3::new(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.3, -0.5, 0.2));
    let (mut a, mut b) = ([0.0; 6], [0.0; 6]);
    code_into(&p, &n, &mut a).unwrap();
    let pm: Vec<Vector3> = p
        .iter()
        .map(|x| (iso * nalgebra::Point3::from(*x)).coords)
        .collect();
    let nm: Vec<Vector3> = n.iter().map(|x| iso.rotation * x).collect();
    code_into(&pm, &nm, &mut b).unwrap();
    for k in 0..6 {
        assert!((a[k] - b[k]).abs() < 1e-12);
    }
    // Short buffers and mismatched normals are errors, not out-of-bounds writes.
    assert!(code_into(&p, &n, &mut [0.0; 5]).is_err());
    assert!(code_into(&p, &n[..2], &mut a).is_err());
    assert!(code_into(&[], &[], &mut []).is_ok());
    assert_eq!(hfts::hand::code_len(0), 0);
    let fit = rigid_fit(&p, &pm);
    for (x, y) in p.iter().zip(&pm) {
        assert!(((fit * nalgebra::Point3::from(*x)).coords - y).norm() < 1e-9);
    }
    // A stored placement is reachable with residual 0 wherever it is moved.
    let t: Vec<Target> = (0..3)
        .map(|k| Target {
            position: pm[k],
            normal: -nm[k],
        })
        .collect();
    let reach = hand.reachability(&t).unwrap();
    assert!(reach.residual >= 0.0);
    let stored = &reach.config;
    let moved: Vec<Target> = (0..3)
        .map(|k| Target {
            position: (iso * nalgebra::Point3::from(stored.points[k])).coords,
            normal: -(iso.rotation * stored.normals[k]),
        })
        .collect();
    let again = hand.reachability(&moved).unwrap();
    assert!(again.residual < 1e-9, "{}", again.residual);
    let real = hand.realise(&moved, &again, &()).unwrap();
    assert!(real.position_errors.iter().all(|e| *e < 1e-9));
    assert!(real.normal_errors.iter().all(|e| *e < 1e-6));
    // Wrong fingertip counts and NaN contacts are errors.
    assert!(hand.reachability(&moved[..2]).is_err());
    let mut nan = moved.clone();
    nan[0].position.x = f64::NAN;
    assert!(hand.reachability(&nan).is_err());
    assert!(
        TriangleHand::sample(
            &TriangleHandParams {
                fingertips: 5,
                ..Default::default()
            },
            &mut r
        )
        .is_err()
    );
}

fn hand() -> TriangleHand {
    TriangleHand::sample(
        &TriangleHandParams {
            samples: 20_000,
            ..Default::default()
        },
        &mut rng(4),
    )
    .unwrap()
}

#[test]
fn planner_finds_stable_reachable_grasps_deterministically() {
    let m = ellipsoid([0.05, 0.035, 0.09], 50, 70).unwrap();
    let c = cloud(&m, 30_000);
    let s =
        FingertipSpace::extract(&c, &params(0.01, Criterion::Curvature { kappa: 0.02 })).unwrap();
    let hand = hand();
    for builder in [
        Builder::TopDown { tp: 10 },
        Builder::Agglomerative { levels: 4 },
    ] {
        let g = FingertipHierarchy::build(
            &s,
            &HierarchyParams {
                builder,
                ..Default::default()
            },
        )
        .unwrap();
        for extension in [Extension::RandomChild, Extension::BestChild] {
            let p = PlannerParams {
                extension,
                ..Default::default()
            };
            let mut pl = Planner::new(&s, &g, &hand, &(), p).unwrap();
            let mut accepted = 0;
            for k in 0..10 {
                let o = pl.plan(&mut rng(100 + k)).unwrap();
                assert_eq!(o.levels.len(), g.levels() - 1);
                assert_eq!(*o.levels.last().unwrap(), 0);
                if o.accepted {
                    accepted += 1;
                    assert!(o.q > 0.0 && o.residual <= p.max_residual);
                }
                assert!((o.theta - (o.q - p.alpha * o.residual)).abs() < 1e-12);
                // Contacts are units of Φ.
                for (u, x) in o.units.iter().zip(&o.contacts) {
                    assert_eq!(s.points()[*u as usize], *x);
                }
                let again = pl.plan(&mut rng(100 + k)).unwrap();
                assert_eq!(again.units, o.units, "same seed, same grasp");
            }
            assert!(accepted >= 8, "{builder:?} {extension:?}: {accepted}/10");
        }
    }
    // Bad parameters.
    let g = FingertipHierarchy::build(&s, &HierarchyParams::default()).unwrap();
    for mu in [0.0, -1.0, f64::NAN] {
        assert!(
            Planner::new(
                &s,
                &g,
                &hand,
                &(),
                PlannerParams {
                    mu,
                    ..Default::default()
                }
            )
            .is_err()
        );
    }
    assert!(
        Planner::new(
            &s,
            &g,
            &hand,
            &(),
            PlannerParams {
                zeta: 0.0,
                ..Default::default()
            }
        )
        .is_err()
    );
    assert_eq!(accept_probability(0.0, 1.0, 1e-6), 1.0);
    assert_eq!(accept_probability(1.0, 0.0, 1e-6), 0.0);
    assert!((accept_probability(0.5, 0.5, 0.1) - 0.5).abs() < 1e-12);
}

/// The toolkit's search (`PlannerParams::extended`: closure gap, best state kept): as
/// deterministic as the paper's, stable plans keep θ = Qµ − αR, unstable ones report Qµ = 0
/// with θ ≤ −αR (the gap is ≤ 0), and on a smooth object at µ = 0.3 with a tight residual bound
/// it plans no fewer stable grasps than Alg. 7 as published on the same seeds (24 against 11 of
/// 24 when written).
#[test]
fn extended_search_is_deterministic_and_no_worse_than_the_papers() {
    let m = ellipsoid([0.05, 0.035, 0.09], 50, 70).unwrap();
    let c = cloud(&m, 30_000);
    let s =
        FingertipSpace::extract(&c, &params(0.01, Criterion::Curvature { kappa: 0.02 })).unwrap();
    let hand = hand();
    let g = FingertipHierarchy::build(
        &s,
        &HierarchyParams {
            builder: Builder::TopDown { tp: 10 },
            ..Default::default()
        },
    )
    .unwrap();
    let paper = PlannerParams {
        mu: 0.3,
        max_rounds: 1,
        ..PlannerParams::paper_e()
    };
    let extended = paper.extended();
    assert!(extended.closure_gap && extended.keep_best && !paper.closure_gap);
    let mut stable = [0, 0];
    for (i, p) in [paper, extended].into_iter().enumerate() {
        let mut pl = Planner::new(&s, &g, &hand, &(), p).unwrap();
        for k in 0..24 {
            let o = pl.plan(&mut rng(300 + k)).unwrap();
            let again = pl.plan(&mut rng(300 + k)).unwrap();
            assert_eq!(again.units, o.units, "same seed, same grasp");
            assert_eq!(again.theta, o.theta);
            if o.q > 0.0 {
                stable[i] += 1;
                assert!((o.theta - (o.q - p.alpha * o.residual)).abs() < 1e-12);
            } else {
                assert_eq!(o.q, 0.0);
                assert!(o.theta <= -p.alpha * o.residual + 1e-12, "{}", o.theta);
            }
        }
    }
    assert!(
        stable[1] >= stable[0],
        "extended {} < paper {}",
        stable[1],
        stable[0]
    );
}

/// The acceptance floor that lets the annealing step skip exact scores: a candidate below it
/// is rejected by Eq. 16 for that draw, one above it accepted.
#[test]
fn acceptance_floor_separates_rejected_from_accepted_candidates() {
    use rand::Rng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for _ in 0..20_000 {
        let cur: f64 = rng.random_range(-1.0..1.0);
        let zeta = 10f64.powf(rng.random_range(-4.0..0.0));
        let r: f64 = rng.random();
        let f = accept_floor(cur, r, zeta);
        if f == f64::NEG_INFINITY {
            assert!(r == 0.0);
            continue;
        }
        let gap = 1e-9 * (1.0 + f.abs());
        assert!(
            accept_probability(cur, f - gap, zeta) < r,
            "{cur} {r} {zeta}"
        );
        assert!(
            accept_probability(cur, f + gap, zeta) >= r,
            "{cur} {r} {zeta}"
        );
    }
    assert_eq!(accept_floor(0.1, 0.0, 0.1), f64::NEG_INFINITY);
    assert_eq!(accept_floor(f64::NAN, 0.5, 0.1), f64::NEG_INFINITY);
    assert_eq!(accept_floor(0.1, 0.5, 0.0), f64::NEG_INFINITY);
    assert!((accept_floor(0.3, 0.5, 0.1) - 0.3).abs() < 1e-15);
}

/// The gaiting tests' start: a planned grasp on an ellipsoid (its hierarchy, the hand, the
/// grasp's unit-level nodes, its rest lengths and the planner's residual).
fn gait_start() -> (FingertipHierarchy, TriangleHand, Vec<u32>, Vec<f64>, f64) {
    let m = ellipsoid([0.05, 0.035, 0.09], 50, 70).unwrap();
    let c = cloud(&m, 30_000);
    let s =
        FingertipSpace::extract(&c, &params(0.01, Criterion::Curvature { kappa: 0.02 })).unwrap();
    let g = FingertipHierarchy::build(&s, &HierarchyParams::default()).unwrap();
    let hand = hand();
    let mut pl = Planner::new(&s, &g, &hand, &(), PlannerParams::default()).unwrap();
    let o = pl.plan(&mut rng(7)).unwrap();
    let cur: Vec<u32> = o.units.iter().map(|&u| g.leaf_of_unit(u)).collect();
    let l = rest_lengths(&o.contacts);
    (g, hand, cur, l, o.residual)
}

#[test]
fn gaiting_moves_one_fingertip_toward_the_target_rest_lengths() {
    let (g, hand, cur, l, residual) = gait_start();
    let target: Vec<f64> = l
        .iter()
        .enumerate()
        .map(|(i, x)| if i == 0 { x * 0.8 } else { *x })
        .collect();
    let p = GaitParams {
        finger: 0,
        target_rest: target,
        epsilon_r: 0.02,
        beta: 0.5,
        use_penalty: true,
        scope: GaitScope::Paper,
    };
    let r = gait(&g, &hand, &cur, &p).unwrap();
    assert!(!prune(&cur, &r.tuple, 0), "only fingertip 0 moves");
    assert!(r.objective <= r.start_objective);
    assert!(r.explored > 0 && r.explored_fraction < 1.0);
    assert!(r.residual <= residual + p.epsilon_r + 1e-12 || r.tuple == cur);
    assert_eq!(g.node(r.tuple[0]).level, 0);
    // The paper's scope stays among same-level edges from the moving unit (its closure in the
    // level-0 graph); the hierarchy's walks a superset of it, so it explores at least as many
    // nodes and ends at least as low.
    let mut closure = std::collections::HashSet::from([cur[0]]);
    let mut stack = vec![cur[0]];
    while let Some(id) = stack.pop() {
        for &z in g.neighbours(id) {
            if closure.insert(z) {
                stack.push(z);
            }
        }
    }
    assert!(closure.contains(&r.tuple[0]));
    assert!(r.explored < closure.len());
    let wide = gait(
        &g,
        &hand,
        &cur,
        &GaitParams {
            scope: GaitScope::Hierarchy,
            ..p.clone()
        },
    )
    .unwrap();
    assert!(!prune(&cur, &wide.tuple, 0));
    assert!(
        wide.explored >= r.explored,
        "{} < {}",
        wide.explored,
        r.explored
    );
    assert!(wide.objective <= r.objective + 1e-12);
    assert_eq!(g.node(wide.tuple[0]).level, 0);
    assert!(prune(&[1, 2, 3], &[1, 5, 3], 0));
    assert!(!prune(&[1, 2, 3], &[9, 2, 3], 0));
    // Bad requests.
    assert!(
        gait(
            &g,
            &hand,
            &cur,
            &GaitParams {
                finger: 3,
                ..p.clone()
            }
        )
        .is_err()
    );
    assert!(gait(&g, &hand, &cur[..2], &p).is_err());
    assert!(
        gait(
            &g,
            &hand,
            &cur,
            &GaitParams {
                target_rest: vec![0.1],
                ..p.clone()
            }
        )
        .is_err()
    );
    assert!(gait(&g, &hand, &[g.root(), cur[1], cur[2]], &p).is_err());
}

/// The best-first scope finds exactly the best unit within the residual bound: the same
/// objective as trying every unit, for each fingertip, with and without penalties, while asking
/// the residual of few of them.
#[test]
fn best_first_gaiting_is_the_exhaustive_minimum() {
    let (g, hand, cur, l, _) = gait_start();
    let leaves = g.level(0);
    let mut asked = (0, 0);
    for (case, (finger, scale, use_penalty)) in [
        (0, 0.8, true),
        (1, 1.15, true),
        (2, 0.9, false),
        (0, 1.2, false),
    ]
    .into_iter()
    .enumerate()
    {
        let mut target = l.clone();
        target[finger] *= scale;
        target[(finger + 1) % 3] *= 1.0 + 0.05 * case as f64;
        let p = GaitParams {
            finger,
            target_rest: target.clone(),
            epsilon_r: 0.02,
            beta: 0.5,
            use_penalty,
            scope: GaitScope::BestFirst,
        };
        let r = gait(&g, &hand, &cur, &p).unwrap();
        assert!(
            !prune(&cur, &r.tuple, finger),
            "only fingertip {finger} moves"
        );
        assert_eq!(g.node(r.tuple[finger]).level, 0);
        // Every unit, by brute force: its residual within R_o + ε_R, its objective.
        let targets = |id: u32| -> Vec<hfts::hand::Target> {
            let mut t: Vec<_> = cur.iter().map(|&x| g.node(x).target()).collect();
            t[finger] = g.node(id).target();
            t
        };
        let r0 = hand.reachability(&targets(cur[finger])).unwrap().residual;
        let fixed_w = (0..3)
            .filter(|&i| i != finger)
            .map(|i| g.node(cur[i]).penalty)
            .fold(f64::INFINITY, f64::min);
        let objective = |id: u32, res: f64| {
            let mut pts: Vec<_> = cur.iter().map(|&x| g.node(x).position).collect();
            pts[finger] = g.node(id).position;
            let rest = rest_lengths(&pts);
            let d = rest
                .iter()
                .zip(&target)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt();
            let theta = d + 0.5 * res;
            if use_penalty {
                theta / fixed_w.min(g.node(id).penalty)
            } else {
                theta
            }
        };
        let mut best = objective(cur[finger], r0);
        for &id in leaves {
            let others = (0..3).filter(|&i| i != finger);
            if id == cur[finger]
                || others
                    .clone()
                    .any(|i| g.node(cur[i]).units == g.node(id).units)
            {
                continue;
            }
            if let Some(x) = hand
                .reachability_within(&targets(id), r0 + p.epsilon_r)
                .unwrap()
            {
                best = best.min(objective(id, x.residual));
            }
        }
        assert!(
            (r.objective - best).abs() <= 1e-12 * (1.0 + best.abs()),
            "case {case}: best-first {} against the exhaustive {best}",
            r.objective
        );
        // At least as good as the other scopes.
        for scope in [GaitScope::Paper, GaitScope::Hierarchy] {
            let other = gait(&g, &hand, &cur, &GaitParams { scope, ..p.clone() }).unwrap();
            assert!(other.objective >= r.objective - 1e-12, "{scope:?}");
        }
        asked.0 += r.explored;
        asked.1 += leaves.len();
    }
    assert!(
        asked.0 * 2 < asked.1,
        "the bound should spare most lookups: {} of {}",
        asked.0,
        asked.1
    );
}

/// The real scans of `../shared` (YCB, the bunny): each one gives a fingertip space and a
/// hierarchy. Skips when the folder is absent.
#[test]
fn real_scans_give_fingertip_spaces() {
    let dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/fixtures/objects");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        eprintln!("skipping: {} not found", dir.display());
        return;
    };
    let mut n = 0;
    let mut files: Vec<_> = entries.flatten().map(|e| e.path()).collect();
    files.sort();
    for p in files {
        if !matches!(
            p.extension().and_then(|e| e.to_str()),
            Some("obj" | "ply" | "stl")
        ) {
            continue;
        }
        let (mesh, _) = Mesh::load(&p).unwrap();
        let c = PointCloud::sample_mesh(&mesh, 20_000, &mut rng(1)).unwrap();
        // Fingertip size relative to the object, so the bunny (unknown units) works too.
        let r = 0.08 * c.diagonal();
        let s = FingertipSpace::extract(&c, &params(r, Criterion::Curvature { kappa: 0.03 }))
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let g = FingertipHierarchy::build(&s, &HierarchyParams::default()).unwrap();
        // A spoon holds only a few fingertips of this size: then the units hang straight
        // under the root.
        assert!(g.levels() >= 2, "{}", p.display());
        assert_eq!(g.level(0).len(), s.len());
        eprintln!("{}: {} units, {} levels", p.display(), s.len(), g.levels());
        n += 1;
    }
    assert!(n > 0);
}

/// The bounded, capped and one-fingertip queries agree with the exact nearest neighbour.
#[test]
fn reach_table_fast_paths_are_exact() {
    use hfts::hand::{ReachTable, code_dims_of};
    use rand::Rng;
    let mut r = rng(12);
    let entries: Vec<([f64; 6], u32, f64)> = (0..5000)
        .map(|i| {
            let c: [f64; 6] = std::array::from_fn(|_| r.random::<f64>());
            (c, i, r.random::<f64>())
        })
        .collect();
    let brute = |q: &[f64; 6]| -> f64 {
        entries
            .iter()
            .map(|(c, _, _)| {
                c.iter()
                    .zip(q)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let exact = ReachTable::new(entries.clone(), 0.0).unwrap();
    let capped = ReachTable::new(entries.clone(), 0.0)
        .unwrap()
        .with_cap(0.15);
    for _ in 0..300 {
        let q: [f64; 6] = std::array::from_fn(|_| r.random::<f64>() * 1.2 - 0.1);
        let d = brute(&q);
        let (_, e) = exact.query(&q).unwrap();
        assert!((e - d).abs() < 1e-12);
        let (_, c) = capped.query(&q).unwrap();
        if d <= 0.15 {
            assert!((c - d).abs() < 1e-12);
        } else {
            assert!(c >= 0.15 && c >= d - 1e-12);
        }
        for bound in [0.05, 0.2] {
            let w = exact.query_within(&q, bound).map(|x| x.1);
            assert_eq!(w.is_some(), d <= bound);
            if let Some(w) = w {
                assert!((w - d).abs() < 1e-12);
            }
        }
        // Move contact 0 only: the subset built at q answers every code that agrees with q
        // outside contact 0's coordinates.
        let free = code_dims_of(3, 0);
        let sub = exact.subset(&q, &free, 0.2);
        let mut q2 = q;
        for &k in &free {
            q2[k] = r.random::<f64>();
        }
        let d2 = brute(&q2);
        let s = exact.query_subset(&sub, &q2).map(|x| x.1);
        assert_eq!(s.is_some(), d2 <= 0.2, "{d2}");
        if let Some(s) = s {
            assert!((s - d2).abs() < 1e-12);
        }
        // A negative or NaN bound holds nothing (no panic on its inverted range).
        for bad in [-0.2, f64::NAN] {
            let sub = exact.subset(&q, &free, bad);
            assert!(exact.query_subset(&sub, &q).is_none());
            assert!(!exact.subset_reaches(&sub, &q));
        }
    }
    // E's prioritised lookup over a whole table: the most adaptable entry within `tie` of the
    // nearest, as a brute-force scan finds it; and a leaf budget only ever over-estimates.
    let tie = 0.03;
    let tied = ReachTable::new(entries.clone(), tie).unwrap();
    let budget = ReachTable::new(entries.clone(), 0.0)
        .unwrap()
        .with_leaf_budget(3);
    for _ in 0..300 {
        let q: [f64; 6] = std::array::from_fn(|_| r.random::<f64>());
        let d = brute(&q);
        let dist = |c: &[f64; 6]| {
            c.iter()
                .zip(&q)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt()
        };
        let want = entries
            .iter()
            .enumerate()
            .filter(|(_, (c, _, _))| dist(c) <= d + tie)
            .max_by(|a, b| a.1.2.total_cmp(&b.1.2).then(b.0.cmp(&a.0)))
            .unwrap()
            .0;
        let (i, ri) = tied.query(&q).unwrap();
        assert_eq!(i, want);
        assert!((ri - dist(&entries[i].0)).abs() < 1e-12);
        let (j, rj) = budget.query(&q).unwrap();
        assert!(rj >= d - 1e-12 && (rj - dist(&entries[j].0)).abs() < 1e-12);
    }
    // `query_below`: the query's own answer, or `None` only when the nearest code is farther
    // than the bound — on exact, capped, tie-ruled and leaf-budgeted tables alike.
    let (mut answered, mut dismissed) = (0, 0);
    for t in [&exact, &capped, &tied, &budget] {
        for _ in 0..200 {
            let q: [f64; 6] = std::array::from_fn(|_| r.random::<f64>() * 1.4 - 0.2);
            let d = brute(&q);
            let full = t.query(&q).unwrap();
            for bound in [-1.0, 0.0, 0.02, 0.08, d, 0.15, 0.3, f64::INFINITY] {
                match t.query_below(&q, bound) {
                    Some(a) => {
                        assert_eq!(a, full, "bound {bound}");
                        answered += 1;
                    }
                    None => {
                        assert!(d > bound, "dismissed at {bound}, nearest {d}");
                        dismissed += 1;
                    }
                }
            }
            assert_eq!(t.query_below(&q, f64::NAN), Some(full));
        }
    }
    assert!(
        answered > 1000 && dismissed > 1000,
        "{answered} {dismissed}"
    );
    // `query_subset_below` likewise on a one-contact subset, with and without the tie rule.
    let (mut answered, mut dismissed) = (0, 0);
    let free = code_dims_of(3, 1);
    for t in [&exact, &tied] {
        for _ in 0..200 {
            let q: [f64; 6] = std::array::from_fn(|_| r.random::<f64>());
            let sub = t.subset(&q, &free, 0.25);
            let mut q2 = q;
            for &k in &free {
                q2[k] = r.random::<f64>();
            }
            let d = brute(&q2);
            let full = t.query_subset(&sub, &q2);
            for bound in [-1.0, 0.0, 0.05, d, 0.1, 0.2, 0.3, f64::INFINITY, f64::NAN] {
                match t.query_subset_below(&sub, &q2, bound) {
                    Some(a) => {
                        assert_eq!(Some(a), full, "bound {bound}");
                        answered += 1;
                    }
                    None => {
                        assert!(
                            full.is_none() || d > bound,
                            "dismissed at {bound}, nearest {d}"
                        );
                        dismissed += 1;
                    }
                }
            }
        }
    }
    assert!(answered > 300 && dismissed > 300, "{answered} {dismissed}");
    // A shared subset is the one made for the same start lately, and it answers as a fresh one
    // whatever it was asked before (its scans and its tree pick the same entry).
    for t in [&exact, &tied] {
        let starts: Vec<[f64; 6]> = (0..3)
            .map(|_| std::array::from_fn(|_| r.random::<f64>()))
            .collect();
        for k in 0..300 {
            let q = starts[k % 3];
            let shared = t.shared_subset(&q, &free, 0.3);
            assert!(std::sync::Arc::ptr_eq(
                &shared,
                &t.shared_subset(&q, &free, 0.3)
            ));
            let fresh = t.subset(&q, &free, 0.3);
            let mut q2 = q;
            for &i in &free {
                q2[i] = r.random::<f64>();
            }
            assert_eq!(
                t.query_subset(&shared, &q2),
                t.query_subset(&fresh, &q2),
                "query {k}"
            );
            assert_eq!(
                t.subset_reaches(&shared, &q2),
                t.subset_reaches(&fresh, &q2)
            );
        }
        // Another bound or other free coordinates make another subset.
        let q = starts[0];
        assert!(!std::sync::Arc::ptr_eq(
            &t.shared_subset(&q, &free, 0.3),
            &t.shared_subset(&q, &free, 0.31)
        ));
        assert!(!std::sync::Arc::ptr_eq(
            &t.shared_subset(&q, &free, 0.3),
            &t.shared_subset(&q, &code_dims_of(3, 2), 0.3)
        ));
    }
    // The lookup memo: a table asked the same codes again and again, at bounds in any order,
    // answers each query as a table asked it alone (a clone starts with an empty memo) — on the
    // capped table too, whose full answers beyond the cap are only the best code met.
    for t in [&exact, &capped, &tied, &budget] {
        // Starting with nothing remembered.
        let t = &t.clone();
        let codes: Vec<[f64; 6]> = (0..40)
            .map(|_| std::array::from_fn(|_| r.random::<f64>() * 1.4 - 0.2))
            .collect();
        for _ in 0..600 {
            let q = codes[r.random_range(0..codes.len())];
            let bound = match r.random_range(0..6) {
                0 => f64::INFINITY,
                1 => f64::NAN,
                _ => r.random::<f64>() * 0.3,
            };
            let alone = t.clone();
            if r.random_range(0..4) == 0 {
                assert_eq!(t.query(&q).unwrap(), alone.query(&q).unwrap());
            } else {
                assert_eq!(
                    t.query_below(&q, bound),
                    alone.query_below(&q, bound),
                    "{bound}"
                );
            }
        }
        // The 40 codes remembered; none by the leaf-budgeted table (no memo there).
        let remembered = if t.leaves() == usize::MAX { 40 } else { 0 };
        assert_eq!(t.memo_codes(), remembered);
    }
    // The prioritised lookup returns the most adaptable among near-ties.
    let tied = ReachTable::new(
        vec![
            ([0.0; 6], 0u32, 0.1),
            ([1e-4, 0.0, 0.0, 0.0, 0.0, 0.0], 1, 0.9),
            ([0.5; 6], 2, 5.0),
        ],
        1e-3,
    )
    .unwrap();
    let (i, _) = tied.query(&[0.0; 6]).unwrap();
    assert_eq!(i, 1);
    assert!(ReachTable::<u32, 6>::new(vec![], 0.0).is_err());
    assert!(ReachTable::new(vec![([f64::NAN; 6], 0u32, 0.0)], 0.0).is_err());
    // A NaN in the query code: an error, not a panic; no code lies within any bound of it.
    let mut c = [0.1; 6];
    c[2] = f64::NAN;
    assert!(tied.query(&c).is_err());
    assert!(tied.query_below(&c, 0.5).is_none());
    assert!(tied.query_below(&c, f64::NAN).is_none());
    // Infinitely or absurdly far codes are answered at their (huge) residual, never within a bound.
    for far in [f64::INFINITY, 1e300] {
        c[2] = far;
        assert!(tied.query(&c).unwrap().1 >= 1e299, "{far}");
        assert!(tied.query_below(&c, 0.5).is_none(), "{far}");
    }
}

#[test]
fn paper_presets_plan() {
    let m = ellipsoid([0.05, 0.035, 0.09], 50, 70).unwrap();
    let c = cloud(&m, 30_000);
    let s = FingertipSpace::extract(&c, &params(0.01, Criterion::CURVATURE)).unwrap();
    let hand = hand();
    let gc = FingertipHierarchy::build(
        &s,
        &HierarchyParams {
            builder: Builder::Agglomerative { levels: 4 },
            ..Default::default()
        },
    )
    .unwrap();
    let ge = FingertipHierarchy::build(&s, &HierarchyParams::default()).unwrap();
    for (g, p) in [
        (&gc, PlannerParams::paper_c()),
        (&ge, PlannerParams::paper_e()),
    ] {
        p.validate().unwrap();
        let mut pl = Planner::new(&s, g, &hand, &(), p).unwrap();
        let o = pl.plan(&mut rng(3)).unwrap();
        assert!(o.rounds >= 1 && o.iterations > 0);
        assert_eq!(o.normals.len(), 3);
    }
}

#[test]
fn search_stops_at_the_wanted_grasps_and_is_the_same_on_any_thread_count() {
    use hfts::search::{SearchParams, search};
    use std::time::Duration;
    let m = ellipsoid([0.05, 0.035, 0.09], 50, 70).unwrap();
    let c = cloud(&m, 20_000);
    let s =
        FingertipSpace::extract(&c, &params(0.01, Criterion::Curvature { kappa: 0.02 })).unwrap();
    let g = FingertipHierarchy::build(&s, &HierarchyParams::default()).unwrap();
    let hand = hand();
    let p = PlannerParams::default();
    let sp = SearchParams {
        wanted: 3,
        budget: Duration::from_secs(600),
        max_attempts: Some(40),
        batch: 4,
        seed: 9,
        stop_at_wanted: false,
    };
    // The search with `params` on a pool of `threads`.
    let on = |threads: usize, params: SearchParams| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| search(&s, &g, &hand, &(), p, &params).unwrap())
    };
    let one = on(1, sp);
    let two = on(2, sp);
    assert!(one.accepted >= 3, "{}", one.accepted);
    // Batches of 4 until 3 are accepted: the attempts made are a whole number of batches.
    assert_eq!(one.attempts.len() % 4, 0);
    assert!(one.first_accepted.is_some());
    let key = |o: &hfts::search::SearchOutcome<_>| -> Vec<(usize, Vec<u32>, bool)> {
        o.attempts
            .iter()
            .map(|a| (a.index, a.outcome.units.clone(), a.outcome.accepted))
            .collect()
    };
    assert_eq!(key(&one), key(&two));
    assert!(
        one.attempts
            .windows(2)
            .all(|w| w[0].index + 1 == w[1].index)
    );
    // Rejections are named for every attempt that was not accepted.
    for a in &one.attempts {
        assert_eq!(a.outcome.rejection(&p).is_none(), a.outcome.accepted);
    }
    // Stopping at the wanted grasps: the attempts up to the third accepted one, the same on
    // one and two threads, and a prefix of the batched search's.
    let early = |threads: usize| {
        on(
            threads,
            SearchParams {
                stop_at_wanted: true,
                ..sp
            },
        )
    };
    let (e1, e2) = (early(1), early(2));
    assert_eq!(key(&e1), key(&e2));
    assert_eq!(e1.accepted, 3);
    assert!(e1.attempts.last().unwrap().outcome.accepted);
    assert_eq!(key(&e1)[..], key(&one)[..e1.attempts.len()]);
    // The attempt cap holds when nothing is accepted soon enough.
    let capped = search(
        &s,
        &g,
        &hand,
        &(),
        p,
        &SearchParams {
            wanted: 1000,
            max_attempts: Some(6),
            ..sp
        },
    )
    .unwrap();
    assert_eq!(capped.attempts.len(), 6);
    // A spent budget starts no further attempt, even inside a batch: the first always runs,
    // nothing else does when the budget is gone before any other starts.
    for threads in [1, 2] {
        let spent = on(
            threads,
            SearchParams {
                wanted: 1000,
                budget: Duration::from_nanos(1),
                batch: 8,
                ..sp
            },
        );
        assert_eq!(spent.attempts.len(), 1, "{threads} threads");
        assert_eq!(spent.attempts[0].index, 0);
    }
    // Bad requests.
    for bad in [
        SearchParams { wanted: 0, ..sp },
        SearchParams {
            budget: Duration::ZERO,
            ..sp
        },
        SearchParams {
            max_attempts: Some(0),
            ..sp
        },
    ] {
        assert!(search(&s, &g, &hand, &(), p, &bad).is_err());
    }
}

#[test]
fn the_oriented_code_is_complete_where_d_eq_1_is_blind() {
    use hfts::hand::{ORIENTED_LEN, oriented_code_into, oriented_dims_of};
    let p = [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(0.05, 0.0, 0.01),
        Vector3::new(0.02, 0.06, 0.0),
    ];
    let n = [
        Vector3::new(0.6, 0.0, 0.8),
        Vector3::new(-0.8, 0.6, 0.0),
        Vector3::new(0.0, -0.6, 0.8),
    ];
    let code = |p: &[Vector3], n: &[Vector3]| {
        let mut c = [0.0; ORIENTED_LEN];
        oriented_code_into(p, n, &mut c).unwrap();
        c
    };
    let d_eq_1 = |p: &[Vector3], n: &[Vector3]| {
        let mut c = [0.0; 6];
        code_into(p, n, &mut c).unwrap();
        c
    };
    let dist = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y) * (x - y))
            .sum::<f64>()
            .sqrt()
    };
    let a = code(&p, &n);
    // Invariant under rigid motions.
    let iso = nalgebra::Isometry3::new(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.3, -0.5, 0.2));
    let pm: Vec<Vector3> = p
        .iter()
        .map(|x| (iso * nalgebra::Point3::from(*x)).coords)
        .collect();
    let nm: Vec<Vector3> = n.iter().map(|x| iso.rotation * x).collect();
    assert!(dist(&a, &code(&pm, &nm)) < 1e-12);
    // The same points with all three normals turned together by 60°: D Eq. 1 cannot tell them
    // apart, the oriented code can (by about the turn, in cosine units).
    let turn = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), 60f64.to_radians());
    let nt: Vec<Vector3> = n.iter().map(|x| turn * x).collect();
    assert!(dist(&d_eq_1(&p, &n), &d_eq_1(&p, &nt)) < 1e-12);
    assert!(
        dist(&a, &code(&p, &nt)) > 0.5,
        "{}",
        dist(&a, &code(&p, &nt))
    );
    // A mirror image (reflection in the xy plane) is another grasp.
    let flip = |v: &Vector3| Vector3::new(v.x, v.y, -v.z);
    let pf: Vec<Vector3> = p.iter().map(flip).collect();
    let nf: Vec<Vector3> = n.iter().map(flip).collect();
    assert!(dist(&d_eq_1(&p, &n), &d_eq_1(&pf, &nf)) < 1e-12);
    assert!(dist(&a, &code(&pf, &nf)) > 0.5);
    // Moving one contact leaves the coordinates outside its dims unchanged.
    for f in 0..3 {
        let dims = oriented_dims_of(f);
        assert_eq!(dims.len(), ORIENTED_LEN - 3);
        let mut q = p;
        q[f] += Vector3::new(0.013, -0.007, 0.021);
        let mut m = n;
        m[f] = Vector3::new(0.0, 0.6, 0.8);
        let b = code(&q, &m);
        for k in (0..ORIENTED_LEN).filter(|k| !dims.contains(k)) {
            assert!((a[k] - b[k]).abs() < 1e-12, "contact {f}, coordinate {k}");
        }
        // … and every coordinate in its dims can change.
        assert!(
            dims.iter().all(|&k| (a[k] - b[k]).abs() > 1e-6),
            "contact {f}"
        );
    }
    // Degenerate triangles give finite codes; bad sizes are errors.
    let line = [p[0], p[1], p[1] * 2.0];
    assert!(code(&line, &n).iter().all(|x| x.is_finite()));
    let same = [p[0], p[0], p[2]];
    assert!(code(&same, &n).iter().all(|x| x.is_finite()));
    let mut c = [0.0; ORIENTED_LEN];
    assert!(oriented_code_into(&p[..2], &n[..2], &mut c).is_err());
    assert!(oriented_code_into(&p, &n[..2], &mut c).is_err());
    assert!(oriented_code_into(&p, &n, &mut [0.0; 11]).is_err());
}

/// A planner carries state between its calls (the support directions that bound proposals'
/// quality, its buffers): a planner warmed by other calls plans exactly what a fresh one plans.
#[test]
fn a_warm_planner_plans_what_a_fresh_one_plans() {
    let c = cloud(&cube(0.06), 20_000);
    let s =
        FingertipSpace::extract(&c, &params(0.01, Criterion::Curvature { kappa: 0.02 })).unwrap();
    let g = FingertipHierarchy::build(&s, &HierarchyParams::default()).unwrap();
    let hand = hand();
    for p in [
        PlannerParams::default(),
        PlannerParams::paper_c(),
        PlannerParams::default().extended(),
    ] {
        let mut warm = Planner::new(&s, &g, &hand, &(), p).unwrap();
        for k in 0..6 {
            let a = warm.plan(&mut rng(300 + k)).unwrap();
            let b = Planner::new(&s, &g, &hand, &(), p)
                .unwrap()
                .plan(&mut rng(300 + k))
                .unwrap();
            assert_eq!(a.units, b.units);
            assert_eq!((a.theta, a.residual, a.q), (b.theta, b.residual, b.q));
            assert_eq!(
                (a.iterations, a.rounds, a.accepted),
                (b.iterations, b.rounds, b.accepted)
            );
        }
    }
}
