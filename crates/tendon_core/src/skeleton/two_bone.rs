//! Two-bone IK ([`TwoBoneIkJob`]): an analytic solve of a start–mid–end limb (hip,
//! knee, ankle; shoulder, elbow, wrist) that puts the end on a target, bending the mid
//! joint about a hinge axis and turning the limb's plane towards a pole.

use glam::{Affine3A, Quat, Vec3, Vec3A};

use super::SkeletonError;

/// Lengths below this (in the chain's parent space) count as zero: a zero-length bone or
/// a target at the start joint has no direction.
const DEGENERATE: f32 = 1e-9;

/// Solves a two-bone limb analytically (ozz-animation's `IKTwoBoneJob` is the model):
/// the mid joint bends about `mid_axis` until the start–end distance is the
/// start–target distance (law of cosines), then the start joint turns the limb onto the
/// target, and about the start–target axis so the mid joint lies towards `pole`, then by
/// `twist` more. Bone lengths never change (only rotations are corrected).
///
/// The solve is done in the space of the start joint's parent (`parent`), where the
/// limb is rigid whatever the parent's scale: under a non-uniformly scaled or mirrored
/// parent the end still lands on the target, and bone lengths hold in that space.
/// The chain's own joints are taken to have uniform scale.
///
/// Outputs are local corrections: a joint's new local rotation is its rotation times
/// its correction ([`TwoBoneIk::apply`]). Weight 0 gives identity corrections.
///
/// ```
/// use tendon_core::glam::{Affine3A, Vec3};
/// use tendon_core::skeleton::TwoBoneIkJob;
///
/// // A straight leg of two 1 m bones down -y from the origin; the knee bends about x.
/// let start = Affine3A::IDENTITY;
/// let mid = Affine3A::from_translation(Vec3::new(0.0, -1.0, 0.0));
/// let end = Vec3::new(0.0, -2.0, 0.0);
/// let target = Vec3::new(0.0, -1.5, 0.3);
/// let job = TwoBoneIkJob {
///     start,
///     mid,
///     end,
///     target,
///     pole: Vec3::Z,
///     mid_axis: Vec3::X,
///     ..TwoBoneIkJob::default()
/// };
/// let ik = job.run().unwrap();
/// assert!(ik.reached);
/// // FK with the corrections: the end is on the target.
/// let start2 = start * Affine3A::from_quat(ik.start_correction);
/// let mid2 = start2 * (start.inverse() * mid) * Affine3A::from_quat(ik.mid_correction);
/// let end2 = mid2.transform_point3(mid.inverse().transform_point3(end));
/// assert!(end2.distance(target) < 1e-5);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoBoneIkJob {
    /// Model transform of the start joint's parent (the identity for a root).
    pub parent: Affine3A,
    /// Model transform of the start joint (hip, shoulder).
    pub start: Affine3A,
    /// Model transform of the mid joint (knee, elbow), below the start joint.
    pub mid: Affine3A,
    /// Model-space position of the end (the ankle joint, or a bone's tip).
    pub end: Vec3,
    /// Where the end should go, model space.
    pub target: Vec3,
    /// Model-space direction the mid joint should point towards, seen from the
    /// start–target axis (the knee's forward); one along that axis leaves the limb's
    /// plane as it is.
    pub pole: Vec3,
    /// The mid joint's hinge, in the mid joint's own space: it bends about this axis, so
    /// a straight limb is never ambiguous.
    pub mid_axis: Vec3,
    /// Extra turn of the limb about the start–target axis after the pole (radians,
    /// right-handed in model space).
    pub twist: f32,
    /// Soft reach, in `(0, 1]`: past `soften ×` full reach the end approaches full
    /// extension smoothly (it lands short of the target there), 1 is a hard reach.
    pub soften: f32,
    /// How much of the correction is applied, clamped to `[0, 1]`.
    pub weight: f32,
}

impl Default for TwoBoneIkJob {
    fn default() -> Self {
        Self {
            parent: Affine3A::IDENTITY,
            start: Affine3A::IDENTITY,
            mid: Affine3A::IDENTITY,
            end: Vec3::ZERO,
            target: Vec3::ZERO,
            pole: Vec3::Z,
            mid_axis: Vec3::X,
            twist: 0.0,
            soften: 1.0,
            weight: 1.0,
        }
    }
}

