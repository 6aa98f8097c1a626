//! Expectation maximisation for full-covariance mixtures, from a k-means++ start.
//!
//! The algorithm is scikit-learn's `GaussianMixture(covariance_type="full")` step for step
//! (E-step, then M-step with `reg_covar` added to every covariance's diagonal and `10·ε` added
//! to every component's mass; stop when the mean log-likelihood of the E-step changes by less
//! than `tol`), so the two agree to rounding from the same start (`tests/sklearn.rs`). The start
//! differs: ours is k-means++ seeding followed by Lloyd iterations (scikit-learn runs its own
//! k-means with several restarts); either way the initial mixture is the M-step of the hard
//! k-means assignment.
//!
//! **Batched algebra.** The samples are stored row-major, which is a column-major `d × n`
//! matrix; each chunk of 1,024 samples is centred on a component's mean and whitened with one
//! faer triangular solve (`L⁻¹ (X − µ)`), and the weighted covariance update is one faer product
//! `W Wᵀ` of the centred samples scaled by `√r_ik`. Chunks run in parallel (rayon) and their
//! partial sums are added in chunk order, so the result does not depend on the thread count.
//!
//! **Covariance floor.** `reg_covar` (default 10⁻⁶, scikit-learn's) is always added; a
//! covariance that is still not positive definite gets ten times more, up to 10¹² times, and the
//! component is reported in [`FitReport::floored`]. Components whose mass falls below one sample
//! are reported in [`FitReport::emptied`] (their covariance is then the floor).

use super::{Gmm, cholesky, log_sum_exp};
use crate::{LearnError, Samples};
use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Accum, MatMut, MatRef, Par};
use grasp_wrench::sampling::task_rng;
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Samples per parallel chunk (fixed, so sums are grouped the same on any thread count).
pub(crate) const CHUNK: usize = 1024;

/// Parameters of one EM fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EmParams {
    /// Number of components k (≥ 1, ≤ the number of samples).
    pub components: usize,
    /// Iteration cap (≥ 1).
    pub max_iter: usize,
    /// Convergence threshold on the change of the mean log-likelihood per sample.
    pub tol: f64,
    /// Added to every covariance's diagonal (≥ 0).
    pub reg_covar: f64,
    /// Lloyd iterations after k-means++ seeding.
    pub kmeans_iter: usize,
    /// Seed of the k-means++ start.
    pub seed: u64,
}

impl Default for EmParams {
    fn default() -> Self {
        EmParams {
            components: 1,
            max_iter: 100,
            tol: 1e-3,
            reg_covar: 1e-6,
            kmeans_iter: 100,
            seed: 0,
        }
    }
}

impl EmParams {
    fn validate(&self, n: usize) -> Result<(), LearnError> {
        if self.components == 0 {
            return Err(LearnError::param("components", 0, "at least 1"));
        }
        if self.components > n {
            return Err(LearnError::TooManyComponents {
                components: self.components,
                samples: n,
            });
        }
        if self.max_iter == 0 {
            return Err(LearnError::param("max_iter", 0, "at least 1"));
        }
        if !(self.tol.is_finite() && self.tol >= 0.0) {
            return Err(LearnError::param("tol", self.tol, "finite and ≥ 0"));
        }
        if !(self.reg_covar.is_finite() && self.reg_covar >= 0.0) {
            return Err(LearnError::param(
                "reg_covar",
                self.reg_covar,
                "finite and ≥ 0",
            ));
        }
        Ok(())
    }
}

/// What a fit did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// EM iterations run.
    pub iterations: usize,
    /// Whether the change of the mean log-likelihood fell below `tol`.
    pub converged: bool,
    /// Mean log-likelihood per sample of the final mixture.
    pub mean_log_likelihood: f64,
    /// BIC of the final mixture on the data.
    pub bic: f64,
    /// Components whose covariance needed more than `reg_covar` to be positive definite.
    pub floored: Vec<usize>,
    /// Components left with less than one sample's mass.
    pub emptied: Vec<usize>,
}

/// A fitted mixture and its report.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The mixture.
    pub gmm: Gmm,
    /// How it was obtained.
    pub report: FitReport,
}

fn check_data(data: &Samples) -> Result<(), LearnError> {
    if data.is_empty() {
        return Err(LearnError::Empty {
            what: "the sample set",
        });
    }
    Ok(())
}

