//! The 1 kHz loop's parts: Θ's assessment and decision (target ≤ 50 µs), the stiffness
//! regression, the controller's forces, one physics step, and one gaiting replan (F1 and F2,
//! target ≤ 1 ms) with our Allegro on the rivella fixture.

use adapt_ctl::body::{Collision, ObjectBody};
use adapt_ctl::gait::{GaitSettings, Gaiter};
use adapt_ctl::impedance::{Impedance, ImpedanceParams};
use adapt_ctl::plan::{holding_planner, paper_order, plan_holding};
use adapt_ctl::sim::{Sim, SimParams};
use adapt_ctl::stability::{StabilityModel, StabilityParams};
use adapt_ctl::train::{TrainParams, training_set};
use criterion::{Criterion, criterion_group, criterion_main};
use hand_kin::Hand;
use hand_kin::reach::{MeshPlan, TableHand, TableParams, prepare_mesh};
use std::hint::black_box;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    let (mesh, _) =
        grasp_mesh::Mesh::load(&root.join("fixtures/objects/paper-d/rivella.obj")).unwrap();
    let body = ObjectBody::with_mass(&mesh, 0.024, Collision::default()).unwrap();
    let hand = Hand::load(
        &root.join("fixtures/hands/allegro/allegro_right.urdf"),
        &root.join("fixtures/hands/allegro/allegro_right.ron"),
    )
    .unwrap();
    let order = paper_order(hand.desc()).unwrap();
    let radius = hand.desc().radius;
    let th = TableHand::build_parallel(
        hand,
        &TableParams {
            samples: 50_000,
            seed: 2016,
            ..Default::default()
        },
        || {},
    )
    .unwrap();
    let input = prepare_mesh(
        &th,
        radius,
        &mesh,
        &MeshPlan {
            points: 8000,
            tp: 10,
            subsample: MeshPlan::PAPER_E_SUBSAMPLE,
            seed: 2016,
        },
    )
    .unwrap();
    let sim_p = SimParams {
        tip_radius: radius,
        ..Default::default()
    };
    let imp = ImpedanceParams::default();
    let params = holding_planner(sim_p.friction, radius);
    let grasps = plan_holding(
        &input,
        &th,
        params,
        64,
        (2016, 0),
        order,
        &body,
        ((sim_p.friction, imp.max_force, sim_p.gravity), 1.0),
    )
    .unwrap()
    .grasps;
    let grasp = grasps.first().expect("a grasp on rivella").1;
    let set = training_set::<TableHand>(
        &[(&body, grasps.iter().take(4).map(|g| g.1).collect())],
        &sim_p,
        &imp,
        &Default::default(),
        &TrainParams {
            trials: 24,
            seed: 1,
            ..Default::default()
        },
        || {},
    )
    .unwrap();
    let (model, _) =
        StabilityModel::fit(&set.stable, &set.unstable, &StabilityParams::default()).unwrap();
    let state = set.unstable.first().copied().unwrap_or(set.stable[0]);
    c.bench_function(
        "assess (log-likelihood, nearest component, decision)",
        |b| b.iter(|| model.assess(black_box(&state)).unwrap()),
    );
    c.bench_function("stiffness regression E[K | L, S_t]", |b| {
        b.iter(|| model.adapt_stiffness(black_box(&state)).unwrap())
    });
    let centres: [adapt_ctl::Vector3; 3] =
        std::array::from_fn(|i| grasp.contacts[i] + grasp.normals[i] * radius);
    let ctl = Impedance::new(imp, [12.0, 2.0, 2.0], &centres).unwrap();
    let v = [adapt_ctl::Vector3::zeros(); 3];
    c.bench_function("impedance forces", |b| {
        b.iter(|| ctl.forces(black_box(&centres), &v, None))
    });
    // A closed loop holding the object (the step's cost depends on the contacts it keeps).
    let mut sim = Sim::new(&body, &centres, &sim_p).unwrap();
    c.bench_function(
        "controller + physics step (rapier, object + 3 fingertips, held)",
        |b| {
            b.iter(|| {
                let f = ctl.forces(&sim.tip_positions(), &sim.tip_velocities(), None);
                sim.step(black_box(&f), &adapt_ctl::Vector3::zeros())
                    .unwrap()
            })
        },
    );
    let gaiter = Gaiter::new(&input.graph, &th, order, GaitSettings::default()).unwrap();
    let cc = (grasp.contacts[0] + grasp.contacts[1] + grasp.contacts[2]) / 3.0;
    let l: [f64; 3] = std::array::from_fn(|i| (grasp.contacts[i] - cc).norm());
    let target = [l[0] * 0.9, l[1] * 1.1, l[2]];
    let mut g = c.benchmark_group("gaiting");
    g.sample_size(20);
    g.bench_function(
        "replan F1 and F2 (hfts Alg. 8 in Λ_Φ, the paper's scope)",
        |b| b.iter(|| gaiter.plan(black_box(&grasp.contacts), &target).unwrap()),
    );
    let wide = Gaiter::new(
        &input.graph,
        &th,
        order,
        GaitSettings {
            scope: hfts::gaiting::GaitScope::Hierarchy,
            ..GaitSettings::default()
        },
    )
    .unwrap();
    g.bench_function("replan F1 and F2 (hfts Alg. 8 through G_Φ, ours)", |b| {
        b.iter(|| wide.plan(black_box(&grasp.contacts), &target).unwrap())
    });
    let best_first = Gaiter::new(
        &input.graph,
        &th,
        order,
        GaitSettings {
            scope: hfts::gaiting::GaitScope::BestFirst,
            ..GaitSettings::default()
        },
    )
    .unwrap();
    g.bench_function(
        "replan F1 and F2 (hfts Alg. 8 best-first through G_Φ's tree, ours)",
        |b| {
            b.iter(|| {
                best_first
                    .plan(black_box(&grasp.contacts), &target)
                    .unwrap()
            })
        },
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
