//! Binary glTF 2.0 (`.glb`) scenes of a grasp: the object mesh, every hand link's collision
//! meshes at the realised pose (one named node per link) and a small sphere per contact, in the
//! object's frame and units. Blender, MeshLab and web viewers open them. The document is
//! written as glTF JSON (positions as `FLOAT VEC3` with their bounds, indices as
//! `UNSIGNED_INT`, one material per colour, no normals — viewers then shade flat, as the spec
//! asks) and packed by the `gltf` crate's GLB writer.

use crate::model::Workspace;
use crate::scene::HandMeshes;
use crate::{Hand, HandError};
use hfts::Vector3;
use nalgebra::Isometry3;
use serde_json::{Value, json};
use std::path::Path;

/// One mesh of the scene.
struct Item {
    name: String,
    vertices: Vec<Vector3>,
    triangles: Vec<[u32; 3]>,
    colour: [f32; 4],
}

/// A grasp scene in the object frame.
pub struct GraspScene<'a> {
    /// The object's vertices and triangles (no triangles: drawn as a point set).
    pub object: (&'a [Vector3], &'a [[u32; 3]]),
    /// The hand.
    pub hand: &'a Hand,
    /// Its meshes ([`HandMeshes::load`]).
    pub meshes: &'a HandMeshes,
    /// Forward kinematics at the grasp's configuration.
    pub ws: &'a Workspace,
    /// The hand's pose in the object frame.
    pub pose: &'a Isometry3<f64>,
    /// Contact points, drawn as spheres of `marker_radius`.
    pub contacts: &'a [Vector3],
    /// Radius of the contact markers.
    pub marker_radius: f64,
}

impl GraspScene<'_> {
    /// The scene as GLB bytes.
    pub fn to_glb(&self) -> Result<Vec<u8>, HandError> {
        let mut items = vec![Item {
            name: "object".into(),
            vertices: self.object.0.to_vec(),
            triangles: self.object.1.to_vec(),
            colour: [0.72, 0.72, 0.72, 1.0],
        }];
        // One node per link (all its collision shapes merged).
        let kin = &self.hand.kin;
        let mut per_link: Vec<Option<usize>> = vec![None; kin.links.len()];
        for (link, v, t) in self.meshes.posed(self.ws, self.pose) {
            let k = *per_link[link].get_or_insert_with(|| {
                let c = hfts::scene::palette(link);
                items.push(Item {
                    name: kin.links[link].clone(),
                    vertices: Vec::new(),
                    triangles: Vec::new(),
                    colour: [
                        c[0] as f32 / 255.0,
                        c[1] as f32 / 255.0,
                        c[2] as f32 / 255.0,
                        1.0,
                    ],
                });
                items.len() - 1
            });
            let base = items[k].vertices.len() as u32;
            items[k].vertices.extend(v);
            items[k]
                .triangles
                .extend(t.iter().map(|t| t.map(|i| i + base)));
        }
        let (bv, bt) =
            parry3d_f64::shape::Ball::new(self.marker_radius.max(1e-6)).to_trimesh(12, 6);
        for (i, c) in self.contacts.iter().enumerate() {
            items.push(Item {
                name: format!("contact_{i}"),
                vertices: bv.iter().map(|p| c + Vector3::new(p.x, p.y, p.z)).collect(),
                triangles: bt.clone(),
                colour: [0.9, 0.1, 0.1, 1.0],
            });
        }
        glb(&items)
    }

    /// Writes the scene to `path`.
    pub fn write(&self, path: &Path) -> Result<(), HandError> {
        let bytes = self.to_glb()?;
        std::fs::write(path, bytes).map_err(|e| HandError::Io {
            path: path.to_path_buf(),
            error: e,
        })
    }
}

fn glb(items: &[Item]) -> Result<Vec<u8>, HandError> {
    let mut bin: Vec<u8> = Vec::new();
    let (mut views, mut accessors, mut meshes, mut nodes, mut materials) = (
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::<Value>::new(),
    );
    for it in items.iter().filter(|i| !i.vertices.is_empty()) {
        let n = it.vertices.len() as u32;
        if it.vertices.iter().any(|v| !v.iter().all(|x| x.is_finite())) {
            return Err(HandError::param(
                "scene",
                &it.name,
                "has non-finite vertices",
            ));
        }
        if it.triangles.iter().flatten().any(|&i| i >= n) {
            return Err(HandError::param(
                "scene",
                &it.name,
                "has a triangle index out of range",
            ));
        }
        // Positions.
        let off = bin.len();
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for v in &it.vertices {
            for k in 0..3 {
                let x = v[k] as f32;
                lo[k] = lo[k].min(x);
                hi[k] = hi[k].max(x);
                bin.extend_from_slice(&x.to_le_bytes());
            }
        }
        views.push(
            json!({"buffer": 0, "byteOffset": off, "byteLength": bin.len() - off, "target": 34962}),
        );
        accessors.push(json!({"bufferView": views.len() - 1, "componentType": 5126, "count": n, "type": "VEC3", "min": lo, "max": hi}));
        let pos = accessors.len() - 1;
        let material = json!({"name": format!("{}_colour", it.name), "pbrMetallicRoughness": {"baseColorFactor": it.colour, "metallicFactor": 0.0, "roughnessFactor": 0.8}, "doubleSided": true});
        if it.triangles.is_empty() {
            // A point set (an object known only as a cloud): mode 0, no indices.
            materials.push(material);
            meshes.push(json!({"name": it.name, "primitives": [{"attributes": {"POSITION": pos}, "mode": 0, "material": materials.len() - 1}]}));
            nodes.push(json!({"name": it.name, "mesh": meshes.len() - 1}));
            continue;
        }
        // Indices.
        let off = bin.len();
        for i in it.triangles.iter().flatten() {
            bin.extend_from_slice(&i.to_le_bytes());
        }
        views.push(
            json!({"buffer": 0, "byteOffset": off, "byteLength": bin.len() - off, "target": 34963}),
        );
        accessors.push(json!({"bufferView": views.len() - 1, "componentType": 5125, "count": it.triangles.len() * 3, "type": "SCALAR"}));
        let idx = accessors.len() - 1;
        materials.push(material);
        meshes.push(json!({"name": it.name, "primitives": [{"attributes": {"POSITION": pos}, "indices": idx, "material": materials.len() - 1}]}));
        nodes.push(json!({"name": it.name, "mesh": meshes.len() - 1}));
    }
    let doc = json!({
        "asset": {"version": "2.0", "generator": concat!("hand-kin ", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    let json = serde_json::to_vec(&doc)
        .map_err(|e| HandError::param("scene", e, "cannot be written as JSON"))?;
    // The writer pads the chunks to 4 bytes and fills in the lengths.
    let g = gltf::binary::Glb {
        header: gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            length: 0,
        },
        json: std::borrow::Cow::Owned(json),
        bin: Some(std::borrow::Cow::Owned(bin)),
    };
    g.to_vec()
        .map_err(|e| HandError::param("scene", format!("{e:?}"), "cannot be packed as GLB"))
}
