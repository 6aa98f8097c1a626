//! Grasp databases: one result file per object, written the same way by `grasp batch`, the
//! Python `HandPlanner.plan_to_file` and the Ray example (`crates/grasp-py/examples/`), so a
//! database planned by any of them — sharded over a job array, spread over a Ray cluster, or
//! in one process — is the same set of files for the same seeds.
//!
//! # The result file (schema [`SCHEMA`])
//! `OUT/<stem>.jsonl`, JSON Lines:
//! 1. a header `{"schema", "tool_version", "object", "hand", "seed", "grasps", "attempts"}`
//!    (`object`: the mesh's file name; `seed`: the object's seed, [`object_seed`]);
//! 2. one line per accepted grasp, the object [`grasp_json`] makes (`grasp plan` prints the
//!    same): `attempt`, `contacts` and inward `normals` as planned (where the pads touch when
//!    `retargeted`: see `hand_kin::realise::AcceptParams::max_retarget`; where the fingers
//!    touch for grasps executed by closing, `hand_kin::reach::Closing`), `realised_contacts`
//!    and `realised_normals` on the true mesh, `pads`, `joints` (DOF name → value), `hand_pose`
//!    (`translation`, `rotation` as a quaternion `[w, x, y, z]`), `q`, `residual`,
//!    `adaptability`, `theta`, `collides`, `position_errors`, `rounds`, `time_ms`;
//! 3. a last line `{"done": true, "accepted", "attempts", "elapsed_ms"}`, or
//!    `{"done": true, "error"}` when the object cannot be read or planned on.
//!
//! The file is written as `<stem>.jsonl.partial` and renamed when complete: a complete file
//! ([`is_complete`]) is skipped by a re-run, an interrupted one redone. Only the fields named
//! in [`TIMING_FIELDS`] depend on the machine's speed.
//!
//! # Determinism
//! An object's seed is the base seed mixed with a hash of its file name, and planning stops
//! after [`DatabaseParams::attempts`] attempts (no time budget unless asked for), so its grasps
//! do not depend on which job, worker or thread count planned it.

use crate::Hand;
use crate::error::HandError;
use crate::realise::AcceptParams;
use hfts::hand::HandModel;
use hfts::planner::{PlanOutcome, PlannerParams};
use hfts::search::SearchParams;
use serde_json::{Map, Value, json};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The result files' schema name.
pub const SCHEMA: &str = "dexgrasp.batch.v1";

/// The fields of a result file that depend on the machine's speed (everything else is a
/// function of the inputs and seeds).
pub const TIMING_FIELDS: [&str; 2] = ["elapsed_ms", "time_ms"];

/// How each object of a database is planned. The defaults are D Eq. 1's (α 0.4, residual
/// bound 0.15); [`DatabaseParams::for_code`] takes a code's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DatabaseParams {
    /// Accepted grasps wanted per object (≥ 1).
    pub grasps: usize,
    /// Planning attempts per object at most (≥ 1): the deterministic bound.
    pub attempts: usize,
    /// Optional wall-time budget per object (makes the results depend on speed).
    pub budget: Option<Duration>,
    /// Points sampled from each mesh (≥ 1).
    pub points: usize,
    /// Top-down partitioning threshold Tp.
    pub tp: usize,
    /// Friction coefficient µ of planning (the hand model's acceptance test has its own).
    pub mu: f64,
    /// Largest reachability residual a planned grasp may keep.
    pub max_residual: f64,
    /// α of the planner's `θ = Q − αR`.
    pub alpha: f64,
    /// Base seed, mixed with each object's file name ([`object_seed`]).
    pub seed: u64,
}

impl Default for DatabaseParams {
    fn default() -> Self {
        Self {
            grasps: 4,
            attempts: 24,
            budget: None,
            points: 30_000,
            tp: 10,
            mu: 0.5,
            max_residual: 0.15,
            alpha: 0.4,
            seed: 0,
        }
    }
}

