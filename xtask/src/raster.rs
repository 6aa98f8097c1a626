//! Shaded pictures of triangle meshes (object and hand links): an orthographic z-buffer
//! rasteriser, two-sided Lambert shading darkened with depth, panels as PNG embedded in one
//! SVG with their titles (so the report shows them and `rsvg-convert` turns them into a PNG).

use anyhow::Result;
use base64::Engine as _;
use grasp_mesh::Vector3;
use std::fmt::Write as _;
use std::path::Path;

/// A triangle and its colour.
pub struct Tri {
    pub p: [Vector3; 3],
    pub colour: [u8; 3],
}

/// One panel: triangles, markers (drawn on top as dots) and a title.
pub struct Panel {
    pub title: String,
    pub tris: Vec<Tri>,
    pub markers: Vec<(Vector3, [u8; 3])>,
}

/// Renders `panel` seen along `view` (from the viewer toward the scene) into an RGB image of
/// `size` × `size` pixels.
fn raster(panel: &Panel, view: Vector3, size: usize) -> Vec<u8> {
    // The same screen axes as the flat pictures', for the opposite convention of `view`.
    let (back, right, up) = crate::render::view_basis(-view);
    let v = -back;
    let light = (-v * 0.7 + up * 0.5 - right * 0.3).normalize();
    let mut img = vec![255u8; size * size * 3];
    if panel.tris.is_empty() {
        return img;
    }
    // Fit the scene.
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for t in &panel.tris {
        for p in &t.p {
            let c = [p.dot(&right), p.dot(&up), p.dot(&v)];
            for k in 0..3 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
        }
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
    let scale = 0.92 * size as f64 / span;
    let (cx, cy) = ((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0);
    let to_px = |p: &Vector3| -> (f64, f64, f64) {
        (
            size as f64 / 2.0 + (p.dot(&right) - cx) * scale,
            size as f64 / 2.0 - (p.dot(&up) - cy) * scale,
            p.dot(&v),
        )
    };
    let depth_span = (hi[2] - lo[2]).max(1e-9);
    let mut z = vec![f64::INFINITY; size * size];
    for t in &panel.tris {
        let n = (t.p[1] - t.p[0]).cross(&(t.p[2] - t.p[0]));
        let nn = n.norm();
        if nn <= 0.0 || !nn.is_finite() {
            continue;
        }
        let lambert = (n / nn).dot(&light).abs();
        let q = t.p.map(|p| to_px(&p));
        let (x0, x1) = pixels([q[0].0, q[1].0, q[2].0], size);
        let (y0, y1) = pixels([q[0].1, q[1].1, q[2].1], size);
        let area = (q[1].0 - q[0].0) * (q[2].1 - q[0].1) - (q[2].0 - q[0].0) * (q[1].1 - q[0].1);
        if area.abs() < 1e-12 {
            continue;
        }
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let w0 = ((q[1].0 - px) * (q[2].1 - py) - (q[2].0 - px) * (q[1].1 - py)) / area;
                let w1 = ((q[2].0 - px) * (q[0].1 - py) - (q[0].0 - px) * (q[2].1 - py)) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let d = w0 * q[0].2 + w1 * q[1].2 + w2 * q[2].2;
                let i = y * size + x;
                if d >= z[i] {
                    continue;
                }
                z[i] = d;
                // Nearer is brighter: depth runs from the viewer (lo) away (hi).
                let fade = 1.0 - 0.45 * ((d - lo[2]) / depth_span).clamp(0.0, 1.0);
                let shade = (0.22 + 0.78 * lambert) * fade;
                for k in 0..3 {
                    img[i * 3 + k] = (t.colour[k] as f64 * shade).round().clamp(0.0, 255.0) as u8;
                }
            }
        }
    }
    for (p, c) in &panel.markers {
        let (mx, my, _) = to_px(p);
        let r = (size as f64 / 80.0).max(2.5);
        for y in (my - r - 1.0).max(0.0) as usize..((my + r + 1.0).min(size as f64 - 1.0)) as usize
        {
            for x in
                (mx - r - 1.0).max(0.0) as usize..((mx + r + 1.0).min(size as f64 - 1.0)) as usize
            {
                let dd = ((x as f64 + 0.5 - mx).powi(2) + (y as f64 + 0.5 - my).powi(2)).sqrt();
                let i = (y * size + x) * 3;
                if dd <= r {
                    img[i..i + 3].copy_from_slice(c);
                } else if dd <= r + 1.0 {
                    img[i..i + 3].copy_from_slice(&[0, 0, 0]);
                }
            }
        }
    }
    img
}

/// The pixel range covering coordinates `c`, clamped to an image of `size` pixels.
fn pixels(c: [f64; 3], size: usize) -> (usize, usize) {
    let top = size as f64 - 1.0;
    let lo = c.iter().copied().fold(f64::INFINITY, f64::min).floor();
    let hi = c.iter().copied().fold(f64::NEG_INFINITY, f64::max).ceil();
    (lo.clamp(0.0, top) as usize, hi.clamp(0.0, top) as usize)
}

fn png_bytes(img: &[u8], size: usize) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, size as u32, size as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header()?;
        w.write_image_data(img)?;
    }
    Ok(out)
}

/// Renders the panels in a grid of `cols.len()` columns under column titles, with a row title
/// left of each row; each panel `size` px square with its own caption under it, into an SVG at
/// `path`.
pub fn render_grid(
    path: &Path,
    panels: &[Panel],
    (rows, cols): (&[String], &[String]),
    view: Vector3,
    size: usize,
) -> Result<()> {
    let ncols = cols.len().max(1);
    let nrows = panels.len().div_ceil(ncols);
    let left = if rows.iter().all(|r| r.is_empty()) {
        0.0
    } else {
        175.0
    };
    let (top, cap) = (22.0, 18.0);
    let (cw, ch) = (size as f64, size as f64 + cap);
    let (w, h) = (left + cw * ncols as f64, top + ch * nrows as f64);
    let esc = |t: &str| t.replace('&', "&amp;").replace('<', "&lt;");
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}"><rect width="100%" height="100%" fill="white"/>"#
    );
    for (c, t) in cols.iter().enumerate() {
        let _ = writeln!(
            s,
            r#"<text x="{}" y="15" font-family="sans-serif" font-size="13" font-weight="bold" text-anchor="middle">{}</text>"#,
            left + (c as f64 + 0.5) * cw,
            esc(t)
        );
    }
    for (r, t) in rows.iter().enumerate().take(nrows) {
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" font-family="sans-serif" font-size="13" font-weight="bold" text-anchor="end">{}</text>"#,
            left - 8.0,
            top + r as f64 * ch + cw / 2.0,
            esc(t)
        );
    }
    for (k, p) in panels.iter().enumerate() {
        let (x, y) = (
            left + (k % ncols) as f64 * cw,
            top + (k / ncols) as f64 * ch,
        );
        let img = png_bytes(&raster(p, view, size), size)?;
        let b64 = base64::engine::general_purpose::STANDARD.encode(img);
        let _ = writeln!(
            s,
            r#"<image x="{x}" y="{y}" width="{size}" height="{size}" href="data:image/png;base64,{b64}"/><text x="{}" y="{}" font-family="sans-serif" font-size="11" fill="dimgray" text-anchor="middle">{}</text>"#,
            x + cw / 2.0,
            y + size as f64 + 13.0,
            esc(&p.title)
        );
    }
    s.push_str("</svg>\n");
    std::fs::write(path, s)?;
    Ok(())
}
