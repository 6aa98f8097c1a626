//! The Ferrari–Canny L1 quality `Qµ`, its signed variant `Q̃µ` (A §2.1, §3.3) and the
//! force-closure verdict, computed with reusable scratch space.

use crate::carry::CarriedHull;
use crate::closure::{ForceClosure, MinNorm, min_norm_point_corral, nearest_point};
use crate::hull::{HullError, HullWorkspace, MAX_DIM, Pt};
use crate::{Grasp, QualityParams, WrenchError, WrenchSpace};
use serde::{Deserialize, Serialize};

/// Relative tolerance of every geometric decision, as a fraction of the wrench scale (the
/// largest absolute wrench coordinate). `Q̃µ` values within `REL_TOL·scale` of 0 are taken as
/// 0: the origin is then on the boundary, and `Qµ = 0`.
pub const REL_TOL: f64 = 1e-10;

/// Everything known about one grasp's wrench space.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QualityReport {
    /// `Qµ = max(0, min_j λ_j)`, 0 unless strictly force-closed.
    pub q: f64,
    /// `Q̃µ = min_j λ_j` (negative when the origin is outside the hull).
    pub q_signed: f64,
    /// Where the origin lies.
    pub closure: ForceClosure,
    /// Dimension of the affine hull of the wrenches (6 unless the wrench set is flat).
    pub rank: usize,
}

/// Scratch space for quality evaluations. One per thread; reuse it across grasps so that no
/// evaluation allocates.
#[derive(Debug, Clone, Default)]
pub struct Evaluator {
    wrenches: WrenchSpace,
    hull: HullWorkspace,
    projected: Vec<Pt>,
    joggled: Vec<Pt>,
    pub(crate) carried: CarriedHull,
    no_carry: bool,
}

impl Evaluator {
    /// A fresh evaluator.
    pub fn new() -> Self {
        Self::default()
    }

    /// `Qµ(g)`: 0 unless force-closed. The cheap path: the hull is built only when the
    /// minimum-norm walk does not separate the origin.
    pub fn q(&mut self, grasp: &Grasp, params: &QualityParams) -> Result<f64, WrenchError> {
        self.wrenches.build(grasp, params)?;
        Ok(quality_of(
            &self.wrenches.points,
            &mut self.hull,
            &mut self.joggled,
        ))
    }

    /// `Qµ(g)` if it exceeds `threshold`, else `None` (then `Qµ ≤ threshold` is certain). Cheaper
    /// than [`Evaluator::q`] for grasps that lose against a known best: the nearest-facet-first
    /// hull stops once the support of the wrenches in some facet direction is `≤ threshold`.
    pub fn q_if_above(
        &mut self,
        grasp: &Grasp,
        params: &QualityParams,
        threshold: f64,
    ) -> Result<Option<f64>, WrenchError> {
        self.wrenches.build(grasp, params)?;
        Ok(self.q_if_above_built(threshold))
    }

    /// [`Evaluator::q_if_above`] on the wrench space built by the last call (e.g.
    /// [`Evaluator::build_wrenches`]), without rebuilding it.
    pub fn q_if_above_built(&mut self, threshold: f64) -> Option<f64> {
        q_above(
            &self.wrenches.points,
            &mut self.hull,
            &mut self.joggled,
            threshold,
        )
    }

    /// [`Evaluator::q_if_above_built`] with a slope outside force closure: `Qµ` when the origin
    /// is inside the wrench hull, and minus the origin's distance from the hull when Wolfe's
    /// walk separates it (a lower bound of paper A's `Q̃µ`, equal to it whenever the nearest
    /// point lies inside a facet; 0 on the boundary). `None` when the value is certainly
    /// `≤ threshold`. For searches that start on the plateau `Qµ = 0` of unstable grasps
    /// (the HFTS planner's): the value still says which unstable grasp is nearer closure, at
    /// the cost of finishing the walk on separated sets (no hull). Any wrench direction's
    /// support bounds it from above, as it bounds `Qµ` (`−dist = min_n h(n)`).
    pub fn q_or_gap_if_above_built(&mut self, threshold: f64) -> Option<f64> {
        q_or_gap_above(
            &self.wrenches.points,
            &mut self.hull,
            &mut self.joggled,
            threshold,
            true,
        )
    }

    /// `Q̃µ(g) = min_j λ_j`, negative outside force closure. Separated sets: the nearest-point
    /// certificate when it applies, else the facets visible from the origin; force-closed sets:
    /// the nearest-facet-first hull; the full hull for the rest.
    pub fn q_signed(&mut self, grasp: &Grasp, params: &QualityParams) -> Result<f64, WrenchError> {
        self.wrenches.build(grasp, params)?;
        Ok(signed_of(
            &self.wrenches.points,
            &mut self.hull,
            &mut self.projected,
            &mut self.joggled,
        )
        .0)
    }

    /// Where the origin lies; builds the hull only when the origin is not separated.
    pub fn force_closure(
        &mut self,
        grasp: &Grasp,
        params: &QualityParams,
    ) -> Result<ForceClosure, WrenchError> {
        self.wrenches.build(grasp, params)?;
        Ok(closure_of(
            &self.wrenches.points,
            &mut self.hull,
            &mut self.projected,
            &mut self.joggled,
        ))
    }

    /// `Qµ`, `Q̃µ`, the force-closure verdict and the rank, from one hull.
    pub fn analyse(
        &mut self,
        grasp: &Grasp,
        params: &QualityParams,
    ) -> Result<QualityReport, WrenchError> {
        self.wrenches.build(grasp, params)?;
        Ok(report_of(
            &self.wrenches.points,
            &mut self.hull,
            &mut self.projected,
            &mut self.joggled,
        ))
    }

    /// [`Evaluator::q`] on a ready wrench space.
    pub fn q_of(&mut self, w: &WrenchSpace) -> f64 {
        quality_of(&w.points, &mut self.hull, &mut self.joggled)
    }

    /// [`Evaluator::analyse`] on a ready wrench space.
    pub fn analyse_of(&mut self, w: &WrenchSpace) -> QualityReport {
        report_of(
            &w.points,
            &mut self.hull,
            &mut self.projected,
            &mut self.joggled,
        )
    }

