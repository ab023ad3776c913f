//! Analytic IK in the world (`LimbIk`, `LookAt`): on a glTF character (Fox.glb) and a
//! Scotty3D skeleton (the built-in human) alike, after the player, ends on their target
//! entities, gazes through theirs, fading on and off without a pop, and bad joints warned
//! about once with the pose left as the player posed it.

use std::path::PathBuf;

use tendon_core::glam::{Affine3A, Vec3};
use tendon_ecs::bevy_ecs::prelude::*;
use tendon_ecs::bevy_transform::components::Transform;
use tendon_ecs::load::CharacterTemplate;
use tendon_ecs::{CharacterPose, Headless, IkBlend, JointRef, LimbIk, LookAt, Warnings};

fn fox() -> tendon_io::gltf::Asset {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/Fox.glb");
    tendon_io::gltf::load(&path).unwrap()
}

/// A Fox playing `Walk` at a place, turned, as a template instance.
fn fox_world() -> (Headless, Entity) {
    let template = CharacterTemplate::from_gltf(&fox(), "Fox.glb", 0).unwrap();
    let mut app = Headless::new();
    let place = Transform::from_xyz(30.0, 0.0, -20.0)
        .with_rotation(tendon_core::glam::Quat::from_rotation_y(0.6));
    let walk = template.asset.clip("Walk").unwrap();
    let fox = template.spawn(app.world_mut(), place, walk);
    (app, fox)
}

fn joint_world(app: &Headless, character: Entity, joint: usize) -> Affine3A {
    app.world()
        .get::<CharacterPose>(character)
        .unwrap()
        .joint_world(joint)
        .unwrap()
}

fn joint_index(app: &Headless, character: Entity, name: &str) -> usize {
    let c = app.world().get::<tendon_ecs::Character>(character).unwrap();
    c.0.rig.names.iter().position(|n| n == name).unwrap()
}

const FOX_LEG: [&str; 3] = ["b_LeftLeg01_015", "b_LeftLeg02_016", "b_LeftFoot01_017"];

#[test]
fn a_fox_paw_reaches_its_target_entity_every_tick() {
    let (mut app, fox) = fox_world();
    app.tick(0.0);
    let paw = joint_index(&app, fox, FOX_LEG[2]);
    let start = joint_world(&app, fox, paw).translation;
    let target = app
        .world_mut()
        .spawn(Transform::from_translation(
            Vec3::from(start) + Vec3::new(3.0, 8.0, 2.0),
        ))
        .id();
    let joints = FOX_LEG.map(JointRef::from);
    app.world_mut().spawn(LimbIk::new(fox, joints, target));
    let mut worst = 0.0f32;
    for k in 0..30 {
        // The target moves; the paw follows it, whatever the clip does.
        let at = Vec3::from(start) + Vec3::new(3.0 * (k as f32 * 0.2).cos(), 8.0, 2.0);
        app.world_mut()
            .get_mut::<Transform>(target)
            .unwrap()
            .translation = at;
        app.tick(1.0 / 30.0);
        let got = Vec3::from(joint_world(&app, fox, paw).translation);
        worst = worst.max(got.distance(at));
        let limb = app
            .world_mut()
            .query::<&LimbIk>()
            .single(app.world())
            .unwrap()
            .clone();
        assert!(limb.reached, "tick {k}");
    }
    println!("worst paw miss {worst:.2e}");
    // The Fox is ~100 units long: 1e-6 of its size (the job's 1e-5 m on a 1 m limb).
    assert!(worst < 1e-4, "the paw missed its target by {worst}");
    assert_eq!(app.world().resource::<Warnings>().count(), 0);
}

