//! The force-closure test: is the origin strictly inside, on the boundary of, or outside the
//! convex hull of the wrenches?
//!
//! The expensive part of `Qµ` is the hull. Most random grasps are not force-closed (A-fig2:
//! 97.6 % at µ = 0.5), and for those a separating hyperplane exists; Wolfe's minimum-norm-point
//! algorithm (Wolfe 1976) walks towards the point of the hull nearest the origin and stops as
//! soon as its iterate `x` certifies `min_i ⟨x, w_i⟩ > 0`, i.e. that the hyperplane orthogonal
//! to `x` separates the origin from every wrench. That usually takes a handful of steps. Only
//! when the walk reaches the origin is the hull built, which then also decides "strictly
//! inside" versus "on the boundary".

use crate::hull::{MAX_DIM, Pt};
use serde::{Deserialize, Serialize};

/// Where the origin of wrench space lies relative to the convex hull of the wrenches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForceClosure {
    /// Outside the closed hull: some wrench cannot be resisted.
    Outside,
    /// In the closed hull but not in its interior (within the numerical tolerance): the grasp
    /// is in equilibrium but not force-closed.
    Boundary,
    /// Strictly inside: force closure, `Qµ > 0`.
    Interior,
}

impl ForceClosure {
    /// Strict force closure (`Qµ > 0`).
    pub fn is_force_closed(self) -> bool {
        self == ForceClosure::Interior
    }

    /// The origin is in the closed hull.
    pub fn in_closed_hull(self) -> bool {
        self != ForceClosure::Outside
    }
}

/// What the minimum-norm walk found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MinNorm {
    /// A hyperplane separates the origin from the hull by at least the tolerance.
    Separated,
    /// The origin is within the tolerance of the hull.
    NearOrigin,
    /// Rounding stopped the walk; decide with the hull.
    Unsure,
}

const MAX_CORRAL: usize = MAX_DIM + 1;

#[inline(always)]
pub(crate) fn dot6(a: &Pt, b: &Pt) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]
}

/// Wolfe's minimum-norm-point algorithm with early exit on separation.
///
/// `tol` is a distance in wrench space: the walk reports [`MinNorm::Separated`] only when the
/// certified distance exceeds it, and [`MinNorm::NearOrigin`] when the nearest point is within it.
pub fn min_norm_point(points: &[Pt], tol: f64) -> MinNorm {
    min_norm_point_corral(points, tol, &mut Vec::new(), &mut [0.0; MAX_DIM])
}

/// [`min_norm_point`], also returning the final corral (the affinely independent points whose
/// hull holds the nearest point; around the origin when it is [`MinNorm::NearOrigin`]) and
/// leaving the walk's last iterate in `last`: when the verdict is [`MinNorm::Separated`], every
/// wrench `w` has `⟨last, w⟩ > 0`, so the wrenches' support in the direction `−last` is negative.
pub fn min_norm_point_corral(
    points: &[Pt],
    tol: f64,
    corral: &mut Vec<usize>,
    last: &mut Pt,
) -> MinNorm {
    walk(points, tol, corral, last, true)
}

/// Wolfe's walk run to the nearest point when the origin is separated (no early exit): on
/// [`MinNorm::Separated`], `nearest` is the point of the hull nearest the origin (to rounding: it
/// is the affine minimiser of the final corral, which holds it with positive weights) and
/// `corral` the affinely independent wrenches whose simplex holds it. The other verdicts are as
/// in [`min_norm_point_corral`].
pub(crate) fn nearest_point(
    points: &[Pt],
    tol: f64,
    corral: &mut Vec<usize>,
    nearest: &mut Pt,
) -> MinNorm {
    walk(points, tol, corral, nearest, false)
}

