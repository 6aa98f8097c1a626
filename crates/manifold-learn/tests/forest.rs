//! The regression forest on synthetic functions with known posteriors.

use manifold_learn::forest::{Forest, ForestParams};
use manifold_learn::{LearnError, Samples};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Correlated 2-D noise with covariance [[0.04, 0.01], [0.01, 0.02]].
fn noise(rng: &mut ChaCha8Rng) -> [f64; 2] {
    // Cholesky factor of the covariance.
    let (l00, l10) = (0.2, 0.05);
    let l11 = (0.02f64 - l10 * l10).sqrt();
    let (a, b): (f64, f64) = (rng.sample(StandardNormal), rng.sample(StandardNormal));
    [l00 * a, l10 * a + l11 * b]
}

fn step_data(n: usize, seed: u64) -> (Samples, Samples) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for _ in 0..n {
        let (a, b): (f64, f64) = (rng.random(), rng.random());
        let e = noise(&mut rng);
        let m = if a < 0.5 { [0.0, 1.0] } else { [2.0, -1.0] };
        x.extend([a, b]);
        y.extend([m[0] + e[0], m[1] + e[1]]);
    }
    (Samples::new(2, x).unwrap(), Samples::new(2, y).unwrap())
}

#[test]
fn step_function_posterior_is_the_noise_gaussian() {
    // Leaves of a few hundred samples, so each tree's covariance estimate is tight.
    let (x, y) = step_data(20_000, 1);
    let f = Forest::fit(
        &x,
        &y,
        &ForestParams {
            max_depth: 5,
            ..ForestParams::default()
        },
    )
    .unwrap();
    for (q, m) in [([0.25, 0.5], [0.0, 1.0]), ([0.8, 0.1], [2.0, -1.0])] {
        let (mean, lp) = f.query(&q).unwrap();
        assert!(
            (mean[0] - m[0]).abs() < 0.03 && (mean[1] - m[1]).abs() < 0.03,
            "{mean:?}"
        );
        // Trees whose leaf at q lies on one side of the step see the noise Gaussian, within
        // 25 % (sampling error of ~600-sample leaves plus the downward bias of splits chosen
        // for their gain on noise). Random thresholds can leave a tree's leaf straddling the
        // step (a depth-5 tree may not find it); most trees must not.
        let good = f
            .tree_posteriors(&q)
            .unwrap()
            .iter()
            .filter(|t| {
                let c = &t.covariance;
                (c[0] - 0.04).abs() < 0.01
                    && (c[3] - 0.02).abs() < 0.005
                    && (c[1] - 0.01).abs() < 0.005
            })
            .count();
        assert!(
            good >= 8,
            "{good} of 10 trees see the noise covariance at {q:?}"
        );
        // The density of the noise Gaussian at its mean: −ln 2π − ½ ln det Σ.
        let det = 0.04 * 0.02 - 0.01 * 0.01;
        let expect = -(2.0 * std::f64::consts::PI).ln() - 0.5 * f64::ln(det);
        assert!((lp - expect).abs() < 0.2, "ln R = {lp}, Gaussian {expect}");
        // The forest's density peaks near its mean.
        let off = f.log_density(&q, &[mean[0] + 0.3, mean[1]]).unwrap();
        assert!(off < lp - 0.5);
    }
}

