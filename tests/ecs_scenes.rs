//! The example scenes run headless through tendon_ecs's public API.

#[path = "support/named.rs"]
mod named;
use named::named;

use tendon_core::glam::{Affine3A, Quat, Vec3};
use tendon_core::skeleton::IkGoal as CoreHandle;
use tendon_core::skin::{Palette, SkinningJob};
use tendon_core::spline::Cursor;
use tendon_ecs::bevy_ecs::name::Name;
use tendon_ecs::bevy_ecs::prelude::*;
use tendon_ecs::*;

const TICK: f32 = 1.0 / 60.0;

fn scene(name: &str, clip: Option<&str>) -> Headless {
    let mut app = Headless::new();
    scenes::spawn(app.world_mut(), name, clip).unwrap();
    app
}

fn world_tip(world: &mut World, skeleton: Entity, bone: &str) -> Vec3 {
    let s = world.get::<Skeleton>(skeleton).unwrap();
    let i = s.names.iter().position(|n| n == bone).unwrap();
    let extent = s.rig.bones[i].extent;
    let pose = world.get::<CharacterPose>(skeleton).unwrap();
    pose.joint_world(i).unwrap().transform_point3(extent)
}

#[test]
fn the_hand_reaches_its_moving_target() {
    let mut app = scene("human", None);
    let w = app.world_mut();
    let (body, target) = (named(w, "human"), named(w, "hand target"));
    let mut seen = Vec::new();
    for t in [0.5, 1.3, 2.9] {
        app.run_to(t, TICK);
        let w = app.world_mut();
        let goal = w
            .get::<tendon_ecs::bevy_transform::components::GlobalTransform>(target)
            .unwrap()
            .translation();
        let tip = world_tip(w, body, "hand_r");
        println!(
            "t {t}: tip {tip}, target {goal}, distance {}",
            (tip - goal).length()
        );
        assert!(
            (tip - goal).length() < 1e-3,
            "t {t}: tip {tip} target {goal}"
        );
        seen.push(goal);
    }
    // The target really moves, and so the hand follows it.
    assert!((seen[0] - seen[1]).length() > 0.05);
    let stats = app.stats(0, Default::default());
    assert!(stats.ik_residual < 1e-3);
}

#[test]
fn the_walk_moves_the_feet_and_carries_the_body() {
    let mut app = scene("human", Some("walk"));
    let body = named(app.world_mut(), "human");
    app.run_to(TICK, TICK);
    let w = app.world_mut();
    let (l0, r0) = (world_tip(w, body, "foot_l"), world_tip(w, body, "foot_r"));
    app.run_to(0.5, TICK);
    let w = app.world_mut();
    let (l1, r1) = (world_tip(w, body, "foot_l"), world_tip(w, body, "foot_r"));
    let root = w
        .get::<tendon_ecs::bevy_transform::components::Transform>(body)
        .unwrap()
        .translation;
    println!("left {l0} -> {l1}, right {r0} -> {r1}, root {root}");
    // Root motion: 1.2 m/s forward.
    assert!((root.z - 0.6).abs() < 1e-3, "{root}");
    // Relative to the body, each foot swings; the two are out of phase.
    let rel = |p: Vec3, at: f32| p.z - at;
    assert!((rel(l1, 0.6) - rel(l0, 0.0)).abs() > 0.1);
    assert!((rel(r1, 0.6) - rel(r0, 0.0)).abs() > 0.1);
    assert!(rel(l1, 0.6) * rel(r1, 0.6) < 0.0, "feet on opposite sides");
    // Feet stay near the ground (never far below it).
    assert!(l1.y > -0.05 && r1.y > -0.05);
    // The root track is one stride cycled with offset: he walks on at 1.2 m/s long
    // after its keys, and the scene's timeline spans its animation (the hand target's
    // 4 s circle), not a long straight track.
    app.run_to(10.25, TICK);
    let w = app.world_mut();
    let root = w
        .get::<tendon_ecs::bevy_transform::components::Transform>(body)
        .unwrap()
        .translation;
    assert!((root.z - 12.3).abs() < 1e-3, "{root}");
    assert_eq!(tendon_ecs::edit::animation_end(w), 4.0);
}

