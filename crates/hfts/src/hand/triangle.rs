//! The hand-free model: sampled fingertip triangles, no kinematics (see the module docs).

use super::*;
use crate::{HftsError, PointCloud, Vector3};
use nalgebra::Rotation3;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::fmt::Debug;

/// A stored fingertip placement of the hand-free model: positions and fingertip (pad) normals
/// in the hand frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Placement {
    /// Fingertip positions.
    pub points: Vec<Vector3>,
    /// Fingertip pad normals (pointing out of the pad, toward the object).
    pub normals: Vec<Vector3>,
}

/// Parameters of the hand-free model's sampled placements.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TriangleHandParams {
    /// Fingertips (3 or 4: one thumb against 2 or 3 fingers).
    pub fingertips: usize,
    /// Range of the thumb-to-fingers aperture.
    pub aperture: (f64, f64),
    /// Largest spread between neighbouring fingers.
    pub spread: f64,
    /// Largest tilt of a pad normal away from the grasp centre (rad).
    pub tilt: f64,
    /// Placements sampled.
    pub samples: usize,
    /// Residuals are exact up to this (see [`ReachTable::query`]); `f64::INFINITY` for always.
    pub cap: f64,
}

impl Default for TriangleHandParams {
    fn default() -> Self {
        Self {
            fingertips: 3,
            aperture: (0.03, 0.16),
            spread: 0.08,
            tilt: 0.6,
            samples: 100_000,
            cap: 0.1,
        }
    }
}

enum Table {
    Three(ReachTable<Placement, 6>),
    Four(ReachTable<Placement, 12>),
}

/// The hand-free [`HandModel`]: sampled fingertip triangles (or quadrilaterals), no
/// kinematics, no body. See the module documentation.
pub struct TriangleHand {
    params: TriangleHandParams,
    table: Table,
}

