//! `Q̃ = min_j λ_j` of a separated wrench set from the hull of a few of its wrenches.
//!
//! When the origin lies outside the hull, only the facets visible from it have `λ_j < 0`, and
//! [`HullWorkspace::min_offset_outside`] builds those (the "shadow"). Most of them cannot attain
//! the minimum, and neither can most wrenches be a vertex of one that does. This module finds a
//! first facet cheaply, derives from it a cone of normals that the minimum's facet must lie in,
//! keeps the wrenches that can be a vertex of a facet with such a normal, and builds the shadow
//! of those alone — on D(2) sets of 3 × 8 wrenches about 11 of the 24 (the tests below count them).
//!
//! Why it is exact. Let `x` be the hull's point nearest the origin, `d = ‖x‖`, `u = −x/d`.
//! * Every facet `j` has `λ_j = h(n_j) ≥ ⟨n_j, x⟩ = −d·cos θ_j`, with `θ_j` the angle between its
//!   normal and `u`. So once some facet `F` has offset `λ_F = −d·cos θ_F`, a facet with
//!   `θ_j > θ_F` cannot go below it: the minimum's normal lies in the cone `C = {θ ≤ θ_F}`.
//! * A vertex `p` of a facet with normal `n ∈ C` satisfies `⟨n, p⟩ = h(n) ≥ ⟨n, q⟩` for every
//!   point `q` of the hull. With `q = x` and with `q` each wrench of the nearest point's corral
//!   (all on the separating hyperplane through `x`), writing `a` for the depth of `p` behind
//!   that hyperplane and `D` for the lateral distance of `p` from `q`, that needs
//!   `a ≤ D·tan θ_F`. Wrenches that fail it for some such `q` are vertices of no facet in `C`.
//! * Stronger, all such `q` at once (the corral and `F`'s vertices, a set `Q`): a vertex `p` of a
//!   facet `j` with `λ_j ≤ λ_F` has a unit normal `n` with `⟨n, q − p⟩ ≤ 0` for all `q ∈ Q` and
//!   `⟨n, p⟩ = λ_j ≤ λ_F`. Over the cone `K` of such `n` (unit ball), the least `⟨n, p⟩` is
//!   `−‖Π_K(−p)‖`, and by Moreau's decomposition `‖Π_K(−p)‖` is the distance of `−p` from the
//!   polar cone `cone{q − p}`, a small non-negative least-squares problem. So `p` is kept only
//!   if that distance is at least `|λ_F|` (with the depth test: about 11 of 24 wrenches kept
//!   on the bench's D(2) sets, 8 of 2,000 sets keeping all — `the_filter_keeps_few_wrenches_on_the_benchs_sets`).
//! * Every facet of the full hull with its normal in `C` therefore has all six vertices among
//!   the kept wrenches, so it is a facet of their hull too; conversely a visible facet of the
//!   kept wrenches' hull that supports *all* wrenches is a facet of the full hull. The smallest
//!   offset among the latter ([`HullWorkspace::min_offset_outside_among`]) is then the minimum,
//!   provided it is at most `−d·cos θ_F` — checked, with the cone widened by a relative 1e-9
//!   so that `F` itself passes despite rounding.
//!
//! The first facet comes from gift wrapping the corral's face: the separating hyperplane is
//! turned about the face towards the wrench it meets first, until it holds six affinely
//! independent wrenches; then a local descent moves it over its ridges to the neighbour of
//! lowest offset while there is a lower one (the lower the offset, the narrower the cone and the
//! fewer wrenches kept). Whenever a step is degenerate, or the facet or the final check fails,
//! the caller builds the whole shadow as before; the answer is never different, only slower.

use crate::closure::dot6 as dot;
use crate::hull::{HullError, HullWorkspace, MAX_DIM, Pt};
use crate::quality::ActiveFacet;

/// Removes from `e` its components along `n` and along the orthonormal `basis`, twice.
fn orthogonalise(e: &mut Pt, n: &Pt, basis: &[Pt]) {
    for _ in 0..2 {
        let c = dot(e, n);
        for k in 0..MAX_DIM {
            e[k] -= c * n[k];
        }
        for b in basis {
            let c = dot(e, b);
            for k in 0..MAX_DIM {
                e[k] -= c * b[k];
            }
        }
    }
}

