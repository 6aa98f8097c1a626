//! Parametric surfaces, the ascent machinery and the Dirichlet fit.

use grasp_wrench::ascent::{
    AscentParams, LowFrictionParams, ascend_signed_quality, gradient_ascent, grasp_at,
    synthesize_low_friction,
};
use grasp_wrench::dirichlet::{
    Dirichlet, EnclosingTriangle, chi_square_test, digamma, inverse_digamma, trigamma,
};
use grasp_wrench::sampling::task_rng;
use grasp_wrench::surface::{ParametricSurface, paper_a_surfaces, sample_uniform};
use grasp_wrench::{Evaluator, QualityParams};

#[test]
fn surfaces_are_closed_smooth_and_have_inward_normals() {
    for s in paper_a_surfaces() {
        let mut rng = task_rng(1, 0);
        for uv in sample_uniform(&s, &mut rng, 500) {
            let (p, n) = s.eval(uv);
            let (f, g) = s.shape().value_grad(&p.coords);
            assert!(
                f.abs() < 1e-9,
                "{}: point off the surface (F = {f})",
                s.name()
            );
            assert!((n.norm() - 1.0).abs() < 1e-12);
            assert!(n.dot(&g) < 0.0, "{}: normal must point inward", s.name());
            // Star-shaped: the surface point seen from the centre is unique along its ray.
            let w = p.coords.normalize();
            let inner = s.shape().value_grad(&(w * (p.coords.norm() * 0.5))).0;
            assert!(inner < 0.0);
        }
        let c = s.centre_of_mass();
        assert!(
            s.shape().value_grad(&c.coords).0 < 0.0,
            "{}: centre of mass inside",
            s.name()
        );
    }
}

#[test]
fn uniform_sampling_follows_area() {
    // On the egg, the fraction of samples above z = 0 must match the area fraction, estimated
    // independently by summing area elements on a fine grid.
    let s = &paper_a_surfaces()[3];
    let (nu, nv) = (400, 400);
    let (mut top, mut all) = (0.0, 0.0);
    for i in 0..nu {
        for j in 0..nv {
            let uv = [
                (i as f64 + 0.5) * std::f64::consts::TAU / nu as f64,
                (j as f64 + 0.5) * std::f64::consts::PI / nv as f64,
            ];
            let a = s.area_element(uv);
            all += a;
            if s.eval(uv).0.z > 0.0 {
                top += a;
            }
        }
    }
    let mut rng = task_rng(2, 0);
    let samples = sample_uniform(s, &mut rng, 20_000);
    let frac =
        samples.iter().filter(|&&uv| s.eval(uv).0.z > 0.0).count() as f64 / samples.len() as f64;
    assert!(
        (frac - top / all).abs() < 0.015,
        "sampled {frac} vs area {}",
        top / all
    );
}

#[test]
fn active_facet_gradient_matches_plain_finite_differences() {
    let surfaces = paper_a_surfaces();
    let mut ev = Evaluator::new();
    let mut ev2 = Evaluator::new();
    let qp = QualityParams::with_mu(0.6);
    let params = AscentParams {
        step: 0.02,
        steps: 1,
        fd_step: 1e-5,
    };
    let mut compared = 0;
    for (si, s) in surfaces.iter().enumerate() {
        let mut rng = task_rng(3, si as u64);
        for _ in 0..10 {
            let start = sample_uniform(s, &mut rng, 3);
            let mut a = start.clone();
            let mut b = start.clone();
            ascend_signed_quality(s, &mut a, &params, &qp, &mut ev).unwrap();
            gradient_ascent(s, &mut b, &params, |g| ev2.q_signed(g, &qp)).unwrap();
            let diff: f64 = a
                .iter()
                .zip(&b)
                .map(|(x, y)| (x[0] - y[0]).abs() + (x[1] - y[1]).abs())
                .sum();
            // Both take the same single step unless a kink lies within ±h.
            if diff < 1e-6 {
                compared += 1;
            }
        }
    }
    assert!(compared >= 36, "only {compared} of 40 steps agree");
}

