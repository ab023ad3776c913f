//! Inertialized transitions (David Bollo's, "Inertialization: High-Performance Animation
//! Transitions in Gears of War", GDC 2018). At the switch the pose that was shown and
//! the pose of what plays next differ by an offset per joint, changing at some rate;
//! from then on only the new animation is sampled, and the offset (translation,
//! rotation, scale) is added back and decays to zero over the transition by Bollo's
//! quintic, which starts at the offset with its rate and ends at rest with no speed and
//! no acceleration: with `τ = t / T`, `x(t) = (1 − τ)⁴ · (x₀ (1 + 4τ) + v₀ T τ)`. Where an
//! offset is already shrinking, `T` is at most five times its size over its rate of
//! shrinking, so it does not overshoot. A rotation offset is the vector `2 v / w` of its
//! quaternion `(v, w)` (taken with `w ≥ 0`; its angle is `2 atan(|r| / 2)`), turned
//! back into a rotation by normalising `(r / 2, 1)`: no trigonometry a tick.

use glam::{Quat, Vec3};

use crate::skeleton::Transform;

/// One offset's decay from `x0`, changing at `v0`, to rest at `length` seconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Decay {
    x0: Vec3,
    v0: Vec3,
    length: f32,
}

impl Decay {
    /// The decay of offset `x0`, changing at `v0`, over at most `duration` seconds.
    /// Non-finite inputs, or a duration that is not positive, give no offset at all.
    pub fn new(x0: Vec3, v0: Vec3, duration: f32) -> Self {
        if !(duration > 0.0 && duration.is_finite() && x0.is_finite() && v0.is_finite()) {
            return Self::default();
        }
        let size = x0.length();
        let shrinking = if size > 0.0 { v0.dot(x0) / size } else { 0.0 };
        let length = if shrinking < 0.0 {
            duration.min(-5.0 * size / shrinking)
        } else {
            duration
        };
        Self { x0, v0, length }
    }

    /// True when there is nothing to decay.
    pub fn is_zero(&self) -> bool {
        self.x0 == Vec3::ZERO && self.v0 == Vec3::ZERO
    }

    /// The offset `t` seconds after the switch (zero from `length` on).
    pub fn at(&self, t: f32) -> Vec3 {
        let [a, b] = weights(t, self.length);
        self.x0 * a + self.v0 * b
    }

    /// How fast the offset changes `t` seconds after the switch.
    pub fn rate(&self, t: f32) -> Vec3 {
        if !(t < self.length) {
            return Vec3::ZERO;
        }
        let tau = t.max(0.0) / self.length;
        let u = 1.0 - tau;
        let u3 = u * u * u;
        (self.x0 * (-20.0 * tau / self.length) + self.v0 * (1.0 - 5.0 * tau)) * u3
    }
}

/// The decay `t` seconds into one of `length`, as the weights of its start offset and
/// start rate: `x(t) = x₀ a + v₀ b` (zero from `length` on).
fn weights(t: f32, length: f32) -> [f32; 2] {
    if !(t < length) {
        return [0.0; 2];
    }
    let tau = t.max(0.0) / length;
    let u = 1.0 - tau;
    let u4 = (u * u) * (u * u);
    [u4 * (1.0 + 4.0 * tau), u4 * (length * tau)]
}

/// One joint's offset of one kind.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Offset {
    joint: u32,
    decay: Decay,
}

/// An inertialized transition in progress: the joints' non-zero translation, rotation
/// and scale offsets and how long ago the switch was.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Inertialization {
    /// Seconds since the switch.
    pub elapsed: f32,
    /// The transition's length.
    pub duration: f32,
    /// Translation offsets, then rotation offsets, then scale offsets, in one buffer
    /// (a player's offsets are one read from memory).
    offsets: Vec<Offset>,
    /// Where the rotations and the scales start in `offsets`.
    split: [usize; 2],
}

/// A rotation as the vector `2 v / w` of its quaternion, `w ≥ 0` (a rotation of half a
/// turn, `w = 0`, is taken as just under it).
fn rotation_vector(q: Quat) -> Vec3 {
    let q = if q.w < 0.0 { -q } else { q };
    Vec3::new(q.x, q.y, q.z) * (2.0 / q.w.max(1e-6))
}

impl Inertialization {
    /// The transition from the pose shown now (`shown`, and `shown_before`, the pose
    /// shown `h` seconds earlier) to what plays next (`next` now and `next_after`, `h`
    /// seconds on), over `duration` seconds. Joints beyond the shortest of the four
    /// poses get no offset.
    pub fn new(
        shown: &[Transform],
        shown_before: &[Transform],
        next: &[Transform],
        next_after: &[Transform],
        h: f32,
        duration: f32,
    ) -> Self {
        let h = if h > 0.0 && h.is_finite() { h } else { 1.0 };
        let joints = || {
            shown
                .iter()
                .zip(shown_before)
                .zip(next.iter().zip(next_after))
                .enumerate()
        };
        let mut offsets = Vec::new();
        let push = |offsets: &mut Vec<Offset>, joint: usize, x0: Vec3, v0: Vec3| {
            let decay = Decay::new(x0, v0, duration);
            if !decay.is_zero() {
                offsets.push(Offset {
                    joint: joint as u32,
                    decay,
                });
            }
        };
        for (j, ((s, sb), (n, na))) in joints() {
            let v = ((s.translation - sb.translation) - (na.translation - n.translation)) / h;
            push(&mut offsets, j, s.translation - n.translation, v);
        }
        let rotations = offsets.len();
        for (j, ((s, sb), (n, na))) in joints() {
            // shown = offset · next, so offset = shown · next⁻¹, taken now and `h`
            // earlier (the next pose `h` earlier as its turn over the next `h` undone):
            // the rate is their difference over `h`.
            let offset = rotation_vector(s.rotation * n.rotation.inverse());
            let next_turn = na.rotation * n.rotation.inverse();
            let offset_before = rotation_vector(sb.rotation * n.rotation.inverse() * next_turn);
            push(&mut offsets, j, offset, (offset - offset_before) / h);
        }
        let scales = offsets.len();
        for (j, ((s, sb), (n, na))) in joints() {
            let v = ((s.scale - sb.scale) - (na.scale - n.scale)) / h;
            push(&mut offsets, j, s.scale - n.scale, v);
        }
        Self {
            elapsed: 0.0,
            duration: if duration > 0.0 { duration } else { 0.0 },
            offsets,
            split: [rotations, scales],
        }
    }

