//! Papers C and E with real hands (our URDFs): reachability tables of the Barrett BH8-282 and
//! the Allegro, C-fig6 (Barrett, Alg. 4, two fingertip sizes: stable after realisation, rounds,
//! time per round), C-fig9 (positioning-error tolerance), E-fig13 (Allegro, Alg. 7, Tp ∈ {10,
//! 40}: levels, nodes, time, success rate, θ), E-fig21 (Alg. 8 with the Allegro table: time and
//! explored nodes), and pictures of realised grasps.

use crate::hfts_exp::{Object, cloud_of, find, median};
use crate::raster::{Panel, Tri, render_grid};
use crate::report::{Report, bar, f};
use anyhow::{Context, Result};
use grasp_mesh::Vector3;
use grasp_wrench::sampling::task_rng;
use hand_kin::Hand;
use hand_kin::collision::ObjectMesh;
use hand_kin::object::ObjectModel;
use hand_kin::reach::{Closing, CodeKind, MESH_SAMPLES, TableHand, TableParams};
use hand_kin::realise::AcceptParams;
use hand_kin::scene::HandMeshes;
use hfts::gaiting::{GaitParams, GaitScope, gait, rest_lengths};
use hfts::hand::{Failure, HandModel, Target};
use hfts::planner::{PlanOutcome, Planner, PlannerParams};
use hfts::scanner::Scene;
use hfts::{
    Builder, Criterion, FingertipHierarchy, FingertipSpace, HierarchyParams, PointCloud, UnitParams,
};
use indicatif::ParallelProgressIterator;
use rand::Rng;
use rayon::prelude::*;
use serde::Deserialize;
use std::path::Path;
use std::time::Instant;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandCfg {
    /// URDF and description, relative to the repository root.
    pub urdf: String,
    pub hand: String,
    /// Configurations sampled for the reachability table.
    pub samples: usize,
    /// Keep a sample only above this adaptability (E: 0.02 in their units; see the report).
    pub min_adaptability: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub seed: u64,
    /// Points sampled per cm² of surface.
    pub density: f64,
    pub barrett: HandCfg,
    pub allegro: HandCfg,
    /// C-fig6's objects (labels of the HFTS section's objects) and fingertip sizes r1 < r2.
    pub c_objects: Vec<String>,
    pub c_radii: (f64, f64),
    pub c_lambda: f64,
    pub c_runs: usize,
    /// C-fig9: perturbed copies per accepted grasp.
    pub c_perturbations: usize,
    /// E-fig13's objects, fingertip radius, κ, Tp values and runs.
    pub e_objects: Vec<String>,
    pub e_radius: f64,
    pub e_kappa: f64,
    /// Paper E's candidate spacing over the fingertip radius (see the HFTS section's config).
    pub e_subsample: f64,
    pub tps: Vec<usize>,
    pub e_runs: usize,
    /// C-fig11/12: objects scanned by the virtual depth camera, the noise along the view ray,
    /// views merged for C-fig11, image size, and runs per object.
    pub scan_objects: Vec<String>,
    pub scan_sigma: f64,
    pub scan_views: usize,
    pub scan_width: usize,
    pub scan_height: usize,
    pub scan_runs: usize,
    /// Stored configurations a realisation tries (`TableHand::with_alternatives`; 1 is C's
    /// single realisation).
    pub realisation_starts: usize,
    /// Restarts allowed per grasp (both papers restart on failure).
    pub max_rounds: usize,
    /// "Reachability residual too large" (C §5.1, E's restart rule): the bound per paper. C
    /// gives none; the BH8-282's 4 DOFs leave residuals of its good grasps far above E's.
    pub c_max_residual: f64,
    pub e_max_residual: f64,
    /// Friction coefficients. C states none (B, its companion on meshes, uses 1); E's planner
    /// default here is 0.5.
    pub c_mu: f64,
    pub e_mu: f64,
}

/// C-fig6 (Barrett, 100 runs): object, #units r1/r2, stable % r1/r2, rounds r1/r2, s per round
/// r1/r2 (Python/OpenRAVE).
#[allow(clippy::type_complexity)]
const C_FIG6: &[(&str, (u32, u32), (f64, f64), (f64, f64), (f64, f64))] = &[
    (
        "bunny",
        (3276, 293),
        (98.0, 100.0),
        (1.73, 1.64),
        (13.08, 6.03),
    ),
    ("plane", (579, 96), (75.0, 89.0), (3.16, 3.98), (8.35, 5.97)),
    (
        "waschmittel",
        (4236, 644),
        (95.0, 95.0),
        (1.51, 1.22),
        (17.25, 9.13),
    ),
    (
        "cup",
        (3068, 730),
        (98.0, 97.0),
        (1.42, 1.51),
        (13.00, 8.19),
    ),
    ("spoon", (91, 49), (88.0, 91.0), (1.83, 1.91), (8.22, 3.31)),
    (
        "milk box",
        (3936, 842),
        (100.0, 100.0),
        (2.69, 3.73),
        (13.68, 9.98),
    ),
];

/// What the reports' timings of runs on one object count (C-fig6, E-fig13, the matrix).
pub const SHARED_MEMOS: &str = "The table hand remembers its lookups and realisations (`ReachTable`'s \
    lookup memo, `TableHand`'s realisation memo: the same answers, computed once), and the runs on one \
    object share them, so a run's time counts lookups and realisations an earlier run on that object \
    already made as free.";

/// The hand with its table; acceptance tests force closure at `mu` (the planner's µ).
fn load_hand(
    root: &Path,
    h: &HandCfg,
    (seed, starts, mu): (u64, usize, f64),
    label: &str,
) -> Result<(TableHand, f64)> {
    let hand = Hand::load(&root.join(&h.urdf), &root.join(&h.hand))
        .with_context(|| format!("loading {}", h.urdf))?;
    let params = TableParams {
        samples: h.samples,
        min_adaptability: h.min_adaptability,
        seed,
        ..Default::default()
    };
    let pb = bar(h.samples, &format!("{label} reachability table"));
    let t = Instant::now();
    let th = TableHand::build_parallel(hand, &params, || pb.inc(1))?;
    pb.finish_and_clear();
    let th = th
        .with_alternatives(starts)
        .with_accept_params(AcceptParams {
            mu,
            ..Default::default()
        })?;
    Ok((th, t.elapsed().as_secs_f64()))
}

/// A shaded grasp panel and its label, for [`figure`].
type Picture = (Panel, String);

