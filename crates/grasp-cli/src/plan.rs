//! `grasp plan`: HFTS grasp planning with a URDF hand (Papers C and E) on a cloud or mesh.

use crate::fingertip_space::input_cloud;
use anyhow::{Context, Result, bail};
use clap::Args;
use hand_kin::Hand;
use hand_kin::reach::{CodeKind, TableHand, TableParams, TableSource};
use hand_kin::realise::AcceptParams;
use hfts::hand::HandModel;
use hfts::planner::{PlanOutcome, PlannerParams};
use hfts::search::SearchParams;
use hfts::{FingertipHierarchy, FingertipSpace, HierarchyParams, UnitParams};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Args, Debug)]
pub struct PlanArgs {
    /// Point cloud (.ply, .pcd, .xyz); normals are estimated when absent.
    #[arg(long, conflicts_with = "mesh", required_unless_present = "mesh")]
    cloud: Option<PathBuf>,
    /// Mesh (.obj, .stl, .ply), sampled uniformly.
    #[arg(long)]
    mesh: Option<PathBuf>,
    /// Points sampled from a mesh.
    #[arg(long, default_value_t = 30_000)]
    points: usize,
    /// The hand's URDF.
    #[arg(long)]
    urdf: PathBuf,
    /// Its description.
    #[arg(long)]
    hand: PathBuf,
    #[command(flatten)]
    table: TableArgs,
    /// Plan with a learned reachability heuristic (Paper D's R, from `grasp manifold evolve`:
    /// its `heuristic.json`) instead of the k-d table; the realisation starts from the
    /// heuristic's configuration (`--starts` does not apply).
    #[arg(long, conflicts_with = "table")]
    heuristic: Option<PathBuf>,
    /// Friction coefficient µ (planning and the force-closure test of acceptance).
    #[arg(long, default_value_t = 0.5)]
    mu: f64,
    /// The contact code the reachability table is queried with: `oriented` (the default:
    /// distances and each normal's components in the contacts' triangle, complete under rigid
    /// motions, so the planner prefers grasps whose normals the hand can match) or `paper` (D
    /// Eq. 1: pairwise distances and normal differences, blind to a common turn of the
    /// normals). It sets the defaults of `--alpha` and `--max-residual`. Not with
    /// `--heuristic`, which answers D Eq. 1's residuals.
    #[arg(long, value_parser = code_parser(), conflicts_with = "heuristic")]
    code: Option<CodeKind>,
    /// α of θ = Q − αR [default: 0.2 with `--code oriented`, C's 0.4 with `--code paper` or
    /// `--heuristic`].
    #[arg(long)]
    alpha: Option<f64>,
    /// Accept a grasp only if every pad is within this distance of its contact (and of the
    /// surface), in the object's units.
    #[arg(long = "max-error", default_value_t = 0.002)]
    max_error: f64,
    /// Contact re-targeting: pads that miss their planned contacts by more than `--max-error`
    /// but at most this much, on the surface, move the grasp's contacts to where they touch
    /// (the grasp is judged there); 0 (the default) turns it off; 0.008 suits 10–15 mm pads.
    #[arg(long = "max-retarget", default_value_t = 0.0)]
    max_retarget: f64,
    /// Execute each planned grasp by closing the hand (paper C §4.4: the hand aligned to the
    /// contacts, fingers inside the object opened, every grasp finger closed until it touches)
    /// instead of realising the pads onto the planned contacts: a grasp is accepted at the
    /// contacts the closed hand makes — on the pads or wherever else the fingers touch;
    /// force-closed at µ, no link deeper than --max-penetration, no self-collision — when they
    /// lie within two fingertip sizes of the planned ones (C §5.3). For hands with few DOFs
    /// per finger (the Barrett); needs the reachability table (not --heuristic).
    #[arg(long)]
    close: bool,
    /// Accept only if no link but the grasp fingertips' penetrates the object deeper than this.
    #[arg(long = "max-penetration", default_value_t = 0.001)]
    max_penetration: f64,
    /// Accept only if no grasp fingertip's own link sinks deeper than this.
    #[arg(long = "max-tip-penetration", default_value_t = 0.003)]
    max_tip_penetration: f64,
    /// Stored configurations each realisation starts from (the table's, then the
    /// next-nearest) until one is executable; 1 is the paper's single realisation.
    #[arg(long, default_value_t = 8)]
    starts: usize,
    /// Stored configurations (the table's answer and the next-nearest) ranked by where their
    /// realisation would start (pads off their contacts, links inside the object) before the
    /// `--starts` best are optimised; 0 tries them in code order.
    #[arg(long, default_value_t = hand_kin::reach::DEFAULT_SCREENING)]
    screen: usize,
    /// Largest reachability residual R a planned grasp may keep [default: 0.4 with `--code
    /// oriented`; 0.15 with `--code paper` or `--heuristic`, where E's bound is 0.05]. The
    /// realisation and the acceptance test decide executability; a looser bound realises more
    /// of the planner's grasps (E-fig13 at quick size: equal or higher success with 0.15 than
    /// 0.05 on every row; see the README).
    #[arg(long = "max-residual")]
    max_residual: Option<f64>,
    /// Restarts allowed per planning attempt.
    #[arg(long, default_value_t = 10)]
    rounds: usize,
    /// Top-down partitioning threshold Tp.
    #[arg(long, default_value_t = 10)]
    tp: usize,
    /// Candidate spacing of the fingertip units as a fraction of the pad radius (0.5: paper C's
    /// subsampling; 0.15 gives spaces as dense as paper E's, six to nine times the units).
    #[arg(long, default_value_t = 0.5)]
    subsample: f64,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Accepted grasps wanted: planning attempts (each its own seeded stream, in parallel
    /// batches) continue until this many are accepted or the budget is spent.
    #[arg(long, default_value_t = 1)]
    grasps: usize,
    /// Time budget for planning, milliseconds (table and object preparation not included). No
    /// attempt starts once it is spent; the attempts running then finish (one per thread).
    #[arg(long = "budget-ms", default_value_t = 30_000)]
    budget_ms: u64,
    /// Also print rejected attempts, each with its reason.
    #[arg(long = "keep-rejected")]
    keep_rejected: bool,
    /// Papers C and E's search (Alg. 4/7 as published): unstable proposals score Qµ = 0 and a
    /// round ends where its walk ends. By default unstable proposals score minus their wrench
    /// hull's distance from the origin, so the search climbs towards force closure, and each
    /// round ends with the best plannable grasp it visited on the units' level.
    #[arg(long = "paper-search")]
    paper_search: bool,
    /// Papers C and E's realisation: no polish stage. By default a realisation that leaves a pad
    /// 2–10 mm off its contact gets one more stage with a tenth of the pad-normal weight
    /// (`hand_kin::realise::RealiseParams::extended`).
    #[arg(long = "no-polish")]
    no_polish: bool,
    /// Write the object and the first accepted grasp's hand (the first attempt when none was
    /// accepted): `.glb` as binary glTF 2.0 (the object mesh, each link's collision meshes as a
    /// named node, contact spheres), any other name as a coloured PLY point set.
    #[arg(long = "out-scene")]
    out_scene: Option<PathBuf>,
}

/// `--code`'s parser: the names of [`CodeKind::ALL`] (listed in the help and in the error).
pub(crate) fn code_parser() -> impl clap::builder::TypedValueParser<Value = CodeKind> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(CodeKind::ALL.map(CodeKind::name)).map(|s| {
        s.parse::<CodeKind>()
            .expect("PossibleValuesParser admits only the codes' names")
    })
}

