//! Text point clouds: `x y z` or `x y z nx ny nz` per line.

use super::Raw;
use crate::error::parse_err;
use crate::{HftsError, Vector3};
use std::path::Path;

pub(super) fn read_xyz(bytes: &[u8], path: &Path) -> Result<Raw, HftsError> {
    let mut points = Vec::new();
    let mut normals = Vec::new();
    let mut columns = None;
    let text = std::str::from_utf8(bytes)
        .map_err(|e| parse_err(path, format!("not UTF-8 text (byte {})", e.valid_up_to())))?;
    for (ln, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') || t.starts_with("//") {
            continue;
        }
        let vals: Result<Vec<f64>, _> = t
            .split(|c: char| c.is_whitespace() || c == ',' || c == ';')
            .filter(|s| !s.is_empty())
            .map(str::parse::<f64>)
            .collect();
        let vals = vals.map_err(|e| parse_err(path, format!("line {}: {e}", ln + 1)))?;
        if vals.len() < 3 {
            return Err(parse_err(
                path,
                format!(
                    "line {}: expected 3 or 6 numbers, found {}",
                    ln + 1,
                    vals.len()
                ),
            ));
        }
        let c = if vals.len() >= 6 { 6 } else { 3 };
        match columns {
            None => columns = Some(c),
            Some(k) if k != c => {
                return Err(parse_err(
                    path,
                    format!(
                        "line {}: {} columns where earlier lines had {k}",
                        ln + 1,
                        vals.len()
                    ),
                ));
            }
            _ => {}
        }
        points.push(Vector3::new(vals[0], vals[1], vals[2]));
        if c == 6 {
            normals.push(Vector3::new(vals[3], vals[4], vals[5]));
        }
    }
    Ok(Raw {
        points,
        normals: (columns == Some(6)).then_some(normals),
        sensor: None,
    })
}
