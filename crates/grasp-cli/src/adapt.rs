//! `grasp adapt`: one simulated trial of Paper E's in-hand adaptation — plan a grasp with the
//! hand on the mesh, train (or load) the stability model Θ, fill or shake, write the time
//! series, a plot and the verdict.

use adapt_ctl::body::{Collision, ObjectBody};
use adapt_ctl::gait::GaitSettings;
use adapt_ctl::plan::paper_order;
use adapt_ctl::session::{Progress, SessionParams, run_session};
use adapt_ctl::sim::SimParams;
use adapt_ctl::stability::StabilityModel;
use adapt_ctl::trial::{Method, Scenario, ShakeAxis, series_csv};
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use hand_kin::Hand;
use hand_kin::realise::AcceptParams;
use hfts::gaiting::GaitScope;
use plotters::prelude::*;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Clone, Copy, ValueEnum, Debug)]
pub enum ScenarioArg {
    /// Fill the object until the grasp fails (E-fig15).
    Fill,
    /// Shake the hand 2 → 8 m/s² (E-fig20).
    Shake,
}

#[derive(Clone, Copy, ValueEnum, Debug)]
pub enum AxisArg {
    Horizontal,
    Vertical,
}

#[derive(Clone, Copy, ValueEnum, Debug)]
pub enum GaitScopeArg {
    /// Paper E's: the moving fingertip's siblings and cousins (Λ_Φ).
    Paper,
    /// Breadth-first through the whole hierarchy G_Φ.
    Hierarchy,
    /// The exact best unit within the residual bound over the whole object, best-first.
    BestFirst,
}

#[derive(Clone, Copy, ValueEnum, Debug)]
pub enum MethodArg {
    /// Fixed stiffness, no gaiting.
    None,
    /// Stiffness adaptation and gaiting without the object's shape (Paper E's reference 32).
    Baseline,
    /// Stiffness adaptation and HFTS gaiting (Paper E).
    Hfts,
}

/// `grasp adapt`.
#[derive(Args)]
pub struct AdaptArgs {
    /// The hand's URDF.
    #[arg(long)]
    urdf: PathBuf,
    /// Its description (three grasp fingertips, one the thumb).
    #[arg(long)]
    hand: PathBuf,
    /// The object's mesh (metres).
    #[arg(long)]
    mesh: PathBuf,
    /// What happens to the grasped object.
    #[arg(long, value_enum)]
    scenario: ScenarioArg,
    /// Shaking direction.
    #[arg(long, value_enum, default_value = "horizontal")]
    axis: AxisArg,
    /// Added load for shaking, g.
    #[arg(long = "load-g", default_value_t = 20.0)]
    load_g: f64,
    /// Adaptation.
    #[arg(long, value_enum, default_value = "hfts")]
    method: MethodArg,
    /// Where HFTS gaiting (Alg. 8) looks for the moving fingertip's new unit.
    #[arg(long = "gait-scope", value_enum, default_value = "paper")]
    gait_scope: GaitScopeArg,
    /// The object's empty weight, g (sets the density over the mesh's volume).
    #[arg(long = "weight-g", conflicts_with = "density")]
    weight_g: Option<f64>,
    /// The object's density, kg/m³.
    #[arg(long)]
    density: Option<f64>,
    /// A stability model from an earlier run's `model.json`; without it Θ is trained on
    /// simulated fills of grasps on this mesh.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Simulated training trials when no `--model` is given.
    #[arg(long = "train-trials", default_value_t = 48)]
    train_trials: usize,
    /// Planner runs for the initial grasp (the best that holds is used).
    #[arg(long, default_value_t = 16)]
    runs: usize,
    /// Candidate spacing of the fingertip units in pad radii (0.5: paper C's subsampling; 0.15:
    /// paper E's density, as the report's Paper E section uses, with a larger table and more
    /// planner runs).
    #[arg(long, default_value_t = 0.5)]
    subsample: f64,
    /// Seed of everything random.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output folder: series.csv, plot.svg, verdict.json, model.json.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    table: crate::plan::TableArgs,
}

