//! Hostile numbers for the property suites that draw values rather than mutate files
//! (manifold-learn's and adapt-ctl's `tests/hostile.rs`, which include this file with `#[path]`).

use proptest::prelude::*;

/// A value an input may hold: ordinary, zero, tiny, huge, large but plausible, or not finite.
pub fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -1.0..1.0f64,
        1 => Just(0.0),
        1 => Just(1e-300),
        1 => Just(1e300),
        1 => Just(-1e300),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => 1e6..1e7f64,
    ]
}

/// Whether every value is finite.
pub fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}
