//! Locomotion with the animation player: the Fox from `assets/` on a 1D blend space
//! (Walk at 1.2 m/s, Run at 3.5 m/s) whose parameter follows a speed that ramps up and
//! down, its feet kept in step by the shared phase; footstep markers (added from code:
//! the file has none) printed as `AnimationEvent`s with their times. Fox's clips are in
//! place, so game code moves the entity by the speed (a clip with travel would use
//! `AnimationPlayer::root_motion` instead).
//!
//! `cargo run --release -p tendon --example locomotion`

use std::path::Path;
use std::sync::Arc;

use tendon::ecs::bevy_ecs::message::Messages;
use tendon::ecs::bevy_transform::components::Transform;
use tendon::ecs::load::CharacterTemplate;
use tendon::ecs::{AnimationEvent, Animator, Character, Headless};
use tendon_core::animation::Marker;
use tendon_core::glam::Vec3;

fn main() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/Fox.glb");
    let asset = tendon::io::gltf::load(&path).expect("assets/Fox.glb loads");
    let mut template = CharacterTemplate::from_gltf(&asset, "Fox.glb", 0).expect("a skin");
    let (walk, run) = (
        template.asset.clip("Walk").expect("Walk"),
        template.asset.clip("Run").expect("Run"),
    );
    // Footsteps at fixed fractions of each cycle.
    let mut shared = (*template.asset).clone();
    for clip in [walk, run] {
        let d = shared.clips[clip].duration();
        shared.markers[clip] = [
            ("front left", 0.0),
            ("back right", 0.25),
            ("front right", 0.5),
            ("back left", 0.75),
        ]
        .into_iter()
        .map(|(name, f)| Marker {
            name: name.into(),
            time: f * d,
        })
        .collect();
    }
    template.asset = Arc::new(shared);

    let mut app = Headless::new();
    let fox = template.spawn(app.world_mut(), Transform::default(), walk);
    app.world_mut()
        .get_mut::<Animator>(fox)
        .expect("an animator")
        .0
        .play_blend_space(&[(walk, 1.2), (run, 3.5)], 1.2);
    let dt = 1.0 / 60.0;
    let mut travelled = 0.0;
    for tick in 0..(6 * 60) {
        let t = tick as f32 * dt;
        // Up to a run and back down over six seconds.
        let speed = 1.2 + 2.3 * (std::f32::consts::PI * t / 6.0).sin();
        app.world_mut()
            .get_mut::<Animator>(fox)
            .expect("an animator")
            .0
            .set_blend_parameter(speed);
        app.tick(dt);
        // Fox units are centimetres: move it forward by the speed.
        let step = speed * dt;
        travelled += step;
        if let Some(mut at) = app.world_mut().get_mut::<Transform>(fox) {
            at.translation += Vec3::Z * step * 100.0;
        }
        let events: Vec<AnimationEvent> = app
            .world_mut()
            .resource_mut::<Messages<AnimationEvent>>()
            .drain()
            .collect();
        for e in events {
            println!(
                "t {:.2} s, speed {speed:.2} m/s: {} ({} at {:.2} s)",
                t + dt,
                e.marker,
                e.clip,
                e.time
            );
        }
    }
    let world = app.world_mut();
    let character = world.get::<Character>(fox).expect("a character");
    println!(
        "{}: {} joints, {} clips shared; {travelled:.1} m travelled",
        template.name,
        character.0.rig.len(),
        character.0.clips.len()
    );
}
