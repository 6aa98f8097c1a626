//! The hand × object success matrix (xtask `--only matrix`): every hand we ship a description
//! for × every object of `../shared/fixtures/objects` and our fixture objects. Each cell plans
//! as `grasp plan` does by default (E's Alg. 7, µ = 0.5, the default acceptance test on the
//! true mesh, 8 realisation starts) until one grasp is accepted or the attempt cap (and an
//! optional time budget) is reached, `runs` times with different seeds. Cells run two at a
//! time, each search on one thread, so the time to the first accepted grasp is a one-core time.
//! Every accepted grasp is then judged by the independent check ([`crate::check`]): the
//! matrix's precision.

use crate::check::{Checker, MU, Touch, Truth};
use crate::hfts_exp::median;
use crate::raster::{Panel, Tri, render_grid};
use crate::report::{Report, bar, f};
use anyhow::{Context, Result};
use grasp_mesh::{Mesh, Vector3};
use grasp_wrench::sampling::task_rng;
use hand_kin::Hand;
use hand_kin::object::ObjectModel;
use hand_kin::reach::{Closing, CodeKind, Fit, Span, TableHand, TableParams, prepare_object_model};
use hand_kin::realise::AcceptParams;
use hand_kin::scene::HandMeshes;
use hfts::planner::{PlanOutcome, PlannerParams};
use hfts::search::{SearchParams, search};
use hfts::{FingertipHierarchy, FingertipSpace, HierarchyParams, PointCloud, UnitParams};
use indicatif::ParallelProgressIterator;
use rayon::prelude::*;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MatrixHand {
    pub label: String,
    /// URDF and description, relative to the repository root (third-party URDFs under
    /// `../shared`: skipped with a note when absent).
    pub urdf: String,
    pub hand: String,
    /// Execute grasps by closing the hand (C §4.4, `grasp plan --close`) instead of realising
    /// the pads onto the planned contacts; accepted at the contacts the closed hand makes within
    /// two fingertip sizes of the planned ones, checked with the contacts anywhere on the hand.
    #[serde(default)]
    pub close: bool,
}

/// When a run gives up: the attempt cap, and the wall-clock budget if the config sets one.
fn stop_rule(cfg: &Config) -> String {
    match cfg.budget_ms {
        None => format!(
            "{} attempts (no time budget: the verdicts do not depend on the machine's speed)",
            cfg.max_attempts
        ),
        Some(ms) => format!(
            "{} attempts or {} ms, whichever comes first (a wall-clock budget: verdicts of runs \
             near it depend on the machine's speed)",
            cfg.max_attempts, ms
        ),
    }
}

fn default_screen() -> usize {
    hand_kin::reach::DEFAULT_SCREENING
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub seed: u64,
    /// Table samples per hand.
    pub samples: usize,
    pub runs: usize,
    /// Each run stops at its first accepted grasp or after `max_attempts` attempts, and, with
    /// `budget_ms: Some(t)`, once `t` ms are spent — whichever comes first. The reproduction
    /// sets no budget: a wall-clock deadline makes a cell's verdict depend on the machine's
    /// speed and load, the attempt cap alone keeps the matrix the same on any machine.
    pub max_attempts: usize,
    #[serde(default)]
    pub budget_ms: Option<u64>,
    /// Points sampled from each mesh (as `grasp plan --points`).
    pub points: usize,
    pub starts: usize,
    /// Stored configurations ranked by their start cost before the `starts` best are optimised
    /// (`TableHand::with_screening`, as `grasp plan --screen`).
    #[serde(default = "default_screen")]
    pub screen: usize,
    /// The contact code the tables are queried with (`grasp plan --code`; `oriented` there
    /// by default).
    pub code: CodeKind,
    /// The planner's bound on the reachability residual (E: 0.05); the code's default
    /// ([`CodeKind::default_max_residual`], as `grasp plan`) when absent.
    #[serde(default)]
    pub max_residual: Option<f64>,
    pub hands: Vec<MatrixHand>,
    /// Our fixture objects (stem in fixtures/objects, longest extent in metres).
    pub fixtures: Vec<(String, f64)>,
    /// Stems in ../shared/fixtures/objects; empty: every `.obj` there.
    pub scans: Vec<String>,
    /// Objects of the picture grid (those present with an accepted grasp).
    pub pictures: Vec<String>,
}