#[test]
fn linear_and_nonlinear_functions_are_learned_to_the_noise_level() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let f_true = |x: &[f64]| {
        [
            0.5 * x[0] - 1.0 * x[1] + 0.3 * x[2] + 0.2,
            (3.0 * x[0]).sin() + x[1] * x[1],
        ]
    };
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    for _ in 0..8000 {
        let x: [f64; 3] = [rng.random(), rng.random(), rng.random()];
        let m = f_true(&x);
        xs.extend(x);
        ys.extend([
            m[0] + 0.05 * rng.sample::<f64, _>(StandardNormal),
            m[1] + 0.05 * rng.sample::<f64, _>(StandardNormal),
        ]);
    }
    let f = Forest::fit(
        &Samples::new(3, xs).unwrap(),
        &Samples::new(2, ys).unwrap(),
        &ForestParams::default(),
    )
    .unwrap();
    let (mut se0, mut se1) = (0.0, 0.0);
    let n = 500;
    for _ in 0..n {
        let x: [f64; 3] = [rng.random(), rng.random(), rng.random()];
        let m = f_true(&x);
        let (p, lp) = f.query(&x).unwrap();
        assert!(lp.is_finite());
        se0 += (p[0] - m[0]).powi(2);
        se1 += (p[1] - m[1]).powi(2);
    }
    let (r0, r1) = ((se0 / n as f64).sqrt(), (se1 / n as f64).sqrt());
    // The linear output is exact in every leaf up to the noise; the smooth one nearly so.
    assert!(r0 < 0.02, "linear RMSE {r0}");
    assert!(r1 < 0.05, "non-linear RMSE {r1}");
}

#[test]
fn trees_respect_the_limits_and_the_seed() {
    let (x, y) = step_data(3000, 3);
    let p = ForestParams {
        max_depth: 4,
        min_split: 50,
        ..ForestParams::default()
    };
    let f = Forest::fit(&x, &y, &p).unwrap();
    assert_eq!(f.trees().len(), 10);
    for t in f.trees() {
        assert!(t.depth() <= 4);
        assert!(t.leaves.iter().all(|l| l.samples >= p.min_leaf));
    }
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    let one = pool(1).install(|| Forest::fit(&x, &y, &p).unwrap());
    let two = pool(2).install(|| Forest::fit(&x, &y, &p).unwrap());
    assert_eq!(one, two);
    let other = Forest::fit(
        &x,
        &y,
        &ForestParams {
            seed: 1,
            ..p.clone()
        },
    )
    .unwrap();
    assert_ne!(one, other);
    let text = serde_json::to_string(&one).unwrap();
    let back: Forest = serde_json::from_str(&text).unwrap();
    assert_eq!(
        back.query(&[0.3, 0.3]).unwrap(),
        one.query(&[0.3, 0.3]).unwrap()
    );
}

#[test]
fn bad_input_is_a_typed_error() {
    let (x, y) = step_data(100, 4);
    let short = Samples::new(2, y.as_slice()[..20].to_vec()).unwrap();
    assert!(matches!(
        Forest::fit(&x, &short, &ForestParams::default()),
        Err(LearnError::Dimension { .. })
    ));
    assert!(matches!(
        Forest::fit(
            &Samples::empty(2).unwrap(),
            &Samples::empty(2).unwrap(),
            &ForestParams::default()
        ),
        Err(LearnError::Empty { .. })
    ));
    for bad in [
        ForestParams {
            trees: 0,
            ..ForestParams::default()
        },
        ForestParams {
            ridge: 0.0,
            ..ForestParams::default()
        },
        ForestParams {
            min_split: 1,
            ..ForestParams::default()
        },
        ForestParams {
            covariance_floor: f64::NAN,
            ..ForestParams::default()
        },
    ] {
        assert!(matches!(
            Forest::fit(&x, &y, &bad),
            Err(LearnError::Param { .. })
        ));
    }
    let f = Forest::fit(&x, &y, &ForestParams::default()).unwrap();
    assert!(f.query(&[0.1]).is_err());
    assert!(f.query(&[0.1, f64::NAN]).is_err());
    assert!(f.log_density(&[0.1, 0.2], &[0.0]).is_err());
    // A single sample is a one-leaf forest, not a crash.
    let one = Forest::fit(
        &Samples::new(2, vec![0.5, 0.5]).unwrap(),
        &Samples::new(2, vec![1.0, 2.0]).unwrap(),
        &ForestParams::default(),
    )
    .unwrap();
    let (m, lp) = one.query(&[0.0, 0.0]).unwrap();
    assert_eq!(m, vec![1.0, 2.0]);
    assert!(lp.is_finite());
}
