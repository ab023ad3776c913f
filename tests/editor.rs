//! The egui editor driven as a user would (egui_kittest): controls found by their labels,
//! clicked and dragged; the world checked after each step. No GPU is needed.

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use tendon_ecs::bevy_ecs::prelude::*;
use tendon_ecs::{Clock, Headless, IkHandle, Skeleton, SplineTrack, TrackTarget, scenes};
use tendon_editor::Editor;

struct State {
    editor: Editor,
    app: Headless,
}

fn harness(scene: &str, clip: Option<&str>) -> Harness<'static, State> {
    let mut app = Headless::new();
    scenes::spawn(app.world_mut(), scene, clip).unwrap();
    app.world_mut().resource_mut::<Clock>().paused = true;
    app.tick(0.0);
    harness_of(app)
}

fn harness_of(app: Headless) -> Harness<'static, State> {
    Harness::builder()
        .with_size([1600.0, 1000.0])
        .build_ui_state(
            |ui, s: &mut State| s.editor.ui(ui, &mut s.app),
            State {
                editor: Editor::default(),
                app,
            },
        )
}

/// assets/Fox.glb running the state machine beside it (Fox.states.json), one tick on.
fn fox_running_its_machine() -> (Headless, Entity) {
    use tendon_ecs::load::{LoadOptions, StatesOptions};
    let mut app = Headless::new();
    let fox = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/Fox.glb");
    let options = LoadOptions {
        states: StatesOptions {
            beside: true,
            ..Default::default()
        },
        ..Default::default()
    };
    tendon_ecs::load::spawn_with(app.world_mut(), fox, &options).unwrap();
    app.tick(1.0 / 60.0);
    let fox = entity_with::<tendon_ecs::StateMachine>(&mut app);
    (app, fox)
}

fn entity_with<C: Component>(app: &mut Headless) -> Entity {
    let world = app.world_mut();
    world
        .query_filtered::<Entity, With<C>>()
        .iter(world)
        .next()
        .unwrap()
}

/// Tracks driving `target` with `pred`, and their key times.
fn keys_on(app: &mut Headless, target: Entity, pred: impl Fn(&TrackTarget) -> bool) -> Vec<f32> {
    let world = app.world_mut();
    world
        .query::<(Entity, &SplineTrack)>()
        .iter(world)
        .filter(|(e, t)| t.entity.unwrap_or(*e) == target && pred(&t.target))
        .flat_map(|(_, t)| t.channel.key_times().to_vec())
        .collect()
}

#[test]
fn play_runs_the_clock_in_fixed_ticks_and_pause_stops_it() {
    let mut h = harness("human", Some("walk"));
    h.get_by_label("Play").click();
    h.run();
    assert!(!h.state().app.clock().paused);
    for _ in 0..30 {
        let s = h.state_mut();
        s.editor.step(&mut s.app, 1.0 / 60.0);
    }
    let t = h.state().app.clock().time;
    assert!((t - 0.5).abs() < 1e-4, "{t}");
    h.run();
    h.get_by_label("Pause").click();
    h.run();
    assert!(h.state().app.clock().paused);
    let s = h.state_mut();
    s.editor.step(&mut s.app, 1.0);
    assert_eq!(s.app.clock().time, t, "paused: no time passes");
}

