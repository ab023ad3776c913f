//! A character driven by game code through its state machine: the Fox from `assets/`
//! with `assets/Fox.states.json` (idle, a walk/run blend on `speed`, a survey on a
//! trigger) follows a square path. Each tick the code sets `speed` from how far the next
//! corner is, turns the Fox towards it, fires `survey` at a corner, and moves it by the
//! speed (the Fox's clips are in place). It prints every state the machine enters and
//! every footstep (markers added from code: the file has none) it crosses.
//!
//! `cargo run --release -p tendon --example controller`

use std::path::Path;
use std::sync::Arc;

use tendon::ecs::bevy_ecs::message::Messages;
use tendon::ecs::bevy_transform::components::Transform;
use tendon::ecs::load::CharacterTemplate;
use tendon::ecs::{AnimationEvent, Headless, StateChanged, StateMachine};
use tendon_core::animation::Marker;
use tendon_core::glam::{Quat, Vec3};

/// Fox units are centimetres; the blend's `speed` 1 is the walk, 3 the run.
const UNITS_PER_SPEED: f32 = 60.0;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets");
    let asset = tendon::io::gltf::load(&root.join("Fox.glb")).expect("assets/Fox.glb loads");
    let mut template = CharacterTemplate::from_gltf(&asset, "Fox.glb", 0).expect("a skin");
    // Footsteps at fixed fractions of the walk's and the run's cycles.
    let mut shared = (*template.asset).clone();
    for name in ["Walk", "Run"] {
        let clip = shared.clip(name).expect("the Fox walks and runs");
        let d = shared.clips[clip].duration();
        shared.markers[clip] = [("front left", 0.0), ("front right", 0.5)]
            .into_iter()
            .map(|(name, f)| Marker {
                name: name.into(),
                time: f * d,
            })
            .collect();
    }
    template.asset = Arc::new(shared);
    let names: Vec<&str> = template.asset.clips.iter().map(|c| c.name()).collect();
    let text = std::fs::read_to_string(root.join("Fox.states.json")).expect("the machine");
    let machine = tendon::io::states::parse(&text, &names).unwrap_or_else(|e| panic!("{e}"));

    let mut app = Headless::new();
    let fox = template.spawn(app.world_mut(), Transform::default(), 0);
    app.world_mut()
        .entity_mut(fox)
        .insert(StateMachine::new(Arc::new(machine)));

    let corners = [
        Vec3::new(0.0, 0.0, 400.0),
        Vec3::new(400.0, 0.0, 400.0),
        Vec3::new(400.0, 0.0, 0.0),
        Vec3::ZERO,
    ];
    let dt = 1.0 / 60.0;
    let (mut next, mut speed, mut surveyed) = (0, 0.0f32, false);
    for tick in 0..(30 * 60) {
        let t = tick as f32 * dt;
        let at = app
            .world()
            .get::<Transform>(fox)
            .expect("a transform")
            .translation;
        let to = corners[next.min(corners.len() - 1)] - at;
        let far = to.length();
        // A second standing, then run while the corner is far, slow to a walk near it.
        let wanted = if t < 1.0 || next >= corners.len() {
            0.0
        } else if far > 150.0 {
            3.0
        } else {
            1.0
        };
        // Speed changes at most 2 a second (no pops in the parameter).
        speed += (wanted - speed).clamp(-2.0 * dt, 2.0 * dt);
        {
            let world = app.world_mut();
            let mut m = world.get_mut::<StateMachine>(fox).expect("a machine");
            m.set("speed", speed).expect("speed is declared");
            if next == 2 && !surveyed && far < 60.0 {
                // A look around at the second corner.
                m.trigger("survey").expect("survey is declared");
                surveyed = true;
            }
        }
        app.tick(dt);
        let moving = app
            .world()
            .get::<StateMachine>(fox)
            .map(|m| m.state() == "move");
        if let (Some(true), Some(mut tr)) = (moving, app.world_mut().get_mut::<Transform>(fox)) {
            // Turn towards the corner (at most 3 rad/s), move by the speed.
            let heading = to.x.atan2(to.z);
            let (yaw, ..) = tr.rotation.to_euler(tendon_core::glam::EulerRot::YXZ);
            let turn = (heading - yaw + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU)
                - std::f32::consts::PI;
            let yaw = yaw + turn.clamp(-3.0 * dt, 3.0 * dt);
            let facing = Quat::from_rotation_y(yaw);
            let step = (speed * UNITS_PER_SPEED * dt).min(far);
            tr.rotation = facing;
            tr.translation += facing * Vec3::Z * step;
            if far < 20.0 && next < corners.len() {
                println!("t {:5.2} s: corner {} reached", t + dt, next + 1);
                next += 1;
            }
        }
        let world = app.world_mut();
        let changes: Vec<StateChanged> = world
            .resource_mut::<Messages<StateChanged>>()
            .drain()
            .collect();
        for c in changes {
            println!(
                "t {:5.2} s: {} -> {} (speed {speed:.2})",
                c.time, c.from, c.to
            );
        }
        let steps: Vec<AnimationEvent> = world
            .resource_mut::<Messages<AnimationEvent>>()
            .drain()
            .collect();
        for e in steps {
            println!("t {:5.2} s:   footstep {} ({})", t + dt, e.marker, e.clip);
        }
        if next >= corners.len() && speed == 0.0 && t > 2.0 {
            let m = world.get::<StateMachine>(fox).expect("a machine");
            println!("t {:5.2} s: home, {}", t + dt, m.state());
            break;
        }
    }
}
