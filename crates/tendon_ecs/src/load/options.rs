//! What a load takes besides the scene: how its clips play ([`ClipOptions`]: the clip,
//! clamped or looping, a cross-fade or fixed weights over its characters' clips) and
//! what it may create ([`LoadLimits`]). Options are checked before anything loads;
//! the clips they name are checked against the file once it has.

use std::sync::Arc;

use bevy_ecs::prelude::*;
use tendon_core::animation::FadeCurve;

use super::{LoadError, LoadLimits};
use crate::character::{Character, CharacterAsset, ClockBlend, FollowClock};
use crate::clock::Clock;
use crate::limbs::{FootPlacement, JointRef, LookAt};
use crate::skeleton::{Skeleton, play_skeleton_clips};

/// How a loaded scene's clips play.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ClipOptions {
    /// The clip to play, by name or index (the scene's default when `None`).
    pub clip: Option<String>,
    /// Hold a file's clip at its ends instead of looping it.
    pub clamp: bool,
    /// A cross-fade or fixed weights over the clips of every character and every
    /// Scotty3D skeleton with clips (none by default).
    pub mix: Option<ClipMix>,
    /// Another file's clip, retargeted onto a glTF scene's characters when it loads
    /// and played as theirs (instead of [`clip`](Self::clip)).
    pub from: Option<ClipFrom>,
}

/// Another file's clip played on a scene's characters: retargeted onto the scene
/// file's first skin (the bone map made from names, `tendon_core::retarget`) when the
/// scene loads, added to its clips (shared by every instance, blended and layered
/// like its own) and played.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipFrom {
    /// The `.glb` or `.gltf` file whose clip plays.
    pub file: std::path::PathBuf,
    /// Its clip, by name or index.
    pub clip: String,
}

/// How a scene's characters mix their clips over clock time.
#[derive(Debug, Clone, PartialEq)]
pub enum ClipMix {
    /// From the played clip ([`ClipOptions::clip`], else the first) to `to`, starting at
    /// clock time `at`, over `seconds`: a smoothstep cross-fade or an inertialization.
    Fade {
        /// The clip faded to.
        to: String,
        /// Clock seconds at which the fade starts.
        at: f32,
        /// How long it takes.
        seconds: f32,
        /// Cross-fade or inertialization.
        kind: Transition,
    },
    /// These clips at these weights, all the time.
    Weights(Vec<(String, f32)>),
}

/// How a [`ClipMix::Fade`] goes from one clip to the next.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Transition {
    /// Both clips sampled and blended by a smoothstep of the fade's time.
    #[default]
    Fade,
    /// Only the next clip sampled from the switch on, the difference from what was
    /// shown decaying to zero (the player's
    /// [`inertialize`](tendon_core::animation::AnimationPlayer::inertialize)).
    Inertial,
}

/// Why clip options were refused (before anything is loaded).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptionsError {
    /// A fade's start or length that is negative, infinite or NaN.
    #[error("the fade's {what} must be a finite number of seconds >= 0, not {value}")]
    FadeTime {
        /// `start` or `length`.
        what: &'static str,
        /// The value given.
        value: f32,
    },
    /// A blend weight that is negative, infinite or NaN.
    #[error("the weight of clip `{clip}` must be a finite number >= 0, not {weight}")]
    Weight {
        /// The clip it weights.
        clip: String,
        /// The weight given.
        weight: f32,
    },
    /// Weights over no clip at all.
    #[error("a blend needs at least one CLIP:WEIGHT")]
    NoWeights,
    /// A look-at point that is not finite.
    #[error("the look-at point must be finite, not {0}")]
    LookAt(glam::Vec3),
    /// An empty joint name among the feet.
    #[error("a foot's joint name is empty")]
    EmptyJointName,
    /// A parameter or trigger setting that cannot be right.
    #[error("--param/--trigger {0}")]
    Param(String),
    /// Another file's clip and one of the scene's own both asked for.
    #[error("--clip-from plays another file's clip instead of the scene's own: leave out --clip")]
    ClipFromAndClip,
    /// Another file's clip asked for on a scene with no character or skeleton to play it.
    #[error("--clip-from plays on a scene's characters or skeletons, and {0} has none")]
    ClipFromNeedsGltf(String),
    /// A state machine and a clip mix both asked for.
    #[error(
        "a state machine decides what plays: --states, --param and --trigger cannot go with --clip, --fade-to or --blend"
    )]
    StatesAndMix,
}

