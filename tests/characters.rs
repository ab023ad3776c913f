//! Characters (`tendon_ecs::Character` + `Animator`): a glTF file's skin follows the
//! clock exactly as the reference evaluator poses it, an instance playing its own time
//! gives the same poses and skins, many instances are bit-identical on any number of
//! threads, markers arrive as messages once per crossing, and root motion moves the
//! entity.

#[path = "support/hat.rs"]
mod hat;
#[path = "support/shared.rs"]
mod shared;
#[path = "support/triangle.rs"]
mod triangle;

use std::path::PathBuf;
use std::sync::Arc;

use tendon_core::animation::{AnimationPlayer, Clip, JointCurve, JointTrack, Marker, RootMotion};
use tendon_core::glam::Vec3;
use tendon_core::skeleton::{JointRig, NO_PARENT, Transform as Local};
use tendon_core::spline::{Interpolation, Spline};
use tendon_ecs::bevy_ecs::message::Messages;
use tendon_ecs::bevy_transform::components::Transform;
use tendon_ecs::load::CharacterTemplate;
use tendon_ecs::{AnimationEvent, Animator, Character, CharacterAsset, Headless, snapshot};

fn fox() -> tendon_io::gltf::Asset {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/Fox.glb");
    tendon_io::gltf::load(&path).unwrap()
}

#[test]
fn an_instance_plays_as_the_file_scene_and_the_reference_evaluator_do() {
    let asset = fox();
    for clip in ["Survey", "Walk", "Run"] {
        // The file, as `load::spawn` plays it.
        let mut entities = Headless::new();
        tendon_ecs::load::spawn_gltf(entities.world_mut(), &asset, "Fox.glb", Some(clip)).unwrap();
        let mut character = Headless::new();
        let template = CharacterTemplate::from_gltf(&asset, "Fox.glb", 0).unwrap();
        let c = template.asset.clip(clip).unwrap();
        template.spawn(character.world_mut(), Transform::default(), c);
        entities.tick(0.0);
        character.tick(0.0);
        for tick in 0..150 {
            if tick > 0 {
                entities.tick(1.0 / 60.0);
                character.tick(1.0 / 60.0);
            }
            let (a, b) = (
                snapshot(entities.world_mut()),
                snapshot(character.world_mut()),
            );
            // The file's scene follows the clock: it is the reference evaluator's pose.
            let c = asset.clip(clip).unwrap();
            let world = asset.world(&asset.pose(Some(c), entities.clock().sample_time(), false));
            for (j, &node) in a.skeletons[0].joints.iter().zip(&asset.skins[0].joints) {
                let want = tendon_core::glam::Mat4::from(world[node]).to_cols_array();
                assert_eq!(j.world, want, "{clip} tick {tick} {}", j.name);
            }
            assert_eq!(a.skeletons.len(), b.skeletons.len());
            for (sa, sb) in a.skeletons.iter().zip(&b.skeletons) {
                assert_eq!(sa.joints.len(), sb.joints.len());
                for (ja, jb) in sa.joints.iter().zip(&sb.joints) {
                    assert_eq!(ja.name, jb.name);
                    for (x, y) in ja.world.iter().zip(&jb.world) {
                        assert!(
                            (x - y).abs() < 2e-3 * (1.0 + x.abs()),
                            "{clip} tick {tick} {}: {x} vs {y}",
                            ja.name
                        );
                    }
                }
            }
            let (ma, mb) = (&a.meshes[0], &b.meshes[0]);
            assert_eq!(ma.positions.len(), mb.positions.len());
            for (p, q) in ma.positions.iter().zip(&mb.positions) {
                let d = (Vec3::from(*p) - Vec3::from(*q)).length();
                assert!(d < 1e-2, "{clip} tick {tick}: vertex off by {d}");
            }
        }
    }
}

fn crowd(threads: usize) -> Headless {
    let asset = fox();
    let mut app = Headless::with_threads(threads).unwrap();
    let template = CharacterTemplate::from_gltf(&asset, "Fox.glb", 0).unwrap();
    for i in 0..60 {
        let at = Transform::from_xyz((i % 8) as f32 * 120.0, 0.0, (i / 8) as f32 * 120.0);
        let e = template.spawn(app.world_mut(), at, i % 3);
        let mut animator = app.world_mut().get_mut::<Animator>(e).unwrap();
        animator.0.speed = 0.5 + (i % 7) as f32 * 0.25;
        animator.0.seek(i as f32 * 0.137);
        if i % 4 == 0 {
            animator
                .0
                .cross_fade((i + 1) % 3, Default::default(), 0.4, Default::default());
        }
    }
    app.run_to(1.5, 1.0 / 60.0);
    app
}

