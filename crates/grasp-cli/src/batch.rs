//! `grasp batch`: a grasp database over a folder of objects with one hand, one result file per
//! object, deterministic sharding for job arrays (SLURM, Kubernetes Jobs), resumable.
//!
//! Result file `OUT/<stem>.jsonl` (schema `dexgrasp.batch.v1`): a header line
//! `{"schema", "tool_version", "object", "hand", "seed", "grasps", "attempts"}`, one line per
//! accepted grasp (the same object `grasp plan` prints), and a last line
//! `{"done": true, "accepted", "attempts", "elapsed_ms"}` — or `{"done": true, "error"}` when the
//! object cannot be read or planned on. A file is written as `<stem>.jsonl.partial` and renamed
//! when complete, so a complete file is skipped by a re-run and an interrupted one is redone.
//!
//! Determinism: object `i` (in file-name order) belongs to shard `i mod n`; its seed is the
//! `--seed` mixed with a hash of its file name, and planning stops after `--attempts` attempts
//! (no time budget by default), so the grasps do not depend on the sharding, the thread count
//! or the machine's speed.

use crate::plan::{TableArgs, load_table};
use anyhow::{Context, Result};
use clap::Args;
use hand_kin::Hand;
use hand_kin::database::{self, DatabaseParams, ObjectStatus};
use hand_kin::realise::AcceptParams;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Args, Debug)]
pub struct BatchArgs {
    /// Folder of object meshes (.obj, .stl, .ply; in metres), taken in file-name order.
    #[arg(long)]
    objects: PathBuf,
    /// The hand's URDF.
    #[arg(long)]
    urdf: PathBuf,
    /// Its description.
    #[arg(long)]
    hand: PathBuf,
    /// Output folder: one `<object>.jsonl` per object.
    #[arg(long)]
    out: PathBuf,
    /// This job's part, `i/n` (0 ≤ i < n): objects whose index mod n is i.
    #[arg(long, default_value = "0/1")]
    shard: String,
    #[command(flatten)]
    table: TableArgs,
    /// Accepted grasps wanted per object.
    #[arg(long, default_value_t = 4)]
    grasps: usize,
    /// Planning attempts per object at most (the deterministic bound).
    #[arg(long, default_value_t = 24)]
    attempts: usize,
    /// Optional time budget per object, milliseconds (makes results depend on speed).
    #[arg(long = "budget-ms")]
    budget_ms: Option<u64>,
    /// Points sampled from each mesh.
    #[arg(long, default_value_t = 30_000)]
    points: usize,
    /// Friction coefficient µ.
    #[arg(long, default_value_t = 0.5)]
    mu: f64,
    /// The contact code the reachability table is queried with (as `grasp plan --code`).
    #[arg(long, value_parser = crate::plan::code_parser(), default_value = "oriented")]
    code: hand_kin::reach::CodeKind,
    /// α of θ = Q − αR [default: the code's, as `grasp plan`].
    #[arg(long)]
    alpha: Option<f64>,
    /// Largest reachability residual a planned grasp may keep [default: the code's, as
    /// `grasp plan`].
    #[arg(long = "max-residual")]
    max_residual: Option<f64>,
    /// Stored configurations each realisation starts from.
    #[arg(long, default_value_t = 8)]
    starts: usize,
    /// Stored configurations ranked by their start cost before the `--starts` best are
    /// optimised (as `grasp plan --screen`).
    #[arg(long, default_value_t = hand_kin::reach::DEFAULT_SCREENING)]
    screen: usize,
    /// Top-down partitioning threshold Tp.
    #[arg(long, default_value_t = 10)]
    tp: usize,
    /// Base seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

pub fn run(a: BatchArgs) -> Result<ExitCode> {
    let (shard, shards) = database::parse_shard(&a.shard).context("invalid option --shard")?;
    let code = a.code;
    let base = DatabaseParams::for_code(code);
    let params = DatabaseParams {
        grasps: a.grasps,
        attempts: a.attempts,
        budget: a.budget_ms.map(Duration::from_millis),
        points: a.points,
        tp: a.tp,
        mu: a.mu,
        max_residual: a.max_residual.unwrap_or(base.max_residual),
        alpha: a.alpha.unwrap_or(base.alpha),
        seed: a.seed,
    };
    params.validate().context("invalid options")?;
    let objects = database::list_objects(&a.objects)?;
    // The output folder must be writable before any planning starts.
    database::prepare_output(&a.out, &a.objects)?;
    let mine: Vec<&PathBuf> = objects
        .iter()
        .enumerate()
        .filter(|(i, _)| i % shards == shard)
        .map(|(_, p)| p)
        .collect();
    let hand = Hand::load(&a.urdf, &a.hand)?;
    let th = load_table(
        "batch",
        hand,
        a.table.table.as_deref(),
        (a.table.samples, a.table.table_seed, a.table.no_cache),
        (a.starts, a.screen),
        AcceptParams {
            mu: a.mu,
            ..Default::default()
        },
    )?
    .with_code(code)?
    .with_polish();
    let pb = indicatif::ProgressBar::new(mine.len() as u64).with_style(
        indicatif::ProgressStyle::with_template(
            "grasp batch: {bar:40} {pos}/{len} objects ({eta}) {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut rows = Vec::new();
    for path in mine {
        pb.set_message(
            path.file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
        );
        let r = database::plan_to_file(&th, th.hand(), path, &a.out, &params)?;
        if let ObjectStatus::Failed(e) = &r.status {
            pb.suspend(|| eprintln!("grasp batch: {e}"));
        }
        rows.push(r);
        pb.inc(1);
    }
    pb.finish_and_clear();
    let errors = rows
        .iter()
        .filter(|r| matches!(r.status, ObjectStatus::Failed(_)))
        .count();
    eprintln!(
        "grasp batch: shard {shard}/{shards}: {} objects ({} skipped as complete, {errors} errors)",
        rows.len(),
        rows.iter()
            .filter(|r| r.status == ObjectStatus::Skipped)
            .count()
    );
    eprintln!(
        "{:<28} {:>8} {:>8} {:>9}  status",
        "object", "accepted", "attempts", "ms"
    );
    for r in &rows {
        let (accepted, attempts, status) = match &r.status {
            ObjectStatus::Skipped => (0, 0, "skipped (complete)".to_string()),
            ObjectStatus::Planned { accepted, attempts } if *accepted >= a.grasps => {
                (*accepted, *attempts, "ok".into())
            }
            ObjectStatus::Planned { accepted, attempts } => {
                (*accepted, *attempts, format!("{accepted} of {}", a.grasps))
            }
            ObjectStatus::Failed(_) => (0, 0, "error".into()),
        };
        eprintln!(
            "{:<28} {:>8} {:>8} {:>9.0}  {}",
            r.object,
            accepted,
            attempts,
            r.elapsed.as_secs_f64() * 1e3,
            status
        );
    }
    Ok(if errors > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
