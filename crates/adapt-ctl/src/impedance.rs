//! Object-level grasp impedance control in the virtual frame (E §4, after \[55\] and \[32\]).
//!
//! With `o` and `R_o` the virtual frame of the fingertip centres (E Eq. 17), `u_i` the unit
//! vector from `o` to fingertip `i`, the grasp stiffness `K = (K_x, K_y, K_z)` acting along the
//! frame's axes and the commanded rest lengths `L⁰_i = L^ref_i − δ` (the reference lengths of
//! the grasp less a squeeze depth δ), fingertip `i` is commanded
//!
//! `f_i = R_o diag(κK) R_oᵀ (L⁰_i u_i − (p_i − o))`            (grasp springs)
//! `    − ⅓ (K_o (o − o_ref) + D_o ȯ)`                       (the frame held in the hand)
//! `    − (τ × (p_i − o)) / Σ_j ‖p_j − o‖²`                   (its orientation held, τ = K_r e_R + D_r ω)
//! `    − D_f ṗ_i`                                             (fingertip damping)
//!
//! clamped to `‖f_i‖ ≤ f_max`, the hand's force limit that makes stiffness adaptation alone
//! insufficient (E §5). κ converts the paper's stiffness numbers to N/m. During a gait the
//! moving fingertip also gets the virtual spring `k (p − p_i)` with `k = d_p Γ` (E §5.1, `d_p`
//! its distance to the new location `p` when the gait starts) and its grasp spring scaled by
//! [`ImpedanceParams::gait_squeeze`] so that it can slide.
//!
//! The paper names the controller (\[55\], \[32\]) without its equations beyond Eq. 17; the frame
//! and orientation holds and the damping are ours, the parts a real hand provides through its
//! joint position loops. Stated here and in the issue note.

use crate::error::{non_negative, positive};
use crate::vf::VirtualFrame;
use crate::{AdaptError, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Gains and limits of the controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImpedanceParams {
    /// κ: N/m per unit of the paper's stiffness K.
    pub stiffness_unit: f64,
    /// δ: squeeze depth, m (commanded rest lengths are the reference lengths less δ).
    pub squeeze: f64,
    /// K_o: stiffness holding the frame centre at its place in the hand, N/m.
    pub frame_stiffness: f64,
    /// D_o, N s/m.
    pub frame_damping: f64,
    /// K_r: stiffness holding the frame's orientation, N m/rad.
    pub rotation_stiffness: f64,
    /// D_r, N m s/rad.
    pub rotation_damping: f64,
    /// D_f: damping of each fingertip, N s/m.
    pub tip_damping: f64,
    /// f_max: the largest force a fingertip can exert, N.
    pub max_force: f64,
    /// Γ of the gaiting spring `k = d_p Γ`, N/m².
    pub gait_gamma: f64,
    /// Factor on the moving fingertip's grasp spring during a gait.
    pub gait_squeeze: f64,
}

impl Default for ImpedanceParams {
    fn default() -> Self {
        Self {
            stiffness_unit: 10.0,
            squeeze: 0.007,
            frame_stiffness: 400.0,
            frame_damping: 6.0,
            rotation_stiffness: 1.5,
            rotation_damping: 0.02,
            tip_damping: 0.6,
            max_force: 2.5,
            gait_gamma: 20000.0,
            gait_squeeze: 0.8,
        }
    }
}

impl ImpedanceParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), AdaptError> {
        positive("stiffness_unit", self.stiffness_unit)?;
        positive("squeeze", self.squeeze)?;
        positive("frame_stiffness", self.frame_stiffness)?;
        non_negative("frame_damping", self.frame_damping)?;
        non_negative("rotation_stiffness", self.rotation_stiffness)?;
        non_negative("rotation_damping", self.rotation_damping)?;
        non_negative("tip_damping", self.tip_damping)?;
        positive("max_force", self.max_force)?;
        positive("gait_gamma", self.gait_gamma)?;
        non_negative("gait_squeeze", self.gait_squeeze)?;
        Ok(())
    }
}

/// A gait in progress: fingertip `finger` is pulled towards `target` by `k = d_p Γ`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitSpring {
    /// The moving fingertip (0 = F1, 1 = F2).
    pub finger: usize,
    /// Where its centre is pulled (hand frame).
    pub target: Vector3,
    /// `k`, N/m.
    pub stiffness: f64,
}

