//! Reading OBJ (tobj), STL ASCII/binary (stl_io) and PLY ASCII/binary (ply-rs) into raw
//! polygon soups, and writing PLY scenes.

use crate::MeshError;
use std::io::{BufReader, Write};
use std::path::Path;

/// Vertices and polygons as read from a file, before any validation.
#[derive(Debug, Clone, Default)]
pub struct RawMesh {
    /// Vertex positions.
    pub positions: Vec<[f64; 3]>,
    /// Polygons as vertex-index lists (triangles mostly).
    pub polygons: Vec<Vec<u64>>,
}

/// Reads a mesh file by extension (`.obj`, `.stl`, `.ply`, case-insensitive).
pub fn read_raw(path: &Path) -> Result<RawMesh, MeshError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "obj" => read_obj(path),
        "stl" => read_stl(path),
        "ply" => read_ply(path),
        _ => Err(MeshError::UnsupportedFormat {
            path: path.to_path_buf(),
        }),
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

fn read_obj(path: &Path) -> Result<RawMesh, MeshError> {
    if !path.exists() {
        return Err(io_err(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        ));
    }
    let opts = tobj::LoadOptions {
        single_index: false,
        triangulate: false,
        ignore_points: true,
        ignore_lines: true,
    };
    // Materials are irrelevant to geometry; a missing .mtl is not an error.
    let (models, _materials) = tobj::load_obj(path, &opts).map_err(|e| match e {
        tobj::LoadError::OpenFileFailed => io_err(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, "cannot open"),
        ),
        other => parse_err(path, other),
    })?;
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

fn read_stl(path: &Path) -> Result<RawMesh, MeshError> {
    let file = std::fs::File::open(path).map_err(|e| io_err(path, e))?;
    // A binary STL (no leading `solid`) is an 80-byte header, a triangle count and 50 bytes per
    // triangle: a count that disagrees with the size means a truncated file or a wrong header,
    // and reading it would use only part of the triangles (or run past the data).
    let len = file.metadata().map_err(|e| io_err(path, e))?.len();
    let mut head = [0u8; 84];
    {
        use std::io::Read;
        let mut f = &file;
        let mut got = 0;
        while got < 84 {
            match f.read(&mut head[got..]).map_err(|e| io_err(path, e))? {
                0 => break,
                n => got += n,
            }
        }
        if got == 84 && !head.starts_with(b"solid") {
            let count = u32::from_le_bytes([head[80], head[81], head[82], head[83]]) as u64;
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
    }
    let file = std::fs::File::open(path).map_err(|e| io_err(path, e))?;
    let mut reader = BufReader::new(file);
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

/// A numeric PLY property as f64 (`None` for lists); shared with the point-cloud reader of `hfts`.
pub fn ply_scalar(p: &ply_rs::ply::Property) -> Option<f64> {
    use ply_rs::ply::Property;
    Some(match p {
        Property::Char(v) => *v as f64,
        Property::UChar(v) => *v as f64,
        Property::Short(v) => *v as f64,
        Property::UShort(v) => *v as f64,
        Property::Int(v) => *v as f64,
        Property::UInt(v) => *v as f64,
        Property::Float(v) => *v as f64,
        Property::Double(v) => *v,
        _ => return None,
    })
}

fn read_ply(path: &Path) -> Result<RawMesh, MeshError> {
    use ply_rs::parser::Parser;
    use ply_rs::ply::{DefaultElement, Property};
    let file = std::fs::File::open(path).map_err(|e| io_err(path, e))?;
    let mut reader = BufReader::new(file);
    let parser = Parser::<DefaultElement>::new();
    let ply = parser
        .read_ply(&mut reader)
        .map_err(|e| parse_err(path, e))?;
    let scalar = ply_scalar;
    // Signed index lists: a negative index is an error of its own (it used to wrap and be
    // reported as index 18446744073709551611).
    let signed = |v: Vec<i64>| -> Result<Vec<u64>, i64> {
        v.into_iter()
            .map(|x| u64::try_from(x).map_err(|_| x))
            .collect()
    };
    let list = |p: &Property| -> Option<Result<Vec<u64>, i64>> {
        Some(match p {
            Property::ListChar(v) => signed(v.iter().map(|&x| x as i64).collect()),
            Property::ListUChar(v) => Ok(v.iter().map(|&x| x as u64).collect()),
            Property::ListShort(v) => signed(v.iter().map(|&x| x as i64).collect()),
            Property::ListUShort(v) => Ok(v.iter().map(|&x| x as u64).collect()),
            Property::ListInt(v) => signed(v.iter().map(|&x| x as i64).collect()),
            Property::ListUInt(v) => Ok(v.iter().map(|&x| x as u64).collect()),
            _ => return None,
        })
    };
    let mut raw = RawMesh::default();
    let vertices = ply
        .payload
        .get("vertex")
        .ok_or_else(|| parse_err(path, "no `vertex` element"))?;
    for (i, v) in vertices.iter().enumerate() {
        let mut p = [0.0; 3];
        for (k, name) in ["x", "y", "z"].iter().enumerate() {
            p[k] = v
                .get(*name)
                .and_then(scalar)
                .ok_or_else(|| parse_err(path, format!("vertex {i} has no numeric `{name}`")))?;
        }
        raw.positions.push(p);
    }
    if let Some(faces) = ply.payload.get("face") {
        for (i, f) in faces.iter().enumerate() {
            let idx = f
                .get("vertex_indices")
                .or_else(|| f.get("vertex_index"))
                .and_then(list)
                .ok_or_else(|| parse_err(path, format!("face {i} has no `vertex_indices` list")))?
                .map_err(|x| {
                    parse_err(path, format!("face {i} has a negative vertex index {x}"))
                })?;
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
