//! The execution module of D §3.1: plan grasps on objects with a hand model, keep the executed
//! ones (the hand-kin acceptance: pads on their contacts, force closure at the realised contacts,
//! no penetration or self-collision) as experiences, and measure the heuristic's positioning
//! error `ε = ‖γ − T_O(F(Θ_γ), H)‖` (D-fig7).

use crate::LearnError;
use grasp_mesh::Mesh;
use hand_kin::Hand;
use hand_kin::reach::MeshInput;
use hfts::Vector3;
use hfts::hand::{HandModel, rigid_fit};
use hfts::planner::PlannerParams;
use hfts::search::{SearchParams, search};
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// One planned grasp.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// Whether the hand executes it.
    pub accepted: bool,
    /// The heuristic's configuration `Θ_γ` for the planned contacts.
    pub predicted: Vec<f64>,
    /// The realised (post-optimised) configuration.
    pub executed: Vec<f64>,
    /// `ε`: the fingertips of `Θ_γ`, rigidly fitted onto the contacts, against them
    /// (`√Σ‖p_i − c_i‖²`, metres).
    pub positioning_error: f64,
    /// The planner's reachability residual.
    pub residual: f64,
    /// Qµ of the planned contacts (a learned hand's estimate when it gives one).
    pub q: f64,
    /// Qµ at the realised contacts, as the acceptance test measured it.
    pub realised_q: Option<f64>,
    /// Distance from the object's centre of mass to the contacts' centre (R*'s `r`), metres.
    pub r: f64,
    /// Planning and realisation time, seconds.
    pub seconds: f64,
    /// Why it was rejected, if it was.
    pub failure: Option<String>,
}

/// `ε` of configuration `q` on `contacts`: its grasp fingertips rigidly fitted onto them.
pub fn positioning_error(hand: &Hand, q: &[f64], contacts: &[Vector3]) -> Result<f64, LearnError> {
    let mut ws = hand.workspace();
    hand.forward(q, &mut ws)?;
    let tips: Vec<Vector3> = hand
        .grasp()
        .iter()
        .map(|&t| hand.tip(t, &ws).position)
        .collect();
    if tips.len() != contacts.len() {
        return Err(LearnError::Dimension {
            what: "contacts (one per grasp fingertip)",
            got: contacts.len(),
            expected: tips.len(),
        });
    }
    let t = rigid_fit(&tips, contacts);
    Ok(tips
        .iter()
        .zip(contacts)
        .map(|(p, c)| (t * nalgebra::Point3::from(*p) - nalgebra::Point3::from(*c)).norm_squared())
        .sum::<f64>()
        .sqrt())
}

/// Centre of mass of a closed mesh of uniform density (input frame), by the divergence theorem;
/// the area-weighted surface centroid when the mesh encloses no volume.
pub fn centre_of_mass(mesh: &Mesh) -> Vector3 {
    let t = mesh.transform();
    let v: Vec<Vector3> = mesh.vertices().iter().map(|p| t.to_input(p)).collect();
    let (mut vol, mut c) = (0.0f64, Vector3::zeros());
    let (mut area, mut s) = (0.0f64, Vector3::zeros());
    for f in mesh.faces() {
        let (a, b, d) = (v[f[0] as usize], v[f[1] as usize], v[f[2] as usize]);
        let w = a.dot(&b.cross(&d)) / 6.0;
        vol += w;
        c += w * (a + b + d) / 4.0;
        let ar = 0.5 * (b - a).cross(&(d - a)).norm();
        area += ar;
        s += ar * (a + b + d) / 3.0;
    }
    if vol.abs() > 1e-12 * area.powf(1.5).max(1e-300) {
        c / vol
    } else {
        s / area.max(1e-300)
    }
}

/// Plans up to `attempts` grasps (attempt `i` from stream `i` of `seed`, in fixed-size parallel
/// batches) on a prepared object with `model`, whose configurations are `hand`'s joints,
/// stopping after the batch in which `wanted` were accepted; `com` is the object's centre of
/// mass. Trials come in attempt order.
#[allow(clippy::too_many_arguments)]
pub fn trials<H>(
    model: &H,
    hand: &Hand,
    input: &MeshInput<H::Object>,
    com: &Vector3,
    params: PlannerParams,
    wanted: usize,
    attempts: usize,
    seed: u64,
) -> Result<Vec<Trial>, LearnError>
where
    H: HandModel<Config = Vec<f32>> + Sync,
    H::Object: Sync,
{
    if attempts == 0 {
        return Ok(Vec::new());
    }
    let out = search(
        &input.space,
        &input.graph,
        model,
        &input.object,
        params,
        &SearchParams {
            wanted: wanted.clamp(1, attempts),
            budget: Duration::from_secs(86_400),
            max_attempts: Some(attempts),
            batch: 8,
            seed,
            // Every attempt of a batch is a trial of D's execution module.
            stop_at_wanted: false,
        },
    )?;
    let mut v = Vec::with_capacity(out.attempts.len());
    for a in &out.attempts {
        let o = &a.outcome;
        let predicted: Vec<f64> = o.reach.config.iter().map(|&x| x as f64).collect();
        let centre = o.contacts.iter().sum::<Vector3>() / o.contacts.len().max(1) as f64;
        v.push(Trial {
            accepted: o.accepted,
            // ε is the heuristic's error on the contacts it was asked for: the planned ones.
            positioning_error: positioning_error(hand, &predicted, &o.planned_contacts)?,
            predicted,
            executed: o.realisation.config.iter().map(|&x| x as f64).collect(),
            residual: o.residual,
            q: o.q,
            realised_q: o.realisation.contact_quality,
            r: (centre - com).norm(),
            seconds: o.seconds,
            failure: o.realisation.failure.as_ref().map(|f| f.to_string()),
        });
    }
    Ok(v)
}