/// The controller's state: stiffness, reference rest lengths, the frame's reference pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Impedance {
    params: ImpedanceParams,
    stiffness: [f64; 3],
    rest_ref: [f64; 3],
    origin_ref: Vector3,
    rotation_ref: Matrix3,
}

/// Checks a stiffness vector: finite and positive.
pub fn check_stiffness(k: &[f64; 3]) -> Result<(), AdaptError> {
    for &x in k {
        positive("stiffness", x)?;
    }
    Ok(())
}

impl Impedance {
    /// A controller holding the fingertips `p` as they are, with stiffness `k`.
    pub fn new(params: ImpedanceParams, k: [f64; 3], p: &[Vector3; 3]) -> Result<Self, AdaptError> {
        params.validate()?;
        check_stiffness(&k)?;
        let f = VirtualFrame::from_fingertips(p).ok_or_else(|| AdaptError::CannotStart {
            why: "the three fingertips are collinear: no virtual frame".into(),
        })?;
        Ok(Self {
            params,
            stiffness: k,
            rest_ref: f.rest_lengths(p),
            origin_ref: f.origin,
            rotation_ref: f.rotation,
        })
    }

    /// The gains.
    pub fn params(&self) -> &ImpedanceParams {
        &self.params
    }
    /// The stiffness K.
    pub fn stiffness(&self) -> [f64; 3] {
        self.stiffness
    }
    /// Sets K (finite, positive).
    pub fn set_stiffness(&mut self, k: [f64; 3]) -> Result<(), AdaptError> {
        check_stiffness(&k)?;
        self.stiffness = k;
        Ok(())
    }
    /// Reference rest lengths.
    pub fn rest_reference(&self) -> [f64; 3] {
        self.rest_ref
    }
    /// Takes the current fingertips' rest lengths as the reference (after a gait).
    pub fn rebase(&mut self, p: &[Vector3; 3]) {
        if let Some(f) = VirtualFrame::from_fingertips(p) {
            self.rest_ref = f.rest_lengths(p);
        }
    }

    /// The commanded fingertip forces for centres `p` moving at `v`.
    pub fn forces(
        &self,
        p: &[Vector3; 3],
        v: &[Vector3; 3],
        gait: Option<&GaitSpring>,
    ) -> [Vector3; 3] {
        let q = &self.params;
        let Some(f) = VirtualFrame::from_fingertips(p) else {
            // Degenerate: only damp.
            return [0, 1, 2].map(|i| -v[i] * q.tip_damping);
        };
        let kmat = f.rotation
            * Matrix3::from_diagonal(&Vector3::from(self.stiffness.map(|k| k * q.stiffness_unit)))
            * f.rotation.transpose();
        let vo = (v[0] + v[1] + v[2]) / 3.0;
        let hold = -(q.frame_stiffness * (f.origin - self.origin_ref) + q.frame_damping * vo) / 3.0;
        // Orientation error as a rotation vector, and the frame's angular velocity estimate.
        let r_err = f.rotation * self.rotation_ref.transpose();
        let e = nalgebra::Rotation3::from_matrix_unchecked(r_err).scaled_axis();
        let rs: [Vector3; 3] = [0, 1, 2].map(|i| p[i] - f.origin);
        let sum_r2: f64 = rs.iter().map(|r| r.norm_squared()).sum::<f64>().max(1e-12);
        let omega = rs
            .iter()
            .zip(v)
            .map(|(r, vi)| r.cross(&(vi - vo)))
            .sum::<Vector3>()
            / sum_r2;
        let tau = -(q.rotation_stiffness * e + q.rotation_damping * omega);
        [0, 1, 2].map(|i| {
            let r = rs[i];
            let n = r.norm();
            let u = if n > 0.0 { r / n } else { Vector3::zeros() };
            let mut spring = kmat * (u * (self.rest_ref[i] - q.squeeze).max(0.0) - r);
            let mut extra = Vector3::zeros();
            if let Some(g) = gait.filter(|g| g.finger == i) {
                spring *= q.gait_squeeze;
                extra = (g.target - p[i]) * g.stiffness;
            }
            let total = spring + hold + tau.cross(&r) / sum_r2 - v[i] * q.tip_damping + extra;
            let m = total.norm();
            if m > q.max_force {
                total * (q.max_force / m)
            } else {
                total
            }
        })
    }
}
