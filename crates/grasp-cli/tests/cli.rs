//! End-to-end tests of the `grasp` binary.

use serde_json::Value;
use std::io::Write;
use std::process::{Command, Stdio};

fn run(args: &[&str], stdin: &str) -> (i32, Vec<Value>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_grasp"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("grasp runs");
    // A run that fails on its options exits without reading its input: a broken pipe here is
    // that, not a test failure (the exit status and stderr below say what happened).
    if let Err(e) = child.stdin.take().unwrap().write_all(stdin.as_bytes()) {
        assert_eq!(
            e.kind(),
            std::io::ErrorKind::BrokenPipe,
            "writing grasp's input: {e}"
        );
    }
    let out = child.wait_with_output().unwrap();
    let lines = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("JSON output"))
        .collect();
    (
        out.status.code().unwrap_or(-1),
        lines,
        String::from_utf8(out.stderr).unwrap(),
    )
}

const TRIPOD: &str = r#"{"contacts": [[1,0,0],[-0.5,0.8660254037844386,0],[-0.5,-0.8660254037844386,0]], "normals": [[-1,0,0],[0.5,-0.8660254037844386,0],[0.5,0.8660254037844386,0]], "com": [0,0,0]}"#;
const PINCH: &str =
    r#"{"contacts": [[1,0,0],[-1,0,0]], "normals": [[-1,0,0],[1,0,0]], "com": [0,0,0]}"#;

#[test]
fn quality_of_good_grasps_in_input_order() {
    let input = format!("{TRIPOD}\n{PINCH}\n");
    let (code, out, _) = run(&["quality"], &input);
    assert_eq!(code, 0);
    assert_eq!(out.len(), 2);
    assert_eq!(out[0]["line"], 1);
    assert!(out[0]["q"].as_f64().unwrap() > 0.0);
    assert_eq!(out[0]["force_closure"], true);
    assert_eq!(out[0]["q"], out[0]["q_signed"]);
    // Two antipodal fingers: equilibrium, not force closure.
    assert_eq!(out[1]["q"].as_f64().unwrap(), 0.0);
    assert_eq!(out[1]["force_closure"], false);
    assert_eq!(out[1]["in_closed_hull"], true);
}

#[test]
fn malformed_lines_name_their_line_and_do_not_stop_the_others() {
    let input = format!(
        "{TRIPOD}\nnot json\n\n{{\"contacts\": [[0,0,0]], \"normals\": [[0,0,0]]}}\n{PINCH}\n{{\"contacts\": [[0,0,0]], \"normals\": []}}\n"
    );
    let (code, out, err) = run(&["quality"], &input);
    assert_eq!(code, 1, "failures give exit status 1");
    assert_eq!(
        out.len(),
        5,
        "blank lines are skipped, every other line answered"
    );
    assert!(out[1]["error"].is_string() && out[1]["line"] == 2);
    assert!(out[2]["error"].as_str().unwrap().contains("zero length") && out[2]["line"] == 4);
    assert!(out[3]["q"].is_number() && out[3]["line"] == 5);
    assert!(out[4]["error"].as_str().unwrap().contains("normals"));
    assert!(err.contains("line 2") && err.contains("line 4"));
}

#[test]
fn sensitivity_and_phi() {
    let (code, out, _) = run(
        &["quality", "--mu", "0.6", "--sensitivity", "0.2,1.0,20"],
        &format!("{TRIPOD}\n{PINCH}\n"),
    );
    assert_eq!(code, 0);
    let s = out[0]["sensitivity"].as_f64().unwrap();
    let phi = out[0]["phi"].as_f64().unwrap();
    let q = out[0]["q"].as_f64().unwrap();
    assert!(s > 0.0 && (phi - q / s).abs() < 1e-12);
    assert_eq!(out[1]["sensitivity"].as_f64().unwrap(), 0.0);
    assert_eq!(out[1]["phi"].as_f64().unwrap(), 0.0);
}

#[test]
fn options_change_the_cone_and_tangents_fix_it() {
    let (_, a, _) = run(
        &["quality", "--mu", "0.3", "--edges", "4"],
        &format!("{TRIPOD}\n"),
    );
    let (_, b, _) = run(
        &["quality", "--mu", "0.3", "--edges", "16"],
        &format!("{TRIPOD}\n"),
    );
    assert!(
        a[0]["q"].as_f64().unwrap() < b[0]["q"].as_f64().unwrap(),
        "more edges, larger cone, higher Q"
    );
    let (_, c, _) = run(
        &["quality", "--torque-scale", "0.5"],
        &format!("{TRIPOD}\n"),
    );
    assert!(c[0]["q"].is_number());
    // Rotating every tangent basis by 45° about its normal changes the 4-edge cone.
    let t = r#"{"contacts": [[1,0,0],[-1,0,0]], "normals": [[-1,0,0],[1,0,0]], "tangents": [[[0,1,0],[0,0,1]], [[0,1,0],[0,0,-1]]]}"#;
    let (code, d, _) = run(&["quality", "--edges", "4"], &format!("{t}\n"));
    assert_eq!(code, 0);
    assert_eq!(d[0]["in_closed_hull"], true);
}

#[test]
fn bad_options_are_refused_with_a_message() {
    let (code, _, err) = run(&["quality", "--mu", "-1"], "");
    assert_eq!(code, 2);
    assert!(err.contains("µ"), "{err}");
    let (code, _, err) = run(&["quality", "--sensitivity", "1,0.5,20"], "");
    assert_ne!(code, 0);
    assert!(err.contains("invalid"), "{err}");
    let (code, _, err) = run(&["quality", "/no/such/file.jsonl"], "");
    assert_eq!(code, 2);
    assert!(err.contains("/no/such/file.jsonl"));
}

