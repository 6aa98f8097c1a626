//! D's Alg. 6: the mixture with the least BIC over component counts `1 … m̄`.

use super::{EmParams, Fit, Gmm};
use crate::{LearnError, Samples};
use serde::{Deserialize, Serialize};

/// The fits tried and the chosen one.
#[derive(Debug, Clone)]
pub struct Selection {
    /// The fit with the least BIC.
    pub best: Fit,
    /// `(components, BIC)` of every fit tried, in order.
    pub bics: Vec<(usize, f64)>,
}

/// How far Alg. 6 looks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SelectParams {
    /// `m̄`: the largest component count tried (capped at the number of samples).
    pub max_components: usize,
    /// Stop after this many consecutive counts whose BIC is no better than the best so far
    /// (`None`: try every count up to `m̄`, as Alg. 6 does).
    pub patience: Option<usize>,
}

/// Fits `1 … m̄` components (each from its own k-means++ start, seed `params.seed + m`) and
/// keeps the least BIC (D Alg. 6). `params.components` is ignored.
pub fn select_bic(
    data: &Samples,
    select: &SelectParams,
    params: &EmParams,
) -> Result<Selection, LearnError> {
    if select.max_components == 0 {
        return Err(LearnError::param("max_components", 0, "at least 1"));
    }
    if data.is_empty() {
        return Err(LearnError::Empty {
            what: "the sample set",
        });
    }
    let top = select.max_components.min(data.len());
    let mut best: Option<Fit> = None;
    let mut bics = Vec::new();
    let mut worse = 0;
    for m in 1..=top {
        let fit = Gmm::fit(
            data,
            &EmParams {
                components: m,
                seed: params.seed.wrapping_add(m as u64),
                ..params.clone()
            },
        )?;
        bics.push((m, fit.report.bic));
        if best.as_ref().is_none_or(|b| fit.report.bic < b.report.bic) {
            best = Some(fit);
            worse = 0;
        } else {
            worse += 1;
            if select.patience.is_some_and(|p| worse >= p) {
                break;
            }
        }
    }
    Ok(Selection {
        best: best.expect("at least one count is tried"),
        bics,
    })
}
