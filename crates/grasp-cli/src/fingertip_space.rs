//! `grasp fingertip-space`: the fingertip space and its hierarchy of a point cloud or a mesh
//! (Papers C and E), as JSON.

use anyhow::{Context, Result, bail};
use clap::Args;
use grasp_mesh::Mesh;
use hfts::{
    Builder, Criterion, FingertipHierarchy, FingertipSpace, HierarchyParams, NanPolicy,
    Orientation, PointCloud, UnitParams, estimate_normals,
};
use rand::SeedableRng;
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct FingertipSpaceArgs {
    /// Point cloud (.ply, .pcd, .xyz/.txt); normals are estimated when absent.
    #[arg(long, conflicts_with = "mesh", required_unless_present = "mesh")]
    cloud: Option<PathBuf>,
    /// Mesh (.obj, .stl, .ply), sampled uniformly by area.
    #[arg(long)]
    mesh: Option<PathBuf>,
    /// Points sampled from a mesh.
    #[arg(long, default_value_t = 30_000)]
    points: usize,
    /// Fingertip radius, in the input's units (0.014 m: paper E's BioTac).
    #[arg(long, default_value_t = 0.014)]
    radius: f64,
    /// Acceptance criterion: `curvature` (E Eq. 1) or `variance` (C Eq. 2).
    #[arg(long, default_value = "curvature")]
    criterion: String,
    /// Threshold κ (curvature, default 0.02) or λ (variance, default 0.25).
    #[arg(long)]
    threshold: Option<f64>,
    /// Candidate spacing as a fraction of the radius: the cloud is subsampled to it before the
    /// units are judged (0.5: paper C's "half of the fingertip unit size"; smaller values keep
    /// more of the cloud, as paper E's spaces, whose every cloud point is a candidate).
    #[arg(long, default_value_t = 0.5)]
    subsample: f64,
    /// Top-down partitioning threshold Tp (paper E).
    #[arg(long, default_value_t = 10)]
    tp: usize,
    /// Build the hierarchy by agglomerative clustering with this many levels (paper C) instead.
    #[arg(long)]
    agglomerative: Option<usize>,
    /// Neighbours for normal estimation.
    #[arg(long = "normals-k", default_value_t = 12)]
    normals_k: usize,
    /// Drop NaN points of a cloud instead of rejecting the file.
    #[arg(long = "drop-nan")]
    drop_nan: bool,
    /// Random seed (mesh sampling, clustering).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write the units coloured by penalty beside the partitions of one level (PLY).
    #[arg(long = "out-scene")]
    out_scene: Option<PathBuf>,
    /// Level whose partitions the scene shows (default: the one under the root).
    #[arg(long = "scene-level")]
    scene_level: Option<usize>,
}

/// The object cloud of a command: a cloud file (normals estimated when absent, toward its
/// sensor when known) or points sampled from a mesh. Returns the cloud, its source and whether
/// normals were estimated.
pub fn input_cloud(
    command: &str,
    cloud: Option<&std::path::Path>,
    mesh: Option<&std::path::Path>,
    points: usize,
    drop_nan: bool,
    normals_k: usize,
    seed: u64,
) -> Result<(PointCloud, String, bool)> {
    if mesh.is_some() && points == 0 {
        bail!("invalid option --points 0: sample at least one point from the mesh");
    }
    if normals_k < 3 {
        bail!(
            "invalid option --normals-k {normals_k}: normal estimation needs at least 3 neighbours"
        );
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (c, source) = match (cloud, mesh) {
        (Some(p), _) => {
            let nan = if drop_nan {
                NanPolicy::Drop
            } else {
                NanPolicy::Reject
            };
            (PointCloud::load_with(p, nan)?, p.display().to_string())
        }
        (None, Some(p)) => {
            let (mesh, warnings) = Mesh::load(p)?;
            for w in &warnings {
                eprintln!("grasp {command}: {}: {w}", p.display());
            }
            (
                PointCloud::sample_mesh(&mesh, points, &mut rng)?,
                p.display().to_string(),
            )
        }
        (None, None) => bail!("give --cloud or --mesh"),
    };
    let estimated = c.normals().is_none();
    if estimated && c.len() < normals_k {
        bail!(
            "{source}: {} points, fewer than --normals-k {normals_k} (the neighbours each normal is estimated from)",
            c.len()
        );
    }
    let c = if estimated {
        estimate_normals(&c, normals_k, Orientation::Auto)?
    } else {
        c
    };
    Ok((c, source, estimated))
}

pub fn run(a: FingertipSpaceArgs) -> Result<ExitCode> {
    crate::check_output(
        "--out-scene",
        a.out_scene.as_deref(),
        &[a.cloud.as_deref(), a.mesh.as_deref()],
    )?;
    if !(a.radius.is_finite() && a.radius > 0.0) {
        bail!(
            "invalid option --radius {}: the fingertip radius must be a finite distance > 0",
            a.radius
        );
    }
    let t0 = Instant::now();
    let criterion = match a.criterion.as_str() {
        "curvature" => Criterion::Curvature {
            kappa: a.threshold.unwrap_or(0.02),
        },
        "variance" => Criterion::Variance {
            lambda: a.threshold.unwrap_or(0.25),
        },
        other => bail!("--criterion must be `curvature` or `variance`, got {other:?}"),
    };
    let params = UnitParams {
        radius: a.radius,
        criterion,
        subsample: a.subsample,
        ..Default::default()
    };
    params.validate().context("invalid options")?;
    let (cloud, source, estimated) = input_cloud(
        "fingertip-space",
        a.cloud.as_deref(),
        a.mesh.as_deref(),
        a.points,
        a.drop_nan,
        a.normals_k,
        a.seed,
    )?;
    let space = FingertipSpace::extract(&cloud, &params)?;
    let builder = match a.agglomerative {
        Some(levels) => Builder::Agglomerative { levels },
        None => Builder::TopDown { tp: a.tp },
    };
    let graph = FingertipHierarchy::build(
        &space,
        &HierarchyParams {
            builder,
            seed: a.seed,
            ..Default::default()
        },
    )?;
    if let Some(out) = &a.out_scene {
        let level = a.scene_level.unwrap_or(graph.levels().saturating_sub(2));
        hfts::scene::write_scene(out, &space, &graph, level)?;
        eprintln!("grasp fingertip-space: wrote {}", out.display());
    }
    let out = json!({
        "source": source,
        "points": cloud.len(),
        "normals_estimated": estimated,
        "radius": a.radius,
        "criterion": params.criterion.name(),
        "threshold": params.criterion.threshold(),
        "candidates": space.candidates(),
        "units": space.len(),
        "rejected": space.rejected().len(),
        "builder": match builder { Builder::TopDown { .. } => "top-down", Builder::Agglomerative { .. } => "agglomerative" },
        "levels": graph.levels(),
        "nodes": graph.node_count(),
        "nodes_per_level": graph.nodes_per_level(),
        "seconds": t0.elapsed().as_secs_f64(),
    });
    println!("{out}");
    Ok(ExitCode::SUCCESS)
}