/// What [`TwoBoneIkJob::run`] gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoBoneIk {
    /// Correction of the start joint's local rotation (`local · correction`).
    pub start_correction: Quat,
    /// Correction of the mid joint's local rotation.
    pub mid_correction: Quat,
    /// True when the end lands on the target: the target is within the limb's reach
    /// (and not in its softened band), with full weight.
    pub reached: bool,
}

impl TwoBoneIk {
    /// No correction.
    pub const NONE: Self = Self {
        start_correction: Quat::IDENTITY,
        mid_correction: Quat::IDENTITY,
        reached: false,
    };

    /// Applies a correction to a local rotation: `rotation · correction`, normalised.
    /// An identity correction leaves it as it was, bit for bit.
    pub fn apply(rotation: Quat, correction: Quat) -> Quat {
        if correction == Quat::IDENTITY {
            rotation
        } else {
            (rotation * correction).normalize()
        }
    }
}

/// An input the IK jobs refuse, named.
pub(super) fn refuse(
    job: &'static str,
    field: &'static str,
    problem: &'static str,
) -> SkeletonError {
    SkeletonError::InvalidIkInput {
        job,
        field,
        problem,
    }
}

/// The rotation part of a joint's transform in its parent's space (its uniform scale
/// divided out), taken in f64: in f32 the matrix-to-quaternion step alone moved the
/// aim tests' worst miss from 3.4·10⁻⁶ m to 4.9·10⁻⁶ m.
pub(super) fn rotation_of(a: &Affine3A) -> Quat {
    let m = glam::Mat3::from(a.matrix3).as_dmat3();
    let scale = m.x_axis.length();
    let r = if m.determinant() < 0.0 {
        // A mirrored joint: the rotation part of its matrix with x flipped back.
        let cols = glam::DMat3::from_cols(-m.x_axis, m.y_axis, m.z_axis);
        glam::DQuat::from_mat3(&(cols * (1.0 / scale)))
    } else {
        glam::DQuat::from_mat3(&(m * (1.0 / scale)))
    };
    r.normalize().as_quat()
}

/// A joint's rotation as a matrix: its transform's linear part with the uniform scale
/// divided out and, for a mirrored joint, x flipped back ([`rotation_of`]'s rotation,
/// without turning it into a quaternion), so turning a vector or a correction by it is
/// one matrix product.
#[derive(Debug, Clone, Copy)]
pub(super) struct Frame(glam::Mat3A);

impl Frame {
    pub(super) fn of(a: &Affine3A) -> Self {
        let m = a.matrix3;
        let k = 1.0 / m.x_axis.length();
        let x = if m.determinant() < 0.0 {
            -m.x_axis
        } else {
            m.x_axis
        };
        Self(glam::Mat3A::from_cols(x * k, m.y_axis * k, m.z_axis * k))
    }

    /// The vector turned by the joint's rotation.
    pub(super) fn turn(&self, v: Vec3A) -> Vec3A {
        self.0 * v
    }

    /// A model-space rotation `delta` (about a point) as a local correction of this
    /// joint, `joint⁻¹ · delta · joint`: delta's axis taken into the joint's space.
    pub(super) fn correction(&self, delta: Quat) -> Quat {
        let v = self.0.transpose() * Vec3A::new(delta.x, delta.y, delta.z);
        Quat::from_xyzw(v.x, v.y, v.z, delta.w).normalize()
    }
}

/// A model-space direction in the space of `inv` (a parent's inverse): directions map
/// by the inverse's linear part.
pub(super) fn direction_in(inv: &Affine3A, d: Vec3) -> Vec3A {
    inv.matrix3.mul_vec3a(Vec3A::from(d))
}

/// The component of `v` across the unit `axis`.
fn across(v: Vec3A, axis: Vec3A) -> Vec3A {
    v - axis * v.dot(axis)
}

/// The rotation about unit `axis` that turns `from` to `to` (both taken across the
/// axis); identity when either has no component across it.
pub(super) fn turn_about(axis: Vec3A, from: Vec3A, to: Vec3A) -> Quat {
    let (a, b) = (across(from, axis), across(to, axis));
    if a.length_squared() < DEGENERATE * DEGENERATE || b.length_squared() < DEGENERATE * DEGENERATE
    {
        return Quat::IDENTITY;
    }
    turn(axis, a.dot(b), axis.dot(a.cross(b)))
}

