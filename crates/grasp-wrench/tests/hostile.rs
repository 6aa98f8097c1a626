//! Hostile input through the public API: mutated grasp records (the JSON lines of
//! `grasp quality`) and random, degenerate and extreme parameters. Every call returns a value
//! or a typed error — no panic, no NaN quality. Longer run:
//! `PROPTEST_CASES=100000 PROPTEST_RNG_SEED=7 cargo test --release -p grasp-wrench --test hostile`.

#[path = "support/seeded.rs"]
mod seeded;

#[path = "support/mutate.rs"]
mod mutate;

use grasp_wrench::critical::MuGrid;
use grasp_wrench::record::GraspRecord;
use grasp_wrench::{Evaluator, QualityParams, SensitivityParams};
use proptest::prelude::*;

const LINES: &[&str] = &[
    r#"{"contacts": [[1,0,0],[-0.5,0.8660254037844386,0],[-0.5,-0.8660254037844386,0]], "normals": [[-1,0,0],[0.5,-0.8660254037844386,0],[0.5,0.8660254037844386,0]], "com": [0,0,0]}"#,
    r#"{"contacts": [[1,0,0],[-1,0,0]], "normals": [[-1,0,0],[1,0,0]], "tangents": [[[0,1,0],[0,0,1]],[[0,1,0],[0,0,1]]]}"#,
    r#"{"contacts": [[0.1,0.2,0.3],[0.4,0.5,0.6],[0.7,0.8,0.9],[1,1,1]], "normals": [[1,0,0],[0,1,0],[0,0,1],[-1,-1,-1]], "com": [0.5,0.5,0.5]}"#,
];

fn evaluate_all(line: &[u8], p: &QualityParams) {
    let Ok(text) = std::str::from_utf8(line) else {
        return;
    };
    let Ok(g) = GraspRecord::parse(text) else {
        return;
    };
    let mut ev = Evaluator::new();
    if let Ok(q) = ev.q(&g, p) {
        assert!(q.is_finite() && q >= 0.0, "q = {q} for {text}");
    }
    if let Ok(r) = ev.analyse(&g, p) {
        assert!(r.q_signed.is_finite(), "{text}");
    }
    let _ = ev.force_closure(&g, p);
    let sp = SensitivityParams {
        a: 0.1,
        b: 1.0,
        n: 4,
    };
    let _ = ev.sensitivity(&g, p, &sp);
    let grid = MuGrid::new(0.25, 1.0).unwrap();
    let _ = ev.critical_mu(&g, p, &grid);
}

proptest! {
    #![proptest_config(seeded::config(256))]

    #[test]
    fn mutated_grasp_records(which in 0..LINES.len(), edits in mutate::edits(6)) {
        let line = mutate::apply(LINES[which].as_bytes(), &edits);
        evaluate_all(&line, &QualityParams::default());
    }

    #[test]
    fn extreme_parameters(
        mu in prop_oneof![Just(f64::NAN), Just(-1.0), Just(0.0), Just(1e-300), Just(1e101), 0.0..5.0f64],
        edges in prop_oneof![Just(0usize), Just(1), Just(2), Just(64), Just(65), Just(usize::MAX), 3usize..16],
        torque in prop_oneof![Just(f64::NAN), Just(0.0), Just(-1.0), Just(f64::INFINITY), Just(1e300), 0.1..10.0f64],
        step in prop_oneof![Just(0.0), Just(f64::NAN), Just(1e-9), 0.01..1.0f64],
        which in 0..LINES.len(),
    ) {
        let p = QualityParams { mu, edges, torque_scale: torque };
        evaluate_all(LINES[which].as_bytes(), &p);
        if let Ok(grid) = MuGrid::new(step, 1.0) {
            let g = GraspRecord::parse(LINES[which]).unwrap();
            let _ = Evaluator::new().critical_mu(&g, &p, &grid);
        }
    }
}

/// Found by `mutated_grasp_records` (seed 7): one contact 4.3·10⁹ m out made the hull's
/// nearest-facet-first expansion cycle on rounding, creating facets until memory ran out. The
/// construction now gives up past the upper-bound-theorem facet count (and the evaluator retries
/// on joggled points), so every call returns.
#[test]
fn wildly_scaled_contacts_terminate() {
    let text = r#"{"contacts": [[0.1,0.2,0.3],[0.4,0.5,4294967295],[0.7,0.8,0.9],[1,1,1]], "normals": [[1,0,0],[0,1,0],[0,0,1],[-1,-1,-1]], "com": [0.5,0.5,0.5]}"#;
    evaluate_all(text.as_bytes(), &QualityParams::default());
}
