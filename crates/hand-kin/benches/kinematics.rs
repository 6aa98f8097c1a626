//! `cargo bench -p hand-kin`: forward kinematics and positional Jacobians of all four Allegro
//! fingertips (our URDF), and the adaptability of a 3-finger grasp.

use criterion::{Criterion, criterion_group, criterion_main};
use hand_kin::Hand;
use hand_kin::hand::Jacobian;
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/hands/allegro");
    let h = Hand::load(&d.join("allegro_right.urdf"), &d.join("allegro_right.ron")).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let qs: Vec<Vec<f64>> = (0..64)
        .map(|_| {
            h.kin()
                .dofs()
                .iter()
                .map(|d| rng.random_range(d.lower..=d.upper))
                .collect()
        })
        .collect();
    let mut ws = h.workspace();
    let mut j = Jacobian::zeros();
    let mut k = 0;
    c.bench_function("allegro_fk_and_jacobians_4_tips", |b| {
        b.iter(|| {
            k = (k + 1) % qs.len();
            h.forward(black_box(&qs[k]), &mut ws).unwrap();
            let mut s = 0.0;
            for t in 0..h.tips().len() {
                s += h.tip(t, &ws).position.x;
                h.jacobian(t, &ws, &mut j);
                s += j[(0, 0)];
            }
            s
        })
    });
    c.bench_function("allegro_adaptability_3_tips", |b| {
        b.iter(|| {
            k = (k + 1) % qs.len();
            h.forward(black_box(&qs[k]), &mut ws).unwrap();
            h.adaptability(h.grasp(), &ws)
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
