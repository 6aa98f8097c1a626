//! Hostile input through adapt-ctl's public API: mutated stability-model files, grasp states
//! with extreme and non-finite values, quasi-static problems on degenerate contacts and out of
//! range friction and force limits, and object bodies from degenerate meshes and masses. Each
//! call returns a value that passes its own checks (finite forces, loads and likelihoods) or a
//! typed error — never a panic. Longer run: `PROPTEST_CASES=100000 PROPTEST_RNG_SEED=7 cargo
//! test --release -p adapt-ctl --test hostile`.

#[path = "../../grasp-wrench/tests/support/seeded.rs"]
mod seeded;

#[path = "../../grasp-wrench/tests/support/mutate.rs"]
mod mutate;

#[path = "../../grasp-wrench/tests/support/values.rs"]
mod values;

use adapt_ctl::Vector3;
use adapt_ctl::body::{Collision, ObjectBody};
use adapt_ctl::stability::{GraspState, StabilityModel, StabilityParams};
use adapt_ctl::statics::{Contact, least_forces, max_load};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use std::sync::OnceLock;
use values::{finite, value};

fn vec3() -> impl Strategy<Value = Vector3> {
    prop_oneof![
        4 => (-0.1..0.1f64, -0.1..0.1f64, -0.1..0.1f64).prop_map(|(x, y, z)| Vector3::new(x, y, z)),
        1 => (value(), value(), value()).prop_map(|(x, y, z)| Vector3::new(x, y, z)),
    ]
}

/// A plausible grasp state: stiffness around 1, rest lengths of a few centimetres, forces of a
/// newton or so; `stable` states hold less tangential load.
fn state<R: Rng>(rng: &mut R, stable: bool) -> GraspState {
    let t = if stable { 0.2 } else { 1.2 };
    GraspState {
        stiffness: [(); 3].map(|_| rng.random_range(0.5..1.5)),
        rest: [(); 3].map(|_| rng.random_range(0.03..0.06)),
        tactile: [0, 1, 2, 3, 4, 5].map(|i| {
            if i % 2 == 0 {
                rng.random_range(0.5..2.0)
            } else {
                rng.random_range(0.0..t)
            }
        }),
    }
}

/// A stability model fitted on synthetic states, and its JSON.
fn model() -> &'static (StabilityModel, String) {
    static M: OnceLock<(StabilityModel, String)> = OnceLock::new();
    M.get_or_init(|| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let stable: Vec<GraspState> = (0..200).map(|_| state(&mut rng, true)).collect();
        let unstable: Vec<GraspState> = (0..100).map(|_| state(&mut rng, false)).collect();
        let params = StabilityParams {
            max_components: 3,
            ..StabilityParams::default()
        };
        let (m, _) = StabilityModel::fit(&stable, &unstable, &params).unwrap();
        let json = m.to_json();
        (m, json)
    })
}

fn check_assessments(m: &StabilityModel, g: &GraspState) {
    if let Ok(a) = m.assess(g) {
        assert!(!a.log_likelihood.is_nan(), "log likelihood NaN for {g:?}");
        assert!(
            !a.mahalanobis.is_nan(),
            "Mahalanobis distance NaN for {g:?}"
        );
    }
    if let Ok(k) = m.adapt_stiffness(g) {
        assert!(finite(&k), "stiffness {k:?} for {g:?}");
    }
}

/// The box fixture's mesh.
fn box_mesh() -> &'static grasp_mesh::Mesh {
    static B: OnceLock<grasp_mesh::Mesh> = OnceLock::new();
    B.get_or_init(|| {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fixtures/objects/paper-d/box.obj");
        grasp_mesh::Mesh::load(&p).unwrap().0
    })
}

