//! Carrying a hull from one wrench set to the next, slightly moved, one — the ascent's steps
//! ([`crate::Evaluator::q_signed_active_carried`]).
//!
//! An ascent step moves the contacts a little, and with them every wrench. What is carried is
//! the *complex* of the last hull (or of the partial hull at which the nearest-facet-first
//! construction stopped): the facets' vertex index sets and, for each simplex, a unit direction
//! `n_j` (its last known normal). On the moved wrenches the same simplices give an exact
//! certificate of `Q̃µ` and its facet without building a hull:
//!
//! * **Every ray from the origin meets the complex.** When it was taken the complex was the
//!   boundary of a convex polytope with the origin strictly inside, so its radial projection onto
//!   the unit sphere has degree 1. For any unit `n`, every point `x` of a simplex has
//!   `‖x‖ ≥ ⟨n, x⟩ ≥ min_i ⟨n, p_i⟩` over its vertices. If for every simplex some unit `n`
//!   (its carried direction `n_j`, else its new hyperplane's normal) keeps that minimum
//!   positive both before and after the move, moving each wrench along the segment to its new
//!   place takes no point of the complex through the origin (`⟨n, x⟩` stays positive on the
//!   way), the degree stays 1, and the radial map of the moved complex is onto.
//! * **Lower bound.** Every point of moved simplex `j` has norm at least `b_j = min_i ⟨n, p_i'⟩`,
//!   and at least the distance of its hyperplane from the origin. The ray in any direction meets some moved
//!   simplex at such a point, a convex combination of wrenches; rays in opposite directions put
//!   the origin inside the hull too. So the ball of radius `min_j b_j` lies in the hull:
//!   `Q̃µ ≥ min_j b_j`.
//! * **Upper bound.** The nearest moved simplex's hyperplane, if no wrench lies beyond it,
//!   supports the hull: `Q̃µ` is at most its offset. When every other simplex's bound reaches
//!   that offset (or the simplex lies on the same hyperplane: a non-simplicial face), the two
//!   bounds meet and that simplex attains `Q̃µ`.
//!
//! The cheap bound (six dot products) settles the simplices far from the minimum; the others
//! get their hyperplane solved (`P·x = 1`, `P` the simplex's vertices as rows: distance
//! `1/‖x‖`, with pivots above `1e-9·scale` and a `1e-6` relative allowance for its rounding),
//! and its normal becomes their `n_j`, so a complex is carried over many steps. Any failed
//! check (a simplex that could have passed the origin, a wrench beyond the nearest simplex, a
//! tie within that allowance between simplices on different hyperplanes, another number of
//! wrenches) makes the certificate answer `None`, and the caller builds the hull as before.

use crate::closure::dot6;
use crate::hull::{MAX_DIM, Pt};
use crate::quality::ActiveFacet;

/// Relative allowance for the rounding of a hyperplane distance solved by [`hyperplane_distance`].
const SOLVE_SLACK: f64 = 1e-6;

/// The carried complex.
#[derive(Debug, Clone, Default)]
pub(crate) struct CarriedHull {
    /// The wrenches at the last certification (or when taken; empty: nothing carried): the
    /// start of the next move.
    points: Vec<Pt>,
    /// Vertex indices of each simplex.
    verts: Vec<[u16; MAX_DIM]>,
    /// A unit direction per simplex (its last known normal) for the cheap bound.
    normal: Vec<Pt>,
    /// The simplex that attained the minimum last time (checked first).
    nearest: usize,
    /// Scratch: each simplex's bound, and its hyperplane distance once solved (NaN: not yet).
    bound: Vec<f64>,
    solved: Vec<f64>,
    /// Certifications that held and that failed (for tests and profiles).
    held: u64,
    failed: u64,
}