struct Obj {
    label: String,
    mesh: Mesh,
    real: bool,
    /// The object as every hand checks grasps against it and the independent check's scene,
    /// prepared by the first cell that needs them: both depend on the mesh alone (with a mesh,
    /// `TableHand::prepare_object` is `prepare_object_model`, which ignores the cloud), so every
    /// hand's row shares them.
    prepared: OnceLock<std::result::Result<(ObjectModel, Truth), String>>,
    /// Its smallest width and diameter ([`Span::widths`], hand-independent), measured once.
    widths: OnceLock<Option<(f64, f64)>>,
}

/// An accepted grasp and the independent check's verdict.
type Graded = (PlanOutcome<Vec<f32>>, Result<(), String>);

/// One run of one cell.
struct Run {
    accepted: bool,
    first_ms: Option<f64>,
    attempts: usize,
    /// Rejection categories of the run's attempts.
    reasons: BTreeMap<&'static str, usize>,
    /// The first accepted grasp, with the independent check's verdict.
    grasp: Option<Graded>,
}

/// One (hand, object) cell.
struct Cell {
    fit: Fit,
    /// Why planning could not start (no fingertip units, an unorientable mesh, …).
    setup_error: Option<String>,
    runs: Vec<Run>,
}

impl Cell {
    fn successes(&self) -> usize {
        self.runs.iter().filter(|r| r.accepted).count()
    }
}

fn load_objects(cfg: &Config, root: &Path) -> Result<Vec<Obj>> {
    let mut out = Vec::new();
    let scans_dir = root.join("../shared/fixtures/objects");
    if scans_dir.is_dir() {
        let stems: Vec<String> = if cfg.scans.is_empty() {
            let mut v: Vec<String> = std::fs::read_dir(&scans_dir)?
                .filter_map(|e| e.ok())
                .filter_map(|e| {
                    let p = e.path();
                    (p.extension().and_then(|x| x.to_str()) == Some("obj"))
                        .then(|| p.file_stem()?.to_str().map(str::to_string))
                        .flatten()
                })
                .collect();
            v.sort();
            v
        } else {
            cfg.scans.clone()
        };
        for s in stems {
            let p = scans_dir.join(format!("{s}.obj"));
            let (m, _) = Mesh::load(&p).with_context(|| format!("loading {}", p.display()))?;
            out.push(Obj {
                label: s,
                mesh: m,
                real: true,
                prepared: OnceLock::new(),
                widths: OnceLock::new(),
            });
        }
    } else {
        eprintln!(
            "note: ../shared/fixtures/objects not found; the matrix uses our fixture objects only"
        );
    }
    for (stem, size) in &cfg.fixtures {
        let p = root.join("fixtures/objects").join(format!("{stem}.obj"));
        let (m, _) = Mesh::load(&p).with_context(|| format!("loading {}", p.display()))?;
        out.push(Obj {
            label: stem.clone(),
            mesh: crate::hfts_exp::scaled(&m, *size)?,
            real: false,
            prepared: OnceLock::new(),
            widths: OnceLock::new(),
        });
    }
    Ok(out)
}

fn input_vertices(m: &Mesh) -> Vec<Vector3> {
    let t = m.transform();
    m.vertices().iter().map(|v| t.to_input(v)).collect()
}

struct LoadedHand {
    label: String,
    urdf: PathBuf,
    th: TableHand,
    build_s: f64,
    /// Grasps executed by closing (see [`MatrixHand::close`]).
    close: bool,
}

fn load_hand(cfg: &Config, root: &Path, h: &MatrixHand, i: usize) -> Result<Option<LoadedHand>> {
    let urdf = root.join(&h.urdf);
    if !urdf.is_file() {
        eprintln!(
            "note: {} not found; {} is left out of the matrix",
            urdf.display(),
            h.label
        );
        return Ok(None);
    }
    let hand =
        Hand::load(&urdf, &root.join(&h.hand)).with_context(|| format!("loading {}", h.label))?;
    let params = TableParams {
        samples: cfg.samples,
        seed: cfg.seed + i as u64,
        ..Default::default()
    };
    let pb = bar(cfg.samples, &format!("{} table", h.label));
    let t = Instant::now();
    let th = TableHand::build_parallel(hand, &params, || pb.inc(1))?;
    pb.finish_and_clear();
    let build_s = t.elapsed().as_secs_f64();
    let th = th
        .with_alternatives(cfg.starts)
        .with_polish()
        .with_screening(cfg.screen)
        .with_accept_params(AcceptParams::default())?
        .with_code(cfg.code)?;
    Ok(Some(LoadedHand {
        label: h.label.clone(),
        urdf,
        th,
        build_s,
        close: h.close,
    }))
}

