//! Multilevel contact optimisation (B §3–4): the objective θ (Eq. 1–2), hill climbing over the
//! Cartesian product of η-rings with memoisation (Alg. 3), extension by face matching, and the
//! multilevel paradigm (Alg. 2); initialisations and the two baselines of B §5.
//!
//! Files: parameters and θ here, `objective.rs` (the memoised, bounded objective), `climb.rs`
//! (Alg. 3), `multilevel.rs` (Alg. 2), `init.rs` (random and k-means initialisations),
//! `baseline.rs` (B §5.5–5.6's baselines and the ray caster).

mod baseline;
mod climb;
mod init;
mod multilevel;
mod objective;

pub use baseline::{best_of_random, fingertip_closing, ray_cast};
pub use climb::{MAX_NEIGHBOURHOOD, hill_climb};
pub use init::{HEURISTIC_PRODUCT_CAP, heuristic_inits, kmeans_faces, random_faces};
pub use multilevel::{PlanResult, multilevel};
pub use objective::{LevelObjective, Value};

use crate::{MeshError, Vector3};
use grasp_wrench::QualityParams;
use serde::{Deserialize, Serialize};

/// How large a neighbourhood hill climbing searches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Neighbourhood {
    /// The η-th order ring for every contact.
    Fixed(usize),
    /// η = 2 while the current grasp is not force-closed, else 1 (B §4.3, "adaptive").
    Adaptive,
}

/// Parameters of the objective and the search. `Default` is B §5's: m = 3, r = 0.5, α = 4,
/// µ = 1, η = 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlanParams {
    /// Number of contacts m ≥ 2.
    pub contacts: usize,
    /// Reachability bound r (normalised units: the farthest vertex is at distance 1).
    pub reach: f64,
    /// Penalty factor α.
    pub alpha: f64,
    /// Friction coefficient µ.
    pub mu: f64,
    /// Friction-cone edges.
    pub edges: usize,
    /// Neighbourhood rule.
    pub neighbourhood: Neighbourhood,
    /// Safety cap on hill-climbing steps per level.
    pub max_steps: usize,
}

impl Default for PlanParams {
    fn default() -> Self {
        Self {
            contacts: 3,
            reach: 0.5,
            alpha: 4.0,
            mu: 1.0,
            edges: 8,
            neighbourhood: Neighbourhood::Fixed(1),
            max_steps: 500,
        }
    }
}

impl PlanParams {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), MeshError> {
        let bad = |name, value: String, reason| {
            Err(MeshError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        if self.contacts < 2 || self.contacts > MAX_CONTACTS {
            return bad("contacts", self.contacts.to_string(), "must be 2 … 8");
        }
        if !(self.reach.is_finite() && self.reach > 0.0) {
            return bad("reach", self.reach.to_string(), "must be finite and > 0");
        }
        if !(self.alpha.is_finite() && self.alpha >= 0.0) {
            return bad("alpha", self.alpha.to_string(), "must be finite and ≥ 0");
        }
        if let Neighbourhood::Fixed(0) = self.neighbourhood {
            return bad("eta", "0".into(), "must be ≥ 1");
        }
        self.quality().validate()?;
        Ok(())
    }

    fn quality(&self) -> QualityParams {
        QualityParams {
            mu: self.mu,
            edges: self.edges,
            torque_scale: 1.0,
        }
    }
}

/// B Eq. 1: `R(g) = 1/m Σ ‖p_i − ψ‖`, ψ the centroid of the contacts.
pub fn reachability(points: &[Vector3]) -> f64 {
    let c: Vector3 = points.iter().sum::<Vector3>() / points.len() as f64;
    points.iter().map(|p| (p - c).norm()).sum::<f64>() / points.len() as f64
}

/// B Eq. 2: `θ = Q − (e^{α(R − r)} − 1)` if `R > r`, else `Q`.
pub fn theta(q: f64, reach: f64, r: f64, alpha: f64) -> f64 {
    if reach > r {
        q - ((alpha * (reach - r)).exp() - 1.0)
    } else {
        q
    }
}

/// Most contacts a grasp may have ([`PlanParams::validate`]).
pub const MAX_CONTACTS: usize = 8;