#[test]
fn tracks_hold_cycle_or_cycle_with_offset_past_their_keys() {
    let vector = Channel::Vector(
        tendon_core::spline::Spline::from_knots(
            tendon_core::spline::Interpolation::Linear,
            &[(0.0, Vec3::ZERO), (1.0, Vec3::new(1.0, 2.0, 0.0))],
        )
        .unwrap(),
    );
    let track = |e: Extrapolation| {
        SplineTrack::new(vector.clone(), TrackTarget::Translation).extrapolated(e)
    };
    let at = |e: Extrapolation, t: f32| match track(e).sample(t) {
        TrackValue::Vector(v) => v,
        other => panic!("{other:?}"),
    };
    let near = |a: Vec3, b: Vec3| (a - b).length() < 1e-4;
    // Inside the keys all three agree.
    for e in [
        Extrapolation::Hold,
        Extrapolation::Cycle,
        Extrapolation::CycleWithOffset,
    ] {
        assert!(near(at(e, 0.25), Vec3::new(0.25, 0.5, 0.0)), "{e:?}");
    }
    assert_eq!(
        SplineTrack::new(vector.clone(), TrackTarget::Translation).extrapolation,
        Extrapolation::Hold
    );
    assert!(near(at(Extrapolation::Hold, 2.5), Vec3::new(1.0, 2.0, 0.0)));
    assert!(near(at(Extrapolation::Hold, -3.0), Vec3::ZERO));
    assert!(near(
        at(Extrapolation::Cycle, 2.5),
        Vec3::new(0.5, 1.0, 0.0)
    ));
    assert!(near(
        at(Extrapolation::Cycle, -0.25),
        Vec3::new(0.75, 1.5, 0.0)
    ));
    assert!(near(
        at(Extrapolation::CycleWithOffset, 2.5),
        Vec3::new(2.5, 5.0, 0.0)
    ));
    assert!(near(
        at(Extrapolation::CycleWithOffset, -0.5),
        Vec3::new(-0.5, -1.0, 0.0)
    ));
    // Far out, the repeats are counted exactly: a thousand cycles and a quarter.
    let far = at(Extrapolation::CycleWithOffset, 1000.25);
    assert!(
        (far - Vec3::new(1000.25, 2000.5, 0.0)).length() < 1e-2,
        "{far}"
    );
    // Rotations cycle without an offset.
    let turn = SplineTrack::new(
        Channel::Rotation(
            tendon_core::spline::QuatSpline::from_knots(
                tendon_core::spline::QuatInterpolation::Slerp,
                &[(0.0, Quat::IDENTITY), (1.0, Quat::from_rotation_y(1.0))],
            )
            .unwrap(),
        ),
        TrackTarget::Rotation,
    )
    .extrapolated(Extrapolation::CycleWithOffset);
    match turn.sample(3.5) {
        TrackValue::Rotation(q) => {
            assert!(q.angle_between(Quat::from_rotation_y(0.5)) < 1e-4, "{q}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn no_particle_ends_below_the_floor() {
    let mut app = scene("waterfall", None);
    let mut most = 0;
    for t in 1..=8 {
        app.run_to(t as f32 * 0.5, TICK);
        let snap = snapshot(app.world_mut());
        most = most.max(snap.particles.len());
        for p in &snap.particles {
            let [x, y, z] = p.position;
            assert!(y >= 0.0, "t {t}: particle at {:?}", p.position);
            assert!(
                (-1.0..=1.6).contains(&x) && z.abs() < 3.0,
                "escaped: {:?}",
                p.position
            );
        }
    }
    println!("up to {most} particles");
    assert!(most > 1000);
}

/// The human scene straight on tendon_core with the data the scene put in the world:
/// clip sampling, root motion, the IK target, LM, FK, skinning.
#[test]
fn sample_matches_tendon_core_run_directly_on_the_same_data() {
    let mut app = scene("human", None);
    let w = app.world_mut();
    let (body, target) = (named(w, "human"), named(w, "hand target"));
    let mut rig = w.get::<Skeleton>(body).unwrap().rig.clone();
    let clips = w.get::<SkeletonClips>(body).unwrap().clone();
    let mesh = w.get::<SkinnedMesh>(body).unwrap().clone();
    let root_track = w.get::<SplineTrack>(body).unwrap().clone();
    let target_track = w.get::<SplineTrack>(target).unwrap().clone();
    let handle = *w.get::<IkHandle>(target).unwrap();
    let IkMethod::LevenbergMarquardt(options) = w.get::<IkSolver>(body).unwrap().method else {
        panic!("the human uses LM");
    };
    let walk = clips
        .0
        .iter()
        .find(|c| c.clip.as_deref() == Some("walk"))
        .unwrap();
    let vector = |t: &SplineTrack, time: f32| match t.sample(time) {
        TrackValue::Vector(v) => v,
        other => panic!("{other:?}"),
    };

    let end = 1.25;
    app.run_to(end, TICK);
    let snap = snapshot(app.world_mut());

    // IK starts from the animated pose every tick, so the pose at `end` depends on
    // `end` alone: one evaluation reproduces it.
    let mut cursors = vec![Cursor::default(); walk.bones.len()];
    let mut poses = vec![Vec3::ZERO; walk.bones.len()];
    let mut current = vec![Affine3A::IDENTITY; rig.bones.len()];
    walk.poses.sample_all(
        (end - walk.start).rem_euclid(walk.length),
        &mut cursors,
        &mut poses,
    );
    for (&b, &p) in walk.bones.iter().zip(&poses) {
        rig.bones[b as usize].pose = p;
    }
    let root = Affine3A::from_translation(vector(&root_track, end));
    let goal = root * Affine3A::from_translation(vector(&target_track, end));
    rig.handles = vec![CoreHandle {
        bone: handle.bone,
        target: root.inverse().transform_point3(goal.translation.into()),
        enabled: true,
        channel_id: 0,
    }];
    rig.solve_ik_lm(&options, &mut Default::default());
    rig.current_pose_into(&mut current);
    let joints = &snap.skeletons[0].joints;
    assert_eq!(joints.len(), current.len());
    for (j, c) in joints.iter().zip(&current) {
        let expect = tendon_core::glam::Mat4::from(root * *c).to_cols_array();
        for (a, b) in j.world.iter().zip(expect) {
            assert!((a - b).abs() < 1e-5, "{}: {a} vs {b}", j.name);
        }
    }
    let mut bind = vec![Affine3A::IDENTITY; rig.bones.len()];
    rig.bind_pose_into(&mut bind);
    let palette: Vec<Affine3A> = current
        .iter()
        .zip(&bind)
        .map(|(c, b)| root * (*c * b.inverse()))
        .collect();
    let n = mesh.bind_positions.len();
    let (mut p, mut nrm) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n]);
    SkinningJob {
        palette: Palette::Linear(&palette),
        influences: &mesh.weights,
        positions: &mesh.bind_positions,
        normals: &mesh.bind_normals,
        out_positions: &mut p,
        out_normals: &mut nrm,
    }
    .run()
    .unwrap();
    let m = &snap.meshes[0];
    for v in 0..n {
        let d = (Vec3::from(m.positions[v]) - p[v]).length();
        assert!(d < 1e-4, "vertex {v}: {:?} vs {}", m.positions[v], p[v]);
        assert!((Vec3::from(m.normals[v]) - nrm[v]).length() < 1e-4);
    }
}

#[test]
fn fixed_ticks_land_exactly_and_time_moves_at_ten_million_seconds() {
    let mut app = Headless::new();
    assert_eq!(app.run_to(10.0, 1.0 / 60.0).ticks, 600);
    assert_eq!(app.clock().elapsed, 10.0);
    assert_eq!(app.run_to(600.0, 1.0 / 60.0).ticks, 35_400);
    assert_eq!((app.clock().elapsed, app.clock().ticks), (600.0, 36_000));
    // Where an f32 clock stops moving for ticks of 2⁻¹⁰ (2¹⁴ s), and far past it.
    for start in [16_384.0, 1e7] {
        {
            let mut clock = app.world_mut().resource_mut::<Clock>();
            (clock.elapsed, clock.time) = (start, start);
        }
        assert_eq!(app.run_to(start + 1.0, 1.0 / 1024.0).ticks, 1024);
        let c = app.clock();
        assert_eq!((c.elapsed, c.time), (start + 1.0, start + 1.0));
        assert_eq!(c.delta, 1.0 / 1024.0);
    }
}

#[test]
fn results_are_bit_identical_on_one_and_many_threads() {
    let run = |threads| {
        let mut app = Headless::with_threads(threads).unwrap();
        scenes::spawn(app.world_mut(), "default", None).unwrap();
        app.run_to(1.5, TICK);
        snapshot(app.world_mut())
    };
    // Bit for bit: the snapshots' JSON (shortest round-trip floats, -0 kept) must be
    // the same text; float == would let -0 equal +0.
    let bits = |s: &tendon_ecs::Snapshot| serde_json::to_string(s).unwrap();
    let one = run(1);
    assert!(!one.particles.is_empty());
    for threads in [2, 4] {
        assert!(
            bits(&one) == bits(&run(threads)),
            "{threads} threads differ from 1"
        );
    }
}

#[test]
fn particles_bounce_off_the_moving_skin() {
    // The default scene pours onto the human; without its collider the same particles
    // fall straight through to the floor.
    let with = {
        let mut app = scene("default", None);
        app.run_to(1.5, TICK);
        snapshot(app.world_mut()).particles
    };
    let without = {
        let mut app = scene("default", None);
        let body = named(app.world_mut(), "human");
        app.world_mut().entity_mut(body).remove::<Collider>();
        app.run_to(1.5, TICK);
        snapshot(app.world_mut()).particles
    };
    let differ = with.iter().zip(&without).filter(|(a, b)| a != b).count();
    println!("{differ} of {} particles changed by the skin", with.len());
    assert!(differ > 10);
}

#[test]
fn a_paused_clock_freezes_everything() {
    let mut app = scene("default", None);
    app.run_to(0.5, TICK);
    let before = snapshot(app.world_mut());
    app.world_mut().resource_mut::<Clock>().paused = true;
    for _ in 0..30 {
        app.tick(TICK);
    }
    let after = snapshot(app.world_mut());
    assert_eq!(after.time, before.time);
    assert!(after.particles == before.particles, "particles moved");
    for (a, b) in after.skeletons[0]
        .joints
        .iter()
        .zip(&before.skeletons[0].joints)
    {
        assert!(a == b, "{} moved: {:?} vs {:?}", a.name, a.world, b.world);
    }
    assert!(after.meshes == before.meshes, "meshes moved");
}

#[test]
fn broken_references_are_skipped_with_one_warning_each() {
    let mut app = scene("human", None);
    let w = app.world_mut();
    let gone = w.spawn_empty().id();
    w.despawn(gone);
    let not_a_skeleton = w.spawn(Name::new("plain")).id();
    w.spawn(
        SplineTrack::new(
            Channel::Vector(Default::default()),
            TrackTarget::Translation,
        )
        .on(gone),
    );
    w.spawn(SplineTrack::new(
        Channel::Scalar(Default::default()),
        TrackTarget::Rotation,
    ));
    w.spawn(SkinnedMesh::new(
        not_a_skeleton,
        SkinWeights::default(),
        vec![Vec3::ONE],
        vec![Vec3::Y],
        vec![],
    ));
    w.spawn(IkHandle {
        skeleton: gone,
        bone: 0,
        enabled: true,
    });
    for _ in 0..20 {
        app.tick(TICK);
    }
    assert_eq!(app.world().resource::<Warnings>().count(), 4);
    // The rest of the scene still runs.
    assert!(app.stats(0, Default::default()).ik_residual < 1e-3);
}

#[test]
fn unknown_scenes_and_clips_are_errors() {
    let mut app = Headless::new();
    assert!(matches!(
        scenes::spawn(app.world_mut(), "nope", None),
        Err(scenes::SceneError::UnknownScene(_))
    ));
    assert!(matches!(
        scenes::spawn(app.world_mut(), "human", Some("dance")),
        Err(scenes::SceneError::UnknownClip { .. })
    ));
}

#[test]
fn a_pose_depends_on_the_time_not_the_tick_size() {
    let at = |tick| {
        let mut app = scene("human", None);
        app.run_to(0.9, tick);
        snapshot(app.world_mut()).skeletons
    };
    let (fine, coarse) = (at(1.0 / 120.0), at(1.0 / 24.0));
    for (a, b) in fine[0].joints.iter().zip(&coarse[0].joints) {
        for (x, y) in a.world.iter().zip(&b.world) {
            assert!((x - y).abs() < 1e-5, "{}: {x} vs {y}", a.name);
        }
    }
}

#[test]
fn a_scotty3d_skeleton_is_a_character_of_one_skeleton_model() {
    let mut app = scene("human", None);
    app.run_to(0.5, TICK);
    let w = app.world_mut();
    let body = named(w, "human");
    let skeleton = w.get::<Skeleton>(body).unwrap().clone();
    let solved = w.get::<IkSolver>(body).unwrap().solved.clone();
    let asset = w.get::<Character>(body).unwrap().0.clone();
    let n = skeleton.rig.bones.len();
    // Its rig is the bone model's joint rig: the same parents and names.
    assert_eq!(asset.rig.parents, skeleton.rig.parents());
    assert_eq!(asset.rig.names, skeleton.names);
    // Its pose is the solved bone model's FK, bit for bit: one FK for both models.
    let mut current = vec![Affine3A::IDENTITY; n];
    solved.current_pose_into(&mut current);
    let pose = w.get::<CharacterPose>(body).unwrap().clone();
    assert_eq!(pose.model, current);
    let mut local = vec![tendon_core::skeleton::Transform::IDENTITY; n];
    solved.current_local_pose_into(&mut local);
    assert_eq!(pose.local, local);
    // Its skin names every bone with the inverse of its bind transform.
    let skin = w.get::<CharacterSkin>(body).unwrap().clone();
    assert_eq!(skin.character, Some(body));
    assert_eq!(skin.joints, (0..n as u32).collect::<Vec<_>>());
    let mut bind = vec![Affine3A::IDENTITY; n];
    skeleton.rig.bind_pose_into(&mut bind);
    for (b, ibm) in bind.iter().zip(&skin.inverse_bind) {
        assert_eq!(*ibm, b.inverse());
    }
    // No edit, no new rig: the asset stays the one shared `Arc`.
    app.run_to(0.6, TICK);
    let w = app.world_mut();
    assert!(std::sync::Arc::ptr_eq(
        &asset,
        &w.get::<Character>(body).unwrap().0
    ));
    // An edit that adds a bone (and renames one) rebuilds the rig on the next tick.
    {
        let mut s = w.get_mut::<Skeleton>(body).unwrap();
        s.rig
            .add_bone(Some(3), Vec3::new(0.0, 0.1, 0.0))
            .expect("a bone on bone 3");
        s.names.push("antenna".into());
        s.names[0] = "pelvis renamed".into();
    }
    app.run_to(0.7, TICK);
    let w = app.world_mut();
    let rebuilt = w.get::<Character>(body).unwrap().0.clone();
    assert!(!std::sync::Arc::ptr_eq(&asset, &rebuilt));
    assert_eq!(rebuilt.rig.len(), n + 1);
    assert_eq!(rebuilt.rig.parents[n], 3);
    assert_eq!(rebuilt.rig.names[0], "pelvis renamed");
    assert_eq!(rebuilt.rig.names[n], "antenna");
    let pose = w.get::<CharacterPose>(body).unwrap();
    assert_eq!(pose.model.len(), n + 1);
    // The new bone hangs off bone 3's tip.
    let tip3 = pose.model[3].transform_point3(w.get::<Skeleton>(body).unwrap().rig.bones[3].extent);
    assert!((Vec3::from(pose.model[n].translation) - tip3).length() < 1e-5);
    assert_eq!(w.get::<CharacterSkin>(body).unwrap().joints.len(), n + 1);
}

#[test]
fn a_joint_follower_sits_on_its_bone() {
    let mut app = scene("human", None);
    let body = named(app.world_mut(), "human");
    let prop = app
        .world_mut()
        .spawn(Joint {
            character: body,
            joint: 15, // hand_r
        })
        .id();
    app.run_to(0.8, TICK);
    let w = app.world_mut();
    assert_eq!(w.get::<Skeleton>(body).unwrap().names[15], "hand_r");
    let expect = w
        .get::<CharacterPose>(body)
        .unwrap()
        .joint_world(15)
        .unwrap();
    let got = w
        .get::<tendon_ecs::bevy_transform::components::GlobalTransform>(prop)
        .unwrap()
        .affine();
    assert!(got.abs_diff_eq(expect, 1e-6), "{got:?} vs {expect:?}");
}

/// The plugin in a plain bevy_app `App` with its default (multi-threaded) executor and
/// bevy_transform's own plugin beside it, as a Bevy game would have it.
#[test]
fn the_plugin_runs_inside_a_bevy_app() {
    use tendon_ecs::bevy_app::{App, Update};
    let mut app = App::new();
    app.add_plugins((TendonPlugin, tendon_ecs::bevy_transform::TransformPlugin));
    app.add_systems(
        Update,
        (|mut c: ResMut<Clock>| c.advance(1.0 / 60.0)).before(TendonSet::Animate),
    );
    scenes::spawn(app.world_mut(), "default", None).unwrap();
    for _ in 0..60 {
        app.update();
    }
    let world = app.world_mut();
    assert!((world.resource::<Clock>().time - 1.0).abs() < 1e-4);
    let snap = snapshot(world);
    assert!(snap.particles.len() > 300);
    let body = named(world, "human");
    let target = named(world, "hand target");
    let goal = world
        .get::<tendon_ecs::bevy_transform::components::GlobalTransform>(target)
        .unwrap()
        .translation();
    assert!((world_tip(world, body, "hand_r") - goal).length() < 1e-3);
}

#[derive(Component, Default)]
struct Brightness(f32);

#[test]
fn tracks_drive_every_kind_of_target() {
    use tendon_core::glam::Quat;
    use tendon_core::spline::{Interpolation, QuatInterpolation, QuatSpline, Spline, StepSpline};
    use tendon_ecs::bevy_transform::components::Transform;
    let mut app = scene("waterfall", None);
    let w = app.world_mut();
    let emitter = w
        .query_filtered::<Entity, With<Emitter>>()
        .single(w)
        .unwrap();
    let lin =
        |a: f32, b: f32| Spline::from_knots(Interpolation::Linear, &[(0.0, a), (24.0, b)]).unwrap();
    let thing = w.spawn((Transform::default(), Brightness(0.0))).id();
    let mut frames = SplineTrack::new(
        Channel::Vector(
            Spline::from_knots(
                Interpolation::Linear,
                &[(0.0, Vec3::ZERO), (24.0, Vec3::X * 2.0)],
            )
            .unwrap(),
        ),
        TrackTarget::Translation,
    )
    .on(thing);
    frames.keys = KeyUnit::Frames;
    w.spawn(frames);
    w.spawn(
        SplineTrack::new(
            Channel::Rotation(
                QuatSpline::from_knots(
                    QuatInterpolation::Slerp,
                    &[(0.0, Quat::IDENTITY), (1.0, Quat::from_rotation_y(1.0))],
                )
                .unwrap(),
            ),
            TrackTarget::Rotation,
        )
        .on(thing),
    );
    w.spawn(
        SplineTrack::new(Channel::Scalar(lin(400.0, 0.0)), TrackTarget::EmitterRate).on(emitter),
    );
    w.spawn(
        SplineTrack::new(
            Channel::Scalar(lin(0.0, 10.0)),
            TrackTarget::Setter(|e, v| {
                if let (Some(mut b), TrackValue::Scalar(x)) = (e.get_mut::<Brightness>(), v) {
                    b.0 = x;
                }
            }),
        )
        .on(thing),
    );
    let mut off = StepSpline::default();
    off.set(0.0, true).unwrap();
    off.set(0.25, false).unwrap();
    let handle = w
        .spawn(IkHandle {
            skeleton: emitter,
            bone: 0,
            enabled: true,
        })
        .id();
    w.spawn(SplineTrack::new(Channel::Flag(off), TrackTarget::IkEnabled).on(handle));

    app.run_to(0.5, TICK);
    let w = app.world_mut();
    let t = w.get::<Transform>(thing).unwrap();
    // 0.5 s is frame 12 of 24 at the default 24 fps.
    assert!(
        (t.translation - Vec3::X).length() < 1e-6,
        "{}",
        t.translation
    );
    assert!(t.rotation.angle_between(Quat::from_rotation_y(0.5)) < 1e-5);
    assert!((w.get::<Brightness>(thing).unwrap().0 - 0.5 * 10.0 / 24.0).abs() < 1e-5);
    let rate = w.get::<Emitter>(emitter).unwrap().system.params().rate;
    assert!((rate - (400.0 - 400.0 * 0.5 / 24.0)).abs() < 1e-3, "{rate}");
    assert!(!w.get::<IkHandle>(handle).unwrap().enabled);
}

/// The largest ratio of a skinned triangle edge's length now to its bind length, and
/// the edge's bind length.
fn worst_stretch(mesh: &SkinnedMesh) -> (f32, f32) {
    let (bind, now) = (&mesh.bind_positions, &mesh.positions);
    let mut worst = (0.0f32, 0.0f32);
    for t in mesh.indices.chunks_exact(3) {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let (a, b) = (a as usize, b as usize);
            let rest = (bind[a] - bind[b]).length();
            let ratio = (now[a] - now[b]).length() / rest.max(1e-6);
            if ratio > worst.0 {
                worst = (ratio, rest);
            }
        }
    }
    worst
}