    /// [`Evaluator::force_closure`] on a ready wrench space.
    pub fn force_closure_of(&mut self, w: &WrenchSpace) -> ForceClosure {
        closure_of(
            &w.points,
            &mut self.hull,
            &mut self.projected,
            &mut self.joggled,
        )
    }
}

/// The facet that attains `Q̃ = min_j λ_j`: the indices of its six vertices in the wrench
/// space (contact-major: wrench `i·l + j` is edge `j` of contact `i`) and its outward normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveFacet {
    /// Vertex indices into [`WrenchSpace::points`].
    pub verts: [u16; MAX_DIM],
    /// Unit outward normal.
    pub normal: [f64; MAX_DIM],
}

impl ActiveFacet {
    /// Offset of the hyperplane through this facet's vertices taken from `w` (a wrench space of
    /// the same layout, e.g. of a slightly moved grasp), oriented like `self.normal`. `None` if
    /// the six points no longer span a hyperplane.
    pub fn offset_in(&self, w: &WrenchSpace) -> Option<f64> {
        let n = self.normal_in(w)?;
        let p0 = &w.points()[self.verts[0] as usize];
        Some((0..MAX_DIM).map(|k| n[k] * p0[k]).sum())
    }

    /// Unit normal of the hyperplane through this facet's vertices taken from `w` (same layout),
    /// oriented like `self.normal`; `None` if the six points no longer span a hyperplane. The
    /// support of `w` in this direction bounds `w`'s `Qµ` from above, tightly while the facet
    /// survives the move.
    pub fn normal_in(&self, w: &WrenchSpace) -> Option<[f64; MAX_DIM]> {
        self.normal_with(w, 2)
    }

    /// [`Self::normal_in`] with one Gram–Schmidt pass instead of two: about half the work, and
    /// a direction that may be off the exact normal by rounding — which costs a bound its
    /// tightness, never its validity (the direction is still normalised).
    pub fn direction_in(&self, w: &WrenchSpace) -> Option<[f64; MAX_DIM]> {
        self.normal_with(w, 1)
    }

    /// [`Self::direction_in`] given `w`'s [`WrenchSpace::scale`] (the same direction, bit for
    /// bit): a caller rebuilding many facets' directions in one wrench space measures it once.
    pub(crate) fn direction_in_scaled(
        &self,
        w: &WrenchSpace,
        scale: f64,
    ) -> Option<[f64; MAX_DIM]> {
        self.normal_in_points(w.points(), scale.max(f64::MIN_POSITIVE), 1)
    }

    fn normal_with(&self, w: &WrenchSpace, passes: usize) -> Option<[f64; MAX_DIM]> {
        self.normal_in_points(w.points(), w.scale().max(f64::MIN_POSITIVE), passes)
    }

    pub(crate) fn normal_in_points(
        &self,
        pts: &[Pt],
        scale: f64,
        passes: usize,
    ) -> Option<[f64; MAX_DIM]> {
        if self.verts.iter().any(|&v| v as usize >= pts.len()) {
            return None;
        }
        let p0 = pts[self.verts[0] as usize];
        let mut ortho = [[0.0f64; MAX_DIM]; MAX_DIM - 1];
        let dot = |a: &[f64; 6], b: &[f64; 6]| (0..MAX_DIM).map(|k| a[k] * b[k]).sum::<f64>();
        for i in 1..MAX_DIM {
            let mut e = [0.0; MAX_DIM];
            for k in 0..MAX_DIM {
                e[k] = pts[self.verts[i] as usize][k] - p0[k];
            }
            for _ in 0..passes {
                for o in ortho.iter().take(i - 1) {
                    let c = dot(&e, o);
                    for k in 0..MAX_DIM {
                        e[k] -= c * o[k];
                    }
                }
            }
            let n = dot(&e, &e).sqrt();
            if !(n > 1e-12 * scale) {
                return None;
            }
            for x in e.iter_mut() {
                *x /= n;
            }
            ortho[i - 1] = e;
        }
        // Start from the coordinate axis nearest the stored normal, which is used for nothing but
        // this choice and the orientation: the result is then a function of the six points
        // alone, whichever hull construction found the facet (the stored normal carries that
        // construction's rounding, which finite differences would amplify).
        let k_max = (0..MAX_DIM)
            .max_by(|&a, &b| self.normal[a].abs().total_cmp(&self.normal[b].abs()))
            .unwrap_or(0);
        let mut nrm = [0.0; MAX_DIM];
        nrm[k_max] = 1.0;
        for _ in 0..passes {
            for o in &ortho {
                let c = dot(&nrm, o);
                for k in 0..MAX_DIM {
                    nrm[k] -= c * o[k];
                }
            }
        }
        let len = dot(&nrm, &nrm).sqrt();
        if !(len > 1e-6) {
            return None;
        }
        // A facet turned (nearly) orthogonal to the stored normal has no orientation left.
        let along = dot(&nrm, &self.normal) / len;
        if !(along.abs() > 1e-6) {
            return None;
        }
        let sign = if along < 0.0 { -1.0 } else { 1.0 };
        for x in nrm.iter_mut() {
            *x *= sign / len;
        }
        Some(nrm)
    }
}

