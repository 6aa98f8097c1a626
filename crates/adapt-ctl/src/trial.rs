//! One simulated trial: a grasp held by the impedance controller while the object is filled
//! (E-fig15) or the hand shakes (E-fig20), with no adaptation, the baseline of \[32\], or the
//! paper's adaptation (stiffness by regression, gaiting in the HFTS).
//!
//! The control loop runs once per physics step (1 kHz by default): read the tactile sensors,
//! form the virtual frame and the grasp state `g = (K, L, S)`, ask Θ; when Θ says unstable,
//! adapt K towards `E[K | L, S]` if `g` is within two standard deviations of a component, else
//! gait F1 or F2 towards that component's `L*` (replanned at most every
//! [`TrialParams::replan_period`], re-targeted mid-gait, stopped when Θ says stable again).
//! Loads are ramped in over [`TrialParams::settle`] (the grasp closes, then lifts); failure is
//! the object dropping (its centre of mass leaving the hand by
//! [`TrialParams::drop_distance`]), fewer than two fingertips touching for 0.1 s, or Θ
//! predicting "unstable" for [`TrialParams::unstable_timeout`] (E §6.2.1: 2 s).

use crate::body::ObjectBody;
use crate::error::{non_negative, positive};
use crate::gait::{Gaiter, baseline_target, rest_residual};
use crate::impedance::{GaitSpring, Impedance, ImpedanceParams, check_stiffness};
use crate::sim::{Sim, SimParams};
use crate::stability::{GraspState, StabilityModel};
use crate::statics::{Contact, max_load};
use crate::tactile::{Tactile, TactileParams};
use crate::vf::VirtualFrame;
use crate::{AdaptError, Vector3};
use hfts::hand::HandModel;
use nalgebra::Point3;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Direction of shaking (hand frame: z is vertical).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ShakeAxis {
    /// Along x.
    Horizontal,
    /// Along z.
    Vertical,
}

/// What happens to the grasped object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Scenario {
    /// Held still while filled at `rate` kg/s until `max_added` kg are in (E-fig15).
    Fill {
        /// kg/s.
        rate: f64,
        /// kg.
        max_added: f64,
    },
    /// Filled with `load` kg, then shaken: strokes of `stroke` m, accelerating over the first
    /// half and decelerating over the second, two strokes (there and back) per acceleration
    /// level from `a_start` to `a_end` in steps of `a_step` m/s² (E-fig20: 2 → 8, +1, 10 cm).
    Shake {
        /// Axis.
        axis: ShakeAxis,
        /// Added mass, kg.
        load: f64,
        /// First level, m/s².
        a_start: f64,
        /// Last level.
        a_end: f64,
        /// Increment.
        a_step: f64,
        /// Stroke, m.
        stroke: f64,
    },
    /// Held still with `load` kg for `duration` s.
    Hold {
        /// Added mass, kg.
        load: f64,
        /// s.
        duration: f64,
    },
}

impl Scenario {
    /// E-fig15's filling at 40 g/s up to 400 g.
    pub fn fill() -> Self {
        Scenario::Fill {
            rate: 0.04,
            max_added: 0.4,
        }
    }
    /// E-fig20's shaking with `load` kg along `axis`.
    pub fn shake(axis: ShakeAxis, load: f64) -> Self {
        Scenario::Shake {
            axis,
            load,
            a_start: 2.0,
            a_end: 8.0,
            a_step: 1.0,
            stroke: 0.1,
        }
    }

    fn validate(&self) -> Result<(), AdaptError> {
        match *self {
            Scenario::Fill { rate, max_added } => {
                positive("rate", rate)?;
                positive("max_added", max_added)?;
            }
            Scenario::Shake {
                load,
                a_start,
                a_end,
                a_step,
                stroke,
                ..
            } => {
                non_negative("load", load)?;
                positive("a_start", a_start)?;
                positive("a_step", a_step)?;
                positive("stroke", stroke)?;
                if !(a_end.is_finite() && a_end >= a_start) {
                    return Err(AdaptError::param("a_end", a_end, "must be ≥ a_start"));
                }
            }
            Scenario::Hold { load, duration } => {
                non_negative("load", load)?;
                positive("duration", duration)?;
            }
        }
        Ok(())
    }

