//! Foot placement ([`FootPlacementJob`]): each foot of a posed character onto the
//! ground under it (ray casts against any [`RayCast`] scene), the pelvis lowered so the
//! lowest foot can reach, each leg solved by [`TwoBoneIkJob`] and each foot turned to
//! the ground's slope.

use glam::{Affine3A, Quat, Vec3, Vec3A};

use super::fk::{JointRig, Transform};
use super::two_bone::{arc, as_correction, rotation_of};
use super::{NO_PARENT, SkeletonError, TwoBoneIk, TwoBoneIkJob};
use crate::collide::RayCast;

/// One leg: hip (or shoulder), knee and ankle (or paw) joints, parents first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    /// Hip, knee and ankle joint indices.
    pub joints: [u32; 3],
    /// Height of the ankle above the sole when the foot is flat on the ground (model
    /// units, along the character's up): what the clip's floor contact looks like.
    pub ankle_height: f32,
    /// The knee's hinge in the knee's own space.
    pub mid_axis: Vec3,
    /// Model-space direction the knee points towards.
    pub pole: Vec3,
}

/// What [`FootPlacementJob`] found for one foot.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FootContact {
    /// Whether a ray found ground under the foot.
    pub grounded: bool,
    /// Whether the ankle reached where the ground puts it.
    pub reached: bool,
    /// The ground point under the foot (world space; zero when not grounded).
    pub ground: Vec3,
    /// The ground's unit normal there, facing up (world space).
    pub normal: Vec3,
    /// How high the clip lifts the foot above its floor (model units): a planted foot
    /// is 0, a stepping one is kept this far above the ground.
    pub lift: f32,
    /// Where the ankle was sent (model space; meaningful when grounded).
    pub target: Vec3,
}

/// Plants a posed character's feet on the ground (the Unreal "leg IK" / ozz foot-IK
/// recipe). For each leg the clip's ankle is dropped onto the character's floor plane
/// (`y = 0` in model space, along `up`): how high above it the clip holds the ankle
/// beyond [`Leg::ankle_height`] is the foot's lift. A ray from `reach_above` over that
/// point to `reach_below` under it finds the ground; the ankle's target is the ground
/// point raised by `ankle_height` along the ground's normal, plus the lift along up.
/// The pelvis is lowered (never raised, by at most `max_pelvis_drop`) so every target
/// is within its leg's reach; each leg is then solved by [`TwoBoneIkJob`], and each
/// ankle turned so the clip's up at the foot follows the ground's normal, by at most
/// `max_tilt` and less as the foot is lifted (none at twice its ankle height). A leg
/// without ground under it is left as the clip has it.
///
/// `locals` and `models` are the character's pose, updated (FK redone).
pub struct FootPlacementJob<'a, G: RayCast + ?Sized> {
    /// The character's joints.
    pub rig: &'a JointRig,
    /// Its local pose, corrected in place.
    pub locals: &'a mut [Transform],
    /// Its model pose (joint to character), recomputed.
    pub models: &'a mut [Affine3A],
    /// Character to world.
    pub world: Affine3A,
    /// The ground, in world space.
    pub ground: &'a G,
    /// The legs.
    pub legs: &'a [Leg],
    /// The joint lowered to let feet reach (the pelvis); `None` lowers every root.
    pub pelvis: Option<u32>,
    /// The character's up, model space (its floor is the plane through the origin
    /// across it).
    pub up: Vec3,
    /// How far above the floor the ray starts (model units): the highest step a foot
    /// is put on.
    pub reach_above: f32,
    /// How far below the floor the ray looks: the deepest.
    pub reach_below: f32,
    /// The most the pelvis is lowered (model units).
    pub max_pelvis_drop: f32,
    /// The most a foot is turned to the slope (radians).
    pub max_tilt: f32,
    /// How much of the placement is applied, `[0, 1]`.
    pub weight: f32,
    /// Output: one contact per leg.
    pub contacts: &'a mut [FootContact],
}

