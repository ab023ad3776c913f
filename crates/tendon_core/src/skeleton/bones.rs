//! The Scotty3D bone model: bones with extents, rolls and Euler poses in degrees, a
//! base, and IK goals on bone tips.

use glam::{Affine3A, EulerRot, Mat3, Mat4, Quat, Vec3, Vec3A};

use super::{JointRig, NO_PARENT, SkeletonError, Transform};

/// Per-axis limits on a bone's Euler pose, in degrees, honoured by every IK solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lower bound per axis (x, y, z).
    pub min: Vec3,
    /// Upper bound per axis (x, y, z).
    pub max: Vec3,
}

impl JointLimits {
    /// Clamps a pose into the limits.
    #[inline]
    pub fn clamp(&self, pose: Vec3) -> Vec3 {
        pose.clamp(self.min, self.max)
    }
}

/// A bone of the Scotty3D model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bone {
    /// Vector from the bone's base to its tip (where children start); its local y axis.
    pub extent: Vec3,
    /// Twist of the local x axis about y, in degrees.
    pub roll: f32,
    /// Capsule radius; also the reach of automatic skinning weights.
    pub radius: f32,
    /// Parent bone (an earlier index), or `None` for a root.
    pub parent: Option<u32>,
    /// Euler angles in degrees, applied as `R(z) · R(y) · R(x)` about the bone's axes.
    pub pose: Vec3,
    /// Optional per-axis limits on `pose`.
    pub limits: Option<JointLimits>,
    /// Stable id used by animation channels (`bone.<channel_id>.pose`).
    pub channel_id: u32,
}

impl Default for Bone {
    fn default() -> Self {
        Self {
            extent: Vec3::ZERO,
            roll: 0.0,
            radius: 0.5,
            parent: None,
            pose: Vec3::ZERO,
            limits: None,
            channel_id: 0,
        }
    }
}

impl Bone {
    /// The bone's rotation axes `[x, y, z]` in its parent-translated frame: y along the
    /// extent (or +y when the extent is ~0), x the skeleton's x made orthogonal to y
    /// (or z when y is parallel to x), z = x × y, then x and z turned by `roll`.
    pub fn rotation_axes(&self) -> [Vec3; 3] {
        let mut y = self.extent.normalize_or_zero();
        if y == Vec3::ZERO || !y.is_finite() {
            y = Vec3::Y;
        }
        let mut x = (Vec3::X - Vec3::X.dot(y) * y).normalize_or_zero();
        if x == Vec3::ZERO {
            x = (Vec3::Z - Vec3::Z.dot(y) * y).normalize_or_zero();
        }
        let z = x.cross(y);
        let (sr, cr) = self.roll.to_radians().sin_cos();
        [cr * x - sr * z, y, cr * z + sr * x]
    }
}

/// An IK handle: pulls the tip of `bone` toward `target` (skeleton-local) while enabled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkGoal {
    /// The bone whose tip is pulled.
    pub bone: u32,
    /// Target position, skeleton-local.
    pub target: Vec3,
    /// Disabled handles contribute nothing.
    pub enabled: bool,
    /// Stable id used by animation channels (`handle.<channel_id>.target`).
    pub channel_id: u32,
}

/// The Scotty3D skeleton: bones stored parents-first, a base, and IK handles.
///
/// Fields are public for editing; [`BoneRig::validate`] checks them. Methods never
/// panic on an invalid skeleton: a bone whose parent is not an earlier bone is treated
/// as a root, and handles on missing bones are ignored.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BoneRig {
    /// Root position in the bind pose.
    pub base: Vec3,
    /// Added to `base` in the current pose; never changed by IK.
    pub base_offset: Vec3,
    /// Bones, parents first.
    pub bones: Vec<Bone>,
    /// IK handles.
    pub handles: Vec<IkGoal>,
}

