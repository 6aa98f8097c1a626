//! Whole-hand grasp realisation (C §4.4, done as one optimisation) and the acceptance test that
//! says whether a realised grasp is executable.
//!
//! **Realisation.** One bounded Levenberg–Marquardt problem over the hand's base pose (6 DOF, a
//! left perturbation rotating about the contacts' centroid) and every actuated DOF together
//! (couplings and mimic joints folded in, as everywhere in this crate), minimising
//! - the pads' distances from their contacts (weight 1, metres; a round fingertip's pad is the
//!   point of its sphere facing the contact's inward normal, [`crate::hand::Fingertip::pad_toward`],
//!   which rolls with the hand: inside its cap the pad faces the normal exactly and the term's
//!   Jacobian is the sphere centre's),
//! - the pad normals' differences from the inward surface normals (`normal_weight` metres per
//!   unit of normal difference; zero for a round fingertip inside its cap),
//! - each pad's height over the object's surface (the pad rests *on* the surface, which closes
//!   the grasp fingers onto it; weight `height_weight`),
//! - a hinge penalty on every sample point of every link's collision shapes that lies deeper
//!   than its allowance in the object (`penetration_weight` per metre of depth; the allowance is
//!   `-clearance` for the body — it is pushed `clearance` off the surface — and `tip_allowance`
//!   for the grasp fingertips' own links, whose pads press into the surface when tilted),
//! - a weak pull of the joints toward the start configuration (`regularisation` metres per
//!   radian), which keeps the solution near the table's self-collision-free sample.
//!
//! **Approach.** The pads do not go onto the contacts at once: the problem is first solved with
//! every target moved `approach` (15 mm) out along its contact normal and the pads hovering
//! that far over the surface (the height term asks for the offset), then in `approach_steps`
//! (2) equal steps down to the contacts, each stage warm-started from the last (at most
//! `approach_iterations` iterations off the surface, `iterations` on it) — the hand
//! approaching and closing as an executed grasp does. Started on the contacts, links that the
//! rigid fit puts inside the object are pushed out along the surface normal of the *nearest*
//! surface sample, which deep inside can point through the object; hovering, they start
//! shallower.
//!
//! **Polish** (the toolkit's extension, off by default, on with [`RealiseParams::extended`] as in
//! `grasp plan` and the success matrix). When the last stage leaves some pad off its contact by
//! more than acceptance's `max_pad_error` but by at most `polish_within` (10 mm), one more stage
//! runs on the contacts with the normal weight cut to `polish_normal_weight` (0.002, a tenth of
//! the default `normal_weight`): where no configuration near
//! the start matches both the contacts and their normals, the normal term holds the pads a few
//! millimetres off, while acceptance asks the pads to be on their contacts and judges their
//! tilt only through force closure at the realised contacts and the fingertip-link depth.
//! Realisations already within the tolerance are not touched.
//!
//! Joint limits are bounds: every step is projected onto them. The object enters through
//! [`ObjectModel::local_distance`] (a tangent-plane distance to the nearest of dense surface
//! samples; gradients are the sample normals). The start is the table's configuration with the
//! fingers no grasp fingertip uses set to the least-penetrating of three postures (straight,
//! flexed, extended) and the base pose from the least-squares rigid fit of the pads onto the
//! contacts (at the first stage's offset; a round fingertip's sphere centre onto the centre it
//! takes touching its contact). [`Realiser::start_cost`] is that start's objective: it
//! ranks candidate starts before any is optimised (see `TableHand::with_screening`).
//!
//! Simplifications, said plainly: self-collision is not a term of the objective — it is tested
//! in acceptance (exactly, with parry), and the regularisation keeps solutions near the
//! self-collision-free table sample; the penetration term samples link surfaces (every
//! `spacing`, vertices included), so a link can dip between samples by at most about
//! `spacing²/(8 r)` for a surface of radius `r`.
//!
//! **Acceptance** ([`Realiser::judge`]) is stricter than the optimisation and evaluated on the
//! true surface when the mesh is known: every pad within `max_pad_error` of its contact (or,
//! re-targeted, within `max_retarget` of it: the contact then moves to where the pad touches)
//! and within `max_pad_height` of the surface, force closure at the realised contacts (the surface
//! points nearest the pads, with the surface's normals) at the planner's µ, no body link deeper
//! than `max_penetration` in the object and no grasp fingertip link deeper than
//! `max_tip_penetration` (link surface samples every `accept_spacing` against the exact signed
//! distance, and object surface samples inside the link shapes), and no self-collision.

use crate::collision::CollisionModel;
use crate::hand::Hand;
use crate::object::ObjectModel;
use crate::{HandError, Workspace};
use grasp_wrench::{Contact, Evaluator, Grasp, QualityParams};
use hfts::Vector3;
use hfts::hand::{Failure, Target};
use nalgebra::{DMatrix, DVector, Isometry3, Point3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

mod closing;
pub use closing::Closed;

/// A link sample is asked its exact signed distance (a BVH projection onto the mesh, about
/// 1.4 µs) only where the local distance (the lattice of the nearest samples' tangent planes)
/// puts it less than this outside the surface; the others count as outside. Measured on 15
/// accepted or nearly accepted Allegro grasps of six scans (mustard, soup can, banana, mug,
/// sugar box, bunny; `examples/realise_time.rs`): the local distance was within 0.32 mm of the
/// exact one wherever the exact one was under 3 mm, no sample the exact distance put inside had a
/// local value above 0.03 mm, and the samples above 2 mm (70 % of the 5 mm band used before, none
/// of them inside) cost two thirds of the acceptance test. 1.5 mm keeps a margin of 4–5 times
/// the largest error seen, and equals the acceptance test's link sampling.
pub(crate) const EXACT_BELOW: f64 = 0.0015;

/// Most stages an approach may take ([`RealiseParams::approach_steps`]).
pub const MAX_APPROACH_STEPS: usize = 64;

/// Parameters of the realisation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RealiseParams {
    /// Levenberg–Marquardt iterations at most.
    pub iterations: usize,
    /// Metres per unit of pad-normal difference.
    pub normal_weight: f64,
    /// Weight of each pad's height over the surface.
    pub height_weight: f64,
    /// Weight of penetration depth (per metre).
    pub penetration_weight: f64,
    /// Clearance the body links are pushed off the surface.
    pub clearance: f64,
    /// Depth the grasp fingertips' own links may sink in without penalty.
    pub tip_allowance: f64,
    /// Metres per radian pulling the joints toward the start configuration.
    pub regularisation: f64,
    /// Spacing of the link surface samples of the penetration term.
    pub spacing: f64,
    /// Approach: the pads are first placed this far out along the contacts' normals (the
    /// hand hovering off the object), then moved in over `approach_steps` stages to the
    /// contacts, each stage warm-started from the last. 0 places them on the contacts at once.
    pub approach: f64,
    /// Stages of the approach with the pads off the surface (the last stage, on the contacts,
    /// comes after them).
    pub approach_steps: usize,
    /// Levenberg–Marquardt iterations at most in each stage off the surface (the last stage has
    /// `iterations`).
    pub approach_iterations: usize,
    /// Polish: when the last stage leaves a pad off its contact by more than the acceptance
    /// tolerance but by at most this much, one more stage runs with the pad-normal weight cut
    /// to `polish_normal_weight`: acceptance asks the pads to be on their contacts and leaves
    /// their tilt to the force-closure and fingertip-link tests, so a pad the normal term holds
    /// a few millimetres off gets its position first. 0 disables it.
    pub polish_within: f64,
    /// Polish: the pad-normal weight of that stage (metres per unit of normal difference).
    pub polish_normal_weight: f64,
    /// Closing execution ([`Realiser::close`], C §4.4): one increment of a finger's own joints
    /// (norm of the joint motion, radians for revolute joints).
    pub close_step: f64,
    /// Closing execution: a finger touches when one of its link samples is this close to the
    /// surface.
    pub close_touch: f64,
}

