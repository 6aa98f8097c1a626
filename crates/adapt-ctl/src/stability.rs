//! The grasp stability model Θ (E §4, after \[32\]): a Gaussian mixture over grasp states
//! `g = (K, L, S)` of stable grasps, the log-likelihood threshold chosen from its ROC curve,
//! the Mahalanobis decision between stiffness adaptation and finger gaiting, and the stiffness
//! regression `E[K | L, S]` by Gaussian mixture regression.
//!
//! States are standardised (each coordinate centred and scaled by its spread over the training
//! states) before the mixture sees them, so the reported log-likelihoods are those of the
//! standardised state; the threshold is chosen on the same scale.
//!
//! The adapt-or-gait decision (E §4: "if md is within two standard deviations, … force
//! adaptation") measures the Mahalanobis distance over the coordinates the stiffness
//! regression conditions on — L and the tangential forces ([`REGRESSION_INPUT`]) — using each
//! component's marginal there. The paper measures it over the whole state; with K in the
//! state, a grasp whose only fault is its stiffness is far from every component and would be
//! sent to gaiting instead of having its stiffness fixed. "Within two standard deviations" is
//! read in those d = 6 dimensions: the squared distance below the χ²_d quantile of
//! probability P(|z| ≤ 2) = 0.9545, the probability two standard deviations hold in one.

use crate::AdaptError;
use manifold_learn::gmm::gmr::Prediction;
use manifold_learn::gmm::select::SelectParams;
use manifold_learn::gmm::{EmParams, Gmr, select_bic};
use manifold_learn::{Gmm, Samples};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Dimension of a grasp state: K (3), L (3), S (6).
pub const STATE_DIM: usize = 12;
/// Coordinates of K in a state.
pub const K_RANGE: std::ops::Range<usize> = 0..3;
/// Coordinates of L.
pub const L_RANGE: std::ops::Range<usize> = 3..6;

/// The coordinates stiffness is regressed on: L and the tangential forces of S.
///
/// E §4 writes `E[K | L, S]`. Our simulated normal forces are the stiffness's own effect
/// (`f_n ≈ κ K δ`), so conditioning on them returns the current K whatever the load; the
/// regression conditions on L and the tangential forces — the load the fingertips carry — and
/// leaves the normal forces out. The mixture itself models all of `(K, L, S)`.
pub const REGRESSION_INPUT: [usize; 6] = [3, 4, 5, 7, 9, 11];

/// A grasp state `g = (K, L, S)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraspState {
    /// Stiffness K (the paper's units; see [`crate::impedance::ImpedanceParams::stiffness_unit`]).
    pub stiffness: [f64; 3],
    /// Rest lengths L, m.
    pub rest: [f64; 3],
    /// Tactile readings S: `(f_n, f_t)` per fingertip, N.
    pub tactile: [f64; 6],
}

impl GraspState {
    /// `(K, L, S)` as one vector.
    pub fn to_array(&self) -> [f64; STATE_DIM] {
        let mut x = [0.0; STATE_DIM];
        x[0..3].copy_from_slice(&self.stiffness);
        x[3..6].copy_from_slice(&self.rest);
        x[6..12].copy_from_slice(&self.tactile);
        x
    }
}

/// How Θ is fitted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StabilityParams {
    /// Most mixture components tried (BIC selection, D Alg. 6).
    pub max_components: usize,
    /// The false-positive rate the threshold is chosen at (E: 15 %).
    pub fpr: f64,
    /// Share of the stable states held out for the ROC curve.
    pub holdout: f64,
    /// "Within" = Mahalanobis distance within this many standard deviations (E: 2).
    pub sigmas: f64,
    /// Covariance floor added to every component (standardised units): the training states
    /// of a handful of grasps take a handful of rest lengths, and without a floor components
    /// collapse onto them and call a grasp that slid by a millimetre impossible.
    pub reg_covar: f64,
    /// Seed of the split and of EM.
    pub seed: u64,
}

impl Default for StabilityParams {
    fn default() -> Self {
        Self {
            max_components: 16,
            fpr: 0.15,
            holdout: 0.25,
            sigmas: 2.0,
            reg_covar: 0.02,
            seed: 0,
        }
    }
}

