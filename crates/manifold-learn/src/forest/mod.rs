//! The regression forest of D §3.3 (Criminisi, Shotton, Konukoglu 2012): `T` trees mapping an
//! input (D: the contact code `C(γ)`, plus `r` for R*) to a Gaussian posterior over outputs
//! (D: the hand configuration `Θ`).
//!
//! * Tree growth ([`tree`]): randomised node optimisation, information gain of Gaussian outputs.
//! * Leaves ([`leaf`]): Bayesian linear regression with a full output covariance.
//! * The forest posterior is the mean of the trees' (D Eq. 8), a mixture of `T` Gaussians; its
//!   mean is `Θ_γ = E[Θ | C(γ)]` (Eq. 9) and its density there `R(γ) = p(Θ_γ | C(γ))` (Eq. 10).
//!
//! Inputs and outputs are standardised (per coordinate: mean 0, standard deviation 1; a constant
//! coordinate keeps scale 1) before training; results come back in the caller's units. Trees
//! train in parallel, tree `t` with its own stream `task_rng(seed, t)`, so a forest is the same
//! on any thread count.

pub mod leaf;
pub mod tree;

pub(crate) use crate::gmm::{LN_2PI, cholesky, half_log_det, log_sum_exp, whiten_in_place};
use crate::{LearnError, Samples};
use grasp_wrench::sampling::task_rng;
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
pub use tree::{Node, Tree};

/// Forest parameters (D: T = 10, depth ≤ 10, ≥ 20 samples to split).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ForestParams {
    /// Trees T (≥ 1).
    pub trees: usize,
    /// Deepest split level (0: a single leaf).
    pub max_depth: usize,
    /// A node with fewer samples is a leaf (≥ 2).
    pub min_split: usize,
    /// Least samples on each side of a split (≥ 1).
    pub min_leaf: usize,
    /// Input coordinates tried per node (`None`: all).
    pub features: Option<usize>,
    /// Random thresholds tried per coordinate (≥ 1).
    pub thresholds: usize,
    /// Train each tree on a bootstrap resample (Criminisi's randomised node optimisation needs
    /// none; off by default).
    pub bagging: bool,
    /// Prior precision λ of the leaves' regression weights, relative to the noise (> 0).
    pub ridge: f64,
    /// Added to every covariance's diagonal, standardised units (> 0).
    pub covariance_floor: f64,
    /// Seed.
    pub seed: u64,
}

impl Default for ForestParams {
    fn default() -> Self {
        ForestParams {
            trees: 10,
            max_depth: 10,
            min_split: 20,
            min_leaf: 5,
            features: None,
            thresholds: 16,
            bagging: false,
            ridge: 1e-3,
            covariance_floor: 1e-6,
            seed: 0,
        }
    }
}

impl ForestParams {
    fn validate(&self) -> Result<(), LearnError> {
        if self.trees == 0 {
            return Err(LearnError::param("trees", 0, "at least 1"));
        }
        if self.min_split < 2 {
            return Err(LearnError::param("min_split", self.min_split, "at least 2"));
        }
        if self.min_leaf == 0 {
            return Err(LearnError::param("min_leaf", 0, "at least 1"));
        }
        if self.thresholds == 0 {
            return Err(LearnError::param("thresholds", 0, "at least 1"));
        }
        if self.features == Some(0) {
            return Err(LearnError::param("features", 0, "at least 1 (or all)"));
        }
        if !(self.ridge.is_finite() && self.ridge > 0.0) {
            return Err(LearnError::param("ridge", self.ridge, "finite and > 0"));
        }
        if !(self.covariance_floor.is_finite() && self.covariance_floor > 0.0) {
            return Err(LearnError::param(
                "covariance_floor",
                self.covariance_floor,
                "finite and > 0",
            ));
        }
        Ok(())
    }
}

/// Per-coordinate affine standardisation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scaling {
    /// Means.
    pub mean: Vec<f64>,
    /// Standard deviations (1 for a constant coordinate).
    pub scale: Vec<f64>,
}

impl Scaling {
    fn of(s: &Samples) -> Scaling {
        let d = s.dim();
        let mean = s.mean();
        let mut var = vec![0.0; d];
        for r in s.rows() {
            for j in 0..d {
                var[j] += (r[j] - mean[j]).powi(2);
            }
        }
        let n = s.len().max(1) as f64;
        let scale = var
            .iter()
            .zip(&mean)
            .map(|(v, m)| {
                let sd = (v / n).sqrt();
                if sd > 1e-12 * m.abs().max(1e-300) && sd > 0.0 {
                    sd
                } else {
                    1.0
                }
            })
            .collect();
        Scaling { mean, scale }
    }

