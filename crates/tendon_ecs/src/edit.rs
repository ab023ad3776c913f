//! The editing model, without any UI: undoable [`Edit`]s kept in a [`History`], the
//! keyable properties ([`Prop`]), keying where a track or clip animates a property and
//! setting it elsewhere, automatic weights, and the animation's keys and range. The
//! egui editor (`tendon_editor`) is its panels; scripts and tests drive the
//! same model directly.
//!
//! ```
//! use tendon_ecs::bevy_ecs::prelude::*;
//! use tendon_ecs::edit::{History, Prop, prop_edit};
//! use tendon_ecs::{Headless, Skeleton, TrackValue, scenes};
//! use tendon_core::glam::Vec3;
//!
//! let mut app = Headless::new();
//! scenes::spawn(app.world_mut(), "human", Some("idle")).unwrap();
//! app.tick(0.0);
//! let world = app.world_mut();
//! let human = world.query_filtered::<Entity, With<Skeleton>>().single(world).unwrap();
//! let pose = TrackValue::Vector(Vec3::new(30.0, 0.0, 0.0));
//! let mut history = History::default();
//! let edit = prop_edit(world, human, Prop::BonePose(0), pose).unwrap().unwrap();
//! history.record(world, edit, None);
//! assert!(history.undo(world));
//! assert!(!history.undo(world));
//! ```

use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;
use bevy_transform::components::Transform;
use tendon_core::particles::EmitterParams;
use tendon_core::skeleton::Bone;
use tendon_core::skin::{PackedInfluences, SkinError, assign_bone_weights};
use tendon_core::spline::{Interpolation, QuatInterpolation, QuatSpline, Spline, StepSpline};

use crate::character::{Animator, Character};
use crate::clock::Clock;
use crate::ik::{IkHandle, IkMethod, IkSolver};
use crate::particles::Emitter;
use crate::skeleton::{Skeleton, SkeletonClips};
use crate::skin::{SkinWeights, SkinnedMesh};
use crate::tracks::{ActiveClip, Channel, KeyError, SplineTrack, TrackTarget, TrackValue};

/// What made an edit (a UI widget's id): edits of one component by the same widget
/// merge into one undo step until [`History::close`].
pub type WidgetId = u64;

/// One undoable change: a component's value before and after.
#[derive(Debug, Clone)]
pub enum Edit {
    /// An entity's `Transform`.
    Transform {
        /// The entity.
        entity: Entity,
        /// Before.
        before: Transform,
        /// After.
        after: Transform,
    },
    /// An entity's [`SplineTrack`] (`None`: the entity has none).
    Track {
        /// The entity holding the track.
        entity: Entity,
        /// Before.
        before: Option<Box<SplineTrack>>,
        /// After.
        after: Option<Box<SplineTrack>>,
    },
    /// A skeleton's bones (pose, extent, roll, radius).
    Bones {
        /// The skeleton entity.
        entity: Entity,
        /// Before.
        before: Vec<Bone>,
        /// After.
        after: Vec<Bone>,
    },
    /// A skinned mesh's weights.
    Weights {
        /// The mesh entity.
        entity: Entity,
        /// Before.
        before: std::sync::Arc<SkinWeights>,
        /// After.
        after: std::sync::Arc<SkinWeights>,
    },
    /// An IK handle's bone and `enabled`.
    Handle {
        /// The handle entity.
        entity: Entity,
        /// Before.
        before: IkHandle,
        /// After.
        after: IkHandle,
    },
    /// A skeleton's IK solver.
    Solver {
        /// The skeleton entity.
        entity: Entity,
        /// Before.
        before: IkMethod,
        /// After.
        after: IkMethod,
    },
    /// An emitter's parameters.
    Emitter {
        /// The emitter entity.
        entity: Entity,
        /// Before.
        before: EmitterParams,
        /// After.
        after: EmitterParams,
    },
    /// Several edits made as one (a key set on several channels).
    Group(Vec<Edit>),
}

