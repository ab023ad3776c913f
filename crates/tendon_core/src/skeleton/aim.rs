//! Aim IK ([`AimIkJob`]): turns one joint so a line it carries (the eyes' gaze, a
//! gun's barrel) passes through a target, its up axis towards a pole; and
//! [`AimChainJob`], which spreads a look-at over several joints (spine, neck, head).

use glam::{Affine3A, Quat, Vec3, Vec3A};

use super::SkeletonError;
use super::two_bone::{
    arc, as_correction, direction_in, refuse, rotation_of, turn_about, weighted,
};

/// Below this a direction has none.
const DEGENERATE: f32 = 1e-9;

/// Turns one joint so that the line through `offset` along `forward` (both in the
/// joint's own space: the eyes ahead of a head joint, looking forward) passes through
/// `target`, then about the joint–target axis so `up` points towards `pole`, then by
/// `twist`. The joint turns about its own origin; the solve is done in its parent's
/// space, so a scaled or mirrored parent does not bend the line.
///
/// A target nearer the joint than the line passes (closer than the offset's distance
/// across `forward`) cannot be looked at through the offset: the joint then points
/// `forward` at it from its origin, and [`AimIk::reached`] is false.
///
/// ```
/// use tendon_core::glam::{Affine3A, Vec3};
/// use tendon_core::skeleton::AimIkJob;
///
/// // A head at the origin looking down +z; eyes 0.1 m above the joint.
/// let job = AimIkJob {
///     joint: Affine3A::IDENTITY,
///     forward: Vec3::Z,
///     offset: Vec3::new(0.0, 0.1, 0.0),
///     target: Vec3::new(2.0, 0.1, 0.0),
///     ..AimIkJob::default()
/// };
/// let aim = job.run().unwrap();
/// let turned = Affine3A::from_quat(aim.correction);
/// let eye = turned.transform_point3(job.offset);
/// let gaze = turned.transform_vector3(job.forward);
/// let miss = (job.target - eye).cross(gaze).length();
/// assert!(aim.reached && miss < 1e-5);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AimIkJob {
    /// Model transform of the joint's parent (the identity for a root).
    pub parent: Affine3A,
    /// Model transform of the joint.
    pub joint: Affine3A,
    /// The aimed direction, in the joint's space.
    pub forward: Vec3,
    /// The joint's up, in its space: turned towards `pole` about the aim.
    pub up: Vec3,
    /// Where the aimed line starts, in the joint's space (the eyes).
    pub offset: Vec3,
    /// The point to aim at, model space.
    pub target: Vec3,
    /// Model-space direction `up` should lean towards; one along the aim leaves the
    /// roll as it is.
    pub pole: Vec3,
    /// Extra roll about the joint–target axis (radians, right-handed in model space).
    pub twist: f32,
    /// How much of the correction is applied, clamped to `[0, 1]`.
    pub weight: f32,
}

impl Default for AimIkJob {
    fn default() -> Self {
        Self {
            parent: Affine3A::IDENTITY,
            joint: Affine3A::IDENTITY,
            forward: Vec3::Z,
            up: Vec3::Y,
            offset: Vec3::ZERO,
            target: Vec3::Z,
            pole: Vec3::Y,
            twist: 0.0,
            weight: 1.0,
        }
    }
}

/// What [`AimIkJob::run`] gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AimIk {
    /// Correction of the joint's local rotation (`local · correction`).
    pub correction: Quat,
    /// True when the aimed line passes through the target (full weight, a target
    /// beyond the offset).
    pub reached: bool,
}

impl AimIkJob {
    /// Checks that every input is finite and `forward` is not zero. A NaN weight is
    /// refused; others are clamped.
    pub fn validate(&self) -> Result<(), SkeletonError> {
        let job = "aim IK";
        for (field, ok) in [
            ("parent", self.parent.is_finite()),
            ("joint", self.joint.is_finite()),
            ("forward", self.forward.is_finite()),
            ("up", self.up.is_finite()),
            ("offset", self.offset.is_finite()),
            ("target", self.target.is_finite()),
            ("pole", self.pole.is_finite()),
            ("twist", self.twist.is_finite()),
        ] {
            if !ok {
                return Err(refuse(job, field, "is not finite"));
            }
        }
        if self.weight.is_nan() {
            return Err(refuse(job, "weight", "is NaN"));
        }
        if self.forward.length_squared() == 0.0 {
            return Err(refuse(job, "forward", "is zero"));
        }
        if self.parent.matrix3.determinant() == 0.0 {
            return Err(refuse(job, "parent", "is singular"));
        }
        Ok(())
    }

