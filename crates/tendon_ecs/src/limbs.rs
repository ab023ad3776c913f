//! Analytic IK on any character, glTF rigs and Scotty3D skeletons alike: [`LimbIk`]
//! (two-bone IK: a leg or an arm onto a target entity, bent towards a pole) and
//! [`LookAt`] (a look-at spread over a spine, neck and head). Both run in the IK set
//! after the player (and after Scotty3D's handle solver), on each character's
//! [`CharacterPose`], and redo its FK; turning one on or off fades it over
//! [`IkBlend::seconds`].

use std::collections::HashMap;

use bevy_ecs::prelude::*;
use bevy_transform::components::GlobalTransform;
use glam::{Affine3A, Quat, Vec3};
use rayon::prelude::*;
use tendon_core::skeleton::{
    AimChainJob, JointRig, NO_PARENT, SkeletonError, TwoBoneIk, TwoBoneIkJob,
};

use crate::character::{Character, CharacterPose};
use crate::clock::Clock;
use crate::warnings::Warnings;

/// A joint of a character's rig, by index or by name.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum JointRef {
    /// An index into the rig.
    Index(u32),
    /// A joint name (a Scotty3D bone's name, or `bone<i>`).
    Name(String),
}

impl From<u32> for JointRef {
    fn from(i: u32) -> Self {
        JointRef::Index(i)
    }
}

impl From<&str> for JointRef {
    fn from(name: &str) -> Self {
        JointRef::Name(name.to_owned())
    }
}

/// What is wrong with an IK component's joints for a rig.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LimbError {
    /// No joint has this name.
    #[error("no joint is named {0:?}")]
    UnknownJoint(String),
    /// The index is past the rig's joints.
    #[error("joint {index} does not exist ({joints} joints)")]
    MissingJoint {
        /// The index given.
        index: u32,
        /// How many joints the rig has.
        joints: usize,
    },
    /// A joint is not below the one before it in the chain.
    #[error("joint {child} ({child_name:?}) is not below joint {parent} ({parent_name:?})")]
    NotAChain {
        /// The upper joint.
        parent: u32,
        /// Its name.
        parent_name: String,
        /// The joint that should be below it.
        child: u32,
        /// Its name.
        child_name: String,
    },
    /// The chain is empty, or its weights do not match its joints.
    #[error(
        "a look-at needs one weight per joint and at least one joint ({joints} joints, {weights} weights)"
    )]
    Weights {
        /// Joints given.
        joints: usize,
        /// Weights given.
        weights: usize,
    },
    /// A solver input cannot be solved with.
    #[error(transparent)]
    Input(#[from] SkeletonError),
}

impl JointRef {
    /// The joint's index in `rig`.
    pub fn resolve(&self, rig: &JointRig) -> Result<u32, LimbError> {
        match self {
            JointRef::Index(i) if (*i as usize) < rig.len() => Ok(*i),
            JointRef::Index(i) => Err(LimbError::MissingJoint {
                index: *i,
                joints: rig.len(),
            }),
            JointRef::Name(n) => rig
                .names
                .iter()
                .position(|x| x == n)
                .map(|i| i as u32)
                .ok_or_else(|| LimbError::UnknownJoint(n.clone())),
        }
    }
}

/// Resolves `joints` in `rig`, each below the one before it.
fn resolve_chain(rig: &JointRig, joints: &[JointRef]) -> Result<Vec<u32>, LimbError> {
    let found: Vec<u32> = joints
        .iter()
        .map(|j| j.resolve(rig))
        .collect::<Result<_, _>>()?;
    for w in found.windows(2) {
        if !is_below(rig, w[0], w[1]) {
            let name = |j: u32| rig.names[j as usize].clone();
            return Err(LimbError::NotAChain {
                parent: w[0],
                parent_name: name(w[0]),
                child: w[1],
                child_name: name(w[1]),
            });
        }
    }
    Ok(found)
}

/// Whether `child` is strictly below `parent` in `rig`.
fn is_below(rig: &JointRig, parent: u32, child: u32) -> bool {
    let mut j = child;
    // Parents come first, so the walk up ends within `len` steps.
    for _ in 0..rig.len() {
        let p = rig.parents[j as usize];
        if p == NO_PARENT {
            return false;
        }
        if p == parent {
            return true;
        }
        j = p;
    }
    false
}

