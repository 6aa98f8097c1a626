//! `cargo bench -p grasp-wrench`: Qµ on D(2) samples and on force-closed grasps, and the
//! force-closure test alone, and `Q̃µ` with the verdict (`analyse`), at 3×8, 4×8 and 3×16
//! wrenches; A-fig10's ascents with the hull carried from step to step and with one hull per
//! step.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use grasp_wrench::sampling::{sample_generic, task_rng};
use grasp_wrench::{Evaluator, Grasp, QualityParams, SensitivityParams, WrenchSpace};
use std::hint::black_box;

fn d2(seed: u64, n: usize, m: usize) -> Vec<Grasp> {
    grasp_wrench::sampling::sample_generic_set(seed, n, m, 2.0)
}

fn force_closed(seed: u64, n: usize, m: usize, p: &QualityParams) -> Vec<Grasp> {
    let mut rng = task_rng(seed, 0);
    let mut ev = Evaluator::new();
    let mut out = Vec::new();
    while out.len() < n {
        let g = sample_generic(&mut rng, m, 2.0);
        if ev.q(&g, p).unwrap() > 0.0 {
            out.push(g);
        }
    }
    out
}

fn bench(c: &mut Criterion) {
    let configs = [(3usize, 8usize), (4, 8), (3, 16)];
    let mut group = c.benchmark_group("q_mu");
    for &(m, l) in &configs {
        let p = QualityParams {
            mu: 0.5,
            edges: l,
            torque_scale: 1.0,
        };
        let samples = d2(1, 2000, m);
        let ws: Vec<WrenchSpace> = samples
            .iter()
            .map(|g| WrenchSpace::from_grasp(g, &p).unwrap())
            .collect();
        group.throughput(Throughput::Elements(ws.len() as u64));
        let mut ev = Evaluator::new();
        group.bench_function(format!("d2_{m}x{l}"), |b| {
            b.iter(|| ws.iter().map(|w| ev.q_of(black_box(w))).sum::<f64>())
        });
        let fc = force_closed(2, 200, m, &p);
        let ws_fc: Vec<WrenchSpace> = fc
            .iter()
            .map(|g| WrenchSpace::from_grasp(g, &p).unwrap())
            .collect();
        group.throughput(Throughput::Elements(ws_fc.len() as u64));
        group.bench_function(format!("force_closed_{m}x{l}"), |b| {
            b.iter(|| ws_fc.iter().map(|w| ev.q_of(black_box(w))).sum::<f64>())
        });
        group.throughput(Throughput::Elements(ws.len() as u64));
        // Q̃µ = min_j λ_j with the verdict (the report's Q̃ row): separated sets through the
        // nearest-point certificate or else the shadow of the visible facets, force-closed ones
        // through the nearest-facet-first hull, the rest through the full hull.
        group.bench_function(format!("q_signed_d2_{m}x{l}"), |b| {
            b.iter(|| {
                ws.iter()
                    .map(|w| ev.analyse_of(black_box(w)).q_signed)
                    .sum::<f64>()
            })
        });
        // The same minimum from the full hull for every set (what `analyse` did before the
        // shadow construction): the baseline of the row above, in the same run.
        let mut hull = grasp_wrench::hull::HullWorkspace::new();
        group.bench_function(format!("q_signed_full_hull_d2_{m}x{l}"), |b| {
            b.iter(|| {
                ws.iter()
                    .map(|w| {
                        hull.compute(black_box(w.points()), 6, w.scale())
                            .map(|_| hull.min_offset())
                            .unwrap_or(0.0)
                    })
                    .sum::<f64>()
            })
        });
        group.throughput(Throughput::Elements(ws_fc.len() as u64));
        group.bench_function(format!("q_signed_force_closed_{m}x{l}"), |b| {
            b.iter(|| {
                ws_fc
                    .iter()
                    .map(|w| ev.analyse_of(black_box(w)).q_signed)
                    .sum::<f64>()
            })
        });
        group.throughput(Throughput::Elements(ws.len() as u64));
        group.bench_function(format!("closure_test_d2_{m}x{l}"), |b| {
            b.iter(|| {
                ws.iter()
                    .filter(|w| ev.force_closure_of(black_box(w)).is_force_closed())
                    .count()
            })
        });
    }
    group.finish();

    let mut group = c.benchmark_group("end_to_end");
    let p = QualityParams::with_mu(0.5);
    let samples = d2(3, 1000, 3);
    group.throughput(Throughput::Elements(samples.len() as u64));
    let mut ev = Evaluator::new();
    group.bench_function("grasp_to_q_d2_3x8", |b| {
        b.iter(|| {
            samples
                .iter()
                .map(|g| ev.q(black_box(g), &p).unwrap())
                .sum::<f64>()
        })
    });
    let fc = force_closed(4, 100, 3, &QualityParams::with_mu(0.6));
    let sp = SensitivityParams::default();
    group.throughput(Throughput::Elements(fc.len() as u64));
    group.bench_function("sensitivity_s20_force_closed", |b| {
        b.iter_batched(
            || (),
            |_| {
                fc.iter()
                    .map(|g| ev.sensitivity(g, &p, &sp).unwrap())
                    .sum::<f64>()
            },
            BatchSize::SmallInput,
        )
    });
    group.finish();

    // A-fig10's two ascents on one triple of the bottle: Alg. 1 (µ 1 → 0.2, 50 × 40 steps) and
    // the plain ascent (200 steps on F_0.2), with the hull carried from step to step (the
    // default) and with a hull built at every step (the same path).
    let mut group = c.benchmark_group("ascent");
    group.sample_size(10);
    let s = grasp_wrench::surface::StarSurface::bottle();
    let mut rng = task_rng(5, 0);
    let starts: Vec<Vec<[f64; 2]>> = (0..4)
        .map(|_| grasp_wrench::surface::sample_uniform(&s, &mut rng, 3))
        .collect();
    let alg1 = grasp_wrench::ascent::LowFrictionParams::default();
    let plain = grasp_wrench::ascent::AscentParams {
        steps: 200,
        ..Default::default()
    };
    let q_end = QualityParams::with_mu(0.2);
    for carry in [true, false] {
        let name = if carry { "carried" } else { "hull_per_step" };
        let mut ev = Evaluator::new();
        ev.set_hull_carrying(carry);
        group.bench_function(format!("alg1_and_plain_4_triples_{name}"), |b| {
            b.iter(|| {
                let mut sum = 0.0;
                for st in &starts {
                    let mut a = st.clone();
                    sum +=
                        grasp_wrench::ascent::synthesize_low_friction(&s, &mut a, &alg1, &mut ev)
                            .unwrap();
                    let mut c = st.clone();
                    sum += grasp_wrench::ascent::ascend_signed_quality(
                        &s, &mut c, &plain, &q_end, &mut ev,
                    )
                    .unwrap();
                }
                black_box(sum)
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3)).warm_up_time(std::time::Duration::from_secs(1));
    targets = bench
}
criterion_main!(benches);
