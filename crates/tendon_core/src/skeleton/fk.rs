//! Forward kinematics over parents-first hierarchies, and the general joint model
//! (glTF-style rigs) that uses it.

use glam::{Affine3A, Quat, Vec3};

use super::{NO_PARENT, SkeletonError};
use crate::check_len;

/// Forward kinematics: composes local transforms down a parents-first hierarchy into
/// model space (`models[i] = root · … · locals[parent] · locals[i]`).
///
/// ```
/// use tendon_core::glam::{Affine3A, Quat, Vec3};
/// use tendon_core::skeleton::{LocalToModelJob, NO_PARENT};
///
/// // A root, and a child 1 m above it; the root turns a quarter about z.
/// let parents = [NO_PARENT, 0];
/// let locals = [
///     Affine3A::from_quat(Quat::from_rotation_z(std::f32::consts::FRAC_PI_2)),
///     Affine3A::from_translation(Vec3::Y),
/// ];
/// let mut models = [Affine3A::IDENTITY; 2];
/// LocalToModelJob { parents: &parents, locals: &locals, root: Affine3A::IDENTITY, models: &mut models }
///     .run()
///     .unwrap();
/// assert!(models[1].translation.abs_diff_eq(Vec3::new(-1.0, 0.0, 0.0).into(), 1e-6));
///
/// // A parent after its child is refused, not composed.
/// let bad = LocalToModelJob { parents: &[1, NO_PARENT], locals: &locals, root: Affine3A::IDENTITY, models: &mut models };
/// assert!(bad.run().is_err());
/// ```
///
/// The locals are affine matrices or [`Transform`]s ([`LocalTransform`]): a TRS pose is
/// composed as it is read, with no matrix buffer between the pose and FK.
#[derive(Debug)]
pub struct LocalToModelJob<'a, L: LocalTransform = Affine3A> {
    /// Parent of each joint (`NO_PARENT` for roots); every parent precedes its child.
    pub parents: &'a [u32],
    /// Local (joint-to-parent) transforms.
    pub locals: &'a [L],
    /// Applied to roots (the skeleton's placement in its model).
    pub root: Affine3A,
    /// Output: joint-to-model transforms.
    pub models: &'a mut [Affine3A],
}

/// A joint's local transform as FK reads it: an affine matrix, or translation, rotation
/// and scale made into one.
pub trait LocalTransform {
    /// The joint-to-parent matrix.
    fn to_affine(&self) -> Affine3A;
}

impl LocalTransform for Affine3A {
    #[inline]
    fn to_affine(&self) -> Affine3A {
        *self
    }
}

impl LocalTransform for Transform {
    #[inline]
    fn to_affine(&self) -> Affine3A {
        Transform::to_affine(self)
    }
}

impl<L: LocalTransform> LocalToModelJob<'_, L> {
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
            let local = self.locals[i].to_affine();
            self.models[i] = if p == NO_PARENT {
                self.root * local
            } else {
                self.models[p as usize] * local
            };
        }
        Ok(())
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

    /// A translation alone.
    pub const fn from_translation(translation: Vec3) -> Self {
        Self {
            translation,
            rotation: Quat::IDENTITY,
            scale: Vec3::ONE,
        }
    }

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

    /// The height of the rig's highest joint in its rest pose, model space (1 when no
    /// joint is above the origin, or the rig is malformed): a character's size for
    /// scaling distances to it.
    pub fn rest_height(&self) -> f32 {
        let mut models = vec![Affine3A::IDENTITY; self.len()];
        let job = LocalToModelJob {
            parents: &self.parents,
            locals: &self.rest,
            root: Affine3A::IDENTITY,
            models: &mut models,
        };
        if job.run().is_err() {
            return 1.0;
        }
        let h = models
            .iter()
            .map(|m| m.translation.y)
            .fold(0.0f32, f32::max);
        if h > 0.0 { h } else { 1.0 }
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
