//! Tendon's runtime on bevy_ecs: the pipeline's components, five chained system sets
//! (Animate → FK → IK → Skin → Simulate), the [`Clock`], a [`Headless`] runner and the
//! example scenes.
//!
//! [`TendonPlugin`] works in Tendon's own runner and in a Bevy app alike (it uses
//! bevy_app's `Update` schedule and bevy_transform's `Transform`/`GlobalTransform`).
//! In a Bevy app, advance the [`Clock`] before [`TendonSet::Animate`] (for example
//! with bevy_time's delta); the headless runner does it for you.
//!
//! Every system is thin: it gathers components, runs `tendon_core` on them and writes
//! the results back. Work on independent entities runs in parallel on rayon's pool and
//! gives the same bits on any number of threads.

#![warn(missing_docs)]

mod clock;
mod components;
mod runner;
pub mod scenes;
mod snapshot;
mod systems;

use bevy_app::{App, Plugin, Update};
use bevy_ecs::prelude::*;
use bevy_transform::systems::{
    StaticTransformOptimizations, mark_dirty_trees, propagate_parent_transforms,
    sync_simple_transforms,
};

pub use clock::Clock;
pub use components::*;
pub use runner::{Headless, TickStats};
pub use snapshot::{JointState, MeshState, ParticleState, SkeletonState, Snapshot, snapshot};
pub use systems::{
    ActiveClip, Warnings, animate_setters, animate_skeleton_clips, animate_tracks, follow_joints,
    forward_kinematics, inverse_kinematics, move_colliders, simulate_particles, skin_meshes,
};

pub use bevy_app;
pub use bevy_ecs;
pub use bevy_transform;
pub use tendon_core;

/// The five stages of a tick, in this order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TendonSet {
    /// Sample tracks and clips at the clock's time.
    Animate,
    /// Propagate transforms, then pose every skeleton.
    Fk,
    /// Solve IK handles, then redo the FK they invalidate.
    Ik,
    /// Place joint followers; skin meshes into world space; refit deforming and moving
    /// colliders.
    Skin,
    /// Step particles against this tick's colliders.
    Simulate,
}

/// Adds Tendon's resources and systems to an app (`Update` schedule).
#[derive(Debug, Default, Clone, Copy)]
pub struct TendonPlugin;

impl Plugin for TendonPlugin {
    fn build(&self, app: &mut App) {
        use TendonSet::*;
        app.init_resource::<Clock>()
            .init_resource::<ActiveClip>()
            .init_resource::<Warnings>()
            .init_resource::<StaticTransformOptimizations>()
            .configure_sets(Update, (Animate, Fk, Ik, Skin, Simulate).chain())
            .add_systems(
                Update,
                // Clips first, so a track on a bone (an edit keyed over a clip) wins.
                (animate_skeleton_clips, animate_tracks, animate_setters)
                    .chain()
                    .in_set(Animate),
            )
            .add_systems(
                Update,
                (
                    mark_dirty_trees,
                    propagate_parent_transforms,
                    sync_simple_transforms,
                    forward_kinematics,
                )
                    .chain()
                    .in_set(Fk),
            )
            .add_systems(Update, inverse_kinematics.in_set(Ik))
            .add_systems(
                Update,
                (follow_joints, skin_meshes, move_colliders)
                    .chain()
                    .in_set(Skin),
            )
            .add_systems(Update, simulate_particles.in_set(Simulate));
    }
}
