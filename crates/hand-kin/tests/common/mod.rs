//! Helpers shared by the integration tests.

use hand_kin::Hand;
use hand_kin::object::ObjectModel;
use hfts::hand::Target;
use nalgebra::{Isometry3, Rotation3, Unit, Vector3};

/// An object of three 5 mm balls, each touching its target's tangent plane at the target from
/// the inside.
pub fn discs(targets: &[Target]) -> ObjectModel {
    let ball = grasp_mesh::shapes::ellipsoid([0.005; 3], 16, 24).unwrap();
    let t = ball.transform();
    let (mut v, mut f): (Vec<[f64; 3]>, Vec<[u32; 3]>) = (Vec::new(), Vec::new());
    for tg in targets {
        let c = tg.position - tg.normal * 0.005;
        let base = v.len() as u32;
        v.extend(ball.vertices().iter().map(|p| {
            let p = t.to_input(p) * (0.005 / t.to_input(&ball.vertices()[0]).norm()) + c;
            [p.x, p.y, p.z]
        }));
        f.extend(ball.faces().iter().map(|x| x.map(|i| i + base)));
    }
    let (m, _) = grasp_mesh::Mesh::from_triangles("balls", &v, &f).unwrap();
    ObjectModel::from_mesh(&m, 6_000, 0).unwrap()
}

/// Targets touched by the grasp fingertips of configuration `q` (moved by `iso`), each contact's
/// inward normal turned `tilt` off its pad's nominal normal about a different tip-frame axis (y,
/// z, −y): at the pad point facing that way (a round fingertip's rolls to it, a fixed pad stays
/// where it is), with the turned normal.
#[allow(dead_code)] // not every test file sharing this module uses it
pub fn tilted_targets(h: &Hand, q: &[f64], iso: &Isometry3<f64>, tilt: f64) -> Vec<Target> {
    let mut ws = h.workspace();
    h.forward(q, &mut ws).unwrap();
    let axes = [Vector3::y(), Vector3::z(), -Vector3::y()];
    h.grasp()
        .iter()
        .zip(axes)
        .map(|(&t, a)| {
            let tip = &h.tips()[t];
            let d = Rotation3::from_axis_angle(&Unit::new_normalize(a), tilt) * tip.normal;
            let link = ws.links[tip.link];
            Target {
                position: (iso * (link * tip.pad_toward(&d).point)).coords,
                normal: -(iso.rotation * (link.rotation * d)),
            }
        })
        .collect()
}
