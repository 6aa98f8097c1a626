//! EM against an independent reference: scikit-learn's `GaussianMixture(covariance_type="full")`
//! from the same start, via `sklearn_gmm.py`.
//!
//! Skips with a message when python3 with scikit-learn is missing, unless
//! `GRASP_REQUIRE_SKLEARN=1` (set in CI), where a missing reference fails the test.

use manifold_learn::Samples;
use manifold_learn::gmm::{EmParams, Gmm};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::io::Write;
use std::process::{Command, Stdio};

fn reference_available() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import numpy, sklearn.mixture"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if !ok {
        if std::env::var("GRASP_REQUIRE_SKLEARN").as_deref() == Ok("1") {
            panic!("GRASP_REQUIRE_SKLEARN=1 but python3 with scikit-learn is not available");
        }
        eprintln!(
            "skipping the scikit-learn comparison: python3 with scikit-learn is not available (pip install scikit-learn)"
        );
    }
    ok
}

/// Three overlapping anisotropic clusters in 4-D, drawn from a known mixture.
fn data(n: usize, seed: u64) -> Samples {
    let truth = Gmm::new(
        4,
        vec![0.5, 0.3, 0.2],
        vec![
            0.0, 0.0, 0.0, 0.0, //
            1.5, -1.0, 0.5, 0.0, //
            -1.0, 1.0, 1.0, 2.0,
        ],
        [
            [
                [1.0, 0.3, 0.0, 0.1],
                [0.3, 0.5, 0.1, 0.0],
                [0.0, 0.1, 0.8, 0.2],
                [0.1, 0.0, 0.2, 0.4],
            ],
            [
                [0.3, -0.1, 0.0, 0.0],
                [-0.1, 0.6, 0.0, 0.0],
                [0.0, 0.0, 0.2, 0.05],
                [0.0, 0.0, 0.05, 0.3],
            ],
            [
                [0.5, 0.0, 0.2, 0.0],
                [0.0, 0.5, 0.0, 0.0],
                [0.2, 0.0, 0.5, 0.0],
                [0.0, 0.0, 0.0, 0.1],
            ],
        ]
        .iter()
        .flatten()
        .flatten()
        .copied()
        .collect(),
    )
    .unwrap();
    truth.sample(n, &mut ChaCha8Rng::seed_from_u64(seed))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

#[test]
fn em_agrees_with_scikit_learn_from_the_same_start() {
    if !reference_available() {
        return;
    }
    for (k, iters, seed) in [(3, 25, 1), (5, 15, 2), (1, 3, 3)] {
        let x = data(3000, seed);
        let params = EmParams {
            components: k,
            max_iter: iters,
            tol: 0.0,
            seed,
            ..EmParams::default()
        };
        let start = Gmm::kmeans_start(&x, &params).unwrap();
        let job = serde_json::json!({
            "dim": 4,
            "data": x.as_slice(),
            "weights": start.weights(),
            "means": (0..k).flat_map(|c| start.mean(c).to_vec()).collect::<Vec<_>>(),
            "covariances": (0..k).flat_map(|c| start.covariance(c).to_vec()).collect::<Vec<_>>(),
            "reg_covar": params.reg_covar,
            "max_iter": iters,
        });
        let fit = Gmm::fit_from(&x, start, &params).unwrap();
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/sklearn_gmm.py");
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
            .write_all(job.to_string().as_bytes())
            .unwrap();
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "reference script failed");
        let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let score = r["score"].as_f64().unwrap();
        let bic = r["bic"].as_f64().unwrap();
        assert_eq!(
            r["iterations"].as_u64().unwrap() as usize,
            fit.report.iterations
        );
        eprintln!(
            "k = {k}: mean log-likelihood {} vs scikit-learn {score} (rel {:.1e}); BIC {} vs {bic} (rel {:.1e})",
            fit.report.mean_log_likelihood,
            rel(fit.report.mean_log_likelihood, score),
            fit.report.bic,
            rel(fit.report.bic, bic)
        );
        assert!(rel(fit.report.mean_log_likelihood, score) < 1e-6);
        assert!(rel(fit.report.bic, bic) < 1e-6);
        assert!(rel(fit.gmm.mean_log_likelihood(&x).unwrap(), score) < 1e-6);
        let means = r["means"].as_array().unwrap();
        for c in 0..k {
            for j in 0..4 {
                let theirs = means[c * 4 + j].as_f64().unwrap();
                assert!((fit.gmm.mean(c)[j] - theirs).abs() < 1e-6, "mean {c},{j}");
            }
        }
        let covs = r["covariances"].as_array().unwrap();
        for c in 0..k {
            for ij in 0..16 {
                let theirs = covs[c * 16 + ij].as_f64().unwrap();
                assert!(
                    (fit.gmm.covariance(c)[ij] - theirs).abs() < 1e-6,
                    "cov {c},{ij}"
                );
            }
        }
    }
}
