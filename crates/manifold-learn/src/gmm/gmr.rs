//! Gaussian mixture regression: the distribution of some coordinates of a [`Gmm`] given the
//! others (E §5 reuses it for `E[K | L, S]`; D's heuristic could).
//!
//! For input coordinates `A` and output coordinates `B`, component `k` conditions to
//! `N(µ_B + G_k (a − µ_A), Σ_BB − G_k Σ_AB)` with `G_k = Σ_BA Σ_AA⁻¹`, weighted by
//! `h_k ∝ π_k N(a; µ_A, Σ_AA)`. [`Gmr::condition`] returns that mixture; [`Gmr::predict_into`] its
//! mean and covariance (moment matched), without allocating once the [`Prediction`] exists.

use super::{Gmm, LN_2PI, cholesky, half_log_det, log_sum_exp, whiten_in_place};
use crate::LearnError;
use nalgebra::DMatrix;

#[derive(Debug, Clone)]
struct Part {
    /// `ln π_k − dA/2 ln 2π − ½ ln det Σ_AA`.
    log_norm: f64,
    mu_a: Vec<f64>,
    mu_b: Vec<f64>,
    chol_aa: Vec<f64>,
    /// `G_k`, row-major dB × dA.
    gain: Vec<f64>,
    /// `Σ_BB − G_k Σ_AB`, row-major dB × dB.
    cov: Vec<f64>,
}

/// A mixture prepared for regression of its `output` coordinates on its `input` coordinates.
#[derive(Debug, Clone)]
pub struct Gmr {
    input: Vec<usize>,
    output: Vec<usize>,
    parts: Vec<Part>,
}

/// The conditional mean and covariance of one query, reusable across queries.
#[derive(Debug, Clone, Default)]
pub struct Prediction {
    /// Responsibilities `h_k` of the components at the query.
    pub weights: Vec<f64>,
    /// `E[B | A = a]`.
    pub mean: Vec<f64>,
    /// `Cov[B | A = a]`, row-major.
    pub covariance: Vec<f64>,
    scratch: Vec<f64>,
    means: Vec<f64>,
}

impl Gmr {
    /// Prepares `g` for predicting the coordinates not in `input` from those in `input` (in
    /// the given order; the output coordinates keep the mixture's order). Errors: an empty or
    /// full input set, a repeated or out-of-range coordinate.
    pub fn new(g: &Gmm, input: &[usize]) -> Result<Self, LearnError> {
        let d = g.dim();
        if input.is_empty() || input.len() >= d {
            return Err(LearnError::param(
                "input coordinates",
                input.len(),
                "at least one and fewer than the mixture's dimension",
            ));
        }
        let mut seen = vec![false; d];
        for &i in input {
            if i >= d || seen[i] {
                return Err(LearnError::param(
                    "input coordinate",
                    i,
                    "in range and not repeated",
                ));
            }
            seen[i] = true;
        }
        let output: Vec<usize> = (0..d).filter(|i| !seen[*i]).collect();
        let (da, db) = (input.len(), output.len());
        let mut parts = Vec::with_capacity(g.components());
        for k in 0..g.components() {
            let s = g.covariance(k);
            let at = |i: usize, j: usize| s[i * d + j];
            let saa = DMatrix::from_fn(da, da, |i, j| at(input[i], input[j]));
            let sab = DMatrix::from_fn(da, db, |i, j| at(input[i], output[j]));
            let sbb = DMatrix::from_fn(db, db, |i, j| at(output[i], output[j]));
            let chol = saa
                .clone()
                .cholesky()
                .ok_or_else(|| LearnError::NotPositiveDefinite {
                    component: k,
                    detail: "its input block Σ_AA".into(),
                })?;
            // Σ_AA⁻¹ Σ_AB, then G = its transpose.
            let x = chol.solve(&sab);
            let gain = x.transpose();
            let cov = &sbb - &gain * &sab;
            let cov = (&cov + cov.transpose()) * 0.5;
            let chol_aa =
                cholesky(saa.as_slice(), da).ok_or_else(|| LearnError::NotPositiveDefinite {
                    component: k,
                    detail: "its input block Σ_AA".into(),
                })?;
            let mu = g.mean(k);
            parts.push(Part {
                log_norm: g.weights()[k].ln()
                    - 0.5 * da as f64 * LN_2PI
                    - half_log_det(&chol_aa, da),
                mu_a: input.iter().map(|&i| mu[i]).collect(),
                mu_b: output.iter().map(|&i| mu[i]).collect(),
                chol_aa,
                gain: (0..db)
                    .flat_map(|i| (0..da).map(move |j| (i, j)))
                    .map(|(i, j)| gain[(i, j)])
                    .collect(),
                cov: (0..db)
                    .flat_map(|i| (0..db).map(move |j| (i, j)))
                    .map(|(i, j)| cov[(i, j)])
                    .collect(),
            });
        }
        Ok(Gmr {
            input: input.to_vec(),
            output,
            parts,
        })
    }

