//! Point-cloud input, normals, the virtual scanner and bad input.

use grasp_mesh::shapes::ellipsoid;
use hfts::scanner::{Camera, ScanParams, Scene};
use hfts::{HftsError, NanPolicy, Orientation, PointCloud, Vector3, estimate_normals};
use rand::SeedableRng;
use std::io::Write;
use std::path::PathBuf;

fn rng(s: u64) -> rand_chacha::ChaCha8Rng {
    rand_chacha::ChaCha8Rng::seed_from_u64(s)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hfts-tests-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn sphere_cloud(n: usize, radius: f64) -> PointCloud {
    let m = ellipsoid([radius; 3], 40, 60).unwrap();
    PointCloud::sample_mesh(&m, n, &mut rng(3)).unwrap()
}

fn close(a: &PointCloud, b: &PointCloud) {
    assert_eq!(a.len(), b.len());
    for (p, q) in a.points().iter().zip(b.points()) {
        assert!((p - q).norm() < 1e-6, "{p} vs {q}");
    }
    match (a.normals(), b.normals()) {
        (Some(x), Some(y)) => {
            for (p, q) in x.iter().zip(y) {
                assert!((p - q).norm() < 1e-5);
            }
        }
        (None, None) => {}
        _ => panic!("normals differ in presence"),
    }
}

#[test]
fn formats_round_trip() {
    let c = sphere_cloud(500, 0.05);
    let ply = tmp("c.ply");
    c.write_ply(&ply).unwrap();
    close(&c, &PointCloud::load(&ply).unwrap());
    for binary in [false, true] {
        let p = tmp(&format!("c{binary}.pcd"));
        c.write_pcd(&p, binary).unwrap();
        close(&c, &PointCloud::load(&p).unwrap());
    }
    // XYZ with and without normals, comma- and space-separated.
    let p = tmp("c.xyz");
    let mut f = std::fs::File::create(&p).unwrap();
    writeln!(f, "# a comment").unwrap();
    for (q, n) in c.points().iter().zip(c.normals().unwrap()) {
        writeln!(f, "{},{},{} {} {} {}", q.x, q.y, q.z, n.x, n.y, n.z).unwrap();
    }
    drop(f);
    close(&c, &PointCloud::load(&p).unwrap());
    let p = tmp("c3.xyz");
    let mut f = std::fs::File::create(&p).unwrap();
    for q in c.points() {
        writeln!(f, "{} {} {}", q.x, q.y, q.z).unwrap();
    }
    drop(f);
    let back = PointCloud::load(&p).unwrap();
    assert!(back.normals().is_none());
    assert_eq!(back.len(), c.len());
}

/// A binary_compressed PCD as PCL lays it out: column-major fields, LZF, sizes in front.
#[test]
fn pcd_binary_compressed_and_viewpoint() {
    let pts = [[0.1f32, 0.2, 0.3], [0.4, 0.5, 0.6], [0.7, 0.8, 0.9]];
    let mut raw = Vec::new();
    for k in 0..3 {
        for p in &pts {
            raw.extend_from_slice(&p[k].to_le_bytes());
        }
    }
    // LZF with literal runs only (valid LZF every decoder reads).
    let mut comp = Vec::new();
    for chunk in raw.chunks(32) {
        comp.push((chunk.len() - 1) as u8);
        comp.extend_from_slice(chunk);
    }
    let p = tmp("comp.pcd");
    let mut f = std::fs::File::create(&p).unwrap();
    write!(
        f,
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 1 2 3 1 0 0 0\nPOINTS 3\nDATA binary_compressed\n"
    )
    .unwrap();
    f.write_all(&(comp.len() as u32).to_le_bytes()).unwrap();
    f.write_all(&(raw.len() as u32).to_le_bytes()).unwrap();
    f.write_all(&comp).unwrap();
    drop(f);
    let c = PointCloud::load(&p).unwrap();
    assert_eq!(c.len(), 3);
    assert!((c.points()[1] - Vector3::new(0.4, 0.5, 0.6)).norm() < 1e-6);
    assert_eq!(c.sensor(), Some(Vector3::new(1.0, 2.0, 3.0)));
}

fn write(name: &str, body: &[u8]) -> PathBuf {
    let p = tmp(name);
    std::fs::write(&p, body).unwrap();
    p
}

#[test]
fn bad_clouds_are_typed_errors() {
    let header = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\n";
    let cases: Vec<(PathBuf, &str)> = vec![
        (write("empty.xyz", b"# nothing\n"), "empty"),
        (write("nan.xyz", b"0 0 0\nnan 1 2\n1 1 1\n"), "non-finite"),
        (write("cols.xyz", b"0 0 0\n0 0 0 1 0 0\n"), "columns"),
        (write("word.xyz", b"0 zero 0\n"), "line 1"),
        (write("short.pcd", format!("{header}DATA binary\n\x01\x02").as_bytes()), "binary data"),
        (write("noxyz.pcd", b"VERSION 0.7\nFIELDS a b\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n"), "x, y and z"),
        (write("lines.pcd", format!("{header}DATA ascii\n1 2 3\n").as_bytes()), "POINTS = 2"),
        (write("noheader.pcd", b"VERSION 0.7\n"), "DATA"),
        // Untrusted sizes: 10¹¹ points claimed for a few bytes, POINTS × fields wrapping
        // around, a record size that overflows, WIDTH × HEIGHT overflowing.
        (write("huge.pcd", b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 100000000000\nDATA ascii\n1 2 3\n"), "POINTS = 100000000000"),
        (write("wrap.pcd", b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 6148914691236517206\nDATA binary\n"), "POINTS"),
        (write("record.pcd", b"VERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 2305843009213693952\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA binary\n0123456789abcdef"), "overflows"),
        (write("wh.pcd", b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 4294967296\nHEIGHT 4294967296\nDATA ascii\n1 2 3\n"), "overflows"),
        (write("bad.ply", b"ply\nformat ascii 1.0\nend_header\n"), "vertex"),
        (write("zero.xyz", b"0 0 0 0 0 0\n1 0 0 0 0 1\n"), "zero normal"),
        (write("c.obj", b"v 0 0 0\n"), "unsupported"),
    ];
    for (p, what) in cases {
        let e = PointCloud::load(&p).expect_err(&p.display().to_string());
        let msg = e.to_string();
        assert!(
            msg.contains(what),
            "{}: `{msg}` lacks `{what}`",
            p.display()
        );
        assert!(
            matches!(e, HftsError::UnsupportedFormat { .. })
                || msg.contains(&p.display().to_string())
                || msg.contains("empty"),
            "{msg} does not name the file"
        );
    }
    assert!(matches!(
        PointCloud::load(&tmp("missing.ply")),
        Err(HftsError::Io { .. })
    ));
    // NaN points can be dropped on request.
    let p = write("nan2.xyz", b"0 0 0\nnan 1 2\n1 1 1\n");
    assert_eq!(PointCloud::load_with(&p, NanPolicy::Drop).unwrap().len(), 2);
}

#[test]
fn normals_are_estimated_and_oriented() {
    let c = sphere_cloud(4000, 0.05);
    let truth: Vec<Vector3> = c.points().iter().map(|p| p.normalize()).collect();
    let bare = PointCloud::new("bare", c.points().to_vec(), None).unwrap();
    let est = estimate_normals(&bare, 12, Orientation::Outward).unwrap();
    let good = est
        .normals()
        .unwrap()
        .iter()
        .zip(&truth)
        .filter(|(a, b)| a.dot(b) > 0.98)
        .count();
    assert!(good as f64 > 0.99 * c.len() as f64, "{good} of {}", c.len());
    // Toward a sensor: every normal faces it.
    let s = Vector3::new(0.0, 0.0, 1.0);
    let est = estimate_normals(&bare, 12, Orientation::Toward(s)).unwrap();
    for (n, p) in est.normals().unwrap().iter().zip(est.points()) {
        assert!(n.dot(&(s - p)) >= 0.0);
    }
    // Degenerate and tiny clouds.
    let line: Vec<Vector3> = (0..50).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
    let line = PointCloud::new("line", line, None).unwrap();
    assert!(matches!(
        estimate_normals(&line, 8, Orientation::Outward),
        Err(HftsError::Degenerate { .. })
    ));
    let few = PointCloud::new("few", vec![Vector3::zeros(), Vector3::x()], None).unwrap();
    assert!(matches!(
        estimate_normals(&few, 8, Orientation::Outward),
        Err(HftsError::TooFewPoints { .. })
    ));
    assert!(matches!(
        PointCloud::new("e", vec![], None),
        Err(HftsError::EmptyCloud { .. })
    ));
}

#[test]
fn scanner_sees_one_side_with_noise_along_rays() {
    let r = 0.05;
    let m = ellipsoid([r; 3], 60, 90).unwrap();
    let scene = Scene::new(&m).unwrap();
    let cam = Camera::orbit(Vector3::zeros(), 0.5, 0.3, 0.2);
    let eye = Vector3::from(cam.eye);
    let params = ScanParams {
        width: 120,
        height: 90,
        ..Default::default()
    };
    let (pts, normals) = scene.scan_points(&cam, &params, &mut rng(1)).unwrap();
    assert!(pts.len() > 300, "{} hits", pts.len());
    for (p, n) in pts.iter().zip(&normals) {
        // On the (faceted) sphere and on the side facing the camera.
        assert!((p.norm() - r).abs() < 2e-3 * r + 1e-4, "{}", p.norm());
        assert!(p.dot(&eye) > 0.0);
        assert!(n.dot(&(eye - p)) > 0.0);
    }
    // Noise: the radial deviations have about the requested spread.
    let sigma = 0.002;
    let noisy = ScanParams {
        noise: sigma,
        ..params
    };
    let (pts, _) = scene.scan_points(&cam, &noisy, &mut rng(2)).unwrap();
    let dev: Vec<f64> = pts.iter().map(|p| p.norm() - r).collect();
    let sd = (dev.iter().map(|d| d * d).sum::<f64>() / dev.len() as f64).sqrt();
    // Radial deviation = ray deviation × cos(incidence): a bit smaller than σ.
    assert!(sd > 0.5 * sigma && sd < 1.1 * sigma, "{sd}");
    // The scan records the sensor; normals estimated toward it.
    let cloud = scene.scan(&cam, &params, &mut rng(1)).unwrap();
    assert_eq!(cloud.sensor(), Some(eye));
    let est = estimate_normals(&cloud, 10, Orientation::Auto).unwrap();
    assert!(
        est.normals()
            .unwrap()
            .iter()
            .zip(est.points())
            .all(|(n, p)| n.dot(&(eye - p)) >= 0.0)
    );
    // Bad cameras.
    let bad = Camera {
        eye: [0.0; 3],
        target: [0.0; 3],
        up: [0.0, 0.0, 1.0],
    };
    assert!(scene.scan(&bad, &params, &mut rng(1)).is_err());
    // A camera seeing nothing gives an empty-cloud error, not a panic.
    let away = Camera {
        eye: [1.0, 0.0, 0.0],
        target: [2.0, 0.0, 0.0],
        up: [0.0, 0.0, 1.0],
    };
    assert!(matches!(
        scene.scan(&away, &params, &mut rng(1)),
        Err(HftsError::EmptyCloud { .. })
    ));
}

#[test]
fn subsampling_keeps_spacing_and_is_deterministic() {
    let c = sphere_cloud(5000, 0.05);
    let s = c.subsample(0.005).unwrap();
    assert!(s.len() < c.len() && s.len() > 100);
    let pts = s.points();
    for i in 0..pts.len() {
        for j in 0..i {
            assert!((pts[i] - pts[j]).norm() >= 0.005 - 1e-12);
        }
    }
    // Every input point is within the spacing of a kept point (maximal).
    for p in c.points().iter().step_by(7) {
        assert!(pts.iter().any(|q| (p - q).norm() < 0.005));
    }
    assert_eq!(s.points(), c.subsample(0.005).unwrap().points());
    assert!(c.subsample(0.0).is_err());
    assert!(c.subsample(f64::NAN).is_err());
}
