//! Mesh readers: the first byte picks OBJ, STL or PLY; a mesh that loads is finite and
//! normalised.
#![no_main]
use grasp_mesh::Mesh;
use grasp_mesh::io::MeshFormat;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&sel, bytes)) = data.split_first() else {
        return;
    };
    let format = [MeshFormat::Obj, MeshFormat::Stl, MeshFormat::Ply][sel as usize % 3];
    if let Ok((mesh, _)) = Mesh::from_bytes("fuzz", bytes, format) {
        assert!(mesh.face_count() > 0);
        assert!(mesh.vertices().iter().all(|v| v.iter().all(|x| x.is_finite()) && v.norm() <= 1.0 + 1e-9));
        assert!(mesh.transform().scale.is_finite());
    }
});
