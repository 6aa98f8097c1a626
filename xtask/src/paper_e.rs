//! Paper E §4–6: in-hand adaptation with the Allegro (E-fig15, E-fig17, E-fig18, E-fig20,
//! E-fig21 and Θ's ROC curve), simulated with `adapt-ctl` (rapier3d, simulated tactile
//! readings) instead of the paper's real Allegro with BioTac sensors.
//!
//! Per object: the HFTS plans grasps with our Allegro (hand-kin's table), realised on the true
//! mesh; Θ is trained on simulated fills of those grasps with random stiffness; the best grasp
//! (largest θ among those that hold) is filled and shaken with no adaptation, the baseline of
//! \[32\] and the paper's adaptation.

use crate::plot;
use crate::report::{Report, bar, f};
use adapt_ctl::body::{Collision, ObjectBody};
use adapt_ctl::gait::{GaitSettings, Gaiter, baseline_target, rest_residual};
use adapt_ctl::impedance::ImpedanceParams;
use adapt_ctl::sim::SimParams;
use adapt_ctl::stability::{StabilityModel, StabilityParams};
use adapt_ctl::tactile::TactileParams;
use adapt_ctl::train::{TrainParams, training_set};
use adapt_ctl::trial::{
    Grasp, Method, Scenario, Setup, ShakeAxis, TrialParams, TrialResult, run_trial,
};
use anyhow::{Context, Result};
use grasp_mesh::{Mesh, Vector3};
use grasp_wrench::sampling::task_rng;
use grasp_wrench::stats::median;
use hand_kin::Hand;
use hand_kin::reach::{MeshPlan, TableHand, TableParams, prepare_mesh};
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// One object of E-fig15.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectCfg {
    /// Label in the tables.
    pub label: String,
    /// Mesh, relative to the workspace root (metres); `../shared/…` paths are skipped with a
    /// note when that folder is absent.
    pub mesh: String,
    /// Empty weight, g (the paper's where it gives one).
    pub empty_g: f64,
    /// The paper's E-fig15 row (without, \[32\], improved), g; `None` for our own objects.
    pub paper: Option<(f64, f64, f64)>,
}

/// Sizes of the experiments.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub seed: u64,
    pub urdf: String,
    pub hand: String,
    /// Allegro table size.
    pub samples: usize,
    pub objects: Vec<ObjectCfg>,
    /// Points sampled per object for the HFTS.
    pub points: usize,
    /// Candidate spacing of the fingertip units over the pad radius (paper E's density:
    /// `MeshPlan::PAPER_E_SUBSAMPLE`).
    pub subsample: f64,
    /// Planner runs per object (grasps kept: those accepted that hold).
    pub plan_runs: usize,
    /// Simulated training fills for Θ.
    pub train_trials: usize,
    /// Repetitions per object and method (E: 5).
    pub reps: usize,
    /// E-fig20's loads, g (E: 10…50).
    pub shake_loads: Vec<f64>,
    /// E-fig17's random targets per object (E: 10⁵).
    pub fig17_targets: usize,
    /// The first this many of them also searched through the whole hierarchy (ours, beside
    /// the paper's scope): that search explores most of `G_Φ` (a median 75 %), about 60 ms
    /// per search on spaces of paper E's density.
    pub fig17_hierarchy_targets: usize,
    /// E-fig17 over ε_R (the paper gives no value; ours is 5 mm): these bounds, m …
    #[serde(default)]
    pub fig17_epsilons: Vec<f64>,
    /// … on the first this many targets per object, both scopes.
    #[serde(default)]
    pub fig17_sweep_targets: usize,
}

impl crate::report::Seeded for Config {
    fn set_seed(&mut self, seed: u64) {
        self.seed = seed;
    }
}

struct Prepared {
    label: String,
    paper: Option<(f64, f64, f64)>,
    body: ObjectBody,
    input: hand_kin::reach::MeshInput<<TableHand as hfts::hand::HandModel>::Object>,
    /// Grasps that hold at t = 0, best θ first.
    grasps: Vec<Grasp>,
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt();
    (m, s)
}

