//! Fingertip space, hierarchy and one planner run on a mesh, with timings.
//! `cargo run --release -p hfts --example explore -- MESH [LONGEST_M] [RADIUS_M] [POINTS]`
use grasp_mesh::Mesh;
use hfts::hand::{TriangleHand, TriangleHandParams};
use hfts::planner::{Planner, PlannerParams};
use hfts::*;
use rand::SeedableRng;
use std::time::Instant;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let (mesh, _) = Mesh::load(std::path::Path::new(&a[1])).unwrap();
    let longest: f64 = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let radius: f64 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(0.014);
    let npts: usize = a.get(4).and_then(|s| s.parse().ok()).unwrap_or(30_000);
    let t = mesh.transform();
    let verts: Vec<[f64; 3]> = mesh
        .vertices()
        .iter()
        .map(|v| t.to_input(v))
        .map(|p| [p.x, p.y, p.z])
        .collect();
    let (lo, hi) =
        hfts::cloud::bounds(&verts.iter().map(|v| Vector3::from(*v)).collect::<Vec<_>>());
    let ext = (hi - lo).max();
    let s = if longest > 0.0 { longest / ext } else { 1.0 };
    let verts: Vec<[f64; 3]> = verts
        .iter()
        .map(|v| [v[0] * s, v[1] * s, v[2] * s])
        .collect();
    let (mesh, _) = Mesh::from_triangles(mesh.name(), &verts, mesh.faces()).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let cloud = PointCloud::sample_mesh(&mesh, npts, &mut rng).unwrap();
    for crit in [
        Criterion::Curvature { kappa: 0.02 },
        Criterion::Variance { lambda: 0.1 },
    ] {
        let t0 = Instant::now();
        let space = FingertipSpace::extract(
            &cloud,
            &UnitParams {
                radius,
                criterion: crit,
                ..Default::default()
            },
        )
        .unwrap();
        let te = t0.elapsed().as_secs_f64();
        println!(
            "{}: {:?}: {} units of {} candidates, extent {:.3} ({:.1} ms)",
            mesh.name(),
            crit,
            space.len(),
            space.candidates,
            space.extent,
            te * 1e3
        );
        for b in [
            Builder::TopDown { tp: 10 },
            Builder::TopDown { tp: 40 },
            Builder::Agglomerative { levels: 4 },
        ] {
            let t0 = Instant::now();
            let g = FingertipHierarchy::build(
                &space,
                &HierarchyParams {
                    builder: b,
                    ..Default::default()
                },
            )
            .unwrap();
            let tb = t0.elapsed().as_secs_f64();
            println!(
                "  {b:?}: levels {} nodes {} per level {:?} ({:.1} ms)",
                g.levels(),
                g.node_count(),
                g.nodes_per_level(),
                tb * 1e3
            );
            for p in g.properties(&space) {
                println!(
                    "    L{} cells {} sim {:.3} cv {:.3} conn {:.3}",
                    p.level, p.cells, p.similarity_ratio, p.spread_cv, p.connected
                );
            }
        }
    }
    let space = FingertipSpace::extract(
        &cloud,
        &UnitParams {
            radius,
            ..Default::default()
        },
    )
    .unwrap();
    let g = FingertipHierarchy::build(&space, &HierarchyParams::default()).unwrap();
    let t0 = Instant::now();
    let hand = TriangleHand::sample(&TriangleHandParams::default(), &mut rng).unwrap();
    println!("hand table {:.1} ms", t0.elapsed().as_secs_f64() * 1e3);
    let mut pl = Planner::new(&space, &g, &hand, &cloud, PlannerParams::default()).unwrap();
    let mut times = vec![];
    let mut ok = 0;
    let mut qs = vec![];
    for _ in 0..50 {
        let o = pl.plan(&mut rng).unwrap();
        times.push(o.seconds / o.rounds as f64);
        if o.accepted {
            ok += 1;
        }
        qs.push(o.q);
    }
    times.sort_by(f64::total_cmp);
    let o = pl.plan(&mut rng).unwrap();
    println!(
        "plan: accepted {ok}/50, median per round {:.2} ms, last q {:.4} r {:.4} rounds {} iters {} levels {:?}",
        times[25] * 1e3,
        o.q,
        o.residual,
        o.rounds,
        o.iterations,
        o.levels
    );
}
