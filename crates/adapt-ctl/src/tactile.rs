//! Simulated tactile readings (the report says they are simulated).
//!
//! Paper E reads 19 BioTac electrodes per fingertip (S ∈ ℝ⁵⁷). Our sensor model reads, per
//! fingertip, what those electrodes encode of the contact: the normal force `f_n` and the
//! tangential force `f_t` (N), and the contact point on the fingertip. Readings are the
//! simulation's contact forces ([`crate::sim::ContactReading`]) with seeded Gaussian noise of
//! standard deviation `noise` (N), low-pass filtered with time constant `time_constant`
//! (the sensor's and the electrode fluid's lag), and compressed as `ln(1 + f/f₀)` — electrode
//! impedances saturate with pressure, and on this scale Coulomb's boundary `f_t = µ f_n` is
//! the straight line `s_t ≈ s_n + ln µ`, which Gaussian components model well. The stability
//! model uses `S = (s(f_n), s(f_t))` per fingertip (ℝ⁶); the contact points enter it through
//! the rest lengths L, which are measured from them.

use crate::Vector3;
use crate::error::{non_negative, positive};
use crate::sim::ContactReading;
use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// The sensor model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TactileParams {
    /// Low-pass time constant, s.
    pub time_constant: f64,
    /// Noise standard deviation, N.
    pub noise: f64,
    /// f₀ of the compressive response, N.
    pub saturation: f64,
}

impl Default for TactileParams {
    fn default() -> Self {
        Self {
            time_constant: 0.02,
            noise: 0.01,
            saturation: 0.05,
        }
    }
}

impl TactileParams {
    /// Checks the fields.
    pub fn validate(&self) -> Result<(), crate::AdaptError> {
        positive("time_constant", self.time_constant)?;
        non_negative("noise", self.noise)?;
        positive("saturation", self.saturation)?;
        Ok(())
    }
}

/// The filtered readings of the three fingertips.
#[derive(Debug, Clone, PartialEq)]
pub struct Tactile {
    params: TactileParams,
    /// `(f_n, f_t)` per fingertip.
    forces: [[f64; 2]; 3],
    /// Last contact point per fingertip (hand frame).
    points: [Option<Vector3>; 3],
    /// Whether each fingertip touched in the last reading.
    touching: [bool; 3],
}

impl Tactile {
    /// A sensor with no reading yet.
    pub fn new(params: TactileParams) -> Self {
        Self {
            params,
            forces: [[0.0; 2]; 3],
            points: [None; 3],
            touching: [false; 3],
        }
    }

    /// Takes one reading `dt` after the previous one.
    pub fn update<R: Rng>(&mut self, readings: &[Option<ContactReading>; 3], dt: f64, rng: &mut R) {
        let a = (dt / (self.params.time_constant + dt)).clamp(0.0, 1.0);
        for (i, r) in readings.iter().enumerate() {
            let (n, t) = match r {
                Some(c) => (c.normal_force, c.tangential_force),
                None => (0.0, 0.0),
            };
            let noise = self.params.noise;
            let nz: f64 = rng.sample::<f64, _>(StandardNormal) * noise;
            let tz: f64 = rng.sample::<f64, _>(StandardNormal) * noise;
            let raw = [(n + nz).max(0.0), (t + tz).abs()];
            for (f, r) in self.forces[i].iter_mut().zip(raw) {
                *f += a * (r - *f);
            }
            self.touching[i] = r.is_some();
            if let Some(c) = r {
                self.points[i] = Some(c.point);
            }
        }
    }

    /// `S = (s(f_n1), s(f_t1), …, s(f_t3))` with the electrodes' compressive response
    /// `s(f) = ln(1 + f / f₀)` ([`TactileParams::saturation`] = f₀).
    pub fn state(&self) -> [f64; 6] {
        let f = &self.forces;
        let s = |x: f64| (x / self.params.saturation).ln_1p();
        [
            s(f[0][0]),
            s(f[0][1]),
            s(f[1][0]),
            s(f[1][1]),
            s(f[2][0]),
            s(f[2][1]),
        ]
    }

    /// The filtered forces `(f_n, f_t)` per fingertip, N.
    pub fn forces(&self) -> &[[f64; 2]; 3] {
        &self.forces
    }

    /// The latest contact point of each fingertip (hand frame), if it ever touched.
    pub fn points(&self) -> &[Option<Vector3>; 3] {
        &self.points
    }

    /// Fingertips touching in the latest reading.
    pub fn touching(&self) -> usize {
        self.touching.iter().filter(|&&t| t).count()
    }
}