    /// Input coordinates, in query order.
    pub fn input(&self) -> &[usize] {
        &self.input
    }

    /// Output coordinates, in result order.
    pub fn output(&self) -> &[usize] {
        &self.output
    }

    fn check(&self, a: &[f64]) -> Result<(), LearnError> {
        if a.len() != self.input.len() {
            return Err(LearnError::Dimension {
                what: "regression input",
                got: a.len(),
                expected: self.input.len(),
            });
        }
        crate::samples::check_finite("regression input", a.len(), a)
    }

    /// Responsibilities and conditional component means at `a`, into `p` (sized here once).
    fn responsibilities(&self, a: &[f64], p: &mut Prediction) {
        let (da, db, k) = (self.input.len(), self.output.len(), self.parts.len());
        p.weights.resize(k, 0.0);
        p.scratch.resize(da, 0.0);
        p.means.resize(k * db, 0.0);
        for (c, part) in self.parts.iter().enumerate() {
            for ((s, x), m) in p.scratch.iter_mut().zip(a).zip(&part.mu_a) {
                *s = x - m;
            }
            let diff = &mut p.scratch;
            // Conditional mean before whitening overwrites the difference.
            for i in 0..db {
                let g = &part.gain[i * da..(i + 1) * da];
                p.means[c * db + i] =
                    part.mu_b[i] + g.iter().zip(diff.iter()).map(|(u, v)| u * v).sum::<f64>();
            }
            let maha = whiten_in_place(&part.chol_aa, da, diff);
            p.weights[c] = part.log_norm - 0.5 * maha;
        }
        let lse = log_sum_exp(&p.weights);
        p.weights.iter_mut().for_each(|w| *w = (*w - lse).exp());
    }

    /// `E[B | a]` and `Cov[B | a]` into `p`.
    pub fn predict_into(&self, a: &[f64], p: &mut Prediction) -> Result<(), LearnError> {
        self.check(a)?;
        self.responsibilities(a, p);
        let db = self.output.len();
        p.mean.clear();
        p.mean.resize(db, 0.0);
        p.covariance.clear();
        p.covariance.resize(db * db, 0.0);
        for (c, part) in self.parts.iter().enumerate() {
            let h = p.weights[c];
            let m = &p.means[c * db..(c + 1) * db];
            for i in 0..db {
                p.mean[i] += h * m[i];
                for j in 0..db {
                    p.covariance[i * db + j] += h * (part.cov[i * db + j] + m[i] * m[j]);
                }
            }
        }
        for i in 0..db {
            for j in 0..db {
                p.covariance[i * db + j] -= p.mean[i] * p.mean[j];
            }
        }
        Ok(())
    }

    /// `E[B | a]` and `Cov[B | a]`.
    pub fn predict(&self, a: &[f64]) -> Result<Prediction, LearnError> {
        let mut p = Prediction::default();
        self.predict_into(a, &mut p)?;
        Ok(p)
    }

    /// The whole conditional mixture `p(B | a)` (components whose responsibility underflows to 0
    /// dropped).
    pub fn condition(&self, a: &[f64]) -> Result<Gmm, LearnError> {
        self.check(a)?;
        let mut p = Prediction::default();
        self.responsibilities(a, &mut p);
        let db = self.output.len();
        let keep: Vec<usize> = (0..self.parts.len())
            .filter(|&c| p.weights[c] > 0.0)
            .collect();
        let total: f64 = keep.iter().map(|&c| p.weights[c]).sum();
        Gmm::new(
            db,
            keep.iter().map(|&c| p.weights[c] / total).collect(),
            keep.iter()
                .flat_map(|&c| p.means[c * db..(c + 1) * db].iter().copied())
                .collect(),
            keep.iter()
                .flat_map(|&c| self.parts[c].cov.iter().copied())
                .collect(),
        )
    }
}
