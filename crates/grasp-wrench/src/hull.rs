//! Quickhull (Barber, Dobkin & Huhdanpaa 1996) in up to six dimensions, written for the small,
//! highly structured point sets of grasp wrench spaces.
//!
//! Paper A computes `Qµ` from the facet hyperplanes `⟨x, v_j⟩ ≤ λ_j` that Qhull returns; this
//! module produces the same hyperplanes. It is the beneath–beyond incremental construction
//! with outside sets: each step adds the furthest outside point of some facet, removes the
//! facets it sees and cones the horizon to it. Points within `eps` of a facet's hyperplane are
//! treated as on it (never outside), which keeps coplanar configurations — the `l` edges of one
//! friction cone always span only a 2-D affine plane in R⁶ — consistent, and makes the computed
//! hull differ from the exact one by at most `eps` in every facet offset.
//!
//! All storage lives in a reusable [`HullWorkspace`]: after warm-up a computation does not
//! allocate.

use std::collections::BinaryHeap;

/// Highest dimension supported.
pub const MAX_DIM: usize = 6;
/// A point, of which the first `dim` coordinates are used.
pub type Pt = [f64; MAX_DIM];
const NONE: u32 = u32::MAX;

/// A facet offset ordered so that the max-heap pops the smallest first.
#[derive(Debug, Clone, Copy)]
struct Key(f64);
impl PartialEq for Key {
    fn eq(&self, o: &Self) -> bool {
        self.0.total_cmp(&o.0).is_eq()
    }
}
impl Eq for Key {}
impl PartialOrd for Key {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Key {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        o.0.total_cmp(&self.0)
    }
}

/// Why a hull could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HullError {
    /// The points do not span the space: their affine hull has dimension `rank < dim`.
    Flat {
        /// Dimension of the affine hull.
        rank: usize,
    },
    /// Rounding produced an inconsistent facet structure (never seen on wrench sets; the
    /// caller retries on slightly perturbed points).
    Numerical,
    /// The dimension is outside 2..=6, or there are 65,535 points or more.
    BadInput {
        /// The dimension asked for.
        dim: usize,
        /// The number of points given.
        points: usize,
    },
}

#[derive(Debug, Clone, Copy)]
struct Facet {
    verts: [u16; MAX_DIM],
    neigh: [u32; MAX_DIM],
    normal: Pt,
    offset: f64,
    outside: u32,
    furthest: u32,
    furthest_dist: f64,
    alive: bool,
    visible: bool,
    epoch: u32,
}

/// Reusable storage for hull computations.
#[derive(Debug, Clone, Default)]
pub struct HullWorkspace {
    facets: Vec<Facet>,
    next: Vec<u32>,
    pending: Vec<u32>,
    heap: BinaryHeap<(Key, u32)>,
    early: bool,
    upper: f64,
    upper_normal: Pt,
    /// The direction that certified the last early stop (`Some` iff it stopped early).
    bound_dir: Option<Pt>,
    stop_below: f64,
    forced_eye: u32,
    visible: Vec<u32>,
    stack: Vec<u32>,
    horizon: Vec<(u32, u8, u32)>,
    new_facets: Vec<u32>,
    /// The new facets' ridges through the eye, keyed by their other `d − 2 ≤ 4` vertices.
    ridges: Vec<(u64, u32, u8)>,
    table: Vec<u32>,
    simplex: Vec<usize>,
    seed: Vec<usize>,
    /// Scratch for callers' separation-test corrals.
    pub(crate) corral_scratch: Vec<usize>,
    /// Scratch for the wrenches kept by `outside::min_offset_filtered`.
    pub(crate) kept_scratch: Vec<usize>,
    /// Projection buffers for the nested evaluations of flat (lower-dimensional) sets, reused.
    pub(crate) nested_scratch: Vec<Vec<Pt>>,
    /// Orthonormal basis of the affine hull found by the last initial-simplex search.
    pub(crate) basis: Vec<Pt>,
    /// First point of that affine hull.
    pub(crate) base: Pt,
    interior: Pt,
    /// Shadow mode ([`HullWorkspace::min_offset_outside`]): the last point is the origin with
    /// negative weight.
    shadow: bool,
    /// The points with the origin appended, for shadow mode.
    ext: Vec<Pt>,
    /// The chosen points of [`HullWorkspace::min_offset_outside_among`].
    sub: Vec<Pt>,
    /// The initial simplex search's projected offsets (and how many directions each has had
    /// projected out).
    resid: Vec<(Pt, u8)>,
    epoch: u32,
    dim: usize,
    eps: f64,
    tiny: f64,
}

#[inline(always)]
fn dot<const D: usize>(a: &Pt, b: &Pt) -> f64 {
    let mut s = 0.0;
    for k in 0..D {
        s += a[k] * b[k];
    }
    s
}

#[inline(always)]
fn sub(a: &Pt, b: &Pt) -> Pt {
    let mut r = [0.0; MAX_DIM];
    for k in 0..MAX_DIM {
        r[k] = a[k] - b[k];
    }
    r
}

#[inline(always)]
fn axpy<const D: usize>(r: &mut Pt, s: f64, b: &Pt) {
    for k in 0..D {
        r[k] += s * b[k];
    }
}

impl HullWorkspace {
    /// An empty workspace.
    pub fn new() -> Self {
        Self::default()
    }