pub fn run_all(cfg: &Config, root: &Path, rep: &mut Report, out: &Path) -> Result<()> {
    let t_all = Instant::now();
    rep.markdown
        .push_str("\n# Paper E §4–6 — in-hand adaptation (simulated)\n");
    rep.p(&format!(
        "Paper E ran on a real Allegro hand with BioTac sensors. Ours run in **rapier3d** (`adapt-ctl`): the object \
         is a rigid body with its mesh's mass properties (density from the empty weight) and a V-HACD collision \
         shape, the three fingertips (F1 index, F2 middle, F3 thumb) are force-driven balls of the Allegro's pad \
         radius, friction µ = 0.8, fingertip force ≤ 2.5 N. Tactile readings are **simulated** (normal and \
         tangential force per fingertip, with noise, a 20 ms lag and a compressive response). Grasps are planned by the HFTS with our Allegro \
         table on fingertip spaces of paper E's density (candidates {} r apart: nearly every sampled point is judged) and realised on \
         the true mesh, and the gaiting searches walk the same spaces; Θ is trained on simulated fills labelled by outcome.",
        cfg.subsample
    ));
    let hand = Hand::load(&root.join(&cfg.urdf), &root.join(&cfg.hand))
        .with_context(|| format!("loading {}", cfg.urdf))?;
    let desc = hand.desc().clone();
    let order = adapt_ctl::plan::paper_order(&desc)?;
    let pb = bar(cfg.samples, "Paper E: Allegro reachability table");
    let th = TableHand::build_parallel(
        hand,
        &TableParams {
            samples: cfg.samples,
            seed: cfg.seed,
            ..Default::default()
        },
        || pb.inc(1),
    )?;
    pb.finish_and_clear();
    let sim = SimParams {
        tip_radius: desc.radius,
        ..Default::default()
    };
    let imp = ImpedanceParams::default();
    let tac = TactileParams::default();

    // Objects, grasps.
    let mut objs: Vec<Prepared> = Vec::new();
    let mut skipped = Vec::new();
    for (oi, o) in cfg.objects.iter().enumerate() {
        let path = root.join(&o.mesh);
        if !path.exists() {
            skipped.push(format!("{} ({} absent)", o.label, o.mesh));
            continue;
        }
        let (mesh, _) = Mesh::load(&path).with_context(|| format!("loading {}", o.mesh))?;
        let body = ObjectBody::with_mass(&mesh, o.empty_g * 1e-3, Collision::default())?;
        let input = prepare_mesh(
            &th,
            desc.radius,
            &mesh,
            &MeshPlan {
                points: cfg.points,
                tp: 10,
                subsample: cfg.subsample,
                seed: cfg.seed,
            },
        )?;
        let planned = adapt_ctl::plan::plan_holding(
            &input,
            &th,
            adapt_ctl::plan::holding_planner(sim.friction, desc.radius),
            cfg.plan_runs,
            (cfg.seed, 70_000 + 1000 * oi as u64),
            order,
            &body,
            ((sim.friction, imp.max_force, sim.gravity), 1.2),
        )?;
        if planned.grasps.is_empty() {
            skipped.push(format!(
                "{} (none of {} planned grasps, {} accepted, holds it)",
                o.label, planned.runs, planned.accepted
            ));
            continue;
        }
        objs.push(Prepared {
            label: o.label.clone(),
            paper: o.paper,
            body,
            input,
            grasps: planned.grasps.into_iter().map(|s| s.1).collect(),
        });
    }
    if !skipped.is_empty() {
        rep.p(&format!("Skipped: {}.", skipped.join("; ")));
    }
    anyhow::ensure!(!objs.is_empty(), "Paper E: no object could be grasped");

    // Θ.
    let t0 = Instant::now();
    let pool: Vec<(&ObjectBody, Vec<Grasp>)> = objs
        .iter()
        .map(|o| (&o.body, o.grasps.iter().take(24).copied().collect()))
        .collect();
    let pb = bar(cfg.train_trials, "Paper E: simulated training fills for Θ");
    let set = training_set::<TableHand>(
        &pool,
        &sim,
        &imp,
        &tac,
        &TrainParams {
            trials: cfg.train_trials,
            seed: cfg.seed,
            ..Default::default()
        },
        || pb.inc(1),
    )?;
    pb.finish_and_clear();
    let (model, roc) = StabilityModel::fit(
        &set.stable,
        &set.unstable,
        &StabilityParams {
            seed: cfg.seed,
            ..Default::default()
        },
    )?;
    let train_s = t0.elapsed().as_secs_f64();
    rep.h2("Θ — the stability model and its ROC curve");
    rep.table(
        &["", "ours", "paper E / [32]"],
        &[
            vec![
                "training trials (fills and shakes)".into(),
                format!(
                    "{} ({} failed, {} could not start)",
                    set.trials, set.failed, set.skipped
                ),
                "real grasps of various objects".into(),
            ],
            vec![
                "states stable / unstable".into(),
                format!("{} / {}", set.stable.len(), set.unstable.len()),
                "–".into(),
            ],
            vec![
                "state g".into(),
                "K (3), L (3), S = ln(1 + f/f₀) of (f_n, f_t) × 3 (6), simulated".into(),
                "K, L, S ∈ ℝ⁵⁷ (BioTac)".into(),
            ],
            vec![
                "components (BIC)".into(),
                model.gmm().components().to_string(),
                "–".into(),
            ],
            vec![
                "threshold at FPR 15 %".into(),
                format!(
                    "{} (TPR {} %)",
                    f(roc.chosen.threshold, 1),
                    f(roc.chosen.tpr * 100.0, 1)
                ),
                "−100 (FPR 15 %)".into(),
            ],
            vec!["ROC AUC".into(), f(roc.auc, 3), "–".into()],
            vec![
                "time (simulate + fit)".into(),
                format!("{} s", f(train_s, 1)),
                "offline".into(),
            ],
        ],
    );
    rep.p("The log-likelihood is of the standardised 12-D state, so its scale differs from the paper's −100 on 63 dimensions; the threshold is chosen the same way, from the ROC curve at a 15 % false-positive rate.");
    rep.set("e_roc/auc", roc.auc);
    rep.set("e_roc/tpr", roc.chosen.tpr);
    plot::line_chart(
        &out.join("e_roc.svg"),
        &[(
            "Θ's ROC (held-out stable vs unstable states)".into(),
            (0.0, 1.0),
            (0.0, 1.0),
        )],
        "false-positive rate",
        "true-positive rate",
        &[
            plot::Series {
                name: format!("Θ (AUC {})", f(roc.auc, 3)),
                points: roc.points.iter().map(|p| (p.fpr, p.tpr)).collect(),
                err: None,
                color: plot::PALETTE[0],
            },
            plot::Series {
                name: "chance".into(),
                points: vec![(0.0, 0.0), (1.0, 1.0)],
                err: None,
                color: plot::PALETTE[3],
            },
        ],
    )?;
    rep.figure("e_roc.svg", "ROC curve of the stability model");

    let gaiters: Vec<Gaiter<'_, TableHand>> = objs
        .iter()
        .map(|o| Gaiter::new(&o.input.graph, &th, order, GaitSettings::default()))
        .collect::<Result<_, _>>()?;
    // Ours beside the paper's: Alg. 8 through the whole hierarchy (E-fig17, E-fig21).
    let wide: Vec<Gaiter<'_, TableHand>> = objs
        .iter()
        .map(|o| {
            let settings = GaitSettings {
                scope: hfts::gaiting::GaitScope::Hierarchy,
                ..GaitSettings::default()
            };
            Gaiter::new(&o.input.graph, &th, order, settings)
        })
        .collect::<Result<_, _>>()?;
    // And bounded: best-first through the hierarchy's tree (E-fig17, E-fig21).
    let best_first: Vec<Gaiter<'_, TableHand>> = objs
        .iter()
        .map(|o| {
            let settings = GaitSettings {
                scope: hfts::gaiting::GaitScope::BestFirst,
                ..GaitSettings::default()
            };
            Gaiter::new(&o.input.graph, &th, order, settings)
        })
        .collect::<Result<_, _>>()?;
    let setup_of = |i: usize| Setup {
        body: &objs[i].body,
        grasp: objs[i].grasps[0],
        model: Some(&model),
        gaiter: Some(&gaiters[i]),
        sim,
        impedance: imp,
        tactile: tac,
    };

    // E-fig15.
    let jobs: Vec<(usize, Method, usize)> = (0..objs.len())
        .flat_map(|o| {
            Method::ALL
                .into_iter()
                .flat_map(move |m| (0..cfg.reps).map(move |r| (o, m, r)))
        })
        .collect();
    // One fill of object `o` with method `m`, repetition `r`, from `setup`.
    let fill = |setup: Setup<'_, TableHand>,
                (o, m, r): (usize, Method, usize),
                pb: &indicatif::ProgressBar| {
        let res = run_trial(
            &setup,
            &Scenario::fill(),
            m,
            &TrialParams {
                seed: cfg.seed + 31 * r as u64 + 7 * o as u64,
                ..Default::default()
            },
        );
        pb.inc(1);
        res
    };
    let pb = bar(jobs.len(), "E-fig15: filling");
    let fills: Vec<TrialResult> = jobs
        .par_iter()
        .map(|&job| fill(setup_of(job.0), job, &pb))
        .collect::<Result<_, _>>()?;
    pb.finish_and_clear();
    // Ours beside them: the improved method with the best-first gaiting search (the same
    // trials and seeds as the improved method's).
    let hfts_jobs: Vec<(usize, Method, usize)> = jobs
        .iter()
        .filter(|(_, m, _)| *m == Method::Hfts)
        .copied()
        .collect();
    let pb = bar(hfts_jobs.len(), "E-fig15: filling, best-first gaiting");
    let fills_bf: Vec<TrialResult> = hfts_jobs
        .par_iter()
        .map(|&job| {
            let setup = Setup {
                gaiter: Some(&best_first[job.0]),
                ..setup_of(job.0)
            };
            fill(setup, job, &pb)
        })
        .collect::<Result<_, _>>()?;
    pb.finish_and_clear();
    let mut rows = Vec::new();
    let mut sums = [0.0; 3];
    let mut sum_bf = 0.0;
    for (oi, o) in objs.iter().enumerate() {
        let cap = jobs
            .iter()
            .zip(&fills)
            .find(|((oo, _, _), _)| *oo == oi)
            .map_or(0.0, |(_, r)| r.static_capacity / sim.gravity * 1e3);
        let mut row = vec![o.label.clone(), f(o.body.mass() * 1e3, 0), f(cap, 0)];
        for (mi, m) in Method::ALL.iter().enumerate() {
            let w: Vec<f64> = jobs
                .iter()
                .zip(&fills)
                .filter(|((oo, mm, _), _)| *oo == oi && mm == m)
                .map(|(_, r)| (r.object_mass + r.added_mass) * 1e3)
                .collect();
            let (mu, sd) = mean_std(&w);
            sums[mi] += mu;
            rep.set(&format!("e_fig15/{}/{:?}_g", o.label, m), mu);
            row.push(format!("{} ± {}", f(mu, 1), f(sd, 1)));
        }
        let w: Vec<f64> = hfts_jobs
            .iter()
            .zip(&fills_bf)
            .filter(|((oo, _, _), _)| *oo == oi)
            .map(|(_, r)| (r.object_mass + r.added_mass) * 1e3)
            .collect();
        let (mu, sd) = mean_std(&w);
        sum_bf += mu;
        rep.set(&format!("e_fig15/{}/HftsBestFirst_g", o.label), mu);
        row.push(format!("{} ± {}", f(mu, 1), f(sd, 1)));
        row.push(match o.paper {
            Some((a, b, c)) => format!("{a} / {b} / {c}"),
            None => "–".into(),
        });
        rows.push(row);
    }
    for (mi, m) in Method::ALL.iter().enumerate() {
        rep.set(
            &format!("e_fig15/mean/{:?}_g", m),
            sums[mi] / objs.len() as f64,
        );
    }
    rep.set(
        "e_fig15/mean/HftsBestFirst_g",
        sum_bf / objs.len().max(1) as f64,
    );
    rep.set("e_fig15/improved_over_without", sums[2] / sums[0].max(1e-9));
    rep.set("e_fig15/baseline_over_without", sums[1] / sums[0].max(1e-9));
    rep.h2("E-fig15 — the heaviest weight held while filling (g, mean ± std)");
    rep.table(
        &[
            "object",
            "empty",
            "clarabel bound",
            "without",
            "with [32]",
            "improved (HFTS)",
            "improved, best-first gaiting (ours)",
            "paper: without / [32] / improved",
        ],
        &rows,
    );
    let gaits_fill: usize = jobs
        .iter()
        .zip(&fills)
        .filter(|((_, m, _), _)| *m == Method::Hfts)
        .map(|(_, r)| r.gaits.len())
        .sum();
    // How the trials ended, per method: a verdict of Θ ends most adaptive trials before the
    // object physically leaves the hand, and the reader should see which.
    let endings: Vec<String> = Method::ALL
        .iter()
        .map(|m| {
            let mut n = std::collections::BTreeMap::<String, usize>::new();
            for (_, r) in jobs.iter().zip(&fills).filter(|((_, mm, _), _)| mm == m) {
                *n.entry(format!("{:?}", r.outcome)).or_default() += 1;
            }
            let gaits: usize = jobs
                .iter()
                .zip(&fills)
                .filter(|((_, mm, _), _)| mm == m)
                .map(|(_, r)| r.gaits.len())
                .sum();
            format!(
                "{}: {} ({} gaits)",
                m.label(),
                n.iter()
                    .map(|(k, v)| format!("{v} {k}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                gaits
            )
        })
        .collect();
    rep.p(&format!("Trial endings — {}.", endings.join("; ")));
    rep.p(&format!(
        "*clarabel bound*: the heaviest object the initial contacts hold quasi-statically within the friction cones and \
         f_max (the second-order cone programme of `adapt_ctl::statics`), an upper bound no controller can pass with \
         those contacts. Filling at 40 g/s up to 400 g added; a trial ends when the object leaves the hand (15 mm), fewer than two \
         fingertips touch, or Θ predicts unstable for 2 s (E §6.2.1). {} HFTS gaits were planned over the improved \
         trials. The paper's order is without < [32] < improved; where ours differs, the table below shows what the \
         trials did. The simulated fingertips, force limit and friction are not the Allegro's and BioTac's: the \
         numbers compare the methods on one simulated hand, not our hand with the paper's.",
        gaits_fill
    ));
    // The improved method with the best-first search: what its gaits did.
    let (n_paper, d_paper) = gait_moves(
        jobs.iter()
            .zip(&fills)
            .filter(|((_, m, _), _)| *m == Method::Hfts)
            .map(|(_, r)| r),
    );
    let (n_bf, d_bf) = gait_moves(&fills_bf);
    let n_obj = objs.len().max(1) as f64;
    let (w_paper, w_bf) = (sums[2] / n_obj, sum_bf / n_obj);
    rep.set("e_fig15/best_first_gaits", n_bf as f64);
    rep.set(
        "e_fig15/best_first_move_mm_median",
        median(&d_bf).unwrap_or(0.0),
    );
    rep.set(
        "e_fig15/hfts_move_mm_median",
        median(&d_paper).unwrap_or(0.0),
    );
    rep.p(&format!(
        "*Improved, best-first gaiting*: the same trials (seeds, stiffness adaptation, Θ) with Alg. 8's exact \
         best unit within the residual bound over the whole object (E-fig17's best-first column) instead of the \
         paper's neighbourhood: {n_bf} gaits (paper scope: {n_paper}), a median new gait starting {} mm from its \
         target (paper scope: {} mm), {} g held on average over the objects (paper scope: {} g). {}",
        f(median(&d_bf).unwrap_or(0.0), 1),
        f(median(&d_paper).unwrap_or(0.0), 1),
        f(w_bf, 1),
        f(w_paper, 1),
        if w_bf < w_paper {
            "A nearer rest length reached by a longer move does not hold more weight here."
        } else {
            "The better rest lengths the whole object offers hold more weight here."
        }
    ));

    // Why the order is what it is: Θ's verdicts along the fixed-stiffness fills, and what the
    // adaptive trials' gaits did, measured on the trials above.
    let settle = TrialParams::default().settle;
    let mut diag = Vec::new();
    let (mut alarm_trials, mut alarm_objects, mut fixed_trials) = (0usize, 0usize, 0usize);
    let mut dropped_after_gait = [0usize; 2];
    // The most added at any trial's first decision, g.
    let mut added_at_first: f64 = 0.0;
    for (oi, o) in objs.iter().enumerate() {
        let of = |m: Method| {
            jobs.iter()
                .zip(&fills)
                .filter(move |((oo, mm, _), _)| *oo == oi && *mm == m)
                .map(|(_, r)| r)
        };
        let mut row = vec![o.label.clone()];
        // Without adaptation: Θ's verdict at the first recorded decision (the filling has just
        // begun: at most `added_at_first`) and the load at which it first said unstable, against
        // the load the grasp dropped at.
        let (mut first_unstable, mut failed_at, mut at_start) = (Vec::new(), Vec::new(), 0);
        for r in of(Method::None) {
            let decided: Vec<_> = r.series.iter().filter(|x| x.t >= settle).collect();
            if let Some(x) = decided.first() {
                added_at_first = added_at_first.max(x.added_mass * 1e3);
                if x.stable == Some(false) {
                    at_start += 1;
                }
            }
            if let Some(x) = decided.iter().find(|x| x.stable == Some(false)) {
                first_unstable.push(x.added_mass * 1e3);
            }
            failed_at.push(r.added_mass * 1e3);
        }
        alarm_trials += at_start;
        fixed_trials += failed_at.len();
        alarm_objects += usize::from(at_start > 0 && at_start == failed_at.len());
        row.push(format!("{at_start}/{}", failed_at.len()));
        row.push(format!(
            "{} / {}",
            median(&first_unstable).map_or("never".into(), |v| f(v, 1)),
            median(&failed_at).map_or("–".into(), |v| f(v, 1))
        ));
        for (mi, m) in [Method::Baseline, Method::Hfts].into_iter().enumerate() {
            let (mut gaits, mut first_gait, mut after, mut n) = (0, Vec::new(), 0, 0);
            for r in of(m) {
                n += 1;
                gaits += r.gaits.len();
                if let Some(g) = r.gaits.first() {
                    let added = r
                        .series
                        .iter()
                        .find(|x| x.t >= g.t)
                        .map_or(r.added_mass, |x| x.added_mass);
                    first_gait.push(added * 1e3);
                }
                // Ended (not survived) within half a second of a gait's start.
                if r.outcome != adapt_ctl::trial::Outcome::Survived
                    && r.gaits.iter().any(|g| r.end_time - g.t <= 0.5)
                {
                    after += 1;
                }
            }
            dropped_after_gait[mi] += after;
            row.push(format!(
                "{gaits} · {} · {after}/{n}",
                median(&first_gait).map_or("–".into(), |v| f(v, 1)),
            ));
        }
        diag.push(row);
    }
    rep.table(
        &[
            "object",
            "without: Θ unstable at its first decision (trials)",
            "without: g added when Θ first says unstable / when it fails (median)",
            "[32]: gaits · g added at the first (median) · trials ending ≤ 0.5 s after a gait",
            "improved (HFTS): the same",
        ],
        &diag,
    );
    rep.p(&format!(
        "Measured on the trials above. In {alarm_trials} of the {fixed_trials} fills without adaptation (every one on \
         {alarm_objects} of the {} objects) Θ calls the grasp unstable at its first decision, with at most {} g added \
         (at the threshold's 15 % FPR its held-out TPR is {} %: only that share of held-out stable states is called \
         stable). The adaptive methods then act from the start: stiffness adaptation and, outside the Mahalanobis \
         bound, a gait. [32]'s gait aims at a point that need not be on the surface (E Fig. 16); {} of its trials \
         ended within 0.5 s of a gait, {} of the improved trials did. A trial in which no gait starts runs the \
         same code for [32] and the improved method (the same stiffness adaptation, the same sensor noise), so the \
         two hold the same weight there.",
        objs.len(),
        f(added_at_first, 1),
        f(roc.chosen.tpr * 100.0, 1),
        dropped_after_gait[0],
        dropped_after_gait[1],
    ));
    rep.set("e_fig15/alarm_at_start_trials", alarm_trials as f64);
    rep.set(
        "e_fig15/baseline_ended_after_gait",
        dropped_after_gait[0] as f64,
    );
    rep.set(
        "e_fig15/hfts_ended_after_gait",
        dropped_after_gait[1] as f64,
    );

    // E-fig18: one improved fill on the first object.
    let first = jobs
        .iter()
        .position(|&(o, m, r)| o == 0 && m == Method::Hfts && r == 0)
        .expect("a job");
    let tr = &fills[first];
    std::fs::write(
        out.join("e_fig18.csv"),
        adapt_ctl::trial::series_csv(&tr.series),
    )?;
    let kn: Vec<(f64, f64)> = tr
        .series
        .iter()
        .map(|s| (s.t, s.stiffness.iter().map(|k| k * k).sum::<f64>().sqrt()))
        .collect();
    let ll: Vec<(f64, f64)> = tr
        .series
        .iter()
        .filter(|s| s.t >= TrialParams::default().settle)
        .filter_map(|s| s.log_likelihood.map(|l| (s.t, l.max(-200.0))))
        .collect();
    let tmax = tr.end_time.max(0.1);
    let kmax = kn.iter().map(|p| p.1).fold(0.0, f64::max) * 1.1 + 1.0;
    let (lmin, lmax) = ll.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
        (a.0.min(p.1), a.1.max(p.1))
    });
    // Each gait as a vertical tick from `lo` to `hi`: one polyline (a comb along `lo`, the
    // chart's lower edge), so that a single gait is drawn too.
    let gait_marks = |lo: f64, hi: f64| -> Vec<(f64, f64)> {
        tr.gaits
            .iter()
            .flat_map(|g| [(g.t, lo), (g.t, hi), (g.t, lo)])
            .collect()
    };
    plot::line_chart(
        &out.join("e_fig18.svg"),
        &[(
            format!("‖K‖ while filling {} (improved)", objs[0].label),
            (0.0, tmax),
            (0.0, kmax),
        )],
        "time (s)",
        "‖K‖",
        &[
            plot::Series {
                name: "‖K‖".into(),
                points: kn.clone(),
                err: None,
                color: plot::PALETTE[0],
            },
            plot::Series {
                name: "gait planned".into(),
                points: gait_marks(0.0, kmax),
                err: None,
                color: plot::PALETTE[1],
            },
        ],
    )
    .and_then(|_| {
        // The second panel: likelihood and threshold, drawn as its own chart beside.
        plot::line_chart(
            &out.join("e_fig18_ll.svg"),
            &[(
                "log-likelihood ln p(g|Θ) of the same trial".into(),
                (0.0, tmax),
                (lmin.min(model.threshold()) - 5.0, lmax + 5.0),
            )],
            "time (s)",
            "ln p(g | Θ)",
            &[
                plot::Series {
                    name: "ln p(g|Θ)".into(),
                    points: ll.clone(),
                    err: None,
                    color: plot::PALETTE[2],
                },
                plot::Series {
                    name: "threshold".into(),
                    points: vec![(0.0, model.threshold()), (tmax, model.threshold())],
                    err: None,
                    color: plot::PALETTE[3],
                },
                plot::Series {
                    name: "gait planned".into(),
                    points: gait_marks(lmin.min(model.threshold()) - 5.0, lmax + 5.0),
                    err: None,
                    color: plot::PALETTE[1],
                },
            ],
        )
    })?;
    rep.h2("E-fig18 — one filling trial: ‖K‖, the log-likelihood and the gaits");
    rep.figure("e_fig18.svg", "stiffness norm over time");
    rep.figure(
        "e_fig18_ll.svg",
        "log-likelihood over time with the threshold",
    );
    rep.p(&format!(
        "{} on {}: ended {:?} at {} s with {} g added, {} gaits planned, stiffness adapted on {} control steps. \
         Paper E-fig18 (rivella, real): ‖K‖ constant while stable, rising under force adaptation, F2 then F1 gaits.",
        Method::Hfts.label(),
        objs[0].label,
        tr.outcome,
        f(tr.end_time, 2),
        f(tr.added_mass * 1e3, 0),
        tr.gaits.len(),
        tr.adapting_steps
    ));

    // E-fig20.
    let mut sjobs = Vec::new();
    for o in 0..objs.len() {
        for axis in [ShakeAxis::Horizontal, ShakeAxis::Vertical] {
            for &load in &cfg.shake_loads {
                for m in Method::ALL {
                    for r in 0..cfg.reps {
                        sjobs.push((o, axis, load, m, r));
                    }
                }
            }
        }
    }
    let pb = bar(sjobs.len(), "E-fig20: shaking");
    let shakes: Vec<Option<TrialResult>> = sjobs
        .par_iter()
        .map(|&(o, axis, load, m, r)| {
            let res = run_trial(
                &setup_of(o),
                &Scenario::shake(axis, load * 1e-3),
                m,
                &TrialParams {
                    seed: cfg.seed + 131 * r as u64 + 17 * o as u64 + load as u64,
                    ..Default::default()
                },
            );
            pb.inc(1);
            match res {
                Ok(t) => Ok(Some(t)),
                Err(adapt_ctl::AdaptError::DoesNotHold { .. }) => Ok(None),
                Err(e) => Err(e),
            }
        })
        .collect::<Result<_, _>>()?;
    pb.finish_and_clear();
    // One time series per method (first object, horizontal, first load) beside the report.
    for m in Method::ALL {
        if let Some(Some(t)) = sjobs
            .iter()
            .zip(&shakes)
            .find(|((o, ax, _, mm, r), _)| {
                *o == 0 && *ax == ShakeAxis::Horizontal && *mm == m && *r == 0
            })
            .map(|(_, t)| t)
        {
            std::fs::write(
                out.join(format!("e_fig20_{:?}.csv", m).to_lowercase()),
                adapt_ctl::trial::series_csv(&t.series),
            )?;
        }
    }
    for m in Method::ALL.iter() {
        if let Some(t) = jobs
            .iter()
            .position(|&(o, mm, r)| o == 0 && mm == *m && r == 0)
        {
            std::fs::write(
                out.join(format!("e_fig15_{:?}.csv", m).to_lowercase()),
                adapt_ctl::trial::series_csv(&fills[t].series),
            )?;
        }
    }
    let mut srows = Vec::new();
    let mut smeans = [Vec::new(), Vec::new(), Vec::new()];
    for (oi, o) in objs.iter().enumerate() {
        for axis in [ShakeAxis::Horizontal, ShakeAxis::Vertical] {
            let mut row = vec![o.label.clone(), format!("{axis:?}").to_lowercase()];
            for (mi, m) in Method::ALL.iter().enumerate() {
                let a: Vec<f64> = sjobs
                    .iter()
                    .zip(&shakes)
                    .filter(|((oo, ax, _, mm, _), _)| *oo == oi && *ax == axis && mm == m)
                    .map(|(_, r)| r.as_ref().map_or(0.0, |t| t.max_accel))
                    .collect();
                let (mu, sd) = mean_std(&a);
                smeans[mi].push(mu);
                row.push(format!("{} ± {}", f(mu, 2), f(sd, 2)));
            }
            srows.push(row);
        }
    }
    for (mi, m) in Method::ALL.iter().enumerate() {
        let (mu, _) = mean_std(&smeans[mi]);
        rep.set(&format!("e_fig20/mean/{:?}_ms2", m), mu);
    }
    rep.h2("E-fig20 — the largest shaking acceleration held (m/s², mean ± std over loads and repetitions)");
    rep.table(
        &[
            "object",
            "direction",
            "without",
            "with [32]",
            "improved (HFTS)",
        ],
        &srows,
    );
    rep.p(&format!(
        "Loads {:?} g; 14 strokes of 10 cm (7 levels 2 → 8 m/s², there and back), 8 = held throughout, 0 = dropped in the first level. \
         Paper E-fig20 (real): improved ≥ [32] ≥ without on every object, many grasps holding 8 m/s².",
        cfg.shake_loads
    ));

    // E-fig21: gaiting inside the loop.
    let evs: Vec<&adapt_ctl::trial::GaitEvent> = fills
        .iter()
        .chain(shakes.iter().flatten())
        .zip(jobs.iter().map(|j| j.1).chain(sjobs.iter().map(|j| j.3)))
        .filter(|(_, m)| *m == Method::Hfts)
        .flat_map(|(t, _)| t.gaits.iter())
        .collect();
    let ms: Vec<f64> = evs.iter().map(|e| e.seconds * 1e3).collect();
    let frac: Vec<f64> = evs.iter().map(|e| e.explored_fraction * 100.0).collect();
    let assess: Vec<f64> = fills
        .iter()
        .map(|t| t.assess_us)
        .filter(|x| *x > 0.0)
        .collect();
    let step_max = fills.iter().map(|t| t.max_step_us).fold(0.0, f64::max);
    rep.h2("E-fig21 — gaiting inside the control loop");
    let (mean_ms, _) = mean_std(&ms);
    rep.table(
        &["", "ours", "paper E"],
        &[
            vec![
                "gaiting searches (F1 and F2 in parallel)".into(),
                ms.len().to_string(),
                "–".into(),
            ],
            vec![
                "time per search, mean / median".into(),
                match median(&ms) {
                    Some(md) => format!("{} / {} ms", f(mean_ms, 2), f(md, 2)),
                    None => "– (no gait)".into(),
                },
                "20–40 ms".into(),
            ],
            vec![
                "explored nodes of G_Φ, median".into(),
                median(&frac).map_or("–".into(), |m| format!("{} %", f(m, 2))),
                "< 5 %".into(),
            ],
            vec![
                "Θ's assessment per control step, mean".into(),
                format!("{} µs", f(mean_std(&assess).0, 2)),
                "–".into(),
            ],
            vec![
                "slowest controller step (incl. a gait search)".into(),
                format!("{} µs", f(step_max, 0)),
                "1 kHz loop".into(),
            ],
        ],
    );
    rep.p(
        "Inside the loop Alg. 8 starts from λ_g, the node of the current contacts (E Eq. 20): the units nearest the \
         measured contacts, which slide away from the planned ones, and searches Λ_Φ as the paper does: the moving \
         fingertip's siblings and cousins within the residual bound (E-fig17 below compares it with our search \
         through the whole hierarchy). F1's and F2's searches run in parallel; a search's time is the longer of \
         the two, each timed on its own thread, and the slowest step counts a replan the same way (timing the \
         parallel join from outside would add whatever work a waiting thread picks up from the other trials \
         running beside it).",
    );
    rep.set("e_fig21/searches", ms.len() as f64);
    rep.set("e_fig21/assess_us", mean_std(&assess).0);

    // E-fig17: residual over random targets within 20 mm, with the paper's scope of Alg. 8
    // and ours through the whole hierarchy.
    let mut rows17 = Vec::new();
    let (mut all_ours, mut all_wide, mut all_base) = (Vec::new(), Vec::new(), Vec::new());
    let mut all_best = Vec::new();
    let mut all_base_wide = Vec::new();
    // [32]'s residuals per object and target (mm), for the ε_R sweep.
    let mut per_object_base: Vec<Vec<f64>> = Vec::new();
    // Per scope (paper, hierarchy, best-first): search times and explored shares of moving
    // searches.
    let mut search_ms: [Vec<f64>; 3] = Default::default();
    let mut search_explored: [Vec<f64>; 3] = Default::default();
    let pb = bar(cfg.fig17_targets * objs.len(), "E-fig17: gaiting residuals");
    type Search = (f64, f64, Option<f64>);
    type Fig17 = ((Search, Option<Search>, Search), f64);
    for (oi, o) in objs.iter().enumerate() {
        let g = o.grasps[0];
        let l = grasp_rest_lengths(&g.contacts);
        let res: Vec<Fig17> = (0..cfg.fig17_targets)
            .into_par_iter()
            .map(|k| -> Result<Fig17> {
                let target = fig17_target(cfg.seed, oi, k, &l);
                let resid = |p: &[Vector3; 3]| rest_residual(p, &target);
                let search = |gaiter: &Gaiter<'_, TableHand>| -> Result<(f64, f64, Option<f64>)> {
                    let (planned, secs) = gaiter.plan_timed(&g.contacts, &target)?;
                    Ok(match planned {
                        Some(pl) => (pl.rest_residual, secs, Some(pl.explored_fraction)),
                        None => (resid(&g.contacts), secs, None),
                    })
                };
                let paper = search(&gaiters[oi])?;
                let wide = if k < cfg.fig17_hierarchy_targets {
                    Some(search(&wide[oi])?)
                } else {
                    None
                };
                let bounded = search(&best_first[oi])?;
                let (finger, q) = baseline_target(&g.contacts, &target);
                let mut p = g.contacts;
                p[finger] = o.body.closest_surface_point(&q);
                pb.inc(1);
                Ok(((paper, wide, bounded), resid(&p)))
            })
            .collect::<Result<_>>()?;
        for (s, searches) in [
            res.iter().map(|r| r.0.0).collect::<Vec<_>>(),
            res.iter().filter_map(|r| r.0.1).collect(),
            res.iter().map(|r| r.0.2).collect(),
        ]
        .into_iter()
        .enumerate()
        {
            search_ms[s].extend(searches.iter().map(|x| x.1 * 1e3));
            search_explored[s].extend(searches.iter().filter_map(|x| x.2.map(|e| e * 100.0)));
        }
        let a: Vec<f64> = res.iter().map(|r| r.0.0.0 * 1e3).collect();
        let w: Vec<f64> = res
            .iter()
            .filter_map(|r| r.0.1.map(|x| x.0 * 1e3))
            .collect();
        let bf: Vec<f64> = res.iter().map(|r| r.0.2.0 * 1e3).collect();
        let b: Vec<f64> = res.iter().map(|r| r.1 * 1e3).collect();
        per_object_base.push(b.clone());
        // [32] over the targets the hierarchy search also had, for its ratio.
        let bw: Vec<f64> = b.iter().take(w.len()).copied().collect();
        all_ours.extend(a.iter().copied());
        all_wide.extend(w.iter().copied());
        all_best.extend(bf.iter().copied());
        all_base.extend(b.iter().copied());
        all_base_wide.extend(bw.iter().copied());
        let cell = |v: &[f64]| {
            let (m, s) = mean_std(v);
            format!(
                "{} ± {} ({})",
                f(m, 2),
                f(s, 2),
                f(median(v).unwrap_or(0.0), 2)
            )
        };
        rows17.push(vec![
            o.label.clone(),
            cell(&a),
            cell(&w),
            cell(&bf),
            cell(&b),
            cell(&bw),
        ]);
    }
    pb.finish_and_clear();
    rep.h2("E-fig17 — gaiting residual ‖L − L*‖ over random targets within 20 mm (mm)");
    rep.table(
        &[
            "object",
            "Alg. 8 in Λ_Φ (paper) mean ± std (median)",
            "Alg. 8 through G_Φ (ours)",
            "Alg. 8 best-first through G_Φ's tree (ours, exact)",
            "[32]",
            "[32] on the targets searched through G_Φ",
        ],
        &rows17,
    );
    rep.p(&format!(
        "{} targets per object, uniform in the 20 mm ball around the grasp's rest lengths (the first {} of them also \
         searched through G_Φ, which explores most of it). *In Λ_Φ*: the paper's search, \
         whose Prune rule rejects the parent tuple (it changes every fingertip), so the moving fingertip walks the \
         same-level edges around its unit (siblings and cousins, E Eq. 3); *through G_Φ*: ours, the moving fingertip's \
         component also goes up and down the hierarchy and can reach the whole object within the residual bound; \
         *best-first*: ours, the exact best unit within the residual bound over the whole object, found by a \
         branch-and-bound down the hierarchy's tree (a subtree's units lie within its radius of its position, \
         which bounds ‖L − L*‖ over them), asking the residual of the units whose bound beats the best found. [32] \
         sends the fingertip to the point at the target length along its current direction and lands on the surface's \
         closest point. Paper E-fig17: Alg. 8's residual lower, most of all on non-planar objects.",
        cfg.fig17_targets,
        cfg.fig17_targets.min(cfg.fig17_hierarchy_targets)
    ));
    let (mo, _) = mean_std(&all_ours);
    let (mw, _) = mean_std(&all_wide);
    let (mb, _) = mean_std(&all_base);
    let (mbw, _) = mean_std(&all_base_wide);
    rep.set("e_fig17/ours_mm", mo);
    rep.set("e_fig17/hierarchy_mm", mw);
    let (mf, _) = mean_std(&all_best);
    rep.set("e_fig17/best_first_mm", mf);
    rep.set("e_fig17/best_first_over_baseline", mf / mb.max(1e-9));
    rep.set("e_fig17/baseline_mm", mb);
    rep.set("e_fig17/ours_over_baseline", mo / mb.max(1e-9));
    rep.set("e_fig17/hierarchy_over_baseline", mw / mbw.max(1e-9));
    let summary = |s: usize| {
        let (m, _) = mean_std(&search_ms[s]);
        format!(
            "{} ms on average (median {} ms), a median {} % of G_Φ explored when a fingertip moved",
            f(m, 3),
            f(median(&search_ms[s]).unwrap_or(0.0), 3),
            median(&search_explored[s]).map_or("–".into(), |m| f(m, 2)),
        )
    };
    rep.p(&format!(
        "E-fig21 outside the loop, over these gaiting searches (F1 and F2 in parallel; a search's time is the \
         longer of the two, each timed on its own thread): in Λ_Φ (paper, {} searches) {}; through G_Φ (ours, {} \
         searches) {}; best-first (ours, exact, {} searches) {} (paper E-fig21: 20–40 ms, < 5 %).",
        search_ms[0].len(),
        summary(0),
        search_ms[1].len(),
        summary(1),
        search_ms[2].len(),
        summary(2),
    ));
    rep.set(
        "e_fig21/best_first_search_ms_mean",
        mean_std(&search_ms[2]).0,
    );
    rep.set(
        "e_fig21/best_first_search_ms_median",
        median(&search_ms[2]).unwrap_or(0.0),
    );
    rep.set("e_fig21/search_ms_mean", mean_std(&search_ms[0]).0);
    rep.set(
        "e_fig21/search_ms_median",
        median(&search_ms[0]).unwrap_or(0.0),
    );
    rep.set(
        "e_fig21/hierarchy_search_ms_mean",
        mean_std(&search_ms[1]).0,
    );
    if let Some(m) = median(&search_explored[0]) {
        rep.set("e_fig21/explored_pct_median", m);
    }
    if let Some(m) = median(&search_explored[1]) {
        rep.set("e_fig21/hierarchy_explored_pct_median", m);
    }
    fig17_sweep(cfg, &objs, &th, order, &per_object_base, rep, out)?;

    rep.p(&format!(
        "Paper E section: {} s.",
        f(t_all.elapsed().as_secs_f64(), 1)
    ));
    Ok(())
}

