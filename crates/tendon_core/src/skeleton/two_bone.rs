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

/// The pole and the model-space hinge that keep a limb bending the way it is bent,
/// from its start, mid and end positions: the mid joint's offset from the start–end
/// line, and `lower × upper` (the hinge [`TwoBoneIkJob`] bends the limb the same way
/// about; `upper × lower` would fold it the other way and turn it half round to meet
/// the pole). `None` for a limb within 3° of straight, which has no bend to read.
pub fn limb_bend(start: Vec3, mid: Vec3, end: Vec3) -> Option<(Vec3, Vec3)> {
    let (upper, lower) = (mid - start, end - mid);
    let hinge = lower.cross(upper);
    if !(hinge.length() > 0.05 * upper.length() * lower.length()) {
        return None;
    }
    let line = (end - start).normalize_or_zero();
    Some((upper - line * upper.dot(line), hinge))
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

/// A joint's rotation, kept as its transform's linear part `m`, its uniform scale `k`
/// (the x column's length) and whether it is mirrored: the rotation is `m / k` with x
/// flipped back for a mirrored joint ([`rotation_of`]'s rotation, without turning it
/// into a quaternion). The scale is never divided out: a correction is normalised
/// anyway, so it is taken in multiplied instead.
#[derive(Debug, Clone, Copy)]
pub(super) struct Frame {
    m: glam::Mat3A,
    k: f32,
    mirrored: bool,
}

impl Frame {
    pub(super) fn of(a: &Affine3A) -> Self {
        let m = a.matrix3;
        Self {
            m,
            k: m.x_axis.length(),
            mirrored: m.determinant() < 0.0,
        }
    }

    /// The vector turned by the joint's rotation and multiplied by its scale.
    fn turn_scaled(&self, v: Vec3A) -> Vec3A {
        let flip = if self.mirrored { -1.0 } else { 1.0 };
        self.m * Vec3A::new(v.x * flip, v.y, v.z)
    }

    /// A model-space rotation `delta` (about a point) as a local correction of this
    /// joint, `joint⁻¹ · delta · joint`: delta's axis taken into the joint's space
    /// (`mᵀ · axis / k`, x flipped for a mirrored joint), normalised; `k` multiplies
    /// the real part instead of dividing the axis.
    pub(super) fn correction(&self, delta: Quat) -> Quat {
        let d = Vec3A::new(delta.x, delta.y, delta.z);
        let x = self.m.x_axis.dot(d);
        let x = if self.mirrored { -x } else { x };
        let (y, z) = (self.m.y_axis.dot(d), self.m.z_axis.dot(d));
        Quat::from_xyzw(x, y, z, delta.w * self.k).normalize()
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
    turn_about_scaled(axis, from, to).normalize()
}

/// [`turn_about`]'s rotation as a quaternion times a factor in [1, 2] (see [`turn_scaled`]).
fn turn_about_scaled(axis: Vec3A, from: Vec3A, to: Vec3A) -> Quat {
    let (a, b) = (across(from, axis), across(to, axis));
    if a.length_squared() < DEGENERATE * DEGENERATE || b.length_squared() < DEGENERATE * DEGENERATE
    {
        return Quat::IDENTITY;
    }
    turn_scaled(axis, a.dot(b), axis.dot(a.cross(b)))
}

// Scaled quaternions: the solve chains three rotations and normalises only the
// product, so each factor may come times a positive number (a square root and a
// division less apiece, which were a third of a solve's time). The factors are kept
// within [0.01, 2] so no product comes near f32's range.

/// The rotation about unit `axis` by the angle `atan2(sin, cos)` (`cos` and `sin` any
/// positive multiple of the angle's), with no trigonometry, times a factor in [1, 2]:
/// with `(c, s)` the unit pair, the half-angle quaternion is proportional to
/// `(axis · s, 1 + c)`, and for an obtuse angle, where `1 + c` cancels, to
/// `(axis · (1 - c), |s|)`, so each form is taken where it is well conditioned. The
/// half angle is kept in (-π/2, π/2].
fn turn_scaled(axis: Vec3A, cos: f32, sin: f32) -> Quat {
    let r = (cos * cos + sin * sin).sqrt();
    if !(r > 0.0) {
        return Quat::IDENTITY;
    }
    let k = 1.0 / r;
    let (c, s) = (cos * k, sin * k);
    let (v, w) = if c >= 0.0 {
        (axis * s, 1.0 + c)
    } else {
        (axis * (1.0 - c).copysign(s), s.abs())
    };
    Quat::from_xyzw(v.x, v.y, v.z, w)
}

/// The shortest rotation taking unit `from` to unit `to`, accurate however far apart
/// they are. glam's `from_rotation_arc` divides by `1 + cos`, and `from × to` of two
/// nearly opposite vectors is mostly rounding: either put a limb's end 10⁻⁵ m off its
/// target when the turn was near 180°. See [`arc_scaled`].
pub(crate) fn arc(from: Vec3A, to: Vec3A) -> Quat {
    arc_scaled(from, to).normalize()
}

/// [`arc`]'s rotation as a quaternion times a factor in [0.01, 2]. With
/// `c = from × (to ± from)` (the same vector as `from × to`; the sum or difference of
/// two close f32 vectors is exact) the half-angle quaternion is `(c, 1 + cos)` up to a
/// factor, or for an obtuse turn `(c (1 - cos), |c|²)`, divided by `|c|` when that is
/// below a tenth. Exactly opposite vectors turn about any axis across `from`.
fn arc_scaled(from: Vec3A, to: Vec3A) -> Quat {
    let cos = from.dot(to);
    let (v, w) = if cos < 0.0 {
        let c = from.cross(to + from);
        let s2 = c.length_squared();
        // Opposite within f32's resolution of a direction (about 1e-7): any axis across.
        if !(s2 > 1e-30) {
            let axis = from.any_orthonormal_vector();
            return Quat::from_xyzw(axis.x, axis.y, axis.z, 0.0);
        }
        // |(c (1 - cos), |c|²)| is between |c| and 2 |c|.
        let k = if s2 < 1e-2 { 1.0 / s2.sqrt() } else { 1.0 };
        (c * ((1.0 - cos) * k), s2 * k)
    } else {
        // Equal vectors give (0, 2): the identity, exactly, once normalised.
        (from.cross(to - from), 1.0 + cos)
    };
    Quat::from_xyzw(v.x, v.y, v.z, w)
}

/// `v` turned by the rotation of a scaled quaternion `q`, times `|q|²`: the sandwich
/// `q v q*` without the unit-length shortcut.
fn rotate_scaled(q: Quat, v: Vec3A) -> Vec3A {
    let u = Vec3A::new(q.x, q.y, q.z);
    v * (q.w * q.w - u.length_squared()) + u * (2.0 * u.dot(v)) + u.cross(v) * (2.0 * q.w)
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
        // Fast path: a sum of finite inputs is finite unless it overflows, and one of
        // NaN or an infinity is not: only a sum that is not finite looks at each field
        // (to name it, or to find them all finite after all).
        let (p, s, m) = (&self.parent, &self.start, &self.mid);
        let sum = [
            p.matrix3.x_axis,
            p.matrix3.y_axis,
            p.matrix3.z_axis,
            p.translation,
            s.matrix3.x_axis,
            s.matrix3.y_axis,
            s.matrix3.z_axis,
            s.translation,
            m.matrix3.x_axis,
            m.matrix3.y_axis,
            m.matrix3.z_axis,
            m.translation,
            self.end.into(),
            self.target.into(),
            self.pole.into(),
            self.mid_axis.into(),
            Vec3A::new(self.twist, self.soften, 0.0),
        ]
        .iter()
        .fold(Vec3A::ZERO, |acc, v| acc + *v);
        if !sum.is_finite() {
            self.name_unfinite()?;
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

    /// The first input that is not finite, as an error.
    #[cold]
    fn name_unfinite(&self) -> Result<(), SkeletonError> {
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
        let to_target = t - s;
        // The three lengths and their reciprocals, a square root and a division each.
        let lengths = Vec3A::new(
            upper.length_squared(),
            lower.length_squared(),
            to_target.length_squared(),
        )
        .sqrt();
        let (l1, l2, distance) = (lengths.x, lengths.y, lengths.z);
        let inverse = lengths.recip();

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
            let back = upper * -inverse.x;
            // The hinge in parent space, unnormalised (`n` is normalised below, and its
            // test is relative to it): not waiting on the frame's scale.
            let hinge = mid_frame.turn_scaled(Vec3A::from(self.mid_axis));
            let mut n = across(hinge, back);
            if n.length_squared() < DEGENERATE * hinge.length_squared() {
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
                mid_delta = arc_scaled(lower * inverse.y, bent);
                // Where the turn puts the end (`bent` is a unit vector).
                bent_end = m + bent * l2;
            }
        }

        // The start joint: onto the target, then the limb's plane towards the pole, then
        // the twist. Its rotations are scaled quaternions: the correction normalises.
        let mut start_delta = Quat::IDENTITY;
        let end_from_start = bent_end - s;
        let span = end_from_start.length();
        if distance > DEGENERATE && span > DEGENERATE {
            let axis = to_target * inverse.z;
            let aim = arc_scaled(end_from_start * (1.0 / span), axis);
            // Scaled: only its direction across the axis counts.
            let knee = rotate_scaled(aim, upper);
            let pole = direction_in(&inv, self.pole);
            let to_pole = turn_about_scaled(axis, knee, pole);
            // Twist is right-handed in model space: a mirrored parent turns it the other way.
            start_delta = if self.twist == 0.0 {
                to_pole * aim
            } else {
                let handed = self.parent.matrix3.determinant().signum();
                let twist = Quat::from_axis_angle(axis.into(), self.twist * handed);
                twist * to_pole * aim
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
