use grasp_wrench::closure::{MinNorm, min_norm_point};
use grasp_wrench::hull::HullWorkspace;
use grasp_wrench::{QualityParams, WrenchSpace, sampling::sample_generic_set};
use std::time::Instant;
fn main() {
    let grasps = sample_generic_set(1, 20000, 3, 2.0);
    let p = QualityParams::with_mu(0.5);
    let ws: Vec<WrenchSpace> = grasps
        .iter()
        .map(|g| WrenchSpace::from_grasp(g, &p).unwrap())
        .collect();
    let (mut sep, mut near, mut unsure) = (0, 0, 0);
    let t = Instant::now();
    for w in &ws {
        let pts: Vec<[f64; 6]> = w.points().to_vec();
        match min_norm_point(&pts, 1e-10 * w.scale()) {
            MinNorm::Separated => sep += 1,
            MinNorm::NearOrigin => near += 1,
            MinNorm::Unsure => unsure += 1,
        }
    }
    println!(
        "wolfe: sep {sep} near {near} unsure {unsure} in {:?}",
        t.elapsed()
    );
    let mut h = HullWorkspace::new();
    let t = Instant::now();
    let mut facets = 0;
    let mut created = 0;
    for w in ws.iter().take(2000) {
        h.compute(w.points(), 6, w.scale()).unwrap();
        facets += h.facet_count();
        created += h.facets_created();
    }
    let t2 = Instant::now();
    let mut qsum = 0.0;
    let mut cnt = 0;
    for w in ws.iter() {
        let pts: Vec<[f64; 6]> = w.points().to_vec();
        if min_norm_point(&pts, 1e-10 * w.scale()) != MinNorm::Separated {
            qsum += h
                .min_offset_if_inside(w.points(), 6, w.scale())
                .unwrap()
                .max(0.0);
            cnt += 1;
        }
    }
    println!(
        "early: {cnt} hulls, {:?} per hull, created {} (sum q {qsum})",
        t2.elapsed() / cnt,
        h.facets_created()
    );
    println!(
        "hull: created {} mean facets {} time {:?} per hull",
        created as f64 / 2000.0,
        facets as f64 / 2000.0,
        t.elapsed() / 2000
    );
}
#[allow(dead_code)]
fn unused() {}
