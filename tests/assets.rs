//! `assets/`: every file opens and plays, and the baked built-in scenes are what baking
//! the built-in scenes gives today (so they cannot fall out of date).

use std::path::PathBuf;

use tendon::ecs::{Headless, snapshot};

fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets")
}

#[test]
fn the_baked_scenes_match_the_built_in_scenes() {
    for name in ["default", "human"] {
        let mut app = Headless::new();
        tendon::load::spawn(app.world_mut(), name, None).unwrap();
        let bytes = tendon_io::export::to_glb(&tendon::bake::bake(&mut app, 4.0, 24.0));
        let path = assets().join(format!("{name}.glb"));
        let file = std::fs::read(&path).unwrap();
        assert!(
            file == bytes,
            "{} is stale: regenerate it with `tendon bake {name} --seconds 4 --fps 24 --out assets/{name}.glb`",
            path.display()
        );
    }
}

#[test]
fn every_asset_opens_and_plays() {
    let mut seen = 0;
    for entry in std::fs::read_dir(assets()).unwrap() {
        let path = entry.unwrap().path();
        if path
            .extension()
            .is_none_or(|e| e != "glb" && e != "gltf" && e != "js3d")
        {
            continue;
        }
        let mut app = Headless::new();
        let loaded = tendon::load::spawn(app.world_mut(), path.to_str().unwrap(), None)
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
        app.evaluate_at(0.0);
        let first = snapshot(app.world_mut());
        app.run_to(1.0, 1.0 / 60.0);
        let later = snapshot(app.world_mut());
        assert!(!later.meshes.is_empty(), "{}", path.display());
        assert_ne!(
            first.meshes,
            later.meshes,
            "{} stands still over a second",
            path.display()
        );
        seen += 1;
    }
    assert!(seen >= 3, "{seen} assets");
}