/// One planned grasp, judged after realisation.
struct Judged {
    outcome: PlanOutcome<Vec<f32>>,
    /// Accepted by the planner and executable on the true object: the hand's acceptance test
    /// ([`hand_kin::realise::Realiser::judge`]) on the true mesh.
    stable: bool,
    /// Why not, on the true object when the planner accepted it, else why the planner did not.
    failure: Option<Failure>,
    /// Qµ at the realised contacts on the true surface, when measured.
    q_realised: Option<f64>,
    /// Stable, and no link but the grasp fingertips' touches the true mesh at all outside the
    /// contact patches (zero tolerance: [`TableHand::mesh_collides`]).
    mesh_clear: bool,
}

/// Judges a planned grasp on the true object. When the planner realised against the true mesh
/// its verdict is already that; otherwise (scans) accepted grasps are judged again on the mesh
/// ([`TableHand::judge_on`]).
fn judge(s: &Setup<'_>, outcome: PlanOutcome<Vec<f32>>) -> Judged {
    let r = &outcome.realisation;
    let (failure, q) = if outcome.accepted && !std::ptr::eq(s.object, s.truth) {
        let targets: Vec<Target> = outcome
            .contacts
            .iter()
            .zip(&outcome.normals)
            .map(|(p, n)| Target {
                position: *p,
                normal: *n,
            })
            .collect();
        let v = s.hand.judge_on(&targets, r, s.truth);
        (v.failure, v.measured.map(|m| m.q))
    } else {
        (r.failure.clone(), r.contact_quality)
    };
    let stable = outcome.accepted && failure.is_none();
    let mesh_clear = stable && !s.hand.mesh_collides(r, s.mesh, &outcome.contacts);
    Judged {
        outcome,
        stable,
        failure,
        q_realised: q,
        mesh_clear,
    }
}

pub fn run_all(
    cfg: &Config,
    root: &Path,
    objects: &[Object],
    rep: &mut Report,
    out: &Path,
) -> Result<()> {
    rep.markdown.push_str(
        "\n# Papers C and E with real hands\n\n\
         The HFTS planner with our Barrett BH8-282 (paper C) and Allegro (paper E) URDFs \
         (`fixtures/hands/`, written from the manufacturers' kinematic data): reachability tables, \
         and a whole-hand realisation (one bounded Levenberg–Marquardt problem over the wrist pose \
         and all joints: pads onto their contacts and the surface, pad normals, link surfaces kept \
         out of the object; solved first with the pads hovering 15 mm out along the contact normals, \
         then in two steps down onto the contacts). A grasp counts as **stable after realisation** only if the planner \
         accepted it (planned contacts force-closed, residual within the paper's bound) *and* the \
         hand's acceptance test passes on the true mesh: every pad within 2 mm of its contact and of \
         the surface, the realised contacts force-closed at the planner's µ with the true normals, no \
         link but the grasp fingertips' deeper than 1 mm in the object, the fingertip links no deeper \
         than 3 mm, no self-collision. The realisation tries the table's configuration and then \
         next-nearest stored ones (`realisation_starts` in all, 8 here; the 7 with the lowest start cost \
         among the 31 next-nearest) until one passes.\n",
    );
    let t0 = Instant::now();
    let (barrett, tb) = load_hand(
        root,
        &cfg.barrett,
        (cfg.seed, cfg.realisation_starts, cfg.c_mu),
        "Barrett",
    )?;
    let (allegro, ta) = load_hand(
        root,
        &cfg.allegro,
        (cfg.seed + 1, cfg.realisation_starts, cfg.e_mu),
        "Allegro",
    )?;
    rep.h2("Reachability tables");
    let rows = vec![
        vec![
            barrett.hand().desc().name.clone(),
            barrett.hand().dof_count().to_string(),
            cfg.barrett.samples.to_string(),
            barrett.len().to_string(),
            f(tb, 2),
        ],
        vec![
            allegro.hand().desc().name.clone(),
            allegro.hand().dof_count().to_string(),
            cfg.allegro.samples.to_string(),
            allegro.len().to_string(),
            f(ta, 2),
        ],
    ];
    rep.table(
        &[
            "hand",
            "DOFs",
            "sampled",
            "kept (self-collision-free)",
            "build s",
        ],
        &rows,
    );
    rep.set(
        "hands/tables/allegro_kept_fraction",
        allegro.len() as f64 / cfg.allegro.samples as f64,
    );
    rep.set(
        "hands/tables/barrett_kept_fraction",
        barrett.len() as f64 / cfg.barrett.samples as f64,
    );
    rep.p(&format!(
        "Uniform samples within the joint limits, kept when self-collision-free (E §6.1; the adaptability \
         threshold is 0 here: the Barrett's coupled fingers have one DOF each, so their pads cannot move in \
         their tangent planes and E Eq. 12 gives them no adaptability). Built on all cores; the lookup is an \
         exact best-bin-first k-d tree search. ({:.1} s)",
        t0.elapsed().as_secs_f64()
    ));
    c_fig6(
        cfg,
        &barrett,
        &root.join(&cfg.barrett.urdf),
        objects,
        rep,
        out,
    )?;
    c_scans(cfg, &barrett, objects, rep, out)?;
    e_fig13(cfg, &allegro, objects, rep, out)?;
    Ok(())
}

/// What a batch of planner runs works on.
struct Setup<'a> {
    space: &'a FingertipSpace,
    graph: &'a FingertipHierarchy,
    hand: &'a TableHand,
    mesh: &'a ObjectMesh,
    /// What the planner realises against (the mesh when known, the scan otherwise).
    object: &'a ObjectModel,
    /// The true object, for judging.
    truth: &'a ObjectModel,
}

/// `runs` planner calls in parallel, each with its own seeded stream (`task + k`), judged.
fn plan_runs(
    s: &Setup<'_>,
    params: PlannerParams,
    runs: usize,
    seeds: (u64, u64),
    msg: &str,
) -> Result<Vec<Judged>> {
    plan_runs_with(s, s.hand, params, runs, seeds, msg)
}

/// [`plan_runs`] with another hand model over the same table hand (e.g. C's closing
/// execution, [`Closing`]).
fn plan_runs_with<H>(
    s: &Setup<'_>,
    model: &H,
    params: PlannerParams,
    runs: usize,
    (seed, task): (u64, u64),
    msg: &str,
) -> Result<Vec<Judged>>
where
    H: HandModel<Config = Vec<f32>, Object = ObjectModel> + Sync,
{
    let pb = bar(runs, msg);
    let v: Vec<Result<Judged>> = (0..runs)
        .into_par_iter()
        .progress_with(pb.clone())
        .map(|k| {
            let mut rng = task_rng(seed, task + k as u64);
            let mut pl = Planner::new(s.space, s.graph, model, s.object, params)?;
            let o = pl.plan(&mut rng)?;
            Ok(judge(s, o))
        })
        .collect();
    pb.finish_and_clear();
    v.into_iter().collect()
}

