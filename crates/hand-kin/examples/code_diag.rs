//! Which contact code picks table answers a hand can realise: D Eq. 1 (the paper's) or the
//! oriented code (`hfts::hand::oriented_code_into`). On one hand and mesh:
//! 1. grasps planned with D Eq. 1 (one round each), realised from the table's answer under
//!    each code (one start), with their pad position and normal errors;
//! 2. one planning round per seed with each code (α from `ALPHA`, default 0.2 for the oriented
//!    code and 0.4 for D Eq. 1): accepted rounds, force-closed rounds, median R and Qµ;
//! 3. force-closed random unit triples ranked by their oriented residual, the best realised.
//!
//! `cargo run --release -p hand-kin --example code_diag -- URDF DESCRIPTION MESH TABLE`
use hand_kin::Hand;
use hand_kin::reach::{CodeKind, TableHand};
use hfts::hand::{HandModel, Target};
use hfts::planner::{Planner, PlannerParams};
use hfts::{FingertipHierarchy, FingertipSpace, HierarchyParams, PointCloud, UnitParams};
use rand::{Rng, SeedableRng};
use std::collections::BTreeMap;
use std::path::Path;

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let load = || {
        let hand = Hand::load(Path::new(&a[0]), Path::new(&a[1])).expect("hand");
        TableHand::load(hand, Path::new(&a[3])).expect("table")
    };
    let paper = load();
    let oriented = load().with_code(CodeKind::Oriented).expect("oriented");
    let (mesh, _) = grasp_mesh::Mesh::load(Path::new(&a[2])).expect("mesh");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let cloud = PointCloud::sample_mesh(&mesh, 30_000, &mut rng).expect("cloud");
    let object = paper.prepare_object(&cloud, Some(&mesh)).expect("object");
    let space = FingertipSpace::extract(
        &cloud,
        &UnitParams {
            radius: paper.hand().desc().radius,
            ..Default::default()
        },
    )
    .expect("space");
    let g = FingertipHierarchy::build(&space, &HierarchyParams::default()).expect("graph");
    let mm = |e: &[f64]| e.iter().map(|e| (e * 1e3).round()).collect::<Vec<_>>();
    let deg = |e: &[f64]| e.iter().map(|e| e.to_degrees().round()).collect::<Vec<_>>();
    let why = |r: &hfts::hand::Realisation<Vec<f32>>| {
        r.failure
            .as_ref()
            .map_or("ok".to_string(), |f| f.category().to_string())
    };
    // 1. The same planned contacts, answered under each code.
    let one_round = PlannerParams {
        max_rounds: 1,
        ..Default::default()
    };
    let mut pl = Planner::new(&space, &g, &paper, &object, one_round).expect("planner");
    for seed in 0..12 {
        let o = pl
            .plan(&mut rand_chacha::ChaCha8Rng::seed_from_u64(seed))
            .expect("plan");
        let targets: Vec<Target> = o
            .contacts
            .iter()
            .zip(&o.normals)
            .map(|(p, n)| Target {
                position: *p,
                normal: *n,
            })
            .collect();
        let ro = oriented.reachability(&targets).expect("query");
        let x = oriented.realise(&targets, &ro, &object).expect("realise");
        println!(
            "seed {seed}: D Eq. 1 R {:.3}: {:?} mm {:?}° {} | oriented R {:.3}: {:?} mm {:?}° {}",
            o.residual,
            mm(&o.realisation.position_errors),
            deg(&o.realisation.normal_errors),
            why(&o.realisation),
            ro.residual,
            mm(&x.position_errors),
            deg(&x.normal_errors),
            why(&x)
        );
    }
    // 2. Planning rounds under each code.
    let alpha = |default: f64| {
        std::env::var("ALPHA")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    for (label, hand, a) in [
        ("D Eq. 1", &paper, alpha(0.4)),
        ("oriented", &oriented, alpha(0.2)),
    ] {
        let params = PlannerParams {
            alpha: a,
            ..one_round
        };
        let mut pl = Planner::new(&space, &g, hand, &object, params).expect("planner");
        let (mut accepted, mut closed, mut rs, mut qs) = (0, 0, Vec::new(), Vec::new());
        let mut reasons = BTreeMap::new();
        let t0 = std::time::Instant::now();
        let n = 40;
        for seed in 0..n {
            let o = pl
                .plan(&mut rand_chacha::ChaCha8Rng::seed_from_u64(seed))
                .expect("plan");
            closed += usize::from(o.q > 0.0);
            accepted += usize::from(o.q > 0.0 && o.realisation.failure.is_none());
            rs.push(o.residual);
            qs.push(o.q);
            *reasons.entry(why(&o.realisation)).or_insert(0) += 1;
        }
        rs.sort_by(f64::total_cmp);
        qs.sort_by(f64::total_cmp);
        println!(
            "{label} (α {a}): {accepted} of {n} rounds accepted, {closed} force-closed, median R {:.3}, \
             median Qµ {:.4}, {:.1} ms per round; {reasons:?}",
            rs[n as usize / 2],
            qs[n as usize / 2],
            t0.elapsed().as_secs_f64() * 1e3 / n as f64
        );
    }
    // 3. Force-closed random triples ranked by their oriented residual.
    let (pts, nrm) = (space.points(), space.normals());
    let qp = grasp_wrench::QualityParams {
        mu: 0.5,
        edges: 8,
        torque_scale: 1.0 / object.extent(),
    };
    let mut ev = grasp_wrench::Evaluator::new();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut scored = Vec::new();
    for _ in 0..100_000 {
        let ids = [0, 1, 2].map(|_| rng.random_range(0..pts.len()));
        if ids[0] == ids[1] || ids[1] == ids[2] || ids[0] == ids[2] {
            continue;
        }
        let targets: Vec<Target> = ids
            .iter()
            .map(|&i| Target {
                position: pts[i],
                normal: nrm[i],
            })
            .collect();
        let grasp = grasp_wrench::Grasp::new(
            targets
                .iter()
                .map(|t| grasp_wrench::Contact::new(t.position.into(), t.normal))
                .collect(),
            space.centroid().into(),
        );
        if ev.q(&grasp, &qp).unwrap_or(0.0) <= 0.0 {
            continue;
        }
        let r = oriented.reachability(&targets).expect("query");
        scored.push((r.residual, targets, r));
    }
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    let q = |f: f64| scored[((scored.len() - 1) as f64 * f) as usize].0;
    let mut accepted = 0;
    let tried = scored.len().min(30);
    for (_, targets, r) in scored.iter().take(tried) {
        let x = oriented.realise(targets, r, &object).expect("realise");
        accepted += usize::from(x.failure.is_none());
    }
    println!(
        "{} force-closed random triples: oriented R min {:.3}, 1 % {:.3}, median {:.3}; \
         the best {tried} realised from their answer: {accepted} accepted",
        scored.len(),
        q(0.0),
        q(0.01),
        q(0.5)
    );
}