#[test]
fn the_humans_skin_does_not_tear_when_ik_reaches_anywhere_in_front() {
    use tendon_ecs::bevy_transform::components::Transform;
    let mut app = Headless::new();
    let body = scenes::human(app.world_mut(), Vec3::ZERO, true, false);
    let w = app.world_mut();
    let target = w
        .query_filtered::<Entity, With<IkHandle>>()
        .single(w)
        .unwrap();
    // The target is placed by hand here, not by its circling track.
    assert!(w.entity_mut(target).take::<SplineTrack>().is_some());
    let mut worst = (0.0f32, 0.0f32, Vec3::ZERO);
    for x in [-0.7f32, -0.45, -0.2, 0.05] {
        for y in [0.8f32, 1.1, 1.4, 1.7] {
            for z in [0.05f32, 0.3, 0.55] {
                let goal = Vec3::new(x, y, z);
                app.world_mut()
                    .get_mut::<Transform>(target)
                    .unwrap()
                    .translation = goal;
                for _ in 0..4 {
                    app.tick(1.0 / 60.0);
                }
                let (ratio, rest) = worst_stretch(app.world().get::<SkinnedMesh>(body).unwrap());
                if ratio > worst.0 {
                    worst = (ratio, rest, goal);
                }
            }
        }
    }
    println!(
        "largest edge stretch {:.2}× (an edge of {:.3} m at bind) reaching for {}",
        worst.0, worst.1, worst.2
    );
    assert!(
        worst.0 < 1.8,
        "a skinned edge stretched {:.2}× (the README says no edge past 1.8×)",
        worst.0
    );
}

