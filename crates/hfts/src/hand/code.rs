//! The affine-invariant contact code (D Eq. 1; E's `6 × (m − 2)` values).

use super::*;
use crate::{HftsError, Vector3};

/// Indices of the code coordinates that involve contact `f` of `m` (its distances and normal
/// differences), in [`code_into`]'s order.
pub fn code_dims_of(m: usize, f: usize) -> Vec<usize> {
    let pairs = m * m.saturating_sub(1) / 2;
    let mut out = Vec::new();
    let mut k = 0;
    for i in 0..m {
        for j in i + 1..m {
            if i == f || j == f {
                out.push(k);
                out.push(pairs + k);
            }
            k += 1;
        }
    }
    out.sort_unstable();
    out
}

/// Fingertip positions and pad normals (the inward surface normals: pads press into the object)
/// of `targets`, written into the first `targets.len()` slots; non-finite targets are errors.
pub fn pads_of(
    targets: &[Target],
    pts: &mut [Vector3],
    ns: &mut [Vector3],
) -> Result<(), HftsError> {
    if targets.len() > pts.len() || targets.len() > ns.len() {
        return Err(HftsError::Hand(format!(
            "{} contacts: too many",
            targets.len()
        )));
    }
    for (k, t) in targets.iter().enumerate() {
        if !(t
            .position
            .iter()
            .chain(t.normal.iter())
            .all(|x| x.is_finite()))
        {
            return Err(HftsError::Hand(format!("contact {k} is not finite")));
        }
        pts[k] = t.position;
        ns[k] = -t.normal;
    }
    Ok(())
}

/// Length of the code of `m` contacts: pairwise distances and normal differences.
pub const fn code_len(m: usize) -> usize {
    m * m.saturating_sub(1)
}

/// The affine-invariant code of m contacts (D Eq. 1 for m = 3; pairwise distances then pairwise
/// normal differences for any m — 6 values for 3 contacts, 12 for 4, as E's `6 × (m − 2)`),
/// written into `out`. Pairs are taken in the order (0,1), (0,2), …, (1,2), ….
///
/// Errors: `normals` not as many as `points`, or `out` shorter than [`code_len`]`(m)`.
pub fn code_into(
    points: &[Vector3],
    normals: &[Vector3],
    out: &mut [f64],
) -> Result<(), HftsError> {
    let m = points.len();
    if normals.len() != m {
        return Err(HftsError::param(
            "normals",
            normals.len(),
            "one normal per contact point",
        ));
    }
    if out.len() < code_len(m) {
        return Err(HftsError::param(
            "code buffer",
            out.len(),
            "shorter than code_len(contacts) = contacts × (contacts − 1)",
        ));
    }
    code_unchecked(points, normals, out);
    Ok(())
}

/// [`code_into`] for buffers sized by the caller.
pub(crate) fn code_unchecked(points: &[Vector3], normals: &[Vector3], out: &mut [f64]) {
    let m = points.len();
    let mut k = 0;
    for i in 0..m {
        for j in i + 1..m {
            out[k] = (points[i] - points[j]).norm();
            k += 1;
        }
    }
    for i in 0..m {
        for j in i + 1..m {
            out[k] = (normals[i] - normals[j]).norm();
            k += 1;
        }
    }
}

/// Length of the oriented code of three contacts ([`oriented_code_into`]).
pub const ORIENTED_LEN: usize = 12;

/// The oriented code of three contacts: a complete invariant of three points with unit normals
/// under rigid motions, where D Eq. 1's code is not. D Eq. 1 keeps the pairwise distances and
/// the pairwise normal differences: any rotation of all three normals together leaves it
/// unchanged, so a stored configuration with the same code can hold its pads at right angles
/// to the contacts' normals (on the third-party Allegro, twelve grasps planned on a YCB bottle
/// and realised from the table's answers each keep a pad 59–108° off its contact normal:
/// `hand-kin`'s `code_diag` example). This code keeps
/// the three distances (as D Eq. 1, pairs in [`code_into`]'s order) and each normal's
/// components along its two edges and along the triangle's normal:
///
/// `(d01, d02, d12, n0·u01, n0·u02, n1·u10, n1·u12, n2·u20, n2·u21, n0·ν, n1·ν, n2·ν)`,
///
/// `u_ij` the unit vector from contact i to contact j and `ν = u01 × u02 / ‖u01 × u02‖`. The
/// edge components fix each normal up to a reflection in the contacts' plane; the components
/// along ν fix the side (so the code also tells a grasp from its mirror image). Residuals
/// between codes are Euclidean, as D Eq. 1's; a cosine difference of 0.17 is about 10°.
/// Degenerate triangles: an edge shorter than 1e-9 contributes zero edge components, and
/// collinear contacts (the triangle's sine below 1e-9) zero ν components.
///
/// Errors: not three points and three normals, `out` shorter than [`ORIENTED_LEN`].
pub fn oriented_code_into(
    points: &[Vector3],
    normals: &[Vector3],
    out: &mut [f64],
) -> Result<(), HftsError> {
    if points.len() != 3 || normals.len() != 3 {
        return Err(HftsError::param(
            "contacts",
            points.len(),
            "the oriented code is for three contacts with a normal each",
        ));
    }
    if out.len() < ORIENTED_LEN {
        return Err(HftsError::param(
            "code buffer",
            out.len(),
            "shorter than ORIENTED_LEN = 12",
        ));
    }
    let unit = |i: usize, j: usize| {
        let d = points[j] - points[i];
        let l = d.norm();
        if l > 1e-9 { d / l } else { Vector3::zeros() }
    };
    out[0] = (points[0] - points[1]).norm();
    out[1] = (points[0] - points[2]).norm();
    out[2] = (points[1] - points[2]).norm();
    let mut k = 3;
    for i in 0..3 {
        for j in 0..3 {
            if i != j {
                out[k] = normals[i].dot(&unit(i, j));
                k += 1;
            }
        }
    }
    let c = unit(0, 1).cross(&unit(0, 2));
    let s = c.norm();
    let nu = if s > 1e-9 { c / s } else { Vector3::zeros() };
    for i in 0..3 {
        out[9 + i] = normals[i].dot(&nu);
    }
    Ok(())
}

/// Indices of the oriented code's coordinates that involve contact `f` of three (its
/// distances, the edge components of and towards it, every ν component), sorted. The others
/// (the distance of the other two contacts and their components along their common edge) do
/// not change when only `f` moves.
pub fn oriented_dims_of(f: usize) -> Vec<usize> {
    // The pair of the other two contacts and its coordinates.
    let (j, k) = match f {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    let pair = match (j, k) {
        (0, 1) => 0,
        (0, 2) => 1,
        _ => 2,
    };
    // Edge component n_i·u_ik sits at 3 + 2i + (index of k among the others of i).
    let edge = |i: usize, other: usize| 3 + 2 * i + if other < i { other } else { other - 1 };
    let fixed = [pair, edge(j, k), edge(k, j)];
    (0..ORIENTED_LEN).filter(|d| !fixed.contains(d)).collect()
}
