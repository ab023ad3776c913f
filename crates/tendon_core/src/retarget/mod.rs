//! Retargeting: one rig's motion on another rig ([`Retargeter`]), through a
//! [`BoneMap`] made from names under the usual conventions, chains and an explicit map.
//!
//! Each mapped target bone turns, in the character's space, by the rotation its source
//! turned by from the source's retarget pose (its rest pose), after the target's own
//! rest pose has been turned so its bones point where the source's point at rest: so
//! rigs bound in different poses (T against A) and with different bone axes move
//! alike, each mapped bone pointing the way its source points. A target joint between
//! two mapped ones on a chain takes the motion at the same share of the source chain's
//! length (a spine of 3 bones drives one of 2 or 4). The hips carry the translation,
//! scaled by the ratio of the hips' heights (horizontally and vertically on their own);
//! and after that FK pass each leg is solved by two-bone IK so the foot goes where the
//! source's goes, scaled, and planted feet stay planted on a taller or shorter body.
//!
//! ```
//! use tendon_core::glam::{Quat, Vec3};
//! use tendon_core::retarget::{BoneMap, RetargetOptions, Retargeter};
//! use tendon_core::skeleton::{JointRig, NO_PARENT, Transform};
//!
//! // A two-joint arm, and a copy twice its size with other names.
//! let rig = |names: [&str; 2], s: f32| JointRig {
//!     names: names.map(String::from).to_vec(),
//!     parents: vec![NO_PARENT, 0],
//!     rest: vec![
//!         Transform::from_translation(Vec3::Y * s),
//!         Transform::from_translation(Vec3::X * s),
//!     ],
//! };
//! let source = rig(["mixamorig:Hips", "mixamorig:Spine"], 1.0);
//! let target = rig(["pelvis", "spine_01"], 2.0);
//! let map = BoneMap::new(&source, &target, &[]).unwrap();
//! let r = Retargeter::new(&source, &target, map, RetargetOptions::default()).unwrap();
//! let mut pose = source.rest.clone();
//! pose[1].rotation = Quat::from_rotation_z(0.5);
//! let mut out = target.rest.clone();
//! r.run(&pose, &mut out).unwrap();
//! assert!(out[1].rotation.angle_between(pose[1].rotation) < 1e-6);
//! ```

mod job;
mod map;
mod names;

pub use job::{RetargetOptions, RetargetScratch, Retargeter};
pub use map::{BoneMap, ExplicitMap, MappedBy, SourcePoint};
pub use names::{JointName, Part, Region, Side};

/// What stops a retarget, named.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RetargetError {
    /// A map names a joint its rig does not have.
    #[error("the map names {side} joint '{name}', which the {side} rig does not have")]
    UnknownJoint {
        /// `source` or `target`.
        side: &'static str,
        /// The name.
        name: String,
    },
    /// No joint of the target could be mapped.
    #[error(
        "no joint of the target ({target}) matches one of the source ({source_names}): give a map file"
    )]
    NothingInCommon {
        /// Some source names.
        source_names: String,
        /// Some target names.
        target: String,
    },
    /// A map turns the hierarchy upside down.
    #[error(
        "the map inverts the hierarchy: '{below}' is below '{above}' in the target, but its source '{below_source}' is above '{above_source}'"
    )]
    Inverted {
        /// The lower target joint.
        below: String,
        /// The upper target joint.
        above: String,
        /// The lower joint's source.
        below_source: String,
        /// The upper joint's source.
        above_source: String,
    },
    /// A rig or pose is not usable.
    #[error("{0}")]
    Rig(#[from] crate::skeleton::SkeletonError),
    /// A clip does not fit its rig.
    #[error("{0}")]
    Clip(#[from] crate::animation::AnimationError),
    /// A baked curve could not be built.
    #[error("{0}")]
    Spline(#[from] crate::spline::SplineError),
    /// A scale that is not a positive finite number.
    #[error("retarget scale {0} is not a positive finite number")]
    Scale(f32),
}
