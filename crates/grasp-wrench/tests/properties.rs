//! Invariants of Qµ, Q̃µ, force closure and the sensitivity, on random and on degenerate input.

#[path = "support/seeded.rs"]
mod seeded;

use grasp_wrench::sampling::{sample_generic, sample_generic_set, task_rng};
use grasp_wrench::{
    Contact, Evaluator, ForceClosure, Grasp, Point3, QualityParams, SensitivityParams, Vector3,
    WrenchError, WrenchSpace, tangent_basis,
};
use proptest::prelude::*;

fn symmetric(m: usize) -> Grasp {
    let positions: Vec<Point3> = (0..m)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / m as f64;
            Point3::new(a.cos(), a.sin(), 0.1 * (i as f64 - 1.0))
        })
        .collect();
    let normals: Vec<Vector3> = positions.iter().map(|p| -p.coords).collect();
    Grasp::from_points(&positions, &normals, Point3::origin())
}

/// A grasp with explicit tangents, so that rigid motions act on the cones exactly.
fn with_tangents(g: &Grasp) -> Grasp {
    let contacts = g
        .contacts
        .iter()
        .map(|c| {
            let n = c.normal.normalize();
            let (t1, t2) = tangent_basis(&n);
            Contact::with_tangents(c.position, n, t1, t2)
        })
        .collect();
    Grasp::new(contacts, g.com)
}

/// Force-closed grasps from D(2) at µ = 1 (about 16 % of samples).
fn force_closed_sample(seed: u64, count: usize) -> Vec<Grasp> {
    let mut ev = Evaluator::new();
    let p = QualityParams::with_mu(1.0);
    let mut out = Vec::new();
    let mut rng = task_rng(seed, 0);
    while out.len() < count {
        let g = sample_generic(&mut rng, 3, 2.0);
        if ev.q(&g, &p).unwrap() > 0.0 {
            out.push(g);
        }
    }
    out
}

#[test]
fn symmetric_grasps_are_force_closed_only_with_friction() {
    let mut ev = Evaluator::new();
    for m in [3, 4, 5] {
        let g = symmetric(m);
        assert!(
            ev.q(&g, &QualityParams::with_mu(0.5)).unwrap() > 0.0,
            "m = {m}"
        );
        assert_eq!(ev.q(&g, &QualityParams::with_mu(0.0)).unwrap(), 0.0);
    }
    // Two antipodal contacts with friction are not force-closed (no torque about their axis).
    let g = Grasp::from_points(
        &[Point3::new(1.0, 0.0, 0.0), Point3::new(-1.0, 0.0, 0.0)],
        &[Vector3::new(-1.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0)],
        Point3::origin(),
    );
    let r = ev.analyse(&g, &QualityParams::with_mu(0.5)).unwrap();
    assert_eq!(r.q, 0.0);
    assert!(
        r.closure.in_closed_hull(),
        "the origin lies on the boundary: {r:?}"
    );
    assert!(!r.closure.is_force_closed());
}

#[test]
fn fast_paths_agree_with_the_full_hull() {
    let grasps = sample_generic_set(11, 3000, 3, 2.0);
    let mut ev = Evaluator::new();
    for mu in [0.2, 0.5, 1.0, 2.0] {
        let p = QualityParams::with_mu(mu);
        for (i, g) in grasps.iter().enumerate() {
            let r = ev.analyse(g, &p).unwrap();
            let q = ev.q(g, &p).unwrap();
            let fc = ev.force_closure(g, &p).unwrap();
            assert!((q - r.q).abs() <= 1e-12, "grasp {i} µ {mu}: {q} vs {}", r.q);
            assert_eq!(fc, r.closure, "grasp {i} µ {mu}");
            assert_eq!(fc.is_force_closed(), q > 0.0);
            if r.q > 0.0 {
                assert_eq!(r.q_signed, r.q, "Q̃ = Q where Q > 0");
            } else {
                assert!(r.q_signed <= 0.0);
            }
        }
    }
}