#[test]
fn dragging_a_pose_slider_keys_the_bone_over_its_clip_and_undo_takes_it_back() {
    let mut h = harness("human", Some("walk"));
    let skeleton = entity_with::<Skeleton>(&mut h.state_mut().app);
    // A bone that the walk clip poses, chosen in the bone list.
    let (bone, name) = {
        let world = h.state().app.world();
        let clips = world.get::<tendon_ecs::SkeletonClips>(skeleton).unwrap();
        let walk = clips
            .0
            .iter()
            .find(|c| c.clip.as_deref() == Some("walk"))
            .unwrap();
        let names = &world.get::<Skeleton>(skeleton).unwrap().names;
        let b = walk.bones[0] as usize;
        (b, names[b].clone())
    };
    let clip_pose = h
        .state()
        .app
        .world()
        .get::<Skeleton>(skeleton)
        .unwrap()
        .rig
        .bones[bone]
        .pose;
    h.get_by_label_contains("human (skeleton").click();
    h.run();
    assert_eq!(h.state().editor.selected, Some(skeleton));
    h.get_by_label("bone").click();
    h.run();
    h.get_by_label(&name).click_accesskit();
    h.run();
    h.key_press(egui::Key::Escape);
    h.run();
    assert_eq!(h.state().editor.bone, bone as u32);
    // A real pointer drag along the slider, from its middle to three quarters (90°).
    let rect = h.get_by_role_and_label(Role::Slider, "pose x").rect();
    h.drag_at(rect.center());
    h.run();
    for k in 1..=8 {
        h.hover_at(rect.center() + egui::vec2(rect.width() * 0.25 * k as f32 / 8.0, 0.0));
        h.run();
    }
    h.drop_at(rect.center() + egui::vec2(rect.width() * 0.25, 0.0));
    h.run();
    let s = h.state_mut();
    s.editor.step(&mut s.app, 0.0);
    let pose = s.app.world().get::<Skeleton>(skeleton).unwrap().rig.bones[bone].pose;
    println!("clip pose {clip_pose}, dragged to {pose}");
    assert!(
        pose.x > 45.0 && pose.x < 135.0,
        "dragged to about 90°: {pose}"
    );
    assert_eq!((pose.y, pose.z), (clip_pose.y, clip_pose.z));
    // The bone is keyed at frame 0 on a new track that wins over the clip, in one edit.
    let keys = keys_on(
        &mut s.app,
        skeleton,
        |t| matches!(t, TrackTarget::BonePose(b) if *b as usize == bone),
    );
    assert_eq!(keys, vec![0.0]);
    assert_eq!(s.editor.history.undo_len(), 1, "one drag is one edit");
    h.get_by_label("Undo").click();
    h.run();
    let s = h.state_mut();
    s.editor.step(&mut s.app, 0.0);
    let pose = s.app.world().get::<Skeleton>(skeleton).unwrap().rig.bones[bone].pose;
    assert_eq!(pose, clip_pose, "undo gives the clip back its bone");
    assert!(
        keys_on(&mut s.app, skeleton, |t| matches!(
            t,
            TrackTarget::BonePose(b) if *b as usize == bone
        ))
        .is_empty()
    );
    h.get_by_label("Redo").click();
    h.run();
    let s = h.state_mut();
    s.editor.step(&mut s.app, 0.0);
    let pose = s.app.world().get::<Skeleton>(skeleton).unwrap().rig.bones[bone].pose;
    assert!(pose.x > clip_pose.x + 20.0, "redo: {pose}");
}

