//! Skeletons: the Scotty3D bone model, a general joint model for glTF-style rigs,
//! forward kinematics shared by both, and inverse kinematics on the bone model.
//!
//! Both models reduce to the same thing for FK: a parents-first list of parent
//! indices and one local transform per joint, composed by [`LocalToModelJob`].

use crate::check_len;
use glam::{Affine3A, Mat4, Quat, Vec3, Vec3A};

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

/// Forward kinematics: composes local transforms down a parents-first hierarchy into
/// model space (`models[i] = root · … · locals[parent] · locals[i]`).
#[derive(Debug)]
pub struct LocalToModelJob<'a> {
    /// Parent of each joint (`NO_PARENT` for roots); every parent precedes its child.
    pub parents: &'a [u32],
    /// Local (joint-to-parent) transforms.
    pub locals: &'a [Affine3A],
    /// Applied to roots (the skeleton's placement in its model).
    pub root: Affine3A,
    /// Output: joint-to-model transforms.
    pub models: &'a mut [Affine3A],
}

impl LocalToModelJob<'_> {
    /// Checks lengths and that parents come first.
    pub fn validate(&self) -> Result<(), SkeletonError> {
        check_len("locals", self.parents.len(), self.locals.len())?;
        check_len("models", self.parents.len(), self.models.len())?;
        check_parents(self.parents)
    }

    /// Runs the job after [`validate`](Self::validate).
    pub fn run(self) -> Result<(), SkeletonError> {
        self.validate()?;
        for i in 0..self.parents.len() {
            let p = self.parents[i];
            self.models[i] = if p == NO_PARENT {
                self.root * self.locals[i]
            } else {
                self.models[p as usize] * self.locals[i]
            };
        }
        Ok(())
    }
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

/// Checks that each parent index is `NO_PARENT` or an earlier joint.
pub fn check_parents(parents: &[u32]) -> Result<(), SkeletonError> {
    for (i, &p) in parents.iter().enumerate() {
        if p != NO_PARENT && p as usize >= i {
            return Err(SkeletonError::ParentOutOfOrder { bone: i, parent: p });
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// General joint model (glTF-style rigs)
// ---------------------------------------------------------------------------

/// Translation, rotation and scale, applied as `T · R · S`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// Translation.
    pub translation: Vec3,
    /// Rotation (unit quaternion).
    pub rotation: Quat,
    /// Per-axis scale.
    pub scale: Vec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    /// No translation, rotation or scale.
    pub const IDENTITY: Self = Self {
        translation: Vec3::ZERO,
        rotation: Quat::IDENTITY,
        scale: Vec3::ONE,
    };

    /// The affine matrix `T · R · S`.
    #[inline]
    pub fn to_affine(&self) -> Affine3A {
        Affine3A::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.translation.is_finite() && self.rotation.is_finite() && self.scale.is_finite()
    }
}

/// A joint hierarchy with a rest transform per joint (what glTF rigs import to).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointRig {
    /// Joint names (may be empty strings).
    pub names: Vec<String>,
    /// Parent of each joint, parents-first; `NO_PARENT` for roots.
    pub parents: Vec<u32>,
    /// Rest (bind-time local) transform of each joint.
    pub rest: Vec<Transform>,
}

impl JointRig {
    /// Number of joints.
    pub fn len(&self) -> usize {
        self.parents.len()
    }

    /// True when the rig has no joints.
    pub fn is_empty(&self) -> bool {
        self.parents.is_empty()
    }

    /// Checks lengths, ordering and finiteness.
    pub fn validate(&self) -> Result<(), SkeletonError> {
        check_len("names", self.parents.len(), self.names.len())?;
        check_len("rest", self.parents.len(), self.rest.len())?;
        check_parents(&self.parents)?;
        for (i, t) in self.rest.iter().enumerate() {
            if !t.is_finite() {
                return Err(SkeletonError::NonFinite {
                    bone: i,
                    field: "rest",
                });
            }
        }
        Ok(())
    }

    /// A pose equal to the rest transforms.
    pub fn rest_pose(&self) -> JointPose {
        JointPose {
            locals: self.rest.clone(),
        }
    }

    /// Model-space transforms of `pose` (one per joint) into `models`, using `locals`
    /// as scratch for the affine locals. No allocation.
    pub fn model_transforms_into(
        &self,
        pose: &JointPose,
        root: Affine3A,
        locals: &mut [Affine3A],
        models: &mut [Affine3A],
    ) -> Result<(), SkeletonError> {
        check_len("pose", self.len(), pose.locals.len())?;
        check_len("locals", self.len(), locals.len())?;
        for (l, t) in locals.iter_mut().zip(&pose.locals) {
            *l = t.to_affine();
        }
        LocalToModelJob {
            parents: &self.parents,
            locals,
            root,
            models,
        }
        .run()
    }
}

/// The current local transform of every joint of a [`JointRig`]. Animation writes
/// rotations (and, for glTF, translations and scales) here.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointPose {
    /// Local transform per joint.
    pub locals: Vec<Transform>,
}