/// Fading an IK component in and out: `enabled` says where it is going, `seconds` how
/// long the fade takes (by the [`Clock`]); the solve's weight is scaled by the fade's
/// smoothstep, so turning IK on or off moves no joint by more than the clip does in a
/// tick plus `1/seconds` of the correction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkBlend {
    /// Whether the component is turning on (or on).
    pub enabled: bool,
    /// Seconds a full fade takes; 0 switches at once.
    pub seconds: f32,
    /// Where the fade is, 0 (off) to 1 (on).
    pub amount: f32,
}

impl IkBlend {
    /// On from the start (no fade in), fading over `seconds` when switched.
    pub fn on(seconds: f32) -> Self {
        Self {
            enabled: true,
            seconds,
            amount: 1.0,
        }
    }

    /// Off from the start, fading in over `seconds` once enabled.
    pub fn off(seconds: f32) -> Self {
        Self {
            enabled: false,
            seconds,
            amount: 0.0,
        }
    }

    /// Advances the fade by `dt` seconds (a step backwards in time moves it back).
    pub fn advance(&mut self, dt: f32) {
        let goal = if self.enabled { 1.0 } else { 0.0 };
        if self.seconds.is_nan() || self.seconds <= 0.0 || !dt.is_finite() {
            self.amount = goal;
            return;
        }
        let step = dt.abs() / self.seconds;
        self.amount = if self.amount < goal {
            (self.amount + step).min(goal)
        } else {
            (self.amount - step).max(goal)
        };
    }

    /// The weight the fade gives: the smoothstep of `amount`.
    pub fn factor(&self) -> f32 {
        let a = self.amount.clamp(0.0, 1.0);
        a * a * (3.0 - 2.0 * a)
    }
}

impl Default for IkBlend {
    fn default() -> Self {
        Self::on(0.25)
    }
}

/// Two-bone IK on a character's limb: after the player (and IK handles), joints
/// `start`, `mid`, `end` (hip, knee, ankle) are solved so `end` lands on the `target`
/// entity's world position ([`TwoBoneIkJob`]), the knee towards `pole`.
#[derive(Component, Debug, Clone, PartialEq)]
pub struct LimbIk {
    /// The character (or Scotty3D skeleton) entity.
    pub character: Entity,
    /// Start, mid and end joints, each below the one before.
    pub joints: [JointRef; 3],
    /// The entity whose world position the end goes to.
    pub target: Entity,
    /// World-space direction the mid joint points towards (a knee's forward).
    pub pole: Vec3,
    /// The mid joint's hinge in its own space.
    pub mid_axis: Vec3,
    /// Turn about the start–target axis after the pole (radians).
    pub twist: f32,
    /// Soft reach in `(0, 1]` (1: hard).
    pub soften: f32,
    /// Weight, `[0, 1]`, before the fade.
    pub weight: f32,
    /// Fading on and off.
    pub blend: IkBlend,
    /// Output: whether the end reached the target this tick.
    pub reached: bool,
}

impl LimbIk {
    /// A limb of `character` reaching for `target`, hard reach, full weight, knee
    /// towards world +z about the mid joint's x axis.
    pub fn new(character: Entity, joints: [JointRef; 3], target: Entity) -> Self {
        Self {
            character,
            joints,
            target,
            pole: Vec3::Z,
            mid_axis: Vec3::X,
            twist: 0.0,
            soften: 1.0,
            weight: 1.0,
            blend: IkBlend::default(),
            reached: false,
        }
    }

    /// The joints' indices in `rig`, checked to be a chain.
    pub fn resolve(&self, rig: &JointRig) -> Result<[u32; 3], LimbError> {
        let j = resolve_chain(rig, &self.joints)?;
        Ok([j[0], j[1], j[2]])
    }
}