/// A facet of the hull of `points` through the nearest point's face (`corral`, separating
/// direction `u`), by gift wrapping: its six vertices in increasing order (the caller recomputes
/// the hyperplane from them). `None` on any degenerate step.
fn wrap(points: &[Pt], corral: &[usize], u: &Pt, scale: f64) -> Option<[u16; MAX_DIM]> {
    let small = 1e-9 * scale;
    let mut n = *u;
    let f0 = points[*corral.first()?];
    let mut face = [0usize; MAX_DIM];
    let mut basis = [[0.0; MAX_DIM]; MAX_DIM - 1];
    face[0] = corral[0];
    let mut k = 1;
    for &c in &corral[1..] {
        if k == MAX_DIM {
            break;
        }
        let mut e = [0.0; MAX_DIM];
        for j in 0..MAX_DIM {
            e[j] = points[c][j] - f0[j];
        }
        orthogonalise(&mut e, &n, &basis[..k - 1]);
        let len = dot(&e, &e).sqrt();
        if !(len > small) {
            return None;
        }
        e.iter_mut().for_each(|v| *v /= len);
        basis[k - 1] = e;
        face[k] = c;
        k += 1;
    }
    while k < MAX_DIM {
        // The wrench the hyperplane meets first when turned about the face towards it: the
        // smallest ratio of depth behind the hyperplane to distance from the face's span.
        let mut best = (f64::INFINITY, usize::MAX, [0.0; MAX_DIM], 0.0);
        for (i, p) in points.iter().enumerate() {
            if face[..k].contains(&i) {
                continue;
            }
            let mut r = [0.0; MAX_DIM];
            for j in 0..MAX_DIM {
                r[j] = p[j] - f0[j];
            }
            let depth = -dot(&n, &r);
            orthogonalise(&mut r, &n, &basis[..k - 1]);
            let len = dot(&r, &r).sqrt();
            if !(len > small) {
                continue;
            }
            let ratio = depth.max(0.0) / len;
            if ratio < best.0 {
                best = (ratio, i, r, len);
            }
        }
        let (ratio, i, r, len) = best;
        if i == usize::MAX || !ratio.is_finite() {
            return None;
        }
        // Turn by atan(ratio) in the plane of n and the wrench's lateral direction t = r/len.
        let c = 1.0 / (1.0 + ratio * ratio).sqrt();
        let s = ratio * c;
        let mut t = r;
        t.iter_mut().for_each(|v| *v /= len);
        for j in 0..MAX_DIM {
            n[j] = c * n[j] + s * t[j];
        }
        let nl = dot(&n, &n).sqrt();
        n.iter_mut().for_each(|v| *v /= nl);
        // The new vertex's direction in the face: t, made orthogonal to the turned normal.
        orthogonalise(&mut t, &n, &basis[..k - 1]);
        let tl = dot(&t, &t).sqrt();
        if !(tl > 1e-6) {
            return None;
        }
        t.iter_mut().for_each(|v| *v /= tl);
        basis[k - 1] = t;
        face[k] = i;
        k += 1;
    }
    let mut verts = [0u16; MAX_DIM];
    for (v, &f) in verts.iter_mut().zip(face.iter()) {
        *v = u16::try_from(f).ok()?;
    }
    verts.sort_unstable();
    Some(verts)
}

