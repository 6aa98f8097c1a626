//! Q̃µ against an independent reference: scipy's `ConvexHull` (Qhull), via `qhull_reference.py`.
//!
//! Skips with a message when python3 with numpy and scipy is missing, unless
//! `GRASP_REQUIRE_QHULL=1` (set in CI), where a missing reference fails the test.

use grasp_wrench::sampling::sample_generic_set;
use grasp_wrench::{Evaluator, QualityParams, WrenchSpace};
use std::io::Write;
use std::process::{Command, Stdio};

fn reference_available() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import numpy, scipy.spatial"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if !ok {
        if std::env::var("GRASP_REQUIRE_QHULL").as_deref() == Ok("1") {
            panic!("GRASP_REQUIRE_QHULL=1 but python3 with numpy and scipy is not available");
        }
        eprintln!(
            "skipping the Qhull comparison: python3 with numpy and scipy is not available (pip install numpy scipy)"
        );
    }
    ok
}

#[test]
fn signed_quality_agrees_with_qhull_to_1e9() {
    if !reference_available() {
        return;
    }
    let mut sets: Vec<WrenchSpace> = Vec::new();
    for (seed, m, edges, mu) in [
        (1, 3, 8, 0.2),
        (2, 3, 8, 0.5),
        (3, 3, 8, 1.0),
        (4, 4, 8, 0.6),
        (5, 3, 16, 0.5),
        (6, 5, 6, 1.5),
        (7, 3, 3, 2.0),
    ] {
        for g in sample_generic_set(seed, 300, m, 2.0) {
            let p = QualityParams {
                mu,
                edges,
                torque_scale: 1.0,
            };
            sets.push(WrenchSpace::from_grasp(&g, &p).unwrap());
        }
    }
    // Torque scaling changes the geometry: include it too.
    for g in sample_generic_set(8, 200, 3, 2.0) {
        sets.push(
            WrenchSpace::from_grasp(
                &g,
                &QualityParams {
                    mu: 1.0,
                    edges: 8,
                    torque_scale: 0.3,
                },
            )
            .unwrap(),
        );
    }
    let mut input = String::new();
    for w in &sets {
        let pts: Vec<Vec<f64>> = w.points().iter().map(|p| p.to_vec()).collect();
        input.push_str(&serde_json::json!({ "points": pts }).to_string());
        input.push('\n');
    }
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/qhull_reference.py");
    let mut child = Command::new("python3")
        .arg(script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("python3 runs");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "reference script failed");
    let text = String::from_utf8(out.stdout).unwrap();
    let mut ev = Evaluator::new();
    let (mut compared, mut closed, mut worst) = (0, 0, 0.0f64);
    for (w, line) in sets.iter().zip(text.lines()) {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let Some(reference) = v["q_signed"].as_f64() else {
            continue;
        };
        let ours = ev.analyse_of(w);
        let err = (ours.q_signed - reference).abs();
        worst = worst.max(err);
        assert!(err <= 1e-9, "Q̃ {} vs Qhull {}", ours.q_signed, reference);
        let q_ref = reference.max(0.0);
        assert!((ours.q - q_ref).abs() <= 1e-9);
        assert!((ev.q_of(w) - q_ref).abs() <= 1e-9, "fast path disagrees");
        compared += 1;
        if reference > 0.0 {
            closed += 1;
        }
    }
    assert_eq!(compared, sets.len(), "Qhull answered for every set");
    assert!(
        closed > 100,
        "the sample holds force-closed grasps ({closed})"
    );
    eprintln!(
        "compared {compared} wrench sets ({closed} force-closed) with Qhull; worst |ΔQ̃| = {worst:.2e}"
    );
}
