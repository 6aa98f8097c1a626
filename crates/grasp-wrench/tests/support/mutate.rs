//! Mutations of real inputs for the hostile-input suites (`tests/hostile.rs` of each crate,
//! which include this file with `#[path]`): byte flips, deletions, truncations and the
//! insertion of hostile tokens (huge, negative, non-finite numbers, counts that overflow)
//! at random places. `PROPTEST_CASES=100000 PROPTEST_RNG_SEED=7 cargo test --release --test hostile` is the
//! longer run; CI runs the default number of cases.

use proptest::prelude::*;

/// Tokens that have broken readers before: overflowing counts, non-finite and huge values,
/// negative indices, separators.
pub const TOKENS: &[&str] = &[
    "nan",
    "-nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e-320",
    "0",
    "-1",
    "-5",
    "4294967295",
    "4294967296",
    "18446744073709551615",
    "99999999999",
    " ",
    "\n",
    "\0",
    "\u{feff}",
    ",",
    "/",
    "#",
    "e",
    "1.5.5",
];

/// One edit of a byte string.
#[derive(Debug, Clone)]
pub enum Edit {
    /// Replace the byte at a (relative) position.
    Flip(usize, u8),
    /// Delete `n` bytes at a position.
    Delete(usize, usize),
    /// Insert a hostile token at a position.
    Token(usize, usize),
    /// Replace the number starting at or after a position by a hostile token.
    Number(usize, usize),
    /// Cut the input at a position.
    Truncate(usize),
}

/// Up to `max` edits.
pub fn edits(max: usize) -> impl Strategy<Value = Vec<Edit>> {
    let edit = prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(p, b)| Edit::Flip(p, b)),
        (any::<usize>(), 1usize..16).prop_map(|(p, n)| Edit::Delete(p, n)),
        (any::<usize>(), 0..TOKENS.len()).prop_map(|(p, t)| Edit::Token(p, t)),
        (any::<usize>(), 0..TOKENS.len()).prop_map(|(p, t)| Edit::Number(p, t)),
        any::<usize>().prop_map(Edit::Truncate),
    ];
    proptest::collection::vec(edit, 1..=max)
}

/// `base` with `edits` applied (positions taken modulo the current length).
pub fn apply(base: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut b = base.to_vec();
    for e in edits {
        let n = b.len().max(1);
        match *e {
            Edit::Flip(p, x) => {
                if !b.is_empty() {
                    b[p % n] = x;
                }
            }
            Edit::Delete(p, k) => {
                let p = p % n;
                let end = (p + k).min(b.len());
                if p < end {
                    b.drain(p..end);
                }
            }
            Edit::Token(p, t) => {
                let p = p % (b.len() + 1);
                b.splice(p..p, TOKENS[t].bytes());
            }
            Edit::Number(p, t) => {
                let p = p % n;
                if let Some(s) = (p..b.len()).find(|&i| b[i].is_ascii_digit()) {
                    let mut e = s;
                    while e < b.len() && (b[e].is_ascii_digit() || b[e] == b'.') {
                        e += 1;
                    }
                    b.splice(s..e, TOKENS[t].bytes());
                }
            }
            Edit::Truncate(p) => b.truncate(p % n),
        }
    }
    b
}