#[test]
fn the_human_skeletons_foot_and_gaze_reach_their_targets() {
    let mut app = Headless::new();
    tendon_ecs::scenes::spawn(app.world_mut(), "human", None).unwrap();
    let human = app
        .world_mut()
        .query_filtered::<Entity, With<tendon_ecs::Skeleton>>()
        .single(app.world())
        .unwrap();
    app.tick(0.0);
    let foot = joint_index(&app, human, "foot_l");
    let head = joint_index(&app, human, "head");
    let start = Vec3::from(joint_world(&app, human, foot).translation);
    let foot_target = app
        .world_mut()
        .spawn(Transform::from_translation(
            start + Vec3::new(0.05, 0.25, 0.2),
        ))
        .id();
    let eye_target = app
        .world_mut()
        .spawn(Transform::from_xyz(1.5, 1.2, 2.0))
        .id();
    let leg = ["thigh_l", "shin_l", "foot_l"].map(JointRef::from);
    app.world_mut().spawn(LimbIk::new(human, leg, foot_target));
    let neck = ["chest", "neck", "head"].map(JointRef::from).to_vec();
    let mut look = LookAt::new(human, neck, eye_target);
    look.offset = Vec3::new(0.0, 0.1, 0.08);
    app.world_mut().spawn(look);
    for _ in 0..10 {
        app.tick(1.0 / 30.0);
        let got = Vec3::from(joint_world(&app, human, foot).translation);
        let want = app
            .world()
            .get::<Transform>(foot_target)
            .unwrap()
            .translation;
        assert!(got.distance(want) < 1e-5, "foot at {got}, target {want}");
        let h = joint_world(&app, human, head);
        let eye = h.transform_point3(Vec3::new(0.0, 0.1, 0.08));
        let gaze = h.transform_vector3(Vec3::Z).normalize();
        let to = Vec3::new(1.5, 1.2, 2.0) - eye;
        let miss = (to - gaze * to.dot(gaze)).length();
        assert!(
            miss < 1e-5 && to.dot(gaze) > 0.0,
            "the gaze passes {miss} m from the target"
        );
    }
    assert_eq!(app.world().resource::<Warnings>().count(), 0);
}

/// The largest distance any joint of `character` moves between ticks over `ticks` ticks
/// of 1/60 s, calling `each` before every tick.
fn largest_step(
    app: &mut Headless,
    character: Entity,
    ticks: usize,
    mut each: impl FnMut(&mut Headless, usize),
) -> f32 {
    let joints = app
        .world()
        .get::<CharacterPose>(character)
        .unwrap()
        .model
        .len();
    let mut last: Vec<Vec3> = (0..joints)
        .map(|j| joint_world(app, character, j).translation.into())
        .collect();
    let mut worst = 0.0f32;
    for k in 0..ticks {
        each(app, k);
        app.tick(1.0 / 60.0);
        for (j, l) in last.iter_mut().enumerate() {
            let now: Vec3 = joint_world(app, character, j).translation.into();
            worst = worst.max(now.distance(*l));
            *l = now;
        }
    }
    worst
}

#[test]
fn turning_ik_on_and_off_fades_without_a_pop() {
    let steps: Vec<f32> = [0.0, 0.5]
        .into_iter()
        .map(|seconds| {
            let (mut app, fox) = fox_world();
            app.tick(0.0);
            let paw = joint_index(&app, fox, FOX_LEG[2]);
            let at =
                Vec3::from(joint_world(&app, fox, paw).translation) + Vec3::new(0.0, 20.0, 10.0);
            let target = app.world_mut().spawn(Transform::from_translation(at)).id();
            let mut limb = LimbIk::new(fox, FOX_LEG.map(JointRef::from), target);
            limb.blend = IkBlend::off(seconds);
            let ik = app.world_mut().spawn(limb).id();
            largest_step(&mut app, fox, 120, |app, k| {
                // On at tick 20, off at tick 80.
                let mut l = app.world_mut().get_mut::<LimbIk>(ik).unwrap();
                l.blend.enabled = (20..80).contains(&k);
            })
        })
        .collect();
    // The clip alone moves joints up to a few units a tick; a switch jumps the paw by
    // the 20-unit correction; a half-second fade spreads it over 30 ticks.
    let (mut app, fox) = fox_world();
    app.tick(0.0);
    let clip_alone = largest_step(&mut app, fox, 120, |_, _| {});
    println!(
        "largest step a tick: clip alone {clip_alone}, switched {}, faded {}",
        steps[0], steps[1]
    );
    assert!(
        steps[0] > clip_alone + 10.0,
        "an instant switch should jump: {steps:?} vs {clip_alone}"
    );
    assert!(
        steps[1] < clip_alone + 2.0,
        "a faded switch moved a joint {} in a tick (the clip alone {clip_alone})",
        steps[1]
    );
}