impl Edit {
    /// Applies the edit to `world`: its `after` (`forward`) or its `before`. An entity
    /// or component that is gone is skipped.
    pub fn apply(&self, world: &mut World, forward: bool) {
        fn pick<T>(forward: bool, before: T, after: T) -> T {
            if forward { after } else { before }
        }
        match self {
            Edit::Transform {
                entity,
                before,
                after,
            } => {
                if let Some(mut t) = world.get_mut::<Transform>(*entity) {
                    *t = *pick(forward, before, after);
                }
            }
            Edit::Track {
                entity,
                before,
                after,
            } => {
                let Ok(mut e) = world.get_entity_mut(*entity) else {
                    return;
                };
                match pick(forward, before, after) {
                    Some(t) => {
                        e.insert((**t).clone());
                    }
                    None => {
                        e.remove::<SplineTrack>();
                    }
                }
            }
            Edit::Bones {
                entity,
                before,
                after,
            } => {
                if let Some(mut s) = world.get_mut::<Skeleton>(*entity) {
                    s.rig.bones.clone_from(pick(forward, before, after));
                }
            }
            Edit::Weights {
                entity,
                before,
                after,
            } => {
                if let Some(mut m) = world.get_mut::<SkinnedMesh>(*entity) {
                    m.weights.clone_from(pick(forward, before, after));
                }
            }
            Edit::Handle {
                entity,
                before,
                after,
            } => {
                if let Some(mut h) = world.get_mut::<IkHandle>(*entity) {
                    *h = *pick(forward, before, after);
                }
            }
            Edit::Solver {
                entity,
                before,
                after,
            } => {
                if let Some(mut s) = world.get_mut::<IkSolver>(*entity) {
                    s.method = *pick(forward, before, after);
                }
            }
            Edit::Emitter {
                entity,
                before,
                after,
            } => {
                if let Some(mut e) = world.get_mut::<Emitter>(*entity) {
                    // Both were valid parameters when recorded.
                    let _ = e.system.set_params(*pick(forward, before, after));
                }
            }
            Edit::Group(edits) => {
                if forward {
                    edits.iter().for_each(|e| e.apply(world, true));
                } else {
                    edits.iter().rev().for_each(|e| e.apply(world, false));
                }
            }
        }
    }

    /// The component an edit changes, to merge the frames of one drag.
    fn key(&self) -> Option<(u8, Entity)> {
        Some(match self {
            Edit::Transform { entity, .. } => (0, *entity),
            Edit::Track { entity, .. } => (1, *entity),
            Edit::Bones { entity, .. } => (2, *entity),
            Edit::Weights { entity, .. } => (3, *entity),
            Edit::Handle { entity, .. } => (4, *entity),
            Edit::Solver { entity, .. } => (5, *entity),
            Edit::Emitter { entity, .. } => (6, *entity),
            Edit::Group(_) => return None,
        })
    }

    /// Takes `later`'s result as this edit's result (both change the same component).
    fn merge(&mut self, later: Edit) {
        match (self, later) {
            (Edit::Transform { after, .. }, Edit::Transform { after: a, .. }) => *after = a,
            (Edit::Track { after, .. }, Edit::Track { after: a, .. }) => *after = a,
            (Edit::Bones { after, .. }, Edit::Bones { after: a, .. }) => *after = a,
            (Edit::Weights { after, .. }, Edit::Weights { after: a, .. }) => *after = a,
            (Edit::Handle { after, .. }, Edit::Handle { after: a, .. }) => *after = a,
            (Edit::Solver { after, .. }, Edit::Solver { after: a, .. }) => *after = a,
            (Edit::Emitter { after, .. }, Edit::Emitter { after: a, .. }) => *after = a,
            _ => {}
        }
    }
}

/// Undo and redo stacks. Edits from one widget while it stays active (a slider drag)
/// merge into one.
#[derive(Debug, Default)]
pub struct History {
    undo: Vec<Edit>,
    redo: Vec<Edit>,
    open: Option<WidgetId>,
}

impl History {
    /// Applies `edit` and records it. `widget` is the widget that made it: further
    /// edits of the same component by the same widget, until [`close`](Self::close),
    /// merge into this one.
    pub fn record(&mut self, world: &mut World, edit: Edit, widget: Option<WidgetId>) {
        edit.apply(world, true);
        self.redo.clear();
        if let (Some(w), Some(last)) = (widget, self.undo.last_mut())
            && self.open == Some(w)
            && last.key().is_some()
            && last.key() == edit.key()
        {
            last.merge(edit);
            return;
        }
        self.undo.push(edit);
        self.open = widget;
    }

