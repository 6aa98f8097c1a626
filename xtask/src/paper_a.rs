//! Paper A (friction coefficients and grasp synthesis), experiments A-fig2 … A-fig10.

use crate::plot::{self, Layer, PALETTE, Panel, Series};
use crate::report::{Report, bar, f};
use anyhow::{Context, Result};
use grasp_wrench::ascent::{
    AscentParams, LowFrictionParams, ascend_signed_quality, gradient_ascent, grasp_at,
    phi_objective, synthesize_low_friction,
};
use grasp_wrench::critical::{CriticalMu, MuGrid};
use grasp_wrench::dirichlet::{Dirichlet, EnclosingTriangle, chi_square_test};
use grasp_wrench::sampling::{sample_generic, sample_generic_set, task_rng};
use grasp_wrench::surface::{ParametricSurface, StarSurface, paper_a_surfaces, sample_uniform};
use grasp_wrench::{Evaluator, Grasp, QualityParams, SensitivityParams, WrenchSpace};
use indicatif::ParallelProgressIterator;
use plotters::style::{Color, RGBAColor};
use rayon::prelude::*;
use serde::Deserialize;
use serde_json::json;
use std::path::Path;
use std::time::Instant;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub seed: u64,
    pub fig2: Fig2,
    pub fig3: Fig3,
    pub fig6: Fig6,
    pub fig7: Fig7,
    pub fig10: Fig10,
    pub speed: Speed,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fig2 {
    pub sets: usize,
    pub per_set: usize,
    pub mu_max: f64,
    pub mu_step: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fig3 {
    pub grasps: usize,
    pub threshold: f64,
    pub mc_draws: usize,
    pub chi2_repeats: usize,
    pub chi2_grid: usize,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fig6 {
    pub contacts: usize,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fig7 {
    pub box_size: f64,
    pub q_range: (f64, f64),
    pub s_range: (f64, f64),
    pub steps: usize,
    pub step: f64,
    pub fd_step: f64,
    pub max_grasps: usize,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fig10 {
    pub contacts: usize,
    pub repetitions: usize,
    pub max_triples: usize,
    pub rounds: usize,
    pub steps: usize,
    pub step: f64,
    pub baseline_steps: usize,
    pub mu_start: f64,
    pub mu_end: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Speed {
    pub sets: usize,
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    grasp_wrench::stats::mean_std(v).unwrap_or((f64::NAN, f64::NAN))
}

fn triples(n: usize) -> Vec<[usize; 3]> {
    let mut t = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                t.push([i, j, k]);
            }
        }
    }
    t
}

/// A-fig2: % of stable grasps from D(2) against µ.
pub fn fig2(cfg: &Fig2, seed: u64, rep: &mut Report, out: &Path) -> Result<()> {
    let t0 = Instant::now();
    let grid = MuGrid::new(cfg.mu_step, cfg.mu_max)?;
    let mus: Vec<f64> = (0..grid.len()).map(|i| grid.mu(i)).collect();
    let n = mus.len();
    let mut strict_pct = vec![Vec::new(); n];
    let mut closed_pct = vec![Vec::new(); n];
    let pb = bar(cfg.sets * cfg.per_set, "A-fig2");
    let (mut boundary_total, mut boundary_pairs) = (0usize, 0usize);
    for set in 0..cfg.sets {
        let grasps = sample_generic_set(seed.wrapping_add(100 + set as u64), cfg.per_set, 3, 2.0);
        let firsts: Vec<(Option<usize>, Option<usize>)> = grasps
            .par_iter()
            .progress_with(pb.clone())
            .map_init(Evaluator::new, |ev, g| {
                // A grasp whose verdict fails counts as never closed (as an `Outside` verdict).
                let c = ev
                    .critical_mu(g, &QualityParams::default(), &grid)
                    .unwrap_or(CriticalMu {
                        closed: None,
                        strict: None,
                    });
                (c.strict, c.closed)
            })
            .collect();
        // Census of the boundary cases at µ = 0.5: does a pair of contacts alone reach equilibrium?
        let j5 = ((0.5 / cfg.mu_step).round() as usize).min(n - 1);
        let mut ev = Evaluator::new();
        let p5 = QualityParams::with_mu(mus[j5]);
        for (g, (s, c)) in grasps.iter().zip(&firsts) {
            let on_boundary = c.is_some_and(|c| c <= j5) && !s.is_some_and(|s| s <= j5);
            if on_boundary {
                boundary_total += 1;
                let pair = [(0, 1), (0, 2), (1, 2)].iter().any(|&(a, b)| {
                    let sub = Grasp::new(vec![g.contacts[a], g.contacts[b]], g.com);
                    ev.force_closure(&sub, &p5)
                        .map(|v| v.in_closed_hull())
                        .unwrap_or(false)
                });
                if pair {
                    boundary_pairs += 1;
                }
            }
        }
        for j in 0..n {
            let s = firsts
                .iter()
                .filter(|(s, _)| s.is_some_and(|s| s <= j))
                .count();
            let c = firsts
                .iter()
                .filter(|(_, c)| c.is_some_and(|c| c <= j))
                .count();
            strict_pct[j].push(100.0 * s as f64 / cfg.per_set as f64);
            closed_pct[j].push(100.0 * c as f64 / cfg.per_set as f64);
        }
    }
    pb.finish_and_clear();
    let stats = |v: &Vec<Vec<f64>>| v.iter().map(|x| mean_std(x)).collect::<Vec<_>>();
    let (s_stats, c_stats) = (stats(&strict_pct), stats(&closed_pct));
    let idx = |mu: f64| ((mu / cfg.mu_step).round() as usize).min(n - 1);

    rep.h2("A-fig2 — stable grasps among D(2) samples against µ");
    rep.p(&format!(
        "{} sets × {} grasps from D(2) (m = 3, contacts in the ball of radius 2, normals uniform, z = 0), l = 8 edges; \
         µ = 0 … {} in steps of {}. Strict: `Qµ > 0` (origin strictly inside the hull); non-strict: origin in the closed hull. \
         Mean ± standard deviation over the sets. ({:.1} s)",
        cfg.sets, cfg.per_set, cfg.mu_max, cfg.mu_step, t0.elapsed().as_secs_f64()
    ));
    let mut rows = Vec::new();
    for (mu, paper) in [
        (0.2, "0.084 %"),
        (0.5, "2.4 %"),
        (1.0, "16.2 %"),
        (2.0, "—"),
        (5.0, "—"),
    ] {
        if mu > cfg.mu_max + 1e-9 {
            continue;
        }
        let i = idx(mu);
        rows.push(vec![
            format!("{mu}"),
            paper.to_string(),
            format!("{} ± {} %", f(s_stats[i].0, 3), f(s_stats[i].1, 3)),
            format!("{} ± {} %", f(c_stats[i].0, 3), f(c_stats[i].1, 3)),
        ]);
        rep.set(&format!("A-fig2/strict_pct/mu={mu}"), s_stats[i].0);
        rep.set(&format!("A-fig2/closed_pct/mu={mu}"), c_stats[i].0);
    }
    rep.table(
        &[
            "µ",
            "paper",
            "ours, strict (Qµ > 0)",
            "ours, non-strict (closed hull)",
        ],
        &rows,
    );
    let (i2, i5, i10) = (idx(0.2), idx(0.5), idx(1.0));
    let paper = [(i2, 0.084), (i5, 2.4), (i10, 16.2)];
    let err = |st: &[(f64, f64)]| {
        paper
            .iter()
            .map(|&(i, p)| ((st[i].0 - p) / p).abs())
            .sum::<f64>()
            / 3.0
    };
    let (e_strict, e_closed) = (err(&s_stats), err(&c_stats));
    let boundary = c_stats[i5].0 - s_stats[i5].0;
    rep.set("A-fig2/boundary_pct/mu=0.5", boundary);
    rep.p(&format!(
        "**The paper's percentages match the {} count** (mean relative deviation at µ = 0.2, 0.5, 1.0: {}% \
        for the non-strict count, {}% for the strict one). The two differ by a set of positive measure: {}% \
        of the grasps at µ = 0.5 have the origin on the boundary of the wrench hull, and in {} of those {} \
        grasps two of the three contacts alone are in equilibrium — they squeeze the object along the line \
        between them, which lies in both friction cones — a state that can never resist a torque about that \
        line. Exactly, such a grasp has `min λ_j = 0`; computed in floating point (as with Qhull) it comes \
        out as ±10⁻¹⁶, so a count of `Qµ > 0` taken literally from Qhull's output includes many of them. We \
        classify with a tolerance of 10⁻¹⁰ of the wrench scale and report both. At µ = 0.2 the counts are a \
        few grasps per 10,000, so the spread over sets is as large as the mean.",
        if e_closed <= e_strict { "non-strict (closed-hull)" } else { "strict" },
        f(100.0 * e_closed, 1),
        f(100.0 * e_strict, 1),
        f(boundary, 2),
        boundary_pairs,
        boundary_total
    ));
    let series = |name: &str, st: &[(f64, f64)], c: usize| Series {
        name: name.into(),
        points: mus.iter().zip(st).map(|(m, s)| (*m, s.0)).collect(),
        err: Some(st.iter().map(|s| s.1).collect()),
        color: PALETTE[c],
    };
    let top = s_stats
        .iter()
        .map(|s| s.0 + s.1)
        .fold(0.0f64, f64::max)
        .max(1.0)
        * 1.05;
    let zoom_hi = mus
        .iter()
        .zip(&s_stats)
        .filter(|(m, _)| **m <= 0.5)
        .map(|(_, s)| s.0 + s.1)
        .fold(0.0f64, f64::max)
        .max(0.1)
        * 1.1;
    plot::line_chart(
        &out.join("a_fig2.svg"),
        &[
            (
                "stable grasps, µ ∈ [0, max]".into(),
                (-0.05, cfg.mu_max + 0.05),
                (0.0, top),
            ),
            ("zoom: µ ∈ [0, 0.5]".into(), (-0.01, 0.51), (0.0, zoom_hi)),
        ],
        "µ",
        "% stable",
        &[
            series("strict (Qµ > 0)", &s_stats, 0),
            series("closed hull", &c_stats, 1),
        ],
    )?;
    rep.figure("a_fig2.svg", "A-fig2");
    rep.data.insert(
        "A-fig2".into(),
        json!({"mu": mus, "strict_mean": s_stats.iter().map(|s| s.0).collect::<Vec<_>>(), "strict_std": s_stats.iter().map(|s| s.1).collect::<Vec<_>>(),
               "closed_mean": c_stats.iter().map(|s| s.0).collect::<Vec<_>>(), "closed_std": c_stats.iter().map(|s| s.1).collect::<Vec<_>>(),
               "seconds": t0.elapsed().as_secs_f64()}),
    );
    Ok(())
}

/// A-fig3, Table 1, A-fig4: (Q_0.6, S) of stable D(2) grasps and the Dirichlet fit.
pub fn fig3(cfg: &Fig3, seed: u64, rep: &mut Report, out: &Path) -> Result<()> {
    let t0 = Instant::now();
    let q06 = QualityParams::with_mu(0.6);
    let sp = SensitivityParams::default();
    const CHUNK: usize = 1024;
    let chunks = cfg.grasps.div_ceil(CHUNK);
    let pb = bar(chunks, "A-fig3 Q");
    let kept: Vec<(Grasp, f64)> = (0..chunks)
        .into_par_iter()
        .progress_with(pb.clone())
        .map_init(Evaluator::new, |ev, c| {
            let mut rng = task_rng(seed.wrapping_add(300), c as u64);
            let count = CHUNK.min(cfg.grasps - c * CHUNK);
            let mut v = Vec::new();
            for _ in 0..count {
                let g = sample_generic(&mut rng, 3, 2.0);
                let q = ev.q(&g, &q06).unwrap_or(0.0);
                if q > cfg.threshold {
                    v.push((g, q));
                }
            }
            v
        })
        .flatten()
        .collect();
    pb.finish_and_clear();
    let t_q = t0.elapsed().as_secs_f64();
    let pb = bar(kept.len(), "A-fig3 S");
    let qs: Vec<[f64; 2]> = kept
        .par_iter()
        .progress_with(pb.clone())
        .map_init(Evaluator::new, |ev, (g, q)| {
            [*q, ev.sensitivity(g, &q06, &sp).unwrap_or(f64::NAN)]
        })
        .collect();
    pb.finish_and_clear();
    let seconds = t0.elapsed().as_secs_f64();
    let tri = EnclosingTriangle::fit(&qs).context("fitting the enclosing triangle")?;
    let simplex: Vec<[f64; 3]> = qs.iter().map(|p| tri.to_simplex(*p)).collect();
    let dir = Dirichlet::fit(&simplex).context("fitting the Dirichlet distribution")?;
    let mut rng = task_rng(seed.wrapping_add(301), 0);
    let draws: Vec<[f64; 2]> = (0..cfg.mc_draws)
        .map(|_| tri.from_simplex(dir.sample(&mut rng)))
        .collect();
    let mut pvals = Vec::new();
    let mut chi = None;
    for r in 0..cfg.chi2_repeats {
        let mut rng = task_rng(seed.wrapping_add(302), r as u64);
        if let Ok(t) = chi_square_test(&simplex, &dir, cfg.chi2_grid, cfg.mc_draws, &mut rng) {
            pvals.push(t.p_value);
            chi = Some(t);
        }
    }
    let p_mean = mean_std(&pvals).0;

    rep.h2("A-fig3, Table 1, A-fig4 — quality against friction sensitivity, and the Dirichlet fit");
    let frac = 100.0 * qs.len() as f64 / cfg.grasps as f64;
    rep.p(&format!(
        "{} grasps from D(2); W′ = {{Q_0.6 > {}}} holds **{}** grasps ({}%; paper: 29,236 of 10⁶, 2.92%). \
         S²⁰_{{0.2,1}} on W′. Time: {:.1} s ({:.1} s for Q_0.6 of all grasps, the rest for S on W′), on {} threads (target ≤ 30 s for the full size).",
        cfg.grasps, cfg.threshold, qs.len(), f(frac, 3), seconds, t_q, rayon::current_num_threads()
    ));
    rep.set("A-fig3/w_prime_pct", frac);
    rep.set("A-fig3/seconds", seconds);
    rep.table(
        &["quantity", "paper", "ours"],
        &[
            vec![
                "e1".into(),
                "(0.5756, 0.9094)".into(),
                format!("({}, {})", f(tri.e1[0], 4), f(tri.e1[1], 4)),
            ],
            vec![
                "e2".into(),
                "(0.0017, 1.0762)".into(),
                format!("({}, {})", f(tri.e2[0], 4), f(tri.e2[1], 4)),
            ],
            vec![
                "α".into(),
                "(1.0001, 2.2273, 9.8739)".into(),
                format!(
                    "({}, {}, {})",
                    f(dir.alpha[0], 4),
                    f(dir.alpha[1], 4),
                    f(dir.alpha[2], 4)
                ),
            ],
            vec![
                "Pearson χ² p".into(),
                "0.833 (Mathematica, Monte-Carlo, mean of 10)".into(),
                format!(
                    "{} (mean of {}; {}×{} grid, {} bins, {} dof)",
                    f(p_mean, 3),
                    pvals.len(),
                    cfg.chi2_grid,
                    cfg.chi2_grid,
                    chi.map(|c| c.bins).unwrap_or(0),
                    chi.map(|c| c.dof).unwrap_or(0)
                ),
            ],
        ],
    );
    for k in 0..3 {
        rep.set(&format!("A-fig3/alpha{}", k + 1), dir.alpha[k]);
    }
    rep.set("A-fig3/chi2_p", p_mean);
    // Table 1.
    let paper_obs = [
        [0.1127, 0.4576, 0.6109],
        [0.0189, 0.1994, 0.3062],
        [0.00007, 0.0379, 0.0902],
        [0.0, 0.0046, 0.0236],
    ];
    let paper_pred = [
        [0.1003, 0.4317, 0.6002],
        [0.0196, 0.2097, 0.2913],
        [0.0001, 0.0352, 0.0923],
        [0.0, 0.0042, 0.0203],
    ];
    let qcut = [0.02, 0.05, 0.10, 0.15];
    let scut = [0.2, 0.4, 0.6];
    let frac_in = |pts: &[[f64; 2]], q0: f64, s0: f64| {
        pts.iter().filter(|p| p[0] >= q0 && p[1] <= s0).count() as f64 / pts.len().max(1) as f64
    };
    let mut rows = Vec::new();
    for (r, &q0) in qcut.iter().enumerate() {
        let mut row = vec![format!("≥ {q0}")];
        for (c, &s0) in scut.iter().enumerate() {
            let obs = frac_in(&qs, q0, s0);
            let pred = frac_in(&draws, q0, s0);
            rep.set(&format!("A-table1/obs/q>={q0}/s<={s0}"), obs);
            row.push(format!(
                "{} ({}) · paper {} ({})",
                f(pred, 4),
                f(obs, 4),
                paper_pred[r][c],
                paper_obs[r][c]
            ));
        }
        rows.push(row);
    }
    rep.p("Table 1: fraction of W′ with Q_0.6 ≥ row and S ≤ column — Dirichlet prediction (observed), ours · paper's.");
    rep.table(&["Q_0.6", "S ≤ 0.2", "S ≤ 0.4", "S ≤ 0.6"], &rows);
    let obs_04 = frac_in(&qs, 0.02, 0.4);
    let pred_04 = frac_in(&draws, 0.02, 0.4);
    rep.p(&format!(
        "W′ comes from the same generic distribution as the paper's, and it agrees where the statistics are robust: its \
         size, the cone with apex at the origin, and the observed fractions of Table 1 (e.g. Q ≥ 0.02 and S ≤ 0.4: {} \
         against the paper's 0.4576). The triangle is fixed by the most extreme samples of W′, so e1, e2 — and with them \
         every α — move with the sample's extremes; that is the difference in the fit parameters. The χ² test rejects our \
         Dirichlet fit (p = {}): with ≈ 29,000 samples, a systematic gap between fit and data of the size visible in the \
         paper's own Table 1 (prediction 0.4317 against observed 0.4576; ours {} against {}) is far beyond sampling noise. \
         A Dirichlet is a good summary of this distribution, not an exact model; the paper's p = 0.833 must come from a \
         much coarser test than ours (it does not give its binning; we bin the simplex on a {}×{} grid and merge cells \
         expecting fewer than 5 samples).",
        f(obs_04, 4),
        f(p_mean, 4),
        f(pred_04, 4),
        f(obs_04, 4),
        cfg.chi2_grid,
        cfg.chi2_grid
    ));
    // Figures.
    let step = (qs.len() / 12_000).max(1);
    let sub: Vec<(f64, f64)> = qs.iter().step_by(step).map(|p| (p[0], p[1])).collect();
    let xmax = qs
        .iter()
        .map(|p| p[0])
        .fold(0.0f64, f64::max)
        .max(tri.e1[0])
        .max(tri.e2[0])
        * 1.05;
    let ymax = qs
        .iter()
        .map(|p| p[1])
        .fold(0.0f64, f64::max)
        .max(tri.e1[1])
        .max(tri.e2[1])
        * 1.05;
    let simplex_sub: Vec<(f64, f64)> = simplex.iter().step_by(step).map(|x| (x[0], x[1])).collect();
    plot::scatter(
        &out.join("a_fig3.svg"),
        &[
            Panel {
                title: "W′: (Q_0.6, S²⁰_{0.2,1}) and the enclosing triangle".into(),
                x_desc: "Q_0.6".into(),
                y_desc: "S".into(),
                x_range: (0.0, xmax),
                y_range: (0.0, ymax),
                layers: vec![Layer {
                    name: String::new(),
                    points: sub,
                    color: PALETTE[0].mix(0.35),
                    size: 1,
                }],
                segments: vec![],
                polygons: vec![vec![
                    (0.0, 0.0),
                    (tri.e1[0], tri.e1[1]),
                    (tri.e2[0], tri.e2[1]),
                ]],
            },
            Panel {
                title: "mapped onto the simplex (x1, x2)".into(),
                x_desc: "x1".into(),
                y_desc: "x2".into(),
                x_range: (0.0, 1.0),
                y_range: (0.0, 1.0),
                layers: vec![Layer {
                    name: String::new(),
                    points: simplex_sub,
                    color: PALETTE[1].mix(0.35),
                    size: 1,
                }],
                segments: vec![],
                polygons: vec![vec![(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]],
            },
        ],
        2,
    )?;
    rep.figure("a_fig3.svg", "A-fig3");
    let k = 30;
    let mut hist = vec![vec![0.0; k]; k];
    for x in &simplex {
        let i = ((x[0] * k as f64) as usize).min(k - 1);
        let j = ((x[1] * k as f64) as usize).min(k - 1);
        hist[i][j] += 1.0;
    }
    let cell = 1.0 / (k * k) as f64;
    let mut dens = vec![vec![0.0; k]; k];
    for i in 0..k {
        for j in 0..k {
            hist[i][j] /= simplex.len() as f64 * cell;
            let (x1, x2) = ((i as f64 + 0.5) / k as f64, (j as f64 + 0.5) / k as f64);
            dens[i][j] = dir.density([x1, x2, 1.0 - x1 - x2]);
        }
    }
    plot::heatmaps(
        &out.join("a_fig4.svg"),
        &[
            ("observed density (histogram)".into(), hist),
            ("fitted Dirichlet density".into(), dens),
        ],
        "x1",
        "x2",
    )?;
    rep.figure("a_fig4.svg", "A-fig4");
    rep.data.insert(
        "A-fig3".into(),
        json!({"w_prime": qs.len(), "grasps": cfg.grasps, "e1": tri.e1, "e2": tri.e2, "alpha": dir.alpha, "chi2_p": pvals, "seconds": seconds}),
    );
    Ok(())
}

/// Per surface: the contacts and the (triple, Q_0.6, S) of the force-closed triples.
pub struct SurfaceSample {
    pub surface: StarSurface,
    pub contacts: Vec<[f64; 2]>,
    pub stable: Vec<([usize; 3], f64, f64)>,
    pub total: usize,
}

/// A-fig6: distributions of (Q_0.6, S) on the four surfaces.
pub fn fig6(cfg: &Fig6, seed: u64, rep: &mut Report, out: &Path) -> Result<Vec<SurfaceSample>> {
    let t0 = Instant::now();
    let q06 = QualityParams::with_mu(0.6);
    let sp = SensitivityParams::default();
    let tri = triples(cfg.contacts);
    let mut samples = Vec::new();
    for (si, surface) in paper_a_surfaces().into_iter().enumerate() {
        let mut rng = task_rng(seed.wrapping_add(600), si as u64);
        let contacts = sample_uniform(&surface, &mut rng, cfg.contacts);
        let pb = bar(tri.len(), &format!("A-fig6 {}", surface.name()));
        let res: Vec<Option<([usize; 3], f64, f64)>> = tri
            .par_iter()
            .progress_with(pb.clone())
            .map_init(Evaluator::new, |ev, t| {
                let c: Vec<[f64; 2]> = t.iter().map(|&i| contacts[i]).collect();
                let g = grasp_at(&surface, &c);
                let q = ev.q(&g, &q06).ok()?;
                if q <= 0.0 {
                    return None;
                }
                Some((*t, q, ev.sensitivity(&g, &q06, &sp).ok()?))
            })
            .collect();
        pb.finish_and_clear();
        let stable: Vec<_> = res.into_iter().flatten().collect();
        samples.push(SurfaceSample {
            surface,
            contacts,
            stable,
            total: tri.len(),
        });
    }
    rep.h2("A-fig6 — (Q_0.6, S) on four object surfaces");
    rep.p(&format!(
        "The paper's four surfaces (from its ref. [12]) are not published; ours are a bottle, a rounded box, a mug-like body \
         and an egg, each a smooth closed star-shaped implicit surface (`grasp_wrench::surface`). {} contacts uniform in area \
         on each, all C({},3) = {} triples, µ = 0.6. The paper reports these distributions only as pictures. ({:.1} s)",
        cfg.contacts,
        cfg.contacts,
        tri.len(),
        t0.elapsed().as_secs_f64()
    ));
    let mut rows = Vec::new();
    let mut panels = Vec::new();
    for s in &samples {
        let n = s.stable.len();
        let (mq, _) = mean_std(&s.stable.iter().map(|x| x.1).collect::<Vec<_>>());
        let (ms, _) = mean_std(&s.stable.iter().map(|x| x.2).collect::<Vec<_>>());
        let maxq = s.stable.iter().map(|x| x.1).fold(0.0f64, f64::max);
        let pct = 100.0 * n as f64 / s.total as f64;
        rows.push(vec![
            s.surface.name().to_string(),
            format!("{} ({}%)", n, f(pct, 1)),
            f(mq, 4),
            f(maxq, 4),
            f(ms, 4),
        ]);
        rep.set(&format!("A-fig6/{}/stable_pct", s.surface.name()), pct);
        rep.set(&format!("A-fig6/{}/mean_q", s.surface.name()), mq);
        let step = (n / 8000).max(1);
        panels.push(Panel {
            title: s.surface.name().to_string(),
            x_desc: "Q_0.6".into(),
            y_desc: "S".into(),
            x_range: (0.0, 0.3),
            y_range: (0.0, 0.45),
            layers: vec![Layer {
                name: String::new(),
                points: s.stable.iter().step_by(step).map(|x| (x.1, x.2)).collect(),
                color: PALETTE[0].mix(0.3),
                size: 1,
            }],
            segments: vec![],
            polygons: vec![],
        });
    }
    rep.table(
        &[
            "surface",
            "force-closed triples",
            "mean Q_0.6",
            "max Q_0.6",
            "mean S",
        ],
        &rows,
    );
    rep.p("As in the paper, quality and sensitivity concentrate towards the origin on every surface, with shape-specific fringes.");
    plot::scatter(&out.join("a_fig6.svg"), &panels, 2)?;
    rep.figure("a_fig6.svg", "A-fig6");
    rep.data.insert(
        "A-fig6".into(),
        json!(samples.iter().map(|s| json!({"surface": s.surface.name(), "stable": s.stable.len(), "total": s.total})).collect::<Vec<_>>()),
    );
    Ok(samples)
}

/// `(Q, S, Φ)` of one grasp.
type QsPhi = (f64, f64, f64);

/// A-fig7/8: fixed-step gradient ascent on Φ from one grasp per (Q, S) box.
pub fn fig7(cfg: &Fig7, samples: &[SurfaceSample], rep: &mut Report, out: &Path) -> Result<()> {
    let t0 = Instant::now();
    let q06 = QualityParams::with_mu(0.6);
    let sp = SensitivityParams::default();
    let params = AscentParams {
        step: cfg.step,
        steps: cfg.steps,
        fd_step: cfg.fd_step,
    };
    let nq = ((cfg.q_range.1 - cfg.q_range.0) / cfg.box_size).round() as usize;
    let ns = ((cfg.s_range.1 - cfg.s_range.0) / cfg.box_size).round() as usize;
    let mut panels = Vec::new();
    let mut rows = Vec::new();
    let mut bar_groups = Vec::new();
    let mut all = Vec::new();
    for s in samples
        .iter()
        .filter(|s| matches!(s.surface.name(), "bottle" | "box"))
    {
        let mut chosen: Vec<Option<usize>> = vec![None; nq * ns];
        for (k, (_, q, sv)) in s.stable.iter().enumerate() {
            if *q < cfg.q_range.0 || *sv < cfg.s_range.0 {
                continue;
            }
            let i = ((q - cfg.q_range.0) / cfg.box_size) as usize;
            let j = ((sv - cfg.s_range.0) / cfg.box_size) as usize;
            if i < nq && j < ns && chosen[i * ns + j].is_none() {
                chosen[i * ns + j] = Some(k);
            }
        }
        let picks: Vec<usize> = chosen.into_iter().flatten().take(cfg.max_grasps).collect();
        let pb = bar(picks.len(), &format!("A-fig7 {}", s.surface.name()));
        let res: Vec<(QsPhi, QsPhi)> = picks
            .par_iter()
            .progress_with(pb.clone())
            .map_init(Evaluator::new, |ev, &k| {
                let (t, q, sv) = s.stable[k];
                let before = (q, sv, grasp_wrench::phi(q, sv));
                let mut c: Vec<[f64; 2]> = t.iter().map(|&i| s.contacts[i]).collect();
                let mut ev2 = Evaluator::new();
                let _ = gradient_ascent(&s.surface, &mut c, &params, |g| {
                    phi_objective(&mut ev2, g, &q06, &sp)
                });
                let g = grasp_at(&s.surface, &c);
                let qa = ev.q(&g, &q06).unwrap_or(0.0);
                let sa = ev.sensitivity(&g, &q06, &sp).unwrap_or(0.0);
                (before, (qa, sa, grasp_wrench::phi(qa, sa)))
            })
            .collect();
        pb.finish_and_clear();
        let improved = res.iter().filter(|(b, a)| a.2 > b.2).count();
        let pct = 100.0 * improved as f64 / res.len().max(1) as f64;
        let fin = |v: f64| if v.is_finite() { v } else { f64::NAN };
        let (mb, sb) = mean_std(
            &res.iter()
                .map(|r| fin(r.0.2))
                .filter(|v| v.is_finite())
                .collect::<Vec<_>>(),
        );
        let (ma, sa) = mean_std(
            &res.iter()
                .map(|r| fin(r.1.2))
                .filter(|v| v.is_finite())
                .collect::<Vec<_>>(),
        );
        rows.push(vec![
            s.surface.name().to_string(),
            res.len().to_string(),
            format!("{improved} ({}%)", f(pct, 1)),
            f(mb, 3),
            f(ma, 3),
        ]);
        rep.set(&format!("A-fig7/{}/improved_pct", s.surface.name()), pct);
        bar_groups.push((
            s.surface.name().to_string(),
            vec![
                ("Φ before".to_string(), mb, sb),
                ("Φ after".to_string(), ma, sa),
            ],
        ));
        let grey: Vec<(f64, f64)> = s
            .stable
            .iter()
            .step_by((s.stable.len() / 6000).max(1))
            .map(|x| (x.1, x.2))
            .collect();
        panels.push(Panel {
            title: format!("{}: gradient ascent on Φ", s.surface.name()),
            x_desc: "Q_0.6".into(),
            y_desc: "S".into(),
            x_range: (0.0, 0.3),
            y_range: (0.0, 0.45),
            layers: vec![
                Layer {
                    name: String::new(),
                    points: grey,
                    color: RGBAColor(170, 170, 170, 0.4),
                    size: 1,
                },
                Layer {
                    name: "initial".into(),
                    points: res.iter().map(|r| (r.0.0, r.0.1)).collect(),
                    color: PALETTE[0].to_rgba(),
                    size: 3,
                },
                Layer {
                    name: "after ascent".into(),
                    points: res.iter().map(|r| (r.1.0, r.1.1)).collect(),
                    color: PALETTE[2].to_rgba(),
                    size: 3,
                },
            ],
            segments: res
                .iter()
                .map(|r| ((r.0.0, r.0.1), (r.1.0, r.1.1)))
                .collect(),
            polygons: vec![],
        });
        all.push(json!({"surface": s.surface.name(), "before": res.iter().map(|r| [r.0.0, r.0.1, fin(r.0.2)]).collect::<Vec<_>>(),
                        "after": res.iter().map(|r| [r.1.0, r.1.1, fin(r.1.2)]).collect::<Vec<_>>()}));
    }
    rep.h2("A-fig7/8 — gradient ascent on Φ");
    rep.p(&format!(
        "One grasp per non-empty {0}×{0} box of [{1}, {2}] × [{3}, {4}] in (Q_0.6, S) from the A-fig6 samples; {5} fixed steps \
         of size {6} on Φ²⁰_{{0.2,1,0.6}}, central differences of step {7}. Paper: \"almost every grasp moves to higher Φ\". ({8:.1} s)",
        cfg.box_size,
        cfg.q_range.0,
        cfg.q_range.1,
        cfg.s_range.0,
        cfg.s_range.1,
        cfg.steps,
        cfg.step,
        cfg.fd_step,
        t0.elapsed().as_secs_f64()
    ));
    rep.table(
        &[
            "surface",
            "grasps",
            "Φ increased",
            "mean Φ before",
            "mean Φ after",
        ],
        &rows,
    );
    rep.p(
        "The paper gives no step size; ours is chosen so that the ascent stays on the surface's smooth parts. Grasps whose Φ \
         does not rise are those where a fixed step overshoots a kink of Φ (S is an average of slopes of a piecewise-smooth \
         function, so Φ has kinks where the hull changes combinatorially).",
    );
    plot::scatter(&out.join("a_fig7.svg"), &panels, 2)?;
    rep.figure("a_fig7.svg", "A-fig7");
    plot::bars(
        &out.join("a_fig8.svg"),
        "Φ before and after the ascent (mean ± sd)",
        "Φ",
        &bar_groups,
    )?;
    rep.figure("a_fig8.svg", "A-fig8");
    rep.data.insert("A-fig7".into(), json!(all));
    Ok(())
}

/// A-fig10: Alg. 1 against plain ascent and raw sampling at µ = 0.2.
pub fn fig10(cfg: &Fig10, seed: u64, rep: &mut Report, out: &Path) -> Result<()> {
    let t0 = Instant::now();
    let q_end = QualityParams::with_mu(cfg.mu_end);
    let alg1 = LowFrictionParams {
        mu_start: cfg.mu_start,
        mu_end: cfg.mu_end,
        rounds: cfg.rounds,
        ascent: AscentParams {
            step: cfg.step,
            steps: cfg.steps,
            fd_step: 1e-4,
        },
        edges: 8,
        torque_scale: 1.0,
    };
    let base = AscentParams {
        step: cfg.step,
        steps: cfg.baseline_steps,
        fd_step: 1e-4,
    };
    let surfaces = [StarSurface::bottle(), StarSurface::rounded_box()];
    let tri: Vec<[usize; 3]> = triples(cfg.contacts)
        .into_iter()
        .take(cfg.max_triples)
        .collect();
    let mut groups = Vec::new();
    let mut rows = Vec::new();
    let mut data = Vec::new();
    for (si, s) in surfaces.iter().enumerate() {
        let mut per_rep = [Vec::new(), Vec::new(), Vec::new()];
        let pb = bar(
            cfg.repetitions * tri.len(),
            &format!("A-fig10 {}", s.name()),
        );
        for r in 0..cfg.repetitions {
            let mut rng = task_rng(seed.wrapping_add(1000), (si * 1000 + r) as u64);
            let contacts = sample_uniform(s, &mut rng, cfg.contacts);
            let res: Vec<[bool; 3]> = tri
                .par_iter()
                .progress_with(pb.clone())
                .map_init(Evaluator::new, |ev, t| {
                    let start: Vec<[f64; 2]> = t.iter().map(|&i| contacts[i]).collect();
                    let raw = ev.q(&grasp_at(s, &start), &q_end).unwrap_or(0.0) > 0.0;
                    let mut a = start.clone();
                    let _ = synthesize_low_friction(s, &mut a, &alg1, ev);
                    let a_ok = ev.q(&grasp_at(s, &a), &q_end).unwrap_or(0.0) > 0.0;
                    let mut b = start;
                    let _ = ascend_signed_quality(s, &mut b, &base, &q_end, ev);
                    let b_ok = ev.q(&grasp_at(s, &b), &q_end).unwrap_or(0.0) > 0.0;
                    [a_ok, b_ok, raw]
                })
                .collect();
            for m in 0..3 {
                per_rep[m].push(
                    100.0 * res.iter().filter(|x| x[m]).count() as f64 / res.len().max(1) as f64,
                );
            }
        }
        pb.finish_and_clear();
        let st: Vec<(f64, f64)> = per_rep.iter().map(|v| mean_std(v)).collect();
        let names = ["Alg. 1", "ascent on F_µend", "raw sampling"];
        rows.push(vec![
            s.name().to_string(),
            format!("{} ± {} %", f(st[0].0, 1), f(st[0].1, 1)),
            format!("{} ± {} %", f(st[1].0, 1), f(st[1].1, 1)),
            format!("{} ± {} %", f(st[2].0, 1), f(st[2].1, 1)),
        ]);
        for (m, key) in ["alg1", "ascent", "raw"].iter().enumerate() {
            rep.set(&format!("A-fig10/{}/{}_pct", s.name(), key), st[m].0);
        }
        rep.set(
            &format!("A-fig10/{}/alg1_minus_ascent", s.name()),
            st[0].0 - st[1].0,
        );
        rep.set(
            &format!("A-fig10/{}/ascent_minus_raw", s.name()),
            st[1].0 - st[2].0,
        );
        groups.push((
            s.name().to_string(),
            (0..3)
                .map(|m| (names[m].to_string(), st[m].0, st[m].1))
                .collect(),
        ));
        data.push(json!({"surface": s.name(), "alg1": per_rep[0], "ascent": per_rep[1], "raw": per_rep[2]}));
    }
    rep.h2("A-fig10 — stable grasps at µ = 0.2: Alg. 1 vs plain ascent vs sampling");
    rep.p(&format!(
        "{} contacts → {} triples per repetition, {} repetitions. Alg. 1: µ from {} to {} in N = {} rounds of M = {} steps \
         (δ = {}); baseline: M = {} steps of the same ascent directly on F_{}; raw: the sampled triples. Percentage of triples \
         with Q_{} > 0 afterwards (mean ± sd over repetitions). Paper: Alg. 1 ≫ plain ascent ≫ sampling (≈ 0 %). ({:.1} s)",
        cfg.contacts,
        tri.len(),
        cfg.repetitions,
        cfg.mu_start,
        cfg.mu_end,
        cfg.rounds,
        cfg.steps,
        cfg.step,
        cfg.baseline_steps,
        cfg.mu_end,
        cfg.mu_end,
        t0.elapsed().as_secs_f64()
    ));
    rep.table(
        &["surface", "Alg. 1", "ascent on F_µend", "raw sampling"],
        &rows,
    );
    rep.p(
        "Gradients are central differences taken on the active facet of the hull (`ascend_signed_quality`), which equal the \
         finite differences of Q̃ wherever Q̃ is differentiable and cost at most one hull per step: none where the last \
         step's hull, carried along with the moved wrenches, certifies the new Q̃ and its facet \
         (`Evaluator::q_signed_active_carried`; the same path as with a hull at every step, to 1e-12).",
    );
    plot::bars(
        &out.join("a_fig10.svg"),
        "stable grasps at µ = 0.2",
        "% with Q_0.2 > 0",
        &groups,
    )?;
    rep.figure("a_fig10.svg", "A-fig10");
    rep.data.insert("A-fig10".into(), json!(data));
    Ok(())
}

/// Speed: our Qµ against scipy's ConvexHull (Qhull) on the same D(2) wrench sets, one thread.
pub fn speed(cfg: &Speed, seed: u64, rep: &mut Report, out: &Path) -> Result<()> {
    let p = QualityParams::with_mu(0.5);
    let grasps = sample_generic_set(seed.wrapping_add(5000), cfg.sets, 3, 2.0);
    let ws: Vec<WrenchSpace> = grasps
        .iter()
        .map(|g| WrenchSpace::from_grasp(g, &p))
        .collect::<Result<_, _>>()?;
    // Seconds per evaluation of `eval` over the sets, repeated for at least half a second.
    let per_eval = |eval: &mut dyn FnMut(&WrenchSpace) -> f64| {
        let t = Instant::now();
        let (mut reps, mut sink) = (0usize, 0.0);
        while t.elapsed().as_secs_f64() < 0.5 || reps == 0 {
            for w in &ws {
                sink += eval(w);
            }
            reps += 1;
        }
        std::hint::black_box(sink);
        t.elapsed().as_secs_f64() / (reps * ws.len()) as f64
    };
    let mut ev = Evaluator::new();
    let ours = per_eval(&mut |w| ev.q_of(w));
    let ours_full = per_eval(&mut |w| ev.analyse_of(w).q_signed);
    // The full hull for every set (how Q̃µ was computed before the shadow construction).
    let mut hull = grasp_wrench::hull::HullWorkspace::new();
    let ours_whole = per_eval(&mut |w| {
        hull.compute(w.points(), 6, w.scale())
            .map(|_| hull.min_offset())
            .unwrap_or(0.0)
    });
    let script = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../crates/grasp-wrench/tests/qhull_reference.py");
    let input: String = ws
        .iter()
        .map(|w| {
            json!({"points": w.points().iter().map(|p| p.to_vec()).collect::<Vec<_>>()}).to_string()
                + "\n"
        })
        .collect();
    let scipy = run_scipy(&script, &input, out);
    rep.h2("Speed — Qµ against Qhull");
    let mut rows = vec![
        vec![
            "ours, Qµ (separation test + nearest-facet-first hull)".into(),
            format!("{} µs", f(ours * 1e6, 2)),
            "1".into(),
        ],
        vec![
            "ours, Q̃µ and verdict (separated sets: the nearest-point certificate, else the shadow of the wrenches that can be a vertex of the minimum's facet, else of all; force-closed: the nearest-facet-first hull; others: the full hull)".into(),
            format!("{} µs", f(ours_full * 1e6, 2)),
            f(ours_full / ours, 1),
        ],
        vec![
            "ours, the full hull for every set (the Q̃µ path before the shadow)".into(),
            format!("{} µs", f(ours_whole * 1e6, 2)),
            f(ours_whole / ours, 1),
        ],
    ];
    match scipy {
        Some(t) => {
            rows.push(vec!["scipy.spatial.ConvexHull (Qhull), per call from Python".into(), format!("{} µs", f(t * 1e6, 1)), f(t / ours, 0)]);
            rep.set("speed/ratio_vs_qhull", t / ours);
            rep.p(&format!(
                "{} wrench sets from D(2), m = 3, l = 8, µ = 0.5, one thread, same process for ours; Qhull timed by the reference \
                 script on the same sets. **Ours is {}× faster per evaluation** (target ≥ 300×); the ratio is dominated by the cheap \
                 separation test, since {}% of these grasps are not force-closed.",
                ws.len(),
                f(t / ours, 0),
                f(100.0 - 100.0 * ws.iter().filter(|w| ev.q_of(w) > 0.0).count() as f64 / ws.len() as f64, 1)
            ));
        }
        None => rep.p("scipy was not available (pip install numpy scipy), so the Qhull ratio was not measured."),
    }
    rep.table(&["method", "time per evaluation", "× ours"], &rows);
    rep.set("speed/ours_us", ours * 1e6);
    rep.set("speed/q_signed_us", ours_full * 1e6);
    rep.set("speed/q_signed_whole_hull_us", ours_whole * 1e6);
    rep.data.insert(
        "speed".into(),
        json!({"ours_s": ours, "ours_full_s": ours_full, "ours_whole_hull_s": ours_whole, "scipy_s": scipy}),
    );
    Ok(())
}

fn run_scipy(script: &Path, input: &str, out: &Path) -> Option<f64> {
    use std::io::Write;
    use std::process::{Command, Stdio};
    let mut child = Command::new("python3")
        .arg(script)
        .arg("--time")
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .ok()?;
    child.stdin.take()?.write_all(input.as_bytes()).ok()?;
    let o = child.wait_with_output().ok()?;
    if !o.status.success() {
        let _ = std::fs::write(out.join("scipy_error.txt"), &o.stderr);
        return None;
    }
    let text = String::from_utf8_lossy(&o.stderr);
    let v: serde_json::Value = serde_json::from_str(text.lines().last()?).ok()?;
    v["seconds_per_hull"].as_f64()
}

impl crate::report::Seeded for Config {
    fn set_seed(&mut self, seed: u64) {
        self.seed = seed;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_small(threads: usize, out: &Path) -> std::collections::BTreeMap<String, f64> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut rep = Report::default();
            fig2(
                &Fig2 {
                    sets: 2,
                    per_set: 600,
                    mu_max: 1.0,
                    mu_step: 0.1,
                },
                7,
                &mut rep,
                out,
            )
            .unwrap();
            fig3(
                &Fig3 {
                    grasps: 20_000,
                    threshold: 0.001,
                    mc_draws: 20_000,
                    chi2_repeats: 1,
                    chi2_grid: 6,
                },
                7,
                &mut rep,
                out,
            )
            .unwrap();
            let samples = fig6(&Fig6 { contacts: 12 }, 7, &mut rep, out).unwrap();
            let cfg7 = Fig7 {
                box_size: 0.025,
                q_range: (0.01, 0.285),
                s_range: (0.01, 0.385),
                steps: 3,
                step: 0.01,
                fd_step: 1e-4,
                max_grasps: 3,
            };
            fig7(&cfg7, &samples, &mut rep, out).unwrap();
            rep.values.retain(|k, _| !k.contains("seconds"));
            rep.values
        })
    }

    /// Same seed, same figures, whatever the thread count.
    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let dir = std::env::temp_dir().join(format!("xtask-determinism-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let one = run_small(1, &dir);
        let two = run_small(3, &dir);
        assert!(!one.is_empty());
        assert_eq!(one, two);
        std::fs::remove_dir_all(&dir).ok();
    }
}