/// `grasp plan` refuses options it cannot honour before any work: no grasps, no starts, no
/// time, a scene in a folder that does not exist.
/// `grasp plan --close` (C §4.4's execution): the Barrett closes onto the pebble and its
/// accepted grasp sits at the contacts the closed hand makes.
#[test]
fn plan_closes_the_barrett_onto_an_object() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/hands/barrett");
    // The pebble (2 m across in its file) at 15 cm.
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/objects/pebble.obj"
    ))
    .unwrap();
    let scaled: String = src
        .lines()
        .map(|l| match l.strip_prefix("v ") {
            Some(v) => {
                let x: Vec<f64> = v.split_whitespace().map(|t| t.parse().unwrap()).collect();
                format!("v {} {} {}\n", 0.075 * x[0], 0.075 * x[1], 0.075 * x[2])
            }
            None => format!("{l}\n"),
        })
        .collect();
    let tmp = std::env::temp_dir().join(format!("grasp-cli-close-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let mesh = tmp.join("pebble_15cm.obj");
    std::fs::write(&mesh, scaled).unwrap();
    let (code, out, err) = run(
        &[
            "plan",
            "--mesh",
            mesh.to_str().unwrap(),
            "--urdf",
            &format!("{dir}/bh8_282.urdf"),
            "--hand",
            &format!("{dir}/bh8_282.ron"),
            "--samples",
            "40000",
            "--no-cache",
            "--budget-ms",
            "20000",
            "--close",
            "--seed",
            "1",
        ],
        "",
    );
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("1 of 1 grasps accepted"), "{err}");
    let o = &out[0];
    assert_eq!(o["accepted"], true, "{o}");
    assert_eq!(o["retargeted"], true, "{o}");
    assert_eq!(o["contacts"], o["realised_contacts"], "{o}");
    assert!(o["q"].as_f64().unwrap() > 0.0, "{o}");
    std::fs::remove_dir_all(&tmp).ok();
}

#[test]
fn plan_refuses_bad_options_before_planning() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/hands/allegro");
    let mesh = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/objects/pebble.obj"
    );
    let (urdf, hand) = (
        format!("{dir}/allegro_right.urdf"),
        format!("{dir}/allegro_right.ron"),
    );
    for (extra, want) in [
        (&["--grasps", "0"][..], "--grasps 0"),
        (&["--starts", "0"][..], "--starts 0"),
        (&["--budget-ms", "0"][..], "--budget-ms 0"),
        (
            &["--out-scene", "/no/such/folder/s.glb"][..],
            "/no/such/folder",
        ),
        (
            &["--close", "--heuristic", "/no/such/heuristic.json"][..],
            "--close with --heuristic",
        ),
        (&["--code", "d-eq-1"][..], "invalid value 'd-eq-1'"),
        (
            &["--code", "paper", "--heuristic", "/no/such/heuristic.json"][..],
            "cannot be used with",
        ),
    ] {
        let mut args = vec![
            "plan",
            "--mesh",
            mesh,
            "--urdf",
            &urdf,
            "--hand",
            &hand,
            "--no-cache",
        ];
        args.extend_from_slice(extra);
        let (code, out, err) = run(&args, "");
        assert_eq!(code, 2, "{extra:?}: {err}");
        assert!(out.is_empty() && err.contains(want), "{extra:?}: {err}");
        assert!(
            !err.contains("table sampled"),
            "{extra:?} refused only after work: {err}"
        );
    }
}

