//! Paper D: the evolving grasping manifold with the SDH (D-fig6, D-fig7).
//!
//! Three evolutions (balanced, aggressive, conservative β) gather experiences on rivella and box
//! with the learned heuristic, dream (Alg. 5) and retrain it. D-fig6 is `|S_n|` per generation;
//! D-fig7 the positioning error `ε = ‖γ − T_O(F(Θ_γ), H)‖` of the balanced evolution's heuristic
//! on six objects per generation, beside the k-d table heuristic of C (same number of samples).

use crate::plot;
use crate::report::{Report, bar, f};
use anyhow::{Context, Result};
use grasp_mesh::Mesh;
use grasp_wrench::stats::median;
use hand_kin::Hand;
use hand_kin::reach::{TableHand, TableParams};
use manifold_learn::dream::DreamParams;
use manifold_learn::evolve::{Evolution, EvolveParams, Object};
use manifold_learn::execute::trials;
use plotters::style::Color as _;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// Sizes of the experiments.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub seed: u64,
    /// `N_i`, and the k-d table's sample count.
    pub samples: usize,
    /// Generations per evolution.
    pub generations: usize,
    /// Experiences per training object and generation (D: 20).
    pub per_object: usize,
    /// Planning attempts per object and generation at most.
    pub max_attempts: usize,
    /// Grasps planned per object and generation for D-fig7 (D: 100).
    pub eval_trials: usize,
    /// Largest mixture tried by Alg. 6.
    pub max_components: usize,
    /// Points sampled per object.
    pub points: usize,
    /// D-fig4b: experiences per object drawn uniformly from this range each generation (D:
    /// 10–30).
    pub random_per_object: (usize, usize),
    /// D-fig8: generations after adding rivellabig, then again after adding the disk.
    pub phase_generations: usize,
}

impl crate::report::Seeded for Config {
    fn set_seed(&mut self, seed: u64) {
        self.seed = seed;
    }
}

const TRAIN: [&str; 2] = ["rivella", "box"];
const EVAL: [&str; 6] = ["rivella", "box", "pen", "jug", "ball", "key"];
/// D-fig8's objects: the two trained on, then the two added.
const PHASES: [&str; 4] = ["rivella", "box", "rivellabig", "disk"];

struct Run {
    label: &'static str,
    beta: f64,
    new_samples: Vec<usize>,
    components: Vec<usize>,
    dream_s: Vec<f64>,
    gather_acc: Vec<(usize, usize)>,
    /// Per evaluated object: median ε (mm) per generation (balanced run only).
    eps: Vec<Vec<f64>>,
    /// Per evaluated object: accepted share per generation.
    acc: Vec<Vec<f64>>,
    seconds: f64,
    /// D-fig9 (balanced run only): per evaluated object, (R, R*) summaries.
    star: Vec<Option<(Summary, Summary)>>,
    /// Executed grasps R* was trained on.
    star_trained: usize,
    /// The manifold after the last generation and the experiences that made it (D-fig4).
    last_manifold: Option<manifold_learn::Samples>,
    last_experiences: Option<manifold_learn::Samples>,
    /// D-fig8 (balanced run only): per PHASES object, ε (mm) per generation after the first
    /// phase, and the generations at which objects were added.
    phase_eps: Vec<Vec<f64>>,
    phase_executed: Vec<Vec<f64>>,
}

/// One heuristic's trials on one object, summarised.
#[derive(Debug, Clone, Serialize)]
struct Summary {
    eps_mm: f64,
    realised_q: f64,
    executed: f64,
    ms_per_grasp: f64,
    /// R* found the object unfamiliar and planned with R.
    fell_back: bool,
}

fn summary(tr: &[manifold_learn::execute::Trial]) -> Summary {
    let e: Vec<f64> = tr.iter().map(|t| t.positioning_error * 1e3).collect();
    let q: Vec<f64> = tr
        .iter()
        .filter(|t| t.accepted)
        .filter_map(|t| t.realised_q)
        .collect();
    let ms: Vec<f64> = tr.iter().map(|t| t.seconds * 1e3).collect();
    Summary {
        eps_mm: median(&e).unwrap_or(f64::NAN),
        realised_q: median(&q).unwrap_or(f64::NAN),
        executed: tr.iter().filter(|t| t.accepted).count() as f64 / tr.len().max(1) as f64,
        ms_per_grasp: ms.iter().sum::<f64>() / ms.len().max(1) as f64,
        fell_back: false,
    }
}