#[test]
fn set_clear_and_move_keys_from_the_timeline() {
    let mut h = harness("human", Some("walk"));
    let handle = entity_with::<IkHandle>(&mut h.state_mut().app);
    let translation = |t: &TrackTarget| matches!(t, TrackTarget::Translation);
    let before = keys_on(&mut h.state_mut().app, handle, translation);
    assert_eq!(before.len(), 9, "the circling target has 9 keys");
    h.get_by_label("hand target (IK handle)").click();
    h.run();
    // Frame 18 (0.75 s at 24 fps) has no key: the slider seeks there, and Set key adds one.
    h.get_by_role_and_label(Role::Slider, "frame")
        .set_value_accesskit(18.0);
    h.run();
    assert!((h.state().app.clock().time - 0.75).abs() < 1e-6);
    {
        let s = h.state_mut();
        s.editor.step(&mut s.app, 0.0);
    }
    let at = h
        .state()
        .app
        .world()
        .get::<tendon_ecs::bevy_transform::components::Transform>(handle)
        .unwrap()
        .translation;
    h.get_by_label("Set key").click();
    h.run();
    let keys = keys_on(&mut h.state_mut().app, handle, translation);
    assert_eq!(keys.len(), 10);
    assert!(keys.contains(&0.75));
    // Moving it to frame 30 (1.25 s) keeps its value there.
    h.get_by_role_and_label(Role::SpinButton, "to frame")
        .set_value_accesskit(30.0);
    h.run();
    h.get_by_label("Move key").click();
    h.run();
    let keys = keys_on(&mut h.state_mut().app, handle, translation);
    assert!(!keys.contains(&0.75) && keys.contains(&1.25), "{keys:?}");
    {
        let world = h.state_mut().app.world_mut();
        let mut q = world.query::<(Entity, &SplineTrack)>();
        let (_, t) = q.iter(world).find(|(e, _)| *e == handle).unwrap();
        let tendon_ecs::TrackValue::Vector(v) = t.channel.at(1.25) else {
            panic!()
        };
        assert!((v - at).length() < 1e-6, "{v} vs {at}");
    }
    // Clear key at 1.25 s, then undo it all: back to the nine keys.
    h.get_by_role_and_label(Role::Slider, "frame")
        .set_value_accesskit(30.0);
    h.run();
    h.get_by_label("Clear key").click();
    h.run();
    assert_eq!(
        keys_on(&mut h.state_mut().app, handle, translation).len(),
        9
    );
    for _ in 0..3 {
        h.get_by_label("Undo").click();
        h.run();
    }
    let mut after = keys_on(&mut h.state_mut().app, handle, translation);
    after.sort_by(f32::total_cmp);
    let mut want = before.clone();
    want.sort_by(f32::total_cmp);
    assert_eq!(after, want);
}

#[test]
fn inspector_edits_emitters_solvers_and_weights_with_undo() {
    let mut h = harness("waterfall", None);
    let emitter = entity_with::<tendon_ecs::Emitter>(&mut h.state_mut().app);
    let rate = |h: &Harness<State>| {
        h.state()
            .app
            .world()
            .get::<tendon_ecs::Emitter>(emitter)
            .unwrap()
            .system
            .params()
            .rate
    };
    let before = rate(&h);
    h.get_by_label_contains("emitter (emitter").click();
    h.run();
    h.get_by_role_and_label(Role::Slider, "rate (per second)")
        .set_value_accesskit(250.0);
    h.run();
    assert_eq!(rate(&h), 250.0);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run();
    assert_eq!(rate(&h), before, "ctrl+z undoes");

    // Recompute weights after widening a bone: the body's weights change, undo restores.
    let mut h = harness("human", None);
    let skeleton = entity_with::<Skeleton>(&mut h.state_mut().app);
    let weights = |h: &Harness<State>| {
        h.state()
            .app
            .world()
            .get::<tendon_ecs::SkinnedMesh>(skeleton)
            .unwrap()
            .weights
            .clone()
    };
    let original = weights(&h);
    h.get_by_label_contains("human (skeleton").click();
    h.run();
    let radius = |h: &Harness<State>| {
        h.state()
            .app
            .world()
            .get::<Skeleton>(skeleton)
            .unwrap()
            .rig
            .bones[0]
            .radius
    };
    let r0 = radius(&h);
    h.get_by_role_and_label(Role::SpinButton, "radius")
        .set_value_accesskit((r0 * 3.0) as f64);
    h.run();
    assert!((radius(&h) - r0 * 3.0).abs() < 1e-6);
    h.get_by_label("Recompute weights").click();
    h.run();
    assert_ne!(
        weights(&h),
        original,
        "a wider root bone takes more vertices"
    );
    assert_eq!(h.state().editor.history.undo_len(), 2);
    h.get_by_label("Undo").click();
    h.run();
    assert_eq!(weights(&h), original);
    h.get_by_label("Undo").click();
    h.run();
    assert_eq!(radius(&h), r0);
    // The IK solver choice is an edit too.
    let method = |h: &Harness<State>| {
        h.state()
            .app
            .world()
            .get::<tendon_ecs::IkSolver>(skeleton)
            .unwrap()
            .method
    };
    assert!(matches!(
        method(&h),
        tendon_ecs::IkMethod::LevenbergMarquardt(_)
    ));
    h.get_by_label("IK solver").click();
    h.run();
    h.get_by_label("gradient descent").click_accesskit();
    h.run();
    assert!(matches!(
        method(&h),
        tendon_ecs::IkMethod::GradientDescent(100)
    ));
    h.key_press(egui::Key::Escape);
    h.run();
    h.get_by_label("Undo").click();
    h.run();
    assert!(matches!(
        method(&h),
        tendon_ecs::IkMethod::LevenbergMarquardt(_)
    ));
}