/// One point of a ROC curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RocPoint {
    /// Log-likelihood threshold.
    pub threshold: f64,
    /// Unstable states classified stable.
    pub fpr: f64,
    /// Held-out stable states classified stable.
    pub tpr: f64,
}

/// The Mahalanobis bound of "within `sigmas` standard deviations" for the distance
/// [`StabilityModel::assess`] measures, over the [`REGRESSION_INPUT`] marginal: the radius of
/// the ellipsoid that holds the share of a component's own states that `±sigmas` holds in one
/// dimension (`sigmas` = 2: 95.45 %, radius 3.58 in six dimensions). The chi-square has as
/// many degrees of freedom as the distance has dimensions (six, not the state's twelve:
/// with twelve the bound was 4.62 and held 99.5 % of a component's states, so "gait" almost
/// never came).
pub fn mahalanobis_bound(sigmas: f64) -> Result<f64, AdaptError> {
    crate::error::positive("sigmas", sigmas)?;
    let p = statrs::function::erf::erf(sigmas / std::f64::consts::SQRT_2);
    let chi = ChiSquared::new(REGRESSION_INPUT.len() as f64)
        .map_err(|e| AdaptError::Solver(e.to_string()))?;
    let r = chi.inverse_cdf(p).sqrt();
    // erf rounds to 1 from about 8.3σ: the radius would be infinite.
    if !(r.is_finite() && r > 0.0) {
        return Err(AdaptError::param(
            "sigmas",
            sigmas,
            "at most about 8 standard deviations (a finite bound)",
        ));
    }
    Ok(r)
}

/// The ROC curve of Θ's log-likelihood on held-out stable and all unstable states.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Roc {
    /// The curve, thresholds descending.
    pub points: Vec<RocPoint>,
    /// Area under it.
    pub auc: f64,
    /// The point chosen (the largest TPR at FPR ≤ the target).
    pub chosen: RocPoint,
    /// Held-out stable states.
    pub positives: usize,
    /// Unstable states.
    pub negatives: usize,
}

/// Θ's verdict on one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Assessment {
    /// `ln p(g | Θ)` of the standardised state.
    pub log_likelihood: f64,
    /// At or above the threshold.
    pub stable: bool,
    /// The component nearest in Mahalanobis distance over L and the tangential forces.
    pub nearest: usize,
    /// That distance.
    pub mahalanobis: f64,
    /// Within the configured number of standard deviations (adapt stiffness; else gait).
    pub within: bool,
}

#[derive(Serialize, Deserialize)]
struct RawModel {
    format: String,
    mean: Vec<f64>,
    scale: Vec<f64>,
    gmm: Gmm,
    threshold: f64,
    md_threshold: f64,
}

/// The trained stability model.
#[derive(Debug, Clone)]
pub struct StabilityModel {
    mean: [f64; STATE_DIM],
    scale: [f64; STATE_DIM],
    gmm: Gmm,
    gmr: Gmr,
    /// Per component: the mean and lower Cholesky factor (row-major) of its marginal over
    /// [`REGRESSION_INPUT`].
    marginals: Vec<([f64; 6], [f64; 36])>,
    threshold: f64,
    md_threshold: f64,
}

const FORMAT: &str = "dexgrasp-stability-1";

