//! The property suites' proptest configuration (included with `#[path]` by each crate's
//! `tests/hostile.rs`, grasp-wrench's `tests/properties.rs` and hfts's `tests/fuzz.rs`).
//!
//! CI runs a fixed seed and the suite's own number of cases, so a run is reproducible and a
//! failure reruns as it happened. `PROPTEST_CASES=N` asks for more cases and
//! `PROPTEST_RNG_SEED=S` for another seed (a longer exploration:
//! `PROPTEST_CASES=100000 PROPTEST_RNG_SEED=7 cargo test --release -p hand-kin --test hostile`).
//! Failing cases found are kept in the suite's `*.proptest-regressions` file, which is checked
//! in and rerun first.

use proptest::test_runner::{Config, RngSeed};

/// The seed every suite runs with unless `PROPTEST_RNG_SEED` is set.
pub const GATE_SEED: u64 = 2016;

/// `cases` cases (unless `PROPTEST_CASES` says otherwise) from the fixed seed (unless
/// `PROPTEST_RNG_SEED` says otherwise); every other setting as proptest's environment gives it.
pub fn config(cases: u32) -> Config {
    let mut c = Config::default();
    if std::env::var_os("PROPTEST_CASES").is_none() {
        c.cases = cases;
    }
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        c.rng_seed = RngSeed::Fixed(GATE_SEED);
    }
    c
}