#[test]
fn sensitivity_matches_the_literal_definition() {
    let grasps = sample_generic_set(5, 400, 3, 2.0);
    let mut ev = Evaluator::new();
    let p = QualityParams::default();
    for sp in [
        SensitivityParams::default(),
        SensitivityParams {
            a: 0.0,
            b: 2.0,
            n: 7,
        },
    ] {
        for g in &grasps {
            let fast = ev.sensitivity(g, &p, &sp).unwrap();
            let naive = ev.sensitivity_naive(g, &p, &sp).unwrap();
            assert!(
                (fast - naive).abs() <= 1e-9 * (1.0 + naive.abs()),
                "{fast} vs {naive}"
            );
            assert!(fast >= 0.0);
        }
    }
}

#[test]
fn quality_is_monotone_in_friction() {
    let mut ev = Evaluator::new();
    for g in force_closed_sample(3, 100)
        .iter()
        .chain(sample_generic_set(4, 200, 4, 2.0).iter())
    {
        let mut last = 0.0;
        for i in 0..=30 {
            let q = ev.q(g, &QualityParams::with_mu(i as f64 * 0.1)).unwrap();
            assert!(
                q >= last - 1e-12,
                "Q fell from {last} to {q} at µ = {}",
                i as f64 * 0.1
            );
            last = q;
        }
    }
}

#[test]
fn bad_input_gives_typed_errors() {
    let mut ev = Evaluator::new();
    let good = symmetric(3);
    let p = QualityParams::default();
    assert_eq!(
        ev.q(&Grasp::new(vec![], Point3::origin()), &p),
        Err(WrenchError::NoContacts)
    );
    let mut g = good.clone();
    g.contacts[1].position.x = f64::NAN;
    assert_eq!(
        ev.q(&g, &p),
        Err(WrenchError::NonFinite {
            index: 1,
            what: "position"
        })
    );
    let mut g = good.clone();
    g.contacts[2].normal = Vector3::zeros();
    assert_eq!(ev.q(&g, &p), Err(WrenchError::ZeroNormal { index: 2 }));
    // A huge but finite normal is the same direction, not "zero length".
    let mut g = good.clone();
    g.contacts[2].normal *= 1e200;
    let (a, b) = (ev.q(&g, &p).unwrap(), ev.q(&good, &p).unwrap());
    assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    let mut g = good.clone();
    g.contacts[0].normal.y = f64::INFINITY;
    assert_eq!(
        ev.q(&g, &p),
        Err(WrenchError::NonFinite {
            index: 0,
            what: "normal"
        })
    );
    let mut g = good.clone();
    g.com.z = f64::NAN;
    assert_eq!(ev.q(&g, &p), Err(WrenchError::NonFiniteCom));
    for mu in [-0.1, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            ev.q(&good, &QualityParams::with_mu(mu)),
            Err(WrenchError::InvalidFriction { .. })
        ));
    }
    assert_eq!(
        ev.q(&good, &QualityParams { edges: 2, ..p }),
        Err(WrenchError::TooFewEdges { edges: 2 })
    );
    assert!(matches!(
        ev.q(
            &good,
            &QualityParams {
                torque_scale: 0.0,
                ..p
            }
        ),
        Err(WrenchError::InvalidTorqueScale { .. })
    ));
    let mut g = good.clone();
    g.contacts[0].tangents = Some([Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.0, 0.0, 1.0)]);
    assert_eq!(ev.q(&g, &p), Err(WrenchError::BadTangents { index: 0 }));
    let sp = SensitivityParams {
        a: 1.0,
        b: 0.5,
        n: 10,
    };
    assert!(matches!(
        ev.sensitivity(&good, &p, &sp),
        Err(WrenchError::InvalidInterval { .. })
    ));
    assert!(WrenchSpace::from_points(vec![[f64::NAN; 6]]).is_err());
    assert!(WrenchSpace::from_points(vec![[1e200; 6]]).is_err());
    let mut g = good.clone();
    g.contacts[0].position.x = 1e200;
    assert!(matches!(ev.q(&g, &p), Err(WrenchError::OutOfRange { .. })));
    let mut g = good.clone();
    g.com.y = -1e150;
    assert!(matches!(ev.q(&g, &p), Err(WrenchError::OutOfRange { .. })));
    // Tiny but valid scales still give defined answers.
    let tiny = symmetric(3).translated(&Vector3::zeros());
    let tiny = Grasp::new(
        tiny.contacts
            .iter()
            .map(|c| Contact::new(c.position * 1e-150, c.normal))
            .collect(),
        Point3::origin(),
    );
    let r = ev.analyse(&tiny, &p).unwrap();
    assert!(r.q.is_finite() && r.q_signed.is_finite());
}

