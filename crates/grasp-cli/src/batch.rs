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

use crate::plan::{TableArgs, grasp_json, load_table};
use anyhow::{Context, Result, bail};
use clap::Args;
use hand_kin::Hand;
use hand_kin::reach::{MeshPlan, TableHand};
use hand_kin::realise::AcceptParams;
use hfts::planner::PlannerParams;
use hfts::search::SearchParams;
use serde_json::json;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// The result files' schema name.
pub const SCHEMA: &str = "dexgrasp.batch.v1";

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
    /// Largest reachability residual a planned grasp may keep.
    #[arg(long = "max-residual", default_value_t = 0.15)]
    max_residual: f64,
    /// Stored configurations each realisation starts from.
    #[arg(long, default_value_t = 8)]
    starts: usize,
    /// Top-down partitioning threshold Tp.
    #[arg(long, default_value_t = 10)]
    tp: usize,
    /// Base seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// `i/n` with `0 ≤ i < n`.
fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let bad = || {
        anyhow::anyhow!(
            "invalid option --shard {s:?}: expected i/n with 0 ≤ i < n (e.g. 0/4 … 3/4)"
        )
    };
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

/// FNV-1a of a file name: the per-object seed, independent of the sharding.
fn name_hash(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Whether `path` is a complete result file (its last line says `done`).
fn complete(path: &Path) -> bool {
    std::fs::read_to_string(path).is_ok_and(|t| {
        t.lines()
            .last()
            .and_then(|l| serde_json::from_str::<serde_json::Value>(l).ok())
            .is_some_and(|v| v["done"] == true)
    })
}

/// One object's row of the summary.
struct Row {
    object: String,
    status: String,
    accepted: usize,
    attempts: usize,
    ms: f64,
}

pub fn run(a: BatchArgs) -> Result<ExitCode> {
    let (shard, shards) = parse_shard(&a.shard)?;
    if a.grasps == 0 {
        bail!("invalid option --grasps 0: ask for at least one grasp");
    }
    if a.attempts == 0 {
        bail!("invalid option --attempts 0: plan at least once per object");
    }
    if a.budget_ms == Some(0) {
        bail!("invalid option --budget-ms 0: the planner needs some time");
    }
    if a.points == 0 {
        bail!("invalid option --points 0: sample at least one point per mesh");
    }
    let mut objects: Vec<PathBuf> = std::fs::read_dir(&a.objects)
        .with_context(|| format!("cannot read the objects folder {}", a.objects.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && grasp_mesh::io::MeshFormat::of_path(p).is_some())
        .collect();
    objects.sort();
    if objects.is_empty() {
        bail!(
            "{}: no meshes (.obj, .stl, .ply) in the objects folder",
            a.objects.display()
        );
    }
    let canon = |p: &Path| p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
    if canon(&a.out) == canon(&a.objects) {
        bail!("--out is the objects folder: results go to a folder of their own");
    }
    // The output folder must be writable before any planning starts.
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create the output folder {}", a.out.display()))?;
    let probe = a
        .out
        .join(format!(".grasp-batch-probe-{}", std::process::id()));
    std::fs::write(&probe, b"")
        .with_context(|| format!("the output folder {} is not writable", a.out.display()))?;
    std::fs::remove_file(&probe).ok();
    let mine: Vec<&PathBuf> = objects
        .iter()
        .enumerate()
        .filter(|(i, _)| i % shards == shard)
        .map(|(_, p)| p)
        .collect();
    let hand = Hand::load(&a.urdf, &a.hand)?;
    let hand_name = hand.desc().name.clone();
    let th = load_table(
        "batch",
        hand,
        a.table.table.as_deref(),
        (a.table.samples, a.seed, a.table.no_cache),
        a.starts,
        AcceptParams {
            mu: a.mu,
            ..Default::default()
        },
    )?;
    let params = PlannerParams {
        mu: a.mu,
        max_residual: a.max_residual,
        max_position_error: Some(AcceptParams::default().max_pad_error),
        ..Default::default()
    };
    params.validate().context("invalid options")?;
    let pb = indicatif::ProgressBar::new(mine.len() as u64).with_style(
        indicatif::ProgressStyle::with_template(
            "grasp batch: {bar:40} {pos}/{len} objects ({eta}) {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut rows = Vec::new();
    for path in mine {
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("object")
            .to_string();
        pb.set_message(stem.clone());
        let file = a.out.join(format!("{stem}.jsonl"));
        if complete(&file) {
            rows.push(Row {
                object: stem,
                status: "skipped (complete)".into(),
                accepted: 0,
                attempts: 0,
                ms: 0.0,
            });
            pb.inc(1);
            continue;
        }
        let name = path
            .file_name()
            .and_then(|s| s.to_str())
            .unwrap_or_default();
        let seed = a.seed ^ name_hash(name);
        let header = json!({
            "schema": SCHEMA,
            "tool_version": env!("CARGO_PKG_VERSION"),
            "object": name,
            "hand": hand_name,
            "seed": seed,
            "grasps": a.grasps,
            "attempts": a.attempts,
        });
        let t0 = Instant::now();
        let (lines, row) = match plan_object(&th, path, seed, &a, &params) {
            Ok((grasps, attempts)) => {
                let accepted = grasps.len();
                let mut lines = grasps;
                lines.push(json!({
                    "done": true,
                    "accepted": accepted,
                    "attempts": attempts,
                    "elapsed_ms": t0.elapsed().as_secs_f64() * 1e3,
                }));
                let status = if accepted >= a.grasps {
                    "ok".to_string()
                } else {
                    format!("{accepted} of {}", a.grasps)
                };
                (
                    lines,
                    Row {
                        object: stem.clone(),
                        status,
                        accepted,
                        attempts,
                        ms: t0.elapsed().as_secs_f64() * 1e3,
                    },
                )
            }
            Err(e) => {
                pb.suspend(|| eprintln!("grasp batch: {e:#}"));
                (
                    vec![json!({"done": true, "error": format!("{e:#}")})],
                    Row {
                        object: stem.clone(),
                        status: "error".into(),
                        accepted: 0,
                        attempts: 0,
                        ms: t0.elapsed().as_secs_f64() * 1e3,
                    },
                )
            }
        };
        let partial = a.out.join(format!("{stem}.jsonl.partial"));
        let write = || -> std::io::Result<()> {
            let mut w = std::io::BufWriter::new(std::fs::File::create(&partial)?);
            writeln!(w, "{header}")?;
            for l in &lines {
                writeln!(w, "{l}")?;
            }
            w.flush()?;
            drop(w);
            std::fs::rename(&partial, &file)
        };
        write().with_context(|| format!("cannot write {}", file.display()))?;
        rows.push(row);
        pb.inc(1);
    }
    pb.finish_and_clear();
    let errors = rows.iter().filter(|r| r.status == "error").count();
    eprintln!(
        "grasp batch: shard {shard}/{shards}: {} objects ({} skipped as complete, {errors} errors)",
        rows.len(),
        rows.iter()
            .filter(|r| r.status.starts_with("skipped"))
            .count()
    );
    eprintln!(
        "{:<28} {:>8} {:>8} {:>9}  status",
        "object", "accepted", "attempts", "ms"
    );
    for r in &rows {
        eprintln!(
            "{:<28} {:>8} {:>8} {:>9.0}  {}",
            r.object, r.accepted, r.attempts, r.ms, r.status
        );
    }
    Ok(if errors > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// Plans on one mesh: its accepted grasps as JSON lines and the attempts made.
fn plan_object(
    th: &TableHand,
    path: &Path,
    seed: u64,
    a: &BatchArgs,
    params: &PlannerParams,
) -> Result<(Vec<serde_json::Value>, usize)> {
    let (mesh, _) = grasp_mesh::Mesh::load(path)?;
    let found = th.plan_on_mesh(
        &mesh,
        &MeshPlan {
            points: a.points,
            tp: a.tp,
            seed,
        },
        *params,
        &SearchParams {
            wanted: a.grasps,
            budget: a
                .budget_ms
                .map_or(Duration::from_secs(u32::MAX as u64), Duration::from_millis),
            max_attempts: Some(a.attempts),
            batch: 4,
            seed,
        },
    )?;
    let grasps = found
        .accepted()
        .take(a.grasps)
        .map(|t| grasp_json(th.hand(), t.index, &t.outcome, params))
        .collect();
    Ok((grasps, found.attempts.len()))
}
