//! Skeletons: the Scotty3D bone model ([`BoneRig`]), a general joint model for
//! glTF-style rigs ([`JointRig`]), forward kinematics shared by both
//! ([`LocalToModelJob`]), and inverse kinematics on the bone model: Scotty3D's gradient
//! descent ([`BoneRig::solve_ik`]) and Levenberg-Marquardt ([`BoneRig::solve_ik_lm`]),
//! both reporting what they did in an [`IkReport`]. The analytic jobs work on model
//! transforms of either model: [`TwoBoneIkJob`] (a limb onto a target, bent towards a
//! pole), [`AimIkJob`] (a joint's line through a target), [`AimChainJob`] (a look-at
//! spread over a spine, neck and head) and [`FootPlacementJob`] (feet on the ground
//! under them, the pelvis lowered to let them reach).
//!
//! Both models reduce to the same thing for FK: a parents-first list of parent
//! indices and one local transform per joint, composed by [`LocalToModelJob`]
//! ([`BoneRig::parents_into`] and [`BoneRig::current_locals_into`] give the bone model's).
//! IK composes the same products in one pass that also yields each bone's rotation
//! frame ([`BoneRig::pose_frames_into`]).
//!
//! ```
//! use tendon_core::glam::Vec3;
//! use tendon_core::skeleton::{BoneRig, IkStop};
//!
//! // Three bones of 1 m along +y; pull the tip to a reachable point.
//! let mut arm = BoneRig::chain(3, 3.0);
//! arm.add_handle(2, Vec3::new(1.5, 1.5, 0.0)).unwrap();
//! let report = arm.solve_ik(500);
//! assert!(report.converged, "{report:?}");
//! let tip = arm.tip_in_current_pose(2).unwrap();
//! assert!((tip - Vec3::new(1.5, 1.5, 0.0)).length() < 1e-3);
//! assert!(report.max_residual < 1e-3);
//!
//! // Out of reach: the arm stretches toward it and says so.
//! arm.handles[0].target = Vec3::new(10.0, 0.0, 0.0);
//! let report = arm.solve_ik(500);
//! assert_ne!(report.stop, IkStop::Reached);
//! assert!((report.max_residual - 7.0).abs() < 1e-2);
//! ```

mod aim;
mod bones;
mod feet;
mod fk;
mod ik;
mod ik_descent;
mod ik_lm;
mod two_bone;

use glam::Vec3;

pub use aim::{AimChainJob, AimIk, AimIkJob};
pub use bones::{Bone, BoneFrame, BoneRig, IkGoal, JointLimits, pose_angles, pose_rotation};
pub use feet::{FootContact, FootPlacementJob, Leg};
pub use fk::{JointPose, JointRig, LocalToModelJob, LocalTransform, Transform, check_parents};
pub use ik::{IkReport, IkStop, IkWorkspace};
pub use ik_lm::LmOptions;
pub(crate) use two_bone::arc;
pub use two_bone::{TwoBoneIk, TwoBoneIkJob, limb_bend};

/// Marks a joint without a parent in parent-index slices.
pub const NO_PARENT: u32 = u32::MAX;

/// Problems with a skeleton, rig or kinematics job.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SkeletonError {
    /// A joint's parent is not an earlier joint (this also rules out cycles).
    #[error("bone {bone}: parent {parent} is not an earlier bone (bones are stored parents-first)")]
    ParentOutOfOrder {
        /// The joint.
        bone: usize,
        /// Its parent index.
        parent: u32,
    },
    /// A field holds NaN or infinity.
    #[error("bone {bone}: {field} is not finite")]
    NonFinite {
        /// The joint (or `usize::MAX` for skeleton-level fields).
        bone: usize,
        /// Which field.
        field: &'static str,
    },
    /// A bone's radius is negative.
    #[error("bone {bone}: radius {radius} is negative")]
    NegativeRadius {
        /// The bone.
        bone: usize,
        /// Its radius.
        radius: f32,
    },
    /// A joint limit has min above max.
    #[error("bone {bone}: joint limit min {min:?} exceeds max {max:?}")]
    InvertedLimit {
        /// The bone.
        bone: usize,
        /// Lower bounds (degrees).
        min: Vec3,
        /// Upper bounds (degrees).
        max: Vec3,
    },
    /// An IK handle names a bone that does not exist.
    #[error("handle {handle}: bone {bone} does not exist ({bones} bones)")]
    HandleOnMissingBone {
        /// The handle.
        handle: usize,
        /// The bone it names.
        bone: u32,
        /// How many bones there are.
        bones: usize,
    },
    /// An IK handle's target is NaN or infinite.
    #[error("handle {handle}: target is not finite")]
    NonFiniteTarget {
        /// The handle.
        handle: usize,
    },
    /// An IK job's input it cannot solve with (NaN, a zero axis, a soften outside
    /// `(0, 1]`).
    #[error("{job}: {field} {problem}")]
    InvalidIkInput {
        /// Which job.
        job: &'static str,
        /// Which input.
        field: &'static str,
        /// What is wrong with it.
        problem: &'static str,
    },
    /// Slices that must match in length do not.
    #[error("{what}: expected {expected} entries, got {got}")]
    LengthMismatch {
        /// Which slice.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
}

impl From<crate::LengthMismatch> for SkeletonError {
    fn from(m: crate::LengthMismatch) -> Self {
        Self::LengthMismatch {
            what: m.what,
            expected: m.expected,
            got: m.got,
        }
    }
}
