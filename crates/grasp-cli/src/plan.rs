//! `grasp plan`: HFTS grasp planning with a URDF hand (Papers C and E) on a cloud or mesh.

use crate::fingertip_space::input_cloud;
use anyhow::{Context, Result};
use clap::Args;
use hand_kin::Hand;
use hand_kin::reach::{TableHand, TableParams};
use hfts::planner::{Planner, PlannerParams};
use hfts::{FingertipHierarchy, FingertipSpace, HierarchyParams, UnitParams};
use rayon::prelude::*;
use serde_json::{Map, json};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct PlanArgs {
    /// Point cloud (.ply, .pcd, .xyz); normals are estimated when absent.
    #[arg(long, conflicts_with = "mesh", required_unless_present = "mesh")]
    cloud: Option<PathBuf>,
    /// Mesh (.obj, .stl, .ply), sampled uniformly.
    #[arg(long)]
    mesh: Option<PathBuf>,
    /// Points sampled from a mesh.
    #[arg(long, default_value_t = 30_000)]
    points: usize,
    /// The hand's URDF.
    #[arg(long)]
    urdf: PathBuf,
    /// Its description.
    #[arg(long)]
    hand: PathBuf,
    /// A reachability cache from `grasp reach-table`; without it a table is sampled.
    #[arg(long)]
    table: Option<PathBuf>,
    /// Samples when no cache is given.
    #[arg(long, default_value_t = 200_000)]
    samples: usize,
    /// Friction coefficient µ.
    #[arg(long, default_value_t = 0.5)]
    mu: f64,
    /// α of θ = Q − αR.
    #[arg(long, default_value_t = 0.4)]
    alpha: f64,
    /// Accept a grasp only if every realised fingertip is within this distance of its contact
    /// (default: the fingertip radius).
    #[arg(long = "max-error")]
    max_error: Option<f64>,
    /// Stored configurations each realisation tries (the table's, then the next-nearest) until
    /// one is collision-free and on target; 1 is the paper's single realisation.
    #[arg(long, default_value_t = 8)]
    starts: usize,
    /// Restarts allowed per grasp.
    #[arg(long, default_value_t = 10)]
    rounds: usize,
    /// Top-down partitioning threshold Tp.
    #[arg(long, default_value_t = 10)]
    tp: usize,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Grasps to plan (each its own seeded stream, in parallel).
    #[arg(long, default_value_t = 1)]
    grasps: usize,
    /// Write the object and the first grasp's hand as a coloured PLY point set.
    #[arg(long = "out-scene")]
    out_scene: Option<PathBuf>,
}

pub fn run(a: PlanArgs) -> Result<ExitCode> {
    let hand = Hand::load(&a.urdf, &a.hand)?;
    let radius = hand.desc.radius;
    let (cloud, _, _) = input_cloud(
        "plan",
        a.cloud.as_deref(),
        a.mesh.as_deref(),
        a.points,
        false,
        12,
        a.seed,
    )?;
    let th = match &a.table {
        Some(p) => TableHand::load(hand, p)?,
        None => TableHand::build_parallel(
            hand,
            &TableParams {
                samples: a.samples,
                seed: a.seed,
                ..Default::default()
            },
            || (),
        )?,
    }
    .with_alternatives(a.starts);
    let space = FingertipSpace::extract(
        &cloud,
        &UnitParams {
            radius,
            ..Default::default()
        },
    )?;
    let graph = FingertipHierarchy::build(
        &space,
        &HierarchyParams {
            builder: hfts::Builder::TopDown { tp: a.tp },
            seed: a.seed,
            ..Default::default()
        },
    )?;
    let params = PlannerParams {
        mu: a.mu,
        alpha: a.alpha,
        max_rounds: a.rounds,
        max_position_error: Some(a.max_error.unwrap_or(radius)),
        ..Default::default()
    };
    params.validate().context("invalid options")?;
    let outcomes: Vec<Result<_>> = (0..a.grasps.max(1))
        .into_par_iter()
        .map(|k| {
            let mut pl = Planner::new(&space, &graph, &th, &cloud, params)?;
            let mut rng = grasp_wrench::sampling::task_rng(a.seed, k as u64);
            Ok(pl.plan(&mut rng)?)
        })
        .collect();
    // With a mesh, the exact hand–mesh check of each realised grasp.
    let object = match &a.mesh {
        Some(p) => {
            let (m, _) = grasp_mesh::Mesh::load(p)?;
            let om = hand_kin::collision::ObjectMesh::from_mesh(&m);
            if om.is_none() {
                eprintln!(
                    "grasp plan: warning: {} cannot be oriented for the exact hand–mesh check; \
                     collides_mesh is null",
                    p.display()
                );
            }
            om
        }
        None => None,
    };
    let mut first = None;
    for o in outcomes {
        let o = o?;
        let collides_mesh = object
            .as_ref()
            .map(|om| th.mesh_collides(&o.realisation, om, &o.contacts));
        let mut joints = Map::new();
        for (d, v) in th.hand.kin.dofs.iter().zip(&o.realisation.config) {
            joints.insert(d.name.clone(), json!(*v as f64));
        }
        let p = o.realisation.pose;
        let r = p.rotation;
        let v3 = |v: &hfts::Vector3| json!([v.x, v.y, v.z]);
        println!(
            "{}",
            json!({
                "contacts": o.contacts.iter().map(v3).collect::<Vec<_>>(),
                "normals": o.normals.iter().map(|n| v3(&(-n))).collect::<Vec<_>>(),
                "joints": joints,
                "hand_pose": {"translation": v3(&p.translation.vector), "rotation": [r.w, r.i, r.j, r.k]},
                "q": o.q,
                "residual": o.residual,
                "adaptability": o.adaptability,
                "theta": o.theta,
                "accepted": o.accepted,
                "collides": o.realisation.collides,
                "collides_mesh": collides_mesh,
                "position_errors": o.realisation.position_errors,
                "rounds": o.rounds,
                "time_ms": o.seconds * 1e3,
            })
        );
        if first.is_none() {
            first = Some(o);
        }
    }
    if let (Some(path), Some(o)) = (&a.out_scene, first) {
        let q: Vec<f64> = o.realisation.config.iter().map(|&x| x as f64).collect();
        let mut ws = th.hand.workspace();
        th.hand.forward(&q, &mut ws);
        let hp = hand_kin::scene::hand_points(&th.hand, &ws, &o.realisation.pose, 0.003);
        let mut pts: Vec<hfts::Vector3> = cloud.points().to_vec();
        let mut colours = vec![[190u8, 190, 190]; pts.len()];
        for (p, l) in hp {
            pts.push(p);
            colours.push(hfts::scene::palette(l));
        }
        for c in &o.contacts {
            for k in 0..200 {
                let z = 1.0 - 2.0 * (k as f64 + 0.5) / 200.0;
                let rr = (1.0 - z * z).sqrt();
                let t = k as f64 * 2.399_963_229_728_653;
                pts.push(c + hfts::Vector3::new(rr * t.cos(), rr * t.sin(), z) * 0.004);
                colours.push([230, 20, 20]);
            }
        }
        hfts::cloud::write_points_ply(path, &pts, None, &colours, &[])?;
        eprintln!("grasp plan: wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
