//! The parametric density estimate of A §4.2: the smallest enclosing triangle with apex at the
//! origin, its affine map onto the 2-simplex, a maximum-likelihood Dirichlet fit (Minka's
//! fixed-point iteration), and a Pearson χ² goodness-of-fit test.

use crate::WrenchError;
use rand::Rng;
use rand_distr::{Distribution, Gamma};
use serde::{Deserialize, Serialize};

/// The smallest triangle with apex at the origin and two equal edges `e1`, `e2` symmetric
/// about the bisector of the cone that holds all samples (A §4.2). `e1` is the edge of the
/// smaller polar angle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EnclosingTriangle {
    /// The edge at the smaller polar angle.
    pub e1: [f64; 2],
    /// The edge at the larger polar angle.
    pub e2: [f64; 2],
}

impl EnclosingTriangle {
    /// Fits the triangle to samples lying in an open half-plane cone at the origin (here:
    /// `(Q, S)` pairs with `Q > 0`). The cone is widened by 10⁻⁹ rad and the edges lengthened
    /// by a factor 1 + 10⁻⁹ so that the extreme samples map strictly inside the simplex (the
    /// Dirichlet log-likelihood is −∞ on its boundary).
    pub fn fit(samples: &[[f64; 2]]) -> Result<Self, WrenchError> {
        if samples.len() < 3 {
            return Err(WrenchError::Fit {
                reason: format!("{} samples; need at least 3", samples.len()),
            });
        }
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for p in samples {
            if !(p[0].is_finite() && p[1].is_finite()) || (p[0] == 0.0 && p[1] == 0.0) {
                return Err(WrenchError::Fit {
                    reason: "a sample is not finite or sits at the apex".into(),
                });
            }
            let a = p[1].atan2(p[0]);
            lo = lo.min(a);
            hi = hi.max(a);
        }
        if hi - lo >= std::f64::consts::PI - 1e-6 {
            return Err(WrenchError::Fit {
                reason: "the samples do not lie in a cone narrower than a half-plane".into(),
            });
        }
        lo -= 1e-9;
        hi += 1e-9;
        let half = 0.5 * (hi - lo);
        let mid = lo + half;
        let d = [mid.cos(), mid.sin()];
        let reach = samples
            .iter()
            .map(|p| p[0] * d[0] + p[1] * d[1])
            .fold(0.0f64, f64::max);
        let len = reach / half.cos() * (1.0 + 1e-9);
        Ok(Self {
            e1: [len * lo.cos(), len * lo.sin()],
            e2: [len * hi.cos(), len * hi.sin()],
        })
    }

    /// Barycentric coordinates `(x1, x2, x3)`: `p = x1 e1 + x2 e2 + x3·0`, so the origin maps to
    /// `(0, 0, 1)`.
    pub fn to_simplex(&self, p: [f64; 2]) -> [f64; 3] {
        let det = self.e1[0] * self.e2[1] - self.e2[0] * self.e1[1];
        let x1 = (p[0] * self.e2[1] - self.e2[0] * p[1]) / det;
        let x2 = (self.e1[0] * p[1] - p[0] * self.e1[1]) / det;
        [x1, x2, 1.0 - x1 - x2]
    }

    /// The inverse map.
    pub fn from_simplex(&self, x: [f64; 3]) -> [f64; 2] {
        [
            x[0] * self.e1[0] + x[1] * self.e2[0],
            x[0] * self.e1[1] + x[1] * self.e2[1],
        ]
    }
}

/// A Dirichlet distribution `Dir(α1, α2, α3)` on the 2-simplex.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Dirichlet {
    /// Concentration parameters, all > 0.
    pub alpha: [f64; 3],
}

/// The digamma function ψ.
pub fn digamma(mut x: f64) -> f64 {
    let mut r = 0.0;
    while x < 10.0 {
        r -= 1.0 / x;
        x += 1.0;
    }
    let f = 1.0 / (x * x);
    r + x.ln()
        - 0.5 / x
        - f * (1.0 / 12.0 - f * (1.0 / 120.0 - f * (1.0 / 252.0 - f * (1.0 / 240.0 - f / 132.0))))
}

/// The trigamma function ψ'.
pub fn trigamma(mut x: f64) -> f64 {
    let mut r = 0.0;
    while x < 10.0 {
        r += 1.0 / (x * x);
        x += 1.0;
    }
    let f = 1.0 / (x * x);
    r + 1.0 / x + f / 2.0 + f / x * (1.0 / 6.0 - f * (1.0 / 30.0 - f * (1.0 / 42.0 - f / 30.0)))
}

/// ψ⁻¹ by Newton's method (Minka 2000, appendix C).
pub fn inverse_digamma(y: f64) -> f64 {
    let mut x = if y >= -2.22 {
        y.exp() + 0.5
    } else {
        -1.0 / (y - digamma(1.0))
    };
    for _ in 0..8 {
        x -= (digamma(x) - y) / trigamma(x);
    }
    x
}

fn ln_gamma(x: f64) -> f64 {
    statrs::function::gamma::ln_gamma(x)
}