    /// Ends the merging of the current widget's edits.
    pub fn close(&mut self) {
        self.open = None;
    }

    /// Reverts the last edit; false when there is none.
    pub fn undo(&mut self, world: &mut World) -> bool {
        self.open = None;
        match self.undo.pop() {
            Some(e) => {
                e.apply(world, false);
                self.redo.push(e);
                true
            }
            None => false,
        }
    }

    /// Re-applies the last undone edit; false when there is none.
    pub fn redo(&mut self, world: &mut World) -> bool {
        self.open = None;
        match self.redo.pop() {
            Some(e) => {
                e.apply(world, true);
                self.undo.push(e);
                true
            }
            None => false,
        }
    }

    /// Edits that can be undone.
    pub fn undo_len(&self) -> usize {
        self.undo.len()
    }

    /// Edits that can be redone.
    pub fn redo_len(&self) -> usize {
        self.redo.len()
    }
}

/// A property that can be keyed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Prop {
    /// `Transform::translation`.
    Translation,
    /// `Transform::rotation`.
    Rotation,
    /// `Transform::scale`.
    Scale,
    /// A bone's Euler pose, in degrees.
    BonePose(u32),
    /// An IK handle's `enabled`.
    IkEnabled,
    /// An emitter's rate.
    EmitterRate,
}

impl Prop {
    /// True when a track of `t` drives this property.
    pub fn matches(self, t: &TrackTarget) -> bool {
        matches!(
            (self, t),
            (Prop::Translation, TrackTarget::Translation)
                | (Prop::Rotation, TrackTarget::Rotation)
                | (Prop::Scale, TrackTarget::Scale)
                | (Prop::IkEnabled, TrackTarget::IkEnabled)
                | (Prop::EmitterRate, TrackTarget::EmitterRate)
        ) || matches!((self, t), (Prop::BonePose(a), TrackTarget::BonePose(b)) if a == *b)
    }

    /// The track target that drives this property.
    pub fn target(self) -> TrackTarget {
        match self {
            Prop::Translation => TrackTarget::Translation,
            Prop::Rotation => TrackTarget::Rotation,
            Prop::Scale => TrackTarget::Scale,
            Prop::BonePose(b) => TrackTarget::BonePose(b),
            Prop::IkEnabled => TrackTarget::IkEnabled,
            Prop::EmitterRate => TrackTarget::EmitterRate,
        }
    }

    /// A keyless channel of this property's value type.
    pub fn empty_channel(self) -> Channel {
        match self {
            Prop::Translation | Prop::Scale | Prop::BonePose(_) => {
                Channel::Vector(Spline::new(Interpolation::CatmullRom))
            }
            Prop::Rotation => Channel::Rotation(QuatSpline::new(QuatInterpolation::Slerp)),
            Prop::IkEnabled => Channel::Flag(StepSpline::default()),
            Prop::EmitterRate => Channel::Scalar(Spline::new(Interpolation::CatmullRom)),
        }
    }

    /// The property's value on `e` now.
    pub fn value(self, world: &World, e: Entity) -> Option<TrackValue> {
        Some(match self {
            Prop::Translation => TrackValue::Vector(world.get::<Transform>(e)?.translation),
            Prop::Rotation => TrackValue::Rotation(world.get::<Transform>(e)?.rotation),
            Prop::Scale => TrackValue::Vector(world.get::<Transform>(e)?.scale),
            Prop::BonePose(b) => {
                TrackValue::Vector(world.get::<Skeleton>(e)?.rig.bones.get(b as usize)?.pose)
            }
            Prop::IkEnabled => TrackValue::Flag(world.get::<IkHandle>(e)?.enabled),
            Prop::EmitterRate => TrackValue::Scalar(world.get::<Emitter>(e)?.system.params().rate),
        })
    }
}

