//! Analytic IK on any character, glTF rigs and Scotty3D skeletons alike: [`LimbIk`]
//! (two-bone IK: a leg or an arm onto a target entity, bent towards a pole),
//! [`LookAt`] (a look-at spread over a spine, neck and head) and [`FootPlacement`]
//! (feet on the scene's colliders). Both run in the IK set
//! after the player (and after Scotty3D's handle solver), on each character's
//! [`CharacterPose`], and redo its FK; turning one on or off fades it over
//! [`IkBlend::seconds`].

use std::collections::HashMap;

use bevy_ecs::prelude::*;
use bevy_transform::components::GlobalTransform;
use glam::{Affine3A, Quat, Vec3};
use rayon::prelude::*;
use tendon_core::skeleton::{
    AimChainJob, FootContact, FootPlacementJob, JointRig, Leg, NO_PARENT, SkeletonError, TwoBoneIk,
    TwoBoneIkJob, limb_bend,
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

/// Feet planted on the ground: on a character (or Scotty3D skeleton) entity, each
/// listed ankle (or paw) joint, with its parent as the knee and grandparent as the hip,
/// is placed on the scene's colliders by [`FootPlacementJob`] every tick after the
/// player: the pelvis lowered so the lowest foot reaches, each leg solved, each foot
/// turned to the slope. Each leg bends in the plane the clip bends it (its pole is the
/// clip's knee), so two- and four-legged rigs alike keep their knees and hocks. The
/// character's own skinned colliders are not ground to it.
#[derive(Component, Debug, Clone, PartialEq)]
pub struct FootPlacement {
    /// The ankle (or paw) joints.
    pub feet: Vec<JointRef>,
    /// Each foot's ankle height over a flat floor (model units); `None` takes each
    /// ankle's height in the rig's rest pose.
    pub ankle_heights: Option<Vec<f32>>,
    /// The joint lowered so feet reach; `None` takes the hips' deepest common ancestor
    /// (every root, when the hips have none).
    pub pelvis: Option<JointRef>,
    /// How far above the floor a foot looks for ground (model units).
    pub reach_above: f32,
    /// How far below.
    pub reach_below: f32,
    /// The most the pelvis is lowered.
    pub max_pelvis_drop: f32,
    /// The most a foot turns to a slope (radians).
    pub max_tilt: f32,
    /// Fading on and off.
    pub blend: IkBlend,
    /// Output: one contact per foot this tick (empty while the joints do not fit).
    pub contacts: Vec<FootContact>,
    /// Output: how far the pelvis was lowered this tick (model units).
    pub pelvis_drop: f32,
    /// The joints as last resolved, and the solve's buffers (kept so a tick neither
    /// looks names up nor allocates).
    cache: FeetCache,
}

/// What [`FeetCache`] was resolved from: the character's asset (held weakly, so its
/// address cannot be reused while the cache names it), the feet, the pelvis and the
/// ankle heights asked for.
type FeetKey = (
    std::sync::Weak<crate::character::CharacterAsset>,
    Vec<JointRef>,
    Option<JointRef>,
    Option<Vec<f32>>,
);

/// [`FootPlacement`]'s resolved joints for one rig and what its solve reuses.
#[derive(Debug, Clone, Default)]
struct FeetCache {
    /// The rig they were resolved in and what they were resolved from.
    key: Option<FeetKey>,
    legs: Vec<[u32; 3]>,
    pelvis: Option<u32>,
    heights: Vec<f32>,
    solve: Vec<Leg>,
}

/// A cache is what its inputs make it: two placements are equal by their settings
/// and outputs, whatever either has cached.
impl PartialEq for FeetCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl FootPlacement {
    /// Placement of these feet on a character about `height` tall (model units): it
    /// looks for ground `height / 4` above and below the floor, lowers the pelvis by at
    /// most `height / 4`, and turns feet by up to 30°.
    pub fn new(feet: Vec<JointRef>, height: f32) -> Self {
        Self {
            feet,
            ankle_heights: None,
            pelvis: None,
            reach_above: 0.25 * height,
            reach_below: 0.25 * height,
            max_pelvis_drop: 0.25 * height,
            max_tilt: 30f32.to_radians(),
            blend: IkBlend::default(),
            contacts: Vec::new(),
            pelvis_drop: 0.0,
            cache: FeetCache::default(),
        }
    }

    /// The pelvis joint the last solve lowered (its index in the character's rig;
    /// `None` before the first solve, or where every root is lowered).
    pub fn pelvis_joint(&self) -> Option<u32> {
        self.cache.pelvis
    }

    /// The ankles, knees and hips in `rig` (each ankle's parent and grandparent), the
    /// pelvis, and each ankle's height.
    pub fn resolve(&self, rig: &JointRig) -> Result<ResolvedFeet, LimbError> {
        let mut legs = Vec::with_capacity(self.feet.len());
        for f in &self.feet {
            let a = f.resolve(rig)?;
            let k = rig.parents[a as usize];
            let h = if k == NO_PARENT {
                NO_PARENT
            } else {
                rig.parents[k as usize]
            };
            if h == NO_PARENT {
                return Err(LimbError::NotAChain {
                    parent: k,
                    parent_name: String::from("(no knee and hip above it)"),
                    child: a,
                    child_name: rig.names[a as usize].clone(),
                });
            }
            legs.push([h, k, a]);
        }
        let pelvis = match &self.pelvis {
            Some(p) => Some(p.resolve(rig)?),
            None => common_ancestor(rig, legs.iter().map(|l| l[0])),
        };
        let heights = match &self.ankle_heights {
            Some(h) if h.len() == legs.len() => h.clone(),
            Some(h) => {
                return Err(LimbError::Weights {
                    joints: legs.len(),
                    weights: h.len(),
                });
            }
            None => {
                let mut models = vec![Affine3A::IDENTITY; rig.len()];
                let locals: Vec<Affine3A> = rig.rest.iter().map(|t| t.to_affine()).collect();
                let _ = tendon_core::skeleton::LocalToModelJob {
                    parents: &rig.parents,
                    locals: &locals,
                    root: Affine3A::IDENTITY,
                    models: &mut models,
                }
                .run();
                legs.iter()
                    .map(|l| models[l[2] as usize].translation.y.max(0.0))
                    .collect()
            }
        };
        Ok((legs, pelvis, heights))
    }
}

/// What [`FootPlacement::resolve`] finds in a rig: each leg's hip, knee and ankle, the
/// pelvis, and each ankle's height.
pub type ResolvedFeet = (Vec<[u32; 3]>, Option<u32>, Vec<f32>);

/// The deepest joint that every one of `joints` is below (or is), if any.
fn common_ancestor(rig: &JointRig, joints: impl Iterator<Item = u32>) -> Option<u32> {
    let mut common: Option<u32> = None;
    for j in joints {
        let up = match rig.parents[j as usize] {
            NO_PARENT => return None,
            p => p,
        };
        common = Some(match common {
            None => up,
            Some(c) => {
                // Walk `c` up until `up` is below it (or is it).
                let mut c = c;
                loop {
                    if c == up || is_below(rig, c, up) {
                        break c;
                    }
                    match rig.parents[c as usize] {
                        NO_PARENT => return None,
                        p => c = p,
                    }
                }
            }
        });
    }
    common
}

/// A scene's colliders less those a character stands in (its own skin).
struct GroundFor<'a> {
    all: &'a [(Option<Entity>, &'a dyn tendon_core::collide::RayCast)],
    character: Entity,
}

