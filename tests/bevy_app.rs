//! `examples/bevy_app.rs`: Tendon in an app of Bevy's own crates gives, frame by frame,
//! the same world as Tendon's headless runner at the same times, with one transform
//! propagation (Bevy's) and the clock driven by bevy_time.

#[path = "../examples/bevy_app.rs"]
#[allow(dead_code)]
mod example;

use std::path::PathBuf;
use std::time::Duration;

use tendon::ecs::bevy_app::Update;
use tendon::ecs::bevy_time::Time;
use tendon::ecs::{Clock, Headless, IkSolver, OwnPropagation, snapshot};

#[test]
fn the_bevy_app_matches_headless_frame_by_frame() {
    let fox = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/Fox.glb");
    let mut bevy = example::app(&fox, Duration::from_secs_f64(1.0 / 60.0));
    assert_eq!(
        bevy.world().resource::<OwnPropagation>(),
        &OwnPropagation(false),
        "Bevy's TransformPlugin propagates; Tendon adds no second propagation"
    );

    let mut headless = Headless::new();
    example::spawn(headless.world_mut(), &fox);
    headless.app.add_systems(Update, example::move_target);
    assert_eq!(
        headless.world().resource::<OwnPropagation>(),
        &OwnPropagation(true)
    );

    let mut first = None;
    let mut moved = 0.0f32;
    for frame in 0..90 {
        bevy.update();
        // bevy_time's first frame has no delta; then each frame is its fixed step.
        let dt = bevy.world().resource::<Time>().delta_secs_f64();
        // (a `Duration` of whole nanoseconds: 1/60 s within 1 ns.)
        let want = if frame == 0 { 0.0 } else { 1.0 / 60.0 };
        assert!((dt - want).abs() < 1e-9, "frame {frame}: {dt}");
        headless.tick(dt);
        let got = snapshot(bevy.world_mut());
        let want = snapshot(headless.world_mut());
        assert_eq!(
            bevy.world().resource::<Clock>(),
            headless.world().resource::<Clock>(),
            "frame {frame}"
        );
        assert_eq!(
            got, want,
            "frame {frame}: the Bevy app and Headless disagree"
        );
        let fox = &got
            .skeletons
            .iter()
            .find(|s| s.name != "human")
            .unwrap()
            .joints;
        let start = first.get_or_insert_with(|| fox.clone());
        for (a, b) in fox.iter().zip(start.iter()) {
            moved = moved.max((a.world[13] - b.world[13]).abs());
        }
        // The hand keeps up with the target game code moves.
        let world = bevy.world_mut();
        let residual = world
            .query::<&IkSolver>()
            .iter(world)
            .map(|s| s.report.max_residual)
            .fold(0.0, f32::max);
        assert!(residual < 1e-3, "frame {frame}: residual {residual}");
    }
    assert!(
        moved > 1.0,
        "the fox runs (joints rise and fall by {moved})"
    );
}
