//! The linearised Coulomb friction cone (A §2.1).

use crate::WrenchError;
use serde::{Deserialize, Serialize};

/// Parameters of a wrench space: friction, cone linearisation and torque scale.
///
/// `Default` is the paper's setting except µ, whose default (0.5) is the CLI's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct QualityParams {
    /// Coulomb friction coefficient µ ≥ 0. µ = 0 is the frictionless case: every cone
    /// collapses to its normal.
    pub mu: f64,
    /// Number `l ≥ 3` of edges of the linearised friction cone (A: 8).
    pub edges: usize,
    /// Factor applied to the torque part of each wrench: `w = (f, s·(c − z) × f)`. Paper A uses
    /// none (1); Paper D §3.4 notes this weighting is arbitrary.
    pub torque_scale: f64,
}

impl Default for QualityParams {
    fn default() -> Self {
        Self {
            mu: 0.5,
            edges: 8,
            torque_scale: 1.0,
        }
    }
}

impl QualityParams {
    /// Parameters with the given µ and the defaults otherwise.
    pub fn with_mu(mu: f64) -> Self {
        Self {
            mu,
            ..Self::default()
        }
    }

    /// Wrenches each contact contributes: its `edges` cone edges, or its normal alone at µ = 0
    /// (where every edge is the normal).
    pub fn wrenches_per_contact(&self) -> usize {
        if self.mu == 0.0 { 1 } else { self.edges }
    }

    /// Checks every field, so later code can rely on them.
    pub fn validate(&self) -> Result<(), WrenchError> {
        if !self.mu.is_finite() || self.mu < 0.0 || self.mu > crate::MAX_MU {
            return Err(WrenchError::InvalidFriction { mu: self.mu });
        }
        if !(3..=crate::MAX_EDGES).contains(&self.edges) {
            return Err(WrenchError::TooFewEdges { edges: self.edges });
        }
        if !self.torque_scale.is_finite() || self.torque_scale <= 0.0 {
            return Err(WrenchError::InvalidTorqueScale {
                scale: self.torque_scale,
            });
        }
        Ok(())
    }
}

/// The `l` unit-circle directions `(cos φ_j, sin φ_j)`, `φ_j = 2πj/l`, of a linearised cone.
#[derive(Debug, Clone, PartialEq)]
pub struct FrictionCone {
    dirs: Vec<(f64, f64)>,
}

impl FrictionCone {
    /// The cone directions for `edges` edges.
    pub fn new(edges: usize) -> Result<Self, WrenchError> {
        if !(3..=crate::MAX_EDGES).contains(&edges) {
            return Err(WrenchError::TooFewEdges { edges });
        }
        let dirs = (0..edges)
            .map(|j| {
                let phi = std::f64::consts::TAU * j as f64 / edges as f64;
                (phi.cos(), phi.sin())
            })
            .collect();
        Ok(Self { dirs })
    }

    /// Number of edges.
    pub fn edges(&self) -> usize {
        self.dirs.len()
    }

    /// The `(cos φ_j, sin φ_j)` pairs.
    pub fn directions(&self) -> &[(f64, f64)] {
        &self.dirs
    }
}
