//! One simulated trial of Paper E's in-hand adaptation from a hand, a mesh and a body, end to
//! end: plan grasps with the hand on the mesh (Alg. 7 through its reachability table), keep the
//! best that holds the body quasi-statically, train Θ on simulated trials of those grasps (or
//! take a given model), build the gaiting search and run the scenario. What `grasp adapt` and
//! Python's `dexgrasp.adapt_trial` run.

use crate::AdaptError;
use crate::body::ObjectBody;
use crate::gait::{GaitSettings, Gaiter};
use crate::impedance::ImpedanceParams;
use crate::plan::{Planned, holding_planner, paper_order, plan_holding};
use crate::sim::SimParams;
use crate::stability::{Roc, StabilityModel, StabilityParams};
use crate::tactile::TactileParams;
use crate::train::{TrainParams, training_set};
use crate::trial::{
    Grasp, Method, Scenario, Setup, TrialParams, TrialResult, run_trial_with_progress,
};
use hand_kin::reach::{CodeKind, MeshPlan, TableHand, prepare_mesh};

/// What a session does.
#[derive(Debug, Clone)]
pub struct SessionParams {
    /// What happens to the grasped object.
    pub scenario: Scenario,
    /// Adaptation method.
    pub method: Method,
    /// Planner runs for the initial grasp (the best that holds is used).
    pub runs: usize,
    /// Simulated training trials when no model is given.
    pub train_trials: usize,
    /// Points sampled from the mesh for planning.
    pub points: usize,
    /// Top-down partitioning threshold of the hierarchy.
    pub tp: usize,
    /// Candidate spacing of the fingertip units over the pad radius.
    pub subsample: f64,
    /// Seed of everything random.
    pub seed: u64,
    /// The simulation (its `friction` is also the planner's µ; `tip_radius` the hand's pads).
    pub sim: SimParams,
    /// The controller.
    pub impedance: ImpedanceParams,
    /// The simulated tactile sensor.
    pub tactile: TactileParams,
    /// The gaiting search (the paper's scope by default).
    pub gait: GaitSettings,
}

impl SessionParams {
    /// A session of `scenario` with `method`, the defaults of `grasp adapt` otherwise (16
    /// planner runs, 48 training trials, 10,000 points, Tp 10, units r/2 apart as paper C's —
    /// [`MeshPlan::PAPER_E_SUBSAMPLE`] gives paper E's density, which wants a larger table and
    /// more runs than these —, seed 0) and pads of `tip_radius`.
    pub fn new(scenario: Scenario, method: Method, tip_radius: f64) -> Self {
        Self {
            scenario,
            method,
            runs: 16,
            train_trials: 48,
            points: 10_000,
            tp: 10,
            subsample: 0.5,
            seed: 0,
            sim: SimParams {
                tip_radius,
                ..Default::default()
            },
            impedance: ImpedanceParams::default(),
            tactile: TactileParams::default(),
            gait: GaitSettings::default(),
        }
    }
}

/// How Θ was trained in a session.
#[derive(Debug, Clone)]
pub struct Training {
    /// Simulated trials.
    pub trials: usize,
    /// Stable states.
    pub stable: usize,
    /// Unstable states.
    pub unstable: usize,
    /// Θ's ROC curve (its AUC, the chosen threshold).
    pub roc: Roc,
}

/// A session's outcome.
#[derive(Debug, Clone)]
pub struct Session {
    /// The planner runs and the grasps among them that hold.
    pub planned: Planned,
    /// The grasp the trial starts from (the best that holds).
    pub grasp: Grasp,
    /// Θ (trained here or given).
    pub model: StabilityModel,
    /// How Θ was trained; `None` when it was given.
    pub training: Option<Training>,
    /// The trial.
    pub result: TrialResult,
}

