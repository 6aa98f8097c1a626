//! PCL's PCD format: `DATA ascii`, `binary` and `binary_compressed` (LZF), reading and
//! writing. Sizes from the header are checked arithmetic: a header cannot make the reader
//! allocate more than the data holds.

use super::{PointCloud, Raw, lzf};
use crate::error::{io_err, parse_err};
use crate::{HftsError, Vector3};
use std::io::Write;
use std::path::Path;

impl PointCloud {
    /// Writes a PCD file the way PCL does (`DATA ascii` or `DATA binary`), fields
    /// `x y z [normal_x normal_y normal_z]` as 32-bit floats.
    pub fn write_pcd(&self, path: &Path, binary: bool) -> Result<(), HftsError> {
        let file = std::fs::File::create(path).map_err(|e| io_err(path, e))?;
        let mut w = std::io::BufWriter::new(file);
        let nf = if self.normals.is_some() { 6 } else { 3 };
        let res = (|| -> std::io::Result<()> {
            writeln!(w, "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7")?;
            if nf == 6 {
                writeln!(
                    w,
                    "FIELDS x y z normal_x normal_y normal_z\nSIZE 4 4 4 4 4 4\nTYPE F F F F F F\nCOUNT 1 1 1 1 1 1"
                )?;
            } else {
                writeln!(w, "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1")?;
            }
            let s = self.sensor.unwrap_or_else(Vector3::zeros);
            writeln!(
                w,
                "WIDTH {}\nHEIGHT 1\nVIEWPOINT {} {} {} 1 0 0 0\nPOINTS {}\nDATA {}",
                self.points.len(),
                s.x,
                s.y,
                s.z,
                self.points.len(),
                if binary { "binary" } else { "ascii" }
            )?;
            for (i, p) in self.points.iter().enumerate() {
                let mut vals = vec![p.x, p.y, p.z];
                if let Some(n) = &self.normals {
                    vals.extend_from_slice(&[n[i].x, n[i].y, n[i].z]);
                }
                if binary {
                    for v in vals {
                        w.write_all(&(v as f32).to_le_bytes())?;
                    }
                } else {
                    let s: Vec<String> = vals.iter().map(|v| format!("{}", *v as f32)).collect();
                    writeln!(w, "{}", s.join(" "))?;
                }
            }
            w.flush()
        })();
        res.map_err(|e| io_err(path, e))
    }
}

#[derive(Debug)]
struct PcdField {
    name: String,
    size: usize,
    kind: u8,
    count: usize,
}