fn run_cell(cfg: &Config, h: &LoadedHand, checker: &Checker, o: &Obj, task: u64) -> Cell {
    let th = &h.th;
    let fit = th.span().judge(
        *o.widths
            .get_or_init(|| Span::widths(&input_vertices(&o.mesh))),
    );
    let fail = |e: String| Cell {
        fit,
        setup_error: Some(e),
        runs: Vec::new(),
    };
    let cloud = match PointCloud::sample_mesh(&o.mesh, cfg.points, &mut task_rng(cfg.seed, task)) {
        Ok(c) => c,
        Err(e) => return fail(format!("cloud: {e}")),
    };
    let space = match FingertipSpace::extract(
        &cloud,
        &UnitParams {
            radius: th.hand().desc().radius,
            ..Default::default()
        },
    ) {
        Ok(s) => s,
        Err(e) => return fail(format!("fingertip space: {e}")),
    };
    let graph = match FingertipHierarchy::build(
        &space,
        &HierarchyParams {
            seed: cfg.seed,
            ..Default::default()
        },
    ) {
        Ok(g) => g,
        Err(e) => return fail(format!("hierarchy: {e}")),
    };
    let prepared = o.prepared.get_or_init(|| {
        let object =
            prepare_object_model(&cloud, Some(&o.mesh)).map_err(|e| format!("object: {e}"))?;
        let truth = Truth::new(&o.mesh).map_err(|e| format!("scene: {e}"))?;
        Ok((object, truth))
    });
    let (object, truth) = match prepared {
        Ok((object, truth)) => (object, truth),
        Err(e) => return fail(e.clone()),
    };
    let params = PlannerParams {
        max_position_error: Some(if h.close {
            2.0 * th.hand().desc().radius
        } else {
            AcceptParams::default().max_pad_error
        }),
        max_residual: cfg.max_residual.unwrap_or(cfg.code.default_max_residual()),
        alpha: cfg.code.default_alpha(),
        ..Default::default()
    }
    // `grasp plan`'s search.
    .extended();
    let closing = Closing(th);
    let mut runs = Vec::new();
    for r in 0..cfg.runs {
        let s = SearchParams {
            wanted: 1,
            budget: cfg.budget_ms.map_or(Duration::MAX, Duration::from_millis),
            max_attempts: Some(cfg.max_attempts.max(1)),
            batch: 1,
            seed: cfg.seed ^ (task << 16) ^ r as u64,
            stop_at_wanted: false,
        };
        let searched = if h.close {
            search(&space, &graph, &closing, object, params, &s)
        } else {
            search(&space, &graph, th, object, params, &s)
        };
        match searched {
            Ok(found) => {
                let mut reasons = BTreeMap::new();
                for a in &found.attempts {
                    if let Some(why) = a.outcome.rejection(&params) {
                        *reasons.entry(why.category()).or_insert(0) += 1;
                    }
                }
                let grasp = found.accepted().next().map(|a| {
                    let touch = if h.close {
                        Touch::Anywhere
                    } else {
                        Touch::Pads
                    };
                    let v = checker
                        .check_with(th, truth, &a.outcome, object, MU, touch)
                        .map_err(|e| {
                            if h.close {
                                // A closed hand's acceptance judged the contacts its fingers
                                // make, not pads on the planned contacts: re-judging it as a
                                // pad grasp would measure the wrong thing.
                                return format!(
                                    "{e} (executed by closing: its acceptance judged the contacts \
                                     the closed fingers make, not pads on the planned contacts)"
                                );
                            }
                            // Acceptance again on this grasp, for the record.
                            let targets: Vec<hfts::hand::Target> = a
                                .outcome
                                .contacts
                                .iter()
                                .zip(&a.outcome.normals)
                                .map(|(p, n)| hfts::hand::Target {
                                    position: *p,
                                    normal: *n,
                                })
                                .collect();
                            let v = th.judge_on(&targets, &a.outcome.realisation, object);
                            let depths = v.measured.as_ref().map_or(
                                "depths not measured (it stopped at that check)".to_string(),
                                |m| {
                                    format!(
                                        "deepest link {:.1} mm, fingertip link {:.1} mm",
                                        m.penetration.depth * 1e3,
                                        m.tip_penetration.depth * 1e3
                                    )
                                },
                            );
                            format!(
                                "{e}; acceptance again: {}, {depths}",
                                v.failure.map_or("passes".to_string(), |f| f.to_string()),
                            )
                        });
                    (a.outcome.clone(), v)
                });
                runs.push(Run {
                    accepted: found.accepted > 0,
                    first_ms: found.first_accepted.map(|d| d.as_secs_f64() * 1e3),
                    attempts: found.attempts.len(),
                    reasons,
                    grasp,
                });
            }
            Err(e) => return fail(format!("planner: {e}")),
        }
    }
    Cell {
        fit,
        setup_error: None,
        runs,
    }
}

