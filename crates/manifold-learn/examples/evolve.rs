//! A small evolution with the SDH on rivella and box, printing what each generation did:
//! `cargo run --release -p manifold-learn --example evolve -- [generations] [N_i] [per_object]`.

use grasp_mesh::Mesh;
use hand_kin::Hand;
use manifold_learn::evolve::{Evolution, EvolveParams};
use std::path::Path;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let gens = args.first().copied().unwrap_or(3);
    let n_i = args.get(1).copied().unwrap_or(5000);
    let per = args.get(2).copied().unwrap_or(5);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let hand = Hand::load(
        &root.join("fixtures/hands/sdh/sdh.urdf"),
        &root.join("fixtures/hands/sdh/sdh.ron"),
    )?;
    let mut params = EvolveParams {
        per_object: per,
        max_attempts: 8 * per,
        ..EvolveParams::default()
    };
    params.dream.samples = n_i;
    let t = Instant::now();
    let mut evo = Evolution::start(hand, params)?;
    eprintln!("bootstrap + R: {:.1} s", t.elapsed().as_secs_f64());
    let mut objects = Vec::new();
    for name in ["rivella", "box", "ball"] {
        let (mesh, _) = Mesh::load(&root.join(format!("fixtures/objects/paper-d/{name}.obj")))?;
        objects.push(evo.prepare(name, &mesh)?);
    }
    for g in 0..gens {
        let t = Instant::now();
        for o in &objects {
            let ev = evo.evaluate(o, 16, 1000 + g as u64)?;
            let eps: Vec<f64> = ev.iter().map(|t| t.positioning_error * 1e3).collect();
            let acc = ev.iter().filter(|t| t.accepted).count();
            eprintln!(
                "gen {g} {}: ε median {:.1} mm, accepted {acc}/{}",
                o.name,
                grasp_wrench::stats::median(&eps).unwrap_or(f64::NAN),
                ev.len()
            );
        }
        let te = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let got = evo.gather(&objects[..2], 7)?;
        let tg = t.elapsed().as_secs_f64();
        let n: usize = got.iter().map(|v| v.len()).sum();
        let t = Instant::now();
        let d = evo.dream()?;
        eprintln!(
            "gen {g}: eval {te:.1} s; gathered {} experiences in {n} attempts, {tg:.1} s; dream {:.1} s (m = {}, |S_n| = {}) + retrain {:.1} s",
            d.record.experiences,
            d.record.seconds,
            d.record.components,
            d.record.new_samples,
            t.elapsed().as_secs_f64() - d.record.seconds
        );
    }
    Ok(())
}