    /// The load at t = 0 (kg added).
    fn initial_load(&self) -> f64 {
        match *self {
            Scenario::Fill { .. } => 0.0,
            Scenario::Shake { load, .. } | Scenario::Hold { load, .. } => load,
        }
    }

    /// Acceleration levels of a shake and each level's half-stroke time.
    fn levels(&self) -> Vec<(f64, f64)> {
        match *self {
            Scenario::Shake {
                a_start,
                a_end,
                a_step,
                stroke,
                ..
            } => {
                let n = ((a_end - a_start) / a_step + 1e-9).floor() as usize + 1;
                (0..n)
                    .map(|i| {
                        let a = a_start + a_step * i as f64;
                        (a, (stroke / a).sqrt())
                    })
                    .collect()
            }
            _ => Vec::new(),
        }
    }
}

/// Which adaptation runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, PartialOrd, Ord, Hash)]
pub enum Method {
    /// Fixed stiffness, no gaiting ("without").
    None,
    /// Stiffness adaptation and gaiting without the object's shape (\[32\]).
    Baseline,
    /// Stiffness adaptation and gaiting in the HFTS (this paper).
    Hfts,
}

impl Method {
    /// All three, in the paper's column order.
    pub const ALL: [Method; 3] = [Method::None, Method::Baseline, Method::Hfts];
    /// Column label.
    pub fn label(&self) -> &'static str {
        match self {
            Method::None => "without",
            Method::Baseline => "with [32]",
            Method::Hfts => "improved (HFTS)",
        }
    }
}

/// Parameters of the loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrialParams {
    /// K at the start (E: (12, 2, 2)).
    pub initial_stiffness: [f64; 3],
    /// Bounds of adapted stiffness.
    pub stiffness_bounds: (f64, f64),
    /// Time constant of K following `E[K | L, S]`, s.
    pub stiffness_time: f64,
    /// Loads ramp in over this time; no decision before it ends, s.
    pub settle: f64,
    /// Failure after Θ says unstable for this long, s.
    pub unstable_timeout: f64,
    /// Failure when the centre of mass moved this far in the hand, m.
    pub drop_distance: f64,
    /// Gaiting replans at most this often, s.
    pub replan_period: f64,
    /// A gait ends within this distance of its target, m.
    pub gait_tolerance: f64,
    /// … or when it advanced less than this over [`Self::stall_time`], m.
    pub stall_distance: f64,
    /// See [`Self::stall_distance`], s.
    pub stall_time: f64,
    /// A gait is started only when it promises to cut `‖L − L*‖` by at least this, m.
    pub min_gain: f64,
    /// Θ's log-likelihood and Mahalanobis distance are low-passed with this time constant
    /// before the decisions (the sensor noise and solver jitter of one step are no verdict), s.
    pub verdict_time: f64,
    /// … or after this long, s.
    pub gait_timeout: f64,
    /// Record a sample every this many steps.
    pub record_every: usize,
    /// Stop after this time whatever happens, s.
    pub max_time: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
}

impl Default for TrialParams {
    fn default() -> Self {
        Self {
            initial_stiffness: [12.0, 2.0, 2.0],
            stiffness_bounds: (0.5, 60.0),
            stiffness_time: 0.05,
            settle: 0.3,
            unstable_timeout: 2.0,
            drop_distance: 0.015,
            replan_period: 0.05,
            gait_tolerance: 0.005,
            stall_distance: 0.0005,
            stall_time: 0.1,
            min_gain: 0.002,
            verdict_time: 0.05,
            gait_timeout: 0.5,
            record_every: 10,
            max_time: 30.0,
            seed: 0,
        }
    }
}