/// Local descent in the facet graph: from the facet `verts` (unit normal `normal`), moves to the
/// neighbour across one of its ridges with the smallest offset while that is lower, by gift
/// wrapping over the ridge. Only the first facet's quality depends on it (a lower offset gives a
/// narrower cone and fewer wrenches in the shadow), never the result's correctness.
fn descend(
    points: &[Pt],
    mut verts: [u16; MAX_DIM],
    mut normal: Pt,
    scale: f64,
) -> ([u16; MAX_DIM], Pt) {
    let small = 1e-9 * scale;
    let mut offset = dot(&normal, &points[verts[0] as usize]);
    for _ in 0..16 {
        let mut best: Option<(f64, usize, usize, Pt)> = None;
        for k in 0..MAX_DIM {
            // The ridge without vertex k: its directions, orthonormal.
            let ridge: [usize; MAX_DIM - 1] =
                std::array::from_fn(|j| verts[if j < k { j } else { j + 1 }] as usize);
            let r0 = points[ridge[0]];
            let mut basis = [[0.0; MAX_DIM]; MAX_DIM - 2];
            let mut ok = true;
            for j in 1..MAX_DIM - 1 {
                let mut e = [0.0; MAX_DIM];
                for c in 0..MAX_DIM {
                    e[c] = points[ridge[j]][c] - r0[c];
                }
                orthogonalise(&mut e, &normal, &basis[..j - 1]);
                let len = dot(&e, &e).sqrt();
                if !(len > small) {
                    ok = false;
                    break;
                }
                e.iter_mut().for_each(|v| *v /= len);
                basis[j - 1] = e;
            }
            if !ok {
                continue;
            }
            // t: in the facet, orthogonal to the ridge, towards the dropped vertex.
            let mut t = [0.0; MAX_DIM];
            let vk = points[verts[k] as usize];
            for c in 0..MAX_DIM {
                t[c] = vk[c] - r0[c];
            }
            orthogonalise(&mut t, &normal, &basis);
            let tl = dot(&t, &t).sqrt();
            if !(tl > small) {
                continue;
            }
            t.iter_mut().for_each(|v| *v /= tl);
            // Turning over the ridge away from the facet meets first the wrench with the
            // smallest depth per distance beyond the ridge.
            let mut first = (f64::INFINITY, usize::MAX);
            for (i, p) in points.iter().enumerate() {
                let mut r = [0.0; MAX_DIM];
                for c in 0..MAX_DIM {
                    r[c] = p[c] - r0[c];
                }
                let beyond = -dot(&t, &r);
                if !(beyond > small) {
                    continue;
                }
                let ratio = (-dot(&normal, &r)).max(0.0) / beyond;
                if ratio < first.0 {
                    first = (ratio, i);
                }
            }
            let (ratio, w) = first;
            if w == usize::MAX {
                continue;
            }
            let c = 1.0 / (1.0 + ratio * ratio).sqrt();
            let s = ratio * c;
            let mut n2 = [0.0; MAX_DIM];
            for j in 0..MAX_DIM {
                n2[j] = c * normal[j] - s * t[j];
            }
            let off2 = dot(&n2, &r0);
            if off2 < offset - small && best.is_none_or(|b| off2 < b.0) {
                best = Some((off2, k, w, n2));
            }
        }
        let Some((off2, k, w, n2)) = best else {
            break;
        };
        let Ok(w) = u16::try_from(w) else {
            break;
        };
        if verts.contains(&w) {
            break;
        }
        verts[k] = w;
        verts.sort_unstable();
        normal = n2;
        offset = off2;
    }
    (verts, normal)
}

/// Whether `min_{α ≥ 0} ‖Σ αᵢ gᵢ − b‖`, the distance of `b` from the cone the `gens` span, is at
/// least `at_least` (Lawson and Hanson's active-set NNLS; at most 13 generators in R⁶). Every
/// iterate is feasible, so a residual below `at_least` answers `false` at once. On any numerical
/// trouble it answers `true`, which keeps the wrench (the conservative answer).
fn cone_distance_at_least(gens: &[Pt], b: &Pt, at_least: f64) -> bool {
    cone_distance(gens, b, at_least) >= at_least
}