impl<G: RayCast + ?Sized> FootPlacementJob<'_, G> {
    /// Checks lengths, joints (each leg a chain of the rig), and that every number is
    /// finite and `up` is not zero.
    pub fn validate(&self) -> Result<(), SkeletonError> {
        let n = self.rig.len();
        crate::check_len("locals", n, self.locals.len())?;
        crate::check_len("models", n, self.models.len())?;
        crate::check_len("contacts", self.legs.len(), self.contacts.len())?;
        super::fk::check_parents(&self.rig.parents)?;
        let job = "foot placement";
        for (field, ok) in [
            ("world", self.world.is_finite()),
            ("up", self.up.is_finite() && self.up.length_squared() > 0.0),
            (
                "reach_above",
                self.reach_above.is_finite() && self.reach_above >= 0.0,
            ),
            (
                "reach_below",
                self.reach_below.is_finite() && self.reach_below >= 0.0,
            ),
            (
                "max_pelvis_drop",
                self.max_pelvis_drop.is_finite() && self.max_pelvis_drop >= 0.0,
            ),
            (
                "max_tilt",
                self.max_tilt.is_finite() && self.max_tilt >= 0.0,
            ),
            ("weight", !self.weight.is_nan()),
        ] {
            if !ok {
                return Err(super::two_bone::refuse(
                    job,
                    field,
                    "is not a finite, non-negative number (or up is zero)",
                ));
            }
        }
        if let Some(p) = self.pelvis
            && p as usize >= n
        {
            return Err(super::two_bone::refuse(
                job,
                "pelvis",
                "is not a joint of the rig",
            ));
        }
        for leg in self.legs {
            for w in leg.joints.windows(2) {
                if w[1] as usize >= n || w[0] as usize >= n || !below(self.rig, w[0], w[1]) {
                    return Err(super::two_bone::refuse(
                        job,
                        "legs",
                        "holds joints that are not hip, knee and ankle of one chain",
                    ));
                }
            }
            if !(leg.ankle_height.is_finite() && leg.mid_axis.is_finite() && leg.pole.is_finite()) {
                return Err(super::two_bone::refuse(
                    job,
                    "legs",
                    "holds a number that is not finite",
                ));
            }
        }
        Ok(())
    }

    /// Runs, after [`validate`](Self::validate); returns how far the pelvis was
    /// lowered (model units, along `up`).
    pub fn run(self) -> Result<f32, SkeletonError> {
        self.validate()?;
        let weight = self.weight.clamp(0.0, 1.0);
        for c in self.contacts.iter_mut() {
            *c = FootContact::default();
        }
        if weight == 0.0 || self.legs.is_empty() {
            return Ok(0.0);
        }
        let up = self.up.normalize();
        let world_up = self.world.transform_vector3(up).normalize();
        let to_model = self.world.inverse();
        // Where each ankle should go (model space), from the ground under it.
        for (leg, contact) in self.legs.iter().zip(self.contacts.iter_mut()) {
            let ankle = Vec3::from(self.models[leg.joints[2] as usize].translation);
            let height = ankle.dot(up);
            let lift = (height - leg.ankle_height).max(0.0);
            let on_floor = ankle - up * height;
            let from = self
                .world
                .transform_point3(on_floor + up * self.reach_above);
            let length = self
                .world
                .transform_vector3(up * (self.reach_above + self.reach_below))
                .length();
            contact.lift = lift;
            let Some(hit) = self
                .ground
                .closest_hit(from.into(), (-world_up).into(), length)
            else {
                continue;
            };
            let ground = from - world_up * hit.distance;
            let mut normal = Vec3::from(hit.normal);
            if normal.dot(world_up) < 0.0 {
                normal = -normal;
            }
            contact.grounded = true;
            contact.ground = ground;
            contact.normal = normal;
            let ground_m = to_model.transform_point3(ground);
            let normal_m = to_model.matrix3.transpose().mul_vec3a(Vec3A::from(normal));
            let normal_m = Vec3::from(normal_m).normalize();
            // The clip's ankle over the ground: raised by its height along the slope's
            // normal, and lifted as the clip lifts it.
            let target = ground_m + normal_m * leg.ankle_height + up * lift;
            contact.target = ankle + (target - ankle) * weight;
        }

        // Lower the pelvis (never raise it) so each target is within its leg's reach.
        let mut drop: f32 = 0.0;
        for (leg, contact) in self.legs.iter().zip(self.contacts.iter()) {
            if !contact.grounded {
                continue;
            }
            let [h, k, a] = leg
                .joints
                .map(|j| Vec3::from(self.models[j as usize].translation));
            let reach = h.distance(k) + k.distance(a);
            let v = contact.target - h;
            let along = v.dot(up);
            let excess = v.length_squared() - reach * reach;
            // A leg straight to its target (a rest pose's) reaches it: rounding is no
            // reason to lower the pelvis.
            if excess <= 1e-6 * reach * reach {
                continue;
            }
            // Smallest d >= 0 with |v + up·d| <= reach, or the closest approach.
            let disc = along * along - excess;
            let d = if disc >= 0.0 {
                -along - disc.sqrt()
            } else {
                -along
            };
            drop = drop.max(d);
        }
        let drop = drop.clamp(0.0, self.max_pelvis_drop);
        if drop > 0.0 {
            for j in 0..self.rig.len() {
                let lowered = match self.pelvis {
                    Some(p) => p as usize == j,
                    None => self.rig.parents[j] == NO_PARENT,
                };
                if !lowered {
                    continue;
                }
                let parent = match self.rig.parents[j] {
                    NO_PARENT => Affine3A::IDENTITY,
                    p => self.models[p as usize],
                };
                let shift = parent.inverse().transform_vector3(-up * drop);
                self.locals[j].translation += shift;
            }
            // Every joint below moves by the same model-space shift (their rotations do
            // not change): no FK needed.
            let shift = Vec3A::from(-up * drop);
            match self.pelvis {
                Some(p) => for_subtree(self.rig, p as usize, |j| {
                    self.models[j].translation += shift;
                }),
                None => {
                    for m in self.models.iter_mut() {
                        m.translation += shift;
                    }
                }
            }
        }

        // Each leg onto its target, then its foot turned to the slope: the foot keeps
        // the turn the clip gives it in the character's space, tilted from the clip's
        // up to the ground's normal (less as the clip lifts it), whatever the leg's
        // correction turned it by.
        for (leg, contact) in self.legs.iter().zip(self.contacts.iter_mut()) {
            if !contact.grounded {
                continue;
            }
            let [h, k, a] = leg.joints.map(|j| j as usize);
            let clip_foot = rotation_of(&self.models[a]);
            let parent = match self.rig.parents[h] {
                NO_PARENT => Affine3A::IDENTITY,
                p => self.models[p as usize],
            };
            let ik = TwoBoneIkJob {
                parent,
                start: self.models[h],
                mid: self.models[k],
                end: self.models[a].translation.into(),
                target: contact.target,
                pole: leg.pole,
                mid_axis: leg.mid_axis,
                ..TwoBoneIkJob::default()
            }
            .run()?;
            self.locals[h].rotation =
                TwoBoneIk::apply(self.locals[h].rotation, ik.start_correction);
            self.locals[k].rotation = TwoBoneIk::apply(self.locals[k].rotation, ik.mid_correction);
            // FK of this leg's subtree: the next leg's solve starts from this one's pose
            // (legs that share joints then compose).
            fk_below(self.rig, self.locals, self.models, h);
            let ankle = Vec3::from(self.models[a].translation);
            contact.reached = ik.reached
                || ankle.distance(contact.target) <= 1e-5 * (1.0 + contact.target.length());
            let normal_m = to_model
                .matrix3
                .transpose()
                .mul_vec3a(Vec3A::from(contact.normal));
            let fade = if leg.ankle_height > 0.0 {
                (1.0 - contact.lift / (2.0 * leg.ankle_height)).clamp(0.0, 1.0)
            } else {
                1.0
            };
            let full = arc(Vec3A::from(up), normal_m.normalize());
            let angle = full.angle_between(Quat::IDENTITY);
            let share = if angle > 0.0 {
                (self.max_tilt / angle).min(1.0) * fade * weight
            } else {
                0.0
            };
            let slope = Quat::IDENTITY.slerp(full, share);
            // From the foot as it is now to the clip's foot tilted by the slope share: a
            // model-space turn about the ankle, as a correction of its local rotation.
            let now = rotation_of(&self.models[a]);
            let delta = (slope * clip_foot * now.conjugate()).normalize();
            if delta.angle_between(Quat::IDENTITY) > 0.0 {
                let c = as_correction(now, delta);
                self.locals[a].rotation = TwoBoneIk::apply(self.locals[a].rotation, c);
                fk_below(self.rig, self.locals, self.models, a);
            }
        }
        Ok(drop)
    }
}

