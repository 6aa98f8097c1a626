//! The memory `M = (M_M, M_E)` of D §3: the grasping manifold's samples and the experiences
//! gathered since the last dreaming phase, with the evolution's history; saved as a versioned
//! file that carries the hand's fingerprint, so an evolution resumes where it stopped.

use crate::{LearnError, Samples, persist};
use grasp_wrench::sampling::task_rng;
use hand_kin::Hand;
use hand_kin::collision::CollisionModel;
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// File format tag of a saved memory.
pub const FORMAT: &str = "dexgrasp.memory";
/// Its version.
pub const VERSION: u32 = 1;

/// One generation of the evolution, as recorded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenerationRecord {
    /// Generation number (1 = the first dreaming after the bootstrap).
    pub generation: usize,
    /// Experiences dreamt on, `|M_E|`.
    pub experiences: usize,
    /// New samples drawn around them, `|S_n|` (D-fig6).
    pub new_samples: usize,
    /// Mixture components chosen by BIC (Alg. 6).
    pub components: usize,
    /// Its BIC.
    pub bic: f64,
    /// Wall time of the dreaming phase (GMM, resampling), seconds.
    pub seconds: f64,
}

/// `M = (M_M, M_E)` and the evolution so far.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Memory {
    /// `M_M`: the grasping manifold's samples (hand configurations).
    pub manifold: Samples,
    /// `M_E`: post-optimised configurations of grasps executed since the last dreaming.
    pub experiences: Samples,
    /// Generations dreamt so far.
    pub history: Vec<GenerationRecord>,
}

/// `n` configurations uniform within the joint limits and free of self-collision (D Alg. 5
/// line 2, `SampleUniformly(C_free, N_i)`); sample `i` comes from stream `i` of `seed`, so the
/// set does not depend on the thread count. Gives up (an error) if fewer than one in 1,000
/// draws is collision-free.
pub fn sample_free(
    hand: &Hand,
    collision: &CollisionModel,
    n: usize,
    seed: u64,
) -> Result<Samples, LearnError> {
    let d = hand.dof_count();
    let dofs = hand.kin().dofs();
    let rows: Vec<Option<Vec<f64>>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let mut rng = task_rng(seed, i as u64);
            let mut ws = hand.workspace();
            for _ in 0..1000 {
                let q: Vec<f64> = dofs
                    .iter()
                    .map(|j| rng.random_range(j.lower..=j.upper))
                    .collect();
                if hand.forward(&q, &mut ws).is_ok() && !collision.self_collides(&ws) {
                    return Some(q);
                }
            }
            None
        })
        .collect();
    let mut data = Vec::with_capacity(n * d);
    for r in rows {
        data.extend(r.ok_or_else(|| {
            LearnError::param(
                "hand",
                hand.kin().name(),
                "fewer than 1 in 1,000 uniform configurations is free of self-collision",
            )
        })?);
    }
    Samples::new(d, data)
}

impl Memory {
    /// The bootstrap memory: `n` uniform collision-free configurations, no experiences.
    pub fn bootstrap(
        hand: &Hand,
        collision: &CollisionModel,
        n: usize,
        seed: u64,
    ) -> Result<Memory, LearnError> {
        if n == 0 {
            return Err(LearnError::param("manifold samples", 0, "at least 1"));
        }
        Ok(Memory {
            manifold: sample_free(hand, collision, n, seed)?,
            experiences: Samples::empty(hand.dof_count())?,
            history: Vec::new(),
        })
    }

    /// The current generation (0 before the first dreaming).
    pub fn generation(&self) -> usize {
        self.history.len()
    }

    /// Records an executed grasp's post-optimised configuration in `M_E`.
    pub fn add_experience(&mut self, q: &[f64]) -> Result<(), LearnError> {
        self.experiences.push(q)
    }

    /// Saves for `hand` (atomically: an interrupted save keeps the previous file).
    pub fn save(&self, path: &Path, hand: &Hand) -> Result<(), LearnError> {
        persist::save(path, FORMAT, VERSION, hand, self)
    }

    /// Loads a memory saved for `hand`. A file for another hand, of another format or version,
    /// truncated, or with configurations of the wrong length is a [`LearnError::Format`].
    pub fn load(path: &Path, hand: &Hand) -> Result<Memory, LearnError> {
        let m: Memory = persist::load(path, FORMAT, VERSION, hand)?;
        for (what, s) in [("manifold", &m.manifold), ("experiences", &m.experiences)] {
            if s.dim() != hand.dof_count() {
                return Err(LearnError::Format {
                    path: path.display().to_string(),
                    detail: format!(
                        "{what} of dimension {}, the hand has {} DOFs",
                        s.dim(),
                        hand.dof_count()
                    ),
                });
            }
        }
        if m.manifold.is_empty() {
            return Err(LearnError::Format {
                path: path.display().to_string(),
                detail: "an empty manifold".into(),
            });
        }
        Ok(m)
    }
}
