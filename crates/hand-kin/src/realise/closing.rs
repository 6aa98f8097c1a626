//! Paper C's execution of a planned grasp (C §4.4): the hand aligned to the contacts by the
//! rigid fit of its pads, the fingers that start inside the object opened, then every grasp
//! finger closed until it touches; the grasp is the one the closed hand makes.
//!
//! Each grasp finger moves its own DOFs (those no other grasp finger's chain uses: the
//! Barrett's shared spread stays where the table put it) by proportional increments along
//! `Jᵀ n` — the joint motion that moves its pad along the pad's normal, toward the surface it
//! faces — re-evaluated at every increment: backwards while any of the finger's links is in the
//! object, then forwards until one of them touches (`close_touch`), the touching configuration
//! refined by bisection. The contact of a finger is the true-surface point nearest the
//! finger's link sample closest to the surface — on the pad or wherever else the finger met
//! the object (C counts the contacts the closed hand makes). The grasp is then judged at those
//! contacts: force closure at the acceptance µ, no body link deeper than `max_penetration`, no
//! grasp fingertip link deeper than `max_tip_penetration`, no self-collision.
//!
//! Simplifications, said plainly: C follows the closing with a numerical gradient descent on
//! the joints that brings the simulated contacts nearer the planned ones; we stop at the
//! closed hand (the contacts it makes are what is judged either way). One contact per finger
//! (its closest sample), where a simulator would report every touching patch. Fingers close
//! one after another against a static object, not simultaneously with the object free to move.

use super::{Depth, Realiser};
use crate::collision::CollisionModel;
use crate::hand::Hand;
use crate::object::ObjectModel;
use crate::{HandError, Workspace};
use hfts::Vector3;
use hfts::hand::{Failure, Realisation, Target};
use nalgebra::{Isometry3, Point3};

/// Increments a finger may take opening or closing before it is given up.
const MAX_STEPS: usize = 400;
/// Bisections of the last closing increment.
const BISECTIONS: usize = 12;

/// A grasp executed by closing the hand (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Closed {
    /// Joint values of the closed hand.
    pub q: Vec<f64>,
    /// Hand base pose in the object frame.
    pub pose: Isometry3<f64>,
    /// The grasp fingertips' pads (object frame).
    pub pads: Vec<Vector3>,
    /// Per grasp finger: the contact the closed finger makes (true-surface point, outward
    /// normal); for a finger that never touched, the surface point nearest its closest sample
    /// (its pad when its links have no collision geometry).
    pub contacts: Vec<Target>,
    /// Per grasp finger: the link that touches.
    pub links: Vec<usize>,
    /// Per grasp finger: the closest sample's signed distance from the surface.
    pub gaps: Vec<f64>,
    /// Qµ at the contacts (0 when a finger does not touch).
    pub q_contacts: f64,
    /// Deepest body link and fingertip link in the object; measured only when the contacts
    /// pass the earlier checks (every finger touching, force closure), `None` otherwise (the
    /// verdict is then known without it, and measuring it is most of a closing's cost).
    pub penetration: Option<(Depth, Depth)>,
    /// Why the closed hand does not hold the object; `None` when it does.
    pub failure: Option<Failure>,
}

/// One grasp finger's closing data.
struct Finger {
    /// Its grasp fingertip (index into `hand.tips`).
    tip: usize,
    /// DOFs only this grasp finger uses.
    own: Vec<usize>,
    /// Indices into the realiser's fine link samples of the links these DOFs move (the
    /// contacts are found among them).
    links: Vec<usize>,
    /// The same links among the coarse samples (the sweep tests them: a 4 mm spacing lets a
    /// surface of radius `r` come between samples by `spacing²/8r`, 0.07 mm at r = 3 cm).
    sweep: Vec<usize>,
}