/// Progress callbacks of a session.
pub struct Progress<'a> {
    /// After each training trial.
    pub trained: &'a (dyn Fn() + Sync),
    /// During the trial: simulated time and the scenario's end, s.
    pub simulated: &'a dyn Fn(f64, f64),
}

impl Default for Progress<'_> {
    fn default() -> Self {
        Self {
            trained: &|| {},
            simulated: &|_, _| {},
        }
    }
}

/// Runs one session (see the module docs) with hand `th` (its acceptance µ should be
/// `params.sim.friction`) on `mesh` holding `body`. Errors: no planned grasp holds the body
/// ([`AdaptError::CannotStart`], with the numbers), bad parameters, a model that does not fit.
pub fn run_session(
    th: &TableHand,
    mesh: &grasp_mesh::Mesh,
    body: &ObjectBody,
    model: Option<StabilityModel>,
    params: &SessionParams,
    progress: &Progress<'_>,
) -> Result<Session, AdaptError> {
    if params.runs == 0 {
        return Err(AdaptError::param("runs", 0, "at least one planner run"));
    }
    // Paper E plans and gaits with D Eq. 1's code (its residual bounds are in that code's
    // units): a table queried with another code is queried with D Eq. 1's here.
    let paper;
    let th = match th.code() {
        CodeKind::Paper => th,
        _ => {
            paper = th
                .clone()
                .with_code(CodeKind::Paper)
                .map_err(|e| hfts::HftsError::HandModel(Box::new(e)))?;
            &paper
        }
    };
    let desc = th.hand().desc();
    let order = paper_order(desc)?;
    let sim = params.sim;
    let input = prepare_mesh(
        th,
        desc.radius,
        mesh,
        &MeshPlan {
            points: params.points,
            tp: params.tp,
            subsample: params.subsample,
            seed: params.seed,
        },
    )?;
    let planned = plan_holding(
        &input,
        th,
        holding_planner(sim.friction, desc.radius),
        params.runs,
        (params.seed, 0),
        order,
        body,
        ((sim.friction, params.impedance.max_force, sim.gravity), 1.0),
    )?;
    let Some(&(_, grasp)) = planned.grasps.first() else {
        return Err(AdaptError::CannotStart {
            why: format!(
                "none of {} planned grasps ({} accepted) holds the object ({:.1} g) within µ = {} and f_max = {} N",
                planned.runs,
                planned.accepted,
                body.mass() * 1e3,
                sim.friction,
                params.impedance.max_force
            ),
        });
    };
    let (model, training) = match model {
        Some(m) => (m, None),
        None => {
            let pool = vec![(
                body,
                planned
                    .grasps
                    .iter()
                    .take(24)
                    .map(|g| g.1)
                    .collect::<Vec<_>>(),
            )];
            let set = training_set::<TableHand>(
                &pool,
                &sim,
                &params.impedance,
                &params.tactile,
                &TrainParams {
                    trials: params.train_trials,
                    seed: params.seed,
                    ..Default::default()
                },
                progress.trained,
            )?;
            let (m, roc) = StabilityModel::fit(
                &set.stable,
                &set.unstable,
                &StabilityParams {
                    seed: params.seed,
                    ..Default::default()
                },
            )?;
            let t = Training {
                trials: set.trials,
                stable: set.stable.len(),
                unstable: set.unstable.len(),
                roc,
            };
            (m, Some(t))
        }
    };
    let gaiter = Gaiter::new(&input.graph, th, order, params.gait)?;
    let setup = Setup {
        body,
        grasp,
        model: Some(&model),
        gaiter: Some(&gaiter),
        sim,
        impedance: params.impedance,
        tactile: params.tactile,
    };
    let result = run_trial_with_progress(
        &setup,
        &params.scenario,
        params.method,
        &TrialParams {
            seed: params.seed,
            ..Default::default()
        },
        progress.simulated,
    )?;
    Ok(Session {
        planned,
        grasp,
        model,
        training,
        result,
    })
}
