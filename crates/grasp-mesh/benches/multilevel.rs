//! `cargo bench -p grasp-mesh`: the hierarchy of a ~70k-face mesh and one multilevel run on a
//! ~17k-face mesh (4 coarsenings, 100 top faces, m = 3). Procedural ellipsoids, so the bench
//! needs no fixture files; the bunny (69,451 faces) is used too when ../shared is present.

use criterion::{Criterion, criterion_group, criterion_main};
use grasp_mesh::optimize::random_faces;
use grasp_mesh::shapes::ellipsoid;
use grasp_mesh::{Hierarchy, HierarchyParams, Mesh, Neighbourhood, PlanParams, multilevel};
use rand::SeedableRng;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let big = ellipsoid([0.7, 0.5, 1.0], 150, 233).unwrap();
    let mut g = c.benchmark_group("hierarchy");
    g.sample_size(10);
    g.bench_function(format!("ellipsoid_{}_faces", big.face_count()), |b| {
        b.iter(|| Hierarchy::build(black_box(&big), &HierarchyParams::default()).unwrap())
    });
    let bunny = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/fixtures/objects/stanford_bunny.obj");
    if let Ok((m, _)) = Mesh::load(&bunny) {
        g.bench_function("stanford_bunny_69451_faces", |b| {
            b.iter(|| Hierarchy::build(black_box(&m), &HierarchyParams::default()).unwrap())
        });
    }
    g.finish();

    let mid = ellipsoid([0.7, 0.5, 1.0], 75, 116).unwrap();
    let h = Hierarchy::build(&mid, &HierarchyParams::default()).unwrap();
    let mut g = c.benchmark_group("multilevel");
    g.sample_size(10);
    for (name, nb) in [
        ("adaptive", Neighbourhood::Adaptive),
        ("eta1", Neighbourhood::Fixed(1)),
    ] {
        let params = PlanParams {
            neighbourhood: nb,
            ..Default::default()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        g.bench_function(format!("{name}_{}_faces", mid.face_count()), |b| {
            b.iter(|| {
                let init = random_faces(h.level(h.len() - 1), 3, &mut rng);
                multilevel(&h, &init, &params).unwrap().q
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