fn cell_text(c: &Cell, runs: usize) -> String {
    let n = c.successes();
    let mut t = match (&c.setup_error, c.fit) {
        (Some(_), _) => "error".to_string(),
        (None, _) => {
            let mut ms: Vec<f64> = c.runs.iter().filter_map(|r| r.first_ms).collect();
            if n > 0 {
                format!("{n}/{runs} · {} ms", f(median(&mut ms), 0))
            } else {
                format!("0/{runs}")
            }
        }
    };
    match c.fit {
        Fit::TooLarge { .. } => t = format!("too large ({t})"),
        Fit::TooSmall { .. } => t = format!("too small ({t})"),
        Fit::Spannable => {}
    }
    t
}

pub fn run_all(cfg: &Config, root: &Path, rep: &mut Report, out: &Path) -> Result<()> {
    let t0 = Instant::now();
    let code_note = match cfg.code {
        CodeKind::Oriented => {
            "oriented (distances and each contact normal's components in the contacts' triangle, \
             complete under rigid motions; D Eq. 1's code cannot see a common turn of the three normals, so \
             its answers can leave the pads far from the contacts' normals)"
        }
        CodeKind::Paper => "D Eq. 1 (pairwise distances and normal differences)",
    };
    rep.markdown.push_str(&format!(
        "\n# Hand × object success matrix\n\n\
         Every hand we ship a description for (ours: Allegro, Barrett, SDH; the six third-party URDFs of \
         `../shared/fixtures/hands`) × every object of `../shared/fixtures/objects` and our fixture objects. A cell \
         plans as `grasp plan` does by default — E's Alg. 7 on the table queried with the {} contact code (α = {}, \
         residual bound {}; unstable proposals scored by minus their wrench hull's distance from the origin and \
         each round ending with its best plannable state, as `grasp plan` without `--paper-search`), µ = 0.5, `starts` realisation starts (the table's answer, then the \
         best by start cost of `screen` stored configurations; each realisation approaching its contacts from \
         15 mm out, and polished with a tenth of the pad-normal weight when a pad ends 2–10 mm off), acceptance on \
         the true mesh (pads within 2 mm of their contacts and of the surface, realised contacts force-closed at \
         µ = 0.5, no link but the grasp fingertips' deeper than 1 mm, fingertip links at most 3 mm, no \
         self-collision) — until one grasp is accepted or {}, once per run with its own seed. \
         Cells run two at a time with each search on one thread: times to the first accepted grasp are one-core \
         times. {}\n\n\
         **Objects a hand cannot span.** From the hand's table: `open` is the largest pairwise pad distance of any \
         stored configuration, `closed` the smallest over configurations of their largest pairwise pad distance. \
         An object whose smallest width (over all directions) exceeds `open` is *too large*, one whose diameter is \
         below `closed` *too small* (three contacts lie within the object's diameter of each other). Such cells \
         are still planned and shown, but they are not counted in the recall; the rule is strict for the small \
         side and for convex objects, a heuristic for non-convex ones (a handle can be thinner than the body).\n",
        code_note,
        cfg.code.default_alpha(),
        cfg.max_residual.unwrap_or(cfg.code.default_max_residual()),
        stop_rule(cfg),
        crate::hands_exp::SHARED_MEMOS,
    ));
    let objects = load_objects(cfg, root)?;
    let mut hands = Vec::new();
    for (i, h) in cfg.hands.iter().enumerate() {
        if let Some(l) = load_hand(cfg, root, h, i)? {
            hands.push(l);
        }
    }
    if hands.iter().any(|h| h.th.hand().rolls()) {
        rep.p(&format!(
            "**Round fingertips.** Rows marked *rolling* use descriptions whose grasp fingertips are round \
             (a `roll` cap: the tip's sphere about the point one radius behind the pad, over the directions \
             within the cap's angle of the pad normal): a contact rolls over the cap instead of staying at the \
             fixed pad point. The table is queried with the sphere centres and the normals' components at weight {} \
             (`hand_kin::reach::ROLL_WEIGHT`), the realisation puts the point of each sphere facing its contact's normal on the contact, \
             and the independent check measures the pad from k's forward kinematics as the point of the sphere \
             facing the contact (within the cap). The other rows are the same hands with fixed pads.",
            hand_kin::reach::ROLL_WEIGHT
        ));
    }
    rep.h2("Hands and their tables");
    let rows: Vec<Vec<String>> = hands
        .iter()
        .map(|h| {
            let s = h.th.span();
            vec![
                h.label.clone(),
                h.th.hand().dof_count().to_string(),
                cfg.samples.to_string(),
                h.th.len().to_string(),
                f(h.build_s, 1),
                f(s.closed * 1e3, 0),
                f(s.open * 1e3, 0),
                f(h.th.hand().desc().radius * 1e3, 0),
            ]
        })
        .collect();
    rep.table(
        &[
            "hand",
            "DOFs",
            "sampled",
            "kept",
            "build s (2 cores)",
            "closed mm",
            "open mm",
            "pad radius mm",
        ],
        &rows,
    );
    for h in &hands {
        let key = format!("matrix/tables/{}", h.label);
        rep.set(&format!("{key}/build_s"), h.build_s);
        rep.set(
            &format!("{key}/kept_fraction"),
            h.th.len() as f64 / cfg.samples as f64,
        );
    }

    // cells[h][o]. All cells are one parallel batch: a cell depends on its own seeds only (the
    // objects' shared preparations depend on the mesh alone, the memos answer as computed), and
    // one batch keeps both cores busy where a row at a time left one idle behind each row's
    // slowest cell (7–36 % of the two cores' time over a row's span on 9 of the 15 rows,
    // measured with per-cell timestamps on the full matrix).
    let checkers: Vec<Checker> = hands
        .iter()
        .map(|h| Checker::new(&h.th, &h.urdf))
        .collect::<Result<_>>()?;
    let jobs: Vec<(usize, usize)> = (0..hands.len())
        .flat_map(|hi| (0..objects.len()).map(move |oi| (hi, oi)))
        .collect();
    let pb = bar(jobs.len(), "matrix: hand × object cells");
    let flat: Vec<Cell> = jobs
        .par_iter()
        .with_min_len(1)
        .progress_with(pb.clone())
        .map(|&(hi, oi)| {
            run_cell(
                cfg,
                &hands[hi],
                &checkers[hi],
                &objects[oi],
                1000 * hi as u64 + oi as u64,
            )
        })
        .collect();
    pb.finish_and_clear();
    let mut flat = flat.into_iter();
    let cells: Vec<Vec<Cell>> = hands
        .iter()
        .map(|_| flat.by_ref().take(objects.len()).collect())
        .collect();
    report_matrix(cfg, &hands, &objects, &cells, rep)?;
    pictures(cfg, &hands, &objects, &cells, rep, out)?;
    rep.p(&format!("({:.1} s)", t0.elapsed().as_secs_f64()));
    Ok(())
}