/// A bone's frame in the current pose, as IK needs it: its base point and its three
/// rotation axes, all skeleton-local (z before any of the bone's rotations, y after
/// R(z), x after R(z)·R(y)).
#[derive(Debug, Clone, Copy, Default)]
pub struct BoneFrame {
    /// Base point of the bone.
    pub origin: Vec3A,
    /// Rotation axes for the pose's x, y and z angles.
    pub axes: [Vec3A; 3],
}

impl BoneRig {
    /// A straight chain of `bones` equal bones along +Y from the base, `length` long in
    /// all (an arm, a tail, a rope; the IK benchmarks' test subject). A zero count or a
    /// length that is not positive and finite gives an empty skeleton.
    pub fn chain(bones: usize, length: f32) -> Self {
        let mut s = Self::default();
        if !(length > 0.0 && length.is_finite()) {
            return s;
        }
        let extent = Vec3::new(0.0, length / bones.max(1) as f32, 0.0);
        let mut parent = None;
        for _ in 0..bones {
            match s.add_bone(parent, extent) {
                Ok(b) => parent = Some(b),
                Err(_) => break,
            }
        }
        s
    }

    /// Appends a bone; `parent` must be an existing bone.
    pub fn add_bone(&mut self, parent: Option<u32>, extent: Vec3) -> Result<u32, SkeletonError> {
        let index = self.bones.len();
        if let Some(p) = parent
            && p as usize >= index
        {
            return Err(SkeletonError::ParentOutOfOrder {
                bone: index,
                parent: p,
            });
        }
        if !extent.is_finite() {
            return Err(SkeletonError::NonFinite {
                bone: index,
                field: "extent",
            });
        }
        let channel_id = self
            .bones
            .iter()
            .map(|b| b.channel_id + 1)
            .max()
            .unwrap_or(0);
        self.bones.push(Bone {
            extent,
            parent,
            channel_id,
            ..Bone::default()
        });
        Ok(index as u32)
    }

    /// Appends an enabled handle on an existing bone.
    pub fn add_handle(&mut self, bone: u32, target: Vec3) -> Result<u32, SkeletonError> {
        let handle = self.handles.len();
        if bone as usize >= self.bones.len() {
            return Err(SkeletonError::HandleOnMissingBone {
                handle,
                bone,
                bones: self.bones.len(),
            });
        }
        if !target.is_finite() {
            return Err(SkeletonError::NonFiniteTarget { handle });
        }
        let channel_id = self
            .handles
            .iter()
            .map(|h| h.channel_id + 1)
            .max()
            .unwrap_or(0);
        self.handles.push(IkGoal {
            bone,
            target,
            enabled: true,
            channel_id,
        });
        Ok(handle as u32)
    }

    /// Checks ordering, finiteness, radii, limits and handles.
    pub fn validate(&self) -> Result<(), SkeletonError> {
        let sk = usize::MAX;
        if !self.base.is_finite() {
            return Err(SkeletonError::NonFinite {
                bone: sk,
                field: "base",
            });
        }
        if !self.base_offset.is_finite() {
            return Err(SkeletonError::NonFinite {
                bone: sk,
                field: "base_offset",
            });
        }
        for (i, b) in self.bones.iter().enumerate() {
            if let Some(p) = b.parent
                && p as usize >= i
            {
                return Err(SkeletonError::ParentOutOfOrder { bone: i, parent: p });
            }
            let nf = |field| Err(SkeletonError::NonFinite { bone: i, field });
            if !b.extent.is_finite() {
                return nf("extent");
            }
            if !b.pose.is_finite() {
                return nf("pose");
            }
            if !b.roll.is_finite() {
                return nf("roll");
            }
            if !b.radius.is_finite() {
                return nf("radius");
            }
            if b.radius < 0.0 {
                return Err(SkeletonError::NegativeRadius {
                    bone: i,
                    radius: b.radius,
                });
            }
            if let Some(l) = b.limits {
                if !(l.min.is_finite() && l.max.is_finite()) {
                    return nf("limits");
                }
                if l.min.cmpgt(l.max).any() {
                    return Err(SkeletonError::InvertedLimit {
                        bone: i,
                        min: l.min,
                        max: l.max,
                    });
                }
            }
        }
        for (h, handle) in self.handles.iter().enumerate() {
            if handle.bone as usize >= self.bones.len() {
                return Err(SkeletonError::HandleOnMissingBone {
                    handle: h,
                    bone: handle.bone,
                    bones: self.bones.len(),
                });
            }
            if !handle.target.is_finite() {
                return Err(SkeletonError::NonFiniteTarget { handle: h });
            }
        }
        Ok(())
    }

