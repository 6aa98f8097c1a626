//! Point clouds with normals: reading PLY, PCD (ASCII, binary and binary_compressed, as PCL
//! writes them) and XYZ; sampling from meshes; subsampling; writing PLY scenes.
//!
//! Clouds keep the input's frame and units (the experiments use metres, like the thesis).

use crate::error::{io_err, parse_err};
use crate::{HftsError, Vector3};
use grasp_mesh::Mesh;
use rand::Rng;
use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::Path;

/// What to do with NaN points (PCL writes them for invalid pixels of organised clouds).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NanPolicy {
    /// A NaN or infinite coordinate is an error naming the point.
    #[default]
    Reject,
    /// Points with a non-finite position are dropped (a non-finite normal is still an error).
    Drop,
}

/// A point cloud, optionally with unit normals and the sensor position it was seen from.
#[derive(Debug, Clone)]
pub struct PointCloud {
    name: String,
    points: Vec<Vector3>,
    normals: Option<Vec<Vector3>>,
    sensor: Option<Vector3>,
}

impl PointCloud {
    /// A validated cloud: positions finite, normals (if any) finite and non-zero (they are
    /// normalised), at least one point.
    pub fn new(
        name: impl Into<String>,
        points: Vec<Vector3>,
        normals: Option<Vec<Vector3>>,
    ) -> Result<Self, HftsError> {
        Self::with_policy(name.into(), points, normals, NanPolicy::Reject)
    }

