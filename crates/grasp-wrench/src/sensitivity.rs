//! Friction sensitivity `Sⁿ_{a,b}` (A Def. 3.1) and the score `Φⁿ_{a,b,µ} = Qµ / Sⁿ_{a,b}`.

use crate::{Evaluator, Grasp, QualityParams, WrenchError};
use serde::{Deserialize, Serialize};

/// The friction interval `[a, b]` and its number of sub-intervals `n`.
/// `Default` is the paper's `S²⁰_{0.2,1.0}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SensitivityParams {
    /// Lower friction bound `a ≥ 0`.
    pub a: f64,
    /// Upper friction bound `b > a`.
    pub b: f64,
    /// Number of sub-intervals `n ≥ 1`.
    pub n: usize,
}

impl Default for SensitivityParams {
    fn default() -> Self {
        Self {
            a: 0.2,
            b: 1.0,
            n: 20,
        }
    }
}

impl SensitivityParams {
    /// Checks `0 ≤ a < b`, both finite, and `n ≥ 1`.
    pub fn validate(&self) -> Result<(), WrenchError> {
        if !(self.a.is_finite()
            && self.b.is_finite()
            && self.a >= 0.0
            && self.a < self.b
            && self.n >= 1)
        {
            return Err(WrenchError::InvalidInterval {
                a: self.a,
                b: self.b,
                n: self.n,
            });
        }
        Ok(())
    }

    /// The grid point `x_i = a + i·δ`, `δ = (b − a)/n`.
    pub fn x(&self, i: usize) -> f64 {
        self.a + i as f64 * (self.b - self.a) / self.n as f64
    }
}

/// `Φ = Qµ / S`, with `Φ = 0` when `Qµ = 0` and `Φ = +∞` when `Qµ > 0` but `S = 0` (quality that
/// does not change with friction at all).
pub fn phi(q: f64, s: f64) -> f64 {
    if q <= 0.0 {
        0.0
    } else if s <= 0.0 {
        f64::INFINITY
    } else {
        q / s
    }
}

/// `Sⁿ_{a,b}(g)` (allocates an [`Evaluator`]; use [`Evaluator::sensitivity`] in loops).
pub fn sensitivity(
    grasp: &Grasp,
    params: &QualityParams,
    sp: &SensitivityParams,
) -> Result<f64, WrenchError> {
    Evaluator::new().sensitivity(grasp, params, sp)
}

impl Evaluator {
    /// `Sⁿ_{a,b}(g)` (A Def. 3.1); `params.mu` is ignored, `edges` and `torque_scale` are used.
    ///
    /// The definition's sum telescopes: `Σ_{i=m₀}^{n−1} k_i = (Q_{x_n} − Q_{x_{m₀}})/δ`, so
    /// `S = (Q_b − Q_{x_{m₀}}) / (δ (n − m₀))`. `Qµ` is non-decreasing in µ (the cone at µ lies
    /// in the cone at µ' > µ), so `m₀` — the first grid point with `Q ≠ 0` — is found by
    /// bisection. The value is the definition's; [`Evaluator::sensitivity_naive`] evaluates it
    /// literally and the tests check both agree.
    pub fn sensitivity(
        &mut self,
        grasp: &Grasp,
        params: &QualityParams,
        sp: &SensitivityParams,
    ) -> Result<f64, WrenchError> {
        sp.validate()?;
        let n = sp.n;
        let mut qp = *params;
        let mut q_at = |this: &mut Self, i: usize| -> Result<f64, WrenchError> {
            qp.mu = sp.x(i);
            this.q(grasp, &qp)
        };
        // Smallest i in 0..n with Q(x_i) > 0, if any.
        let q_last = q_at(self, n - 1)?;
        if q_last <= 0.0 {
            return Ok(0.0);
        }
        let (mut lo, mut hi) = (0usize, n - 1); // Q(x_hi) > 0
        let mut q_hi = q_last;
        let q0 = if hi == 0 { q_hi } else { q_at(self, 0)? };
        if q0 > 0.0 {
            hi = 0;
            q_hi = q0;
        } else {
            // Invariant: Q(x_lo) = 0 < Q(x_hi).
            while hi - lo > 1 {
                let mid = (lo + hi) / 2;
                let qm = q_at(self, mid)?;
                if qm > 0.0 {
                    hi = mid;
                    q_hi = qm;
                } else {
                    lo = mid;
                }
            }
        }
        let m0 = hi;
        let q_b = q_at(self, n)?;
        let delta = (sp.b - sp.a) / n as f64;
        Ok((q_b - q_hi) / (delta * (n - m0) as f64))
    }

    /// The literal Def. 3.1: all `n + 1` qualities, then the average slope from `m₀`.
    pub fn sensitivity_naive(
        &mut self,
        grasp: &Grasp,
        params: &QualityParams,
        sp: &SensitivityParams,
    ) -> Result<f64, WrenchError> {
        sp.validate()?;
        let mut qp = *params;
        let mut qs = Vec::with_capacity(sp.n + 1);
        for i in 0..=sp.n {
            qp.mu = sp.x(i);
            qs.push(self.q(grasp, &qp)?);
        }
        let delta = (sp.b - sp.a) / sp.n as f64;
        let Some(m0) = (0..sp.n).find(|&i| qs[i] != 0.0) else {
            return Ok(0.0);
        };
        let sum: f64 = (m0..sp.n).map(|i| (qs[i + 1] - qs[i]) / delta).sum();
        Ok(sum / (sp.n - m0) as f64)
    }

    /// `(Qµ, Sⁿ_{a,b}, Φ)` in one call.
    pub fn phi(
        &mut self,
        grasp: &Grasp,
        params: &QualityParams,
        sp: &SensitivityParams,
    ) -> Result<(f64, f64, f64), WrenchError> {
        let q = self.q(grasp, params)?;
        let s = self.sensitivity(grasp, params, sp)?;
        Ok((q, s, phi(q, s)))
    }
}
