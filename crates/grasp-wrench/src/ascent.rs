//! Fixed-step gradient ascent on surface coordinates and Alg. 1 (A §3.3): synthesis of stable
//! grasps at low friction by annealing a "virtual" friction coefficient.

use crate::surface::ParametricSurface;
use crate::{Contact, Evaluator, Grasp, QualityParams, SensitivityParams, WrenchError, phi};
use serde::{Deserialize, Serialize};

/// The grasp with contacts at coordinates `coords` on `surface` and the surface's centre of
/// mass.
pub fn grasp_at<S: ParametricSurface + ?Sized>(surface: &S, coords: &[[f64; 2]]) -> Grasp {
    let contacts = coords
        .iter()
        .map(|&uv| {
            let (p, n) = surface.eval(uv);
            Contact::new(p, n)
        })
        .collect();
    Grasp::new(contacts, surface.centre_of_mass())
}

/// Fixed-step gradient ascent: `x ← x + δ ∇F(x)`, `M` times, the gradient by central
/// differences of step `h`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AscentParams {
    /// Step size `δ`.
    pub step: f64,
    /// Number of steps `M`.
    pub steps: usize,
    /// Finite-difference step `h` in coordinate units.
    pub fd_step: f64,
}

impl Default for AscentParams {
    fn default() -> Self {
        Self {
            step: 0.05,
            steps: 40,
            fd_step: 1e-4,
        }
    }
}

impl AscentParams {
    fn validate(&self) -> Result<(), WrenchError> {
        if !(self.step.is_finite() && self.step > 0.0) {
            return Err(WrenchError::InvalidParameter {
                name: "step",
                value: self.step.to_string(),
                reason: "must be finite and > 0",
            });
        }
        if !(self.fd_step.is_finite() && self.fd_step > 0.0) {
            return Err(WrenchError::InvalidParameter {
                name: "fd_step",
                value: self.fd_step.to_string(),
                reason: "must be finite and > 0",
            });
        }
        Ok(())
    }
}

/// Runs fixed-step gradient ascent of `objective` over the coordinates of `coords` in place and
/// returns the objective after the last step. Non-finite objective values stop the ascent.
pub fn gradient_ascent<S, F>(
    surface: &S,
    coords: &mut [[f64; 2]],
    params: &AscentParams,
    mut objective: F,
) -> Result<f64, WrenchError>
where
    S: ParametricSurface + ?Sized,
    F: FnMut(&Grasp) -> Result<f64, WrenchError>,
{
    params.validate()?;
    let m = coords.len();
    let mut grad = vec![[0.0f64; 2]; m];
    let mut probe = coords.to_vec();
    for _ in 0..params.steps {
        for i in 0..m {
            for k in 0..2 {
                let orig = coords[i][k];
                probe[i][k] = orig + params.fd_step;
                let fp = objective(&grasp_at(surface, &wrap_all(surface, &probe)))?;
                probe[i][k] = orig - params.fd_step;
                let fm = objective(&grasp_at(surface, &wrap_all(surface, &probe)))?;
                probe[i][k] = orig;
                grad[i][k] = (fp - fm) / (2.0 * params.fd_step);
            }
        }
        if grad.iter().flatten().any(|g| !g.is_finite()) {
            break;
        }
        for i in 0..m {
            let uv = [
                coords[i][0] + params.step * grad[i][0],
                coords[i][1] + params.step * grad[i][1],
            ];
            coords[i] = surface.wrap(uv);
            probe[i] = coords[i];
        }
    }
    objective(&grasp_at(surface, coords))
}

fn wrap_all<S: ParametricSurface + ?Sized>(surface: &S, c: &[[f64; 2]]) -> Vec<[f64; 2]> {
    c.iter().map(|&uv| surface.wrap(uv)).collect()
}