impl StabilityModel {
    /// Fits Θ on `stable` states (a share held out) and picks the threshold on the ROC curve
    /// of the held-out stable against the `unstable` states. Errors: too few states, non-finite
    /// values, parameters out of range.
    pub fn fit(
        stable: &[GraspState],
        unstable: &[GraspState],
        params: &StabilityParams,
    ) -> Result<(Self, Roc), AdaptError> {
        if !(params.fpr > 0.0 && params.fpr < 1.0) {
            return Err(AdaptError::param("fpr", params.fpr, "in (0, 1)"));
        }
        if !(params.holdout > 0.0 && params.holdout < 1.0) {
            return Err(AdaptError::param("holdout", params.holdout, "in (0, 1)"));
        }
        crate::error::positive("sigmas", params.sigmas)?;
        crate::error::positive("reg_covar", params.reg_covar)?;
        if params.max_components == 0 {
            return Err(AdaptError::param("max_components", 0, "at least 1"));
        }
        let all = stable.iter().chain(unstable);
        if let Some(bad) = all
            .clone()
            .find(|g| !g.to_array().iter().all(|x| x.is_finite()))
        {
            return Err(AdaptError::param(
                "states",
                format!("{bad:?}"),
                "must be finite",
            ));
        }
        let held = ((stable.len() as f64) * params.holdout).round() as usize;
        if stable.len() < 4 * STATE_DIM || held == 0 || unstable.is_empty() {
            return Err(AdaptError::param(
                "states",
                format!("{} stable, {} unstable", stable.len(), unstable.len()),
                "needs ≥ 48 stable and ≥ 1 unstable states",
            ));
        }
        let mut order: Vec<usize> = (0..stable.len()).collect();
        order.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(params.seed));
        let (test_idx, train_idx) = order.split_at(held);
        let train: Vec<[f64; STATE_DIM]> =
            train_idx.iter().map(|&i| stable[i].to_array()).collect();
        let mut mean = [0.0; STATE_DIM];
        let mut scale = [0.0; STATE_DIM];
        for j in 0..STATE_DIM {
            let m = train.iter().map(|x| x[j]).sum::<f64>() / train.len() as f64;
            let v = train.iter().map(|x| (x[j] - m).powi(2)).sum::<f64>() / train.len() as f64;
            mean[j] = m;
            scale[j] = v.sqrt().max(1e-6);
        }
        let z = |x: &[f64; STATE_DIM]| -> Vec<f64> {
            (0..STATE_DIM)
                .map(|j| (x[j] - mean[j]) / scale[j])
                .collect()
        };
        let rows: Vec<Vec<f64>> = train.iter().map(z).collect();
        let data = Samples::from_rows(STATE_DIM, &rows)?;
        let sel = select_bic(
            &data,
            &SelectParams {
                max_components: params.max_components,
                patience: Some(2),
            },
            &EmParams {
                seed: params.seed,
                reg_covar: params.reg_covar,
                ..Default::default()
            },
        )?;
        let gmm = sel.best.gmm;
        let score = |g: &GraspState| gmm.log_pdf(&z(&g.to_array()));
        let pos: Vec<f64> = test_idx
            .iter()
            .map(|&i| score(&stable[i]))
            .collect::<Result<_, _>>()?;
        let neg: Vec<f64> = unstable.iter().map(score).collect::<Result<_, _>>()?;
        let roc = roc_curve(&pos, &neg, params.fpr);
        let md_threshold = mahalanobis_bound(params.sigmas)?;
        let model = Self::assemble(mean, scale, gmm, roc.chosen.threshold, md_threshold)?;
        Ok((model, roc))
    }

    fn assemble(
        mean: [f64; STATE_DIM],
        scale: [f64; STATE_DIM],
        gmm: Gmm,
        threshold: f64,
        md_threshold: f64,
    ) -> Result<Self, AdaptError> {
        if gmm.dim() != STATE_DIM {
            return Err(AdaptError::Format(format!(
                "mixture of dimension {}, expected {STATE_DIM}",
                gmm.dim()
            )));
        }
        if !(threshold.is_finite() && md_threshold.is_finite() && md_threshold > 0.0) {
            return Err(AdaptError::Format("thresholds must be finite".into()));
        }
        if scale.iter().any(|s| !(s.is_finite() && *s > 0.0)) || mean.iter().any(|m| !m.is_finite())
        {
            return Err(AdaptError::Format(
                "standardisation must be finite, scales > 0".into(),
            ));
        }
        let gmr = Gmr::new(&gmm, &REGRESSION_INPUT)?;
        let mut marginals = Vec::with_capacity(gmm.components());
        for k in 0..gmm.components() {
            let mu = gmm.mean(k);
            let cov = gmm.covariance(k);
            let sub = nalgebra::Matrix6::from_fn(|i, j| {
                cov[REGRESSION_INPUT[i] * STATE_DIM + REGRESSION_INPUT[j]]
            });
            let l = sub
                .cholesky()
                .ok_or_else(|| {
                    AdaptError::Format(format!(
                        "component {k}: marginal covariance not positive definite"
                    ))
                })?
                .l();
            let mut lr = [0.0; 36];
            for i in 0..6 {
                for j in 0..6 {
                    lr[i * 6 + j] = l[(i, j)];
                }
            }
            marginals.push((REGRESSION_INPUT.map(|j| mu[j]), lr));
        }
        Ok(Self {
            mean,
            scale,
            gmm,
            gmr,
            marginals,
            threshold,
            md_threshold,
        })
    }

    fn standardise(&self, g: &GraspState) -> [f64; STATE_DIM] {
        let x = g.to_array();
        std::array::from_fn(|j| (x[j] - self.mean[j]) / self.scale[j])
    }

    /// The mixture (over standardised states).
    pub fn gmm(&self) -> &Gmm {
        &self.gmm
    }
    /// The log-likelihood threshold.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }
    /// The Mahalanobis bound of "within".
    pub fn mahalanobis_threshold(&self) -> f64 {
        self.md_threshold
    }

    /// Log-likelihood, stability, nearest component and the adapt-or-gait decision (E §4).
    pub fn assess(&self, g: &GraspState) -> Result<Assessment, AdaptError> {
        let x = self.standardise(g);
        if !x.iter().all(|v| v.is_finite()) {
            return Err(AdaptError::param(
                "state",
                format!("{g:?}"),
                "must be finite",
            ));
        }
        let ll = self.gmm.log_pdf(&x)?;
        let (mut nearest, mut best) = (0, f64::INFINITY);
        let a = REGRESSION_INPUT.map(|j| x[j]);
        let mut y = [0.0; 6];
        for (k, (mu, l)) in self.marginals.iter().enumerate() {
            // Forward substitution L y = a − µ.
            let mut s2 = 0.0;
            for i in 0..6 {
                let mut v = a[i] - mu[i];
                for j in 0..i {
                    v -= l[i * 6 + j] * y[j];
                }
                y[i] = v / l[i * 6 + i];
                s2 += y[i] * y[i];
            }
            if s2 < best {
                (nearest, best) = (k, s2);
            }
        }
        let md = best.sqrt();
        Ok(Assessment {
            log_likelihood: ll,
            stable: ll >= self.threshold,
            nearest,
            mahalanobis: md,
            within: md <= self.md_threshold,
        })
    }

    /// `E[K | L, S_t]` (Gaussian mixture regression on [`REGRESSION_INPUT`]), in the paper's
    /// stiffness units.
    pub fn adapt_stiffness(&self, g: &GraspState) -> Result<[f64; 3], AdaptError> {
        self.adapt_stiffness_into(g, &mut Prediction::default())
    }

    /// [`Self::adapt_stiffness`] reusing `scratch` (no allocation after the first call: the
    /// control loop's form).
    pub fn adapt_stiffness_into(
        &self,
        g: &GraspState,
        scratch: &mut Prediction,
    ) -> Result<[f64; 3], AdaptError> {
        let x = self.standardise(g);
        let a = REGRESSION_INPUT.map(|j| x[j]);
        self.gmr.predict_into(&a, scratch)?;
        Ok(std::array::from_fn(|j| {
            scratch.mean[j] * self.scale[j] + self.mean[j]
        }))
    }

    /// `L*` of component `k` (metres): the rest lengths gaiting aims for.
    pub fn target_rest(&self, k: usize) -> Option<[f64; 3]> {
        (k < self.gmm.components()).then(|| {
            let mu = self.gmm.mean(k);
            std::array::from_fn(|j| mu[3 + j] * self.scale[3 + j] + self.mean[3 + j])
        })
    }

    /// The model as JSON.
    pub fn to_json(&self) -> String {
        let raw = RawModel {
            format: FORMAT.into(),
            mean: self.mean.to_vec(),
            scale: self.scale.to_vec(),
            gmm: self.gmm.clone(),
            threshold: self.threshold,
            md_threshold: self.md_threshold,
        };
        serde_json::to_string_pretty(&raw).expect("a model serialises")
    }

    /// A model from [`Self::to_json`]'s output, validated.
    pub fn from_json(s: &str) -> Result<Self, AdaptError> {
        let raw: RawModel =
            serde_json::from_str(s).map_err(|e| AdaptError::Format(e.to_string()))?;
        if raw.format != FORMAT {
            return Err(AdaptError::Format(format!(
                "format {:?}, expected {FORMAT:?}",
                raw.format
            )));
        }
        let arr = |v: &[f64]| -> Result<[f64; STATE_DIM], AdaptError> {
            v.try_into().map_err(|_| {
                AdaptError::Format(format!("{} values, expected {STATE_DIM}", v.len()))
            })
        };
        Self::assemble(
            arr(&raw.mean)?,
            arr(&raw.scale)?,
            raw.gmm,
            raw.threshold,
            raw.md_threshold,
        )
    }
}