impl TrialParams {
    fn validate(&self) -> Result<(), AdaptError> {
        check_stiffness(&self.initial_stiffness)?;
        let (lo, hi) = self.stiffness_bounds;
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi >= lo) {
            return Err(AdaptError::param(
                "stiffness_bounds",
                format!("{lo}…{hi}"),
                "0 < lo ≤ hi",
            ));
        }
        positive("stiffness_time", self.stiffness_time)?;
        non_negative("settle", self.settle)?;
        positive("unstable_timeout", self.unstable_timeout)?;
        positive("drop_distance", self.drop_distance)?;
        positive("replan_period", self.replan_period)?;
        positive("gait_tolerance", self.gait_tolerance)?;
        non_negative("stall_distance", self.stall_distance)?;
        positive("stall_time", self.stall_time)?;
        non_negative("min_gain", self.min_gain)?;
        non_negative("verdict_time", self.verdict_time)?;
        positive("gait_timeout", self.gait_timeout)?;
        positive("max_time", self.max_time)?;
        if self.record_every == 0 {
            return Err(AdaptError::param("record_every", 0, "at least 1"));
        }
        Ok(())
    }
}

/// A three-fingertip grasp: contacts and outward normals in the object's frame, in the
/// paper's order F1, F2, F3 (thumb).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Grasp {
    /// Contact points.
    pub contacts: [Vector3; 3],
    /// Outward unit normals.
    pub normals: [Vector3; 3],
}

impl Grasp {
    fn validate(&self) -> Result<(), AdaptError> {
        let ok = self
            .contacts
            .iter()
            .chain(&self.normals)
            .all(|v| v.iter().all(|x| x.is_finite()))
            && self.normals.iter().all(|n| (n.norm() - 1.0).abs() < 1e-3);
        if !ok {
            return Err(AdaptError::param(
                "grasp",
                format!("{self:?}"),
                "finite contacts, unit normals",
            ));
        }
        Ok(())
    }
}

/// Everything a trial needs.
pub struct Setup<'a, H> {
    /// The object.
    pub body: &'a ObjectBody,
    /// The grasp.
    pub grasp: Grasp,
    /// Θ (needed by [`Method::Baseline`] and [`Method::Hfts`]).
    pub model: Option<&'a StabilityModel>,
    /// The HFTS gaiting planner (needed by [`Method::Hfts`]).
    pub gaiter: Option<&'a Gaiter<'a, H>>,
    /// Physics.
    pub sim: SimParams,
    /// Controller.
    pub impedance: ImpedanceParams,
    /// Sensors.
    pub tactile: TactileParams,
}

/// How a trial ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Outcome {
    /// The scenario ran to its end with the object held.
    Survived,
    /// The object left the hand.
    Dropped,
    /// Fewer than two fingertips touched.
    LostContact,
    /// Θ predicted unstable for the timeout.
    PredictedUnstable,
}

/// One recorded instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// K.
    pub stiffness: [f64; 3],
    /// L, m.
    pub rest: [f64; 3],
    /// S: the compressed readings `ln(1 + f/f₀)` of `(f_n, f_t)` per fingertip, F1 to F3
    /// (dimensionless; [`crate::tactile::Tactile::state`]), not forces.
    pub tactile: [f64; 6],
    /// `ln p(g | Θ)` (when Θ is given).
    pub log_likelihood: Option<f64>,
    /// Θ's verdict (on the low-passed log-likelihood).
    pub stable: Option<bool>,
    /// Low-passed Mahalanobis distance to the nearest component.
    pub mahalanobis: Option<f64>,
    /// Gaiting finger (0 = F1, 1 = F2).
    pub gaiting: Option<usize>,
    /// Added mass, kg.
    pub added_mass: f64,
    /// Base acceleration, m/s².
    pub accel: [f64; 3],
    /// How far the centre of mass moved in the hand, m.
    pub offset: f64,
    /// Fingertips touching.
    pub touching: usize,
}

/// One gaiting decision.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GaitEvent {
    /// When, s.
    pub t: f64,
    /// Finger (0 = F1, 1 = F2).
    pub finger: usize,
    /// Planning wall time, s (HFTS: both searches).
    pub seconds: f64,
    /// Nodes explored.
    pub explored: usize,
    /// Share of `G_Φ` explored.
    pub explored_fraction: f64,
    /// `‖L − L*‖` the plan promises, m.
    pub rest_residual: f64,
    /// Whether it continued the finger already moving (re-targeting).
    pub retarget: bool,
    /// How far the fingertip's centre was from its new target when the plan was made, m.
    pub distance: f64,
}