#[test]
fn a_moving_closed_collider_keeps_its_particles() {
    use tendon_core::particles::{EmitterParams, ParticleSystem};
    use tendon_core::shapes::box_mesh;
    use tendon_ecs::bevy_transform::components::Transform;
    let half = Vec3::new(1.0, 0.5, 0.75);
    let (p, i) = box_mesh(half);
    let mut app = Headless::new();
    let world = app.world_mut();
    let walls = world
        .spawn((Transform::default(), Collider::moving(&p, &i).unwrap()))
        .id();
    let params = EmitterParams {
        rate: 3000.0,
        spread_angle: 360.0,
        initial_velocity: 8.0,
        radius: 0.01,
        lifetime: 100.0,
        step_size: 1.0 / 120.0,
        ..Default::default()
    };
    world.spawn((
        Transform::default(),
        Emitter {
            system: ParticleSystem::new(params).unwrap(),
        },
    ));
    // The box swings ±0.3 m twice a second: its walls outrun the particles' radius
    // every step, so refitting alone would leave most of them outside.
    let (mut outside, mut checked) = (0, 0);
    for k in 1..=120 {
        let t = k as f32 / 60.0;
        let pose = Transform::from_xyz(0.3 * (12.0 * t).sin(), 0.2 * (9.0 * t).cos(), 0.0);
        *app.world_mut().get_mut::<Transform>(walls).unwrap() = pose;
        app.tick(1.0 / 60.0);
        let world = app.world_mut();
        let back = pose.to_matrix().inverse();
        let mut emitters = world.query::<&Emitter>();
        for e in emitters.iter(world) {
            for q in &e.system.particles {
                checked += 1;
                if !back
                    .transform_point3(q.position)
                    .abs()
                    .cmple(half * 1.0001)
                    .all()
                {
                    outside += 1;
                }
            }
        }
    }
    assert!(checked > 100_000, "{checked} particle-ticks");
    assert_eq!(outside, 0, "of {checked}");
}