/// How much of the object the hand can hold stably: among `n` random triples of fingertip
/// units, the share that is force-closed and the smallest residual among those.
fn overlap(
    s: &Setup<'_>,
    params: PlannerParams,
    n: usize,
    seed: u64,
    task: u64,
) -> Result<(f64, f64)> {
    let mut planner = Planner::new(s.space, s.graph, s.hand, s.object, params)?;
    let mut rng = task_rng(seed, task);
    let leaves = s.graph.level(0);
    let (mut stable, mut best) = (0usize, f64::INFINITY);
    for _ in 0..n {
        let t: Vec<Target> = (0..3)
            .map(|_| {
                s.graph
                    .node(leaves[rng.random_range(0..leaves.len())])
                    .target()
            })
            .collect();
        if planner.quality(&t) > 0.0 {
            stable += 1;
            best = best.min(s.hand.reachability(&t)?.residual);
        }
    }
    Ok((pct(stable, n), best))
}

/// The columns of [`failures`].
const FAILED: &str = "failed: unstable / R / off target / off surface / not force-closed / link in object / fingertip link in object / self-collision";

/// Why the failed runs' last grasps failed: planned contacts not force-closed, residual over
/// the bound, then the first failed check of the hand's acceptance test ([`Failure`]).
fn failures(res: &[Judged], max_residual: f64) -> String {
    let mut c = [0usize; 8];
    for j in res.iter().filter(|j| !j.stable) {
        let o = &j.outcome;
        let k = if o.q <= 0.0 {
            0
        } else if o.residual > max_residual {
            1
        } else {
            match &j.failure {
                // No failure of the hand's test left: the planner's own position tolerance.
                Some(Failure::OffTarget { .. }) | None => 2,
                Some(Failure::OffSurface { .. }) => 3,
                Some(Failure::NotForceClosed { .. }) => 4,
                Some(Failure::Penetration { .. }) => 5,
                Some(Failure::FingertipPenetration { .. }) => 6,
                Some(Failure::SelfCollision { .. }) => 7,
            }
        };
        c[k] += 1;
    }
    c.map(|n| n.to_string()).join(" / ")
}

/// Whether the planner can run on `g` with 3 fingertips (enough nodes under the root).
fn plannable(g: &FingertipHierarchy) -> bool {
    g.levels() >= 2 && g.level(g.levels() - 2).len() >= 3
}

/// Paper C's planner settings for the Barrett (Alg. 4, α = 0.4, C's µ and residual bound).
fn c_params(cfg: &Config, radius: f64) -> PlannerParams {
    PlannerParams {
        max_rounds: cfg.max_rounds,
        max_residual: cfg.c_max_residual,
        mu: cfg.c_mu,
        max_position_error: Some(2.0 * radius),
        ..PlannerParams::paper_c()
    }
}

/// Paper C's fingertip space (variance criterion at fingertip size `r`) and hierarchy (C §5.1:
/// l = 4 levels by complete linkage, 20 cells under the root, η = 1); the reason when either
/// cannot be built or the planner cannot run on it.
fn c_space(
    cfg: &Config,
    cloud: &PointCloud,
    r: f64,
) -> std::result::Result<(FingertipSpace, FingertipHierarchy), String> {
    let space = FingertipSpace::extract(
        cloud,
        &UnitParams {
            radius: r,
            criterion: Criterion::Variance {
                lambda: cfg.c_lambda,
            },
            ..Default::default()
        },
    )
    .map_err(|e| format!("no fingertip space: {e}"))?;
    let graph = FingertipHierarchy::build(
        &space,
        &HierarchyParams {
            builder: Builder::Agglomerative { levels: 4 },
            eta: 1.0,
            seed: cfg.seed,
            ..Default::default()
        },
    )
    .map_err(|e| format!("{} units, no hierarchy: {e}", space.len()))?;
    if !plannable(&graph) {
        return Err(format!("{} units: too few for 3 fingertips", space.len()));
    }
    Ok((space, graph))
}

fn pct(n: usize, of: usize) -> f64 {
    100.0 * n as f64 / of.max(1) as f64
}