// ---------------------------------------------------------------------------
// Scotty3D bone model
// ---------------------------------------------------------------------------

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

    /// Parent index of bone `i` for FK, with invalid parents treated as roots.
    #[inline]
    fn parent_of(&self, i: usize) -> Option<usize> {
        match self.bones[i].parent {
            Some(p) if (p as usize) < i => Some(p as usize),
            _ => None,
        }
    }

    /// Parent indices in the `NO_PARENT` convention (invalid parents become roots).
    pub fn parents(&self) -> Vec<u32> {
        (0..self.bones.len())
            .map(|i| self.parent_of(i).map_or(NO_PARENT, |p| p as u32))
            .collect()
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

    /// Current-pose bone-to-skeleton transforms.
    pub fn current_pose(&self) -> Vec<Mat4> {
        let mut out = vec![Affine3A::IDENTITY; self.bones.len()];
        self.current_pose_into(&mut out);
        out.iter().map(|&a| Mat4::from(a)).collect()
    }

    /// [`BoneRig::current_pose`] into a slice, without allocating.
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

    /// Current pose and, when `frames` is long enough, each bone's IK frame.
    pub fn pose_frames_into(&self, models: &mut [Affine3A], frames: &mut [BoneFrame]) {
        self.pose_with_axes(None, models, frames);
    }

    /// [`BoneRig::pose_frames_into`] with each bone's rotation axes precomputed
    /// (they depend only on extent and roll, which IK never changes).
    fn pose_with_axes(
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
    fn tip(&self, models: &[Affine3A], bone: usize) -> Vec3A {
        models[bone].transform_point3a(Vec3A::from(self.bones[bone].extent))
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
    fn active(&self, h: &IkGoal) -> bool {
        h.enabled && (h.bone as usize) < self.bones.len() && h.target.is_finite()
    }

    /// IK energy `Σ ½ |tip - target|²` over enabled handles, in the current pose.
    pub fn ik_energy(&self) -> f32 {
        let mut models = vec![Affine3A::IDENTITY; self.bones.len()];
        self.current_pose_into(&mut models);
        self.energy_from(&models)
    }

    fn energy_from(&self, models: &[Affine3A]) -> f32 {
        self.handles
            .iter()
            .filter(|h| self.active(h))
            .map(|h| {
                0.5 * (self.tip(models, h.bone as usize) - Vec3A::from(h.target)).length_squared()
            })
            .sum()
    }

    /// Gradient of the IK energy with respect to each bone's pose angles, per radian:
    /// `∂f/∂θ = (tip - target) · (a × (tip - r))` summed over enabled handles.
    pub fn gradient_in_current_pose(&self) -> Vec<Vec3> {
        let n = self.bones.len();
        let mut models = vec![Affine3A::IDENTITY; n];
        let mut frames = vec![BoneFrame::default(); n];
        let mut grad = vec![Vec3A::ZERO; n];
        self.pose_frames_into(&mut models, &mut frames);
        self.gradient_from(&models, &frames, &mut grad);
        grad.into_iter().map(Vec3::from).collect()
    }

    fn gradient_from(&self, models: &[Affine3A], frames: &[BoneFrame], grad: &mut [Vec3A]) {
        grad.fill(Vec3A::ZERO);
        for h in self.handles.iter().filter(|h| self.active(h)) {
            let p = self.tip(models, h.bone as usize);
            let e = p - Vec3A::from(h.target);
            let mut b = Some(h.bone as usize);
            while let Some(i) = b {
                let f = &frames[i];
                let d = p - f.origin;
                grad[i] += Vec3A::new(
                    e.dot(f.axes[0].cross(d)),
                    e.dot(f.axes[1].cross(d)),
                    e.dot(f.axes[2].cross(d)),
                );
                b = self.parent_of(i);
            }
        }
    }

    fn clamp_pose(&mut self, i: usize) {
        if let Some(l) = self.bones[i].limits {
            self.bones[i].pose = l.clamp(self.bones[i].pose);
        }
    }

    /// Scotty3D's IK: up to `steps` iterations of gradient descent on the pose angles
    /// with a backtracking (Armijo) line search, honouring joint limits by projection.
    /// Returns true once at a minimum (energy ~0 or gradient ~0), false if the steps
    /// ran out first or the skeleton is invalid (then nothing changes).
    pub fn solve_ik(&mut self, steps: u32) -> bool {
        self.solve_ik_with(steps, &mut IkWorkspace::default())
    }

    /// [`BoneRig::solve_ik`] with reusable scratch, so solving every tick does not allocate.
    pub fn solve_ik_with(&mut self, steps: u32, ws: &mut IkWorkspace) -> bool {
        if self.validate().is_err() {
            return false;
        }
        ws.prepare(self);
        let n = self.bones.len();
        let deg = 180.0 / std::f32::consts::PI;
        for _ in 0..steps {
            self.pose_with_axes(Some(&ws.axes), &mut ws.models, &mut ws.frames);
            let f = self.energy_from(&ws.models);
            if f <= CONVERGED_ENERGY {
                return true;
            }
            self.gradient_from(&ws.models, &ws.frames, &mut ws.grad);
            // Gradient with respect to degrees (the units of `pose`).
            let g2: f32 = ws.grad.iter().map(|g| g.length_squared()).sum::<f32>() / (deg * deg);
            if g2 <= CONVERGED_GRADIENT2 {
                return true;
            }
            ws.save_poses(self);
            // Start from the step that would zero a linear model of f, then halve.
            let mut tau = 2.0 * f / g2;
            let mut accepted = false;
            for _ in 0..40 {
                let mut decrease = 0.0;
                for i in 0..n {
                    let g = Vec3::from(ws.grad[i]) / deg;
                    self.bones[i].pose = ws.saved[i] - tau * g;
                    self.clamp_pose(i);
                    decrease += g.dot(ws.saved[i] - self.bones[i].pose);
                }
                self.pose_with_axes(Some(&ws.axes), &mut ws.models, &mut []);
                let f_new = self.energy_from(&ws.models);
                if f_new <= f - 1e-4 * decrease && f_new < f {
                    accepted = true;
                    break;
                }
                tau *= 0.5;
            }
            if !accepted {
                // No descent possible along the (projected) gradient: a minimum.
                ws.restore_poses(self);
                return true;
            }
        }
        false
    }
}

/// Energy below which IK counts as converged (a residual of about 1e-5).
const CONVERGED_ENERGY: f32 = 5e-11;
/// Squared gradient norm (per degree) below which IK counts as at a minimum.
const CONVERGED_GRADIENT2: f32 = 1e-18;

/// `R(z, θz) · R(y, θy) · R(x, θx)` about the given axes, angles in degrees.
#[inline]
pub fn pose_rotation(axes: &[Vec3; 3], pose_degrees: Vec3) -> Quat {
    let p = pose_degrees * (std::f32::consts::PI / 180.0);
    Quat::from_axis_angle(axes[2], p.z)
        * Quat::from_axis_angle(axes[1], p.y)
        * Quat::from_axis_angle(axes[0], p.x)
}

/// Options for [`BoneRig::solve_ik_lm`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    /// Maximum iterations (accepted or rejected steps).
    pub max_iterations: u32,
    /// Converged when every enabled handle's tip is within this distance of its target.
    pub tolerance: f32,
}

impl Default for LmOptions {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            tolerance: 1e-4,
        }
    }
}