#[test]
fn dragging_an_ik_target_in_the_viewport_keys_it_and_is_one_undo_step() {
    use tendon_ecs::bevy_transform::components::GlobalTransform;
    let mut h = harness("human", Some("idle"));
    let handle = entity_with::<IkHandle>(&mut h.state_mut().app);
    let s = h.state_mut();
    let world = s.app.world_mut();
    let start = world.get::<GlobalTransform>(handle).unwrap().translation();
    let id = egui::Id::unique("drag");
    for k in 1..=5 {
        let to = start + tendon_core::glam::Vec3::new(0.0, 0.02 * k as f32, 0.0);
        s.editor.drag_handle(world, handle, to, id);
    }
    s.editor.history.close();
    assert_eq!(s.editor.history.undo_len(), 1);
    s.editor.step(&mut s.app, 0.0);
    let world = s.app.world_mut();
    let now = world.get::<GlobalTransform>(handle).unwrap().translation();
    assert!(
        (now - start - tendon_core::glam::Vec3::new(0.0, 0.1, 0.0)).length() < 1e-5,
        "{start} -> {now}"
    );
    // The circling target is animated: the drag became a key at time 0.
    let translation = |t: &TrackTarget| matches!(t, TrackTarget::Translation);
    assert!(keys_on(&mut s.app, handle, translation).contains(&0.0));
    // And the IK pulls the hand to it.
    let residual = s.app.stats(0, Default::default()).ik_residual;
    assert!(residual < 1e-3, "{residual}");
    s.editor.history.undo(s.app.world_mut());
    s.editor.step(&mut s.app, 0.0);
    let back = s
        .app
        .world()
        .get::<GlobalTransform>(handle)
        .unwrap()
        .translation();
    assert!((back - start).length() < 1e-6);
}