fn c_fig6(
    cfg: &Config,
    hand: &TableHand,
    urdf: &Path,
    objects: &[Object],
    rep: &mut Report,
    out: &Path,
) -> Result<()> {
    let t0 = Instant::now();
    let mut rows = Vec::new();
    let mut tol_rows = Vec::new();
    let mut picture: Option<Picture> = None;
    let mut closed_picture: Option<Picture> = None;
    let radius = hand.hand().desc().radius;
    let params = c_params(cfg, radius);
    // The independent check of the grasps the closing execution calls stable.
    let checker = crate::check::Checker::new(hand, urdf)?;
    let (mut checked, mut passed) = (0usize, 0usize);
    let mut check_failures: Vec<String> = Vec::new();
    for (oi, name) in cfg.c_objects.iter().enumerate() {
        let Some(o) = find(objects, name) else {
            continue;
        };
        let cloud = cloud_of(o, cfg.density, cfg.seed, 700 + oi as u64)?;
        let truth = ObjectModel::from_mesh(&o.mesh, MESH_SAMPLES, 0)?;
        let mesh = truth.mesh().context("the object mesh cannot be oriented")?;
        let paper = C_FIG6.iter().find(|p| p.0 == o.analogue);
        for (ri, r) in [cfg.c_radii.0, cfg.c_radii.1].into_iter().enumerate() {
            let (space, graph) = match c_space(cfg, &cloud, r) {
                Ok(x) => x,
                Err(why) => {
                    rows.push(vec![
                        o.label.clone(),
                        format!("r{} = {} mm", ri + 1, r * 1e3),
                        why,
                    ]);
                    continue;
                }
            };
            let setup = Setup {
                space: &space,
                graph: &graph,
                hand,
                mesh,
                object: &truth,
                truth: &truth,
            };
            let res = plan_runs(
                &setup,
                params,
                cfg.c_runs,
                (cfg.seed, 20_000 + 1000 * oi as u64 + 500 * ri as u64),
                &format!("C-fig6 Barrett on {} (r{})", o.label, ri + 1),
            )?;
            let n = res.len();
            let stable = res.iter().filter(|j| j.stable).count();
            // The same runs with C's own execution: the hand closed onto the object, judged at
            // the contacts it makes (C §4.4; positioning errors within two unit sizes, C §5.3).
            let closed = plan_runs_with(
                &setup,
                &Closing(hand),
                params,
                cfg.c_runs,
                (cfg.seed, 20_000 + 1000 * oi as u64 + 500 * ri as u64),
                &format!("C-fig6 Barrett on {} (r{}), closing", o.label, ri + 1),
            )?;
            let closed_stable = closed.iter().filter(|j| j.stable).count();
            if closed_picture.is_none()
                && let Some(j) = closed.iter().find(|j| j.stable)
            {
                closed_picture = Some(grasp_picture(hand, &o.mesh, j, &o.label)?);
            }
            let truth_mesh = crate::check::Truth::new(&o.mesh)?;
            for j in closed.iter().filter(|j| j.stable) {
                checked += 1;
                match checker.check_with(
                    hand,
                    &truth_mesh,
                    &j.outcome,
                    &truth,
                    cfg.c_mu,
                    crate::check::Touch::Anywhere,
                ) {
                    Ok(()) => passed += 1,
                    Err(why) => check_failures.push(format!("{} (r{}): {why}", o.label, ri + 1)),
                }
            }
            let closed_rounds =
                closed.iter().map(|j| j.outcome.rounds as f64).sum::<f64>() / n.max(1) as f64;
            let mut closed_err: Vec<f64> = closed
                .iter()
                .filter(|j| j.stable)
                .flat_map(|j| j.outcome.realisation.position_errors.clone())
                .map(|e| e * 1e3)
                .collect();
            let accepted = res.iter().filter(|j| j.outcome.accepted).count();
            let clear = res.iter().filter(|j| j.mesh_clear).count();
            let (fc, rmin) = overlap(
                &setup,
                params,
                20_000,
                cfg.seed,
                25_000 + 10 * oi as u64 + ri as u64,
            )?;
            let rounds = res.iter().map(|j| j.outcome.rounds as f64).sum::<f64>() / n.max(1) as f64;
            let mut per_round: Vec<f64> = res
                .iter()
                .map(|j| j.outcome.seconds / j.outcome.rounds as f64 * 1e3)
                .collect();
            let mut err: Vec<f64> = res
                .iter()
                .filter(|j| j.outcome.accepted)
                .flat_map(|j| j.outcome.realisation.position_errors.clone())
                .map(|e| e * 1e3)
                .collect();
            let key = format!("hands/c_fig6/{}/r{}", o.label, ri + 1);
            rep.set(&format!("{key}/stable_pct"), pct(stable, n));
            rep.set(&format!("{key}/closing_stable_pct"), pct(closed_stable, n));
            rep.set(&format!("{key}/closing_mean_rounds"), closed_rounds);
            rep.set(&format!("{key}/mean_rounds"), rounds);
            rep.set(
                &format!("{key}/median_ms_per_round"),
                median(&mut per_round),
            );
            let (pu, ps, pr, pt) = match paper {
                Some(p) => {
                    let pick = |t: (f64, f64)| if ri == 0 { t.0 } else { t.1 };
                    (
                        if ri == 0 { p.1.0 } else { p.1.1 }.to_string(),
                        format!("{}%", pick(p.2)),
                        f(pick(p.3), 1),
                        f(pick(p.4), 1),
                    )
                }
                None => ("–".into(), "–".into(), "–".into(), "–".into()),
            };
            rows.push(vec![
                format!("{}{}", o.label, if o.real { " (real)" } else { "" }),
                format!("r{} = {} mm", ri + 1, r * 1e3),
                format!("{} / {pu}", space.len()),
                format!("{}% / {ps}", f(pct(stable, n), 0)),
                format!(
                    "{}% ({} rounds, {} mm)",
                    f(pct(closed_stable, n), 0),
                    f(closed_rounds, 2),
                    f(median(&mut closed_err), 1)
                ),
                format!("{}%", f(pct(clear, n), 0)),
                format!("{}%", f(pct(accepted, n), 0)),
                format!("{} / {pr}", f(rounds, 2)),
                format!("{} ms / {pt} s", f(median(&mut per_round), 1)),
                f(median(&mut err), 1),
                failures(&res, params.max_residual),
                format!("{}% / {}", f(fc, 1), f(rmin, 3)),
            ]);
            // C-fig9: move every contact of each stable grasp to a random surface point within
            // 1 and 2 fingertip sizes and test stability there.
            if ri == 0 {
                let mut rng = task_rng(cfg.seed, 30_000 + oi as u64);
                let mut pl = Planner::new(&space, &graph, hand, &truth, params)?;
                let pts = cloud.points();
                let normals = cloud.normals().context("cloud without normals")?;
                let mut counts = [(0usize, 0usize); 2];
                for j in res.iter().filter(|j| j.stable) {
                    for (si, scale) in [1.0, 2.0].into_iter().enumerate() {
                        let tol = scale * radius;
                        let near: Vec<Vec<usize>> = j
                            .outcome
                            .contacts
                            .iter()
                            .map(|c| {
                                (0..pts.len())
                                    .filter(|&i| (pts[i] - c).norm() <= tol)
                                    .collect()
                            })
                            .collect();
                        for _ in 0..cfg.c_perturbations {
                            let t: Vec<Target> = near
                                .iter()
                                .map(|v| {
                                    let i = v[rng.random_range(0..v.len())];
                                    Target {
                                        position: pts[i],
                                        normal: normals[i],
                                    }
                                })
                                .collect();
                            counts[si].1 += 1;
                            if pl.quality(&t) > 0.0 {
                                counts[si].0 += 1;
                            }
                        }
                    }
                }
                rep.set(
                    &format!("hands/c_fig9/{}/within1_stable_pct", o.label),
                    pct(counts[0].0, counts[0].1),
                );
                tol_rows.push(vec![
                    o.label.clone(),
                    stable.to_string(),
                    format!("{}%", f(pct(counts[0].0, counts[0].1), 1)),
                    format!("{}%", f(pct(counts[1].0, counts[1].1), 1)),
                ]);
                if picture.is_none()
                    && let Some(j) = res.iter().find(|j| j.stable)
                {
                    picture = Some(grasp_picture(hand, &o.mesh, j, &o.label)?);
                }
            }
        }
    }
    if rows.is_empty() {
        return Ok(());
    }
    rep.h2("C-fig6 — the Barrett BH8-282 with Alg. 4 (ours / paper)");
    rep.p(&format!(
        "Alg. 4 (best child, no penalties, α = 0.4, µ = {}, maxIter 100 per level, up to {} rounds) on \
         complete-linkage hierarchies of variance-criterion units (λ = {}) for the two fingertip sizes, {} runs \
         each on one core per run; the Barrett table holds {} configurations. Time per round includes the \
         realisation. {} ({:.1} s)",
        cfg.c_mu,
        cfg.max_rounds,
        cfg.c_lambda,
        cfg.c_runs,
        hand.len(),
        SHARED_MEMOS,
        t0.elapsed().as_secs_f64()
    ));
    rep.table(
        &[
            "object",
            "fingertip size",
            "#units ours / paper",
            "stable after realisation ours / paper",
            "stable after closing (C §4.4's execution; mean rounds, median positioning error)",
            "… and clear of the true mesh",
            "accepted by the planner",
            "mean rounds ours / paper",
            "median time per round ours / paper",
            "median fingertip error mm (accepted)",
            FAILED,
            "random unit triples force-closed / their least R",
        ],
        &rows,
    );
    rep.p(
        "Our objects stand in for the paper's (same kinds of shape, household sizes); the scans are real, \
         at their true sizes, so their unit counts are lower than the paper's (its cloud density and object \
         scale are not given). Paper C's times are Python/OpenRAVE seconds per round, ours compiled \
         milliseconds. C states no µ; we use paper B's µ = 1 and no residual bound beyond 0.5 (\"too large\" is \
         not quantified), so the realisation decides. The airplane is where the BH8 fails most, as in paper C \
         but far more: its pads face each other squarely only about 19 cm apart (D-H geometry), only 7–9 % of \
         random unit triples on the airplane are force-closed and the least residual among them is 0.06–0.14 \
         (last column), so θ = Q − 0.4 R prefers reachable but unstable tuples; the spoon and the milk box at \
         r2 have no fingertip units at all, the mug at r2 a single one.",
    );
    rep.set("hands/c_fig6/closing_checked", checked as f64);
    rep.set("hands/c_fig6/closing_check_pass_pct", pct(passed, checked));
    rep.p(&format!(
        "*Stable after realisation* is our strict test: the pads on the planned contacts within 2 mm. The \
         Barrett's fingers have one DOF each and their pads a fixed point on the outer link, so a pad rarely \
         lands on a planned contact without the link tilting into the object: realised without the \
         penetration term the pads reach the contacts but the outer link sinks 11–17 mm or an inner link \
         6–31 mm into the object (`realise_diag`). *Stable after closing* is paper C's own execution \
         (C §4.4, `hand_kin::realise::Realiser::close`): the hand aligned to the contacts, colliding fingers \
         opened, every finger closed until it touches, the grasp judged at the contacts the closed hand makes \
         (force closure at µ = {}, no link deeper than 1 mm, no self-collision), the planner restarting when \
         they lie more than two fingertip sizes from the planned ones (C §5.3 reports positioning errors below \
         that). C then lets a numerical gradient descent move the closed fingers nearer the planned contacts; we \
         judge the closed hand as it is. Independent check of the grasps closing calls stable (k's forward \
         kinematics, the contacts on the hand's collision meshes and on the true mesh, force closure there, \
         link meshes against the true mesh): {} of {} pass{}.",
        cfg.c_mu,
        passed,
        checked,
        if check_failures.is_empty() {
            String::new()
        } else {
            format!(" (first failures: {})", check_failures.iter().take(3).cloned().collect::<Vec<_>>().join("; "))
        }
    ));
    if !tol_rows.is_empty() {
        rep.h2("C-fig9 — positioning-error tolerance");
        rep.p(&format!(
            "Every contact of each stable r1 grasp moved to a random cloud point within one and two fingertip \
             sizes (pad radius {} mm), {} times per grasp; the share of moved grasps still stable (Qµ > 0). \
             Paper C: the neighbours of synthesised grasps stay stable with high probability.",
            radius * 1e3,
            cfg.c_perturbations
        ));
        rep.table(
            &["object", "stable grasps", "within 1 size", "within 2 sizes"],
            &tol_rows,
        );
    }
    if let Some(pic) = picture {
        figure(
            rep,
            out,
            "hands_barrett.svg",
            "Barrett grasp on",
            pic,
            "A stable Barrett grasp after realisation: object grey, the hand's collision meshes by link, contacts red",
        )?;
    }
    if let Some(pic) = closed_picture {
        figure(
            rep,
            out,
            "hands_barrett_closing.svg",
            "Barrett grasp by closing on",
            pic,
            "A Barrett grasp executed by closing the hand (C §4.4), stable at the contacts it makes: object grey, the hand's collision meshes by link, contacts red",
        )?;
    }
    Ok(())
}

