//! The critical friction coefficient of a grasp: the least µ at which it is force-closed
//! (A §3's stability against µ, A-fig2's curves).
//!
//! Force closure is monotone in µ — the friction cone at µ lies inside the cone at any µ' > µ,
//! so the wrench hull grows with µ — which makes the least µ on a grid a bisection: `log₂ n`
//! verdicts instead of `n`.
//!
//! ```
//! use grasp_wrench::critical::MuGrid;
//! use grasp_wrench::{Evaluator, Grasp, Point3, QualityParams, Vector3};
//!
//! let positions: Vec<Point3> = (0..3)
//!     .map(|i| {
//!         let a = i as f64 * std::f64::consts::TAU / 3.0;
//!         Point3::new(a.cos(), a.sin(), 0.0)
//!     })
//!     .collect();
//! let normals: Vec<Vector3> = positions.iter().map(|p| -p.coords).collect();
//! let grasp = Grasp::from_points(&positions, &normals, Point3::origin());
//! let grid = MuGrid::new(0.01, 1.0).unwrap();
//! let c = Evaluator::new()
//!     .critical_mu(&grasp, &QualityParams::default(), &grid)
//!     .unwrap();
//! // Frictionless, three inward normals in a plane resist nothing out of it.
//! assert!(c.strict.is_some_and(|i| grid.mu(i) > 0.0));
//! ```

use crate::{Evaluator, ForceClosure, Grasp, MAX_MU, QualityParams, WrenchError};

/// Most grid points a [`MuGrid`] may have (a step of 10⁻⁶ over µ ∈ [0, 1]).
pub const MAX_GRID: usize = 1_000_001;

/// The friction grid `µ_i = i · step`, `i = 0 … n − 1`, up to `max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MuGrid {
    step: f64,
    n: usize,
}

impl MuGrid {
    /// The grid `0, step, 2·step, …` up to `max` (its last point is `round(max / step) · step`).
    /// Errors: `step` not finite and positive, `max` not in `[0, MAX_MU]`, more than
    /// [`MAX_GRID`] points.
    pub fn new(step: f64, max: f64) -> Result<Self, WrenchError> {
        if !(step.is_finite() && step > 0.0) {
            return Err(WrenchError::InvalidParameter {
                name: "mu step",
                value: format!("{step}"),
                reason: "must be finite and positive",
            });
        }
        if !(max.is_finite() && (0.0..=MAX_MU).contains(&max)) {
            return Err(WrenchError::InvalidFriction { mu: max });
        }
        let steps = (max / step).round();
        if steps >= MAX_GRID as f64 {
            return Err(WrenchError::InvalidParameter {
                name: "mu grid points (max / step)",
                value: format!("{}", steps + 1.0),
                reason: "at most MAX_GRID (1,000,001) grid points",
            });
        }
        Ok(Self {
            step,
            n: steps as usize + 1,
        })
    }

    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Never true (a grid holds at least µ = 0).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Grid point `i` (`i · step`).
    pub fn mu(&self, i: usize) -> f64 {
        i as f64 * self.step
    }

    /// Index of the grid point nearest to `mu`, clamped to the grid.
    pub fn index(&self, mu: f64) -> usize {
        if !(mu > 0.0) {
            return 0;
        }
        ((mu / self.step).round() as usize).min(self.n - 1)
    }
}

/// The least grid friction at which a grasp holds, as indices into its [`MuGrid`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CriticalMu {
    /// First grid point with the origin in the closed wrench hull (equilibrium, possibly on
    /// the boundary); `None` if not even at the grid's last point.
    pub closed: Option<usize>,
    /// First grid point with strict force closure (`Qµ > 0`); never before `closed`.
    pub strict: Option<usize>,
}