/// Where a command's reachability table comes from (`grasp plan`, `grasp batch`).
#[derive(Args, Debug)]
pub struct TableArgs {
    /// A reachability cache from `grasp reach-table`; without it the table is read from the
    /// user's cache folder ($XDG_CACHE_HOME/dexgrasp/tables, else ~/.cache/dexgrasp/tables) or
    /// sampled once and stored there.
    #[arg(long)]
    pub table: Option<PathBuf>,
    /// Never read or write the table cache (sample the table in memory).
    #[arg(long = "no-cache")]
    pub no_cache: bool,
    /// Samples when no `--table` is given.
    #[arg(long, default_value_t = 200_000)]
    pub samples: usize,
    /// Seed of the table's sampling when no `--table` is given (its own, so that a new
    /// `--seed` plans anew on the cached table instead of sampling another one).
    #[arg(long = "table-seed", default_value_t = 0)]
    pub table_seed: u64,
}

/// Exit status when fewer grasps than `--grasps` were accepted within the budget.
pub const NOT_ENOUGH: u8 = 3;

pub fn run(a: PlanArgs) -> Result<ExitCode> {
    crate::check_output(
        "--out-scene",
        a.out_scene.as_deref(),
        &[
            a.cloud.as_deref(),
            a.mesh.as_deref(),
            Some(a.urdf.as_path()),
            Some(a.hand.as_path()),
            a.table.table.as_deref(),
        ],
    )?;
    if a.grasps == 0 {
        bail!("invalid option --grasps 0: ask for at least one grasp");
    }
    if a.starts == 0 {
        bail!(
            "invalid option --starts 0: a realisation needs at least one start (1 is the paper's)"
        );
    }
    if a.budget_ms == 0 {
        bail!("invalid option --budget-ms 0: the planner needs some time");
    }
    if a.close && a.heuristic.is_some() {
        bail!(
            "invalid options --close with --heuristic: closing executes from the reachability table's configurations"
        );
    }
    for (name, v) in [
        ("--max-error", a.max_error),
        ("--max-retarget", a.max_retarget),
        ("--max-penetration", a.max_penetration),
        ("--max-tip-penetration", a.max_tip_penetration),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            bail!("invalid option {name} {v}: must be a finite distance ≥ 0");
        }
    }
    let hand = Hand::load(&a.urdf, &a.hand)?;
    let radius = hand.desc().radius;
    let (cloud, _, _) = input_cloud(
        "plan",
        a.cloud.as_deref(),
        a.mesh.as_deref(),
        a.points,
        false,
        12,
        a.seed,
    )?;
    let accept = AcceptParams {
        max_pad_error: a.max_error,
        max_retarget: a.max_retarget,
        max_pad_height: a.max_error,
        max_penetration: a.max_penetration,
        max_tip_penetration: a.max_tip_penetration,
        mu: a.mu,
        ..Default::default()
    };
    let (space, graph) = space_and_graph(&cloud, radius, a.subsample, a.tp, a.seed)?;
    // The learned heuristic answers D Eq. 1's residuals: the paper's defaults.
    let code = match (&a.heuristic, a.code) {
        (Some(_), _) => CodeKind::Paper,
        (None, c) => c.unwrap_or(CodeKind::Oriented),
    };
    let params = PlannerParams {
        mu: a.mu,
        alpha: a.alpha.unwrap_or(code.default_alpha()),
        max_rounds: a.rounds,
        max_residual: a.max_residual.unwrap_or(code.default_max_residual()),
        // Closing moves the contacts to where the fingers touch: C §5.3's two fingertip sizes.
        max_position_error: Some(if a.close { 2.0 * radius } else { a.max_error }),
        ..Default::default()
    };
    let params = if a.paper_search {
        params
    } else {
        params.extended()
    };
    params.validate().context("invalid options")?;
    // The object prepared once: with a mesh, acceptance is judged on its exact surface.
    let mesh = match &a.mesh {
        Some(p) => Some(grasp_mesh::Mesh::load(p)?.0),
        None => None,
    };
    let input = Input {
        cloud: &cloud,
        mesh: mesh.as_ref(),
        space: &space,
        graph: &graph,
        params,
    };
    match &a.heuristic {
        Some(path) => {
            let h = manifold_learn::Heuristic::load(path, &hand)
                .with_context(|| format!("invalid option --heuristic {}", path.display()))?;
            let model = manifold_learn::LearnedHand::new(hand, h)?.with_accept_params(accept)?;
            let hand = model.hand().clone();
            plan_with(&a, &model, &hand, &input)
        }
        None => {
            let th = load_table(
                "plan",
                hand,
                a.table.table.as_deref(),
                (a.table.samples, a.table.table_seed, a.table.no_cache),
                (a.starts, a.screen),
                accept,
            )?
            .with_code(code)?;
            let th = if a.no_polish { th } else { th.with_polish() };
            if a.close {
                plan_with(&a, &hand_kin::reach::Closing(&th), th.hand(), &input)
            } else {
                plan_with(&a, &th, th.hand(), &input)
            }
        }
    }
}