/// What an IK solve did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IkReport {
    /// Iterations used.
    pub iterations: u32,
    /// Final energy `Σ ½ |tip - target|²`.
    pub energy: f32,
    /// Largest distance of an enabled handle's tip from its target.
    pub max_residual: f32,
    /// Every handle within tolerance.
    pub reached: bool,
    /// Reached, or stopped at a minimum (an unreachable target reached as far as possible).
    pub converged: bool,
}

/// Reusable scratch for [`BoneRig::solve_ik_lm`], so repeated solves do not allocate.
#[derive(Debug, Clone, Default)]
pub struct IkWorkspace {
    models: Vec<Affine3A>,
    frames: Vec<BoneFrame>,
    saved: Vec<Vec3>,
    /// Jacobian, row-major: 3 rows per active handle, 3 columns per bone (per radian).
    jac: Vec<f32>,
    residual: Vec<f32>,
    normal: Vec<f64>,
    rhs: Vec<f64>,
    step: Vec<f32>,
    free: Vec<bool>,
    axes: Vec<[Vec3; 3]>,
    grad: Vec<Vec3A>,
}

impl IkWorkspace {
    /// Sizes the per-bone scratch for `s` and caches its rotation axes (IK never
    /// changes extents or rolls).
    fn prepare(&mut self, s: &BoneRig) {
        let n = s.bones.len();
        self.models.resize(n, Affine3A::IDENTITY);
        self.frames.resize(n, BoneFrame::default());
        self.saved.resize(n, Vec3::ZERO);
        self.grad.resize(n, Vec3A::ZERO);
        self.axes.clear();
        self.axes.extend(s.bones.iter().map(Bone::rotation_axes));
    }

