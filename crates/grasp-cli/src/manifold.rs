//! `grasp manifold evolve`: Paper D's evolving grasping manifold for a URDF hand on a folder of
//! objects, resumable from its state folder.

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand, ValueEnum};
use hand_kin::Hand;
use manifold_learn::dream::DreamParams;
use manifold_learn::evolve::{Evolution, EvolveParams};
use manifold_learn::memory::Memory;
use serde_json::json;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// `grasp manifold …`.
#[derive(Args)]
pub struct ManifoldArgs {
    #[command(subcommand)]
    command: ManifoldCommand,
}

#[derive(Subcommand)]
enum ManifoldCommand {
    /// Evolve the grasping manifold (D's Alg. 5) on the objects of a folder: each generation
    /// plans with the current heuristic until `--per-object` grasps per object are executed,
    /// dreams, retrains the heuristic and saves the state. Rerun with the same `--state` to
    /// continue; an interrupted run resumes at its last complete generation.
    Evolve(EvolveArgs),
}

#[derive(Clone, Copy, ValueEnum)]
enum Speed {
    Balanced,
    Aggressive,
    Conservative,
}

#[derive(Args)]
pub struct EvolveArgs {
    /// The hand's URDF.
    #[arg(long)]
    urdf: PathBuf,
    /// Its description (three grasp fingertips).
    #[arg(long)]
    hand: PathBuf,
    /// Folder of training meshes (.obj, .stl, .ply; metres).
    #[arg(long)]
    objects: PathBuf,
    /// Generations the state should reach (already completed ones are not redone).
    #[arg(long)]
    generations: usize,
    /// State folder: `memory.json` (the manifold and history), `heuristic.json` (R, for
    /// `grasp plan --heuristic`), `log.jsonl` (one line per generation).
    #[arg(long)]
    state: PathBuf,
    /// `N_i`: manifold samples.
    #[arg(long, default_value_t = 100_000)]
    samples: usize,
    /// Experiences per object and generation (D: 20).
    #[arg(long = "per-object", default_value_t = 20)]
    per_object: usize,
    /// Planning attempts per object and generation at most.
    #[arg(long = "max-attempts", default_value_t = 200)]
    max_attempts: usize,
    /// Evolution speed (D Fig. 4: β = 1, 1.5, 0.5).
    #[arg(long, value_enum, default_value_t = Speed::Balanced)]
    speed: Speed,
    /// Points sampled per object.
    #[arg(long, default_value_t = 30_000)]
    points: usize,
    /// Seed (the same seed and state give the same evolution on any thread count).
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

pub fn run(a: ManifoldArgs) -> Result<ExitCode> {
    match a.command {
        ManifoldCommand::Evolve(e) => evolve(e),
    }
}

fn meshes(dir: &Path) -> Result<Vec<(String, grasp_mesh::Mesh)>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("invalid option --objects {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| ["obj", "stl", "ply"].contains(&e.to_ascii_lowercase().as_str()))
        })
        .collect();
    paths.sort();
    if paths.is_empty() {
        bail!(
            "invalid option --objects {}: no .obj, .stl or .ply meshes there",
            dir.display()
        );
    }
    paths
        .iter()
        .map(|p| {
            let (m, _) = grasp_mesh::Mesh::load(p)?;
            let name = p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            Ok((name, m))
        })
        .collect()
}

fn evolve(a: EvolveArgs) -> Result<ExitCode> {
    if a.generations == 0 {
        bail!("invalid option --generations 0: evolve at least one generation");
    }
    if a.samples == 0 || a.per_object == 0 || a.max_attempts == 0 || a.points == 0 {
        bail!("invalid options: --samples, --per-object, --max-attempts and --points must be ≥ 1");
    }
    let hand = Hand::load(&a.urdf, &a.hand)?;
    let objects = meshes(&a.objects)?;
    std::fs::create_dir_all(&a.state)
        .with_context(|| format!("invalid option --state {}", a.state.display()))?;
    let mem_path = a.state.join("memory.json");
    let mut params = EvolveParams {
        per_object: a.per_object,
        max_attempts: a.max_attempts,
        ..EvolveParams::default()
    };
    params.dream = DreamParams {
        samples: a.samples,
        seed: a.seed,
        ..match a.speed {
            Speed::Balanced => DreamParams::balanced(),
            Speed::Aggressive => DreamParams::aggressive(),
            Speed::Conservative => DreamParams::conservative(),
        }
    };
    params.plan.points = a.points;
    params.plan.seed = a.seed;
    params.forest.seed = a.seed;
    let mut evo = if mem_path.exists() {
        let m = Memory::load(&mem_path, &hand)?;
        eprintln!(
            "grasp manifold: resuming at generation {} from {}",
            m.generation(),
            mem_path.display()
        );
        Evolution::resume(hand, m, params)?
    } else {
        eprintln!(
            "grasp manifold: bootstrapping {} collision-free configurations",
            a.samples
        );
        Evolution::start(hand, params)?
    };
    let prepared = objects
        .iter()
        .map(|(n, m)| evo.prepare(n, m).with_context(|| format!("object {n}")))
        .collect::<Result<Vec<_>>>()?;
    let start = evo.memory().generation();
    let todo = a.generations.saturating_sub(start);
    let pb = indicatif::ProgressBar::new(todo as u64).with_style(
        indicatif::ProgressStyle::with_template(
            "grasp manifold: {bar:40} {pos}/{len} generations ({eta}) {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(a.state.join("log.jsonl"))
        .context("cannot open the state's log.jsonl")?;
    for _ in 0..todo {
        let g = evo.memory().generation() + 1;
        let trials = evo.gather(&prepared, a.seed.wrapping_add(g as u64))?;
        let per: Vec<serde_json::Value> = prepared
            .iter()
            .zip(&trials)
            .map(|(o, t)| {
                json!({
                    "object": o.name,
                    "attempts": t.len(),
                    "executed": t.iter().filter(|t| t.accepted).count(),
                })
            })
            .collect();
        let line = if evo.memory().experiences.is_empty() {
            json!({"generation": g, "objects": per, "dreamt": false,
                   "note": "no grasp executed: the manifold is unchanged"})
        } else {
            let d = evo.dream()?;
            pb.set_message(format!(
                "|S_n| = {}, m = {}",
                d.record.new_samples, d.record.components
            ));
            json!({"generation": g, "objects": per, "dreamt": true, "record": d.record})
        };
        evo.hand()
            .heuristic()
            .save(&a.state.join("heuristic.json"), evo.hand().hand())?;
        evo.memory().save(&mem_path, evo.hand().hand())?;
        writeln!(log, "{line}")?;
        pb.inc(1);
    }
    pb.finish_and_clear();
    if !a.state.join("heuristic.json").exists() {
        evo.hand()
            .heuristic()
            .save(&a.state.join("heuristic.json"), evo.hand().hand())?;
        evo.memory().save(&mem_path, evo.hand().hand())?;
    }
    let m = evo.memory();
    println!(
        "{}",
        json!({
            "generation": m.generation(),
            "manifold_samples": m.manifold.len(),
            "history": m.history,
            "state": a.state,
        })
    );
    eprintln!(
        "grasp manifold: {} generation(s) now, state in {}",
        m.generation(),
        a.state.display()
    );
    Ok(ExitCode::SUCCESS)
}