impl Dirichlet {
    /// Maximum-likelihood fit by Minka's fixed point `α_k ← ψ⁻¹(ψ(Σα) + mean log x_k)`
    /// (T. Minka, "Estimating a Dirichlet distribution", 2000 — the method of the fastfit
    /// toolbox the paper used), started from moment matching.
    pub fn fit(points: &[[f64; 3]]) -> Result<Self, WrenchError> {
        if points.len() < 2 {
            return Err(WrenchError::Fit {
                reason: format!("{} points; need at least 2", points.len()),
            });
        }
        let mut mean_log = [0.0; 3];
        let mut mean = [0.0; 3];
        let mut mean_sq0 = 0.0;
        for p in points {
            for k in 0..3 {
                if !(p[k] > 0.0 && p[k] < 1.0) {
                    return Err(WrenchError::Fit {
                        reason: "a point is not strictly inside the simplex".into(),
                    });
                }
                mean_log[k] += p[k].ln();
                mean[k] += p[k];
            }
            mean_sq0 += p[0] * p[0];
        }
        let n = points.len() as f64;
        for k in 0..3 {
            mean_log[k] /= n;
            mean[k] /= n;
        }
        mean_sq0 /= n;
        // Moment start: α0 = (E[x1] − E[x1²]) / (E[x1²] − E[x1]²).
        let var0 = (mean_sq0 - mean[0] * mean[0]).max(1e-12);
        let a0 = ((mean[0] - mean_sq0) / var0).max(0.1);
        let mut alpha = [mean[0] * a0, mean[1] * a0, mean[2] * a0];
        for _ in 0..10_000 {
            let s = digamma(alpha.iter().sum());
            let mut change = 0.0f64;
            for k in 0..3 {
                let a = inverse_digamma(s + mean_log[k]);
                change = change.max((a - alpha[k]).abs() / alpha[k]);
                alpha[k] = a;
            }
            if change < 1e-12 {
                break;
            }
        }
        Ok(Self { alpha })
    }

    /// The density on the simplex, as a function of `(x1, x2)` (the projection used in A-fig4).
    pub fn density(&self, x: [f64; 3]) -> f64 {
        if x.iter().any(|&v| !(v > 0.0)) {
            return 0.0;
        }
        let a0: f64 = self.alpha.iter().sum();
        let ln_b: f64 = self.alpha.iter().map(|&a| ln_gamma(a)).sum::<f64>() - ln_gamma(a0);
        let l: f64 = (0..3).map(|k| (self.alpha[k] - 1.0) * x[k].ln()).sum();
        (l - ln_b).exp()
    }

    /// Log-likelihood of points.
    pub fn log_likelihood(&self, points: &[[f64; 3]]) -> f64 {
        points.iter().map(|p| self.density(*p).ln()).sum()
    }

    /// A draw (normalised Gamma variates).
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> [f64; 3] {
        loop {
            let mut g = [0.0; 3];
            for k in 0..3 {
                // Gamma::new only fails for non-positive parameters, which `fit` never returns.
                g[k] = Gamma::new(self.alpha[k], 1.0)
                    .map(|d| d.sample(rng))
                    .unwrap_or(f64::NAN);
            }
            let s: f64 = g.iter().sum();
            if s > 0.0 && s.is_finite() {
                return [g[0] / s, g[1] / s, g[2] / s];
            }
        }
    }
}

/// The outcome of a Pearson χ² goodness-of-fit test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ChiSquareTest {
    /// The statistic `Σ (O − E)² / E`.
    pub statistic: f64,
    /// Degrees of freedom (bins − 1 − fitted parameters).
    pub dof: usize,
    /// Number of bins after merging.
    pub bins: usize,
    /// `P(χ²_dof ≥ statistic)`.
    pub p_value: f64,
}

/// Pearson χ² test of `points` against `dist`, on a `k × k` grid over `(x1, x2)` (cells
/// intersecting the simplex). Expected cell probabilities are estimated from `mc_draws` draws
/// of the fitted distribution (a Monte-Carlo test, as the paper's Mathematica test was); cells
/// expecting fewer than 5 points are merged into one. Three parameters are taken as fitted.
pub fn chi_square_test<R: Rng + ?Sized>(
    points: &[[f64; 3]],
    dist: &Dirichlet,
    k: usize,
    mc_draws: usize,
    rng: &mut R,
) -> Result<ChiSquareTest, WrenchError> {
    if points.is_empty() || k < 2 || mc_draws == 0 {
        return Err(WrenchError::Fit {
            reason: "χ² test needs points, k ≥ 2 and draws > 0".into(),
        });
    }
    let cell = |x: &[f64; 3]| -> usize {
        let i = ((x[0] * k as f64) as usize).min(k - 1);
        let j = ((x[1] * k as f64) as usize).min(k - 1);
        i * k + j
    };
    let mut observed = vec![0.0f64; k * k];
    for p in points {
        observed[cell(p)] += 1.0;
    }
    let mut expected = vec![0.0f64; k * k];
    for _ in 0..mc_draws {
        expected[cell(&dist.sample(rng))] += 1.0;
    }
    let n = points.len() as f64;
    for e in expected.iter_mut() {
        *e *= n / mc_draws as f64;
    }
    let (mut stat, mut bins) = (0.0, 0usize);
    let (mut rest_o, mut rest_e) = (0.0, 0.0);
    for (o, e) in observed.iter().zip(&expected) {
        if *e >= 5.0 {
            stat += (o - e) * (o - e) / e;
            bins += 1;
        } else {
            rest_o += o;
            rest_e += e;
        }
    }
    if rest_e > 0.0 {
        stat += (rest_o - rest_e) * (rest_o - rest_e) / rest_e;
        bins += 1;
    }
    if bins < 5 {
        return Err(WrenchError::Fit {
            reason: format!("only {bins} bins expect ≥ 5 points"),
        });
    }
    let dof = bins - 1 - 3;
    let p_value = statrs::function::gamma::gamma_ur(dof as f64 / 2.0, stat / 2.0);
    Ok(ChiSquareTest {
        statistic: stat,
        dof,
        bins,
        p_value,
    })
}