    fn save_poses(&mut self, s: &BoneRig) {
        for (saved, b) in self.saved.iter_mut().zip(&s.bones) {
            *saved = b.pose;
        }
    }

    fn restore_poses(&self, s: &mut BoneRig) {
        for (b, saved) in s.bones.iter_mut().zip(&self.saved) {
            b.pose = *saved;
        }
    }
}

impl BoneRig {
    /// Fast IK for many handles at once: Levenberg-Marquardt (damped least squares) on
    /// the same energy. Each iteration solves the small `(J Jᵀ + λ I) y = e` system
    /// (three rows per handle) and steps `Δθ = -Jᵀ y`; a step is kept only if the
    /// energy drops, so the solve never oscillates. Joint limits are honoured: angles
    /// pinned at a limit are frozen for the step. Unreachable targets end at the
    /// closest pose found with `converged` set and `reached` clear.
    pub fn solve_ik_lm(&mut self, options: &LmOptions, ws: &mut IkWorkspace) -> IkReport {
        let mut report = IkReport::default();
        if self.validate().is_err() {
            return report;
        }
        let n = self.bones.len();
        let active: usize = self.handles.iter().filter(|h| self.active(h)).count();
        let rows = 3 * active;
        let cols = 3 * n;
        ws.prepare(self);
        ws.jac.resize(rows * cols, 0.0);
        ws.residual.resize(rows, 0.0);
        ws.normal.resize(rows * rows, 0.0);
        ws.rhs.resize(rows, 0.0);
        ws.step.resize(cols, 0.0);
        ws.free.resize(cols, true);
        let tol2 = options.tolerance * options.tolerance;
        let mut lambda = -1.0f64;
        let mut fresh = true;
        let mut f = 0.0f32;
        while report.iterations < options.max_iterations {
            if fresh {
                self.pose_with_axes(Some(&ws.axes), &mut ws.models, &mut ws.frames);
                f = self.fill_jacobian(ws, cols);
                let worst = max_residual2(&ws.residual);
                report.energy = f;
                report.max_residual = worst.sqrt();
                if worst <= tol2 {
                    report.reached = true;
                    report.converged = true;
                    return report;
                }
                if lambda < 0.0 {
                    let trace: f64 = ws.jac.iter().map(|&j| (j as f64) * (j as f64)).sum();
                    lambda = 1e-3 * trace / rows.max(1) as f64;
                }
                ws.free.fill(true);
            }
            report.iterations += 1;
            self.lm_step(ws, rows, cols, lambda);
            // Freeze angles a step would push past a limit, and solve again without them.
            if self.freeze_limited(ws) {
                self.lm_step(ws, rows, cols, lambda);
            }
            ws.save_poses(self);
            let deg = 180.0 / std::f32::consts::PI;
            for i in 0..n {
                let d = Vec3::new(ws.step[3 * i], ws.step[3 * i + 1], ws.step[3 * i + 2]);
                self.bones[i].pose = ws.saved[i] + d * deg;
                self.clamp_pose(i);
            }
            self.pose_with_axes(Some(&ws.axes), &mut ws.models, &mut []);
            let f_new = self.energy_from(&ws.models);
            if f_new < f {
                lambda = (lambda * 0.3).max(1e-12);
                fresh = true;
            } else {
                ws.restore_poses(self);
                lambda *= 4.0;
                fresh = false;
                // Damping this large means no step helps: a minimum.
                if lambda > 1e12 {
                    report.converged = true;
                    return report;
                }
            }
            if fresh {
                let grad2: f32 = (0..cols)
                    .map(|c| {
                        let g: f32 = (0..rows)
                            .map(|r| ws.jac[r * cols + c] * ws.residual[r])
                            .sum();
                        g * g
                    })
                    .sum();
                if grad2 < 1e-20 {
                    report.converged = true;
                }
            }
        }
        self.pose_with_axes(Some(&ws.axes), &mut ws.models, &mut []);
        report.energy = self.energy_from(&ws.models);
        report
    }

