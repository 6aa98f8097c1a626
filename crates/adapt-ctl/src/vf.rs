//! The virtual frame of the grasp impedance controller (E Eq. 17) and the rest lengths.

use crate::{Matrix3, Vector3};

/// `R_o = [v_x, v_y, v_z]` with its centre at the fingertips' centroid.
///
/// E Eq. 17: `v_x = (p3 − p1)/‖·‖`, `v_z = ((p2 − p1) × v_x)/‖·‖`, `v_y = v_z × v_x`; p1, p2
/// are the fingers F1, F2 and p3 the thumb F3. The paper does not place the frame's centre; we
/// use the centroid, the same centre the HFTS gaiting search (hfts Alg. 8) measures rest
/// lengths from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VirtualFrame {
    /// Centre `o`.
    pub origin: Vector3,
    /// Columns `v_x, v_y, v_z`.
    pub rotation: Matrix3,
}

impl VirtualFrame {
    /// The frame of fingertips `[p1, p2, p3]`, or `None` when they are (nearly) collinear or
    /// not finite.
    pub fn from_fingertips(p: &[Vector3; 3]) -> Option<Self> {
        let ex = p[2] - p[0];
        let nx = ex.norm();
        if !(nx.is_finite() && nx > 1e-9) {
            return None;
        }
        let vx = ex / nx;
        let ez = (p[1] - p[0]).cross(&vx);
        let nz = ez.norm();
        if !(nz.is_finite() && nz > 1e-9 * nx.max(1e-3)) {
            return None;
        }
        let vz = ez / nz;
        let vy = vz.cross(&vx);
        Some(Self {
            origin: (p[0] + p[1] + p[2]) / 3.0,
            rotation: Matrix3::from_columns(&[vx, vy, vz]),
        })
    }

    /// Rest lengths `L_i = ‖p_i − o‖`.
    pub fn rest_lengths(&self, p: &[Vector3; 3]) -> [f64; 3] {
        [0, 1, 2].map(|i| (p[i] - self.origin).norm())
    }

    /// A world vector in the frame's coordinates.
    pub fn to_local(&self, v: &Vector3) -> Vector3 {
        self.rotation.transpose() * v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq17_on_a_right_triangle() {
        let p = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
        ];
        let f = VirtualFrame::from_fingertips(&p).unwrap();
        // v_x along p3 − p1, v_z = (p2 − p1) × v_x = y × x = −z, v_y = v_z × v_x = −z × x = −y.
        assert!((f.rotation.column(0) - Vector3::x()).norm() < 1e-12);
        assert!((f.rotation.column(2) + Vector3::z()).norm() < 1e-12);
        assert!((f.rotation.column(1) + Vector3::y()).norm() < 1e-12);
        assert!((f.rotation.determinant() - 1.0).abs() < 1e-12);
        let l = f.rest_lengths(&p);
        assert!((l[0] - (2.0f64).sqrt() / 3.0).abs() < 1e-12);
    }

    #[test]
    fn collinear_fingertips_have_no_frame() {
        let p = [Vector3::zeros(), Vector3::x(), Vector3::x() * 2.0];
        assert!(VirtualFrame::from_fingertips(&p).is_none());
        let q = [
            Vector3::zeros(),
            Vector3::x(),
            Vector3::new(f64::NAN, 0.0, 0.0),
        ];
        assert!(VirtualFrame::from_fingertips(&q).is_none());
    }
}
