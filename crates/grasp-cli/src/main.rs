//! `grasp`: the command-line front of the dexgrasp toolkit.
//!
//! ```text
//! grasp [--threads N] quality [FILE] [--mu 0.5] [--edges 8] [--torque-scale 1] [--sensitivity a,b,n] [--fields q,…]
//! grasp mesh-plan --mesh FILE [--contacts 3] [--reach 0.5] [--mu 1] [--levels 4] [--seed S] [--runs N] [--out-scene F]
//! grasp fingertip-space (--cloud FILE | --mesh FILE) [--radius R] [--criterion variance|curvature] [--tp N] [--out-scene F]
//! grasp hand-info --urdf FILE --hand FILE.ron
//! grasp fk --urdf FILE [--hand FILE.ron] --joints JSON
//! grasp reach-table --urdf FILE --hand FILE.ron --samples N --out FILE [--seed S]
//! grasp plan (--cloud FILE | --mesh FILE) --urdf FILE --hand FILE.ron [--table FILE] [--mu] [--seed S] [--grasps N]
//! grasp batch --objects DIR --urdf FILE --hand FILE.ron --out DIR [--shard i/n] [--grasps N] [--attempts N]
//! grasp manifold evolve --urdf FILE --hand FILE.ron --objects DIR --generations N --state DIR [--samples N]
//! grasp plan … --heuristic STATE/heuristic.json
//! grasp adapt --urdf FILE --hand FILE.ron --mesh FILE --scenario fill|shake [--method none|baseline|hfts] [--seed S] --out DIR
//! ```

mod adapt;
mod batch;
mod fingertip_space;
mod hand_cmds;
mod manifold;
mod mesh_plan;
mod plan;
mod quality;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "grasp",
    version,
    about = "Dexterous grasping toolkit (Hang 2016) on the command line"
)]
struct Cli {
    /// Worker threads for the parallel parts (`grasp quality`'s lines, table building, the
    /// planner's streams); all cores by default. Results do not depend on it.
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Ferrari–Canny L1 quality, force closure and friction sensitivity of grasps given as JSON Lines.
    #[command(allow_negative_numbers = true)]
    Quality(quality::QualityArgs),
    /// Multilevel contact optimisation on a triangle mesh (Paper B): one JSON object per run.
    #[command(name = "mesh-plan", allow_negative_numbers = true)]
    MeshPlan(mesh_plan::MeshPlanArgs),
    /// Fingertip units and their hierarchy on a point cloud or mesh (Papers C, E), as JSON.
    #[command(name = "fingertip-space", allow_negative_numbers = true)]
    FingertipSpace(fingertip_space::FingertipSpaceArgs),
    /// A hand's DOFs, limits, fingertips, couplings and sampled fingertip workspace, as JSON.
    #[command(name = "hand-info")]
    HandInfo(hand_cmds::HandInfoArgs),
    /// Builds a hand's reachability table (parallel, with a progress bar) and writes its cache.
    #[command(name = "reach-table")]
    ReachTable(hand_cmds::ReachTableArgs),
    /// HFTS grasp planning with a URDF hand on a cloud or mesh: one JSON object per grasp.
    #[command(allow_negative_numbers = true)]
    Plan(plan::PlanArgs),
    /// A grasp database: plan with one hand on every mesh of a folder, one result file per
    /// object, sharded (`--shard i/n`) and resumable.
    Batch(batch::BatchArgs),
    /// Paper D's learned grasping manifold: `grasp manifold evolve`.
    Manifold(manifold::ManifoldArgs),
    /// One simulated trial of Paper E's in-hand adaptation (fill or shake): series.csv,
    /// plot.svg, verdict.json.
    #[command(allow_negative_numbers = true)]
    Adapt(adapt::AdaptArgs),
    /// Forward kinematics of every link (and fingertip) for given joint values, as JSON.
    #[command(allow_negative_numbers = true)]
    Fk(hand_cmds::FkArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(n) = cli.threads {
        if n == 0 {
            eprintln!("grasp: error: invalid option --threads 0: use at least one thread");
            return ExitCode::from(2);
        }
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
        {
            eprintln!("grasp: error: cannot start {n} threads: {e}");
            return ExitCode::from(2);
        }
    }
    let result = match cli.command {
        Command::Quality(args) => quality::run(args),
        Command::MeshPlan(args) => mesh_plan::run(args),
        Command::FingertipSpace(args) => fingertip_space::run(args),
        Command::HandInfo(args) => hand_cmds::hand_info(args),
        Command::Fk(args) => hand_cmds::fk(args),
        Command::ReachTable(args) => hand_cmds::reach_table(args),
        Command::Plan(args) => plan::run(args),
        Command::Batch(args) => batch::run(args),
        Command::Manifold(args) => manifold::run(args),
        Command::Adapt(args) => adapt::run(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("grasp: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// Refuses, before any work, an output file that cannot be written because its folder does not
/// exist, or that is one of the command's inputs (`--out-scene` pointed at the mesh would
/// overwrite it).
pub fn check_output(
    option: &str,
    out: Option<&std::path::Path>,
    inputs: &[Option<&std::path::Path>],
) -> anyhow::Result<()> {
    let Some(out) = out else { return Ok(()) };
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        anyhow::bail!(
            "invalid option {option} {}: the folder {} does not exist",
            out.display(),
            dir.display()
        );
    }
    let Ok(o) = out.canonicalize() else {
        return Ok(()); // does not exist yet: cannot be an input
    };
    for i in inputs.iter().flatten() {
        if i.canonicalize().is_ok_and(|c| c == o) {
            anyhow::bail!(
                "invalid option {option} {}: it is an input of this command and would be overwritten",
                out.display()
            );
        }
    }
    Ok(())
}
