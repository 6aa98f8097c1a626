//! What the planner needs from a hand, the affine-invariant contact code, a generic
//! reachability table, and a hand-free model for tests and benchmarks.
//!
//! The planner is hand-agnostic: [`HandModel`] asks for the reachability residual and stored
//! configuration of an m-tuple of contacts (C Eq. 5, E Eq. 10–11) and for a realisation step.
//! `hand-kin` implements it for URDF hands; [`TriangleHand`] here is **not a hand**: a table of
//! sampled fingertip triangles (opposable "thumb against fingers" placements) whose
//! realisation is the rigid fit of the stored triangle onto the contacts, with no body to
//! collide. It exists so the planner, the gaiting search and their benchmarks run without a
//! kinematic model.

use crate::{HftsError, PointCloud, Vector3};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::fmt::Debug;

/// A contact target: position and the object's outward unit normal, in the object frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// Position.
    pub position: Vector3,
    /// Outward unit normal of the object surface.
    pub normal: Vector3,
}

/// The answer of a reachability query.
#[derive(Debug, Clone, PartialEq)]
pub struct Reach<C> {
    /// `R(λ) = ‖C(λ) − C(λ*)‖`.
    pub residual: f64,
    /// The stored configuration of `λ*`.
    pub config: C,
    /// Its adaptability `A` (E Eq. 12); 0 when the hand has none.
    pub adaptability: f64,
}

/// The result of realising a grasp with a hand.
#[derive(Debug, Clone, PartialEq)]
pub struct Realisation<C> {
    /// Final configuration (joints).
    pub config: C,
    /// Hand base pose in the object frame.
    pub pose: Isometry3<f64>,
    /// Per fingertip: distance from its contact target.
    pub position_errors: Vec<f64>,
    /// Per fingertip: angle (rad) between the fingertip normal and the inward target normal.
    pub normal_errors: Vec<f64>,
    /// Fingertip positions reached, object frame.
    pub fingertips: Vec<Vector3>,
    /// Whether the hand collides with the object or itself.
    pub collides: bool,
}

/// What the HFTS planner needs from a hand.
pub trait HandModel: Send + Sync {
    /// A hand configuration (joint values, for a real hand).
    type Config: Clone + Debug + Send + Sync;

    /// Fingertips a grasp uses (m).
    fn fingertips(&self) -> usize;

    /// Reachability of contacts (fingertip k at `targets[k]`): the residual of the nearest
    /// stored code and its configuration (E Eq. 11), the most adaptable among near-ties.
    fn reachability(&self, targets: &[Target]) -> Result<Reach<Self::Config>, HftsError>;

    /// Realises the grasp from the configuration a query returned: hand pose, joints, errors
    /// and the collision verdict against `object`.
    fn realise(
        &self,
        targets: &[Target],
        start: &Reach<Self::Config>,
        object: &PointCloud,
    ) -> Result<Realisation<Self::Config>, HftsError>;
}

/// Length of the code of `m` contacts: pairwise distances and normal differences.
pub const fn code_len(m: usize) -> usize {
    m * (m - 1)
}

/// The affine-invariant code of m contacts (D Eq. 1 for m = 3; pairwise distances then pairwise
/// normal differences for any m — 6 values for 3 contacts, 12 for 4, as E's `6 × (m − 2)`),
/// written into `out`. Pairs are taken in the order (0,1), (0,2), …, (1,2), ….
pub fn code_into(points: &[Vector3], normals: &[Vector3], out: &mut [f64]) {
    let m = points.len();
    let mut k = 0;
    for i in 0..m {
        for j in i + 1..m {
            out[k] = (points[i] - points[j]).norm();
            k += 1;
        }
    }
    for i in 0..m {
        for j in i + 1..m {
            out[k] = (normals[i] - normals[j]).norm();
            k += 1;
        }
    }
}

/// A reachability table: stored configurations with their contact codes (dimension `K =
/// m(m−1)`) in a k-d tree, queried for the nearest code; among codes within `tie` of the
/// nearest, the most adaptable wins (E's prioritised lookup).
#[derive(Debug, Clone)]
pub struct ReachTable<C, const K: usize> {
    tree: ImmutableKdTree<f64, K>,
    codes: Vec<[f64; K]>,
    configs: Vec<C>,
    adaptability: Vec<f64>,
    /// Near-tie tolerance on the residual.
    pub tie: f64,
    uniform_adaptability: bool,
}

impl<C: Clone, const K: usize> ReachTable<C, K> {
    /// A table from `(code, config, adaptability)` entries.
    pub fn new(entries: Vec<([f64; K], C, f64)>, tie: f64) -> Result<Self, HftsError> {
        if entries.is_empty() {
            return Err(HftsError::Hand("the reachability table is empty".into()));
        }
        if let Some(i) = entries
            .iter()
            .position(|(c, _, a)| !c.iter().all(|x| x.is_finite()) || !a.is_finite())
        {
            return Err(HftsError::Hand(format!(
                "reachability entry {i} has a non-finite code or adaptability"
            )));
        }
        let mut codes = Vec::with_capacity(entries.len());
        let mut configs = Vec::with_capacity(entries.len());
        let mut adaptability = Vec::with_capacity(entries.len());
        for (c, cfg, a) in entries {
            codes.push(c);
            configs.push(cfg);
            adaptability.push(a);
        }
        let uniform_adaptability = adaptability.iter().all(|a| *a == adaptability[0]);
        Ok(Self {
            tree: ImmutableKdTree::new_from_slice(&codes),
            codes,
            configs,
            adaptability,
            tie,
            uniform_adaptability,
        })
    }

