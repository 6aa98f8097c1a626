//! Point clouds with normals: reading PLY, PCD (ASCII, binary and binary_compressed, as PCL
//! writes them) and XYZ; sampling from meshes; subsampling; writing PLY scenes.
//!
//! Clouds keep the input's frame and units (the experiments use metres, like the thesis).
//! The readers live in one file per format ([`CloudFormat`]); each reads from memory.

mod lzf;
mod pcd;
mod ply;
mod xyz;

pub use ply::write_points_ply;

use crate::error::io_err;
use crate::{HftsError, Vector3};
use grasp_mesh::Mesh;
use rand::Rng;
use std::collections::HashMap;
use std::path::Path;

/// A point-cloud file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CloudFormat {
    /// PLY, ASCII or binary (`x y z`, optional `nx ny nz` or `normal_x …`).
    Ply,
    /// PCL's PCD: `DATA ascii`, `binary` or `binary_compressed`; `VIEWPOINT` becomes the sensor.
    Pcd,
    /// Whitespace/comma-separated text: `x y z` or `x y z nx ny nz` per line (`.xyz`, `.txt`,
    /// `.pts`).
    Xyz,
}

impl CloudFormat {
    /// The format of a path's extension (case-insensitive).
    pub fn of_path(path: &Path) -> Option<Self> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        match ext.as_str() {
            "ply" => Some(Self::Ply),
            "pcd" => Some(Self::Pcd),
            "xyz" | "txt" | "pts" => Some(Self::Xyz),
            _ => None,
        }
    }
}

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
        let format = CloudFormat::of_path(path).ok_or_else(|| HftsError::UnsupportedFormat {
            path: path.to_path_buf(),
        })?;
        let bytes = std::fs::read(path).map_err(|e| io_err(path, e))?;
        Self::from_bytes(&path.display().to_string(), &bytes, format, nan)
    }

    /// Reads a cloud held in memory; `name` names it in errors and becomes its name.
    pub fn from_bytes(
        name: &str,
        bytes: &[u8],
        format: CloudFormat,
        nan: NanPolicy,
    ) -> Result<Self, HftsError> {
        let path = Path::new(name);
        let raw = match format {
            CloudFormat::Ply => ply::read_ply(bytes, path)?,
            CloudFormat::Pcd => pcd::read_pcd(bytes, path)?,
            CloudFormat::Xyz => xyz::read_xyz(bytes, path)?,
        };
        let mut c = Self::with_policy(name.to_string(), raw.points, raw.normals, nan)?;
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
        // Cells relative to the box corner, neighbours by saturating steps: far or huge
        // coordinates (1e300 with a 1 mm spacing) saturate the key instead of overflowing.
        let (lo, _) = bounds(&self.points);
        let cell = |p: &Vector3| -> [i64; 3] {
            [
                ((p.x - lo.x) / spacing).floor() as i64,
                ((p.y - lo.y) / spacing).floor() as i64,
                ((p.z - lo.z) / spacing).floor() as i64,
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
                        if let Some(v) = grid.get(&[
                            c[0].saturating_add(dx),
                            c[1].saturating_add(dy),
                            c[2].saturating_add(dz),
                        ]) {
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

/// A cloud as a reader found it, before validation.
pub(crate) struct Raw {
    pub(crate) points: Vec<Vector3>,
    pub(crate) normals: Option<Vec<Vector3>>,
    pub(crate) sensor: Option<Vector3>,
}
