//! The dreaming phase, D's Alg. 5: evolve the grasping manifold towards the experiences.
//!
//! Fit a mixture `Ω` to `M_M` (Alg. 6: least BIC), then for every experience `Θ_E` draw
//! `N_r = max(0, β |M_M| / |M_E| · (1/(ρ m) − ∫ N(Θ | Θ_E, σI) p(Θ | Ω) dΘ))` samples from
//! `N(Θ_E, σI)` (D Eq. 6; the integral in closed form, [`Gmm::overlap_isotropic`]), keep those
//! within the joint limits and free of self-collision ("self-collision-free hand configurations
//! scattered around the experiences", D §3.2), resample `N_i` uniformly from `S_n ∪ M_M`, and
//! clear `M_E`. `N_r` is rounded to the nearest integer. Retraining the heuristic is the
//! caller's next step ([`crate::heuristic::Heuristic::train`]).

use crate::gmm::select::SelectParams;
use crate::gmm::{EmParams, Gmm, select_bic};
use crate::memory::{GenerationRecord, Memory};
use crate::{LearnError, Samples};
use grasp_wrench::sampling::task_rng;
use hand_kin::Hand;
use hand_kin::collision::CollisionModel;
use rand::Rng;
use rand::seq::index::sample;
use rand_distr::StandardNormal;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Parameters of Alg. 5.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DreamParams {
    /// Evolution speed β.
    pub beta: f64,
    /// Relaxation ρ (≥ β).
    pub rho: f64,
    /// `σ_ii`: the variance per coordinate of the neighbourhood Gaussian (D: π/36).
    pub sigma: f64,
    /// `N_i`: manifold samples kept.
    pub samples: usize,
    /// Alg. 6's search.
    pub select: SelectParams,
    /// EM settings of every fit.
    pub em: EmParams,
    /// Seed (generation `g` uses stream `g`).
    pub seed: u64,
}

impl DreamParams {
    /// D's balanced evolution: ρ = 2, β = 1, σ_ii = π/36 (Fig. 4a).
    pub fn balanced() -> Self {
        DreamParams {
            beta: 1.0,
            rho: 2.0,
            sigma: std::f64::consts::PI / 36.0,
            samples: 100_000,
            select: SelectParams {
                max_components: 12,
                patience: Some(2),
            },
            em: EmParams::default(),
            seed: 0,
        }
    }

    /// D's aggressive evolution: β = 1.5 (Fig. 4c).
    pub fn aggressive() -> Self {
        DreamParams {
            beta: 1.5,
            ..Self::balanced()
        }
    }

    /// D's conservative evolution: β = 0.5 (Fig. 4d).
    pub fn conservative() -> Self {
        DreamParams {
            beta: 0.5,
            ..Self::balanced()
        }
    }

    fn validate(&self) -> Result<(), LearnError> {
        if !(self.beta.is_finite() && self.beta >= 0.0) {
            return Err(LearnError::param("beta", self.beta, "finite and ≥ 0"));
        }
        if !(self.rho.is_finite() && self.rho > 0.0) {
            return Err(LearnError::param("rho", self.rho, "finite and > 0"));
        }
        if !(self.sigma.is_finite() && self.sigma > 0.0) {
            return Err(LearnError::param("sigma", self.sigma, "finite and > 0"));
        }
        if self.samples == 0 {
            return Err(LearnError::param("samples", 0, "at least 1"));
        }
        Ok(())
    }
}

/// What one dreaming phase did, beside the record it appends to the memory's history.
#[derive(Debug, Clone)]
pub struct Dream {
    /// The mixture fitted to the old manifold.
    pub gmm: Gmm,
    /// `N_r` asked for per experience (before rejecting samples outside `C_free`).
    pub asked: Vec<usize>,
    /// The record appended to the history.
    pub record: GenerationRecord,
}

/// One dreaming phase (Alg. 5 lines 4–12) on `memory`. Errors: no experiences (the bootstrap is
/// [`Memory::bootstrap`]), bad parameters, a GMM failure.
pub fn dream(
    memory: &mut Memory,
    hand: &Hand,
    collision: &CollisionModel,
    params: &DreamParams,
) -> Result<Dream, LearnError> {
    params.validate()?;
    if memory.experiences.is_empty() {
        return Err(LearnError::Empty {
            what: "the memory's experiences (M_E)",
        });
    }
    let t0 = Instant::now();
    let generation = memory.generation() + 1;
    let stream = task_rng(params.seed, generation as u64);
    let seed: u64 = stream.clone().random();
    let sel = select_bic(
        &memory.manifold,
        &params.select,
        &EmParams {
            seed,
            ..params.em.clone()
        },
    )?;
    let gmm = sel.best.gmm;
    let m = gmm.components() as f64;
    let (n_m, n_e) = (
        memory.manifold.len() as f64,
        memory.experiences.len() as f64,
    );
    let dofs = hand.kin().dofs();
    let sd = params.sigma.sqrt();
    let mut asked = Vec::with_capacity(memory.experiences.len());
    for e in memory.experiences.rows() {
        let overlap = gmm.overlap_isotropic(e, params.sigma)?;
        let nr = (params.beta * n_m / n_e * (1.0 / (params.rho * m) - overlap)).max(0.0);
        asked.push(nr.round() as usize);
    }
    // Samples around each experience, experience k from its own stream.
    let per: Vec<Vec<f64>> = memory
        .experiences
        .as_slice()
        .par_chunks(hand.dof_count())
        .zip(asked.par_iter())
        .enumerate()
        .map(|(k, (e, &nr))| {
            let mut rng = task_rng(seed, k as u64 + 1);
            let mut ws = hand.workspace();
            let mut out = Vec::with_capacity(nr * e.len());
            let mut q = vec![0.0; e.len()];
            let mut kept = 0;
            let mut tries = 0;
            while kept < nr && tries < 20 * nr {
                tries += 1;
                for (j, v) in q.iter_mut().enumerate() {
                    *v = e[j] + sd * rng.sample::<f64, _>(StandardNormal);
                }
                let inside = q
                    .iter()
                    .zip(dofs)
                    .all(|(v, d)| *v >= d.lower && *v <= d.upper);
                if inside && hand.forward(&q, &mut ws).is_ok() && !collision.self_collides(&ws) {
                    out.extend_from_slice(&q);
                    kept += 1;
                }
            }
            out
        })
        .collect();
    let s_n = Samples::new(hand.dof_count(), per.concat())?;
    let new_samples = s_n.len();
    // M_M ← SampleUniformly(S_n ∪ M_M, N_i).
    let mut union = memory.manifold.clone();
    union.extend(&s_n)?;
    let mut rng = task_rng(seed, 0);
    let keep = params.samples.min(union.len());
    let mut idx = sample(&mut rng, union.len(), keep).into_vec();
    idx.sort_unstable();
    memory.manifold = union.select(&idx)?;
    let experiences = memory.experiences.len();
    memory.experiences = Samples::empty(hand.dof_count())?;
    let record = GenerationRecord {
        generation,
        experiences,
        new_samples,
        components: gmm.components(),
        bic: sel.best.report.bic,
        seconds: t0.elapsed().as_secs_f64(),
    };
    memory.history.push(record.clone());
    Ok(Dream { gmm, asked, record })
}
