//! A Scotty3D skeleton played by an animator: its clips (built-in `SkeletonClips` and
//! js3d bone tracks) become player clips that give the bone model's own numbers, blend,
//! cross-fade and still feed IK.

#[path = "support/named.rs"]
mod named;
use named::named;

#[path = "support/shared.rs"]
mod shared;

use tendon::core::animation::FadeCurve;
use tendon::core::glam::Affine3A;
use tendon::core::skeleton::pose_rotation;
use tendon::ecs::bevy_ecs::prelude::*;
use tendon::ecs::bevy_transform::components::Transform;
use tendon::ecs::{
    Character, CharacterPose, ClockBlend, FollowClock, Headless, IkHandle, Skeleton,
    play_skeleton_clips, scenes,
};

const TICK: f32 = 1.0 / 60.0;

/// The human scene playing `clip`, without its IK handle when `ik` is false; with
/// `blend`, its skeleton is played by an animator following the clock with those
/// weights.
fn human(clip: &str, ik: bool, blend: Option<ClockBlend>) -> (Headless, Entity) {
    let mut app = Headless::new();
    let w = app.world_mut();
    scenes::spawn(w, "human", Some(clip)).unwrap();
    let body = named(w, "human");
    if !ik {
        let handles: Vec<Entity> = w
            .query_filtered::<Entity, With<IkHandle>>()
            .iter(w)
            .collect();
        for h in handles {
            w.entity_mut(h).remove::<IkHandle>();
        }
    }
    if let Some(blend) = blend {
        let asset = play_skeleton_clips(w, body).expect("a skeleton");
        let names: Vec<&str> = asset.clips.iter().map(|c| c.name()).collect();
        assert_eq!(names, ["walk", "idle"]);
        w.entity_mut(body).insert((FollowClock, blend));
    }
    (app, body)
}

fn models(app: &mut Headless, body: Entity) -> Vec<Affine3A> {
    app.world_mut()
        .get::<CharacterPose>(body)
        .unwrap()
        .model
        .clone()
}

/// The largest distance between two poses' joints, and the largest difference of their
/// rotation (and scale) columns: both poses must name the same joints.
fn max_distance(a: &[Affine3A], b: &[Affine3A]) -> f32 {
    assert_eq!(a.len(), b.len(), "the two poses have different joints");
    a.iter()
        .zip(b)
        .map(|(a, b)| (a.translation - b.translation).length())
        .fold(0.0, f32::max)
}

fn max_turn(a: &[Affine3A], b: &[Affine3A]) -> f32 {
    assert_eq!(a.len(), b.len(), "the two poses have different joints");
    a.iter()
        .zip(b)
        .map(|(a, b)| {
            let d = a.matrix3 - b.matrix3;
            [d.x_axis, d.y_axis, d.z_axis]
                .iter()
                .map(|c| c.abs().max_element())
                .fold(0.0, f32::max)
        })
        .fold(0.0, f32::max)
}

#[test]
fn a_played_skeleton_clip_poses_the_bones_as_the_clip_does() {
    let (walk, idle) = (0, 1);
    let (mut baked, body) = human("walk", false, None);
    let (mut played, pbody) = human("walk", false, Some(ClockBlend::Fixed(vec![(walk, 1.0)])));
    let (mut baked_idle, ibody) = human("idle", false, None);
    let (mut played_idle, pibody) =
        human("walk", false, Some(ClockBlend::Fixed(vec![(idle, 1.0)])));
    for t in [0.1, 0.45, 0.8, 1.3, 2.75] {
        baked.run_to(t, TICK);
        played.run_to(t, TICK);
        baked_idle.run_to(t, TICK);
        played_idle.run_to(t, TICK);
        // The baked playback curves and the exact splines agree to float rounding.
        let d = max_distance(&models(&mut baked, body), &models(&mut played, pbody));
        let di = max_distance(
            &models(&mut baked_idle, ibody),
            &models(&mut played_idle, pibody),
        );
        let r = max_turn(&models(&mut baked, body), &models(&mut played, pbody));
        let ri = max_turn(
            &models(&mut baked_idle, ibody),
            &models(&mut played_idle, pibody),
        );
        println!("t {t}: walk {d:.2e} m, idle {di:.2e} m; rotations {r:.2e}, {ri:.2e}");
        // docs/ecs.md: the baked clips differ by under 2e-7 m.
        assert!(d < 2e-7 && di < 2e-7, "t {t}: walk {d}, idle {di}");
        assert!(
            r < 5e-7 && ri < 5e-7,
            "t {t}: rotations walk {r}, idle {ri}"
        );
        // The bones show the played pose: their angles give its rotations.
        let w = played.world_mut();
        let s = w.get::<Skeleton>(pbody).unwrap();
        let pose = w.get::<CharacterPose>(pbody).unwrap();
        for (b, l) in s.rig.bones.iter().zip(&pose.local) {
            let q = pose_rotation(&b.rotation_axes(), b.pose);
            assert!(
                q.dot(l.rotation).abs() > 1.0 - 1e-6,
                "{} vs {}",
                q,
                l.rotation
            );
        }
    }
    // The walk really differs from the idle, so the comparison above means something.
    assert!(
        max_distance(
            &models(&mut played, pbody),
            &models(&mut played_idle, pibody)
        ) > 0.05
    );
}