    /// Solves, after [`validate`](Self::validate). A target at the joint leaves it as
    /// it is.
    pub fn run(&self) -> Result<AimIk, SkeletonError> {
        self.validate()?;
        let weight = self.weight.clamp(0.0, 1.0);
        if weight == 0.0 {
            return Ok(AimIk {
                correction: Quat::IDENTITY,
                reached: false,
            });
        }
        let inv = self.parent.inverse();
        let joint = inv * self.joint;
        let j = joint.translation;
        let to_target = inv.transform_point3a(Vec3A::from(self.target)) - j;
        let distance = to_target.length();
        if distance <= DEGENERATE {
            return Ok(AimIk {
                correction: Quat::IDENTITY,
                reached: false,
            });
        }
        let axis = to_target / distance;
        // The line in the parent's space: its direction, and the offset across it.
        let forward = joint
            .matrix3
            .mul_vec3a(Vec3A::from(self.forward))
            .normalize();
        let offset = joint.matrix3.mul_vec3a(Vec3A::from(self.offset));
        let off_across = offset - forward * offset.dot(forward);
        let r = off_across.length();

        // First the forward onto the joint–target axis; then, for a line offset by `r`,
        // a further turn about the normal of the (axis, offset) plane by -asin(r / d),
        // which puts the offset line through the target.
        let onto = arc(forward, axis);
        let mut delta = onto;
        let mut reached = weight >= 1.0;
        if r > DEGENERATE {
            if r < distance {
                let across = Vec3A::from(onto * Vec3::from(off_across)) / r;
                let normal = axis.cross(across).normalize();
                let tilt = Quat::from_axis_angle(normal.into(), -(r / distance).asin());
                delta = tilt * onto;
            } else {
                reached = false;
            }
        }
        // Roll about the joint–target axis (which keeps the line on the target): up
        // towards the pole, then the twist.
        let up = Vec3A::from(delta * Vec3::from(joint.matrix3.mul_vec3a(Vec3A::from(self.up))));
        let roll = turn_about(axis, up, direction_in(&inv, self.pole));
        let handed = self.parent.matrix3.determinant().signum();
        let twist = Quat::from_axis_angle(axis.into(), self.twist * handed);
        let delta = (twist * roll * delta).normalize();
        Ok(AimIk {
            correction: weighted(as_correction(rotation_of(&joint), delta), weight),
            reached,
        })
    }
}

/// Spreads an aim over a chain of joints, parents first (spine, neck, head): each joint
/// in turn takes its `weights[k]` share of what is left of the aim of the last joint's
/// line (`forward` and `offset` in the last joint's space), so with a last weight of 1
/// the line ends on the target, and the joints before it turn by the shares given.
///
/// `models` holds the chain's model transforms and is updated as the joints turn (what
/// lies between two chain joints turns rigidly with the first); `corrections` receives
/// each joint's local correction.
#[derive(Debug)]
pub struct AimChainJob<'a> {
    /// Model transform of the first joint's parent.
    pub parent: Affine3A,
    /// Model transforms of the chain's joints, parents first; updated.
    pub models: &'a mut [Affine3A],
    /// Each joint's share, clamped to `[0, 1]`.
    pub weights: &'a [f32],
    /// The aimed direction, in the last joint's space.
    pub forward: Vec3,
    /// The last joint's up, in its space.
    pub up: Vec3,
    /// Where the aimed line starts, in the last joint's space.
    pub offset: Vec3,
    /// The point to aim at, model space.
    pub target: Vec3,
    /// Model-space direction the last joint's up leans towards.
    pub pole: Vec3,
    /// Output: each joint's local correction (`local · correction`).
    pub corrections: &'a mut [Quat],
}

impl AimChainJob<'_> {
    /// Checks lengths, finiteness and the forward axis.
    pub fn validate(&self) -> Result<(), SkeletonError> {
        crate::check_len("weights", self.models.len(), self.weights.len())?;
        crate::check_len("corrections", self.models.len(), self.corrections.len())?;
        for (k, m) in self.models.iter().enumerate() {
            if !m.is_finite() {
                return Err(SkeletonError::NonFinite {
                    bone: k,
                    field: "model",
                });
            }
        }
        if self.weights.iter().any(|w| w.is_nan()) {
            return Err(refuse("aim chain", "weights", "holds NaN"));
        }
        AimIkJob {
            parent: self.parent,
            joint: self.models.last().copied().unwrap_or(Affine3A::IDENTITY),
            forward: self.forward,
            up: self.up,
            offset: self.offset,
            target: self.target,
            pole: self.pole,
            twist: 0.0,
            weight: 1.0,
        }
        .validate()
    }

    /// Runs, after [`validate`](Self::validate). Returns whether the last joint's line
    /// reaches the target.
    pub fn run(self) -> Result<bool, SkeletonError> {
        self.validate()?;
        let n = self.models.len();
        let mut reached = false;
        for k in 0..n {
            // A space the joint is rigid in: its parent's, or (past the first) the chain
            // joint above it, which what lies between turns with.
            let parent = if k == 0 {
                self.parent
            } else {
                self.models[k - 1]
            };
            // The last joint's line in joint k's space.
            let head = self.models[n - 1];
            let to_k = self.models[k].inverse() * head;
            let job = AimIkJob {
                parent,
                joint: self.models[k],
                forward: to_k.transform_vector3(self.forward),
                up: to_k.transform_vector3(self.up),
                offset: to_k.transform_point3(self.offset),
                target: self.target,
                pole: self.pole,
                twist: 0.0,
                weight: self.weights[k],
            };
            let aim = job.run()?;
            self.corrections[k] = aim.correction;
            reached = aim.reached;
            if aim.correction != Quat::IDENTITY {
                let turned = self.models[k] * Affine3A::from_quat(aim.correction);
                let moved = turned * self.models[k].inverse();
                for m in self.models[k..].iter_mut() {
                    *m = moved * *m;
                }
            }
        }
        Ok(reached)
    }
}
