//! `cargo run --release -p grasp-mesh --example plan_demo -- MESH`: hierarchy and 10 multilevel runs.
use grasp_mesh::optimize::{Neighbourhood, random_faces};
use grasp_mesh::{Hierarchy, HierarchyParams, Mesh, PlanParams, multilevel};
use rand::SeedableRng;
use std::time::Instant;

fn main() {
    let path = std::env::args().nth(1).expect("mesh path");
    let t = Instant::now();
    let (mesh, w) = Mesh::load(std::path::Path::new(&path)).unwrap();
    println!(
        "loaded {} faces in {:?}; warnings {:?}",
        mesh.face_count(),
        t.elapsed(),
        w
    );
    let t = Instant::now();
    let h = Hierarchy::build(&mesh, &HierarchyParams::default()).unwrap();
    println!("hierarchy {:?} in {:?}", h.face_counts(), t.elapsed());
    for nb in [Neighbourhood::Fixed(1), Neighbourhood::Adaptive] {
        let params = PlanParams {
            neighbourhood: nb,
            ..Default::default()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let t = Instant::now();
        let mut evals = 0;
        for _ in 0..10 {
            let init = random_faces(h.level(h.len() - 1), 3, &mut rng);
            let r = multilevel(&h, &init, &params).unwrap();
            evals += r.evaluations;
            println!(
                "q {:.4} R {:.3} θ {:.4} steps {:?} evals {}",
                r.q, r.reach, r.theta, r.steps_per_level, r.evaluations
            );
        }
        println!(
            "{nb:?}: {:?} per run, {} evals per run",
            t.elapsed() / 10,
            evals / 10
        );
    }
}