#[test]
fn the_animation_player_panel_fades_blends_moves_the_root_and_follows() {
    use tendon_ecs::bevy_transform::components::Transform;
    use tendon_ecs::{Animator, Character, FollowClock};
    let mut app = Headless::new();
    let fox = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/Fox.glb");
    tendon_ecs::load::spawn(app.world_mut(), fox, Some("Survey")).unwrap();
    app.tick(0.0);
    let fox = entity_with::<Animator>(&mut app);
    let asset = app.world().get::<Character>(fox).unwrap().0.clone();
    let walk = asset.clip("Walk").unwrap();
    let mut h = harness_of(app);
    h.state_mut().editor.selected = Some(fox);
    h.run();
    let animator = |h: &Harness<State>| {
        h.state()
            .app
            .world()
            .get::<Animator>(fox)
            .unwrap()
            .0
            .clone()
    };
    // A click on a clip cross-fades to it, on the character's own time.
    let label = format!("Walk ({:.2} s)", asset.clips[walk].duration());
    h.get_by_label(&label).click();
    h.run();
    assert!(animator(&h).fading(), "the click starts a fade");
    assert!(h.state().app.world().get::<FollowClock>(fox).is_none());
    for _ in 0..30 {
        h.state_mut().app.tick(1.0 / 60.0);
    }
    let p = animator(&h);
    assert!(!p.fading(), "a 0.3 s fade is over after 0.5 s");
    assert_eq!(p.current().unwrap().clip, walk);
    h.run();
    // Switched by inertialization instead: Run alone at once, the difference decaying.
    h.get_by_label("inertialization").click();
    h.run();
    let run = asset.clip("Run").unwrap();
    let label = format!("Run ({:.2} s)", asset.clips[run].duration());
    h.get_by_label(&label).click();
    h.run();
    let p = animator(&h);
    assert!(!p.fading() && p.inertialization().is_some());
    assert_eq!(p.weights().map(|(c, _)| c.clip).collect::<Vec<_>>(), [run]);
    for _ in 0..30 {
        h.state_mut().app.tick(1.0 / 60.0);
    }
    assert!(animator(&h).inertialization().is_none(), "over after 0.5 s");
    h.get_by_label("cross-fade").click();
    h.run();
    // The blend space: the first two clips at 0 and 1, the parameter at 0.5.
    h.get_by_label("Play blend").click();
    h.run();
    let p = animator(&h);
    assert!(p.blend_phase().is_some());
    let weights: Vec<(usize, f32)> = p.weights().map(|(c, w)| (c.clip, w)).collect();
    assert_eq!(weights, [(0, 0.5), (1, 0.5)]);
    // Root motion on joint 0 (the rig's root), and off again.
    h.get_by_label("root motion").click();
    h.run();
    assert_eq!(animator(&h).root_motion.map(|r| r.joint), Some(0));
    h.get_by_label("root motion").click();
    h.run();
    assert!(animator(&h).root_motion.is_none());
    // The camera follows the character by what it moved.
    h.get_by_label("camera follows").click();
    h.run();
    let s = h.state_mut();
    assert_eq!(s.editor.player.follow, Some(fox));
    assert_eq!(
        s.editor.follow_step(s.app.world()),
        tendon_core::glam::Vec3::ZERO
    );
    s.app
        .world_mut()
        .get_mut::<Transform>(fox)
        .unwrap()
        .translation
        .x += 2.0;
    s.app.tick(0.0);
    let step = s.editor.follow_step(s.app.world());
    assert!((step.x - 2.0).abs() < 1e-5 && step.y.abs() < 1e-5, "{step}");
}

#[test]
fn the_timeline_ruler_scrubs_and_its_loop_handles_set_the_range() {
    let mut h = harness("human", Some("walk"));
    let end = tendon_ecs::edit::animation_end(h.state_mut().app.world_mut());
    assert!(end > 0.5, "the walk's keys span {end} s");
    let fps = h.state().app.clock().frame_rate;
    let ruler = h
        .get_by_role_and_label(Role::Slider, "timeline ruler")
        .rect();
    let at = |f: f32| egui::pos2(ruler.left() + ruler.width() * f, ruler.center().y);
    // A click a quarter along seeks to the frame there: the ruler spans the animation.
    h.drag_at(at(0.25));
    h.run();
    h.drop_at(at(0.25));
    h.run();
    let t = h.state().app.clock().time as f32;
    assert!(
        (t - 0.25 * end).abs() <= 0.5 / fps + 1e-4,
        "{t} vs {}",
        0.25 * end
    );
    // Looping shades 0..end; dragging the end handle to the middle ends the loop there.
    h.get_by_label("Loop").click();
    h.run();
    assert_eq!(h.state().app.clock().loop_range, Some((0.0, end)));
    h.drag_at(at(1.0) - egui::vec2(1.0, 0.0));
    h.run();
    for k in 1..=6 {
        h.hover_at(at(1.0 - 0.5 * k as f32 / 6.0));
        h.run();
    }
    h.drop_at(at(0.5));
    h.run();
    let (a, b) = h.state().app.clock().loop_range.unwrap();
    assert_eq!(a, 0.0);
    assert!((b - 0.5 * end).abs() < 0.02 * end, "loop end {b} of {end}");
}

