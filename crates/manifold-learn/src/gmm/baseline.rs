//! One EM iteration as a per-sample loop over nalgebra vectors: the reference the batched faer
//! implementation is benchmarked against (`benches/gmm.rs`) and tested equal to.

use super::{Gmm, LN_2PI, log_sum_exp};
use crate::{LearnError, Samples};
use nalgebra::{DMatrix, DVector};

/// One E-step and M-step from `g` on `data`, sample by sample, sequential: the new mixture and
/// the E-step's total log-likelihood `Σ_i ln p(x_i)`.
pub fn em_step(g: &Gmm, data: &Samples, reg_covar: f64) -> Result<(Gmm, f64), LearnError> {
    g.check_data(data)?;
    let (d, k, n) = (g.dim(), g.components(), data.len());
    let ls: Vec<DMatrix<f64>> = (0..k)
        .map(|c| DMatrix::from_row_slice(d, d, g.cholesky_factor(c)))
        .collect();
    let norms: Vec<f64> = (0..k)
        .map(|c| {
            g.weights()[c].ln()
                - 0.5 * d as f64 * LN_2PI
                - (0..d).map(|i| ls[c][(i, i)].ln()).sum::<f64>()
        })
        .collect();
    let mut resp = vec![0.0; n * k];
    let mut total = 0.0;
    for (i, x) in data.rows().enumerate() {
        let x = DVector::from_column_slice(x);
        let row = &mut resp[i * k..(i + 1) * k];
        for c in 0..k {
            let v = &x - DVector::from_column_slice(g.mean(c));
            let z = ls[c].solve_lower_triangular(&v).ok_or_else(|| {
                LearnError::NotPositiveDefinite {
                    component: c,
                    detail: "zero on the factor's diagonal".into(),
                }
            })?;
            row[c] = norms[c] - 0.5 * z.norm_squared();
        }
        let lse = log_sum_exp(row);
        total += lse;
        row.iter_mut().for_each(|v| *v = (*v - lse).exp());
    }
    let mut nk = vec![10.0 * f64::EPSILON; k];
    let mut means = vec![DVector::<f64>::zeros(d); k];
    for (i, x) in data.rows().enumerate() {
        let x = DVector::from_column_slice(x);
        for c in 0..k {
            nk[c] += resp[i * k + c];
            means[c] += resp[i * k + c] * &x;
        }
    }
    for c in 0..k {
        means[c] /= nk[c];
    }
    let mut covs = vec![DMatrix::<f64>::zeros(d, d); k];
    for (i, x) in data.rows().enumerate() {
        let x = DVector::from_column_slice(x);
        for c in 0..k {
            let v = &x - &means[c];
            covs[c].ger(resp[i * k + c], &v, &v, 1.0);
        }
    }
    let total_mass: f64 = nk.iter().sum();
    let weights: Vec<f64> = nk.iter().map(|v| v / total_mass).collect();
    let mut m = Vec::with_capacity(k * d);
    let mut s = Vec::with_capacity(k * d * d);
    for c in 0..k {
        let mut cov = &covs[c] / nk[c];
        for j in 0..d {
            cov[(j, j)] += reg_covar;
        }
        m.extend(means[c].iter());
        for i in 0..d {
            for j in 0..d {
                s.push(0.5 * (cov[(i, j)] + cov[(j, i)]));
            }
        }
    }
    Ok((Gmm::new(d, weights, m, s)?, total))
}