#[test]
fn a_skeleton_cross_fades_from_walk_to_idle_without_a_jump() {
    let fade = ClockBlend::Fade {
        from: 0,
        to: 1,
        at: 0.5,
        seconds: 0.5,
        curve: FadeCurve::Smoothstep,
    };
    let (mut a, ab) = human("walk", false, Some(ClockBlend::Fixed(vec![(0, 1.0)])));
    let (mut b, bb) = human("walk", false, Some(ClockBlend::Fixed(vec![(1, 1.0)])));
    let (mut f, fb) = human("walk", false, Some(fade));
    let mut last: Option<[Vec<Affine3A>; 3]> = None;
    let mut worst = 0.0f32;
    for tick in 1..=90 {
        let t = tick as f32 * TICK;
        for app in [&mut a, &mut b, &mut f] {
            app.run_to(t, TICK);
        }
        let (pa, pb, pf) = (models(&mut a, ab), models(&mut b, bb), models(&mut f, fb));
        if t < 0.5 - 1e-4 {
            assert_eq!(pf, pa, "t {t}: before the fade it is the walk");
        }
        if t > 1.0 + 1e-4 {
            assert_eq!(pf, pb, "t {t}: after the fade it is the idle");
        }
        if let Some([la, lb, lf]) = &last {
            // A tick's step of the fade is bounded by the clips' own steps and by how far
            // apart they are times the weight's change (smoothstep: at most 1.5 × dt / 0.5).
            let own = max_distance(la, &pa).max(max_distance(lb, &pb));
            let apart = max_distance(&pa, &pb);
            let step = max_distance(lf, &pf);
            let bound = own + apart * 1.5 * TICK / 0.5;
            worst = worst.max(step / bound);
            assert!(
                step <= bound * 1.25 + 1e-5,
                "t {t}: step {step} over {bound}"
            );
        }
        last = Some([pa, pb, pf]);
    }
    println!("worst step / bound {worst:.3}");
}

fn placed(app: &mut Headless, body: Entity) -> Transform {
    *app.world_mut().get::<Transform>(body).unwrap()
}

#[test]
fn a_played_human_walks_by_root_motion_where_his_track_walked_him() {
    let (mut baked, body) = human("walk", false, None);
    let (mut played, pbody) = human("walk", false, Some(ClockBlend::Fixed(vec![(0, 1.0)])));
    let root = played
        .world_mut()
        .get::<tendon::ecs::Animator>(pbody)
        .unwrap()
        .0
        .root_motion
        .expect("the walk's track became root motion");
    assert_eq!(root.joint, 0);
    for t in [0.1, 0.45, 1.0, 1.3, 2.75, 5.0] {
        baked.run_to(t, TICK);
        played.run_to(t, TICK);
        let (b, p) = (placed(&mut baked, body), placed(&mut played, pbody));
        // Where the track put him (on, past its one cycle), the animator moved him.
        let z = scenes::WALK_SPEED * t;
        assert!((b.translation.z - z).abs() < 1e-4, "t {t}: baked {b:?}");
        assert!(
            (p.translation - b.translation).length() < 1e-4,
            "t {t}: played {p:?}, baked {b:?}"
        );
        // And his joints are where they were in the world.
        let world = |app: &mut Headless, e: Entity, at: Transform| -> Vec<Affine3A> {
            let m = at.compute_affine();
            models(app, e).into_iter().map(|j| m * j).collect()
        };
        let d = max_distance(&world(&mut baked, body, b), &world(&mut played, pbody, p));
        assert!(d < 1e-4, "t {t}: joints {d} m apart");
    }
}