fn report_matrix(
    cfg: &Config,
    hands: &[LoadedHand],
    objects: &[Obj],
    cells: &[Vec<Cell>],
    rep: &mut Report,
) -> Result<()> {
    rep.h2("Success matrix");
    let mut header = vec!["object".to_string()];
    header.extend(hands.iter().map(|h| h.label.clone()));
    let header_ref: Vec<&str> = header.iter().map(String::as_str).collect();
    let rows: Vec<Vec<String>> = objects
        .iter()
        .enumerate()
        .map(|(oi, o)| {
            let mut r = vec![format!(
                "{}{}",
                o.label,
                if o.real { " (real)" } else { "" }
            )];
            r.extend(cells.iter().map(|row| cell_text(&row[oi], cfg.runs)));
            r
        })
        .collect();
    rep.table(&header_ref, &rows);
    rep.p(&format!(
        "Each cell: runs with an accepted grasp within {} / runs, and the median time to the first \
         accepted grasp over the successful runs. *too large* / *too small*: outside the hand's span (rule above).",
        stop_rule(cfg)
    ));

    // Per hand: recall over spannable cells, precision, time, reasons.
    rep.h2("Recall, precision and why grasps were rejected");
    let mut rows = Vec::new();
    let (mut all_acc, mut all_pass) = (0usize, 0usize);
    for (hi, h) in hands.iter().enumerate() {
        let row = &cells[hi];
        let span_cells: Vec<&Cell> = row.iter().filter(|c| c.fit == Fit::Spannable).collect();
        let hit = span_cells.iter().filter(|c| c.successes() > 0).count();
        let runs_ok: usize = span_cells.iter().map(|c| c.successes()).sum();
        let runs_all: usize = span_cells.iter().map(|c| c.runs.len()).sum();
        let outside_hit = row
            .iter()
            .filter(|c| c.fit != Fit::Spannable && c.successes() > 0)
            .count();
        let mut ms: Vec<f64> = row
            .iter()
            .flat_map(|c| c.runs.iter().filter_map(|r| r.first_ms))
            .collect();
        let graded: Vec<&Result<(), String>> = row
            .iter()
            .flat_map(|c| c.runs.iter().filter_map(|r| r.grasp.as_ref().map(|g| &g.1)))
            .collect();
        let pass = graded.iter().filter(|v| v.is_ok()).count();
        all_acc += graded.len();
        all_pass += pass;
        let mut reasons: BTreeMap<&str, usize> = BTreeMap::new();
        for c in row {
            for r in &c.runs {
                for (k, n) in &r.reasons {
                    *reasons.entry(k).or_insert(0) += n;
                }
            }
        }
        let errors = row.iter().filter(|c| c.setup_error.is_some()).count();
        let attempts: usize = row
            .iter()
            .flat_map(|c| c.runs.iter().map(|r| r.attempts))
            .sum();
        let recall = 100.0 * hit as f64 / span_cells.len().max(1) as f64;
        let key = format!("matrix/{}", h.label);
        rep.set(&format!("{key}/recall_pct"), recall);
        rep.set(&format!("{key}/median_first_ms"), median(&mut ms.clone()));
        if !graded.is_empty() {
            rep.set(
                &format!("{key}/precision_pct"),
                100.0 * pass as f64 / graded.len() as f64,
            );
        }
        let mut top: Vec<(&str, usize)> = reasons.into_iter().collect();
        top.sort_by_key(|t| std::cmp::Reverse(t.1));
        let total_rej: usize = top.iter().map(|t| t.1).sum();
        rows.push(vec![
            h.label.clone(),
            format!("{hit}/{}", span_cells.len()),
            format!("{}%", f(recall, 0)),
            format!("{runs_ok}/{runs_all}"),
            outside_hit.to_string(),
            f(median(&mut ms), 0),
            format!("{pass}/{}", graded.len()),
            attempts.to_string(),
            top.iter()
                .take(4)
                .map(|(k, n)| format!("{k} {}%", f(100.0 * *n as f64 / total_rej.max(1) as f64, 0)))
                .collect::<Vec<_>>()
                .join(", "),
            errors.to_string(),
        ]);
    }
    rep.table(
        &[
            "hand",
            "spannable cells with a grasp",
            "recall",
            "runs",
            "grasps outside the span",
            "median ms to first (1 core)",
            "independent check passed",
            "attempts",
            "rejected attempts by reason",
            "setup errors",
        ],
        &rows,
    );
    let precision = 100.0 * all_pass as f64 / all_acc.max(1) as f64;
    rep.set("matrix/precision_pct", precision);
    rep.set("matrix/accepted", all_acc as f64);
    rep.p(&format!(
        "**Precision: {all_pass} of {all_acc} accepted grasps ({}%) pass the independent check** (target ≥ 98 %): \
         `k`'s forward kinematics from the URDF, nearest-triangle distances to the true mesh, the links' collision \
         meshes sampled every 1.5 mm (not the hulls acceptance uses), force closure by `grasp-wrench` at the true \
         surface under the pads (for the hands executed by closing: at their contacts, which must lie within 2 mm of \
         the hand's collision meshes and of the true surface). Recall target: ≥ 90 % of spannable cells per hand. Rejection reasons are over \
         every rejected attempt (a run makes attempts until one is accepted): `unstable_plan` (planned contacts not \
         force-closed), `unreachable` (residual over the bound), then the acceptance test's first failed check.",
        f(precision, 1)
    ));
    let fails: Vec<String> = hands
        .iter()
        .enumerate()
        .flat_map(|(hi, h)| {
            cells[hi].iter().enumerate().flat_map(move |(oi, c)| {
                let mut v: Vec<String> = c
                    .runs
                    .iter()
                    .filter_map(|r| r.grasp.as_ref())
                    .filter_map(|g| g.1.as_ref().err())
                    .map(|e| format!("{} on {}: {e}", h.label, objects[oi].label))
                    .collect();
                if let Some(e) = &c.setup_error {
                    v.push(format!(
                        "{} on {}: no planning ({e})",
                        h.label, objects[oi].label
                    ));
                }
                v
            })
        })
        .collect();
    if !fails.is_empty() {
        rep.p("Accepted grasps the independent check rejects, and cells where planning could not start:");
        for l in fails.iter().take(40) {
            rep.markdown.push_str(&format!("- {l}\n"));
        }
        rep.markdown.push('\n');
    }
    Ok(())
}

