//! Any bytes into the glTF importer: it must return an asset or an error, never panic,
//! hang or allocate without bound. External buffers are refused (no folder), so only
//! the bytes themselves and their data URIs are read.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("fuzz.glb");
    if let Ok(asset) = tendon_io::gltf::from_slice(data, path, None) {
        // Evaluate what loaded, as a player would.
        let clip = (!asset.clips.is_empty()).then_some(0);
        let pose = asset.pose(clip, 0.5, true);
        let world = asset.world(&pose);
        for n in 0..asset.nodes.len().min(64) {
            let _ = asset.deform(n, &pose, &world);
        }
    }
});