impl Evaluator {
    /// The critical friction coefficients of `grasp` on `grid` (`params.mu` is ignored; its
    /// cone edges and torque scale are used): the least µ with equilibrium and the least with
    /// strict force closure, by bisection over the monotone verdict.
    pub fn critical_mu(
        &mut self,
        grasp: &Grasp,
        params: &QualityParams,
        grid: &MuGrid,
    ) -> Result<CriticalMu, WrenchError> {
        let mut p = *params;
        p.mu = 0.0;
        p.validate()?;
        let mut err = None;
        let mut verdict = |this: &mut Self, i: usize| {
            p.mu = grid.mu(i);
            match this.force_closure(grasp, &p) {
                Ok(v) => v,
                Err(e) => {
                    err.get_or_insert(e);
                    ForceClosure::Outside
                }
            }
        };
        let n = grid.len();
        let closed = first_true(n, 0, |i| verdict(self, i).in_closed_hull());
        let strict = closed.and_then(|c| first_true(n, c, |i| verdict(self, i).is_force_closed()));
        if let Some(e) = err {
            return Err(e);
        }
        Ok(CriticalMu { closed, strict })
    }
}

/// Smallest `i` in `lo..n` with `pred(i)`, for a predicate monotone in `i`; `None` if none.
pub(crate) fn first_true(
    n: usize,
    lo: usize,
    mut pred: impl FnMut(usize) -> bool,
) -> Option<usize> {
    if lo >= n || !pred(n - 1) {
        return None;
    }
    let (mut lo, mut hi) = (lo, n - 1);
    if pred(lo) {
        return Some(lo);
    }
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if pred(mid) { hi = mid } else { lo = mid }
    }
    Some(hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Point3, Vector3};

    #[test]
    fn first_true_finds_the_threshold() {
        for t in 0..10 {
            assert_eq!(first_true(10, 0, |i| i >= t), Some(t));
        }
        assert_eq!(first_true(10, 0, |_| false), None);
        assert_eq!(first_true(10, 4, |i| i >= 2), Some(4));
        assert_eq!(first_true(0, 0, |_| true), None);
    }

    #[test]
    fn grids_refuse_bad_steps() {
        assert!(MuGrid::new(0.0, 1.0).is_err());
        assert!(MuGrid::new(f64::NAN, 1.0).is_err());
        assert!(MuGrid::new(0.1, -1.0).is_err());
        assert!(MuGrid::new(0.1, f64::INFINITY).is_err());
        assert!(MuGrid::new(1e-12, 1.0).is_err());
        let g = MuGrid::new(0.05, 1.0).unwrap();
        assert_eq!(g.len(), 21);
        assert_eq!(g.index(0.5), 10);
        assert_eq!(g.index(7.0), 20);
        assert_eq!(g.index(f64::NAN), 0);
    }

    /// The bisection agrees with a scan of every grid point.
    #[test]
    fn bisection_matches_the_scan() {
        let grid = MuGrid::new(0.02, 1.0).unwrap();
        let p = QualityParams::default();
        let mut ev = Evaluator::new();
        for (k, tilt) in [0.0, 0.2, 0.4, 0.7].iter().enumerate() {
            // Two opposite contacts with tilted normals: closure needs µ ≥ tan(tilt), plus a
            // third to resist the remaining torque.
            let pos = [
                Point3::new(1.0, 0.0, 0.0),
                Point3::new(-1.0, 0.0, 0.0),
                Point3::new(0.0, 1.0, 0.0),
            ];
            let ns = [
                Vector3::new(-1.0, *tilt, 0.0).normalize(),
                Vector3::new(1.0, *tilt, 0.0).normalize(),
                Vector3::new(0.0, -1.0, 0.3 * k as f64).normalize(),
            ];
            let g = Grasp::from_points(&pos, &ns, Point3::origin());
            let c = ev.critical_mu(&g, &p, &grid).unwrap();
            let mut scan = |strict: bool| {
                (0..grid.len()).find(|&i| {
                    let v = ev
                        .force_closure(&g, &QualityParams::with_mu(grid.mu(i)))
                        .unwrap();
                    if strict {
                        v.is_force_closed()
                    } else {
                        v.in_closed_hull()
                    }
                })
            };
            assert_eq!(c.closed, scan(false), "tilt {tilt}");
            assert_eq!(c.strict, scan(true), "tilt {tilt}");
        }
    }
}
