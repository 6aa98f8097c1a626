//! The physics: the object and three fingertips in rapier3d (f64).
//!
//! * The object is a dynamic rigid body: the collision shape and the mass properties of
//!   [`ObjectBody`], plus an added point mass at its centre of mass that can grow (filling).
//! * Each fingertip is a dynamic ball of the hand's pad radius with its rotation locked (a
//!   fingertip does not roll) and its weight compensated, driven only by the controller's
//!   force. We do not simulate the hand's links: the fingertips are force-driven bodies, the
//!   form the issue allows; the hand enters through its reachability (the gaiting search) and
//!   the force limit of the controller.
//! * The world is the hand's frame. A hand base that accelerates with `a(t)` is simulated as
//!   the fictitious force `−m a(t)` on the object (the fingertips are carried by the hand, so
//!   the controller compensates their own inertia), next to gravity.
//! * Coulomb friction (rapier's, coefficient [`SimParams::friction`]), no restitution.
//! * Contact forces are read the way a fingertip force sensor would measure them: the change
//!   of the fingertip's momentum over the step minus the controller's force. The contact normal
//!   comes from rapier's contact manifold, the contact point is the ball's surface point along
//!   it.

use crate::body::ObjectBody;
use crate::error::positive;
use crate::{AdaptError, Vector3, to_glam, to_na};
use ::nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use rapier3d_f64::prelude::*;

/// Physical parameters of the simulation.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimParams {
    /// Time step, s (the controller runs once per step).
    pub dt: f64,
    /// Coulomb friction coefficient between fingertip and object.
    pub friction: f64,
    /// Fingertip (ball) radius, m.
    pub tip_radius: f64,
    /// Fingertip mass, kg.
    pub tip_mass: f64,
    /// Gravity, m/s², along −z of the hand frame.
    pub gravity: f64,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            friction: 0.8,
            tip_radius: 0.012,
            tip_mass: 0.02,
            gravity: 9.81,
        }
    }
}

impl SimParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), AdaptError> {
        positive("dt", self.dt)?;
        positive("friction", self.friction)?;
        positive("tip_radius", self.tip_radius)?;
        positive("tip_mass", self.tip_mass)?;
        crate::error::non_negative("gravity", self.gravity)?;
        if self.dt > 0.01 {
            return Err(AdaptError::param("dt", self.dt, "at most 10 ms"));
        }
        Ok(())
    }
}

/// What a fingertip's sensor reads in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactReading {
    /// Total contact force on the fingertip (hand frame), N.
    pub force: Vector3,
    /// Unit contact normal, from the object towards the fingertip.
    pub normal: Vector3,
    /// Contact point on the fingertip's surface (hand frame).
    pub point: Vector3,
    /// Normal force, N (≥ 0).
    pub normal_force: f64,
    /// Tangential (friction) force magnitude, N.
    pub tangential_force: f64,
}

/// The simulated world.
pub struct Sim {
    world: PhysicsWorld,
    object: RigidBodyHandle,
    object_collider: ColliderHandle,
    tips: [RigidBodyHandle; 3],
    tip_colliders: [ColliderHandle; 3],
    props: MassProperties,
    added: f64,
    params: SimParams,
    readings: [Option<ContactReading>; 3],
    time: f64,
}