/// The playing track (per [`ActiveClip`]) that drives `prop` of `target`.
pub fn driving_track(world: &mut World, target: Entity, prop: Prop) -> Option<Entity> {
    let active = world
        .get_resource::<ActiveClip>()
        .cloned()
        .unwrap_or_default();
    let mut q = world.query::<(Entity, &SplineTrack)>();
    q.iter(world)
        .filter(|(e, t)| {
            t.entity.unwrap_or(*e) == target && prop.matches(&t.target) && active.plays(&t.clip)
        })
        .map(|(e, _)| e)
        .min()
}

/// True when a playing skeleton clip of `skeleton` poses bone `bone`.
pub fn clip_poses(world: &World, skeleton: Entity, bone: u32) -> bool {
    let active = world
        .get_resource::<ActiveClip>()
        .cloned()
        .unwrap_or_default();
    world.get::<SkeletonClips>(skeleton).is_some_and(|c| {
        c.0.iter()
            .any(|clip| active.plays(&clip.clip) && clip.bones.contains(&bone))
    })
}

/// Entities driven by tracks, and characters (the keys of the clip each plays most),
/// with every key time in seconds (for the timeline).
pub fn keyed_entities(world: &mut World) -> Vec<(Entity, Vec<f32>)> {
    let clock = world.get_resource::<Clock>().copied().unwrap_or_default();
    let active = world
        .get_resource::<ActiveClip>()
        .cloned()
        .unwrap_or_default();
    let mut rows: Vec<(Entity, Vec<f32>)> = Vec::new();
    let mut q = world.query::<(Entity, &SplineTrack)>();
    for (e, t) in q.iter(world) {
        if !active.plays(&t.clip) {
            continue;
        }
        let target = t.entity.unwrap_or(e);
        let times = t
            .channel
            .key_times()
            .iter()
            .map(|&k| t.keys.to_seconds(k, clock.frame_rate));
        match rows.iter_mut().find(|(r, _)| *r == target) {
            Some((_, v)) => v.extend(times),
            None => rows.push((target, times.collect())),
        }
    }
    // Characters: the keys of the clip each plays most.
    let mut q = world.query::<(Entity, &Character, &Animator)>();
    for (e, c, a) in q.iter(world) {
        let Some(clip) = a.0.current().and_then(|p| c.0.clips.get(p.clip)) else {
            continue;
        };
        let times = clip
            .tracks()
            .iter()
            .flat_map(|t| t.curve.key_times().iter().copied())
            .map(|k| k / clip.keys_per_second());
        match rows.iter_mut().find(|(r, _)| *r == e) {
            Some((_, v)) => v.extend(times),
            None => rows.push((e, times.collect())),
        }
    }
    for (_, v) in &mut rows {
        v.sort_by(f32::total_cmp);
        v.dedup();
    }
    rows.sort_by_key(|(e, _)| *e);
    rows
}

/// The end of the animation: the last key or clip end, in seconds (at least 1).
pub fn animation_end(world: &mut World) -> f32 {
    let clock = world.get_resource::<Clock>().copied().unwrap_or_default();
    let keys = keyed_entities(world)
        .into_iter()
        .flat_map(|(_, v)| v.last().copied())
        .fold(0.0f32, f32::max);
    let mut q = world.query::<&SkeletonClips>();
    let clips = q
        .iter(world)
        .flat_map(|c| c.0.iter())
        .map(|c| c.keys.to_seconds(c.start + c.length, clock.frame_rate))
        .fold(0.0f32, f32::max);
    keys.max(clips).max(1.0)
}

/// The edit that sets `prop` of `e` to `value`: keyed at the current time where a track
/// (or, for a bone, a clip) animates it, set directly otherwise. `None` when `e` lacks
/// the property or the value does not fit it; an error when the key is refused.
pub fn prop_edit(
    world: &mut World,
    e: Entity,
    prop: Prop,
    value: TrackValue,
) -> Result<Option<Edit>, KeyError> {
    if let Some(edit) = key_edit(world, e, prop, value, false)? {
        return Ok(Some(edit));
    }
    Ok(set_edit(world, e, prop, value))
}