/// The facet attaining `Q̃` chosen independently of how the hull was built.
///
/// Grasp wrench spaces often have non-simplicial minimum faces: a face holding all `l` edges of
/// one contact's cone (they span a plane) and a few other wrenches — on A-fig10's ascents most
/// final minimum faces hold 11 or 16 wrenches. Any hull returns one simplex of some
/// triangulation of that face, and which one depends on the construction (insertion order,
/// rounding). The finite differences of [`ActiveFacet::offset_in`] differ between those simplices,
/// so an ascent would depend on the hull algorithm. This picks the simplex of the *placing*
/// triangulation in index order: the first affinely independent wrenches on the face's
/// hyperplane (within `1e-10·scale`), which is a simplex of a valid triangulation of the face.
/// Simplicial faces (exactly six wrenches on the hyperplane) are returned unchanged.
fn canonical_facet(points: &[Pt], facet: ActiveFacet, offset: f64, scale: f64) -> ActiveFacet {
    let band = 1e-10 * scale;
    let dot = |a: &Pt, b: &Pt| (0..MAX_DIM).map(|k| a[k] * b[k]).sum::<f64>();
    let on = |p: &Pt| (dot(&facet.normal, p) - offset).abs() <= band;
    if points.iter().filter(|p| on(p)).count() <= MAX_DIM {
        return facet;
    }
    let mut verts = [0u16; MAX_DIM];
    let mut basis = [[0.0f64; MAX_DIM]; MAX_DIM - 1];
    let mut n = 0usize;
    let mut p0 = [0.0; MAX_DIM];
    for (i, p) in points.iter().enumerate() {
        if n == MAX_DIM {
            break;
        }
        if !on(p) {
            continue;
        }
        if n == 0 {
            p0 = *p;
            verts[0] = i as u16;
            n = 1;
            continue;
        }
        let mut e = [0.0; MAX_DIM];
        for k in 0..MAX_DIM {
            e[k] = p[k] - p0[k];
        }
        for _ in 0..2 {
            for b in basis.iter().take(n - 1) {
                let c = dot(&e, b);
                for k in 0..MAX_DIM {
                    e[k] -= c * b[k];
                }
            }
        }
        let len = dot(&e, &e).sqrt();
        if len > 1e-7 * scale {
            for x in e.iter_mut() {
                *x /= len;
            }
            basis[n - 1] = e;
            verts[n] = i as u16;
            n += 1;
        }
    }
    if n < MAX_DIM {
        return facet;
    }
    let candidate = ActiveFacet {
        verts,
        normal: facet.normal,
    };
    match candidate.normal_in_points(points, scale, 2) {
        Some(normal) => ActiveFacet { verts, normal },
        None => facet,
    }
}

impl Evaluator {
    /// `Q̃µ` together with the facet attaining it (`None` for flat wrench sets). Uses the cheap
    /// nearest-facet-first hull when the origin is inside.
    pub fn q_signed_active(
        &mut self,
        grasp: &Grasp,
        params: &QualityParams,
    ) -> Result<(f64, Option<ActiveFacet>), WrenchError> {
        self.wrenches.build(grasp, params)?;
        Ok(self.signed_active_built().0)
    }

    /// [`Evaluator::q_signed_active`] for a sequence of nearby grasps with the same number of
    /// wrenches (the steps of an ascent): the hull built for one grasp is carried to the next,
    /// and where its simplices certify the moved wrenches' `Q̃µ` and nearest facet (none of them
    /// can have passed through the origin, none is nearer than the nearest one, and that one
    /// still supports every wrench — see `carry.rs`), no hull is built. Otherwise
    /// the hull is built as by [`Evaluator::q_signed_active`] and carried on when the origin is
    /// strictly inside. The same value to rounding (`1e-12·scale`) and the same facet, made
    /// canonical the same way, as [`Evaluator::q_signed_active`]: an ascent takes the same path.
    pub fn q_signed_active_carried(
        &mut self,
        grasp: &Grasp,
        params: &QualityParams,
    ) -> Result<(f64, Option<ActiveFacet>), WrenchError> {
        self.wrenches.build(grasp, params)?;
        if self.no_carry {
            return Ok(self.signed_active_built().0);
        }
        let points = &self.wrenches.points;
        let scale = scale_of(points).max(f64::MIN_POSITIVE);
        if let Some((q, facet)) = self.carried.certify(points, scale, REL_TOL * scale) {
            return Ok((q, Some(canonical_facet(points, facet, q, scale))));
        }
        let (out, inside) = self.signed_active_built();
        if inside {
            let points = &self.wrenches.points;
            self.carried.take(self.hull.alive_facets(), points);
        } else {
            self.carried.clear();
        }
        Ok(out)
    }

    /// Whether [`Evaluator::q_signed_active_carried`] carries hulls (the default) or builds one
    /// per call like [`Evaluator::q_signed_active`] (for comparisons and benchmarks; the
    /// results are the same).
    pub fn set_hull_carrying(&mut self, on: bool) {
        self.no_carry = !on;
        self.carried.clear();
    }

    /// Drops the hull [`Evaluator::q_signed_active_carried`] carries, so that the next call
    /// builds one (as at the start of each ascent).
    pub fn forget_carried_hull(&mut self) {
        self.carried.clear();
    }

    /// How many [`Evaluator::q_signed_active_carried`] calls the carried hull answered, and how
    /// many it could not (a hull was built instead; calls with nothing carried not counted).
    pub fn carried_counts(&self) -> (u64, u64) {
        self.carried.counts()
    }

    /// [`Evaluator::q_signed_active`] on the wrenches just built, and whether the hull workspace
    /// now holds a (partial) hull with the origin strictly inside, whose minimum facet attains
    /// the value.
    fn signed_active_built(&mut self) -> ((f64, Option<ActiveFacet>), bool) {
        let points = &self.wrenches.points;
        let scale = scale_of(points).max(f64::MIN_POSITIVE);
        let active = |h: &HullWorkspace| {
            h.min_facet().map(|(v, n, o)| {
                let mut verts = [0u16; MAX_DIM];
                verts.copy_from_slice(v);
                let mut normal = [0.0; MAX_DIM];
                normal.copy_from_slice(n);
                canonical_facet(points, ActiveFacet { verts, normal }, o, scale)
            })
        };
        let (qs, rank, certified) = signed_with_facet(
            points,
            &mut self.hull,
            &mut self.projected,
            &mut self.joggled,
        );
        if rank < MAX_DIM {
            return ((qs, None), false);
        }
        if let Some(facet) = certified {
            return ((qs, Some(canonical_facet(points, facet, qs, scale))), false);
        }
        ((qs, active(&self.hull)), qs > REL_TOL * scale)
    }

    /// After [`Evaluator::q`] returned a positive value: the unit normal of the hull facet
    /// nearest the origin (the direction in which the grasp resists least). Any grasp's Qµ is at
    /// most the support of its wrenches in this direction, which makes it a cheap upper bound
    /// for similar grasps.
    pub fn weakest_direction(&self) -> Option<[f64; MAX_DIM]> {
        self.hull
            .min_facet()
            .filter(|(_, _, o)| *o > 0.0)
            .map(|(_, n, _)| {
                let mut d = [0.0; MAX_DIM];
                d.copy_from_slice(n);
                d
            })
    }

