//! Helpers shared by the integration tests.

use hand_kin::object::ObjectModel;
use hfts::hand::Target;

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