#[test]
fn joints_that_do_not_fit_warn_once_and_leave_the_pose() {
    let (mut plain, fox) = fox_world();
    let (mut app, fox2) = fox_world();
    let target = app
        .world_mut()
        .spawn(Transform::from_xyz(0.0, 50.0, 0.0))
        .id();
    let bad = [
        ["b_LeftLeg01_015", "no such joint", "b_LeftFoot01_017"].map(JointRef::from),
        // Not a chain: the foot is not below the other leg's knee.
        ["b_LeftLeg01_015", "b_RightLeg02_020", "b_LeftFoot01_017"].map(JointRef::from),
        [JointRef::Index(0), JointRef::Index(1), JointRef::Index(999)],
    ];
    for joints in bad {
        app.world_mut().spawn(LimbIk::new(fox2, joints, target));
    }
    let mut nan = LimbIk::new(fox2, FOX_LEG.map(JointRef::from), target);
    nan.mid_axis = Vec3::NAN;
    app.world_mut().spawn(nan);
    for _ in 0..5 {
        plain.tick(1.0 / 30.0);
        app.tick(1.0 / 30.0);
    }
    let a = plain.world().get::<CharacterPose>(fox).unwrap();
    let b = app.world().get::<CharacterPose>(fox2).unwrap();
    assert_eq!(a.model, b.model, "the pose must be the player's");
    let warnings = app.world().resource::<Warnings>();
    assert_eq!(warnings.count(), 4, "one warning each");
}

