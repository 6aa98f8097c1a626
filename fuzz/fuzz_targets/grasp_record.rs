//! `grasp quality`'s JSON lines: a grasp that parses evaluates to a finite quality or a typed
//! error.
#![no_main]
use grasp_wrench::record::GraspRecord;
use grasp_wrench::{Evaluator, QualityParams};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(line) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(g) = GraspRecord::parse(line) {
        let mut ev = Evaluator::new();
        if let Ok(q) = ev.q(&g, &QualityParams::default()) {
            assert!(q.is_finite() && q >= 0.0);
        }
        let _ = ev.analyse(&g, &QualityParams::default());
    }
});