impl Gmm {
    /// Fits a `params.components`-component mixture to `data` by EM from a seeded k-means++
    /// start.
    pub fn fit(data: &Samples, params: &EmParams) -> Result<Fit, LearnError> {
        check_data(data)?;
        params.validate(data.len())?;
        let init = Gmm::kmeans_start(data, params)?;
        Gmm::fit_from(data, init, params)
    }

    /// The start [`Gmm::fit`] uses: seeded k-means++ seeding, Lloyd iterations, then the M-step
    /// of the hard assignment (covariances floored by `reg_covar`).
    pub fn kmeans_start(data: &Samples, params: &EmParams) -> Result<Gmm, LearnError> {
        check_data(data)?;
        params.validate(data.len())?;
        let k = params.components;
        let labels = kmeans(data, k, params.kmeans_iter, params.seed)?;
        let mut resp = vec![0.0; data.len() * k];
        for (i, &l) in labels.iter().enumerate() {
            resp[i * k + l] = 1.0;
        }
        let (g, _, _) = m_step(data, &resp, k, params.reg_covar)?;
        Ok(g)
    }

    /// EM from a given mixture (its component count is used; `params.components` is ignored).
    pub fn fit_from(data: &Samples, init: Gmm, params: &EmParams) -> Result<Fit, LearnError> {
        check_data(data)?;
        init.check_data(data)?;
        EmParams {
            components: init.components(),
            ..params.clone()
        }
        .validate(data.len())?;
        let (n, k) = (data.len(), init.components());
        let mut resp = vec![0.0; n * k];
        let mut g = init;
        let mut lower = f64::NEG_INFINITY;
        let mut converged = false;
        let mut iterations = 0;
        let mut floored = Vec::new();
        let mut emptied = Vec::new();
        for _ in 0..params.max_iter {
            iterations += 1;
            let ll = e_step(&g, data, &mut resp);
            let (next, fl, em) = m_step(data, &resp, k, params.reg_covar)?;
            g = next;
            floored.extend(fl);
            emptied = em;
            let lb = ll / n as f64;
            let change = lb - lower;
            lower = lb;
            if change.abs() < params.tol {
                converged = true;
                break;
            }
        }
        floored.sort_unstable();
        floored.dedup();
        let lls = log_likelihoods(&g, data);
        let mean = lls.iter().sum::<f64>() / n as f64;
        let bic = -2.0 * mean * n as f64 + g.parameters() as f64 * (n as f64).ln();
        Ok(Fit {
            gmm: g,
            report: FitReport {
                iterations,
                converged,
                mean_log_likelihood: mean,
                bic,
                floored,
                emptied,
            },
        })
    }
}

/// `ln π_k + ln N(x_i; µ_k, Σ_k)` for the `len` samples of `x` (row-major) and every component,
/// into `out` (row-major `len × k`); `buf` is scratch.
fn chunk_log_probs(g: &Gmm, x: &[f64], out: &mut [f64], buf: &mut Vec<f64>) {
    let d = g.dim();
    let k = g.components();
    let len = x.len() / d;
    buf.resize(x.len(), 0.0);
    for c in 0..k {
        let mu = g.mean(c);
        for (b, xi) in buf.chunks_exact_mut(d).zip(x.chunks_exact(d)) {
            for ((bj, xj), mj) in b.iter_mut().zip(xi).zip(mu) {
                *bj = xj - mj;
            }
        }
        let l = MatRef::from_row_major_slice(g.cholesky_factor(c), d, d);
        solve_lower_triangular_in_place(
            l,
            MatMut::from_column_major_slice_mut(buf.as_mut_slice(), d, len),
            Par::Seq,
        );
        for (i, z) in buf.chunks_exact(d).enumerate() {
            let maha: f64 = z.iter().map(|v| v * v).sum();
            out[i * k + c] = g.log_norm[c] - 0.5 * maha;
        }
    }
}

/// `ln p(x_i)` for every sample.
pub(crate) fn log_likelihoods(g: &Gmm, data: &Samples) -> Vec<f64> {
    let d = g.dim();
    let k = g.components();
    let mut out = vec![0.0; data.len()];
    out.par_chunks_mut(CHUNK)
        .zip(data.as_slice().par_chunks(CHUNK * d))
        .for_each(|(o, x)| {
            let mut lp = vec![0.0; o.len() * k];
            let mut buf = Vec::new();
            chunk_log_probs(g, x, &mut lp, &mut buf);
            for (oi, row) in o.iter_mut().zip(lp.chunks_exact(k)) {
                *oi = log_sum_exp(row);
            }
        });
    out
}