/// C-fig11 (noisy merged scans) and C-fig12 (one partial view) with the Barrett: plan on the
/// scanned cloud, judge the realised grasp on the true mesh.
fn c_scans(
    cfg: &Config,
    hand: &TableHand,
    objects: &[Object],
    rep: &mut Report,
    out: &Path,
) -> Result<()> {
    let t0 = Instant::now();
    let radius = hand.hand().desc().radius;
    let params = c_params(cfg, radius);
    let noise = crate::hfts_exp::Noise {
        objects: Vec::new(),
        sigmas: Vec::new(),
        views: cfg.scan_views,
        width: cfg.scan_width,
        height: cfg.scan_height,
    };
    let mut rows = Vec::new();
    let mut picture = None;
    for (oi, name) in cfg.scan_objects.iter().enumerate() {
        let Some(o) = find(objects, name) else {
            continue;
        };
        let scene = Scene::new(&o.mesh)?;
        let truth = ObjectModel::from_mesh(&o.mesh, MESH_SAMPLES, 0)?;
        let mesh = truth.mesh().context("the object mesh cannot be oriented")?;
        for (vi, (views, sigma)) in [(cfg.scan_views, cfg.scan_sigma), (1, 0.0)]
            .into_iter()
            .enumerate()
        {
            let (cloud, eyes) = crate::hfts_exp::scan_views(
                &scene,
                o,
                &noise,
                sigma,
                views,
                cfg.seed ^ (900 + 10 * oi as u64 + vi as u64),
            )?;
            let Ok((space, graph)) = c_space(cfg, &cloud, cfg.c_radii.0) else {
                continue;
            };
            // The planner sees only the scan; grasps are judged on the true mesh.
            let seen = hand.prepare_object(&cloud, None)?;
            let setup = Setup {
                space: &space,
                graph: &graph,
                hand,
                mesh,
                object: &seen,
                truth: &truth,
            };
            let res = plan_runs(
                &setup,
                params,
                cfg.scan_runs,
                (cfg.seed, 50_000 + 1000 * oi as u64 + 500 * vi as u64),
                &format!("C-fig{} Barrett on a scan of {}", 11 + vi, o.label),
            )?;
            let n = res.len();
            let stable = res.iter().filter(|j| j.stable).count();
            let rounds = res.iter().map(|j| j.outcome.rounds as f64).sum::<f64>() / n.max(1) as f64;
            let (fc, _) = overlap(
                &setup,
                params,
                20_000,
                cfg.seed,
                55_000 + 10 * oi as u64 + vi as u64,
            )?;
            // C-fig12: a contact is on the visible side when its normal faces the camera.
            let visible = res
                .iter()
                .filter(|j| j.stable)
                .flat_map(|j| j.outcome.contacts.iter().zip(&j.outcome.normals))
                .filter(|(p, nn)| nn.dot(&(eyes[0] - *p)) > 0.0)
                .count();
            let kind = if vi == 0 { "noisy" } else { "partial" };
            rep.set(
                &format!("hands/c_scan/{}/{kind}/stable_pct", o.label),
                pct(stable, n),
            );
            rows.push(vec![
                o.label.clone(),
                if vi == 0 {
                    format!("{views} views merged, σ = {} mm", sigma * 1e3)
                } else {
                    "one view, no noise".to_string()
                },
                space.len().to_string(),
                format!("{}%", f(pct(stable, n), 0)),
                f(rounds, 2),
                if vi == 1 {
                    format!("{}%", f(pct(visible, 3 * stable), 1))
                } else {
                    "–".into()
                },
                failures(&res, params.max_residual),
                format!("{}%", f(fc, 1)),
            ]);
            if vi == 1
                && picture.is_none()
                && let Some(j) = res.iter().find(|j| j.stable)
            {
                picture = Some(grasp_picture(
                    hand,
                    &o.mesh,
                    j,
                    &format!("{} (one view)", o.label),
                )?);
            }
        }
    }
    if rows.is_empty() {
        return Ok(());
    }
    rep.h2("C-fig11 / C-fig12 — the Barrett on noisy and partial scans");
    rep.p(&format!(
        "Clouds from our virtual depth camera ({}×{} px, normals by PCA oriented toward the sensors):          {} views merged with Gaussian depth noise σ = {} mm along the view ray (C-fig11), and a single          noise-free view (C-fig12). Planned as in C-fig6 (r1 = {} mm), {} runs each; stability judged          after realisation on the **true** mesh. Paper C: stable 92 % (bunny) and 83 % (plane) on noisy          data; on partial views the contacts lie only on the visible parts and the grasps stay stable.          ({:.1} s)",
        cfg.scan_width,
        cfg.scan_height,
        cfg.scan_views,
        cfg.scan_sigma * 1e3,
        cfg.c_radii.0 * 1e3,
        cfg.scan_runs,
        t0.elapsed().as_secs_f64()
    ));
    rep.table(
        &[
            "object",
            "scan",
            "units",
            "stable after realisation",
            "mean rounds",
            "contacts on the visible side",
            FAILED,
            "random unit triples force-closed",
        ],
        &rows,
    );
    rep.p(
        "Noise thins the fingertip space (C §5.4) — on a smooth body the 2 mm depth noise leaves units \
         only where the surface is flattest, and when those admit no force-closed triple (last column) \
         every run ends unstable.",
    );
    if let Some(pic) = picture {
        figure(
            rep,
            out,
            "hands_partial.svg",
            "Barrett grasp on",
            pic,
            "C-fig12: a stable Barrett grasp planned on one partial view, shown on the true mesh (grey) with the hand's collision meshes",
        )?;
    }
    Ok(())
}

