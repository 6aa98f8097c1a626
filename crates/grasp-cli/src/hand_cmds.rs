//! `grasp hand-info` and `grasp fk`: a hand's DOFs, fingertips and couplings, and forward
//! kinematics of every link.

use anyhow::{Context, Result, bail};
use clap::Args;
use hand_kin::{Hand, Kinematics};
use rand::{Rng, SeedableRng};
use serde_json::{Map, Value, json};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct HandInfoArgs {
    /// The hand's URDF.
    #[arg(long)]
    urdf: PathBuf,
    /// Its description (RON: fingertips, radius, grasp fingers, couplings).
    #[arg(long)]
    hand: PathBuf,
    /// Configurations sampled for the fingertip-workspace summary.
    #[arg(long, default_value_t = 10_000)]
    samples: usize,
    /// Random seed of the sampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

#[derive(Args, Debug)]
pub struct FkArgs {
    /// The hand's URDF.
    #[arg(long)]
    urdf: PathBuf,
    /// Its description; adds the fingertips to the output.
    #[arg(long)]
    hand: Option<PathBuf>,
    /// Joint values as a JSON object, joint name → value (left-out joints are 0; mimic joints
    /// follow their leaders).
    #[arg(long, default_value = "{}")]
    joints: String,
}

fn v3(v: &nalgebra::Vector3<f64>) -> Value {
    json!([v.x, v.y, v.z])
}

/// The largest distance from a round fingertip's cap (its pad, and the points at half and full
/// angle over 8 azimuths) to its link's collision surface; `None` without a cap or geometry.
fn cap_off_surface(
    col: &hand_kin::collision::CollisionModel,
    tip: &hand_kin::hand::Fingertip,
) -> Option<f64> {
    let r = tip.roll?;
    let n = tip.normal;
    let (u, v) = grasp_wrench::tangent_basis(&n);
    let mut worst = col.surface_distance(tip.link, &tip.point)?;
    for k in 0..8 {
        let phi = k as f64 * std::f64::consts::TAU / 8.0;
        let side = u * phi.cos() + v * phi.sin();
        for t in [0.5 * r.angle, r.angle] {
            let d = n * t.cos() + side * t.sin();
            worst = worst.max(col.surface_distance(tip.link, &(r.centre + d * r.radius))?);
        }
    }
    Some(worst)
}

pub fn hand_info(a: HandInfoArgs) -> Result<ExitCode> {
    let h = Hand::load(&a.urdf, &a.hand)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(a.seed);
    let mut ws = h.workspace();
    let n = a.samples.max(1);
    let mut lo = vec![[f64::INFINITY; 3]; h.tips().len()];
    let mut hi = vec![[f64::NEG_INFINITY; 3]; h.tips().len()];
    let mut adapt = 0.0;
    for _ in 0..n {
        let q: Vec<f64> = h
            .kin()
            .dofs()
            .iter()
            .map(|d| rng.random_range(d.lower..=d.upper))
            .collect();
        h.forward(&q, &mut ws)?;
        for t in 0..h.tips().len() {
            let p = h.tip(t, &ws).position;
            for k in 0..3 {
                lo[t][k] = lo[t][k].min(p[k]);
                hi[t][k] = hi[t][k].max(p[k]);
            }
        }
        adapt += h.adaptability(h.grasp(), &ws);
    }
    let couplings: Vec<Value> = h
        .kin()
        .joints()
        .iter()
        .filter_map(|j| {
            let d = j.drive?;
            (h.kin().dofs()[d.dof].name != j.name).then(|| {
                json!({"joint": j.name, "leader": h.kin().dofs()[d.dof].name,
                       "multiplier": d.multiplier, "offset": d.offset})
            })
        })
        .collect();
    let col = hand_kin::collision::CollisionModel::new(h.kin())?;
    let out = json!({
        "name": h.kin().name(),
        "description": h.desc().name,
        "links": h.kin().links().len(),
        "joints": h.kin().joints().len(),
        "dofs": h.kin().dofs().iter().map(|d| json!({"name": d.name, "lower": d.lower, "upper": d.upper})).collect::<Vec<_>>(),
        "followers": couplings,
        "fingertips": h.tips().iter().enumerate().map(|(t, tip)| json!({
            "name": tip.name, "link": h.kin().links()[tip.link], "chain_dofs": tip.chain.len(),
            // A description check: how far the pad lies from its link's collision surface.
            "pad_off_surface_m": col.surface_distance(tip.link, &tip.point),
            // A round fingertip's cap; a description check: how far the cap's points (its
            // centre, half and full angle over 8 azimuths) lie from the link's surface.
            "roll": tip.roll.map(|r| json!({
                "radius": r.radius, "angle": r.angle,
                "centre": [r.centre.x, r.centre.y, r.centre.z],
                "cap_off_surface_max_m": cap_off_surface(&col, tip)})),
            "workspace_min": lo[t], "workspace_max": hi[t]})).collect::<Vec<_>>(),
        "grasp": h.desc().grasp,
        "thumb": h.desc().thumb,
        "radius": h.desc().radius,
        "samples": n,
        "mean_adaptability": adapt / n as f64,
    });
    println!("{out}");
    Ok(ExitCode::SUCCESS)
}

pub fn fk(a: FkArgs) -> Result<ExitCode> {
    let given: Map<String, Value> =
        serde_json::from_str(&a.joints).context("--joints must be a JSON object name → number")?;
    let mut values = Vec::new();
    for (k, v) in given {
        let Some(x) = v.as_f64() else {
            bail!("--joints: `{k}` is not a number");
        };
        values.push((k, x));
    }
    let (kin, desc) = match &a.hand {
        Some(d) => {
            let h = Hand::load(&a.urdf, d)?;
            (h.kin().clone(), Some(h))
        }
        None => (Kinematics::load(&a.urdf, &[], &[])?, None),
    };
    let q = kin.dofs_from_names(&values)?;
    let mut ws = kin.workspace();
    kin.forward(&q, &mut ws)?;
    let mut links = Map::new();
    for (i, name) in kin.links().iter().enumerate() {
        let p = ws.links[i];
        let r = p.rotation;
        links.insert(
            name.clone(),
            json!({"translation": v3(&p.translation.vector), "rotation": [r.w, r.i, r.j, r.k]}),
        );
    }
    let mut out = json!({"links": links});
    if let Some(h) = desc {
        let tips: Map<String, Value> = (0..h.tips().len())
            .map(|t| {
                let tp = h.tip(t, &ws);
                (
                    h.tips()[t].name.clone(),
                    json!({"position": v3(&tp.position), "normal": v3(&tp.normal)}),
                )
            })
            .collect();
        out["fingertips"] = Value::Object(tips);
    }
    println!("{out}");
    Ok(ExitCode::SUCCESS)
}

#[derive(Args, Debug)]
pub struct ReachTableArgs {
    /// The hand's URDF.
    #[arg(long)]
    urdf: PathBuf,
    /// Its description.
    #[arg(long)]
    hand: PathBuf,
    /// Configurations to sample.
    #[arg(long, default_value_t = 1_000_000)]
    samples: usize,
    /// Keep samples whose adaptability exceeds this.
    #[arg(long = "min-adaptability", default_value_t = 0.0)]
    min_adaptability: f64,
    /// Where to write the cache.
    #[arg(long)]
    out: PathBuf,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

pub fn reach_table(a: ReachTableArgs) -> Result<ExitCode> {
    use hand_kin::reach::{TableHand, TableParams};
    let h = Hand::load(&a.urdf, &a.hand)?;
    let params = TableParams {
        samples: a.samples,
        min_adaptability: a.min_adaptability,
        seed: a.seed,
        ..Default::default()
    };
    let t0 = std::time::Instant::now();
    let pb = indicatif::ProgressBar::new(a.samples as u64);
    pb.set_style(
        indicatif::ProgressStyle::with_template("{msg} {bar:40} {pos}/{len} ({eta})")
            .expect("static template"),
    );
    pb.set_message("sampling configurations");
    let th = TableHand::build_parallel(h, &params, || pb.inc(1))?;
    pb.finish_and_clear();
    th.save(&a.out)?;
    let out = json!({
        "hand": th.hand().kin().name(),
        "sampled": th.sampled(),
        "kept": th.len(),
        "seconds": t0.elapsed().as_secs_f64(),
        "out": a.out.display().to_string(),
    });
    println!("{out}");
    Ok(ExitCode::SUCCESS)
}