#[test]
fn the_human_s_skin_does_not_tear_wherever_ik_takes_the_hand() {
    use tendon_ecs::bevy_transform::components::Transform;
    let mut app = Headless::new();
    scenes::human(app.world_mut(), Vec3::ZERO, true, false);
    app.tick(0.0);
    let w = app.world_mut();
    let (body, target) = (named(w, "human"), named(w, "hand target"));
    // The target goes where this test puts it, not round its circle.
    w.entity_mut(target).remove::<SplineTrack>();
    let shoulder = world_tip(w, body, "clavicle_r");
    let mesh_entity = w
        .query_filtered::<Entity, With<SkinnedMesh>>()
        .single(w)
        .unwrap();
    let (mut worst, mut at, mut reached) = (0.0f32, Vec3::ZERO, 0);
    let mut tried = 0;
    // Every direction of a 5x5x5 lattice around the shoulder, at three reaches up to
    // the arm's length (0.62 m): in front, behind, up, down, across the body, out.
    for x in -2..=2 {
        for y in -2..=2 {
            for z in -2..=2 {
                let d = Vec3::new(x as f32, y as f32, z as f32);
                if d == Vec3::ZERO {
                    continue;
                }
                for reach in [0.3, 0.45, 0.58] {
                    let goal = shoulder + d.normalize() * reach;
                    let w = app.world_mut();
                    w.get_mut::<Transform>(target).unwrap().translation = goal;
                    app.tick(TICK);
                    tried += 1;
                    let w = app.world_mut();
                    if (world_tip(w, body, "hand_r") - goal).length() < 0.02 {
                        reached += 1;
                    }
                    let (s, _) = worst_stretch(w.get::<SkinnedMesh>(mesh_entity).unwrap());
                    if s > worst {
                        (worst, at) = (s, goal);
                    }
                }
            }
        }
    }
    println!("{reached} of {tried} targets reached; worst edge stretch {worst:.3} (target {at})");
    assert!(reached * 2 > tried, "IK reaches most of them");
    assert!(
        worst < 1.8,
        "an edge stretched {worst}x its bind length, past the README's 1.8x (target {at})"
    );
}