/// Draws a grasp picture as `file` in `out`, titled `title` and its label, and adds it to the
/// report with `alt`.
fn figure(
    rep: &mut Report,
    out: &Path,
    file: &str,
    title: &str,
    (panel, label): Picture,
    alt: &str,
) -> Result<()> {
    render_grid(
        &out.join(file),
        &[panel],
        (&[String::new()], &[format!("{title} {label}")]),
        Vector3::new(1.0, -1.3, -0.7),
        360,
    )?;
    rep.figure(file, alt);
    Ok(())
}

/// The true object mesh (grey), the hand's collision meshes at the realised pose (a colour per
/// link, shaded with depth) and the planned contacts (red).
fn grasp_picture(
    hand: &TableHand,
    mesh: &grasp_mesh::Mesh,
    j: &Judged,
    label: &str,
) -> Result<Picture> {
    let r = &j.outcome.realisation;
    let q: Vec<f64> = r.config.iter().map(|&x| x as f64).collect();
    let mut ws = hand.hand().workspace();
    hand.hand().forward(&q, &mut ws)?;
    let t = mesh.transform();
    let verts: Vec<Vector3> = mesh.vertices().iter().map(|v| t.to_input(v)).collect();
    let mut tris: Vec<Tri> = mesh
        .faces()
        .iter()
        .map(|f| Tri {
            p: f.map(|i| verts[i as usize]),
            colour: [200, 200, 200],
        })
        .collect();
    let meshes = HandMeshes::load(hand.hand(), 20)?;
    for (link, v, t) in meshes.posed(&ws, &r.pose) {
        let c = hfts::scene::palette(link);
        tris.extend(t.iter().map(|t| Tri {
            p: t.map(|i| v[i as usize]),
            colour: c,
        }));
    }
    let markers = j
        .outcome
        .contacts
        .iter()
        .map(|c| (*c, [230u8, 30, 30]))
        .collect();
    Ok((
        Panel {
            title: String::new(),
            tris,
            markers,
        },
        label.to_string(),
    ))
}

/// `grasp plan`'s default residual bound, for the E-fig13 column a CLI user would get.
const LOOSE_RESIDUAL: f64 = 0.15;