#[test]
fn degenerate_wrench_sets_have_defined_results() {
    let mut ev = Evaluator::new();
    let p = QualityParams::default();
    // One contact: the wrench set is flat (rank ≤ 3).
    let one = Grasp::from_points(
        &[Point3::new(1.0, 0.0, 0.0)],
        &[Vector3::new(-1.0, 0.0, 0.0)],
        Point3::origin(),
    );
    let r = ev.analyse(&one, &p).unwrap();
    assert_eq!(r.q, 0.0);
    assert!(
        r.rank < 6 && r.q_signed < 0.0 && r.q_signed.is_finite(),
        "{r:?}"
    );
    // Coincident contacts.
    let c = Contact::new(Point3::new(0.3, 0.2, 0.1), Vector3::new(0.0, 0.0, -1.0));
    let g = Grasp::new(vec![c, c, c], Point3::origin());
    let r = ev.analyse(&g, &p).unwrap();
    assert_eq!(r.q, 0.0);
    assert!(r.q_signed.is_finite());
    // Non-unit normals are normalised.
    let mut scaled = symmetric(3);
    for c in &mut scaled.contacts {
        c.normal *= 7.5;
    }
    let a = ev.q(&symmetric(3), &p).unwrap();
    let b = ev.q(&scaled, &p).unwrap();
    assert!((a - b).abs() < 1e-12);
    // All-zero wrenches.
    let w = WrenchSpace::from_points(vec![[0.0; 6]; 10]).unwrap();
    let r = ev.analyse_of(&w);
    assert_eq!((r.q, r.closure), (0.0, ForceClosure::Boundary));
    // A flat set whose relative interior holds the origin is in the closed hull, not force-closed.
    let mut pts = Vec::new();
    for k in 0..5 {
        let mut a = [0.0; 6];
        a[k] = 1.0;
        pts.push(a);
        a[k] = -1.0;
        pts.push(a);
    }
    let r = ev.analyse_of(&WrenchSpace::from_points(pts).unwrap());
    assert_eq!(r.closure, ForceClosure::Boundary);
    assert_eq!(r.rank, 5);
    // The cross-polytope in R⁶: Q = 1/√6.
    let mut pts = Vec::new();
    for k in 0..6 {
        let mut a = [0.0; 6];
        a[k] = 1.0;
        pts.push(a);
        a[k] = -1.0;
        pts.push(a);
    }
    let r = ev.analyse_of(&WrenchSpace::from_points(pts).unwrap());
    assert!((r.q - 1.0 / 6f64.sqrt()).abs() < 1e-12, "{r:?}");
}

fn arb_grasp() -> impl Strategy<Value = Grasp> {
    (any::<u64>(), 2usize..6).prop_map(|(seed, m)| {
        let mut rng = task_rng(seed, 0);
        sample_generic(&mut rng, m, 2.0)
    })
}

fn rotation(axis: [f64; 3], angle: f64) -> nalgebra::Rotation3<f64> {
    let a = Vector3::new(axis[0], axis[1], axis[2]);
    let a = if a.norm() < 1e-6 {
        Vector3::z()
    } else {
        a.normalize()
    };
    nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(a), angle)
}

