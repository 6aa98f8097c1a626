//! `cargo bench -p hand-kin --bench table`: the Allegro reachability table of 10⁶ samples (built
//! on all cores with rayon), one lookup, one realisation, and one Alg. 7 round of the HFTS
//! planner with the table on a cloud of ~3,000 fingertip units.

use criterion::{Criterion, criterion_group, criterion_main};
use grasp_mesh::shapes::ellipsoid;
use hand_kin::Hand;
use hand_kin::reach::{TableHand, TableParams};
use hfts::hand::{HandModel, Target};
use hfts::planner::{Planner, PlannerParams};
use hfts::product::Hfts;
use hfts::{FingertipHierarchy, FingertipSpace, HierarchyParams, PointCloud, UnitParams};
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use std::path::Path;

fn rng(s: u64) -> rand_chacha::ChaCha8Rng {
    rand_chacha::ChaCha8Rng::seed_from_u64(s)
}

fn allegro() -> Hand {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/hands/allegro");
    Hand::load(&d.join("allegro_right.urdf"), &d.join("allegro_right.ron")).unwrap()
}

fn build(samples: usize) -> TableHand {
    let params = TableParams {
        samples,
        ..Default::default()
    };
    TableHand::build_parallel(allegro(), &params, || ()).unwrap()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("table_build");
    g.sample_size(10);
    g.bench_function("allegro_1e6_samples_all_cores", |b| {
        b.iter(|| build(black_box(1_000_000)).len())
    });
    g.finish();

    let th = build(1_000_000);
    // A household-sized object (a 7 × 6 × 18 cm ellipsoid) with ~3,000 units of 8 mm.
    let mesh = ellipsoid([0.035, 0.03, 0.09], 80, 120).unwrap();
    let cloud = PointCloud::sample_mesh(&mesh, 80_000, &mut rng(1)).unwrap();
    let space = FingertipSpace::extract(
        &cloud,
        &UnitParams {
            radius: 0.005,
            ..Default::default()
        },
    )
    .unwrap();
    let graph = FingertipHierarchy::build(&space, &HierarchyParams::default()).unwrap();
    let object = th.prepare_object(&cloud, Some(&mesh)).unwrap();
    let t = |u: &[u32]| -> Vec<Target> { u.iter().map(|&i| graph.node(i).target()).collect() };
    let leaves = graph.level(0);
    let mut r = rng(2);
    let random: Vec<Vec<Target>> = (0..4096)
        .map(|_| t(&[0, 0, 0].map(|_: u32| leaves[r.random_range(0..leaves.len())])))
        .collect();
    let mut planner = Planner::new(
        &space,
        &graph,
        &th,
        &object,
        PlannerParams {
            max_rounds: 1,
            ..Default::default()
        },
    )
    .unwrap();
    // Neighbourhoods of planned grasps: what Alg. 7 asks at the bottom level.
    let hf = Hfts::new(&graph, 3);
    let mut near = Vec::new();
    while near.len() < 4096 {
        let o = planner.plan(&mut r).unwrap();
        let cur: Vec<u32> = o.units.iter().map(|&u| graph.leaf_of_unit(u)).collect();
        for _ in 0..256 {
            if let Some(n) = hf.random_neighbour(&cur, &mut r) {
                near.push(t(&n));
            }
        }
    }
    let mut g = c.benchmark_group("table_query");
    let mut k = 0;
    g.bench_function(
        format!("allegro_{}_entries_random_triples", th.len()),
        |b| {
            b.iter(|| {
                k = (k + 1) % random.len();
                th.reachability(black_box(&random[k])).unwrap().residual
            })
        },
    );
    g.bench_function(
        format!("allegro_{}_entries_planner_neighbours", th.len()),
        |b| {
            b.iter(|| {
                k = (k + 1) % near.len();
                th.reachability(black_box(&near[k])).unwrap().residual
            })
        },
    );
    g.finish();

    let reaches: Vec<_> = near
        .iter()
        .take(64)
        .map(|q| (q.clone(), th.reachability(q).unwrap()))
        .collect();
    // One realisation from the table's configuration, and the default search that tries the
    // next-nearest stored configurations (up to 8) until one is collision-free and on target.
    // The same, without ranking stored configurations by start cost first (`with_screening(0)`).
    let eight = build(1_000_000).with_alternatives(8);
    let one_unscreened = build(1_000_000).with_screening(0);
    let eight_unscreened = build(1_000_000).with_alternatives(8).with_screening(0);
    let mut g = c.benchmark_group("realisation");
    g.sample_size(30);
    g.bench_function("allegro_planner_neighbours_one_start_unscreened", |b| {
        b.iter(|| {
            k = (k + 1) % reaches.len();
            let (q, r) = &reaches[k];
            one_unscreened.realise(black_box(q), r, &object).is_ok()
        })
    });
    g.bench_function(
        "allegro_planner_neighbours_up_to_8_starts_unscreened",
        |b| {
            b.iter(|| {
                k = (k + 1) % reaches.len();
                let (q, r) = &reaches[k];
                eight_unscreened.realise(black_box(q), r, &object).is_ok()
            })
        },
    );
    g.bench_function("allegro_planner_neighbours_one_start", |b| {
        b.iter(|| {
            k = (k + 1) % reaches.len();
            let (q, r) = &reaches[k];
            th.realise(black_box(q), r, &object).is_ok()
        })
    });
    g.bench_function("allegro_planner_neighbours_up_to_8_starts", |b| {
        b.iter(|| {
            k = (k + 1) % reaches.len();
            let (q, r) = &reaches[k];
            eight.realise(black_box(q), r, &object).is_ok()
        })
    });
    g.finish();

    let mut up_to_8 = Planner::new(
        &space,
        &graph,
        &eight,
        &object,
        PlannerParams {
            max_rounds: 1,
            ..Default::default()
        },
    )
    .unwrap();
    let mut g = c.benchmark_group("alg7_allegro");
    g.sample_size(20);
    g.bench_function(
        format!("one_round_{}_units_m3_one_start", space.len()),
        |b| b.iter(|| planner.plan(&mut r).unwrap()),
    );
    g.bench_function(
        format!("one_round_{}_units_m3_up_to_8_starts", space.len()),
        |b| b.iter(|| up_to_8.plan(&mut r).unwrap()),
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