/// What `grasp plan` prepared before choosing the hand model.
struct Input<'a> {
    cloud: &'a hfts::PointCloud,
    mesh: Option<&'a grasp_mesh::Mesh>,
    space: &'a FingertipSpace,
    graph: &'a FingertipHierarchy,
    params: PlannerParams,
}

/// The search, the printed grasps and the scene, with either hand model.
fn plan_with<H>(a: &PlanArgs, model: &H, hand: &Hand, input: &Input) -> Result<ExitCode>
where
    H: HandModel<Config = Vec<f32>, Object = hand_kin::object::ObjectModel> + Sync,
{
    let (cloud, mesh, params) = (input.cloud, input.mesh, input.params);
    let object = match model.prepare_object(cloud, mesh) {
        Ok(o) => o,
        Err(e) if mesh.is_some() => {
            eprintln!("grasp plan: warning: {e}; judging grasps against the sampled cloud instead");
            model.prepare_object(cloud, None)?
        }
        Err(e) => return Err(e.into()),
    };
    let found = hfts::search::search(
        input.space,
        input.graph,
        model,
        &object,
        params,
        &SearchParams {
            wanted: a.grasps,
            budget: Duration::from_millis(a.budget_ms),
            seed: a.seed,
            // The user waits for N grasps, not for the rest of the batch that found them.
            stop_at_wanted: true,
            ..Default::default()
        },
    )?;
    let accepted = found.accepted;
    let attempts: Vec<(usize, &PlanOutcome<Vec<f32>>)> = found
        .attempts
        .iter()
        .map(|t| (t.index, &t.outcome))
        .collect();
    // The scene shows the first accepted grasp, else the first attempt.
    let first = attempts
        .iter()
        .map(|&(_, o)| o)
        .find(|o| o.accepted)
        .or(attempts.first().map(|&(_, o)| o));
    let mut printed = 0usize;
    for &(k, o) in &attempts {
        let take = o.accepted && printed < a.grasps;
        printed += usize::from(take);
        if !(take || (a.keep_rejected && !o.accepted)) {
            continue;
        }
        println!("{}", hand_kin::database::grasp_json(hand, k, o, &params));
    }
    eprintln!(
        "grasp plan: {} of {} grasps accepted in {} attempts, {:.0} ms{}{}",
        accepted.min(a.grasps),
        a.grasps,
        attempts.len(),
        found.elapsed.as_secs_f64() * 1e3,
        found.first_accepted.map_or(String::new(), |t| format!(
            " (first accepted after {:.0} ms)",
            t.as_secs_f64() * 1e3
        )),
        if object.has_mesh() {
            ", judged on the mesh"
        } else {
            ", judged on the cloud"
        }
    );
    if let (Some(path), Some(o)) = (&a.out_scene, first) {
        let q: Vec<f64> = o.realisation.config.iter().map(|&x| x as f64).collect();
        let mut ws = hand.workspace();
        hand.forward(&q, &mut ws)?;
        let glb = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
        if glb {
            let meshes = hand_kin::scene::HandMeshes::load(hand, 24)?;
            let (verts, tris): (Vec<hfts::Vector3>, Vec<[u32; 3]>) = match mesh {
                Some(m) => {
                    let t = m.transform();
                    (
                        m.vertices().iter().map(|v| t.to_input(v)).collect(),
                        m.faces().to_vec(),
                    )
                }
                None => (cloud.points().to_vec(), Vec::new()),
            };
            hand_kin::glb::GraspScene {
                object: (&verts, &tris),
                hand,
                meshes: &meshes,
                ws: &ws,
                pose: &o.realisation.pose,
                contacts: &o.contacts,
                marker_radius: 0.004,
            }
            .write(path)?;
        } else {
            write_ply_scene(path, hand, &ws, o, cloud)?;
        }
        eprintln!("grasp plan: wrote {}", path.display());
    }
    Ok(if accepted >= a.grasps {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(NOT_ENOUGH)
    })
}

