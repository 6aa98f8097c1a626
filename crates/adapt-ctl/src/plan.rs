//! From the HFTS planner's grasps to the grasps adaptation starts from.

use crate::body::ObjectBody;
use crate::statics::{Contact, max_load};
use crate::trial::Grasp;
use crate::{AdaptError, Vector3};
use hand_kin::Description;
use hand_kin::reach::MeshInput;
use hfts::hand::HandModel;
use hfts::planner::{PlanOutcome, Planner, PlannerParams};

/// The hand's fingertip index of the paper's F1, F2 and F3 (the thumb): F1, F2 are the grasp
/// set's other two fingertips in their order. Errors unless the grasp set has exactly three
/// fingertips one of which is the thumb.
pub fn paper_order(desc: &Description) -> Result<[usize; 3], AdaptError> {
    let thumb = desc.grasp.iter().position(|n| *n == desc.thumb);
    let others: Vec<usize> = (0..desc.grasp.len())
        .filter(|&i| Some(i) != thumb)
        .collect();
    match (thumb, others.as_slice()) {
        (Some(t), [a, b]) => Ok([*a, *b, t]),
        _ => Err(AdaptError::CannotStart {
            why: format!(
                "paper E adapts three-fingertip grasps with a thumb; {} grasps with {:?} (thumb {:?})",
                desc.name, desc.grasp, desc.thumb
            ),
        }),
    }
}

/// The planner setting of Paper E's adaptation experiments: E's parameters at friction `mu`
/// (the simulation's), with the hand's pads kept within two pad radii of their contacts.
pub fn holding_planner(mu: f64, tip_radius: f64) -> PlannerParams {
    PlannerParams {
        mu,
        max_position_error: Some(2.0 * tip_radius),
        ..PlannerParams::paper_e()
    }
}

/// The accepted plans whose realised contacts (on the true mesh) hold `body` quasi-statically
/// with `margin` × its weight to spare (µ, f_max as given), best θ first, in the paper's
/// finger order.
pub fn holding_grasps<C>(
    outcomes: &[PlanOutcome<C>],
    order: [usize; 3],
    body: &ObjectBody,
    (mu, f_max, gravity): (f64, f64, f64),
    margin: f64,
) -> Vec<(f64, Grasp)> {
    let com = body.centre_of_mass();
    let mut scored: Vec<(f64, Grasp)> = outcomes
        .iter()
        .filter(|o| o.accepted && o.realisation.contacts.len() == 3)
        .filter_map(|o| {
            let c = &o.realisation.contacts;
            let g = Grasp {
                contacts: order.map(|i| c[i].position),
                normals: order.map(|i| c[i].normal.try_normalize(1e-12).unwrap_or_else(Vector3::z)),
            };
            let contacts: Vec<Contact> = (0..3)
                .map(|i| Contact {
                    position: g.contacts[i],
                    normal: g.normals[i],
                })
                .collect();
            let cap = max_load(&contacts, mu, f_max, -Vector3::z(), com).ok()?;
            (cap.value > body.mass() * gravity * margin).then_some((o.theta, g))
        })
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    scored
}

/// The planner runs of [`plan_holding`] and the grasps among them that hold.
#[derive(Debug, Clone)]
pub struct Planned {
    /// Planner runs.
    pub runs: usize,
    /// Runs whose grasp the planner accepted.
    pub accepted: usize,
    /// `(θ, grasp)` of the accepted grasps that hold ([`holding_grasps`]), best θ first.
    pub grasps: Vec<(f64, Grasp)>,
}

/// `runs` planner runs (Alg. 7 with `params`, in parallel, run `k` seeded by stream
/// `task + k` of `seed`: the same whatever the thread count) on a prepared mesh, and the
/// grasps among them that hold `body` ([`holding_grasps`] with `limits` and `margin`).
#[allow(clippy::too_many_arguments)]
pub fn plan_holding<H: HandModel>(
    input: &MeshInput<H::Object>,
    hand: &H,
    params: PlannerParams,
    runs: usize,
    (seed, task): (u64, u64),
    order: [usize; 3],
    body: &ObjectBody,
    (limits, margin): ((f64, f64, f64), f64),
) -> Result<Planned, AdaptError> {
    use rayon::prelude::*;
    let outs: Vec<PlanOutcome<H::Config>> = (0..runs)
        .into_par_iter()
        .map(|k| {
            let mut rng = grasp_wrench::sampling::task_rng(seed, task + k as u64);
            let mut pl = Planner::new(&input.space, &input.graph, hand, &input.object, params)?;
            pl.plan(&mut rng)
        })
        .collect::<Result<_, _>>()?;
    Ok(Planned {
        runs,
        accepted: outs.iter().filter(|o| o.accepted).count(),
        grasps: holding_grasps(&outs, order, body, limits, margin),
    })
}
