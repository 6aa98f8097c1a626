//! adapt-ctl end to end on the box fixture with a hand-made three-fingertip grasp: physics
//! sanity, bad input, Θ's training, determinism whatever the thread count.

use adapt_ctl::body::{Collision, ObjectBody};
use adapt_ctl::stability::{StabilityModel, StabilityParams};
use adapt_ctl::train::{TrainParams, training_set};
use adapt_ctl::trial::*;
use adapt_ctl::{AdaptError, Vector3};
use hand_kin::reach::TableHand;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn box_body(grams: f64) -> ObjectBody {
    let (mesh, _) =
        grasp_mesh::Mesh::load(&root().join("fixtures/objects/paper-d/box.obj")).unwrap();
    ObjectBody::with_mass(&mesh, grams * 1e-3, Collision::default()).unwrap()
}

/// F1, F2 on the −x face, the thumb opposite.
fn pinch(body: &ObjectBody) -> Grasp {
    let s = |p: Vector3| body.closest_surface_point(&p);
    Grasp {
        contacts: [
            s(Vector3::new(-0.03, -0.02, 0.08)),
            s(Vector3::new(-0.03, 0.02, 0.08)),
            s(Vector3::new(0.03, 0.0, 0.08)),
        ],
        normals: [-Vector3::x(), -Vector3::x(), Vector3::x()],
    }
}

fn setup<'a>(
    body: &'a ObjectBody,
    grasp: Grasp,
    model: Option<&'a StabilityModel>,
) -> Setup<'a, TableHand> {
    Setup {
        body,
        grasp,
        model,
        gaiter: None,
        sim: Default::default(),
        impedance: Default::default(),
        tactile: Default::default(),
    }
}

#[test]
fn the_box_has_its_mass_properties() {
    let b = box_body(34.0);
    assert!((b.mass() - 0.034).abs() < 1e-9);
    // 60 × 95 × 150 mm with rounded edges.
    assert!(
        b.volume() > 0.8e-3 && b.volume() < 0.86e-3,
        "{}",
        b.volume()
    );
    let c = b.centre_of_mass();
    assert!(
        c.x.abs() < 1e-3 && c.y.abs() < 1e-3 && (c.z - 0.075).abs() < 2e-3,
        "{c:?}"
    );
    assert!(b.parts() >= 1);
}

#[test]
fn a_pinch_holds_the_empty_box_and_fails_when_filled() {
    let b = box_body(34.0);
    let s = setup(&b, pinch(&b), None);
    let hold = run_trial(
        &s,
        &Scenario::Hold {
            load: 0.0,
            duration: 1.0,
        },
        Method::None,
        &TrialParams::default(),
    )
    .unwrap();
    assert_eq!(hold.outcome, Outcome::Survived);
    assert!(hold.series.last().unwrap().offset < 0.005);
    let fill = run_trial(&s, &Scenario::fill(), Method::None, &TrialParams::default()).unwrap();
    assert_ne!(
        fill.outcome,
        Outcome::Survived,
        "400 g cannot be held at fixed stiffness"
    );
    // The quasi-static capacity bounds what the simulation held (both at µ and f_max).
    let held = (fill.object_mass + fill.added_mass) * 9.81;
    assert!(
        held <= fill.static_capacity * 1.05,
        "{held} N held vs {} N capacity",
        fill.static_capacity
    );
    // Deterministic (wall-time fields aside).
    let again = run_trial(&s, &Scenario::fill(), Method::None, &TrialParams::default()).unwrap();
    assert_eq!(
        (fill.outcome, &fill.series, fill.added_mass),
        (again.outcome, &again.series, again.added_mass)
    );
}