impl ClipOptions {
    /// Checks what can be checked without the scene: times and weights.
    pub fn validate(&self) -> Result<(), OptionsError> {
        if self.from.is_some() && self.clip.is_some() {
            return Err(OptionsError::ClipFromAndClip);
        }
        let time = |what, value: f32| {
            if value.is_finite() && value >= 0.0 {
                Ok(())
            } else {
                Err(OptionsError::FadeTime { what, value })
            }
        };
        match &self.mix {
            None => Ok(()),
            Some(ClipMix::Fade { at, seconds, .. }) => {
                time("start", *at)?;
                time("length", *seconds)
            }
            Some(ClipMix::Weights(weights)) if weights.is_empty() => Err(OptionsError::NoWeights),
            Some(ClipMix::Weights(weights)) => weights.iter().try_for_each(|(clip, weight)| {
                if weight.is_finite() && *weight >= 0.0 {
                    Ok(())
                } else {
                    Err(OptionsError::Weight {
                        clip: clip.clone(),
                        weight: *weight,
                    })
                }
            }),
        }
    }
}

/// IK a load turns on for every character (and Scotty3D skeleton) of the scene.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct IkOptions {
    /// Ankle (or paw) joints whose feet are placed on the scene's colliders
    /// ([`FootPlacement`]); every character with all of them gets it.
    pub feet: Vec<String>,
    /// A world point every character's head looks at ([`LookAt`]).
    pub look_at: Option<glam::Vec3>,
    /// The head joint for `look_at` (by default the first joint whose name holds
    /// `head`, any case); the look-at spreads over it and the two joints above it.
    pub head: Option<String>,
}

impl IkOptions {
    /// Checks what can be checked without the scene: a finite point, names given.
    pub fn validate(&self) -> Result<(), OptionsError> {
        if let Some(p) = self.look_at
            && !p.is_finite()
        {
            return Err(OptionsError::LookAt(p));
        }
        if self.feet.iter().any(|f| f.trim().is_empty()) {
            return Err(OptionsError::EmptyJointName);
        }
        Ok(())
    }
}

/// Everything a load takes besides the scene.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LoadOptions {
    /// How its clips play.
    pub clips: ClipOptions,
    /// IK turned on for its characters.
    pub ik: IkOptions,
    /// The state machine its characters run, and what drives it.
    pub states: super::StatesOptions,
    /// What it may create (put in the world as a resource before the scene loads).
    pub limits: LoadLimits,
}