fn e_fig13(
    cfg: &Config,
    hand: &TableHand,
    objects: &[Object],
    rep: &mut Report,
    out: &Path,
) -> Result<()> {
    let t0 = Instant::now();
    let mut rows = Vec::new();
    let mut gait_rows = Vec::new();
    let mut picture = None;
    // The same table queried with the oriented code (`grasp plan`'s default), for one column.
    // With the toolkit's realisation (the polish stage) too, as `grasp plan`.
    let oriented = hand.clone().with_code(CodeKind::Oriented)?.with_polish();
    let params = PlannerParams {
        max_rounds: cfg.max_rounds,
        max_residual: cfg.e_max_residual,
        mu: cfg.e_mu,
        max_position_error: Some(2.0 * hand.hand().desc().radius),
        ..PlannerParams::paper_e()
    };
    for (oi, name) in cfg.e_objects.iter().enumerate() {
        let Some(o) = find(objects, name) else {
            continue;
        };
        let cloud = cloud_of(o, cfg.density, cfg.seed, 800 + oi as u64)?;
        let scene = Scene::new(&o.mesh)?;
        let truth = ObjectModel::from_mesh(&o.mesh, MESH_SAMPLES, 0)?;
        let mesh = truth.mesh().context("the object mesh cannot be oriented")?;
        let Ok(space) = FingertipSpace::extract(
            &cloud,
            &UnitParams {
                radius: cfg.e_radius,
                criterion: Criterion::Curvature { kappa: cfg.e_kappa },
                subsample: cfg.e_subsample,
                ..Default::default()
            },
        ) else {
            continue;
        };
        for &tp in &cfg.tps {
            let Ok(graph) = FingertipHierarchy::build(
                &space,
                &HierarchyParams {
                    builder: Builder::TopDown { tp },
                    seed: cfg.seed,
                    ..Default::default()
                },
            ) else {
                continue;
            };
            if !plannable(&graph) {
                continue;
            }
            let setup = Setup {
                space: &space,
                graph: &graph,
                hand,
                mesh,
                object: &truth,
                truth: &truth,
            };
            let res = plan_runs(
                &setup,
                params,
                cfg.e_runs,
                (cfg.seed, 40_000 + 1000 * oi as u64 + tp as u64),
                &format!("E-fig13 Allegro on {} (Tp = {tp})", o.label),
            )?;
            let n = res.len();
            let stable = res.iter().filter(|j| j.stable).count();
            // The same runs with `grasp plan`'s residual bound: what a user of the CLI gets.
            let loose = plan_runs(
                &setup,
                PlannerParams {
                    max_residual: LOOSE_RESIDUAL,
                    ..params
                },
                cfg.e_runs,
                (cfg.seed, 40_000 + 1000 * oi as u64 + tp as u64),
                &format!(
                    "E-fig13 Allegro on {} (Tp = {tp}, R ≤ {LOOSE_RESIDUAL})",
                    o.label
                ),
            )?;
            let loose_stable = loose.iter().filter(|j| j.stable).count();
            // And with the oriented code, its α and residual bound and the toolkit's search (as
            // `grasp plan`).
            let with_code = plan_runs_with(
                &setup,
                &oriented,
                PlannerParams {
                    alpha: CodeKind::Oriented.default_alpha(),
                    max_residual: CodeKind::Oriented.default_max_residual(),
                    ..params
                }
                .extended(),
                cfg.e_runs,
                (cfg.seed, 40_000 + 1000 * oi as u64 + tp as u64),
                &format!("E-fig13 Allegro on {} (Tp = {tp}, oriented code)", o.label),
            )?;
            let code_stable = with_code.iter().filter(|j| j.stable).count();
            let mut code_ms: Vec<f64> = with_code.iter().map(|j| j.outcome.seconds * 1e3).collect();
            let mut per_run: Vec<f64> = res.iter().map(|j| j.outcome.seconds * 1e3).collect();
            let mut theta: Vec<f64> = res
                .iter()
                .filter(|j| j.stable)
                .map(|j| j.outcome.theta * 100.0)
                .collect();
            let mut qr: Vec<f64> = res
                .iter()
                .filter(|j| j.stable)
                .filter_map(|j| j.q_realised.map(|q| q * 100.0))
                .collect();
            let key = format!("hands/e_fig13/{}/tp{tp}", o.label);
            rep.set(&format!("{key}/success_pct"), pct(stable, n));
            rep.set(
                &format!("{key}/success_loose_pct"),
                pct(loose_stable, loose.len()),
            );
            rep.set(
                &format!("{key}/success_oriented_pct"),
                pct(code_stable, with_code.len()),
            );
            rep.set(&format!("{key}/median_ms_per_run"), median(&mut per_run));
            rep.set(&format!("{key}/levels"), graph.levels() as f64);
            rows.push(vec![
                format!("{}{}", o.label, if o.real { " (real)" } else { "" }),
                o.analogue.clone(),
                space.len().to_string(),
                tp.to_string(),
                graph.levels().to_string(),
                graph.node_count().to_string(),
                f(median(&mut per_run), 1),
                format!("{}%", f(pct(stable, n), 1)),
                format!("{}%", f(pct(loose_stable, loose.len()), 1)),
                format!(
                    "{}%",
                    f(pct(res.iter().filter(|j| j.mesh_clear).count(), n), 1)
                ),
                format!(
                    "{}% · {} ms",
                    f(pct(code_stable, with_code.len()), 1),
                    f(median(&mut code_ms), 1)
                ),
                f(median(&mut theta), 2),
                f(median(&mut qr), 2),
                failures(&res, params.max_residual),
            ]);
            if picture.is_none()
                && let Some(j) = res.iter().find(|j| j.stable)
            {
                picture = Some(grasp_picture(hand, &o.mesh, j, &o.label)?);
            }
            // E-fig21: gaiting from each successful grasp (fingertip 1 toward 0.85 × its rest
            // length), with the Allegro table as the one-fingertip oracle.
            if tp == cfg.tps[0] {
                let mut ms = Vec::new();
                let mut explored = Vec::new();
                let mut moved = 0;
                // E-fig17: the residual after the HFTS move vs moving the fingertip straight
                // to its target rest length (toward the fingertips' centroid, normal kept),
                // which leaves the surface.
                let (mut r_hfts, mut r_line, mut off) = (Vec::new(), Vec::new(), Vec::new());
                for j in res.iter().filter(|j| j.stable) {
                    let cur: Vec<u32> = j
                        .outcome
                        .units
                        .iter()
                        .map(|&u| graph.leaf_of_unit(u))
                        .collect();
                    let l = rest_lengths(&j.outcome.contacts);
                    let p = GaitParams {
                        finger: 1,
                        target_rest: vec![l[0], l[1] * 0.85, l[2]],
                        epsilon_r: 0.005,
                        beta: 0.5,
                        use_penalty: true,
                        scope: GaitScope::Paper,
                    };
                    let t = Instant::now();
                    let g = gait(&graph, hand, &cur, &p)?;
                    ms.push(t.elapsed().as_secs_f64() * 1e3);
                    explored.push(g.explored_fraction * 100.0);
                    moved += usize::from(g.tuple != cur);
                    r_hfts.push(g.residual);
                    let mut t: Vec<Target> = j
                        .outcome
                        .contacts
                        .iter()
                        .zip(&j.outcome.normals)
                        .map(|(p, n)| Target {
                            position: *p,
                            normal: *n,
                        })
                        .collect();
                    // Along the line from the centroid: fixed-point steps, since the centroid
                    // moves with the fingertip.
                    let p0 = t[1].position;
                    let mut pos = p0;
                    for _ in 0..20 {
                        let cc = (j.outcome.contacts[0] + pos + j.outcome.contacts[2]) / 3.0;
                        let dir = (pos - cc).normalize();
                        pos = cc + dir * p.target_rest[1];
                    }
                    t[1].position = pos;
                    r_line.push(hand.reachability(&t)?.residual);
                    if let Some((q, _)) = scene.nearest_point(&pos) {
                        off.push((q - pos).norm() * 1e3);
                    }
                }
                if !ms.is_empty() {
                    rep.set(
                        &format!("hands/e_fig21/{}/median_explored_pct", o.label),
                        median(&mut explored.clone()),
                    );
                    gait_rows.push(vec![
                        o.label.clone(),
                        ms.len().to_string(),
                        f(median(&mut ms), 2),
                        format!("{}%", f(median(&mut explored), 1)),
                        format!("{}%", f(pct(moved, ms.len()), 0)),
                        f(median(&mut r_hfts), 4),
                        f(median(&mut r_line), 4),
                        f(median(&mut off), 1),
                    ]);
                }
            }
        }
    }
    if rows.is_empty() {
        return Ok(());
    }
    rep.h2("E-fig13 — the Allegro with Alg. 7");
    rep.p(&format!(
        "Alg. 7 (random child, penalty-weighted acceptance, stopCondition stable ∧ R < 0.006, α = 0.4 (E \
         gives no value; C's), µ = {}, up to {} rounds), curvature-criterion units (κ = {}, fingertip radius {} mm), {} runs per row, \
         one core per run. Success = stable after realisation. Paper E (Python, Allegro): 3–6 levels, SR \
         87.7–99 %, 0.44–2.04 s per run, θ 3.2–5.2 × 10⁻². {} ({:.1} s)",
        cfg.e_mu,
        cfg.max_rounds,
        cfg.e_kappa,
        cfg.e_radius * 1e3,
        cfg.e_runs,
        SHARED_MEMOS,
        t0.elapsed().as_secs_f64()
    ));
    rep.table(
        &[
            "object",
            "thesis analogue",
            "units",
            "Tp",
            "levels",
            "nodes",
            "median ms per run",
            "success",
            "success with R ≤ 0.15 (grasp plan's bound with D Eq. 1)",
            "… and clear of the true mesh",
            "success · median ms with grasp plan's defaults (oriented code, α = 0.2, R ≤ 0.4, closure gap, best kept, polish)",
            "median θ ×10⁻² (planned)",
            "median Qµ ×10⁻² (realised)",
            FAILED,
        ],
        &rows,
    );
    rep.p(
        "Our success rates are below paper E's. The column after the success rate repeats the runs (same \
         seeds) with `grasp plan`'s residual bound 0.15, which leaves executability to the realisation and \
         the acceptance test. The failure columns show where the last round's grasp of a \
         failed run went wrong: a residual above 0.05 (our planned grasps' residuals are several times E's, \
         whose stopCondition is R < 0.006 — our 10⁶-sample table leaves a median residual of 0.05 for random \
         unit triples), or the first check of the acceptance test it failed: a pad more than 2 mm off its \
         contact or the surface, realised contacts that lose force closure, a link in the object. Paper E \
         counts successful executions in its simulator; our test is geometric and strict (see the section's \
         introduction). The column after those is stricter still: no link but the fingertips' may \
         touch the true mesh at all outside the contact patches. The last success column plans the same runs \
         on the same table queried with the oriented code (`hand_kin::reach::CodeKind::Oriented`, `grasp plan`'s \
         default): D Eq. 1's code, which paper E uses, keeps pairwise distances and normal differences and cannot \
         see a common turn of the three normals, so its answers often hold the pads tens of degrees off the \
         contact normals, which no realisation near the answer can repair; the oriented code ranks grasps by a \
         residual that counts that misalignment (its stopCondition R < 0.006 is \
         rarely met on the oriented code's larger residuals, so those runs search every level to the end). \
         That column also uses `grasp plan`'s search (`PlannerParams::extended`; Alg. 7 as published with \
         `--paper-search`): an unstable proposal scores minus its wrench hull's distance from the origin \
         instead of Qµ = 0, so the walk climbs towards force closure where E's objective only sees the \
         residual, and a round ends with the best plannable state it visited on the units' level.",
    );
    if !gait_rows.is_empty() {
        rep.h2("E-fig21 — finger gaiting with the Allegro table");
        rep.p(
            "Alg. 8 from every successful grasp of the first Tp: move the index fingertip toward 0.85 × its \
             rest length (ε_R = 0.005, β = 0.5), the table answering the one-fingertip residual queries. \
             Paper E: 20–40 ms per search, < 5 % of the nodes explored. E-fig17 compares the residual \
             after the search's move (the fingertip stays on units of the surface) with moving the \
             fingertip straight to its target rest length, which leaves the surface. The search walks Λ_Φ as \
             the paper's does: the parent tuple changes every fingertip and the Prune rule rejects it, so the \
             index fingertip moves among its unit's siblings and cousins (E Eq. 3) within the residual bound.",
        );
        rep.table(
            &[
                "object",
                "searches",
                "median ms",
                "median explored nodes",
                "found a move",
                "E-fig17: median R after the HFTS move",
                "median R moving straight",
                "straight move: median mm off the surface",
            ],
            &gait_rows,
        );
    }
    if let Some(pic) = picture {
        figure(
            rep,
            out,
            "hands_allegro.svg",
            "Allegro grasp on",
            pic,
            "A successful Allegro grasp after realisation: object grey, the hand's collision meshes by link, contacts red",
        )?;
    }
    Ok(())
}