/// The hand's table: `table` if given, else the user's cache (built once with a progress bar;
/// `no_cache` samples it in memory), with `starts` realisation starts ranked among `screen`
/// stored configurations, and `accept`.
pub(crate) fn load_table(
    command: &str,
    hand: Hand,
    table: Option<&std::path::Path>,
    (samples, seed, no_cache): (usize, u64, bool),
    (starts, screen): (usize, usize),
    accept: AcceptParams,
) -> Result<TableHand> {
    let th = match table {
        Some(p) => TableHand::load(hand, p)?,
        None => {
            let params = TableParams {
                samples,
                seed,
                ..Default::default()
            };
            let dir = if no_cache {
                None
            } else {
                hand_kin::reach::default_cache_dir()
            };
            let pb = indicatif::ProgressBar::new(samples as u64).with_style(
                indicatif::ProgressStyle::with_template(&format!(
                    "grasp {command}: sampling the reachability table {{bar:40}} {{pos}}/{{len}} ({{eta}})"
                ))
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            pb.set_draw_target(indicatif::ProgressDrawTarget::hidden());
            let (th, src) = TableHand::load_or_build(hand, &params, dir.as_deref(), || {
                if pb.is_hidden() {
                    pb.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                }
                pb.inc(1)
            })?;
            pb.finish_and_clear();
            match src {
                TableSource::Cache(f) => eprintln!("grasp {command}: table from {}", f.display()),
                TableSource::Built(Some(f), _) => {
                    eprintln!(
                        "grasp {command}: table sampled and cached in {}",
                        f.display()
                    )
                }
                TableSource::Built(None, Some(why)) => {
                    eprintln!("grasp {command}: warning: table not cached: {why}")
                }
                TableSource::Built(None, None) => {}
            }
            th
        }
    };
    Ok(th
        .with_alternatives(starts)
        .with_screening(screen)
        .with_accept_params(accept)?)
}

/// The fingertip space of `cloud` for pads of `radius` (candidates `subsample` × `radius`
/// apart) and its top-down hierarchy (`tp`, `seed`).
pub(crate) fn space_and_graph(
    cloud: &hfts::PointCloud,
    radius: f64,
    subsample: f64,
    tp: usize,
    seed: u64,
) -> Result<(FingertipSpace, FingertipHierarchy)> {
    let space = FingertipSpace::extract(
        cloud,
        &UnitParams {
            radius,
            subsample,
            ..Default::default()
        },
    )?;
    let graph = FingertipHierarchy::build(
        &space,
        &HierarchyParams {
            builder: hfts::Builder::TopDown { tp },
            seed,
            ..Default::default()
        },
    )?;
    Ok((space, graph))
}

/// The object's points, the hand's shape points coloured by link and contact spheres, as PLY.
fn write_ply_scene(
    path: &std::path::Path,
    hand: &Hand,
    ws: &hand_kin::model::Workspace,
    o: &PlanOutcome<Vec<f32>>,
    cloud: &hfts::PointCloud,
) -> Result<()> {
    let hp = hand_kin::scene::hand_points(hand, ws, &o.realisation.pose, 0.003);
    let mut pts: Vec<hfts::Vector3> = cloud.points().to_vec();
    let mut colours = vec![[190u8, 190, 190]; pts.len()];
    for (p, l) in hp {
        pts.push(p);
        colours.push(hfts::scene::palette(l));
    }
    for c in &o.contacts {
        for k in 0..200 {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / 200.0;
            let rr = (1.0 - z * z).sqrt();
            let t = k as f64 * 2.399_963_229_728_653;
            pts.push(c + hfts::Vector3::new(rr * t.cos(), rr * t.sin(), z) * 0.004);
            colours.push([230, 20, 20]);
        }
    }
    hfts::cloud::write_points_ply(path, &pts, None, &colours, &[])?;
    Ok(())
}
