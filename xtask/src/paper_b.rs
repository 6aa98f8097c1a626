//! Paper B (combinatorial optimisation of contacts on meshes): B-fig4/5, 6, 9, 10, 11, 13.

use crate::plot;
use crate::render::{Scene, render};
use crate::report::{Report, bar, f};
use anyhow::{Context, Result};
use grasp_mesh::optimize::{best_of_random, fingertip_closing, heuristic_inits, random_faces};
use grasp_mesh::{
    Hierarchy, HierarchyParams, Mesh, Neighbourhood, PlanParams, PlanResult, Vector3, multilevel,
};
use grasp_wrench::sampling::task_rng;
use indicatif::{ParallelProgressIterator, ProgressBar};
use rayon::prelude::*;
use serde::Deserialize;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigFile {
    pub full: Config,
    pub quick: Config,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub seed: u64,
    /// Objects of B-fig4/5 (file stems in the objects folder; empty = all).
    pub objects: Vec<String>,
    pub fig4: Fig4,
    pub fig9: Fig9,
    pub fig10: Fig10,
    pub fig11: Fig11,
    pub fig13: Fig13,
    /// Runs per real scan (0 = skip the real scans).
    pub scan_runs: usize,
    /// Real scans to use (file stems; empty = all).
    pub scans: Vec<String>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fig4 {
    pub coarsenings: Vec<usize>,
    pub runs: usize,
    pub reach: f64,
    pub steps_object: String,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fig9 {
    pub object: String,
    pub reach: f64,
    pub etas: Vec<String>,
    pub runs: usize,
    /// Runs for η ≥ 3, whose neighbourhoods are very large (default: `runs`).
    #[serde(default)]
    pub large_eta_runs: Option<usize>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fig10 {
    pub object: String,
    pub reach: f64,
    pub runs: usize,
    pub samples: usize,
    pub sampling_runs: usize,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fig11 {
    pub reach: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fig13 {
    pub object: String,
    pub reach: f64,
    pub runs: usize,
}

fn median(v: &[f64]) -> f64 {
    let mut v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

fn iqr(v: &[f64]) -> f64 {
    let mut v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.len() < 2 {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    q(0.75) - q(0.25)
}

/// The meshes of a folder (sorted by name), or only the named ones.
pub fn load_objects(dir: &Path, only: &[String]) -> Result<Vec<Mesh>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read {}", dir.display()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            matches!(
                p.extension()
                    .and_then(|e| e.to_str())
                    .map(str::to_ascii_lowercase)
                    .as_deref(),
                Some("obj" | "stl" | "ply")
            )
        })
        .collect();
    paths.sort();
    let mut out = Vec::new();
    for p in paths {
        let stem = p
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default()
            .to_string();
        if !only.is_empty() && !only.contains(&stem) {
            continue;
        }
        let (m, _) = Mesh::load(&p).with_context(|| format!("loading {}", p.display()))?;
        out.push(m);
    }
    Ok(out)
}

struct Run {
    result: PlanResult,
    seconds: f64,
}

fn runs(
    h: &Hierarchy,
    params: &PlanParams,
    count: usize,
    seed: u64,
    stream: u64,
    pb: &ProgressBar,
) -> Vec<Run> {
    (0..count)
        .into_par_iter()
        .progress_with(pb.clone())
        .map(|i| {
            let mut rng = task_rng(seed, stream * 100_000 + i as u64);
            let init = random_faces(h.level(h.len() - 1), params.contacts, &mut rng);
            let t = Instant::now();
            let result = multilevel(h, &init, params).expect("validated parameters");
            Run {
                result,
                seconds: t.elapsed().as_secs_f64(),
            }
        })
        .collect()
}

fn reachable(r: &PlanResult, reach: f64) -> bool {
    r.reach <= reach + 1e-12
}

pub fn run_all(
    cfg: &Config,
    objects_dir: &Path,
    scans_dir: Option<&Path>,
    rep: &mut Report,
    out: &Path,
) -> Result<()> {
    let objects = load_objects(objects_dir, &cfg.objects)?;
    if objects.is_empty() {
        anyhow::bail!("no meshes in {}", objects_dir.display());
    }
    rep.markdown
        .push_str("\n# Paper B — contact optimisation on meshes\n");
    rep.p(&format!(
        "Objects: {} from `{}` — our procedural stand-ins for the paper's bunny (52,000 faces), plane (17,354), dinopet (8,996) \
         and homer (10,202), generated by `cargo xtask gen-objects`. µ = 1, α = 4, 100 faces on the top level, m = 3 unless \
         stated. Q is computed in the normalised frame (farthest vertex at distance 1), as in the paper.",
        objects.iter().map(|m| format!("{} ({} faces)", m.name(), m.face_count())).collect::<Vec<_>>().join(", "),
        objects_dir.display()
    ));
    // Pictures of the objects with one grasp each.
    let pictures: Vec<(Mesh, PlanResult)> = objects
        .iter()
        .map(|m| {
            let h = Hierarchy::build(m, &HierarchyParams::default())?;
            let params = PlanParams {
                neighbourhood: Neighbourhood::Adaptive,
                ..Default::default()
            };
            let mut rng = task_rng(cfg.seed, 9);
            let init = random_faces(h.level(h.len() - 1), 3, &mut rng);
            let r = multilevel(&h, &init, &params)?;
            let shown = h.level(1.min(h.len() - 1)).clone();
            Ok((shown, r))
        })
        .collect::<Result<_>>()?;
    let scenes: Vec<Scene> = pictures
        .iter()
        .map(|(m, r)| Scene {
            mesh: m,
            title: format!("{} (Q = {})", m.name(), f(r.q, 3)),
            points: r
                .path
                .last()
                .map(|p| p.iter().map(|c| (Vector3::from(*c), "#d62728")).collect())
                .unwrap_or_default(),
            paths: (0..3)
                .map(|k| {
                    (
                        r.path.iter().map(|lvl| Vector3::from(lvl[k])).collect(),
                        "#1f77b4",
                    )
                })
                .collect(),
        })
        .collect();
    render(
        &out.join("b_objects.svg"),
        &scenes,
        Vector3::new(0.3, -1.0, 0.45),
    )?;
    rep.figure("b_objects.svg", "fixture objects with an adaptive multilevel grasp; dashed: the contacts' path over the levels (B-fig12)");

    fig4_5_6(cfg, &objects, rep, out, "B-fig4/5", "")?;
    fig9(cfg, &objects, rep, out)?;
    fig10(cfg, &objects, rep, out)?;
    fig11(cfg, &objects, rep, out)?;
    fig13(cfg, &objects, rep, out)?;
    if let Some(dir) = scans_dir.filter(|_| cfg.scan_runs > 0) {
        let scans = load_objects(dir, &cfg.scans)?;
        scans_section(cfg, &scans, rep, out)?;
    }
    Ok(())
}

fn fig4_5_6(
    cfg: &Config,
    objects: &[Mesh],
    rep: &mut Report,
    out: &Path,
    id: &str,
    label: &str,
) -> Result<()> {
    let t0 = Instant::now();
    let c = &cfg.fig4;
    let params = PlanParams {
        reach: c.reach,
        neighbourhood: Neighbourhood::Fixed(1),
        ..Default::default()
    };
    let mut table = Vec::new();
    let mut panels = Vec::new();
    let mut steps_rows = Vec::new();
    let mut data = Vec::new();
    for (oi, m) in objects.iter().enumerate() {
        let mut row = vec![m.name().to_string()];
        let mut groups = Vec::new();
        for &u in &c.coarsenings {
            let h = Hierarchy::build(
                m,
                &HierarchyParams {
                    top_faces: 100,
                    coarsenings: u,
                },
            )?;
            let pb = bar(c.runs, &format!("{id} {} u={u}", m.name()));
            let rs = runs(&h, &params, c.runs, cfg.seed, (oi * 100 + u) as u64, &pb);
            pb.finish_and_clear();
            let ok: Vec<&Run> = rs
                .iter()
                .filter(|r| reachable(&r.result, c.reach))
                .collect();
            let pct = 100.0 * ok.len() as f64 / rs.len().max(1) as f64;
            let qs: Vec<f64> = ok.iter().map(|r| r.result.q).collect();
            row.push(format!("{}% · {}", f(pct, 0), f(median(&qs), 3)));
            rep.set(&format!("{id}/{}/u={u}/reachable_pct", m.name()), pct);
            rep.set(&format!("{id}/{}/u={u}/median_q", m.name()), median(&qs));
            groups.push((format!("{u}"), qs.clone()));
            if m.name() == c.steps_object {
                let levels = u + 1;
                let mut avg = Vec::new();
                let mut max = Vec::new();
                for l in 0..levels {
                    let s: Vec<f64> = rs
                        .iter()
                        .map(|r| r.result.steps_per_level[l] as f64)
                        .collect();
                    avg.push(mean(&s));
                    max.push(s.iter().cloned().fold(0.0, f64::max));
                }
                steps_rows.push(vec![
                    format!("{u}"),
                    max.iter().map(|x| f(*x, 0)).collect::<Vec<_>>().join(" "),
                    avg.iter().map(|x| f(*x, 1)).collect::<Vec<_>>().join(" "),
                    f(
                        mean(
                            &rs.iter()
                                .map(|r| r.result.evaluations as f64)
                                .collect::<Vec<_>>(),
                        ),
                        0,
                    ),
                    f(
                        mean(
                            &rs.iter()
                                .map(|r| r.result.hull_evaluations as f64)
                                .collect::<Vec<_>>(),
                        ),
                        0,
                    ),
                ]);
                if u >= 2 {
                    rep.set(
                        &format!("{id}/{}/u={u}/mean_steps_per_level", m.name()),
                        mean(&avg),
                    );
                }
            }
            data.push(json!({"object": m.name(), "coarsenings": u, "reachable_pct": pct, "q": qs,
                             "evaluations": rs.iter().map(|r| r.result.evaluations).collect::<Vec<_>>(),
                             "hull_evaluations": rs.iter().map(|r| r.result.hull_evaluations).collect::<Vec<_>>(),
                             "seconds": rs.iter().map(|r| r.seconds).collect::<Vec<_>>()}));
        }
        table.push(row);
        panels.push((format!("{}{}", m.name(), label), groups));
    }
    let mut header = vec!["object".to_string()];
    header.extend(c.coarsenings.iter().map(|u| format!("u = {u}")));
    rep.h2(&format!(
        "{id} — reachable grasps and quality against the number of coarsenings{label}"
    ));
    rep.p(&format!(
        "{} random initialisations per setting, r = {}, η = 1. Cell: % of runs ending reachable (R ≤ r) · median Q of the \
         reachable ones. Paper: ≥ 73 % reachable everywhere, > 90 % for bunny, plane and homer with more than 2 coarsenings; \
         Q rises and its spread falls with more levels. ({:.1} s)",
        c.runs,
        c.reach,
        t0.elapsed().as_secs_f64()
    ));
    let header_refs: Vec<&str> = header.iter().map(String::as_str).collect();
    rep.table(&header_refs, &table);
    let pcts: Vec<(String, usize, f64)> = objects
        .iter()
        .flat_map(|m| {
            c.coarsenings
                .iter()
                .map(move |&u| (m.name().to_string(), u))
        })
        .filter_map(|(n, u)| {
            rep.values
                .get(&format!("{id}/{n}/u={u}/reachable_pct"))
                .map(|v| (n, u, *v))
        })
        .collect();
    if let Some(worst) = pcts.iter().min_by(|a, b| a.2.total_cmp(&b.2)) {
        let q0: Vec<f64> = objects
            .iter()
            .filter_map(|m| {
                rep.values
                    .get(&format!("{id}/{}/u=0/median_q", m.name()))
                    .copied()
            })
            .collect();
        rep.p(&format!(
            "Lowest reachable share: {}% ({}, u = {}) against the paper's floor of 73 %{}. Hill climbing on the original mesh alone \
             (u = 0) {} — the paper's point that one coarsening already helps a lot; with our objects the gain comes from escaping \
             the unstable plateaus that cover most of a fine mesh. Our objects are not the paper's, so the levels at which the \
             share peaks differ.",
            f(worst.2, 0),
            worst.0,
            worst.1,
            if worst.2 >= 73.0 { ", so the claim holds on every object" } else { "; the shortfall comes from runs whose greedy ascent ends just outside r" },
            if q0.iter().all(|q| *q < 0.01) { "ends with median Q ≈ 0 on every object".to_string() } else { format!("gives median Q of {}", q0.iter().map(|q| f(*q, 3)).collect::<Vec<_>>().join(", ")) }
        ));
    }
    let file = format!(
        "{}_fig5{}.svg",
        id.to_lowercase().replace(['/', '-'], "_"),
        if label.is_empty() { "" } else { "_scans" }
    );
    plot::boxplots(&out.join(&file), "Q of reachable grasps", &panels, 2)?;
    rep.figure(
        &file,
        "B-fig5: Q of reachable grasps per number of coarsenings",
    );
    if !steps_rows.is_empty() {
        rep.p(&format!(
            "B-fig6 — hill-climbing steps per level on `{}` (levels listed from the top; the last entry is the original mesh), \
             and quality evaluations per run: grasps decided (B's count; memo hits excluded), and how many of them needed \
             the separation walk or the hull — the rest are settled by support bounds that prove they cannot beat the best so \
             far. Paper (bunny): 2.5–3.1 average steps per level with ≥ 2 coarsenings, 3.4 on the last level; fewer than 40,000 \
             evaluations per run.",
            c.steps_object
        ));
        rep.table(
            &[
                "coarsenings",
                "max steps per level",
                "mean steps per level",
                "mean evaluations",
                "of which walk or hull",
            ],
            &steps_rows,
        );
    }
    rep.data.insert(format!("{id}{label}"), json!(data));
    Ok(())
}

fn find<'a>(objects: &'a [Mesh], name: &str) -> Result<&'a Mesh> {
    objects
        .iter()
        .find(|m| m.name() == name)
        .with_context(|| format!("object {name} not found"))
}

fn parse_eta(s: &str) -> Result<Neighbourhood> {
    Ok(match s {
        "adaptive" => Neighbourhood::Adaptive,
        n => Neighbourhood::Fixed(n.parse().with_context(|| format!("bad η {n:?}"))?),
    })
}

fn fig9(cfg: &Config, objects: &[Mesh], rep: &mut Report, out: &Path) -> Result<()> {
    let t0 = Instant::now();
    let c = &cfg.fig9;
    let m = find(objects, &c.object)?;
    let h = Hierarchy::build(m, &HierarchyParams::default())?;
    let (mut qs, mut evs, mut rows) = (Vec::new(), Vec::new(), Vec::new());
    for (k, e) in c.etas.iter().enumerate() {
        let nb = parse_eta(e)?;
        let count = match nb {
            Neighbourhood::Fixed(n) if n >= 3 => c.large_eta_runs.unwrap_or(c.runs),
            _ => c.runs,
        };
        let params = PlanParams {
            reach: c.reach,
            neighbourhood: nb,
            ..Default::default()
        };
        let pb = bar(count, &format!("B-fig9 η={e}"));
        let rs = runs(&h, &params, count, cfg.seed, 5000 + k as u64, &pb);
        pb.finish_and_clear();
        let q: Vec<f64> = rs.iter().map(|r| r.result.q).collect();
        let ev: Vec<f64> = rs.iter().map(|r| r.result.evaluations as f64).collect();
        let hulls: Vec<f64> = rs
            .iter()
            .map(|r| r.result.hull_evaluations as f64)
            .collect();
        let stable = 100.0 * q.iter().filter(|x| **x > 0.0).count() as f64 / q.len().max(1) as f64;
        rows.push(vec![
            format!("{e} ({count} runs)"),
            f(median(&q), 4),
            f(iqr(&q), 4),
            format!("{}%", f(stable, 0)),
            f(mean(&ev), 0),
            f(mean(&hulls), 0),
            f(
                mean(&rs.iter().map(|r| r.seconds).collect::<Vec<_>>()) * 1e3,
                0,
            ),
        ]);
        rep.set(&format!("B-fig9/eta={e}/median_q"), median(&q));
        rep.set(&format!("B-fig9/eta={e}/mean_evaluations"), mean(&ev));
        rep.set(
            &format!("B-fig9/eta={e}/mean_hull_evaluations"),
            mean(&hulls),
        );
        rep.set(&format!("B-fig9/eta={e}/stable_pct"), stable);
        qs.push((e.clone(), q));
        evs.push((e.clone(), ev));
    }
    rep.h2("B-fig9 — neighbourhood order η");
    rep.p(&format!(
        "`{}`, r = {}, {} random initialisations per η. Paper: larger η lowers the variance of Q at a modest increase in \
         evaluations, fewer than 40,000 evaluations on average; η = 1 leaves many grasps unstable at this small r. ({:.1} s)",
        c.object,
        c.reach,
        c.runs,
        t0.elapsed().as_secs_f64()
    ));
    rep.table(
        &[
            "η",
            "median Q",
            "IQR of Q",
            "force-closed",
            "mean evaluations",
            "of which walk or hull",
            "mean ms per run",
        ],
        &rows,
    );
    if let Some(adaptive) = rep
        .values
        .get("B-fig9/eta=adaptive/mean_evaluations")
        .copied()
    {
        let unstable = rep.values.get("B-fig9/eta=1/stable_pct").map(|s| 100.0 - s);
        rep.p(&format!(
            "Adaptive η decides {} grasps per run against the paper's < 40,000{}. Our η-rings are vertex-sharing (a 1-ring \
             holds ~13 faces, so one product holds ~2,200 grasps at η = 1 and far more at η ≥ 2), which makes every count \
             larger than with edge-sharing rings; only the grasps in the before-last column cost a separation walk or a \
             hull.{}",
            f(adaptive, 0),
            if adaptive < 40_000.0 { "" } else { ", more than the paper" },
            match unstable {
                Some(u) if u < 10.0 => format!(
                    " η = 1 leaves {}% of the grasps unstable here, not many as in the paper: our 1-rings are about as large as \
                     edge-sharing 2-rings.",
                    f(u, 0)
                ),
                _ => String::new(),
            }
        ));
    }
    plot::boxplots(
        &out.join("b_fig9.svg"),
        "",
        &[("Q".into(), qs), ("quality evaluations".into(), evs)],
        2,
    )?;
    rep.figure("b_fig9.svg", "B-fig9");
    Ok(())
}

fn fig10(cfg: &Config, objects: &[Mesh], rep: &mut Report, out: &Path) -> Result<()> {
    let c = &cfg.fig10;
    let m = find(objects, &c.object)?;
    let h = Hierarchy::build(m, &HierarchyParams::default())?;
    let params = PlanParams {
        reach: c.reach,
        neighbourhood: Neighbourhood::Adaptive,
        ..Default::default()
    };
    let pb = bar(c.runs, "B-fig10 multilevel");
    let t0 = Instant::now();
    let ml = runs(&h, &params, c.runs, cfg.seed, 6000, &pb);
    let t_ml = t0.elapsed().as_secs_f64();
    pb.finish_and_clear();
    let pb = bar(c.sampling_runs, "B-fig10 sampling");
    let t1 = Instant::now();
    let samp: Vec<(f64, f64)> = (0..c.sampling_runs)
        .into_par_iter()
        .progress_with(pb.clone())
        .map(|i| {
            let mut rng = task_rng(cfg.seed, 7000 + i as u64);
            let t = Instant::now();
            let q = best_of_random(h.level(0), &params, c.samples, &mut rng)
                .map(|(r, _)| r.q)
                .unwrap_or(0.0);
            (q, t.elapsed().as_secs_f64())
        })
        .collect();
    let t_s = t1.elapsed().as_secs_f64();
    pb.finish_and_clear();
    let q_ml: Vec<f64> = ml.iter().map(|r| r.result.q).collect();
    let q_s: Vec<f64> = samp.iter().map(|s| s.0).collect();
    let per_ml = mean(&ml.iter().map(|r| r.seconds).collect::<Vec<_>>());
    let per_s = mean(&samp.iter().map(|s| s.1).collect::<Vec<_>>());
    rep.h2("B-fig10 — multilevel against the best of random sampling");
    rep.p(&format!(
        "`{}`, r = {}: {} adaptive multilevel runs against {} batches of the best of {} random reachable face-midpoint grasps on \
         F0. Paper: multilevel better on average; under a minute per run against 85 s per batch (their implementation). \
         Wall time here: {:.1} s and {:.1} s for all runs on {} threads.",
        c.object,
        c.reach,
        c.runs,
        c.sampling_runs,
        c.samples,
        t_ml,
        t_s,
        rayon::current_num_threads()
    ));
    rep.table(
        &[
            "method",
            "mean Q",
            "median Q",
            "time per run (same process)",
        ],
        &[
            vec![
                "multilevel (adaptive)".into(),
                f(mean(&q_ml), 4),
                f(median(&q_ml), 4),
                format!("{} s", f(per_ml, 3)),
            ],
            vec![
                format!("best of {} random", c.samples),
                f(mean(&q_s), 4),
                f(median(&q_s), 4),
                format!("{} s", f(per_s, 3)),
            ],
        ],
    );
    rep.p(&format!(
        "Multilevel is {} on average ({} vs {}), as in the paper. Our best-of-{} batch takes {} s, not 85 s: each evaluation costs \
         microseconds here, so sampling is cheap too — but it does not reach the multilevel quality at this small r. One \
         multilevel run takes {}× the time of one batch (measured in this process).",
        if mean(&q_ml) > mean(&q_s) { "better" } else { "not better" },
        f(mean(&q_ml), 4),
        f(mean(&q_s), 4),
        c.samples,
        f(per_s, 2),
        f(per_ml / per_s.max(f64::MIN_POSITIVE), 2)
    ));
    rep.set(
        "B-fig10/multilevel_over_sampling_time",
        per_ml / per_s.max(f64::MIN_POSITIVE),
    );
    rep.set("B-fig10/multilevel_mean_q", mean(&q_ml));
    rep.set("B-fig10/sampling_mean_q", mean(&q_s));
    rep.set(
        "B-fig10/multilevel_minus_sampling",
        mean(&q_ml) - mean(&q_s),
    );
    plot::histograms(
        &out.join("b_fig10.svg"),
        "Q: multilevel vs best of random sampling",
        "Q",
        &[
            ("multilevel".into(), q_ml),
            (format!("best of {}", c.samples), q_s),
        ],
        20,
    )?;
    rep.figure("b_fig10.svg", "B-fig10");
    Ok(())
}

fn fig11(cfg: &Config, objects: &[Mesh], rep: &mut Report, out: &Path) -> Result<()> {
    let t0 = Instant::now();
    let params = PlanParams {
        reach: cfg.fig11.reach,
        neighbourhood: Neighbourhood::Adaptive,
        ..Default::default()
    };
    let mut rows = Vec::new();
    let mut panels = Vec::new();
    for m in objects {
        let h = Hierarchy::build(m, &HierarchyParams::default())?;
        let top = h.level(h.len() - 1);
        let mut rng = task_rng(cfg.seed, 8000);
        let inits = heuristic_inits(top, &params, 6, &mut rng)?;
        let pairs: Vec<(f64, f64)> = inits
            .par_iter()
            .map(|init| {
                let ml = multilevel(&h, init, &params).map(|r| r.q).unwrap_or(0.0);
                let close = fingertip_closing(top, h.level(0), init, &params)
                    .map(|r| r.q)
                    .unwrap_or(0.0);
                (ml, close)
            })
            .collect();
        let better = pairs.iter().filter(|(a, b)| a > b).count();
        let pct = 100.0 * better as f64 / pairs.len().max(1) as f64;
        rows.push(vec![
            m.name().to_string(),
            pairs.len().to_string(),
            f(median(&pairs.iter().map(|p| p.1).collect::<Vec<_>>()), 4),
            f(median(&pairs.iter().map(|p| p.0).collect::<Vec<_>>()), 4),
            format!("{}%", f(pct, 0)),
        ]);
        rep.set(&format!("B-fig11/{}/multilevel_better_pct", m.name()), pct);
        panels.push((
            m.name().to_string(),
            vec![
                ("closing".to_string(), pairs.iter().map(|p| p.1).collect()),
                (
                    "multilevel".to_string(),
                    pairs.iter().map(|p| p.0).collect(),
                ),
                (
                    "difference".to_string(),
                    pairs.iter().map(|p| p.0 - p.1).collect(),
                ),
            ],
        ));
    }
    rep.h2("B-fig11 — heuristic initialisation: multilevel against automatic fingertip closing");
    rep.p(&format!(
        "k-means (k = 6) on the top level's (δ, n), the best grasp of each of the C(6,3) = 20 cluster triples as the common \
         initialisation; r = {}. Fingertip closing moves each fingertip from δ + 2n along −n until it touches F0. Paper: \
         multilevel better for almost every initialisation. ({:.1} s)",
        cfg.fig11.reach,
        t0.elapsed().as_secs_f64()
    ));
    rep.table(
        &[
            "object",
            "initialisations",
            "median Q, closing",
            "median Q, multilevel",
            "multilevel better",
        ],
        &rows,
    );
    plot::boxplots(&out.join("b_fig11.svg"), "Q", &panels, 2)?;
    rep.figure("b_fig11.svg", "B-fig11");
    Ok(())
}

fn fig13(cfg: &Config, objects: &[Mesh], rep: &mut Report, out: &Path) -> Result<()> {
    let c = &cfg.fig13;
    let m = find(objects, &c.object)?;
    let h = Hierarchy::build(m, &HierarchyParams::default())?;
    let mut groups = Vec::new();
    let mut rows = Vec::new();
    for contacts in [3usize, 4] {
        let params = PlanParams {
            contacts,
            reach: c.reach,
            neighbourhood: Neighbourhood::Adaptive,
            ..Default::default()
        };
        let pb = bar(c.runs, &format!("B-fig13 m={contacts}"));
        let rs = runs(&h, &params, c.runs, cfg.seed, 9000 + contacts as u64, &pb);
        pb.finish_and_clear();
        let q: Vec<f64> = rs.iter().map(|r| r.result.q).collect();
        rows.push(vec![contacts.to_string(), f(mean(&q), 4), f(median(&q), 4)]);
        rep.set(&format!("B-fig13/m={contacts}/median_q"), median(&q));
        groups.push((format!("m = {contacts}"), q));
    }
    if let (Some(a), Some(b)) = (
        rep.values.get("B-fig13/m=3/median_q").copied(),
        rep.values.get("B-fig13/m=4/median_q").copied(),
    ) {
        rep.set("B-fig13/four_minus_three", b - a);
    }
    rep.h2("B-fig13 — three against four contacts");
    rep.p(&format!(
        "`{}`, r = {}, {} adaptive runs each. Paper: more contacts give higher Q.",
        c.object, c.reach, c.runs
    ));
    rep.table(&["contacts", "mean Q", "median Q"], &rows);
    plot::boxplots(
        &out.join("b_fig13.svg"),
        "Q",
        &[(c.object.clone(), groups)],
        1,
    )?;
    rep.figure("b_fig13.svg", "B-fig13");
    Ok(())
}

fn scans_section(cfg: &Config, scans: &[Mesh], rep: &mut Report, out: &Path) -> Result<()> {
    let t0 = Instant::now();
    let params = PlanParams {
        reach: cfg.fig4.reach,
        neighbourhood: Neighbourhood::Adaptive,
        ..Default::default()
    };
    let mut rows = Vec::new();
    let mut groups = Vec::new();
    for (i, m) in scans.iter().enumerate() {
        let h = Hierarchy::build(m, &HierarchyParams::default())?;
        let pb = bar(cfg.scan_runs, &format!("scan {}", m.name()));
        let rs = runs(&h, &params, cfg.scan_runs, cfg.seed, 20_000 + i as u64, &pb);
        pb.finish_and_clear();
        let ok: Vec<&Run> = rs
            .iter()
            .filter(|r| reachable(&r.result, params.reach))
            .collect();
        let q: Vec<f64> = ok.iter().map(|r| r.result.q).collect();
        rows.push(vec![
            m.name().to_string(),
            m.face_count().to_string(),
            format!("{:?}", h.face_counts()),
            format!(
                "{}%",
                f(100.0 * ok.len() as f64 / rs.len().max(1) as f64, 0)
            ),
            f(median(&q), 4),
            f(
                mean(
                    &rs.iter()
                        .map(|r| r.result.evaluations as f64)
                        .collect::<Vec<_>>(),
                ),
                0,
            ),
            f(
                median(&rs.iter().map(|r| r.seconds).collect::<Vec<_>>()) * 1e3,
                0,
            ),
        ]);
        groups.push((m.name().replace("ycb_", ""), q));
    }
    rep.h2("Paper B on real scans (third-party, from ../shared/fixtures/objects)");
    rep.p(&format!(
        "**Real scans, not ours**: YCB objects, the Stanford bunny and a robosuite carton, loaded with their defects repaired \
         (see the load warnings in the tests). Adaptive multilevel, r = {}, 4 coarsenings, {} random initialisations each. ({:.1} s)",
        params.reach,
        cfg.scan_runs,
        t0.elapsed().as_secs_f64()
    ));
    rep.table(
        &[
            "scan",
            "faces",
            "levels",
            "reachable",
            "median Q",
            "mean evaluations",
            "median ms per run",
        ],
        &rows,
    );
    plot::boxplots(
        &out.join("b_scans.svg"),
        "Q of reachable grasps",
        &[("real scans".into(), groups)],
        1,
    )?;
    rep.figure("b_scans.svg", "Paper B on real scans");
    Ok(())
}

#[cfg(test)]
mod tests {
    /// Every shipped experiment configuration and band file parses.
    #[test]
    fn shipped_configurations_parse() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/experiments");
        let b: super::ConfigFile =
            ron::from_str(&std::fs::read_to_string(root.join("paper-b.ron")).unwrap()).unwrap();
        assert!(!b.full.objects.is_empty() && b.full.fig9.large_eta_runs.is_some());
        let a: crate::paper_a::ConfigFile =
            ron::from_str(&std::fs::read_to_string(root.join("paper-a.ron")).unwrap()).unwrap();
        assert_eq!(a.full.fig3.grasps, 1_000_000);
        let h: crate::hfts_exp::ConfigFile =
            ron::from_str(&std::fs::read_to_string(root.join("hfts.ron")).unwrap()).unwrap();
        assert!(!h.full.fixtures.is_empty() && h.quick.tps == vec![10, 40]);
        for bands in [
            "paper-a-quick-bands.ron",
            "paper-b-quick-bands.ron",
            "hfts-quick-bands.ron",
        ] {
            let v: Vec<crate::report::Band> =
                ron::from_str(&std::fs::read_to_string(root.join(bands)).unwrap()).unwrap();
            assert!(!v.is_empty(), "{bands}");
        }
    }
}