#[test]
fn selecting_something_does_not_resize_the_viewport() {
    struct Measured {
        editor: Editor,
        app: Headless,
        viewport: egui::Rect,
    }
    let mut app = Headless::new();
    scenes::spawn(app.world_mut(), "default", None).unwrap();
    app.tick(0.0);
    let mut h = Harness::builder()
        .with_size([1280.0, 800.0])
        .build_ui_state(
            |ui, s: &mut Measured| {
                s.editor.ui(ui, &mut s.app);
                s.viewport = ui.available_rect_before_wrap();
            },
            Measured {
                editor: Editor::default(),
                app,
                viewport: egui::Rect::NOTHING,
            },
        );
    h.run();
    let before = h.state().viewport;
    assert!(before.width() > 600.0, "{before:?}");
    for label in ["human (skeleton", "emitter (emitter", "hand target (IK"] {
        h.get_by_label_contains(label).click();
        h.run();
        // The inspector's content grew it by 96 px before its width was fixed, and a
        // transform row sized by its digits (the emitter's) by 3.8 px before its fields
        // shared the width.
        let now = h.state().viewport;
        let moved = (now.min - before.min)
            .length()
            .max((now.max - before.max).length());
        assert!(
            moved < 0.01,
            "after selecting {label}: {now:?} was {before:?}"
        );
    }
}

#[test]
fn a_skeleton_goes_onto_the_animation_player_and_cross_fades_its_clips() {
    use tendon_ecs::{Animator, Character, FollowClock};
    let mut h = harness("human", None);
    h.get_by_label_contains("human (skeleton").click();
    h.run();
    h.get_by_label("Animation player").click();
    h.run();
    h.get_by_label("Play through the animation player").click();
    h.run();
    let body = entity_with::<Skeleton>(&mut h.state_mut().app);
    let world = h.state().app.world();
    assert!(world.get::<Animator>(body).is_some());
    assert!(world.get::<FollowClock>(body).is_some());
    let asset = world.get::<Character>(body).unwrap().0.clone();
    let idle = asset.clip("idle").unwrap();
    // Its clips are listed like a glTF character's: a click cross-fades to one.
    h.get_by_label(&format!("idle ({:.2} s)", asset.clips[idle].duration()))
        .click();
    h.run();
    let world = h.state().app.world();
    let p = &world.get::<Animator>(body).unwrap().0;
    assert!(p.fading(), "the click starts a fade");
    assert!(world.get::<FollowClock>(body).is_none());
}

/// What the systems warn about while the viewer plays (an emitter at its particle
/// limit) reaches the status line.
#[test]
fn an_emitter_at_its_limit_is_told_in_the_status_line() {
    use tendon_core::particles::{EmitterParams, ParticleLimits, ParticleSystem};
    use tendon_ecs::Emitter;
    use tendon_ecs::bevy_ecs::name::Name;
    let mut app = Headless::new();
    let limits = ParticleLimits {
        max_alive: 100,
        max_spawns_per_step: 1000,
    };
    let params = EmitterParams {
        rate: 10_000.0,
        lifetime: 100.0,
        ..Default::default()
    };
    app.world_mut().spawn((
        Name::new("fountain"),
        Emitter {
            system: ParticleSystem::with_limits(params, limits).unwrap(),
        },
    ));
    let mut editor = Editor::default();
    assert!(editor.status.is_empty());
    editor.step(&mut app, 0.1);
    assert!(
        editor
            .status
            .starts_with("fountain: emitter reached its limit of particles alive"),
        "{}",
        editor.status
    );
}

