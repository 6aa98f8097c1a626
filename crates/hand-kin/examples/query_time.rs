//! Reachability query time on a table cache: random unit triples vs planner neighbourhoods.
//! `cargo run --release -p hand-kin --example query_time -- TABLE.reach [oriented]`
use hand_kin::Hand;
use hand_kin::reach::TableHand;
use hfts::hand::{HandModel, Target};
use hfts::planner::{Planner, PlannerParams};
use hfts::product::Hfts;
use hfts::{FingertipHierarchy, FingertipSpace, HierarchyParams, PointCloud, UnitParams};
use rand::{Rng, SeedableRng};
use std::path::Path;
use std::time::Instant;
fn main() {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/hands/allegro");
    let h = Hand::load(&d.join("allegro_right.urdf"), &d.join("allegro_right.ron")).unwrap();
    let path = std::env::args().nth(1).expect("table");
    let exact = TableHand::load(h.clone(), Path::new(&path))
        .unwrap()
        .with_leaf_budget(usize::MAX);
    let th = TableHand::load(h, Path::new(&path)).unwrap();
    // A second argument `oriented` queries the oriented index (`TableHand::with_code`).
    let th = match std::env::args().nth(2).as_deref() {
        Some("oriented") => {
            let s = Instant::now();
            let th = th.with_code(hand_kin::reach::CodeKind::Oriented).unwrap();
            println!("oriented index built in {:.2} s", s.elapsed().as_secs_f64());
            th
        }
        _ => th,
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mesh = grasp_mesh::shapes::ellipsoid([0.035, 0.03, 0.09], 60, 80).unwrap();
    let cloud = PointCloud::sample_mesh(&mesh, 60_000, &mut rng).unwrap();
    let space = FingertipSpace::extract(
        &cloud,
        &UnitParams {
            radius: 0.008,
            ..Default::default()
        },
    )
    .unwrap();
    let g = FingertipHierarchy::build(&space, &HierarchyParams::default()).unwrap();
    let object = th.prepare_object(&cloud, Some(&mesh)).unwrap();
    let t = |u: &[u32]| -> Vec<Target> { u.iter().map(|&i| g.node(i).target()).collect() };
    let leaves = g.level(0);
    let random: Vec<Vec<Target>> = (0..20000)
        .map(|_| {
            t(&[
                leaves[rng.random_range(0..leaves.len())],
                leaves[rng.random_range(0..leaves.len())],
                leaves[rng.random_range(0..leaves.len())],
            ])
        })
        .collect();
    let s = Instant::now();
    let mut acc = 0.0;
    for q in &random {
        acc += th.reachability(q).unwrap().residual;
    }
    println!(
        "{} entries, {} units: random triples {:.2} µs/query (mean R {:.3})",
        th.len(),
        space.len(),
        s.elapsed().as_secs_f64() / random.len() as f64 * 1e6,
        acc / random.len() as f64
    );
    // Neighbourhoods of planned grasps (what Alg. 7 asks at the bottom level).
    let mut pl = Planner::new(
        &space,
        &g,
        &th,
        &object,
        PlannerParams {
            max_rounds: 1,
            ..Default::default()
        },
    )
    .unwrap();
    let hf = Hfts::new(&g, 3);
    let mut near = Vec::new();
    for _ in 0..20 {
        let o = pl.plan(&mut rng).unwrap();
        let cur: Vec<u32> = o.units.iter().map(|&u| g.leaf_of_unit(u)).collect();
        for _ in 0..500 {
            if let Some(n) = hf.random_neighbour(&cur, &mut rng) {
                near.push(t(&n));
            }
        }
    }
    let s = Instant::now();
    let mut acc = 0.0;
    for q in &near {
        acc += th.reachability(q).unwrap().residual;
    }
    println!(
        "planner neighbourhoods {:.2} µs/query (mean R {:.3})",
        s.elapsed().as_secs_f64() / near.len() as f64 * 1e6,
        acc / near.len() as f64
    );
    // The oriented index: its best-bin-first query against kiddo's exact nearest neighbour.
    if let Some(o) = th.oriented_table() {
        let codes: Vec<_> = near
            .iter()
            .map(|q| hand_kin::reach::oriented_code_of_targets(q).unwrap())
            .collect();
        let s = Instant::now();
        let a: Vec<f64> = codes.iter().map(|c| o.query(c).unwrap().1).collect();
        let t_bbf = s.elapsed().as_secs_f64() / codes.len() as f64 * 1e6;
        let s = Instant::now();
        let b: Vec<f64> = codes.iter().map(|c| o.nearest_k(c, 1)[0].1).collect();
        let t_kd = s.elapsed().as_secs_f64() / codes.len() as f64 * 1e6;
        let same = a
            .iter()
            .zip(&b)
            .filter(|(x, y)| (*x - *y).abs() < 1e-9)
            .count();
        println!(
            "oriented index near planned grasps: best-bin-first {t_bbf:.2} µs, kiddo nearest {t_kd:.2} µs, same residual {same}/{}",
            codes.len()
        );
    }
    // The leaf budget: time, exact-answer rate and residual excess against the exact search.
    let sample: Vec<&Vec<Target>> = random
        .iter()
        .take(4000)
        .chain(near.iter().take(4000))
        .collect();
    let s = Instant::now();
    let truth: Vec<f64> = sample
        .iter()
        .map(|q| exact.reachability(q).unwrap().residual)
        .collect();
    println!(
        "exact search: {:.2} µs/query",
        s.elapsed().as_secs_f64() / sample.len() as f64 * 1e6
    );
    for budget in [4usize, 8, 16, 32, 64, usize::MAX] {
        let b = TableHand::load(exact.hand().clone(), Path::new(&path))
            .unwrap()
            .with_leaf_budget(budget);
        let s = Instant::now();
        let got: Vec<f64> = sample
            .iter()
            .map(|q| b.reachability(q).unwrap().residual)
            .collect();
        let t = s.elapsed().as_secs_f64() / sample.len() as f64 * 1e6;
        let same = got
            .iter()
            .zip(&truth)
            .filter(|(g, e)| (*g - *e).abs() < 1e-12)
            .count();
        let mut excess: Vec<f64> = got.iter().zip(&truth).map(|(g, e)| g - e).collect();
        excess.sort_by(f64::total_cmp);
        println!(
            "budget {budget:>3} leaves: {t:.2} µs/query, exact answer {:.1} %, residual excess mean {:.4} / p95 {:.4} / max {:.4}",
            100.0 * same as f64 / sample.len() as f64,
            excess.iter().sum::<f64>() / excess.len() as f64,
            excess[excess.len() * 95 / 100],
            excess[excess.len() - 1]
        );
    }
    let s = Instant::now();
    let n = 20;
    let mut fails = 0;
    for q in near.iter().take(n) {
        let r = th.reachability(q).unwrap();
        if th.realise(q, &r, &object).is_err() {
            fails += 1;
        }
    }
    println!(
        "realisation {:.2} ms each ({fails} failed)",
        s.elapsed().as_secs_f64() / n as f64 * 1e3
    );
}