/// The gaits of `trials` and the distance each new gait (not a re-targeting) started from its
/// target, mm.
fn gait_moves<'a>(trials: impl IntoIterator<Item = &'a TrialResult>) -> (usize, Vec<f64>) {
    let (mut n, mut d) = (0, Vec::new());
    for r in trials {
        n += r.gaits.len();
        d.extend(
            r.gaits
                .iter()
                .filter(|g| !g.retarget)
                .map(|g| g.distance * 1e3),
        );
    }
    (n, d)
}

/// The rest lengths of a grasp's three contacts (`hfts::gaiting::rest_lengths`).
fn grasp_rest_lengths(contacts: &[Vector3; 3]) -> [f64; 3] {
    let l = hfts::gaiting::rest_lengths(contacts);
    [l[0], l[1], l[2]]
}

/// E-fig17's target `k` of object `oi`: rest lengths uniform in the 20 mm ball around `l`.
fn fig17_target(seed: u64, oi: usize, k: usize, l: &[f64; 3]) -> [f64; 3] {
    let mut rng = task_rng(seed, 90_000_000 + 1_000_000 * oi as u64 + k as u64);
    loop {
        let d: [f64; 3] = std::array::from_fn(|_| rng.random_range(-0.02..0.02));
        if d.iter().map(|x| x * x).sum::<f64>() <= 0.0004 {
            break [l[0] + d[0], l[1] + d[1], l[2] + d[2]];
        }
    }
}

