//! Offline training data for Θ (E §4, \[32\]): simulated grasps labelled by outcome.
//!
//! Each training trial holds one of the given grasps with a random stiffness (log-uniform in
//! a box) and no adaptation while the object is filled at a random rate until it fails or the
//! filling ends, or (every [`TrainParams::shake_every`]-th trial) while the hand shakes with a
//! random load. Grasp states are sampled every [`TrainParams::sample_every`] seconds after
//! the loads settle. A state is labelled **stable** when the grasp still held
//! [`TrainParams::margin`] seconds later, **unstable** when it failed within that margin —
//! the states that precede a drop.

use crate::AdaptError;
use crate::body::ObjectBody;
use crate::impedance::ImpedanceParams;
use crate::sim::SimParams;
use crate::stability::GraspState;
use crate::tactile::TactileParams;
use crate::trial::{Grasp, Method, Outcome, Scenario, Setup, ShakeAxis, TrialParams, run_trial};
use hfts::hand::HandModel;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How training data are generated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainParams {
    /// Simulated trials.
    pub trials: usize,
    /// Stiffness box (per axis, lower and upper), log-uniform.
    pub stiffness_box: ([f64; 3], [f64; 3]),
    /// Filling rates, kg/s (uniform).
    pub rates: (f64, f64),
    /// Largest filling, kg.
    pub max_added: f64,
    /// Sampling period of states, s.
    pub sample_every: f64,
    /// Look-ahead of the labels, s.
    pub margin: f64,
    /// Every this many trials one shakes instead of filling (0: none shake).
    pub shake_every: usize,
    /// Seed.
    pub seed: u64,
}

impl Default for TrainParams {
    fn default() -> Self {
        Self {
            trials: 120,
            stiffness_box: ([3.0, 0.5, 0.5], [60.0, 12.0, 12.0]),
            rates: (0.03, 0.1),
            max_added: 0.4,
            sample_every: 0.02,
            margin: 0.4,
            shake_every: 2,
            seed: 0,
        }
    }
}

/// Labelled states and how the trials ended.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainingSet {
    /// States of grasps that held.
    pub stable: Vec<GraspState>,
    /// States that preceded a failure.
    pub unstable: Vec<GraspState>,
    /// Trials that failed.
    pub failed: usize,
    /// Trials run.
    pub trials: usize,
    /// Trials whose grasp could not hold at t = 0 (skipped).
    pub skipped: usize,
}

/// One trial's stable states, unstable states, and whether it failed.
type Labelled = (Vec<GraspState>, Vec<GraspState>, bool);

/// Generates Θ's training set from `objects` (each with its candidate grasps), in parallel,
/// the same whatever the thread count. `progress` is called once per trial.
pub fn training_set<H: HandModel + Sync>(
    objects: &[(&ObjectBody, Vec<Grasp>)],
    sim: &SimParams,
    impedance: &ImpedanceParams,
    tactile: &TactileParams,
    params: &TrainParams,
    progress: impl Fn() + Sync,
) -> Result<TrainingSet, AdaptError> {
    if params.trials == 0 {
        return Err(AdaptError::param("trials", 0, "at least one"));
    }
    let pool: Vec<(usize, usize)> = objects
        .iter()
        .enumerate()
        .flat_map(|(o, (_, gs))| (0..gs.len()).map(move |k| (o, k)))
        .collect();
    if pool.is_empty() {
        return Err(AdaptError::param("objects", 0, "at least one grasp"));
    }
    let (lo, hi) = params.stiffness_box;
    for j in 0..3 {
        crate::error::positive("stiffness_box", lo[j])?;
        if !(hi[j].is_finite() && hi[j] >= lo[j]) {
            return Err(AdaptError::param("stiffness_box", hi[j], "upper ≥ lower"));
        }
    }
    crate::error::positive("sample_every", params.sample_every)?;
    crate::error::positive("margin", params.margin)?;
    let results: Vec<Result<Option<Labelled>, AdaptError>> = (0..params.trials)
        .into_par_iter()
        .map(|i| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
                params.seed ^ (0x9e37_79b9 * (i as u64 + 1)),
            );
            let (o, k) = pool[rng.random_range(0..pool.len())];
            let k0: [f64; 3] = std::array::from_fn(|j| {
                (lo[j].ln() + rng.random::<f64>() * (hi[j] / lo[j]).ln()).exp()
            });
            let rate = params.rates.0 + rng.random::<f64>() * (params.rates.1 - params.rates.0);
            let setup: Setup<'_, H> = Setup {
                body: objects[o].0,
                grasp: objects[o].1[k],
                model: None,
                gaiter: None,
                sim: *sim,
                impedance: *impedance,
                tactile: *tactile,
            };
            let tp = TrialParams {
                initial_stiffness: k0,
                seed: rng.random(),
                record_every: ((params.sample_every / sim.dt).round() as usize).max(1),
                ..Default::default()
            };
            // Every `shake_every`-th trial shakes the hand (E-fig20's motion) with a random load;
            // the others fill (E-fig15's).
            let scenario =
                if params.shake_every > 0 && i % params.shake_every == params.shake_every - 1 {
                    let axis = if rng.random::<bool>() {
                        ShakeAxis::Horizontal
                    } else {
                        ShakeAxis::Vertical
                    };
                    Scenario::shake(axis, rng.random::<f64>() * params.max_added * 0.25)
                } else {
                    Scenario::Fill {
                        rate,
                        max_added: params.max_added,
                    }
                };
            let res = run_trial(&setup, &scenario, Method::None, &tp);
            progress();
            let res = match res {
                Ok(r) => r,
                Err(AdaptError::DoesNotHold { .. }) => return Ok(None),
                Err(e) => return Err(e),
            };
            let failed = res.outcome != Outcome::Survived;
            let (mut s, mut u) = (Vec::new(), Vec::new());
            for smp in res.series.iter().filter(|s| s.t >= tp.settle) {
                let g = GraspState {
                    stiffness: smp.stiffness,
                    rest: smp.rest,
                    tactile: smp.tactile,
                };
                if failed && smp.t >= res.end_time - params.margin {
                    u.push(g);
                } else if !failed || smp.t < res.end_time - params.margin {
                    s.push(g);
                }
            }
            Ok(Some((s, u, failed)))
        })
        .collect();
    let mut set = TrainingSet {
        trials: params.trials,
        ..Default::default()
    };
    for r in results {
        match r? {
            Some((s, u, failed)) => {
                set.stable.extend(s);
                set.unstable.extend(u);
                set.failed += usize::from(failed);
            }
            None => set.skipped += 1,
        }
    }
    Ok(set)
}
