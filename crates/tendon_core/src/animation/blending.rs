//! The blending job: local poses mixed by weight, with per-joint masks and additive
//! layers; the in-place blend of a two-clip cross-fade; additive deltas.

use glam::{Quat, Vec3, Vec4};

use crate::skeleton::Transform;

use super::error::AnimationError;

/// One input of a [`BlendingJob`]: a local pose, its weight, and optionally one weight
/// per joint (a mask: 0 leaves a joint to the other layers).
#[derive(Debug, Clone, Copy)]
pub struct BlendLayer<'a> {
    /// The pose, one transform per joint (for an additive layer: the deltas, as
    /// [`additive_delta`] makes them).
    pub pose: &'a [Transform],
    /// The layer's weight (negative and NaN count as 0).
    pub weight: f32,
    /// Per-joint weights multiplying `weight`; empty for 1 everywhere.
    pub joint_weights: &'a [f32],
}

impl<'a> BlendLayer<'a> {
    /// A layer of `pose` at `weight` over every joint.
    pub fn new(pose: &'a [Transform], weight: f32) -> Self {
        Self {
            pose,
            weight,
            joint_weights: &[],
        }
    }

    /// The same layer restricted by per-joint weights.
    pub fn masked(self, joint_weights: &'a [f32]) -> Self {
        Self {
            joint_weights,
            ..self
        }
    }

    /// The layer's effective weight at `joint`.
    #[inline]
    fn weight_at(&self, joint: usize) -> f32 {
        usable_weight(self.weight * self.joint_weights.get(joint).copied().unwrap_or(1.0))
    }
}

/// A blend weight as the jobs use it: negative, NaN and infinite weights count as 0.
#[inline]
pub(super) fn usable_weight(w: f32) -> f32 {
    if w > 0.0 && w.is_finite() { w } else { 0.0 }
}

/// Mixes local poses, per joint, as ozz-animation's blending job does: normal layers
/// by their weights (translations and scales averaged, rotations summed with each
/// flipped into the accumulated hemisphere, then normalised), the rest pose filling in
/// where their total weight is below `threshold`, then additive layers applied on top
/// (`t + w·Δt`, `r · nlerp(1, Δr, w)`, `s · lerp(1, Δs, w)`). A joint that only one
/// layer weighs (at or above `threshold`) takes that layer's transform exactly.
#[derive(Debug)]
pub struct BlendingJob<'a> {
    /// Normal layers.
    pub layers: &'a [BlendLayer<'a>],
    /// Additive layers (poses of deltas), applied in order after the normal blend.
    pub additive: &'a [BlendLayer<'a>],
    /// The rig's rest pose.
    pub rest: &'a [Transform],
    /// Total weight below which the rest pose fills in (ozz's default is 0.1).
    pub threshold: f32,
    /// Output: the blended local pose.
    pub out: &'a mut [Transform],
}

impl BlendingJob<'_> {
    /// Checks that every pose, mask and the output match the rest pose's length.
    pub fn validate(&self) -> Result<(), AnimationError> {
        let n = self.rest.len();
        crate::check_len("out", n, self.out.len())?;
        for (i, l) in self.layers.iter().chain(self.additive).enumerate() {
            crate::check_len("layer pose", n, l.pose.len())?;
            if !l.joint_weights.is_empty() && l.joint_weights.len() != n {
                return Err(AnimationError::MaskLength {
                    layer: i,
                    got: l.joint_weights.len(),
                    joints: n,
                });
            }
        }
        Ok(())
    }

    /// Runs the job after [`validate`](Self::validate).
    pub fn run(self) -> Result<(), AnimationError> {
        self.validate()?;
        let threshold = if self.threshold.is_finite() {
            self.threshold.max(0.0)
        } else {
            0.0
        };
        if self.additive.is_empty()
            && self.layers.len() <= UNIFORM_LAYERS
            && self.layers.iter().all(|l| l.joint_weights.is_empty())
        {
            self.blend_uniform(threshold);
            return Ok(());
        }
        for j in 0..self.rest.len() {
            let mut blended = blend_joint(self.layers, j, self.rest[j], threshold);
            for layer in self.additive {
                let w = layer.weight_at(j);
                if w > 0.0 {
                    blended = apply_additive(blended, &layer.pose[j], w);
                }
            }
            self.out[j] = blended;
        }
        Ok(())
    }
}

