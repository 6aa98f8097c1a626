//! Median wall time of adaptive multilevel runs (4 coarsenings, 100 top faces, m = 3), one thread.
use grasp_mesh::optimize::random_faces;
use grasp_mesh::{Hierarchy, HierarchyParams, Mesh, Neighbourhood, PlanParams, multilevel};
use rand::SeedableRng;
use std::time::Instant;
fn main() {
    let path = std::env::args().nth(1).expect("mesh");
    let n: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(40);
    let (m, _) = Mesh::load(std::path::Path::new(&path)).unwrap();
    let h = Hierarchy::build(&m, &HierarchyParams::default()).unwrap();
    let params = PlanParams {
        neighbourhood: Neighbourhood::Adaptive,
        ..Default::default()
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut evals = 0;
    // Sum of θ and of the final faces: equal before and after a change that only prunes.
    let (mut theta_sum, mut face_sum) = (0.0, 0u64);
    let mut t: Vec<f64> = (0..n)
        .map(|_| {
            let init = random_faces(h.level(h.len() - 1), 3, &mut rng);
            let s = Instant::now();
            let r = std::hint::black_box(multilevel(&h, &init, &params).unwrap());
            evals += r.evaluations;
            theta_sum += r.theta;
            face_sum += r.faces.iter().map(|&f| f as u64).sum::<u64>();
            s.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    println!(
        "{}: {} faces, median {:.3} s, p25 {:.3}, p75 {:.3} over {n} runs, {:.0} evaluations per run, \
         Σθ {theta_sum:.12}, Σfaces {face_sum}",
        m.name(),
        m.face_count(),
        t[n / 2],
        t[n / 4],
        t[3 * n / 4],
        evals as f64 / n as f64
    );
}
