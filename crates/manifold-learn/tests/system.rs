//! The system of D §3 with the SDH: memory, dreaming (Alg. 5), the heuristic as the planner's
//! hand, persistence and its refusals.

use hand_kin::Hand;
use hand_kin::collision::CollisionModel;
use manifold_learn::dream::{DreamParams, dream};
use manifold_learn::forest::ForestParams;
use manifold_learn::heuristic::{Heuristic, code_of_config};
use manifold_learn::memory::Memory;
use manifold_learn::{LearnError, LearnedHand, Samples};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn sdh() -> Hand {
    let d = root().join("fixtures/hands/sdh");
    Hand::load(&d.join("sdh.urdf"), &d.join("sdh.ron")).unwrap()
}

fn allegro() -> Hand {
    let d = root().join("fixtures/hands/allegro");
    Hand::load(&d.join("allegro_right.urdf"), &d.join("allegro_right.ron")).unwrap()
}

fn small(n: usize) -> DreamParams {
    let mut p = DreamParams::balanced();
    p.samples = n;
    p.select.max_components = 5;
    p
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("manifold-learn-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn bootstrap_is_uniform_free_and_within_limits() {
    let hand = sdh();
    let col = CollisionModel::new(hand.kin()).unwrap();
    let m = Memory::bootstrap(&hand, &col, 2000, 3).unwrap();
    assert_eq!(m.manifold.len(), 2000);
    assert_eq!(m.manifold.dim(), hand.dof_count());
    assert!(m.experiences.is_empty());
    let mut ws = hand.workspace();
    for q in m.manifold.rows() {
        for (v, d) in q.iter().zip(hand.kin().dofs()) {
            assert!(*v >= d.lower && *v <= d.upper);
        }
        hand.forward(q, &mut ws).unwrap();
        assert!(!col.self_collides(&ws));
    }
    // Uniform over the collision-free set: every joint's samples spread over most of its range
    // (self-collision removes corners, so per-joint means need not be mid-range).
    for (j, d) in hand.kin().dofs().iter().enumerate() {
        let (lo, hi) = m
            .manifold
            .rows()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| {
                (a.min(q[j]), b.max(q[j]))
            });
        let range = d.upper - d.lower;
        if range > 0.0 {
            assert!(
                hi - lo > 0.8 * range,
                "joint {j}: [{lo}, {hi}] of [{}, {}]",
                d.lower,
                d.upper
            );
        }
    }
}