impl crate::report::Seeded for Config {
    fn set_seed(&mut self, seed: u64) {
        self.seed = seed;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(threads: usize, out: &Path) -> std::collections::BTreeMap<String, f64> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let read =
            |f: &str| std::fs::read_to_string(root.join("fixtures/experiments").join(f)).unwrap();
        let hf: crate::report::Modes<crate::hfts_exp::Config> =
            ron::from_str(&read("hfts.ron")).unwrap();
        let file: crate::report::Modes<Config> = ron::from_str(&read("hands.ron")).unwrap();
        let mut cfg = file.quick;
        cfg.c_objects = vec!["pebble".into()];
        cfg.e_objects = vec!["pebble".into()];
        cfg.c_runs = 4;
        cfg.e_runs = 4;
        cfg.barrett.samples = 10_000;
        cfg.allegro.samples = 20_000;
        let objects =
            crate::hfts_exp::objects(&hf.quick, &root.join("fixtures/objects"), None).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut rep = Report::default();
            run_all(&cfg, &root, &objects, &mut rep, out).unwrap();
            rep.values.retain(|k, _| !k.contains("_ms"));
            rep.values
        })
    }

    /// Same seed, same numbers, whatever the thread count.
    #[test]
    fn hands_results_do_not_depend_on_the_thread_count() {
        let dir = std::env::temp_dir().join(format!("xtask-hands-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let one = run(1, &dir);
        let two = run(3, &dir);
        assert!(one.len() > 5, "{one:?}");
        assert_eq!(one, two);
        std::fs::remove_dir_all(&dir).ok();
    }
}