/// The blend of two unmasked layers written over the first one's pose, without a
/// third buffer: what a [`BlendingJob`] of `[base at w_base, other at w_other]` with
/// no additive layers gives, bit for bit. Returns false, with `base` untouched, where
/// that blend needs the rest pose (total weight below `threshold`): the caller runs
/// the job then. A cross-fade's blend, done in the buffer the first clip was sampled
/// into.
pub fn blend_pair_in_place(
    base: &mut [Transform],
    w_base: f32,
    other: &[Transform],
    w_other: f32,
    rest: &[Transform],
    threshold: f32,
) -> Result<bool, AnimationError> {
    let n = rest.len();
    crate::check_len("base", n, base.len())?;
    crate::check_len("other", n, other.len())?;
    let threshold = if threshold.is_finite() {
        threshold.max(0.0)
    } else {
        0.0
    };
    let (wa, wb) = (usable_weight(w_base), usable_weight(w_other));
    let total = wa + wb;
    if !(total >= threshold) || total <= 0.0 {
        return Ok(false);
    }
    match (wa > 0.0, wb > 0.0) {
        // One layer alone: its pose exactly.
        (true, false) => {}
        (false, true) => base.copy_from_slice(other),
        _ => {
            let inv = 1.0 / total;
            for ((a, b), rest) in base.iter_mut().zip(other).zip(rest) {
                let mut sums = BlendSums::first(a, wa);
                sums.add(b, wb);
                *a = sums.normalised(inv, rest.rotation);
            }
        }
    }
    Ok(true)
}

/// Layers the unmasked path of [`BlendingJob`] takes (a cross-fade has two or three).
pub(super) const UNIFORM_LAYERS: usize = 4;

impl BlendingJob<'_> {
    /// [`blend_joint`] for unmasked layers and no additive ones, where every joint has
    /// the same weights: the per-layer work is done once, not per joint, and every
    /// joint gets the same bits as [`blend_joint`] gives it (the same sums in the same
    /// order).
    fn blend_uniform(self, threshold: f32) {
        let mut poses: [&[Transform]; UNIFORM_LAYERS] = [&[]; UNIFORM_LAYERS];
        let mut weights = [0.0f32; UNIFORM_LAYERS];
        let (mut m, mut total) = (0, 0.0f32);
        for l in self.layers {
            let w = l.weight_at(0);
            if w > 0.0 {
                (poses[m], weights[m]) = (l.pose, w);
                m += 1;
                total += w;
            }
        }
        if m == 1 && total >= threshold {
            self.out.copy_from_slice(poses[0]);
            return;
        }
        let fill = if total < threshold {
            let w = threshold - total;
            total += w;
            Some(w)
        } else {
            None
        };
        if total <= 0.0 {
            self.out.copy_from_slice(self.rest);
            return;
        }
        let inv = 1.0 / total;
        if let (2, None) = (m, fill) {
            // A cross-fade: two poses, nothing to fill.
            let (a, b) = (poses[0], poses[1]);
            let (wa, wb) = (weights[0], weights[1]);
            for (((out, rest), a), b) in self.out.iter_mut().zip(self.rest).zip(a).zip(b) {
                let mut sums = BlendSums::first(a, wa);
                sums.add(b, wb);
                *out = sums.normalised(inv, rest.rotation);
            }
            return;
        }
        let (poses, weights) = (&poses[..m], &weights[..m]);
        for (j, (out, rest)) in self.out.iter_mut().zip(self.rest).enumerate() {
            let mut sums = BlendSums::default();
            for (pose, &w) in poses.iter().zip(weights) {
                sums.add(&pose[j], w);
            }
            if let Some(w) = fill {
                sums.add(rest, w);
            }
            *out = sums.normalised(inv, rest.rotation);
        }
    }
}

/// One joint's weighted sums while blending.
#[derive(Default)]
pub(super) struct BlendSums {
    translation: Vec3,
    scale: Vec3,
    rotation: Vec4,
}

impl BlendSums {
    /// The sums of `t` alone at weight `w`: what `default()` then `add(t, w)` gives,
    /// bit for bit (nothing accumulated yet, so no hemisphere to flip into).
    #[inline]
    fn first(t: &Transform, w: f32) -> Self {
        Self {
            translation: Vec3::ZERO + t.translation * w,
            scale: Vec3::ZERO + t.scale * w,
            rotation: Vec4::ZERO + Vec4::from(t.rotation) * w,
        }
    }

