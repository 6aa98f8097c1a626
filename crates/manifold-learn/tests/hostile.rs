//! Hostile input through manifold-learn's public API: mutated heuristic and memory files, and
//! random, degenerate and extreme training sets and parameters for EM, BIC selection, Gaussian
//! mixture regression and the forest. Each call returns a value that passes its own checks (finite
//! parameters, weights summing to one, finite predictions) or a typed error — never a panic.
//! Longer run: `PROPTEST_CASES=100000 PROPTEST_RNG_SEED=7 cargo test --release -p manifold-learn
//! --test hostile`.

#[path = "../../grasp-wrench/tests/support/seeded.rs"]
mod seeded;

#[path = "../../grasp-wrench/tests/support/mutate.rs"]
mod mutate;

#[path = "../../grasp-wrench/tests/support/values.rs"]
mod values;

use hand_kin::Hand;
use hand_kin::collision::CollisionModel;
use manifold_learn::forest::Scratch;
use manifold_learn::gmm::select::SelectParams;
use manifold_learn::gmm::{EmParams, Gmr, select_bic};
use manifold_learn::heuristic::code_of_config;
use manifold_learn::{Forest, ForestParams, Gmm, Heuristic, Memory, Samples};
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicUsize, Ordering};
use values::{finite, value};

fn sdh() -> &'static Hand {
    static H: OnceLock<Hand> = OnceLock::new();
    H.get_or_init(|| {
        let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/hands/sdh");
        Hand::load(&d.join("sdh.urdf"), &d.join("sdh.ron")).unwrap()
    })
}

fn tmp() -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let d = std::env::temp_dir().join(format!("manifold-learn-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(format!("{}.json", N.fetch_add(1, Ordering::Relaxed)))
}

/// A small trained heuristic and memory of the SDH, as file bytes.
fn files() -> &'static (Vec<u8>, Vec<u8>) {
    static F: OnceLock<(Vec<u8>, Vec<u8>)> = OnceLock::new();
    F.get_or_init(|| {
        let hand = sdh();
        let col = CollisionModel::new(hand.kin()).unwrap();
        let mut m = Memory::bootstrap(hand, &col, 200, 5).unwrap();
        let q = m.manifold.row(7).to_vec();
        m.add_experience(&q).unwrap();
        let params = ForestParams {
            trees: 3,
            ..ForestParams::default()
        };
        let h = Heuristic::train(hand, &m.manifold, &params).unwrap();
        let (hp, mp) = (tmp(), tmp());
        h.save(&hp, hand).unwrap();
        m.save(&mp, hand).unwrap();
        (std::fs::read(&hp).unwrap(), std::fs::read(&mp).unwrap())
    })
}

fn mid_config(hand: &Hand) -> Vec<f64> {
    hand.kin()
        .dofs()
        .iter()
        .map(|d| 0.5 * (d.lower + d.upper))
        .collect()
}

/// `base` with `edits` applied, written to a fresh temporary file.
fn mutated_file(base: &[u8], edits: &[mutate::Edit]) -> PathBuf {
    let p = tmp();
    std::fs::write(&p, mutate::apply(base, edits)).unwrap();
    p
}

/// A training set of dimension 1…4: up to 40 rows, each drawn or a copy of an earlier one
/// (duplicates make degenerate covariances).
fn data() -> impl Strategy<Value = (usize, Vec<Vec<f64>>)> {
    (1usize..5).prop_flat_map(|d| {
        (
            Just(d),
            proptest::collection::vec(
                (
                    proptest::collection::vec(value(), d),
                    any::<bool>(),
                    any::<usize>(),
                ),
                0..40,
            ),
        )
            .prop_map(|(d, rows)| {
                let mut out: Vec<Vec<f64>> = Vec::new();
                for (r, copy, i) in rows {
                    if copy && !out.is_empty() {
                        let c = out[i % out.len()].clone();
                        out.push(c);
                    } else {
                        out.push(r);
                    }
                }
                (d, out)
            })
    })
}

