//! A glTF written by the tests: a two-joint rig (`Root` nodding a quarter turn about z
//! over its clip `Nod`, `Head` a metre above it) under `Armature` at x = 2, and a
//! red, double-sided triangle (`Hat`) on a node under `Head`, turned and 0.2 up: a
//! rigid mesh that must follow its joint.

use tendon_core::glam::{Affine3A, Quat, Vec3};

/// The hat's triangle, in its node's space.
pub const TRIANGLE: [f32; 9] = [0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.3, 0.0];

/// Writes `hat.gltf` (and `hat.bin`) into `dir`; returns its path.
pub fn write(dir: &std::path::Path) -> std::path::PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let floats: Vec<f32> = TRIANGLE
        .iter()
        .copied()
        .chain([0.0, 1.0])
        .chain([0.0, 0.0, 0.0, 1.0])
        .chain(nod().to_array())
        .collect();
    let bytes: Vec<u8> = floats.iter().flat_map(|f| f.to_le_bytes()).collect();
    std::fs::write(dir.join("hat.bin"), &bytes).unwrap();
    let gltf = serde_json::json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [
            {"name": "Armature", "translation": [2, 0, 0], "children": [1]},
            {"name": "Root", "children": [2]},
            {"name": "Head", "translation": [0, 1, 0], "children": [3]},
            {"name": "Hat", "translation": [0, 0.2, 0], "rotation": hat_turn().to_array(), "mesh": 0}
        ],
        "skins": [{"joints": [1, 2]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [1, 0, 0, 1], "metallicFactor": 0}, "doubleSided": true}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "material": 0}]}],
        "animations": [{
            "name": "Nod",
            "channels": [{"sampler": 0, "target": {"node": 1, "path": "rotation"}}],
            "samplers": [{"input": 1, "output": 2, "interpolation": "LINEAR"}]
        }],
        "buffers": [{"byteLength": bytes.len(), "uri": "hat.bin"}],
        "bufferViews": [
            {"buffer": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 8},
            {"buffer": 0, "byteOffset": 44, "byteLength": 32}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [0.3, 0.3, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0], "max": [1]},
            {"bufferView": 2, "componentType": 5126, "count": 2, "type": "VEC4"}
        ]
    });
    let path = dir.join("hat.gltf");
    std::fs::write(&path, serde_json::to_vec(&gltf).unwrap()).unwrap();
    path
}

/// Root's rotation at the end of `Nod` (it starts at the identity).
pub fn nod() -> Quat {
    Quat::from_rotation_z(std::f32::consts::FRAC_PI_2)
}

fn hat_turn() -> Quat {
    Quat::from_rotation_x(0.4)
}

/// The hat node's world transform at `time` seconds of `Nod`, as glTF computes it.
pub fn world_at(time: f32) -> Affine3A {
    let root = Quat::IDENTITY.slerp(nod(), time.clamp(0.0, 1.0));
    Affine3A::from_translation(Vec3::new(2.0, 0.0, 0.0))
        * Affine3A::from_quat(root)
        * Affine3A::from_translation(Vec3::Y)
        * Affine3A::from_rotation_translation(hat_turn(), Vec3::new(0.0, 0.2, 0.0))
}