/// E-fig17 over ε_R: both scopes' residuals and explored shares on the first targets.
fn fig17_sweep(
    cfg: &Config,
    objs: &[Prepared],
    th: &TableHand,
    order: [usize; 3],
    base: &[Vec<f64>],
    rep: &mut Report,
    out: &Path,
) -> Result<()> {
    let n = cfg.fig17_sweep_targets.min(cfg.fig17_targets);
    if cfg.fig17_epsilons.is_empty() || n == 0 || objs.is_empty() {
        return Ok(());
    }
    let scopes = [
        hfts::gaiting::GaitScope::Paper,
        hfts::gaiting::GaitScope::Hierarchy,
        hfts::gaiting::GaitScope::BestFirst,
    ];
    let base_mm: Vec<f64> = base
        .iter()
        .flat_map(|b| b.iter().take(n).copied())
        .collect();
    let (mb, _) = mean_std(&base_mm);
    let pb = bar(
        cfg.fig17_epsilons.len() * scopes.len() * objs.len() * n,
        "E-fig17: ε_R sweep",
    );
    // Per ε_R and scope: (mean residual mm, median explored % when a fingertip moved, mean ms).
    let mut cells: Vec<[(f64, Option<f64>, f64); 3]> = Vec::new();
    for &eps in &cfg.fig17_epsilons {
        let mut cell = [(0.0, None, 0.0); 3];
        for (si, &scope) in scopes.iter().enumerate() {
            let (mut resid, mut explored, mut ms) = (Vec::new(), Vec::new(), Vec::new());
            for (oi, o) in objs.iter().enumerate() {
                let settings = GaitSettings {
                    epsilon_r: eps,
                    scope,
                    ..GaitSettings::default()
                };
                let gaiter = Gaiter::new(&o.input.graph, th, order, settings)?;
                let g = o.grasps[0];
                let l = grasp_rest_lengths(&g.contacts);
                let res: Vec<(f64, Option<f64>, f64)> = (0..n)
                    .into_par_iter()
                    .map(|k| -> Result<(f64, Option<f64>, f64)> {
                        let target = fig17_target(cfg.seed, oi, k, &l);
                        let (planned, secs) = gaiter.plan_timed(&g.contacts, &target)?;
                        pb.inc(1);
                        Ok(match planned {
                            Some(pl) => (pl.rest_residual, Some(pl.explored_fraction), secs),
                            None => (rest_residual(&g.contacts, &target), None, secs),
                        })
                    })
                    .collect::<Result<_>>()?;
                resid.extend(res.iter().map(|r| r.0 * 1e3));
                explored.extend(res.iter().filter_map(|r| r.1.map(|e| e * 100.0)));
                ms.extend(res.iter().map(|r| r.2 * 1e3));
            }
            cell[si] = (mean_std(&resid).0, median(&explored), mean_std(&ms).0);
            let key = ["paper", "hierarchy", "best_first"][si];
            rep.set(
                &format!("e_fig17_eps/{}mm/{key}_mm", f(eps * 1e3, 1)),
                cell[si].0,
            );
        }
        cells.push(cell);
    }
    pb.finish_and_clear();
    rep.h2("E-fig17 over ε_R — how far the residual bound limits each scope");
    let show = |c: &(f64, Option<f64>, f64)| {
        format!(
            "{} mm ({} %, {} ms)",
            f(c.0, 2),
            c.1.map_or("–".into(), |e| f(e, 2)),
            f(c.2, 2)
        )
    };
    let rows: Vec<Vec<String>> = cfg
        .fig17_epsilons
        .iter()
        .zip(&cells)
        .map(|(eps, c)| {
            vec![
                format!("{} mm", f(eps * 1e3, 1)),
                show(&c[0]),
                show(&c[1]),
                show(&c[2]),
                format!("{} mm", f(mb, 2)),
            ]
        })
        .collect();
    rep.table(
        &[
            "ε_R",
            "Alg. 8 in Λ_Φ (paper): mean ‖L − L*‖ (median explored, mean time)",
            "Alg. 8 through G_Φ (ours)",
            "Alg. 8 best-first through G_Φ's tree (ours, exact)",
            "[32]",
        ],
        &rows,
    );
    let series = |si: usize, name: &str, color| plot::Series {
        name: name.into(),
        points: cfg
            .fig17_epsilons
            .iter()
            .zip(&cells)
            .map(|(e, c)| (e * 1e3, c[si].0))
            .collect(),
        err: None,
        color,
    };
    let lo = cfg
        .fig17_epsilons
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
        * 1e3;
    let hi = cfg.fig17_epsilons.iter().copied().fold(0.0, f64::max) * 1e3;
    let ymax = cells
        .iter()
        .flat_map(|c| [c[0].0, c[1].0, c[2].0])
        .fold(mb, f64::max)
        * 1.5; // room for the legend above the lines
    plot::line_chart(
        &out.join("e_fig17_eps.svg"),
        &[(
            "E-fig17: gaiting residual over the residual bound ε_R".into(),
            (lo, hi.max(lo + 1e-9)),
            (0.0, ymax),
        )],
        "ε_R (mm)",
        "mean ‖L − L*‖ (mm)",
        &[
            series(0, "Alg. 8 in Λ_Φ (paper)", plot::PALETTE[0]),
            series(1, "Alg. 8 through G_Φ (ours)", plot::PALETTE[1]),
            series(2, "Alg. 8 best-first (ours, exact)", plot::PALETTE[2]),
            plot::Series {
                name: "[32]".into(),
                points: vec![(lo, mb), (hi, mb)],
                err: None,
                color: plot::PALETTE[3],
            },
        ],
    )?;
    rep.figure("e_fig17_eps.svg", "gaiting residual over ε_R");
    // What the sweep shows, from its numbers: how much each scope's residual moves over the
    // bounds tried.
    let spread = |si: usize| {
        let v: Vec<f64> = cells.iter().map(|c| c[si].0).collect();
        let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, &x| {
            (a.0.min(x), a.1.max(x))
        });
        (lo, hi)
    };
    let (plo, phi) = spread(0);
    let (hlo, hhi) = spread(1);
    let (blo, bhi) = spread(2);
    let paper_flat = phi - plo <= 0.02 * phi.max(1e-9);
    rep.set("e_fig17_eps/paper_spread_mm", phi - plo);
    rep.set("e_fig17_eps/hierarchy_spread_mm", hhi - hlo);
    rep.set("e_fig17_eps/best_first_spread_mm", bhi - blo);
    rep.p(&format!(
        "The first {n} targets of each object above, searched again with each bound (Alg. 8 prunes a node whose \
         reachability residual exceeds R_o + ε_R; paper E gives no value, ours is 5 mm). In Λ_Φ the mean residual \
         spans {}–{} mm over these bounds{}; through G_Φ it spans {}–{} mm, the wider bounds letting the search \
         through more of the hierarchy; best-first {}–{} mm, every unit within the bound being a candidate.",
        f(plo, 2),
        f(phi, 2),
        if paper_flat {
            ": the moving fingertip stays among its unit's siblings and cousins whatever the bound, so the \
             bound is not what keeps the paper's scope above [32]"
        } else {
            ""
        },
        f(hlo, 2),
        f(hhi, 2),
        f(blo, 2),
        f(bhi, 2),
    ));
    Ok(())
}
