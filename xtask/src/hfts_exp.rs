//! Papers C and E without a hand: fingertip spaces (C-fig6's #Units), hierarchies (E-fig13's
//! levels and nodes, E §3.1's properties), scan noise and partial views (C-fig10/11/12), and
//! the speed of Alg. 7 and Alg. 8 with the hand-free model; pictures of C-fig3 / E-fig3.

use crate::render::{PointPanel, render_points};
use crate::report::{Report, bar, f};
use anyhow::{Context, Result, bail};
use grasp_mesh::{Mesh, Vector3};
use grasp_wrench::sampling::task_rng;
use hfts::gaiting::{GaitParams, GaitScope, gait, rest_lengths};
use hfts::hand::{TriangleHand, TriangleHandParams};
use hfts::planner::{Planner, PlannerParams};
use hfts::scanner::{ScanParams, Scene, ViewRing};
use hfts::{
    Builder, Criterion, FingertipHierarchy, FingertipSpace, HierarchyParams, PointCloud, UnitParams,
};
use indicatif::ParallelProgressIterator;
use rayon::prelude::*;
use serde::Deserialize;
use serde_json::json;
use std::path::Path;
use std::time::Instant;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub seed: u64,
    /// Cloud density: points sampled per cm² of surface.
    pub density: f64,
    /// Our fixture objects: (file stem in the objects folder, longest extent in metres after
    /// scaling, the thesis object it stands in for).
    pub fixtures: Vec<(String, f64, String)>,
    /// Real scans of ../shared (file stem, thesis analogue), used when the folder exists.
    pub scans: Vec<(String, String)>,
    /// Paper C's two Barrett fingertip sizes r1 < r2 (metres).
    pub c_radii: (f64, f64),
    /// λ of the variance criterion (C Eq. 2).
    pub c_lambda: f64,
    /// Paper E's fingertip radius (BioTac: 0.014 m) and κ (E Eq. 1).
    pub e_radius: f64,
    pub e_kappa: f64,
    /// Paper E's candidate spacing over the fingertip radius (E Eq. 1 judges every cloud point;
    /// `MeshPlan::PAPER_E_SUBSAMPLE`), where paper C's units are r/2 apart.
    pub e_subsample: f64,
    pub tps: Vec<usize>,
    pub noise: Noise,
    pub planner: Plan,
    /// Object of the pictures.
    pub picture: String,
}