    /// After [`Evaluator::q_if_above`] returned `None` because the hull certified
    /// `Qµ ≤ threshold` on the way: the unit direction in which the wrenches' support is
    /// `≤ threshold`. Like [`Evaluator::weakest_direction`], a cheap upper bound for similar
    /// grasps (the support of their wrenches in it). When the origin was separated from the
    /// wrenches, the separating direction (support < 0). `None` when the verdict came otherwise
    /// (too few wrenches).
    pub fn bound_direction(&self) -> Option<[f64; MAX_DIM]> {
        self.hull.upper_direction()
    }

    /// After a positive [`Evaluator::q`] or [`Evaluator::q_if_above`]: the `k` hull facets
    /// nearest the origin, nearest first — the directions in which the grasp resists least. A
    /// similar grasp's Qµ is at most its support in the normal of the same facet rebuilt from its
    /// own wrenches ([`ActiveFacet::direction_in`]).
    pub fn weak_facets(&self, k: usize) -> impl Iterator<Item = ActiveFacet> + '_ {
        self.hull
            .low_facets(k)
            .map(|(verts, normal)| ActiveFacet { verts, normal })
    }

    /// The wrench space built by the last call (for [`ActiveFacet::offset_in`]).
    pub fn wrench_space(&self) -> &WrenchSpace {
        &self.wrenches
    }

    /// Rebuilds the internal wrench space for `grasp` without evaluating it.
    pub fn build_wrenches(
        &mut self,
        grasp: &Grasp,
        params: &QualityParams,
    ) -> Result<&WrenchSpace, WrenchError> {
        self.wrenches.build(grasp, params)?;
        Ok(&self.wrenches)
    }

    /// Rebuilds the internal wrench space from per-contact blocks
    /// ([`WrenchSpace::contact_wrenches`], [`WrenchSpace::build_from_blocks`]) without
    /// evaluating it: with a grasp's blocks, the space [`Evaluator::build_wrenches`] builds.
    pub fn build_wrenches_from_blocks(
        &mut self,
        blocks: &[&[[f64; 6]]],
    ) -> Result<&WrenchSpace, WrenchError> {
        self.wrenches.build_from_blocks(blocks)?;
        Ok(&self.wrenches)
    }

    /// Appends contact `index`'s wrenches of `grasp` to `out` ([`WrenchSpace::contact_wrenches`]).
    pub fn contact_wrenches(
        &mut self,
        grasp: &Grasp,
        index: usize,
        params: &QualityParams,
        out: &mut Vec<[f64; 6]>,
    ) -> Result<(), WrenchError> {
        self.wrenches.contact_wrenches(grasp, index, params, out)
    }
}

/// `Qµ` of a grasp (allocates an [`Evaluator`]; use one directly in loops).
pub fn quality(grasp: &Grasp, params: &QualityParams) -> Result<f64, WrenchError> {
    Evaluator::new().q(grasp, params)
}

/// `Q̃µ` of a grasp (allocates an [`Evaluator`]; use one directly in loops).
pub fn signed_quality(grasp: &Grasp, params: &QualityParams) -> Result<f64, WrenchError> {
    Evaluator::new().q_signed(grasp, params)
}

/// The force-closure verdict of a grasp (allocates an [`Evaluator`]).
pub fn force_closure(grasp: &Grasp, params: &QualityParams) -> Result<ForceClosure, WrenchError> {
    Evaluator::new().force_closure(grasp, params)
}

fn scale_of(points: &[Pt]) -> f64 {
    crate::wrench::max_abs(points)
}

fn quality_of(points: &[Pt], hull: &mut HullWorkspace, jog: &mut Vec<Pt>) -> f64 {
    q_above(points, hull, jog, f64::NEG_INFINITY).unwrap_or(0.0)
}

/// `Qµ` of the wrenches if it exceeds `threshold` (`None`: certainly `≤ threshold`). The separation
/// walk settles separated sets and seeds the hull with its corral; the nearest-facet-first hull
/// then stops at the first facet whose support certifies `min λ ≤ max(threshold, tol)`.
fn q_above(
    points: &[Pt],
    hull: &mut HullWorkspace,
    jog: &mut Vec<Pt>,
    threshold: f64,
) -> Option<f64> {
    q_or_gap_above(points, hull, jog, threshold, false)
}

/// [`q_above`], or with `gap` [`Evaluator::q_or_gap_if_above_built`]'s value: separated sets
/// score minus the origin's distance from their hull instead of 0. With `gap` the walk runs to
/// the nearest point (no early exit at separation): its verdicts and corral are the same when
/// the origin is not separated, and when it is, `x` is the nearest point.
fn q_or_gap_above(
    points: &[Pt],
    hull: &mut HullWorkspace,
    jog: &mut Vec<Pt>,
    threshold: f64,
    gap: bool,
) -> Option<f64> {
    let scale = scale_of(points);
    let tol = REL_TOL * scale.max(f64::MIN_POSITIVE);
    let zero = if 0.0 > threshold { Some(0.0) } else { None };
    hull.set_bound_direction(None);
    // The distance matters only when it can exceed the threshold, i.e. below 0.
    let distance = gap && threshold < 0.0;
    // At most 6 wrenches never positively span R⁶: unless their distance is asked, they score 0.
    let few = points.len() <= MAX_DIM;
    if few && !distance {
        return zero;
    }
    let mut corral = std::mem::take(&mut hull.corral_scratch);
    let mut x = [0.0; MAX_DIM];
    let verdict = if distance {
        nearest_point(points, tol, &mut corral, &mut x)
    } else {
        min_norm_point_corral(points, tol, &mut corral, &mut x)
    };
    if !few {
        hull.seed_simplex(&corral);
    }
    hull.corral_scratch = corral;
    if verdict == MinNorm::Separated {
        // −x separates: its support is negative (with `distance`, −‖x‖ exactly).
        let n = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        if n > 0.0 && n.is_finite() {
            hull.set_bound_direction(Some(x.map(|v| -v / n)));
        }
        return if distance && n.is_finite() {
            (-n > threshold).then_some(-n)
        } else {
            zero
        };
    }
    if few {
        // Not separated, never strictly inside: on the boundary.
        return zero;
    }
    let stop = threshold.max(tol);
    match with_retries(points, MAX_DIM, scale, hull, jog, |h, p| {
        h.min_offset_above(p, MAX_DIM, scale, stop)
    }) {
        Ok((v, true)) => {
            let q = if v > tol { v } else { 0.0 };
            if q > threshold { Some(q) } else { None }
        }
        // min λ ≤ max(threshold, tol): Q ≤ threshold unless Q = 0 > threshold.
        _ => zero,
    }
}