#[test]
fn reads_a_file() {
    let dir = std::env::temp_dir().join(format!("grasp-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("g.jsonl");
    std::fs::write(&path, format!("{TRIPOD}\n")).unwrap();
    let (code, out, _) = run(&["quality", path.to_str().unwrap()], "");
    assert_eq!(code, 0);
    assert_eq!(out.len(), 1);
    std::fs::remove_dir_all(&dir).ok();
}

fn temp_file(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("grasp-cli-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// An octahedron-ish closed mesh written as OBJ: a lat/long sphere of 20 × 24.
fn sphere_obj() -> String {
    let (rings, seg) = (20, 24);
    let mut s = String::from("v 0 0 2\n");
    for i in 1..rings {
        let th = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..seg {
            let ph = std::f64::consts::TAU * j as f64 / seg as f64;
            s.push_str(&format!(
                "v {} {} {}\n",
                2.0 * th.sin() * ph.cos(),
                1.5 * th.sin() * ph.sin(),
                2.0 * th.cos()
            ));
        }
    }
    s.push_str("v 0 0 -2\n");
    let south = 2 + (rings - 1) * seg;
    let idx = |i: usize, j: usize| 2 + (i - 1) * seg + j % seg;
    for j in 0..seg {
        s.push_str(&format!("f 1 {} {}\n", idx(1, j), idx(1, j + 1)));
    }
    for i in 1..rings - 1 {
        for j in 0..seg {
            s.push_str(&format!(
                "f {} {} {}\nf {} {} {}\n",
                idx(i, j),
                idx(i + 1, j),
                idx(i + 1, j + 1),
                idx(i, j),
                idx(i + 1, j + 1),
                idx(i, j + 1)
            ));
        }
    }
    for j in 0..seg {
        s.push_str(&format!(
            "f {} {} {}\n",
            idx(rings - 1, j),
            south,
            idx(rings - 1, j + 1)
        ));
    }
    s
}

#[test]
fn mesh_plan_prints_one_object_per_run_and_writes_a_scene() {
    let mesh = temp_file("sphere.obj", &sphere_obj());
    let scene = mesh.with_file_name("scene.ply");
    let (code, out, err) = run(
        &[
            "mesh-plan",
            "--mesh",
            mesh.to_str().unwrap(),
            "--runs",
            "2",
            "--top-faces",
            "60",
            "--levels",
            "2",
            "--seed",
            "7",
            "--out-scene",
            scene.to_str().unwrap(),
        ],
        "",
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(out.len(), 2);
    for o in &out {
        assert_eq!(o["contacts"].as_array().unwrap().len(), 3);
        assert_eq!(o["normals"].as_array().unwrap().len(), 3);
        assert!(o["q"].is_number() && o["reach"].is_number() && o["theta"].is_number());
        assert!(o["evaluations"].as_u64().unwrap() > 0);
        // Contacts are in the input frame: on the ellipsoid x²/4 + y²/2.25 + z²/4 ≈ 1.
        for c in o["contacts"].as_array().unwrap() {
            let c: Vec<f64> = c
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            let r = c[0] * c[0] / 4.0 + c[1] * c[1] / 2.25 + c[2] * c[2] / 4.0;
            assert!((r - 1.0).abs() < 0.05, "{c:?}");
        }
    }
    let text = std::fs::read_to_string(&scene).unwrap();
    assert!(text.starts_with("ply\n") && text.contains("property uchar red"));
    // Same seed, same output.
    let (_, again, _) = run(
        &[
            "mesh-plan",
            "--mesh",
            mesh.to_str().unwrap(),
            "--runs",
            "2",
            "--top-faces",
            "60",
            "--levels",
            "2",
            "--seed",
            "7",
        ],
        "",
    );
    assert_eq!(out[0]["faces"], again[0]["faces"]);
}

#[test]
fn mesh_plan_rejects_bad_files_and_options() {
    let (code, _, err) = run(&["mesh-plan", "--mesh", "/no/such.obj"], "");
    assert_eq!(code, 2);
    assert!(err.contains("/no/such.obj"), "{err}");
    let bad = temp_file("bad.obj", "v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n");
    let (code, _, err) = run(&["mesh-plan", "--mesh", bad.to_str().unwrap()], "");
    assert_eq!(code, 2);
    assert!(err.contains("bad.obj"), "{err}");
    let mesh = temp_file("ok.obj", &sphere_obj());
    let (code, _, err) = run(
        &[
            "mesh-plan",
            "--mesh",
            mesh.to_str().unwrap(),
            "--reach",
            "-1",
        ],
        "",
    );
    assert_eq!(code, 2);
    assert!(err.contains("reach"), "{err}");
    let (code, _, _) = run(
        &[
            "mesh-plan",
            "--mesh",
            mesh.to_str().unwrap(),
            "--eta",
            "zero",
        ],
        "",
    );
    assert_eq!(code, 2);
    // No runs, more contacts than the heuristic can cluster, and a scene over the input.
    let m = mesh.to_str().unwrap();
    for (args, needle) in [
        (vec!["mesh-plan", "--mesh", m, "--runs", "0"], "--runs"),
        (
            vec!["mesh-plan", "--mesh", m, "--out-scene", m],
            "would be overwritten",
        ),
    ] {
        let (code, _, err) = run(&args, "");
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle) && !err.contains("panicked"), "{err}");
    }
    assert_eq!(
        std::fs::read_to_string(&mesh).unwrap(),
        sphere_obj(),
        "the input is intact"
    );
}

#[test]
fn fingertip_space_of_a_mesh_and_a_cloud() {
    let dir = std::env::temp_dir().join(format!("grasp-cli-fts-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mesh = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/objects/pebble.obj"
    );
    let scene = dir.join("scene.ply");
    let scene_s = scene.to_str().unwrap();
    // The pebble is about 2 units across: a fingertip of radius 0.1.
    let pebble = |extra: &[&str]| {
        let mut a = vec!["fingertip-space", "--mesh", mesh, "--radius", "0.1"];
        a.extend(extra);
        run(&a, "")
    };
    let (code, out, err) = pebble(&["--out-scene", scene_s]);
    assert_eq!(code, 0, "{err}");
    let o = &out[0];
    let units = o["units"].as_u64().unwrap();
    assert!(units > 50, "{o}");
    let per: Vec<u64> = o["nodes_per_level"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(per[0], units);
    assert_eq!(*per.last().unwrap(), 1);
    assert_eq!(per.len() as u64, o["levels"].as_u64().unwrap());
    assert_eq!(per.iter().sum::<u64>(), o["nodes"].as_u64().unwrap());
    let ply = std::fs::read_to_string(&scene).unwrap();
    assert!(ply.starts_with("ply") && ply.contains("property float partition"));
    // Paper E's density (candidates 0.15 r apart instead of C's r/2): several times the units.
    let (code, out, err) = pebble(&["--subsample", "0.15"]);
    assert_eq!(code, 0, "{err}");
    let dense = out[0]["units"].as_u64().unwrap();
    assert!(dense > 5 * units, "{dense} units at 0.15 r, {units} at r/2");
    // A cloud without normals (XYZ): normals are estimated; agglomerative hierarchy.
    let xyz = dir.join("sphere.xyz");
    let mut f = std::fs::File::create(&xyz).unwrap();
    let n = 4000;
    for i in 0..n {
        // Fibonacci sphere of radius 1.
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
        let r = (1.0 - z * z).sqrt();
        let a = i as f64 * 2.399_963_229_728_653;
        writeln!(f, "{} {} {}", r * a.cos(), r * a.sin(), z).unwrap();
    }
    drop(f);
    let (code, out, err) = run(
        &[
            "fingertip-space",
            "--cloud",
            xyz.to_str().unwrap(),
            "--radius",
            "0.15",
            "--agglomerative",
            "4",
        ],
        "",
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(out[0]["normals_estimated"], true);
    assert_eq!(out[0]["builder"], "agglomerative");
    assert_eq!(out[0]["levels"], 4);
    // Bad input: typed errors, exit status 2, no panic.
    let empty = dir.join("empty.xyz");
    std::fs::write(&empty, "# nothing\n").unwrap();
    let bad = dir.join("bad.pcd");
    std::fs::write(&bad, "VERSION 0.7\nFIELDS x y z\nDATA ascii\n").unwrap();
    for (args, what) in [
        (vec!["--cloud", empty.to_str().unwrap()], "empty"),
        (vec!["--cloud", bad.to_str().unwrap()], "POINTS"),
        (vec!["--cloud", "/nonexistent.ply"], "nonexistent"),
        (vec!["--mesh", mesh, "--radius", "-1"], "radius"),
        (vec!["--mesh", mesh, "--criterion", "flatness"], "criterion"),
        (vec!["--mesh", mesh, "--radius", "5"], "no fingertip unit"),
        (vec!["--mesh", mesh, "--subsample", "0"], "subsample"),
        (vec!["--mesh", mesh, "--subsample", "NaN"], "subsample"),
        (vec!["--mesh", mesh, "--subsample", "3"], "subsample"),
    ] {
        let mut a = vec!["fingertip-space"];
        a.extend(args);
        let (code, out, err) = run(&a, "");
        assert_eq!(code, 2, "{a:?}: {err}");
        assert!(out.is_empty());
        assert!(
            err.contains(what) && !err.contains("panicked"),
            "{a:?}: {err}"
        );
    }
}

/// `grasp hand-info` on our Barrett and SDH: DOFs, followers, pads on their links.
#[test]
fn hand_info_of_our_barrett_and_sdh() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/hands");
    for (dir, name, dofs, followers) in [("barrett", "bh8_282", 4, 4), ("sdh", "sdh", 7, 1)] {
        let (code, out, err) = run(
            &[
                "hand-info",
                "--urdf",
                &format!("{root}/{dir}/{name}.urdf"),
                "--hand",
                &format!("{root}/{dir}/{name}.ron"),
                "--samples",
                "200",
            ],
            "",
        );
        assert_eq!(code, 0, "{err}");
        let o = &out[0];
        assert_eq!(o["dofs"].as_array().unwrap().len(), dofs, "{name}");
        assert_eq!(
            o["followers"].as_array().unwrap().len(),
            followers,
            "{name}"
        );
        for t in o["fingertips"].as_array().unwrap() {
            assert!(
                t["pad_off_surface_m"].as_f64().unwrap() < 1e-9,
                "{name}: {t}"
            );
        }
    }
}

#[test]
fn fk_and_hand_info_of_our_allegro() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/hands/allegro");
    let urdf = format!("{dir}/allegro_right.urdf");
    let ron = format!("{dir}/allegro_right.ron");
    let (code, out, err) = run(
        &[
            "fk",
            "--urdf",
            &urdf,
            "--hand",
            &ron,
            "--joints",
            r#"{"joint_5.0": 0.0}"#,
        ],
        "",
    );
    assert_eq!(code, 0, "{err}");
    let o = &out[0];
    // The middle finger straight up: 0.0007 + 16.4 + 54 + 38.4 + 26.7 mm, pad 12 mm toward +x.
    let p: Vec<f64> = o["fingertips"]["middle"]["position"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(
        (p[0] - 0.012).abs() < 1e-9 && p[1].abs() < 1e-9 && (p[2] - 0.1362).abs() < 1e-9,
        "{p:?}"
    );
    let root = &o["links"]["base_link"];
    assert_eq!(root["rotation"][0].as_f64().unwrap(), 1.0);
    assert_eq!(o["links"].as_object().unwrap().len(), 21);
    // Without a description: links only.
    let (code, out, _) = run(&["fk", "--urdf", &urdf], "");
    assert_eq!(code, 0);
    assert!(out[0].get("fingertips").is_none());
    let (code, out, err) = run(
        &[
            "hand-info",
            "--urdf",
            &urdf,
            "--hand",
            &ron,
            "--samples",
            "500",
        ],
        "",
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(out[0]["dofs"].as_array().unwrap().len(), 16);
    assert_eq!(out[0]["fingertips"].as_array().unwrap().len(), 4);
    for t in out[0]["fingertips"].as_array().unwrap() {
        // The pads lie on the 12 mm tip spheres; fixed pads have no cap.
        assert!(t["pad_off_surface_m"].as_f64().unwrap() < 1e-9, "{t}");
        assert!(t["roll"].is_null(), "{t}");
    }
    assert!(out[0]["mean_adaptability"].as_f64().unwrap() > 0.0);
    // Round fingertips: the caps are the URDF's tip spheres, so every cap point is on the surface.
    let rolling = format!("{dir}/allegro_right_rolling.ron");
    let (code, out, err) = run(
        &[
            "hand-info",
            "--urdf",
            &urdf,
            "--hand",
            &rolling,
            "--samples",
            "200",
        ],
        "",
    );
    assert_eq!(code, 0, "{err}");
    for t in out[0]["fingertips"].as_array().unwrap() {
        let r = &t["roll"];
        assert_eq!(r["radius"].as_f64(), Some(0.012), "{t}");
        assert_eq!(r["angle"].as_f64(), Some(1.0), "{t}");
        assert!(r["cap_off_surface_max_m"].as_f64().unwrap() < 1e-9, "{t}");
    }
    // Bad input: unknown joint, bad JSON, missing files — typed errors, exit 2.
    for args in [
        vec![
            "fk",
            "--urdf",
            urdf.as_str(),
            "--joints",
            r#"{"joint_99": 1}"#,
        ],
        vec!["fk", "--urdf", urdf.as_str(), "--joints", "[1, 2]"],
        vec!["fk", "--urdf", "/nonexistent.urdf"],
        vec![
            "hand-info",
            "--urdf",
            urdf.as_str(),
            "--hand",
            "/nonexistent.ron",
        ],
    ] {
        let (code, out, err) = run(&args, "");
        assert_eq!(code, 2, "{args:?}");
        assert!(out.is_empty() && !err.contains("panicked"), "{err}");
    }
}

#[test]
fn reach_table_builds_and_writes_a_cache() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/hands/allegro");
    let out = std::env::temp_dir().join(format!("grasp-cli-reach-{}.bin", std::process::id()));
    let (code, o, err) = run(
        &[
            "reach-table",
            "--urdf",
            &format!("{dir}/allegro_right.urdf"),
            "--hand",
            &format!("{dir}/allegro_right.ron"),
            "--samples",
            "2000",
            "--out",
            out.to_str().unwrap(),
        ],
        "",
    );
    assert_eq!(code, 0, "{err}");
    let kept = o[0]["kept"].as_u64().unwrap();
    assert!(kept > 500 && kept <= 2000);
    assert!(std::fs::metadata(&out).unwrap().len() > 1000);
}

#[test]
fn plan_with_our_allegro_prints_grasps_and_a_scene() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/hands/allegro");
    let tmp = std::env::temp_dir().join(format!("grasp-cli-plan-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let xyz = tmp.join("ball.xyz");
    write_ball(&xyz, 8000);
    let scene = tmp.join("scene.ply");
    let (code, out, err) = run(
        &[
            "plan",
            "--cloud",
            xyz.to_str().unwrap(),
            "--urdf",
            &format!("{dir}/allegro_right.urdf"),
            "--hand",
            &format!("{dir}/allegro_right.ron"),
            "--samples",
            "20000",
            "--no-cache",
            "--budget-ms",
            "4000",
            "--grasps",
            "2",
            "--rounds",
            "2",
            "--keep-rejected",
            "--out-scene",
            scene.to_str().unwrap(),
        ],
        "",
    );
    // Exit 0 with two accepted grasps, or 3 (fewer accepted within the budget), each rejected
    // attempt with its reason.
    assert!(code == 0 || code == 3, "{err}");
    assert!(
        err.contains("grasps accepted in") && err.contains("judged on the cloud"),
        "{err}"
    );
    let accepted = out.iter().filter(|o| o["accepted"] == true).count();
    assert_eq!(accepted >= 2, code == 0, "{err}");
    assert!(!out.is_empty());
    for o in &out {
        if o["accepted"] == false {
            assert!(
                o["reason"].is_string() && o["reason_category"].is_string(),
                "{o}"
            );
        }
        for key in [
            "contacts",
            "normals",
            "joints",
            "hand_pose",
            "q",
            "residual",
            "adaptability",
            "time_ms",
        ] {
            assert!(o.get(key).is_some(), "{key} missing in {o}");
        }
        assert_eq!(o["joints"].as_object().unwrap().len(), 16);
        assert_eq!(o["contacts"].as_array().unwrap().len(), 3);
        assert_eq!(o["hand_pose"]["rotation"].as_array().unwrap().len(), 4);
        assert_eq!(o["realised_contacts"].as_array().unwrap().len(), 3);
    }
    assert!(std::fs::read_to_string(&scene).unwrap().starts_with("ply"));
    // With a mesh: the exact hand–mesh verdict too, and a glTF scene.
    let glb = tmp.join("scene.glb");
    let mesh = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/objects/pebble.obj"
    );
    let (code, out, err) = run(
        &[
            "plan",
            "--mesh",
            mesh,
            "--urdf",
            &format!("{dir}/allegro_right.urdf"),
            "--hand",
            &format!("{dir}/allegro_right.ron"),
            "--samples",
            "20000",
            "--no-cache",
            "--budget-ms",
            "4000",
            "--rounds",
            "2",
            "--out-scene",
            glb.to_str().unwrap(),
        ],
        "",
    );
    assert!(code == 0 || code == 3, "{err}");
    assert!(err.contains("judged on the mesh"), "{err}");
    assert!(out.iter().all(|o| o["accepted"] == true));
    // The scene is binary glTF 2.0: header, JSON chunk naming the object and the links.
    let bytes = std::fs::read(&glb).unwrap();
    assert_eq!(&bytes[..4], b"glTF");
    assert_eq!(u32::from_le_bytes(bytes[4..8].try_into().unwrap()), 2);
    assert_eq!(
        u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize,
        bytes.len()
    );
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    assert_eq!(&bytes[16..20], b"JSON");
    let doc: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let names: Vec<&str> = doc["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|n| n["name"].as_str())
        .collect();
    assert!(
        names.contains(&"object") && names.contains(&"contact_0"),
        "{names:?}"
    );
    assert!(names.len() > 10, "{names:?}");
    // A missing table file is a typed error.
    let (code, _, err) = run(
        &[
            "plan",
            "--cloud",
            xyz.to_str().unwrap(),
            "--urdf",
            &format!("{dir}/allegro_right.urdf"),
            "--hand",
            &format!("{dir}/allegro_right.ron"),
            "--table",
            "/nonexistent.reach",
        ],
        "",
    );
    assert_eq!(code, 2);
    assert!(err.contains("nonexistent") && !err.contains("panicked"));
}

#[test]
fn quality_fields_select_outputs_and_bad_bytes_stay_on_their_line() {
    let input = format!("{TRIPOD}\n{PINCH}\n");
    let (code, out, err) = run(&["quality", "--fields", "force_closure,q"], &input);
    assert_eq!(code, 0, "{err}");
    assert_eq!(out.len(), 2);
    for o in &out {
        let keys: Vec<&str> = o.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(keys, ["force_closure", "line", "q"], "{o}");
    }
    assert_eq!(out[0]["force_closure"], true);
    assert_eq!(out[1]["force_closure"], false);
    // The same answers as the full analysis.
    let (_, full, _) = run(&["quality"], &input);
    for (a, b) in out.iter().zip(&full) {
        assert_eq!(a["force_closure"], b["force_closure"]);
        assert!((a["q"].as_f64().unwrap() - b["q"].as_f64().unwrap()).abs() < 1e-12);
    }
    let (code, _, err) = run(&["quality", "--fields", "volume"], &input);
    assert_eq!(code, 2);
    assert!(err.contains("volume"), "{err}");
    // A line of invalid UTF-8 is that line's error; the lines around it are still evaluated.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_grasp"))
        .arg("quality")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut bytes = TRIPOD.as_bytes().to_vec();
    bytes.extend_from_slice(b"\n\xff\xfe\n");
    bytes.extend_from_slice(PINCH.as_bytes());
    bytes.push(b'\n');
    child.stdin.take().unwrap().write_all(&bytes).unwrap();
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let lines: Vec<Value> = String::from_utf8(o.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    assert_eq!(lines[0]["line"], 1);
    assert!(lines[0].get("q").is_some());
    assert!(lines[1]["error"].as_str().unwrap().contains("UTF-8"));
    assert_eq!(lines[2]["line"], 3);
}

/// `--threads` changes how many workers evaluate the lines, not the output or its order.
#[test]
fn quality_output_is_the_same_for_any_thread_count() {
    let mut input = String::new();
    for i in 0..200 {
        let a = i as f64 * 0.05;
        input.push_str(&format!(
            "{{\"contacts\": [[1,0,0],[-0.5,0.86,{a}],[-0.5,-0.86,0]], \"normals\": [[-1,0,0],[0.5,-0.86,{}],[0.5,0.86,0]]}}\n",
            -a
        ));
        if i % 37 == 0 {
            input.push_str("not json\n");
        }
    }
    let (c1, one, _) = run(&["--threads", "1", "quality"], &input);
    let (c2, two, _) = run(&["quality", "--threads", "2"], &input);
    assert_eq!((c1, c2), (1, 1));
    assert_eq!(one.len(), 206);
    assert_eq!(one, two);
    let (code, _, err) = run(&["--threads", "0", "quality"], &input);
    assert_eq!(code, 2);
    assert!(err.contains("--threads 0"), "{err}");
}

/// The result files of a batch output folder, timing fields removed.
fn batch_results(dir: &std::path::Path) -> std::collections::BTreeMap<String, Vec<Value>> {
    let mut out = std::collections::BTreeMap::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().and_then(|e| e.to_str()) != Some("jsonl") {
            continue;
        }
        let lines: Vec<Value> = std::fs::read_to_string(&p)
            .unwrap()
            .lines()
            .map(|l| {
                let mut v: Value = serde_json::from_str(l).unwrap();
                if let Some(m) = v.as_object_mut() {
                    m.remove("time_ms");
                    m.remove("elapsed_ms");
                }
                v
            })
            .collect();
        out.insert(p.file_name().unwrap().to_str().unwrap().to_string(), lines);
    }
    out
}

/// `grasp batch`: one complete result file per object (an unreadable mesh recorded as an error,
/// the batch going on), shards that together give exactly the unsharded results, re-runs that
/// skip complete files and redo partial ones, and clear errors for bad shard specs and output
/// folders.
#[test]
fn batch_shards_resume_and_report_bad_objects() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/hands/allegro");
    let tmp = std::env::temp_dir().join(format!("grasp-cli-batch-{}", std::process::id()));
    let objects = tmp.join("objects");
    std::fs::create_dir_all(&objects).unwrap();
    // Two ellipsoids of household size and a broken file.
    for (name, r) in [
        ("egg", [0.03, 0.025, 0.04]),
        ("ball", [0.035, 0.035, 0.035]),
    ] {
        let m = grasp_mesh::shapes::ellipsoid(r, 24, 32).unwrap();
        let t = m.transform();
        let mut s = String::new();
        for v in m.vertices() {
            let p = t.to_input(v);
            s.push_str(&format!("v {} {} {}\n", p.x, p.y, p.z));
        }
        for f in m.faces() {
            s.push_str(&format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1));
        }
        std::fs::write(objects.join(format!("{name}.obj")), s).unwrap();
    }
    std::fs::write(objects.join("broken.obj"), "v 0 0 0\nf 1 1 1\n").unwrap();
    let urdf = format!("{dir}/allegro_right.urdf");
    let ron = format!("{dir}/allegro_right.ron");
    let batch = |out: &std::path::Path, shard: &str| {
        run(
            &[
                "batch",
                "--objects",
                objects.to_str().unwrap(),
                "--urdf",
                &urdf,
                "--hand",
                &ron,
                "--out",
                out.to_str().unwrap(),
                "--shard",
                shard,
                "--samples",
                "20000",
                "--no-cache",
                "--grasps",
                "1",
                "--attempts",
                "4",
                "--points",
                "8000",
            ],
            "",
        )
    };
    let all = tmp.join("all");
    let (code, _, err) = batch(&all, "0/1");
    assert_eq!(code, 1, "the broken mesh makes the exit status 1: {err}");
    assert!(err.contains("broken") && err.contains("error"), "{err}");
    let results = batch_results(&all);
    assert_eq!(results.len(), 3, "{results:?}");
    for (name, lines) in &results {
        assert_eq!(lines[0]["schema"], "dexgrasp.batch.v1", "{name}");
        let last = lines.last().unwrap();
        assert_eq!(last["done"], true, "{name}");
        if name == "broken.jsonl" {
            assert!(last["error"].is_string(), "{last}");
        } else {
            assert_eq!(
                last["accepted"].as_u64().unwrap() as usize,
                lines.len() - 2,
                "{name}"
            );
        }
    }
    // Two shards give the same files.
    let sharded = tmp.join("sharded");
    let (c0, _, e0) = batch(&sharded, "0/2");
    let (c1, _, e1) = batch(&sharded, "1/2");
    assert!(c0 <= 1 && c1 <= 1, "{e0}\n{e1}");
    assert_eq!(batch_results(&sharded), results);
    // A re-run skips complete files; a damaged one is redone.
    let egg = sharded.join("egg.jsonl");
    let text = std::fs::read_to_string(&egg).unwrap();
    std::fs::write(&egg, &text[..text.len() / 2]).unwrap();
    let (_, _, err) = batch(&sharded, "0/1");
    assert!(err.contains("2 skipped as complete"), "{err}");
    assert_eq!(batch_results(&sharded), results);
    // Bad shard specs and output folders are clear errors; nothing is planned.
    for bad in ["3/2", "0/0", "2/2", "a/b", "1", "1/-2"] {
        let (code, _, err) = batch(&tmp.join("never"), bad);
        assert_eq!(code, 2, "{bad}: {err}");
        assert!(err.contains("--shard"), "{bad}: {err}");
    }
    let file = tmp.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let (code, _, err) = batch(&file, "0/1");
    assert_eq!(code, 2);
    assert!(err.contains("output folder"), "{err}");
    std::fs::remove_dir_all(&tmp).ok();
}

#[test]
fn manifold_evolves_resumes_and_plans_with_its_heuristic() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let dir = std::env::temp_dir().join(format!("grasp-manifold-{}", std::process::id()));
    let objects = dir.join("objects");
    let state = dir.join("state");
    std::fs::create_dir_all(&objects).unwrap();
    std::fs::copy(
        format!("{root}/fixtures/objects/paper-d/rivella.obj"),
        objects.join("rivella.obj"),
    )
    .unwrap();
    let urdf = format!("{root}/fixtures/hands/sdh/sdh.urdf");
    let hand = format!("{root}/fixtures/hands/sdh/sdh.ron");
    let evolve = |generations: &str| {
        run(
            &[
                "manifold",
                "evolve",
                "--urdf",
                &urdf,
                "--hand",
                &hand,
                "--objects",
                objects.to_str().unwrap(),
                "--generations",
                generations,
                "--state",
                state.to_str().unwrap(),
                "--samples",
                "2000",
                "--per-object",
                "4",
                "--max-attempts",
                "16",
                "--points",
                "15000",
            ],
            "",
        )
    };
    let (code, out, err) = evolve("1");
    assert_eq!(code, 0, "{err}");
    assert_eq!(out[0]["generation"], 1, "{err}");
    assert!(state.join("memory.json").exists() && state.join("heuristic.json").exists());
    let (code, out, err) = evolve("2");
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("resuming at generation 1"), "{err}");
    assert_eq!(out[0]["generation"], 2);
    assert_eq!(out[0]["history"].as_array().unwrap().len(), 2);
    // Asking for fewer generations than the state has: nothing to do.
    let (code, out, _) = evolve("1");
    assert_eq!(code, 0);
    assert_eq!(out[0]["generation"], 2);
    let heuristic = state.join("heuristic.json");
    let (code, out, err) = run(
        &[
            "plan",
            "--mesh",
            &format!("{root}/fixtures/objects/paper-d/rivella.obj"),
            "--urdf",
            &urdf,
            "--hand",
            &hand,
            "--heuristic",
            heuristic.to_str().unwrap(),
            "--grasps",
            "2",
            "--seed",
            "3",
            "--points",
            "15000",
        ],
        "",
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(out.len(), 2);
    assert!(out.iter().all(|g| g["accepted"] == true));
    // A heuristic for another hand, a truncated one, a missing objects folder: clear errors.
    let (code, _, err) = run(
        &[
            "plan",
            "--mesh",
            &format!("{root}/fixtures/objects/paper-d/rivella.obj"),
            "--urdf",
            &format!("{root}/fixtures/hands/allegro/allegro_right.urdf"),
            "--hand",
            &format!("{root}/fixtures/hands/allegro/allegro_right.ron"),
            "--heuristic",
            heuristic.to_str().unwrap(),
        ],
        "",
    );
    assert_eq!(code, 2);
    assert!(err.contains("made for another hand"), "{err}");
    let cut = dir.join("cut.json");
    let bytes = std::fs::read(&heuristic).unwrap();
    std::fs::write(&cut, &bytes[..1000]).unwrap();
    let (code, _, err) = run(
        &[
            "plan",
            "--mesh",
            &format!("{root}/fixtures/objects/paper-d/rivella.obj"),
            "--urdf",
            &urdf,
            "--hand",
            &hand,
            "--heuristic",
            cut.to_str().unwrap(),
        ],
        "",
    );
    assert_eq!(code, 2);
    assert!(
        err.contains("cut.json") && err.contains("truncated"),
        "{err}"
    );
    let (code, _, err) = run(
        &[
            "manifold",
            "evolve",
            "--urdf",
            &urdf,
            "--hand",
            &hand,
            "--objects",
            dir.join("absent").to_str().unwrap(),
            "--generations",
            "1",
            "--state",
            state.to_str().unwrap(),
        ],
        "",
    );
    assert_eq!(code, 2);
    assert!(err.contains("--objects"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn manifold_evolution_does_not_depend_on_the_thread_count() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let dir = std::env::temp_dir().join(format!("grasp-manifold-threads-{}", std::process::id()));
    let objects = dir.join("objects");
    std::fs::create_dir_all(&objects).unwrap();
    std::fs::copy(
        format!("{root}/fixtures/objects/paper-d/box.obj"),
        objects.join("box.obj"),
    )
    .unwrap();
    let urdf = format!("{root}/fixtures/hands/sdh/sdh.urdf");
    let hand = format!("{root}/fixtures/hands/sdh/sdh.ron");
    let mut states = Vec::new();
    for threads in ["1", "2"] {
        let state = dir.join(format!("state{threads}"));
        let (code, _, err) = run(
            &[
                "--threads",
                threads,
                "manifold",
                "evolve",
                "--urdf",
                &urdf,
                "--hand",
                &hand,
                "--objects",
                objects.to_str().unwrap(),
                "--generations",
                "2",
                "--state",
                state.to_str().unwrap(),
                "--samples",
                "2000",
                "--per-object",
                "3",
                "--max-attempts",
                "16",
                "--points",
                "15000",
            ],
            "",
        );
        assert_eq!(code, 0, "{err}");
        let mut m: Value =
            serde_json::from_slice(&std::fs::read(state.join("memory.json")).unwrap()).unwrap();
        for h in m["body"]["history"].as_array_mut().unwrap() {
            h.as_object_mut().unwrap().remove("seconds");
        }
        states.push((m, std::fs::read(state.join("heuristic.json")).unwrap()));
    }
    assert!(
        states[0].0 == states[1].0,
        "the memory differs between 1 and 2 threads"
    );
    assert!(
        states[0].1 == states[1].1,
        "the heuristic differs between 1 and 2 threads"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn adapt_runs_a_fill_trial_and_refuses_bad_objects() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let urdf = format!("{root}/fixtures/hands/allegro/allegro_right.urdf");
    let hand = format!("{root}/fixtures/hands/allegro/allegro_right.ron");
    let mesh = format!("{root}/fixtures/objects/paper-d/rivella.obj");
    let dir = std::env::temp_dir().join(format!("grasp-cli-adapt-{}", std::process::id()));
    let verdict = |threads: &str, out: &std::path::Path| {
        let (code, lines, err) = run(
            &[
                "--threads",
                threads,
                "adapt",
                "--urdf",
                &urdf,
                "--hand",
                &hand,
                "--mesh",
                &mesh,
                "--weight-g",
                "24",
                "--scenario",
                "fill",
                "--samples",
                "50000",
                "--no-cache",
                "--train-trials",
                "12",
                "--seed",
                "2016",
                "--out",
                out.to_str().unwrap(),
            ],
            "",
        );
        assert_eq!(code, 0, "{err}");
        let mut v = lines[0].clone();
        v.as_object_mut().unwrap().remove("assess_us");
        v
    };
    let one = verdict("1", &dir.join("a"));
    let two = verdict("2", &dir.join("b"));
    assert_eq!(
        one, two,
        "the same seed gives the same trial on 1 and 2 threads"
    );
    assert_eq!(one["tactile"], "simulated");
    assert!(one["held_weight_g"].as_f64().unwrap() >= 24.0);
    let csv = std::fs::read_to_string(dir.join("a/series.csv")).unwrap();
    assert!(csv.starts_with("t,k_x,k_y,k_z"));
    assert_eq!(
        std::fs::read_to_string(dir.join("a/series.csv")).unwrap(),
        std::fs::read_to_string(dir.join("b/series.csv")).unwrap()
    );
    assert!(
        std::fs::read_to_string(dir.join("a/plot.svg"))
            .unwrap()
            .contains("<svg")
    );
    assert_eq!(one["gait_scope"], "Paper");
    // The saved Θ is reusable (here with the best-first gaiting search).
    let (code, lines, err) = run(
        &[
            "adapt",
            "--gait-scope",
            "best-first",
            "--urdf",
            &urdf,
            "--hand",
            &hand,
            "--mesh",
            &mesh,
            "--weight-g",
            "24",
            "--scenario",
            "shake",
            "--samples",
            "50000",
            "--no-cache",
            "--model",
            dir.join("a/model.json").to_str().unwrap(),
            "--out",
            dir.join("c").to_str().unwrap(),
        ],
        "",
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(lines[0]["gait_scope"], "BestFirst");
    // Bad input: no weight, a non-positive weight, a mesh without volume, a broken model.
    let base = [
        "adapt",
        "--urdf",
        &urdf,
        "--hand",
        &hand,
        "--scenario",
        "fill",
        "--out",
    ];
    let out = dir.join("bad");
    let out = out.to_str().unwrap();
    let (code, _, err) = run(&[&base[..], &[out, "--mesh", &mesh]].concat(), "");
    assert_ne!(code, 0);
    assert!(err.contains("--weight-g"), "{err}");
    let (code, _, _) = run(
        &[&base[..], &[out, "--mesh", &mesh, "--weight-g", "-3"]].concat(),
        "",
    );
    assert_ne!(code, 0);
    std::fs::create_dir_all(&dir).unwrap();
    let flat = dir.join("flat.obj");
    std::fs::write(
        &flat,
        "v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nf 1 2 3\nf 1 3 4\n",
    )
    .unwrap();
    let (code, _, err) = run(
        &[
            &base[..],
            &[out, "--mesh", flat.to_str().unwrap(), "--density", "100"],
        ]
        .concat(),
        "",
    );
    assert_ne!(code, 0);
    assert!(err.contains("no volume"), "{err}");
    let junk = dir.join("junk.json");
    std::fs::write(&junk, "{\"format\": \"nope\"}").unwrap();
    // A broken model, and a candidate spacing outside (0, 2] radii: typed errors before anything
    // is simulated.
    for (extra, what) in [
        (["--model", junk.to_str().unwrap()], "not a stability model"),
        (["--subsample", "0"], "subsample"),
    ] {
        let (code, _, err) = run(
            &[
                &base[..],
                &[
                    out,
                    "--mesh",
                    &mesh,
                    "--weight-g",
                    "24",
                    "--samples",
                    "20000",
                    "--no-cache",
                ],
                &extra,
            ]
            .concat(),
            "",
        );
        assert_ne!(code, 0);
        assert!(err.contains(what) && !err.contains("panicked"), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The table cache is keyed by `--table-seed`, not the planning `--seed`: a second plan with
/// another seed reads the table the first sampled. `--paper-search` (Alg. 7 as published)
/// plans on it too, and every grasp printed keeps Qµ ≥ 0 whichever search ran.
#[test]
fn plan_reuses_the_cached_table_for_a_new_seed_and_takes_the_paper_search() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/hands/allegro");
    let tmp = std::env::temp_dir().join(format!("grasp-cli-seed-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    let xyz = tmp.join("ball.xyz");
    write_ball(&xyz, 6000);
    let plan = |seed: &str, extra: &[&str]| {
        let urdf = format!("{dir}/allegro_right.urdf");
        let ron = format!("{dir}/allegro_right.ron");
        let mut args = vec![
            "plan",
            "--cloud",
            xyz.to_str().unwrap(),
            "--urdf",
            &urdf,
            "--hand",
            &ron,
            "--samples",
            "20000",
            "--budget-ms",
            "1500",
            "--rounds",
            "2",
            "--keep-rejected",
            "--seed",
            seed,
        ];
        args.extend_from_slice(extra);
        let out = Command::new(env!("CARGO_BIN_EXE_grasp"))
            .args(&args)
            .env("XDG_CACHE_HOME", &tmp)
            .output()
            .expect("grasp runs");
        let code = out.status.code().unwrap_or(-1);
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(code == 0 || code == 3, "{err}");
        let grasps: Vec<Value> = String::from_utf8(out.stdout)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        for g in &grasps {
            assert!(g["q"].as_f64().unwrap() >= 0.0, "{g}");
        }
        err
    };
    let first = plan("1", &[]);
    assert!(first.contains("table sampled and cached"), "{first}");
    let second = plan("2", &[]);
    assert!(
        second.contains("table from") && !second.contains("sampled"),
        "{second}"
    );
    let paper = plan("3", &["--paper-search"]);
    assert!(paper.contains("table from"), "{paper}");
    let other = plan("1", &["--table-seed", "5"]);
    assert!(other.contains("table sampled and cached"), "{other}");
    let _ = std::fs::remove_dir_all(&tmp);
}

/// A Fibonacci sphere of radius 4 cm, `n` points with outward normals, as XYZ with normals.
fn write_ball(path: &std::path::Path, n: usize) {
    let mut f = std::fs::File::create(path).unwrap();
    for i in 0..n {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
        let r = (1.0 - z * z).sqrt();
        let a = i as f64 * 2.399_963_229_728_653;
        let (x, y) = (r * a.cos(), r * a.sin());
        writeln!(f, "{} {} {} {x} {y} {z}", 0.04 * x, 0.04 * y, 0.04 * z).unwrap();
    }
}