/// [`cone_distance_at_least`]'s distance, or some feasible residual below `stop`.
fn cone_distance(gens: &[Pt], b: &Pt, stop: f64) -> f64 {
    let m = gens.len();
    let mut alpha = [0.0f64; 2 * MAX_DIM + 1];
    let mut passive = [false; 2 * MAX_DIM + 1];
    if m > alpha.len() {
        return f64::INFINITY;
    }
    let scale = gens
        .iter()
        .chain(std::iter::once(b))
        .map(|g| dot(g, g))
        .fold(0.0, f64::max)
        .sqrt();
    let tol = 1e-12 * scale * scale;
    let residual = |alpha: &[f64]| {
        let mut r = *b;
        for (g, &a) in gens.iter().zip(alpha) {
            for k in 0..MAX_DIM {
                r[k] -= a * g[k];
            }
        }
        r
    };
    let stop2 = stop * stop;
    for _ in 0..3 * m + 6 {
        let r = residual(&alpha[..m]);
        let rr = dot(&r, &r);
        if rr < stop2 {
            return rr.sqrt();
        }
        let mut j = usize::MAX;
        let mut wmax = tol;
        for i in 0..m {
            if !passive[i] {
                let w = dot(&gens[i], &r);
                if w > wmax {
                    wmax = w;
                    j = i;
                }
            }
        }
        if j == usize::MAX {
            return dot(&r, &r).sqrt();
        }
        passive[j] = true;
        let mut inner = 0;
        loop {
            inner += 1;
            if inner > m + 1 {
                return f64::INFINITY;
            }
            // Least squares on the passive set (normal equations, Gaussian elimination).
            let mut held = [0usize; 2 * MAX_DIM + 1];
            let mut n = 0;
            for i in (0..m).filter(|&i| passive[i]) {
                held[n] = i;
                n += 1;
            }
            if n > MAX_DIM {
                return f64::INFINITY;
            }
            let idx = &held[..n];
            let mut a = [[0.0f64; MAX_DIM + 1]; MAX_DIM];
            for (r_, &i) in idx.iter().enumerate() {
                for (c, &k) in idx.iter().enumerate() {
                    a[r_][c] = dot(&gens[i], &gens[k]);
                }
                a[r_][n] = dot(&gens[i], b);
            }
            for col in 0..n {
                let piv = (col..n).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()));
                let Some(piv) = piv else { return f64::INFINITY };
                if !(a[piv][col].abs() > 1e-14 * scale * scale) {
                    return f64::INFINITY;
                }
                a.swap(col, piv);
                for r_ in 0..n {
                    if r_ != col {
                        let f = a[r_][col] / a[col][col];
                        for c in col..=n {
                            a[r_][c] -= f * a[col][c];
                        }
                    }
                }
            }
            let mut z = [0.0f64; MAX_DIM];
            for r_ in 0..n {
                z[r_] = a[r_][n] / a[r_][r_];
            }
            let z = &z[..n];
            if z.iter().all(|&v| v > 0.0) {
                for (&i, &v) in idx.iter().zip(z) {
                    alpha[i] = v;
                }
                break;
            }
            // Step towards z until the first coefficient reaches 0; it leaves the passive set.
            let mut t = 1.0f64;
            let mut first = usize::MAX;
            for (&i, &v) in idx.iter().zip(z) {
                if v <= 0.0 {
                    let ti = alpha[i] / (alpha[i] - v);
                    if ti < t || first == usize::MAX {
                        t = t.min(ti);
                        first = i;
                    }
                }
            }
            for (&i, &v) in idx.iter().zip(z) {
                alpha[i] += t * (v - alpha[i]);
                if i == first || alpha[i] <= 0.0 {
                    alpha[i] = 0.0;
                    passive[i] = false;
                }
            }
            if !idx.iter().any(|&i| passive[i]) {
                break;
            }
        }
    }
    f64::INFINITY
}

