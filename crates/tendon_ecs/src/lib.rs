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
//!
//! One file per concept, each with its components and systems; none imports a file
//! built on it:
//!
//! | file | what |
//! |---|---|
//! | `clock.rs`, `warnings.rs` | the [`Clock`]; [`Warnings`] about broken data, once each |
//! | `character.rs` | [`Character`], [`Animator`], [`CharacterPose`], [`CharacterSkin`], [`Joint`]: the player, FK, skin palettes, joint followers |
//! | `tracks.rs` | [`SplineTrack`] and its channels; the transform and setter targets; [`PlayingTracks`], which every target's system samples through |
//! | `skeleton.rs` | Scotty3D's bone model ([`Skeleton`], [`SkeletonClips`]), its bone tracks, and how it plays as a character |
//! | `ik.rs` | [`IkSolver`], [`IkHandle`]: Scotty3D's handles on its skeletons |
//! | `limbs.rs` | [`LimbIk`], [`LookAt`], [`FootPlacement`], [`GroundFollow`], [`IkBlend`]: analytic IK on any character, feet on the ground |
//! | `states.rs` | [`StateMachine`] on a character: states, parameters, transitions; [`StateChanged`] |
//! | `collider.rs` | [`Collider`]: fixed, moving and skinned |
//! | `skin.rs` | [`SkinnedMesh`], [`JointSkin`], [`MorphTargets`], [`MorphWeights`] and their tracks |
//! | `mesh.rs` | [`RigidMesh`], [`MeshColor`], [`Surface`] |
//! | `particles.rs` | [`Emitter`] and its tracks; the Simulate set |
//! | `plugin.rs` | [`TendonPlugin`]: the systems in the five [`TendonSet`]s |
//! | `runner.rs`, `threads.rs` | the [`Headless`] runner, worker pools |
//! | `load/`, `bake.rs`, `snapshot.rs`, `edit.rs`, `scenes.rs` | files into a world (with [`load::LoadOptions`]), worlds into glTF, plain-data snapshots, the editing model, the built-in scenes |

#![warn(missing_docs)]

pub mod bake;
mod character;
mod clock;
mod collider;
pub mod edit;
mod ik;
mod limbs;
pub mod load;
mod mesh;
mod particles;
mod plugin;
mod runner;
pub mod scenes;
mod skeleton;
mod skin;
mod snapshot;
mod states;
pub mod threads;
mod tracks;
mod warnings;

pub use bevy_transform::TransformSystems;
pub use character::{
    AnimationEvent, Animator, Character, CharacterAsset, CharacterPose, CharacterSkin, ClockBlend,
    FollowClock, Joint, animate_characters, follow_joints, pose_characters,
};
pub use clock::{Clock, advance_clock_from_time};
pub use collider::{Collider, move_colliders};
pub use ik::{IkHandle, IkMethod, IkSolver, animate_ik_tracks, inverse_kinematics};
pub use limbs::{
    FootPlacement, GroundFollow, IkBlend, JointRef, LimbError, LimbIk, LookAt, ResolvedFeet,
    follow_ground, place_feet, solve_limbs,
};
pub use load::LoadLimits;
pub use mesh::{MeshColor, RigidMesh, Surface};
pub use particles::{Emitter, Particle, animate_emitter_tracks, simulate_particles};
pub use plugin::{OwnPropagation, TendonPlugin, TendonSet};
pub use runner::{Headless, RealTime, TickStats};
pub use skeleton::{
    AddedClips, Skeleton, SkeletonClip, SkeletonClips, UNNAMED_CLIP, animate_bone_tracks,
    animate_skeleton_clips, play_skeleton_clips, pose_skeletons, rig_skeletons, root_motion_root,
    skeleton_clips,
};
pub use skin::{
    JointSkin, MorphTargets, MorphWeights, PaletteSources, SkinTarget, SkinWeights, SkinnedMesh,
    animate_morph_tracks, skin_meshes,
};
pub use snapshot::{JointState, MeshState, ParticleState, SkeletonState, Snapshot, snapshot};
pub use states::{StateChanged, StateHistory, StateMachine};
pub use tracks::{
    ActiveClip, Channel, Extrapolation, KeyError, KeyUnit, PlayingTracks, Setter, SplineTrack,
    TrackTarget, TrackValue, animate_setters, animate_tracks,
};
pub use warnings::Warnings;

pub use bevy_app;
pub use bevy_ecs;
pub use bevy_time;
pub use bevy_transform;
pub use tendon_core;
pub use tendon_io;