/// The edit that sets `prop` of `e` to `value` directly (no key).
fn set_edit(world: &World, e: Entity, prop: Prop, value: TrackValue) -> Option<Edit> {
    Some(match (prop, value) {
        (Prop::Translation | Prop::Rotation | Prop::Scale, _) => {
            let before = *world.get::<Transform>(e)?;
            let mut after = before;
            match (prop, value) {
                (Prop::Translation, TrackValue::Vector(v)) => after.translation = v,
                (Prop::Rotation, TrackValue::Rotation(q)) => after.rotation = q,
                (Prop::Scale, TrackValue::Vector(v)) => after.scale = v,
                _ => return None,
            }
            Edit::Transform {
                entity: e,
                before,
                after,
            }
        }
        (Prop::BonePose(b), TrackValue::Vector(v)) => {
            let before = world.get::<Skeleton>(e)?.rig.bones.clone();
            let mut after = before.clone();
            after.get_mut(b as usize)?.pose = v;
            Edit::Bones {
                entity: e,
                before,
                after,
            }
        }
        (Prop::IkEnabled, TrackValue::Flag(on)) => {
            let before = *world.get::<IkHandle>(e)?;
            Edit::Handle {
                entity: e,
                before,
                after: IkHandle {
                    enabled: on,
                    ..before
                },
            }
        }
        (Prop::EmitterRate, TrackValue::Scalar(rate)) => {
            let before = *world.get::<Emitter>(e)?.system.params();
            let after = EmitterParams { rate, ..before };
            after.validate().ok()?;
            Edit::Emitter {
                entity: e,
                before,
                after,
            }
        }
        _ => return None,
    })
}

/// The edit that keys `prop` of `e` to `value` at the current time: on the track that
/// drives it, or (with `create`, or for a bone that a clip poses) on a new track (its
/// holder entity is spawned now, empty until the edit applies). `None` when nothing
/// animates the property and no track is to be made.
pub fn key_edit(
    world: &mut World,
    e: Entity,
    prop: Prop,
    value: TrackValue,
    create: bool,
) -> Result<Option<Edit>, KeyError> {
    let Some(clock) = world.get_resource::<Clock>().copied() else {
        return Ok(None);
    };
    let (holder, before) = match driving_track(world, e, prop) {
        Some(t) => (t, world.get::<SplineTrack>(t).cloned()),
        None => {
            let clip_bone = matches!(prop, Prop::BonePose(b) if clip_poses(world, e, b));
            if !(create || clip_bone) {
                return Ok(None);
            }
            let name = format!("{} {:?} keys", name_of(world, e), prop);
            (world.spawn(Name::new(name)).id(), None)
        }
    };
    let mut track = before.clone().unwrap_or_else(|| {
        let mut t = SplineTrack::new(prop.empty_channel(), prop.target()).on(e);
        t.clip = world.get_resource::<ActiveClip>().and_then(|a| a.0.clone());
        t
    });
    let time = track.keys.now(&clock);
    track.channel.set_key(time, value)?;
    Ok(Some(Edit::Track {
        entity: holder,
        before: before.map(Box::new),
        after: Some(Box::new(track)),
    }))
}

/// Scotty3D's automatic weights from the bones' current extents and radii, for every
/// mesh skinned to skeleton `e`, as one edit (`None` when no mesh is skinned to it).
pub fn recompute_weights(world: &mut World, e: Entity) -> Result<Option<Edit>, SkinError> {
    let Some(rig) = world.get::<Skeleton>(e).map(|s| s.rig.clone()) else {
        return Ok(None);
    };
    let mut q = world.query::<(Entity, &SkinnedMesh)>();
    let mut edits = Vec::new();
    for (m, mesh) in q.iter(world) {
        if mesh.skeleton != e {
            continue;
        }
        let k = mesh.weights.influences().clamp(1, 8);
        let sparse = assign_bone_weights(&rig, &mesh.bind_positions);
        edits.push(Edit::Weights {
            entity: m,
            before: mesh.weights.clone(),
            after: PackedInfluences::from_sparse(&sparse, k)?.into(),
        });
    }
    Ok((!edits.is_empty()).then_some(Edit::Group(edits)))
}

/// An entity's name, or `entity <index>`.
pub fn name_of(world: &World, e: Entity) -> String {
    world
        .get::<Name>(e)
        .map(|n| n.as_str().to_owned())
        .unwrap_or_else(|| format!("entity {}", e.index()))
}