/// Containment through the world, as a scene runs it: a closed sphere collider that
/// moves, turns (and scales) every tick of 1/10 s for 20 s, with an emitter of 60,000
/// particles of radius 1e-5 at its centre, 360° at 15 m/s. The Simulate set carries what the sphere
/// sweeps, then steps the emitter against its refitted shape. No particle may be
/// outside it in its own space after any tick.
#[test]
fn no_particle_leaves_a_moving_turning_sphere_in_the_world() {
    use tendon_core::particles::{EmitterParams, Integrator, ParticleSystem};
    use tendon_ecs::bevy_transform::components::Transform;
    let (p, i) = tendon_core::shapes::uv_sphere(1.0, 24, 48);
    type Pose = fn(f32) -> Transform;
    let poses: [(&str, Pose); 3] = [
        ("moving, turning, scaling", |t| {
            let w = std::f32::consts::TAU * 2.0 * t;
            Transform {
                translation: Vec3::new(0.25 * w.sin(), 0.25 * (w * 1.3).cos() - 0.25, 0.0),
                rotation: Quat::from_rotation_y(0.3 * w.sin()),
                scale: Vec3::new(
                    1.0 + 0.2 * (w * 0.7).sin(),
                    1.0 + 0.15 * (w * 0.9).cos(),
                    1.0 - 0.1 * (w * 1.1).sin(),
                ),
            }
        }),
        ("spinning", |t| Transform {
            translation: Vec3::new(0.3 * (t * 3.0).sin(), 0.0, 0.2 * (t * 2.0).cos()),
            rotation: Quat::from_axis_angle(Vec3::new(0.3, 1.0, 0.2).normalize(), 4.0 * t),
            scale: Vec3::ONE,
        }),
        ("lurching, scaled up", |t| Transform {
            translation: Vec3::new((t * 5.0).sin(), 0.5 * (t * 4.0).sin(), 0.0),
            rotation: Quat::from_rotation_z(1.5 * (t * 3.0).sin()),
            scale: Vec3::splat(2.5),
        }),
    ];
    let mut table =
        String::from("| sphere | integrator | particle-ticks | outside |\n|---|---|---|---|\n");
    let mut total = 0;
    for (k, (name, pose_at)) in poses.into_iter().enumerate() {
        let integrator = if k % 2 == 0 {
            Integrator::Scotty3D
        } else {
            Integrator::Ballistic
        };
        let mut app = Headless::new();
        let w = app.world_mut();
        let sphere = w
            .spawn((pose_at(0.0), Collider::moving(&p, &i).unwrap()))
            .id();
        let params = EmitterParams {
            gravity: Vec3::new(0.0, -9.8, 0.0),
            radius: 1e-5,
            initial_velocity: 15.0,
            spread_angle: 360.0,
            lifetime: 5.0,
            rate: 3000.0,
            step_size: 0.1,
            seed: 7 + k as u32,
            integrator,
        };
        let emitter = w
            .spawn((
                pose_at(0.0),
                Emitter {
                    system: ParticleSystem::new(params).unwrap(),
                },
            ))
            .id();
        let (mut outside, mut steps) = (0, 0);
        for tick in 1..=200 {
            let pose = pose_at(tick as f32 * 0.1);
            for e in [sphere, emitter] {
                *app.world_mut().get_mut::<Transform>(e).unwrap() = pose;
            }
            app.tick(0.1);
            let back = pose.compute_affine().inverse();
            let particles = &app
                .world()
                .get::<Emitter>(emitter)
                .unwrap()
                .system
                .particles;
            steps += particles.len();
            outside += particles
                .iter()
                .filter(|q| back.transform_point3(q.position).length() > 1.0001)
                .count();
        }
        table += &format!("| {name} | {integrator:?} | {steps} | {outside} |\n");
        total += outside;
        assert!(steps > 2_000_000, "{table}");
    }
    println!("{table}");
    assert_eq!(total, 0, "{table}");
}