impl Sim {
    /// The object at the identity pose (object frame = hand frame at t = 0) and fingertip
    /// centres `tips`.
    pub fn new(
        body: &ObjectBody,
        tips: &[Vector3; 3],
        params: &SimParams,
    ) -> Result<Self, AdaptError> {
        params.validate()?;
        if tips.iter().any(|p| !p.iter().all(|x| x.is_finite())) {
            return Err(AdaptError::param(
                "tips",
                "NaN",
                "fingertip positions must be finite",
            ));
        }
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.integration_parameters.dt = params.dt;
        let props = body.mass_properties();
        let (object, object_collider) = world.insert(
            RigidBodyBuilder::dynamic()
                .additional_mass_properties(props)
                .can_sleep(false),
            ColliderBuilder::new(body.shape().clone())
                .density(0.0)
                .friction(params.friction)
                .restitution(0.0),
        );
        let mut tip_h = Vec::with_capacity(3);
        let mut tip_c = Vec::with_capacity(3);
        for p in tips {
            let (h, c) = world.insert(
                RigidBodyBuilder::dynamic()
                    .translation(to_glam(p))
                    .lock_rotations()
                    .can_sleep(false),
                ColliderBuilder::ball(params.tip_radius)
                    .mass(params.tip_mass)
                    .friction(params.friction)
                    .restitution(0.0),
            );
            tip_h.push(h);
            tip_c.push(c);
        }
        Ok(Self {
            world,
            object,
            object_collider,
            tips: [tip_h[0], tip_h[1], tip_h[2]],
            tip_colliders: [tip_c[0], tip_c[1], tip_c[2]],
            props,
            added: 0.0,
            params: *params,
            readings: [None; 3],
            time: 0.0,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// Sets the added mass (kg, at the object's centre of mass): the filling of E-fig15 and
    /// the loads of E-fig20.
    pub fn set_added_mass(&mut self, kg: f64) -> Result<(), AdaptError> {
        crate::error::non_negative("added mass", kg)?;
        if kg > crate::body::MAX_MASS {
            return Err(AdaptError::param(
                "added mass",
                kg,
                "at most 10 t (body::MAX_MASS)",
            ));
        }
        if kg != self.added {
            self.added = kg;
            let extra = MassProperties::new(self.props.local_com, kg, Vector::ZERO);
            let total = self.props + extra;
            self.world.bodies[self.object].set_additional_mass_properties(total, true);
        }
        Ok(())
    }

    /// The added mass, kg.
    pub fn added_mass(&self) -> f64 {
        self.added
    }

    /// The object's total mass, kg.
    pub fn object_mass(&self) -> f64 {
        self.props.mass() + self.added
    }

    /// One step: `forces` on the fingertips (hand frame), the hand base's acceleration
    /// `base_accel` (hand frame, m/s²; the object feels `−m a` beside gravity). Errors (and
    /// leaves the world untouched) on a non-finite force or acceleration.
    pub fn step(&mut self, forces: &[Vector3; 3], base_accel: &Vector3) -> Result<(), AdaptError> {
        if !forces
            .iter()
            .chain([base_accel])
            .all(|v| v.iter().all(|x| x.is_finite()))
        {
            return Err(AdaptError::param(
                "forces",
                format!("{forces:?}, {base_accel:?}"),
                "fingertip forces and the base acceleration must be finite",
            ));
        }
        let m_obj = self.object_mass();
        let g = Vector3::new(0.0, 0.0, -self.params.gravity);
        let f_obj = (g - base_accel) * m_obj;
        {
            let b = &mut self.world.bodies[self.object];
            b.reset_forces(true);
            b.add_force(to_glam(&f_obj), true);
        }
        let mut v0 = [Vector3::zeros(); 3];
        for (i, h) in self.tips.iter().enumerate() {
            let b = &mut self.world.bodies[*h];
            v0[i] = to_na(b.linvel());
            b.reset_forces(true);
            b.add_force(to_glam(&forces[i]), true);
        }
        self.world.step();
        self.time += self.params.dt;
        for i in 0..3 {
            let b = &self.world.bodies[self.tips[i]];
            let v1 = to_na(b.linvel());
            let total = (v1 - v0[i]) * (self.params.tip_mass / self.params.dt) - forces[i];
            let centre = to_na(b.translation());
            self.readings[i] = self
                .world
                .narrow_phase
                .contact_pair(self.tip_colliders[i], self.object_collider)
                .filter(|pair| pair.has_any_active_contact())
                .and_then(|pair| {
                    let n = to_na(pair.total_impulse());
                    let nn = n.norm();
                    let normal = if nn > 0.0 {
                        n / nn
                    } else {
                        // Touching without a normal impulse: the direction from the closest
                        // manifold normal.
                        let m = pair.manifolds().first()?;
                        to_na(m.data.normal)
                    };
                    let normal = if normal.dot(&total) < 0.0 {
                        -normal
                    } else {
                        normal
                    };
                    let fnorm = total.dot(&normal).max(0.0);
                    let ft = (total - normal * total.dot(&normal)).norm();
                    Some(ContactReading {
                        force: total,
                        normal,
                        point: centre - normal * self.params.tip_radius,
                        normal_force: fnorm,
                        tangential_force: ft,
                    })
                });
        }
        Ok(())
    }

    /// Time since the start, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Fingertip centres (hand frame).
    pub fn tip_positions(&self) -> [Vector3; 3] {
        self.tips.map(|h| to_na(self.world.bodies[h].translation()))
    }

    /// Fingertip velocities.
    pub fn tip_velocities(&self) -> [Vector3; 3] {
        self.tips.map(|h| to_na(self.world.bodies[h].linvel()))
    }

    /// The latest sensor readings (`None`: no contact).
    pub fn readings(&self) -> &[Option<ContactReading>; 3] {
        &self.readings
    }

    /// The object's pose (object frame → hand frame).
    pub fn object_pose(&self) -> Isometry3<f64> {
        let p = self.world.bodies[self.object].position();
        let q = p.rotation;
        Isometry3::from_parts(
            Translation3::from(to_na(p.translation)),
            UnitQuaternion::from_quaternion(Quaternion::new(q.w, q.x, q.y, q.z)),
        )
    }

    /// The object's linear velocity.
    pub fn object_velocity(&self) -> Vector3 {
        to_na(self.world.bodies[self.object].linvel())
    }
}