impl Default for RealiseParams {
    fn default() -> Self {
        Self {
            iterations: 30,
            normal_weight: 0.02,
            height_weight: 1.0,
            penetration_weight: 4.0,
            clearance: 0.0005,
            tip_allowance: 0.001,
            regularisation: 0.002,
            spacing: 0.004,
            // Matrix at quick size over all 19 objects (the commit's note): 97 → 100 cells with
            // a grasp with the approach alone, 105 with the approach and start screening.
            approach: 0.015,
            approach_steps: 2,
            // Capped at 10 the hover stages cost less, but the widened quick matrix found 103
            // cells instead of 105 (the Shadow 3 of 19 instead of 5).
            approach_iterations: 30,
            // Off: the realisation of papers C and E (their D/E experiments learn from and
            // adapt the grasps it gives); [`RealiseParams::extended`] turns it on.
            polish_within: 0.0,
            polish_normal_weight: 0.002,
            close_step: 0.01,
            close_touch: 0.0005,
        }
    }
}

impl RealiseParams {
    /// The toolkit's realisation (`grasp plan`'s, the success matrix's): these parameters with
    /// the polish stage on for pads ending up to 10 mm off ([`Self::polish_within`]). Measured
    /// with `grasp plan` on the 15 scans of `../shared/fixtures/objects` × seeds 1–2, 10 s budget
    /// (2026-12-24), runs with an accepted grasp without → with it: the Shadow 14 → 24 of 30
    /// (median first 2.3 → 1.6 s), the Robotiq 3F 24 → 25, our Allegro 26 → 26 (median first
    /// 109 → 94 ms).
    pub fn extended(self) -> Self {
        Self {
            polish_within: 0.01,
            ..self
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), HandError> {
        let nonneg = [
            ("normal_weight", self.normal_weight),
            ("height_weight", self.height_weight),
            ("penetration_weight", self.penetration_weight),
            ("clearance", self.clearance),
            ("tip_allowance", self.tip_allowance),
            ("regularisation", self.regularisation),
            ("approach", self.approach),
            ("polish_within", self.polish_within),
            ("polish_normal_weight", self.polish_normal_weight),
        ];
        for (name, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(HandError::param(name, v, "must be finite and ≥ 0"));
            }
        }
        if !(self.spacing.is_finite() && self.spacing >= 1e-4) {
            return Err(HandError::param(
                "spacing",
                self.spacing,
                "must be at least 1e-4",
            ));
        }
        if self.iterations == 0 {
            return Err(HandError::param("iterations", 0, "must be at least 1"));
        }
        for (name, v) in [
            ("close_step", self.close_step),
            ("close_touch", self.close_touch),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 1.0) {
                return Err(HandError::param(name, v, "must be in (0, 1]"));
            }
        }
        if self.approach > 0.0 && !(1..=MAX_APPROACH_STEPS).contains(&self.approach_steps) {
            return Err(HandError::param(
                "approach_steps",
                self.approach_steps,
                "must be 1 to 64 (MAX_APPROACH_STEPS) when approach > 0",
            ));
        }
        if self.approach > 0.0 && self.approach_iterations == 0 {
            return Err(HandError::param(
                "approach_iterations",
                0,
                "must be at least 1 when approach > 0",
            ));
        }
        Ok(())
    }
}

/// What makes a realised grasp executable (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AcceptParams {
    /// Largest distance of a pad from its contact.
    pub max_pad_error: f64,
    /// Contact re-targeting: a pad farther than `max_pad_error` from its planned contact but
    /// at most this far, and on the surface (within `max_pad_height`), moves the grasp's
    /// contact to where the pad touches; the grasp is then judged there (force closure at the
    /// realised contacts, penetration, self-collision, as always). 0 (the default) turns it
    /// off; a value under the pad's radius (e.g. 8 mm for 10–15 mm pads) keeps the contact
    /// within the footprint of the fingertip unit it was planned on.
    pub max_retarget: f64,
    /// Largest distance of a pad from the surface (above or below).
    pub max_pad_height: f64,
    /// Deepest a link other than the grasp fingertips' may be in the object.
    pub max_penetration: f64,
    /// Deepest a grasp fingertip's own link may be in the object.
    pub max_tip_penetration: f64,
    /// Friction coefficient of the force-closure test.
    pub mu: f64,
    /// Friction-cone edges.
    pub edges: usize,
    /// Spacing of the link surface samples tested against the object.
    pub accept_spacing: f64,
}

impl Default for AcceptParams {
    fn default() -> Self {
        Self {
            max_pad_error: 0.002,
            // Off by default: with it on (8 mm) our Allegro accepts 45 instead of 41 grasps on
            // 21 Paper D objects, but Paper D's quick evolution learns a worse box heuristic
            // (ε 16 mm against ≤ 15), not yet understood.
            max_retarget: 0.0,
            max_pad_height: 0.002,
            max_penetration: 0.001,
            max_tip_penetration: 0.003,
            mu: 0.5,
            edges: 8,
            accept_spacing: 0.0015,
        }
    }
}