/// [`ClipOptions::mix`] applied to a loaded world: every Scotty3D skeleton with clips
/// plays them through an animator ([`play_skeleton_clips`]), and every character that
/// follows the clock gets a [`ClockBlend`] of the clips the mix names (by the names its
/// file gives them). The clock then loops no more, since each clip loops on its own
/// length.
pub(super) fn mix_clips(
    world: &mut World,
    scene: &str,
    clips: &ClipOptions,
) -> Result<(), LoadError> {
    let Some(mix) = &clips.mix else {
        return Ok(());
    };
    let skeletons: Vec<Entity> = world
        .query_filtered::<Entity, (With<Skeleton>, Without<crate::character::Animator>)>()
        .iter(world)
        .collect();
    for e in skeletons {
        if play_skeleton_clips(world, e).is_some() {
            world.entity_mut(e).insert(FollowClock);
        }
    }
    let characters: Vec<(Entity, Arc<CharacterAsset>)> = world
        .query_filtered::<(Entity, &Character), With<FollowClock>>()
        .iter(world)
        .map(|(e, c)| (e, c.0.clone()))
        .collect();
    if characters.is_empty() {
        return Err(LoadError::NothingToMix(scene.to_owned()));
    }
    for (e, asset) in characters {
        let clip = |name: &str| {
            asset.clip(name).ok_or_else(|| LoadError::UnknownClip {
                file: scene.to_owned(),
                clip: name.to_owned(),
                known: asset
                    .clips
                    .iter()
                    .map(|c| c.name())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
        };
        let blend = match mix {
            ClipMix::Fade {
                to,
                at,
                seconds,
                kind,
            } => {
                let (from, to) = (clips.clip.as_deref().map_or(Ok(0), clip)?, clip(to)?);
                let (at, seconds) = (*at, *seconds);
                match kind {
                    Transition::Fade => ClockBlend::Fade {
                        from,
                        to,
                        at,
                        seconds,
                        curve: FadeCurve::Smoothstep,
                    },
                    Transition::Inertial => ClockBlend::Inertial {
                        from,
                        to,
                        at,
                        seconds,
                    },
                }
            }
            ClipMix::Weights(weights) => ClockBlend::Fixed(
                weights
                    .iter()
                    .map(|(name, w)| Ok((clip(name)?, *w)))
                    .collect::<Result<_, LoadError>>()?,
            ),
        };
        world.entity_mut(e).insert(blend);
    }
    if let Some(mut clock) = world.get_resource_mut::<Clock>() {
        clock.loop_range = None;
    }
    Ok(())
}

/// The joint names of every character and Scotty3D skeleton of a loaded world.
fn rigs(world: &mut World) -> Vec<(Entity, Vec<String>, tendon_core::skeleton::JointRig)> {
    // A skeleton's character is made from its bones at the first tick: its bones name
    // its joints.
    let mut out: Vec<(Entity, Vec<String>, tendon_core::skeleton::JointRig)> = world
        .query_filtered::<(Entity, &Character), Without<Skeleton>>()
        .iter(world)
        .map(|(e, c)| (e, c.0.rig.names.clone(), c.0.rig.clone()))
        .collect();
    let skeletons: Vec<(Entity, Vec<String>, tendon_core::skeleton::JointRig)> = world
        .query::<(Entity, &Skeleton)>()
        .iter(world)
        .map(|(e, s)| (e, s.names.clone(), s.rig.joint_rig(&s.names)))
        .collect();
    out.extend(skeletons);
    out.sort_by_key(|(e, ..)| *e);
    out
}

/// [`IkOptions`] applied to a loaded world: a [`FootPlacement`] on every character
/// with all the feet named, and a [`LookAt`] at one target entity on every character
/// with a head. Feet or a head that no character has are refused, naming the joints
/// the scene's first character has.
pub(super) fn add_ik(world: &mut World, scene: &str, ik: &IkOptions) -> Result<(), LoadError> {
    if ik.feet.is_empty() && ik.look_at.is_none() {
        return Ok(());
    }
    let rigs = rigs(world);
    let known =
        |names: Option<&Vec<String>>| names.map_or_else(|| "none".to_owned(), |n| n.join(", "));
    if !ik.feet.is_empty() {
        ground_rigid_meshes(world);
        let mut placed = 0;
        for (e, names, rig) in &rigs {
            if !ik.feet.iter().all(|f| names.contains(f)) {
                continue;
            }
            let height = rig.rest_height();
            let feet = ik.feet.iter().map(|f| JointRef::Name(f.clone())).collect();
            world
                .entity_mut(*e)
                .insert(FootPlacement::new(feet, height));
            placed += 1;
        }
        if placed == 0 {
            let missing = ik
                .feet
                .iter()
                .find(|f| !rigs.first().is_some_and(|(_, n, _)| n.contains(f)))
                .cloned()
                .unwrap_or_default();
            return Err(LoadError::UnknownJoint {
                scene: scene.to_owned(),
                joint: missing,
                known: known(rigs.first().map(|r| &r.1)),
            });
        }
    }
    if let Some(point) = ik.look_at {
        let target = world
            .spawn((
                bevy_ecs::name::Name::new("look-at target"),
                bevy_transform::components::Transform::from_translation(point),
            ))
            .id();
        let mut looking = 0;
        for (e, names, rig) in &rigs {
            let head = match &ik.head {
                Some(h) => names.iter().position(|n| n == h),
                None => names
                    .iter()
                    .position(|n| n.to_ascii_lowercase().contains("head")),
            };
            let Some(head) = head else { continue };
            // The head and up to two joints above it, parents first.
            let mut chain = vec![head as u32];
            while chain.len() < 3 {
                match rig.parents[chain[0] as usize] {
                    tendon_core::skeleton::NO_PARENT => break,
                    p => chain.insert(0, p),
                }
            }
            let chain = chain.into_iter().map(JointRef::Index).collect();
            world.spawn(LookAt::new(*e, chain, target));
            looking += 1;
        }
        if looking == 0 {
            return Err(LoadError::UnknownJoint {
                scene: scene.to_owned(),
                joint: ik
                    .head
                    .clone()
                    .unwrap_or_else(|| "a joint named *head*".to_owned()),
                known: known(rigs.first().map(|r| &r.1)),
            });
        }
    }
    Ok(())
}

/// Gives every rigid mesh (a mesh following a node that is not a character) a moving
/// collider at its node, unless the node has one: what feet stand on in a file.
fn ground_rigid_meshes(world: &mut World) {
    use crate::collider::Collider;
    use crate::skin::SkinnedMesh;
    let rigid: Vec<(Entity, Vec<glam::Vec3>, Vec<u32>)> = world
        .query::<&SkinnedMesh>()
        .iter(world)
        .filter(|m| !m.indices.is_empty())
        .map(|m| (m.skeleton, m.bind_positions.to_vec(), m.indices.to_vec()))
        .collect();
    for (node, positions, indices) in rigid {
        let Ok(e) = world.get_entity(node) else {
            continue;
        };
        // A mesh on a character's joint (a hat, a sword) is the character's, not ground.
        if e.contains::<Character>()
            || e.contains::<Skeleton>()
            || e.contains::<Collider>()
            || e.contains::<crate::character::Joint>()
        {
            continue;
        }
        // A mesh whose triangles are all degenerate collides with nothing.
        if let Ok(c) = Collider::moving(&positions, &indices) {
            world.entity_mut(node).insert(c);
        }
    }
}
