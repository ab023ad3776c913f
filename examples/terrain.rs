//! Feet on uneven ground: the Fox from `assets/` running over rolling hills, its body
//! carried on the ground under it (`GroundFollow`) and its four paws planted on the
//! slopes (`FootPlacement`: a ray per paw against the ground's BVH, the pelvis lowered
//! so the lowest paw reaches, a two-bone solve per leg, each paw turned to the slope).
//! Every half second it prints where the Fox is, how far its hips were lowered and
//! each paw's contact; at the end, the time a tick took.
//!
//! `cargo run --release -p tendon --example terrain`

use std::path::Path;

use tendon::ecs::bevy_transform::components::Transform;
use tendon::ecs::load::CharacterTemplate;
use tendon::ecs::{Character, Collider, FootPlacement, GroundFollow, Headless, JointRef};
use tendon_core::glam::{Vec2, Vec3};

/// The hills: up to ±20 units (a Fox stands about 70 high), a bump every few strides.
fn hills(x: f32, z: f32) -> f32 {
    14.0 * (x * 0.011).sin() * (z * 0.009).cos() + 6.0 * (z * 0.023 + 1.0).sin()
}

fn main() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/Fox.glb");
    let asset = tendon::io::gltf::load(&path).expect("assets/Fox.glb loads");
    let template = CharacterTemplate::from_gltf(&asset, "Fox.glb", 0).expect("a skin");
    let run = template.asset.clip("Run").expect("Run");

    let mut app = Headless::new();
    let (ground, indices) = tendon_core::shapes::height_grid(
        Vec2::new(-200.0, -300.0),
        Vec2::new(400.0, 2100.0),
        128,
        hills,
    );
    let collider = Collider::fixed(&ground, &indices).expect("the hills make a collider");
    app.world_mut().spawn(collider);

    let start = Vec3::new(120.0, hills(120.0, 0.0), 0.0);
    let fox = template.spawn(app.world_mut(), Transform::from_translation(start), run);
    let paws = [
        "b_LeftFoot01_017",
        "b_RightFoot01_021",
        "b_LeftHand_011",
        "b_RightHand_08",
    ];
    app.world_mut().entity_mut(fox).insert((
        GroundFollow::new(20.0, 0.05),
        FootPlacement::new(paws.iter().map(|&p| JointRef::from(p)).collect(), 70.0),
    ));

    let dt = 1.0 / 60.0;
    // The Run clip runs in place at about 3.5 m/s; Fox units are centimetres.
    let speed = 350.0;
    let started = std::time::Instant::now();
    let ticks = 5 * 60;
    for tick in 1..=ticks {
        if let Some(mut at) = app.world_mut().get_mut::<Transform>(fox) {
            at.translation.z += speed * dt;
        }
        app.tick(dt);
        if tick % 30 != 0 {
            continue;
        }
        let world = app.world();
        let (Some(at), Some(feet)) = (world.get::<Transform>(fox), world.get::<FootPlacement>(fox))
        else {
            continue;
        };
        let contacts: Vec<String> = feet
            .contacts
            .iter()
            .map(|c| {
                if c.grounded {
                    format!("{:6.1}{}", c.ground.y, if c.reached { " " } else { "!" })
                } else {
                    "   air ".to_owned()
                }
            })
            .collect();
        println!(
            "t {:4.1} s: z {:6.0}, body at {:6.1} (ground {:6.1}), hips lowered {:4.1}; paws on ground at {}",
            tick as f32 * dt,
            at.translation.z,
            at.translation.y,
            hills(at.translation.x, at.translation.z),
            feet.pelvis_drop,
            contacts.join(" ")
        );
    }
    let per_tick = started.elapsed().as_secs_f64() * 1e3 / f64::from(ticks);
    let joints = app
        .world()
        .get::<Character>(fox)
        .map_or(0, |c| c.0.rig.len());
    println!(
        "{ticks} ticks of one Fox ({joints} joints, four paws placed): {per_tick:.3} ms per tick (`!`: a paw that could not reach)"
    );
}