/// Fixed-step gradient ascent of `F_µ = Q̃µ` over the contact coordinates (A §3.3), in place;
/// returns `Q̃µ` after the last step.
///
/// The central differences are taken on the *active facet* — the hull facet attaining
/// `min_j λ_j` at the current grasp: each probe moves one coordinate by ±h, rebuilds the wrench
/// space and recomputes the offset of the hyperplane through that facet's (moved) six vertices.
/// Wherever `Q̃µ` is differentiable (the active facet does not change within ±h) this is
/// exactly the finite difference of `Q̃µ`; it costs at most one hull per step instead of 4m, and
/// none where the last step's hull, carried along, certifies the new value and active facet
/// ([`Evaluator::q_signed_active_carried`]; the same path as with a hull at every step, which
/// [`Evaluator::set_hull_carrying`] restores). Coordinates
/// of contacts with no vertex in the active facet have zero derivative. Flat wrench sets fall
/// back to plain finite differences of `Q̃µ`.
///
/// Where the minimum face is not a simplex (it holds all edges of a contact's cone, as most
/// faces that ascents converge to do), the active facet is the face's simplex in the placing
/// triangulation of the wrenches in index order, and its normal is computed from its six
/// points alone, so the path does not depend on how the hull was built (the full hull, the
/// nearest-facet-first hull or the shadow of the visible facets give the same path to rounding).
pub fn ascend_signed_quality<S: ParametricSurface + ?Sized>(
    surface: &S,
    coords: &mut [[f64; 2]],
    params: &AscentParams,
    qp: &QualityParams,
    eval: &mut Evaluator,
) -> Result<f64, WrenchError> {
    params.validate()?;
    qp.validate()?;
    // Nothing carried in from whatever the evaluator did before: the path is a function of
    // this call's arguments alone (the carried hull is exact either way, but its rounding is
    // not the hull's bit for bit, and a worker's previous task must not matter).
    eval.forget_carried_hull();
    let m = coords.len();
    let per_contact = qp.wrenches_per_contact();
    let mut grad = vec![[0.0f64; 2]; m];
    let mut probe = coords.to_vec();
    for _ in 0..params.steps {
        let base = grasp_at(surface, coords);
        let (_, active) = eval.q_signed_active_carried(&base, qp)?;
        for i in 0..m {
            let involved = active
                .map(|a| a.verts.iter().any(|&v| v as usize / per_contact == i))
                .unwrap_or(true);
            for k in 0..2 {
                if !involved {
                    grad[i][k] = 0.0;
                    continue;
                }
                let orig = coords[i][k];
                let mut val = [0.0; 2];
                for (s, sign) in [1.0, -1.0].into_iter().enumerate() {
                    probe[i][k] = orig + sign * params.fd_step;
                    let mut g = base.clone();
                    let (p, n) = surface.eval(surface.wrap(probe[i]));
                    g.contacts[i] = crate::Contact::new(p, n);
                    val[s] = match active {
                        Some(a) => match a.offset_in(eval.build_wrenches(&g, qp)?) {
                            Some(v) => v,
                            None => eval.q_signed(&g, qp)?,
                        },
                        None => eval.q_signed(&g, qp)?,
                    };
                }
                probe[i][k] = orig;
                grad[i][k] = (val[0] - val[1]) / (2.0 * params.fd_step);
            }
        }
        if grad.iter().flatten().any(|g| !g.is_finite()) {
            break;
        }
        for i in 0..m {
            coords[i] = surface.wrap([
                coords[i][0] + params.step * grad[i][0],
                coords[i][1] + params.step * grad[i][1],
            ]);
            probe[i] = coords[i];
        }
    }
    eval.q_signed(&grasp_at(surface, coords), qp)
}

/// Parameters of Alg. 1. `Default` is A-fig10's setting: µ from 1 to 0.2 in N = 50 rounds of
/// M = 40 steps of size δ = 0.05.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LowFrictionParams {
    /// Virtual friction at the start, `µ_start`.
    pub mu_start: f64,
    /// Target friction `µ_end` (0 < µ_end < µ_start).
    pub mu_end: f64,
    /// Number of rounds `N`.
    pub rounds: usize,
    /// The ascent of each round (δ, M, finite-difference step).
    pub ascent: AscentParams,
    /// Cone edges.
    pub edges: usize,
    /// Torque scale.
    pub torque_scale: f64,
}

impl Default for LowFrictionParams {
    fn default() -> Self {
        Self {
            mu_start: 1.0,
            mu_end: 0.2,
            rounds: 50,
            ascent: AscentParams::default(),
            edges: 8,
            torque_scale: 1.0,
        }
    }
}