/// The rotation about unit `axis` by the angle `atan2(sin, cos)` (`cos` and `sin` any
/// positive multiple of the angle's): its half angle's cosine and sine from the
/// half-angle formulas, each taken where it is well conditioned, so it is as exact as
/// the pair and costs no trigonometry.
fn turn(axis: Vec3A, cos: f32, sin: f32) -> Quat {
    let r = (cos * cos + sin * sin).sqrt();
    if !(r > 0.0) {
        return Quat::IDENTITY;
    }
    let (cos, sin) = (cos / r, sin / r);
    // The half angle is in (-π/2, π/2]: its cosine is not negative.
    let (ch, sh) = if cos >= 0.0 {
        let ch = (0.5 * (1.0 + cos)).sqrt();
        (ch, sin / (2.0 * ch))
    } else {
        let sh = (0.5 * (1.0 - cos)).sqrt().copysign(sin);
        (sin / (2.0 * sh), sh)
    };
    let v = axis * sh;
    Quat::from_xyzw(v.x, v.y, v.z, ch)
}

/// The shortest rotation taking unit `from` to unit `to`, accurate however far apart
/// they are. glam's `from_rotation_arc` divides by `1 + cos`, and `from × to` of two
/// nearly opposite vectors is mostly rounding: either put a limb's end 10⁻⁵ m off its
/// target when the turn was near 180°. Here the axis is `from × (to ± from)` (the same
/// vector; the sum or difference of two close f32 vectors is exact), and the angle's
/// sine its length; exactly opposite vectors turn about any axis across `from`.
pub(super) fn arc(from: Vec3A, to: Vec3A) -> Quat {
    let cos = from.dot(to);
    let c = if cos < 0.0 {
        from.cross(to + from)
    } else {
        from.cross(to - from)
    };
    let sin = c.length();
    let axis = if sin > 1e-30 {
        c / sin
    } else if cos > 0.0 {
        return Quat::IDENTITY;
    } else {
        from.any_orthonormal_vector()
    };
    turn(axis, cos, sin)
}

/// A model-space rotation (about a point) as a local correction of a joint whose
/// rotation in the same space is `joint`: `joint⁻¹ · delta · joint`.
pub(super) fn as_correction(joint: Quat, delta: Quat) -> Quat {
    (joint.conjugate() * delta * joint).normalize()
}

/// A correction scaled by `weight` in `[0, 1]`: identity at 0, itself at 1.
pub(super) fn weighted(correction: Quat, weight: f32) -> Quat {
    if weight >= 1.0 {
        correction
    } else if weight <= 0.0 {
        Quat::IDENTITY
    } else {
        Quat::IDENTITY.slerp(correction, weight).normalize()
    }
}

impl TwoBoneIkJob {
    /// Checks that every input is finite, the hinge axis is not zero and `soften` is in
    /// `(0, 1]`. NaN weights are refused; other weights are clamped.
    pub fn validate(&self) -> Result<(), SkeletonError> {
        let job = "two-bone IK";
        for (field, ok) in [
            ("parent", self.parent.is_finite()),
            ("start", self.start.is_finite()),
            ("mid", self.mid.is_finite()),
            ("end", self.end.is_finite()),
            ("target", self.target.is_finite()),
            ("pole", self.pole.is_finite()),
            ("mid_axis", self.mid_axis.is_finite()),
            ("twist", self.twist.is_finite()),
        ] {
            if !ok {
                return Err(refuse(job, field, "is not finite"));
            }
        }
        if self.weight.is_nan() {
            return Err(refuse(job, "weight", "is NaN"));
        }
        if !(self.soften > 0.0 && self.soften <= 1.0) {
            return Err(refuse(job, "soften", "is not in (0, 1]"));
        }
        if self.mid_axis.length_squared() == 0.0 {
            return Err(refuse(job, "mid_axis", "is zero"));
        }
        if self.parent.matrix3.determinant() == 0.0 {
            return Err(refuse(job, "parent", "is singular"));
        }
        Ok(())
    }

