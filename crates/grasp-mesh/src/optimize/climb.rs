//! Alg. 3: hill climbing over the product of η-rings.

use super::objective::LevelObjective;
use super::*;
use crate::MeshError;
/// Most candidate grasps one hill-climbing step enumerates (the product of the contacts'
/// η-rings). A vertex of high valence (a cone's apex) or a large η makes the rings' product
/// explode; beyond this cap each ring is cut to its faces nearest the current face (rings are
/// in breadth-first order, so the cut keeps the inner rings), evenly, until the product fits.
/// On B's meshes and ours the products stay far below it (η = 1–2, m ≤ 4).
pub const MAX_NEIGHBOURHOOD: usize = 1 << 21;

/// Alg. 3: hill climbing until no grasp of the neighbourhood improves θ. Returns the final faces
/// and the number of improving steps. Errors: `start` not one face of the mesh per contact.
///
/// The neighbourhood is the product of the contacts' η-rings, capped at [`MAX_NEIGHBOURHOOD`]
/// candidates per step.
pub fn hill_climb(
    obj: &mut LevelObjective<'_>,
    start: &[u32],
) -> Result<(Vec<u32>, usize), MeshError> {
    obj.check(start)?;
    Ok(hill_climb_unchecked(obj, start))
}

/// Cuts the longest rings until their product is at most [`MAX_NEIGHBOURHOOD`].
fn cap_rings(rings: &mut [Vec<u32>]) {
    let product = |rings: &[Vec<u32>]| {
        rings
            .iter()
            .try_fold(1usize, |p, r| p.checked_mul(r.len().max(1)))
            .unwrap_or(usize::MAX)
    };
    while product(rings) > MAX_NEIGHBOURHOOD {
        let Some(longest) = rings.iter_mut().max_by_key(|r| r.len()) else {
            return;
        };
        let cut = (longest.len() * 3 / 4).max(1);
        longest.truncate(cut);
    }
}

pub(super) fn hill_climb_unchecked(
    obj: &mut LevelObjective<'_>,
    start: &[u32],
) -> (Vec<u32>, usize) {
    let mesh = obj.mesh;
    let m = start.len();
    let mut cur = start.to_vec();
    let mut cur_v = obj.value_unchecked(&cur);
    let mut steps = 0;
    let (mut mark, mut epoch) = (Vec::new(), 0u32);
    let mut rings: Vec<Vec<u32>> = vec![Vec::new(); m];
    let mut cand = vec![0u32; m];
    let mut idx = vec![0usize; m];
    loop {
        let eta = match obj.params.neighbourhood {
            Neighbourhood::Fixed(e) => e,
            Neighbourhood::Adaptive => {
                if cur_v.q > 0.0 {
                    1
                } else {
                    2
                }
            }
        };
        for i in 0..m {
            mesh.ring_into(cur[i], eta, &mut mark, &mut epoch, &mut rings[i]);
        }
        cap_rings(&mut rings);
        let (mut best, mut best_v) = (cur.clone(), cur_v);
        idx.iter_mut().for_each(|x| *x = 0);
        'product: loop {
            for i in 0..m {
                cand[i] = rings[i][idx[i]];
            }
            let distinct = (0..m).all(|i| (0..i).all(|j| cand[i] != cand[j]));
            if distinct {
                if let Some(v) = obj.value_above_unchecked(&cand, best_v.theta) {
                    if v.theta > best_v.theta {
                        best_v = v;
                        best.copy_from_slice(&cand);
                    }
                }
            }
            // Odometer over the Cartesian product.
            let mut k = 0;
            loop {
                idx[k] += 1;
                if idx[k] < rings[k].len() {
                    break;
                }
                idx[k] = 0;
                k += 1;
                if k == m {
                    break 'product;
                }
            }
        }
        if best == cur || steps >= obj.params.max_steps {
            return (cur, steps);
        }
        cur = best;
        cur_v = best_v;
        steps += 1;
    }
}
