//! Hostile point clouds through the public API: mutations of PCD (ASCII, binary,
//! binary_compressed), PLY and XYZ files, degenerate and extreme clouds. Reading returns a cloud
//! or a typed error; a cloud that loads is finite, and normals, fingertip units and a hierarchy
//! on it finish without a panic. Longer run:
//! `PROPTEST_CASES=100000 PROPTEST_RNG_SEED=7 cargo test --release -p hfts --test hostile`.

#[path = "../../grasp-wrench/tests/support/seeded.rs"]
mod seeded;

#[path = "../../grasp-wrench/tests/support/mutate.rs"]
mod mutate;

use grasp_mesh::shapes::ellipsoid;
use hfts::{
    CloudFormat, FingertipHierarchy, FingertipSpace, HierarchyParams, NanPolicy, Orientation,
    PointCloud, UnitParams, Vector3, estimate_normals,
};
use proptest::prelude::*;
use rand::SeedableRng;

fn small_cloud() -> PointCloud {
    let m = ellipsoid([0.05, 0.03, 0.02], 10, 16).unwrap();
    PointCloud::sample_mesh(&m, 120, &mut rand_chacha::ChaCha8Rng::seed_from_u64(1)).unwrap()
}

/// The cloud in every format we read, as bytes.
fn bases() -> Vec<(CloudFormat, Vec<u8>)> {
    let c = small_cloud();
    let dir = std::env::temp_dir().join(format!("hfts-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut out = Vec::new();
    for (name, fmt) in [("a.pcd", false), ("b.pcd", true)] {
        let p = dir.join(name);
        c.write_pcd(&p, fmt).unwrap();
        out.push((CloudFormat::Pcd, std::fs::read(&p).unwrap()));
    }
    let p = dir.join("c.ply");
    c.write_ply(&p).unwrap();
    out.push((CloudFormat::Ply, std::fs::read(&p).unwrap()));
    let mut xyz = String::new();
    for (q, n) in c.points().iter().zip(c.normals().unwrap()) {
        xyz.push_str(&format!(
            "{} {} {} {} {} {}\n",
            q.x, q.y, q.z, n.x, n.y, n.z
        ));
    }
    out.push((CloudFormat::Xyz, xyz.into_bytes()));
    // binary_compressed with literal-only LZF, as PCL lays it out (column-major).
    let mut raw = Vec::new();
    for k in 0..3 {
        for q in c.points() {
            raw.extend_from_slice(&(q[k] as f32).to_le_bytes());
        }
    }
    let mut comp = Vec::new();
    for chunk in raw.chunks(32) {
        comp.push((chunk.len() - 1) as u8);
        comp.extend_from_slice(chunk);
    }
    let mut pcd = format!(
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {}\nHEIGHT 1\nVIEWPOINT 0 0 1 1 0 0 0\nPOINTS {}\nDATA binary_compressed\n",
        c.len(),
        c.len()
    )
    .into_bytes();
    pcd.extend_from_slice(&(comp.len() as u32).to_le_bytes());
    pcd.extend_from_slice(&(raw.len() as u32).to_le_bytes());
    pcd.extend_from_slice(&comp);
    out.push((CloudFormat::Pcd, pcd));
    out
}

fn exercise(cloud: PointCloud) {
    assert!(
        cloud
            .points()
            .iter()
            .all(|p| p.iter().all(|x| x.is_finite()))
    );
    let cloud = match cloud.normals() {
        Some(_) => cloud,
        None => match estimate_normals(&cloud, 6, Orientation::Auto) {
            Ok(c) => c,
            Err(_) => return,
        },
    };
    let params = UnitParams {
        radius: 0.01,
        ..Default::default()
    };
    let Ok(space) = FingertipSpace::extract(&cloud, &params) else {
        return;
    };
    let _ = FingertipHierarchy::build(&space, &HierarchyParams::default());
}

proptest! {
    #![proptest_config(seeded::config(160))]

    #[test]
    fn mutated_cloud_files(which in 0usize..5, edits in mutate::edits(8), drop in any::<bool>()) {
        let bases = bases();
        let (format, base) = &bases[which];
        let bytes = mutate::apply(base, &edits);
        let nan = if drop { NanPolicy::Drop } else { NanPolicy::Reject };
        if let Ok(c) = PointCloud::from_bytes("hostile", &bytes, *format, nan) {
            exercise(c);
        }
    }

    #[test]
    fn degenerate_and_extreme_clouds(
        n in 0usize..40,
        scale in prop_oneof![Just(0.0), Just(1e-300), Just(1e-12), Just(1e12), Just(1e300), 0.001..1.0f64],
        flat in any::<bool>(),
        spacing in prop_oneof![Just(0.0), Just(f64::NAN), Just(-1.0), Just(1e-300), Just(1e300), 0.001..0.1f64],
    ) {
        let pts: Vec<Vector3> = (0..n)
            .map(|i| {
                let a = i as f64 * 0.7;
                Vector3::new(a.cos(), a.sin(), if flat { 0.0 } else { (a * 1.3).sin() }) * scale
            })
            .collect();
        if let Ok(c) = PointCloud::new("extreme", pts, None) {
            let _ = c.subsample(spacing);
            exercise(c);
        }
    }
}