    /// Adds `t` at weight `w`, its rotation flipped into the hemisphere of what is
    /// accumulated, so opposite signs do not cancel.
    #[inline]
    fn add(&mut self, t: &Transform, w: f32) {
        // Four lanes instead of three scalars: the same IEEE operations per component.
        self.translation += t.translation * w;
        self.scale += t.scale * w;
        let q = Vec4::from(t.rotation);
        self.rotation += if self.rotation.dot(q) < 0.0 { -q } else { q } * w;
    }

    /// The sums divided by the total weight (`inv` is its inverse), the rotation
    /// normalised (`fallback` where the sum has no usable length).
    #[inline]
    fn normalised(self, inv: f32, fallback: Quat) -> Transform {
        let len2 = self.rotation.length_squared();
        Transform {
            translation: self.translation * inv,
            rotation: if len2 > 0.0 && len2.is_finite() {
                Quat::from_vec4(self.rotation / len2.sqrt())
            } else {
                fallback
            },
            scale: self.scale * inv,
        }
    }
}

/// The normal layers' blend at joint `j`.
#[inline]
pub(super) fn blend_joint(
    layers: &[BlendLayer],
    j: usize,
    rest: Transform,
    threshold: f32,
) -> Transform {
    let mut only = None;
    let mut contributors = 0;
    let mut total = 0.0f32;
    let mut sums = BlendSums::default();
    for layer in layers {
        let w = layer.weight_at(j);
        if w > 0.0 {
            contributors += 1;
            only = Some(&layer.pose[j]);
            total += w;
            sums.add(&layer.pose[j], w);
        }
    }
    if contributors == 1
        && total >= threshold
        && let Some(t) = only
    {
        return *t;
    }
    if total < threshold {
        let w = threshold - total;
        total += w;
        sums.add(&rest, w);
    }
    if total <= 0.0 {
        return rest;
    }
    sums.normalised(1.0 / total, rest.rotation)
}

/// `base` with an additive delta applied at weight `w` (in `(0, ∞)`; 1 is the whole
/// delta).
#[inline]
pub(super) fn apply_additive(base: Transform, delta: &Transform, w: f32) -> Transform {
    // An identity rotation delta (a joint the additive clip leaves as its reference)
    // leaves the rotation's bits alone.
    let rotation = if delta.rotation == Quat::IDENTITY {
        base.rotation
    } else {
        let d = if w == 1.0 {
            delta.rotation
        } else {
            nlerp(Quat::IDENTITY, delta.rotation, w)
        };
        (base.rotation * d).normalize()
    };
    Transform {
        translation: base.translation + delta.translation * w,
        rotation,
        scale: base.scale * (Vec3::ONE + (delta.scale - Vec3::ONE) * w),
    }
}

/// Normalised linear interpolation along the shorter arc.
#[inline]
pub(super) fn nlerp(a: Quat, b: Quat, t: f32) -> Quat {
    let (va, mut vb) = (Vec4::from(a), Vec4::from(b));
    if va.dot(vb) < 0.0 {
        vb = -vb;
    }
    let v = va + (vb - va) * t;
    let len2 = v.length_squared();
    if len2 > 0.0 {
        Quat::from_vec4(v / len2.sqrt())
    } else {
        a
    }
}

/// The additive deltas that turn `reference` into `pose`, joint by joint: what an
/// additive layer holds (`Δt = t − t_ref`, `Δr = r_ref⁻¹ · r`, `Δs = s / s_ref`; a zero
/// reference scale gives a delta of 1). Applying the delta of a pose to its reference
/// at weight 1 gives the pose back; the delta of the reference itself changes nothing.
pub fn additive_delta(
    pose: &[Transform],
    reference: &[Transform],
    out: &mut [Transform],
) -> Result<(), AnimationError> {
    crate::check_len("reference", pose.len(), reference.len())?;
    crate::check_len("out", pose.len(), out.len())?;
    for ((o, p), r) in out.iter_mut().zip(pose).zip(reference) {
        let s = Vec3::select(r.scale.cmpeq(Vec3::ZERO), Vec3::ONE, p.scale / r.scale);
        // Equal rotations give the identity exactly (the product would be off by a
        // rounding), so a joint at its reference changes nothing at all.
        let rotation = if p.rotation == r.rotation {
            Quat::IDENTITY
        } else {
            (r.rotation.conjugate() * p.rotation).normalize()
        };
        *o = Transform {
            translation: p.translation - r.translation,
            rotation,
            scale: s,
        };
    }
    Ok(())
}