/// A finished trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialResult {
    /// How it ended.
    pub outcome: Outcome,
    /// When, s.
    pub end_time: f64,
    /// Object mass, kg.
    pub object_mass: f64,
    /// Added mass held at the end (at failure: when it failed), kg.
    pub added_mass: f64,
    /// The largest shake level completed while holding, m/s² (0 = none).
    pub max_accel: f64,
    /// The largest vertical load the initial contacts hold quasi-statically (clarabel), N.
    pub static_capacity: f64,
    /// The recorded series.
    pub series: Vec<Sample>,
    /// Gaiting decisions.
    pub gaits: Vec<GaitEvent>,
    /// Steps with stiffness adaptation.
    pub adapting_steps: usize,
    /// Mean wall time of Θ's assessment per step, µs.
    pub assess_us: f64,
    /// Largest wall time of one controller step (without physics), µs; a gaiting replan in it
    /// counted as [`Gaiter::plan_timed`] times it (the searches on a core each).
    pub max_step_us: f64,
}

struct ActiveGait {
    finger: usize,
    /// Target fingertip centre, object frame.
    target: Vector3,
    stiffness: f64,
    started: f64,
    /// Distance to the target at the last stall check, and when.
    checked: (f64, f64),
}

/// Runs one trial.
pub fn run_trial<H: HandModel + Sync>(
    setup: &Setup<'_, H>,
    scenario: &Scenario,
    method: Method,
    params: &TrialParams,
) -> Result<TrialResult, AdaptError> {
    run_trial_with_progress(setup, scenario, method, params, &|_, _| {})
}