/// E-step: responsibilities into `resp` (row-major n × k); returns `Σ_i ln p(x_i)`.
fn e_step(g: &Gmm, data: &Samples, resp: &mut [f64]) -> f64 {
    let d = g.dim();
    let k = g.components();
    let parts: Vec<f64> = resp
        .par_chunks_mut(CHUNK * k)
        .zip(data.as_slice().par_chunks(CHUNK * d))
        .map(|(r, x)| {
            let mut buf = Vec::new();
            chunk_log_probs(g, x, r, &mut buf);
            let mut ll = 0.0;
            for row in r.chunks_exact_mut(k) {
                let lse = log_sum_exp(row);
                ll += lse;
                row.iter_mut().for_each(|v| *v = (*v - lse).exp());
            }
            ll
        })
        .collect();
    parts.iter().sum()
}

/// M-step from responsibilities: the new mixture, the floored and the emptied components.
pub(crate) fn m_step(
    data: &Samples,
    resp: &[f64],
    k: usize,
    reg: f64,
) -> Result<(Gmm, Vec<usize>, Vec<usize>), LearnError> {
    let d = data.dim();
    let n = data.len();
    // Pass 1: masses and weighted sums, per chunk, added in chunk order.
    let parts: Vec<(Vec<f64>, Vec<f64>)> = resp
        .par_chunks(CHUNK * k)
        .zip(data.as_slice().par_chunks(CHUNK * d))
        .map(|(r, x)| {
            let mut nk = vec![0.0; k];
            let mut sx = vec![0.0; k * d];
            for (ri, xi) in r.chunks_exact(k).zip(x.chunks_exact(d)) {
                for c in 0..k {
                    nk[c] += ri[c];
                    for (s, v) in sx[c * d..(c + 1) * d].iter_mut().zip(xi) {
                        *s += ri[c] * v;
                    }
                }
            }
            (nk, sx)
        })
        .collect();
    let mut nk = vec![10.0 * f64::EPSILON; k];
    let mut sx = vec![0.0; k * d];
    for (pn, ps) in &parts {
        nk.iter_mut().zip(pn).for_each(|(a, b)| *a += b);
        sx.iter_mut().zip(ps).for_each(|(a, b)| *a += b);
    }
    let mut means = sx;
    for c in 0..k {
        means[c * d..(c + 1) * d]
            .iter_mut()
            .for_each(|m| *m /= nk[c]);
    }
    // Pass 2: weighted scatter around the new means, one faer product per chunk and component.
    let parts: Vec<Vec<f64>> = resp
        .par_chunks(CHUNK * k)
        .zip(data.as_slice().par_chunks(CHUNK * d))
        .map(|(r, x)| {
            let len = x.len() / d;
            let mut cov = vec![0.0; k * d * d];
            let mut w = vec![0.0; x.len()];
            for c in 0..k {
                let mu = &means[c * d..(c + 1) * d];
                for ((wi, xi), ri) in w
                    .chunks_exact_mut(d)
                    .zip(x.chunks_exact(d))
                    .zip(r.chunks_exact(k))
                {
                    let s = ri[c].sqrt();
                    for ((a, b), m) in wi.iter_mut().zip(xi).zip(mu) {
                        *a = s * (b - m);
                    }
                }
                let wm = MatRef::from_column_major_slice(w.as_slice(), d, len);
                matmul(
                    MatMut::from_column_major_slice_mut(&mut cov[c * d * d..(c + 1) * d * d], d, d),
                    Accum::Replace,
                    wm,
                    wm.transpose(),
                    1.0,
                    Par::Seq,
                );
            }
            cov
        })
        .collect();
    let mut cov = vec![0.0; k * d * d];
    for p in &parts {
        cov.iter_mut().zip(p).for_each(|(a, b)| *a += b);
    }
    let mut chol = Vec::with_capacity(k * d * d);
    let mut floored = Vec::new();
    let mut emptied = Vec::new();
    for c in 0..k {
        if nk[c] < 1.0 {
            emptied.push(c);
        }
        let s = &mut cov[c * d * d..(c + 1) * d * d];
        for i in 0..d {
            for j in 0..i {
                let v = 0.5 * (s[i * d + j] + s[j * d + i]) / nk[c];
                s[i * d + j] = v;
                s[j * d + i] = v;
            }
            s[i * d + i] = s[i * d + i] / nk[c] + reg;
        }
        let mut l = cholesky(s, d);
        let mut extra = reg.max(1e-12);
        let mut tries = 0;
        while l.is_none() && tries < 12 {
            extra *= 10.0;
            for i in 0..d {
                s[i * d + i] += extra;
            }
            l = cholesky(s, d);
            tries += 1;
        }
        if tries > 0 {
            floored.push(c);
        }
        let l = l.ok_or_else(|| LearnError::NotPositiveDefinite {
            component: c,
            detail: "still singular after a floor of 10¹² × reg_covar".into(),
        })?;
        chol.extend_from_slice(&l);
    }
    let total: f64 = nk.iter().sum();
    let weights: Vec<f64> = nk.iter().map(|v| v / total).collect();
    debug_assert!(n > 0);
    Ok((
        Gmm::from_factored(d, weights, means, cov, chol),
        floored,
        emptied,
    ))
}

fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Labels of a seeded k-means (k-means++ seeding, at most `iters` Lloyd iterations; an empty
/// cluster takes the sample farthest from its centre). Deterministic for a seed on any thread
/// count. Errors: no samples, `k = 0`, more clusters than samples.
pub fn kmeans(data: &Samples, k: usize, iters: usize, seed: u64) -> Result<Vec<usize>, LearnError> {
    let n = data.len();
    check_data(data)?;
    if k == 0 {
        return Err(LearnError::param("clusters", 0, "at least 1"));
    }
    if k > n {
        return Err(LearnError::TooManyComponents {
            components: k,
            samples: n,
        });
    }
    let d = data.dim();
    let mut rng = task_rng(seed, 0x6b6d_6561_6e73);
    let mut centres = Vec::with_capacity(k * d);
    centres.extend_from_slice(data.row(rng.random_range(0..n)));
    let mut d2: Vec<f64> = data.rows().map(|x| dist2(x, &centres[..d])).collect();
    for _ in 1..k {
        let total: f64 = d2.iter().sum();
        let pick = if total > 0.0 {
            let u = rng.random::<f64>() * total;
            let mut acc = 0.0;
            let mut pick = n - 1;
            for (i, v) in d2.iter().enumerate() {
                acc += v;
                if acc > u {
                    pick = i;
                    break;
                }
            }
            pick
        } else {
            rng.random_range(0..n)
        };
        let c = data.row(pick).to_vec();
        d2.par_iter_mut()
            .zip(data.as_slice().par_chunks(d))
            .for_each(|(v, x)| *v = v.min(dist2(x, &c)));
        centres.extend_from_slice(&c);
    }
    let mut labels = vec![usize::MAX; n];
    for _ in 0..iters.max(1) {
        let mut assign: Vec<(usize, f64)> = data
            .as_slice()
            .par_chunks(d)
            .map(|x| {
                let mut best = (0, f64::INFINITY);
                for c in 0..k {
                    let v = dist2(x, &centres[c * d..(c + 1) * d]);
                    if v < best.1 {
                        best = (c, v);
                    }
                }
                best
            })
            .collect();
        let changed = assign.iter().zip(&labels).any(|((a, _), b)| a != b);
        labels
            .iter_mut()
            .zip(&assign)
            .for_each(|(l, (a, _))| *l = *a);
        if !changed {
            break;
        }
        let mut sums = vec![0.0; k * d];
        let mut counts = vec![0usize; k];
        for (x, &l) in data.rows().zip(&labels) {
            counts[l] += 1;
            sums[l * d..(l + 1) * d]
                .iter_mut()
                .zip(x)
                .for_each(|(s, v)| *s += v);
        }
        for c in 0..k {
            if counts[c] == 0 {
                // The sample farthest from its centre starts the empty cluster.
                let (far, _) =
                    assign
                        .iter()
                        .enumerate()
                        .fold(
                            (0, f64::NEG_INFINITY),
                            |b, (i, (_, v))| {
                                if *v > b.1 { (i, *v) } else { b }
                            },
                        );
                centres[c * d..(c + 1) * d].copy_from_slice(data.row(far));
                labels[far] = c;
                assign[far].1 = f64::NEG_INFINITY;
            } else {
                for j in 0..d {
                    centres[c * d + j] = sums[c * d + j] / counts[c] as f64;
                }
            }
        }
    }
    Ok(labels)
}