    /// Entries.
    pub fn len(&self) -> usize {
        self.codes.len()
    }

    /// Never true (construction rejects empty tables).
    pub fn is_empty(&self) -> bool {
        self.codes.is_empty()
    }

    /// Entry `i`: code, configuration, adaptability.
    pub fn entry(&self, i: usize) -> (&[f64; K], &C, f64) {
        (&self.codes[i], &self.configs[i], self.adaptability[i])
    }

    /// Nearest stored code to `code`: `(index, residual)`, the most adaptable among entries
    /// within `tie` of the nearest.
    pub fn query(&self, code: &[f64; K]) -> (usize, f64) {
        let nn = self.tree.nearest_one::<SquaredEuclidean>(code);
        let best = nn.distance.sqrt();
        let mut pick = (nn.item as usize, best);
        if self.tie > 0.0 && !self.uniform_adaptability {
            let r = best + self.tie;
            for c in self.tree.within_unsorted::<SquaredEuclidean>(code, r * r) {
                let i = c.item as usize;
                let a = (self.adaptability[i], std::cmp::Reverse(i));
                if a > (self.adaptability[pick.0], std::cmp::Reverse(pick.0)) {
                    pick = (i, c.distance.sqrt());
                }
            }
        }
        pick
    }

    /// The [`Reach`] of entry `i` at residual `r`.
    pub fn reach(&self, i: usize, r: f64) -> Reach<C> {
        Reach {
            residual: r,
            config: self.configs[i].clone(),
            adaptability: self.adaptability[i],
        }
    }
}

/// Least-squares rigid transform `T` minimising `Σ ‖T aᵢ − bᵢ‖²` (Kabsch, with the reflection
/// fix).
pub fn rigid_fit(a: &[Vector3], b: &[Vector3]) -> Isometry3<f64> {
    let n = a.len() as f64;
    let ca = a.iter().sum::<Vector3>() / n;
    let cb = b.iter().sum::<Vector3>() / n;
    let mut h = Matrix3::zeros();
    for (x, y) in a.iter().zip(b) {
        h += (x - ca) * (y - cb).transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u.expect("u"), svd.v_t.expect("v"));
    let mut d = Matrix3::identity();
    if (vt.transpose() * u.transpose()).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = vt.transpose() * d * u.transpose();
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let t = cb - rot * ca;
    Isometry3::from_parts(Translation3::from(t), rot)
}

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
}

impl Default for TriangleHandParams {
    fn default() -> Self {
        Self {
            fingertips: 3,
            aperture: (0.03, 0.16),
            spread: 0.08,
            tilt: 0.6,
            samples: 100_000,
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
            3 => Table::Three(ReachTable::new(entries::<6>(&placements), 1e-3)?),
            _ => Table::Four(ReachTable::new(entries::<12>(&placements), 1e-3)?),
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
            code_into(&p.points, &p.normals, &mut c);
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

impl HandModel for TriangleHand {
    type Config = Placement;

    fn fingertips(&self) -> usize {
        self.params.fingertips
    }

    fn reachability(&self, targets: &[Target]) -> Result<Reach<Placement>, HftsError> {
        let m = self.params.fingertips;
        if targets.len() != m {
            return Err(HftsError::Hand(format!(
                "{} contacts for a {m}-fingertip hand",
                targets.len()
            )));
        }
        let mut pts = [Vector3::zeros(); 4];
        let mut ns = [Vector3::zeros(); 4];
        for (k, t) in targets.iter().enumerate() {
            if !(t
                .position
                .iter()
                .chain(t.normal.iter())
                .all(|x| x.is_finite()))
            {
                return Err(HftsError::Hand(format!("contact {k} is not finite")));
            }
            pts[k] = t.position;
            // Pad normals point into the object: the inward surface normal.
            ns[k] = -t.normal;
        }
        Ok(match &self.table {
            Table::Three(t) => {
                let mut c = [0.0; 6];
                code_into(&pts[..3], &ns[..3], &mut c);
                let (i, r) = t.query(&c);
                t.reach(i, r)
            }
            Table::Four(t) => {
                let mut c = [0.0; 12];
                code_into(&pts[..4], &ns[..4], &mut c);
                let (i, r) = t.query(&c);
                t.reach(i, r)
            }
        })
    }

    fn realise(
        &self,
        targets: &[Target],
        start: &Reach<Placement>,
        _object: &PointCloud,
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
        let position_errors = fingertips
            .iter()
            .zip(&goal)
            .map(|(a, b)| (a - b).norm())
            .collect();
        let normal_errors = pl
            .normals
            .iter()
            .zip(targets)
            .map(|(n, t)| {
                let nn = pose.rotation * n;
                nn.dot(&(-t.normal)).clamp(-1.0, 1.0).acos()
            })
            .collect();
        Ok(Realisation {
            config: pl.clone(),
            pose,
            position_errors,
            normal_errors,
            fingertips,
            collides: false,
        })
    }
}
