//! `grasp quality`: one JSON line in per grasp, one JSON line out per grasp, in input order.
//!
//! Input line: `{"contacts": [[x,y,z],…], "normals": [[x,y,z],…], "com": [x,y,z],
//! "tangents": [[t1, t2], …]}` with inward normals; `com` defaults to the origin, `tangents`
//! to grasp-wrench's deterministic basis. Output line: `{"line", "q", "q_signed",
//! "force_closure", "in_closed_hull", "rank"}` (or the `--fields` asked for) plus `"sensitivity"` and `"phi"` with
//! `--sensitivity` (`phi` is `null` when it is infinite: Q > 0 with zero sensitivity). A line
//! that cannot be read or evaluated yields `{"line": N, "error": "…"}` in its place and a
//! message on stderr; the others are still evaluated, and the exit status is then 1.

use anyhow::{Context, Result};
use clap::Args;
use grasp_wrench::record::GraspRecord;
use grasp_wrench::{Evaluator, Grasp, QualityParams, SensitivityParams, phi};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde_json::{Value, json};
use std::io::{BufRead, BufWriter, Write};
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct QualityArgs {
    /// JSON Lines file of grasps; `-` or nothing reads standard input.
    input: Option<String>,
    /// Coulomb friction coefficient µ (≥ 0).
    #[arg(long, default_value_t = 0.5)]
    mu: f64,
    /// Edges of the linearised friction cone (≥ 3).
    #[arg(long, default_value_t = 8)]
    edges: usize,
    /// Factor on the torque part of the wrenches.
    #[arg(long = "torque-scale", default_value_t = 1.0)]
    torque_scale: f64,
    /// Also compute the friction sensitivity S^n_{a,b} and Φ = Q/S, given as `a,b,n`.
    #[arg(long, value_parser = parse_sensitivity)]
    sensitivity: Option<SensitivityParams>,
    /// The outputs wanted, comma-separated, from q, q_signed, force_closure, in_closed_hull and
    /// rank; all by default. Asking only for force_closure and in_closed_hull (or q) skips the
    /// full hull that Q̃ (q_signed) and the rank need when the origin is separated — about a
    /// hundred times faster on grasps that are not force-closed.
    #[arg(long, value_delimiter = ',', value_parser = ["q", "q_signed", "force_closure", "in_closed_hull", "rank"])]
    fields: Vec<String>,
}

/// Which outputs a run computes.
#[derive(Debug, Clone, Copy)]
struct Fields {
    q: bool,
    signed: bool,
    closure: bool,
}

impl Fields {
    fn of(names: &[String]) -> (Self, Vec<String>) {
        let all = ["q", "q_signed", "force_closure", "in_closed_hull", "rank"];
        let names: Vec<String> = if names.is_empty() {
            all.iter().map(|s| s.to_string()).collect()
        } else {
            names.to_vec()
        };
        let has = |n: &str| names.iter().any(|x| x == n);
        (
            Self {
                q: has("q"),
                signed: has("q_signed") || has("rank"),
                closure: has("force_closure") || has("in_closed_hull"),
            },
            names,
        )
    }
}

fn parse_sensitivity(s: &str) -> Result<SensitivityParams, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected a,b,n (e.g. 0.2,1.0,20), got {s:?}"));
    }
    let a: f64 = parts[0]
        .parse()
        .map_err(|_| format!("a = {:?} is not a number", parts[0]))?;
    let b: f64 = parts[1]
        .parse()
        .map_err(|_| format!("b = {:?} is not a number", parts[1]))?;
    let n: usize = parts[2]
        .parse()
        .map_err(|_| format!("n = {:?} is not a whole number", parts[2]))?;
    let sp = SensitivityParams { a, b, n };
    sp.validate().map_err(|e| e.to_string())?;
    Ok(sp)
}

fn to_grasp(line: &str) -> Result<Grasp> {
    Ok(GraspRecord::parse(line)?)
}