proptest! {
    #![proptest_config(seeded::config(200))]

    #[test]
    fn translation_invariance(g in arb_grasp(), t in prop::array::uniform3(-5.0f64..5.0), mu in 0.1f64..2.0) {
        let p = QualityParams::with_mu(mu);
        let mut ev = Evaluator::new();
        let a = ev.analyse(&g, &p).unwrap();
        let b = ev.analyse(&g.translated(&Vector3::new(t[0], t[1], t[2])), &p).unwrap();
        prop_assert!((a.q - b.q).abs() <= 1e-9, "{} vs {}", a.q, b.q);
        prop_assert!((a.q_signed - b.q_signed).abs() <= 1e-9);
    }

    #[test]
    fn rotation_invariance_with_explicit_tangents(g in arb_grasp(), axis in prop::array::uniform3(-1.0f64..1.0), angle in 0.0f64..6.3) {
        let p = QualityParams::with_mu(0.8);
        let g = with_tangents(&g);
        let r = rotation(axis, angle);
        let rotated = Grasp::new(
            g.contacts.iter().map(|c| {
                let [t1, t2] = c.tangents.unwrap();
                Contact::with_tangents(r * c.position, r * c.normal, r * t1, r * t2)
            }).collect(),
            r * g.com,
        );
        let mut ev = Evaluator::new();
        let a = ev.analyse(&g, &p).unwrap();
        let b = ev.analyse(&rotated, &p).unwrap();
        prop_assert!((a.q - b.q).abs() <= 1e-9 && (a.q_signed - b.q_signed).abs() <= 1e-9);
    }

    #[test]
    fn permutation_invariance(g in arb_grasp(), seed in any::<u64>()) {
        let p = QualityParams::with_mu(1.0);
        let mut perm = g.clone();
        let mut rng = task_rng(seed, 1);
        use rand::seq::SliceRandom;
        perm.contacts.shuffle(&mut rng);
        let mut ev = Evaluator::new();
        let a = ev.analyse(&g, &p).unwrap();
        let b = ev.analyse(&perm, &p).unwrap();
        prop_assert!((a.q - b.q).abs() <= 1e-9 && (a.q_signed - b.q_signed).abs() <= 1e-9);
        prop_assert_eq!(a.closure, b.closure);
    }

    #[test]
    fn monotone_in_mu(g in arb_grasp(), mu in 0.0f64..3.0, dmu in 0.0f64..1.0) {
        let mut ev = Evaluator::new();
        let a = ev.q(&g, &QualityParams::with_mu(mu)).unwrap();
        let b = ev.q(&g, &QualityParams::with_mu(mu + dmu)).unwrap();
        prop_assert!(b >= a - 1e-12);
    }

    #[test]
    fn signed_equals_q_where_positive(g in arb_grasp(), mu in 0.0f64..3.0) {
        let p = QualityParams::with_mu(mu);
        let mut ev = Evaluator::new();
        let q = ev.q(&g, &p).unwrap();
        let qs = ev.q_signed(&g, &p).unwrap();
        if q > 0.0 { prop_assert!((q - qs).abs() <= 1e-12); } else { prop_assert!(qs <= 1e-9); }
    }
}

fn wild_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        -3.0f64..3.0,
        Just(0.0),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(-f64::INFINITY),
        Just(1e300),
        Just(-1e-300),
        Just(f64::MIN_POSITIVE),
        any::<f64>(),
    ]
}

proptest! {
    #![proptest_config(seeded::config(400))]

    /// Whatever the input, every entry point returns a value or a typed error: no panic, no NaN.
    #[test]
    fn arbitrary_input_never_panics_or_gives_nan(
        vals in prop::collection::vec(wild_f64(), 6..36),
        com in prop::array::uniform3(wild_f64()),
        mu in wild_f64(),
        edges in 0usize..10,
        coincide in any::<bool>(),
    ) {
        let m = vals.len() / 6;
        let mut contacts: Vec<Contact> = (0..m)
            .map(|i| {
                let v = &vals[6 * i..6 * i + 6];
                Contact::new(Point3::new(v[0], v[1], v[2]), Vector3::new(v[3], v[4], v[5]))
            })
            .collect();
        if coincide && m > 1 {
            contacts[1] = contacts[0];
        }
        let g = Grasp::new(contacts, Point3::new(com[0], com[1], com[2]));
        let p = QualityParams { mu, edges, torque_scale: 1.0 };
        let mut ev = Evaluator::new();
        if let Ok(r) = ev.analyse(&g, &p) {
            prop_assert!(r.q.is_finite() && r.q_signed.is_finite() && r.q >= 0.0);
        }
        if let Ok(q) = ev.q(&g, &p) {
            prop_assert!(q.is_finite() && q >= 0.0);
        }
        let _ = ev.force_closure(&g, &p);
        if let Ok(s) = ev.sensitivity(&g, &p, &SensitivityParams::default()) {
            prop_assert!(s.is_finite());
        }
    }
}

