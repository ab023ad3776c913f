//! The shared assets beside the repository (`../shared`), for tests that need them.

use std::path::PathBuf;

/// `../shared/<sub>`, or `None` (printed) when this checkout has none. CI always has it
/// (`CI=true`), so there a missing folder fails the test instead.
pub fn dir(sub: &str) -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared")
        .join(sub);
    if dir.is_dir() {
        return Some(dir);
    }
    assert!(
        std::env::var("CI").as_deref() != Ok("true"),
        "CI must have {}",
        dir.display()
    );
    println!("skipped: {} is absent", dir.display());
    None
}
