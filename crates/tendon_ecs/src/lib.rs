//! Tendon's runtime on bevy_ecs: the pipeline's components, five chained system sets
//! (Animate → FK → IK → Skin → Simulate), the [`Clock`], a [`Headless`] runner, the
//! example scenes, files spawned into a world ([`load`]) and worlds baked back into
//! files ([`bake`](mod@bake)).
//!
//! [`TendonPlugin`] works in Tendon's own runner and in a Bevy app alike (it uses
//! bevy_app's `PostUpdate` schedule around bevy_transform's propagation, and
//! bevy_transform's `Transform`/`GlobalTransform`). In a Bevy app with bevy_time the
//! [`Clock`] follows `Time`; the headless runner advances it itself.
//!
//! Every system is thin: it gathers components, runs `tendon_core` on them and writes
//! the results back. Work on independent entities runs in parallel on rayon's pool and
//! gives the same bits on any number of threads.

#![warn(missing_docs)]

pub mod bake;
mod character;
mod clock;
mod components;
pub mod edit;
pub mod load;
mod runner;
pub mod scenes;
mod snapshot;
mod systems;
pub mod threads;

use bevy_app::{App, Plugin, PostUpdate, PreUpdate};
use bevy_ecs::prelude::*;
use bevy_time::Time;
use bevy_transform::TransformPlugin;
use bevy_transform::systems::{
    StaticTransformOptimizations, mark_dirty_trees, propagate_parent_transforms,
    sync_simple_transforms,
};

pub use bevy_transform::TransformSystems;
pub use character::{
    AnimationEvent, Animator, Character, CharacterAsset, CharacterPose, CharacterSkin, ClockBlend,
    FollowClock, UNNAMED_CLIP, animate_characters, follow_joints, play_skeleton_clips,
    pose_characters, pose_skeletons, rig_skeletons, root_motion_root, skeleton_clips,
};
pub use clock::Clock;
pub use components::*;
pub use runner::{Headless, RealTime, TickStats};
pub use snapshot::{JointState, MeshState, ParticleState, SkeletonState, Snapshot, snapshot};
pub use systems::{
    ActiveClip, Warnings, animate_setters, animate_skeleton_clips, animate_tracks,
    inverse_kinematics, move_colliders, simulate_particles, skin_meshes,
};

pub use bevy_app;
pub use bevy_ecs;
pub use bevy_time;
pub use bevy_transform;
pub use tendon_core;
pub use tendon_io;

/// The five stages of a tick, in this order, in bevy_app's `PostUpdate` schedule:
/// [`TendonSet::Animate`] runs before bevy_transform's [`TransformSystems::Propagate`]
/// and [`TendonSet::Fk`] after it, so game code in `Update` (moving an IK target, say)
/// is seen by the same frame, and game code can order itself against either set.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TendonSet {
    /// Sample tracks and clips at the clock's time.
    Animate,
    /// Pose every skeleton (after transform propagation).
    Fk,
    /// Solve IK handles, then redo the FK they invalidate.
    Ik,
    /// Place joint followers; skin meshes into world space; refit deforming and moving
    /// colliders.
    Skin,
    /// Step particles against this tick's colliders.
    Simulate,
}

/// Adds Tendon's resources and systems to an app (`PostUpdate` schedule, ordered around
/// [`TransformSystems::Propagate`]).
///
/// In a Bevy app with `TransformPlugin`, Bevy's propagation is the one that runs: Tendon
/// adds none of its own. Without it (Tendon's [`Headless`] runner) Tendon adds the same
/// propagation systems in that set ([`OwnPropagation`] says which). With bevy_time's
/// `TimePlugin`, the [`Clock`] advances by `Time`'s delta in `PreUpdate`, so game code
/// in `Update` sees this frame's time; without it, whoever runs the app advances the
/// clock (the [`Headless`] runner does, before each update).
///
/// ```
/// use tendon_ecs::bevy_app::App;
/// use tendon_ecs::{Clock, TendonPlugin, scenes};
///
/// let mut app = App::new();
/// app.add_plugins(TendonPlugin);
/// scenes::spawn(app.world_mut(), "human", None).unwrap();
/// app.world_mut().resource_mut::<Clock>().advance(0.5);
/// app.update();
/// assert_eq!(app.world().resource::<Clock>().time, 0.5);
/// ```
#[derive(Debug, Default, Clone, Copy)]
pub struct TendonPlugin;

/// True while Tendon runs bevy_transform's propagation itself: an app without
/// `TransformPlugin`. Set by [`TendonPlugin`]; with `TransformPlugin`, Bevy's
/// propagation is the only one.
#[derive(Resource, Debug, Clone, Copy, PartialEq, Eq)]
pub struct OwnPropagation(pub bool);

/// `PreUpdate`: the clock follows bevy_time's `Time` (virtual time: paused and
/// scaled as the app says), on top of the clock's own speed and pause.
pub fn advance_clock_from_time(time: Res<Time>, mut clock: ResMut<Clock>) {
    clock.advance(time.delta_secs_f64());
}

impl Plugin for TendonPlugin {
    fn build(&self, app: &mut App) {
        use TendonSet::*;
        app.add_systems(
            PreUpdate,
            advance_clock_from_time.run_if(resource_exists::<Time>),
        )
        .add_message::<AnimationEvent>()
        .init_resource::<Clock>()
        .init_resource::<ActiveClip>()
        .init_resource::<Warnings>()
        .init_resource::<StaticTransformOptimizations>()
        .configure_sets(
            PostUpdate,
            (
                Animate.before(TransformSystems::Propagate),
                (Fk, Ik, Skin, Simulate)
                    .chain()
                    .after(TransformSystems::Propagate)
                    .after(Animate),
            ),
        )
        .add_systems(
            PostUpdate,
            (
                // Skeletons' rigs (and played skeletons' clips) as edits left them.
                rig_skeletons,
                // Clips first, so a track on a bone (an edit keyed over a clip) wins.
                animate_skeleton_clips,
                animate_characters,
                animate_tracks,
                animate_setters,
                // Last: the bones as clips, tracks and setters left them.
                pose_skeletons,
            )
                .chain()
                .in_set(Animate),
        )
        .add_systems(PostUpdate, pose_characters.in_set(Fk))
        .add_systems(PostUpdate, inverse_kinematics.in_set(Ik))
        .add_systems(
            PostUpdate,
            (follow_joints, skin_meshes, move_colliders)
                .chain()
                .in_set(Skin),
        )
        .add_systems(PostUpdate, simulate_particles.in_set(Simulate));
        if app.is_plugin_added::<TransformPlugin>() {
            app.insert_resource(OwnPropagation(false));
        } else {
            app.insert_resource(OwnPropagation(true)).add_systems(
                PostUpdate,
                (
                    mark_dirty_trees,
                    propagate_parent_transforms,
                    sync_simple_transforms,
                )
                    .chain()
                    .in_set(TransformSystems::Propagate)
                    .run_if(|own: Res<OwnPropagation>| own.0),
            );
        }
    }

    fn finish(&self, app: &mut App) {
        // Every plugin is built by now: a TransformPlugin added after this one
        // propagates, so Tendon's copy stands down.
        if app.is_plugin_added::<TransformPlugin>() {
            app.insert_resource(OwnPropagation(false));
        }
    }
}