/// FK of the joints at and below `top` (after `validate`: parents come first, so the
/// subtree lies after `top`), from the models above it; the rest are left as they are.
fn fk_below(rig: &JointRig, locals: &[Transform], models: &mut [Affine3A], top: usize) {
    for_subtree(rig, top, |j| {
        let parent = match rig.parents[j] {
            NO_PARENT => Affine3A::IDENTITY,
            p => models[p as usize],
        };
        models[j] = parent * locals[j].to_affine();
    });
}

/// Calls `f` on `top` and every joint below it, parents first (after `validate`:
/// parents come first, so the subtree lies after `top`). One pass that marks the
/// subtree in a bit set for rigs of up to 512 joints; larger ones walk up from each.
fn for_subtree(rig: &JointRig, top: usize, mut f: impl FnMut(usize)) {
    const MARKED: usize = 512;
    f(top);
    let n = rig.len();
    if n <= MARKED {
        let mut inside = [0u64; MARKED / 64];
        inside[top / 64] |= 1 << (top % 64);
        for j in top + 1..n {
            let p = rig.parents[j] as usize;
            if rig.parents[j] != NO_PARENT && p >= top && (inside[p / 64] >> (p % 64)) & 1 == 1 {
                inside[j / 64] |= 1 << (j % 64);
                f(j);
            }
        }
        return;
    }
    for j in top + 1..n {
        // Up from `j` until `top` or a joint before it (no joint before `top` is below it).
        let mut k = j;
        let inside = loop {
            match rig.parents[k] {
                NO_PARENT => break false,
                p if p as usize == top => break true,
                p if (p as usize) < top => break false,
                p => k = p as usize,
            }
        };
        if inside {
            f(j);
        }
    }
}

/// Whether `child` is strictly below `parent`.
fn below(rig: &JointRig, parent: u32, child: u32) -> bool {
    let mut j = child as usize;
    for _ in 0..rig.len() {
        match rig.parents.get(j) {
            Some(&NO_PARENT) | None => return false,
            Some(&p) if p == parent => return true,
            Some(&p) => j = p as usize,
        }
    }
    false
}
