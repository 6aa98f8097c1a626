//! Contact errors and the Kabsch rigid fit.

use super::*;
use crate::Vector3;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};

/// Per fingertip: distance from its target, and angle (rad) between its pad normal and the
/// inward target normal — the errors a [`Realisation`] reports.
pub fn contact_errors(
    tips: &[Vector3],
    pad_normals: &[Vector3],
    targets: &[Target],
) -> (Vec<f64>, Vec<f64>) {
    let pos = tips
        .iter()
        .zip(targets)
        .map(|(p, t)| (p - t.position).norm())
        .collect();
    let ang = pad_normals
        .iter()
        .zip(targets)
        .map(|(n, t)| n.dot(&(-t.normal)).clamp(-1.0, 1.0).acos())
        .collect();
    (pos, ang)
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
