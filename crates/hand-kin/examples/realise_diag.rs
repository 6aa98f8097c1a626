//! Diagnostics of the realisation on one hand and mesh: for planned grasps, the pad errors
//! after realisation with the default parameters (the approach from 15 mm) and with variants
//! (pads straight onto the contacts, a longer approach, no penetration or normal term), from
//! the table's configuration.
//! `cargo run --release -p hand-kin --example realise_diag -- URDF DESCRIPTION MESH TABLE`
use hand_kin::Hand;
use hand_kin::reach::TableHand;
use hand_kin::realise::{AcceptParams, RealiseParams, Realiser};
use hfts::hand::HandModel;
use hfts::planner::{Planner, PlannerParams};
use hfts::{FingertipHierarchy, FingertipSpace, HierarchyParams, PointCloud, UnitParams};
use rand::SeedableRng;
use std::path::Path;

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let hand = Hand::load(Path::new(&a[0]), Path::new(&a[1])).expect("hand");
    let th = TableHand::load(hand, Path::new(&a[3])).expect("table");
    let (mesh, _) = grasp_mesh::Mesh::load(Path::new(&a[2])).expect("mesh");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let cloud = PointCloud::sample_mesh(&mesh, 30_000, &mut rng).expect("cloud");
    let object = th.prepare_object(&cloud, Some(&mesh)).expect("object");
    let space = FingertipSpace::extract(
        &cloud,
        &UnitParams {
            radius: th.hand().desc().radius,
            ..Default::default()
        },
    )
    .expect("space");
    let g = FingertipHierarchy::build(&space, &HierarchyParams::default()).expect("graph");
    let params = PlannerParams {
        max_rounds: 1,
        ..Default::default()
    };
    let mut pl = Planner::new(&space, &g, &th, &object, params).expect("pl");
    let variants: Vec<(&str, RealiseParams)> = vec![
        ("default", RealiseParams::default()),
        (
            "no pen",
            RealiseParams {
                penetration_weight: 0.0,
                normal_weight: 0.0,
                iterations: 100,
                ..Default::default()
            },
        ),
        (
            "direct",
            RealiseParams {
                approach: 0.0,
                ..Default::default()
            },
        ),
        (
            "appr 30/3",
            RealiseParams {
                approach: 0.03,
                approach_steps: 3,
                ..Default::default()
            },
        ),
        (
            "no normals",
            RealiseParams {
                normal_weight: 0.0,
                ..Default::default()
            },
        ),
        (
            "pen 0.5",
            RealiseParams {
                penetration_weight: 0.5,
                ..Default::default()
            },
        ),
    ];
    let realisers: Vec<Realiser> = variants
        .iter()
        .map(|(_, p)| {
            Realiser::new(th.hand(), th.collision(), *p, AcceptParams::default()).expect("r")
        })
        .collect();
    for seed in 0..12 {
        let o = pl
            .plan(&mut rand_chacha::ChaCha8Rng::seed_from_u64(seed))
            .expect("plan");
        if o.q <= 0.0 {
            println!("seed {seed}: unstable plan");
            continue;
        }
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
        print!("seed {seed} residual {:.3}:", o.residual);
        // One realisation from `start` and its verdict.
        let run = |r: &Realiser, start: &[f64]| {
            let x = r
                .realise(th.hand(), &object, &targets, start)
                .expect("realise");
            let v = r.judge(
                th.hand(),
                th.collision(),
                &object,
                &targets,
                &x,
                1.0 / object.extent(),
            );
            (x, v)
        };
        let mm = |e: &[f64]| e.iter().map(|e| (e * 1e3).round()).collect::<Vec<_>>();
        let verdict = |v: &hand_kin::realise::Verdict| {
            v.failure
                .as_ref()
                .map_or("ok".to_string(), |f| f.category().to_string())
        };
        let mut staged = q0.clone();
        for (vi, ((name, _), r)) in variants.iter().zip(&realisers).enumerate() {
            let (x, v) = run(r, &q0);
            print!(
                " | {name}: {:?} mm, {} it, {}",
                mm(&x.position_errors),
                x.iterations,
                verdict(&v)
            );
            if vi == 1 {
                // Which links the pads' placement without the penetration term puts inside.
                staged = x.q.clone();
                let m = v.measured.as_ref();
                let link = |l: Option<usize>| l.map(|l| th.hand().kin().links()[l].clone());
                print!(
                    " [{:?}; deepest body {:?} {:.1} mm, tip {:?} {:.1} mm]",
                    v.failure.as_ref().map(|f| f.to_string()),
                    link(m.and_then(|m| m.penetration.link)),
                    m.map_or(f64::NAN, |m| m.penetration.depth * 1e3),
                    link(m.and_then(|m| m.tip_penetration.link)),
                    m.map_or(f64::NAN, |m| m.tip_penetration.depth * 1e3)
                );
            }
        }
        // From the no-penetration result, the penetration term switched on in stages.
        for (name, r) in [("staged 0.5", &realisers[5]), ("staged 4", &realisers[0])] {
            let (x, v) = run(r, &staged);
            print!(
                " | {name}: {:?} mm, {}",
                mm(&x.position_errors),
                verdict(&v)
            );
            staged = x.q.clone();
        }
        println!();
    }
}
