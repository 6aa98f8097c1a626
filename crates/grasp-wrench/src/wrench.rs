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
        let z = Self::check_frame(grasp, params)?;
        let total = check_total(params.wrenches_per_contact() * grasp.contacts.len())?;
        self.points.clear();
        self.points.reserve(total);
        self.set_dirs(params.edges);
        for (index, c) in grasp.contacts.iter().enumerate() {
            push_contact(&mut self.points, 0, &self.dirs, index, c, &z, params)?;
        }
        Ok(())
    }

    /// The wrenches contact `index` of `grasp` contributes to [`WrenchSpace::build`]'s space
    /// — the same numbers, bit for bit, in the same order — appended to `out`; the grasp's
    /// other contacts are not read (only its centre of mass). For callers that evaluate many
    /// grasps drawn from a fixed set of candidate contacts: each candidate's block is computed
    /// once and grasps are assembled with [`WrenchSpace::build_from_blocks`]. Errors as
    /// `build`'s for this contact (a non-finite wrench's index counts from the block's start),
    /// an `index` past the grasp's contacts; a failed call leaves `out` as it was.
    pub fn contact_wrenches(
        &mut self,
        grasp: &Grasp,
        index: usize,
        params: &QualityParams,
        out: &mut Vec<[f64; 6]>,
    ) -> Result<(), WrenchError> {
        let z = Self::check_frame(grasp, params)?;
        let c = grasp
            .contacts
            .get(index)
            .ok_or_else(|| WrenchError::InvalidParameter {
                name: "index",
                value: index.to_string(),
                reason: "not a contact of the grasp",
            })?;
        self.set_dirs(params.edges);
        let start = out.len();
        push_contact(out, start, &self.dirs, index, c, &z, params).inspect_err(|_| {
            // Nothing of a failed block is left behind.
            out.truncate(start);
        })
    }

    /// Overwrites `self` with the concatenation of per-contact blocks from
    /// [`WrenchSpace::contact_wrenches`], in contact order: with the blocks of a grasp's
    /// contacts, exactly [`WrenchSpace::build`]'s space. Errors: no blocks or an empty one,
    /// more than [`MAX_POINTS`] points.
    pub fn build_from_blocks(&mut self, blocks: &[&[[f64; 6]]]) -> Result<(), WrenchError> {
        if blocks.is_empty() || blocks.iter().any(|b| b.is_empty()) {
            return Err(WrenchError::NoContacts);
        }
        let total = check_total(blocks.iter().map(|b| b.len()).sum())?;
        self.points.clear();
        self.points.reserve(total);
        for b in blocks {
            self.points.extend_from_slice(b);
        }
        Ok(())
    }

    /// Validates `params` and the grasp's contacts-independent data; its centre of mass.
    fn check_frame(
        grasp: &Grasp,
        params: &QualityParams,
    ) -> Result<nalgebra::Vector3<f64>, WrenchError> {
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
        Ok(z)
    }

    /// `(cos φ_j, sin φ_j)` of `edges` cone edges.
    fn set_dirs(&mut self, edges: usize) {
        if self.dirs.len() != edges {
            self.dirs = (0..edges)
                .map(|j| {
                    let phi = std::f64::consts::TAU * j as f64 / edges as f64;
                    (phi.cos(), phi.sin())
                })
                .collect();
        }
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
        max_abs(&self.points)
    }
}

/// The largest `|x|` over the points' coordinates (0 for none; NaN coordinates ignored, as
/// `f64::max` ignores them). Six running maxima, one per coordinate, with plain comparisons:
/// the same number as one `f64::max` fold over every coordinate (a maximum of non-negative
/// values does not depend on their order), without its serial chain of NaN-aware maxima, which
/// made the scale the larger part of B's support bounds.
pub(crate) fn max_abs(points: &[[f64; 6]]) -> f64 {
    let mut m = [0.0f64; 6];
    for p in points {
        for k in 0..6 {
            let a = p[k].abs();
            m[k] = if a > m[k] { a } else { m[k] };
        }
    }
    m.into_iter().fold(0.0, |a, x| if x > a { x } else { a })
}

/// `total` wrench points if the hull code can index them.
fn check_total(total: usize) -> Result<usize, WrenchError> {
    if total > MAX_POINTS {
        return Err(WrenchError::TooManyPoints {
            points: total,
            max: MAX_POINTS,
        });
    }
    Ok(total)
}

/// Appends contact `index`'s wrenches (`c` about `z`) to `out`; a non-finite wrench's error
/// index counts from `base`.
fn push_contact(
    out: &mut Vec<[f64; 6]>,
    base: usize,
    dirs: &[(f64, f64)],
    index: usize,
    c: &crate::Contact,
    z: &nalgebra::Vector3<f64>,
    params: &QualityParams,
) -> Result<(), WrenchError> {
    let c = CanonicalContact::new(index, c)?;
    let r = c.position - z;
    let s = params.torque_scale;
    for &(cos, sin) in &dirs[..params.wrenches_per_contact()] {
        let f = c.normal + (c.t1 * cos + c.t2 * sin) * params.mu;
        let t = r.cross(&f) * s;
        let w = [f.x, f.y, f.z, t.x, t.y, t.z];
        if w.iter().any(|x| !x.is_finite() || x.abs() > MAX_COORD) {
            // Finite but huge input can overflow in the cross product.
            return Err(WrenchError::NonFiniteWrench {
                index: out.len() - base,
            });
        }
        out.push(w);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::max_abs;

    /// The six running maxima give the one-fold `f64::max` answer, NaNs and infinities included.
    #[test]
    fn max_abs_is_the_plain_fold() {
        let fold = |pts: &[[f64; 6]]| {
            pts.iter()
                .flat_map(|p| p.iter())
                .fold(0.0f64, |a, x| a.max(x.abs()))
        };
        let mut pts: Vec<[f64; 6]> = (0..37)
            .map(|i| std::array::from_fn(|k| ((i * 7 + k * 13) % 23) as f64 * 0.37 - 4.1))
            .collect();
        assert_eq!(max_abs(&pts).to_bits(), fold(&pts).to_bits());
        pts[5][2] = f64::NAN;
        pts[0][0] = f64::NAN;
        assert_eq!(max_abs(&pts).to_bits(), fold(&pts).to_bits());
        pts[11][4] = f64::NEG_INFINITY;
        assert_eq!(max_abs(&pts), f64::INFINITY);
        assert_eq!(max_abs(&[]), 0.0);
        assert_eq!(max_abs(&[[f64::NAN; 6]]), 0.0);
    }
}
