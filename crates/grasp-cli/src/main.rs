//! `grasp`: the command-line front of the dexgrasp toolkit.
//!
//! ```text
//! grasp quality [FILE] [--mu 0.5] [--edges 8] [--torque-scale 1] [--sensitivity a,b,n]
//! ```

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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Quality(args) => quality::run(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("grasp: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