    fn apply(&self, s: &Samples) -> Vec<f64> {
        let d = self.mean.len();
        let mut out = s.as_slice().to_vec();
        for r in out.chunks_exact_mut(d) {
            for j in 0..d {
                r[j] = (r[j] - self.mean[j]) / self.scale[j];
            }
        }
        out
    }
}

/// A trained regression forest. Deserialising checks its structure (dimensions, child and leaf
/// indices, positive factors), so a damaged file is an error, not a panic at query time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawForest")]
pub struct Forest {
    input: Scaling,
    output: Scaling,
    trees: Vec<Tree>,
    params: ForestParams,
    /// The density's constant terms, from the fields above ([`LogTerms::of`]); not stored.
    #[serde(skip_serializing)]
    logs: LogTerms,
}

/// The terms of `ln p(θ | x)` that do not depend on `x` or `θ`: the output scaling's log
/// Jacobian and every leaf's `½ ln det Σ` (by tree, by leaf). Computed once when the forest is
/// made (they were `q + T·q` logarithms per density query), the same numbers.
#[derive(Debug, Clone, PartialEq, Default)]
struct LogTerms {
    jac: f64,
    half_log_det: Vec<Vec<f64>>,
}

impl LogTerms {
    fn of(output: &Scaling, trees: &[Tree]) -> Self {
        Self {
            jac: output.scale.iter().map(|v| v.ln()).sum(),
            half_log_det: trees
                .iter()
                .map(|t| t.leaves.iter().map(|l| l.half_log_det()).collect())
                .collect(),
        }
    }
}

#[derive(Deserialize)]
struct RawForest {
    input: Scaling,
    output: Scaling,
    trees: Vec<Tree>,
    params: ForestParams,
}

impl TryFrom<RawForest> for Forest {
    type Error = String;
    fn try_from(r: RawForest) -> Result<Self, String> {
        let mut f = Forest {
            input: r.input,
            output: r.output,
            trees: r.trees,
            params: r.params,
            logs: LogTerms::default(),
        };
        f.validate()?;
        f.logs = LogTerms::of(&f.output, &f.trees);
        Ok(f)
    }
}

/// A stored value a query can compute with: finite and within ±[`crate::MAX_MAGNITUDE`].
fn sane(v: &f64) -> bool {
    v.is_finite() && v.abs() <= crate::MAX_MAGNITUDE
}

/// A stored scale or factor diagonal a query may divide by: sane and at least 1e-100 (a
/// subnormal one would turn the division into ±∞ and the density into NaN).
fn divisor(v: &f64) -> bool {
    sane(v) && *v >= 1e-100
}

fn positive_factor(l: &[f64], d: usize) -> bool {
    l.len() == d * d && l.iter().all(sane) && (0..d).all(|i| divisor(&l[i * d + i]))
}

/// Scratch for allocation-free queries ([`Forest::query_into`]).
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    x: Vec<f64>,
    phi: Vec<f64>,
    means: Vec<f64>,
    scales: Vec<f64>,
    /// Each tree's leaf for `x` (found by `leaves_into`, reused by `log_density_std`).
    leaves: Vec<usize>,
    z: Vec<f64>,
    theta: Vec<f64>,
    logs: Vec<f64>,
}

/// One tree's Gaussian posterior at an input, caller's units.
#[derive(Debug, Clone, PartialEq)]
pub struct TreePosterior {
    /// Mean.
    pub mean: Vec<f64>,
    /// Covariance, row-major.
    pub covariance: Vec<f64>,
}

