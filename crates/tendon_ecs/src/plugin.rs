//! [`TendonPlugin`]: Tendon's resources and systems in an app, in five chained
//! [`TendonSet`]s around bevy_transform's propagation.

use bevy_app::{App, Plugin, PostUpdate, PreUpdate};
use bevy_ecs::prelude::*;
use bevy_time::Time;
use bevy_transform::TransformPlugin;
use bevy_transform::TransformSystems;
use bevy_transform::systems::{
    StaticTransformOptimizations, mark_dirty_trees, propagate_parent_transforms,
    sync_simple_transforms,
};

use crate::character::{AnimationEvent, animate_characters, follow_joints, pose_characters};
use crate::clock::{Clock, advance_clock_from_time};
use crate::collider::move_colliders;
use crate::ik::{animate_ik_tracks, inverse_kinematics};
use crate::limbs::{follow_ground, place_feet, solve_limbs};
use crate::particles::{animate_emitter_tracks, simulate_particles};
use crate::skeleton::{animate_bone_tracks, animate_skeleton_clips, pose_skeletons, rig_skeletons};
use crate::skin::{animate_morph_tracks, skin_meshes};
use crate::tracks::{ActiveClip, animate_setters, animate_tracks};
use crate::warnings::Warnings;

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
/// adds none of its own. Without it (Tendon's [`Headless`](crate::Headless) runner) Tendon adds the same
/// propagation systems in that set ([`OwnPropagation`] says which). With bevy_time's
/// `TimePlugin`, the [`Clock`] advances by `Time`'s delta in `PreUpdate`, so game code
/// in `Update` sees this frame's time; without it, whoever runs the app advances the
/// clock (the [`Headless`](crate::Headless) runner does, before each update).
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

impl Plugin for TendonPlugin {
    fn build(&self, app: &mut App) {
        use TendonSet::*;
        app.add_systems(
            PreUpdate,
            advance_clock_from_time.run_if(resource_exists::<Time>),
        )
        .add_message::<AnimationEvent>()
        .add_message::<crate::states::StateChanged>()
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
                // Each target's tracks, by the file of the component they drive.
                animate_tracks,
                animate_bone_tracks,
                animate_ik_tracks,
                animate_morph_tracks,
                animate_emitter_tracks,
                animate_setters,
                // Walkers onto the ground under them, after their tracks placed them.
                follow_ground,
                // Last: the bones as clips, tracks and setters left them.
                pose_skeletons,
            )
                .chain()
                .in_set(Animate),
        )
        // Rigid colliders follow their entity before IK too, so feet stand on where
        // the ground is this tick (the Skin set refits them again after joints move).
        .add_systems(PostUpdate, (pose_characters, move_colliders).in_set(Fk))
        .add_systems(
            PostUpdate,
            (inverse_kinematics, place_feet, solve_limbs)
                .chain()
                .in_set(Ik),
        )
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
