//! Time of a fixed number of planning attempts (`grasp plan`'s defaults: the oriented code, 8
//! starts among 32 screened, the extended search) with a cached table, on one thread, and a
//! checksum of their outcomes — an A/B harness for the planner's hot paths whose work does not
//! depend on the machine's speed (no time budget).
//! `RAYON_NUM_THREADS=1 cargo run --release -p hand-kin --example plan_time -- TABLE.reach
//! HAND.urdf HAND.ron MESH.obj [ATTEMPTS] [--close] [--paper | --alg4]`
use hand_kin::Hand;
use hand_kin::reach::{Closing, CodeKind, TableHand};
use hfts::hand::HandModel;
use hfts::planner::PlannerParams;
use hfts::search::{SearchParams, search};
use hfts::{FingertipHierarchy, FingertipSpace, HierarchyParams, PointCloud, UnitParams};
use rand::SeedableRng;
use std::path::Path;
use std::time::{Duration, Instant};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 5 {
        eprintln!(
            "usage: plan_time TABLE.reach HAND.urdf HAND.ron MESH.obj [ATTEMPTS] [--close] [--paper | --alg4]"
        );
        std::process::exit(2);
    }
    let attempts: usize = args.get(5).and_then(|a| a.parse().ok()).unwrap_or(12);
    let close = args.iter().any(|a| a == "--close");
    // `--paper`: D Eq. 1's code and paper E's planner (Alg. 7, α 0.4, R ≤ 0.05), no polish.
    // `--alg4`: the same with paper C's Alg. 4 (best child, no penalties).
    let alg4 = args.iter().any(|a| a == "--alg4");
    let paper = alg4 || args.iter().any(|a| a == "--paper");
    let hand = Hand::load(Path::new(&args[2]), Path::new(&args[3])).expect("hand");
    let t = Instant::now();
    let th = TableHand::load(hand, Path::new(&args[1])).expect("table");
    let t_load = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let th = th.with_alternatives(8).with_screening(32);
    let th = if paper {
        th
    } else {
        th.with_code(CodeKind::Oriented)
            .expect("oriented index")
            .with_polish()
    };
    println!(
        "table loaded in {t_load:.2} s, oriented index built in {:.2} s",
        t.elapsed().as_secs_f64()
    );
    let (mesh, _) = grasp_mesh::Mesh::load(Path::new(&args[4])).expect("mesh");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let cloud = PointCloud::sample_mesh(&mesh, 30_000, &mut rng).expect("cloud");
    let space = FingertipSpace::extract(
        &cloud,
        &UnitParams {
            radius: th.hand().desc().radius,
            ..Default::default()
        },
    )
    .expect("space");
    let graph = FingertipHierarchy::build(&space, &HierarchyParams::default()).expect("graph");
    let object = th.prepare_object(&cloud, Some(&mesh)).expect("object");
    let max_position_error = Some(if close || paper {
        2.0 * th.hand().desc().radius
    } else {
        0.002
    });
    let params = if paper {
        PlannerParams {
            max_position_error,
            ..if alg4 {
                PlannerParams::paper_c()
            } else {
                PlannerParams::paper_e()
            }
        }
    } else {
        PlannerParams {
            max_position_error,
            max_residual: CodeKind::Oriented.default_max_residual(),
            alpha: CodeKind::Oriented.default_alpha(),
            ..Default::default()
        }
        .extended()
    };
    let s = SearchParams {
        wanted: usize::MAX,
        budget: Duration::from_secs(1 << 30),
        max_attempts: Some(attempts),
        batch: 1,
        seed: 7,
        stop_at_wanted: false,
    };
    let t = Instant::now();
    let found = if close {
        search(&space, &graph, &Closing(&th), &object, params, &s)
    } else {
        search(&space, &graph, &th, &object, params, &s)
    }
    .expect("search");
    let secs = t.elapsed().as_secs_f64();
    let mut sum = 0.0;
    for a in &found.attempts {
        let o = &a.outcome;
        sum += o.residual + o.q + o.units.iter().map(|&u| u as f64).sum::<f64>() * 1e-6;
        sum += o.iterations as f64 * 1e-9 + f64::from(u8::from(o.accepted));
    }
    println!(
        "{} units, {} attempts ({} accepted) in {:.3} s: {:.1} ms per attempt; checksum {sum:.12}",
        space.len(),
        found.attempts.len(),
        found.accepted,
        secs,
        secs / found.attempts.len().max(1) as f64 * 1e3
    );
}
