//! The shadow construction (`HullWorkspace::min_offset_outside`) against the full hull: on
//! wrench sets whose origin the minimum-norm walk separates, the same minimum offset and the
//! same minimising facet; and the evaluator's `Q̃` and verdicts unchanged by it.

use grasp_wrench::ascent::grasp_at;
use grasp_wrench::closure::{MinNorm, min_norm_point};
use grasp_wrench::hull::HullWorkspace;
use grasp_wrench::sampling::{sample_generic_set, task_rng};
use grasp_wrench::surface::{StarSurface, sample_uniform};
use grasp_wrench::{Evaluator, QualityParams, WrenchSpace};

fn check(ws: &WrenchSpace, full: &mut HullWorkspace, shadow: &mut HullWorkspace) -> bool {
    let pts = ws.points();
    let scale = ws.scale();
    if min_norm_point(pts, 1e-9 * scale) != MinNorm::Separated {
        return false;
    }
    if full.compute(pts, 6, scale).is_err() {
        // Flat (or numerically hard) sets: the shadow must refuse them too.
        assert!(shadow.min_offset_outside(pts, 6, scale).is_err());
        return false;
    }
    let v = shadow
        .min_offset_outside(pts, 6, scale)
        .unwrap()
        .expect("a separated origin sees a facet");
    let want = full.min_offset();
    assert!(
        (v - want).abs() <= 1e-12 * scale,
        "shadow {v} vs full hull {want}"
    );
    let (fv, _, _) = full.min_facet().unwrap();
    let (sv, _, so) = shadow.min_facet().unwrap();
    assert!((so - v).abs() <= 1e-15 * scale);
    // Ties between distinct facets at the same offset are possible in principle; check the
    // minimiser's hyperplane instead of insisting on the same vertex set when they differ.
    if fv != sv {
        let second = full
            .facets()
            .filter(|(_, o)| (o - want).abs() <= 1e-12 * scale)
            .count();
        assert!(second > 1, "different minimising facets {fv:?} / {sv:?}");
    }
    for (n, o) in shadow.facets() {
        assert!(o < 1e-10 * scale, "kept a facet facing away: {o}");
        let support = pts
            .iter()
            .map(|p| (0..6).map(|k| n[k] * p[k]).sum::<f64>())
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(
            (support - o).abs() <= 1e-9 * scale,
            "not a supporting hyperplane"
        );
    }
    // The same faces: every hyperplane of a full-hull facet visible from the origin is a
    // hyperplane of the shadow, and back (non-simplicial faces may be triangulated
    // differently, so hyperplanes are compared, not simplices).
    let planes = |h: &HullWorkspace| -> Vec<(Vec<f64>, f64)> {
        h.facets()
            .filter(|(_, o)| *o < -1e-9 * scale)
            .map(|(n, o)| (n.to_vec(), o))
            .collect()
    };
    let (a, b) = (planes(full), planes(shadow));
    assert!(!b.is_empty());
    let same = |x: &(Vec<f64>, f64), y: &(Vec<f64>, f64)| {
        (x.1 - y.1).abs() <= 1e-9 * scale
            && x.0.iter().zip(&y.0).all(|(u, v)| (u - v).abs() <= 1e-7)
    };
    for x in &a {
        assert!(
            b.iter().any(|y| same(x, y)),
            "a visible face missing from the shadow"
        );
    }
    for y in &b {
        assert!(
            a.iter().any(|x| same(x, y)),
            "a shadow face that is not visible"
        );
    }
    true
}

#[test]
fn shadow_matches_full_hull_on_generic_sets() {
    let mut full = HullWorkspace::new();
    let mut shadow = HullWorkspace::new();
    let mut tested = 0;
    for (m, l) in [(3usize, 8usize), (4, 8), (3, 16), (2, 8)] {
        let p = QualityParams {
            mu: 0.5,
            edges: l,
            torque_scale: 1.0,
        };
        for g in sample_generic_set(77, 400, m, 2.0) {
            let ws = WrenchSpace::from_grasp(&g, &p).unwrap();
            tested += check(&ws, &mut full, &mut shadow) as usize;
        }
    }
    assert!(tested > 500, "only {tested} separated sets");
}

#[test]
fn shadow_matches_full_hull_on_surface_grasps() {
    // Contacts on the paper's bottle at low friction: many sets near the force-closure boundary.
    let s = StarSurface::bottle();
    let mut rng = task_rng(5, 0);
    let uv = sample_uniform(&s, &mut rng, 60);
    let mut full = HullWorkspace::new();
    let mut shadow = HullWorkspace::new();
    let mut tested = 0;
    for mu in [0.2, 0.5, 1.0] {
        let p = QualityParams::with_mu(mu);
        for t in uv.chunks(3) {
            let g = grasp_at(&s, t);
            let ws = WrenchSpace::from_grasp(&g, &p).unwrap();
            tested += check(&ws, &mut full, &mut shadow) as usize;
        }
    }
    assert!(tested > 10, "only {tested} separated sets");
}

#[test]
fn flat_sets_are_refused() {
    // Six points span at most a 5-simplex: flat in R⁶.
    let mut h = HullWorkspace::new();
    let pts: Vec<[f64; 6]> = (0..6)
        .map(|i| {
            let mut p = [0.0; 6];
            p[0] = 1.0;
            if i > 0 {
                p[i] = 1.0;
            }
            p
        })
        .collect();
    assert!(h.min_offset_outside(&pts, 6, 1.0).is_err());
}

#[test]
fn an_origin_inside_is_reported_not_computed() {
    // Force-closed sets: the origin is inside, the shadow's assumption fails, and the answer
    // says so instead of returning a value.
    let p = QualityParams::with_mu(0.5);
    let mut ev = Evaluator::new();
    let mut h = HullWorkspace::new();
    let mut tested = 0;
    for g in sample_generic_set(3, 3000, 3, 2.0) {
        if ev.q(&g, &p).unwrap() <= 0.0 {
            continue;
        }
        let w = WrenchSpace::from_grasp(&g, &p).unwrap();
        assert_eq!(h.min_offset_outside(w.points(), 6, w.scale()), Ok(None));
        tested += 1;
    }
    assert!(tested >= 10, "only {tested} force-closed sets");
}