#[test]
fn dreaming_follows_alg5_and_is_deterministic() {
    let hand = sdh();
    let col = CollisionModel::new(hand.kin()).unwrap();
    let mut m = Memory::bootstrap(&hand, &col, 3000, 1).unwrap();
    assert!(matches!(
        dream(&mut m.clone(), &hand, &col, &small(3000)),
        Err(LearnError::Empty { .. })
    ));
    // Experiences: a tight cluster (one grasp type, seen often) and one far-off configuration.
    let base = m.manifold.row(0).to_vec();
    for k in 0..8 {
        let q: Vec<f64> = base.iter().map(|v| v + 0.001 * k as f64).collect();
        m.add_experience(&q).unwrap();
    }
    let p = small(3000);
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    let mut m2 = m.clone();
    let d1 = pool(1).install(|| dream(&mut m, &hand, &col, &p).unwrap());
    let d2 = pool(2).install(|| dream(&mut m2, &hand, &col, &p).unwrap());
    assert!(
        m.manifold == m2.manifold && m.history[0].new_samples == m2.history[0].new_samples,
        "same seed, same manifold on 1 and 2 threads"
    );
    assert_eq!(d1.asked, d2.asked);
    assert_eq!(m.manifold.len(), 3000);
    assert!(m.experiences.is_empty());
    assert_eq!(m.history.len(), 1);
    let rec = &m.history[0];
    assert_eq!(rec.experiences, 8);
    assert!(rec.new_samples > 0 && rec.new_samples <= d1.asked.iter().sum::<usize>());
    // N_r = max(0, β |M_M| / |M_E| (1/(ρ m) − overlap)), rounded.
    let g = &d1.gmm;
    let mm = g.components() as f64;
    for (k, &asked) in d1.asked.iter().enumerate() {
        let q: Vec<f64> = base.iter().map(|v| v + 0.001 * k as f64).collect();
        let o = g.overlap_isotropic(&q, p.sigma).unwrap();
        let expect = (p.beta * 3000.0 / 8.0 * (1.0 / (p.rho * mm) - o))
            .max(0.0)
            .round() as usize;
        assert_eq!(asked, expect);
    }
    // The new samples concentrate near the experiences: the manifold's mean moves towards them.
    let dist = |s: &Samples| -> f64 {
        s.rows()
            .map(|q| {
                q.iter()
                    .zip(&base)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .filter(|d| *d < 0.6)
            .count() as f64
    };
    let before = Memory::bootstrap(&hand, &col, 3000, 1).unwrap();
    assert!(dist(&m.manifold) > dist(&before.manifold));
}

#[test]
fn the_heuristic_inverts_the_fingertip_code() {
    let hand = sdh();
    let col = CollisionModel::new(hand.kin()).unwrap();
    let m = Memory::bootstrap(&hand, &col, 6000, 2).unwrap();
    let h = Heuristic::train(&hand, &m.manifold, &ForestParams::default()).unwrap();
    assert_eq!(h.input_len(), 6);
    let lh = LearnedHand::new(hand.clone(), h).unwrap();
    // Queries at codes of held-out configurations: the predicted configuration reproduces the
    // code far better than a random configuration does.
    let test = Memory::bootstrap(&hand, &col, 200, 99).unwrap();
    let (mut learned, mut random) = (Vec::new(), Vec::new());
    for (i, q) in test.manifold.rows().enumerate() {
        let c = code_of_config(&hand, q).unwrap();
        let mut pred = vec![0.0; hand.dof_count()];
        lh.heuristic()
            .query_into(&c, &mut pred, &mut Default::default())
            .unwrap();
        hand.clamp(&mut pred);
        let c2 = code_of_config(&hand, &pred).unwrap();
        learned.push(
            c.iter()
                .zip(&c2)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt(),
        );
        let other = code_of_config(&hand, m.manifold.row(i)).unwrap();
        random.push(
            c.iter()
                .zip(&other)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt(),
        );
    }
    let med = |v: &[f64]| grasp_wrench::stats::median(v).unwrap();
    // Measured: 0.36 against 1.09 (a 6,000-sample uniform manifold is sparse in 7-D; D-fig7's
    // generation 0).
    assert!(
        med(&learned) < 0.5 * med(&random),
        "learned {} vs random {}",
        med(&learned),
        med(&random)
    );
}

#[test]
fn files_are_versioned_and_refused_when_foreign() {
    let hand = sdh();
    let col = CollisionModel::new(hand.kin()).unwrap();
    let mut m = Memory::bootstrap(&hand, &col, 300, 4).unwrap();
    let q3 = m.manifold.row(3).to_vec();
    m.add_experience(&q3).unwrap();
    let path = tmp("memory.json");
    m.save(&path, &hand).unwrap();
    assert_eq!(Memory::load(&path, &hand).unwrap(), m);
    // Another hand.
    let e = Memory::load(&path, &allegro()).unwrap_err().to_string();
    assert!(e.contains("another hand"), "{e}");
    // Truncated.
    let bytes = std::fs::read(&path).unwrap();
    let cut = tmp("cut.json");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let e = Memory::load(&cut, &hand).unwrap_err();
    assert!(matches!(e, LearnError::Format { .. }), "{e}");
    assert!(e.to_string().contains("cut.json"));
    // A heuristic file is not a memory.
    let h = Heuristic::train(&hand, &m.manifold, &ForestParams::default()).unwrap();
    let hp = tmp("heuristic.json");
    h.save(&hp, &hand).unwrap();
    assert_eq!(Heuristic::load(&hp, &hand).unwrap(), h);
    let e = Memory::load(&hp, &hand).unwrap_err().to_string();
    assert!(
        e.contains("dexgrasp.heuristic file, not dexgrasp.memory"),
        "{e}"
    );
    // Missing file: an I/O error naming it.
    let e = Memory::load(&tmp("absent.json"), &hand).unwrap_err();
    assert!(matches!(e, LearnError::Io { .. }));
    // NaN configurations are refused where they enter.
    assert!(matches!(
        m.add_experience(&[f64::NAN; 7]),
        Err(LearnError::NonFinite { .. })
    ));
    assert!(matches!(
        m.add_experience(&[0.0; 3]),
        Err(LearnError::Dimension { .. })
    ));
    // A heuristic for another hand's DOFs is refused by the hand model.
    let wrong = Heuristic::train(
        &allegro(),
        &Memory::bootstrap(
            &allegro(),
            &CollisionModel::new(allegro().kin()).unwrap(),
            200,
            1,
        )
        .unwrap()
        .manifold,
        &ForestParams::default(),
    )
    .unwrap();
    assert!(LearnedHand::new(hand, wrong).is_err());
}

#[test]
fn r_star_scores_experienced_grasps_above_novel_ones() {
    use hfts::hand::{HandModel, Target};
    use manifold_learn::star::{Star, StarHand};
    let hand = sdh();
    let col = CollisionModel::new(hand.kin()).unwrap();
    // "Experiences": configurations near one grasp type, with r = 2 cm and Qµ = 0.1.
    let m = Memory::bootstrap(&hand, &col, 4000, 5).unwrap();
    let base = m.manifold.row(0).to_vec();
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(8);
    let mut rows = Vec::new();
    for _ in 0..300 {
        let mut q: Vec<f64> = base
            .iter()
            .map(|v| v + 0.05 * rand::Rng::sample::<f64, _>(&mut rng, rand_distr::StandardNormal))
            .collect();
        hand.clamp(&mut q);
        rows.push(q);
    }
    let configs = Samples::from_rows(hand.dof_count(), &rows).unwrap();
    let r = vec![0.02; configs.len()];
    let q = vec![0.1; configs.len()];
    let star = Star::train(&hand, &configs, &r, &q, &ForestParams::default()).unwrap();
    assert!((star.quality_ref - 0.1).abs() < 1e-12);
    let lh = LearnedHand::new(
        hand.clone(),
        Heuristic::train(&hand, &m.manifold, &ForestParams::default()).unwrap(),
    )
    .unwrap();
    // Contacts where an experience's pads are (object frame = hand frame, centre of mass 2 cm
    // from their centre), against contacts of a configuration far from every experience.
    let targets_of = |q: &[f64]| -> Vec<Target> {
        let mut ws = hand.workspace();
        hand.forward(q, &mut ws).unwrap();
        hand.grasp()
            .iter()
            .map(|&t| {
                let tp = hand.tip(t, &ws);
                Target {
                    position: tp.position,
                    normal: -tp.normal,
                }
            })
            .collect()
    };
    let t_in = targets_of(configs.row(0));
    let centre = t_in.iter().map(|t| t.position).sum::<hfts::Vector3>() / 3.0;
    let com = centre + hfts::Vector3::new(0.02, 0.0, 0.0);
    let sh = StarHand::new(&lh, &star, com).unwrap();
    let far = (0..m.manifold.len())
        .max_by(|&a, &b| {
            let d = |i: usize| {
                m.manifold
                    .row(i)
                    .iter()
                    .zip(&base)
                    .map(|(x, y)| (x - y).powi(2))
                    .sum::<f64>()
            };
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    let t_out = targets_of(m.manifold.row(far));
    let score = |t: &[Target]| {
        let reach = sh.reachability(t).unwrap();
        sh.quality_estimate(t, &reach).unwrap().unwrap()
    };
    assert_eq!(sh.familiar_share(), None);
    let a = score(&t_in);
    assert_eq!(
        sh.familiar_share(),
        Some(1.0),
        "an experienced grasp is familiar"
    );
    let b = score(&t_out);
    assert_eq!(sh.familiar_share(), Some(0.5), "a far-off grasp is not");
    assert!(a.is_finite() && b.is_finite() && a <= 0.4 + 1e-12 && b >= 0.0);
    assert!(a > b, "experienced {a} vs novel {b}");
    assert!(star.log_density_floor <= star.log_density_ref);
}
