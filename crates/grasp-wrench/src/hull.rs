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

/// Highest dimension supported.
pub const MAX_DIM: usize = 6;
/// A point, of which the first `dim` coordinates are used.
pub type Pt = [f64; MAX_DIM];
const NONE: u32 = u32::MAX;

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
    visible: Vec<u32>,
    stack: Vec<u32>,
    horizon: Vec<(u32, u8, u32)>,
    new_facets: Vec<u32>,
    ridges: Vec<(u128, u32, u8)>,
    simplex: Vec<usize>,
    /// Orthonormal basis of the affine hull found by the last initial-simplex search.
    pub(crate) basis: Vec<Pt>,
    /// First point of that affine hull.
    pub(crate) base: Pt,
    interior: Pt,
    epoch: u32,
    dim: usize,
    eps: f64,
    tiny: f64,
}

#[inline(always)]
fn dot(a: &Pt, b: &Pt, d: usize) -> f64 {
    let mut s = 0.0;
    for k in 0..d {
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
fn axpy(r: &mut Pt, s: f64, b: &Pt, d: usize) {
    for k in 0..d {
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
        assert!((2..=MAX_DIM).contains(&dim), "hull dimension {dim} out of range");
        assert!(pts.len() < NONE as usize && pts.len() <= u16::MAX as usize);
        self.dim = dim;
        let scale = if scale > 0.0 { scale } else { 1.0 };
        self.eps = 1e-12 * dim as f64 * scale;
        self.tiny = 1e-13 * scale;
        self.facets.clear();
        self.pending.clear();
        self.next.clear();
        self.next.resize(pts.len(), NONE);
        self.initial_simplex(pts, 1e-10 * scale)?;
        self.build_simplex(pts)?;
        self.expand(pts)
    }

    /// Hyperplanes `(normal, offset)` of the facets of the last hull: every point `x` of the
    /// hull satisfies `⟨normal, x⟩ ≤ offset`, `‖normal‖ = 1`. Facets that share a hyperplane
    /// (non-simplicial faces) appear once per simplex, as in Qhull's triangulated output.
    pub fn facets(&self) -> impl Iterator<Item = (&[f64], f64)> + '_ {
        let d = self.dim;
        self.facets.iter().filter(|f| f.alive).map(move |f| (&f.normal[..d], f.offset))
    }

    /// Number of (simplicial) facets of the last hull.
    pub fn facet_count(&self) -> usize {
        self.facets.iter().filter(|f| f.alive).count()
    }

    /// Smallest facet offset `min_j λ_j` of the last hull: positive iff the origin is inside,
    /// and then the radius of the largest origin-centred ball in the hull.
    pub fn min_offset(&self) -> f64 {
        self.facets.iter().filter(|f| f.alive).fold(f64::INFINITY, |m, f| m.min(f.offset))
    }

    fn initial_simplex(&mut self, pts: &[Pt], flat_eps: f64) -> Result<(), HullError> {
        let d = self.dim;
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
        self.simplex.push(i0);
        self.base = pts[i0];
        for k in 0..d {
            let mut best = usize::MAX;
            let mut best_d = flat_eps;
            for (i, p) in pts.iter().enumerate() {
                let mut r = sub(p, &pts[i0]);
                for b in &self.basis {
                    let c = dot(&r, b, d);
                    axpy(&mut r, -c, b, d);
                }
                let dist = dot(&r, &r, d).sqrt();
                if dist > best_d {
                    best_d = dist;
                    best = i;
                }
            }
            if best == usize::MAX {
                return Err(HullError::Flat { rank: k });
            }
            let mut r = sub(&pts[best], &pts[i0]);
            for _ in 0..2 {
                for b in &self.basis {
                    let c = dot(&r, b, d);
                    axpy(&mut r, -c, b, d);
                }
            }
            let n = dot(&r, &r, d).sqrt();
            for x in r.iter_mut().take(d) {
                *x /= n;
            }
            for x in r.iter_mut().skip(d) {
                *x = 0.0;
            }
            self.basis.push(r);
            self.simplex.push(best);
        }
        Ok(())
    }

    /// Hyperplane through the points `verts`, oriented away from the interior point.
    fn hyperplane(&self, pts: &[Pt], verts: &[u16]) -> Option<(Pt, f64)> {
        let d = self.dim;
        let p0 = &pts[verts[0] as usize];
        let mut ortho = [[0.0; MAX_DIM]; MAX_DIM];
        for i in 1..d {
            let mut e = sub(&pts[verts[i] as usize], p0);
            for _ in 0..2 {
                for o in ortho.iter().take(i - 1) {
                    let c = dot(&e, o, d);
                    axpy(&mut e, -c, o, d);
                }
            }
            let n = dot(&e, &e, d).sqrt();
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
                let c = dot(&r, o, d);
                axpy(&mut r, -c, o, d);
            }
        }
        let n = dot(&r, &r, d).sqrt();
        if !(n > self.tiny) {
            return None;
        }
        let mut normal = [0.0; MAX_DIM];
        for k in 0..d {
            normal[k] = r[k] / n;
        }
        let mut offset = 0.0;
        for &v in verts.iter().take(d) {
            offset += dot(&normal, &pts[v as usize], d);
        }
        Some((normal, offset / d as f64))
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
    fn dist(&self, f: u32, p: &Pt) -> f64 {
        let f = &self.facets[f as usize];
        dot(&f.normal, p, self.dim) - f.offset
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

    fn build_simplex(&mut self, pts: &[Pt]) -> Result<(), HullError> {
        let d = self.dim;
        let mut c = [0.0; MAX_DIM];
        for &i in &self.simplex {
            axpy(&mut c, 1.0, &pts[i], d);
        }
        for x in c.iter_mut().take(d) {
            *x /= (d + 1) as f64;
        }
        self.interior = c;
        let simplex = self.simplex.clone();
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
            let (normal, offset) = self.hyperplane(pts, &verts[..d]).ok_or(HullError::Numerical)?;
            let id = self.push_facet(verts, normal, offset);
            for i in 0..d {
                let pos = simplex.iter().position(|&s| s == verts[i] as usize).ok_or(HullError::Numerical)?;
                self.facets[id as usize].neigh[i] = pos as u32;
            }
        }
        for (i, p) in pts.iter().enumerate() {
            if simplex.contains(&i) {
                continue;
            }
            let mut best = NONE;
            let mut best_d = self.eps;
            for f in 0..=d as u32 {
                let dist = self.dist(f, p);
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
            if self.facets[f as usize].outside != NONE {
                self.pending.push(f);
            }
        }
        Ok(())
    }

    fn expand(&mut self, pts: &[Pt]) -> Result<(), HullError> {
        let d = self.dim;
        while let Some(f) = self.pending.pop() {
            let fac = &self.facets[f as usize];
            if !fac.alive || fac.outside == NONE {
                continue;
            }
            let eye_i = fac.furthest;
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
                        let vis = self.dist(h, eye) > self.eps;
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
                let pos_eye = verts[..d].iter().position(|&v| v == eye_i as u16).ok_or(HullError::Numerical)?;
                let (normal, offset) = self.hyperplane(pts, &verts[..d]).ok_or(HullError::Numerical)?;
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
                    let mut key: u128 = 0;
                    for (j, &v) in verts.iter().take(d).enumerate() {
                        if j != k {
                            key = (key << 16) | v as u128;
                        }
                    }
                    self.ridges.push((key, nf, k as u8));
                }
                self.new_facets.push(nf);
            }
            if self.ridges.len() % 2 != 0 {
                return Err(HullError::Numerical);
            }
            self.ridges.sort_unstable_by_key(|r| r.0);
            for pair in self.ridges.chunks_exact(2) {
                let (ka, fa, sa) = pair[0];
                let (kb, fb, sb) = pair[1];
                if ka != kb {
                    return Err(HullError::Numerical);
                }
                self.facets[fa as usize].neigh[sa as usize] = fb;
                self.facets[fb as usize].neigh[sb as usize] = fa;
            }
            for vi in 0..self.visible.len() {
                let g = self.visible[vi];
                let mut p = self.facets[g as usize].outside;
                while p != NONE {
                    let nxt = self.next[p as usize];
                    if p != eye_i {
                        let mut best = NONE;
                        let mut best_d = self.eps;
                        for &nf in &self.new_facets {
                            let dist = self.dist(nf, &pts[p as usize]);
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
                if self.facets[nf as usize].outside != NONE {
                    self.pending.push(nf);
                }
            }
        }
        Ok(())
    }
}