    /// Solves, after [`validate`](Self::validate). A target out of reach stretches the
    /// limb straight towards it; one at the start joint (no direction) only bends the
    /// mid joint; a zero-length bone only aims the limb.
    pub fn run(&self) -> Result<TwoBoneIk, SkeletonError> {
        self.validate()?;
        let weight = self.weight.clamp(0.0, 1.0);
        if weight == 0.0 {
            return Ok(TwoBoneIk::NONE);
        }
        // The chain's parent space: rigid for the limb, whatever the parent's scale.
        let inv = self.parent.inverse();
        let start = inv * self.start;
        let mid = inv * self.mid;
        let s = start.translation;
        let m = mid.translation;
        let e = inv.transform_point3a(Vec3A::from(self.end));
        let t = inv.transform_point3a(Vec3A::from(self.target));
        let (upper, lower) = (m - s, e - m);
        let (l1, l2) = (upper.length(), lower.length());
        let to_target = t - s;
        let distance = to_target.length();

        // How far the end should be from the start: the target's distance, eased past
        // the soft band and never beyond full reach (nor inside what a folded limb
        // reaches).
        let reach = l1 + l2;
        let soft_from = self.soften * reach;
        let mut wanted = distance;
        if distance > soft_from && reach - soft_from > DEGENERATE {
            let band = reach - soft_from;
            wanted = soft_from + band * (1.0 - (-(distance - soft_from) / band).exp());
        }
        let wanted = wanted.clamp((l1 - l2).abs(), reach);

        let (start_frame, mid_frame) = (Frame::of(&start), Frame::of(&mid));
        // The mid joint: bend about the hinge so the end is `wanted` from the start.
        let mut mid_delta = Quat::IDENTITY;
        let mut bent_end = e;
        if l1 > DEGENERATE && l2 > DEGENERATE {
            let back = -upper / l1;
            let hinge = mid_frame.turn(Vec3A::from(self.mid_axis.normalize()));
            let mut n = across(hinge, back);
            if n.length_squared() < DEGENERATE {
                // The hinge lies along the upper bone: bend in the plane the limb is in.
                n = back.cross(lower);
            }
            if n.length_squared() >= DEGENERATE * DEGENERATE {
                let n = n.normalize();
                let cos =
                    ((l1 * l1 + l2 * l2 - wanted * wanted) / (2.0 * l1 * l2)).clamp(-1.0, 1.0);
                // The lower bone's direction at that interior angle (in [0, π]) from
                // the upper bone's back direction, turned about the hinge (across it).
                let sin = ((1.0 - cos) * (1.0 + cos)).max(0.0).sqrt();
                let bent = back * cos + n.cross(back) * sin;
                mid_delta = arc(lower.normalize(), bent);
                bent_end = m + Vec3A::from(mid_delta * Vec3::from(lower));
            }
        }

        // The start joint: onto the target, then the limb's plane towards the pole, then
        // the twist.
        let mut start_delta = Quat::IDENTITY;
        let end_from_start = bent_end - s;
        if distance > DEGENERATE && end_from_start.length() > DEGENERATE {
            let axis = to_target / distance;
            let aim = arc(end_from_start.normalize(), axis);
            let knee = Vec3A::from(aim * Vec3::from(upper));
            let pole = direction_in(&inv, self.pole);
            let to_pole = turn_about(axis, knee, pole);
            // Twist is right-handed in model space: a mirrored parent turns it the other way.
            start_delta = if self.twist == 0.0 {
                (to_pole * aim).normalize()
            } else {
                let handed = self.parent.matrix3.determinant().signum();
                let twist = Quat::from_axis_angle(axis.into(), self.twist * handed);
                (twist * to_pole * aim).normalize()
            };
        }

        let start_correction = weighted(start_frame.correction(start_delta), weight);
        let mid_correction = weighted(mid_frame.correction(mid_delta), weight);
        // Reached: the target is where the limb can put its end, undamped, at full weight.
        let reached = weight >= 1.0
            && distance <= reach * (1.0 + 1e-6)
            && distance + 1e-6 * reach >= (l1 - l2).abs()
            && (self.soften >= 1.0 || distance <= soft_from)
            && distance > DEGENERATE;
        Ok(TwoBoneIk {
            start_correction,
            mid_correction,
            reached,
        })
    }
}
