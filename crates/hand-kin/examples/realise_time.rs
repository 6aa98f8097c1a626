//! Time of one realisation and one acceptance test, with point counts.
//! `cargo run --release -p hand-kin --example realise_time -- URDF DESCRIPTION MESH TABLE`
use hand_kin::Hand;
use hand_kin::reach::TableHand;
use hfts::hand::HandModel;
use hfts::planner::{Planner, PlannerParams};
use hfts::{FingertipHierarchy, FingertipSpace, HierarchyParams, PointCloud, UnitParams};
use rand::SeedableRng;
use std::path::Path;
use std::time::Instant;

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let hand = Hand::load(Path::new(&a[0]), Path::new(&a[1])).expect("hand");
    let th = TableHand::load(hand, Path::new(&a[3])).expect("table");
    println!("{:?}", th.realiser());
    let (mesh, _) = grasp_mesh::Mesh::load(Path::new(&a[2])).expect("mesh");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let cloud = PointCloud::sample_mesh(&mesh, 30_000, &mut rng).expect("cloud");
    let t = Instant::now();
    let object = th.prepare_object(&cloud, Some(&mesh)).expect("object");
    println!(
        "prepare {:.1} ms: {object:?}",
        t.elapsed().as_secs_f64() * 1e3
    );
    let space = FingertipSpace::extract(
        &cloud,
        &UnitParams {
            radius: th.hand().desc().radius,
            ..Default::default()
        },
    )
    .expect("space");
    let g = FingertipHierarchy::build(&space, &HierarchyParams::default()).expect("graph");
    let mut pl = Planner::new(&space, &g, &th, &object, PlannerParams::default()).expect("pl");
    let seed: u64 = std::env::var("SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let o = pl.plan(&mut rng).expect("plan");
    let targets: Vec<_> = o
        .contacts
        .iter()
        .zip(&o.normals)
        .map(|(p, n)| hfts::hand::Target {
            position: *p,
            normal: *n,
        })
        .collect();
    let q0: Vec<f64> = o.reach.config.iter().map(|&x| x as f64).collect();
    let n: usize = std::env::var("REPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    // Ten batches of n / 10: the least and the median batch mean (a shared VM's other load
    // only ever adds time).
    let batch = (n / 10).max(1);
    let mut means = Vec::new();
    let mut r = None;
    for _ in 0..10 {
        let t = Instant::now();
        for _ in 0..batch {
            r = Some(
                th.realiser()
                    .realise(th.hand(), &object, &targets, &q0)
                    .expect("realise"),
            );
        }
        means.push(t.elapsed().as_secs_f64() * 1e3 / batch as f64);
    }
    means.sort_by(f64::total_cmp);
    let r = r.expect("ran");
    println!(
        "realise {:.2} ms least, {:.2} ms median batch ({} iterations, cost {:.2e}, errors {:?})",
        means[0], means[5], r.iterations, r.cost, r.position_errors
    );
    let t = Instant::now();
    let mut v = None;
    for _ in 0..n {
        v = Some(th.realiser().judge(
            th.hand(),
            th.collision(),
            &object,
            &targets,
            &r,
            1.0 / object.extent(),
        ));
    }
    println!(
        "judge {:.2} ms: {:?}",
        t.elapsed().as_secs_f64() * 1e3 / n as f64,
        v.expect("ran").failure
    );
    println!(
        "plan {:.1} ms, rounds {}, accepted {}",
        o.seconds * 1e3,
        o.rounds,
        o.accepted
    );
}
