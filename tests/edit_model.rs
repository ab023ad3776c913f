//! The editing model without a UI (`tendon_ecs::edit`): keys where animated, sets
//! elsewhere, merges a widget's edits, undoes and redoes, recomputes weights.

use tendon_core::glam::Vec3;
use tendon_ecs::bevy_ecs::prelude::*;
use tendon_ecs::bevy_transform::components::Transform;
use tendon_ecs::edit::{Edit, History, Prop, animation_end, prop_edit, recompute_weights};
use tendon_ecs::{Headless, IkHandle, Skeleton, SplineTrack, TrackValue, scenes};

/// The one entity with component `C`.
fn the<C: Component>(world: &mut World) -> Entity {
    world
        .query_filtered::<Entity, With<C>>()
        .single(world)
        .unwrap()
}

fn human() -> Headless {
    let mut app = Headless::new();
    scenes::spawn(app.world_mut(), "human", Some("walk")).unwrap();
    app.tick(0.0);
    app
}

#[test]
fn an_animated_property_is_keyed_and_a_still_one_is_set() {
    let mut app = human();
    let world = app.world_mut();
    let handle = the::<IkHandle>(world);
    let body = the::<Skeleton>(world);
    let original = world.get::<Transform>(handle).unwrap().translation;
    // The hand target has a track: the edit keys it.
    let to = Vec3::new(-0.2, 1.3, 0.4);
    let edit = prop_edit(world, handle, Prop::Translation, TrackValue::Vector(to))
        .unwrap()
        .unwrap();
    assert!(matches!(edit, Edit::Track { .. }), "{edit:?}");
    let mut history = History::default();
    history.record(world, edit, None);
    app.tick(0.0);
    let at = app.world().get::<Transform>(handle).unwrap().translation;
    assert!((at - to).length() < 1e-6, "{at}");

    // The body's scale has no track: the edit sets it.
    let world = app.world_mut();
    let edit = prop_edit(
        world,
        body,
        Prop::Scale,
        TrackValue::Vector(Vec3::splat(2.0)),
    )
    .unwrap()
    .unwrap();
    assert!(matches!(edit, Edit::Transform { .. }), "{edit:?}");
    history.record(world, edit, None);
    assert_eq!(
        world.get::<Transform>(body).unwrap().scale,
        Vec3::splat(2.0)
    );

    assert!(history.undo(world));
    assert_eq!(world.get::<Transform>(body).unwrap().scale, Vec3::ONE);
    assert!(history.undo(world));
    app.tick(0.0);
    let back = app.world().get::<Transform>(handle).unwrap().translation;
    // The key is gone: the track gives what it gave before the edit.
    assert!(
        (back - original).length() < 1e-6,
        "{back} against {original}"
    );
    assert!((back - to).length() > 1e-3, "the key is gone: {back}");
    let world = app.world_mut();
    assert!(history.redo(world));
    assert_eq!(history.undo_len(), 1);
}

#[test]
fn one_widget_makes_one_undo_step_until_closed() {
    let mut app = human();
    let world = app.world_mut();
    let body = the::<Skeleton>(world);
    let mut history = History::default();
    for x in [1.0, 2.0, 3.0] {
        let edit = prop_edit(world, body, Prop::Scale, TrackValue::Vector(Vec3::splat(x)))
            .unwrap()
            .unwrap();
        history.record(world, edit, Some(7));
    }
    assert_eq!(history.undo_len(), 1);
    history.close();
    let edit = prop_edit(world, body, Prop::Scale, TrackValue::Vector(Vec3::ONE))
        .unwrap()
        .unwrap();
    history.record(world, edit, Some(7));
    assert_eq!(history.undo_len(), 2);
    history.undo(world);
    assert_eq!(
        world.get::<Transform>(body).unwrap().scale,
        Vec3::splat(3.0)
    );
    history.undo(world);
    assert_eq!(world.get::<Transform>(body).unwrap().scale, Vec3::ONE);
}

#[test]
fn weights_recompute_as_one_edit_and_the_range_covers_the_clips() {
    let mut app = human();
    let world = app.world_mut();
    let body = the::<Skeleton>(world);
    let Some(Edit::Group(edits)) = recompute_weights(world, body).unwrap() else {
        panic!("one group");
    };
    assert_eq!(edits.len(), 1);
    assert!(matches!(edits[0], Edit::Weights { .. }));
    let end = animation_end(world);
    // The latest of every track's last key and every skeleton clip's end, in seconds.
    let rate = world.resource::<tendon_ecs::Clock>().frame_rate;
    let tracks: Vec<f32> = world
        .query::<&SplineTrack>()
        .iter(world)
        .filter_map(|t| {
            t.channel
                .key_times()
                .last()
                .map(|&k| t.keys.to_seconds(k, rate))
        })
        .collect();
    let clips: Vec<f32> = world
        .query::<&tendon_ecs::SkeletonClips>()
        .iter(world)
        .flat_map(|c| c.0.iter())
        .map(|c| c.keys.to_seconds(c.start + c.length, rate))
        .collect();
    let wanted = tracks.iter().chain(&clips).copied().fold(1.0f32, f32::max);
    assert!(!clips.is_empty(), "the human walks by a clip");
    assert_eq!(
        end,
        wanted,
        "{end} over {} tracks and clips {clips:?}",
        tracks.len()
    );
}

#[test]
fn a_files_characters_have_timeline_rows_and_set_the_range() {
    let fox = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/Fox.glb");
    let mut app = Headless::new();
    tendon_ecs::load::spawn(app.world_mut(), fox.to_str().unwrap(), Some("Run")).unwrap();
    app.tick(0.0);
    let world = app.world_mut();
    let character = the::<tendon_ecs::Character>(world);
    let rows = tendon_ecs::edit::keyed_entities(world);
    let (_, keys) = rows.iter().find(|(e, _)| *e == character).expect("a row");
    let asset = tendon_io::gltf::load(&fox).unwrap();
    let run = &asset.clips[asset.clip("Run").unwrap()];
    assert_eq!(keys.first().copied(), Some(0.0));
    assert_eq!(keys.last().copied(), Some(run.duration));
    assert_eq!(animation_end(world), run.duration.max(1.0));
}
