//! Prints D(2) wrench sets as JSON lines with our Q̃ (for manual comparison with Qhull).
use grasp_wrench::{Evaluator, QualityParams, WrenchSpace, sampling::sample_generic_set};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(100);
    let mu: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.5);
    let grasps = sample_generic_set(7, n, 3, 2.0);
    let mut ev = Evaluator::new();
    let p = QualityParams::with_mu(mu);
    for g in &grasps {
        let w = WrenchSpace::from_grasp(g, &p).unwrap();
        let r = ev.analyse_of(&w);
        let pts: Vec<Vec<f64>> = w.points().iter().map(|p| p.to_vec()).collect();
        println!(
            "{{\"points\": {:?}, \"ours\": {}, \"q\": {}}}",
            pts, r.q_signed, r.q
        );
    }
}