/// A fitted mixture must be a valid one: finite parameters, weights summing to one, and finite
/// log densities and regressions at its own training points.
fn check_gmm(g: &Gmm, s: &Samples) {
    assert!(finite(g.weights()), "weights {:?}", g.weights());
    assert!((g.weights().iter().sum::<f64>() - 1.0).abs() < 1e-9);
    for k in 0..g.components() {
        assert!(finite(g.mean(k)) && finite(g.covariance(k)));
    }
    for x in s.rows().take(5) {
        if let Ok(l) = g.log_pdf(x) {
            assert!(!l.is_nan(), "log pdf NaN at {x:?}");
        }
    }
    if g.dim() >= 2 {
        if let Ok(r) = Gmr::new(g, &[0]) {
            for x in s.rows().take(5) {
                if let Ok(p) = r.predict(&x[..1]) {
                    assert!(finite(&p.mean), "GMR mean {:?} at {x:?}", p.mean);
                    assert!(finite(&p.covariance));
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(seeded::config(128))]

    #[test]
    fn mutated_heuristic_files(edits in mutate::edits(4)) {
        let hand = sdh();
        let p = mutated_file(&files().0, &edits);
        if let Ok(h) = Heuristic::load(&p, hand) {
            let code = code_of_config(hand, &mid_config(hand)).unwrap();
            let mut input = vec![0.0; h.input_len()];
            let n = input.len().min(code.len());
            input[h.input_len() - n..].copy_from_slice(&code[..n]);
            let mut config = vec![0.0; h.dofs()];
            if let Ok(lp) = h.query_into(&input, &mut config, &mut Scratch::default()) {
                assert!(!lp.is_nan(), "log density NaN");
                assert!(finite(&config), "configuration {config:?}");
            }
        }
        let _ = std::fs::remove_file(&p);
    }

    #[test]
    fn mutated_memory_files(edits in mutate::edits(4)) {
        let hand = sdh();
        let p = mutated_file(&files().1, &edits);
        if let Ok(m) = Memory::load(&p, hand) {
            assert_eq!(m.manifold.dim(), hand.dof_count());
            assert!(!m.manifold.is_empty());
            for q in m.manifold.rows().chain(m.experiences.rows()) {
                assert!(finite(q), "configuration {q:?}");
            }
        }
        let _ = std::fs::remove_file(&p);
    }

    #[test]
    fn em_and_selection_on_hostile_sets(
        (d, rows) in data(),
        k in 0usize..6,
        reg in prop_oneof![Just(0.0), Just(-1.0), Just(f64::NAN), Just(1e300), Just(1e-6), 1e-9..1.0f64],
        tol in prop_oneof![Just(0.0), Just(-1.0), Just(f64::NAN), Just(1e-3)],
        iters in 0usize..30,
        seed in any::<u64>(),
    ) {
        let Ok(s) = Samples::from_rows(d, &rows) else {
            return Ok(());
        };
        let params = EmParams {
            components: k,
            max_iter: iters,
            tol,
            reg_covar: reg,
            kmeans_iter: iters,
            seed,
        };
        if let Ok(fit) = Gmm::fit(&s, &params) {
            prop_assert!(!fit.report.mean_log_likelihood.is_nan());
            check_gmm(&fit.gmm, &s);
        }
        let select = SelectParams {
            max_components: k,
            patience: Some(2),
        };
        if let Ok(sel) = select_bic(&s, &select, &params) {
            prop_assert!(!sel.best.report.bic.is_nan());
            check_gmm(&sel.best.gmm, &s);
        }
    }

    #[test]
    fn mixtures_from_hostile_parts(
        d in 1usize..4,
        weights in proptest::collection::vec(value(), 0..4),
        means in proptest::collection::vec(value(), 0..16),
        covs in proptest::collection::vec(value(), 0..64),
        x in proptest::collection::vec(value(), 0..5),
    ) {
        if let Ok(g) = Gmm::new(d, weights, means, covs) {
            let s = Samples::from_rows(d, &[vec![0.0; d]]).unwrap();
            check_gmm(&g, &s);
            if let Ok(l) = g.log_pdf(&x) {
                prop_assert!(!l.is_nan());
            }
        }
    }

    #[test]
    fn forests_on_hostile_sets(
        (d, rows) in data(),
        out in 1usize..4,
        trees in 0usize..4,
        min_leaf in 0usize..4,
        ridge in prop_oneof![Just(0.0), Just(-1.0), Just(f64::NAN), Just(1e-6)],
        query in proptest::collection::vec(value(), 0..5),
    ) {
        let Ok(x) = Samples::from_rows(d, &rows) else {
            return Ok(());
        };
        let ys: Vec<Vec<f64>> = rows
            .iter()
            .map(|r| (0..out).map(|j| r[j % d] * (j + 1) as f64).collect())
            .collect();
        let Ok(y) = Samples::from_rows(out, &ys) else {
            return Ok(());
        };
        let params = ForestParams {
            trees,
            min_leaf,
            ridge,
            ..ForestParams::default()
        };
        if let Ok(f) = Forest::fit(&x, &y, &params) {
            for r in rows.iter().take(5).chain([&query]) {
                if let Ok((m, lp)) = f.query(r) {
                    prop_assert!(finite(&m), "forest mean {m:?} at {r:?}");
                    prop_assert!(!lp.is_nan());
                }
            }
        }
    }
}