impl tendon_core::collide::RayCast for GroundFor<'_> {
    fn closest_hit(
        &self,
        origin: glam::Vec3A,
        dir: glam::Vec3A,
        t_max: f32,
    ) -> Option<tendon_core::collide::Hit> {
        let mut best = None;
        let mut limit = t_max;
        for (owner, c) in self.all {
            if *owner == Some(self.character) {
                continue;
            }
            if let Some(h) = c.closest_hit(origin, dir, limit) {
                limit = h.distance;
                best = Some(h);
            }
        }
        best
    }
}

/// IK (after the handle solver, before [`solve_limbs`]): every [`FootPlacement`] on the
/// scene's colliders as they were last refitted, characters in parallel. Joints that
/// do not fit are warned about once; the pose stays the player's.
#[allow(clippy::type_complexity)]
pub fn place_feet(
    clock: Res<Clock>,
    colliders: Query<(
        &crate::collider::Collider,
        Option<&crate::skin::SkinnedMesh>,
    )>,
    mut characters: Query<(Entity, &Character, &mut CharacterPose, &mut FootPlacement)>,
    mut warnings: ResMut<Warnings>,
) {
    use crate::collider::Collider;
    if characters.is_empty() {
        return;
    }
    let all: Vec<(Option<Entity>, &dyn tendon_core::collide::RayCast)> = colliders
        .iter()
        .filter_map(|(c, skin)| {
            let owner = skin.map(|s| s.skeleton);
            match c {
                Collider::Fixed(s) => Some((None, s as &dyn tendon_core::collide::RayCast)),
                Collider::Moving { bvh, .. } => {
                    Some((None, bvh as &dyn tendon_core::collide::RayCast))
                }
                Collider::Skinned(b) => b
                    .as_ref()
                    .map(|b| (owner, b as &dyn tendon_core::collide::RayCast)),
            }
        })
        .collect();
    let dt = clock.delta;
    let mut items: Vec<_> = characters.iter_mut().collect();
    let failures: Vec<(Entity, LimbError)> = items
        .par_iter_mut()
        .filter_map(|(e, c, pose, feet)| {
            let e = *e;
            let feet = &mut **feet;
            feet.blend.advance(dt);
            let weight = feet.blend.factor();
            if weight <= 0.0 {
                feet.contacts.clear();
                feet.pelvis_drop = 0.0;
                return None;
            }
            let rig = &c.0.rig;
            let fresh = feet.cache.key.as_ref().is_some_and(|(a, f, p, h)| {
                std::ptr::eq(a.as_ptr(), std::sync::Arc::as_ptr(&c.0))
                    && *f == feet.feet
                    && *p == feet.pelvis
                    && *h == feet.ankle_heights
            });
            if !fresh {
                let key = (
                    std::sync::Arc::downgrade(&c.0),
                    feet.feet.clone(),
                    feet.pelvis.clone(),
                    feet.ankle_heights.clone(),
                );
                match feet.resolve(rig) {
                    Ok((legs, pelvis, heights)) => {
                        feet.cache = FeetCache {
                            key: Some(key),
                            legs,
                            pelvis,
                            heights,
                            solve: Vec::new(),
                        };
                    }
                    Err(err) => {
                        feet.contacts.clear();
                        feet.pelvis_drop = 0.0;
                        feet.cache = FeetCache::default();
                        return Some((e, err));
                    }
                }
            }
            let pose = &mut **pose;
            if pose.model.len() != rig.len() {
                return None;
            }
            // Each leg bends as the clip bends it: its hinge and pole from the pose.
            let cache = &mut feet.cache;
            cache.solve.clear();
            for (&[h, k, a], &height) in cache.legs.iter().zip(&cache.heights) {
                let [ph, pk, pa] =
                    [h, k, a].map(|j| Vec3::from(pose.model[j as usize].translation));
                // A leg too straight to read bends forward (about the character's
                // right: lower × upper for a knee pointing forward).
                let (pole, hinge_model) =
                    limb_bend(ph, pk, pa).unwrap_or((Vec3::Z, Vec3::Z.cross(Vec3::Y)));
                let knee = pose.model[k as usize];
                cache.solve.push(Leg {
                    joints: [h, k, a],
                    ankle_height: height,
                    mid_axis: knee.matrix3.inverse().mul_vec3(hinge_model),
                    pole,
                });
            }
            feet.contacts
                .resize(cache.solve.len(), FootContact::default());
            let ground = GroundFor {
                all: &all,
                character: e,
            };
            let world = pose.world;
            let (locals, models) = pose.local_and_model_mut();
            let out = FootPlacementJob {
                rig,
                locals,
                models,
                world,
                ground: &ground,
                legs: &cache.solve,
                pelvis: cache.pelvis,
                up: Vec3::Y,
                reach_above: feet.reach_above,
                reach_below: feet.reach_below,
                max_pelvis_drop: feet.max_pelvis_drop,
                max_tilt: feet.max_tilt,
                weight,
                contacts: &mut feet.contacts,
            }
            .run();
            feet.pelvis_drop = *out.as_ref().unwrap_or(&0.0);
            out.err().map(|err| (e, LimbError::Input(err)))
        })
        .collect();
    for (e, err) in failures {
        warnings.once_because(e, "foot placement's joints do not fit its rig", err);
    }
}