    /// Parent index of bone `i` for FK, with invalid parents (not an earlier bone)
    /// treated as roots.
    #[inline]
    pub fn parent_of(&self, i: usize) -> Option<usize> {
        match self.bones[i].parent {
            Some(p) if (p as usize) < i => Some(p as usize),
            _ => None,
        }
    }

    /// Parent indices in the `NO_PARENT` convention (invalid parents become roots).
    pub fn parents(&self) -> Vec<u32> {
        let mut out = vec![NO_PARENT; self.bones.len()];
        self.parents_into(&mut out);
        out
    }

    /// [`BoneRig::parents`] into a slice (one entry per bone; extra entries untouched).
    pub fn parents_into(&self, out: &mut [u32]) {
        for (i, p) in out.iter_mut().enumerate().take(self.bones.len()) {
            *p = self.parent_of(i).map_or(NO_PARENT, |p| p as u32);
        }
    }

    /// Bind-pose bone-to-skeleton transforms: pure translations.
    pub fn bind_pose(&self) -> Vec<Mat4> {
        let mut out = vec![Affine3A::IDENTITY; self.bones.len()];
        self.bind_pose_into(&mut out);
        out.iter().map(|&a| Mat4::from(a)).collect()
    }

    /// [`BoneRig::bind_pose`] into a slice (one entry per bone; extra entries untouched).
    pub fn bind_pose_into(&self, out: &mut [Affine3A]) {
        for i in 0..self.bones.len().min(out.len()) {
            out[i] = match self.parent_of(i) {
                None => Affine3A::from_translation(self.base),
                Some(p) => {
                    let mut a = out[p];
                    a.translation += Vec3A::from(self.bones[p].extent);
                    a
                }
            };
        }
    }

    /// The inverse of each bone's bind transform (what skinning multiplies by), into a
    /// slice (one entry per bone; extra entries untouched). Bind transforms are
    /// translations, so always invertible.
    pub fn inverse_bind_into(&self, out: &mut [Affine3A]) {
        self.bind_pose_into(out);
        for b in out.iter_mut().take(self.bones.len()) {
            *b = b.inverse();
        }
    }

    /// Current-pose bone-to-skeleton transforms.
    pub fn current_pose(&self) -> Vec<Mat4> {
        let mut out = vec![Affine3A::IDENTITY; self.bones.len()];
        self.current_pose_into(&mut out);
        out.iter().map(|&a| Mat4::from(a)).collect()
    }

    /// [`BoneRig::current_pose`] into a slice, without allocating: the one pass IK
    /// uses, which also yields each bone's rotation frame. It equals
    /// [`LocalToModelJob`](super::LocalToModelJob) over
    /// [`current_locals_into`](Self::current_locals_into) bit for bit (the same products
    /// in the same order; `tests/kinematics.rs` checks it), which is what the ECS's FK
    /// runs.
    pub fn current_pose_into(&self, out: &mut [Affine3A]) {
        self.pose_frames_into(out, &mut []);
    }

