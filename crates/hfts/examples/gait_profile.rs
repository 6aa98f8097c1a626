//! Repeats one gaiting search (the bench's setup) for profiling.
use grasp_mesh::shapes::ellipsoid;
use hfts::gaiting::{GaitParams, gait, rest_lengths};
use hfts::hand::{TriangleHand, TriangleHandParams};
use hfts::planner::{Planner, PlannerParams};
use hfts::{FingertipHierarchy, FingertipSpace, HierarchyParams, PointCloud, UnitParams};
use rand::SeedableRng;
fn main() {
    let rng = |s| rand_chacha::ChaCha8Rng::seed_from_u64(s);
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
    };
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    let t = std::time::Instant::now();
    for _ in 0..n {
        std::hint::black_box(gait(&graph, &hand, &cur, &params).unwrap());
    }
    println!(
        "{:.3} ms per search",
        t.elapsed().as_secs_f64() / n as f64 * 1e3
    );
}
