//! `cargo bench -p hfts`: fingertip space + hierarchy of a 10k-point cloud; one Alg. 7 run on
//! ~3,000 units with 3 fingertips (hand-free model: sampled fingertip triangles, no kinematics);
//! one gaiting search (Alg. 8). Procedural objects, no fixture files needed.

use criterion::{Criterion, criterion_group, criterion_main};
use grasp_mesh::shapes::ellipsoid;
use hfts::gaiting::{GaitParams, GaitScope, gait, rest_lengths};
use hfts::hand::{TriangleHand, TriangleHandParams};
use hfts::planner::{Planner, PlannerParams};
use hfts::{Builder, FingertipHierarchy, FingertipSpace, HierarchyParams, PointCloud, UnitParams};
use rand::SeedableRng;
use std::hint::black_box;

fn rng(s: u64) -> rand_chacha::ChaCha8Rng {
    rand_chacha::ChaCha8Rng::seed_from_u64(s)
}

fn bench(c: &mut Criterion) {
    // A bottle-sized ellipsoid (10 × 8 × 24 cm), fingertip radius 14 mm as paper E's BioTac.
    let mesh = ellipsoid([0.05, 0.04, 0.12], 80, 120).unwrap();
    let small = PointCloud::sample_mesh(&mesh, 10_000, &mut rng(1)).unwrap();
    let unit = UnitParams::default();
    let mut g = c.benchmark_group("fingertip_space");
    g.sample_size(20);
    for tp in [10, 40] {
        let hp = HierarchyParams {
            builder: Builder::TopDown { tp },
            ..Default::default()
        };
        g.bench_function(format!("cloud_10k_units_and_hierarchy_tp{tp}"), |b| {
            b.iter(|| {
                let s = FingertipSpace::extract(black_box(&small), &unit).unwrap();
                FingertipHierarchy::build(&s, &hp).unwrap()
            })
        });
    }
    g.finish();

    // ~3,000 units (paper E's objects have 2,273–3,207): a larger body (12 × 10 × 28 cm) and a
    // 8 mm fingertip (4 mm spacing).
    let mesh = ellipsoid([0.06, 0.05, 0.14], 80, 120).unwrap();
    let cloud = PointCloud::sample_mesh(&mesh, 80_000, &mut rng(2)).unwrap();
    let space = FingertipSpace::extract(
        &cloud,
        &UnitParams {
            radius: 0.008,
            ..Default::default()
        },
    )
    .unwrap();
    let graph = FingertipHierarchy::build(&space, &HierarchyParams::default()).unwrap();
    let hand = TriangleHand::sample(&TriangleHandParams::default(), &mut rng(3)).unwrap();
    // One round per call: restarts are a separate matter.
    let one_round = PlannerParams {
        max_rounds: 1,
        ..Default::default()
    };
    let mut planner = Planner::new(&space, &graph, &hand, &(), one_round).unwrap();
    let mut g = c.benchmark_group("alg7");
    g.sample_size(30);
    let mut r = rng(4);
    let name = format!("one_round_{}_units_m3", space.len());
    g.bench_function(&name, |b| b.iter(|| planner.plan(&mut r).unwrap()));
    g.finish();

    let mut p1 = Planner::new(
        &space,
        &graph,
        &hand,
        &(),
        PlannerParams {
            max_rounds: 20,
            ..Default::default()
        },
    )
    .unwrap();
    let o = p1.plan(&mut rng(5)).unwrap();
    let cur: Vec<u32> = o.units.iter().map(|&u| graph.leaf_of_unit(u)).collect();
    let l = rest_lengths(&o.contacts);
    let params = GaitParams {
        finger: 0,
        target_rest: vec![l[0] * 0.8, l[1], l[2]],
        epsilon_r: 0.005,
        beta: 0.5,
        use_penalty: true,
        scope: GaitScope::Paper,
    };
    for (eps, scope) in [
        (0.002, GaitScope::Paper),
        (0.005, GaitScope::Paper),
        (0.01, GaitScope::Paper),
        (0.005, GaitScope::Hierarchy),
        (0.005, GaitScope::BestFirst),
    ] {
        let probe = gait(
            &graph,
            &hand,
            &cur,
            &GaitParams {
                epsilon_r: eps,
                scope,
                ..params.clone()
            },
        )
        .unwrap();
        eprintln!(
            "gaiting {scope:?} (ε_R = {eps}, R_o = {:.4}, objective {:.5}): {} of {} nodes explored ({:.1} %)",
            o.residual,
            probe.objective,
            probe.explored,
            graph.node_count(),
            100.0 * probe.explored_fraction
        );
    }
    let mut g = c.benchmark_group("gaiting");
    g.sample_size(50);
    g.bench_function(format!("alg8_{}_units", space.len()), |b| {
        b.iter(|| gait(&graph, &hand, black_box(&cur), &params).unwrap())
    });
    // Ours: the moving fingertip also up and down the hierarchy (most of G_Φ explored).
    let wide = GaitParams {
        scope: GaitScope::Hierarchy,
        ..params.clone()
    };
    g.bench_function(format!("alg8_hierarchy_{}_units", space.len()), |b| {
        b.iter(|| gait(&graph, &hand, black_box(&cur), &wide).unwrap())
    });
    // Ours, exact: the best unit within the bound over the whole object, best-first.
    let best_first = GaitParams {
        scope: GaitScope::BestFirst,
        ..params.clone()
    };
    g.bench_function(format!("alg8_best_first_{}_units", space.len()), |b| {
        b.iter(|| gait(&graph, &hand, black_box(&cur), &best_first).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