fn pictures(
    cfg: &Config,
    hands: &[LoadedHand],
    objects: &[Obj],
    cells: &[Vec<Cell>],
    rep: &mut Report,
    out: &Path,
) -> Result<()> {
    let picked: Vec<usize> = cfg
        .pictures
        .iter()
        .filter_map(|n| objects.iter().position(|o| &o.label == n))
        .collect();
    if picked.is_empty() || hands.is_empty() {
        return Ok(());
    }
    let mut panels = Vec::new();
    for (hi, h) in hands.iter().enumerate() {
        let meshes = HandMeshes::load(h.th.hand(), 20)?;
        for &oi in &picked {
            let o = &objects[oi];
            let grasp = cells[hi][oi]
                .runs
                .iter()
                .find_map(|r| r.grasp.as_ref().map(|g| &g.0));
            let verts = input_vertices(&o.mesh);
            let mut tris: Vec<Tri> = o
                .mesh
                .faces()
                .iter()
                .map(|t| Tri {
                    p: t.map(|i| verts[i as usize]),
                    colour: [200, 200, 200],
                })
                .collect();
            let mut markers = Vec::new();
            let title = match grasp {
                Some(g) => {
                    let q: Vec<f64> = g.realisation.config.iter().map(|&x| x as f64).collect();
                    let mut ws = h.th.hand().workspace();
                    h.th.hand().forward(&q, &mut ws)?;
                    for (link, v, t) in meshes.posed(&ws, &g.realisation.pose) {
                        let c = hfts::scene::palette(link);
                        tris.extend(t.iter().map(|t| Tri {
                            p: t.map(|i| v[i as usize]),
                            colour: c,
                        }));
                    }
                    markers.extend(g.contacts.iter().map(|c| (*c, [230u8, 30, 30])));
                    let first = cells[hi][oi].runs.iter().find_map(|r| r.first_ms);
                    first.map_or(String::new(), |t| format!("first accepted after {t:.0} ms"))
                }
                None => "none accepted".to_string(),
            };
            panels.push(Panel {
                title,
                tris,
                markers,
            });
        }
    }
    let file = "matrix_grasps.svg";
    let rows: Vec<String> = hands.iter().map(|h| h.label.clone()).collect();
    let cols: Vec<String> = picked.iter().map(|&i| objects[i].label.clone()).collect();
    render_grid(
        &out.join(file),
        &panels,
        (&rows, &cols),
        Vector3::new(1.0, -1.3, -0.7),
        240,
    )?;
    rep.figure(
        file,
        "Accepted grasps: hands (rows) × objects (columns), the hands' collision meshes at the realised pose, \
         shaded with depth; red dots are the grasps' contacts (the planned ones; for the closing rows, where the \
         closed fingers touch)",
    );
    Ok(())
}

impl crate::report::Seeded for Config {
    fn set_seed(&mut self, seed: u64) {
        self.seed = seed;
    }
}
