//! Paper D's procedural objects: they load without repairs and have the sizes their generator
//! states (the fixture files are checked against the generator by `cargo xtask gen-objects
//! --check`).

use grasp_mesh::Mesh;
use std::path::Path;

fn extent(name: &str) -> [f64; 3] {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/objects/paper-d")
        .join(format!("{name}.obj"));
    let (mesh, warnings) = Mesh::load(&path).unwrap();
    assert!(warnings.is_empty(), "{name}: {warnings:?}");
    let t = mesh.transform();
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for v in mesh.vertices() {
        let p = t.to_input(v);
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]]
}

#[test]
fn paper_d_objects_have_their_stated_sizes() {
    for (name, size) in [
        ("rivella", [0.066, 0.066, 0.230]),
        ("box", [0.060, 0.095, 0.150]),
        ("pen", [0.145, 0.011, 0.011]),
        ("jug", [0.173, 0.117, 0.157]),
        ("ball", [0.070, 0.070, 0.070]),
        ("key", [0.074, 0.028, 0.0043]),
        ("rivellabig", [0.264, 0.264, 0.924]),
        ("disk", [0.240, 0.240, 0.031]),
    ] {
        let e = extent(name);
        for k in 0..3 {
            let tol = f64::max(0.03 * size[k], 0.0015);
            assert!(
                (e[k] - size[k]).abs() <= tol,
                "{name}: extent {e:?}, stated {size:?}"
            );
        }
    }
}