#[test]
fn a_skeleton_whose_entity_also_turns_or_offsets_keeps_its_walk_on_its_transform() {
    use tendon::core::glam::{Quat, Vec3};
    use tendon::core::spline::{Interpolation, QuatInterpolation, QuatSpline, Spline};
    use tendon::ecs::{Channel, SplineTrack, TrackTarget};
    // A quarter turn over two seconds on the body itself; a base offset rising 10 cm.
    let turn = QuatSpline::from_knots(
        QuatInterpolation::Slerp,
        &[(0.0, Quat::IDENTITY), (2.0, Quat::from_rotation_y(1.5))],
    )
    .unwrap();
    let rise = Spline::from_knots(
        Interpolation::Linear,
        &[(0.0, Vec3::ZERO), (2.0, Vec3::new(0.0, 0.1, 0.0))],
    )
    .unwrap();
    let extras = [
        (Channel::Rotation(turn), TrackTarget::Rotation),
        (Channel::Vector(rise), TrackTarget::BaseOffset),
    ];
    for (channel, target) in extras {
        let mut app = Headless::new();
        let w = app.world_mut();
        scenes::spawn(w, "human", Some("walk")).unwrap();
        let body = named(w, "human");
        w.spawn(SplineTrack::new(channel, target).on(body));
        play_skeleton_clips(w, body).unwrap();
        w.entity_mut(body)
            .insert((FollowClock, ClockBlend::Fixed(vec![(0, 1.0)])));
        let animator = &w.get::<tendon::ecs::Animator>(body).unwrap().0;
        assert!(animator.root_motion.is_none(), "{target:?}: no root motion");
        // The walk track still places him, in the axes it was keyed in.
        app.run_to(1.5, TICK);
        let at = placed(&mut app, body).translation;
        let z = scenes::WALK_SPEED * 1.5;
        assert!(
            (at - Vec3::new(0.0, 0.0, z)).length() < 1e-4,
            "{target:?}: {at}"
        );
    }
}

#[test]
fn fading_the_walking_human_to_idle_brings_him_to_a_stop() {
    let fade = ClockBlend::Fade {
        from: 0,
        to: 1,
        at: 0.5,
        seconds: 0.5,
        curve: FadeCurve::Linear,
    };
    let (mut app, body) = human("walk", false, Some(fade));
    let mut last = placed(&mut app, body).translation;
    let mut steps = Vec::new();
    for tick in 1..=90 {
        app.run_to(tick as f32 * TICK, TICK);
        let now = placed(&mut app, body).translation;
        steps.push((now - last).length());
        last = now;
    }
    let full = scenes::WALK_SPEED * TICK;
    // Walking at his speed before the fade (ticks to 0.5 s), slowing through it, still
    // after it (from 1 s).
    for (k, &s) in steps.iter().enumerate() {
        let t = (k + 1) as f32 * TICK;
        if t < 0.5 - 1e-4 {
            assert!((s - full).abs() < 1e-5, "t {t}: step {s}, walking {full}");
        } else if t > 1.0 + 1e-4 {
            assert!(s == 0.0, "t {t}: still moving by {s}");
        } else {
            assert!(s <= full + 1e-5, "t {t}: step {s}");
        }
    }
    let mid = steps[44]; // t = 0.75 s: half faded
    assert!(
        (mid - 0.5 * full).abs() < 0.05 * full,
        "half-way step {mid} of {full}"
    );
}

#[test]
fn ik_still_pulls_the_hand_on_the_played_pose() {
    let (mut app, body) = human(
        "walk",
        true,
        Some(ClockBlend::Fixed(vec![(0, 0.5), (1, 0.5)])),
    );
    let target = named(app.world_mut(), "hand target");
    for t in [0.5, 1.3, 2.9] {
        app.run_to(t, TICK);
        let w = app.world_mut();
        let goal = w
            .get::<tendon::ecs::bevy_transform::components::GlobalTransform>(target)
            .unwrap()
            .translation();
        let s = w.get::<Skeleton>(body).unwrap();
        let hand = s.names.iter().position(|n| n == "hand_r").unwrap();
        let extent = s.rig.bones[hand].extent;
        let pose = w.get::<CharacterPose>(body).unwrap();
        let tip = pose.joint_world(hand).unwrap().transform_point3(extent);
        assert!(
            (tip - goal).length() < 1e-3,
            "t {t}: tip {tip} target {goal}"
        );
    }
}