impl Forest {
    /// Checks the structure: what deserialisation relies on.
    fn validate(&self) -> Result<(), String> {
        let (p, q) = (self.input.mean.len(), self.output.mean.len());
        if p == 0 || q == 0 || self.trees.is_empty() {
            return Err("a forest needs inputs, outputs and at least one tree".into());
        }
        for s in [&self.input, &self.output] {
            if s.scale.len() != s.mean.len()
                || !s.mean.iter().all(sane)
                || !s.scale.iter().all(divisor)
            {
                return Err("a scaling with a bad length, value or scale".into());
            }
        }
        for (t, tree) in self.trees.iter().enumerate() {
            if tree.nodes.is_empty() {
                return Err(format!("tree {t} has no nodes"));
            }
            for (i, n) in tree.nodes.iter().enumerate() {
                match *n {
                    Node::Split {
                        feature,
                        threshold,
                        left,
                        right,
                    } => {
                        // Children come after their parent: no cycles.
                        let ok = (feature as usize) < p
                            && sane(&threshold)
                            && (left as usize) > i
                            && (right as usize) > i
                            && (left as usize) < tree.nodes.len()
                            && (right as usize) < tree.nodes.len();
                        if !ok {
                            return Err(format!("tree {t}, node {i}: a split out of range"));
                        }
                    }
                    Node::Leaf(l) if (l as usize) >= tree.leaves.len() => {
                        return Err(format!("tree {t}, node {i}: no leaf {l}"));
                    }
                    Node::Leaf(_) => {}
                }
            }
            for (k, leaf) in tree.leaves.iter().enumerate() {
                let fdim = leaf.features();
                let ok = leaf.centre.len() == p
                    && leaf.weights.len() == fdim * q
                    && leaf.weights.iter().all(sane)
                    && leaf.centre.iter().all(sane)
                    && leaf.covariance.len() == q * q
                    && leaf.covariance.iter().all(sane)
                    && positive_factor(&leaf.chol_a, fdim)
                    && positive_factor(&leaf.chol_cov, q);
                if !ok {
                    return Err(format!("tree {t}, leaf {k}: inconsistent model"));
                }
            }
        }
        Ok(())
    }

    /// Trains a forest from `inputs` to `outputs` (the same number of samples, at least one).
    pub fn fit(
        inputs: &Samples,
        outputs: &Samples,
        params: &ForestParams,
    ) -> Result<Forest, LearnError> {
        params.validate()?;
        if inputs.is_empty() {
            return Err(LearnError::Empty {
                what: "the training set",
            });
        }
        if inputs.len() != outputs.len() {
            return Err(LearnError::Dimension {
                what: "training outputs (one per input)",
                got: outputs.len(),
                expected: inputs.len(),
            });
        }
        let (p, q, n) = (inputs.dim(), outputs.dim(), inputs.len());
        let input = Scaling::of(inputs);
        let output = Scaling::of(outputs);
        let x = input.apply(inputs);
        let y = output.apply(outputs);
        let trees = (0..params.trees)
            .into_par_iter()
            .map(|t| {
                let mut rng = task_rng(params.seed, t as u64);
                let idx: Vec<u32> = if params.bagging {
                    (0..n).map(|_| rng.random_range(0..n as u32)).collect()
                } else {
                    (0..n as u32).collect()
                };
                tree::grow(&x, p, &y, q, idx, params, &mut rng)
            })
            .collect::<Vec<Tree>>();
        let logs = LogTerms::of(&output, &trees);
        Ok(Forest {
            input,
            output,
            trees,
            params: params.clone(),
            logs,
        })
    }

    /// Input dimension.
    pub fn input_dim(&self) -> usize {
        self.input.mean.len()
    }

    /// Output dimension.
    pub fn output_dim(&self) -> usize {
        self.output.mean.len()
    }

    /// The trees (standardised units).
    pub fn trees(&self) -> &[Tree] {
        &self.trees
    }

    /// The parameters it was trained with.
    pub fn params(&self) -> &ForestParams {
        &self.params
    }

    fn check(&self, x: &[f64]) -> Result<(), LearnError> {
        if x.len() != self.input_dim() {
            return Err(LearnError::Dimension {
                what: "forest input",
                got: x.len(),
                expected: self.input_dim(),
            });
        }
        crate::samples::check_finite("forest input", x.len(), x)
    }

    /// Every tree's leaf prediction at `x` into the scratch (standardised units).
    fn leaves_into(&self, x: &[f64], s: &mut Scratch) {
        let (p, q, t) = (self.input_dim(), self.output_dim(), self.trees.len());
        s.x.resize(p, 0.0);
        for j in 0..p {
            s.x[j] = (x[j] - self.input.mean[j]) / self.input.scale[j];
        }
        s.phi.resize(p + 1, 0.0);
        s.means.resize(t * q, 0.0);
        s.scales.resize(t, 0.0);
        s.leaves.resize(t, 0);
        for (k, tree) in self.trees.iter().enumerate() {
            let l = tree.leaf_index(&s.x);
            s.leaves[k] = l;
            s.scales[k] =
                tree.leaves[l].predict(&s.x, &mut s.phi, &mut s.means[k * q..(k + 1) * q]);
        }
    }

