//! Tendon inside a Bevy app made of Bevy's own crates: bevy_app, bevy_time (the clock)
//! and bevy_transform (one transform propagation per frame, Bevy's). The app spawns the
//! Fox from `assets/` running, and a human whose right hand reaches, by IK, for a target
//! that game code moves in `Update`. Prints where the fox's head and the human's hand
//! are, twice a second.
//!
//! `cargo run --release -p tendon --example bevy_app`

use std::path::Path;
use std::time::Duration;

use tendon::ecs::bevy_app::{App, Update};
use tendon::ecs::bevy_ecs::hierarchy::ChildOf;
use tendon::ecs::bevy_ecs::name::Name;
use tendon::ecs::bevy_ecs::prelude::*;
use tendon::ecs::bevy_time::{TimePlugin, TimeUpdateStrategy};
use tendon::ecs::bevy_transform::TransformPlugin;
use tendon::ecs::bevy_transform::components::Transform;
use tendon::ecs::{Clock, IkHandle, IkSolver, Skeleton, TendonPlugin, scenes};
use tendon_core::glam::Vec3;

/// Marks the IK target that game code moves.
#[derive(Component)]
pub struct GameTarget;

/// Game code: the hand target circles in front of the human's chest, two seconds a turn.
pub fn move_target(clock: Res<Clock>, mut targets: Query<&mut Transform, With<GameTarget>>) {
    let a = (clock.elapsed * std::f64::consts::PI) as f32;
    for mut t in &mut targets {
        t.translation = Vec3::new(-0.3 + 0.15 * a.cos(), 1.25 + 0.15 * a.sin(), 0.35);
    }
}

/// Spawns the example's characters into `world`: the glTF file at `fox` playing "Run",
/// and a human (no clip plays for it) whose hand follows a [`GameTarget`].
pub fn spawn(world: &mut World, fox: &Path) {
    tendon::load::spawn(world, fox.to_str().unwrap_or_default(), Some("Run"))
        .expect("the fox loads");
    let human = scenes::human(world, Vec3::new(2.0, 0.0, 0.0), false, false);
    let hand = world
        .get::<Skeleton>(human)
        .and_then(|s| s.names.iter().position(|n| n == "hand_r"))
        .unwrap_or(0) as u32;
    world.spawn((
        Name::new("game target"),
        GameTarget,
        Transform::default(),
        ChildOf(human),
        IkHandle {
            skeleton: human,
            bone: hand,
            enabled: true,
        },
    ));
}

/// The Bevy app: Bevy's time and transform plugins, Tendon's plugin, the game's system,
/// frames of `frame` each (a fixed step, so runs repeat exactly).
pub fn app(fox: &Path, frame: Duration) -> App {
    let mut app = App::new();
    app.add_plugins((TimePlugin, TransformPlugin, TendonPlugin))
        .insert_resource(TimeUpdateStrategy::ManualDuration(frame))
        .add_systems(Update, move_target);
    spawn(app.world_mut(), fox);
    app.finish();
    app.cleanup();
    app
}

fn main() {
    let fox = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/Fox.glb");
    let mut app = app(&fox, Duration::from_secs_f64(1.0 / 60.0));
    for frame in 0..=180 {
        app.update();
        if frame % 30 != 0 {
            continue;
        }
        let world = app.world_mut();
        let time = world.resource::<Clock>().elapsed;
        let head = world
            .query::<(
                &Name,
                &tendon::ecs::bevy_transform::components::GlobalTransform,
            )>()
            .iter(world)
            .find(|(n, _)| n.as_str().contains("Head"))
            .map(|(_, g)| g.translation());
        let residual = world
            .query::<&IkSolver>()
            .iter(world)
            .map(|s| s.report.max_residual)
            .fold(0.0, f32::max);
        println!(
            "t {time:.2} s: fox head at {:.1?}, human's hand {residual:.1e} m from the game's target",
            head.unwrap_or_default().to_array()
        );
    }
}
