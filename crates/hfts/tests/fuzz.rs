//! Arbitrary bytes and arbitrary clouds never panic: they load or give a typed error.

#[path = "../../grasp-wrench/tests/support/seeded.rs"]
mod seeded;

use hfts::{
    Criterion, FingertipHierarchy, FingertipSpace, HierarchyParams, Orientation, PointCloud,
    UnitParams, Vector3, estimate_normals,
};
use proptest::prelude::*;

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("hfts-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

const PCD_HEADERS: &[&str] = &[
    "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA binary\n",
    "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA binary_compressed\n",
    "VERSION 0.7\nFIELDS x y z normal_x normal_y normal_z\nSIZE 8 8 8 4 4 4\nTYPE F F F F F F\nCOUNT 1 1 1 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n",
    "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nPOINTS 2\nDATA binary\n",
];

proptest! {
    #![proptest_config(seeded::config(200))]

    #[test]
    fn pcd_bodies_never_panic(h in 0usize..4, body in proptest::collection::vec(any::<u8>(), 0..200)) {
        let p = tmp(&format!("f{h}.pcd"));
        let mut bytes = PCD_HEADERS[h].as_bytes().to_vec();
        bytes.extend_from_slice(&body);
        std::fs::write(&p, &bytes).unwrap();
        let _ = PointCloud::load(&p);
    }

    #[test]
    fn text_files_never_panic(text in "[0-9a-z .,\\-+eE#\\n]{0,300}", ext in 0usize..3) {
        let ext = ["xyz", "pcd", "ply"][ext];
        let p = tmp(&format!("t.{ext}"));
        std::fs::write(&p, &text).unwrap();
        let _ = PointCloud::load(&p);
    }

    /// Clouds of few, repeated or flat points go through the whole pipeline or stop with an error.
    #[test]
    fn small_and_degenerate_clouds_never_panic(
        pts in proptest::collection::vec((-3i32..3, -3i32..3, -1i32..2), 1..60),
        flat in any::<bool>(),
    ) {
        let points: Vec<Vector3> = pts
            .iter()
            .map(|&(x, y, z)| Vector3::new(x as f64, y as f64, if flat { 0.0 } else { z as f64 }) * 0.01)
            .collect();
        let cloud = PointCloud::new("fuzz", points, None).unwrap();
        if let Ok(c) = estimate_normals(&cloud, 6, Orientation::Outward) {
            for criterion in [Criterion::CURVATURE, Criterion::VARIANCE] {
                let params = UnitParams { radius: 0.02, criterion, min_neighbours: 3, ..Default::default() };
                if let Ok(s) = FingertipSpace::extract(&c, &params) {
                    let _ = FingertipHierarchy::build(&s, &HierarchyParams::default());
                }
            }
        }
    }
}

#[test]
fn a_cloud_of_one_repeated_point_is_degenerate() {
    let pts = vec![Vector3::new(0.1, 0.2, 0.3); 500];
    let ns = vec![Vector3::z(); 500];
    let c = PointCloud::new("spot", pts, Some(ns)).unwrap();
    assert!(matches!(
        FingertipSpace::extract(&c, &UnitParams::default()),
        Err(hfts::HftsError::Degenerate { .. })
    ));
}