#[test]
fn the_state_machine_panel_sets_parameters_and_fires_triggers() {
    use tendon_ecs::StateMachine;
    let (app, fox) = fox_running_its_machine();
    let mut h = harness_of(app);
    h.state_mut().editor.selected = Some(fox);
    h.run();
    let state = |h: &Harness<State>| {
        h.state()
            .app
            .world()
            .get::<StateMachine>(fox)
            .unwrap()
            .state()
            .to_owned()
    };
    assert_eq!(state(&h), "idle");
    assert!(h.query_by_label_contains("state `idle`").is_some());
    // The speed slider: set it past the walk threshold by keyboard (focus, then the
    // right arrow steps it up), tick, and the machine is moving.
    // (The machine's panel comes first; the player's below has a speed slider too.)
    let slider = h
        .get_all_by_role_and_label(egui::accesskit::Role::Slider, "speed")
        .next()
        .unwrap();
    slider.focus();
    h.run();
    for _ in 0..5 {
        h.key_press(egui::Key::ArrowRight);
        h.run();
    }
    let speed = h
        .state()
        .app
        .world()
        .get::<StateMachine>(fox)
        .unwrap()
        .machine
        .value(0);
    assert!(speed.is_some_and(|s| s > 0.1), "{speed:?}");
    h.state_mut().app.tick(1.0 / 60.0);
    h.run();
    assert_eq!(state(&h), "move");
    assert!(h.query_by_label_contains("state `move`").is_some());
    // The survey button fires the trigger: the next tick looks around.
    h.get_by_label("survey").click();
    h.run();
    h.state_mut().app.tick(1.0 / 60.0);
    h.run();
    assert_eq!(state(&h), "look");
    assert!(h.query_by_label_contains("into `look`").is_some());
}

#[test]
fn the_keys_drive_a_character_through_its_state_machine() {
    use tendon_ecs::StateMachine;
    use tendon_ecs::bevy_transform::components::Transform;
    use tendon_editor::DriveKeys;
    let (mut app, fox) = fox_running_its_machine();
    let mut editor = Editor::default();
    let dt = 1.0 / 60.0;
    let frame = |app: &mut Headless, editor: &mut Editor, keys: DriveKeys| {
        assert!(editor.drive(app.world_mut(), fox, keys, dt));
        app.tick(dt);
    };
    let state = |app: &Headless| {
        app.world()
            .get::<StateMachine>(fox)
            .unwrap()
            .state()
            .to_owned()
    };
    let at = |app: &Headless| *app.world().get::<Transform>(fox).unwrap();
    let start = at(&app);
    // Forward held for a second: the speed eases up to the top of the machine's range
    // (the run at 3) and the Fox leaves idle for its walk/run blend, moving forward.
    let forward = DriveKeys {
        forward: true,
        ..Default::default()
    };
    for _ in 0..60 {
        frame(&mut app, &mut editor, forward);
    }
    let speed = app
        .world()
        .get::<StateMachine>(fox)
        .unwrap()
        .machine
        .value(0)
        .unwrap();
    assert!((speed - 3.0).abs() < 0.06, "{speed}");
    assert_eq!(state(&app), "move");
    let moved = at(&app).translation - start.translation;
    assert!(moved.z > 0.0 && moved.x.abs() < 1e-3, "{moved}");
    assert_eq!(editor.player.follow, Some(fox), "the camera follows it");
    // Turning left for half a second turns it by DRIVE_TURN / 2 about +y.
    let before = at(&app).rotation;
    let left = DriveKeys {
        forward: true,
        left: true,
        ..Default::default()
    };
    for _ in 0..30 {
        frame(&mut app, &mut editor, left);
    }
    let turned = before.angle_between(at(&app).rotation);
    assert!(
        (turned - tendon_editor::editor::DRIVE_TURN * 0.5).abs() < 1e-3,
        "{turned}"
    );
    // Space fires the first trigger (survey): the Fox stops to look around, in place.
    frame(
        &mut app,
        &mut editor,
        DriveKeys {
            action: true,
            forward: true,
            ..Default::default()
        },
    );
    assert_eq!(state(&app), "look");
    let here = at(&app).translation;
    frame(&mut app, &mut editor, forward);
    assert_eq!(at(&app).translation, here, "no walking while it looks");
    // Letting go eases the speed back to 0 within a second.
    for _ in 0..70 {
        frame(&mut app, &mut editor, DriveKeys::default());
    }
    let speed = app
        .world()
        .get::<StateMachine>(fox)
        .unwrap()
        .machine
        .value(0)
        .unwrap();
    assert_eq!(speed, 0.0);
}