impl AcceptParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), HandError> {
        for (name, v) in [
            ("max_pad_error", self.max_pad_error),
            ("max_retarget", self.max_retarget),
            ("max_pad_height", self.max_pad_height),
            ("max_penetration", self.max_penetration),
            ("max_tip_penetration", self.max_tip_penetration),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(HandError::param(name, v, "must be finite and ≥ 0"));
            }
        }
        if !(self.mu.is_finite() && self.mu > 0.0) {
            return Err(HandError::param("mu", self.mu, "µ must be positive"));
        }
        if self.edges < 3 {
            return Err(HandError::param("edges", self.edges, "need at least 3"));
        }
        if !(self.accept_spacing.is_finite() && self.accept_spacing >= 1e-4) {
            return Err(HandError::param(
                "accept_spacing",
                self.accept_spacing,
                "must be at least 1e-4",
            ));
        }
        Ok(())
    }
}

/// A realised grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct Realised {
    /// Joint values (DOFs).
    pub q: Vec<f64>,
    /// Hand base pose in the object frame.
    pub pose: Isometry3<f64>,
    /// Per grasp fingertip: distance to its target.
    pub position_errors: Vec<f64>,
    /// Per grasp fingertip: angle between the pad normal and the inward target normal.
    pub normal_errors: Vec<f64>,
    /// Fingertip (pad) positions, object frame.
    pub fingertips: Vec<Vector3>,
    /// Final value of the objective (the polish stage's, with its normal weight, when it ran).
    pub cost: f64,
    /// Levenberg–Marquardt iterations run.
    pub iterations: usize,
}

/// The acceptance test's findings.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// Why the grasp is not executable (the first failed check, in [`Failure`]'s order);
    /// `None` when it is.
    pub failure: Option<Failure>,
    /// Per pad: distance from its contact.
    pub pad_errors: Vec<f64>,
    /// Per pad: signed height over the surface.
    pub pad_heights: Vec<f64>,
    /// The realised contacts: surface points nearest the pads with outward normals.
    pub contacts: Vec<Target>,
    /// A pad missed its planned contact by more than `max_pad_error` (at most `max_retarget`)
    /// but touches the surface: the grasp's contacts became [`Verdict::contacts`].
    pub retargeted: bool,
    /// The rest of the test; `None` when a pad is off its contact (the test stops there: the
    /// grasp is rejected whatever the rest says).
    pub measured: Option<Measured>,
}

/// What the acceptance test measures once the pads are on their contacts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// Deepest penetration of a body link (0 when clear).
    pub penetration: Depth,
    /// Deepest penetration of a grasp fingertip's own link.
    pub tip_penetration: Depth,
    /// Qµ at the realised contacts.
    pub q: f64,
    /// A self-colliding link pair, if any.
    pub self_collision: Option<(usize, usize)>,
}

/// A penetration depth and the link that reaches it (`None` when nothing penetrates).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Depth {
    /// Depth (object units, ≥ 0).
    pub depth: f64,
    /// The deepest link.
    pub link: Option<usize>,
}

/// Sample points of one link's collision shapes, in clusters (for culling).
#[derive(Clone)]
struct LinkPoints {
    link: usize,
    /// Clusters: centre (link frame), radius, points (link frame).
    clusters: Vec<(Vector3, f64, Vec<Vector3>)>,
    /// Centre (link frame) and radius of a sphere containing the points.
    centre: Vector3,
    reach: f64,
    /// Whether this is a grasp fingertip's own link.
    tip: bool,
}

impl LinkPoints {
    fn len(&self) -> usize {
        self.clusters.iter().map(|c| c.2.len()).sum()
    }
}

/// Keeps one point per cube of side `s` (the first in order), then groups the points in cubes
/// of side `cluster`.
fn thin_and_cluster(points: &[Vector3], s: f64, cluster: f64) -> Vec<(Vector3, f64, Vec<Vector3>)> {
    let key = |p: &Vector3, c: f64| [0, 1, 2].map(|a| (p[a] / c).floor() as i64);
    let mut seen = std::collections::HashSet::new();
    let mut groups: std::collections::BTreeMap<[i64; 3], Vec<Vector3>> = Default::default();
    for p in points {
        if seen.insert(key(p, s)) {
            groups.entry(key(p, cluster)).or_default().push(*p);
        }
    }
    groups
        .into_values()
        .map(|g| {
            let c = g.iter().sum::<Vector3>() / g.len() as f64;
            let r = g.iter().map(|p| (p - c).norm()).fold(0.0, f64::max);
            (c, r, g)
        })
        .collect()
}

/// The realisation and acceptance of one hand: link surface samples at the optimisation's and
/// the acceptance's spacings, the joints moving each link, and the idle fingers.
#[derive(Clone)]
pub struct Realiser {
    coarse: Vec<LinkPoints>,
    fine: Vec<LinkPoints>,
    /// Per link: the joints moving it (root first).
    chains: Vec<Vec<usize>>,
    /// DOFs no grasp fingertip uses.
    idle: Vec<usize>,
    params: RealiseParams,
    accept: AcceptParams,
}

impl std::fmt::Debug for Realiser {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Realiser")
            .field(
                "coarse_points",
                &self.coarse.iter().map(LinkPoints::len).sum::<usize>(),
            )
            .field(
                "fine_points",
                &self.fine.iter().map(LinkPoints::len).sum::<usize>(),
            )
            .field("params", &self.params)
            .field("accept", &self.accept)
            .finish()
    }
}

fn link_points(
    hand: &Hand,
    collision: &CollisionModel,
    spacing: f64,
    tips: &[usize],
) -> Vec<LinkPoints> {
    collision
        .surface_samples(spacing)
        .into_iter()
        .map(|(link, points)| {
            let (lo, hi) = points.iter().fold(
                (
                    Vector3::repeat(f64::INFINITY),
                    Vector3::repeat(f64::NEG_INFINITY),
                ),
                |(lo, hi), p| (lo.inf(p), hi.sup(p)),
            );
            let centre = if points.is_empty() {
                Vector3::zeros()
            } else {
                (lo + hi) / 2.0
            };
            LinkPoints {
                link,
                centre,
                reach: points
                    .iter()
                    .map(|p| (p - centre).norm())
                    .fold(0.0, f64::max),
                clusters: thin_and_cluster(&points, spacing, 4.0 * spacing.max(0.003)),
                tip: tips.contains(&link),
            }
        })
        .filter(|l| l.len() > 0 && l.link < hand.kin.links.len())
        .collect()
}

/// Scratch of one objective evaluation: the normal equations.
struct Normal {
    h: DMatrix<f64>,
    g: DVector<f64>,
    cost: f64,
    row: Vec<f64>,
    /// The nonzero entries' indices of `row` (scratch of [`Normal::add`]).
    nz: Vec<usize>,
}

