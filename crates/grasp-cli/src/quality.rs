//! `grasp quality`: one JSON line in per grasp, one JSON line out per grasp, in input order.
//!
//! Input line: `{"contacts": [[x,y,z],…], "normals": [[x,y,z],…], "com": [x,y,z],
//! "tangents": [[t1, t2], …]}` with inward normals; `com` defaults to the origin, `tangents`
//! to grasp-wrench's deterministic basis. Output line: `{"line", "q", "q_signed",
//! "force_closure", "in_closed_hull", "rank"}` plus `"sensitivity"` and `"phi"` with
//! `--sensitivity` (`phi` is `null` when it is infinite: Q > 0 with zero sensitivity). A line
//! that cannot be read or evaluated yields `{"line": N, "error": "…"}` in its place and a
//! message on stderr; the others are still evaluated, and the exit status is then 1.

use anyhow::{Context, Result, bail};
use clap::Args;
use grasp_wrench::{
    Contact, Evaluator, Grasp, Point3, QualityParams, SensitivityParams, Vector3, phi,
};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Deserialize;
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

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GraspLine {
    contacts: Vec<[f64; 3]>,
    normals: Vec<[f64; 3]>,
    #[serde(default)]
    com: Option<[f64; 3]>,
    #[serde(default)]
    tangents: Option<Vec<[[f64; 3]; 2]>>,
}

fn to_grasp(line: &str) -> Result<Grasp> {
    let g: GraspLine = serde_json::from_str(line).context("not a grasp object")?;
    if g.contacts.len() != g.normals.len() {
        bail!(
            "{} contacts but {} normals",
            g.contacts.len(),
            g.normals.len()
        );
    }
    if let Some(t) = &g.tangents {
        if t.len() != g.contacts.len() {
            bail!(
                "{} contacts but {} tangent pairs",
                g.contacts.len(),
                t.len()
            );
        }
    }
    let v = |a: [f64; 3]| Vector3::new(a[0], a[1], a[2]);
    let contacts = g
        .contacts
        .iter()
        .zip(&g.normals)
        .enumerate()
        .map(|(i, (c, n))| {
            let mut contact = Contact::new(Point3::from(v(*c)), v(*n));
            if let Some(t) = &g.tangents {
                contact.tangents = Some([v(t[i][0]), v(t[i][1])]);
            }
            contact
        })
        .collect();
    Ok(Grasp::new(
        contacts,
        Point3::from(v(g.com.unwrap_or([0.0; 3]))),
    ))
}

fn evaluate(
    ev: &mut Evaluator,
    line_no: usize,
    line: &str,
    qp: &QualityParams,
    sp: Option<&SensitivityParams>,
) -> Result<Value> {
    let grasp = to_grasp(line)?;
    let r = ev.analyse(&grasp, qp)?;
    let mut out = json!({
        "line": line_no,
        "q": r.q,
        "q_signed": r.q_signed,
        "force_closure": r.closure.is_force_closed(),
        "in_closed_hull": r.closure.in_closed_hull(),
        "rank": r.rank,
    });
    if let Some(sp) = sp {
        let s = ev.sensitivity(&grasp, qp, sp)?;
        let f = phi(r.q, s);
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
    let mut lines = reader.lines().enumerate();
    const CHUNK: usize = 16_384;
    loop {
        let mut chunk: Vec<(usize, String)> = Vec::with_capacity(CHUNK);
        for (i, line) in lines.by_ref() {
            let line = line.with_context(|| format!("cannot read line {}", i + 1))?;
            if !line.trim().is_empty() {
                chunk.push((i + 1, line));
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
                evaluate(ev, *no, line, &qp, args.sensitivity.as_ref())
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
