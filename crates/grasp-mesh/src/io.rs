//! Reading OBJ (tobj), STL ASCII/binary (stl_io) and PLY ASCII/binary ([`crate::ply`]) into raw
//! polygon soups, and writing PLY scenes.

use crate::MeshError;
use std::io::Write;
use std::path::Path;

/// Vertices and polygons as read from a file, before any validation.
#[derive(Debug, Clone, Default)]
pub struct RawMesh {
    /// Vertex positions.
    pub positions: Vec<[f64; 3]>,
    /// Polygons as vertex-index lists (triangles mostly).
    pub polygons: Vec<Vec<u64>>,
}

/// A mesh file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    /// Wavefront OBJ (polygons are fan-triangulated; materials ignored).
    Obj,
    /// STL, ASCII or binary.
    Stl,
    /// PLY, ASCII or binary.
    Ply,
}

impl MeshFormat {
    /// The format of a path's extension (`.obj`, `.stl`, `.ply`, case-insensitive).
    pub fn of_path(path: &Path) -> Option<Self> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        match ext.as_str() {
            "obj" => Some(Self::Obj),
            "stl" => Some(Self::Stl),
            "ply" => Some(Self::Ply),
            _ => None,
        }
    }
}

/// Reads a mesh file by extension (`.obj`, `.stl`, `.ply`, case-insensitive).
pub fn read_raw(path: &Path) -> Result<RawMesh, MeshError> {
    let format = MeshFormat::of_path(path).ok_or_else(|| MeshError::UnsupportedFormat {
        path: path.to_path_buf(),
    })?;
    let bytes = std::fs::read(path).map_err(|e| io_err(path, e))?;
    read_raw_bytes(&bytes, format, path)
}

/// Reads a mesh from memory; `origin` names it in errors.
pub fn read_raw_bytes(
    bytes: &[u8],
    format: MeshFormat,
    origin: &Path,
) -> Result<RawMesh, MeshError> {
    match format {
        MeshFormat::Obj => read_obj(bytes, origin),
        MeshFormat::Stl => read_stl(bytes, origin),
        MeshFormat::Ply => read_ply(bytes, origin),
    }
}

fn io_err(path: &Path, source: std::io::Error) -> MeshError {
    MeshError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn parse_err(path: &Path, reason: impl std::fmt::Display) -> MeshError {
    MeshError::Parse {
        path: path.to_path_buf(),
        reason: reason.to_string(),
    }
}

fn read_obj(bytes: &[u8], path: &Path) -> Result<RawMesh, MeshError> {
    let opts = tobj::LoadOptions {
        single_index: false,
        triangulate: false,
        ignore_points: true,
        ignore_lines: true,
    };
    // Materials are irrelevant to geometry: `mtllib` lines are not followed.
    let (models, _materials) = tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &opts, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| parse_err(path, e))?;
    let mut raw = RawMesh::default();
    for m in models {
        let mesh = m.mesh;
        let base = raw.positions.len() as u64;
        for p in mesh.positions.chunks_exact(3) {
            raw.positions.push([p[0], p[1], p[2]]);
        }
        let mut at = 0usize;
        if mesh.face_arities.is_empty() {
            for t in mesh.indices.chunks(3) {
                raw.polygons
                    .push(t.iter().map(|&i| base + i as u64).collect());
            }
        } else {
            for &n in &mesh.face_arities {
                let n = n as usize;
                let end = (at + n).min(mesh.indices.len());
                raw.polygons.push(
                    mesh.indices[at..end]
                        .iter()
                        .map(|&i| base + i as u64)
                        .collect(),
                );
                at = end;
            }
        }
    }
    Ok(raw)
}

