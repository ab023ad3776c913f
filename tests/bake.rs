//! `tendon bake` round trips: the exported glTF, imported again, gives back the joints
//! and skinned positions of the original run.

#[path = "support/shared.rs"]
mod shared;

use tendon::ecs::{Headless, snapshot};
use tendon_core::glam::{Affine3A, Mat4, Vec3};
use tendon_io::gltf::Asset;

fn scene(name: &str, clip: Option<&str>) -> Headless {
    let mut app = Headless::new();
    tendon::load::spawn(app.world_mut(), name, clip).unwrap();
    app
}

/// Bakes `name` over `seconds` at `fps`, imports the file back, and calls `check` at
/// every frame with the frame, the original run's snapshot at its time, the reimported
/// asset, and that asset's pose and world transforms at the same time.
fn against_reimport(
    name: &str,
    clip: Option<&str>,
    seconds: f32,
    fps: f32,
    mut check: impl FnMut(
        usize,
        &tendon::ecs::Snapshot,
        &Asset,
        &[tendon_io::gltf::NodePose],
        &[Affine3A],
    ),
) -> tendon_io::export::Bake {
    let baked = tendon::bake::bake(&mut scene(name, clip), seconds, fps);
    let glb = tendon_io::export::to_glb(&baked);
    let asset = tendon_io::gltf::from_slice(&glb, std::path::Path::new("bake.glb"), None).unwrap();
    assert_eq!(asset.clips.len(), 1);
    let mut original = scene(name, clip);
    original.tick(0.0);
    for f in 0..baked.frames {
        let t = f as f32 / fps;
        original.run_to(t, 1.0 / 60.0);
        let snap = snapshot(original.world_mut());
        let pose = asset.pose(Some(0), t, false);
        let world = asset.world(&pose);
        check(f, &snap, &asset, &pose, &world);
    }
    baked
}

fn round_trip(name: &str, clip: Option<&str>, seconds: f32, fps: f32) {
    let mut checked = 0;
    let baked = against_reimport(name, clip, seconds, fps, |f, snap, asset, pose, world| {
        let skinned: Vec<usize> = (0..asset.nodes.len())
            .filter(|&n| asset.nodes[n].skin.is_some())
            .collect();
        assert_eq!(snap.skeletons.len(), asset.skins.len(), "{name}: skeletons");
        assert_eq!(asset.skins.len(), skinned.len(), "{name}: skinned nodes");
        for (s, (skin, &node)) in snap.skeletons.iter().zip(asset.skins.iter().zip(&skinned)) {
            assert_eq!(s.joints.len(), skin.joints.len(), "{name}: joints");
            for (j, &jn) in s.joints.iter().zip(&skin.joints) {
                let e = Mat4::from(world[jn]).to_cols_array();
                for (a, b) in j.world.iter().zip(e) {
                    assert!(
                        (a - b).abs() < 2e-4,
                        "{name} frame {f} {}: {a} vs {b}",
                        j.name
                    );
                }
            }
            let (p, _) = &asset.deform(node, pose, world)[0];
            let m = snap
                .meshes
                .iter()
                .find(|m| m.name == asset.nodes[node].name)
                .unwrap();
            assert_eq!(p.len(), m.positions.len(), "{name} frame {f}: vertices");
            for (got, want) in p.iter().zip(&m.positions) {
                assert!(
                    (*got - Vec3::from(*want)).length() < 5e-4 * (1.0 + got.length()),
                    "{name} frame {f}: {got} vs {want:?}"
                );
                checked += 1;
            }
        }
    });
    println!(
        "{name}: {} frames, {checked} skinned positions agree",
        baked.frames
    );
    assert!(checked > 0);
}

#[test]
fn the_human_with_ik_round_trips() {
    round_trip("human", None, 1.0, 24.0);
}

#[test]
fn a_gltf_scene_round_trips() {
    let Some(dir) = shared::dir("gltf") else {
        return;
    };
    let fox = dir.join("Fox.glb");
    round_trip(fox.to_str().unwrap(), Some("Walk"), 0.5, 30.0);
}

#[test]
fn morph_weight_animation_round_trips() {
    // AnimatedMorphCube animates two targets' weights and nothing else: the baked file
    // must carry the targets and the weights frame by frame, or it would stand still.
    let Some(dir) = shared::dir("gltf") else {
        return;
    };
    let cube = dir.join("AnimatedMorphCube.glb");
    let name = cube.to_str().unwrap();
    let (mut checked, mut moved) = (0, 0f32);
    let mut first: Option<Vec<Vec3>> = None;
    let baked = against_reimport(name, None, 1.5, 20.0, |f, snap, asset, pose, world| {
        let node = (0..asset.nodes.len())
            .find(|&n| asset.nodes[n].mesh.is_some())
            .unwrap();
        let (p, _) = &asset.deform(node, pose, world)[0];
        let m = snap
            .meshes
            .iter()
            .find(|m| m.name == asset.nodes[node].name)
            .unwrap();
        assert_eq!(p.len(), m.positions.len());
        for (got, want) in p.iter().zip(&m.positions) {
            assert!(
                (*got - Vec3::from(*want)).length() < 1e-4,
                "frame {f}: {got} vs {want:?}"
            );
            checked += 1;
        }
        let start = first.get_or_insert_with(|| p.clone());
        for (a, b) in p.iter().zip(start.iter()) {
            moved = moved.max((*a - *b).length());
        }
    });
    let skin = &baked.skins[0];
    assert_eq!(skin.morph_targets(), 2);
    assert_eq!(skin.morph_weights.len(), baked.frames);
    println!(
        "{} frames, {checked} morphed positions agree; vertices move up to {moved:.3}",
        baked.frames
    );
    assert!(moved > 0.05, "the weights animate the cube");
}

