//! A leaf's model: Bayesian linear regression with a Gaussian output (Bishop §3.3, the
//! matrix-normal form for several outputs).
//!
//! With features `φ(x) = [1, x − x̄]` of the leaf's `n` samples (rows of `Φ`) and outputs `Y`, the
//! prior `W ~ MN(0, λ⁻¹ I, Σ)` (prior precision proportional to the noise precision, the
//! conjugate choice) gives the posterior mean `W = A⁻¹ Φᵀ Y` with `A = λI + ΦᵀΦ` and the
//! predictive `y | x ~ N(Wᵀ φ(x), (1 + φᵀ A⁻¹ φ) Σ)`: the output covariance `Σ` is estimated from
//! the residuals (unbiased, `n − dim φ` degrees of freedom, plus a floor), and the factor grows
//! away from the leaf's data. A leaf with fewer than `2 · dim φ` samples fits the intercept only
//! (`φ = [1]`), so no leaf is fitted with fewer samples than parameters.

use super::{cholesky, half_log_det, whiten_in_place};
use serde::{Deserialize, Serialize};

/// A fitted leaf (standardised units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Leaf {
    /// Whether the inputs enter (else the intercept only).
    pub linear: bool,
    /// Mean of the leaf's inputs (its features are centred on it).
    pub centre: Vec<f64>,
    /// Posterior mean of the weights, row-major `dim φ × q`.
    pub weights: Vec<f64>,
    /// Cholesky factor of `A`, row-major `dim φ × dim φ`.
    pub chol_a: Vec<f64>,
    /// Output covariance Σ, row-major `q × q`.
    pub covariance: Vec<f64>,
    /// Its Cholesky factor.
    pub chol_cov: Vec<f64>,
    /// Samples the leaf was fitted on.
    pub samples: usize,
}

impl Leaf {
    /// Feature dimension.
    pub fn features(&self) -> usize {
        if self.linear {
            self.centre.len() + 1
        } else {
            1
        }
    }

    /// Fits the leaf to samples `idx` of row-major inputs `x` (dimension `p`) and outputs `y`
    /// (dimension `q`); `ridge` is λ, `floor` is added to Σ's diagonal.
    pub(crate) fn fit(
        x: &[f64],
        p: usize,
        y: &[f64],
        q: usize,
        idx: &[u32],
        ridge: f64,
        floor: f64,
    ) -> Leaf {
        let n = idx.len();
        let mut centre = vec![0.0; p];
        for &i in idx {
            let xi = &x[i as usize * p..(i as usize + 1) * p];
            centre.iter_mut().zip(xi).for_each(|(c, v)| *c += v);
        }
        centre.iter_mut().for_each(|c| *c /= n.max(1) as f64);
        let linear = n >= 2 * (p + 1);
        let f = if linear { p + 1 } else { 1 };
        let mut phi = vec![0.0; f];
        let feat = |i: usize, phi: &mut [f64]| {
            phi[0] = 1.0;
            if linear {
                let xi = &x[i * p..(i + 1) * p];
                for j in 0..p {
                    phi[j + 1] = xi[j] - centre[j];
                }
            }
        };
        // A = λI + ΦᵀΦ, B = ΦᵀY.
        let mut a = vec![0.0; f * f];
        let mut b = vec![0.0; f * q];
        for &i in idx {
            let i = i as usize;
            feat(i, &mut phi);
            let yi = &y[i * q..(i + 1) * q];
            for r in 0..f {
                for c in 0..f {
                    a[r * f + c] += phi[r] * phi[c];
                }
                for c in 0..q {
                    b[r * q + c] += phi[r] * yi[c];
                }
            }
        }
        for r in 0..f {
            a[r * f + r] += ridge;
        }
        let chol_a = cholesky(&a, f).expect("λI + ΦᵀΦ is positive definite for λ > 0");
        // W = A⁻¹ B, column by column (two triangular solves).
        let mut weights = vec![0.0; f * q];
        let mut col = vec![0.0; f];
        for c in 0..q {
            for r in 0..f {
                col[r] = b[r * q + c];
            }
            solve_spd(&chol_a, f, &mut col);
            for r in 0..f {
                weights[r * q + c] = col[r];
            }
        }
        // Σ from the residuals.
        let mut cov = vec![0.0; q * q];
        let mut res = vec![0.0; q];
        for &i in idx {
            let i = i as usize;
            feat(i, &mut phi);
            let yi = &y[i * q..(i + 1) * q];
            for c in 0..q {
                res[c] = yi[c] - (0..f).map(|r| phi[r] * weights[r * q + c]).sum::<f64>();
            }
            for r in 0..q {
                for c in 0..q {
                    cov[r * q + c] += res[r] * res[c];
                }
            }
        }
        let dof = n.saturating_sub(f).max(1) as f64;
        for r in 0..q {
            for c in 0..q {
                cov[r * q + c] /= dof;
            }
            cov[r * q + r] += floor;
        }
        let mut chol_cov = cholesky(&cov, q);
        let mut extra = floor.max(1e-12);
        // Standardised, finite outputs: a few steps suffice; the cap only bounds the loop.
        for _ in 0..40 {
            if chol_cov.is_some() {
                break;
            }
            for r in 0..q {
                cov[r * q + r] += extra;
            }
            extra *= 10.0;
            chol_cov = cholesky(&cov, q);
        }
        Leaf {
            linear,
            centre,
            weights,
            chol_a,
            covariance: cov,
            chol_cov: chol_cov.unwrap_or_else(|| {
                // Unreachable for finite data; keep the leaf usable rather than panic.
                let mut id = vec![0.0; q * q];
                (0..q).for_each(|r| id[r * q + r] = 1.0);
                id
            }),
            samples: n,
        }
    }

    /// Predictive mean into `mean` (q) and the covariance scale `1 + φᵀ A⁻¹ φ`; `phi` holds
    /// `features()` values of scratch.
    pub(crate) fn predict(&self, x: &[f64], phi: &mut [f64], mean: &mut [f64]) -> f64 {
        let f = self.features();
        let q = mean.len();
        phi[0] = 1.0;
        if self.linear {
            for j in 0..self.centre.len() {
                phi[j + 1] = x[j] - self.centre[j];
            }
        }
        for (c, m) in mean.iter_mut().enumerate() {
            *m = (0..f).map(|r| phi[r] * self.weights[r * q + c]).sum();
        }
        1.0 + whiten_in_place(&self.chol_a, f, &mut phi[..f])
    }

    /// `½ ln det Σ`.
    pub fn half_log_det(&self) -> f64 {
        half_log_det(&self.chol_cov, self.covariance.len().isqrt())
    }
}

/// Solves `L Lᵀ z = v` in place.
fn solve_spd(l: &[f64], d: usize, v: &mut [f64]) {
    whiten_in_place(l, d, v);
    for i in (0..d).rev() {
        let mut s = v[i];
        for j in i + 1..d {
            s -= l[j * d + i] * v[j];
        }
        v[i] = s / l[i * d + i];
    }
}