fn closure_of(
    points: &[Pt],
    hull: &mut HullWorkspace,
    proj: &mut Vec<Pt>,
    jog: &mut Vec<Pt>,
) -> ForceClosure {
    let scale = scale_of(points);
    let tol = REL_TOL * scale.max(f64::MIN_POSITIVE);
    // The walk's corral in the workspace's scratch buffer (no allocation per verdict).
    let mut corral = std::mem::take(&mut hull.corral_scratch);
    let verdict = min_norm_point_corral(points, tol, &mut corral, &mut [0.0; MAX_DIM]);
    hull.corral_scratch = corral;
    match verdict {
        MinNorm::Separated => ForceClosure::Outside,
        MinNorm::NearOrigin => {
            // The origin is within tol of the hull: strictly inside or on the boundary.
            match with_retries(points, MAX_DIM, scale, hull, jog, |h, p| {
                h.min_offset_if_inside(p, MAX_DIM, scale)
            }) {
                Ok(q) if q > tol => ForceClosure::Interior,
                _ => ForceClosure::Boundary,
            }
        }
        MinNorm::Unsure => report_of(points, hull, proj, jog).closure,
    }
}

fn report_of(
    points: &[Pt],
    hull: &mut HullWorkspace,
    proj: &mut Vec<Pt>,
    jog: &mut Vec<Pt>,
) -> QualityReport {
    let scale = scale_of(points);
    let tol = REL_TOL * scale.max(f64::MIN_POSITIVE);
    let (qs, rank) = signed_of(points, hull, proj, jog);
    let closure = if qs > tol {
        ForceClosure::Interior
    } else if qs >= -tol {
        ForceClosure::Boundary
    } else {
        ForceClosure::Outside
    };
    let q = if closure == ForceClosure::Interior {
        qs
    } else {
        0.0
    };
    // Report exact zeros for boundary cases so that Q̃ = Q wherever Q > 0 and Q̃ ≤ 0 elsewhere.
    let q_signed = if closure == ForceClosure::Boundary {
        qs.min(0.0)
    } else {
        qs
    };
    QualityReport {
        q,
        q_signed,
        closure,
        rank,
    }
}

/// `Q̃ = min_j λ_j` and the rank of the affine hull.
///
/// For a full-dimensional hull this is the paper's definition. A flat wrench set (affine hull
/// of dimension `k < 6`) has no facets in R⁶; we define `Q̃` as the limit of the definition for
/// the set thickened by ε → 0 in the missing directions: `min(−d⊥, Q̃_k)`, where `d⊥` is the
/// origin's distance to the affine hull and `Q̃_k` the same quantity computed within the
/// affine hull (recursively). It is ≤ 0, and 0 exactly when the origin lies in the set's
/// relative interior or on its relative boundary.
fn signed_of(
    points: &[Pt],
    hull: &mut HullWorkspace,
    proj: &mut Vec<Pt>,
    jog: &mut Vec<Pt>,
) -> (f64, usize) {
    let (v, rank, _) = signed_with_facet(points, hull, proj, jog);
    (v, rank)
}

/// [`signed_of`] with the facet attaining the minimum when it was found without a hull
/// (otherwise the hull workspace's [`HullWorkspace::min_facet`] holds it, for full-rank sets).
/// One minimum-norm walk, run to the nearest point, gives both the verdict and, for a separated
/// origin, the nearest point and its corral.
///
/// * Origin near or inside the hull: the nearest-facet-first hull, which stops at the first
///   confirmed facet; when its offset is positive it is the exact `min_j λ_j`.
/// * Origin separated: first the certificate of [`certified_at`] (no hull at all); when it does
///   not apply, only the facets visible from the origin can attain `min_j λ_j < 0`: the hull of
///   the wrenches that can be a vertex of the minimum's facet (`outside::min_offset_filtered`),
///   or else [`HullWorkspace::min_offset_outside`] builds all of them.
/// * Otherwise (and for flat sets, whose `Q̃` is defined through their affine hull) the full
///   hull.
fn signed_with_facet(
    points: &[Pt],
    hull: &mut HullWorkspace,
    proj: &mut Vec<Pt>,
    jog: &mut Vec<Pt>,
) -> (f64, usize, Option<ActiveFacet>) {
    let scale = scale_of(points).max(f64::MIN_POSITIVE);
    let tol = REL_TOL * scale;
    if points.len() > MAX_DIM {
        let mut corral = std::mem::take(&mut hull.corral_scratch);
        let mut x = [0.0; MAX_DIM];
        let verdict = nearest_point(points, tol, &mut corral, &mut x);
        hull.corral_scratch = corral;
        match verdict {
            MinNorm::NearOrigin => {
                if let Ok(q) = with_retries(points, MAX_DIM, scale, hull, jog, |h, p| {
                    h.min_offset_if_inside(p, MAX_DIM, scale)
                }) {
                    if q > tol {
                        return (q, MAX_DIM, None);
                    }
                }
            }
            MinNorm::Separated => {
                // The facet of the nearest point, else the shadow of the wrenches that can be
                // a vertex of the minimum's facet.
                let corral = std::mem::take(&mut hull.corral_scratch);
                let found = match certified_at(points, scale, tol, &corral, &x) {
                    Some((v, facet)) => Some((v, Some(facet))),
                    None => {
                        let mut kept = std::mem::take(&mut hull.kept_scratch);
                        let v = crate::outside::min_offset_filtered(
                            points, &x, &corral, scale, tol, hull, &mut kept,
                        );
                        hull.kept_scratch = kept;
                        v.map(|v| (v, None))
                    }
                };
                hull.corral_scratch = corral;
                if let Some((v, facet)) = found {
                    return (v, MAX_DIM, facet);
                }
                if let Ok(Some(v)) = with_retries(points, MAX_DIM, scale, hull, jog, |h, p| {
                    h.min_offset_outside(p, MAX_DIM, scale)
                }) {
                    return (v, MAX_DIM, None);
                }
            }
            MinNorm::Unsure => {}
        }
    }
    let (v, rank) = signed_in(points, MAX_DIM, scale, hull, proj, jog);
    (v, rank, None)
}