/// `Q̃ = min_j λ_j` of the separated wrench set `points` (nearest point `x`, its corral), through
/// the hull of the wrenches that can be a vertex of the minimum's facet (module docs). `None`
/// when that does not apply or does not save anything: the caller then builds the whole shadow.
/// On `Some`, `hull`'s [`HullWorkspace::min_facet`] is the facet attaining the minimum, with
/// indices into `points`.
pub(crate) fn min_offset_filtered(
    points: &[Pt],
    x: &Pt,
    corral: &[usize],
    scale: f64,
    tol: f64,
    hull: &mut HullWorkspace,
    kept: &mut Vec<usize>,
) -> Option<f64> {
    let n = points.len();
    if n <= MAX_DIM + 1 || n >= u16::MAX as usize || corral.is_empty() || corral.len() >= MAX_DIM {
        return None;
    }
    let d = dot(x, x).sqrt();
    if !(d > tol && d.is_finite()) {
        return None;
    }
    let u = x.map(|v| -v / d);
    // The first facet, its hyperplane from its six wrenches alone.
    let verts = wrap(points, corral, &u, scale)?;
    let normal = ActiveFacet { verts, normal: u }.normal_in_points(points, scale, 2)?;
    let (verts, turned) = descend(points, verts, normal, scale);
    let normal = ActiveFacet {
        verts,
        normal: turned,
    }
    .normal_in_points(points, scale, 2)?;
    let offset = dot(&normal, &points[verts[0] as usize]);
    let slack = 10.0 * 1e-12 * MAX_DIM as f64 * scale;
    let support = points
        .iter()
        .map(|p| dot(&normal, p))
        .fold(f64::NEG_INFINITY, f64::max);
    if !(offset < -tol && support <= offset + slack) {
        return None;
    }
    // The cone's cosine, widened by a relative 1e-9 (module docs).
    let cos = (-offset / d).min(1.0) * (1.0 - 1e-9);
    if !(cos > 1e-3) {
        return None;
    }
    let tan = (1.0 - cos * cos).sqrt() / cos;
    let margin = 1e-12 * scale;
    // Lateral offsets of the corral's wrenches from x, and their depths (0 to rounding).
    let mut lateral = [[0.0; MAX_DIM]; MAX_DIM];
    for (l, &c) in lateral.iter_mut().zip(corral.iter()) {
        for k in 0..MAX_DIM {
            l[k] = points[c][k] - x[k];
        }
    }
    let lateral = &mut lateral[..corral.len()];
    let mut depth0 = [0.0; MAX_DIM];
    for (l, dz) in lateral.iter_mut().zip(depth0.iter_mut()) {
        *dz = -dot(&u, l);
        for k in 0..MAX_DIM {
            l[k] += *dz * u[k];
        }
    }
    kept.clear();
    // Wrenches left out, with the smallest tangent over which they could still be a vertex
    // (for growing the set if the kept ones turn out flat).
    let mut left = [(0.0f64, 0usize); 64];
    let mut nleft = 0;
    for (i, p) in points.iter().enumerate() {
        let mut r = [0.0; MAX_DIM];
        for k in 0..MAX_DIM {
            r[k] = p[k] - x[k];
        }
        let a = -dot(&u, &r);
        for k in 0..MAX_DIM {
            r[k] += a * u[k];
        }
        // Against q = x, then q = each corral wrench: depth a − depth(q), lateral |r⊥ − q⊥|.
        let mut need = if a > margin {
            (a - margin) / dot(&r, &r).sqrt().max(f64::MIN_POSITIVE)
        } else {
            0.0
        };
        for (l, &dz) in lateral.iter().zip(depth0.iter()) {
            let da = a - dz - margin;
            if da <= 0.0 {
                continue;
            }
            let mut s = 0.0;
            for k in 0..MAX_DIM {
                let z = r[k] - l[k];
                s += z * z;
            }
            need = need.max(da / s.sqrt().max(f64::MIN_POSITIVE));
        }
        let joint = || {
            // Stronger: all of Q at once (see `cone_distance`).
            let mut gens = [[0.0; MAX_DIM]; 2 * MAX_DIM + 1];
            let mut ng = 0;
            let mut add = |q: &Pt| {
                for k in 0..MAX_DIM {
                    gens[ng][k] = q[k] - p[k];
                }
                ng += 1;
            };
            // (x − p lies in the cone of the corral's c − p: x is a convex combination of them.)
            for &c in corral {
                add(&points[c]);
            }
            for &v in &verts {
                add(&points[v as usize]);
            }
            let minus_p = p.map(|v| -v);
            cone_distance_at_least(&gens[..ng], &minus_p, -offset * (1.0 - 1e-9) - margin)
        };
        if verts.contains(&(i as u16)) || (need <= tan && joint()) {
            kept.push(i);
        } else if nleft < left.len() {
            left[nleft] = (need, i);
            nleft += 1;
        } else {
            kept.push(i);
        }
    }
    let left = &mut left[..nleft];
    left.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
    let mut nleft = left.len();
    loop {
        if kept.len() >= n {
            return None;
        }
        match hull.min_offset_outside_among(points, kept, MAX_DIM, scale) {
            Err(HullError::Flat { .. }) if nleft > 0 => {
                // Every superset of the kept wrenches is as good: add the next most likely one.
                nleft -= 1;
                let i = left[nleft].1;
                let at = kept.partition_point(|&k| k < i);
                kept.insert(at, i);
            }
            Ok(Some(v)) if v <= -d * cos => return Some(v),
            _ => return None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ascent::grasp_at;
    use crate::closure::{MinNorm, nearest_point};
    use crate::sampling::{sample_generic_set, task_rng};
    use crate::surface::{StarSurface, sample_uniform};
    use crate::{QualityParams, WrenchSpace};

    /// Runs the filtered path on every separated set the nearest point does not certify and
    /// compares it with the whole shadow; returns (applied, equal bits, sets tried, wrenches kept
    /// summed over the applied sets).
    fn compare(sets: &[WrenchSpace]) -> (usize, usize, usize, usize) {
        let (mut applied, mut same_bits, mut tried, mut kept_sum) = (0, 0, 0, 0);
        let mut hull = HullWorkspace::new();
        let mut shadow = HullWorkspace::new();
        let mut kept = Vec::new();
        let mut corral = Vec::new();
        for w in sets {
            let (pts, scale) = (w.points(), w.scale());
            let tol = 1e-10 * scale;
            let mut x = [0.0; MAX_DIM];
            if nearest_point(pts, tol, &mut corral, &mut x) != MinNorm::Separated
                || corral.len() == MAX_DIM
            {
                continue;
            }
            let Ok(Some(want)) = shadow.min_offset_outside(pts, MAX_DIM, scale) else {
                continue;
            };
            tried += 1;
            let Some(v) = min_offset_filtered(pts, &x, &corral, scale, tol, &mut hull, &mut kept)
            else {
                continue;
            };
            applied += 1;
            kept_sum += kept.len();
            assert!(
                (v - want).abs() <= 1e-12 * scale,
                "filtered {v} vs shadow {want}"
            );
            same_bits += (v == want) as usize;
            // The reported facet: a facet of the full hull (indices into `pts`) at that offset.
            let (verts, normal, off) = hull.min_facet().unwrap();
            assert_eq!(off, v);
            assert!(kept.len() < pts.len());
            let support = pts
                .iter()
                .map(|p| (0..MAX_DIM).map(|k| normal[k] * p[k]).sum::<f64>())
                .fold(f64::NEG_INFINITY, f64::max);
            assert!(support <= v + 1e-10 * scale);
            for &i in verts {
                let on: f64 = (0..MAX_DIM).map(|k| normal[k] * pts[i as usize][k]).sum();
                assert!((on - v).abs() <= 1e-10 * scale, "vertex {i} off the facet");
            }
        }
        (applied, same_bits, tried, kept_sum)
    }

    #[test]
    fn the_filtered_shadow_gives_the_whole_shadows_minimum() {
        let mut sets = Vec::new();
        for (m, l) in [(3usize, 8usize), (4, 8), (3, 16), (2, 8), (3, 4)] {
            let p = QualityParams {
                mu: 0.5,
                edges: l,
                torque_scale: 1.0,
            };
            for g in sample_generic_set(91, 300, m, 2.0) {
                sets.push(WrenchSpace::from_grasp(&g, &p).unwrap());
            }
        }
        let (applied, same_bits, tried, _) = compare(&sets);
        eprintln!("generic: filtered {applied} of {tried}, {same_bits} bit-identical");
        // The path must actually apply (a silent fallback everywhere would pass the values).
        assert!(
            tried > 800 && applied * 10 > tried * 8,
            "{applied} of {tried}"
        );
    }

    /// On the sets of `cargo bench -p grasp-wrench --bench quality` (2,000 D(2) grasps, 3 × 8
    /// wrenches, µ = 0.5): how many wrenches the filter keeps and how many sets fall back to the
    /// whole shadow (printed with `--nocapture`; the README's figures).
    #[test]
    fn the_filter_keeps_few_wrenches_on_the_benchs_sets() {
        let p = QualityParams {
            mu: 0.5,
            edges: 8,
            torque_scale: 1.0,
        };
        let sets: Vec<WrenchSpace> = sample_generic_set(1, 2000, 3, 2.0)
            .iter()
            .map(|g| WrenchSpace::from_grasp(g, &p).unwrap())
            .collect();
        let (applied, _, tried, kept) = compare(&sets);
        let mean = kept as f64 / applied.max(1) as f64;
        eprintln!(
            "bench sets: {tried} separated without the certificate, {applied} through the subset \
             shadow keeping {mean:.1} of 24 wrenches on average, {} whole shadows",
            tried - applied
        );
        assert!(
            tried > 1500 && tried - applied < tried / 50,
            "{applied} of {tried}"
        );
        assert!(mean < 13.0, "{mean}");
    }

    #[test]
    fn the_filtered_shadow_agrees_on_surface_grasps_at_low_friction() {
        let s = StarSurface::bottle();
        let mut rng = task_rng(8, 0);
        let uv = sample_uniform(&s, &mut rng, 300);
        let mut sets = Vec::new();
        for mu in [0.1, 0.2, 0.5] {
            let p = QualityParams::with_mu(mu);
            for t in uv.chunks(3) {
                sets.push(WrenchSpace::from_grasp(&grasp_at(&s, t), &p).unwrap());
            }
        }
        let (applied, same_bits, tried, _) = compare(&sets);
        eprintln!("bottle: filtered {applied} of {tried}, {same_bits} bit-identical");
        assert!(tried > 100 && applied * 2 > tried, "{applied} of {tried}");
    }

    /// The distance from a cone by enumeration: the least residual over every subset whose
    /// least-squares coefficients are all positive (and the empty subset).
    fn cone_distance_by_enumeration(gens: &[Pt], b: &Pt) -> f64 {
        let m = gens.len();
        let mut best = dot(b, b).sqrt();
        for mask in 1u32..(1 << m) {
            let idx: Vec<usize> = (0..m).filter(|&i| mask >> i & 1 == 1).collect();
            let n = idx.len();
            if n > MAX_DIM {
                continue;
            }
            let g = nalgebra::DMatrix::from_fn(MAX_DIM, n, |r, c| gens[idx[c]][r]);
            let bb = nalgebra::DVector::from_fn(MAX_DIM, |r, _| b[r]);
            let Some(z) = (g.transpose() * &g).lu().solve(&(g.transpose() * &bb)) else {
                continue;
            };
            if z.iter().all(|&v| v > 0.0) {
                best = best.min((&g * z - &bb).norm());
            }
        }
        best
    }

    #[test]
    fn cone_distance_is_the_nonnegative_least_squares_residual() {
        use rand::Rng;
        let mut rng = task_rng(17, 0);
        for trial in 0..400 {
            let m = 1 + trial % 7;
            let gens: Vec<Pt> = (0..m)
                .map(|_| std::array::from_fn(|_| rng.random_range(-1.0..1.0)))
                .collect();
            let b: Pt = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
            let want = cone_distance_by_enumeration(&gens, &b);
            let got = cone_distance(&gens, &b, 0.0);
            assert!(
                (got - want).abs() <= 1e-9,
                "{got} vs {want} ({m} generators)"
            );
            // The early answer: below a threshold above the distance it says so.
            assert!(!cone_distance_at_least(&gens, &b, want * 1.01 + 1e-9));
            assert!(cone_distance_at_least(&gens, &b, want * 0.99 - 1e-9));
        }
    }

    #[test]
    fn a_chosen_subset_must_be_increasing_and_in_range() {
        let mut h = HullWorkspace::new();
        let pts = vec![[1.0; MAX_DIM]; 10];
        for bad in [&[3usize, 2][..], &[1, 1], &[0, 10]] {
            assert!(matches!(
                h.min_offset_outside_among(&pts, bad, MAX_DIM, 1.0),
                Err(HullError::BadInput { .. })
            ));
        }
        // Vertex numbers are 16-bit: a larger set is refused, not truncated.
        let many = vec![[1.0; MAX_DIM]; u16::MAX as usize];
        assert!(matches!(
            h.min_offset_outside_among(&many, &[0, 1, 2, 3, 4, 5, 6], MAX_DIM, 1.0),
            Err(HullError::BadInput { .. })
        ));
        // Nothing chosen: flat, not a panic.
        assert!(matches!(
            h.min_offset_outside_among(&pts, &[], MAX_DIM, 1.0),
            Err(HullError::Flat { .. })
        ));
        assert!(matches!(
            h.min_offset_outside_among(&pts, &[0, 1], 7, 1.0),
            Err(HullError::BadInput { .. })
        ));
    }
}