/// Keeps a character's entity on the ground under it: each tick (in the Animate set,
/// after tracks and root motion have placed it) its height follows the first collider
/// below its origin, eased over `seconds` so a step up or down is a rise, not a pop.
/// With [`FootPlacement`] a walker goes up slopes and stairs: this carries the body,
/// foot placement puts each foot on its step.
#[derive(Component, Debug, Clone, Copy, PartialEq)]
pub struct GroundFollow {
    /// How far above the entity's own height ground is looked for (a step's height).
    pub reach_above: f32,
    /// How far below.
    pub reach_below: f32,
    /// Seconds the height takes to settle (about two thirds of the way in this time).
    pub seconds: f32,
    /// The height added to the entity's translation last tick (`None` before the
    /// first).
    pub applied: Option<f32>,
    /// The translation it left the entity at last tick (to tell whether anything has
    /// set its height since: a height left as it was is taken to hold last tick's
    /// offset).
    pub placed: Option<Vec3>,
}

impl GroundFollow {
    /// Looking `reach` above and below, settling in `seconds`.
    pub fn new(reach: f32, seconds: f32) -> Self {
        Self {
            reach_above: reach,
            reach_below: reach,
            seconds,
            applied: None,
            placed: None,
        }
    }
}

/// Animate (after tracks): every [`GroundFollow`] entity's height onto the ground under
/// it (colliders as last refitted, less its own skin).
#[allow(clippy::type_complexity)]
pub fn follow_ground(
    clock: Res<Clock>,
    colliders: Query<(
        &crate::collider::Collider,
        Option<&crate::skin::SkinnedMesh>,
    )>,
    mut followers: Query<(
        Entity,
        &mut bevy_transform::components::Transform,
        &mut GroundFollow,
    )>,
) {
    use crate::collider::Collider;
    use tendon_core::collide::RayCast;
    if followers.is_empty() {
        return;
    }
    let all: Vec<(Option<Entity>, &dyn RayCast)> = colliders
        .iter()
        .filter_map(|(c, skin)| match c {
            Collider::Fixed(s) => Some((None, s as &dyn RayCast)),
            Collider::Moving { bvh, .. } => Some((None, bvh as &dyn RayCast)),
            Collider::Skinned(b) => b
                .as_ref()
                .map(|b| (skin.map(|s| s.skeleton), b as &dyn RayCast)),
        })
        .collect();
    for (e, mut t, mut follow) in &mut followers {
        // Where the entity would be without the ground: its height as a track (or the
        // game) set it this tick, or, where nothing set its height since last tick
        // (game code moving it across, say), that height less what was added.
        let last = follow.applied.unwrap_or(0.0);
        let mut own = t.translation;
        if follow.placed.is_some_and(|p| p.y == t.translation.y) {
            own.y -= last;
        }
        // Looked for around where the ground held it last tick.
        let from = own + Vec3::Y * (last + follow.reach_above);
        let ground = GroundFor {
            all: &all,
            character: e,
        };
        let length = follow.reach_above + follow.reach_below;
        let height = match ground.closest_hit(from.into(), glam::Vec3A::new(0.0, -1.0, 0.0), length)
        {
            // No ground within reach (off an edge): it keeps the height it had.
            None => last,
            Some(hit) => {
                let wanted = last + follow.reach_above - hit.distance;
                match follow.applied {
                    None => wanted,
                    Some(h) if follow.seconds > 0.0 && clock.delta.is_finite() => {
                        h + (wanted - h) * (1.0 - (-clock.delta.abs() / follow.seconds).exp())
                    }
                    Some(_) => wanted,
                }
            }
        };
        t.translation = own + Vec3::Y * height;
        follow.applied = Some(height);
        follow.placed = Some(t.translation);
    }
}
