//! Any bytes into the Scotty3D js3d importer: a scene or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = tendon_io::js3d::from_slice(data, std::path::Path::new("fuzz.js3d"));
});