#[test]
fn algorithm_1_raises_low_friction_quality() {
    let s = &paper_a_surfaces()[0];
    let mut ev = Evaluator::new();
    let params = LowFrictionParams {
        rounds: 10,
        ascent: AscentParams {
            steps: 20,
            ..Default::default()
        },
        ..Default::default()
    };
    let mut rng = task_rng(4, 0);
    let (mut better, total) = (0, 8);
    for _ in 0..total {
        let mut c = sample_uniform(s, &mut rng, 3);
        let before = ev
            .q_signed(&grasp_at(s, &c), &QualityParams::with_mu(0.2))
            .unwrap();
        let after = synthesize_low_friction(s, &mut c, &params, &mut ev).unwrap();
        if after > before {
            better += 1;
        }
    }
    assert!(better >= 6, "Alg. 1 improved only {better} of {total}");
}

#[test]
fn special_functions() {
    assert!((digamma(1.0) + 0.577_215_664_901_532_9).abs() < 1e-12);
    assert!((digamma(0.5) + 1.963_510_026_021_423_5).abs() < 1e-12);
    assert!((trigamma(1.0) - std::f64::consts::PI.powi(2) / 6.0).abs() < 1e-12);
    for x in [0.05, 0.3, 1.0, 2.2273, 9.87, 100.0] {
        assert!((inverse_digamma(digamma(x)) - x).abs() < 1e-9 * x.max(1.0));
    }
}

#[test]
fn dirichlet_fit_recovers_its_parameters() {
    let truth = Dirichlet {
        alpha: [1.0001, 2.2273, 9.8739],
    };
    let mut rng = task_rng(5, 0);
    let pts: Vec<[f64; 3]> = (0..50_000).map(|_| truth.sample(&mut rng)).collect();
    let fit = Dirichlet::fit(&pts).unwrap();
    for k in 0..3 {
        assert!(
            (fit.alpha[k] - truth.alpha[k]).abs() / truth.alpha[k] < 0.04,
            "{:?}",
            fit.alpha
        );
    }
    let test = chi_square_test(&pts, &fit, 10, 1_000_000, &mut rng).unwrap();
    assert!(
        test.p_value > 0.001,
        "a correct model must not be rejected: {test:?}"
    );
    let wrong = Dirichlet {
        alpha: [2.0, 2.0, 5.0],
    };
    let test = chi_square_test(&pts, &wrong, 10, 200_000, &mut rng).unwrap();
    assert!(
        test.p_value < 1e-6,
        "a wrong model must be rejected: {test:?}"
    );
    assert!(Dirichlet::fit(&[]).is_err());
    assert!(Dirichlet::fit(&[[0.0, 0.5, 0.5], [0.2, 0.3, 0.5]]).is_err());
}

#[test]
fn enclosing_triangle_contains_and_maps_samples() {
    let mut rng = task_rng(6, 0);
    use rand::Rng;
    let pts: Vec<[f64; 2]> = (0..2000)
        .map(|_| {
            let q: f64 = rng.random_range(0.001..0.3);
            let s: f64 = q * rng.random_range(1.6..40.0f64).min(1.0 / q);
            [q, s]
        })
        .collect();
    let t = EnclosingTriangle::fit(&pts).unwrap();
    let len1 = (t.e1[0].powi(2) + t.e1[1].powi(2)).sqrt();
    let len2 = (t.e2[0].powi(2) + t.e2[1].powi(2)).sqrt();
    assert!((len1 - len2).abs() < 1e-12, "equal edges");
    let mut touches = 0;
    for p in &pts {
        let x = t.to_simplex(*p);
        assert!(x.iter().all(|&v| v > 0.0 && v < 1.0), "{x:?}");
        let back = t.from_simplex(x);
        assert!((back[0] - p[0]).abs() < 1e-12 && (back[1] - p[1]).abs() < 1e-12);
        if x[2] < 1e-6 {
            touches += 1;
        }
    }
    assert!(
        touches >= 1,
        "the far side touches a sample: the triangle is the smallest"
    );
    assert!(EnclosingTriangle::fit(&[[1.0, 0.0]]).is_err());
    assert!(EnclosingTriangle::fit(&[[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]]).is_err());
}