#[test]
fn many_characters_are_bit_identical_on_any_number_of_threads() {
    // Bit for bit: compared as JSON text (shortest round-trip floats, -0 kept), since
    // float == would let -0 equal +0.
    let bits = |s: &tendon_ecs::Snapshot| serde_json::to_string(s).unwrap();
    let one = snapshot(crowd(1).world_mut());
    assert_eq!(one.skeletons.len(), 60);
    for threads in [2, 4] {
        assert!(
            bits(&snapshot(crowd(threads).world_mut())) == bits(&one),
            "{threads} threads"
        );
    }
}

/// One joint on a rig, moving 2 m along +z each second-long loop.
fn walker() -> Arc<CharacterAsset> {
    let walk = Spline::from_knots(
        Interpolation::Linear,
        &[(0.0, Vec3::ZERO), (1.0, Vec3::new(0.0, 0.0, 2.0))],
    )
    .unwrap();
    Arc::new(CharacterAsset {
        rig: JointRig {
            names: vec!["hips".into()],
            parents: vec![NO_PARENT],
            rest: vec![Local::IDENTITY],
        },
        clips: vec![Arc::new(Clip::new(
            "walk",
            vec![JointTrack {
                joint: 0,
                curve: JointCurve::Translation(walk),
            }],
        ))],
        markers: vec![vec![
            Marker {
                name: "left".into(),
                time: 0.25,
            },
            Marker {
                name: "right".into(),
                time: 0.75,
            },
        ]],
        walks_by_tracks: false,
    })
}

#[test]
fn markers_arrive_as_messages_once_per_crossing() {
    let mut app = Headless::new();
    let e = app
        .world_mut()
        .spawn((Character(walker()), Animator(AnimationPlayer::playing(0))))
        .id();
    let mut got = Vec::new();
    for _ in 0..150 {
        app.tick(1.0 / 60.0);
        let mut messages = app.world_mut().resource_mut::<Messages<AnimationEvent>>();
        got.extend(messages.drain().map(|m| {
            assert_eq!((m.entity, m.clip.as_str()), (e, "walk"));
            m.marker
        }));
    }
    // 2.5 s of a 1 s clip: left at 0.25, 1.25, 2.25; right at 0.75, 1.75.
    assert_eq!(got, ["left", "right", "left", "right", "left"]);
    // One long tick delivers the same crossings in order.
    let mut app = Headless::new();
    app.world_mut()
        .spawn((Character(walker()), Animator(AnimationPlayer::playing(0))));
    app.tick(2.5);
    let names: Vec<String> = app
        .world_mut()
        .resource_mut::<Messages<AnimationEvent>>()
        .drain()
        .map(|m| m.marker)
        .collect();
    assert_eq!(names, ["left", "right", "left", "right", "left"]);
}

#[test]
fn root_motion_moves_the_entity_and_keeps_the_hips_in_place() {
    let mut app = Headless::new();
    let mut player = AnimationPlayer::playing(0);
    player.root_motion = Some(RootMotion {
        joint: 0,
        up: Vec3::Y,
    });
    let e = app
        .world_mut()
        .spawn((
            Character(walker()),
            Animator(player),
            Transform::from_rotation(tendon_core::glam::Quat::from_rotation_y(
                std::f32::consts::FRAC_PI_2,
            )),
        ))
        .id();
    app.run_to(3.0, 1.0 / 60.0);
    let at = app.world().get::<Transform>(e).unwrap().translation;
    // Three loops of 2 m along the character's +z, which faces world +x.
    assert!((at - Vec3::new(6.0, 0.0, 0.0)).length() < 1e-3, "{at}");
    let snap = snapshot(app.world_mut());
    assert!(
        snap.skeletons.is_empty(),
        "no skin, no skeleton in the snapshot"
    );
    let pose = app.world().get::<tendon_ecs::CharacterPose>(e).unwrap();
    assert!(pose.local[0].translation.length() < 1e-5);
    let hips = pose.joint_world(0).unwrap().translation;
    assert!(
        (Vec3::from(hips) - at).length() < 1e-3,
        "the hips go with the entity"
    );
}