    /// True once every offset has decayed (the transition is over).
    pub fn done(&self) -> bool {
        !(self.elapsed < self.duration)
    }

    /// Adds the offsets of this moment to `pose` (the new animation's pose).
    pub fn apply(&self, pose: &mut [Transform]) {
        if self.done() {
            return;
        }
        let t = self.elapsed;
        // Most offsets decay over the whole transition: their weights once a tick.
        let shared = weights(t, self.duration);
        let at = |d: &Decay| {
            let [a, b] = if d.length == self.duration {
                shared
            } else {
                weights(t, d.length)
            };
            d.x0 * a + d.v0 * b
        };
        let [r, s] = self.split;
        for o in &self.offsets[..r] {
            if let Some(p) = pose.get_mut(o.joint as usize) {
                p.translation += at(&o.decay);
            }
        }
        for o in &self.offsets[r..s] {
            if let Some(p) = pose.get_mut(o.joint as usize) {
                // (r / 2, 1) turns as its normalised self, and the pose's rotation is
                // a unit quaternion: the product's length is that of (r / 2, 1), known
                // before the product is.
                let h = at(&o.decay) * 0.5;
                let k = (1.0 + h.length_squared()).sqrt().recip();
                p.rotation = Quat::from_xyzw(h.x, h.y, h.z, 1.0) * p.rotation * k;
            }
        }
        for o in &self.offsets[s..] {
            if let Some(p) = pose.get_mut(o.joint as usize) {
                p.scale += at(&o.decay);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quintic_starts_at_the_offset_with_its_rate_and_ends_at_rest() {
        let (x0, v0) = (Vec3::new(1.0, -2.0, 0.5), Vec3::new(3.0, 1.0, -1.0));
        let d = Decay::new(x0, v0, 0.4);
        assert!(d.at(0.0).abs_diff_eq(x0, 1e-6));
        assert!(d.rate(0.0).abs_diff_eq(v0, 1e-5));
        // The rate is the offset's derivative (central differences).
        for k in 1..40 {
            let t = k as f32 * 0.01;
            let fd = (d.at(t + 1e-3) - d.at(t - 1e-3)) / 2e-3;
            assert!(
                fd.abs_diff_eq(d.rate(t), 2e-2),
                "{t}: {fd} vs {}",
                d.rate(t)
            );
        }
        // At rest at the end: no offset, no speed, and nothing after it.
        let end = d.length;
        // (to f32 rounding of terms the size of the offset)
        assert!(d.at(end - 1e-4).length() < 1e-5, "{}", d.at(end - 1e-4));
        assert!(d.rate(end - 1e-4).length() < 1e-3);
        assert_eq!(d.at(end), Vec3::ZERO);
        assert_eq!(d.at(10.0), Vec3::ZERO);
    }

    #[test]
    fn a_shrinking_offset_ends_early_rather_than_overshoot() {
        // Shrinking fast: ends at 5 · 1 / 20 = 0.25 s, and never crosses zero.
        let d = Decay::new(Vec3::X, Vec3::X * -20.0, 1.0);
        assert!((d.length - 0.25).abs() < 1e-6);
        for k in 0..=100 {
            assert!(d.at(k as f32 * 0.0025).x >= -1e-6);
        }
    }

    #[test]
    fn bad_inputs_give_no_offset() {
        for d in [
            Decay::new(Vec3::NAN, Vec3::ZERO, 1.0),
            Decay::new(Vec3::X, Vec3::INFINITY, 1.0),
            Decay::new(Vec3::X, Vec3::ZERO, 0.0),
            Decay::new(Vec3::X, Vec3::ZERO, f32::NAN),
        ] {
            assert_eq!(d.at(0.0), Vec3::ZERO);
        }
    }

    #[test]
    fn rotation_vectors_take_the_short_way_round_and_back() {
        let q = Quat::from_rotation_y(0.3);
        // |r| = 2 tan(angle / 2).
        assert!(rotation_vector(q).abs_diff_eq(Vec3::Y * 2.0 * 0.15f32.tan(), 1e-6));
        assert!(rotation_vector(-q).abs_diff_eq(rotation_vector(q), 1e-6));
        assert_eq!(rotation_vector(Quat::IDENTITY), Vec3::ZERO);
        for angle in [0.01f32, 1.0, 3.0, 3.1] {
            let q = Quat::from_rotation_x(angle) * Quat::from_rotation_z(0.2);
            let h = rotation_vector(q) * 0.5;
            let back = Quat::from_xyzw(h.x, h.y, h.z, 1.0).normalize();
            assert!(back.dot(q).abs() > 1.0 - 1e-6, "{angle}");
        }
    }
}