/// An emitter that would pass its limit of particles alive (the viewer runs with no
/// end) spawns up to it, then only as particles die, and says so once.
#[test]
fn an_emitter_at_its_particle_limit_stops_spawning_with_one_warning() {
    use tendon_core::particles::{EmitterParams, ParticleLimits, ParticleSystem};
    let mut app = Headless::new();
    let limits = ParticleLimits {
        max_alive: 500,
        max_spawns_per_step: 1000,
    };
    let params = EmitterParams {
        rate: 10_000.0,
        lifetime: 100.0,
        step_size: 0.01,
        ..Default::default()
    };
    let emitter = app
        .world_mut()
        .spawn(Emitter {
            system: ParticleSystem::with_limits(params, limits).unwrap(),
        })
        .id();
    for _ in 0..30 {
        app.tick(1.0 / 60.0);
    }
    let w = app.world_mut();
    assert_eq!(
        w.get::<Emitter>(emitter).unwrap().system.particles.len(),
        500
    );
    let warned = w.resource_mut::<Warnings>().take_new();
    assert_eq!(warned.len(), 1, "{warned:?}");
    assert_eq!(warned[0].0, emitter);
    assert!(
        warned[0].1.contains("limit of particles alive"),
        "{warned:?}"
    );
    app.tick(1.0 / 60.0);
    assert!(
        app.world_mut()
            .resource_mut::<Warnings>()
            .take_new()
            .is_empty()
    );
}