impl Config {
    /// Paper E's fingertip space of `cloud` (curvature criterion, E's fingertip radius).
    fn e_space(&self, cloud: &PointCloud) -> Result<FingertipSpace> {
        Ok(FingertipSpace::extract(
            cloud,
            &UnitParams {
                radius: self.e_radius,
                criterion: Criterion::Curvature {
                    kappa: self.e_kappa,
                },
                subsample: self.e_subsample,
                ..Default::default()
            },
        )?)
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Noise {
    pub objects: Vec<String>,
    /// Depth-noise standard deviations along the view ray (metres).
    pub sigmas: Vec<f64>,
    pub views: usize,
    pub width: usize,
    pub height: usize,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    pub objects: Vec<String>,
    pub runs: usize,
    pub hand_samples: usize,
}

/// An object of this section: mesh in metres, its label and thesis analogue.
pub struct Object {
    pub mesh: Mesh,
    pub label: String,
    pub analogue: String,
    pub real: bool,
}

pub fn scaled(mesh: &Mesh, longest: f64) -> Result<Mesh> {
    let t = mesh.transform();
    let v: Vec<Vector3> = mesh.vertices().iter().map(|p| t.to_input(p)).collect();
    let (lo, hi) = hfts::cloud::bounds(&v);
    let ext = (hi - lo).max();
    if ext <= 0.0 {
        bail!("{} has no extent", mesh.name());
    }
    let s = longest / ext;
    let verts: Vec<[f64; 3]> = v.iter().map(|p| [p.x * s, p.y * s, p.z * s]).collect();
    Ok(Mesh::from_triangles(mesh.name(), &verts, mesh.faces())?.0)
}

fn area_cm2(mesh: &Mesh) -> f64 {
    // The mesh area is in its normalised frame: scale back to the input's units.
    let s = mesh.transform().scale;
    mesh.area() * s * s * 1e4
}

pub fn cloud_of(o: &Object, density: f64, seed: u64, task: u64) -> Result<PointCloud> {
    let n = ((area_cm2(&o.mesh) * density) as usize).clamp(2_000, 400_000);
    Ok(PointCloud::sample_mesh(
        &o.mesh,
        n,
        &mut task_rng(seed, task),
    )?)
}

/// C-fig6's #Units (Barrett, two fingertip sizes).
const C_UNITS: &[(&str, u32, u32)] = &[
    ("bunny", 3276, 293),
    ("plane", 579, 96),
    ("waschmittel", 4236, 644),
    ("cup", 3068, 730),
    ("spoon", 91, 49),
    ("milk box", 3936, 842),
];

/// E-fig13: units; Tp = 10 levels, nodes, time, SR; Tp = 40 levels, nodes, time, SR.
#[allow(clippy::type_complexity)]
const E_FIG13: &[(&str, u32, (u32, u32, f64, f64), (u32, u32, f64, f64))] = &[
    (
        "bottle1",
        2736,
        (6, 5672, 1.81, 96.15),
        (3, 2839, 0.45, 94.34),
    ),
    (
        "bottle2",
        3102,
        (6, 6321, 1.77, 93.46),
        (3, 3203, 0.64, 94.34),
    ),
    ("jug", 2671, (5, 3227, 1.64, 89.29), (4, 3002, 0.81, 87.72)),
    (
        "rivella",
        2273,
        (6, 5124, 1.54, 98.03),
        (3, 2399, 0.44, 99.01),
    ),
    ("milk", 2696, (5, 3204, 0.96, 97.09), (4, 2912, 0.73, 96.15)),
    (
        "spray",
        3207,
        (6, 6926, 2.04, 94.34),
        (3, 3310, 0.62, 92.59),
    ),
];

/// The section's objects: our fixtures scaled to household sizes, then the real scans found.
pub fn objects(cfg: &Config, objects_dir: &Path, scans_dir: Option<&Path>) -> Result<Vec<Object>> {
    let mut objects = Vec::new();
    for (stem, size, analogue) in &cfg.fixtures {
        let p = objects_dir.join(format!("{stem}.obj"));
        let (m, _) = Mesh::load(&p).with_context(|| format!("loading {}", p.display()))?;
        objects.push(Object {
            mesh: scaled(&m, *size)?,
            label: stem.clone(),
            analogue: analogue.clone(),
            real: false,
        });
    }
    if let Some(dir) = scans_dir {
        for (stem, analogue) in &cfg.scans {
            let p = dir.join(format!("{stem}.obj"));
            if let Ok((m, _)) = Mesh::load(&p) {
                objects.push(Object {
                    mesh: m,
                    label: stem.clone(),
                    analogue: analogue.clone(),
                    real: true,
                });
            }
        }
    }
    Ok(objects)
}

pub fn run_all(
    cfg: &Config,
    objects_dir: &Path,
    scans_dir: Option<&Path>,
    rep: &mut Report,
    out: &Path,
) -> Result<()> {
    let objects = objects(cfg, objects_dir, scans_dir)?;
    rep.markdown.push_str(
        "\n# Papers C and E — Hierarchical Fingertip Space (no hand yet)\n\n\
         Fingertip spaces and hierarchies of our objects (scaled to household sizes, metres) and, when \
         `../shared` is present, of real scans (labelled **real**). Grasp success with real hands (C-fig6's \
         Stable %, E-fig13's SR, C-fig9/11) needs the `hand-kin` crate and is reported there; the last table \
         here times the planner and the gaiting search with a **hand-free model** (sampled fingertip triangles, \
         no kinematics, no collisions) — speed and search behaviour only.\n",
    );
    units_and_hierarchies(cfg, &objects, rep, out)?;
    noise_and_views(cfg, &objects, rep, out)?;
    planner_speed(cfg, &objects, rep)?;
    Ok(())
}

struct Stats {
    units_c: (usize, usize),
    units_e: usize,
    candidates_e: usize,
    hier: Vec<(usize, usize, Vec<usize>, f64)>,
    props: Vec<hfts::hierarchy::LevelProperties>,
    points: usize,
}

fn units_and_hierarchies(
    cfg: &Config,
    objects: &[Object],
    rep: &mut Report,
    out: &Path,
) -> Result<()> {
    let t0 = Instant::now();
    let stats: Vec<Result<Stats>> = objects
        .par_iter()
        .enumerate()
        .progress_with(bar(objects.len(), "fingertip spaces"))
        .map(|(i, o)| -> Result<Stats> {
            let cloud = cloud_of(o, cfg.density, cfg.seed, i as u64)?;
            let c = |r: f64| -> Result<usize> {
                Ok(FingertipSpace::extract(
                    &cloud,
                    &UnitParams {
                        radius: r,
                        criterion: Criterion::Variance {
                            lambda: cfg.c_lambda,
                        },
                        ..Default::default()
                    },
                )
                .map(|s| s.len())
                .or_else(|e| match e {
                    hfts::HftsError::NoFingertipUnits { .. } => Ok(0),
                    e => Err(e),
                })?)
            };
            let units_c = (c(cfg.c_radii.0)?, c(cfg.c_radii.1)?);
            let e = cfg.e_space(&cloud)?;
            let mut hier = Vec::new();
            let mut props = Vec::new();
            for &tp in &cfg.tps {
                let t = Instant::now();
                let g = FingertipHierarchy::build(
                    &e,
                    &HierarchyParams {
                        builder: Builder::TopDown { tp },
                        seed: cfg.seed,
                        ..Default::default()
                    },
                )?;
                let ms = t.elapsed().as_secs_f64() * 1e3;
                if tp == cfg.tps[0] {
                    props = g.properties(&e);
                }
                hier.push((g.levels(), g.node_count(), g.nodes_per_level(), ms));
            }
            Ok(Stats {
                units_c,
                units_e: e.len(),
                candidates_e: e.candidates(),
                hier,
                props,
                points: cloud.len(),
            })
        })
        .collect();
    let mut rows_c = Vec::new();
    let mut rows_e = Vec::new();
    let mut data = Vec::new();
    let mut worst_connected: f64 = 1.0;
    let mut worst_similarity: f64 = 0.0;
    let mut props_rows = Vec::new();
    for (o, s) in objects.iter().zip(stats) {
        let s = s.with_context(|| o.label.clone())?;
        let label = if o.real {
            format!("{} (**real**)", o.label)
        } else {
            o.label.clone()
        };
        let paper_c = C_UNITS.iter().find(|x| x.0 == o.analogue);
        rows_c.push(vec![
            label.clone(),
            o.analogue.clone(),
            s.points.to_string(),
            paper_c.map(|p| p.1.to_string()).unwrap_or("–".into()),
            s.units_c.0.to_string(),
            paper_c.map(|p| p.2.to_string()).unwrap_or("–".into()),
            s.units_c.1.to_string(),
            paper_c
                .map(|p| f(p.1 as f64 / p.2 as f64, 1))
                .unwrap_or("–".into()),
            if s.units_c.1 > 0 {
                f(s.units_c.0 as f64 / s.units_c.1 as f64, 1)
            } else {
                "∞".into()
            },
        ]);
        let paper_e = E_FIG13.iter().find(|x| x.0 == o.analogue);
        let mut row = vec![
            label.clone(),
            o.analogue.clone(),
            paper_e.map(|p| p.1.to_string()).unwrap_or("–".into()),
            format!("{} of {}", s.units_e, s.candidates_e),
        ];
        for (k, h) in s.hier.iter().enumerate() {
            let p = paper_e.map(|p| if k == 0 { p.2 } else { p.3 });
            row.push(
                p.map(|p| format!("{} / {}", p.0, p.1))
                    .unwrap_or("–".into()),
            );
            row.push(format!("{} / {}", h.0, h.1));
            row.push(f(h.3, 1));
        }
        rows_e.push(row);
        let key = format!("hfts/{}", o.label);
        rep.set(&format!("{key}/units_r1"), s.units_c.0 as f64);
        rep.set(&format!("{key}/units_r2"), s.units_c.1 as f64);
        rep.set(&format!("{key}/units_e"), s.units_e as f64);
        for (tp, h) in cfg.tps.iter().zip(&s.hier) {
            rep.set(&format!("{key}/tp{tp}/levels"), h.0 as f64);
            rep.set(&format!("{key}/tp{tp}/nodes"), h.1 as f64);
        }
        // The root holds every unit, connected or not (a spoon's bowl and handle): E §3.1 lets
        // the requirements fail high up; the worst case is taken below the root.
        let top = s.hier.first().map(|h| h.0 - 1).unwrap_or(0);
        for p in s.props.iter().filter(|p| p.level < top) {
            worst_connected = worst_connected.min(p.connected);
            if p.similarity_ratio.is_finite() {
                worst_similarity = worst_similarity.max(p.similarity_ratio);
            }
        }
        if o.label == cfg.picture || props_rows.is_empty() {
            props_rows = s
                .props
                .iter()
                .filter(|p| p.level < top)
                .map(|p| {
                    vec![
                        o.label.clone(),
                        p.level.to_string(),
                        p.cells.to_string(),
                        f(p.similarity_ratio, 3),
                        f(p.spread_cv, 3),
                        format!("{}%", f(100.0 * p.connected, 1)),
                    ]
                })
                .collect();
        }
        data.push(json!({
            "object": o.label, "real": o.real, "analogue": o.analogue, "points": s.points,
            "units_r1": s.units_c.0, "units_r2": s.units_c.1, "units_e": s.units_e,
            "hierarchies": s.hier.iter().zip(&cfg.tps).map(|(h, tp)| json!({
                "tp": tp, "levels": h.0, "nodes": h.1, "nodes_per_level": h.2, "build_ms": h.3})).collect::<Vec<_>>(),
            "properties": s.props,
        }));
    }
    rep.set("hfts/properties/worst_connected", worst_connected);
    rep.set("hfts/properties/worst_similarity_ratio", worst_similarity);
    rep.h2("C-fig6 (#Units column): fingertip units for two fingertip sizes");
    rep.p(&format!(
        "Variance criterion (C Eq. 2, λ = {}), fingertip radii r1 = {} mm and r2 = {} mm (our reading of the \
         Barrett distal link's half width and half length), clouds sampled at {} points/cm² and subsampled to \
         r/2. ({:.1} s)",
        cfg.c_lambda,
        cfg.c_radii.0 * 1e3,
        cfg.c_radii.1 * 1e3,
        cfg.density,
        t0.elapsed().as_secs_f64()
    ));
    rep.table(
        &[
            "object",
            "thesis analogue",
            "points",
            "paper r1",
            "ours r1",
            "paper r2",
            "ours r2",
            "paper r1/r2",
            "ours r1/r2",
        ],
        &rows_c,
    );
    rep.p(
        "Our counts are lower than C's: the absolute numbers follow the cloud density and the subsampling \
         scale, which the thesis does not give (C's bunny must have had candidates every few millimetres), \
         and our objects and scans are stand-ins for its models. What carries over is the ratio: the larger \
         fingertip keeps 4–12 times fewer units, as in C, on flat or gently curved regions and never on \
         edges or thin parts. Where r2 exceeds the object's curvature (a mug's 4 cm radius, a milk carton's \
         narrow faces, the spoon) almost nothing is left, where C's cup and milk box kept hundreds — C's \
         r2 must be smaller than our reading of the Barrett link.",
    );
    let mut header = vec!["object", "thesis analogue", "paper #units", "ours #units"];
    let labels: Vec<String> = cfg
        .tps
        .iter()
        .flat_map(|tp| {
            [
                format!("paper Tp={tp} levels / nodes"),
                format!("ours Tp={tp} levels / nodes"),
                format!("ours Tp={tp} build ms"),
            ]
        })
        .collect();
    header.extend(labels.iter().map(String::as_str));
    rep.h2("E-fig13 (#Levels, #Nodes): hierarchies by top-down partitioning");
    rep.p(&format!(
        "Curvature criterion (E Eq. 1, κ = {}), fingertip radius {} mm; 20 partitions under the root, 4 \
         below, Tp as given, single units copied down (nodes count the copies, levels count the root and \
         the unit level). Partitioning by seeded k-means with a connectivity repair instead of E's Gaussian \
         process (see `hfts::hierarchy`).",
        cfg.e_kappa,
        cfg.e_radius * 1e3
    ));
    rep.table(&header, &rows_e);
    rep.p(&format!(
        "E Eq. 1 judges every point of the cloud, and E-fig13's spaces hold 2,273–3,207 units; ours are of the same \
         order: candidates {} r apart (paper C's r/2 gave six to nine times fewer units), from clouds of {} points/cm². \
         The YCB scans are real objects of the same kinds at their own sizes, so the counts differ by object. Tp = 40 gives fewer levels than Tp = 10, as in E. E's \
         Tp = 40 rows say 3 levels with more nodes than units + 21, which needs a fourth level; we count every \
         level, and our partitions are less even than E's Gaussian-process ones, so a cell above Tp adds a level \
         where E's did not.",
        cfg.e_subsample, cfg.density
    ));
    rep.h2("E §3.1: properties of the partitions");
    rep.p(&format!(
        "(a) mean distance of units to their own cell's centre over the distance to the nearest other centre \
         in the (p, η n) space (< 1: cells group similar units; worst over all objects and levels {}); \
         (b) coefficient of variation of the cells' spread (balance); (c) cells connected on the units' \
         radius-r graph (worst below the root {}%).",
        f(worst_similarity, 3),
        f(100.0 * worst_connected, 1)
    ));
    rep.table(
        &[
            "object",
            "level",
            "cells",
            "(a) similarity",
            "(b) spread CV",
            "(c) connected",
        ],
        &props_rows,
    );
    rep.data.insert("hfts_spaces".into(), json!(data));
    // Pictures: C-fig3 / E-fig3 on the picture object.
    if let Some((i, o)) = objects
        .iter()
        .enumerate()
        .find(|(_, o)| o.label == cfg.picture)
    {
        let cloud = cloud_of(o, cfg.density, cfg.seed, i as u64)?;
        let space = cfg.e_space(&cloud)?;
        let g = FingertipHierarchy::build(
            &space,
            &HierarchyParams {
                seed: cfg.seed,
                ..Default::default()
            },
        )?;
        let pc = hfts::scene::penalty_colours(&space);
        let rejected: Vec<(Vector3, Vector3, String)> = space
            .rejected()
            .iter()
            .map(|p| {
                (
                    *p,
                    rejected_normal(&cloud, p),
                    "rgb(200,200,200)".to_string(),
                )
            })
            .collect();
        let pen: Vec<_> = (0..space.len())
            .map(|k| (space.points()[k], space.normals()[k], rgb(pc[k])))
            .collect();
        let level = g.levels() - 2;
        let coloured = |l: usize| -> Vec<(Vector3, Vector3, String)> {
            let lab = g.partition_labels(l, space.len());
            (0..space.len())
                .map(|k| {
                    let c = rgb(hfts::scene::palette(lab[k] as usize));
                    (space.points()[k], space.normals()[k], c)
                })
                .collect()
        };
        let parts = coloured(level);
        let parts2 = coloured(level.saturating_sub(1));
        render_points(
            &out.join("hfts_space.svg"),
            &[
                PointPanel {
                    title: format!("{}: units by penalty, rejected grey", o.label),
                    points: rejected,
                    overlay: pen,
                },
                PointPanel {
                    title: format!("{} partitions under the root", g.level(level).len()),
                    points: Vec::new(),
                    overlay: parts,
                },
                PointPanel {
                    title: format!(
                        "{} partitions one level down",
                        g.level(level.saturating_sub(1)).len()
                    ),
                    points: Vec::new(),
                    overlay: parts2,
                },
            ],
            Vector3::new(1.0, -1.2, 0.6),
        )?;
        rep.figure(
            "hfts_space.svg",
            "Fingertip space with penalties (jet: blue near rejected points) and partitions (C-fig3, E-fig3)",
        );
    }
    Ok(())
}

fn rgb(c: [u8; 3]) -> String {
    format!("rgb({},{},{})", c[0], c[1], c[2])
}

/// Normal of the cloud point nearest a rejected candidate (rejected candidates are cloud
/// points, so this is its own normal).
fn rejected_normal(cloud: &PointCloud, p: &Vector3) -> Vector3 {
    let n = cloud.normals().expect("normals");
    let (i, _) = cloud
        .points()
        .iter()
        .enumerate()
        .map(|(i, q)| (i, (q - p).norm_squared()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("non-empty");
    n[i]
}

pub fn find<'a>(objects: &'a [Object], name: &str) -> Option<&'a Object> {
    objects.iter().find(|o| o.label == name)
}

/// Views around the object (see [`Scene::scan_views`]): cameras at three times the object's
/// normalisation scale, PCA normals from 30 neighbours (enough to average the depth noise out).
pub fn scan_views(
    scene: &Scene,
    o: &Object,
    cfg: &Noise,
    sigma: f64,
    views: usize,
    seed: u64,
) -> Result<(PointCloud, Vec<Vector3>)> {
    let t = o.mesh.transform();
    let ring = ViewRing {
        views,
        distance: 3.0 * t.scale,
        ..Default::default()
    };
    let params = ScanParams {
        width: cfg.width,
        height: cfg.height,
        noise: sigma,
        ..Default::default()
    };
    Ok(scene.scan_views(t.to_input(&Vector3::zeros()), &ring, &params, seed)?)
}

fn noise_and_views(cfg: &Config, objects: &[Object], rep: &mut Report, out: &Path) -> Result<()> {
    let t0 = Instant::now();
    let unit = UnitParams {
        radius: cfg.c_radii.1,
        criterion: Criterion::Variance {
            lambda: cfg.c_lambda,
        },
        ..Default::default()
    };
    let mut rows = Vec::new();
    let mut partial_rows = Vec::new();
    let names: Vec<&str> = cfg
        .noise
        .objects
        .iter()
        .map(String::as_str)
        .filter(|n| find(objects, n).is_some())
        .collect();
    let pb = bar(
        names.len() * (cfg.noise.sigmas.len() + 1),
        "noisy and partial scans",
    );
    let mut picture = None;
    for (oi, name) in names.iter().enumerate() {
        let o = find(objects, name).expect("filtered");
        let scene = Scene::new(&o.mesh)?;
        let mut clean_units = 0usize;
        for (si, &sigma) in cfg.noise.sigmas.iter().enumerate() {
            let (cloud, _) = scan_views(
                &scene,
                o,
                &cfg.noise,
                sigma,
                cfg.noise.views,
                cfg.seed ^ (1000 * oi as u64 + si as u64),
            )?;
            let space = match FingertipSpace::extract(&cloud, &unit) {
                Ok(s) => Some(s),
                // Noise can leave no neighbourhood flat enough: a result, not a failure.
                Err(hfts::HftsError::NoFingertipUnits { .. }) => None,
                Err(e) => return Err(e.into()),
            };
            let count = space.as_ref().map_or(0, |s| s.len());
            if si == 0 {
                clean_units = count;
            }
            let (d, a) = space
                .as_ref()
                .map_or((f64::NAN, f64::NAN), |s| surface_errors(&scene, s));
            let key = format!("hfts/noise/{name}/sigma_mm={}", sigma * 1e3);
            rep.set(
                &format!("{key}/units_ratio"),
                count as f64 / clean_units.max(1) as f64,
            );
            rep.set(&format!("{key}/median_dist_mm"), d * 1e3);
            rep.set(&format!("{key}/median_normal_deg"), a);
            rows.push(vec![
                name.to_string(),
                f(sigma * 1e3, 1),
                cloud.len().to_string(),
                count.to_string(),
                f(count as f64 / clean_units.max(1) as f64, 2),
                f(d * 1e3, 2),
                f(a, 1),
            ]);
            pb.inc(1);
        }
        // Partial view: one camera.
        let (cloud, eyes) = scan_views(&scene, o, &cfg.noise, 0.0, 1, cfg.seed ^ 77)?;
        let space = FingertipSpace::extract(&cloud, &unit)?;
        let eye = eyes[0];
        let visible = space
            .points()
            .iter()
            .filter(|p| {
                scene
                    .nearest(p)
                    .is_some_and(|(_, n)| n.dot(&(eye - *p)) > 0.0)
            })
            .count() as f64
            / space.len() as f64;
        let (d, a) = surface_errors(&scene, &space);
        rep.set(&format!("hfts/partial/{name}/visible_fraction"), visible);
        partial_rows.push(vec![
            name.to_string(),
            cloud.len().to_string(),
            space.len().to_string(),
            f(space.len() as f64 / clean_units.max(1) as f64, 2),
            format!("{}%", f(100.0 * visible, 1)),
            f(d * 1e3, 2),
            f(a, 1),
        ]);
        if picture.is_none() {
            let full = scan_views(&scene, o, &cfg.noise, 0.0, cfg.noise.views, cfg.seed ^ 78)?.0;
            let full_space = FingertipSpace::extract(&full, &unit)?;
            picture = Some((name.to_string(), full, full_space, cloud, space, eye));
        }
        pb.inc(1);
    }
    pb.finish_and_clear();
    if rows.is_empty() {
        return Ok(());
    }
    rep.h2("C-fig10/11: the fingertip space of noisy scans");
    rep.p(&format!(
        "A virtual depth camera ({}×{} px, {} views around the object, merged), Gaussian noise along the view \
         ray, normals estimated (PCA, {} neighbours, toward each view's sensor), then the variance criterion \
         with r2 = {} mm. Distances and normal errors are those of the units against the true mesh. ({:.1} s)",
        cfg.noise.width,
        cfg.noise.height,
        cfg.noise.views,
        ViewRing::default().normal_k,
        cfg.c_radii.1 * 1e3,
        t0.elapsed().as_secs_f64()
    ));
    rep.table(
        &[
            "object",
            "σ (mm)",
            "scan points",
            "units",
            "units / noise-free",
            "median unit distance to surface (mm)",
            "median normal error (°)",
        ],
        &rows,
    );
    rep.p(
        "As C §5.4 observes, the noisy fingertip space differs from the clean one — fewer units, since noise \
         raises the neighbourhood variance — but the units that survive still sit on flat, smooth parts: \
         their normals stay within a few degrees of the true surface's. The stability of grasps planned on \
         noisy data and executed on the true object (C-fig11's 83–92 %) needs a hand and is in the `hand-kin` \
         report.",
    );
    rep.h2("C-fig12: partial views");
    rep.table(
        &[
            "object",
            "scan points (1 view)",
            "units",
            "units / all views",
            "units on surfaces facing the camera",
            "median distance (mm)",
            "median normal error (°)",
        ],
        &partial_rows,
    );
    rep.p(
        "Every unit of a single view lies on the observed side (C §5.5: contacts only on visible parts); the \
         border test drops units at the silhouette, where a fingertip disc is not supported by observed points.",
    );
    if let Some((name, full_cloud, full, part_cloud, part, eye)) = picture {
        // Seen from 70° beside the single view's camera: the observed side and where it ends.
        let c = part.centroid();
        let to_eye = (eye - c).normalize();
        let (sa, ca) = 70f64.to_radians().sin_cos();
        let side = Vector3::new(
            ca * to_eye.x - sa * to_eye.y,
            sa * to_eye.x + ca * to_eye.y,
            to_eye.z,
        );
        let grey = |cl: &PointCloud| -> Vec<(Vector3, Vector3, String)> {
            let n = cl.normals().expect("normals");
            (0..cl.len())
                .step_by(8)
                .map(|k| (cl.points()[k], n[k], "rgb(215,215,215)".to_string()))
                .collect()
        };
        let a: Vec<_> = (0..full.len())
            .map(|k| {
                (
                    full.points()[k],
                    full.normals()[k],
                    "rgb(200,40,40)".to_string(),
                )
            })
            .collect();
        let b: Vec<_> = (0..part.len())
            .map(|k| {
                (
                    part.points()[k],
                    part.normals()[k],
                    "rgb(30,90,200)".to_string(),
                )
            })
            .collect();
        render_points(
            &out.join("hfts_partial.svg"),
            &[
                PointPanel {
                    title: format!("{name}: {} views, {} units", cfg.noise.views, full.len()),
                    points: grey(&full_cloud),
                    overlay: a,
                },
                PointPanel {
                    title: format!("one view (camera to the right), {} units", part.len()),
                    points: grey(&part_cloud),
                    overlay: b,
                },
            ],
            side,
        )?;
        rep.figure(
            "hfts_partial.svg",
            "Fingertip units (coloured) on a complete and on a single-view scan (grey), C-fig12",
        );
    }
    Ok(())
}

/// Median distance of units to the true surface and median angle (degrees) between unit
/// normals and the surface normal there.
fn surface_errors(scene: &Scene, space: &FingertipSpace) -> (f64, f64) {
    let mut d = Vec::with_capacity(space.len());
    let mut a = Vec::with_capacity(space.len());
    for (p, n) in space.points().iter().zip(space.normals()) {
        if let Some((dist, sn)) = scene.nearest(p) {
            d.push(dist);
            a.push(n.dot(&sn).clamp(-1.0, 1.0).acos().to_degrees());
        }
    }
    (median(&mut d), median(&mut a))
}

/// The workspace median (`grasp_wrench::stats`: finite values, even lengths averaged), NaN
/// for an empty sample.
pub fn median(v: &mut [f64]) -> f64 {
    grasp_wrench::stats::median(v).unwrap_or(f64::NAN)
}

/// A planned grasp, when accepted its gaiting search's (seconds, explored fraction), and the
/// planner's proposal counts (dismissed by a support bound, by the walk or an early-stopped
/// hull, evaluated exactly).
type RunOutcome = (
    hfts::planner::PlanOutcome<hfts::hand::Placement>,
    Option<(f64, f64)>,
    [usize; 3],
);

fn planner_speed(cfg: &Config, objects: &[Object], rep: &mut Report) -> Result<()> {
    let t0 = Instant::now();
    let hand = TriangleHand::sample(
        &TriangleHandParams {
            samples: cfg.planner.hand_samples,
            ..Default::default()
        },
        &mut task_rng(cfg.seed, 9_000),
    )?;
    let mut rows = Vec::new();
    let mut counts = [0usize; 3];
    let names: Vec<&Object> = cfg
        .planner
        .objects
        .iter()
        .filter_map(|n| find(objects, n))
        .collect();
    for (oi, o) in names.iter().enumerate() {
        let cloud = cloud_of(o, cfg.density, cfg.seed, 500 + oi as u64)?;
        let space = cfg.e_space(&cloud)?;
        for &tp in &cfg.tps {
            let g = FingertipHierarchy::build(
                &space,
                &HierarchyParams {
                    builder: Builder::TopDown { tp },
                    seed: cfg.seed,
                    ..Default::default()
                },
            )?;
            let pb = bar(
                cfg.planner.runs,
                &format!("Alg. 7 on {} (Tp = {tp})", o.label),
            );
            // One planner per run, in parallel; each run has its own stream.
            let results: Vec<Result<RunOutcome>> = (0..cfg.planner.runs)
                .into_par_iter()
                .progress_with(pb.clone())
                .map(|k| {
                    let mut rng = task_rng(cfg.seed, 10_000 + k as u64);
                    let mut pl = Planner::new(&space, &g, &hand, &(), PlannerParams::default())?;
                    let o = pl.plan(&mut rng)?;
                    let gaitv = if o.accepted {
                        let cur: Vec<u32> = o.units.iter().map(|&u| g.leaf_of_unit(u)).collect();
                        let l = rest_lengths(&o.contacts);
                        let params = GaitParams {
                            finger: 0,
                            target_rest: vec![l[0] * 0.85, l[1], l[2]],
                            epsilon_r: 0.005,
                            beta: 0.5,
                            use_penalty: true,
                            scope: GaitScope::Paper,
                        };
                        let t = Instant::now();
                        let r = gait(&g, &hand, &cur, &params)?;
                        Some((t.elapsed().as_secs_f64(), r.explored_fraction))
                    } else {
                        None
                    };
                    Ok((o, gaitv, [pl.pruned, pl.bounded, pl.evaluated]))
                })
                .collect();
            pb.finish_and_clear();
            let results: Vec<_> = results.into_iter().collect::<Result<_>>()?;
            for r in &results {
                for (t, c) in counts.iter_mut().zip(r.2) {
                    *t += c;
                }
            }
            let n = results.len().max(1) as f64;
            let ok = results.iter().filter(|r| r.0.accepted).count() as f64;
            let mut per_round: Vec<f64> = results
                .iter()
                .map(|r| r.0.seconds / r.0.rounds as f64)
                .collect();
            let mut per_run: Vec<f64> = results.iter().map(|r| r.0.seconds).collect();
            let rounds = results.iter().map(|r| r.0.rounds as f64).sum::<f64>() / n;
            let mut theta: Vec<f64> = results
                .iter()
                .filter(|r| r.0.accepted)
                .map(|r| r.0.theta)
                .collect();
            let mut gait_ms: Vec<f64> = results
                .iter()
                .filter_map(|r| r.1.map(|g| g.0 * 1e3))
                .collect();
            let mut explored: Vec<f64> = results
                .iter()
                .filter_map(|r| r.1.map(|g| g.1 * 100.0))
                .collect();
            let key = format!("hfts/alg7/{}/tp{tp}", o.label);
            rep.set(&format!("{key}/accepted_pct"), 100.0 * ok / n);
            rep.set(
                &format!("{key}/median_ms_per_round"),
                median(&mut per_round) * 1e3,
            );
            rows.push(vec![
                o.label.clone(),
                space.len().to_string(),
                tp.to_string(),
                format!("{}%", f(100.0 * ok / n, 1)),
                f(rounds, 2),
                f(median(&mut per_round) * 1e3, 1),
                f(median(&mut per_run) * 1e3, 1),
                f(median(&mut theta) * 100.0, 2),
                f(median(&mut gait_ms), 2),
                format!("{}%", f(median(&mut explored), 1)),
            ]);
        }
    }
    if rows.is_empty() {
        return Ok(());
    }
    rep.h2("Alg. 7 and Alg. 8 with the hand-free model (speed, not success)");
    rep.p(&format!(
        "**Not a hand**: reachability from {} sampled fingertip triangles (thumb against two fingers), \
         realisation by a rigid fit, no collisions — the success rate here says only that the search finds \
         stable grasps whose contact triangle the model can hold. µ = 0.5, α = 0.4, ζ = 0.002, maxIter = 100, \
         stopCondition = false, up to 10 rounds. Gaiting: fingertip 1 toward 0.85 × its rest length, ε_R = \
         0.005, β = 0.5. One core per run. Paper E (Python, Allegro): 0.44–2.04 s per run, SR 87.7–99 %, θ \
         3.2–5.2 × 10⁻²; Alg. 8 20–40 ms exploring < 5 % of the nodes. ({:.1} s)",
        cfg.planner.hand_samples,
        t0.elapsed().as_secs_f64()
    ));
    rep.table(
        &[
            "object",
            "units",
            "Tp",
            "accepted",
            "mean rounds",
            "median ms per round",
            "median ms per run",
            "median θ ×10⁻² (accepted)",
            "median gaiting ms",
            "median explored nodes",
        ],
        &rows,
    );
    rep.p(
        "Our runs take milliseconds where E's took a second or two (compiled code, and a table query instead \
         of a kinematics call). The gaiting search walks Λ_Φ as the paper's does (the Prune rule rejects the parent \
         tuple, which changes every fingertip), so the moving fingertip's candidates are its unit's siblings and \
         cousins within the residual bound.",
    );
    let total = counts.iter().sum::<usize>().max(1) as f64;
    rep.p(&format!(
        "Of the {} proposals whose Qµ the annealing needed, {}% were dismissed by a support bound alone (the \
         wrenches' support in a direction where a recent proposal was weak is below the score at which Eq. 16 \
         would accept them for the step's draw), {}% by the separation walk or a hull stopped once the loss was \
         certain, and {}% were evaluated exactly; the search path is the one with every Qµ computed.",
        counts.iter().sum::<usize>(),
        f(100.0 * counts[0] as f64 / total, 1),
        f(100.0 * counts[1] as f64 / total, 1),
        f(100.0 * counts[2] as f64 / total, 1)
    ));
    rep.set(
        "hfts/alg7/proposals_dismissed_by_bound_pct",
        100.0 * counts[0] as f64 / total,
    );
    Ok(())
}

impl crate::report::Seeded for Config {
    fn set_seed(&mut self, seed: u64) {
        self.seed = seed;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(threads: usize, out: &Path) -> std::collections::BTreeMap<String, f64> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let file: crate::report::Modes<Config> = ron::from_str(
            &std::fs::read_to_string(root.join("fixtures/experiments/hfts.ron")).unwrap(),
        )
        .unwrap();
        let mut cfg = file.quick;
        cfg.planner.runs = 6;
        cfg.planner.hand_samples = 5_000;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut rep = Report::default();
            run_all(&cfg, &root.join("fixtures/objects"), None, &mut rep, out).unwrap();
            rep.values.retain(|k, _| !k.contains("_ms"));
            rep.values
        })
    }

    /// Same seed, same numbers, whatever the thread count.
    #[test]
    fn hfts_results_do_not_depend_on_the_thread_count() {
        let dir = std::env::temp_dir().join(format!("xtask-hfts-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let one = run(1, &dir);
        let two = run(3, &dir);
        assert!(one.len() > 10);
        assert_eq!(one, two);
        std::fs::remove_dir_all(&dir).ok();
    }
}