#[test]
fn particles_bake_as_one_point_cloud_per_frame() {
    let baked = tendon::bake::bake(&mut scene("waterfall", None), 1.0, 10.0);
    assert_eq!(baked.frames, 11);
    let glb = tendon_io::export::to_glb(&baked);
    let doc = gltf_json_of(&glb);
    let clouds: Vec<&serde_json::Value> = doc["meshes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| m["primitives"][0]["mode"] == 0)
        .collect();
    let nonempty = baked.particles.iter().filter(|p| !p.is_empty()).count();
    assert_eq!(clouds.len(), nonempty);
    assert!(nonempty >= 10);
    // Each cloud has as many points as particles were alive at its frame.
    let counts: Vec<u64> = clouds
        .iter()
        .map(|m| {
            doc["accessors"][m["primitives"][0]["attributes"]["POSITION"]
                .as_u64()
                .unwrap() as usize]["count"]
                .as_u64()
                .unwrap()
        })
        .collect();
    let expect: Vec<u64> = baked
        .particles
        .iter()
        .filter(|p| !p.is_empty())
        .map(|p| p.len() as u64)
        .collect();
    assert_eq!(counts, expect);
}

fn gltf_json_of(glb: &[u8]) -> serde_json::Value {
    let len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    serde_json::from_slice(&glb[20..20 + len]).unwrap()
}

/// A baked Fox is still a textured Fox: its mesh carries the texture coordinates, the
/// material and the image (the same pixels) it was loaded with.
#[test]
fn a_baked_fox_keeps_its_material_texture_and_coordinates() {
    let fox = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/Fox.glb");
    let original = tendon_io::gltf::load(&fox).unwrap();
    let baked = tendon::bake::bake(&mut scene(fox.to_str().unwrap(), Some("Run")), 0.2, 10.0);
    let glb = tendon_io::export::to_glb(&baked);
    let asset = tendon_io::gltf::from_slice(&glb, std::path::Path::new("bake.glb"), None).unwrap();
    let prim = |a: &Asset| {
        a.meshes
            .iter()
            .flat_map(|m| &m.primitives)
            .find(|p| p.influences > 0)
            .cloned()
            .unwrap()
    };
    let (was, now) = (prim(&original), prim(&asset));
    assert!(!was.uvs.is_empty());
    assert_eq!(now.uvs, was.uvs);
    let (m0, m1) = (
        &original.materials[was.material.unwrap()],
        &asset.materials[now.material.unwrap()],
    );
    assert_eq!(
        (
            m1.base_color,
            m1.metallic,
            m1.roughness,
            m1.alpha,
            m1.double_sided
        ),
        (
            m0.base_color,
            m0.metallic,
            m0.roughness,
            m0.alpha,
            m0.double_sided
        )
    );
    let (t0, t1) = (
        m0.base_color_texture.unwrap(),
        m1.base_color_texture.unwrap(),
    );
    assert_eq!(t1.sampler, t0.sampler);
    let (i0, i1) = (
        original.images[t0.image].as_ref().unwrap(),
        asset.images[t1.image].as_ref().unwrap(),
    );
    assert_eq!((i1.width, i1.height), (i0.width, i0.height));
    assert!(i1.rgba == i0.rgba, "the image's pixels changed");
}

/// A bake says what the scene has that a .glb of baked keys does not keep as such.
#[test]
fn a_bake_names_what_the_glb_does_not_keep() {
    let fox = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/Fox.glb");
    let mut app = scene(fox.to_str().unwrap(), None);
    assert_eq!(
        tendon::bake::baked_away(app.world_mut()),
        ["clips Survey, Walk, Run (one baked clip)"]
    );
    let mut human = scene("human", None);
    let lost = tendon::bake::baked_away(human.world_mut());
    assert!(lost.contains(&"1 IK handle".to_owned()), "{lost:?}");
    assert!(
        lost.contains(&"clips walk, idle (one baked clip)".to_owned()),
        "{lost:?}"
    );
    let mut waterfall = scene("waterfall", None);
    let lost = tendon::bake::baked_away(waterfall.world_mut());
    assert!(
        lost.iter()
            .any(|l| l.ends_with("(its particles as point clouds)")),
        "{lost:?}"
    );
    // The editor's status line carries it.
    let path = std::env::temp_dir().join(format!("tendon-lost-{}.glb", std::process::id()));
    let saved = tendon::bake::save_glb(&mut human, &path, 0.2, 10.0).unwrap();
    assert!(
        saved
            .to_string()
            .contains("; baked into keys, not kept: 1 IK handle"),
        "{saved}"
    );
    std::fs::remove_file(&path).unwrap();
}
