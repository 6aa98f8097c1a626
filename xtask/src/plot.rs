//! SVG figures for the report (plotters' SVG backend: no fonts or system libraries needed).

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// A view of a line chart: title, x range, y range.
pub type View = (String, (f64, f64), (f64, f64));
/// A bar group: label and `(series, mean, std)` bars.
pub type BarGroup = (String, Vec<(String, f64, f64)>);

/// One line series, optionally with ± error bars.
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub err: Option<Vec<f64>>,
    pub color: RGBColor,
}

/// A layer of scatter points.
pub struct Layer {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub color: RGBAColor,
    pub size: u32,
}

/// One scatter panel.
pub struct Panel {
    pub title: String,
    pub x_desc: String,
    pub y_desc: String,
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    pub layers: Vec<Layer>,
    /// Line segments (e.g. before → after trajectories).
    pub segments: Vec<((f64, f64), (f64, f64))>,
    /// Closed polygons (e.g. the enclosing triangle).
    pub polygons: Vec<Vec<(f64, f64)>>,
}

pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(127, 127, 127),
];

fn e<E: std::fmt::Debug>(err: E) -> anyhow::Error {
    anyhow!("plotting failed: {err:?}")
}

/// Line charts side by side, one per `(title, x_range, y_range)` view, all with the same series.
pub fn line_chart(
    path: &Path,
    views: &[View],
    x_desc: &str,
    y_desc: &str,
    series: &[Series],
) -> Result<()> {
    let w = 520 * views.len() as u32;
    let root = SVGBackend::new(path, (w, 400)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let areas = root.split_evenly((1, views.len()));
    for (area, (title, xr, yr)) in areas.iter().zip(views) {
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .draw()
            .map_err(e)?;
        for s in series {
            let color = s.color;
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|p| p.0 >= xr.0 && p.0 <= xr.1)
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                .map_err(e)?
                .label(s.name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            if let Some(err) = &s.err {
                let bars: Vec<_> = s
                    .points
                    .iter()
                    .zip(err)
                    .filter(|(p, _)| p.0 >= xr.0 && p.0 <= xr.1)
                    .map(|(p, d)| {
                        ErrorBar::new_vertical(p.0, p.1 - d, p.1, p.1 + d, color.filled(), 4)
                    })
                    .collect();
                chart.draw_series(bars).map_err(e)?;
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

fn draw_panel(area: &DrawingArea<SVGBackend, Shift>, p: &Panel) -> Result<()> {
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(34)
        .y_label_area_size(50)
        .build_cartesian_2d(p.x_range.0..p.x_range.1, p.y_range.0..p.y_range.1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(p.x_desc.as_str())
        .y_desc(p.y_desc.as_str())
        .draw()
        .map_err(e)?;
    for poly in &p.polygons {
        let mut pts = poly.clone();
        if let Some(f) = poly.first() {
            pts.push(*f);
        }
        chart
            .draw_series(std::iter::once(PathElement::new(
                pts,
                BLACK.stroke_width(1),
            )))
            .map_err(e)?;
    }
    for s in &p.segments {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![s.0, s.1],
                RGBColor(120, 120, 120).mix(0.5),
            )))
            .map_err(e)?;
    }
    let mut labelled = false;
    for l in &p.layers {
        let color = l.color;
        let size = l.size;
        let series = chart
            .draw_series(
                l.points
                    .iter()
                    .map(|&(x, y)| Circle::new((x, y), size, color.filled())),
            )
            .map_err(e)?;
        if !l.name.is_empty() {
            labelled = true;
            series
                .label(l.name.clone())
                .legend(move |(x, y)| Circle::new((x + 8, y), 4, color.filled()));
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// Scatter panels on a grid of `cols` columns.
pub fn scatter(path: &Path, panels: &[Panel], cols: usize) -> Result<()> {
    let rows = panels.len().div_ceil(cols);
    let root = SVGBackend::new(path, (460 * cols as u32, 400 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let areas = root.split_evenly((rows, cols));
    for (area, p) in areas.iter().zip(panels) {
        draw_panel(area, p)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

/// Heat maps side by side (value grids indexed `[i][j]` over x bin `i`, y bin `j`), one shared
/// colour scale.
pub fn heatmaps(
    path: &Path,
    panels: &[(String, Vec<Vec<f64>>)],
    x_desc: &str,
    y_desc: &str,
) -> Result<()> {
    let root = SVGBackend::new(path, (460 * panels.len() as u32, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let areas = root.split_evenly((1, panels.len()));
    let vmax = panels
        .iter()
        .flat_map(|p| p.1.iter().flatten())
        .fold(0.0f64, |a, &b| a.max(b))
        .max(1e-12);
    for (area, (title, grid)) in areas.iter().zip(panels) {
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(34)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..1.0, 0.0..1.0)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .draw()
            .map_err(e)?;
        let n = grid.len().max(1);
        let m = grid.first().map(|r| r.len()).unwrap_or(1).max(1);
        let cells = grid.iter().enumerate().flat_map(|(i, row)| {
            row.iter()
                .enumerate()
                .filter(|(_, v)| v.is_finite() && **v > 0.0)
                .map(move |(j, &v)| {
                    let t = (v / vmax).clamp(0.0, 1.0);
                    let c = ViridisRGB::get_color(t);
                    Rectangle::new(
                        [
                            (i as f64 / n as f64, j as f64 / m as f64),
                            ((i + 1) as f64 / n as f64, (j + 1) as f64 / m as f64),
                        ],
                        c.filled(),
                    )
                })
        });
        chart.draw_series(cells).map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

/// Grouped bars with error bars: `groups[g] = (label, [(series, mean, std)])`.
pub fn bars(path: &Path, title: &str, y_desc: &str, groups: &[BarGroup]) -> Result<()> {
    let root = SVGBackend::new(path, (640, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let k = groups.first().map(|g| g.1.len()).unwrap_or(1).max(1);
    let ymax = groups
        .iter()
        .flat_map(|g| g.1.iter().map(|b| b.1 + b.2))
        .fold(0.0f64, f64::max)
        .max(1e-9)
        * 1.15;
    let n = groups.len() as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..n, 0.0..ymax)
        .map_err(e)?;
    let labels: Vec<String> = groups.iter().map(|g| g.0.clone()).collect();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(groups.len() * 2 + 1)
        .x_label_formatter(&|x| {
            let i = x.floor() as usize;
            if (x - i as f64 - 0.5).abs() < 0.26 {
                labels.get(i).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_desc(y_desc)
        .draw()
        .map_err(e)?;
    let width = 0.8 / k as f64;
    for s in 0..k {
        let color = PALETTE[s % PALETTE.len()];
        let name = groups.first().map(|g| g.1[s].0.clone()).unwrap_or_default();
        let rects: Vec<_> = groups
            .iter()
            .enumerate()
            .map(|(gi, g)| {
                let x0 = gi as f64 + 0.1 + s as f64 * width;
                Rectangle::new([(x0, 0.0), (x0 + width * 0.9, g.1[s].1)], color.filled())
            })
            .collect();
        chart
            .draw_series(rects)
            .map_err(e)?
            .label(name)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
        let errs: Vec<_> = groups
            .iter()
            .enumerate()
            .map(|(gi, g)| {
                let x = gi as f64 + 0.1 + s as f64 * width + width * 0.45;
                ErrorBar::new_vertical(
                    x,
                    (g.1[s].1 - g.1[s].2).max(0.0),
                    g.1[s].1,
                    g.1[s].1 + g.1[s].2,
                    BLACK.filled(),
                    6,
                )
            })
            .collect();
        chart.draw_series(errs).map_err(e)?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

/// A box-plot panel: title and `(label, values)` groups.
pub type BoxPanel = (String, Vec<(String, Vec<f64>)>);

/// Box plots (median, quartiles, whiskers at 1.5 IQR, outliers as dots), one per group, in
/// panels: `panels[p] = (title, [(label, values)])`.
pub fn boxplots(path: &Path, y_desc: &str, panels: &[BoxPanel], cols: usize) -> Result<()> {
    let rows = panels.len().div_ceil(cols).max(1);
    let root = SVGBackend::new(path, (460 * cols as u32, 360 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let areas = root.split_evenly((rows, cols));
    for (area, (title, groups)) in areas.iter().zip(panels) {
        let all: Vec<f64> = groups
            .iter()
            .flat_map(|g| g.1.iter().copied())
            .filter(|v| v.is_finite())
            .collect();
        let (lo, hi) = all
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let (lo, hi) = if lo.is_finite() {
            (lo.min(0.0), hi.max(lo + 1e-6) * 1.08)
        } else {
            (0.0, 1.0)
        };
        let n = groups.len() as f64;
        let labels: Vec<String> = groups.iter().map(|g| g.0.clone()).collect();
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(32)
            .y_label_area_size(52)
            .build_cartesian_2d(0.0..n, lo..hi)
            .map_err(e)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(groups.len() * 2 + 1)
            .x_label_formatter(&|x| {
                let i = x.floor() as usize;
                if (x - i as f64 - 0.5).abs() < 0.26 {
                    labels.get(i).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_desc(y_desc)
            .draw()
            .map_err(e)?;
        for (gi, (_, vals)) in groups.iter().enumerate() {
            let mut v: Vec<f64> = vals.iter().copied().filter(|x| x.is_finite()).collect();
            if v.is_empty() {
                continue;
            }
            v.sort_by(f64::total_cmp);
            let q = |p: f64| {
                let t = p * (v.len() - 1) as f64;
                let (i, f) = (t.floor() as usize, t - t.floor());
                v[i] + (v[(i + 1).min(v.len() - 1)] - v[i]) * f
            };
            let (q1, med, q3) = (q(0.25), q(0.5), q(0.75));
            let iqr = q3 - q1;
            let wlo = v
                .iter()
                .copied()
                .find(|&x| x >= q1 - 1.5 * iqr)
                .unwrap_or(q1);
            let whi = v
                .iter()
                .rev()
                .copied()
                .find(|&x| x <= q3 + 1.5 * iqr)
                .unwrap_or(q3);
            let (x0, x1, xc) = (gi as f64 + 0.2, gi as f64 + 0.8, gi as f64 + 0.5);
            let c = PALETTE[0];
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x0, q1), (x1, q3)],
                    c.mix(0.3).filled(),
                )))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x0, q1), (x1, q3)],
                    c.stroke_width(1),
                )))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x0, med), (x1, med)],
                    RED.stroke_width(2),
                )))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(xc, q3), (xc, whi)],
                    BLACK,
                )))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(xc, q1), (xc, wlo)],
                    BLACK,
                )))
                .map_err(e)?;
            let outliers: Vec<(f64, f64)> = v
                .iter()
                .filter(|&&x| x < wlo || x > whi)
                .map(|&x| (xc, x))
                .collect();
            chart
                .draw_series(outliers.into_iter().map(|p| Circle::new(p, 2, BLACK)))
                .map_err(e)?;
        }
    }
    root.present().map_err(e)?;
    Ok(())
}

/// Overlaid histograms of several value sets on shared bins.
pub fn histograms(
    path: &Path,
    title: &str,
    x_desc: &str,
    sets: &[(String, Vec<f64>)],
    bins: usize,
) -> Result<()> {
    let root = SVGBackend::new(path, (640, 400)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let all: Vec<f64> = sets
        .iter()
        .flat_map(|s| s.1.iter().copied())
        .filter(|v| v.is_finite())
        .collect();
    let (lo, hi) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (0.0, 1.0)
    };
    let w = (hi - lo) / bins as f64;
    let counts: Vec<Vec<f64>> = sets
        .iter()
        .map(|s| {
            let mut c = vec![0.0; bins];
            for &v in s.1.iter().filter(|v| v.is_finite()) {
                c[(((v - lo) / w) as usize).min(bins - 1)] += 1.0;
            }
            c
        })
        .collect();
    let top = counts.iter().flatten().fold(1.0f64, |a, &b| a.max(b)) * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(lo..hi, 0.0..top)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc("runs")
        .draw()
        .map_err(e)?;
    for (si, (s, c)) in sets.iter().zip(&counts).enumerate() {
        let color = PALETTE[si % PALETTE.len()];
        chart
            .draw_series(c.iter().enumerate().map(|(i, &n)| {
                Rectangle::new(
                    [(lo + i as f64 * w, 0.0), (lo + (i + 1) as f64 * w, n)],
                    color.mix(0.45).filled(),
                )
            }))
            .map_err(e)?
            .label(s.0.clone())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}