impl DatabaseParams {
    /// The defaults with `code`'s α and residual bound (what `grasp batch` uses).
    pub fn for_code(code: crate::reach::CodeKind) -> Self {
        Self {
            alpha: code.default_alpha(),
            max_residual: code.default_max_residual(),
            ..Self::default()
        }
    }

    /// Checks every field's domain.
    pub fn validate(&self) -> Result<(), HandError> {
        if self.grasps == 0 {
            return Err(HandError::param("grasps", 0, "ask for at least one grasp"));
        }
        if self.attempts == 0 {
            return Err(HandError::param(
                "attempts",
                0,
                "plan at least once per object",
            ));
        }
        if self.budget == Some(Duration::ZERO) {
            return Err(HandError::param("budget", 0, "the planner needs some time"));
        }
        if self.points == 0 {
            return Err(HandError::param(
                "points",
                0,
                "sample at least one point per mesh",
            ));
        }
        Ok(self.planner_params().validate()?)
    }

    /// The planner's parameters (µ, the residual bound, the pad-position bound of acceptance),
    /// with the toolkit's search ([`PlannerParams::extended`], as `grasp plan`).
    pub fn planner_params(&self) -> PlannerParams {
        PlannerParams {
            mu: self.mu,
            max_residual: self.max_residual,
            alpha: self.alpha,
            max_position_error: Some(AcceptParams::default().max_pad_error),
            ..Default::default()
        }
        .extended()
    }
}

/// FNV-1a of an object's file name mixed into the base seed: the object's seed, independent of
/// the sharding and of the other objects.
pub fn object_seed(base: u64, file_name: &str) -> u64 {
    base ^ file_name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The meshes (`.obj`, `.stl`, `.ply`) of a folder in file-name order: object `i` of a database
/// is the `i`-th of them.
pub fn list_objects(dir: &Path) -> Result<Vec<PathBuf>, HandError> {
    let io = |error| HandError::Io {
        path: dir.to_path_buf(),
        error,
    };
    let mut objects: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && grasp_mesh::io::MeshFormat::of_path(p).is_some())
        .collect();
    objects.sort();
    if objects.is_empty() {
        return Err(HandError::BadObject {
            name: dir.display().to_string(),
            reason: "no meshes (.obj, .stl, .ply) in the objects folder".into(),
        });
    }
    Ok(objects)
}