#[test]
fn bad_input_is_a_typed_error() {
    let (mesh, _) =
        grasp_mesh::Mesh::load(&root().join("fixtures/objects/paper-d/box.obj")).unwrap();
    assert!(matches!(
        ObjectBody::from_mesh(&mesh, 0.0, Collision::default()),
        Err(AdaptError::Param { .. })
    ));
    assert!(matches!(
        ObjectBody::from_mesh(&mesh, f64::NAN, Collision::default()),
        Err(AdaptError::Param { .. })
    ));
    // An open, flat mesh has no volume.
    let (flat, _) = grasp_mesh::Mesh::from_triangles(
        "flat",
        &[
            [0.0, 0.0, 0.0],
            [0.1, 0.0, 0.0],
            [0.1, 0.1, 0.0],
            [0.0, 0.1, 0.0],
        ],
        &[[0, 1, 2], [0, 2, 3]],
    )
    .unwrap();
    assert!(matches!(
        ObjectBody::from_mesh(&flat, 100.0, Collision::default()),
        Err(AdaptError::NoVolume { .. })
    ));
    let b = box_body(34.0);
    // All three fingertips on one face: no grasp holds against gravity.
    let mut one_side = pinch(&b);
    one_side.contacts[2] = b.closest_surface_point(&Vector3::new(-0.03, 0.0, 0.04));
    one_side.normals[2] = -Vector3::x();
    let s = setup(&b, one_side, None);
    assert!(matches!(
        run_trial(&s, &Scenario::fill(), Method::None, &TrialParams::default()),
        Err(AdaptError::DoesNotHold { .. })
    ));
    let s = setup(&b, pinch(&b), None);
    let bad_k = TrialParams {
        initial_stiffness: [0.0, 2.0, 2.0],
        ..Default::default()
    };
    assert!(matches!(
        run_trial(&s, &Scenario::fill(), Method::None, &bad_k),
        Err(AdaptError::Param { .. })
    ));
    let bad_sc = Scenario::Fill {
        rate: -1.0,
        max_added: 0.1,
    };
    assert!(run_trial(&s, &bad_sc, Method::None, &TrialParams::default()).is_err());
    // Adaptation without Θ cannot start.
    assert!(matches!(
        run_trial(&s, &Scenario::fill(), Method::Hfts, &TrialParams::default()),
        Err(AdaptError::CannotStart { .. })
    ));
    let mut nan = pinch(&b);
    nan.contacts[0].x = f64::NAN;
    let s = setup(&b, nan, None);
    assert!(run_trial(&s, &Scenario::fill(), Method::None, &TrialParams::default()).is_err());
    // The simulation refuses non-finite forces.
    let b2 = box_body(34.0);
    let g = pinch(&b2);
    let centres: [Vector3; 3] = std::array::from_fn(|i| g.contacts[i] + g.normals[i] * 0.012);
    let mut sim = adapt_ctl::sim::Sim::new(&b2, &centres, &Default::default()).unwrap();
    let nan = [
        Vector3::new(f64::NAN, 0.0, 0.0),
        Vector3::zeros(),
        Vector3::zeros(),
    ];
    assert!(sim.step(&nan, &Vector3::zeros()).is_err());
    assert!(sim.step(&[Vector3::zeros(); 3], &Vector3::zeros()).is_ok());
    assert!(StabilityModel::from_json("{}").is_err());
    assert!(StabilityModel::from_json("not json").is_err());
}

fn train(threads: usize) -> adapt_ctl::train::TrainingSet {
    let b = box_body(34.0);
    let g = pinch(&b);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        training_set::<TableHand>(
            &[(&b, vec![g])],
            &Default::default(),
            &Default::default(),
            &Default::default(),
            &TrainParams {
                trials: 8,
                seed: 3,
                ..Default::default()
            },
            || {},
        )
        .unwrap()
    })
}

#[test]
fn theta_is_trained_the_same_on_any_thread_count_and_adapts() {
    let one = train(1);
    let two = train(2);
    assert_eq!(one, two);
    assert!(
        one.stable.len() > 100 && !one.unstable.is_empty(),
        "{} / {}",
        one.stable.len(),
        one.unstable.len()
    );
    let (model, roc) =
        StabilityModel::fit(&one.stable, &one.unstable, &StabilityParams::default()).unwrap();
    assert!(roc.auc > 0.5, "AUC {}", roc.auc);
    assert!(roc.chosen.fpr <= 0.15 + 1e-12);
    let back = StabilityModel::from_json(&model.to_json()).unwrap();
    let a = model.assess(&one.stable[0]).unwrap();
    let b2 = back.assess(&one.stable[0]).unwrap();
    assert!((a.log_likelihood - b2.log_likelihood).abs() < 1e-9);
    // Stiffness adaptation runs (the baseline without gaiting targets uses Θ only).
    let b = box_body(34.0);
    let s = setup(&b, pinch(&b), Some(&model));
    let r = run_trial(
        &s,
        &Scenario::fill(),
        Method::Baseline,
        &TrialParams::default(),
    )
    .unwrap();
    assert!(r.assess_us > 0.0);
    let csv = series_csv(&r.series);
    assert!(csv.starts_with("t,k_x"));
    assert_eq!(csv.lines().count(), r.series.len() + 1);
    // The tactile columns are S's compressed readings, named as such, and carry them.
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "s_n_1").expect("s_n_1");
    assert_eq!(header[col + 1], "s_t_1");
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let s_n1: f64 = row[col].parse().unwrap();
    assert!((s_n1 - r.series[0].tactile[0]).abs() < 1e-4);
}