/// [`run_trial`] calling `progress(t, end)` every 100 steps (simulated seconds).
pub fn run_trial_with_progress<H: HandModel + Sync>(
    setup: &Setup<'_, H>,
    scenario: &Scenario,
    method: Method,
    params: &TrialParams,
    progress: &dyn Fn(f64, f64),
) -> Result<TrialResult, AdaptError> {
    params.validate()?;
    scenario.validate()?;
    setup.grasp.validate()?;
    setup.sim.validate()?;
    setup.impedance.validate()?;
    setup.tactile.validate()?;
    if method != Method::None && setup.model.is_none() {
        return Err(AdaptError::CannotStart {
            why: format!("{} needs the stability model Θ", method.label()),
        });
    }
    if method == Method::Hfts && setup.gaiter.is_none() {
        return Err(AdaptError::CannotStart {
            why: "HFTS gaiting needs the fingertip hierarchy and the hand".into(),
        });
    }
    let g = &setup.grasp;
    let r = setup.sim.tip_radius;
    let body = setup.body;
    let com = body.centre_of_mass();
    let load0 = scenario.initial_load();
    // Reported, not simulated: can the contacts hold the object at all?
    let contacts: Vec<Contact> = (0..3)
        .map(|i| Contact {
            position: g.contacts[i],
            normal: g.normals[i],
        })
        .collect();
    let cap = max_load(
        &contacts,
        setup.sim.friction,
        setup.impedance.max_force,
        -Vector3::z(),
        com,
    )?
    .value;
    let weight = (body.mass() + load0) * setup.sim.gravity;
    if cap < weight {
        return Err(AdaptError::DoesNotHold {
            why: format!(
                "the contacts hold at most {:.3} N within µ = {} and f_max = {} N; the object weighs {:.3} N",
                cap, setup.sim.friction, setup.impedance.max_force, weight
            ),
        });
    }
    let centres: [Vector3; 3] = std::array::from_fn(|i| g.contacts[i] + g.normals[i] * r);
    let mut sim = Sim::new(body, &centres, &setup.sim)?;
    let mut ctl = Impedance::new(setup.impedance, params.initial_stiffness, &centres)?;
    let mut tactile = Tactile::new(setup.tactile);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(params.seed);
    let dt = setup.sim.dt;
    let levels = scenario.levels();
    let shake_start = params.settle + 0.5;
    let level_time: Vec<f64> = levels.iter().map(|(_, th)| 4.0 * th).collect();
    let end_time = match *scenario {
        Scenario::Fill { rate, max_added } => params.settle + max_added / rate,
        Scenario::Shake { .. } => shake_start + level_time.iter().sum::<f64>() + 0.3,
        Scenario::Hold { duration, .. } => params.settle + duration,
    }
    .min(params.max_time);
    let (klo, khi) = params.stiffness_bounds;
    let mut series = Vec::new();
    let mut gaits = Vec::new();
    let mut active: Option<ActiveGait> = None;
    let mut regression = manifold_learn::gmm::gmr::Prediction::default();
    let mut last_plan = f64::NEG_INFINITY;
    let mut unstable_since: Option<f64> = None;
    let mut smoothed: Option<(f64, f64)> = None;
    let mut lost_since: Option<f64> = None;
    let (mut assess_total, mut assess_n, mut max_step_us) = (0.0, 0usize, 0.0f64);
    let mut adapting_steps = 0;
    let mut outcome = Outcome::Survived;
    let mut step = 0usize;
    let com_world0 = com;
    let mut max_accel = 0.0;
    loop {
        let t = sim.time();
        if t >= end_time {
            break;
        }
        if step % 100 == 0 {
            progress(t, end_time);
        }
        // Scenario inputs.
        let ramp = if params.settle > 0.0 {
            (t / params.settle).min(1.0)
        } else {
            1.0
        };
        let (added, accel) = match *scenario {
            Scenario::Fill { rate, max_added } => (
                ((t - params.settle).max(0.0) * rate).min(max_added),
                Vector3::zeros(),
            ),
            Scenario::Hold { load, .. } => (load * ramp, Vector3::zeros()),
            Scenario::Shake { axis, load, .. } => {
                let mut a = 0.0;
                let mut ts = t - shake_start;
                if ts >= 0.0 {
                    let mut completed = 0.0;
                    for (k, (lvl, th)) in levels.iter().enumerate() {
                        if ts < level_time[k] {
                            let phase = (ts / th).floor() as usize;
                            a = match phase {
                                0 | 3 => *lvl,
                                _ => -*lvl,
                            };
                            break;
                        }
                        ts -= level_time[k];
                        completed = *lvl;
                    }
                    max_accel = completed;
                }
                let dir = match axis {
                    ShakeAxis::Horizontal => Vector3::x(),
                    ShakeAxis::Vertical => Vector3::z(),
                };
                (load * ramp, dir * a)
            }
        };
        // Gravity ramps in with the loads: the object is lifted over `settle`.
        sim.set_added_mass(added)?;
        let ts = Instant::now();
        let mut plan_excess = 0.0;
        tactile.update(sim.readings(), dt, &mut rng);
        let p = sim.tip_positions();
        let v = sim.tip_velocities();
        let pose = sim.object_pose();
        let points: [Vector3; 3] = std::array::from_fn(|i| {
            tactile.points()[i]
                .filter(|_| sim.readings()[i].is_some())
                .unwrap_or_else(|| {
                    let c = (p[0] + p[1] + p[2]) / 3.0;
                    let d = (c - p[i])
                        .try_normalize(1e-12)
                        .unwrap_or_else(Vector3::zeros);
                    p[i] + d * r
                })
        });
        let rest =
            VirtualFrame::from_fingertips(&points).map_or([0.0; 3], |f| f.rest_lengths(&points));
        let state = GraspState {
            stiffness: ctl.stiffness(),
            rest,
            tactile: tactile.state(),
        };
        let assessment = match setup.model {
            Some(m) => {
                let t0 = Instant::now();
                let mut a = m.assess(&state)?;
                assess_total += t0.elapsed().as_secs_f64();
                assess_n += 1;
                let w = dt / (params.verdict_time + dt);
                let (ll, md) = match smoothed {
                    Some((ll, md)) => (
                        ll + w * (a.log_likelihood - ll),
                        md + w * (a.mahalanobis - md),
                    ),
                    None => (a.log_likelihood, a.mahalanobis),
                };
                smoothed = Some((ll, md));
                a.log_likelihood = ll;
                a.mahalanobis = md;
                a.stable = ll >= m.threshold();
                a.within = md <= m.mahalanobis_threshold();
                Some(a)
            }
            None => None,
        };
        let decide = t >= params.settle && method != Method::None;
        if let (true, Some(a), Some(model)) = (decide, assessment, setup.model) {
            if a.stable {
                // Stable again mid-gait: stop there (E Fig. 10).
                if active.take().is_some() {
                    ctl.rebase(&p);
                }
            } else {
                let mut adapt = a.within;
                if !a.within && t - last_plan >= params.replan_period {
                    last_plan = t;
                    let target = model.target_rest(a.nearest).expect("component index");
                    let inv = pose.inverse();
                    let planned: Option<(usize, Vector3, GaitEvent)> = match method {
                        Method::Hfts => {
                            let gaiter = setup.gaiter.expect("checked");
                            // Alg. 8 starts from λ_g, "the node that represents the current
                            // grasp contacts" (E Eq. 20): the units nearest the measured
                            // contacts, in the object's frame. The planned contacts are not
                            // where the fingertips are once they slide (5–7 mm away on
                            // rivella), and a search from them optimised the wrong residual.
                            let measured: [Vector3; 3] = std::array::from_fn(|i| {
                                inv.transform_point(&Point3::from(points[i])).coords
                            });
                            let tp = Instant::now();
                            let (planned, secs) = gaiter.plan_timed(&measured, &target)?;
                            // The step's time counts the searches as run on a core each,
                            // not the join's wall time inside a parallel batch.
                            plan_excess = tp.elapsed().as_secs_f64() - secs;
                            planned.map(|pl| {
                                let centre = pl.position + pl.normal * r;
                                (
                                    pl.finger,
                                    centre,
                                    GaitEvent {
                                        t,
                                        finger: pl.finger,
                                        seconds: pl.seconds,
                                        explored: pl.explored,
                                        explored_fraction: pl.explored_fraction,
                                        rest_residual: pl.rest_residual,
                                        retarget: false,
                                        distance: 0.0,
                                    },
                                )
                            })
                        }
                        Method::Baseline => {
                            let t0 = Instant::now();
                            let (finger, q) = baseline_target(&points, &target);
                            let c = (points[0] + points[1] + points[2]) / 3.0;
                            let u = (q - c).try_normalize(1e-12).unwrap_or_else(Vector3::x);
                            let centre = inv.transform_point(&Point3::from(q + u * r)).coords;
                            Some((
                                finger,
                                centre,
                                GaitEvent {
                                    t,
                                    finger,
                                    seconds: t0.elapsed().as_secs_f64(),
                                    explored: 0,
                                    explored_fraction: 0.0,
                                    rest_residual: 0.0,
                                    retarget: false,
                                    distance: 0.0,
                                },
                            ))
                        }
                        Method::None => None,
                    };
                    let current = rest_residual(&points, &target);
                    let planned =
                        planned.filter(|(_, _, ev)| current - ev.rest_residual >= params.min_gain);
                    match planned {
                        Some((finger, centre, mut ev)) => {
                            let world = pose.transform_point(&Point3::from(centre)).coords;
                            let d = (world - p[finger]).norm();
                            ev.distance = d;
                            match &mut active {
                                Some(gg) if gg.finger == finger => {
                                    gg.target = centre;
                                    ev.retarget = true;
                                }
                                _ => {
                                    if active.is_some() {
                                        ctl.rebase(&p);
                                    }
                                    active = Some(ActiveGait {
                                        finger,
                                        target: centre,
                                        stiffness: d * setup.impedance.gait_gamma,
                                        started: t,
                                        checked: (d, t),
                                    });
                                }
                            }
                            gaits.push(ev);
                        }
                        None => adapt = true,
                    }
                }
                if adapt || active.is_none() {
                    let target = model.adapt_stiffness_into(&state, &mut regression)?;
                    let k = ctl.stiffness();
                    let w = (dt / params.stiffness_time).min(1.0);
                    let nk: [f64; 3] = std::array::from_fn(|j| {
                        let tj = if target[j].is_finite() {
                            target[j]
                        } else {
                            k[j]
                        };
                        (k[j] + w * (tj - k[j])).clamp(klo, khi)
                    });
                    ctl.set_stiffness(nk)?;
                    adapting_steps += 1;
                }
            }
        }
        // Gait progress.
        let spring = active.as_ref().map(|gg| GaitSpring {
            finger: gg.finger,
            target: pose.transform_point(&Point3::from(gg.target)).coords,
            stiffness: gg.stiffness,
        });
        if let Some(s) = &spring {
            let gg = active.as_mut().expect("active");
            let d = (s.target - p[s.finger]).norm();
            let mut stalled = false;
            if t - gg.checked.1 >= params.stall_time {
                stalled = gg.checked.0 - d < params.stall_distance;
                gg.checked = (d, t);
            }
            if d < params.gait_tolerance || stalled || t - gg.started > params.gait_timeout {
                active = None;
                ctl.rebase(&p);
            }
        }
        let spring = spring.filter(|_| active.is_some());
        let forces = ctl.forces(&p, &v, spring.as_ref());
        max_step_us = max_step_us.max((ts.elapsed().as_secs_f64() - plan_excess).max(0.0) * 1e6);
        // The hand base's acceleration; gravity scaled by the lift ramp.
        let lift = Vector3::new(0.0, 0.0, -setup.sim.gravity * (1.0 - ramp));
        sim.step(&forces, &(accel + lift))?;
        step += 1;
        // Failure checks.
        let pose1 = sim.object_pose();
        let offset = (pose1.transform_point(&Point3::from(com_world0)).coords - com_world0).norm();
        let touching = tactile.touching();
        if step % params.record_every == 0 {
            series.push(Sample {
                t,
                stiffness: ctl.stiffness(),
                rest,
                tactile: state.tactile,
                log_likelihood: assessment.map(|a| a.log_likelihood),
                stable: assessment.map(|a| a.stable),
                mahalanobis: assessment.map(|a| a.mahalanobis),
                gaiting: active.as_ref().map(|gg| gg.finger),
                added_mass: added,
                accel: [accel.x, accel.y, accel.z],
                offset,
                touching,
            });
        }
        if t < params.settle {
            continue;
        }
        if offset > params.drop_distance {
            outcome = Outcome::Dropped;
            break;
        }
        if touching < 2 {
            let s = *lost_since.get_or_insert(t);
            if t - s > 0.1 {
                outcome = Outcome::LostContact;
                break;
            }
        } else {
            lost_since = None;
        }
        match assessment {
            Some(a) if !a.stable => {
                let s = *unstable_since.get_or_insert(t);
                if t - s > params.unstable_timeout {
                    outcome = Outcome::PredictedUnstable;
                    break;
                }
            }
            _ => unstable_since = None,
        }
    }
    let added_mass = sim.added_mass();
    if outcome == Outcome::Survived
        && let Scenario::Shake { a_end, .. } = scenario
    {
        max_accel = *a_end;
    }
    Ok(TrialResult {
        outcome,
        end_time: sim.time(),
        object_mass: body.mass(),
        added_mass,
        max_accel,
        static_capacity: cap,
        series,
        gaits,
        adapting_steps,
        assess_us: if assess_n > 0 {
            assess_total / assess_n as f64 * 1e6
        } else {
            0.0
        },
        max_step_us,
    })
}