/// Solves `P·x = 1` for the 6×6 matrix whose rows are the points `verts` of `pts`, by Gaussian
/// elimination with partial pivoting: the hyperplane through them is `⟨x, y⟩ = 1`, at distance
/// `1/‖x‖` from the origin. `None` when a pivot falls to `1e-9·scale` or below (a flat or
/// nearly flat simplex, or one whose hyperplane passes near the origin). Written out rather than
/// nalgebra's `Matrix6::lu`: the same elimination, and the ascent bench ran 4–12 % slower with
/// it (this solve is about a tenth of A-fig10's time).
fn hyperplane_distance(pts: &[Pt], verts: &[u16; MAX_DIM], scale: f64) -> Option<(f64, Pt)> {
    let mut a = [[0.0f64; MAX_DIM + 1]; MAX_DIM];
    for (row, &v) in a.iter_mut().zip(verts) {
        let p = pts.get(v as usize)?;
        row[..MAX_DIM].copy_from_slice(p);
        row[MAX_DIM] = 1.0;
    }
    let floor = 1e-9 * scale;
    for c in 0..MAX_DIM {
        let mut piv = c;
        for r in c + 1..MAX_DIM {
            if a[r][c].abs() > a[piv][c].abs() {
                piv = r;
            }
        }
        if !(a[piv][c].abs() > floor) {
            return None;
        }
        a.swap(piv, c);
        let inv = 1.0 / a[c][c];
        let pivot_row = a[c];
        for r in c + 1..MAX_DIM {
            let f = a[r][c] * inv;
            // The whole row (fixed length, unrolled): the columns before `c` are never read
            // again.
            for k in 0..=MAX_DIM {
                a[r][k] -= f * pivot_row[k];
            }
        }
    }
    let mut x = [0.0; MAX_DIM];
    for c in (0..MAX_DIM).rev() {
        let mut s = a[c][MAX_DIM];
        for k in c + 1..MAX_DIM {
            s -= a[c][k] * x[k];
        }
        x[c] = s / a[c][c];
    }
    let d = 1.0 / dot6(&x, &x).sqrt();
    d.is_finite().then_some((d, x))
}

impl CarriedHull {
    /// Forgets the carried complex.
    pub(crate) fn clear(&mut self) {
        self.points.clear();
        self.verts.clear();
        self.normal.clear();
    }

    /// How many certifications held and how many failed.
    pub(crate) fn counts(&self) -> (u64, u64) {
        (self.held, self.failed)
    }