impl Normal {
    fn new(n: usize) -> Self {
        Self {
            h: DMatrix::zeros(n, n),
            g: DVector::zeros(n),
            cost: 0.0,
            row: vec![0.0; n],
            nz: Vec::with_capacity(n),
        }
    }

    fn clear(&mut self) {
        self.h.fill(0.0);
        self.g.fill(0.0);
        self.cost = 0.0;
    }

    /// Adds residual `r` with Jacobian row `self.row`. Rows are sparse (the base pose and the
    /// DOFs of one chain): only their nonzero entries are visited, which adds the same numbers
    /// in the same order as the dense outer product (the skipped products are zeros).
    fn add(&mut self, r: f64) {
        self.cost += r * r;
        let n = self.row.len();
        self.nz.clear();
        self.nz.extend((0..n).filter(|&i| self.row[i] != 0.0));
        let h = self.h.as_mut_slice();
        for (a, &i) in self.nz.iter().enumerate() {
            let ri = self.row[i];
            self.g[i] += ri * r;
            // Column-major: entry (i, j) at i + j n.
            for &j in &self.nz[a..] {
                h[i + j * n] += ri * self.row[j];
            }
        }
    }
}

impl Realiser {
    /// Samples the hand's link surfaces for the optimisation (`params.spacing`) and acceptance
    /// (`accept.accept_spacing`).
    pub fn new(
        hand: &Hand,
        collision: &CollisionModel,
        params: RealiseParams,
        accept: AcceptParams,
    ) -> Result<Self, HandError> {
        params.validate()?;
        accept.validate()?;
        let tips: Vec<usize> = hand.grasp.iter().map(|&t| hand.tips[t].link).collect();
        let chains = (0..hand.kin.links.len())
            .map(|l| hand.kin.chain(l))
            .collect();
        let used: Vec<usize> = hand
            .grasp
            .iter()
            .flat_map(|&t| hand.tips[t].chain.iter())
            .filter_map(|&ji| hand.kin.joints[ji].drive.map(|d| d.dof))
            .collect();
        let idle = (0..hand.dof_count())
            .filter(|d| !used.contains(d))
            .collect();
        Ok(Self {
            coarse: link_points(hand, collision, params.spacing, &tips),
            fine: link_points(hand, collision, accept.accept_spacing, &tips),
            chains,
            idle,
            params,
            accept,
        })
    }

    /// The realisation parameters.
    pub fn params(&self) -> &RealiseParams {
        &self.params
    }

    /// The acceptance parameters.
    pub fn accept_params(&self) -> &AcceptParams {
        &self.accept
    }

    /// Sets the acceptance parameters.
    pub fn set_accept_params(&mut self, accept: AcceptParams) -> Result<(), HandError> {
        accept.validate()?;
        self.accept = accept;
        Ok(())
    }

    /// Sets the polish stage ([`RealiseParams::polish_within`], `polish_normal_weight`); the
    /// other parameters stay (the link samples depend on them).
    pub fn set_polish(&mut self, within: f64, normal_weight: f64) -> Result<(), HandError> {
        let params = RealiseParams {
            polish_within: within,
            polish_normal_weight: normal_weight,
            ..self.params
        };
        params.validate()?;
        self.params = params;
        Ok(())
    }

    /// Adds to `row` (length 6 + DOFs, zeroed by the caller) the derivative of `g · p` for a
    /// point `p_h` (root frame) on `link`, `p = pose · p_h`, rotations about `centre`.
    #[allow(clippy::too_many_arguments)]
    fn point_row(
        &self,
        hand: &Hand,
        ws: &Workspace,
        pose: &Isometry3<f64>,
        centre: &Vector3,
        link: usize,
        p_h: &Vector3,
        g: &Vector3,
        row: &mut [f64],
    ) {
        let p = (pose * Point3::from(*p_h)).coords;
        row[0] += g.x;
        row[1] += g.y;
        row[2] += g.z;
        let c = (p - centre).cross(g);
        row[3] += c.x;
        row[4] += c.y;
        row[5] += c.z;
        let gh = pose.rotation.inverse() * g;
        for &ji in &self.chains[link] {
            if let Some((dof, m, col)) = hand.kin.point_column(ji, ws, p_h) {
                row[6 + dof] += m * col.dot(&gh);
            }
        }
    }

    /// Adds the derivative of `g · n` for the pad normal `n = R_pose n_h` of fingertip `t`.
    #[allow(clippy::too_many_arguments)]
    fn normal_row(
        &self,
        hand: &Hand,
        ws: &Workspace,
        pose: &Isometry3<f64>,
        t: usize,
        n_h: &Vector3,
        g: &Vector3,
        row: &mut [f64],
    ) {
        let n = pose.rotation * n_h;
        let c = n.cross(g);
        row[3] += c.x;
        row[4] += c.y;
        row[5] += c.z;
        let gh = pose.rotation.inverse() * g;
        for &ji in &hand.tips[t].chain {
            if let Some((dof, m, col)) = hand.kin.direction_column(ji, ws, n_h) {
                row[6 + dof] += m * col.dot(&gh);
            }
        }
    }

