//! Tendon's animation algorithms as plain data and functions, with no ECS:
//!
//! - [`spline`]: keyframed channels (Catmull-Rom by default, and step, linear,
//!   centripetal Catmull-Rom, Hermite, Bezier, natural cubic, B-spline; slerp for rotations).
//! - [`skeleton`]: the Scotty3D bone model and a general joint model, forward kinematics,
//!   and inverse kinematics (gradient descent and Levenberg-Marquardt, with joint limits).
//! - [`animation`]: clips sampled and blended on joint rigs (ozz-style jobs: sampling
//!   with per-instance cursors, weighted and masked blending, additive layers).
//! - [`skin`]: automatic bone weights and linear blend / dual-quaternion skinning.
//! - [`retarget`]: one rig's motion on another (bone maps from names and chains, rest
//!   poses aligned, translation scaled, feet fixed up by IK).
//! - [`particles`] and [`collide`]: emitters of spherical particles bouncing off meshes
//!   through ray casts against obvhs BVHs.
//!
//! Where Tendon offers Scotty3D-compatible behaviour it gives Scotty3D's numbers.
#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate throughout: it rejects NaN along with the out-of-range values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod animation;
pub mod collide;
pub mod particles;
pub mod retarget;
pub mod shapes;
pub mod skeleton;
pub mod skin;
pub mod spline;

pub use glam;

/// Two slices that must match in length do not: what each job's `validate` checks
/// first. Each module's error type takes it through `From`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct LengthMismatch {
    what: &'static str,
    expected: usize,
    got: usize,
}

/// `Err` unless `got == expected`, naming the slice `what`.
pub(crate) fn check_len(
    what: &'static str,
    expected: usize,
    got: usize,
) -> Result<(), LengthMismatch> {
    if expected == got {
        Ok(())
    } else {
        Err(LengthMismatch {
            what,
            expected,
            got,
        })
    }
}