fn read_stl(bytes: &[u8], path: &Path) -> Result<RawMesh, MeshError> {
    // A binary STL (no leading `solid`) is an 80-byte header, a triangle count and 50 bytes per
    // triangle: a count that disagrees with the size means a truncated file or a wrong header,
    // and reading it would use only part of the triangles (or run past the data).
    let len = bytes.len() as u64;
    if bytes.len() >= 84 && !bytes.starts_with(b"solid") {
        let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        if 84 + 50 * count != len {
            return Err(parse_err(
                path,
                format!(
                    "binary STL: the header counts {count} triangles but the file's {len} bytes \
                     hold {:.1} (84 + 50 per triangle): truncated, or a wrong header",
                    (len as f64 - 84.0) / 50.0
                ),
            ));
        }
    }
    let mut reader = std::io::Cursor::new(bytes);
    let mesh = stl_io::read_stl(&mut reader).map_err(|e| parse_err(path, e))?;
    Ok(RawMesh {
        positions: mesh
            .vertices
            .iter()
            .map(|v| [v[0] as f64, v[1] as f64, v[2] as f64])
            .collect(),
        polygons: mesh
            .faces
            .iter()
            .map(|f| f.vertices.iter().map(|&i| i as u64).collect())
            .collect(),
    })
}

fn read_ply(bytes: &[u8], path: &Path) -> Result<RawMesh, MeshError> {
    let ply = crate::ply::Ply::parse(bytes).map_err(|e| parse_err(path, e))?;
    let vertices = ply
        .element("vertex")
        .ok_or_else(|| parse_err(path, "no `vertex` element"))?;
    let coord = |name: &str| {
        vertices
            .scalar(name)
            .ok_or_else(|| parse_err(path, format!("vertices have no numeric `{name}`")))
    };
    let (x, y, z) = (coord("x")?, coord("y")?, coord("z")?);
    let mut raw = RawMesh {
        positions: (0..vertices.rows).map(|i| [x[i], y[i], z[i]]).collect(),
        polygons: Vec::new(),
    };
    if let Some(faces) = ply.element("face") {
        let lists = faces
            .list("vertex_indices")
            .or_else(|| faces.list("vertex_index"))
            .ok_or_else(|| parse_err(path, "faces have no `vertex_indices` list"))?;
        raw.polygons.reserve(faces.rows);
        for (i, l) in lists.enumerate() {
            let idx = l
                .iter()
                .map(|&v| {
                    // A negative index is an error of its own (it used to wrap and be reported
                    // as index 18446744073709551611).
                    if v < 0.0 || v.fract() != 0.0 {
                        Err(parse_err(
                            path,
                            format!(
                                "face {i} has a negative vertex index {v} (or not a whole number)"
                            ),
                        ))
                    } else {
                        Ok(v as u64)
                    }
                })
                .collect::<Result<Vec<u64>, MeshError>>()?;
            raw.polygons.push(idx);
        }
    }
    Ok(raw)
}

/// Writes an ASCII PLY with per-vertex colours: a scene any mesh viewer opens (MeshLab, Blender,
/// CloudCompare). `colors` must match `positions` in length.
pub fn write_ply(
    path: &Path,
    positions: &[[f64; 3]],
    colors: &[[u8; 3]],
    faces: &[[u32; 3]],
) -> Result<(), MeshError> {
    let file = std::fs::File::create(path).map_err(|e| io_err(path, e))?;
    let mut w = std::io::BufWriter::new(file);
    let res = (|| -> std::io::Result<()> {
        writeln!(w, "ply\nformat ascii 1.0\ncomment written by grasp-mesh")?;
        writeln!(w, "element vertex {}", positions.len())?;
        writeln!(
            w,
            "property float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue"
        )?;
        writeln!(
            w,
            "element face {}\nproperty list uchar int vertex_indices\nend_header",
            faces.len()
        )?;
        for (p, c) in positions.iter().zip(colors) {
            writeln!(w, "{} {} {} {} {} {}", p[0], p[1], p[2], c[0], c[1], c[2])?;
        }
        for f in faces {
            writeln!(w, "3 {} {} {}", f[0], f[1], f[2])?;
        }
        w.flush()
    })();
    res.map_err(|e| io_err(path, e))
}
