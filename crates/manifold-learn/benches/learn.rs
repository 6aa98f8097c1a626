//! EM on 10⁵ samples (batched faer against the per-sample nalgebra baseline, same run), a forest
//! query (D's `R`), and one Gaussian mixture regression (E's `E[K | L, S]`).

use criterion::{Criterion, criterion_group, criterion_main};
use manifold_learn::Samples;
use manifold_learn::forest::{Forest, ForestParams, Scratch};
use manifold_learn::gmm::gmr::{Gmr, Prediction};
use manifold_learn::gmm::{EmParams, Gmm, baseline};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

/// 10⁵ samples in 7-D (the SDH's joints) from an 8-component mixture.
fn data(n: usize) -> Samples {
    let d = 7;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let k = 8;
    let means: Vec<f64> = (0..k * d).map(|_| rng.random_range(-1.5..1.5)).collect();
    let mut covs = Vec::new();
    for _ in 0..k {
        let a: Vec<f64> = (0..d * d).map(|_| rng.random_range(-0.3..0.3)).collect();
        for i in 0..d {
            for j in 0..d {
                let mut s: f64 = (0..d).map(|l| a[i * d + l] * a[j * d + l]).sum();
                if i == j {
                    s += 0.05;
                }
                covs.push(s);
            }
        }
    }
    Gmm::new(d, vec![1.0 / k as f64; k], means, covs)
        .unwrap()
        .sample(n, &mut rng)
}

fn em(c: &mut Criterion) {
    let x = data(100_000);
    let start = Gmm::kmeans_start(
        &x,
        &EmParams {
            components: 8,
            ..EmParams::default()
        },
    )
    .unwrap();
    let one = EmParams {
        max_iter: 1,
        tol: 0.0,
        ..EmParams::default()
    };
    let mut g = c.benchmark_group("em_step_1e5x7_k8");
    g.sample_size(10);
    g.bench_function("faer_batched", |b| {
        b.iter(|| Gmm::fit_from(black_box(&x), start.clone(), &one).unwrap())
    });
    g.bench_function("nalgebra_per_sample", |b| {
        b.iter(|| baseline::em_step(black_box(&start), &x, 1e-6).unwrap())
    });
    g.finish();
}

fn forest(c: &mut Criterion) {
    // Codes of 3 contacts (6 values) to 7 joints: a smooth made-up map, 10⁵ samples.
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let n = 100_000;
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    for _ in 0..n {
        let t: Vec<f64> = (0..7).map(|_| rng.random_range(-1.0..1.0)).collect();
        let code: Vec<f64> = (0..6)
            .map(|i| (t[i] + 0.5 * t[(i + 1) % 7]).sin() + 0.3 * t[6] * t[i])
            .collect();
        xs.extend(code);
        ys.extend(t);
    }
    let (x, y) = (Samples::new(6, xs).unwrap(), Samples::new(7, ys).unwrap());
    let mut g = c.benchmark_group("forest_1e5_6to7");
    g.sample_size(10);
    g.bench_function("train_T10_depth10", |b| {
        b.iter(|| Forest::fit(black_box(&x), &y, &ForestParams::default()).unwrap())
    });
    let f = Forest::fit(&x, &y, &ForestParams::default()).unwrap();
    let mut s = Scratch::default();
    let mut mean = vec![0.0; 7];
    let q = x.row(17).to_vec();
    g.sample_size(100);
    g.bench_function("query_R", |b| {
        b.iter(|| f.query_into(black_box(&q), &mut mean, &mut s).unwrap())
    });
    g.finish();
}

fn gmr(c: &mut Criterion) {
    // E's stability model: (K, L, S) with K 3-D given 6 inputs, 10 components.
    let x = data(20_000);
    let g = Gmm::fit(
        &x,
        &EmParams {
            components: 8,
            ..EmParams::default()
        },
    )
    .unwrap()
    .gmm;
    let r = Gmr::new(&g, &[0, 1, 2, 3]).unwrap();
    let mut p = Prediction::default();
    let a = [0.1, -0.2, 0.3, 0.0];
    c.bench_function("gmr_predict_k8_4to3", |b| {
        b.iter(|| r.predict_into(black_box(&a), &mut p).unwrap())
    });
}

criterion_group!(benches, em, forest, gmr);
criterion_main!(benches);