fn evaluate(
    ev: &mut Evaluator,
    line_no: usize,
    line: &str,
    qp: &QualityParams,
    sp: Option<&SensitivityParams>,
    (fields, names): (Fields, &[String]),
) -> Result<Value> {
    let grasp = to_grasp(line)?;
    let mut all = serde_json::Map::new();
    let mut q = None;
    if fields.signed {
        let r = ev.analyse(&grasp, qp)?;
        q = Some(r.q);
        all.insert("q".into(), json!(r.q));
        all.insert("q_signed".into(), json!(r.q_signed));
        all.insert("force_closure".into(), json!(r.closure.is_force_closed()));
        all.insert("in_closed_hull".into(), json!(r.closure.in_closed_hull()));
        all.insert("rank".into(), json!(r.rank));
    } else {
        if fields.closure {
            let c = ev.force_closure(&grasp, qp)?;
            all.insert("force_closure".into(), json!(c.is_force_closed()));
            all.insert("in_closed_hull".into(), json!(c.in_closed_hull()));
        }
        if fields.q || sp.is_some() {
            let v = ev.q(&grasp, qp)?;
            q = Some(v);
            all.insert("q".into(), json!(v));
        }
    }
    let mut out = json!({ "line": line_no });
    for n in names {
        if let Some(v) = all.get(n) {
            out[n.as_str()] = v.clone();
        }
    }
    if let Some(sp) = sp {
        let s = ev.sensitivity(&grasp, qp, sp)?;
        let f = phi(q.unwrap_or(0.0), s);
        out["sensitivity"] = json!(s);
        out["phi"] = if f.is_finite() { json!(f) } else { Value::Null };
    }
    Ok(out)
}

pub fn run(args: QualityArgs) -> Result<ExitCode> {
    let qp = QualityParams {
        mu: args.mu,
        edges: args.edges,
        torque_scale: args.torque_scale,
    };
    qp.validate().context("invalid options")?;
    let reader: Box<dyn BufRead> = match args.input.as_deref() {
        None | Some("-") => Box::new(std::io::stdin().lock()),
        Some(path) => Box::new(std::io::BufReader::new(
            std::fs::File::open(path).with_context(|| format!("cannot open {path}"))?,
        )),
    };
    let stdout = std::io::stdout();
    let mut out = BufWriter::new(stdout.lock());
    let bar = ProgressBar::new_spinner();
    bar.set_style(
        ProgressStyle::with_template("{spinner} {pos} grasps evaluated ({per_sec})")
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    let mut failures = 0usize;
    let (fields, names) = Fields::of(&args.fields);
    let mut reader = reader;
    let mut line_no = 0usize;
    const CHUNK: usize = 16_384;
    loop {
        // Lines as bytes: a line that is not UTF-8 is that line's error, not the run's end.
        let mut chunk: Vec<(usize, Result<String, String>)> = Vec::with_capacity(CHUNK);
        let mut buf = Vec::new();
        loop {
            buf.clear();
            let n = reader
                .read_until(b'\n', &mut buf)
                .with_context(|| format!("cannot read line {}", line_no + 1))?;
            if n == 0 {
                break;
            }
            line_no += 1;
            match String::from_utf8(std::mem::take(&mut buf)) {
                Ok(text) if text.trim().is_empty() => {}
                Ok(text) => chunk.push((line_no, Ok(text))),
                Err(_) => chunk.push((line_no, Err("the line is not UTF-8 text".into()))),
            }
            if chunk.len() == CHUNK {
                break;
            }
        }
        if chunk.is_empty() {
            break;
        }
        let results: Vec<Value> = chunk
            .par_iter()
            .map_init(Evaluator::new, |ev, (no, line)| {
                line.as_ref()
                    .map_err(|e| anyhow::anyhow!("{e}"))
                    .and_then(|line| {
                        evaluate(
                            ev,
                            *no,
                            line,
                            &qp,
                            args.sensitivity.as_ref(),
                            (fields, &names),
                        )
                    })
                    .unwrap_or_else(|e| json!({ "line": no, "error": format!("{e:#}") }))
            })
            .collect();
        for r in &results {
            if let Some(e) = r.get("error") {
                failures += 1;
                eprintln!(
                    "grasp quality: line {}: {}",
                    r["line"],
                    e.as_str().unwrap_or_default()
                );
            }
            writeln!(out, "{r}")?;
        }
        bar.inc(results.len() as u64);
    }
    out.flush()?;
    bar.finish_and_clear();
    Ok(if failures > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
