//! The quasi-static check beside the simulation: which loads fixed contacts can hold within
//! the exact friction cones and the fingertip force limit, as second-order cone programmes
//! solved by clarabel.
//!
//! Unknowns are the contact forces `f_i ∈ ℝ³` (on the object). Each lies in its friction cone
//! `‖f_i − (f_i·n̂_i) n̂_i‖ ≤ µ f_{n,i}` with `f_{n,i} = −n_i·f_i` (`n_i` the outward surface
//! normal) and in the ball `‖f_i‖ ≤ f_max` (the controller's limit). Force and torque balance
//! with the external wrench are equalities.

use crate::error::positive;
use crate::{AdaptError, Vector3};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
    SupportedConeT::{NonnegativeConeT, SecondOrderConeT, ZeroConeT},
};

/// A contact on the object: position and outward unit normal (same frame as the load).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Position.
    pub position: Vector3,
    /// Outward unit surface normal.
    pub normal: Vector3,
}

/// The solution of a quasi-static problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Statics {
    /// The contact forces on the object.
    pub forces: Vec<Vector3>,
    /// For [`least_forces`]: `Σ f_n`; for [`max_load`]: the largest load, N.
    pub value: f64,
}

fn check(contacts: &[Contact], mu: f64, f_max: f64) -> Result<(), AdaptError> {
    positive("mu", mu)?;
    positive("max_force", f_max)?;
    if contacts.is_empty() {
        return Err(AdaptError::param("contacts", 0, "at least one contact"));
    }
    for c in contacts {
        let ok = c
            .position
            .iter()
            .chain(c.normal.iter())
            .all(|x| x.is_finite())
            && (c.normal.norm() - 1.0).abs() < 1e-6;
        if !ok {
            return Err(AdaptError::param(
                "contacts",
                format!("{:?}", c),
                "positions finite, normals unit",
            ));
        }
    }
    Ok(())
}

/// A unit vector orthogonal to `n`, and the third of the right-handed triple.
fn tangents(n: &Vector3) -> (Vector3, Vector3) {
    let a = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let t1 = n.cross(&a).normalize();
    (t1, n.cross(&t1))
}