#[test]
fn markers_in_a_files_extras_reach_its_characters() {
    let Some(dir) = shared::dir("gltf") else {
        return;
    };
    let mut json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("SimpleSkin.gltf")).unwrap()).unwrap();
    json["animations"][0]["extras"] = serde_json::json!({
        "markers": [{"name": "late", "time": 4.0}, {"name": "early", "time": 1.0}],
        "author": "ignored"
    });
    let tmp = std::env::temp_dir().join(format!("tendon-markers-{}.gltf", std::process::id()));
    std::fs::write(&tmp, serde_json::to_vec(&json).unwrap()).unwrap();
    let asset = tendon_io::gltf::load(&tmp).unwrap();
    assert_eq!(
        asset.clips[0].markers,
        [("early".to_owned(), 1.0), ("late".to_owned(), 4.0)]
    );
    // The file's scene follows the clock and still reports what each tick crosses.
    let mut app = Headless::new();
    tendon_ecs::load::spawn(app.world_mut(), tmp.to_str().unwrap(), None).unwrap();
    let mut got = Vec::new();
    for _ in 0..(60 * 6) {
        app.tick(1.0 / 60.0);
        got.extend(
            app.world_mut()
                .resource_mut::<Messages<AnimationEvent>>()
                .drain()
                .map(|m| m.marker),
        );
    }
    // 6 s of a 5.5 s loop: early at 1, late at 4.
    assert_eq!(got, ["early", "late"]);
    // Malformed markers name their place.
    for (bad, place) in [
        (
            serde_json::json!({"markers": 3}),
            "animations[0].extras.markers: is not an array",
        ),
        (
            serde_json::json!({"markers": [{"name": "x", "time": -1}]}),
            "animations[0].extras.markers[0].time: is not a finite number of seconds >= 0",
        ),
        (
            serde_json::json!({"markers": [{"time": 1}]}),
            "animations[0].extras.markers[0].name: is not a string",
        ),
    ] {
        json["animations"][0]["extras"] = bad;
        std::fs::write(&tmp, serde_json::to_vec(&json).unwrap()).unwrap();
        let err = tendon_io::gltf::load(&tmp).unwrap_err().to_string();
        assert!(err.ends_with(place), "{err}");
    }
    let _ = std::fs::remove_file(&tmp);
}

#[test]
fn instances_of_a_mesh_share_its_bind_data_and_keep_their_own_skin() {
    use tendon_ecs::SkinnedMesh;
    use tendon_ecs::bevy_ecs::prelude::*;
    // A template's characters: one copy of the Fox's bind data for all of them.
    let template = CharacterTemplate::from_gltf(&fox(), "Fox.glb", 0).unwrap();
    let mut app = Headless::new();
    let foxes: Vec<Entity> = (0..3)
        .map(|i| {
            template.spawn(
                app.world_mut(),
                Transform::from_xyz(i as f32 * 100.0, 0.0, 0.0),
                1,
            )
        })
        .collect();
    app.tick(1.0 / 30.0);
    let world = app.world_mut();
    let meshes: Vec<SkinnedMesh> = world.query::<&SkinnedMesh>().iter(world).cloned().collect();
    assert_eq!(meshes.len(), foxes.len());
    for m in &meshes[1..] {
        assert!(Arc::ptr_eq(&m.bind_positions, &meshes[0].bind_positions));
        assert!(Arc::ptr_eq(&m.bind_normals, &meshes[0].bind_normals));
        assert!(Arc::ptr_eq(&m.indices, &meshes[0].indices));
        assert!(Arc::ptr_eq(&m.weights, &meshes[0].weights));
    }
    // Their skins are their own: 100 m apart, so are their skinned vertices.
    let centre = |m: &SkinnedMesh| m.positions.iter().sum::<Vec3>() / m.positions.len() as f32;
    let mut xs: Vec<f32> = meshes.iter().map(|m| centre(m).x).collect();
    xs.sort_by(f32::total_cmp);
    assert!(xs[1] - xs[0] > 90.0 && xs[2] - xs[1] > 90.0, "{xs:?}");

    // A file whose nodes draw one mesh: every node's mesh shares the primitive's data.
    let dir = std::env::temp_dir().join(format!("tendon-instances-{}", std::process::id()));
    let file = triangle::triangle_beside(
        &dir,
        "instances.gltf",
        serde_json::json!([
            {"mesh": 0, "translation": [0, 0, 0]},
            {"mesh": 0, "translation": [5, 0, 0]},
            {"mesh": 0, "translation": [10, 0, 0]}
        ]),
        serde_json::json!({"primitives": [{"attributes": {"POSITION": 0}, "targets": [{"POSITION": 0}]}], "weights": [0.0]}),
    );
    let mut app = Headless::new();
    tendon_ecs::load::spawn(app.world_mut(), file.to_str().unwrap(), None).unwrap();
    app.tick(0.0);
    let world = app.world_mut();
    let nodes: Vec<SkinnedMesh> = world.query::<&SkinnedMesh>().iter(world).cloned().collect();
    assert_eq!(nodes.len(), 3);
    assert!(
        nodes
            .iter()
            .all(|m| Arc::ptr_eq(&m.bind_positions, &nodes[0].bind_positions))
    );
    assert!(
        nodes
            .iter()
            .all(|m| Arc::ptr_eq(&m.weights, &nodes[0].weights))
    );
    let targets: Vec<tendon_ecs::MorphTargets> = world
        .query::<&tendon_ecs::MorphTargets>()
        .iter(world)
        .cloned()
        .collect();
    assert_eq!(targets.len(), 3);
    assert!(
        targets
            .iter()
            .all(|t| Arc::ptr_eq(&t.positions, &targets[0].positions))
    );
    // Each follows its own node.
    let mut first_x: Vec<f32> = nodes.iter().map(|m| m.positions[0].x).collect();
    first_x.sort_by(f32::total_cmp);
    assert_eq!(first_x, [0.0, 5.0, 10.0]);
    std::fs::remove_dir_all(&dir).ok();
}

