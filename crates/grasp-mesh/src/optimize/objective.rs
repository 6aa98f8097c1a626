//! The objective of one level: θ of face-midpoint grasps, memoised, with exact upper bounds.

use super::*;
use crate::{Mesh, MeshError, Vector3};
use grasp_wrench::bounds::SupportBounds;
use grasp_wrench::{Contact, Evaluator, Grasp, Point3};
use rustc_hash::FxHashMap as HashMap;
use serde::Serialize;

/// The value of one candidate grasp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Value {
    /// θ.
    pub theta: f64,
    /// Qµ.
    pub q: f64,
    /// R.
    pub reach: f64,
}

/// A grasp's faces, sorted, padded with `u32::MAX`: the memo key (no allocation per grasp).
type Key = [u32; MAX_CONTACTS];

/// Evaluates face-midpoint grasps on one level with memoisation (B §4.3's look-up table).
pub struct LevelObjective<'a> {
    pub(super) mesh: &'a Mesh,
    pub(super) params: PlanParams,
    eval: Evaluator,
    memo: HashMap<Key, Value>,
    bounds: HashMap<Key, f64>,
    support: SupportBounds,
    /// Grasps whose exact θ was computed (memo misses that may beat the best so far).
    pub evaluations: usize,
    /// Grasps dismissed by a support bound alone (no separation walk, no hull).
    pub pruned: usize,
    /// Grasps dismissed by the separation walk or by the hull stopped early, once θ ≤ the best
    /// so far was certain.
    pub bounded: usize,
    grasp: Grasp,
    pts: Vec<Vector3>,
    key: Key,
    /// Per face of the level: where its contact's wrenches start in `block_data`
    /// ([`UNKNOWN`] until first needed, [`BAD`] when they cannot be built). A face's wrenches
    /// do not depend on the grasp's other contacts, so each is computed once per level.
    block_of: Vec<u32>,
    block_data: Vec<[f64; 6]>,
}

/// A face whose wrenches were not needed yet.
const UNKNOWN: u32 = u32::MAX;
/// A face whose contact has no wrenches (a degenerate normal).
const BAD: u32 = u32::MAX - 1;

impl<'a> LevelObjective<'a> {
    /// An objective on `mesh`; errors when `params` are out of range ([`PlanParams::validate`]).
    pub fn new(mesh: &'a Mesh, params: PlanParams) -> Result<Self, MeshError> {
        params.validate()?;
        let contact = Contact::new(Point3::origin(), Vector3::z());
        Ok(Self {
            mesh,
            params,
            eval: Evaluator::new(),
            memo: HashMap::default(),
            bounds: HashMap::default(),
            support: SupportBounds::new(),
            evaluations: 0,
            pruned: 0,
            bounded: 0,
            grasp: Grasp::new(vec![contact; params.contacts], Point3::origin()),
            pts: Vec::with_capacity(params.contacts),
            key: [u32::MAX; MAX_CONTACTS],
            block_of: vec![UNKNOWN; mesh.faces().len()],
            block_data: Vec::new(),
        })
    }

    /// Checks that `faces` holds one face of the mesh per contact.
    pub(super) fn check(&self, faces: &[u32]) -> Result<(), MeshError> {
        if faces.len() != self.params.contacts {
            return Err(MeshError::InvalidParameter {
                name: "faces",
                value: faces.len().to_string(),
                reason: "one face per contact (PlanParams::contacts)",
            });
        }
        let n = self.mesh.faces().len();
        if let Some(f) = faces.iter().find(|&&f| f as usize >= n) {
            return Err(MeshError::InvalidParameter {
                name: "face",
                value: f.to_string(),
                reason: "not a face of this mesh level",
            });
        }
        Ok(())
    }

    /// θ of `faces` if it may exceed `threshold`, else `None` — exact: a grasp is skipped only
    /// when an upper bound of its θ is ≤ `threshold`. The bounds, cheapest first: the support of
    /// the wrenches in directions that recently certified a neighbour's loss, in the weakest
    /// facets of the last exactly evaluated grasp, then in the 12 coordinate directions (Qµ is at
    /// most the support of the wrench hull in any unit direction), then the nearest-facet-first
    /// hull stopped as soon as one of its facets certifies it ([`Evaluator::q_if_above_built`]).
    ///
    /// Errors: `faces` not one face of the mesh per contact.
    pub fn value_above(
        &mut self,
        faces: &[u32],
        threshold: f64,
    ) -> Result<Option<Value>, MeshError> {
        self.check(faces)?;
        Ok(self.value_above_unchecked(faces, threshold))
    }