    /// `ln p(θ | x)` of the standardised θ, at the leaves `leaves_into` found for `x` —
    /// consumes `s.z` as scratch.
    fn log_density_std(&self, theta: &[f64], s: &mut Scratch) -> f64 {
        let q = self.output_dim();
        s.z.resize(q, 0.0);
        s.logs.resize(self.trees.len(), 0.0);
        let jac = self.logs.jac;
        for (k, tree) in self.trees.iter().enumerate() {
            let leaf = &tree.leaves[s.leaves[k]];
            let c = s.scales[k];
            let sd = c.sqrt();
            for j in 0..q {
                s.z[j] = (theta[j] - s.means[k * q + j]) / sd;
            }
            let maha = whiten_in_place(&leaf.chol_cov, q, &mut s.z);
            s.logs[k] = -0.5 * (q as f64 * (LN_2PI + c.ln()) + maha)
                - self.logs.half_log_det[k][s.leaves[k]];
        }
        log_sum_exp(&s.logs) - (self.trees.len() as f64).ln() - jac
    }

    /// `Θ = E[Θ | x]` into `mean` and `ln p(Θ | x)` (D Eq. 9–10: the heuristic value is its
    /// exponential), allocation-free once `scratch` has grown.
    pub fn query_into(
        &self,
        x: &[f64],
        mean: &mut [f64],
        scratch: &mut Scratch,
    ) -> Result<f64, LearnError> {
        self.check(x)?;
        let q = self.output_dim();
        if mean.len() != q {
            return Err(LearnError::Dimension {
                what: "forest output buffer",
                got: mean.len(),
                expected: q,
            });
        }
        self.leaves_into(x, scratch);
        let t = self.trees.len() as f64;
        let mut theta = std::mem::take(&mut scratch.theta);
        theta.resize(q, 0.0);
        for (j, th) in theta.iter_mut().enumerate() {
            *th = (0..self.trees.len())
                .map(|k| scratch.means[k * q + j])
                .sum::<f64>()
                / t;
        }
        let lp = self.log_density_std(&theta, scratch);
        for j in 0..q {
            mean[j] = self.output.mean[j] + self.output.scale[j] * theta[j];
        }
        scratch.theta = theta;
        Ok(lp)
    }

    /// `(E[Θ | x], ln p(E[Θ | x] | x))`.
    pub fn query(&self, x: &[f64]) -> Result<(Vec<f64>, f64), LearnError> {
        let mut mean = vec![0.0; self.output_dim()];
        let lp = self.query_into(x, &mut mean, &mut Scratch::default())?;
        Ok((mean, lp))
    }

    /// `ln p(θ | x)` of any output θ (caller's units).
    pub fn log_density(&self, x: &[f64], theta: &[f64]) -> Result<f64, LearnError> {
        self.check(x)?;
        let q = self.output_dim();
        if theta.len() != q {
            return Err(LearnError::Dimension {
                what: "forest output",
                got: theta.len(),
                expected: q,
            });
        }
        crate::samples::check_finite("forest output", q, theta)?;
        let mut s = Scratch::default();
        self.leaves_into(x, &mut s);
        let t: Vec<f64> = (0..q)
            .map(|j| (theta[j] - self.output.mean[j]) / self.output.scale[j])
            .collect();
        Ok(self.log_density_std(&t, &mut s))
    }

    /// Each tree's Gaussian posterior at `x`, caller's units.
    pub fn tree_posteriors(&self, x: &[f64]) -> Result<Vec<TreePosterior>, LearnError> {
        self.check(x)?;
        let q = self.output_dim();
        let mut s = Scratch::default();
        self.leaves_into(x, &mut s);
        Ok(self
            .trees
            .iter()
            .enumerate()
            .map(|(k, tree)| {
                let leaf = tree.leaf(&s.x);
                let sc = &self.output.scale;
                TreePosterior {
                    mean: (0..q)
                        .map(|j| self.output.mean[j] + sc[j] * s.means[k * q + j])
                        .collect(),
                    covariance: (0..q * q)
                        .map(|ij| {
                            let (i, j) = (ij / q, ij % q);
                            s.scales[k] * leaf.covariance[ij] * sc[i] * sc[j]
                        })
                        .collect(),
                }
            })
            .collect())
    }
}
