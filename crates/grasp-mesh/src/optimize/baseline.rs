//! B §5.5–5.6's baselines (best of random reachable grasps, fingertip closing) and the ray caster.

use super::multilevel::{PlanResult, result};
use super::objective::{LevelObjective, Value};
use super::*;
use crate::{Mesh, MeshError, Vector3};
use rand::Rng;
/// Baseline of B §5.5: the best (by Q) of `n` random *reachable* face-midpoint grasps on `F_0`.
/// A grasp is drawn as a uniform first face and partners uniform among the faces within `m·r`
/// of it (a necessary condition for `R ≤ r`), and kept if `R ≤ r`. Returns the best grasp and
/// the number of draws it took.
pub fn best_of_random<R: Rng + ?Sized>(
    mesh: &Mesh,
    params: &PlanParams,
    n: usize,
    rng: &mut R,
) -> Result<(PlanResult, usize), MeshError> {
    params.validate()?;
    let m = params.contacts;
    let radius = m as f64 * params.reach;
    let mut obj = LevelObjective::new(mesh, *params)?;
    let mut best: Option<(Value, Vec<u32>)> = None;
    let (mut kept, mut draws) = (0usize, 0usize);
    let mids = mesh.midpoints();
    let nf = mesh.face_count() as u32;
    while kept < n && draws < n.saturating_mul(1000) {
        draws += 1;
        let first = rng.random_range(0..nf);
        let mut faces = vec![first];
        let mut tries = 0;
        while faces.len() < m && tries < 10_000 {
            tries += 1;
            let g = rng.random_range(0..nf);
            if !faces.contains(&g) && (mids[g as usize] - mids[first as usize]).norm() <= radius {
                faces.push(g);
            }
        }
        if faces.len() < m {
            continue;
        }
        let pts: Vec<Vector3> = faces.iter().map(|&f| mids[f as usize]).collect();
        if reachability(&pts) > params.reach {
            continue;
        }
        kept += 1;
        let v = obj.value_unchecked(&faces);
        if best.as_ref().is_none_or(|b| v.q > b.0.q) {
            best = Some((v, faces));
        }
    }
    let (v, faces) = best.ok_or_else(|| MeshError::Empty {
        path: mesh.name().into(),
        reason: "no reachable grasp found".into(),
    })?;
    Ok((
        result(
            mesh,
            faces,
            v,
            vec![0],
            vec![0],
            [obj.evaluations; 2],
            vec![],
        ),
        draws,
    ))
}

/// The first intersection of the ray `o + t·d`, `t > 0`, with the mesh (Möller–Trumbore over all
/// faces): the face and the distance.
pub fn ray_cast(mesh: &Mesh, o: &Vector3, d: &Vector3) -> Option<(u32, f64)> {
    let mut best: Option<(u32, f64)> = None;
    for (fi, f) in mesh.faces().iter().enumerate() {
        let [a, b, c] = f.map(|i| mesh.vertices()[i as usize]);
        let (e1, e2) = (b - a, c - a);
        let p = d.cross(&e2);
        let det = e1.dot(&p);
        if det.abs() < 1e-14 {
            continue;
        }
        let inv = 1.0 / det;
        let s = o - a;
        let u = s.dot(&p) * inv;
        if !(0.0..=1.0).contains(&u) {
            continue;
        }
        let q = s.cross(&e1);
        let v = d.dot(&q) * inv;
        if v < 0.0 || u + v > 1.0 {
            continue;
        }
        let t = e2.dot(&q) * inv;
        if t > 1e-12 && best.is_none_or(|b| t < b.1) {
            best = Some((fi as u32, t));
        }
    }
    best
}

/// Baseline of B §5.6, "automatic fingertip closing": for each contact of an initial grasp on a
/// coarse level, a virtual fingertip starts on the approach line `δ + 2n` outside the object
/// and moves along `−n` until it touches `F_0`; the touched face becomes the contact. A
/// fingertip that touches nothing leaves the grasp without that contact, which then scores
/// Q = 0.
pub fn fingertip_closing(
    coarse: &Mesh,
    fine: &Mesh,
    init: &[u32],
    params: &PlanParams,
) -> Result<PlanResult, MeshError> {
    params.validate()?;
    if init.len() != params.contacts || init.iter().any(|&f| f as usize >= coarse.face_count()) {
        return Err(MeshError::InvalidParameter {
            name: "init",
            value: format!("{init:?}"),
            reason: "needs one face of the coarse mesh per contact",
        });
    }
    let mut faces = Vec::new();
    for &f in init {
        let (p, n) = (coarse.midpoints()[f as usize], coarse.normals()[f as usize]);
        if let Some((hit, _)) = ray_cast(fine, &(p + n * 2.0), &(-n)) {
            faces.push(hit);
        }
    }
    let mut obj = LevelObjective::new(fine, *params)?;
    let v = if faces.len() == params.contacts
        && (0..faces.len()).all(|i| (0..i).all(|j| faces[i] != faces[j]))
    {
        obj.value_unchecked(&faces)
    } else {
        Value {
            theta: f64::NEG_INFINITY,
            q: 0.0,
            reach: f64::NAN,
        }
    };
    Ok(result(
        fine,
        faces,
        v,
        vec![0],
        vec![0],
        [obj.evaluations; 2],
        vec![],
    ))
}
