//! Gaussian mixture models with full covariances (D §3.2, Alg. 5–6; E §5 reuses the regression).
//!
//! * [`Gmm`] — a validated mixture: densities, batched log-likelihoods, sampling, BIC, and the
//!   closed form of `∫ N(Θ | Θ_E, σI) p(Θ | Ω) dΘ = Σ_k π_k N(Θ_E; µ_k, Σ_k + σI)` (D Eq. 6).
//! * [`em`] — expectation maximisation from a k-means++ start (or a given mixture), with a
//!   covariance floor; its batched algebra goes through faer.
//! * [`select`] — D's Alg. 6: the component count with the least BIC.
//! * [`gmr`] — Gaussian mixture regression: the mixture of some coordinates given the others.
//! * [`baseline`] — the same EM step as a per-sample nalgebra loop, the benchmark's reference.

pub mod baseline;
pub mod em;
pub mod gmr;
pub mod select;

pub use em::{EmParams, Fit, FitReport};
pub use gmr::Gmr;
pub use select::{Selection, select_bic};

use crate::{LearnError, Samples};
use nalgebra::DMatrix;
use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// `ln(2π)`.
pub(crate) const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// A Gaussian mixture `p(x) = Σ_k π_k N(x; µ_k, Σ_k)` in ℝᵈ with full covariances, validated on
/// construction (weights positive and summing to 1, covariances symmetric positive definite) and
/// carrying each covariance's Cholesky factor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawGmm", into = "RawGmm")]
pub struct Gmm {
    dim: usize,
    weights: Vec<f64>,
    /// k × d, row-major.
    means: Vec<f64>,
    /// k × d × d, row-major per component.
    covariances: Vec<f64>,
    /// Lower Cholesky factors of the covariances, same layout.
    chol: Vec<f64>,
    /// `ln π_k − d/2 ln 2π − ½ ln det Σ_k`.
    log_norm: Vec<f64>,
}

#[derive(Serialize, Deserialize)]
struct RawGmm {
    dim: usize,
    weights: Vec<f64>,
    means: Vec<f64>,
    covariances: Vec<f64>,
}

impl TryFrom<RawGmm> for Gmm {
    type Error = LearnError;
    fn try_from(r: RawGmm) -> Result<Self, LearnError> {
        Gmm::new(r.dim, r.weights, r.means, r.covariances)
    }
}

impl From<Gmm> for RawGmm {
    fn from(g: Gmm) -> Self {
        RawGmm {
            dim: g.dim,
            weights: g.weights,
            means: g.means,
            covariances: g.covariances,
        }
    }
}

/// Lower Cholesky factor (row-major) of the row-major `d × d` matrix `a`, or `None` when `a` is
/// not positive definite (or not finite).
pub(crate) fn cholesky(a: &[f64], d: usize) -> Option<Vec<f64>> {
    if a.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let m = DMatrix::from_row_slice(d, d, a);
    let c = m.cholesky()?;
    let l = c.l();
    let mut out = vec![0.0; d * d];
    for i in 0..d {
        for j in 0..=i {
            out[i * d + j] = l[(i, j)];
        }
    }
    if (0..d).all(|i| out[i * d + i] > 0.0 && out[i * d + i].is_finite()) {
        Some(out)
    } else {
        None
    }
}

/// `Σ ln L_ii` = ½ ln det of the factored matrix.
pub(crate) fn half_log_det(l: &[f64], d: usize) -> f64 {
    (0..d).map(|i| l[i * d + i].ln()).sum()
}

/// Solves `L z = v` in place (forward substitution; `L` lower, row-major) and returns `‖z‖²`.
pub(crate) fn whiten_in_place(l: &[f64], d: usize, v: &mut [f64]) -> f64 {
    let mut s = 0.0;
    for i in 0..d {
        let row = &l[i * d..i * d + i];
        let mut x = v[i];
        for (a, b) in row.iter().zip(&v[..i]) {
            x -= a * b;
        }
        x /= l[i * d + i];
        v[i] = x;
        s += x * x;
    }
    s
}

/// `ln Σ exp(v_i)`, stable; `−∞` for an empty or all-`−∞` slice.
pub(crate) fn log_sum_exp(v: &[f64]) -> f64 {
    let m = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + v.iter().map(|x| (x - m).exp()).sum::<f64>().ln()
}