proptest! {
    #![proptest_config(seeded::config(128))]

    #[test]
    fn mutated_stability_models(edits in mutate::edits(4)) {
        let (good, json) = model();
        let bad = mutate::apply(json.as_bytes(), &edits);
        let Ok(text) = std::str::from_utf8(&bad) else {
            return Ok(());
        };
        if let Ok(m) = StabilityModel::from_json(text) {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
            for stable in [true, false] {
                check_assessments(&m, &state(&mut rng, stable));
            }
            prop_assert!(m.threshold().is_finite() || m.threshold() == f64::NEG_INFINITY);
        }
        prop_assert!(StabilityModel::from_json(json).unwrap().threshold() == good.threshold());
    }

    #[test]
    fn hostile_grasp_states(
        k in proptest::collection::vec(value(), 3),
        l in proptest::collection::vec(value(), 3),
        s in proptest::collection::vec(value(), 6),
    ) {
        let g = GraspState {
            stiffness: [k[0], k[1], k[2]],
            rest: [l[0], l[1], l[2]],
            tactile: [s[0], s[1], s[2], s[3], s[4], s[5]],
        };
        check_assessments(&model().0, &g);
    }

    #[test]
    fn statics_on_hostile_contacts(
        pts in proptest::collection::vec((vec3(), vec3()), 0..5),
        copy in any::<bool>(),
        mu in prop_oneof![Just(f64::NAN), Just(-1.0), Just(0.0), Just(1e-300), Just(1e300), 0.05..2.0f64],
        f_max in prop_oneof![Just(f64::NAN), Just(-1.0), Just(0.0), Just(f64::INFINITY), Just(1e300), 1.0..50.0f64],
        force in vec3(),
        torque in vec3(),
        dir in vec3(),
    ) {
        let mut contacts: Vec<Contact> = pts
            .iter()
            .map(|(p, n)| Contact { position: *p, normal: *n })
            .collect();
        if copy && !contacts.is_empty() {
            // Coincident contacts.
            contacts.push(contacts[0]);
        }
        if let Ok(Some(s)) = least_forces(&contacts, mu, f_max, force, torque) {
            prop_assert!(s.forces.iter().all(|f| f.iter().all(|x| x.is_finite())));
            prop_assert!(s.value.is_finite(), "Σ f_n = {}", s.value);
        }
        if let Ok(s) = max_load(&contacts, mu, f_max, dir, Vector3::zeros()) {
            prop_assert!(s.forces.iter().all(|f| f.iter().all(|x| x.is_finite())));
            prop_assert!(s.value.is_finite() && s.value >= 0.0, "load {}", s.value);
        }
    }

    #[test]
    fn bodies_from_hostile_meshes_and_masses(
        scale in prop_oneof![Just(1e-300), Just(1e-9), Just(1e-3), Just(1.0), Just(1e6), Just(1e150)],
        flat in any::<bool>(),
        mass in prop_oneof![Just(f64::NAN), Just(-1.0), Just(0.0), Just(1e-300), Just(1e300), 0.01..2.0f64],
    ) {
        let m = box_mesh();
        let t = m.transform();
        let vertices: Vec<[f64; 3]> = m
            .vertices()
            .iter()
            .map(|v| {
                let p = t.to_input(v);
                [p.x * scale, p.y * scale, if flat { 0.0 } else { p.z * scale }]
            })
            .collect();
        let Ok((mesh, _)) = grasp_mesh::Mesh::from_triangles("hostile", &vertices, m.faces()) else {
            return Ok(());
        };
        for b in [
            ObjectBody::with_mass(&mesh, mass, Collision::default()),
            ObjectBody::from_mesh(&mesh, mass, Collision::default()),
        ]
        .into_iter()
        .flatten()
        {
            prop_assert!(b.mass().is_finite() && b.mass() > 0.0, "mass {}", b.mass());
            prop_assert!(b.volume().is_finite() && b.volume() > 0.0);
            let c = b.centre_of_mass();
            prop_assert!(c.iter().all(|x| x.is_finite()));
            let i = b.principal_inertia();
            prop_assert!(i.iter().all(|x| x.is_finite() && *x >= 0.0), "inertia {i:?}");
        }
    }
}

proptest! {
    #![proptest_config(seeded::config(48))]

    /// Forces, base accelerations and added masses of any size: a step either errors or leaves
    /// every state finite.
    #[test]
    fn simulation_under_hostile_forces(
        forces in proptest::collection::vec(vec3(), 3),
        accel in vec3(),
        scale in prop_oneof![Just(1.0), Just(1e3), Just(1e6), Just(1e12)],
        added in prop_oneof![Just(f64::NAN), Just(-1.0), Just(0.0), Just(0.5), Just(1e300), Just(f64::INFINITY)],
        steps in 1usize..20,
    ) {
        let b = ObjectBody::with_mass(box_mesh(), 0.2, Collision::ConvexHull).unwrap();
        let tips = [
            Vector3::new(-0.05, -0.02, 0.08),
            Vector3::new(-0.05, 0.02, 0.08),
            Vector3::new(0.05, 0.0, 0.08),
        ];
        let mut sim = adapt_ctl::sim::Sim::new(&b, &tips, &adapt_ctl::sim::SimParams::default()).unwrap();
        let _ = sim.set_added_mass(added);
        prop_assert!(sim.object_mass().is_finite());
        let f = [forces[0] * scale, forces[1] * scale, forces[2] * scale];
        for _ in 0..steps {
            if sim.step(&f, &(accel * scale)).is_err() {
                break;
            }
            let p = sim.object_pose();
            prop_assert!(p.translation.vector.iter().all(|x| x.is_finite()), "object at {p:?}");
            prop_assert!(sim.tip_positions().iter().all(|t| t.iter().all(|x| x.is_finite())));
        }
    }
}