    fn with_policy(
        name: String,
        mut points: Vec<Vector3>,
        mut normals: Option<Vec<Vector3>>,
        nan: NanPolicy,
    ) -> Result<Self, HftsError> {
        if let Some(n) = &normals
            && n.len() != points.len()
        {
            return Err(HftsError::param(
                "normals",
                n.len(),
                "needs one normal per point",
            ));
        }
        if nan == NanPolicy::Drop {
            let keep: Vec<bool> = points
                .iter()
                .map(|p| p.iter().all(|c| c.is_finite()))
                .collect();
            if keep.iter().any(|k| !k) {
                let mut i = 0;
                points.retain(|_| {
                    i += 1;
                    keep[i - 1]
                });
                if let Some(n) = &mut normals {
                    let mut i = 0;
                    n.retain(|_| {
                        i += 1;
                        keep[i - 1]
                    });
                }
            }
        }
        if points.is_empty() {
            return Err(HftsError::EmptyCloud { what: name });
        }
        if let Some(i) = points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(HftsError::NonFinite {
                what: name,
                index: i,
                field: "position",
            });
        }
        if let Some(n) = &mut normals {
            for (i, v) in n.iter_mut().enumerate() {
                if !v.iter().all(|c| c.is_finite()) {
                    return Err(HftsError::NonFinite {
                        what: name,
                        index: i,
                        field: "normal",
                    });
                }
                let l = v.norm();
                if l < 1e-12 {
                    return Err(HftsError::ZeroNormal {
                        what: name,
                        index: i,
                    });
                }
                *v /= l;
            }
        }
        Ok(Self {
            name,
            points,
            normals,
            sensor: None,
        })
    }

    /// Reads `.ply`, `.pcd`, `.xyz` or `.txt` by extension. NaN points are errors.
    pub fn load(path: &Path) -> Result<Self, HftsError> {
        Self::load_with(path, NanPolicy::Reject)
    }

    /// Reads a cloud with the given NaN policy.
    pub fn load_with(path: &Path, nan: NanPolicy) -> Result<Self, HftsError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        let raw = match ext.as_str() {
            "ply" => read_ply(path)?,
            "pcd" => read_pcd(path)?,
            "xyz" | "txt" | "pts" => read_xyz(path)?,
            _ => {
                return Err(HftsError::UnsupportedFormat {
                    path: path.to_path_buf(),
                });
            }
        };
        let name = path.display().to_string();
        let mut c = Self::with_policy(name, raw.points, raw.normals, nan)?;
        c.sensor = raw.sensor;
        Ok(c)
    }

    /// `count` points sampled uniformly by area from `mesh`, with the faces' outward normals,
    /// in the mesh's input frame and units.
    pub fn sample_mesh<R: Rng + ?Sized>(
        mesh: &Mesh,
        count: usize,
        rng: &mut R,
    ) -> Result<Self, HftsError> {
        if count == 0 {
            return Err(HftsError::param("count", 0, "must be positive"));
        }
        let t = mesh.transform();
        let (p, n): (Vec<_>, Vec<_>) = mesh
            .sample_surface(rng, count)
            .into_iter()
            .map(|(p, n)| (t.to_input(&p), n))
            .unzip();
        Self::new(mesh.name().to_string(), p, Some(n))
    }

    /// The cloud's name (its file, usually).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Renames the cloud.
    pub fn with_name(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    /// Positions.
    pub fn points(&self) -> &[Vector3] {
        &self.points
    }

    /// Unit normals, if known.
    pub fn normals(&self) -> Option<&[Vector3]> {
        self.normals.as_deref()
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Never true: a cloud has at least one point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Where the sensor was (PCD `VIEWPOINT`, or set by the virtual scanner).
    pub fn sensor(&self) -> Option<Vector3> {
        self.sensor
    }

    /// Sets the sensor position.
    pub fn with_sensor(mut self, s: Vector3) -> Self {
        self.sensor = Some(s);
        self
    }

    /// Replaces the normals (validated as in [`PointCloud::new`]).
    pub fn with_normals(self, normals: Vec<Vector3>) -> Result<Self, HftsError> {
        let sensor = self.sensor;
        let mut c = Self::new(self.name, self.points, Some(normals))?;
        c.sensor = sensor;
        Ok(c)
    }

    /// Centroid of the points.
    pub fn centroid(&self) -> Vector3 {
        self.points.iter().sum::<Vector3>() / self.points.len() as f64
    }

    /// Diagonal of the axis-aligned bounding box.
    pub fn diagonal(&self) -> f64 {
        let (lo, hi) = bounds(&self.points);
        (hi - lo).norm()
    }

    /// Appends another cloud (e.g. a second view). Both must have normals or neither.
    pub fn merge(mut self, other: &PointCloud) -> Result<Self, HftsError> {
        match (&mut self.normals, &other.normals) {
            (Some(a), Some(b)) => a.extend_from_slice(b),
            (None, None) => {}
            _ => {
                return Err(HftsError::param(
                    "merge",
                    &other.name,
                    "one cloud has normals and the other has none",
                ));
            }
        }
        self.points.extend_from_slice(&other.points);
        self.sensor = None;
        Ok(self)
    }

    /// Keeps a subset of points at least `spacing` apart, visiting points in input order (a
    /// greedy Poisson-disk subsampling on a hash grid): the paper subsamples to half the
    /// fingertip size before extracting units (C §5.1). Deterministic.
    pub fn subsample(&self, spacing: f64) -> Result<Self, HftsError> {
        if !(spacing.is_finite() && spacing > 0.0) {
            return Err(HftsError::param("spacing", spacing, "must be positive"));
        }
        let cell = |p: &Vector3| -> [i64; 3] {
            [
                (p.x / spacing).floor() as i64,
                (p.y / spacing).floor() as i64,
                (p.z / spacing).floor() as i64,
            ]
        };
        let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
        let mut kept = Vec::new();
        let s2 = spacing * spacing;
        for (i, p) in self.points.iter().enumerate() {
            let c = cell(p);
            let mut free = true;
            'n: for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some(v) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                            if v.iter()
                                .any(|&j| (self.points[j as usize] - p).norm_squared() < s2)
                            {
                                free = false;
                                break 'n;
                            }
                        }
                    }
                }
            }
            if free {
                grid.entry(c).or_default().push(i as u32);
                kept.push(i);
            }
        }
        Ok(Self {
            name: self.name.clone(),
            points: kept.iter().map(|&i| self.points[i]).collect(),
            normals: self
                .normals
                .as_ref()
                .map(|n| kept.iter().map(|&i| n[i]).collect()),
            sensor: self.sensor,
        })
    }

    /// Writes an ASCII PLY with `x y z nx ny nz` (when normals are known).
    pub fn write_ply(&self, path: &Path) -> Result<(), HftsError> {
        let colors = vec![[200u8, 200, 200]; self.points.len()];
        write_points_ply(path, &self.points, self.normals.as_deref(), &colors, &[])
    }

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

/// Axis-aligned bounds of points.
pub fn bounds(points: &[Vector3]) -> (Vector3, Vector3) {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (lo, hi)
}

/// Writes an ASCII PLY of coloured points (with normals when given) and optional extra
/// integer/float scalar properties per vertex (`(name, values)`), which CloudCompare and
/// MeshLab show as scalar fields.
pub fn write_points_ply(
    path: &Path,
    points: &[Vector3],
    normals: Option<&[Vector3]>,
    colors: &[[u8; 3]],
    scalars: &[(&str, Vec<f64>)],
) -> Result<(), HftsError> {
    let file = std::fs::File::create(path).map_err(|e| io_err(path, e))?;
    let mut w = std::io::BufWriter::new(file);
    let res = (|| -> std::io::Result<()> {
        writeln!(w, "ply\nformat ascii 1.0\ncomment written by hfts")?;
        writeln!(w, "element vertex {}", points.len())?;
        writeln!(w, "property float x\nproperty float y\nproperty float z")?;
        if normals.is_some() {
            writeln!(w, "property float nx\nproperty float ny\nproperty float nz")?;
        }
        writeln!(
            w,
            "property uchar red\nproperty uchar green\nproperty uchar blue"
        )?;
        for (name, _) in scalars {
            writeln!(w, "property float {name}")?;
        }
        writeln!(w, "end_header")?;
        for (i, p) in points.iter().enumerate() {
            write!(w, "{} {} {}", p.x as f32, p.y as f32, p.z as f32)?;
            if let Some(n) = normals {
                write!(w, " {} {} {}", n[i].x as f32, n[i].y as f32, n[i].z as f32)?;
            }
            let c = colors.get(i).copied().unwrap_or([200, 200, 200]);
            write!(w, " {} {} {}", c[0], c[1], c[2])?;
            for (_, v) in scalars {
                write!(w, " {}", v[i] as f32)?;
            }
            writeln!(w)?;
        }
        w.flush()
    })();
    res.map_err(|e| io_err(path, e))
}