/// A quad of `half` about `centre` facing `normal`, as a fixed collider entity.
fn ground(app: &mut Headless, centre: Vec3, normal: Vec3, half: f32) {
    let n = normal.normalize();
    let a = n.any_orthonormal_vector();
    let b = n.cross(a);
    let p: Vec<Vec3> = [(-1.0f32, -1.0f32), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .map(|(u, v)| centre + (a * u + b * v) * half)
        .to_vec();
    app.world_mut()
        .spawn(tendon_ecs::Collider::fixed(&p, &[0, 1, 2, 0, 2, 3]).unwrap());
}

/// Every grounded foot stands where its contact says, never below the ground by more
/// than `slack`; returns how many were grounded.
fn check_feet(app: &Headless, character: Entity, feet: &[&str], slack: f32) -> usize {
    let placement = app
        .world()
        .get::<tendon_ecs::FootPlacement>(character)
        .unwrap();
    let pose = app.world().get::<CharacterPose>(character).unwrap();
    assert_eq!(placement.contacts.len(), feet.len());
    let mut grounded = 0;
    for (name, c) in feet.iter().zip(&placement.contacts) {
        if !c.grounded {
            continue;
        }
        grounded += 1;
        let j = joint_index(app, character, name);
        let ankle = Vec3::from(pose.joint_world(j).unwrap().translation);
        let sent = pose.world.transform_point3(c.target);
        assert!(c.reached, "{name}: {c:?}");
        assert!(
            ankle.distance(sent) < slack,
            "{name} at {ankle}, sent to {sent}"
        );
        let above = (ankle - c.ground).dot(c.normal);
        assert!(above > -slack, "{name} is {above} under the ground");
    }
    grounded
}

#[test]
fn the_human_stands_on_a_slope_and_a_step_with_its_pelvis_lowered() {
    let mut app = Headless::new();
    tendon_ecs::scenes::spawn(app.world_mut(), "human", None).unwrap();
    let human = app
        .world_mut()
        .query_filtered::<Entity, With<tendon_ecs::Skeleton>>()
        .single(app.world())
        .unwrap();
    // A slope rising 12° towards +z under the left foot, a 0.12 m hole under the right.
    ground(
        &mut app,
        Vec3::new(2.02, 0.0, 0.0),
        Vec3::new(0.0, 1.0, -0.21),
        2.0,
    );
    ground(&mut app, Vec3::new(-2.02, -0.12, 0.0), Vec3::Y, 2.0);
    let feet = ["foot_l", "foot_r"];
    app.world_mut()
        .entity_mut(human)
        .insert(tendon_ecs::FootPlacement::new(
            feet.iter().map(|&f| JointRef::from(f)).collect(),
            1.8,
        ));
    app.tick(0.0);
    let spine = joint_index(&app, human, "spine");
    let mut lowest = f32::INFINITY;
    for _ in 0..30 {
        app.tick(1.0 / 30.0);
        assert_eq!(check_feet(&app, human, &feet, 1e-4), 2);
        lowest = lowest.min(joint_world(&app, human, spine).translation.y);
    }
    // The spine's base starts 1 m up; the hole takes the pelvis down with it.
    assert!(lowest < 0.95, "the pelvis was never lowered: {lowest}");
    assert_eq!(app.world().resource::<Warnings>().count(), 0);
}

#[test]
fn a_fox_stands_on_uneven_ground_on_four_paws() {
    let (mut app, fox) = fox_world();
    // Ground tilted 10° about x and z, the fox's back paws on a ledge 6 units up.
    ground(
        &mut app,
        Vec3::new(30.0, 0.0, -20.0),
        Vec3::new(0.17, 1.0, -0.17),
        200.0,
    );
    let paws = [
        "b_LeftFoot01_017",
        "b_RightFoot01_021",
        "b_LeftHand_011",
        "b_RightHand_08",
    ];
    app.world_mut()
        .entity_mut(fox)
        .insert(tendon_ecs::FootPlacement::new(
            paws.iter().map(|&f| JointRef::from(f)).collect(),
            100.0,
        ));
    for _ in 0..30 {
        app.tick(1.0 / 30.0);
        assert_eq!(check_feet(&app, fox, &paws, 1e-3), 4);
    }
    assert_eq!(app.world().resource::<Warnings>().count(), 0);
}

#[test]
fn the_terrain_walker_climbs_with_feet_on_the_ground_and_eyes_on_the_target() {
    let mut app = Headless::new();
    tendon_ecs::scenes::spawn(app.world_mut(), "terrain", None).unwrap();
    let human = app
        .world_mut()
        .query_filtered::<Entity, With<tendon_ecs::Skeleton>>()
        .single(app.world())
        .unwrap();
    let feet = ["foot_l", "foot_r"];
    let (mut grounded, mut looked, mut ticks) = (0, 0, 0);
    for _ in 0..330 {
        app.tick(1.0 / 30.0);
        grounded += check_feet(&app, human, &feet, 1e-3);
        let look = app
            .world_mut()
            .query::<&LookAt>()
            .single(app.world())
            .unwrap();
        looked += usize::from(look.reached);
        ticks += 1;
    }
    // Both feet found ground every tick, and the gaze its target.
    assert_eq!(grounded, 2 * ticks);
    assert_eq!(looked, ticks);
    // He ends on the top landing: 4 m of 8° slope and five 0.14 m steps up.
    let summit = 4.0 * 8f32.to_radians().tan() + 5.0 * 0.14;
    let y = app.world().get::<Transform>(human).unwrap().translation.y;
    assert!(
        (y - summit).abs() < 0.02,
        "he ends {y} m up, the top is {summit}"
    );
    assert_eq!(app.world().resource::<Warnings>().count(), 0);
}