impl TriangleHand {
    /// Samples the placements with `rng`.
    pub fn sample<R: Rng + ?Sized>(
        params: &TriangleHandParams,
        rng: &mut R,
    ) -> Result<Self, HftsError> {
        let m = params.fingertips;
        if !(3..=4).contains(&m) {
            return Err(HftsError::param(
                "fingertips",
                m,
                "the hand-free model has 3 or 4 fingertips",
            ));
        }
        let (a0, a1) = params.aperture;
        if !(a0.is_finite() && a1.is_finite() && a0 > 0.0 && a1 >= a0) || params.samples == 0 {
            return Err(HftsError::param(
                "aperture",
                format!("{a0}..{a1}, {} samples", params.samples),
                "needs 0 < min ≤ max and at least one sample",
            ));
        }
        let mut placements = Vec::with_capacity(params.samples);
        for _ in 0..params.samples {
            placements.push(sample_placement(params, rng));
        }
        let table = match m {
            3 => {
                Table::Three(ReachTable::new(entries::<6>(&placements), 1e-3)?.with_cap(params.cap))
            }
            _ => {
                Table::Four(ReachTable::new(entries::<12>(&placements), 1e-3)?.with_cap(params.cap))
            }
        };
        Ok(Self {
            params: *params,
            table,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &TriangleHandParams {
        &self.params
    }
}

fn entries<const K: usize>(placements: &[Placement]) -> Vec<([f64; K], Placement, f64)> {
    placements
        .iter()
        .map(|p| {
            let mut c = [0.0; K];
            code_unchecked(&p.points, &p.normals, &mut c);
            (c, p.clone(), 0.0)
        })
        .collect()
}

fn sample_placement<R: Rng + ?Sized>(p: &TriangleHandParams, rng: &mut R) -> Placement {
    let m = p.fingertips;
    let aperture = rng.random_range(p.aperture.0..=p.aperture.1);
    let mut points = Vec::with_capacity(m);
    // Thumb at −z, fingers at +z spread along x, all with some slack in y.
    points.push(Vector3::new(
        rng.random_range(-0.2..0.2) * p.spread,
        rng.random_range(-0.2..0.2) * p.spread,
        -aperture / 2.0,
    ));
    let total = rng.random_range(0.1..1.0) * p.spread * (m - 2) as f64;
    for k in 0..m - 1 {
        let x = if m == 2 {
            0.0
        } else {
            -total / 2.0 + total * k as f64 / (m - 2) as f64
        };
        points.push(Vector3::new(
            x,
            rng.random_range(-0.2..0.2) * p.spread,
            aperture / 2.0 + rng.random_range(-0.2..0.2) * aperture,
        ));
    }
    let c = points.iter().sum::<Vector3>() / m as f64;
    let normals = points
        .iter()
        .map(|q| {
            let toward = (c - q).normalize();
            // Tilt by a random angle ≤ tilt about a random axis orthogonal to `toward`.
            let mut axis = toward.cross(&Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ));
            if axis.norm() < 1e-9 {
                axis = toward.cross(&Vector3::x());
            }
            let rot = Rotation3::from_axis_angle(
                &nalgebra::Unit::new_normalize(axis),
                rng.random_range(0.0..=p.tilt),
            );
            rot * toward
        })
        .collect();
    Placement { points, normals }
}

impl TriangleHand {
    /// Fingertip positions and pad normals (inward surface normals) of valid targets.
    fn prepare(&self, targets: &[Target]) -> Result<([Vector3; 4], [Vector3; 4]), HftsError> {
        let m = self.params.fingertips;
        if targets.len() != m {
            return Err(HftsError::Hand(format!(
                "{} contacts for a {m}-fingertip hand",
                targets.len()
            )));
        }
        let mut pts = [Vector3::zeros(); 4];
        let mut ns = [Vector3::zeros(); 4];
        pads_of(targets, &mut pts, &mut ns)?;
        Ok((pts, ns))
    }

    fn lookup(
        &self,
        targets: &[Target],
        bound: Option<f64>,
    ) -> Result<Option<Reach<Placement>>, HftsError> {
        let (pts, ns) = self.prepare(targets)?;
        fn ask<const K: usize>(
            t: &ReachTable<Placement, K>,
            pts: &[Vector3],
            ns: &[Vector3],
            bound: Option<f64>,
        ) -> Result<Option<Reach<Placement>>, HftsError> {
            let c = code_of::<K>(pts, ns);
            let found = match bound {
                None => Some(t.query(&c)?),
                Some(b) => t.query_within(&c, b),
            };
            Ok(found.and_then(|(i, r)| t.reach(i, r)))
        }
        match &self.table {
            Table::Three(t) => ask(t, &pts[..3], &ns[..3], bound),
            Table::Four(t) => ask(t, &pts[..4], &ns[..4], bound),
        }
    }
}

/// The contact code of `pts` and `ns` (lengths `m` with `K = m(m − 1)`, as prepared).
fn code_of<const K: usize>(pts: &[Vector3], ns: &[Vector3]) -> [f64; K] {
    let mut c = [0.0; K];
    code_unchecked(pts, ns, &mut c);
    c
}

enum SubsetOf {
    Three(std::sync::Arc<Subset<6>>),
    Four(std::sync::Arc<Subset<12>>),
}

struct TriangleOracle<'s> {
    hand: &'s TriangleHand,
    sub: SubsetOf,
}

impl MoveOracle<Placement> for TriangleOracle<'_> {
    fn within(&mut self, targets: &[Target]) -> Result<Option<Reach<Placement>>, HftsError> {
        let (pts, ns) = self.hand.prepare(targets)?;
        let m = targets.len();
        Ok(match (&self.hand.table, &self.sub) {
            (Table::Three(t), SubsetOf::Three(s)) => t
                .query_subset(s, &code_of(&pts[..m], &ns[..m]))
                .and_then(|(i, r)| t.reach(i, r)),
            (Table::Four(t), SubsetOf::Four(s)) => t
                .query_subset(s, &code_of(&pts[..m], &ns[..m]))
                .and_then(|(i, r)| t.reach(i, r)),
            _ => unreachable!("the oracle is built from its hand's table"),
        })
    }