/// [`certified_at`] after its own walk to the nearest point (for tests).
#[cfg(test)]
fn certified_outside(
    points: &[Pt],
    scale: f64,
    tol: f64,
    corral: &mut Vec<usize>,
) -> Option<(f64, ActiveFacet)> {
    let mut x = [0.0; MAX_DIM];
    if nearest_point(points, tol, corral, &mut x) != MinNorm::Separated {
        return None;
    }
    certified_at(points, scale, tol, corral, &x)
}

/// `Q̃ = min_j λ_j` of a separated wrench set without a hull, when the origin's nearest point of
/// the hull lies inside a facet: then that facet attains the minimum.
///
/// Why: for any unit `n`, the support `h(n) = max_i ⟨n, w_i⟩ ≥ ⟨n, x⟩ ≥ −‖x‖` for every point
/// `x` of the hull, so every facet offset is at least `−‖x‖`. Wolfe's walk run to the nearest
/// point `x` ends with a corral of affinely independent wrenches that holds `x` with positive
/// weights; with six of them, their hyperplane `H` (offset `b`, normal `n` oriented away from the
/// hull's side) passes through `x`. If `H` supports every wrench and `‖x‖ ≤ −b` (x is normal to
/// `H`, to rounding), `H` is a facet and its offset `b` equals the lower bound `−‖x‖`: the
/// minimum. The tolerances are the hull's own (`10·1e-12·6·scale`, as
/// [`HullWorkspace::min_offset_outside`]'s final check). `None` when the corral is smaller
/// (the nearest point lies on a lower-dimensional face) or a check fails; the caller then goes
/// on to `outside::min_offset_filtered` and, failing that, builds all visible facets.
fn certified_at(
    points: &[Pt],
    scale: f64,
    tol: f64,
    corral: &[usize],
    x: &Pt,
) -> Option<(f64, ActiveFacet)> {
    if points.len() >= u16::MAX as usize || corral.len() != MAX_DIM {
        return None;
    }
    let dot = |a: &Pt, b: &Pt| (0..MAX_DIM).map(|k| a[k] * b[k]).sum::<f64>();
    let d = dot(x, x).sqrt();
    if !(d > tol && d.is_finite()) {
        return None;
    }
    let mut verts = [0u16; MAX_DIM];
    for (v, &c) in verts.iter_mut().zip(corral.iter()) {
        *v = c as u16;
    }
    // In increasing order, as the hull stores its facets (the ascent's finite differences take
    // the facet's normal from its points in this order).
    verts.sort_unstable();
    let towards_origin = ActiveFacet {
        verts,
        normal: x.map(|v| -v / d),
    };
    let normal = towards_origin.normal_in_points(points, scale, 2)?;
    let b = dot(&normal, &points[verts[0] as usize]);
    let slack = 10.0 * 1e-12 * MAX_DIM as f64 * scale;
    let support = points
        .iter()
        .map(|p| dot(&normal, p))
        .fold(f64::NEG_INFINITY, f64::max);
    if b < -tol && support <= b + slack && d <= -b + slack {
        Some((b, ActiveFacet { verts, normal }))
    } else {
        None
    }
}

/// `Q̃` of `points` within R^`dim` (recursive on flatness).
fn signed_in(
    points: &[Pt],
    dim: usize,
    scale: f64,
    hull: &mut HullWorkspace,
    proj: &mut Vec<Pt>,
    jog: &mut Vec<Pt>,
) -> (f64, usize) {
    if dim == 0 || points.is_empty() {
        return (0.0, 0);
    }
    if dim == 1 {
        let (lo, hi) = points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p[0]), hi.max(p[0]))
            });
        if hi - lo <= 1e-10 * scale {
            return (-(0.5 * (lo + hi)).abs(), 0);
        }
        return (hi.min(-lo), 1);
    }
    match compute_with_retries(points, dim, scale, hull, jog) {
        Ok(()) => (hull.min_offset(), dim),
        Err(HullError::Flat { rank }) => {
            // The flat set's basis, copied to the stack (rank < MAX_DIM).
            let mut held = [[0.0; MAX_DIM]; MAX_DIM];
            let nb = hull.basis.len().min(MAX_DIM);
            held[..nb].copy_from_slice(&hull.basis[..nb]);
            let basis = &held[..nb];
            let base = hull.base;
            let mut foot = base;
            for b in basis {
                let c: f64 = (0..dim).map(|k| base[k] * b[k]).sum();
                for k in 0..dim {
                    foot[k] -= c * b[k];
                }
            }
            let perp: f64 = (0..dim).map(|k| foot[k] * foot[k]).sum::<f64>().sqrt();
            if rank == 0 {
                return (-perp, 0);
            }
            proj.clear();
            for p in points {
                let mut q = [0.0; MAX_DIM];
                for (r, b) in basis.iter().enumerate() {
                    q[r] = (0..dim).map(|k| p[k] * b[k]).sum();
                }
                proj.push(q);
            }
            let sub = std::mem::take(proj);
            let mut inner = hull.nested_scratch.pop().unwrap_or_default();
            let (rel, r) = signed_in(&sub, rank, scale, hull, &mut inner, jog);
            inner.clear();
            hull.nested_scratch.push(inner);
            *proj = sub;
            // A flat set never contains a ball: cap at −d⊥ ≤ 0.
            (rel.min(-perp), r)
        }
        Err(HullError::Numerical) => unreachable!("compute_with_retries never returns Numerical"),
        // The callers bound the point count (`WrenchError::TooManyPoints`) and the dimension.
        Err(HullError::BadInput { .. }) => unreachable!("hull input validated by the callers"),
    }
}

