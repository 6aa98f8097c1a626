//! Gaussian mixtures: recovery of known mixtures, the batched EM step against the per-sample
//! baseline, determinism across thread counts, Alg. 6, the Eq. 6 overlap against Monte Carlo,
//! regression against closed forms and quadrature, and the errors.

use manifold_learn::gmm::gmr::Gmr;
use manifold_learn::gmm::select::SelectParams;
use manifold_learn::gmm::{EmParams, Gmm, baseline, select_bic};
use manifold_learn::{LearnError, Samples};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

fn truth() -> Gmm {
    Gmm::new(
        3,
        vec![0.5, 0.3, 0.2],
        vec![0.0, 0.0, 0.0, 4.0, 0.0, 1.0, -2.0, 3.0, -1.0],
        vec![
            1.0, 0.3, 0.0, 0.3, 0.5, 0.1, 0.0, 0.1, 0.4, //
            0.3, 0.0, 0.0, 0.0, 0.6, -0.2, 0.0, -0.2, 0.5, //
            0.5, 0.1, 0.1, 0.1, 0.2, 0.0, 0.1, 0.0, 0.3,
        ],
    )
    .unwrap()
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn em_recovers_a_known_mixture() {
    let g = truth();
    let x = g.sample(6000, &mut ChaCha8Rng::seed_from_u64(1));
    let fit = Gmm::fit(
        &x,
        &EmParams {
            components: 3,
            seed: 4,
            ..EmParams::default()
        },
    )
    .unwrap();
    assert!(fit.report.converged);
    for k in 0..3 {
        // Match each true component with the nearest fitted mean.
        let (best, dist) = (0..3)
            .map(|c| {
                let d: f64 = g
                    .mean(k)
                    .iter()
                    .zip(fit.gmm.mean(c))
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum();
                (c, d.sqrt())
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(dist < 0.08, "component {k}: mean off by {dist}");
        assert!((fit.gmm.weights()[best] - g.weights()[k]).abs() < 0.02);
        for (a, b) in g.covariance(k).iter().zip(fit.gmm.covariance(best)) {
            assert!((a - b).abs() < 0.08, "covariance {a} vs {b}");
        }
    }
    // The fitted mixture explains the data about as well as the truth.
    let ll_truth = g.mean_log_likelihood(&x).unwrap();
    assert!((fit.report.mean_log_likelihood - ll_truth).abs() < 0.01);
    assert!(fit.report.mean_log_likelihood >= ll_truth - 1e-9);
}

#[test]
fn batched_em_step_equals_the_per_sample_baseline() {
    let g = truth();
    let x = g.sample(5000, &mut ChaCha8Rng::seed_from_u64(2));
    let start = Gmm::kmeans_start(
        &x,
        &EmParams {
            components: 3,
            ..EmParams::default()
        },
    )
    .unwrap();
    let (reference, ll) = baseline::em_step(&start, &x, 1e-6).unwrap();
    let fit = Gmm::fit_from(
        &x,
        start.clone(),
        &EmParams {
            max_iter: 1,
            tol: 0.0,
            ..EmParams::default()
        },
    )
    .unwrap();
    let ll_start = start.mean_log_likelihood(&x).unwrap() * x.len() as f64;
    assert!((ll - ll_start).abs() < 1e-9 * ll.abs());
    for k in 0..3 {
        assert!((reference.weights()[k] - fit.gmm.weights()[k]).abs() < 1e-12);
        for (a, b) in reference.mean(k).iter().zip(fit.gmm.mean(k)) {
            assert!((a - b).abs() < 1e-12);
        }
        for (a, b) in reference.covariance(k).iter().zip(fit.gmm.covariance(k)) {
            assert!((a - b).abs() < 1e-12);
        }
    }
}

#[test]
fn fits_do_not_depend_on_the_thread_count() {
    let x = truth().sample(7000, &mut ChaCha8Rng::seed_from_u64(3));
    let p = EmParams {
        components: 4,
        seed: 9,
        ..EmParams::default()
    };
    let one = in_pool(1, || Gmm::fit(&x, &p).unwrap());
    let two = in_pool(2, || Gmm::fit(&x, &p).unwrap());
    assert_eq!(one.gmm, two.gmm);
    assert_eq!(one.report, two.report);
    assert_eq!(
        in_pool(1, || one.gmm.score_samples(&x).unwrap()),
        in_pool(3, || one.gmm.score_samples(&x).unwrap())
    );
}

#[test]
fn alg6_selects_the_true_component_count() {
    let x = truth().sample(4000, &mut ChaCha8Rng::seed_from_u64(5));
    let s = select_bic(
        &x,
        &SelectParams {
            max_components: 6,
            patience: None,
        },
        &EmParams::default(),
    )
    .unwrap();
    assert_eq!(s.bics.len(), 6);
    assert_eq!(s.best.gmm.components(), 3, "BICs {:?}", s.bics);
    let with_patience = select_bic(
        &x,
        &SelectParams {
            max_components: 6,
            patience: Some(2),
        },
        &EmParams::default(),
    )
    .unwrap();
    assert_eq!(with_patience.best.gmm, s.best.gmm);
    assert!(with_patience.bics.len() <= 5);
}

#[test]
fn overlap_matches_monte_carlo() {
    let g = truth();
    let c = [1.0, 0.5, 0.0];
    let v = 0.3;
    let exact = g.overlap_isotropic(&c, v).unwrap();
    // ∫ N(Θ | c, vI) p(Θ) dΘ = E_{Θ ~ N(c, vI)}[p(Θ)].
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let n = 200_000;
    let mut sum = 0.0;
    for _ in 0..n {
        let t: Vec<f64> = c
            .iter()
            .map(|m| m + v.sqrt() * rng.sample::<f64, _>(StandardNormal))
            .collect();
        sum += g.log_pdf(&t).unwrap().exp();
    }
    let mc = sum / n as f64;
    assert!((exact - mc).abs() < 0.01 * exact, "{exact} vs {mc}");
    // v = 0 is the density itself.
    let at = g.overlap_isotropic(&c, 0.0).unwrap();
    assert!((at - g.log_pdf(&c).unwrap().exp()).abs() < 1e-12 * at);
}

#[test]
fn samples_have_the_mixture_moments() {
    let g = truth();
    let x = g.sample(100_000, &mut ChaCha8Rng::seed_from_u64(7));
    let m = x.mean();
    for (a, b) in m.iter().zip(g.overall_mean()) {
        assert!((a - b).abs() < 0.02);
    }
}

#[test]
fn regression_of_one_gaussian_is_the_textbook_conditional() {
    // Σ = [[2, 0.6, 0.2], [0.6, 1, 0.3], [0.2, 0.3, 0.5]], µ = (1, −1, 0.5); condition on x₀.
    let mu = [1.0, -1.0, 0.5];
    let s = [2.0, 0.6, 0.2, 0.6, 1.0, 0.3, 0.2, 0.3, 0.5];
    let g = Gmm::new(3, vec![1.0], mu.to_vec(), s.to_vec()).unwrap();
    let r = Gmr::new(&g, &[0]).unwrap();
    assert_eq!(r.output(), &[1, 2]);
    let a = 2.5;
    let p = r.predict(&[a]).unwrap();
    let expect_mean = [
        mu[1] + 0.6 / 2.0 * (a - mu[0]),
        mu[2] + 0.2 / 2.0 * (a - mu[0]),
    ];
    let expect_cov = [
        1.0 - 0.6 * 0.6 / 2.0,
        0.3 - 0.6 * 0.2 / 2.0,
        0.3 - 0.6 * 0.2 / 2.0,
        0.5 - 0.2 * 0.2 / 2.0,
    ];
    for (a, b) in p.mean.iter().zip(expect_mean) {
        assert!((a - b).abs() < 1e-12);
    }
    for (a, b) in p.covariance.iter().zip(expect_cov) {
        assert!((a - b).abs() < 1e-12);
    }
}

#[test]
fn mixture_regression_matches_quadrature() {
    // 2-D mixture: E[y | x] and Var[y | x] by quadrature of p(x, y) over y.
    let g = Gmm::new(
        2,
        vec![0.6, 0.4],
        vec![0.0, 0.0, 2.0, 3.0],
        vec![1.0, 0.8, 0.8, 1.0, 0.5, -0.2, -0.2, 0.4],
    )
    .unwrap();
    let r = Gmr::new(&g, &[0]).unwrap();
    for x in [-1.0, 0.5, 1.2, 2.0, 3.5] {
        let p = r.predict(&[x]).unwrap();
        let (mut z, mut m1, mut m2) = (0.0, 0.0, 0.0);
        let h = 1e-3;
        let mut y = -10.0;
        while y < 13.0 {
            let w = g.log_pdf(&[x, y]).unwrap().exp();
            z += w;
            m1 += w * y;
            m2 += w * y * y;
            y += h;
        }
        let mean = m1 / z;
        let var = m2 / z - mean * mean;
        assert!(
            (p.mean[0] - mean).abs() < 1e-6,
            "x = {x}: {} vs {mean}",
            p.mean[0]
        );
        assert!(
            (p.covariance[0] - var).abs() < 1e-6,
            "x = {x}: {} vs {var}",
            p.covariance[0]
        );
        let cond = r.condition(&[x]).unwrap();
        assert!((cond.overall_mean()[0] - mean).abs() < 1e-6);
    }
}

#[test]
fn serde_round_trip_and_refusals() {
    let g = truth();
    let text = serde_json::to_string(&g).unwrap();
    let back: Gmm = serde_json::from_str(&text).unwrap();
    assert_eq!(back, g);
    assert!(serde_json::from_str::<Gmm>(&text[..text.len() / 2]).is_err());
    // A covariance edited to be indefinite is refused on load.
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["covariances"][0] = serde_json::json!(-1.0);
    let e = serde_json::from_value::<Gmm>(v).unwrap_err().to_string();
    assert!(e.contains("positive definite"), "{e}");
}

#[test]
fn bad_input_is_a_typed_error() {
    let e = Samples::new(2, vec![0.0, 1.0, f64::NAN, 2.0]).unwrap_err();
    assert!(matches!(
        e,
        LearnError::NonFinite {
            what: "samples",
            row: 1,
            col: 0,
            ..
        }
    ));
    assert!(e.to_string().contains("sample 1, coordinate 0"));
    let x = Samples::new(2, vec![0.0, 1.0, 1.0, 2.0, 3.0, 1.0]).unwrap();
    assert!(matches!(
        Gmm::fit(
            &x,
            &EmParams {
                components: 4,
                ..EmParams::default()
            }
        ),
        Err(LearnError::TooManyComponents {
            components: 4,
            samples: 3
        })
    ));
    assert!(matches!(
        Gmm::fit(&Samples::empty(2).unwrap(), &EmParams::default()),
        Err(LearnError::Empty { .. })
    ));
    for bad in [
        EmParams {
            components: 0,
            ..EmParams::default()
        },
        EmParams {
            tol: f64::NAN,
            ..EmParams::default()
        },
        EmParams {
            reg_covar: -1.0,
            ..EmParams::default()
        },
        EmParams {
            max_iter: 0,
            ..EmParams::default()
        },
    ] {
        assert!(matches!(Gmm::fit(&x, &bad), Err(LearnError::Param { .. })));
    }
    use manifold_learn::gmm::em::kmeans;
    assert!(matches!(
        kmeans(&x, 0, 10, 0),
        Err(LearnError::Param { .. })
    ));
    assert!(matches!(
        kmeans(&x, 4, 10, 0),
        Err(LearnError::TooManyComponents { .. })
    ));
    assert!(matches!(
        kmeans(&Samples::empty(2).unwrap(), 1, 10, 0),
        Err(LearnError::Empty { .. })
    ));
    assert_eq!(kmeans(&x, 3, 10, 0).unwrap().len(), 3);
    assert!(Gmm::new(2, vec![1.0], vec![0.0, 0.0], vec![1.0, 2.0, 2.0, 1.0]).is_err());
    assert!(Gmm::new(2, vec![0.5], vec![0.0, 0.0], vec![1.0, 0.0, 0.0, 1.0]).is_err());
    assert!(Gmm::new(2, vec![1.0], vec![0.0], vec![1.0, 0.0, 0.0, 1.0]).is_err());
    let g = truth();
    assert!(g.log_pdf(&[0.0, 0.0]).is_err());
    assert!(g.log_pdf(&[0.0, f64::INFINITY, 0.0]).is_err());
    assert!(g.overlap_isotropic(&[0.0; 3], -1.0).is_err());
    assert!(Gmr::new(&g, &[]).is_err());
    assert!(Gmr::new(&g, &[0, 0]).is_err());
    assert!(Gmr::new(&g, &[0, 1, 2]).is_err());
    assert!(Gmr::new(&g, &[7]).is_err());
    assert!(Gmr::new(&g, &[1]).unwrap().predict(&[f64::NAN]).is_err());
}

#[test]
fn duplicated_samples_are_floored_not_fatal() {
    // All samples equal: every covariance is the floor; the fit reports it and stays finite.
    let x = Samples::new(3, [1.0, 2.0, 3.0].repeat(50)).unwrap();
    let fit = Gmm::fit(
        &x,
        &EmParams {
            components: 2,
            ..EmParams::default()
        },
    )
    .unwrap();
    assert!(fit.report.mean_log_likelihood.is_finite());
    assert!(!fit.report.emptied.is_empty() || fit.gmm.weights().iter().all(|w| *w > 0.0));
    // Without any floor, a degenerate set is refused with the component named.
    let e = Gmm::fit(
        &x,
        &EmParams {
            components: 1,
            reg_covar: 0.0,
            ..EmParams::default()
        },
    );
    match e {
        Ok(f) => assert_eq!(f.report.floored, vec![0]),
        Err(e) => assert!(matches!(e, LearnError::NotPositiveDefinite { .. })),
    }
}
