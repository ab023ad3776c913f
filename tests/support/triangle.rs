//! A one-triangle glTF whose buffer is a file beside it, for tests of what loading and
//! instancing do with it.

use std::path::{Path, PathBuf};

/// Writes `tri.bin` (the triangle's three positions) and `dir/file`: a glTF of `nodes`
/// (all of them in its scene) and one `mesh` whose accessor 0 is those positions.
pub fn triangle_beside(
    dir: &Path,
    file: &str,
    nodes: serde_json::Value,
    mesh: serde_json::Value,
) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let tri: Vec<u8> = [0f32, 0., 0., 1., 0., 0., 0., 1., 0.]
        .iter()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    std::fs::write(dir.join("tri.bin"), &tri).unwrap();
    let count = nodes.as_array().map_or(0, Vec::len);
    let gltf = serde_json::json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": (0..count).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": [mesh],
        "buffers": [{"byteLength": 36, "uri": "tri.bin"}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}]
    });
    let path = dir.join(file);
    std::fs::write(&path, serde_json::to_vec(&gltf).unwrap()).unwrap();
    path
}