    /// The objective at (`q`, `pose`) after `hand.forward_unchecked(q, ws)` for pads meant to
    /// hover `offset` over the surface at `targets` (0: on it); with `normal`, its Gauss–Newton
    /// normal equations too. The objective is a sum of squares: once its partial sum reaches
    /// `bound` the evaluation stops and returns that partial sum (at least `bound`, with
    /// `normal` incomplete) — a trial step that cannot improve on the current point is known
    /// rejected without evaluating the rest.
    #[allow(clippy::too_many_arguments)]
    fn objective(
        &self,
        hand: &Hand,
        object: &ObjectModel,
        targets: &[Target],
        (offset, normal_weight): (f64, f64),
        q0: &[f64],
        q: &[f64],
        pose: &Isometry3<f64>,
        centre: &Vector3,
        ws: &Workspace,
        mut normal: Option<&mut Normal>,
        bound: f64,
    ) -> f64 {
        let p = &self.params;
        let mut cost = 0.0;
        if let Some(nm) = normal.as_deref_mut() {
            nm.clear();
        }
        let emit =
            |cost: &mut f64, nm: &mut Option<&mut Normal>, r: f64, fill: &dyn Fn(&mut [f64])| {
                *cost += r * r;
                if let Some(nm) = nm.as_deref_mut() {
                    nm.row.fill(0.0);
                    fill(&mut nm.row);
                    nm.add(r);
                }
            };
        let axes = [Vector3::x(), Vector3::y(), Vector3::z()];
        for (&t, tg) in hand.grasp.iter().zip(targets) {
            let tip = &hand.tips[t];
            let link = tip.link;
            let goal_n = -tg.normal;
            // The pad facing the contact: the fixed pad, or a round fingertip's point facing
            // the inward normal. Rolling freely, the pad point moves with the sphere's centre
            // (its Jacobian is the centre's) and faces the normal exactly (no normal rows).
            let pad = match &tip.roll {
                None => crate::hand::PadPoint {
                    point: tip.point,
                    normal: tip.normal,
                    rolling: false,
                },
                Some(_) => {
                    tip.pad_toward(&((pose.rotation * ws.links[link].rotation).inverse() * goal_n))
                }
            };
            let p_h = (ws.links[link] * pad.point).coords;
            let n_h = ws.links[link].rotation * pad.normal;
            let pw = (pose * Point3::from(p_h)).coords;
            let nw = pose.rotation * n_h;
            // At the cap's edge the clamped point is held fixed in the link for the Jacobian.
            let j_h = if pad.rolling {
                (ws.links[link] * tip.anchor()).coords
            } else {
                p_h
            };
            for g in &axes {
                let r = (pw - tg.position).dot(g);
                emit(&mut cost, &mut normal, r, &|row| {
                    self.point_row(hand, ws, pose, centre, link, &j_h, g, row)
                });
            }
            if !pad.rolling {
                for g in &axes {
                    let r = normal_weight * (nw - goal_n).dot(g);
                    let gw = g * normal_weight;
                    emit(&mut cost, &mut normal, r, &|row| {
                        self.normal_row(hand, ws, pose, t, &n_h, &gw, row)
                    });
                }
            }
            if p.height_weight > 0.0 {
                let (d, n) = object.pad_distance(&pw);
                let gw = n * p.height_weight;
                emit(
                    &mut cost,
                    &mut normal,
                    p.height_weight * (d - offset),
                    &|row| self.point_row(hand, ws, pose, centre, link, &j_h, &gw, row),
                );
            }
        }
        if cost >= bound {
            return cost;
        }
        if p.penetration_weight > 0.0 {
            for lp in &self.coarse {
                let lw = ws.links[lp.link];
                let origin = (pose * lw * Point3::from(lp.centre)).coords;
                let margin = if lp.tip {
                    -p.tip_allowance
                } else {
                    p.clearance
                };
                let dc = object.local_value(&origin);
                if dc - lp.reach > margin + 2.0 * object.spacing() {
                    continue;
                }
                let lwp = pose * lw;
                for (cc, cr, pts) in &lp.clusters {
                    let d = object.local_value(&(lwp * Point3::from(*cc)).coords);
                    if d - cr > margin + object.spacing() {
                        continue;
                    }
                    for pl in pts {
                        // One transform and one lattice lookup per point; the root-frame
                        // point and the normal only for the penetrating ones' Jacobian rows.
                        let pw = (lwp * Point3::from(*pl)).coords;
                        let look = object.lookup(&pw);
                        let d = object.value_at(&pw, &look);
                        if d >= margin {
                            continue;
                        }
                        let r = p.penetration_weight * (margin - d);
                        emit(&mut cost, &mut normal, r, &|row| {
                            let gw = -object.normal_at(&pw, &look) * p.penetration_weight;
                            let p_h = (lw * Point3::from(*pl)).coords;
                            self.point_row(hand, ws, pose, centre, lp.link, &p_h, &gw, row)
                        });
                    }
                    if cost >= bound {
                        return cost;
                    }
                }
            }
        }
        if p.regularisation > 0.0 {
            for (d, (&v, &v0)) in q.iter().zip(q0).enumerate() {
                let r = p.regularisation * (v - v0);
                emit(&mut cost, &mut normal, r, &|row| {
                    row[6 + d] = p.regularisation
                });
            }
        }
        cost
    }

    /// Levenberg–Marquardt from (`q`, `pose`, `ws` at `q`) on the objective for `targets`
    /// hovered at `offset`, at most `budget` iterations; leaves the result in
    /// (`q`, `pose`, `ws`) and returns its objective and the iterations run.
    #[allow(clippy::too_many_arguments)]
    fn descend(
        &self,
        hand: &Hand,
        object: &ObjectModel,
        targets: &[Target],
        stage: (f64, f64),
        q0: &[f64],
        centre: &Vector3,
        q: &mut Vec<f64>,
        pose: &mut Isometry3<f64>,
        ws: &mut Workspace,
        budget: usize,
    ) -> (f64, usize) {
        let n = hand.dof_count();
        let dim = 6 + n;
        let mut nm = Normal::new(dim);
        let mut cost = self.objective(
            hand,
            object,
            targets,
            stage,
            q0,
            q,
            pose,
            centre,
            ws,
            Some(&mut nm),
            f64::INFINITY,
        );
        let mut lambda = 1e-3;
        let mut iterations = 0;
        let mut trial_ws = hand.workspace();
        // Trials are evaluated with their normal equations: an accepted trial's are the next
        // iteration's (the same numbers a second evaluation at the accepted point gives), which
        // saves one pass over the link samples per iteration.
        let mut trial_nm = Normal::new(dim);
        while iterations < budget && cost > 1e-14 {
            iterations += 1;
            // Symmetrise (only the upper triangle was accumulated).
            for i in 0..dim {
                for j in 0..i {
                    nm.h[(i, j)] = nm.h[(j, i)];
                }
            }
            let mut improved = false;
            for _ in 0..8 {
                let mut a = nm.h.clone();
                for i in 0..dim {
                    a[(i, i)] += lambda * (nm.h[(i, i)] + 1e-9);
                }
                let Some(ch) = a.cholesky() else {
                    lambda *= 10.0;
                    continue;
                };
                let step = ch.solve(&(-&nm.g));
                let mut qt = q.clone();
                for d in 0..n {
                    qt[d] += step[6 + d];
                }
                hand.clamp(&mut qt);
                let w = nalgebra::Vector3::new(step[3], step[4], step[5]);
                let rot = UnitQuaternion::from_scaled_axis(w);
                let v = nalgebra::Vector3::new(step[0], step[1], step[2]);
                let pt =
                    Translation3::from(*centre + v) * rot * Translation3::from(-centre) * *pose;
                hand.forward_unchecked(&qt, &mut trial_ws);
                let ct = self.objective(
                    hand,
                    object,
                    targets,
                    stage,
                    q0,
                    &qt,
                    &pt,
                    centre,
                    &trial_ws,
                    Some(&mut trial_nm),
                    cost,
                );
                if ct < cost {
                    // Converged when a step gains less than 1 % of the objective (or (10 µm)²):
                    // the soft normal and regularisation terms otherwise keep it crawling
                    // for the full iteration budget with the pads already in place.
                    let small = cost - ct < 1e-10f64.max(1e-2 * cost) || step.norm() < 1e-9;
                    *q = qt;
                    *pose = pt;
                    std::mem::swap(ws, &mut trial_ws);
                    std::mem::swap(&mut nm, &mut trial_nm);
                    cost = ct;
                    lambda = (lambda / 3.0).max(1e-9);
                    improved = !small;
                    break;
                }
                lambda *= 4.0;
            }
            if !improved {
                break;
            }
        }
        (cost, iterations)
    }