#[test]
fn an_edit_of_a_played_bone_rebuilds_its_clips() {
    let (mut app, body) = human("walk", false, Some(ClockBlend::Fixed(vec![(0, 1.0)])));
    app.run_to(0.3, TICK);
    let before = app.world_mut().get::<Character>(body).unwrap().0.clone();
    app.run_to(0.4, TICK);
    assert!(std::sync::Arc::ptr_eq(
        &before,
        &app.world_mut().get::<Character>(body).unwrap().0
    ));
    // Roll the left thigh: its clip rotations turn about its new axes.
    let w = app.world_mut();
    let thigh = {
        let mut s = w.get_mut::<Skeleton>(body).unwrap();
        let i = s.names.iter().position(|n| n == "thigh_l").unwrap();
        s.rig.bones[i].roll = 30.0;
        i
    };
    app.run_to(0.5, TICK);
    let w = app.world_mut();
    let after = w.get::<Character>(body).unwrap().0.clone();
    assert!(!std::sync::Arc::ptr_eq(&before, &after));
    let s = w.get::<Skeleton>(body).unwrap();
    let axes = s.rig.bones[thigh].rotation_axes();
    let pose = w.get::<CharacterPose>(body).unwrap();
    let q = pose_rotation(&axes, s.rig.bones[thigh].pose);
    assert!(q.dot(pose.local[thigh].rotation).abs() > 1.0 - 1e-6);
}

#[test]
fn a_js3d_skeleton_played_by_an_animator_gives_its_tracks_numbers() {
    let Some(dir) = shared::dir("scotty3d") else {
        return;
    };
    let path = dir.join("A4-human.js3d");
    let mut json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    json["animator"]["splines"] = serde_json::json!({
        "Human_skinned_mesh": {
            "bone.2.pose": {"type": "Vec3", "knots": [0, [0, 0, 0], 24, [30, 0, 90], 48, [0, 0, 0]]},
            "bone.5.pose": {"type": "Vec3", "knots": [0, [10, 20, 0], 36, [-40, 0, 10]]}
        }
    });
    let edited = std::env::temp_dir().join(format!("tendon-played-{}.js3d", std::process::id()));
    std::fs::write(&edited, serde_json::to_vec(&json).unwrap()).unwrap();
    let open = |played: bool| {
        let mut app = Headless::new();
        let w = app.world_mut();
        tendon::load::spawn(w, edited.to_str().unwrap(), None).unwrap();
        let skeleton = w
            .query_filtered::<Entity, With<Skeleton>>()
            .single(w)
            .unwrap();
        if played {
            let asset = play_skeleton_clips(w, skeleton).unwrap();
            assert_eq!(asset.clips.len(), 1);
            assert_eq!(asset.clips[0].name(), tendon::ecs::UNNAMED_CLIP);
            // 48 frames at 24 fps.
            assert_eq!(asset.clips[0].duration(), 2.0);
            w.entity_mut(skeleton).insert(FollowClock);
        }
        (app, skeleton)
    };
    let (mut tracks, ts) = open(false);
    let (mut played, ps) = open(true);
    played.run_to(TICK, TICK);
    let first = models(&mut played, ps);
    for t in [0.25, 0.75, 1.2, 1.9] {
        tracks.run_to(t, TICK);
        played.run_to(t, TICK);
        let (a, b) = (models(&mut tracks, ts), models(&mut played, ps));
        let d = max_distance(&a, &b);
        let r = max_turn(&a, &b);
        println!("t {t}: {d:.2e} m, rotations {r:.2e}");
        // docs/ecs.md: the animator's pose equals the tracks' to 0 m (the same numbers).
        assert!(d == 0.0 && r == 0.0, "t {t}: {d} m, rotations {r}");
        // And the animator really moves the bones.
        assert!(max_distance(&b, &first) > 0.01, "t {t}: still");
    }
    std::fs::remove_file(&edited).ok();
}