/// A recorded series as CSV with a header (one row per [`Sample`]); `s_n_i`, `s_t_i` are S's
/// compressed readings of fingertip i (`ln(1 + f/f₀)`, dimensionless), not forces.
pub fn series_csv(series: &[Sample]) -> String {
    use std::fmt::Write as _;
    let mut s = String::from(
        "t,k_x,k_y,k_z,l_1,l_2,l_3,s_n_1,s_t_1,s_n_2,s_t_2,s_n_3,s_t_3,log_likelihood,mahalanobis,stable,gaiting,added_mass,accel_x,accel_y,accel_z,offset,touching\n",
    );
    for p in series {
        let opt = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v:.6}"));
        let _ = writeln!(
            s,
            "{:.4},{},{},{},{},{},{},{},{:.6},{:.3},{:.3},{:.3},{:.6},{}",
            p.t,
            p.stiffness.map(|v| format!("{v:.4}")).join(","),
            p.rest.map(|v| format!("{v:.6}")).join(","),
            p.tactile.map(|v| format!("{v:.5}")).join(","),
            opt(p.log_likelihood),
            opt(p.mahalanobis),
            p.stable.map_or(String::new(), |b| u8::from(b).to_string()),
            p.gaiting.map_or(String::new(), |g| format!("F{}", g + 1)),
            p.added_mass,
            p.accel[0],
            p.accel[1],
            p.accel[2],
            p.offset,
            p.touching,
        );
    }
    s
}