    /// The pads' heights over their contacts, stage by stage: `approach` down to 0 in
    /// `approach_steps` equal steps, then 0; just 0 without an approach.
    fn approach_offsets(&self) -> Vec<f64> {
        let p = &self.params;
        if p.approach > 0.0 {
            let k = p.approach_steps;
            (0..=k)
                .map(|i| p.approach * (k - i) as f64 / k as f64)
                .collect()
        } else {
            vec![0.0]
        }
    }

    /// Checks a realisation's input: one target per grasp fingertip (finite, unit normals) and
    /// one finite value per DOF.
    fn check_input(&self, hand: &Hand, targets: &[Target], start: &[f64]) -> Result<(), HandError> {
        let m = hand.grasp.len();
        let n = hand.dof_count();
        if targets.len() != m || start.len() != n {
            return Err(HandError::BadJoints(format!(
                "{} targets and {} joints for a hand with {m} grasp fingertips and {n} DOFs",
                targets.len(),
                start.len(),
            )));
        }
        if let Some(k) = targets.iter().position(|t| {
            !(t.position
                .iter()
                .chain(t.normal.iter())
                .all(|x| x.is_finite())
                && (t.normal.norm() - 1.0).abs() < 1e-3)
        }) {
            return Err(HandError::BadJoints(format!(
                "contact {k} is not finite or its normal is not a unit vector"
            )));
        }
        if let Some(d) = start.iter().position(|x| !x.is_finite()) {
            return Err(HandError::BadJoints(format!(
                "start joint {d} is not finite"
            )));
        }
        Ok(())
    }

    /// The start of the optimisation from joint values `start` (checked): the joints clamped,
    /// the idle fingers in the least-penetrating of straight, flexed and extended, the base
    /// pose from the rigid fit of the pads onto the contacts; with the objective there. Leaves
    /// `ws` at the returned joints. Objective evaluations may stop once they reach `bound`
    /// (`f64::INFINITY`: never): the cost returned is exact when below `bound`, else some
    /// partial sum at least `bound` (a start known not to beat it).
    #[allow(clippy::too_many_arguments)]
    fn start_from(
        &self,
        hand: &Hand,
        object: &ObjectModel,
        targets: &[Target],
        offset: f64,
        start: &[f64],
        centre: &Vector3,
        ws: &mut Workspace,
        bound: f64,
    ) -> (Vec<f64>, Isometry3<f64>, f64) {
        // A round fingertip's sphere centre is fitted to the centre it takes touching its
        // contact (the contact moved the sphere's radius out along the normal).
        let goal: Vec<Vector3> = hand
            .grasp
            .iter()
            .zip(targets)
            .map(|(&t, tg)| hand.tips[t].anchor_at(&tg.position, &tg.normal))
            .collect();
        let fit = |ws: &Workspace| -> Isometry3<f64> {
            let tips: Vec<Vector3> = hand
                .grasp
                .iter()
                .map(|&t| {
                    let tip = &hand.tips[t];
                    (ws.links[tip.link] * tip.anchor()).coords
                })
                .collect();
            hfts::hand::rigid_fit(&tips, &goal)
        };
        let mut q = start.to_vec();
        hand.clamp(&mut q);
        // Idle fingers: the least-penetrating of straight, flexed, extended (the joints as
        // given when every finger grasps).
        type Posture = Option<fn(&crate::model::Dof) -> f64>;
        let postures: &[Posture] = if self.idle.is_empty() {
            &[None]
        } else {
            &[
                Some(|d| 0.0f64.clamp(d.lower, d.upper)),
                Some(|d| d.upper),
                Some(|d| d.lower),
            ]
        };
        let mut best: Option<(f64, Vec<f64>, Isometry3<f64>)> = None;
        for posture in postures {
            let mut qq = q.clone();
            if let Some(posture) = posture {
                for &d in &self.idle {
                    qq[d] = posture(&hand.kin.dofs[d]);
                }
            }
            hand.forward_unchecked(&qq, ws);
            let pose = fit(ws);
            // Only a posture better than the best so far is kept: the evaluation may stop once
            // it is known not to be.
            let bound = best.as_ref().map_or(bound, |b| b.0.min(bound));
            let c = self.objective(
                hand,
                object,
                targets,
                (offset, self.params.normal_weight),
                &qq,
                &qq,
                &pose,
                centre,
                ws,
                None,
                bound,
            );
            if best.as_ref().is_none_or(|(b, _, _)| c < *b) {
                best = Some((c, qq, pose));
            }
        }
        let (c, q, pose) = best.expect("at least one posture");
        hand.forward_unchecked(&q, ws);
        (q, pose, c)
    }

    /// The objective where a realisation from joint values `start` would begin (idle fingers
    /// placed, base pose fitted; see [`Realiser::realise`]): how far the pads are from their
    /// contacts and off the surface, how their normals differ, and how deep the links start in
    /// the object. Costs one objective evaluation per idle-finger posture (0.1–0.2 ms on the
    /// Allegro, against about 4 ms for a realisation): it ranks candidate starts before any is
    /// optimised.
    pub fn start_cost(
        &self,
        hand: &Hand,
        object: &ObjectModel,
        targets: &[Target],
        start: &[f64],
    ) -> Result<f64, HandError> {
        Ok(self.start_costs(hand, object, targets, std::slice::from_ref(&start), None)?[0])
    }

