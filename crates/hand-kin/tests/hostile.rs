//! Hostile hand input through the public API: mutations of our URDFs, of their RON
//! descriptions and of a reachability cache. Each loads to a hand (or table) or gives a typed
//! error; a hand that loads poses finitely, and a cache that loads is the table it was (the
//! checksum refuses any flipped byte). Longer run:
//! `PROPTEST_CASES=100000 PROPTEST_RNG_SEED=7 cargo test --release -p hand-kin --test hostile`.

#[path = "../../grasp-wrench/tests/support/seeded.rs"]
mod seeded;

#[path = "../../grasp-wrench/tests/support/mutate.rs"]
mod mutate;

use hand_kin::reach::{TableHand, TableParams};
use hand_kin::{Description, Hand, Kinematics};
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn dir(hand: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/hands")
        .join(hand)
}

const HANDS: [(&str, &str); 3] = [
    ("allegro", "allegro_right"),
    ("barrett", "bh8_282"),
    ("sdh", "sdh"),
];

fn texts(which: usize) -> (PathBuf, String, PathBuf, String) {
    let (d, stem) = HANDS[which];
    let urdf = dir(d).join(format!("{stem}.urdf"));
    let ron = dir(d).join(format!("{stem}.ron"));
    let (u, r) = (
        std::fs::read_to_string(&urdf).unwrap(),
        std::fs::read_to_string(&ron).unwrap(),
    );
    (urdf, u, ron, r)
}

/// A hand that loaded must pose every link finitely at its limits' midpoints.
fn pose(hand: &Hand) {
    let q: Vec<f64> = hand
        .kin()
        .dofs()
        .iter()
        .map(|d| 0.5 * (d.lower + d.upper))
        .collect();
    let mut ws = hand.workspace();
    hand.forward(&q, &mut ws).unwrap();
    for l in &ws.links {
        assert!(l.translation.vector.iter().all(|x| x.is_finite()));
    }
}

fn from_texts(urdf: &Path, u: &str, ron: &Path, r: &str) {
    let Ok(desc) = Description::from_ron(r, ron) else {
        return;
    };
    let Ok(kin) = Kinematics::from_str(u, urdf, &[], &desc.couplings) else {
        return;
    };
    if let Ok(hand) = Hand::new(kin, desc, ron) {
        pose(&hand);
    }
}

/// A small Allegro table and its cache bytes, built once.
fn table() -> &'static (Vec<u8>, usize) {
    static T: OnceLock<(Vec<u8>, usize)> = OnceLock::new();
    T.get_or_init(|| {
        let (urdf, _, ron, _) = texts(0);
        let t = TableHand::build(
            Hand::load(&urdf, &ron).unwrap(),
            &TableParams {
                samples: 400,
                ..Default::default()
            },
        )
        .unwrap();
        let p = std::env::temp_dir().join(format!("hand-kin-hostile-{}.cache", std::process::id()));
        t.save(&p).unwrap();
        (std::fs::read(&p).unwrap(), t.len())
    })
}

proptest! {
    #![proptest_config(seeded::config(128))]

    #[test]
    fn mutated_urdfs(which in 0usize..3, edits in mutate::edits(6)) {
        let (urdf, u, ron, r) = texts(which);
        let u = String::from_utf8_lossy(&mutate::apply(u.as_bytes(), &edits)).into_owned();
        from_texts(&urdf, &u, &ron, &r);
    }

    #[test]
    fn mutated_descriptions(which in 0usize..3, edits in mutate::edits(6)) {
        let (urdf, u, ron, r) = texts(which);
        let r = String::from_utf8_lossy(&mutate::apply(r.as_bytes(), &edits)).into_owned();
        from_texts(&urdf, &u, &ron, &r);
    }

    #[test]
    fn mutated_caches(edits in mutate::edits(4)) {
        let (bytes, len) = table();
        let bad = mutate::apply(bytes, &edits);
        let (urdf, _, ron, _) = texts(0);
        let hand = Hand::load(&urdf, &ron).unwrap();
        match TableHand::from_bytes(hand, &bad, Path::new("mutated.cache")) {
            Ok(t) => {
                assert_eq!(&bad, bytes, "a changed cache loaded");
                assert_eq!(t.len(), *len);
            }
            Err(e) => assert!(e.to_string().contains("mutated.cache"), "{e}"),
        }
    }
}

/// Found by `mutated_urdfs`: one joint origin at 1e308 m loaded, and the forward kinematics
/// overflowed to infinite link positions. Offsets and shape sizes beyond
/// [`hand_kin::model::MAX_EXTENT`] are now refused with the element named.
#[test]
fn huge_offsets_and_shapes_are_refused() {
    let (urdf, u, ron, r) = texts(2);
    let desc = Description::from_ron(&r, &ron).unwrap();
    for (from, to) in [
        (
            r#"<origin xyz="0 0 0.0165" rpy="0 0 0"/>"#,
            r#"<origin xyz="1e308 0 0.0165" rpy="0 0 0"/>"#,
        ),
        (
            r#"<box size="0.028 0.028 0.0865"/>"#,
            r#"<box size="0.028 1e9 0.0865"/>"#,
        ),
    ] {
        assert!(u.contains(from), "fixture changed: {from}");
        let bad = u.replacen(from, to, 1);
        let e = Kinematics::from_str(&bad, &urdf, &[], &desc.couplings)
            .err()
            .unwrap_or_else(|| panic!("{to} loaded"));
        let msg = e.to_string();
        assert!(msg.contains("sdh.urdf"), "{msg}");
    }
}