/// ROC of scores `pos` (should be high) against `neg`, and the point with the largest TPR at
/// FPR ≤ `fpr`.
pub fn roc_curve(pos: &[f64], neg: &[f64], fpr: f64) -> Roc {
    let mut all: Vec<f64> = pos.iter().chain(neg).copied().collect();
    all.sort_by(|a, b| b.total_cmp(a));
    all.dedup();
    let rate =
        |v: &[f64], t: f64| v.iter().filter(|&&s| s >= t).count() as f64 / v.len().max(1) as f64;
    let mut points = vec![RocPoint {
        threshold: f64::INFINITY,
        fpr: 0.0,
        tpr: 0.0,
    }];
    points.extend(all.iter().map(|&t| RocPoint {
        threshold: t,
        fpr: rate(neg, t),
        tpr: rate(pos, t),
    }));
    let auc = points
        .windows(2)
        .map(|w| (w[1].fpr - w[0].fpr) * 0.5 * (w[1].tpr + w[0].tpr))
        .sum::<f64>()
        + (1.0 - points.last().map_or(0.0, |p| p.fpr)) * points.last().map_or(0.0, |p| p.tpr);
    let chosen = points
        .iter()
        .filter(|p| p.fpr <= fpr && p.threshold.is_finite())
        .max_by(|a, b| {
            a.tpr
                .total_cmp(&b.tpr)
                .then(b.threshold.total_cmp(&a.threshold))
        })
        .copied()
        .unwrap_or(RocPoint {
            threshold: all.first().copied().unwrap_or(0.0),
            fpr: 0.0,
            tpr: 0.0,
        });
    Roc {
        points,
        auc,
        chosen,
        positives: pos.len(),
        negatives: neg.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roc_of_separated_scores() {
        let pos = [3.0, 4.0, 5.0];
        let neg = [0.0, 1.0, 2.0];
        let r = roc_curve(&pos, &neg, 0.15);
        assert!((r.auc - 1.0).abs() < 1e-12);
        assert_eq!(r.chosen.tpr, 1.0);
        assert_eq!(r.chosen.threshold, 3.0);
        let mixed = roc_curve(&[1.0, 3.0], &[2.0, 0.0], 0.5);
        assert!((mixed.auc - 0.75).abs() < 1e-12, "{}", mixed.auc);
    }

    /// "Within two standard deviations" holds the share ±2σ holds in one dimension
    /// (95.45 %) of states drawn from the model's own single component: the bound's
    /// chi-square has the distance's six degrees of freedom (with the state's twelve it held
    /// 99.5 % and gaiting never started).
    #[test]
    fn within_holds_the_stated_share_of_a_components_states() {
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut draw = |shift: f64| -> GraspState {
            let x: [f64; STATE_DIM] = std::array::from_fn(|j| {
                let z: f64 = StandardNormal.sample(&mut rng);
                // Metre- and newton-sized coordinates, as the loop sees them.
                let (m, s) = match j {
                    0..3 => (10.0, 2.0),
                    3..6 => (0.05, 0.004),
                    _ => (1.5, 0.3),
                };
                m + s * (z + shift)
            });
            GraspState {
                stiffness: [x[0], x[1], x[2]],
                rest: [x[3], x[4], x[5]],
                tactile: std::array::from_fn(|j| x[6 + j]),
            }
        };
        let stable: Vec<GraspState> = (0..4000).map(|_| draw(0.0)).collect();
        let unstable: Vec<GraspState> = (0..200).map(|_| draw(6.0)).collect();
        let params = StabilityParams {
            max_components: 1,
            reg_covar: 1e-6,
            ..Default::default()
        };
        let (model, _) = StabilityModel::fit(&stable, &unstable, &params).unwrap();
        assert!((model.mahalanobis_threshold() - 3.5845).abs() < 1e-3);
        for bad in [0.0, -1.0, f64::NAN, 40.0] {
            assert!(mahalanobis_bound(bad).is_err(), "{bad}");
        }
        let n = 20_000;
        let within = (0..n)
            .filter(|_| model.assess(&draw(0.0)).unwrap().within)
            .count() as f64
            / n as f64;
        assert!((within - 0.9545).abs() < 0.01, "within {within}");
    }
}