/// Parses a shard spec `i/n` (`0 ≤ i < n`): the job's part of a database is the objects whose
/// index mod `n` is `i`.
pub fn parse_shard(s: &str) -> Result<(usize, usize), HandError> {
    let bad = || HandError::InvalidParameter {
        name: "shard",
        value: format!("{s:?}"),
        reason: "expected i/n with 0 ≤ i < n (e.g. 0/4 … 3/4)",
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

/// Creates the output folder and checks that it can be written, before any planning: it must
/// not be the objects folder.
pub fn prepare_output(out: &Path, objects: &Path) -> Result<(), HandError> {
    let canon = |p: &Path| p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
    if canon(out) == canon(objects) {
        return Err(HandError::BadObject {
            name: out.display().to_string(),
            reason: "the output folder is the objects folder: results go to a folder of their own"
                .into(),
        });
    }
    std::fs::create_dir_all(out).map_err(|e| HandError::Io {
        path: out.to_path_buf(),
        error: std::io::Error::new(e.kind(), format!("cannot create the output folder: {e}")),
    })?;
    let probe = out.join(format!(".grasp-batch-probe-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| HandError::Io {
        path: out.to_path_buf(),
        error: std::io::Error::new(e.kind(), format!("the output folder is not writable: {e}")),
    })?;
    std::fs::remove_file(&probe).ok();
    Ok(())
}

/// The result file of `object` in `out`: `out/<stem>.jsonl`.
pub fn result_path(out: &Path, object: &Path) -> PathBuf {
    out.join(format!("{}.jsonl", stem(object)))
}

fn stem(object: &Path) -> String {
    object
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("object")
        .to_string()
}

/// Whether `path` is a complete result file (its last line says `done`).
pub fn is_complete(path: &Path) -> bool {
    std::fs::read_to_string(path).is_ok_and(|t| {
        t.lines()
            .last()
            .and_then(|l| serde_json::from_str::<Value>(l).ok())
            .is_some_and(|v| v["done"] == true)
    })
}

/// What became of one object.
#[derive(Debug, Clone, PartialEq)]
pub enum ObjectStatus {
    /// Its result file was already complete.
    Skipped,
    /// Planned: grasps accepted and attempts made.
    Planned {
        /// Accepted grasps written.
        accepted: usize,
        /// Attempts made.
        attempts: usize,
    },
    /// It could not be read or planned on; the reason is in its result file.
    Failed(String),
}

/// One object's line of a database's summary.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectReport {
    /// The object's file stem.
    pub object: String,
    /// Its result file.
    pub file: PathBuf,
    /// What happened.
    pub status: ObjectStatus,
    /// Wall time spent on it.
    pub elapsed: Duration,
}

/// Plans on the mesh file `object` (metres) with `model` (whose hand is `hand`) and writes its
/// result file into `out` (which must exist), unless a complete one is there. Reading or
/// planning failures are recorded in the file (and in the report); only a file that cannot be
/// written is an error.
pub fn plan_to_file<H>(
    model: &H,
    hand: &Hand,
    object: &Path,
    out: &Path,
    params: &DatabaseParams,
) -> Result<ObjectReport, HandError>
where
    H: HandModel<Config = Vec<f32>> + Sync,
    H::Object: Sync,
{
    params.validate()?;
    let t0 = Instant::now();
    let file = result_path(out, object);
    let report = |status| ObjectReport {
        object: stem(object),
        file: file.clone(),
        status,
        elapsed: t0.elapsed(),
    };
    if is_complete(&file) {
        return Ok(report(ObjectStatus::Skipped));
    }
    let name = object
        .file_name()
        .and_then(|s| s.to_str())
        .unwrap_or_default();
    let seed = object_seed(params.seed, name);
    let header = json!({
        "schema": SCHEMA,
        "tool_version": env!("CARGO_PKG_VERSION"),
        "object": name,
        "hand": hand.desc().name,
        "seed": seed,
        "grasps": params.grasps,
        "attempts": params.attempts,
    });
    let pp = params.planner_params();
    let planned = (|| -> Result<(Vec<Value>, usize), String> {
        let (mesh, _) = grasp_mesh::Mesh::load(object).map_err(|e| e.to_string())?;
        let found = crate::reach::plan_on_mesh(
            model,
            hand.desc().radius,
            &mesh,
            &crate::reach::MeshPlan {
                points: params.points,
                tp: params.tp,
                seed,
                ..Default::default()
            },
            pp,
            &SearchParams {
                wanted: params.grasps,
                budget: params
                    .budget
                    .unwrap_or(Duration::from_secs(u32::MAX as u64)),
                max_attempts: Some(params.attempts),
                batch: 4,
                seed,
                stop_at_wanted: false,
            },
        )
        .map_err(|e| format!("{}: {e}", object.display()))?;
        let grasps = found
            .accepted()
            .take(params.grasps)
            .map(|t| grasp_json(hand, t.index, &t.outcome, &pp))
            .collect();
        Ok((grasps, found.attempts.len()))
    })();
    let (mut lines, status) = match planned {
        Ok((grasps, attempts)) => {
            let accepted = grasps.len();
            (grasps, ObjectStatus::Planned { accepted, attempts })
        }
        Err(e) => (Vec::new(), ObjectStatus::Failed(e)),
    };
    lines.push(match &status {
        ObjectStatus::Planned { accepted, attempts } => json!({
            "done": true,
            "accepted": accepted,
            "attempts": attempts,
            "elapsed_ms": t0.elapsed().as_secs_f64() * 1e3,
        }),
        ObjectStatus::Failed(e) => json!({"done": true, "error": e}),
        ObjectStatus::Skipped => unreachable!("skipped objects return early"),
    });
    let partial = file.with_extension("jsonl.partial");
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
    write().map_err(|error| HandError::Io {
        path: file.clone(),
        error,
    })?;
    Ok(report(status))
}

/// One planning attempt as a JSON object (a line of `grasp plan` and of a result file): the
/// attempt's index `k`, its verdict and reason under `params`, the planned and realised
/// contacts with inward normals, pads, joints by name, the wrist pose, the planner's scores.
pub fn grasp_json(
    hand: &Hand,
    k: usize,
    o: &PlanOutcome<Vec<f32>>,
    params: &PlannerParams,
) -> Value {
    let mut joints = Map::new();
    for (d, v) in hand.kin().dofs().iter().zip(&o.realisation.config) {
        joints.insert(d.name.clone(), json!(*v as f64));
    }
    let p = o.realisation.pose;
    let r = p.rotation;
    let v3 = |v: &hfts::Vector3| json!([v.x, v.y, v.z]);
    let reason = o.rejection(params);
    json!({
        "attempt": k,
        "accepted": o.accepted,
        "reason": reason.as_ref().map(|r| r.to_string()),
        "reason_category": reason.as_ref().map(|r| r.category()),
        "contacts": o.contacts.iter().map(v3).collect::<Vec<_>>(),
        "normals": o.normals.iter().map(|n| v3(&(-n))).collect::<Vec<_>>(),
        "realised_contacts": o.realisation.contacts.iter().map(|c| v3(&c.position)).collect::<Vec<_>>(),
        "realised_normals": o.realisation.contacts.iter().map(|c| v3(&(-c.normal))).collect::<Vec<_>>(),
        "pads": o.realisation.fingertips.iter().map(v3).collect::<Vec<_>>(),
        "joints": joints,
        "hand_pose": {"translation": v3(&p.translation.vector), "rotation": [r.w, r.i, r.j, r.k]},
        "q": o.q,
        "residual": o.residual,
        "adaptability": o.adaptability,
        "theta": o.theta,
        "collides": o.realisation.collides,
        "retargeted": o.realisation.retargeted,
        "position_errors": o.realisation.position_errors,
        "rounds": o.rounds,
        "time_ms": o.seconds * 1e3,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_specs_are_checked() {
        assert_eq!(parse_shard("1/4").unwrap(), (1, 4));
        assert_eq!(parse_shard(" 0 / 1 ").unwrap(), (0, 1));
        for bad in ["3/2", "0/0", "2/2", "a/b", "1", "-1/3", ""] {
            let e = parse_shard(bad).unwrap_err().to_string();
            assert!(e.contains("shard"), "{bad}: {e}");
        }
    }

    #[test]
    fn object_seeds_depend_on_the_name_only() {
        assert_eq!(object_seed(7, "a.obj"), object_seed(7, "a.obj"));
        assert_ne!(object_seed(7, "a.obj"), object_seed(7, "b.obj"));
        assert_ne!(object_seed(7, "a.obj"), object_seed(8, "a.obj"));
    }

    #[test]
    fn bad_parameters_are_refused() {
        for p in [
            DatabaseParams {
                grasps: 0,
                ..Default::default()
            },
            DatabaseParams {
                attempts: 0,
                ..Default::default()
            },
            DatabaseParams {
                points: 0,
                ..Default::default()
            },
            DatabaseParams {
                budget: Some(Duration::ZERO),
                ..Default::default()
            },
            DatabaseParams {
                mu: f64::NAN,
                ..Default::default()
            },
            DatabaseParams {
                mu: 0.0,
                ..Default::default()
            },
        ] {
            assert!(p.validate().is_err(), "{p:?}");
        }
        DatabaseParams::default().validate().unwrap();
    }

    #[test]
    fn completeness_needs_the_done_line() {
        let dir = std::env::temp_dir().join(format!("hk-db-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("x.jsonl");
        std::fs::write(&f, "{\"schema\":\"dexgrasp.batch.v1\"}\n").unwrap();
        assert!(!is_complete(&f));
        std::fs::write(&f, "{}\n{\"done\":true,\"accepted\":0}\n").unwrap();
        assert!(is_complete(&f));
        assert!(!is_complete(&dir.join("missing.jsonl")));
        assert!(prepare_output(&dir, &dir).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