/// Builds the hull; on a rounding inconsistency retries on deterministically joggled copies
/// (Qhull's `QJ` idea) with growing amplitude, and as a last resort reports the set as flat.
fn compute_with_retries(
    points: &[Pt],
    dim: usize,
    scale: f64,
    hull: &mut HullWorkspace,
    jog: &mut Vec<Pt>,
) -> Result<(), HullError> {
    with_retries(points, dim, scale, hull, jog, |h, p| {
        h.compute(p, dim, scale)
    })
}

fn with_retries<T>(
    points: &[Pt],
    dim: usize,
    scale: f64,
    hull: &mut HullWorkspace,
    jog: &mut Vec<Pt>,
    mut run: impl FnMut(&mut HullWorkspace, &[Pt]) -> Result<T, HullError>,
) -> Result<T, HullError> {
    match run(hull, points) {
        Err(HullError::Numerical) => {}
        other => return other,
    }
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    for amp in [1e-13, 1e-11, 1e-9] {
        jog.clear();
        for p in points {
            let mut q = *p;
            for x in q.iter_mut().take(dim) {
                // splitmix64 → uniform in [−1, 1)
                state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
                let mut z = state;
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                z ^= z >> 31;
                let u = (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
                *x += amp * scale * u;
            }
            jog.push(q);
        }
        match run(hull, jog) {
            Err(HullError::Numerical) => continue,
            other => return other,
        }
    }
    Err(HullError::Flat { rank: dim - 1 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ascent::grasp_at;
    use crate::closure::min_norm_point;
    use crate::sampling::task_rng;
    use crate::surface::{StarSurface, sample_uniform};

    /// The active facet does not depend on the hull construction: the evaluator's (shadow of
    /// the visible facets for separated sets, nearest-facet-first inside) and the full hull's
    /// minimum facet, both made canonical, are the same simplex — also on the non-simplicial
    /// minimum faces (a whole cone's edges on the face) that ascents run into.
    #[test]
    fn active_facet_is_independent_of_the_hull_construction() {
        let s = StarSurface::bottle();
        let mut rng = task_rng(11, 0);
        let uv = sample_uniform(&s, &mut rng, 90);
        let mut ev = Evaluator::new();
        let mut full = HullWorkspace::new();
        let (mut compared, mut degenerate) = (0, 0);
        // Raw triples, and the same triples after a short ascent (where the minimum faces are
        // mostly non-simplicial).
        let mut starts: Vec<Vec<[f64; 2]>> = uv.chunks(3).map(|t| t.to_vec()).collect();
        let ap = crate::ascent::AscentParams {
            steps: 15,
            ..Default::default()
        };
        for t in uv.chunks(3).take(12) {
            let mut c = t.to_vec();
            crate::ascent::ascend_signed_quality(
                &s,
                &mut c,
                &ap,
                &QualityParams::with_mu(0.2),
                &mut ev,
            )
            .unwrap();
            starts.push(c);
        }
        for mu in [0.2, 0.5, 1.0] {
            let qp = QualityParams::with_mu(mu);
            for t in &starts {
                let g = grasp_at(&s, t);
                let (q, act) = ev.q_signed_active(&g, &qp).unwrap();
                let Some(act) = act else { continue };
                let pts = ev.wrench_space().points().to_vec();
                let scale = scale_of(&pts);
                full.compute(&pts, MAX_DIM, scale).unwrap();
                let (v, n, o) = full.min_facet().unwrap();
                assert!((o - q).abs() <= 1e-12 * scale, "{o} vs {q}");
                let mut verts = [0u16; MAX_DIM];
                verts.copy_from_slice(v);
                let mut normal = [0.0; MAX_DIM];
                normal.copy_from_slice(n);
                let on = pts
                    .iter()
                    .filter(|p| {
                        ((0..6).map(|k| normal[k] * p[k]).sum::<f64>() - o).abs() <= 1e-10 * scale
                    })
                    .count();
                degenerate += (on > MAX_DIM) as usize;
                let c = canonical_facet(&pts, ActiveFacet { verts, normal }, o, scale);
                assert_eq!(c.verts, act.verts);
                compared += 1;
            }
        }
        assert!(compared > 60, "{compared}");
        assert!(
            degenerate >= 5,
            "only {degenerate} non-simplicial minimum faces"
        );
    }

    /// The hull-free certificate for separated sets gives the full hull's minimum offset and
    /// facet wherever it applies, and it applies to a good share of random and ascended grasps.
    #[test]
    fn certified_minimum_outside_equals_the_full_hull() {
        let mut full = HullWorkspace::new();
        let mut corral = Vec::new();
        let (mut separated, mut certified) = (0, 0);
        let mut sets: Vec<Vec<Pt>> = crate::sampling::sample_generic_set(7, 600, 3, 2.0)
            .iter()
            .map(|g| {
                WrenchSpace::from_grasp(g, &QualityParams::with_mu(0.5))
                    .unwrap()
                    .points()
                    .to_vec()
            })
            .collect();
        let s = StarSurface::bottle();
        let mut ev = Evaluator::new();
        for (i, t) in sample_uniform(&s, &mut task_rng(3, 0), 60)
            .chunks(3)
            .enumerate()
        {
            let mut c = t.to_vec();
            let ap = crate::ascent::AscentParams {
                steps: 4 * (i % 5),
                ..Default::default()
            };
            let qp = QualityParams::with_mu(0.2);
            crate::ascent::ascend_signed_quality(&s, &mut c, &ap, &qp, &mut ev).unwrap();
            sets.push(
                ev.build_wrenches(&grasp_at(&s, &c), &qp)
                    .unwrap()
                    .points()
                    .to_vec(),
            );
        }
        for pts in &sets {
            let scale = scale_of(pts);
            let tol = REL_TOL * scale;
            if min_norm_point(pts, tol) != MinNorm::Separated {
                continue;
            }
            separated += 1;
            let Some((v, facet)) = certified_outside(pts, scale, tol, &mut corral) else {
                continue;
            };
            certified += 1;
            full.compute(pts, MAX_DIM, scale).unwrap();
            let (fv, fnrm, fo) = full.min_facet().unwrap();
            assert!((fo - v).abs() <= 1e-11 * scale, "{fo} vs {v}");
            let mut verts = [0u16; MAX_DIM];
            verts.copy_from_slice(fv);
            let mut normal = [0.0; MAX_DIM];
            normal.copy_from_slice(fnrm);
            let a = canonical_facet(pts, ActiveFacet { verts, normal }, fo, scale);
            let b = canonical_facet(pts, facet, v, scale);
            assert_eq!(a.verts, b.verts);
            // A wrong certificate would claim a larger minimum than the hull has.
            assert!(v <= fo + 1e-11 * scale);
        }
        eprintln!("certified {certified} of {separated} separated sets");
        assert!(
            separated > 300 && certified * 10 > separated,
            "{certified} of {separated}"
        );
    }

    /// The closure gap: `Qµ` on force-closed sets; on separated ones minus the origin's
    /// distance from the hull, checked against an independent projected-gradient solution of
    /// `min ‖Σ wᵢ pᵢ‖` over the simplex, against `Q̃µ ≥ −dist` and against supports (an upper
    /// bound); the threshold answers agree with the value.
    #[test]
    fn closure_gap_is_minus_the_distance_outside_and_q_inside() {
        let s = StarSurface::bottle();
        let mut rng = task_rng(5, 1);
        let uv = sample_uniform(&s, &mut rng, 240);
        let qp = QualityParams::with_mu(0.5);
        let mut ev = Evaluator::new();
        let (mut outside, mut inside) = (0, 0);
        for t in uv.chunks(3) {
            let g = grasp_at(&s, t);
            let q = ev.q(&g, &qp).unwrap();
            let qs = ev.q_signed(&g, &qp).unwrap();
            ev.build_wrenches(&g, &qp).unwrap();
            let gap = ev.q_or_gap_if_above_built(f64::NEG_INFINITY).unwrap();
            let pts = ev.wrench_space().points().to_vec();
            if q > 0.0 {
                inside += 1;
                assert_eq!(gap, q);
                continue;
            }
            if gap == 0.0 {
                continue;
            }
            outside += 1;
            assert!(gap < 0.0);
            // Q̃µ = min λ_j ≥ −dist: every facet offset is at least minus the distance.
            assert!(qs >= gap - 1e-9, "Q̃ {qs} below the gap {gap}");
            // Accelerated projected gradient (FISTA) on the simplex, step 1/L with L the largest
            // eigenvalue of Σ pᵢpᵢᵀ (power iteration), sort-based projection.
            let n = pts.len();
            let mut m = [[0.0; MAX_DIM]; MAX_DIM];
            for p in &pts {
                for a in 0..MAX_DIM {
                    for b in 0..MAX_DIM {
                        m[a][b] += p[a] * p[b];
                    }
                }
            }
            let mut v = [1.0; MAX_DIM];
            let mut lip = 0.0;
            for _ in 0..200 {
                let mut u = [0.0; MAX_DIM];
                for a in 0..MAX_DIM {
                    u[a] = (0..MAX_DIM).map(|b| m[a][b] * v[b]).sum();
                }
                lip = u.iter().map(|x| x * x).sum::<f64>().sqrt();
                v = u.map(|x| x / lip);
            }
            let combine = |w: &[f64]| {
                let mut x = [0.0; MAX_DIM];
                for (wi, p) in w.iter().zip(&pts) {
                    for k in 0..MAX_DIM {
                        x[k] += wi * p[k];
                    }
                }
                x
            };
            let project = |w: &mut Vec<f64>| {
                let mut u = w.clone();
                u.sort_by(|a, b| b.total_cmp(a));
                let (mut acc, mut tau) = (0.0, 0.0);
                for (j, uj) in u.iter().enumerate() {
                    acc += uj;
                    let t = (acc - 1.0) / (j + 1) as f64;
                    if uj - t > 0.0 {
                        tau = t;
                    }
                }
                for wi in w.iter_mut() {
                    *wi = (*wi - tau).max(0.0);
                }
            };
            let mut w = vec![1.0 / n as f64; n];
            let mut y = w.clone();
            let mut tk = 1.0f64;
            for _ in 0..50_000 {
                let x = combine(&y);
                let mut next: Vec<f64> = y
                    .iter()
                    .zip(&pts)
                    .map(|(yi, p)| yi - (0..MAX_DIM).map(|k| x[k] * p[k]).sum::<f64>() / lip)
                    .collect();
                project(&mut next);
                let t1 = 0.5 * (1.0 + (1.0 + 4.0 * tk * tk).sqrt());
                y = next
                    .iter()
                    .zip(&w)
                    .map(|(a, b)| a + (tk - 1.0) / t1 * (a - b))
                    .collect();
                w = next;
                tk = t1;
            }
            let x = combine(&w);
            let d = x.iter().map(|v| v * v).sum::<f64>().sqrt();
            // The iterate is a hull point: its norm bounds the distance from above.
            assert!(-gap <= d + 1e-9, "gap {gap} vs iterate {d}");
            assert!(
                (-gap - d).abs() <= 1e-4 * (1.0 + d),
                "gap {gap} vs distance {d}"
            );
            // Supports bound the gap from above (−dist = min over directions of the support).
            for m in 0..20 {
                let mut dir = [0.0; MAX_DIM];
                for (k, v) in dir.iter_mut().enumerate() {
                    *v = ((m * 7 + k * 3) as f64 * 0.37).sin();
                }
                let l = dir.iter().map(|v| v * v).sum::<f64>().sqrt();
                let h = pts
                    .iter()
                    .map(|p| (0..MAX_DIM).map(|k| dir[k] * p[k]).sum::<f64>() / l)
                    .fold(f64::NEG_INFINITY, f64::max);
                assert!(gap <= h + 1e-12);
            }
            // Threshold answers.
            assert_eq!(ev.q_or_gap_if_above_built(gap - 1e-9), Some(gap));
            assert_eq!(ev.q_or_gap_if_above_built(gap + 1e-9), None);
            assert_eq!(ev.q_or_gap_if_above_built(0.0), None);
        }
        assert!(
            outside >= 10 && inside >= 5,
            "outside {outside}, inside {inside}"
        );
    }
}
