//! Alg. 2: the multilevel optimisation.

use super::climb::hill_climb_unchecked;
use super::objective::{LevelObjective, Value};
use super::*;
use crate::{Hierarchy, Mesh, MeshError};
use serde::Serialize;
/// A planned grasp.
#[derive(Debug, Clone, Serialize)]
pub struct PlanResult {
    /// Faces of `F_0`.
    pub faces: Vec<u32>,
    /// Contact positions (face midpoints) in the input frame and units.
    pub contacts: Vec<[f64; 3]>,
    /// Inward unit normals in the input frame.
    pub normals: Vec<[f64; 3]>,
    /// Qµ (normalised frame, as in the paper).
    pub q: f64,
    /// R (normalised units).
    pub reach: f64,
    /// θ.
    pub theta: f64,
    /// Levels visited, coarsest first.
    pub levels: Vec<usize>,
    /// Hill-climbing steps per visited level, coarsest first.
    pub steps_per_level: Vec<usize>,
    /// Quality evaluations over all levels, counted as B counts them: distinct grasps whose θ was
    /// decided (memo hits are not counted). Each is decided exactly, most of them by a bound
    /// that proves they cannot beat the best so far.
    pub evaluations: usize,
    /// Of those, the grasps that went past the support bounds to the separation walk and,
    /// unless it separated the origin, the (possibly early-stopped) wrench hull.
    pub hull_evaluations: usize,
    /// Contact positions (normalised frame) after each level, coarsest first — the paths of
    /// B-fig12.
    pub path: Vec<Vec<[f64; 3]>>,
}

/// Alg. 2: refine on the top level, then extend and refine level by level down to `F_0`.
pub fn multilevel(
    h: &Hierarchy,
    init: &[u32],
    params: &PlanParams,
) -> Result<PlanResult, MeshError> {
    params.validate()?;
    let top = h.len() - 1;
    if h.level(top).face_count() < params.contacts {
        return Err(MeshError::InvalidParameter {
            name: "contacts",
            value: params.contacts.to_string(),
            reason: "the coarsest level has fewer faces than contacts",
        });
    }
    if init.len() != params.contacts
        || init
            .iter()
            .any(|&f| f as usize >= h.level(top).face_count())
    {
        return Err(MeshError::InvalidParameter {
            name: "init",
            value: format!("{init:?}"),
            reason: "needs one top-level face per contact",
        });
    }
    let mut cur = init.to_vec();
    let (mut levels, mut steps, mut path) = (Vec::new(), Vec::new(), Vec::new());
    let (mut evaluations, mut hulls) = (0, 0);
    let mut last = None;
    for l in (0..=top).rev() {
        if l < top {
            for f in cur.iter_mut() {
                *f = h.extend(l, *f);
            }
            // Two contacts may land on the same face; nudge duplicates to a ring neighbour.
            dedupe(h.level(l), &mut cur);
        }
        let mut obj = LevelObjective::new(h.level(l), *params)?;
        let (c, s) = hill_climb_unchecked(&mut obj, &cur);
        cur = c;
        hulls += obj.evaluations + obj.bounded;
        evaluations += obj.evaluations + obj.bounded + obj.pruned;
        levels.push(l);
        steps.push(s);
        path.push(
            cur.iter()
                .map(|&f| h.level(l).midpoints()[f as usize])
                .map(|p| [p.x, p.y, p.z])
                .collect(),
        );
        last = Some(obj.value_unchecked(&cur));
    }
    let v = last.unwrap_or(Value {
        theta: f64::NEG_INFINITY,
        q: 0.0,
        reach: f64::INFINITY,
    });
    Ok(result(
        h.level(0),
        cur,
        v,
        levels,
        steps,
        [evaluations, hulls],
        path,
    ))
}

fn dedupe(mesh: &Mesh, faces: &mut [u32]) {
    for i in 1..faces.len() {
        if faces[..i].contains(&faces[i]) {
            if let Some(&g) = mesh.ring(faces[i], 2).iter().find(|g| !faces.contains(g)) {
                faces[i] = g;
            }
        }
    }
}

pub(super) fn result(
    mesh: &Mesh,
    faces: Vec<u32>,
    v: Value,
    levels: Vec<usize>,
    steps: Vec<usize>,
    [evaluations, hull_evaluations]: [usize; 2],
    path: Vec<Vec<[f64; 3]>>,
) -> PlanResult {
    let t = mesh.transform();
    let contacts = faces
        .iter()
        .map(|&f| t.to_input(&mesh.midpoints()[f as usize]))
        .map(|p| [p.x, p.y, p.z])
        .collect();
    let normals = faces
        .iter()
        .map(|&f| -mesh.normals()[f as usize])
        .map(|n| [n.x, n.y, n.z])
        .collect();
    PlanResult {
        faces,
        contacts,
        normals,
        q: v.q,
        reach: v.reach,
        theta: v.theta,
        levels,
        steps_per_level: steps,
        evaluations,
        hull_evaluations,
        path,
    }
}