    /// Takes the complex `facets` (vertex indices, unit normal and offset of each facet of a hull
    /// of `pts`, or of the partial hull an early stop left, with the origin strictly inside:
    /// every offset positive) for the next certification. Nothing is carried when the dimension
    /// is not six or an offset is not positive.
    pub(crate) fn take<'a>(
        &mut self,
        facets: impl Iterator<Item = (&'a [u16], &'a Pt, f64)>,
        pts: &[Pt],
    ) {
        self.clear();
        let mut nearest = (f64::INFINITY, 0);
        for (s, n, offset) in facets {
            if s.len() != MAX_DIM || !(offset > 0.0) {
                self.clear();
                return;
            }
            let mut v = [0u16; MAX_DIM];
            v.copy_from_slice(s);
            // The homotopy starts here: every simplex's bound positive on these wrenches (the
            // hull may have been built on a joggled copy).
            if !v
                .iter()
                .all(|&i| pts.get(i as usize).is_some_and(|p| dot6(n, p) > 0.0))
            {
                self.clear();
                return;
            }
            if offset < nearest.0 {
                nearest = (offset, self.verts.len());
            }
            self.verts.push(v);
            self.normal.push(*n);
        }
        if self.verts.len() > MAX_DIM {
            self.points.extend_from_slice(pts);
            self.nearest = nearest.1;
        } else {
            self.clear();
        }
    }

    /// `Q̃µ` of `pts` and the facet attaining it, certified on the carried complex (see the
    /// module documentation), or `None`. On success the complex is carried on to `pts`; on
    /// failure it is dropped (a failed pass may have updated some directions without checking
    /// them against the start of the move, so it proves nothing any more; the caller takes a
    /// new one after building a hull). `tol` is the smallest positive `Q̃µ` (`REL_TOL·scale`).
    pub(crate) fn certify(
        &mut self,
        pts: &[Pt],
        scale: f64,
        tol: f64,
    ) -> Option<(f64, ActiveFacet)> {
        if self.points.is_empty() {
            return None;
        }
        let out = self.certify_inner(pts, scale, tol);
        if out.is_some() {
            self.held += 1;
        } else {
            self.failed += 1;
            self.clear();
        }
        out
    }

    /// The hyperplane of simplex `j` from its vertices, as the hull computes it (offset: the
    /// vertices' mean), oriented away from the origin; `None` unless its offset exceeds `tol`.
    /// Its points then all have norm at least the offset, which becomes its bound.
    fn plane(&mut self, pts: &[Pt], j: usize, scale: f64, tol: f64) -> Option<(Pt, f64)> {
        let verts = self.verts[j];
        let (d, x) = hyperplane_distance(pts, &verts, scale)?;
        // `x/‖x‖` is the normal to rounding: it picks the orientation and the starting axis.
        let guess = ActiveFacet {
            verts,
            normal: x.map(|v| v * d),
        };
        let normal = guess.normal_in_points(pts, scale, 2)?;
        let offset = verts
            .iter()
            .map(|&v| dot6(&normal, &pts[v as usize]))
            .sum::<f64>()
            / MAX_DIM as f64;
        if !(offset > tol) || (offset - d).abs() > SOLVE_SLACK * d {
            return None;
        }
        self.bound[j] = offset - 1e-10 * scale;
        self.normal[j] = normal;
        Some((normal, offset))
    }

    fn certify_inner(&mut self, pts: &[Pt], scale: f64, tol: f64) -> Option<(f64, ActiveFacet)> {
        if self.points.len() != pts.len() || !(scale > 0.0) {
            return None;
        }
        self.solved.clear();
        self.solved.resize(self.verts.len(), f64::NAN);
        // The cheap bounds. Where a simplex's direction does not keep its moved vertices
        // positive, its new hyperplane's normal may (it must keep the old vertices positive as
        // well); otherwise the simplex could have passed the origin, which ends the certificate.
        // (Rounding of six products: an absolute 1e-14·scale.)
        let slack = 1e-14 * scale;
        let min_along = |n: &Pt, v: &[u16; MAX_DIM], p: &[Pt]| {
            v.iter()
                .map(|&i| dot6(n, &p[i as usize]))
                .fold(f64::INFINITY, f64::min)
                - slack
        };
        self.bound.clear();
        for j in 0..self.verts.len() {
            let v = &self.verts[j];
            let lb = min_along(&self.normal[j], v, pts);
            if lb > 0.0 {
                self.bound.push(lb);
                continue;
            }
            let (d, x) = hyperplane_distance(pts, v, scale)?;
            let n = x.map(|c| c * d);
            if !(min_along(&n, v, &self.points) > 0.0) {
                return None;
            }
            self.solved[j] = d;
            self.normal[j] = n;
            self.bound.push(d * (1.0 - SOLVE_SLACK));
        }
        // The nearest simplex: last time's first. Every simplex whose bound does not reach its
        // offset is then either on its hyperplane (a non-simplicial face: a few dot products),
        // or gets its own hyperplane solved. Pass 1 against last time's nearest; if some
        // simplex is nearer, pass 2 against the nearest found (no simplex is solved twice).
        let band = 1e-10 * scale;
        let mut jstar = self.nearest.min(self.verts.len() - 1);
        let (mut normal, mut offset) = self.plane(pts, jstar, scale, tol)?;
        for pass in 0..2 {
            let mut nearer: Option<(f64, usize)> = None;
            for j in 0..self.verts.len() {
                if j == jstar || self.bound[j] >= offset {
                    continue;
                }
                let same = self.verts[j]
                    .iter()
                    .all(|&v| (dot6(&normal, &pts[v as usize]) - offset).abs() <= band);
                if same {
                    // Every point of it then has norm at least `offset − band`.
                    self.bound[j] = offset - band;
                    self.normal[j] = normal;
                    continue;
                }
                let d = match self.solved[j] {
                    d if d.is_finite() => d,
                    _ => {
                        let (d, x) = hyperplane_distance(pts, &self.verts[j], scale)?;
                        self.solved[j] = d;
                        let lb = d * (1.0 - SOLVE_SLACK);
                        if lb > self.bound[j] {
                            self.bound[j] = lb;
                            self.normal[j] = x.map(|v| v * d);
                        }
                        d
                    }
                };
                if self.bound[j] >= offset {
                    continue;
                }
                // Nearer, or a tie within the allowance on another hyperplane (refused).
                if d >= offset || pass == 1 {
                    return None;
                }
                if nearer.is_none_or(|(dn, _)| d < dn) {
                    nearer = Some((d, j));
                }
            }
            match nearer {
                None => break,
                Some((_, j)) => {
                    jstar = j;
                    (normal, offset) = self.plane(pts, jstar, scale, tol)?;
                }
            }
        }
        let verts = self.verts[jstar];
        // Upper bound: no wrench beyond it (the hull's own tolerance for "on the facet").
        let eps = 1e-12 * MAX_DIM as f64 * scale;
        if pts.iter().any(|p| dot6(&normal, p) > offset + eps) {
            return None;
        }
        self.nearest = jstar;
        self.points.copy_from_slice(pts);
        Some((offset, ActiveFacet { verts, normal }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::{sample_generic, task_rng};
    use crate::{Contact, Evaluator, QualityParams};
    use rand::Rng;

    /// Random walks of force-closed D(2) grasps with moves from tiny to large (the complex's
    /// nearest facet changes, simplices flip, the origin leaves the hull): the carried answer is
    /// always the hull's — the same value to 1e-12·scale and the same facet — and the small moves
    /// are mostly certified without a hull.
    #[test]
    fn carried_answers_equal_the_hull_on_random_walks() {
        let mut rng = task_rng(71, 0);
        let p = QualityParams::with_mu(0.6);
        let mut carried = Evaluator::new();
        let mut built = Evaluator::new();
        let mut compared = 0;
        for walk in 0..60 {
            let mut g = loop {
                let g = sample_generic(&mut rng, 3, 2.0);
                if built.q(&g, &p).unwrap() > 0.0 {
                    break g;
                }
            };
            let size = [1e-4, 1e-3, 1e-2, 0.05, 0.3][walk % 5];
            for _ in 0..40 {
                for c in g.contacts.iter_mut() {
                    let dp: [f64; 3] = std::array::from_fn(|_| rng.random_range(-size..size));
                    let dn: [f64; 3] = std::array::from_fn(|_| rng.random_range(-size..size));
                    let pos = c.position + crate::Vector3::from(dp);
                    let n = (c.normal + crate::Vector3::from(dn)).normalize();
                    *c = Contact::new(pos, n);
                }
                let (qa, fa) = carried.q_signed_active_carried(&g, &p).unwrap();
                let (qb, fb) = built.q_signed_active(&g, &p).unwrap();
                let scale = built.wrench_space().scale();
                assert!(
                    (qa - qb).abs() <= 1e-12 * scale,
                    "walk {walk}: carried {qa} against the hull's {qb}"
                );
                if qb > 1e-9 * scale {
                    assert_eq!(fa.map(|f| f.verts), fb.map(|f| f.verts), "walk {walk}");
                }
                compared += 1;
            }
        }
        let (held, failed) = carried.carried_counts();
        eprintln!("random walks: {held} certified, {failed} rebuilt of {compared}");
        assert_eq!(compared, 2400);
        assert!(held > 300 && failed > 50, "held {held}, failed {failed}");
    }

    #[test]
    fn hyperplane_distance_of_the_unit_simplex() {
        // The simplex of the unit vectors: hyperplane Σx = 1, distance 1/√6.
        let mut pts = vec![[0.0; MAX_DIM]; MAX_DIM];
        for (i, p) in pts.iter_mut().enumerate() {
            p[i] = 1.0;
        }
        let verts = [0, 1, 2, 3, 4, 5];
        let (d, x) = hyperplane_distance(&pts, &verts, 1.0).unwrap();
        assert!(x.iter().all(|&v| (v - 1.0).abs() < 1e-15));
        assert!((d - 1.0 / 6f64.sqrt()).abs() < 1e-15);
        // A flat simplex (two equal points) is refused.
        pts[1] = pts[0];
        assert!(hyperplane_distance(&pts, &verts, 1.0).is_none());
    }
}