/// A look-at spread over a chain of a character's joints (spine, neck, head; parents
/// first): the line through `offset` along `forward` in the last joint's space (the
/// eyes) turns to pass through the `target` entity, each joint taking `weights[k]` of
/// what is left ([`AimChainJob`]).
#[derive(Component, Debug, Clone, PartialEq)]
pub struct LookAt {
    /// The character (or Scotty3D skeleton) entity.
    pub character: Entity,
    /// The chain, parents first.
    pub joints: Vec<JointRef>,
    /// Each joint's share; a last weight of 1 puts the line on the target.
    pub weights: Vec<f32>,
    /// The gaze, in the last joint's space.
    pub forward: Vec3,
    /// The last joint's up, in its space.
    pub up: Vec3,
    /// Where the gaze starts (the eyes), in the last joint's space.
    pub offset: Vec3,
    /// The entity looked at.
    pub target: Entity,
    /// World-space direction the head's up leans towards.
    pub pole: Vec3,
    /// Fading on and off.
    pub blend: IkBlend,
    /// Output: whether the gaze passed through the target this tick.
    pub reached: bool,
}

impl LookAt {
    /// A look-at by `joints` (parents first) with weights rising to 1 at the last
    /// joint, gazing along the last joint's +z from its origin, up +y.
    pub fn new(character: Entity, joints: Vec<JointRef>, target: Entity) -> Self {
        let n = joints.len();
        let weights = (0..n).map(|k| (k + 1) as f32 / n as f32).collect();
        Self {
            character,
            joints,
            weights,
            forward: Vec3::Z,
            up: Vec3::Y,
            offset: Vec3::ZERO,
            target,
            pole: Vec3::Y,
            blend: IkBlend::default(),
            reached: false,
        }
    }

    /// The joints' indices in `rig`, checked to be a chain with one weight each.
    pub fn resolve(&self, rig: &JointRig) -> Result<Vec<u32>, LimbError> {
        if self.joints.is_empty() || self.weights.len() != self.joints.len() {
            return Err(LimbError::Weights {
                joints: self.joints.len(),
                weights: self.weights.len(),
            });
        }
        resolve_chain(rig, &self.joints)
    }
}

/// One IK solve for a character, gathered from its component.
enum Solve {
    Limb {
        joints: [u32; 3],
        job: TwoBoneIkJob,
    },
    Look {
        joints: Vec<u32>,
        weights: Vec<f32>,
        template: AimChainJobInputs,
    },
}

/// What [`AimChainJob`] takes besides the chain's models.
#[derive(Clone, Copy)]
struct AimChainJobInputs {
    forward: Vec3,
    up: Vec3,
    offset: Vec3,
    target: Vec3,
    pole: Vec3,
}

/// The model transform of `joint`'s parent (the identity for a root).
fn parent_model(rig: &JointRig, pose: &CharacterPose, joint: u32) -> Affine3A {
    match rig.parents[joint as usize] {
        NO_PARENT => Affine3A::IDENTITY,
        p => pose.model[p as usize],
    }
}

/// Runs one solve on a pose; returns whether it reached. The pose's FK is redone.
fn solve_one(
    rig: &JointRig,
    pose: &mut CharacterPose,
    solve: &mut Solve,
) -> Result<bool, SkeletonError> {
    let reached = match solve {
        Solve::Limb {
            joints: [s, m, e],
            job,
        } => {
            job.parent = parent_model(rig, pose, *s);
            job.start = pose.model[*s as usize];
            job.mid = pose.model[*m as usize];
            job.end = pose.model[*e as usize].translation.into();
            let ik = job.run()?;
            let (s, m) = (*s as usize, *m as usize);
            pose.local[s].rotation = TwoBoneIk::apply(pose.local[s].rotation, ik.start_correction);
            pose.local[m].rotation = TwoBoneIk::apply(pose.local[m].rotation, ik.mid_correction);
            ik.reached
        }
        Solve::Look {
            joints,
            weights,
            template,
        } => {
            let mut models: Vec<Affine3A> =
                joints.iter().map(|&j| pose.model[j as usize]).collect();
            let mut corrections = vec![Quat::IDENTITY; joints.len()];
            let reached = AimChainJob {
                parent: parent_model(rig, pose, joints[0]),
                models: &mut models,
                weights,
                forward: template.forward,
                up: template.up,
                offset: template.offset,
                target: template.target,
                pole: template.pole,
                corrections: &mut corrections,
            }
            .run()?;
            for (&j, c) in joints.iter().zip(&corrections) {
                let l = &mut pose.local[j as usize];
                l.rotation = TwoBoneIk::apply(l.rotation, *c);
            }
            reached
        }
    };
    let world = pose.world;
    pose.run_fk(rig, world);
    Ok(reached)
}