    /// Local (bone-to-parent) transforms of the current pose: root
    /// `T(base + base_offset) · R`, child `T(extent[parent]) · R`, with
    /// `R = R(z, pose.z) · R(y, pose.y) · R(x, pose.x)` about the bone's axes.
    pub fn current_locals_into(&self, out: &mut [Affine3A]) {
        for i in 0..self.bones.len().min(out.len()) {
            let b = &self.bones[i];
            let offset = match self.parent_of(i) {
                None => self.base + self.base_offset,
                Some(p) => self.bones[p].extent,
            };
            let rot = pose_rotation(&b.rotation_axes(), b.pose);
            out[i] = Affine3A::from_rotation_translation(rot, offset);
        }
    }

    /// [`BoneRig::current_locals_into`] as translation, rotation and scale (scale 1):
    /// the bone model's current pose as a local pose of its [`JointRig`](super::JointRig).
    pub fn current_local_pose_into(&self, out: &mut [Transform]) {
        for i in 0..self.bones.len().min(out.len()) {
            let b = &self.bones[i];
            out[i] = Transform {
                translation: match self.parent_of(i) {
                    None => self.base + self.base_offset,
                    Some(p) => self.bones[p].extent,
                },
                rotation: pose_rotation(&b.rotation_axes(), b.pose),
                scale: Vec3::ONE,
            };
        }
    }

    /// The bone model in its bind pose (every pose angle zero) as a local pose:
    /// [`current_local_pose_into`](Self::current_local_pose_into)'s translations with
    /// identity rotations.
    pub fn bind_local_pose_into(&self, out: &mut [Transform]) {
        self.current_local_pose_into(out);
        for t in out.iter_mut().take(self.bones.len()) {
            t.rotation = Quat::IDENTITY;
        }
    }

    /// The bone model as a general joint rig: one joint per bone (named `names[i]`, or
    /// `bone<i>`), the same parents, and its current pose as the rest pose. FK of that
    /// rig gives [`BoneRig::current_pose`] bit for bit.
    pub fn joint_rig(&self, names: &[String]) -> JointRig {
        let n = self.bones.len();
        let mut rest = vec![Transform::IDENTITY; n];
        self.current_local_pose_into(&mut rest);
        JointRig {
            names: (0..n)
                .map(|i| names.get(i).cloned().unwrap_or_else(|| format!("bone{i}")))
                .collect(),
            parents: self.parents(),
            rest,
        }
    }

    /// Current pose and, when `frames` is long enough, each bone's IK frame.
    pub fn pose_frames_into(&self, models: &mut [Affine3A], frames: &mut [BoneFrame]) {
        self.pose_with_axes(None, models, frames);
    }

    /// [`BoneRig::pose_frames_into`] with each bone's rotation axes precomputed
    /// (they depend only on extent and roll, which IK never changes).
    pub(super) fn pose_with_axes(
        &self,
        axes: Option<&[[Vec3; 3]]>,
        models: &mut [Affine3A],
        frames: &mut [BoneFrame],
    ) {
        for i in 0..self.bones.len().min(models.len()) {
            let b = &self.bones[i];
            let before = match self.parent_of(i) {
                None => Affine3A::from_translation(self.base + self.base_offset),
                Some(p) => {
                    let mut a = models[p];
                    a.translation += a.matrix3 * Vec3A::from(self.bones[p].extent);
                    a
                }
            };
            let [ax, ay, az] = match axes.and_then(|a| a.get(i)) {
                Some(a) => *a,
                None => b.rotation_axes(),
            };
            let p = b.pose * (std::f32::consts::PI / 180.0);
            let rz = Quat::from_axis_angle(az, p.z);
            let ry = Quat::from_axis_angle(ay, p.y);
            let rx = Quat::from_axis_angle(ax, p.x);
            let rzy = rz * ry;
            if let Some(f) = frames.get_mut(i) {
                let m = before.matrix3;
                *f = BoneFrame {
                    origin: before.translation,
                    axes: [
                        m * Vec3A::from(rzy * ax),
                        m * Vec3A::from(rz * ay),
                        m * Vec3A::from(az),
                    ],
                };
            }
            models[i] = before * Affine3A::from_quat(rzy * rx);
        }
    }