    /// Fills residuals and the Jacobian for the current frames; returns the energy.
    fn fill_jacobian(&self, ws: &mut IkWorkspace, cols: usize) -> f32 {
        ws.jac.fill(0.0);
        let mut f = 0.0;
        let mut row = 0;
        for h in self.handles.iter().filter(|h| self.active(h)) {
            let p = self.tip(&ws.models, h.bone as usize);
            let e = p - Vec3A::from(h.target);
            f += 0.5 * e.length_squared();
            ws.residual[row..row + 3].copy_from_slice(&e.to_array());
            let mut b = Some(h.bone as usize);
            while let Some(i) = b {
                let fr = &ws.frames[i];
                let d = p - fr.origin;
                for (a, axis) in fr.axes.iter().enumerate() {
                    let col = axis.cross(d);
                    for k in 0..3 {
                        ws.jac[(row + k) * cols + 3 * i + a] = col[k];
                    }
                }
                b = self.parent_of(i);
            }
            row += 3;
        }
        f
    }

    /// Solves `(J_f J_fᵀ + λ I) y = e` over the free columns and sets `step = -J_fᵀ y`.
    fn lm_step(&self, ws: &mut IkWorkspace, rows: usize, cols: usize, lambda: f64) {
        for r in 0..rows {
            for s in r..rows {
                let mut acc = 0.0f64;
                for c in 0..cols {
                    if ws.free[c] {
                        acc += ws.jac[r * cols + c] as f64 * ws.jac[s * cols + c] as f64;
                    }
                }
                ws.normal[r * rows + s] = acc;
                ws.normal[s * rows + r] = acc;
            }
            ws.normal[r * rows + r] += lambda;
            ws.rhs[r] = ws.residual[r] as f64;
        }
        cholesky_solve(&mut ws.normal, &mut ws.rhs, rows);
        for c in 0..cols {
            let mut acc = 0.0f64;
            if ws.free[c] {
                for r in 0..rows {
                    acc += ws.jac[r * cols + c] as f64 * ws.rhs[r];
                }
            }
            ws.step[c] = -acc as f32;
        }
    }

    /// Marks angles sitting at a limit whose step points further out as not free;
    /// true if any. (Steps that merely reach a limit are clamped afterwards.)
    fn freeze_limited(&self, ws: &mut IkWorkspace) -> bool {
        let mut any = false;
        for (i, b) in self.bones.iter().enumerate() {
            let Some(l) = b.limits else { continue };
            for a in 0..3 {
                let c = 3 * i + a;
                let step = ws.step[c];
                let pinned =
                    (b.pose[a] <= l.min[a] && step < 0.0) || (b.pose[a] >= l.max[a] && step > 0.0);
                if ws.free[c] && pinned {
                    ws.free[c] = false;
                    any = true;
                }
            }
        }
        any
    }
}

fn max_residual2(residual: &[f32]) -> f32 {
    residual
        .chunks_exact(3)
        .map(|e| e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        .fold(0.0, f32::max)
}

/// In-place Cholesky solve of a symmetric positive definite `n × n` system (row-major);
/// the solution replaces `b`. A non-positive pivot is floored so the result stays finite.
fn cholesky_solve(a: &mut [f64], b: &mut [f64], n: usize) {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        let d = d.max(1e-30).sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
}