    /// Builds the convex hull of `pts` in R^`dim` (`2 ≤ dim ≤ 6`, only the first `dim`
    /// coordinates are read). `scale` is the magnitude of the coordinates; the coplanarity
    /// tolerance is `1e-12·dim·scale`.
    pub fn compute(&mut self, pts: &[Pt], dim: usize, scale: f64) -> Result<(), HullError> {
        self.early = false;
        self.shadow = false;
        self.bound_dir = None;
        self.stop_below = f64::NEG_INFINITY;
        self.run(pts, dim, scale).map(|_| ())
    }

    /// The smallest facet offset without building the whole hull, when the origin is inside.
    ///
    /// Expands the hull nearest-facet-first and stops as soon as the facet nearest the origin
    /// is a facet of the final hull (no point lies beyond it). Once every facet of the partial
    /// hull has a positive offset, the origin is inside it, its nearest facet bounds the final
    /// `min λ_j` from below, and a confirmed nearest facet attains the bound. Returns
    /// `Some(λ)`: when `λ > 0` it is the exact minimum offset of the full hull; when `λ ≤ 0` a
    /// facet of the full hull has offset `λ`, so the origin is not strictly inside (the true
    /// minimum may be lower). After this call [`Self::facets`] describes a partial hull.
    pub fn min_offset_if_inside(
        &mut self,
        pts: &[Pt],
        dim: usize,
        scale: f64,
    ) -> Result<f64, HullError> {
        self.min_offset_above(pts, dim, scale, f64::NEG_INFINITY)
            .map(|(v, _)| v)
    }

    /// Like [`Self::min_offset_if_inside`], but stops as soon as the minimum offset is certainly
    /// `≤ threshold`: every facet examined on the way gives an upper bound (the support of the
    /// points in its normal direction). Returns `(value, exact)`; when `exact` is false, `value`
    /// is an upper bound `≤ threshold` of the minimum offset.
    pub fn min_offset_above(
        &mut self,
        pts: &[Pt],
        dim: usize,
        scale: f64,
        threshold: f64,
    ) -> Result<(f64, bool), HullError> {
        self.upper = f64::INFINITY;
        self.shadow = false;
        self.stop_below = threshold;
        self.bound_dir = None;
        let v = self.min_offset_if_inside_inner(pts, dim, scale)?;
        Ok((v, self.bound_dir.is_none()))
    }

    /// `min_j λ_j` of the hull of `pts` when the origin is strictly outside it (the caller has
    /// separated it, e.g. by the minimum-norm walk), without the facets that face away from it.
    ///
    /// The facets with `λ_j < 0` are exactly those visible from the origin, so the minimum is
    /// over them. This builds, by the same beneath–beyond construction, the hull of the points
    /// together with the origin taken with *negative* weight — in oriented projective terms,
    /// the "shadow" `{t·x : x ∈ hull, t ≥ 1}` that the hull casts away from the origin. Its
    /// facets are the hull's visible facets (same vertices, same hyperplanes) and cone facets
    /// through the origin; the far side of the hull never gets built (on grasp wrench sets
    /// about a third of the facets). The cone facets are discarded at the end, so afterwards
    /// [`Self::facets`] and [`Self::min_facet`] describe the visible facets only.
    ///
    /// Returns [`HullError::Flat`] when the points do not span R^`dim` (the caller then uses
    /// the flat-set definition), and `Ok(None)` when the origin is not outside after all: then
    /// no facet is visible, or the minimum found is not a supporting hyperplane of the points
    /// with the origin beyond it (the construction assumes a separated origin; this check makes
    /// a wrong assumption an answer, not a wrong value).
    pub fn min_offset_outside(
        &mut self,
        pts: &[Pt],
        dim: usize,
        scale: f64,
    ) -> Result<Option<f64>, HullError> {
        self.min_offset_outside_unchecked(pts, dim, scale)?;
        let Some((_, normal, offset)) = self.min_facet() else {
            return Ok(None);
        };
        let support = pts
            .iter()
            .map(|p| (0..dim).map(|k| normal[k] * p[k]).sum::<f64>())
            .fold(f64::NEG_INFINITY, f64::max);
        if !(offset < 0.0 && support <= offset + 10.0 * self.eps) {
            return Ok(None);
        }
        Ok(Some(offset))
    }

    /// The shadow construction of [`Self::min_offset_outside`] without its final check.
    fn min_offset_outside_unchecked(
        &mut self,
        pts: &[Pt],
        dim: usize,
        scale: f64,
    ) -> Result<(), HullError> {
        if !(2..=MAX_DIM).contains(&dim) || pts.len() + 1 >= u16::MAX as usize {
            return Err(HullError::BadInput {
                dim,
                points: pts.len(),
            });
        }
        self.early = false;
        self.shadow = false;
        self.bound_dir = None;
        self.stop_below = f64::NEG_INFINITY;
        // The points themselves must span R^dim (the shadow of a flat set is not its hull).
        let scale = if scale > 0.0 { scale } else { 1.0 };
        self.dim = dim;
        self.seed.clear();
        let rank = match dim {
            2 => self.initial_simplex::<2>(pts, 1e-10 * scale),
            3 => self.initial_simplex::<3>(pts, 1e-10 * scale),
            4 => self.initial_simplex::<4>(pts, 1e-10 * scale),
            5 => self.initial_simplex::<5>(pts, 1e-10 * scale),
            _ => self.initial_simplex::<6>(pts, 1e-10 * scale),
        };
        rank?;
        let mut ext = std::mem::take(&mut self.ext);
        ext.clear();
        ext.extend_from_slice(pts);
        ext.push([0.0; MAX_DIM]);
        self.shadow = true;
        let r = self.run(&ext, dim, scale);
        self.shadow = false;
        self.ext = ext;
        r.map(|_| ())
    }