#[test]
fn q_if_above_is_exact_about_the_threshold() {
    let mut ev = Evaluator::new();
    let p = QualityParams::with_mu(1.0);
    let grasps = sample_generic_set(21, 1500, 3, 2.0);
    let mut stopped_early = 0;
    for (i, g) in grasps.iter().enumerate() {
        let q = ev.q(g, &p).unwrap();
        for t in [-0.1, 0.0, 0.02, 0.05, 0.1, q - 1e-6, q + 1e-6] {
            match ev.q_if_above(g, &p, t).unwrap() {
                Some(v) => {
                    assert!(q > t, "grasp {i}: Q = {q} ≤ t = {t} but reported above");
                    assert!((v - q).abs() <= 1e-12, "grasp {i}: {v} vs {q}");
                }
                None => {
                    assert!(q <= t + 1e-12, "grasp {i}: Q = {q} > t = {t} but dismissed");
                    if q > 0.0 {
                        stopped_early += 1;
                    }
                }
            }
        }
    }
    assert!(
        stopped_early > 10,
        "the bounded path was exercised ({stopped_early})"
    );
}

/// The directions the evaluator hands out as bounds really are: after a dismissal the wrenches'
/// support in `bound_direction` is at most the threshold (negative when the walk separated the
/// origin), and after an exact value the weak facets are unit directions, the first one the
/// weakest, whose supports are ≥ Q, and whose normals rebuilt from the same wrenches agree.
#[test]
fn bound_directions_certify_what_they_claim() {
    let mut ev = Evaluator::new();
    let p = QualityParams::with_mu(1.0);
    let grasps = sample_generic_set(23, 1500, 3, 2.0);
    let support = |w: &WrenchSpace, d: &[f64; 6]| {
        w.points()
            .iter()
            .map(|x| (0..6).map(|k| x[k] * d[k]).sum::<f64>())
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let (mut separated, mut hull_stops, mut exact) = (0, 0, 0);
    for (i, g) in grasps.iter().enumerate() {
        let q = ev.q(g, &p).unwrap();
        for t in [0.0, 0.02, q - 1e-6] {
            if t < 0.0 {
                continue;
            }
            match ev.q_if_above(g, &p, t).unwrap() {
                None => {
                    let Some(d) = ev.bound_direction() else {
                        continue;
                    };
                    let norm = d.iter().map(|x| x * x).sum::<f64>().sqrt();
                    assert!((norm - 1.0).abs() < 1e-9, "grasp {i}: |d| = {norm}");
                    let h = support(ev.wrench_space(), &d);
                    assert!(h <= t + 1e-9, "grasp {i}: support {h} > threshold {t}");
                    if q == 0.0 && h < 0.0 {
                        separated += 1;
                    } else {
                        hull_stops += 1;
                    }
                }
                Some(v) => {
                    let facets: Vec<_> = ev.weak_facets(8).collect();
                    assert!(!facets.is_empty(), "grasp {i}");
                    assert_eq!(Some(facets[0].normal), ev.weakest_direction(), "grasp {i}");
                    for f in &facets {
                        let h = support(ev.wrench_space(), &f.normal);
                        assert!(h >= v - 1e-9, "grasp {i}: support {h} < Q {v}");
                        let a = f.normal_in(ev.wrench_space()).unwrap();
                        let b = f.direction_in(ev.wrench_space()).unwrap();
                        for k in 0..6 {
                            assert!((a[k] - f.normal[k]).abs() < 1e-6, "grasp {i}");
                            assert!((a[k] - b[k]).abs() < 1e-6, "grasp {i}");
                        }
                    }
                    exact += 1;
                }
            }
        }
    }
    assert!(
        separated > 100 && hull_stops > 10 && exact > 10,
        "separated {separated}, hull stops {hull_stops}, exact {exact}"
    );
}

/// The support bounds never dismiss a grasp that beats the limit, and on a sequence of similar
/// grasps (one contact moved at a time) they settle most of the losers without a hull.
#[test]
fn support_bounds_are_exact_and_useful() {
    use grasp_wrench::bounds::SupportBounds;
    let p = QualityParams::with_mu(0.5);
    let mut rng = task_rng(21, 0);
    let mut ev = Evaluator::new();
    let mut exact = Evaluator::new();
    let mut sb = SupportBounds::new();
    let mut cur = force_closed_sample(8, 1).remove(0);
    let mut ids: Vec<u32> = vec![0, 1, 2];
    let mut best = exact.q(&cur, &p).unwrap();
    let (mut certified, mut losers) = (0, 0);
    for step in 0..3000u32 {
        let mut g = cur.clone();
        let i = (step % 3) as usize;
        let fresh = sample_generic(&mut rng, 3, 2.0);
        g.contacts[i] = fresh.contacts[i];
        let mut gi = ids.clone();
        gi[i] = 3 + step;
        let q = exact.q(&g, &p).unwrap();
        let limit = 0.9 * best;
        let w = ev.build_wrenches(&g, &p).unwrap();
        if sb.certifies_at_most(w, &gi, limit) {
            assert!(q <= limit + 1e-12, "certified {q} <= {limit}");
            certified += 1;
        } else {
            match ev.q_if_above_built(limit) {
                None => {
                    assert!(q <= limit + 1e-12);
                    sb.learn_loss(&ev);
                }
                Some(v) => {
                    assert!((v - q).abs() <= 1e-12, "{v} vs {q}");
                    if v > 0.0 {
                        sb.learn_exact(&ev, &gi);
                    }
                }
            }
        }
        losers += (q <= limit) as usize;
        if q > best {
            best = q;
            cur = g;
            ids = gi;
        }
    }
    assert!(
        certified * 2 > losers,
        "{certified} of {losers} losers certified"
    );
    // A negative or NaN limit is never certified (Qµ ≥ 0).
    let w = ev.build_wrenches(&cur, &p).unwrap();
    assert!(!sb.certifies_at_most(w, &ids, -1.0));
    assert!(!sb.certifies_at_most(w, &ids, f64::NAN));
}

proptest! {
    /// A grasp's wrench space assembled from per-contact blocks is `build`'s, bit for bit, at
    /// any friction (µ = 0 included) and edge count; a degenerate contact's block is an error.
    #[test]
    fn per_contact_blocks_assemble_the_built_space(g in arb_grasp(), mu in 0.0f64..2.0, edges in 3usize..12, zero in any::<bool>()) {
        let p = QualityParams { mu: if zero { 0.0 } else { mu }, edges, torque_scale: 0.7 };
        let mut ev = Evaluator::new();
        let want = ev.build_wrenches(&g, &p).unwrap().points().to_vec();
        let mut data = Vec::new();
        let mut starts = Vec::new();
        for i in 0..g.contacts.len() {
            starts.push(data.len());
            ev.contact_wrenches(&g, i, &p, &mut data).unwrap();
        }
        starts.push(data.len());
        let blocks: Vec<&[[f64; 6]]> = starts.windows(2).map(|w| &data[w[0]..w[1]]).collect();
        let got = ev.build_wrenches_from_blocks(&blocks).unwrap().points().to_vec();
        prop_assert_eq!(got, want);
        let mut bad = g.clone();
        bad.contacts[0].normal = Vector3::zeros();
        let before = data.len();
        prop_assert!(ev.contact_wrenches(&bad, 0, &p, &mut data).is_err());
        prop_assert_eq!(data.len(), before, "a failed block leaves nothing behind");
        prop_assert!(ev.contact_wrenches(&g, g.contacts.len(), &p, &mut data).is_err());
        prop_assert!(ev.build_wrenches_from_blocks(&[]).is_err());
    }
}
