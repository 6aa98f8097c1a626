//! Flat-shaded SVG pictures of meshes with grasps (orthographic, painter's algorithm).

use anyhow::Result;
use grasp_mesh::{Mesh, Vector3};
use std::fmt::Write as _;
use std::path::Path;

/// The orthographic frame of a picture seen from `view` (the direction toward the viewer):
/// `view` normalised, and the screen's right and up axes (up as near world z as the view
/// allows).
pub fn view_basis(view: Vector3) -> (Vector3, Vector3, Vector3) {
    let v = view.normalize();
    let up0 = if v.z.abs() < 0.9 {
        Vector3::z()
    } else {
        Vector3::y()
    };
    let right = up0.cross(&v).normalize();
    let up = v.cross(&right);
    (v, right, up)
}

/// One picture: a mesh (normalised frame) seen along `view`, with contact points and paths.
pub struct Scene<'a> {
    pub mesh: &'a Mesh,
    pub title: String,
    /// Contacts (normalised frame) and their colour.
    pub points: Vec<(Vector3, &'static str)>,
    /// Polylines (normalised frame), e.g. contact paths over the levels.
    pub paths: Vec<(Vec<Vector3>, &'static str)>,
}

/// Renders scenes side by side into one SVG; every panel is 320 × 320 px.
pub fn render(path: &Path, scenes: &[Scene<'_>], view: Vector3) -> Result<()> {
    let size = 320.0;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}" height="{}" viewBox="0 0 {} {}"><rect width="100%" height="100%" fill="white"/>"#,
        size * scenes.len() as f64,
        size + 24.0,
        size * scenes.len() as f64,
        size + 24.0
    );
    let (v, right, up) = view_basis(view);
    let light = (v * 0.8 + up * 0.4 + right * 0.2).normalize();
    let proj = |p: &Vector3, ox: f64| -> (f64, f64) {
        (
            ox + size / 2.0 + p.dot(&right) * size * 0.45,
            24.0 + size / 2.0 - p.dot(&up) * size * 0.45,
        )
    };
    for (k, sc) in scenes.iter().enumerate() {
        let ox = k as f64 * size;
        let _ = writeln!(
            s,
            r#"<text x="{}" y="16" font-family="sans-serif" font-size="13" text-anchor="middle">{}</text>"#,
            ox + size / 2.0,
            sc.title
        );
        let m = sc.mesh;
        let mut order: Vec<usize> = (0..m.face_count())
            .filter(|&f| m.normals()[f].dot(&v) > 0.0)
            .collect();
        // Far to near: smaller depth (towards the viewer is +v) first.
        order.sort_by(|&a, &b| {
            m.midpoints()[a]
                .dot(&v)
                .total_cmp(&m.midpoints()[b].dot(&v))
        });
        for f in order {
            let shade = (0.25 + 0.75 * m.normals()[f].dot(&light).max(0.0)).min(1.0);
            let g = (70.0 + 170.0 * shade) as u8;
            let pts: Vec<String> = m.faces()[f]
                .iter()
                .map(|&i| {
                    let (x, y) = proj(&m.vertices()[i as usize], ox);
                    format!("{x:.1},{y:.1}")
                })
                .collect();
            let _ = writeln!(
                s,
                r#"<polygon points="{}" fill="rgb({g},{g},{})" stroke="rgb({g},{g},{})" stroke-width="0.3"/>"#,
                pts.join(" "),
                g.saturating_add(12),
                g.saturating_add(12)
            );
        }
        for (line, colour) in &sc.paths {
            let pts: Vec<String> = line
                .iter()
                .map(|p| {
                    let (x, y) = proj(p, ox);
                    format!("{x:.1},{y:.1}")
                })
                .collect();
            let _ = writeln!(
                s,
                r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="1.5" stroke-dasharray="3,2"/>"#,
                pts.join(" ")
            );
        }
        for (p, colour) in &sc.points {
            let (x, y) = proj(p, ox);
            let hidden = p.dot(&v) < 0.0;
            let _ = writeln!(
                s,
                r#"<circle cx="{x:.1}" cy="{y:.1}" r="5" fill="{colour}" fill-opacity="{}" stroke="black" stroke-width="1"/>"#,
                if hidden { 0.35 } else { 1.0 }
            );
        }
    }
    s.push_str("</svg>\n");
    std::fs::write(path, s)?;
    Ok(())
}

/// One panel of a point picture: positions, outward normals (back-facing points are hidden)
/// and SVG colours.
pub struct PointPanel {
    pub title: String,
    pub points: Vec<(Vector3, Vector3, String)>,
    /// Drawn after (on top of) `points`, larger.
    pub overlay: Vec<(Vector3, Vector3, String)>,
}

/// Renders point panels side by side (orthographic along `view`, far to near, each panel
/// scaled to its points); 320 × 320 px per panel.
pub fn render_points(path: &Path, panels: &[PointPanel], view: Vector3) -> Result<()> {
    let size = 320.0;
    let mut s = String::new();
    let w = size * panels.len() as f64;
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{}" viewBox="0 0 {w} {}"><rect width="100%" height="100%" fill="white"/>"#,
        size + 24.0,
        size + 24.0
    );
    let (v, right, up) = view_basis(view);
    for (k, panel) in panels.iter().enumerate() {
        let ox = k as f64 * size;
        let _ = writeln!(
            s,
            r#"<text x="{}" y="16" font-family="sans-serif" font-size="13" text-anchor="middle">{}</text>"#,
            ox + size / 2.0,
            panel.title
        );
        let all: Vec<&Vector3> = panel
            .points
            .iter()
            .chain(&panel.overlay)
            .map(|p| &p.0)
            .collect();
        if all.is_empty() {
            continue;
        }
        let c = all.iter().copied().sum::<Vector3>() / all.len() as f64;
        let ext = all
            .iter()
            .map(|p| ((*p - c).dot(&right)).abs().max(((*p - c).dot(&up)).abs()))
            .fold(1e-12, f64::max);
        let scale = size * 0.45 / ext;
        for (layer, radius) in [(&panel.points, 2.0), (&panel.overlay, 2.8)] {
            let mut order: Vec<usize> = (0..layer.len())
                .filter(|&i| layer[i].1.dot(&v) > -0.05)
                .collect();
            order.sort_by(|&a, &b| layer[a].0.dot(&v).total_cmp(&layer[b].0.dot(&v)));
            for i in order {
                let (p, _, col) = &layer[i];
                let d = p - c;
                let _ = writeln!(
                    s,
                    r#"<circle cx="{:.1}" cy="{:.1}" r="{radius}" fill="{col}"/>"#,
                    ox + size / 2.0 + d.dot(&right) * scale,
                    24.0 + size / 2.0 - d.dot(&up) * scale
                );
            }
        }
    }
    s.push_str("</svg>\n");
    std::fs::write(path, s)?;
    Ok(())
}
