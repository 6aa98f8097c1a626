//! Scenes a person can open in a common viewer (MeshLab, CloudCompare, Blender): the fingertip
//! space coloured by penalty beside the partitions of one hierarchy level.

use crate::cloud::{bounds, write_points_ply};
use crate::{FingertipHierarchy, FingertipSpace, HftsError, Vector3};
use std::path::Path;

/// The jet colour map on [0, 1].
pub fn jet(t: f64) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0);
    let c = |x: f64| (255.0 * (1.5 - (4.0 * t - x).abs()).clamp(0.0, 1.0)) as u8;
    [c(3.0), c(2.0), c(1.0)]
}

/// A well-spread colour for partition `k` (golden-ratio hue steps, full saturation).
pub fn palette(k: usize) -> [u8; 3] {
    let h = (k as f64 * 0.618_033_988_749_895).fract() * 6.0;
    let v = 0.95;
    let s = if k % 2 == 0 { 0.85 } else { 0.6 };
    let i = h.floor() as i32;
    let f = h - i as f64;
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - s * f), v * (1.0 - s * (1.0 - f)));
    let (r, g, b) = match i {
        0 => (v, t, p),
        1 => (q, v, p),
        2 => (p, v, t),
        3 => (p, q, v),
        4 => (t, p, v),
        _ => (v, p, q),
    };
    [(r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8]
}

/// Colours of units by penalty: jet over the space's penalty range.
pub fn penalty_colours(space: &FingertipSpace) -> Vec<[u8; 3]> {
    let lo = space
        .penalties
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let hi = space
        .penalties
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    space
        .penalties
        .iter()
        .map(|w| jet(if hi > lo { (w - lo) / (hi - lo) } else { 1.0 }))
        .collect()
}

/// Writes a PLY point set: on the left the units coloured by penalty (jet, blue = near a
/// rejected point) with the rejected candidates in light grey; on the right, shifted along x by
/// 1.2 object widths, the units coloured by their partition on `level`. Scalar properties
/// `penalty` and `partition` (−1 for rejected points) are written too.
pub fn write_scene(
    path: &Path,
    space: &FingertipSpace,
    graph: &FingertipHierarchy,
    level: usize,
) -> Result<(), HftsError> {
    if level >= graph.levels() {
        return Err(HftsError::param(
            "level",
            level,
            "the hierarchy has no such level",
        ));
    }
    let mut all = space.points.clone();
    all.extend_from_slice(&space.rejected);
    let (lo, hi) = bounds(&all);
    let shift = Vector3::new(1.2 * (hi.x - lo.x).max(1e-9), 0.0, 0.0);
    let labels = graph.partition_labels(level, space.len());
    let mut pts = Vec::new();
    let mut normals = Vec::new();
    let mut colours = Vec::new();
    let (mut pen, mut part) = (Vec::new(), Vec::new());
    let pc = penalty_colours(space);
    for i in 0..space.len() {
        pts.push(space.points[i]);
        normals.push(space.normals[i]);
        colours.push(pc[i]);
        pen.push(space.penalties[i]);
        part.push(labels[i] as f64);
    }
    for p in &space.rejected {
        pts.push(*p);
        normals.push(Vector3::z());
        colours.push([225, 225, 225]);
        pen.push(0.0);
        part.push(-1.0);
    }
    for i in 0..space.len() {
        pts.push(space.points[i] + shift);
        normals.push(space.normals[i]);
        colours.push(palette(labels[i] as usize));
        pen.push(space.penalties[i]);
        part.push(labels[i] as f64);
    }
    write_points_ply(
        path,
        &pts,
        Some(&normals),
        &colours,
        &[("penalty", pen), ("partition", part)],
    )
}