fn walk(
    points: &[Pt],
    tol: f64,
    corral: &mut Vec<usize>,
    last: &mut Pt,
    stop_at_separation: bool,
) -> MinNorm {
    corral.clear();
    if points.is_empty() {
        return MinNorm::Unsure;
    }
    // Start from the wrench nearest the origin.
    let mut s = [0usize; MAX_CORRAL];
    let mut w = [0.0f64; MAX_CORRAL];
    let mut k = 1;
    let mut best = f64::INFINITY;
    for (i, p) in points.iter().enumerate() {
        let n = dot6(p, p);
        if n < best {
            best = n;
            s[0] = i;
        }
    }
    w[0] = 1.0;
    let mut x = points[s[0]];
    let max_sq = points.iter().map(|p| dot6(p, p)).fold(0.0f64, f64::max);
    for _major in 0..200 {
        let xx = dot6(&x, &x);
        if xx.sqrt() <= tol {
            corral.extend_from_slice(&s[..k]);
            return MinNorm::NearOrigin;
        }
        let mut j = 0;
        let mut jmin = f64::INFINITY;
        for (i, p) in points.iter().enumerate() {
            let v = dot6(&x, p);
            if v < jmin {
                jmin = v;
                j = i;
            }
        }
        if stop_at_separation && jmin > tol * xx.sqrt() {
            *last = x;
            return MinNorm::Separated;
        }
        if jmin >= xx - 1e-13 * max_sq {
            if !stop_at_separation && xx.sqrt() > tol && jmin > tol * xx.sqrt() {
                // x is the nearest point, and it separates.
                corral.extend_from_slice(&s[..k]);
                *last = x;
                return MinNorm::Separated;
            }
            // x is (numerically) the nearest point and it is within tol of the origin
            // (otherwise jmin > tol·|x| above would have held).
            return if xx.sqrt() <= tol * 10.0 {
                MinNorm::NearOrigin
            } else {
                MinNorm::Unsure
            };
        }
        if s[..k].contains(&j) || k == MAX_CORRAL {
            return MinNorm::Unsure;
        }
        s[k] = j;
        w[k] = 0.0;
        k += 1;
        // Minor cycles.
        loop {
            let Some(mu) = affine_minimizer(points, &s[..k]) else {
                return MinNorm::Unsure;
            };
            if mu[..k].iter().all(|&m| m > 1e-14) {
                w[..k].copy_from_slice(&mu[..k]);
                break;
            }
            let mut theta = 1.0f64;
            for i in 0..k {
                if mu[i] <= 1e-14 {
                    let den = w[i] - mu[i];
                    if den > 0.0 {
                        theta = theta.min(w[i] / den);
                    }
                }
            }
            for i in 0..k {
                w[i] = (1.0 - theta) * w[i] + theta * mu[i];
            }
            // Drop the points whose weight vanished (at least one does).
            let mut n = 0;
            let mut dropped = false;
            for i in 0..k {
                if w[i] > 1e-14 {
                    s[n] = s[i];
                    w[n] = w[i];
                    n += 1;
                } else {
                    dropped = true;
                }
            }
            if !dropped || n == 0 {
                return MinNorm::Unsure;
            }
            k = n;
            let total: f64 = w[..k].iter().sum();
            for wi in w[..k].iter_mut() {
                *wi /= total;
            }
        }
        x = [0.0; MAX_DIM];
        for i in 0..k {
            let p = &points[s[i]];
            for c in 0..MAX_DIM {
                x[c] += w[i] * p[c];
            }
        }
    }
    MinNorm::Unsure
}

/// The point of the affine hull of `points[s]` nearest the origin, as affine weights.
fn affine_minimizer(points: &[Pt], s: &[usize]) -> Option<[f64; MAX_CORRAL]> {
    let k = s.len();
    let mut mu = [0.0; MAX_CORRAL];
    if k == 1 {
        mu[0] = 1.0;
        return Some(mu);
    }
    let p0 = &points[s[0]];
    let m = k - 1;
    let mut dvec = [[0.0; MAX_DIM]; MAX_DIM];
    for i in 0..m {
        let p = &points[s[i + 1]];
        for c in 0..MAX_DIM {
            dvec[i][c] = p[c] - p0[c];
        }
    }
    // Normal equations G α = −b, solved by Cholesky.
    let mut g = [[0.0; MAX_DIM]; MAX_DIM];
    let mut b = [0.0; MAX_DIM];
    let mut max_diag = 0.0f64;
    for i in 0..m {
        for j in 0..=i {
            let v = dot6(&dvec[i], &dvec[j]);
            g[i][j] = v;
            g[j][i] = v;
        }
        max_diag = max_diag.max(g[i][i]);
        b[i] = -dot6(&dvec[i], p0);
    }
    let mut l = [[0.0; MAX_DIM]; MAX_DIM];
    for i in 0..m {
        for j in 0..=i {
            let mut sum = g[i][j];
            for q in 0..j {
                sum -= l[i][q] * l[j][q];
            }
            if i == j {
                if !(sum > 1e-12 * max_diag) {
                    return None;
                }
                l[i][i] = sum.sqrt();
            } else {
                l[i][j] = sum / l[j][j];
            }
        }
    }
    let mut y = [0.0; MAX_DIM];
    for i in 0..m {
        let mut sum = b[i];
        for q in 0..i {
            sum -= l[i][q] * y[q];
        }
        y[i] = sum / l[i][i];
    }
    let mut alpha = [0.0; MAX_DIM];
    for i in (0..m).rev() {
        let mut sum = y[i];
        for q in i + 1..m {
            sum -= l[q][i] * alpha[q];
        }
        alpha[i] = sum / l[i][i];
    }
    let mut rest = 1.0;
    for i in 0..m {
        mu[i + 1] = alpha[i];
        rest -= alpha[i];
    }
    mu[0] = rest;
    Some(mu)
}
