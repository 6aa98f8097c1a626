//! `grasp`: the command-line front of the dexgrasp toolkit.
//!
//! ```text
//! grasp quality [FILE] [--mu 0.5] [--edges 8] [--torque-scale 1] [--sensitivity a,b,n]
//! grasp mesh-plan --mesh FILE [--contacts 3] [--reach 0.5] [--mu 1] [--levels 4] [--seed S] [--runs N] [--out-scene F]
//! ```

mod mesh_plan;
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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Quality(args) => quality::run(args),
        Command::MeshPlan(args) => mesh_plan::run(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("grasp: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
