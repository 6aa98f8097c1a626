use adapt_ctl::body::{Collision, ObjectBody};
use adapt_ctl::trial::*;
use adapt_ctl::Vector3;
use hand_kin::reach::TableHand;
use std::time::Instant;

fn main() {
    let (mesh, _) = grasp_mesh::Mesh::load(std::path::Path::new("fixtures/objects/paper-d/box.obj")).unwrap();
    let t = Instant::now();
    let unit = ObjectBody::from_mesh(&mesh, 1.0, Collision::default()).unwrap();
    let density = 0.034 / unit.volume();
    let body = ObjectBody::from_mesh(&mesh, density, Collision::default()).unwrap();
    println!("{body:?} com {:?} built in {:?}", body.centre_of_mass(), t.elapsed());
    let snap = |p: Vector3| body.closest_surface_point(&p);
    let g = Grasp {
        contacts: [snap(Vector3::new(-0.03, -0.02, 0.08)), snap(Vector3::new(-0.03, 0.02, 0.08)), snap(Vector3::new(0.03, 0.0, 0.08))],
        normals: [-Vector3::x(), -Vector3::x(), Vector3::x()],
    };
    println!("{:?}", g.contacts);
    let setup: Setup<'_, TableHand> = Setup { body: &body, grasp: g, model: None, gaiter: None, sim: Default::default(), impedance: Default::default(), tactile: Default::default() };
    for sc in [Scenario::Hold { load: 0.0, duration: 1.0 }, Scenario::fill(), Scenario::shake(ShakeAxis::Horizontal, 0.02), Scenario::shake(ShakeAxis::Vertical, 0.02)] {
        let t = Instant::now();
        let r = run_trial(&setup, &sc, Method::None, &TrialParams::default()).unwrap();
        let last = r.series.last().unwrap();
        println!("{sc:?}: {:?} at {:.2}s added {:.3} kg max_acc {} cap {:.2} N, {:?}; last offset {:.4} S {:?} L {:?}", r.outcome, r.end_time, r.added_mass, r.max_accel, r.static_capacity, t.elapsed(), last.offset, last.tactile, last.rest);
    }
}