    /// [`Self::min_offset_outside`] built from the points `among` (indices into `pts`, strictly
    /// increasing) only: the smallest offset among the facets of `conv(pts[among])` visible from
    /// the origin that support *all* of `pts` — each of those is a facet of `conv(pts)`, with the
    /// same vertices and the same hyperplane. The caller chooses `among` so that it holds every
    /// vertex of every facet of `conv(pts)` that could attain the minimum; then the value is
    /// `min_j λ_j` of `conv(pts)`, its hyperplane computed from the same six vertices as the full
    /// construction would (equal to rounding: the normal's orientation step starts from the
    /// construction's own interior point).
    ///
    /// Afterwards [`Self::min_facet`] is that facet, with vertex indices into `pts`; the other
    /// facets of [`Self::facets`] are visible facets of the subset's hull whose offsets are at
    /// least the minimum (not all of them need be facets of `conv(pts)`). `Ok(None)` when no
    /// visible facet of the subset's hull supports all points; [`HullError::Flat`] when the
    /// subset does not span R^`dim`.
    pub fn min_offset_outside_among(
        &mut self,
        pts: &[Pt],
        among: &[usize],
        dim: usize,
        scale: f64,
    ) -> Result<Option<f64>, HullError> {
        if !among.windows(2).all(|w| w[0] < w[1])
            || among.last().is_some_and(|&i| i >= pts.len())
            || pts.len() >= u16::MAX as usize
        {
            return Err(HullError::BadInput {
                dim,
                points: among.len(),
            });
        }
        let mut sub = std::mem::take(&mut self.sub);
        sub.clear();
        sub.extend(among.iter().map(|&i| pts[i]));
        let r = self.min_offset_outside_unchecked(&sub, dim, scale);
        let out = match r {
            Ok(()) => Ok(match dim {
                2 => self.keep_supporting::<2>(pts, &sub, among),
                3 => self.keep_supporting::<3>(pts, &sub, among),
                4 => self.keep_supporting::<4>(pts, &sub, among),
                5 => self.keep_supporting::<5>(pts, &sub, among),
                _ => self.keep_supporting::<6>(pts, &sub, among),
            }),
            Err(e) => Err(e),
        };
        self.sub = sub;
        out
    }

    /// After the shadow of `sub = pts[among]`: discards, smallest offset first, the visible
    /// facets that some point of `pts` lies beyond, until the smallest left supports all of
    /// `pts`; recomputes the hyperplanes near the new minimum from their vertices (as
    /// [`Self::refine_minimum`] does) and renumbers the facets' vertices into `pts`.
    fn keep_supporting<const D: usize>(
        &mut self,
        pts: &[Pt],
        sub: &[Pt],
        among: &[usize],
    ) -> Option<f64> {
        let slack = 10.0 * self.eps;
        let mut dropped = false;
        let found = loop {
            let Some((i, f)) = self
                .facets
                .iter()
                .enumerate()
                .filter(|(_, f)| f.alive)
                .min_by(|a, b| a.1.offset.total_cmp(&b.1.offset))
            else {
                break None;
            };
            let support = pts
                .iter()
                .map(|p| dot::<D>(&f.normal, p))
                .fold(f64::NEG_INFINITY, f64::max);
            if f.offset < 0.0 && support <= f.offset + slack {
                break Some(i);
            }
            self.facets[i].alive = false;
            dropped = true;
        };
        if dropped {
            // The origin (the last point of the shadow's input) has index `sub.len()`; the
            // surviving facets never hold it, so `sub` alone serves their vertices.
            self.refine_minimum::<D>(sub);
        }
        for f in self.facets.iter_mut().filter(|f| f.alive) {
            for v in f.verts.iter_mut().take(D) {
                *v = among[*v as usize] as u16;
            }
        }
        found.map(|_| self.min_offset())
    }

    fn min_offset_if_inside_inner(
        &mut self,
        pts: &[Pt],
        dim: usize,
        scale: f64,
    ) -> Result<f64, HullError> {
        self.early = true;
        match self.run(pts, dim, scale)? {
            Some(v) => Ok(v),
            None => Ok(self.min_offset()),
        }
    }

    fn run(&mut self, pts: &[Pt], dim: usize, scale: f64) -> Result<Option<f64>, HullError> {
        if !(2..=MAX_DIM).contains(&dim)
            || pts.len() >= NONE as usize
            || pts.len() >= u16::MAX as usize
        {
            return Err(HullError::BadInput {
                dim,
                points: pts.len(),
            });
        }
        self.dim = dim;
        let scale = if scale > 0.0 { scale } else { 1.0 };
        self.eps = 1e-12 * dim as f64 * scale;
        self.tiny = 1e-13 * scale;
        self.facets.clear();
        self.pending.clear();
        self.heap.clear();
        self.next.clear();
        self.next.resize(pts.len(), NONE);
        match dim {
            2 => self.compute_d::<2>(pts, scale),
            3 => self.compute_d::<3>(pts, scale),
            4 => self.compute_d::<4>(pts, scale),
            5 => self.compute_d::<5>(pts, scale),
            _ => self.compute_d::<6>(pts, scale),
        }
    }

