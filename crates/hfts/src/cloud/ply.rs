//! PLY point clouds: reading (ASCII or binary, via [`grasp_mesh::ply`]) and writing coloured
//! ASCII scenes.

use super::Raw;
use crate::error::{io_err, parse_err};
use crate::{HftsError, Vector3};
use std::io::Write;
use std::path::Path;

/// Writes an ASCII PLY of coloured points (with normals when given) and optional extra
/// integer/float scalar properties per vertex (`(name, values)`), which CloudCompare and
/// MeshLab show as scalar fields. Normals and scalars need one value per point.
pub fn write_points_ply(
    path: &Path,
    points: &[Vector3],
    normals: Option<&[Vector3]>,
    colors: &[[u8; 3]],
    scalars: &[(&str, Vec<f64>)],
) -> Result<(), HftsError> {
    if normals.is_some_and(|n| n.len() != points.len())
        || scalars.iter().any(|(_, v)| v.len() != points.len())
    {
        return Err(HftsError::param(
            "normals/scalars",
            path.display(),
            "need one value per point",
        ));
    }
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

pub(super) fn read_ply(bytes: &[u8], path: &Path) -> Result<Raw, HftsError> {
    let ply = grasp_mesh::ply::Ply::parse(bytes).map_err(|e| parse_err(path, e))?;
    let vertices = ply
        .element("vertex")
        .ok_or_else(|| parse_err(path, "no `vertex` element"))?;
    let get = |names: [&str; 2]| names.iter().find_map(|n| vertices.scalar(n));
    let need = |names: [&str; 2]| {
        get(names)
            .ok_or_else(|| parse_err(path, format!("vertices have no numeric `{}`", names[0])))
    };
    let (x, y, z) = (need(["x", "x"])?, need(["y", "y"])?, need(["z", "z"])?);
    let points = (0..vertices.rows)
        .map(|i| Vector3::new(x[i], y[i], z[i]))
        .collect();
    let normals = match (
        get(["nx", "normal_x"]),
        get(["ny", "normal_y"]),
        get(["nz", "normal_z"]),
    ) {
        (Some(a), Some(b), Some(c)) => Some(
            (0..vertices.rows)
                .map(|i| Vector3::new(a[i], b[i], c[i]))
                .collect(),
        ),
        _ => None,
    };
    Ok(Raw {
        points,
        normals,
        sensor: None,
    })
}