impl Gmm {
    /// A mixture from weights (k), means (k × d row-major) and covariances (k × d × d). Weights
    /// must be positive and sum to 1 within 1e-9 (they are then renormalised exactly);
    /// covariances must be symmetric (within 1e-9 relative) and positive definite.
    pub fn new(
        dim: usize,
        weights: Vec<f64>,
        means: Vec<f64>,
        covariances: Vec<f64>,
    ) -> Result<Self, LearnError> {
        if dim == 0 {
            return Err(LearnError::param("dimension", 0, "at least 1"));
        }
        let k = weights.len();
        if k == 0 {
            return Err(LearnError::Empty {
                what: "the mixture's component list",
            });
        }
        if means.len() != k * dim {
            return Err(LearnError::Dimension {
                what: "means (components × dimension)",
                got: means.len(),
                expected: k * dim,
            });
        }
        if covariances.len() != k * dim * dim {
            return Err(LearnError::Dimension {
                what: "covariances (components × dimension²)",
                got: covariances.len(),
                expected: k * dim * dim,
            });
        }
        if let Some(w) = weights.iter().find(|w| !(w.is_finite() && **w > 0.0)) {
            return Err(LearnError::param(
                "mixture weight",
                w,
                "positive and finite",
            ));
        }
        let total: f64 = weights.iter().sum();
        if (total - 1.0).abs() > 1e-9 {
            return Err(LearnError::param(
                "sum of weights",
                total,
                "1 (within 1e-9)",
            ));
        }
        crate::samples::check_finite("means", dim, &means)?;
        let weights: Vec<f64> = weights.iter().map(|w| w / total).collect();
        let mut chol = Vec::with_capacity(covariances.len());
        for c in 0..k {
            let s = &covariances[c * dim * dim..(c + 1) * dim * dim];
            for i in 0..dim {
                for j in 0..i {
                    let (a, b) = (s[i * dim + j], s[j * dim + i]);
                    if (a - b).abs() > 1e-9 * (a.abs() + b.abs()).max(1e-300) && (a - b).abs() > 0.0
                    {
                        return Err(LearnError::NotPositiveDefinite {
                            component: c,
                            detail: format!("not symmetric: Σ[{i},{j}] = {a}, Σ[{j},{i}] = {b}"),
                        });
                    }
                }
            }
            let l = cholesky(s, dim).ok_or_else(|| LearnError::NotPositiveDefinite {
                component: c,
                detail: "the Cholesky factorisation failed".into(),
            })?;
            chol.extend_from_slice(&l);
        }
        let mut g = Gmm {
            dim,
            weights,
            means,
            covariances,
            chol,
            log_norm: Vec::new(),
        };
        g.refresh_norms();
        Ok(g)
    }

    /// Builds from parts already factored (the EM's M-step), without re-validation.
    pub(crate) fn from_factored(
        dim: usize,
        weights: Vec<f64>,
        means: Vec<f64>,
        covariances: Vec<f64>,
        chol: Vec<f64>,
    ) -> Self {
        let mut g = Gmm {
            dim,
            weights,
            means,
            covariances,
            chol,
            log_norm: Vec::new(),
        };
        g.refresh_norms();
        g
    }

    fn refresh_norms(&mut self) {
        let d = self.dim;
        self.log_norm = (0..self.components())
            .map(|k| {
                self.weights[k].ln()
                    - 0.5 * d as f64 * LN_2PI
                    - half_log_det(&self.chol[k * d * d..(k + 1) * d * d], d)
            })
            .collect();
    }

    /// Dimension d.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of components k.
    pub fn components(&self) -> usize {
        self.weights.len()
    }

    /// Weights π_k.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Mean of component `k` (panics if `k ≥ components()`, like slice indexing).
    pub fn mean(&self, k: usize) -> &[f64] {
        &self.means[k * self.dim..(k + 1) * self.dim]
    }

    /// Covariance of component `k` (row-major d × d; panics if `k ≥ components()`).
    pub fn covariance(&self, k: usize) -> &[f64] {
        let dd = self.dim * self.dim;
        &self.covariances[k * dd..(k + 1) * dd]
    }

    /// Lower Cholesky factor of component `k`'s covariance (row-major; panics if
    /// `k ≥ components()`).
    pub fn cholesky_factor(&self, k: usize) -> &[f64] {
        let dd = self.dim * self.dim;
        &self.chol[k * dd..(k + 1) * dd]
    }

    /// `ln π_k + ln N(x; µ_k, Σ_k)` for every component, into `out` (k values); `scratch` holds
    /// d values. No allocation.
    pub(crate) fn component_log_probs(&self, x: &[f64], scratch: &mut [f64], out: &mut [f64]) {
        let d = self.dim;
        for (k, o) in out.iter_mut().enumerate() {
            for ((s, a), m) in scratch.iter_mut().zip(x).zip(self.mean(k)) {
                *s = a - m;
            }
            let maha = whiten_in_place(self.cholesky_factor(k), d, scratch);
            *o = self.log_norm[k] - 0.5 * maha;
        }
    }

    fn check_point(&self, x: &[f64]) -> Result<(), LearnError> {
        if x.len() != self.dim {
            return Err(LearnError::Dimension {
                what: "point",
                got: x.len(),
                expected: self.dim,
            });
        }
        crate::samples::check_finite("point", self.dim, x)
    }

