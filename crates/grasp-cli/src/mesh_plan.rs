//! `grasp mesh-plan`: multilevel contact optimisation on a mesh file (Paper B).

use anyhow::{Context, Result, bail};
use clap::Args;
use grasp_mesh::optimize::{heuristic_inits, random_faces};
use grasp_mesh::{
    Hierarchy, HierarchyParams, Mesh, Neighbourhood, PlanParams, PlanResult, Vector3, multilevel,
};
use rand::SeedableRng;
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct MeshPlanArgs {
    /// Mesh file (.obj, .stl, .ply).
    #[arg(long)]
    mesh: PathBuf,
    /// Number of contacts m.
    #[arg(long, default_value_t = 3)]
    contacts: usize,
    /// Reachability bound r, in the normalised frame (farthest vertex at distance 1).
    #[arg(long, default_value_t = 0.5)]
    reach: f64,
    /// Friction coefficient µ.
    #[arg(long, default_value_t = 1.0)]
    mu: f64,
    /// Coarsening steps u.
    #[arg(long, default_value_t = 4)]
    levels: usize,
    /// Faces of the coarsest level.
    #[arg(long = "top-faces", default_value_t = 100)]
    top_faces: usize,
    /// Neighbourhood order η: a number, or `adaptive`.
    #[arg(long, default_value = "adaptive")]
    eta: String,
    /// Initialisation: `random` (one per run) or `heuristic` (k-means, every cluster combination).
    #[arg(long, default_value = "random")]
    init: String,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Number of runs (random initialisation).
    #[arg(long, default_value_t = 1)]
    runs: usize,
    /// Write the mesh with the best grasp's contacts marked (PLY with vertex colours).
    #[arg(long = "out-scene")]
    out_scene: Option<PathBuf>,
}

pub fn run(a: MeshPlanArgs) -> Result<ExitCode> {
    if a.runs == 0 {
        anyhow::bail!("invalid option --runs 0: ask for at least one run");
    }
    crate::check_output(
        "--out-scene",
        a.out_scene.as_deref(),
        &[Some(a.mesh.as_path())],
    )?;
    let neighbourhood = match a.eta.as_str() {
        "adaptive" => Neighbourhood::Adaptive,
        n => Neighbourhood::Fixed(
            n.parse()
                .with_context(|| format!("--eta must be a number or `adaptive`, got {n:?}"))?,
        ),
    };
    let params = PlanParams {
        contacts: a.contacts,
        reach: a.reach,
        mu: a.mu,
        neighbourhood,
        ..Default::default()
    };
    params.validate().context("invalid options")?;
    let (mesh, warnings) = Mesh::load(&a.mesh)?;
    for w in &warnings {
        eprintln!("grasp mesh-plan: {}: {w}", a.mesh.display());
    }
    let h = Hierarchy::build(
        &mesh,
        &HierarchyParams {
            top_faces: a.top_faces,
            coarsenings: a.levels,
        },
    )?;
    let top = h.level(h.len() - 1);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(a.seed);
    let inits: Vec<Vec<u32>> = match a.init.as_str() {
        "random" => (0..a.runs)
            .map(|_| random_faces(top, a.contacts, &mut rng))
            .collect(),
        // B clusters into 6; more contacts need at least one cluster each.
        "heuristic" => heuristic_inits(top, &params, a.contacts.max(6), &mut rng)?,
        other => bail!("--init must be `random` or `heuristic`, got {other:?}"),
    };
    let mut best: Option<PlanResult> = None;
    for init in &inits {
        let t = Instant::now();
        let r = multilevel(&h, init, &params)?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        println!(
            "{}",
            json!({
                "contacts": r.contacts, "normals": r.normals, "faces": r.faces, "q": r.q, "reach": r.reach,
                "theta": r.theta, "evaluations": r.evaluations, "hull_evaluations": r.hull_evaluations, "levels": r.levels, "steps_per_level": r.steps_per_level,
                "level_faces": h.face_counts(), "time_ms": ms,
            })
        );
        if best.as_ref().is_none_or(|b| r.theta > b.theta) {
            best = Some(r);
        }
    }
    if let (Some(path), Some(b)) = (&a.out_scene, &best) {
        write_scene(path, &mesh, b)?;
        eprintln!("grasp mesh-plan: scene written to {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// The mesh (grey, input frame) with a red icosahedron at every contact and a green spike
/// along each inward normal.
fn write_scene(path: &std::path::Path, mesh: &Mesh, r: &PlanResult) -> Result<()> {
    let t = mesh.transform();
    let mut pos: Vec<[f64; 3]> = mesh
        .vertices()
        .iter()
        .map(|v| t.to_input(v))
        .map(|p| [p.x, p.y, p.z])
        .collect();
    let mut col = vec![[180u8, 180, 180]; pos.len()];
    let mut faces: Vec<[u32; 3]> = mesh.faces().to_vec();
    let radius = 0.03 * t.scale;
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let ico: Vec<Vector3> = [
        [-1.0, phi, 0.0],
        [1.0, phi, 0.0],
        [-1.0, -phi, 0.0],
        [1.0, -phi, 0.0],
        [0.0, -1.0, phi],
        [0.0, 1.0, phi],
        [0.0, -1.0, -phi],
        [0.0, 1.0, -phi],
        [phi, 0.0, -1.0],
        [phi, 0.0, 1.0],
        [-phi, 0.0, -1.0],
        [-phi, 0.0, 1.0],
    ]
    .iter()
    .map(|v| Vector3::new(v[0], v[1], v[2]).normalize())
    .collect();
    let ico_f: [[u32; 3]; 20] = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for (c, n) in r.contacts.iter().zip(&r.normals) {
        let c = Vector3::from(*c);
        let base = pos.len() as u32;
        for v in &ico {
            let p = c + v * radius;
            pos.push([p.x, p.y, p.z]);
            col.push([220, 30, 30]);
        }
        faces.extend(
            ico_f
                .iter()
                .map(|f| [base + f[0], base + f[1], base + f[2]]),
        );
        // A thin spike from outside towards the contact along the inward normal.
        let n = Vector3::from(*n);
        let tail = c - n * (6.0 * radius);
        let side = if n.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let u = n.cross(&side).normalize() * (0.3 * radius);
        let w = n.cross(&u).normalize() * (0.3 * radius);
        let base = pos.len() as u32;
        for p in [c, tail + u, tail - u * 0.5 + w, tail - u * 0.5 - w] {
            pos.push([p.x, p.y, p.z]);
            col.push([30, 160, 30]);
        }
        faces.extend([
            [base, base + 1, base + 2],
            [base, base + 2, base + 3],
            [base, base + 3, base + 1],
            [base + 1, base + 3, base + 2],
        ]);
    }
    grasp_mesh::io::write_ply(path, &pos, &col, &faces)?;
    Ok(())
}
