//! The learned reachability heuristic `R` (D §3.3) and its quality-aware variant `R*` (D §3.4).
//!
//! `R` is a regression forest from the contact code `C(F(Θ))` of a configuration's grasp
//! fingertips (D Eq. 1) to the configuration `Θ`, trained on the grasping manifold `M_M`
//! (D Eq. 7). `R*` takes `(r, C)` with `r` the distance from the object's centre of mass to the
//! contacts' centre, and is trained on executed experiences only.

use crate::forest::{Forest, ForestParams, Scratch};
use crate::{LearnError, Samples, persist};
use hand_kin::Hand;
use hand_kin::reach::code_of_pads;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Code length of three fingertips.
pub const CODE: usize = hand_kin::reach::K3;

/// File format tag of a saved heuristic.
pub const FORMAT: &str = "dexgrasp.heuristic";
/// Its version.
pub const VERSION: u32 = 1;

/// The contact code of the grasp fingertips of `hand` at `q` (pad positions and pad normals),
/// or an error when `q` is not a valid configuration.
pub fn code_of_config(hand: &Hand, q: &[f64]) -> Result<[f64; CODE], LearnError> {
    let mut ws = hand.workspace();
    hand.forward(q, &mut ws)?;
    Ok(code_of_pads(hand, &ws)?)
}

/// Which heuristic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Kind {
    /// `R`: code → configuration.
    Reach,
    /// `R*`: (r, code) → configuration, from executed grasps.
    Star,
}

/// A trained heuristic for one hand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Heuristic {
    kind: Kind,
    dofs: usize,
    forest: Forest,
}

fn check_hand(hand: &Hand, q: &Samples) -> Result<(), LearnError> {
    if hand.grasp().len() != 3 {
        return Err(LearnError::param(
            "grasp fingertips",
            hand.grasp().len(),
            "the learned heuristic encodes three-fingertip grasps",
        ));
    }
    if q.dim() != hand.dof_count() {
        return Err(LearnError::Dimension {
            what: "configurations (one value per hand DOF)",
            got: q.dim(),
            expected: hand.dof_count(),
        });
    }
    Ok(())
}

impl Heuristic {
    /// `R` trained on the manifold samples (D Eq. 7).
    pub fn train(
        hand: &Hand,
        manifold: &Samples,
        params: &ForestParams,
    ) -> Result<Self, LearnError> {
        check_hand(hand, manifold)?;
        if manifold.is_empty() {
            return Err(LearnError::Empty {
                what: "the grasping manifold",
            });
        }
        let codes: Result<Vec<[f64; CODE]>, LearnError> = manifold
            .as_slice()
            .par_chunks(manifold.dim())
            .map(|q| code_of_config(hand, q))
            .collect();
        let codes = Samples::new(CODE, codes?.concat())?;
        Ok(Heuristic {
            kind: Kind::Reach,
            dofs: hand.dof_count(),
            forest: Forest::fit(&codes, manifold, params)?,
        })
    }

    /// `R*` trained on executed grasps: their configurations and, per grasp, `r` (distance from
    /// the object's centre of mass to the contacts' centre, metres).
    pub fn train_star(
        hand: &Hand,
        configs: &Samples,
        r: &[f64],
        params: &ForestParams,
    ) -> Result<Self, LearnError> {
        check_hand(hand, configs)?;
        if configs.is_empty() {
            return Err(LearnError::Empty {
                what: "the executed experiences",
            });
        }
        if r.len() != configs.len() {
            return Err(LearnError::Dimension {
                what: "distances r (one per experience)",
                got: r.len(),
                expected: configs.len(),
            });
        }
        let mut inputs = Vec::with_capacity(configs.len() * (CODE + 1));
        for (q, &ri) in configs.rows().zip(r) {
            if !(ri.is_finite() && ri >= 0.0) {
                return Err(LearnError::param("r", ri, "finite and ≥ 0"));
            }
            inputs.push(ri);
            inputs.extend(code_of_config(hand, q)?);
        }
        let inputs = Samples::new(CODE + 1, inputs)?;
        Ok(Heuristic {
            kind: Kind::Star,
            dofs: hand.dof_count(),
            forest: Forest::fit(&inputs, configs, params)?,
        })
    }

    /// Which heuristic this is.
    pub fn kind(&self) -> Kind {
        self.kind
    }

    /// Hand DOFs it predicts.
    pub fn dofs(&self) -> usize {
        self.dofs
    }

    /// The forest.
    pub fn forest(&self) -> &Forest {
        &self.forest
    }

    /// Input length: 6 for `R`, 7 for `R*` (`r` first).
    pub fn input_len(&self) -> usize {
        self.forest.input_dim()
    }

    /// `Θ_γ = E[Θ | input]` into `config` and `ln R(γ) = ln p(Θ_γ | input)` (D Eq. 9–10).
    pub fn query_into(
        &self,
        input: &[f64],
        config: &mut [f64],
        scratch: &mut Scratch,
    ) -> Result<f64, LearnError> {
        self.forest.query_into(input, config, scratch)
    }

    /// Saves for `hand` (its name and fingerprint in the header).
    pub fn save(&self, path: &Path, hand: &Hand) -> Result<(), LearnError> {
        persist::save(path, FORMAT, VERSION, hand, self)
    }

    /// Loads a heuristic saved for `hand` (a file for another hand, another format or version,
    /// or a truncated one is a [`LearnError::Format`] naming the file).
    pub fn load(path: &Path, hand: &Hand) -> Result<Self, LearnError> {
        let h: Heuristic = persist::load(path, FORMAT, VERSION, hand)?;
        if h.dofs != hand.dof_count() {
            return Err(LearnError::Format {
                path: path.display().to_string(),
                detail: format!("{} DOFs, the hand has {}", h.dofs, hand.dof_count()),
            });
        }
        Ok(h)
    }
}
