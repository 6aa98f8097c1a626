//! The report: Markdown beside the paper's numbers, `results.json`, and tolerance bands.

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// Everything an experiment run produced.
#[derive(Default)]
pub struct Report {
    pub markdown: String,
    /// Named scalar results (the keys the tolerance bands refer to).
    pub values: BTreeMap<String, f64>,
    /// Structured data per experiment, for `results.json`.
    pub data: BTreeMap<String, serde_json::Value>,
}

impl Report {
    pub fn h2(&mut self, s: &str) {
        let _ = writeln!(self.markdown, "\n## {s}\n");
    }

    pub fn p(&mut self, s: &str) {
        let _ = writeln!(self.markdown, "{s}\n");
    }

    pub fn figure(&mut self, file: &str, alt: &str) {
        let _ = writeln!(self.markdown, "![{alt}]({file})\n");
    }

    /// A Markdown table.
    pub fn table(&mut self, header: &[&str], rows: &[Vec<String>]) {
        let _ = writeln!(self.markdown, "| {} |", header.join(" | "));
        let _ = writeln!(
            self.markdown,
            "|{}",
            header.iter().map(|_| "---|").collect::<String>()
        );
        for r in rows {
            let _ = writeln!(self.markdown, "| {} |", r.join(" | "));
        }
        self.markdown.push('\n');
    }

    pub fn set(&mut self, key: &str, v: f64) {
        self.values.insert(key.to_string(), v);
    }
}

/// An experiment configuration file: the paper's sizes and CI's.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Modes<C> {
    pub full: C,
    pub quick: C,
}

/// The `quick` or `full` configuration of the file at `path`, with `seed` replacing its seed
/// when given.
pub fn load_config<C: serde::de::DeserializeOwned + Seeded>(
    path: &Path,
    quick: bool,
    seed: Option<u64>,
) -> Result<C> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let file: Modes<C> =
        ron::from_str(&text).with_context(|| format!("cannot parse {}", path.display()))?;
    let mut cfg = if quick { file.quick } else { file.full };
    if let Some(s) = seed {
        cfg.set_seed(s);
    }
    Ok(cfg)
}

/// A configuration with a seed the command line can replace.
pub trait Seeded {
    fn set_seed(&mut self, seed: u64);
}

/// A stored tolerance band for one quick-mode figure.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Band {
    pub key: String,
    pub min: f64,
    pub max: f64,
    /// Why the band is where it is.
    pub why: String,
}

/// Checks `values` against the bands in `path`; returns the failures.
pub fn check_bands(path: &Path, values: &BTreeMap<String, f64>) -> Result<Vec<String>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let bands: Vec<Band> =
        ron::from_str(&text).with_context(|| format!("cannot parse {}", path.display()))?;
    let mut failures = Vec::new();
    for b in &bands {
        match values.get(&b.key) {
            None => failures.push(format!("{}: not produced by this run", b.key)),
            Some(v) if !(v.is_finite() && *v >= b.min && *v <= b.max) => failures.push(format!(
                "{} = {} left its band [{}, {}] ({})",
                b.key, v, b.min, b.max, b.why
            )),
            _ => {}
        }
    }
    Ok(failures)
}

pub fn f(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    format!("{v:.digits$}")
}

/// A progress bar on stderr (hidden when stderr is not a terminal).
pub fn bar(len: usize, msg: &str) -> indicatif::ProgressBar {
    let b = indicatif::ProgressBar::new(len as u64);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg:>16} [{elapsed_precise}] {wide_bar} {pos}/{len} ({eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    b.set_message(msg.to_string());
    b
}