pub(super) fn read_pcd(bytes: &[u8], path: &Path) -> Result<Raw, HftsError> {
    // Header: text lines up to and including DATA.
    let mut pos = 0;
    let mut fields: Vec<PcdField> = Vec::new();
    let (mut sizes, mut types, mut counts) = (Vec::new(), Vec::new(), Vec::new());
    let (mut width, mut height, mut npoints) = (None, 1usize, None);
    let mut sensor = None;
    let data;
    loop {
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map(|e| pos + e)
            .ok_or_else(|| parse_err(path, "header ends before DATA"))?;
        let line = std::str::from_utf8(&bytes[pos..end])
            .map_err(|_| parse_err(path, "header is not text"))?
            .trim()
            .to_string();
        pos = end + 1;
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut it = line.split_whitespace();
        let key = it.next().unwrap_or("").to_ascii_uppercase();
        let rest: Vec<&str> = it.collect();
        let nums = |what: &str| -> Result<Vec<usize>, HftsError> {
            rest.iter()
                .map(|s| {
                    s.parse::<usize>()
                        .map_err(|_| parse_err(path, format!("{what}: `{s}` is not a count")))
                })
                .collect()
        };
        match key.as_str() {
            "VERSION" => {}
            "FIELDS" | "COLUMNS" => {
                fields = rest
                    .iter()
                    .map(|n| PcdField {
                        name: n.to_string(),
                        size: 4,
                        kind: b'F',
                        count: 1,
                    })
                    .collect()
            }
            "SIZE" => sizes = nums("SIZE")?,
            "TYPE" => {
                types = rest
                    .iter()
                    .map(|s| s.as_bytes().first().copied().unwrap_or(b'?'))
                    .collect()
            }
            "COUNT" => counts = nums("COUNT")?,
            "WIDTH" => width = nums("WIDTH")?.first().copied(),
            "HEIGHT" => height = nums("HEIGHT")?.first().copied().unwrap_or(1),
            "POINTS" => npoints = nums("POINTS")?.first().copied(),
            "VIEWPOINT" => {
                let v: Vec<f64> = rest.iter().filter_map(|s| s.parse().ok()).collect();
                if v.len() == 7 && v[..3].iter().any(|x| *x != 0.0) {
                    sensor = Some(Vector3::new(v[0], v[1], v[2]));
                }
            }
            "DATA" => {
                data = rest
                    .first()
                    .map(|s| s.to_ascii_lowercase())
                    .unwrap_or_default();
                break;
            }
            other => return Err(parse_err(path, format!("unknown header line `{other}`"))),
        }
    }
    if fields.is_empty() {
        return Err(parse_err(path, "no FIELDS line"));
    }
    for (k, f) in fields.iter_mut().enumerate() {
        if let Some(s) = sizes.get(k) {
            f.size = *s;
        }
        if let Some(t) = types.get(k) {
            f.kind = *t;
        }
        if let Some(c) = counts.get(k) {
            f.count = *c;
        }
        let ok = matches!(
            (f.kind, f.size),
            (b'F', 4) | (b'F', 8) | (b'I', 1 | 2 | 4 | 8) | (b'U', 1 | 2 | 4 | 8)
        );
        if !ok || f.count == 0 {
            return Err(parse_err(
                path,
                format!(
                    "field `{}` has TYPE {} SIZE {} COUNT {}",
                    f.name, f.kind as char, f.size, f.count
                ),
            ));
        }
    }
    let n = match npoints {
        Some(n) => n,
        None => width
            .ok_or_else(|| parse_err(path, "no POINTS or WIDTH"))?
            .checked_mul(height)
            .ok_or_else(|| parse_err(path, "WIDTH × HEIGHT overflows"))?,
    };
    // Untrusted sizes: every point takes at least one byte of the file, and the record size
    // and the value table must not overflow (a header claiming 10¹¹ points for a small file
    // must not allocate before the data is read).
    let body_len = bytes.len().saturating_sub(pos);
    if n > body_len {
        return Err(parse_err(
            path,
            format!("POINTS = {n}, but the data holds only {body_len} bytes"),
        ));
    }
    let record = fields
        .iter()
        .try_fold(0usize, |acc, f| {
            acc.checked_add(f.size.checked_mul(f.count)?)
        })
        .ok_or_else(|| parse_err(path, "the fields' SIZE × COUNT overflows"))?;
    let col = |name: &str| fields.iter().position(|f| f.name == name);
    let (ix, iy, iz) = match (col("x"), col("y"), col("z")) {
        (Some(a), Some(b), Some(c)) => (a, b, c),
        _ => return Err(parse_err(path, "fields x, y and z are required")),
    };
    let normal_cols = match (col("normal_x"), col("normal_y"), col("normal_z")) {
        (Some(a), Some(b), Some(c)) => Some((a, b, c)),
        _ => None,
    };
    let decode = |f: &PcdField, b: &[u8]| -> f64 {
        match (f.kind, f.size) {
            (b'F', 4) => f32::from_le_bytes(b[..4].try_into().unwrap()) as f64,
            (b'F', 8) => f64::from_le_bytes(b[..8].try_into().unwrap()),
            (b'I', 1) => b[0] as i8 as f64,
            (b'I', 2) => i16::from_le_bytes(b[..2].try_into().unwrap()) as f64,
            (b'I', 4) => i32::from_le_bytes(b[..4].try_into().unwrap()) as f64,
            (b'I', 8) => i64::from_le_bytes(b[..8].try_into().unwrap()) as f64,
            (b'U', 1) => b[0] as f64,
            (b'U', 2) => u16::from_le_bytes(b[..2].try_into().unwrap()) as f64,
            (b'U', 4) => u32::from_le_bytes(b[..4].try_into().unwrap()) as f64,
            _ => u64::from_le_bytes(b[..8].try_into().unwrap()) as f64,
        }
    };
    // Values: first element of each field per point.
    let nfields = fields.len();
    let cells = n
        .checked_mul(nfields)
        .ok_or_else(|| parse_err(path, "POINTS × fields overflows"))?;
    let bytes_needed = n
        .checked_mul(record)
        .ok_or_else(|| parse_err(path, "POINTS × record size overflows"))?;
    if data != "ascii" && data != "binary_compressed" && bytes_needed > body_len {
        return Err(parse_err(
            path,
            format!(
                "binary data has {body_len} bytes, {n} points of {record} bytes need {bytes_needed}"
            ),
        ));
    }
    let mut vals = vec![0.0f64; cells];
    match data.as_str() {
        "ascii" => {
            let text = std::str::from_utf8(&bytes[pos..])
                .map_err(|_| parse_err(path, "ASCII data is not text"))?;
            let mut i = 0;
            for (ln, line) in text.lines().enumerate() {
                let t = line.trim();
                if t.is_empty() {
                    continue;
                }
                if i >= n {
                    return Err(parse_err(
                        path,
                        format!("more than POINTS = {n} data lines"),
                    ));
                }
                let toks: Vec<&str> = t.split_whitespace().collect();
                let mut k = 0;
                for (fi, f) in fields.iter().enumerate() {
                    let tok = toks.get(k).ok_or_else(|| {
                        parse_err(path, format!("data line {}: too few values", ln + 1))
                    })?;
                    vals[i * nfields + fi] = match tok.to_ascii_lowercase().as_str() {
                        "nan" => f64::NAN,
                        s => s.parse::<f64>().map_err(|_| {
                            parse_err(
                                path,
                                format!("data line {}: `{tok}` is not a number", ln + 1),
                            )
                        })?,
                    };
                    k += f.count;
                }
                i += 1;
            }
            if i != n {
                return Err(parse_err(path, format!("POINTS = {n} but {i} data lines")));
            }
        }
        "binary" => {
            let body = &bytes[pos..];
            for i in 0..n {
                let mut off = i * record;
                for (fi, f) in fields.iter().enumerate() {
                    vals[i * nfields + fi] = decode(f, &body[off..]);
                    off += f.size * f.count;
                }
            }
        }
        "binary_compressed" => {
            let body = &bytes[pos..];
            if body.len() < 8 {
                return Err(parse_err(path, "compressed data has no size header"));
            }
            let csize = u32::from_le_bytes(body[0..4].try_into().unwrap()) as usize;
            let usize_ = u32::from_le_bytes(body[4..8].try_into().unwrap()) as usize;
            // LZF expands at most ~100× (a back-reference of up to 264 bytes costs 2–3).
            if body.len() < 8 + csize || usize_ != bytes_needed || usize_ > 300 * csize + 64 {
                return Err(parse_err(
                    path,
                    format!(
                        "compressed sizes {csize}/{usize_} do not match the file or the {n} points of {record} bytes"
                    ),
                ));
            }
            let raw = lzf::lzf_decompress(&body[8..8 + csize], usize_)
                .map_err(|e| parse_err(path, format!("LZF: {e}")))?;
            // Column-major: every field's values for all points in turn.
            let mut off = 0;
            for (fi, f) in fields.iter().enumerate() {
                let step = f.size * f.count;
                for i in 0..n {
                    vals[i * nfields + fi] = decode(f, &raw[off + i * step..]);
                }
                off += n * step;
            }
        }
        other => return Err(parse_err(path, format!("unknown DATA `{other}`"))),
    }
    let points = (0..n)
        .map(|i| {
            Vector3::new(
                vals[i * nfields + ix],
                vals[i * nfields + iy],
                vals[i * nfields + iz],
            )
        })
        .collect();
    let normals = normal_cols.map(|(a, b, c)| {
        (0..n)
            .map(|i| {
                Vector3::new(
                    vals[i * nfields + a],
                    vals[i * nfields + b],
                    vals[i * nfields + c],
                )
            })
            .collect()
    });
    Ok(Raw {
        points,
        normals,
        sensor,
    })
}
