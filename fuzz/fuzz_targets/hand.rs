//! URDF and RON description readers: the input is `RON \0 URDF`; a hand that loads poses
//! finitely at the middle of its joint ranges.
#![no_main]
use hand_kin::{Description, Hand, Kinematics};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let (ron, urdf) = text.split_once('\0').unwrap_or((text, ""));
    let Ok(desc) = Description::from_ron(ron, Path::new("fuzz.ron")) else {
        let _ = Kinematics::from_str(urdf, Path::new("fuzz.urdf"), &[], &[]);
        return;
    };
    let Ok(kin) = Kinematics::from_str(urdf, Path::new("fuzz.urdf"), &[], &desc.couplings) else {
        return;
    };
    if let Ok(hand) = Hand::new(kin, desc, Path::new("fuzz.ron")) {
        let q: Vec<f64> = hand.kin().dofs().iter().map(|d| 0.5 * (d.lower + d.upper)).collect();
        let mut ws = hand.workspace();
        hand.forward(&q, &mut ws).unwrap();
        assert!(ws.links.iter().all(|l| l.translation.vector.iter().all(|x| x.is_finite())));
    }
});
