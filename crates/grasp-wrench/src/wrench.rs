//! Contact wrenches `w_ij = (f_ij, (c_i − z) × f_ij)` (A §2.1) and the wrench space they span.

use crate::contact::CanonicalContact;
use crate::{Grasp, QualityParams, WrenchError};

/// Largest coordinate magnitude accepted anywhere (squares must not overflow).
pub const MAX_COORD: f64 = 1e100;

/// Largest number of wrench points the hull code indexes.
pub const MAX_POINTS: usize = u16::MAX as usize;

/// The primitive wrenches of a grasp: `m·l` points in R⁶ (`m` points when µ = 0, where every
/// cone edge is the normal).
///
/// The buffer is reusable: [`WrenchSpace::build`] overwrites it without reallocating once it
/// is large enough.
#[derive(Debug, Clone, Default)]
pub struct WrenchSpace {
    pub(crate) points: Vec<[f64; 6]>,
    /// `(cos φ_j, sin φ_j)` for the last edge count.
    dirs: Vec<(f64, f64)>,
}

impl WrenchSpace {
    /// An empty wrench space (fill it with [`WrenchSpace::build`]).
    pub fn new() -> Self {
        Self::default()
    }

    /// The wrench space of `grasp` under `params`.
    pub fn from_grasp(grasp: &Grasp, params: &QualityParams) -> Result<Self, WrenchError> {
        let mut w = Self::new();
        w.build(grasp, params)?;
        Ok(w)
    }

    /// A wrench space from raw points (e.g. wrenches computed elsewhere).
    pub fn from_points(points: Vec<[f64; 6]>) -> Result<Self, WrenchError> {
        if points.is_empty() {
            return Err(WrenchError::NoContacts);
        }
        if points.len() > MAX_POINTS {
            return Err(WrenchError::TooManyPoints {
                points: points.len(),
                max: MAX_POINTS,
            });
        }
        if let Some(index) = points.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
            return Err(WrenchError::NonFiniteWrench { index });
        }
        if let Some(index) = points
            .iter()
            .position(|p| p.iter().any(|x| x.abs() > MAX_COORD))
        {
            let value = points[index].iter().fold(0.0f64, |a, x| a.max(x.abs()));
            return Err(WrenchError::OutOfRange {
                what: format!("wrench {index}"),
                value,
            });
        }
        Ok(Self {
            points,
            dirs: Vec::new(),
        })
    }

    /// Overwrites `self` with the wrenches of `grasp` under `params`, validating the input.
    pub fn build(&mut self, grasp: &Grasp, params: &QualityParams) -> Result<(), WrenchError> {
        params.validate()?;
        if grasp.contacts.is_empty() {
            return Err(WrenchError::NoContacts);
        }
        let z = grasp.com.coords;
        if !(z.x.is_finite() && z.y.is_finite() && z.z.is_finite()) {
            return Err(WrenchError::NonFiniteCom);
        }
        if z.amax() > MAX_COORD {
            return Err(WrenchError::OutOfRange {
                what: "centre of mass".into(),
                value: z.amax(),
            });
        }
        let per_contact = if params.mu == 0.0 { 1 } else { params.edges };
        let total = per_contact * grasp.contacts.len();
        if total > MAX_POINTS {
            return Err(WrenchError::TooManyPoints {
                points: total,
                max: MAX_POINTS,
            });
        }
        self.points.clear();
        self.points.reserve(total);
        let s = params.torque_scale;
        if self.dirs.len() != params.edges {
            self.dirs = (0..params.edges)
                .map(|j| {
                    let phi = std::f64::consts::TAU * j as f64 / params.edges as f64;
                    (phi.cos(), phi.sin())
                })
                .collect();
        }
        for (index, c) in grasp.contacts.iter().enumerate() {
            let c = CanonicalContact::new(index, c)?;
            let r = c.position - z;
            for j in 0..per_contact {
                let (cos, sin) = self.dirs[j];
                let f = c.normal + (c.t1 * cos + c.t2 * sin) * params.mu;
                let t = r.cross(&f) * s;
                let w = [f.x, f.y, f.z, t.x, t.y, t.z];
                if w.iter().any(|x| !x.is_finite() || x.abs() > MAX_COORD) {
                    // Finite but huge input can overflow in the cross product.
                    return Err(WrenchError::NonFiniteWrench {
                        index: self.points.len(),
                    });
                }
                self.points.push(w);
            }
        }
        Ok(())
    }

    /// The wrench points.
    pub fn points(&self) -> &[[f64; 6]] {
        &self.points
    }

    /// Number of wrench points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Largest absolute coordinate, the scale of all tolerances.
    pub fn scale(&self) -> f64 {
        self.points
            .iter()
            .flat_map(|p| p.iter())
            .fold(0.0f64, |a, x| a.max(x.abs()))
    }
}