impl Realiser {
    fn fingers(&self, hand: &Hand) -> Vec<Finger> {
        let dofs_of = |t: usize| -> Vec<usize> {
            hand.tips[t]
                .chain
                .iter()
                .filter_map(|&ji| hand.kin.joints[ji].drive.map(|d| d.dof))
                .collect()
        };
        let all: Vec<Vec<usize>> = hand.grasp.iter().map(|&t| dofs_of(t)).collect();
        hand.grasp
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                let mut own: Vec<usize> = all[i]
                    .iter()
                    .copied()
                    .filter(|d| {
                        all.iter()
                            .enumerate()
                            .all(|(k, o)| k == i || !o.contains(d))
                    })
                    .collect();
                own.sort_unstable();
                own.dedup();
                let moved = |set: &[super::LinkPoints]| -> Vec<usize> {
                    set.iter()
                        .enumerate()
                        .filter(|(_, lp)| {
                            self.chains[lp.link].iter().any(|&ji| {
                                hand.kin.joints[ji]
                                    .drive
                                    .is_some_and(|d| own.contains(&d.dof))
                            })
                        })
                        .map(|(k, _)| k)
                        .collect()
                };
                let links = moved(&self.fine);
                let sweep = moved(&self.coarse);
                Finger {
                    tip: t,
                    own,
                    links,
                    sweep,
                }
            })
            .collect()
    }

    /// The unit closing direction of finger `f` over its own DOFs (`Jᵀ n` of its pad, root
    /// frame) after `forward` into `ws`; `None` when its pad cannot move along its normal.
    fn closing_direction(&self, hand: &Hand, f: &Finger, ws: &Workspace) -> Option<Vec<f64>> {
        let tp = hand.tip(f.tip, ws);
        let mut v = vec![0.0; f.own.len()];
        for &ji in &hand.tips[f.tip].chain {
            if let Some((dof, m, col)) = hand.kin.point_column(ji, ws, &tp.position)
                && let Some(k) = f.own.iter().position(|&d| d == dof)
            {
                v[k] += m * col.dot(&tp.normal);
            }
        }
        let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        (n > 1e-9).then(|| v.into_iter().map(|x| x / n).collect())
    }

    /// The smallest local signed distance of finger `f`'s link samples (clusters farther than
    /// `horizon` from the surface skipped: the result is then only known to exceed it).
    fn finger_gap(
        &self,
        f: &Finger,
        object: &ObjectModel,
        ws: &Workspace,
        pose: &Isometry3<f64>,
        horizon: f64,
    ) -> f64 {
        let mut best = f64::INFINITY;
        for &k in &f.sweep {
            let lp = &self.coarse[k];
            let lwp = pose * ws.links[lp.link];
            let dc = object.local_value(&(lwp * Point3::from(lp.centre)).coords);
            if dc - lp.reach > horizon {
                best = best.min(dc - lp.reach);
                continue;
            }
            for (cc, cr, pts) in &lp.clusters {
                let d = object.local_value(&(lwp * Point3::from(*cc)).coords);
                if d - cr > horizon {
                    best = best.min(d - cr);
                    continue;
                }
                for pl in pts {
                    let d = object.local_value(&(lwp * Point3::from(*pl)).coords);
                    best = best.min(d);
                }
            }
        }
        best
    }

    /// Moves finger `f` by `step` (radians or metres of joint motion, signed) along its closing
    /// direction; `false` when its joint limits (or a direction it lacks) stop it.
    fn step_finger(
        &self,
        hand: &Hand,
        f: &Finger,
        q: &mut [f64],
        ws: &mut Workspace,
        step: f64,
    ) -> bool {
        let Some(dir) = self.closing_direction(hand, f, ws) else {
            return false;
        };
        let before: Vec<f64> = f.own.iter().map(|&d| q[d]).collect();
        for (k, &d) in f.own.iter().enumerate() {
            let dof = &hand.kin.dofs[d];
            q[d] = (q[d] + step * dir[k]).clamp(dof.lower, dof.upper);
        }
        hand.forward_unchecked(q, ws);
        f.own
            .iter()
            .zip(&before)
            .any(|(&d, b)| (q[d] - b).abs() > 1e-12)
    }

    /// Paper C's execution of the grasp of `targets` from joint values `start` (see the
    /// module docs).
    pub fn close(
        &self,
        hand: &Hand,
        collision: &CollisionModel,
        object: &ObjectModel,
        targets: &[Target],
        start: &[f64],
    ) -> Result<Closed, HandError> {
        self.check_input(hand, targets, start)?;
        let p = &self.params;
        let a = &self.accept;
        let centre = targets.iter().map(|t| t.position).sum::<Vector3>() / targets.len() as f64;
        let mut ws = hand.workspace();
        let (mut q, pose, _) = self.start_from(
            hand,
            object,
            targets,
            0.0,
            start,
            &centre,
            &mut ws,
            f64::INFINITY,
        );
        let fingers = self.fingers(hand);
        let touch = p.close_touch;
        let horizon = p.close_step * 0.2 + touch;
        for f in &fingers {
            // Open while inside the object.
            let mut steps = 0;
            while steps < MAX_STEPS
                && self.finger_gap(f, object, &ws, &pose, horizon) < 0.0
                && self.step_finger(hand, f, &mut q, &mut ws, -p.close_step)
            {
                steps += 1;
            }
            // Close until touching.
            let mut steps = 0;
            let mut gap = self.finger_gap(f, object, &ws, &pose, horizon);
            while steps < MAX_STEPS && gap > touch {
                let before = q.clone();
                if !self.step_finger(hand, f, &mut q, &mut ws, p.close_step) {
                    break;
                }
                gap = self.finger_gap(f, object, &ws, &pose, horizon);
                if gap <= touch {
                    // Bisect the last increment down to the touching configuration.
                    let after = q.clone();
                    let (mut lo, mut hi) = (0.0f64, 1.0f64);
                    for _ in 0..BISECTIONS {
                        let mid = 0.5 * (lo + hi);
                        for &d in &f.own {
                            q[d] = before[d] + mid * (after[d] - before[d]);
                        }
                        hand.forward_unchecked(&q, &mut ws);
                        if self.finger_gap(f, object, &ws, &pose, horizon) <= touch {
                            hi = mid;
                        } else {
                            lo = mid;
                        }
                    }
                    for &d in &f.own {
                        q[d] = before[d] + hi * (after[d] - before[d]);
                    }
                    hand.forward_unchecked(&q, &mut ws);
                    break;
                }
                steps += 1;
            }
        }
        // The contacts the closed fingers make: each finger's sample nearest the true surface.
        let mut contacts = Vec::with_capacity(fingers.len());
        let mut links = Vec::with_capacity(fingers.len());
        let mut gaps = Vec::with_capacity(fingers.len());
        for f in &fingers {
            // The samples whose local distance is within 1 mm of the finger's least, then the
            // exact distance for those alone.
            let mut near: Vec<(f64, Vector3, usize)> = Vec::new();
            for &k in &f.links {
                let lp = &self.fine[k];
                let lwp = pose * ws.links[lp.link];
                for (_, _, pts) in &lp.clusters {
                    for pl in pts {
                        let pw = (lwp * Point3::from(*pl)).coords;
                        near.push((object.local_value(&pw), pw, lp.link));
                    }
                }
            }
            let least = near.iter().map(|x| x.0).fold(f64::INFINITY, f64::min);
            let mut best: Option<(f64, Target, usize)> = None;
            for (_, pw, link) in near.iter().filter(|x| x.0 <= least + 0.001) {
                let (d, s, n) = object.distance(pw);
                if best.as_ref().is_none_or(|b| d < b.0) {
                    best = Some((
                        d,
                        Target {
                            position: s,
                            normal: n,
                        },
                        *link,
                    ));
                }
            }
            // A finger without link samples (no collision geometry) is judged by its pad.
            let (d, t, l) = best.unwrap_or_else(|| {
                let pad = (pose * Point3::from(hand.tip(f.tip, &ws).position)).coords;
                let (d, s, n) = object.distance(&pad);
                (
                    d,
                    Target {
                        position: s,
                        normal: n,
                    },
                    hand.tips[f.tip].link,
                )
            });
            gaps.push(d);
            contacts.push(t);
            links.push(l);
        }
        let pads: Vec<Vector3> = hand
            .grasp
            .iter()
            .map(|&t| (pose * Point3::from(hand.tip(t, &ws).position)).coords)
            .collect();
        // Qµ only when every finger touches (a far contact is no contact).
        let q_contacts = if gaps.iter().all(|g| g.abs() <= a.max_pad_height) {
            self.contact_quality(object, &contacts, 1.0 / object.extent().max(1e-12))
        } else {
            0.0
        };
        let decided = gaps.iter().any(|g| g.abs() > a.max_pad_height) || q_contacts <= 0.0;
        let penetration = (!decided).then(|| self.penetration(collision, object, &ws, &pose));
        let failure = self.first_failure(
            hand,
            &gaps,
            q_contacts,
            penetration.unwrap_or_default(),
            collision.self_collision(&ws),
        );
        Ok(Closed {
            q,
            pose,
            pads,
            contacts,
            links,
            gaps,
            q_contacts,
            penetration,
            failure,
        })
    }

    /// [`Realiser::close`] as the planner's [`hfts::hand::Realisation`]: the grasp moves to the
    /// contacts the closed hand makes (`retargeted`), and the position errors are their
    /// distances from the planned contacts (C-fig8's positioning errors).
    pub fn close_judged(
        &self,
        hand: &Hand,
        collision: &CollisionModel,
        object: &ObjectModel,
        targets: &[Target],
        start: &[f32],
    ) -> Result<Realisation<Vec<f32>>, hfts::HftsError> {
        let q0: Vec<f64> = start.iter().map(|&x| x as f64).collect();
        let c = self
            .close(hand, collision, object, targets, &q0)
            .map_err(|e| hfts::HftsError::HandModel(Box::new(e)))?;
        let position_errors = c
            .contacts
            .iter()
            .zip(targets)
            .map(|(c, t)| {
                let e = (c.position - t.position).norm();
                if e.is_finite() { e } else { f64::INFINITY }
            })
            .collect();
        let normal_errors = c
            .contacts
            .iter()
            .zip(targets)
            .map(|(c, t)| c.normal.dot(&t.normal).clamp(-1.0, 1.0).acos())
            .collect();
        let collides = matches!(
            c.failure,
            Some(
                Failure::Penetration { .. }
                    | Failure::FingertipPenetration { .. }
                    | Failure::SelfCollision { .. }
            )
        );
        Ok(Realisation {
            config: c.q.iter().map(|&x| x as f32).collect(),
            pose: c.pose,
            position_errors,
            normal_errors,
            fingertips: c.pads,
            collides,
            failure: c.failure,
            contacts: c.contacts,
            retargeted: true,
            contact_quality: Some(c.q_contacts),
        })
    }
}
