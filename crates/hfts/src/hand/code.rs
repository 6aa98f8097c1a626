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