    fn compute_d<const D: usize>(
        &mut self,
        pts: &[Pt],
        scale: f64,
    ) -> Result<Option<f64>, HullError> {
        self.initial_simplex::<D>(pts, 1e-10 * scale)?;
        self.build_simplex::<D>(pts)?;
        let early = self.expand::<D>(pts)?;
        if self.shadow {
            // Drop the cone facets (through the origin, the last point): what is left are the
            // hull's facets visible from the origin.
            let o = (pts.len() - 1) as u16;
            for f in self.facets.iter_mut() {
                if f.alive && f.verts[..D].contains(&o) {
                    f.alive = false;
                }
            }
        }
        self.refine_minimum::<D>(pts);
        Ok(early.map(|_| self.min_offset()))
    }

    /// Hyperplanes `(normal, offset)` of the facets of the last hull: every point `x` of the
    /// hull satisfies `⟨normal, x⟩ ≤ offset`, `‖normal‖ = 1`. Facets that share a hyperplane
    /// (non-simplicial faces) appear once per simplex, as in Qhull's triangulated output.
    pub fn facets(&self) -> impl Iterator<Item = (&[f64], f64)> + '_ {
        let d = self.dim;
        self.facets
            .iter()
            .filter(|f| f.alive)
            .map(move |f| (&f.normal[..d], f.offset))
    }

    /// The facet of smallest offset of the last hull: its vertex indices (into the input
    /// points), unit normal and offset.
    pub fn min_facet(&self) -> Option<(&[u16], &[f64], f64)> {
        let d = self.dim;
        self.facets
            .iter()
            .filter(|f| f.alive)
            .min_by(|a, b| a.offset.total_cmp(&b.offset))
            .map(|f| (&f.verts[..d], &f.normal[..d], f.offset))
    }

    /// After [`Self::min_offset_above`] stopped early (`exact == false`): the unit direction
    /// whose support certified `min λ ≤ threshold` — the normal of the facet that gave the
    /// returned upper bound. Every point set's `min λ` is at most its support in this
    /// direction, so it is a cheap bound for similar point sets.
    pub fn upper_direction(&self) -> Option<Pt> {
        self.bound_dir
    }

    /// Sets or forgets the direction [`Self::upper_direction`] reports, for callers that
    /// certify a bound without the hull or skip it.
    pub(crate) fn set_bound_direction(&mut self, d: Option<Pt>) {
        self.bound_dir = d;
    }

    /// The vertex indices and unit normals of the (at most) `k` facets of the last hull with the
    /// smallest offsets, smallest first (after an early stop or an exact minimum: of the partial
    /// hull built so far).
    pub fn low_facets(&self, k: usize) -> impl Iterator<Item = ([u16; MAX_DIM], Pt)> + '_ {
        let mut low: Vec<(f64, u32)> = Vec::with_capacity(k + 1);
        for (i, f) in self.facets.iter().enumerate().filter(|(_, f)| f.alive) {
            if low.len() < k || low.last().is_some_and(|l| f.offset < l.0) {
                let at = low.partition_point(|o| o.0 <= f.offset);
                low.insert(at, (f.offset, i as u32));
                low.truncate(k);
            }
        }
        low.into_iter().map(|(_, i)| {
            let f = &self.facets[i as usize];
            (f.verts, f.normal)
        })
    }

    /// The vertex indices (increasing), unit normals and offsets of the facets of the last hull,
    /// or of the partial hull an early stop left: at every stop a closed simplicial complex
    /// (each ridge in exactly two facets), which is what `carry.rs` relies on.
    pub(crate) fn alive_facets(&self) -> impl Iterator<Item = (&[u16], &Pt, f64)> + '_ {
        let d = self.dim;
        self.facets
            .iter()
            .filter(|f| f.alive)
            .map(move |f| (&f.verts[..d], &f.normal, f.offset))
    }

    /// Number of facets created while building the last hull, deleted ones included.
    pub fn facets_created(&self) -> usize {
        self.facets.len()
    }

    /// Number of (simplicial) facets of the last hull.
    pub fn facet_count(&self) -> usize {
        self.facets.iter().filter(|f| f.alive).count()
    }

    /// Smallest facet offset `min_j λ_j` of the last hull: positive iff the origin is inside,
    /// and then the radius of the largest origin-centred ball in the hull.
    pub fn min_offset(&self) -> f64 {
        self.facets
            .iter()
            .filter(|f| f.alive)
            .fold(f64::INFINITY, |m, f| m.min(f.offset))
    }

    fn initial_simplex<const D: usize>(
        &mut self,
        pts: &[Pt],
        flat_eps: f64,
    ) -> Result<(), HullError> {
        let d = D;
        self.simplex.clear();
        self.basis.clear();
        if pts.is_empty() {
            return Err(HullError::Flat { rank: 0 });
        }
        let mut i0 = 0;
        for (i, p) in pts.iter().enumerate() {
            if p[0] < pts[i0][0] {
                i0 = i;
            }
        }
        let seeded = self.seed.iter().any(|&i| i < pts.len());
        if self.shadow {
            // The origin (last point) is a vertex of every shadow.
            i0 = pts.len() - 1;
        } else if seeded {
            i0 = self.seed[0].min(pts.len() - 1);
        }
        self.simplex.push(i0);
        self.base = pts[i0];
        let seed = std::mem::take(&mut self.seed);
        // Each point's offset from `pts[i0]` with the basis directions found so far projected
        // out, one direction at a time in the order found (the same operations as projecting
        // afresh every round, so the same bits), brought up to date only when asked.
        let mut resid = std::mem::take(&mut self.resid);
        resid.clear();
        resid.extend(pts.iter().map(|p| (sub(p, &pts[i0]), 0u8)));
        let current = |resid: &mut [(Pt, u8)], basis: &[Pt], i: usize| -> f64 {
            let (r, done) = &mut resid[i];
            for b in &basis[*done as usize..] {
                let c = dot::<D>(r, b);
                axpy::<D>(r, -c, b);
            }
            *done = basis.len() as u8;
            dot::<D>(r, r).sqrt()
        };
        for k in 0..d {
            let mut best = usize::MAX;
            let mut best_d = flat_eps;
            // Seed points first (e.g. the separation test's corral, which surrounds the origin),
            // as long as they span a new direction well.
            for &i in seed
                .iter()
                .filter(|&&i| i < pts.len() && !self.simplex.contains(&i))
            {
                let dist = current(&mut resid, &self.basis, i);
                if dist > best_d.max(1e-4 * flat_eps / 1e-10) {
                    best_d = dist;
                    best = i;
                }
            }
            if best == usize::MAX {
                for i in 0..pts.len() {
                    let dist = current(&mut resid, &self.basis, i);
                    if dist > best_d {
                        best_d = dist;
                        best = i;
                    }
                }
            }
            if best == usize::MAX {
                // Keep the buffers' capacity (no allocation on the next seeding).
                self.seed = seed;
                self.seed.clear();
                self.resid = resid;
                return Err(HullError::Flat { rank: k });
            }
            let mut r = sub(&pts[best], &pts[i0]);
            for _ in 0..2 {
                for b in &self.basis {
                    let c = dot::<D>(&r, b);
                    axpy::<D>(&mut r, -c, b);
                }
            }
            let n = dot::<D>(&r, &r).sqrt();
            for x in r.iter_mut().take(d) {
                *x /= n;
            }
            for x in r.iter_mut().skip(d) {
                *x = 0.0;
            }
            self.basis.push(r);
            self.simplex.push(best);
        }
        self.resid = resid;
        self.seed = seed;
        self.seed.clear();
        Ok(())
    }

    /// Points to start the initial simplex from in the next computation (consumed by it).
    pub(crate) fn seed_simplex(&mut self, indices: &[usize]) {
        self.seed.clear();
        self.seed.extend_from_slice(indices);
    }

    /// All facet hyperplanes of the initial simplex at once, from the inverse of its edge matrix:
    /// with `e_i = v_i − v_0` and `R = E⁻¹`, the facet opposite `v_i` (i ≥ 1) has inward normal
    /// `r_i` and the one opposite `v_0` the outward normal `Σ r_i`. `None` if the inversion is
    /// ill-conditioned (the caller then uses Gram–Schmidt per facet).
    fn simplex_planes<const D: usize>(
        &self,
        pts: &[Pt],
        simplex: &[usize],
    ) -> Option<[(Pt, f64); MAX_DIM + 1]> {
        let v0 = pts[simplex[0]];
        // Gauss–Jordan on [E | I], E's columns the edges.
        let mut a = [[0.0f64; 2 * MAX_DIM]; MAX_DIM];
        for r in 0..D {
            for c in 0..D {
                a[r][c] = pts[simplex[c + 1]][r] - v0[r];
            }
            a[r][D + r] = 1.0;
        }
        let mut big = 0.0f64;
        for r in 0..D {
            for c in 0..D {
                big = big.max(a[r][c].abs());
            }
        }
        for col in 0..D {
            let piv = (col..D).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))?;
            if !(a[piv][col].abs() > 1e-9 * big) {
                return None;
            }
            a.swap(col, piv);
            let inv = 1.0 / a[col][col];
            for c in 0..2 * D {
                a[col][c] *= inv;
            }
            for r in 0..D {
                if r != col {
                    let f = a[r][col];
                    if f != 0.0 {
                        for c in 0..2 * D {
                            a[r][c] -= f * a[col][c];
                        }
                    }
                }
            }
        }
        // Row i of E⁻¹ is a[i][D..2D].
        let mut out = [([0.0; MAX_DIM], 0.0); MAX_DIM + 1];
        let mut sum = [0.0; MAX_DIM];
        for i in 0..D {
            for c in 0..D {
                sum[c] += a[i][D + c];
            }
        }
        for k in 0..=D {
            let mut n = [0.0; MAX_DIM];
            for c in 0..D {
                n[c] = if k == 0 { sum[c] } else { -a[k - 1][D + c] };
            }
            let len = dot::<D>(&n, &n).sqrt();
            if !(len > 0.0) || !len.is_finite() {
                return None;
            }
            for x in n.iter_mut().take(D) {
                *x /= len;
            }
            let mut off = 0.0;
            for (j, &s) in simplex.iter().enumerate() {
                if j != k {
                    off += dot::<D>(&n, &pts[s]);
                }
            }
            off /= D as f64;
            if dot::<D>(&n, &self.interior) - off >= 0.0 {
                return None;
            }
            out[k] = (n, off);
        }
        Some(out)
    }

    /// Hyperplane through the points `verts`, oriented away from the interior point.
    fn hyperplane<const D: usize>(&self, pts: &[Pt], verts: &[u16]) -> Option<(Pt, f64)> {
        let d = D;
        let p0 = &pts[verts[0] as usize];
        let mut ortho = [[0.0; MAX_DIM]; MAX_DIM];
        for i in 1..d {
            let mut e = sub(&pts[verts[i] as usize], p0);
            for _ in 0..2 {
                for o in ortho.iter().take(i - 1) {
                    let c = dot::<D>(&e, o);
                    axpy::<D>(&mut e, -c, o);
                }
            }
            let n = dot::<D>(&e, &e).sqrt();
            if !(n > self.tiny) {
                return None;
            }
            for x in e.iter_mut().take(d) {
                *x /= n;
            }
            ortho[i - 1] = e;
        }
        let mut r = sub(p0, &self.interior);
        for _ in 0..2 {
            for o in ortho.iter().take(d - 1) {
                let c = dot::<D>(&r, o);
                axpy::<D>(&mut r, -c, o);
            }
        }
        let n = dot::<D>(&r, &r).sqrt();
        if !(n > self.tiny) {
            return None;
        }
        let mut normal = [0.0; MAX_DIM];
        for k in 0..d {
            normal[k] = r[k] / n;
        }
        let mut offset = 0.0;
        for &v in verts.iter().take(d) {
            offset += dot::<D>(&normal, &pts[v as usize]);
        }
        Some((normal, offset / d as f64))
    }

    /// The hyperplane of the new facet `ridge ∪ {eye}` by rotating the visible facet `g`'s
    /// hyperplane about the ridge it shares with the hidden facet `h`: every hyperplane through
    /// that ridge is a combination of the two, and the one through the eye is
    /// `dist_g(eye)·H_h − dist_h(eye)·H_g` (oriented away from the interior). O(d) instead of a
    /// Gram–Schmidt of the vertices; accepted only when every vertex lies on the result within
    /// rounding, otherwise the caller recomputes it from the vertices.
    fn rotated_plane<const D: usize>(
        &self,
        pts: &[Pt],
        g: u32,
        h: u32,
        eye: &Pt,
        verts: &[u16],
    ) -> Option<(Pt, f64)> {
        let fg = &self.facets[g as usize];
        let fh = &self.facets[h as usize];
        let a = dot::<D>(&fg.normal, eye) - fg.offset;
        let b = dot::<D>(&fh.normal, eye) - fh.offset;
        let mut n = [0.0; MAX_DIM];
        for k in 0..D {
            n[k] = a * fh.normal[k] - b * fg.normal[k];
        }
        let len = dot::<D>(&n, &n).sqrt();
        if !(len > 1e-6 * (a.abs() + b.abs())) || !(len > 0.0) {
            return None;
        }
        for x in n.iter_mut().take(D) {
            *x /= len;
        }
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        let mut sum = 0.0;
        for &v in verts {
            let o = dot::<D>(&n, &pts[v as usize]);
            lo = lo.min(o);
            hi = hi.max(o);
            sum += o;
        }
        if hi - lo > 0.1 * self.eps {
            return None;
        }
        let offset = sum / D as f64;
        if dot::<D>(&n, &self.interior) - offset >= 0.0 {
            return None;
        }
        Some((n, offset))
    }

    /// Links the new facets across the ridges they share, through an open-addressing table.
    fn match_ridges(&mut self) -> Result<(), HullError> {
        let n = self.ridges.len();
        if n % 2 != 0 {
            return Err(HullError::Numerical);
        }
        if n == 0 {
            return Ok(());
        }
        let cap = (2 * n).next_power_of_two();
        self.table.clear();
        self.table.resize(cap, NONE);
        let mask = cap - 1;
        let bits = cap.trailing_zeros();
        let mut matched = 0;
        for r in 0..n {
            let (key, f, slot) = self.ridges[r];
            let folded = (key ^ (key >> 29)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
            let mut i = (folded.wrapping_mul(0xFF51_AFD7_ED55_8CCD) >> (64 - bits)) as usize;
            loop {
                let t = self.table[i];
                if t == NONE {
                    self.table[i] = r as u32;
                    break;
                }
                let (k2, f2, s2) = self.ridges[t as usize];
                if k2 == key {
                    if f2 == NONE {
                        return Err(HullError::Numerical);
                    }
                    self.facets[f as usize].neigh[slot as usize] = f2;
                    self.facets[f2 as usize].neigh[s2 as usize] = f;
                    // Tombstone: a third facet on the same ridge is an error.
                    self.ridges[t as usize].1 = NONE;
                    matched += 2;
                    break;
                }
                i = (i + 1) & mask;
            }
        }
        if matched != n {
            return Err(HullError::Numerical);
        }
        Ok(())
    }

    /// Recomputes from their vertices the hyperplanes of the facets whose offset is within
    /// `1e-8·scale` of the smallest, so that `min_offset` carries no error accumulated by
    /// [`Self::rotated_plane`].
    fn refine_minimum<const D: usize>(&mut self, pts: &[Pt]) {
        let min = self.min_offset();
        let band = min + 1e-8 * (self.eps / (1e-12 * D as f64));
        for i in 0..self.facets.len() {
            let f = self.facets[i];
            if f.alive && f.offset <= band {
                if let Some((n, o)) = self.hyperplane::<D>(pts, &f.verts[..D]) {
                    self.facets[i].normal = n;
                    self.facets[i].offset = o;
                }
            }
        }
    }

    fn push_facet(&mut self, verts: [u16; MAX_DIM], normal: Pt, offset: f64) -> u32 {
        let id = self.facets.len() as u32;
        self.facets.push(Facet {
            verts,
            neigh: [NONE; MAX_DIM],
            normal,
            offset,
            outside: NONE,
            furthest: NONE,
            furthest_dist: 0.0,
            alive: true,
            visible: false,
            epoch: 0,
        });
        id
    }

    #[inline(always)]
    fn dist<const D: usize>(&self, f: u32, p: &Pt) -> f64 {
        let f = &self.facets[f as usize];
        dot::<D>(&f.normal, p) - f.offset
    }

    #[inline(always)]
    fn add_outside(&mut self, f: u32, p: u32, dist: f64) {
        let fac = &mut self.facets[f as usize];
        self.next[p as usize] = fac.outside;
        fac.outside = p;
        if fac.furthest == NONE || dist > fac.furthest_dist {
            fac.furthest = p;
            fac.furthest_dist = dist;
        }
    }

    fn build_simplex<const D: usize>(&mut self, pts: &[Pt]) -> Result<(), HullError> {
        let d = D;
        let mut c = [0.0; MAX_DIM];
        for &i in &self.simplex {
            axpy::<D>(&mut c, 1.0, &pts[i]);
        }
        for x in c.iter_mut().take(d) {
            *x /= (d + 1) as f64;
        }
        if self.shadow {
            // Inside the shadow: twice the centroid of the simplex's other vertices (the origin
            // is the last point and contributes zero to `c`), i.e. beyond them from the origin.
            for x in c.iter_mut().take(d) {
                *x *= 2.0 * (d + 1) as f64 / d as f64;
            }
        }
        self.interior = c;
        // A copy on the stack (at most MAX_DIM + 1 indices): no allocation per hull.
        let mut held = [0usize; MAX_DIM + 1];
        let ns = self.simplex.len().min(MAX_DIM + 1);
        held[..ns].copy_from_slice(&self.simplex[..ns]);
        let simplex = &held[..ns];
        let planes = self.simplex_planes::<D>(pts, simplex);
        for k in 0..=d {
            let mut verts = [0u16; MAX_DIM];
            let mut n = 0;
            for (j, &s) in simplex.iter().enumerate() {
                if j != k {
                    verts[n] = s as u16;
                    n += 1;
                }
            }
            verts[..d].sort_unstable();
            let (normal, offset) = match planes {
                Some(p) => p[k],
                None => self
                    .hyperplane::<D>(pts, &verts[..d])
                    .ok_or(HullError::Numerical)?,
            };
            let id = self.push_facet(verts, normal, offset);
            for i in 0..d {
                let pos = simplex
                    .iter()
                    .position(|&s| s == verts[i] as usize)
                    .ok_or(HullError::Numerical)?;
                self.facets[id as usize].neigh[i] = pos as u32;
            }
        }
        // The nearest-facet-first mode picks its eye points by a support test over all points,
        // so it needs no outside sets.
        let assign = !self.early;
        for (i, p) in pts.iter().enumerate().filter(|_| assign) {
            if simplex.contains(&i) {
                continue;
            }
            let mut best = NONE;
            let mut best_d = self.eps;
            for f in 0..=d as u32 {
                let dist = self.dist::<D>(f, p);
                if dist > best_d {
                    best_d = dist;
                    best = f;
                }
            }
            if best != NONE {
                self.add_outside(best, i as u32, best_d);
            }
        }
        for f in 0..=d as u32 {
            if self.early {
                self.heap.push((Key(self.facets[f as usize].offset), f));
            } else if self.facets[f as usize].outside != NONE {
                self.pending.push(f);
            }
        }
        Ok(())
    }

    fn expand<const D: usize>(&mut self, pts: &[Pt]) -> Result<Option<f64>, HullError> {
        let d = D;
        // A hull of n points in R^d has O(n^⌊d/2⌋) facets (the upper bound theorem); a
        // construction that creates far more is cycling on rounding (points at wildly different
        // scales re-enter as eyes) and would only stop when memory runs out.
        let cap = (pts.len().max(2) as u64)
            .saturating_pow((D / 2) as u32)
            .saturating_mul(64)
            .saturating_add(10_000)
            .min(1 << 22) as usize;
        loop {
            if self.facets.len() > cap {
                return Err(HullError::Numerical);
            }
            let f = if self.early {
                // Nearest-facet-first (the expanding-polytope order). When the facet nearest the
                // origin has no outside points it is a facet of the final hull.
                let Some((Key(offset), f)) = self.heap.pop() else {
                    return Ok(None);
                };
                if !self.facets[f as usize].alive {
                    continue;
                }
                // Outside sets assign each point to one facet only, so test support directly.
                let mut best = NONE;
                let mut best_d = self.eps;
                for (i, p) in pts.iter().enumerate() {
                    let dist = self.dist::<D>(f, p);
                    if dist > best_d {
                        best_d = dist;
                        best = i as u32;
                    }
                }
                if best == NONE {
                    return Ok(Some(offset));
                }
                // The support in this facet's direction bounds the final minimum from above.
                if offset + best_d < self.upper {
                    self.upper = offset + best_d;
                    self.upper_normal = self.facets[f as usize].normal;
                }
                if self.upper <= self.stop_below {
                    self.bound_dir = Some(self.upper_normal);
                    return Ok(Some(self.upper));
                }
                self.forced_eye = best;
                f
            } else {
                let Some(f) = self.pending.pop() else {
                    return Ok(None);
                };
                let fac = &self.facets[f as usize];
                if !fac.alive || fac.outside == NONE {
                    continue;
                }
                f
            };
            let eye_i = if self.early {
                self.forced_eye
            } else {
                self.facets[f as usize].furthest
            };
            let eye = &pts[eye_i as usize];
            self.epoch = self.epoch.wrapping_add(1);
            let epoch = self.epoch;
            self.visible.clear();
            self.horizon.clear();
            self.stack.clear();
            self.stack.push(f);
            {
                let fm = &mut self.facets[f as usize];
                fm.epoch = epoch;
                fm.visible = true;
            }
            while let Some(g) = self.stack.pop() {
                self.visible.push(g);
                for i in 0..d {
                    let h = self.facets[g as usize].neigh[i];
                    if h == NONE {
                        return Err(HullError::Numerical);
                    }
                    if self.facets[h as usize].epoch != epoch {
                        let vis = self.dist::<D>(h, eye) > self.eps;
                        let hm = &mut self.facets[h as usize];
                        hm.epoch = epoch;
                        hm.visible = vis;
                        if vis {
                            self.stack.push(h);
                        }
                    }
                    if !self.facets[h as usize].visible {
                        self.horizon.push((g, i as u8, h));
                    }
                }
            }
            self.new_facets.clear();
            self.ridges.clear();
            for hi in 0..self.horizon.len() {
                let (g, i, h) = self.horizon[hi];
                let gv = self.facets[g as usize].verts;
                let mut verts = [0u16; MAX_DIM];
                let mut n = 0;
                for (k, &v) in gv.iter().take(d).enumerate() {
                    if k != i as usize {
                        verts[n] = v;
                        n += 1;
                    }
                }
                verts[n] = eye_i as u16;
                verts[..d].sort_unstable();
                let pos_eye = verts[..d]
                    .iter()
                    .position(|&v| v == eye_i as u16)
                    .ok_or(HullError::Numerical)?;
                let (normal, offset) = match self.rotated_plane::<D>(pts, g, h, eye, &verts[..d]) {
                    Some(plane) => plane,
                    None => self
                        .hyperplane::<D>(pts, &verts[..d])
                        .ok_or(HullError::Numerical)?,
                };
                let nf = self.push_facet(verts, normal, offset);
                self.facets[nf as usize].neigh[pos_eye] = h;
                let slot = self.facets[h as usize].neigh[..d]
                    .iter()
                    .position(|&x| x == g)
                    .ok_or(HullError::Numerical)?;
                self.facets[h as usize].neigh[slot] = nf;
                for k in 0..d {
                    if k == pos_eye {
                        continue;
                    }
                    // Every new facet holds the eye, so its other d − 2 vertices name the ridge.
                    let mut key: u64 = 0;
                    for (j, &v) in verts.iter().take(d).enumerate() {
                        if j != k && j != pos_eye {
                            key = (key << 16) | v as u64;
                        }
                    }
                    self.ridges.push((key, nf, k as u8));
                }
                self.new_facets.push(nf);
            }
            self.match_ridges()?;
            for vi in 0..self.visible.len() {
                let g = self.visible[vi];
                let mut p = if self.early {
                    NONE
                } else {
                    self.facets[g as usize].outside
                };
                while p != NONE {
                    let nxt = self.next[p as usize];
                    if p != eye_i {
                        let mut best = NONE;
                        let mut best_d = self.eps;
                        for &nf in &self.new_facets {
                            let dist = self.dist::<D>(nf, &pts[p as usize]);
                            if dist > best_d {
                                best_d = dist;
                                best = nf;
                            }
                        }
                        if best != NONE {
                            self.add_outside(best, p, best_d);
                        }
                    }
                    p = nxt;
                }
                let gm = &mut self.facets[g as usize];
                gm.alive = false;
                gm.outside = NONE;
            }
            for &nf in &self.new_facets {
                if self.early {
                    self.heap.push((Key(self.facets[nf as usize].offset), nf));
                } else if self.facets[nf as usize].outside != NONE {
                    self.pending.push(nf);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_dimensions_and_sizes_are_errors_not_panics() {
        let mut h = HullWorkspace::default();
        let pts = vec![[0.0; MAX_DIM]; 10];
        for dim in [0, 1, 7] {
            assert_eq!(
                h.compute(&pts, dim, 1.0),
                Err(HullError::BadInput { dim, points: 10 })
            );
        }
        let many = vec![[0.0; MAX_DIM]; u16::MAX as usize];
        assert!(matches!(
            h.compute(&many, 6, 1.0),
            Err(HullError::BadInput { .. })
        ));
    }
}