    pub(super) fn value_above_unchecked(&mut self, faces: &[u32], threshold: f64) -> Option<Value> {
        self.load(faces);
        if let Some(v) = self.memo.get(&self.key) {
            return Some(*v);
        }
        if self.bounds.get(&self.key).is_some_and(|b| *b <= threshold) {
            return None;
        }
        let reach = reachability(&self.pts);
        let pen = theta(0.0, reach, self.params.reach, self.params.alpha);
        if !self.build_wrenches(faces) {
            return Some(Value {
                theta: pen,
                q: 0.0,
                reach,
            });
        }
        let w = self.eval.wrench_space();
        // θ ≤ threshold is certain once Qµ ≤ limit (and Qµ ≥ 0 always).
        let limit = threshold - pen;
        if self.support.certifies_at_most(w, faces, limit) {
            self.pruned += 1;
            self.bounds.insert(self.key, threshold);
            return None;
        }
        // The wrenches are built: evaluate them in place.
        match self.eval.q_if_above_built(limit) {
            None => {
                self.bounded += 1;
                self.support.learn_loss(&self.eval);
                self.bounds.insert(self.key, threshold);
                None
            }
            Some(q) => Some(self.record(faces, q, reach)),
        }
    }

    /// The wrenches of the loaded grasp on `faces` (what [`Evaluator::build_wrenches`] builds,
    /// bit for bit) into the evaluator, assembled from each face's block; `false` when a
    /// contact has none.
    fn build_wrenches(&mut self, faces: &[u32]) -> bool {
        let qp = self.params.quality();
        let per_contact = qp.wrenches_per_contact();
        for (i, &f) in faces.iter().enumerate() {
            if self.block_of[f as usize] == UNKNOWN {
                let start = self.block_data.len();
                // A failed block leaves nothing behind; a start past `BAD` cannot be stored.
                let ok = start + per_contact < BAD as usize
                    && self
                        .eval
                        .contact_wrenches(&self.grasp, i, &qp, &mut self.block_data)
                        .is_ok();
                self.block_of[f as usize] = if ok { start as u32 } else { BAD };
            }
        }
        let mut blocks: [&[[f64; 6]]; MAX_CONTACTS] = [&[]; MAX_CONTACTS];
        for (b, &f) in blocks.iter_mut().zip(faces) {
            let at = self.block_of[f as usize];
            if at == BAD {
                return false;
            }
            *b = &self.block_data[at as usize..at as usize + per_contact];
        }
        self.eval
            .build_wrenches_from_blocks(&blocks[..faces.len()])
            .is_ok()
    }

    /// θ, Q and R of the grasp on faces `faces` (contacts at the midpoints, inward normals,
    /// centre of mass at the normalised origin). Errors: `faces` not one face of the mesh per
    /// contact.
    pub fn value(&mut self, faces: &[u32]) -> Result<Value, MeshError> {
        self.check(faces)?;
        Ok(self.value_unchecked(faces))
    }

    pub(super) fn value_unchecked(&mut self, faces: &[u32]) -> Value {
        self.load(faces);
        if let Some(v) = self.memo.get(&self.key) {
            return *v;
        }
        let q = self
            .eval
            .q(&self.grasp, &self.params.quality())
            .unwrap_or(0.0);
        let reach = reachability(&self.pts);
        self.record(faces, q, reach)
    }

    /// Sets the memo key, the contact points and the grasp for `faces`.
    fn load(&mut self, faces: &[u32]) {
        self.key = [u32::MAX; MAX_CONTACTS];
        self.key[..faces.len()].copy_from_slice(faces);
        self.key.sort_unstable();
        self.pts.clear();
        for (i, &f) in faces.iter().enumerate() {
            let p = self.mesh.midpoints()[f as usize];
            self.pts.push(p);
            self.grasp.contacts[i] =
                Contact::new(Point3::from(p), -self.mesh.normals()[f as usize]);
        }
    }

    /// Counts and memoises an exact evaluation of the loaded grasp on `faces`; when it is
    /// force-closed, its weakest facets become the bound's facets, each with the mask of the
    /// contacts (slots of `faces`) its vertices belong to.
    fn record(&mut self, faces: &[u32], q: f64, reach: f64) -> Value {
        if q > 0.0 {
            self.support.learn_exact(&self.eval, faces);
        }
        let v = Value {
            theta: theta(q, reach, self.params.reach, self.params.alpha),
            q,
            reach,
        };
        self.evaluations += 1;
        self.memo.insert(self.key, v);
        v
    }
}