struct Raw {
    points: Vec<Vector3>,
    normals: Option<Vec<Vector3>>,
    sensor: Option<Vector3>,
}

fn read_ply(path: &Path) -> Result<Raw, HftsError> {
    use ply_rs::parser::Parser;
    use ply_rs::ply::DefaultElement;
    let file = std::fs::File::open(path).map_err(|e| io_err(path, e))?;
    let mut reader = BufReader::new(file);
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut reader)
        .map_err(|e| parse_err(path, e))?;
    let scalar = grasp_mesh::io::ply_scalar;
    let vertices = ply
        .payload
        .get("vertex")
        .ok_or_else(|| parse_err(path, "no `vertex` element"))?;
    let mut points = Vec::with_capacity(vertices.len());
    let has_normals = vertices.first().is_some_and(|v| {
        ["nx", "ny", "nz"].iter().all(|k| v.contains_key(*k))
            || ["normal_x", "normal_y", "normal_z"]
                .iter()
                .all(|k| v.contains_key(*k))
    });
    let mut normals = Vec::new();
    for (i, v) in vertices.iter().enumerate() {
        let get = |names: [&str; 2]| -> Result<f64, HftsError> {
            names
                .iter()
                .find_map(|n| v.get(*n).and_then(scalar))
                .ok_or_else(|| parse_err(path, format!("vertex {i} has no numeric `{}`", names[0])))
        };
        points.push(Vector3::new(
            get(["x", "x"])?,
            get(["y", "y"])?,
            get(["z", "z"])?,
        ));
        if has_normals {
            normals.push(Vector3::new(
                get(["nx", "normal_x"])?,
                get(["ny", "normal_y"])?,
                get(["nz", "normal_z"])?,
            ));
        }
    }
    Ok(Raw {
        points,
        normals: has_normals.then_some(normals),
        sensor: None,
    })
}

fn read_xyz(path: &Path) -> Result<Raw, HftsError> {
    let file = std::fs::File::open(path).map_err(|e| io_err(path, e))?;
    let mut points = Vec::new();
    let mut normals = Vec::new();
    let mut columns = None;
    for (ln, line) in BufReader::new(file).lines().enumerate() {
        let line = line.map_err(|e| io_err(path, e))?;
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

#[derive(Debug)]
struct PcdField {
    name: String,
    size: usize,
    kind: u8,
    count: usize,
}

fn read_pcd(path: &Path) -> Result<Raw, HftsError> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .map_err(|e| io_err(path, e))?;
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
            let raw = lzf_decompress(&body[8..8 + csize], usize_)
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

/// LZF decompression (the format PCL's `binary_compressed` uses).
pub fn lzf_decompress(input: &[u8], out_len: usize) -> Result<Vec<u8>, &'static str> {
    let mut out = Vec::with_capacity(out_len);
    let mut i = 0;
    while i < input.len() {
        let ctrl = input[i] as usize;
        i += 1;
        if ctrl < 32 {
            let len = ctrl + 1;
            if i + len > input.len() {
                return Err("literal run past the end of the input");
            }
            out.extend_from_slice(&input[i..i + len]);
            i += len;
        } else {
            let mut len = ctrl >> 5;
            if len == 7 {
                len += *input.get(i).ok_or("truncated back-reference")? as usize;
                i += 1;
            }
            len += 2;
            let back = ((ctrl & 0x1f) << 8)
                + *input.get(i).ok_or("truncated back-reference")? as usize
                + 1;
            i += 1;
            if back > out.len() {
                return Err("back-reference before the start of the output");
            }
            let start = out.len() - back;
            for k in 0..len {
                let b = out[start + k];
                out.push(b);
            }
        }
        if out.len() > out_len {
            return Err("output longer than announced");
        }
    }
    if out.len() != out_len {
        return Err("output shorter than announced");
    }
    Ok(out)
}

/// LZF "compression" with literal runs only: valid LZF that every decoder reads (used to
/// write `binary_compressed` test files; it does not compress).
pub fn lzf_literal(input: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(input.len() + input.len() / 32 + 1);
    for chunk in input.chunks(32) {
        out.push((chunk.len() - 1) as u8);
        out.extend_from_slice(chunk);
    }
    out
}