    /// Tip of each bone, `P[i] · extent_i`, from model transforms.
    #[inline]
    pub(super) fn tip(&self, models: &[Affine3A], bone: usize) -> Vec3A {
        models[bone].transform_point3a(Vec3A::from(self.bones[bone].extent))
    }

    /// Turns `bone` by a local correction (its rotation becomes `rotation · correction`),
    /// written back as the Euler pose angles nearest its current ones: how the analytic
    /// IK jobs' corrections ([`TwoBoneIk`](super::TwoBoneIk), [`AimIk`](super::AimIk))
    /// reach the bone model. Joint limits are not applied. A missing bone, or a
    /// non-finite or identity correction, changes nothing.
    pub fn turn_bone(&mut self, bone: usize, correction: Quat) {
        let Some(b) = self.bones.get_mut(bone) else {
            return;
        };
        if correction == Quat::IDENTITY || !correction.is_finite() {
            return;
        }
        let axes = b.rotation_axes();
        let turned = pose_rotation(&axes, b.pose) * correction;
        b.pose = pose_angles(&axes, turned, b.pose);
    }

    /// Tip of `bone` in the current pose (skeleton-local).
    pub fn tip_in_current_pose(&self, bone: usize) -> Option<Vec3> {
        if bone >= self.bones.len() {
            return None;
        }
        let mut models = vec![Affine3A::IDENTITY; self.bones.len()];
        self.current_pose_into(&mut models);
        Some(self.tip(&models, bone).into())
    }
    /// True for a handle that takes part in IK.
    #[inline]
    pub(super) fn active(&self, h: &IkGoal) -> bool {
        h.enabled && (h.bone as usize) < self.bones.len() && h.target.is_finite()
    }
}

/// `R(z, θz) · R(y, θy) · R(x, θx)` about the given axes, angles in degrees.
#[inline]
pub fn pose_rotation(axes: &[Vec3; 3], pose_degrees: Vec3) -> Quat {
    let p = pose_degrees * (std::f32::consts::PI / 180.0);
    Quat::from_axis_angle(axes[2], p.z)
        * Quat::from_axis_angle(axes[1], p.y)
        * Quat::from_axis_angle(axes[0], p.x)
}

/// The Euler pose angles, in degrees, whose [`pose_rotation`] about `axes` is
/// `rotation`: of the two angle triples that give one rotation (each angle also free to
/// move by whole turns) the one nearest `near`, so a pose read back from a blended
/// rotation continues the bone's last angles instead of jumping by 360°. A non-finite
/// rotation gives `near`; a non-finite `near` counts as zero.
pub fn pose_angles(axes: &[Vec3; 3], rotation: Quat, near: Vec3) -> Vec3 {
    let near = if near.is_finite() { near } else { Vec3::ZERO };
    if !rotation.is_finite() || rotation.length_squared() == 0.0 {
        return near;
    }
    // In the bone's frame the axes are x, y and z: R(z)·R(y)·R(x) there is glam's ZYX.
    let frame = Quat::from_mat3(&Mat3::from_cols(axes[0], axes[1], axes[2]));
    let canonical = frame.conjugate() * rotation.normalize() * frame;
    let (z, y, x) = canonical.to_euler(EulerRot::ZYX);
    let a = Vec3::new(x, y, z) * (180.0 / std::f32::consts::PI);
    let b = Vec3::new(a.x + 180.0, 180.0 - a.y, a.z + 180.0);
    let closest = |v: Vec3| v + 360.0 * ((near - v) / 360.0).round();
    let (a, b) = (closest(a), closest(b));
    if a.distance_squared(near) <= b.distance_squared(near) {
        a
    } else {
        b
    }
}