/// Load options: what cannot be right for any scene is refused before anything loads;
/// a mix names the file's clips and gives every character its blend; a clamp stops the
/// clock's loop.
#[test]
fn load_options_are_checked_first_and_mix_the_files_clips() {
    use tendon_ecs::load::{
        ClipMix, ClipOptions, LoadError, LoadOptions, OptionsError, spawn_with,
    };
    use tendon_ecs::{ClockBlend, Headless};
    let fox = "../../assets/Fox.glb";
    let with = |clips: ClipOptions| LoadOptions {
        clips,
        ..Default::default()
    };
    let fade = |to: &str, at: f32, seconds: f32| ClipOptions {
        clip: Some("Walk".into()),
        mix: Some(ClipMix::Fade {
            to: to.into(),
            at,
            seconds,
            kind: tendon_ecs::load::Transition::Fade,
        }),
        ..Default::default()
    };
    let mut app = Headless::new();
    let before = app.world().entities().len();
    let err = spawn_with(app.world_mut(), fox, &with(fade("Run", -1.0, 0.5))).unwrap_err();
    assert!(
        matches!(
            err,
            LoadError::Options(OptionsError::FadeTime { what: "start", .. })
        ),
        "{err}"
    );
    let weights = ClipOptions {
        mix: Some(ClipMix::Weights(vec![("Walk".into(), f32::NAN)])),
        ..Default::default()
    };
    assert!(matches!(
        spawn_with(app.world_mut(), fox, &with(weights)).unwrap_err(),
        LoadError::Options(OptionsError::Weight { .. })
    ));
    assert_eq!(app.world().entities().len(), before, "nothing loaded");
    let err = spawn_with(app.world_mut(), fox, &with(fade("Dance", 1.0, 0.5))).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!("{fox}: no clip `Dance` (clips: Survey, Walk, Run)")
    );
    let mut app = Headless::new();
    spawn_with(
        app.world_mut(),
        fox,
        &with(ClipOptions {
            clamp: true,
            ..fade("Run", 1.0, 0.5)
        }),
    )
    .unwrap();
    let w = app.world_mut();
    let blends: Vec<ClockBlend> = w.query::<&ClockBlend>().iter(w).cloned().collect();
    assert_eq!(
        blends,
        vec![ClockBlend::Fade {
            from: 1,
            to: 2,
            at: 1.0,
            seconds: 0.5,
            curve: tendon_core::animation::FadeCurve::Smoothstep,
        }]
    );
    assert_eq!(w.resource::<tendon_ecs::Clock>().loop_range, None);
}

/// A rigid mesh on a node under a joint (a hat under the head) is placed from that joint
/// at every tick, the first included: glTF puts it at the joint's world transform times
/// its own, which this test computes from the numbers it writes.
#[test]
fn a_rigid_mesh_under_a_joint_follows_the_joint() {
    use tendon_ecs::SkinnedMesh;
    let dir = std::env::temp_dir().join(format!("tendon-hat-{}", std::process::id()));
    let path = hat::write(&dir);
    let tri = hat::TRIANGLE;
    let expected = hat::world_at;
    let mut app = Headless::new();
    tendon_ecs::load::spawn(app.world_mut(), path.to_str().unwrap(), None).unwrap();
    for (dt, time) in [(0.5, 0.5), (0.25, 0.75), (0.0, 0.75)] {
        app.tick(dt);
        let world = app.world_mut();
        let meshes: Vec<SkinnedMesh> = world.query::<&SkinnedMesh>().iter(world).cloned().collect();
        assert_eq!(meshes.len(), 1);
        let want = expected(time);
        // The renderer skins on the GPU by this palette: one entry, the hat's world.
        assert_eq!(meshes[0].palette().len(), 1);
        assert!(
            meshes[0].palette()[0].abs_diff_eq(want, 1e-5),
            "at {time} s"
        );
        for (k, got) in meshes[0].positions.iter().enumerate() {
            let v = Vec3::from_slice(&tri[3 * k..3 * k + 3]);
            let at = want.transform_point3(v);
            assert!(
                got.abs_diff_eq(at, 1e-5),
                "at {time} s, vertex {k}: {got} (glTF puts it at {at})"
            );
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