    fn residual_below(&mut self, targets: &[Target], bound: f64) -> Result<Option<f64>, HftsError> {
        let (pts, ns) = self.hand.prepare(targets)?;
        let m = targets.len();
        Ok(match (&self.hand.table, &self.sub) {
            (Table::Three(t), SubsetOf::Three(s)) => t
                .query_subset_below(s, &code_of(&pts[..m], &ns[..m]), bound)
                .map(|(_, r)| r),
            (Table::Four(t), SubsetOf::Four(s)) => t
                .query_subset_below(s, &code_of(&pts[..m], &ns[..m]), bound)
                .map(|(_, r)| r),
            _ => unreachable!("the oracle is built from its hand's table"),
        })
    }

    fn reaches(&mut self, targets: &[Target]) -> Result<bool, HftsError> {
        let (pts, ns) = self.hand.prepare(targets)?;
        let m = targets.len();
        Ok(match (&self.hand.table, &self.sub) {
            (Table::Three(t), SubsetOf::Three(s)) => {
                t.subset_reaches(s, &code_of(&pts[..m], &ns[..m]))
            }
            (Table::Four(t), SubsetOf::Four(s)) => {
                t.subset_reaches(s, &code_of(&pts[..m], &ns[..m]))
            }
            _ => unreachable!("the oracle is built from its hand's table"),
        })
    }
}

impl HandModel for TriangleHand {
    type Config = Placement;
    /// No body, nothing to collide: the object is not needed.
    type Object = ();

    fn prepare_object(
        &self,
        _cloud: &PointCloud,
        _mesh: Option<&grasp_mesh::Mesh>,
    ) -> Result<(), HftsError> {
        Ok(())
    }

    fn prepare_moving_oracle(&self) {
        match &self.table {
            Table::Three(t) => t.prepare_subsets(),
            Table::Four(t) => t.prepare_subsets(),
        }
    }

    fn moving_oracle<'s>(
        &'s self,
        targets: &[Target],
        moving: usize,
        bound: f64,
    ) -> Result<Box<dyn MoveOracle<Placement> + 's>, HftsError> {
        let (pts, ns) = self.prepare(targets)?;
        let m = targets.len();
        if moving >= m {
            return Err(HftsError::param("moving", moving, "no such fingertip"));
        }
        let free = code_dims_of(m, moving);
        let sub = match &self.table {
            Table::Three(t) => {
                SubsetOf::Three(t.shared_subset(&code_of(&pts[..m], &ns[..m]), &free, bound))
            }
            Table::Four(t) => {
                SubsetOf::Four(t.shared_subset(&code_of(&pts[..m], &ns[..m]), &free, bound))
            }
        };
        Ok(Box::new(TriangleOracle { hand: self, sub }))
    }

    fn fingertips(&self) -> usize {
        self.params.fingertips
    }

    fn reachability(&self, targets: &[Target]) -> Result<Reach<Placement>, HftsError> {
        self.lookup(targets, None)
            .map(|r| r.expect("an unbounded lookup always answers"))
    }

    fn reachability_within(
        &self,
        targets: &[Target],
        bound: f64,
    ) -> Result<Option<Reach<Placement>>, HftsError> {
        self.lookup(targets, Some(bound))
    }

    fn realise(
        &self,
        targets: &[Target],
        start: &Reach<Placement>,
        _object: &(),
    ) -> Result<Realisation<Placement>, HftsError> {
        let pl = &start.config;
        if targets.len() != pl.points.len() {
            return Err(HftsError::Hand(format!(
                "{} contacts for a {}-fingertip placement",
                targets.len(),
                pl.points.len()
            )));
        }
        let goal: Vec<Vector3> = targets.iter().map(|t| t.position).collect();
        let pose = rigid_fit(&pl.points, &goal);
        let fingertips: Vec<Vector3> = pl
            .points
            .iter()
            .map(|p| pose * nalgebra::Point3::from(*p))
            .map(|p| p.coords)
            .collect();
        let normals: Vec<Vector3> = pl.normals.iter().map(|n| pose.rotation * n).collect();
        let (position_errors, normal_errors) = contact_errors(&fingertips, &normals, targets);
        Ok(Realisation {
            config: pl.clone(),
            pose,
            position_errors,
            normal_errors,
            fingertips,
            collides: false,
            failure: None,
            contacts: targets.to_vec(),
            retargeted: false,
            contact_quality: None,
        })
    }
}