/// Dense rows → CSC.
fn csc(rows: &[Vec<f64>], n: usize) -> CscMatrix<f64> {
    let m = rows.len();
    let (mut colptr, mut rowval, mut nzval) = (vec![0usize], Vec::new(), Vec::new());
    for j in 0..n {
        for (i, r) in rows.iter().enumerate() {
            if r[j] != 0.0 {
                rowval.push(i);
                nzval.push(r[j]);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

/// Builds and solves: `load` = `Some(d)` maximises λ with the load `λ d` at `point`;
/// `None` minimises `Σ f_n` against the fixed external wrench `(force, torque)`.
fn solve(
    contacts: &[Contact],
    mu: f64,
    f_max: f64,
    wrench: (Vector3, Vector3),
    load: Option<(Vector3, Vector3)>,
) -> Result<Option<Statics>, AdaptError> {
    let m = contacts.len();
    let n = 3 * m + usize::from(load.is_some());
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut b: Vec<f64> = Vec::new();
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
    // Balance: Σ f_i (+ λ d) = −F, Σ r_i × f_i (+ λ c × d) = −τ.
    for axis in 0..3 {
        let mut r = vec![0.0; n];
        for i in 0..m {
            r[3 * i + axis] = 1.0;
        }
        if let Some((d, _)) = load {
            r[3 * m] = d[axis];
        }
        rows.push(r);
        b.push(-wrench.0[axis]);
    }
    for axis in 0..3 {
        let mut r = vec![0.0; n];
        for (i, c) in contacts.iter().enumerate() {
            // (p × f)_axis = Σ_k ε_{axis j k} p_j f_k.
            let p = c.position;
            let e = Vector3::ith(axis, 1.0);
            // coefficient of f: (e × p)·? — (p × f)·e = f·(e × p).
            let coef = e.cross(&p);
            for k in 0..3 {
                r[3 * i + k] = coef[k];
            }
        }
        if let Some((d, point)) = load {
            r[3 * m] = point.cross(&d)[axis];
        }
        rows.push(r);
        b.push(-wrench.1[axis]);
    }
    cones.push(ZeroConeT(6));
    for (i, c) in contacts.iter().enumerate() {
        let (t1, t2) = tangents(&c.normal);
        // s = (µ(−n·f), t1·f, t2·f) = b − A f with b = 0.
        let mut r0 = vec![0.0; n];
        let mut r1 = vec![0.0; n];
        let mut r2 = vec![0.0; n];
        for k in 0..3 {
            r0[3 * i + k] = mu * c.normal[k];
            r1[3 * i + k] = -t1[k];
            r2[3 * i + k] = -t2[k];
        }
        rows.extend([r0, r1, r2]);
        b.extend([0.0, 0.0, 0.0]);
        cones.push(SecondOrderConeT(3));
        // s = (f_max, f).
        rows.push(vec![0.0; n]);
        b.push(f_max);
        for k in 0..3 {
            let mut r = vec![0.0; n];
            r[3 * i + k] = -1.0;
            rows.push(r);
            b.push(0.0);
        }
        cones.push(SecondOrderConeT(4));
    }
    let mut q = vec![0.0; n];
    if load.is_some() {
        let mut r = vec![0.0; n];
        r[3 * m] = -1.0;
        rows.push(r);
        b.push(0.0);
        cones.push(NonnegativeConeT(1));
        q[3 * m] = -1.0;
    } else {
        for (i, c) in contacts.iter().enumerate() {
            for k in 0..3 {
                q[3 * i + k] = -c.normal[k];
            }
        }
    }
    // A small quadratic term makes the least-force solution unique.
    let reg = 1e-6;
    let p = {
        let mut colptr = vec![0usize];
        let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
        for j in 0..n {
            if j < 3 * m {
                rowval.push(j);
                nzval.push(reg);
            }
            colptr.push(rowval.len());
        }
        CscMatrix::new(n, n, colptr, rowval, nzval)
    };
    let a = csc(&rows, n);
    let settings = DefaultSettings {
        verbose: false,
        ..Default::default()
    };
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
        .map_err(|e| AdaptError::Solver(format!("{e:?}")))?;
    solver.solve();
    let s = &solver.solution;
    match s.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            let forces: Vec<Vector3> = (0..m)
                .map(|i| Vector3::new(s.x[3 * i], s.x[3 * i + 1], s.x[3 * i + 2]))
                .collect();
            let value = if load.is_some() {
                s.x[3 * m].max(0.0)
            } else {
                contacts
                    .iter()
                    .zip(&forces)
                    .map(|(c, f)| -c.normal.dot(f))
                    .sum()
            };
            Ok(Some(Statics { forces, value }))
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Ok(None),
        other => Err(AdaptError::Solver(format!("clarabel stopped: {other:?}"))),
    }
}

/// The least contact forces (least `Σ f_n`) that balance the external wrench `(force,
/// torque)` (torque about the frame's origin) on the object, or `None` when no forces within
/// the cones and the limit do.
pub fn least_forces(
    contacts: &[Contact],
    mu: f64,
    f_max: f64,
    force: Vector3,
    torque: Vector3,
) -> Result<Option<Statics>, AdaptError> {
    check(contacts, mu, f_max)?;
    if !force.iter().chain(torque.iter()).all(|x| x.is_finite()) {
        return Err(AdaptError::param(
            "wrench",
            format!("{force:?}, {torque:?}"),
            "force and torque must be finite",
        ));
    }
    solve(contacts, mu, f_max, (force, torque), None)
}

/// The largest load along unit direction `dir` applied at `point` (e.g. the weight at the
/// centre of mass) the contacts can hold: `value` in newtons. Zero when none (e.g. the
/// contacts are not force-closed and gravity pulls them apart).
pub fn max_load(
    contacts: &[Contact],
    mu: f64,
    f_max: f64,
    dir: Vector3,
    point: Vector3,
) -> Result<Statics, AdaptError> {
    check(contacts, mu, f_max)?;
    let nd = dir.norm();
    if !(nd.is_finite() && nd > 0.0 && point.iter().all(|x| x.is_finite())) {
        return Err(AdaptError::param(
            "dir",
            format!("{dir:?}"),
            "a finite non-zero direction",
        ));
    }
    let d = dir / nd;
    Ok(solve(
        contacts,
        mu,
        f_max,
        (Vector3::zeros(), Vector3::zeros()),
        Some((d, point)),
    )?
    .unwrap_or(Statics {
        forces: vec![Vector3::zeros(); contacts.len()],
        value: 0.0,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two opposing fingertips squeezing a box's sides: the largest vertical load is
    /// `2 µ f_n` with `f_n² (1 + µ²) = f_max²` (each force on the cone's edge and the ball).
    #[test]
    fn two_finger_pinch_holds_two_mu_fn() {
        let c = [
            Contact {
                position: Vector3::new(-0.03, 0.0, 0.0),
                normal: -Vector3::x(),
            },
            Contact {
                position: Vector3::new(0.03, 0.0, 0.0),
                normal: Vector3::x(),
            },
        ];
        let (mu, fmax) = (0.5, 2.0);
        let s = max_load(&c, mu, fmax, -Vector3::z(), Vector3::zeros()).unwrap();
        let fn_ = fmax / (1.0f64 + mu * mu).sqrt();
        assert!((s.value - 2.0 * mu * fn_).abs() < 1e-5, "{}", s.value);
        // Least forces for half that load: f_n = load / (2µ) each.
        let w = 0.5 * s.value;
        let l = least_forces(&c, mu, fmax, Vector3::new(0.0, 0.0, -w), Vector3::zeros())
            .unwrap()
            .unwrap();
        assert!((l.value - w / mu).abs() < 1e-4, "{} vs {}", l.value, w / mu);
        // More than the maximum is infeasible.
        let none = least_forces(
            &c,
            mu,
            fmax,
            Vector3::new(0.0, 0.0, -1.01 * s.value),
            Vector3::zeros(),
        )
        .unwrap();
        assert!(none.is_none());
    }

    #[test]
    fn bad_input_is_an_error() {
        let c = [Contact {
            position: Vector3::zeros(),
            normal: Vector3::x(),
        }];
        assert!(max_load(&c, 0.0, 1.0, -Vector3::z(), Vector3::zeros()).is_err());
        assert!(max_load(&c, 0.5, -1.0, -Vector3::z(), Vector3::zeros()).is_err());
        assert!(max_load(&[], 0.5, 1.0, -Vector3::z(), Vector3::zeros()).is_err());
        assert!(max_load(&c, 0.5, 1.0, Vector3::zeros(), Vector3::zeros()).is_err());
        let nan = [Contact {
            position: Vector3::new(f64::NAN, 0.0, 0.0),
            normal: Vector3::x(),
        }];
        assert!(least_forces(&nan, 0.5, 1.0, Vector3::zeros(), Vector3::zeros()).is_err());
        let nan_force = Vector3::new(0.0, 0.0, f64::NAN);
        assert!(least_forces(&c, 0.5, 1.0, nan_force, Vector3::zeros()).is_err());
    }
}