/// IK (after the handle solver): every [`LimbIk`] and [`LookAt`] on its character, in
/// the order of their entities (limbs first, then look-ats), characters in parallel.
/// A component whose joints do not fit its rig, whose target is missing, or whose
/// inputs are not finite is warned about once and leaves the pose as it was.
#[allow(clippy::type_complexity)]
pub fn solve_limbs(
    clock: Res<Clock>,
    mut limbs: Query<(Entity, &mut LimbIk)>,
    mut looks: Query<(Entity, &mut LookAt)>,
    targets: Query<&GlobalTransform>,
    mut characters: Query<(Entity, &Character, &mut CharacterPose)>,
    mut warnings: ResMut<Warnings>,
) {
    // Gathered per character: (component, its solve), in entity order.
    let mut by_character: HashMap<Entity, Vec<(Entity, Solve)>> = HashMap::new();
    let gather = |e: Entity, character: Entity, target: Entity, warnings: &mut Warnings| {
        let Ok((_, c, pose)) = characters.get(character) else {
            warnings.once(e, "IK component's character is missing");
            return None;
        };
        let Ok(t) = targets.get(target) else {
            warnings.once(e, "IK component's target entity is missing");
            return None;
        };
        let to_model = pose.world.inverse();
        Some((
            c.0.clone(),
            to_model,
            to_model.transform_point3(t.translation()),
        ))
    };
    let dt = clock.delta;
    for (e, mut limb) in &mut limbs {
        limb.blend.advance(dt);
        let weight = limb.weight.clamp(0.0, 1.0) * limb.blend.factor();
        limb.reached = false;
        if weight <= 0.0 {
            continue;
        }
        let Some((asset, to_model, target)) = gather(e, limb.character, limb.target, &mut warnings)
        else {
            continue;
        };
        let joints = match limb.resolve(&asset.rig) {
            Ok(j) => j,
            Err(err) => {
                warnings.once_because(e, "two-bone IK's joints do not fit its rig", err);
                continue;
            }
        };
        let job = TwoBoneIkJob {
            target,
            pole: to_model.transform_vector3(limb.pole),
            mid_axis: limb.mid_axis,
            twist: limb.twist,
            soften: limb.soften,
            weight,
            ..TwoBoneIkJob::default()
        };
        by_character
            .entry(limb.character)
            .or_default()
            .push((e, Solve::Limb { joints, job }));
    }
    for (e, mut look) in &mut looks {
        look.blend.advance(dt);
        let fade = look.blend.factor();
        look.reached = false;
        if fade <= 0.0 {
            continue;
        }
        let Some((asset, to_model, target)) = gather(e, look.character, look.target, &mut warnings)
        else {
            continue;
        };
        let joints = match look.resolve(&asset.rig) {
            Ok(j) => j,
            Err(err) => {
                warnings.once_because(e, "look-at's joints do not fit its rig", err);
                continue;
            }
        };
        let weights = look
            .weights
            .iter()
            .map(|w| w.clamp(0.0, 1.0) * fade)
            .collect();
        let template = AimChainJobInputs {
            forward: look.forward,
            up: look.up,
            offset: look.offset,
            target,
            pole: to_model.transform_vector3(look.pole),
        };
        by_character.entry(look.character).or_default().push((
            e,
            Solve::Look {
                joints,
                weights,
                template,
            },
        ));
    }
    if by_character.is_empty() {
        return;
    }
    let mut items: Vec<_> = characters
        .iter_mut()
        .filter_map(|(e, c, pose)| by_character.remove(&e).map(|s| (c, pose, s)))
        .collect();
    let outcomes: Vec<(Entity, Result<bool, SkeletonError>)> = items
        .par_iter_mut()
        .flat_map_iter(|(c, pose, solves)| {
            let rig = &c.0.rig;
            solves
                .iter_mut()
                .map(|(e, s)| (*e, solve_one(rig, pose, s)))
                .collect::<Vec<_>>()
        })
        .collect();
    for (e, outcome) in outcomes {
        match outcome {
            Ok(reached) => {
                if let Ok((_, mut l)) = limbs.get_mut(e) {
                    l.reached = reached;
                } else if let Ok((_, mut l)) = looks.get_mut(e) {
                    l.reached = reached;
                }
            }
            Err(err) => warnings.once_because(e, "IK left the pose as the player posed it", err),
        }
    }
}
