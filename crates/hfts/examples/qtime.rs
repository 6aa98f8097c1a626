use hfts::hand::{HandModel, Target, TriangleHand, TriangleHandParams};
use hfts::*;
use rand::{Rng, SeedableRng};
use std::time::Instant;
fn main() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mesh = grasp_mesh::shapes::ellipsoid([0.05, 0.04, 0.12], 80, 120).unwrap();
    let cloud = PointCloud::sample_mesh(&mesh, 60_000, &mut rng).unwrap();
    let space = FingertipSpace::extract(
        &cloud,
        &UnitParams {
            radius: 0.01,
            ..Default::default()
        },
    )
    .unwrap();
    for (samples, cap) in [
        (100_000, f64::INFINITY),
        (100_000, 0.1),
        (100_000, 0.2),
        (1_000_000, 0.1),
    ] {
        let hand = TriangleHand::sample(
            &TriangleHandParams {
                samples,
                cap,
                ..Default::default()
            },
            &mut rng,
        )
        .unwrap();
        let n = space.len();
        let qs: Vec<Vec<Target>> = (0..20000)
            .map(|_| {
                (0..3)
                    .map(|_| {
                        let u = rng.random_range(0..n);
                        Target {
                            position: space.points()[u],
                            normal: space.normals()[u],
                        }
                    })
                    .collect()
            })
            .collect();
        let t = Instant::now();
        let mut s = 0.0;
        for q in &qs {
            s += hand.reachability(q).unwrap().residual;
        }
        println!(
            "{samples} cap {cap}: {:.2} us/query, mean R {:.4}",
            t.elapsed().as_secs_f64() / qs.len() as f64 * 1e6,
            s / qs.len() as f64
        );
    }
}