pub fn run(a: AdaptArgs) -> Result<ExitCode> {
    if !(a.load_g.is_finite() && a.load_g >= 0.0) {
        bail!("--load-g must be finite and ≥ 0");
    }
    // The object first: a mesh without volume fails before any table is sampled.
    let (mesh, _) =
        grasp_mesh::Mesh::load(&a.mesh).with_context(|| format!("loading {}", a.mesh.display()))?;
    let body = match (a.weight_g, a.density) {
        (Some(w), None) => ObjectBody::with_mass(&mesh, w * 1e-3, Collision::default())?,
        (None, Some(d)) => ObjectBody::from_mesh(&mesh, d, Collision::default())?,
        _ => bail!("give the object's --weight-g or --density"),
    };
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let hand =
        Hand::load(&a.urdf, &a.hand).with_context(|| format!("loading {}", a.urdf.display()))?;
    let desc = hand.desc().clone();
    // A description without the paper's fingers fails before the table is sampled.
    paper_order(&desc)?;
    let sim = SimParams {
        tip_radius: desc.radius,
        ..Default::default()
    };
    let th = crate::plan::load_table(
        "adapt",
        hand,
        a.table.table.as_deref(),
        (a.table.samples, a.table.table_seed, a.table.no_cache),
        (8, hand_kin::reach::DEFAULT_SCREENING),
        AcceptParams {
            mu: sim.friction,
            ..Default::default()
        },
    )?;
    let model = match &a.model {
        Some(p) => Some(
            StabilityModel::from_json(
                &std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?,
            )
            .with_context(|| format!("{} is not a stability model", p.display()))?,
        ),
        None => None,
    };
    let scenario = match a.scenario {
        ScenarioArg::Fill => Scenario::fill(),
        ScenarioArg::Shake => Scenario::shake(
            match a.axis {
                AxisArg::Horizontal => ShakeAxis::Horizontal,
                AxisArg::Vertical => ShakeAxis::Vertical,
            },
            a.load_g * 1e-3,
        ),
    };
    let method = match a.method {
        MethodArg::None => Method::None,
        MethodArg::Baseline => Method::Baseline,
        MethodArg::Hfts => Method::Hfts,
    };
    let params = SessionParams {
        runs: a.runs.max(1),
        train_trials: a.train_trials,
        subsample: a.subsample,
        seed: a.seed,
        sim,
        gait: GaitSettings {
            scope: match a.gait_scope {
                GaitScopeArg::Paper => GaitScope::Paper,
                GaitScopeArg::Hierarchy => GaitScope::Hierarchy,
                GaitScopeArg::BestFirst => GaitScope::BestFirst,
            },
            ..GaitSettings::default()
        },
        ..SessionParams::new(scenario, method, desc.radius)
    };
    let train_pb = if model.is_some() {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(a.train_trials as u64).with_message("training Θ")
    };
    let sim_pb = indicatif::ProgressBar::new(1000).with_message("simulating");
    let session = run_session(
        &th,
        &mesh,
        &body,
        model,
        &params,
        &Progress {
            trained: &|| train_pb.inc(1),
            simulated: &|t, end| {
                train_pb.finish_and_clear();
                sim_pb.set_position((t / end * 1000.0) as u64)
            },
        },
    )?;
    sim_pb.finish_and_clear();
    if let Some(t) = &session.training {
        eprintln!(
            "grasp adapt: Θ from {} simulated trials ({} stable / {} unstable states), AUC {:.3}",
            t.trials, t.stable, t.unstable, t.roc.auc
        );
    }
    let (model, grasp, res) = (&session.model, &session.grasp, &session.result);
    std::fs::write(a.out.join("model.json"), model.to_json())?;
    std::fs::write(a.out.join("series.csv"), series_csv(&res.series))?;
    plot(&a.out.join("plot.svg"), res, model.threshold())?;
    let verdict = json!({
        "object": body.name(),
        "object_mass_g": body.mass() * 1e3,
        "scenario": format!("{:?}", params.scenario),
        "method": method.label(),
        "gait_scope": format!("{:?}", params.gait.scope),
        "outcome": format!("{:?}", res.outcome),
        "end_time_s": res.end_time,
        "held_weight_g": (res.object_mass + res.added_mass) * 1e3,
        "added_mass_g": res.added_mass * 1e3,
        "max_accel_ms2": res.max_accel,
        "static_capacity_n": res.static_capacity,
        "gaits": res.gaits.len(),
        "adapting_steps": res.adapting_steps,
        "assess_us": res.assess_us,
        "contacts": grasp.contacts.iter().map(|c| [c.x, c.y, c.z]).collect::<Vec<_>>(),
        "seed": a.seed,
        "tactile": "simulated",
    });
    std::fs::write(
        a.out.join("verdict.json"),
        serde_json::to_string_pretty(&verdict)?,
    )?;
    println!("{}", serde_json::to_string(&verdict)?);
    Ok(ExitCode::SUCCESS)
}

fn plot(path: &Path, r: &adapt_ctl::trial::TrialResult, threshold: f64) -> Result<()> {
    let e = |x: DrawingAreaErrorKind<std::io::Error>| anyhow::anyhow!("plot: {x:?}");
    let root = SVGBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let (top, bottom) = root.split_vertically(300);
    let tmax = r.end_time.max(0.1);
    let kn: Vec<(f64, f64)> = r
        .series
        .iter()
        .map(|s| (s.t, s.stiffness.iter().map(|k| k * k).sum::<f64>().sqrt()))
        .collect();
    let kmax = kn.iter().map(|p| p.1).fold(1.0, f64::max) * 1.1;
    let mut c = ChartBuilder::on(&top)
        .caption("grasp stiffness ‖K‖ (gaits: red)", ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..tmax, 0.0..kmax)
        .map_err(e)?;
    c.configure_mesh()
        .x_desc("time (s)")
        .y_desc("‖K‖")
        .draw()
        .map_err(e)?;
    c.draw_series(LineSeries::new(kn, &BLUE)).map_err(e)?;
    for g in &r.gaits {
        c.draw_series(LineSeries::new([(g.t, 0.0), (g.t, kmax)], RED.mix(0.4)))
            .map_err(e)?;
    }
    let ll: Vec<(f64, f64)> = r
        .series
        .iter()
        .filter_map(|s| s.log_likelihood.map(|l| (s.t, l.max(-200.0))))
        .collect();
    let lo = ll.iter().map(|p| p.1).fold(threshold, f64::min) - 5.0;
    let hi = ll.iter().map(|p| p.1).fold(threshold, f64::max) + 5.0;
    let mut c = ChartBuilder::on(&bottom)
        .caption(
            "ln p(g | Θ) and the threshold (simulated tactile readings)",
            ("sans-serif", 16),
        )
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..tmax, lo..hi)
        .map_err(e)?;
    c.configure_mesh()
        .x_desc("time (s)")
        .y_desc("ln p")
        .draw()
        .map_err(e)?;
    c.draw_series(LineSeries::new(ll, &GREEN)).map_err(e)?;
    c.draw_series(LineSeries::new(
        [(0.0, threshold), (tmax, threshold)],
        &BLACK,
    ))
    .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}
