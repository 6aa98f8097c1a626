//! The reachability-cache reader, for our Allegro description: anything but a cache written
//! for this hand is an error.
#![no_main]
use hand_kin::Hand;
use hand_kin::reach::TableHand;
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use std::sync::OnceLock;

fn hand() -> &'static Hand {
    static H: OnceLock<Hand> = OnceLock::new();
    H.get_or_init(|| {
        let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/hands/allegro");
        Hand::load(&d.join("allegro_right.urdf"), &d.join("allegro_right.ron")).unwrap()
    })
}

fuzz_target!(|data: &[u8]| {
    let _ = TableHand::from_bytes(hand().clone(), data, Path::new("fuzz.cache"));
});
