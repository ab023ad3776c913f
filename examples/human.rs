//! The `human` scene through the public API: a walking, skinned humanoid whose right
//! hand reaches for a circling target. Prints the hand's distance from its target and
//! where the feet are, twice a second.
//!
//! `cargo run --release -p tendon --example human`

use tendon::ecs::{CharacterPose, Headless, IkSolver, Skeleton, scenes};

fn main() {
    let mut app = Headless::new();
    scenes::spawn(app.world_mut(), "human", Some("walk")).expect("built-in scene");
    for half in 1..=8 {
        app.run_to(half as f32 * 0.5, 1.0 / 60.0);
        let world = app.world_mut();
        let (skeleton, pose, solver) = world
            .query::<(&Skeleton, &CharacterPose, &IkSolver)>()
            .single(world)
            .expect("one human");
        let tip = |name: &str| {
            let i = skeleton.names.iter().position(|n| n == name).unwrap_or(0);
            pose.joint_world(i)
                .unwrap_or_default()
                .transform_point3(skeleton.rig.bones[i].extent)
        };
        println!(
            "t {:.1} s: hand {:.2e} m from its target, left foot {:.3?}, right foot {:.3?}",
            half as f32 * 0.5,
            solver.report.max_residual,
            tip("foot_l").to_array(),
            tip("foot_r").to_array()
        );
    }
}
