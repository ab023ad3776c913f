//! Layers over a walk: the Fox from `assets/` walks on its base layer while a masked
//! override layer plays Survey on its upper body only (spine, neck, head, front legs),
//! and an additive layer nods the head by the Run clip's difference from its first
//! frame. Prints, twice a second, how far the head and a hind foot are from where the
//! plain walk puts them: the head moves, the hind foot does not.
//!
//! `cargo run --release -p tendon --example layers`

use std::path::Path;

use tendon::ecs::bevy_transform::components::Transform;
use tendon::ecs::load::CharacterTemplate;
use tendon::ecs::{Animator, CharacterPose, Headless};
use tendon_core::animation::{ClipPlayback, Layer, LayerKind, LoopMode};

fn main() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/Fox.glb");
    let asset = tendon::io::gltf::load(&path).expect("assets/Fox.glb loads");
    let fox = CharacterTemplate::from_gltf(&asset, "Fox.glb", 0).expect("a skin");
    let clip = |name: &str| fox.asset.clip(name).expect("the Fox's clips");
    let rig = &fox.asset.rig;
    // Upper body: the spine and everything below it but the tail and hind legs.
    let upper: Vec<f32> = rig
        .names
        .iter()
        .map(|n| {
            let up = ["Spine", "Neck", "Head", "Arm", "Hand"]
                .iter()
                .any(|k| n.contains(k));
            if up { 1.0 } else { 0.0 }
        })
        .collect();
    let head_only: Vec<f32> = rig
        .names
        .iter()
        .map(|n| if n.contains("Head") { 1.0 } else { 0.0 })
        .collect();

    let mut app = Headless::new();
    let plain = fox.spawn(app.world_mut(), Transform::default(), clip("Walk"));
    let layered = fox.spawn(app.world_mut(), Transform::default(), clip("Walk"));
    {
        let mut a = app
            .world_mut()
            .get_mut::<Animator>(layered)
            .expect("an animator");
        a.0.layers.push(Layer {
            playback: ClipPlayback::new(clip("Survey"), LoopMode::Loop),
            weight: 1.0,
            mask: upper,
            kind: LayerKind::Override,
        });
        a.0.layers.push(Layer {
            playback: ClipPlayback::new(clip("Run"), LoopMode::Loop),
            weight: 0.5,
            mask: head_only,
            kind: LayerKind::Additive {
                reference_time: 0.0,
            },
        });
    }
    let joint = |name: &str| rig.names.iter().position(|n| n.contains(name)).unwrap_or(0);
    let (head, foot) = (joint("Head"), joint("LeftFoot02"));
    for half in 1..=8 {
        app.run_to(half as f32 * 0.5, 1.0 / 60.0);
        let world = app.world();
        let at = |e, j: usize| {
            world
                .get::<CharacterPose>(e)
                .and_then(|p| p.joint_world(j))
                .map(|m| tendon_core::glam::Vec3::from(m.translation))
                .unwrap_or_default()
        };
        println!(
            "t {:.1} s: head {:.2} from the plain walk's, hind foot {:.2}",
            half as f32 * 0.5,
            at(layered, head).distance(at(plain, head)),
            at(layered, foot).distance(at(plain, foot)),
        );
    }
}