/// Alg. 1: for `i in 0..N`, `µ = µ_start − i/(N−1)·(µ_start − µ_end)`, then `M` ascent steps
/// on `F_µ = Q̃µ`. Returns `Q̃` at `µ_end` of the final grasp; `coords` hold its contacts.
pub fn synthesize_low_friction<S: ParametricSurface + ?Sized>(
    surface: &S,
    coords: &mut [[f64; 2]],
    params: &LowFrictionParams,
    eval: &mut Evaluator,
) -> Result<f64, WrenchError> {
    if !(params.mu_end > 0.0 && params.mu_start > params.mu_end && params.mu_start.is_finite()) {
        return Err(WrenchError::InvalidFriction { mu: params.mu_end });
    }
    if params.rounds == 0 {
        return Err(WrenchError::InvalidParameter {
            name: "rounds",
            value: "0".into(),
            reason: "must be ≥ 1",
        });
    }
    for i in 0..params.rounds {
        let t = if params.rounds == 1 {
            1.0
        } else {
            i as f64 / (params.rounds - 1) as f64
        };
        let mu = params.mu_start - t * (params.mu_start - params.mu_end);
        let qp = QualityParams {
            mu,
            edges: params.edges,
            torque_scale: params.torque_scale,
        };
        ascend_signed_quality(surface, coords, &params.ascent, &qp, eval)?;
    }
    let qp = QualityParams {
        mu: params.mu_end,
        edges: params.edges,
        torque_scale: params.torque_scale,
    };
    eval.q_signed(&grasp_at(surface, coords), &qp)
}

/// The objective of A §4.4: `Φⁿ_{a,b,µ}` of the grasp, with `Φ = Q/10⁻⁹` where `S = 0 < Q` so
/// that the ascent sees a finite number.
pub fn phi_objective(
    eval: &mut Evaluator,
    grasp: &Grasp,
    qp: &QualityParams,
    sp: &SensitivityParams,
) -> Result<f64, WrenchError> {
    let q = eval.q(grasp, qp)?;
    if q <= 0.0 {
        return Ok(0.0);
    }
    let s = eval.sensitivity(grasp, qp, sp)?;
    let f = phi(q, s);
    Ok(if f.is_finite() { f } else { q / 1e-9 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::task_rng;
    use crate::surface::{StarSurface, sample_uniform};

    /// Carrying the hull from step to step changes nothing: Alg. 1 (A-fig10's setting, fewer
    /// rounds) and the plain ascent take the same path to 1e-12 with and without it, on both of
    /// A-fig10's surfaces — and the carried hull answers most steps.
    #[test]
    fn carried_hull_gives_the_same_ascent_path() {
        let alg1 = LowFrictionParams {
            rounds: 12,
            ..Default::default()
        };
        let plain = AscentParams {
            steps: 150,
            ..Default::default()
        };
        let q_end = QualityParams::with_mu(0.2);
        let mut carried = Evaluator::new();
        let mut built = Evaluator::new();
        built.set_hull_carrying(false);
        let mut worst = 0.0f64;
        for (si, s) in [StarSurface::bottle(), StarSurface::rounded_box()]
            .iter()
            .enumerate()
        {
            let mut rng = task_rng(29, si as u64);
            for _ in 0..6 {
                let start = sample_uniform(s, &mut rng, 3);
                let (mut a, mut b) = (start.clone(), start.clone());
                let qa = synthesize_low_friction(s, &mut a, &alg1, &mut carried).unwrap();
                let qb = synthesize_low_friction(s, &mut b, &alg1, &mut built).unwrap();
                let (mut c, mut d) = (start.clone(), start);
                let qc = ascend_signed_quality(s, &mut c, &plain, &q_end, &mut carried).unwrap();
                let qd = ascend_signed_quality(s, &mut d, &plain, &q_end, &mut built).unwrap();
                for (x, y) in a.iter().zip(&b).chain(c.iter().zip(&d)) {
                    worst = worst.max((x[0] - y[0]).abs()).max((x[1] - y[1]).abs());
                }
                worst = worst.max((qa - qb).abs()).max((qc - qd).abs());
            }
        }
        assert!(worst <= 1e-12, "paths differ by {worst:e}");
        let (held, failed) = carried.carried_counts();
        eprintln!("carried hull: {held} steps certified, {failed} rebuilt");
        assert!(
            held > 2 * failed,
            "the carried hull answered only {held} of {} steps",
            held + failed
        );
        assert_eq!(built.carried_counts(), (0, 0));
    }
}
