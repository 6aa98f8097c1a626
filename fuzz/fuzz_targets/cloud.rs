//! Point-cloud readers: the first byte picks PCD, PLY or XYZ and the NaN policy; a cloud that
//! loads is finite.
#![no_main]
use hfts::{CloudFormat, NanPolicy, PointCloud};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&sel, bytes)) = data.split_first() else {
        return;
    };
    let format = [CloudFormat::Pcd, CloudFormat::Ply, CloudFormat::Xyz][sel as usize % 3];
    let nan = if sel & 0x80 != 0 { NanPolicy::Drop } else { NanPolicy::Reject };
    if let Ok(c) = PointCloud::from_bytes("fuzz", bytes, format, nan) {
        assert!(c.points().iter().all(|p| p.iter().all(|x| x.is_finite())));
        let _ = c.subsample(0.01);
    }
});
