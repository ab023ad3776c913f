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
}

/// How a scene's characters mix their clips over clock time.
#[derive(Debug, Clone, PartialEq)]
pub enum ClipMix {
    /// From the played clip ([`ClipOptions::clip`], else the first) to `to`, starting at
    /// clock time `at`, over `seconds` (smoothstep).
    Fade {
        /// The clip faded to.
        to: String,
        /// Clock seconds at which the fade starts.
        at: f32,
        /// How long it takes.
        seconds: f32,
    },
    /// These clips at these weights, all the time.
    Weights(Vec<(String, f32)>),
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
}

impl ClipOptions {
    /// Checks what can be checked without the scene: times and weights.
    pub fn validate(&self) -> Result<(), OptionsError> {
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

/// Everything a load takes besides the scene.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LoadOptions {
    /// How its clips play.
    pub clips: ClipOptions,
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
            ClipMix::Fade { to, at, seconds } => ClockBlend::Fade {
                from: clips.clip.as_deref().map_or(Ok(0), clip)?,
                to: clip(to)?,
                at: *at,
                seconds: *seconds,
                curve: FadeCurve::Smoothstep,
            },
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