    /// The indices of the `keep` starts of lowest [`Realiser::start_cost`], lowest first (ties
    /// in the order given): the same as ranking every start's exact cost, but a start's
    /// evaluation stops as soon as it cannot be among them.
    pub fn best_starts<S: AsRef<[f64]>>(
        &self,
        hand: &Hand,
        object: &ObjectModel,
        targets: &[Target],
        starts: &[S],
        keep: usize,
    ) -> Result<Vec<usize>, HandError> {
        let costs = self.start_costs(hand, object, targets, starts, Some(keep))?;
        let mut order: Vec<usize> = (0..starts.len()).collect();
        order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]).then(a.cmp(&b)));
        order.truncate(keep);
        Ok(order)
    }

    /// [`Realiser::start_cost`] of each of `starts`, the targets checked and moved out once.
    ///
    /// With `keep: Some(k)` only the ranking's first `k` by (cost, index) must be exact: a
    /// start's evaluation stops once its partial sum reaches the `k`-th lowest cost of the
    /// starts before it, and its entry is then that partial sum. Such a start is not among
    /// the first `k` (the `k` before it cost no more and come first), and a partial sum of
    /// squares never exceeds the whole, so ranking the returned costs by (cost, index) gives
    /// the same first `k`, in the same order, as the exact costs.
    pub(crate) fn start_costs<S: AsRef<[f64]>>(
        &self,
        hand: &Hand,
        object: &ObjectModel,
        targets: &[Target],
        starts: &[S],
        keep: Option<usize>,
    ) -> Result<Vec<f64>, HandError> {
        for s in starts {
            self.check_input(hand, targets, s.as_ref())?;
        }
        let centre = targets.iter().map(|t| t.position).sum::<Vector3>() / targets.len() as f64;
        let mut ws = hand.workspace();
        let offset = self.approach_offsets()[0];
        let first = shifted(targets, offset);
        // The `k` lowest costs so far, ascending (only with `keep`).
        let mut lowest: Vec<f64> = Vec::new();
        let mut costs = Vec::with_capacity(starts.len());
        for s in starts {
            let bound = match keep {
                // No start can be among none: every evaluation stops at once.
                Some(0) => f64::NEG_INFINITY,
                Some(k) if lowest.len() == k => lowest[k - 1],
                _ => f64::INFINITY,
            };
            let c = self
                .start_from(
                    hand,
                    object,
                    &first,
                    offset,
                    s.as_ref(),
                    &centre,
                    &mut ws,
                    bound,
                )
                .2;
            if let Some(k) = keep
                && c < bound
            {
                let at = lowest.partition_point(|&x| x <= c);
                lowest.insert(at, c);
                lowest.truncate(k);
            }
            costs.push(c);
        }
        Ok(costs)
    }

    /// Realises a grasp of `targets` (outward normals, object frame) from joint values `start`:
    /// the bounded Levenberg–Marquardt problem of the module docs.
    pub fn realise(
        &self,
        hand: &Hand,
        object: &ObjectModel,
        targets: &[Target],
        start: &[f64],
    ) -> Result<Realised, HandError> {
        self.check_input(hand, targets, start)?;
        let m = hand.grasp.len();
        let mut ws = hand.workspace();
        let centre = targets.iter().map(|t| t.position).sum::<Vector3>() / m as f64;
        let offsets = self.approach_offsets();
        let first = shifted(targets, offsets[0]);
        let (mut q, mut pose, _) = self.start_from(
            hand,
            object,
            &first,
            offsets[0],
            start,
            &centre,
            &mut ws,
            f64::INFINITY,
        );
        let q0 = q.clone();
        let mut cost = 0.0;
        let mut iterations = 0;
        for &offset in &offsets {
            let stage = shifted(targets, offset);
            let budget = if offset > 0.0 {
                self.params.approach_iterations
            } else {
                self.params.iterations
            };
            let (c, it) = self.descend(
                hand,
                object,
                &stage,
                (offset, self.params.normal_weight),
                &q0,
                &centre,
                &mut q,
                &mut pose,
                &mut ws,
                budget,
            );
            cost = c;
            iterations += it;
        }
        // The pads facing the contacts (a round fingertip's contact rolls; the objective's).
        let pads_at = |ws: &Workspace, pose: &Isometry3<f64>| -> (Vec<Vector3>, Vec<Vector3>) {
            hand.grasp
                .iter()
                .zip(targets)
                .map(|(&t, tg)| {
                    let p = hand.tip_toward(t, ws, &(pose.rotation.inverse() * -tg.normal));
                    (
                        (pose * Point3::from(p.position)).coords,
                        pose.rotation * p.normal,
                    )
                })
                .unzip()
        };
        let (mut fingertips, mut normals) = pads_at(&ws, &pose);
        let (mut position_errors, mut normal_errors) =
            hfts::hand::contact_errors(&fingertips, &normals, targets);
        let worst = position_errors.iter().fold(0.0f64, |a, &e| a.max(e));
        let p = &self.params;
        if worst > self.accept.max_pad_error && worst <= p.polish_within {
            let (c, it) = self.descend(
                hand,
                object,
                targets,
                (0.0, p.polish_normal_weight),
                &q0,
                &centre,
                &mut q,
                &mut pose,
                &mut ws,
                p.iterations,
            );
            cost = c;
            iterations += it;
            (fingertips, normals) = pads_at(&ws, &pose);
            (position_errors, normal_errors) =
                hfts::hand::contact_errors(&fingertips, &normals, targets);
        }
        Ok(Realised {
            q,
            pose,
            position_errors,
            normal_errors,
            fingertips,
            cost,
            iterations,
        })
    }

    /// One realisation from joint values `start` ([`Realiser::realise`]) and its acceptance
    /// test ([`Realiser::judge`], torque scale 1 / the object's extent), as the planner's
    /// [`hfts::hand::Realisation`]: what every `HandModel` built on a URDF hand returns.
    pub fn realise_judged(
        &self,
        hand: &Hand,
        collision: &CollisionModel,
        object: &ObjectModel,
        targets: &[Target],
        start: &[f32],
    ) -> Result<hfts::hand::Realisation<Vec<f32>>, hfts::HftsError> {
        let q0: Vec<f64> = start.iter().map(|&x| x as f64).collect();
        let r = self
            .realise(hand, object, targets, &q0)
            .map_err(|e| hfts::HftsError::HandModel(Box::new(e)))?;
        let v = self.judge(
            hand,
            collision,
            object,
            targets,
            &r,
            1.0 / object.extent().max(1e-12),
        );
        let a = &self.accept;
        let collides = v.measured.is_some_and(|m| {
            m.penetration.depth > a.max_penetration
                || m.tip_penetration.depth > a.max_tip_penetration
                || m.self_collision.is_some()
        });
        // Re-targeted, the pads' errors are measured from the contacts they moved to.
        let position_errors = if v.retargeted {
            v.pad_heights.iter().map(|h| h.abs()).collect()
        } else {
            r.position_errors
        };
        Ok(hfts::hand::Realisation {
            config: r.q.iter().map(|&x| x as f32).collect(),
            pose: r.pose,
            position_errors,
            normal_errors: r.normal_errors,
            fingertips: r.fingertips,
            collides,
            failure: v.failure,
            contacts: v.contacts,
            retargeted: v.retargeted,
            contact_quality: v.measured.map(|m| m.q),
        })
    }

    /// The deepest penetration of a body link and of a grasp fingertip's own link at `pose`
    /// (after `forward` into `ws`): link samples against the object's signed distance (exact
    /// with a mesh; evaluated where the local distance says the sample is less than
    /// [`EXACT_BELOW`] outside the surface), then object samples inside the link shapes.
    pub(crate) fn penetration(
        &self,
        collision: &CollisionModel,
        object: &ObjectModel,
        ws: &Workspace,
        pose: &Isometry3<f64>,
    ) -> (Depth, Depth) {
        let mut pen = Depth::default();
        let mut tip_pen = Depth::default();
        for lp in &self.fine {
            let lw = ws.links[lp.link];
            let origin = (pose * lw * Point3::from(lp.centre)).coords;
            let dc = object.local_value(&origin);
            if dc - lp.reach > 0.005 {
                continue;
            }
            let mut deepest = 0.0f64;
            let lwp = pose * lw;
            for (cc, cr, pts) in &lp.clusters {
                let d = object.local_value(&(lwp * Point3::from(*cc)).coords);
                if d - cr > 0.005 {
                    continue;
                }
                for pl in pts {
                    let pw = (lwp * Point3::from(*pl)).coords;
                    let dl = object.local_value(&pw);
                    if dl > EXACT_BELOW {
                        continue;
                    }
                    let (d, _, _) = object.distance(&pw);
                    deepest = deepest.max(-d);
                }
            }
            for i in object.samples_within(&origin, lp.reach) {
                if let Some(d) = collision.depth_in_link(lp.link, ws, pose, &object.samples()[i]) {
                    deepest = deepest.max(d);
                }
            }
            let slot = if lp.tip { &mut tip_pen } else { &mut pen };
            if deepest > slot.depth {
                *slot = Depth {
                    depth: deepest,
                    link: Some(lp.link),
                };
            }
        }
        (pen, tip_pen)
    }

    /// Qµ of `contacts` (outward normals) at the acceptance µ, torques about the object's
    /// centroid scaled by `torque_scale`; a wrench error (non-finite contacts) counts as 0.
    pub(crate) fn contact_quality(
        &self,
        object: &ObjectModel,
        contacts: &[Target],
        torque_scale: f64,
    ) -> f64 {
        let grasp = Grasp::new(
            contacts
                .iter()
                .map(|c| Contact::new(Point3::from(c.position), -c.normal))
                .collect(),
            Point3::from(object.centroid()),
        );
        let qp = QualityParams {
            mu: self.accept.mu,
            edges: self.accept.edges,
            torque_scale,
        };
        Evaluator::new().q(&grasp, &qp).unwrap_or(0.0)
    }

    /// The acceptance test's first failed check, in [`Failure`]'s order: a contact point
    /// (`heights`: its signed distance from the surface) off the surface, no force closure,
    /// a body link or a fingertip link too deep, self-collision.
    pub(crate) fn first_failure(
        &self,
        hand: &Hand,
        heights: &[f64],
        q: f64,
        (pen, tip_pen): (Depth, Depth),
        self_collision: Option<(usize, usize)>,
    ) -> Option<Failure> {
        let a = &self.accept;
        let name = |l: Option<usize>| l.map_or_else(String::new, |l| hand.kin.links[l].clone());
        if let Some((k, h)) = heights
            .iter()
            .enumerate()
            .find(|(_, h)| h.abs() > a.max_pad_height)
        {
            Some(Failure::OffSurface {
                fingertip: k,
                height: *h,
            })
        } else if q <= 0.0 {
            Some(Failure::NotForceClosed { q })
        } else if pen.depth > a.max_penetration {
            Some(Failure::Penetration {
                link: name(pen.link),
                depth: pen.depth,
            })
        } else if tip_pen.depth > a.max_tip_penetration {
            Some(Failure::FingertipPenetration {
                link: name(tip_pen.link),
                depth: tip_pen.depth,
            })
        } else {
            self_collision.map(|(x, y)| Failure::SelfCollision {
                a: hand.kin.links[x].clone(),
                b: hand.kin.links[y].clone(),
            })
        }
    }

    /// The acceptance test of a realised grasp (see the module docs); `torque_scale` is the
    /// quality measure's (1 / the object's extent, as the planner's).
    pub fn judge(
        &self,
        hand: &Hand,
        collision: &CollisionModel,
        object: &ObjectModel,
        targets: &[Target],
        r: &Realised,
        torque_scale: f64,
    ) -> Verdict {
        let a = &self.accept;
        let mut ws = hand.workspace();
        hand.forward_unchecked(&r.q, &mut ws);
        let pose = &r.pose;
        // Pads and realised contacts.
        let mut pad_heights = Vec::with_capacity(targets.len());
        let mut contacts = Vec::with_capacity(targets.len());
        for p in &r.fingertips {
            let (d, s, n) = object.distance(p);
            pad_heights.push(d);
            contacts.push(Target {
                position: s,
                normal: n,
            });
        }
        let pad_errors = r.position_errors.clone();
        let mut retargeted = false;
        if let Some((k, e)) = pad_errors
            .iter()
            .enumerate()
            .find(|(_, e)| **e > a.max_pad_error)
        {
            // Re-targeting: every pad near its contact and on the surface moves the contacts.
            retargeted = pad_errors.iter().all(|e| *e <= a.max_retarget)
                && pad_heights.iter().all(|h| h.abs() <= a.max_pad_height);
            if !retargeted {
                return Verdict {
                    failure: Some(Failure::OffTarget {
                        fingertip: k,
                        error: *e,
                    }),
                    pad_errors,
                    pad_heights,
                    contacts,
                    retargeted,
                    measured: None,
                };
            }
        }
        let q = self.contact_quality(object, &contacts, torque_scale);
        let (pen, tip_pen) = self.penetration(collision, object, &ws, pose);
        let self_collision = collision.self_collision(&ws);
        let failure = self.first_failure(hand, &pad_heights, q, (pen, tip_pen), self_collision);
        Verdict {
            failure,
            pad_errors,
            pad_heights,
            contacts,
            retargeted,
            measured: Some(Measured {
                penetration: pen,
                tip_penetration: tip_pen,
                q,
                self_collision,
            }),
        }
    }
}

/// `targets` moved `offset` out along their normals.
fn shifted(targets: &[Target], offset: f64) -> Vec<Target> {
    targets
        .iter()
        .map(|t| Target {
            position: t.position + t.normal * offset,
            normal: t.normal,
        })
        .collect()
}