pub fn run_all(cfg: &Config, root: &Path, rep: &mut Report, out: &Path) -> Result<()> {
    let t0 = Instant::now();
    rep.markdown.push_str(
        "\n# Paper D — grasping manifolds (SDH)\n\n\
         The execution module plans with HFTS (C's Alg. 4) and the learned heuristic `R` as the planner's hand \
         model; a grasp counts as an experience only when the hand executes it (hand-kin's acceptance on the \
         true mesh: pads within 2 mm, force closure at the realised contacts, no penetration, no self-collision) \
         and the experience is its post-optimised configuration. Dreaming is Alg. 5 with Alg. 6 (least BIC, \
         components tried until two in a row do not improve), `σ_ii = π/36`, `ρ = 2`; `R` is a 10-tree forest \
         (depth ≤ 10, ≥ 20 samples to split) from codes to the SDH's 7 joints. Objects: `fixtures/objects/paper-d` \
         (procedural, everyday sizes; D states none).\n",
    );
    let hand_path = |f: &str| root.join("fixtures/hands/sdh").join(f);
    let load_hand = || Hand::load(&hand_path("sdh.urdf"), &hand_path("sdh.ron"));
    let meshes: Vec<(String, Mesh)> = EVAL
        .iter()
        .chain(&PHASES[2..])
        .map(|n| {
            let p = root.join(format!("fixtures/objects/paper-d/{n}.obj"));
            Mesh::load(&p)
                .map(|(m, _)| (n.to_string(), m))
                .with_context(|| format!("loading {}", p.display()))
        })
        .collect::<Result<_>>()?;
    let params = |beta_of: fn() -> DreamParams| -> EvolveParams {
        let mut p = EvolveParams {
            per_object: cfg.per_object,
            max_attempts: cfg.max_attempts,
            ..EvolveParams::default()
        };
        p.dream = DreamParams {
            samples: cfg.samples,
            seed: cfg.seed,
            ..beta_of()
        };
        p.dream.select.max_components = cfg.max_components;
        p.plan.points = cfg.points;
        p.plan.seed = cfg.seed;
        p.forest.seed = cfg.seed;
        p
    };
    let mut runs = Vec::new();
    // The objects prepared so far, by mesh (see below).
    let mut prepared: Vec<Option<Object>> = (0..meshes.len()).map(|_| None).collect();
    let mut table_eps: Vec<Option<f64>> = Vec::new();
    let mut skipped: Vec<(String, String)> = Vec::new();
    for (label, preset, random) in [
        (
            "balanced",
            DreamParams::balanced as fn() -> DreamParams,
            false,
        ),
        ("balanced, random |M_E|", DreamParams::balanced, true),
        ("aggressive", DreamParams::aggressive, false),
        ("conservative", DreamParams::conservative, false),
    ] {
        let t = Instant::now();
        let p = params(preset);
        let beta = p.dream.beta;
        let mut evo = Evolution::start(load_hand()?, p)?;
        let evaluate = label == "balanced";
        let mut objects: Vec<Option<Object>> = Vec::new();
        for (i, (name, mesh)) in meshes.iter().enumerate() {
            let needed = TRAIN.contains(&name.as_str())
                || (evaluate && (EVAL.contains(&name.as_str()) || PHASES.contains(&name.as_str())));
            if !needed {
                objects.push(None);
                continue;
            }
            // Prepared by an earlier run if one needed it: the preparation depends on the mesh,
            // the hand and the plan parameters, which every run shares, not on the manifold.
            let o = match prepared[i].take() {
                Some(o) => Ok(o),
                None => evo.prepare(name, mesh),
            };
            match o {
                Ok(o) => objects.push(Some(o)),
                Err(e) => {
                    if evaluate {
                        skipped.push((name.clone(), e.to_string()));
                    }
                    objects.push(None);
                }
            }
        }
        if evaluate {
            // The k-d table heuristic of C with as many samples as the manifold.
            let th = TableHand::build(
                load_hand()?,
                &TableParams {
                    samples: cfg.samples,
                    seed: cfg.seed,
                    ..Default::default()
                },
            )?;
            for o in objects.iter().take(EVAL.len()) {
                table_eps.push(match o {
                    None => None,
                    Some(o) => {
                        let tr = trials(
                            &th,
                            th.hand(),
                            &o.input,
                            &o.com,
                            evo.params().planner,
                            cfg.eval_trials,
                            cfg.eval_trials,
                            cfg.seed ^ 0x7ab1e,
                        )?;
                        let e: Vec<f64> = tr.iter().map(|t| t.positioning_error * 1e3).collect();
                        median(&e)
                    }
                });
            }
        }
        let mut run = Run {
            label,
            beta,
            new_samples: Vec::new(),
            components: Vec::new(),
            dream_s: Vec::new(),
            gather_acc: Vec::new(),
            eps: vec![Vec::new(); EVAL.len()],
            acc: vec![Vec::new(); EVAL.len()],
            seconds: 0.0,
            star: Vec::new(),
            star_trained: 0,
            last_manifold: None,
            last_experiences: None,
            phase_eps: vec![Vec::new(); PHASES.len()],
            phase_executed: vec![Vec::new(); PHASES.len()],
        };
        let mut pick = grasp_wrench::sampling::task_rng(cfg.seed, 0x4b);
        // Executed grasps of the whole run (configuration, r, Qµ): R*'s training set.
        let (mut ex_q, mut ex_r, mut ex_quality) = (Vec::new(), Vec::new(), Vec::new());
        let pb = bar(cfg.generations, &format!("Paper D, {label} evolution"));
        for g in 0..=cfg.generations {
            if evaluate {
                for (k, o) in objects.iter().enumerate().take(EVAL.len()) {
                    let Some(o) = o else {
                        run.eps[k].push(f64::NAN);
                        run.acc[k].push(f64::NAN);
                        continue;
                    };
                    let tr = evo.evaluate(o, cfg.eval_trials, cfg.seed + 1000 + g as u64)?;
                    let e: Vec<f64> = tr.iter().map(|t| t.positioning_error * 1e3).collect();
                    run.eps[k].push(median(&e).unwrap_or(f64::NAN));
                    run.acc[k].push(
                        tr.iter().filter(|t| t.accepted).count() as f64 / tr.len().max(1) as f64,
                    );
                }
            }
            if g == cfg.generations {
                break;
            }
            let train: Vec<&Object> = objects
                .iter()
                .zip(&meshes)
                .filter(|(_, (n, _))| TRAIN.contains(&n.as_str()))
                .filter_map(|(o, _)| o.as_ref())
                .collect();
            let mut tried = 0;
            let mut got = 0;
            for o in train {
                if random {
                    let (lo, hi) = cfg.random_per_object;
                    evo.set_per_object(rand::Rng::random_range(&mut pick, lo..=hi.max(lo)));
                }
                let tr = evo.gather(std::slice::from_ref(o), cfg.seed + g as u64)?;
                for t in tr.iter().flatten().filter(|t| t.accepted) {
                    ex_q.extend_from_slice(&t.executed);
                    ex_r.push(t.r);
                    ex_quality.push(t.q);
                }
                tried += tr.iter().map(|v| v.len()).sum::<usize>();
                got += tr
                    .iter()
                    .map(|v| {
                        v.iter()
                            .filter(|t| t.accepted)
                            .count()
                            .min(evo.params().per_object)
                    })
                    .sum::<usize>();
            }
            run.gather_acc.push((got, tried));
            if evo.memory().experiences.is_empty() {
                // Nothing executed this generation: the manifold stays as it is.
                run.new_samples.push(0);
                run.components.push(0);
                run.dream_s.push(0.0);
            } else {
                if g + 1 == cfg.generations {
                    run.last_experiences = Some(evo.memory().experiences.clone());
                }
                let d = evo.dream()?;
                run.new_samples.push(d.record.new_samples);
                run.components.push(d.record.components);
                run.dream_s.push(d.record.seconds);
            }
            pb.inc(1);
        }
        pb.finish_and_clear();
        run.last_manifold = Some(evo.memory().manifold.clone());
        if evaluate && !ex_r.is_empty() {
            // D-fig9: R against R* (trained on every grasp executed during the run).
            let hand = evo.hand().hand();
            let configs = manifold_learn::Samples::new(hand.dof_count(), ex_q.clone())?;
            run.star_trained = ex_r.len();
            let star = manifold_learn::star::Star::train(
                hand,
                &configs,
                &ex_r,
                &ex_quality,
                &evo.params().forest,
            )?;
            for o in &objects {
                run.star.push(match o {
                    None => None,
                    Some(o) => {
                        let seed = cfg.seed ^ 0xd9;
                        let with_r = evo.evaluate(o, cfg.eval_trials, seed)?;
                        let (with_star, fell_back) = manifold_learn::star::plan_with_fallback(
                            evo.hand(),
                            &star,
                            o,
                            evo.params().planner,
                            cfg.eval_trials,
                            seed,
                        )?;
                        let mut b = summary(&with_star);
                        b.fell_back = fell_back;
                        Some((summary(&with_r), b))
                    }
                });
            }
        }
        if evaluate {
            // D-fig8: add rivellabig, then the disk, to the training objects.
            let find = |n: &str| {
                meshes
                    .iter()
                    .position(|(m, _)| m == n)
                    .and_then(|i| objects[i].as_ref())
            };
            let pb = bar(2 * cfg.phase_generations, "Paper D, new objects");
            let mut g = cfg.generations;
            // Generation `cfg.generations` (rivella and box only so far), then
            // `phase_generations` with rivellabig added, then as many with the disk too.
            for phase in 0..=2 {
                let steps = if phase == 0 { 1 } else { cfg.phase_generations };
                for _ in 0..steps {
                    if phase > 0 {
                        for n in &PHASES[..2 + phase] {
                            if let Some(o) = find(n) {
                                evo.gather(std::slice::from_ref(o), cfg.seed + g as u64)?;
                            }
                        }
                        if !evo.memory().experiences.is_empty() {
                            evo.dream()?;
                        }
                        g += 1;
                        pb.inc(1);
                    }
                    for (k, n) in PHASES.iter().enumerate() {
                        let (e, x) = match find(n) {
                            Some(o) => {
                                let tr =
                                    evo.evaluate(o, cfg.eval_trials, cfg.seed + 2000 + g as u64)?;
                                let e: Vec<f64> =
                                    tr.iter().map(|t| t.positioning_error * 1e3).collect();
                                (
                                    median(&e).unwrap_or(f64::NAN),
                                    tr.iter().filter(|t| t.accepted).count() as f64
                                        / tr.len().max(1) as f64,
                                )
                            }
                            None => (f64::NAN, f64::NAN),
                        };
                        run.phase_eps[k].push(e);
                        run.phase_executed[k].push(x);
                    }
                }
            }
            pb.finish_and_clear();
        }
        run.seconds = t.elapsed().as_secs_f64();
        runs.push(run);
        // Handed on to the next run.
        for (slot, o) in prepared.iter_mut().zip(objects) {
            if o.is_some() {
                *slot = o;
            }
        }
    }

    // D-fig4.
    rep.h2("D-fig4 — the evolved manifolds, projected on two principal components");
    if let Some(basis) = runs[0].last_manifold.as_ref().map(pca2) {
        let (axes, mean, captured) = basis;
        let project = |q: &[f64]| -> (f64, f64) {
            let c: Vec<f64> = q.iter().zip(&mean).map(|(a, b)| a - b).collect();
            (
                c.iter().zip(&axes[0]).map(|(a, b)| a * b).sum(),
                c.iter().zip(&axes[1]).map(|(a, b)| a * b).sum(),
            )
        };
        let mut panels = Vec::new();
        let (mut lo, mut hi) = (
            (f64::INFINITY, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        let mut layers_of = Vec::new();
        for r in &runs {
            let m = r
                .last_manifold
                .as_ref()
                .expect("every run ends with a manifold");
            let step = (m.len() / 1500).max(1);
            let pts: Vec<(f64, f64)> = m.rows().step_by(step).map(project).collect();
            let ex: Vec<(f64, f64)> = r
                .last_experiences
                .as_ref()
                .map(|e| e.rows().map(project).collect())
                .unwrap_or_default();
            for p in pts.iter().chain(&ex) {
                lo = (lo.0.min(p.0), lo.1.min(p.1));
                hi = (hi.0.max(p.0), hi.1.max(p.1));
            }
            layers_of.push((r.label, r.beta, pts, ex));
        }
        for (label, beta, pts, ex) in layers_of {
            panels.push(plot::Panel {
                title: format!("{label} (β = {beta})"),
                x_desc: "PC 1".into(),
                y_desc: "PC 2".into(),
                x_range: (lo.0, hi.0),
                y_range: (lo.1, hi.1),
                layers: vec![
                    plot::Layer {
                        name: "M_M".into(),
                        points: pts,
                        color: plot::PALETTE[5].mix(0.35),
                        size: 1,
                    },
                    plot::Layer {
                        name: "last experiences M_E".into(),
                        points: ex,
                        color: plot::PALETTE[0].mix(0.9),
                        size: 3,
                    },
                ],
                segments: vec![],
                polygons: vec![],
            });
        }
        plot::scatter(&out.join("d_fig4.svg"), &panels, 2)?;
        rep.figure("d_fig4.svg", "D-fig4");
        rep.p(&format!(
            "One PCA on the balanced run's last manifold for all four panels; its first two components capture \
             {:.0} % of the variance (D: 78 % on its 100th generation). Grey: M_M (one sample in {}); blue: the \
             experiences of the last generation. D's panels show the manifolds concentrating around the \
             experiences, fastest for the aggressive β; ours after {} generations.",
            100.0 * captured,
            (runs[0].last_manifold.as_ref().map_or(1, |m| m.len()) / 1500).max(1),
            cfg.generations
        ));
        rep.set("d_fig4.captured", captured);
    }

    // D-fig6.
    rep.h2("D-fig6 — new samples |S_n| per generation");
    let series: Vec<plot::Series> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| plot::Series {
            name: format!("{} (β = {})", r.label, r.beta),
            points: r
                .new_samples
                .iter()
                .enumerate()
                .map(|(g, &n)| ((g + 1) as f64, n as f64))
                .collect(),
            err: None,
            color: plot::PALETTE[i],
        })
        .collect();
    let top = runs
        .iter()
        .flat_map(|r| r.new_samples.iter())
        .copied()
        .max()
        .unwrap_or(1) as f64
        * 1.1;
    plot::line_chart(
        &out.join("d_fig6.svg"),
        &[(
            "|S_n| per generation".into(),
            (0.5, cfg.generations as f64 + 0.5),
            (0.0, top.max(1.0)),
        )],
        "generation",
        "|S_n|",
        &series,
    )?;
    rep.figure("d_fig6.svg", "D-fig6");
    let rows: Vec<Vec<String>> = runs
        .iter()
        .map(|r| {
            let first = r.new_samples.first().copied().unwrap_or(0);
            let last = r.new_samples.last().copied().unwrap_or(0);
            vec![
                r.label.to_string(),
                format!("{}", r.beta),
                format!("{first}"),
                format!("{last}"),
                r.components
                    .iter()
                    .map(|c| c.to_string())
                    .collect::<Vec<_>>()
                    .join(" "),
                r.gather_acc
                    .iter()
                    .map(|(a, t)| format!("{a}/{t}"))
                    .collect::<Vec<_>>()
                    .join(" "),
                f(
                    r.dream_s.iter().sum::<f64>() / r.dream_s.len().max(1) as f64,
                    2,
                ),
                f(r.seconds, 1),
            ]
        })
        .collect();
    rep.table(
        &[
            "evolution",
            "β",
            "|S_n| gen 1",
            "|S_n| last",
            "components per generation",
            "executed / planned per generation",
            "dreaming s/gen",
            "run s",
        ],
        &rows,
    );
    rep.p(&format!(
        "Paper D: |S_n| decreases as the manifold evolves; stable after 73 (balanced), 67 (balanced, random |M_E|), \
         41 (aggressive) and 85 (conservative) generations of 100, with N_i = 10⁵. Ours: {} generations with \
         N_i = {}, {} experiences per object — too short to reach D's stable point; the comparison is the trend \
         (|S_n| last against gen 1) and the order of the speeds.",
        cfg.generations, cfg.samples, cfg.per_object
    ));
    for r in &runs {
        let first = r.new_samples.first().copied().unwrap_or(0) as f64;
        let last = r.new_samples.last().copied().unwrap_or(0) as f64;
        rep.set(
            &format!("d_fig6.{}.last_over_first", r.label),
            if first > 0.0 { last / first } else { f64::NAN },
        );
        rep.set(&format!("d_fig6.{}.first", r.label), first);
    }

    // D-fig7.
    rep.h2("D-fig7 — positioning error ε per generation (balanced evolution)");
    let bal = &runs[0];
    let mut series = Vec::new();
    for (k, name) in EVAL.iter().enumerate() {
        if bal.eps[k].iter().all(|v| !v.is_finite()) {
            continue;
        }
        let table = table_eps.get(k).copied().flatten();
        series.push(plot::Series {
            name: match table {
                Some(t) => format!("{name} (k-d table: {t:.1} mm)"),
                None => name.to_string(),
            },
            points: bal.eps[k]
                .iter()
                .enumerate()
                .map(|(g, &e)| (g as f64, e))
                .collect(),
            err: None,
            color: plot::PALETTE[k % plot::PALETTE.len()],
        });
    }
    let ymax = y_top(&series);
    plot::line_chart(
        &out.join("d_fig7.svg"),
        &[(
            "median ε of the learned R per generation".into(),
            (-0.2, cfg.generations as f64 + 0.2),
            (0.0, ymax),
        )],
        "generation",
        "ε (mm)",
        &series,
    )?;
    rep.figure("d_fig7.svg", "D-fig7");
    let mut rows = Vec::new();
    for (k, name) in EVAL.iter().enumerate() {
        if let Some((_, why)) = skipped.iter().find(|(n, _)| n == name) {
            rows.push(vec![
                name.to_string(),
                "—".into(),
                "—".into(),
                "—".into(),
                "—".into(),
                format!("not planned: {why}"),
            ]);
            continue;
        }
        let e = &bal.eps[k];
        let (first, last) = (
            e.first().copied().unwrap_or(f64::NAN),
            e.last().copied().unwrap_or(f64::NAN),
        );
        let t = table_eps.get(k).copied().flatten().unwrap_or(f64::NAN);
        let a = &bal.acc[k];
        rows.push(vec![
            name.to_string(),
            f(first, 1),
            f(last, 1),
            f(t, 1),
            format!(
                "{} → {}",
                f(100.0 * a.first().copied().unwrap_or(f64::NAN), 0),
                f(100.0 * a.last().copied().unwrap_or(f64::NAN), 0)
            ),
            if TRAIN.contains(name) {
                "trained on"
            } else {
                "unseen"
            }
            .to_string(),
        ]);
        rep.set(&format!("d_fig7.{name}.eps_first_mm"), first);
        rep.set(&format!("d_fig7.{name}.eps_last_mm"), last);
        rep.set(&format!("d_fig7.{name}.eps_table_mm"), t);
    }
    rep.table(
        &[
            "object",
            "ε gen 0 (mm)",
            "ε last (mm)",
            "ε k-d table (mm)",
            "executed % (gen 0 → last)",
            "",
        ],
        &rows,
    );
    rep.p(
        "Paper D: ε starts above the k-d-tree heuristic of [14] and falls below it for all six objects, including \
         the four the evolution never saw. ε here is the median over the evaluation grasps of \
         `√Σ‖p_i − c_i‖²` for the heuristic's configuration rigidly fitted onto the planned contacts, before the \
         realisation's post-optimisation.",
    );
    // D-fig8.
    rep.h2("D-fig8 — new objects: rivellabig, then the disk");
    let g0 = cfg.generations;
    let n8 = bal.phase_eps.first().map_or(0, |v| v.len());
    let series: Vec<plot::Series> = PHASES
        .iter()
        .enumerate()
        .filter(|(k, _)| bal.phase_eps[*k].iter().any(|v| v.is_finite()))
        .map(|(k, n)| plot::Series {
            name: n.to_string(),
            points: bal.phase_eps[k]
                .iter()
                .enumerate()
                .map(|(i, &e)| ((g0 + i) as f64, e))
                .collect(),
            err: None,
            color: plot::PALETTE[k],
        })
        .collect();
    let ymax = y_top(&series);
    plot::line_chart(
        &out.join("d_fig8.svg"),
        &[(
            format!(
                "median ε; rivellabig added after gen {g0}, the disk after gen {}",
                g0 + cfg.phase_generations
            ),
            (g0 as f64 - 0.2, (g0 + n8.saturating_sub(1)) as f64 + 0.2),
            (0.0, ymax),
        )],
        "generation",
        "ε (mm)",
        &series,
    )?;
    rep.figure("d_fig8.svg", "D-fig8");
    let at = |k: usize, i: usize| bal.phase_eps[k].get(i).copied().unwrap_or(f64::NAN);
    let ex = |k: usize, i: usize| bal.phase_executed[k].get(i).copied().unwrap_or(f64::NAN);
    let (i1, i2) = (cfg.phase_generations, n8.saturating_sub(1));
    let rows: Vec<Vec<String>> = PHASES
        .iter()
        .enumerate()
        .map(|(k, n)| {
            vec![
                n.to_string(),
                f(at(k, 0), 1),
                f(at(k, i1), 1),
                f(at(k, i2), 1),
                format!(
                    "{} / {} / {}",
                    f(100.0 * ex(k, 0), 0),
                    f(100.0 * ex(k, i1), 0),
                    f(100.0 * ex(k, i2), 0)
                ),
            ]
        })
        .collect();
    rep.table(
        &[
            "object",
            &format!("ε gen {g0} (mm)"),
            &format!("ε gen {} (mm)", g0 + i1),
            &format!("ε gen {} (mm)", g0 + i2),
            "executed % at those generations",
        ],
        &rows,
    );
    for (k, n) in PHASES.iter().enumerate() {
        rep.set(&format!("d_fig8.{n}.eps_start_mm"), at(k, 0));
        rep.set(&format!("d_fig8.{n}.eps_end_mm"), at(k, i2));
    }
    rep.p(&format!(
        "Paper D: the error on rivellabig (× 4) starts large, falls as its experiences arrive and the manifold \
         is stable again 26 generations later; the disk, which needs the SDH's coupled joint wide open, repeats \
         the pattern; the old objects do not regress. Ours: {} generations per new object. A new object on which \
         the hand executes no grasp adds no experience, and its error cannot fall.",
        cfg.phase_generations
    ));

    // D-fig9.
    rep.h2("D-fig9 — R against R* (balanced evolution's last generation)");
    let mut rows = Vec::new();
    for (k, name) in EVAL.iter().enumerate() {
        let Some(Some((a, b))) = bal.star.get(k) else {
            continue;
        };
        rows.push(vec![
            if b.fell_back {
                format!("{name} (unfamiliar to R*: planned with R)")
            } else {
                name.to_string()
            },
            format!("{} / {}", f(a.eps_mm, 1), f(b.eps_mm, 1)),
            format!("{} / {}", f(a.realised_q, 3), f(b.realised_q, 3)),
            format!(
                "{} / {}",
                f(100.0 * a.executed, 0),
                f(100.0 * b.executed, 0)
            ),
            format!("{} / {}", f(a.ms_per_grasp, 1), f(b.ms_per_grasp, 1)),
        ]);
        rep.set(&format!("d_fig9.{name}.eps_r_mm"), a.eps_mm);
        rep.set(&format!("d_fig9.{name}.eps_star_mm"), b.eps_mm);
        rep.set(
            &format!("d_fig9.{name}.ms_ratio_star_over_r"),
            b.ms_per_grasp / a.ms_per_grasp,
        );
    }
    rep.table(
        &[
            "object",
            "ε R / R* (mm)",
            "Qµ at realised contacts, R / R*",
            "executed % R / R*",
            "ms per grasp R / R*",
        ],
        &rows,
    );
    let ratios: Vec<f64> = bal
        .star
        .iter()
        .flatten()
        .filter(|(_, b)| !b.fell_back)
        .map(|(a, b)| b.ms_per_grasp / a.ms_per_grasp)
        .filter(|v| v.is_finite())
        .collect();
    let (lo, hi) = ratios
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    rep.p(&format!(
        "Paper D: with R* the grasps keep the same positioning error and quality while planning takes 2/3–3/4 \
         less time (0.22–0.37 s), because R* replaces the analytic Q1 evaluation. Ours: R* is trained on the \
         {} grasps the balanced run executed, and its density, normalised to Qµ's scale (`manifold_learn::star`), \
         replaces Qµ in θ = Q − αR; executability is still judged by the hand's acceptance test, force closure \
         included. Where fewer than half of R*'s proposals on an object reach the 5th percentile of its density \
         on its own training grasps, the object is unfamiliar and the system falls back to R (D: \"R* is not \
         generative for new types of objects\"). Measured on the others: R*'s time per grasp is {}–{}× R's. Our analytic Qµ costs about a microsecond (the \
         Speed section), so skipping it is not where time goes: differences come from how soon each search \
         meets its stop test and from the realisation. Where R* executes fewer grasps or lower Qµ, its \
         training set is small (quick mode) and its density favours the experiences' codes over force \
         closure on a new object.",
        bal.star_trained,
        f(lo, 2),
        f(hi, 2)
    ));
    rep.data.insert(
        "paper_d".into(),
        serde_json::json!({
            "runs": runs.iter().map(|r| serde_json::json!({
                "label": r.label, "beta": r.beta, "new_samples": r.new_samples,
                "components": r.components, "eps_mm": r.eps, "executed_share": r.acc,
                "seconds": r.seconds, "r_vs_star": r.star,
                "phase_eps_mm": r.phase_eps, "phase_executed": r.phase_executed,
            })).collect::<Vec<_>>(),
            "table_eps_mm": table_eps,
            "objects": EVAL,
        }),
    );
    rep.p(&format!(
        "Paper D section: {:.1} s.",
        t0.elapsed().as_secs_f64()
    ));
    Ok(())
}

/// The first two principal axes of `m`, its mean and the share of variance they capture.
fn pca2(m: &manifold_learn::Samples) -> ([Vec<f64>; 2], Vec<f64>, f64) {
    let d = m.dim();
    let mean = m.mean();
    let mut c = nalgebra::DMatrix::<f64>::zeros(d, d);
    for q in m.rows() {
        let v = nalgebra::DVector::from_iterator(d, q.iter().zip(&mean).map(|(a, b)| a - b));
        c += &v * v.transpose();
    }
    c /= m.len().max(1) as f64;
    let e = nalgebra::SymmetricEigen::new(c);
    let mut idx: Vec<usize> = (0..d).collect();
    idx.sort_by(|a, b| e.eigenvalues[*b].total_cmp(&e.eigenvalues[*a]));
    let total: f64 = e.eigenvalues.iter().map(|v| v.max(0.0)).sum();
    let axis = |i: usize| {
        e.eigenvectors
            .column(idx[i])
            .iter()
            .copied()
            .collect::<Vec<f64>>()
    };
    let captured = if total > 0.0 {
        (e.eigenvalues[idx[0]].max(0.0) + e.eigenvalues[idx[1.min(d - 1)]].max(0.0)) / total
    } else {
        0.0
    };
    ([axis(0), axis(1.min(d - 1))], mean, captured)
}

/// The top of a y axis showing every finite point of `series` (at least 1), with 10 % headroom.
fn y_top(series: &[plot::Series]) -> f64 {
    series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .filter(|v| v.is_finite())
        .fold(1.0f64, f64::max)
        * 1.1
}