    /// `ln p(x)`.
    pub fn log_pdf(&self, x: &[f64]) -> Result<f64, LearnError> {
        self.check_point(x)?;
        let mut scratch = vec![0.0; self.dim];
        let mut lp = vec![0.0; self.components()];
        self.component_log_probs(x, &mut scratch, &mut lp);
        Ok(log_sum_exp(&lp))
    }

    /// `ln p(x_i)` of every sample (batched through faer, parallel, deterministic).
    pub fn score_samples(&self, data: &Samples) -> Result<Vec<f64>, LearnError> {
        self.check_data(data)?;
        Ok(em::log_likelihoods(self, data))
    }

    /// Mean log-likelihood per sample (scikit-learn's `score`). Errors on an empty set.
    pub fn mean_log_likelihood(&self, data: &Samples) -> Result<f64, LearnError> {
        if data.is_empty() {
            return Err(LearnError::Empty {
                what: "the sample set",
            });
        }
        let l = self.score_samples(data)?;
        Ok(l.iter().sum::<f64>() / l.len() as f64)
    }

    /// Free parameters: `k − 1` weights, `k·d` means, `k·d(d+1)/2` covariance entries.
    pub fn parameters(&self) -> usize {
        let (k, d) = (self.components(), self.dim);
        k - 1 + k * d + k * d * (d + 1) / 2
    }

    /// Bayesian information criterion on `data`: `−2 Σ ln p(x_i) + parameters · ln n`.
    pub fn bic(&self, data: &Samples) -> Result<f64, LearnError> {
        let ll = self.mean_log_likelihood(data)?;
        let n = data.len() as f64;
        Ok(-2.0 * ll * n + self.parameters() as f64 * n.ln())
    }

    pub(crate) fn check_data(&self, data: &Samples) -> Result<(), LearnError> {
        if data.dim() != self.dim {
            return Err(LearnError::Dimension {
                what: "samples",
                got: data.dim(),
                expected: self.dim,
            });
        }
        Ok(())
    }

    /// `n` samples drawn from the mixture.
    pub fn sample<R: Rng + ?Sized>(&self, n: usize, rng: &mut R) -> Samples {
        let d = self.dim;
        let mut data = Vec::with_capacity(n * d);
        let mut z = vec![0.0; d];
        for _ in 0..n {
            let u: f64 = rng.random();
            let mut acc = 0.0;
            let mut k = self.components() - 1;
            for (i, w) in self.weights.iter().enumerate() {
                acc += w;
                if u < acc {
                    k = i;
                    break;
                }
            }
            z.iter_mut().for_each(|v| *v = rng.sample(StandardNormal));
            let l = self.cholesky_factor(k);
            let m = self.mean(k);
            for i in 0..d {
                let mut v = m[i];
                for j in 0..=i {
                    v += l[i * d + j] * z[j];
                }
                data.push(v);
            }
        }
        Samples::new(d, data).expect("finite parameters give finite samples")
    }

    /// `∫ N(Θ | c, vI) p(Θ | Ω) dΘ = Σ_k π_k N(c; µ_k, Σ_k + vI)` — how much of the mixture lies
    /// in the isotropic Gaussian neighbourhood of `c` with variance `v` per coordinate (D Eq. 6).
    pub fn overlap_isotropic(&self, c: &[f64], variance: f64) -> Result<f64, LearnError> {
        self.check_point(c)?;
        if !(variance.is_finite() && variance >= 0.0) {
            return Err(LearnError::param(
                "neighbourhood variance",
                variance,
                "finite and non-negative",
            ));
        }
        let d = self.dim;
        let mut sum = 0.0;
        let mut v = vec![0.0; d];
        for k in 0..self.components() {
            let mut s = self.covariance(k).to_vec();
            for i in 0..d {
                s[i * d + i] += variance;
            }
            let l = cholesky(&s, d).ok_or_else(|| LearnError::NotPositiveDefinite {
                component: k,
                detail: "Σ + vI".into(),
            })?;
            for ((a, b), m) in v.iter_mut().zip(c).zip(self.mean(k)) {
                *a = b - m;
            }
            let maha = whiten_in_place(&l, d, &mut v);
            sum +=
                self.weights[k] * (-0.5 * (d as f64 * LN_2PI + maha) - half_log_det(&l, d)).exp();
        }
        Ok(sum)
    }

    /// The mixture's overall mean `Σ π_k µ_k`.
    pub fn overall_mean(&self) -> Vec<f64> {
        let d = self.dim;
        let mut m = vec![0.0; d];
        for k in 0..self.components() {
            for (a, b) in m.iter_mut().zip(self.mean(k)) {
                *a += self.weights[k] * b;
            }
        }
        m
    }
}
