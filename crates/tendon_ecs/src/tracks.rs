//! Keyframed channels ([`SplineTrack`]) driving one property of an entity each, and
//! the systems that sample them at the clock's time. The transform targets and
//! [`TrackTarget::Setter`]s are applied here; each other target is applied by the
//! file of the component it drives ([`crate::skeleton`], [`crate::ik`],
//! [`crate::skin`], [`crate::particles`]), through [`PlayingTracks`]. Which clip's
//! tracks play is the [`ActiveClip`] resource.

use bevy_ecs::prelude::*;
use bevy_ecs::world::EntityWorldMut;
use bevy_transform::components::Transform;
use glam::{Quat, Vec3, Vec4};
use tendon_core::spline::{QuatSpline, Spline, StepSpline};

use crate::character::{Animator, Character};
use crate::clock::Clock;
use crate::warnings::Warnings;

/// The keys of a channel, by value type.
#[derive(Debug, Clone)]
pub enum Channel {
    /// A number (an emitter rate, a custom field).
    Scalar(Spline<f32>),
    /// A 3-vector (a translation, a scale, a bone's Euler pose in degrees).
    Vector(Spline<Vec3>),
    /// A rotation (slerp or squad).
    Rotation(QuatSpline),
    /// A rotation as a cubic Hermite on its four components, normalised after (glTF
    /// CUBICSPLINE rotations).
    CubicRotation(Spline<Vec4>),
    /// On/off (an IK handle's `enabled`), holding the last key.
    Flag(StepSpline<bool>),
}

/// One sample of a [`Channel`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrackValue {
    /// From [`Channel::Scalar`].
    Scalar(f32),
    /// From [`Channel::Vector`].
    Vector(Vec3),
    /// From [`Channel::Rotation`].
    Rotation(Quat),
    /// From [`Channel::Flag`].
    Flag(bool),
}

impl Channel {
    /// The channel's value at `time` (in its own key unit).
    pub fn at(&self, time: f32) -> TrackValue {
        match self {
            Channel::Scalar(s) => TrackValue::Scalar(s.at(time)),
            Channel::Vector(s) => TrackValue::Vector(s.at(time)),
            Channel::Rotation(s) => TrackValue::Rotation(s.at(time)),
            Channel::CubicRotation(s) => {
                let v = s.at(time);
                TrackValue::Rotation(if v.length_squared() > 0.0 {
                    Quat::from_vec4(v.normalize())
                } else {
                    Quat::IDENTITY
                })
            }
            Channel::Flag(s) => TrackValue::Flag(s.at(time)),
        }
    }

    /// The key times, ascending (in the channel's own key unit).
    pub fn key_times(&self) -> &[f32] {
        match self {
            Channel::Scalar(s) => s.keys(),
            Channel::Vector(s) => s.keys(),
            Channel::Rotation(s) => s.keys(),
            Channel::CubicRotation(s) => s.keys(),
            Channel::Flag(s) => s.knots().times(),
        }
    }

    /// Sets (adds or replaces) the key at `time` to `value`. A value of another kind
    /// than the channel's is refused, as are non-finite times and values.
    pub fn set_key(&mut self, time: f32, value: TrackValue) -> Result<(), KeyError> {
        let done = match (self, value) {
            (Channel::Scalar(s), TrackValue::Scalar(v)) => s.set(time, v),
            (Channel::Vector(s), TrackValue::Vector(v)) => s.set(time, v),
            (Channel::Rotation(s), TrackValue::Rotation(q)) => s.set(time, q),
            (Channel::CubicRotation(s), TrackValue::Rotation(q)) => s.set(time, Vec4::from(q)),
            (Channel::Flag(s), TrackValue::Flag(b)) => s.set(time, b),
            _ => return Err(KeyError::Kind),
        };
        done.map_err(KeyError::Spline)
    }

    /// Removes the key at exactly `time`; returns whether there was one.
    pub fn erase_key(&mut self, time: f32) -> bool {
        match self {
            Channel::Scalar(s) => s.erase(time),
            Channel::Vector(s) => s.erase(time),
            Channel::Rotation(s) => s.erase(time),
            Channel::CubicRotation(s) => s.erase(time),
            Channel::Flag(s) => s.erase(time),
        }
    }

    /// Moves the key at exactly `from` to `to`, keeping its value and its Hermite
    /// tangents or Bezier handles (a key already at `to` is replaced). Returns whether
    /// there was a key at `from`; a non-finite `to` is refused and changes nothing.
    pub fn move_key(&mut self, from: f32, to: f32) -> Result<bool, KeyError> {
        let moved = match self {
            Channel::Scalar(s) => s.move_key(from, to),
            Channel::Vector(s) => s.move_key(from, to),
            Channel::CubicRotation(s) => s.move_key(from, to),
            Channel::Rotation(s) => s.move_key(from, to),
            Channel::Flag(s) => s.move_key(from, to),
        };
        moved.map_err(KeyError::Spline)
    }
}

/// Why a key could not be set.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KeyError {
    /// The value's kind is not the channel's (a rotation for a vector channel, …).
    #[error("the value's kind does not match the channel")]
    Kind,
    /// The spline refused the key (a non-finite time or value).
    #[error(transparent)]
    Spline(tendon_core::spline::SplineError),
}

/// A user's property: called with the entity and the sampled value.
pub type Setter = fn(&mut EntityWorldMut, TrackValue);

/// The property a [`SplineTrack`] drives on its target entity.
#[derive(Debug, Clone, Copy)]
pub enum TrackTarget {
    /// `Transform::translation` (a Vector channel).
    Translation,
    /// `Transform::rotation` (a Rotation channel).
    Rotation,
    /// `Transform::scale` (a Vector channel).
    Scale,
    /// The Euler pose, in degrees, of bone `n` of the target's [`Skeleton`](crate::Skeleton) (Vector).
    BonePose(u32),
    /// The target skeleton's `base_offset` (Vector).
    BaseOffset,
    /// The target [`IkHandle`](crate::IkHandle)'s `enabled` (Flag). Its target is the entity's position:
    /// animate that with [`TrackTarget::Translation`].
    IkEnabled,
    /// The target [`Emitter`](crate::Emitter)'s spawn rate, particles per second (Scalar).
    EmitterRate,
    /// The target emitter's initial speed (Scalar).
    EmitterSpeed,
    /// Morph weight `n` in the target's [`MorphWeights`](crate::MorphWeights) (Scalar).
    MorphWeight(u32),
    /// The target emitter's spread cone angle in degrees (Scalar).
    EmitterSpread,
    /// The target emitter's particle lifetime in seconds (Scalar).
    EmitterLifetime,
    /// Anything else, through a setter run with world access.
    Setter(Setter),
}

/// How a channel's key times are measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum KeyUnit {
    /// Seconds of [`Clock`] time.
    #[default]
    Seconds,
    /// Frames at the clock's `frame_rate` (Scotty3D's animator).
    Frames,
}

impl KeyUnit {
    /// The clock's time in this unit.
    pub fn now(self, clock: &Clock) -> f32 {
        self.from_seconds(clock.sample_time(), clock.frame_rate)
    }

    /// `seconds` in this unit, at `frame_rate` frames per second.
    pub fn from_seconds(self, seconds: f32, frame_rate: f32) -> f32 {
        match self {
            KeyUnit::Seconds => seconds,
            KeyUnit::Frames => seconds * frame_rate,
        }
    }

    /// A time in this unit, in seconds at `frame_rate` frames per second.
    pub fn to_seconds(self, time: f32, frame_rate: f32) -> f32 {
        match self {
            KeyUnit::Seconds => time,
            KeyUnit::Frames if frame_rate > 0.0 => time / frame_rate,
            KeyUnit::Frames => 0.0,
        }
    }
}

/// A keyframed channel driving one property of an entity, sampled every tick by the
/// Animate set.
#[derive(Component, Debug, Clone)]
pub struct SplineTrack {
    /// The keys.
    pub channel: Channel,
    /// What they drive.
    pub target: TrackTarget,
    /// The entity driven; `None` drives the track's own entity.
    pub entity: Option<Entity>,
    /// Unit of the key times.
    pub keys: KeyUnit,
    /// The clip this track belongs to: it plays only while that clip is active
    /// ([`ActiveClip`]). `None` plays always.
    pub clip: Option<String>,
    /// What it does outside its keys ([`Extrapolation::Hold`], Scotty3D's rule, unless
    /// set).
    pub extrapolation: Extrapolation,
}

/// What a [`SplineTrack`] does before its first key and after its last.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Extrapolation {
    /// Holds the end values (Scotty3D's rule).
    #[default]
    Hold,
    /// Repeats the keyed span.
    Cycle,
    /// Repeats the keyed span, each repeat starting where the last one ended: numbers and
    /// vectors add the span's change once per repeat, so a walk's root keeps walking
    /// (rotations and flags repeat as [`Cycle`](Self::Cycle)).
    CycleWithOffset,
}

impl SplineTrack {
    /// A track in seconds on its own entity, in no clip, holding its end values.
    pub fn new(channel: Channel, target: TrackTarget) -> Self {
        Self {
            channel,
            target,
            entity: None,
            keys: KeyUnit::Seconds,
            clip: None,
            extrapolation: Extrapolation::Hold,
        }
    }

    /// The same track, extrapolated as `e` outside its keys.
    pub fn extrapolated(mut self, e: Extrapolation) -> Self {
        self.extrapolation = e;
        self
    }

    /// The track's value at `time` (in its key unit), extrapolated as it says. The
    /// repeats are counted in `f64`, so a cycle far from its keys keeps its shape.
    pub fn sample(&self, time: f32) -> TrackValue {
        let keys = self.channel.key_times();
        let (Some(&first), Some(&last)) = (keys.first(), keys.last()) else {
            return self.channel.at(time);
        };
        let span = f64::from(last) - f64::from(first);
        if self.extrapolation == Extrapolation::Hold
            || span.is_nan()
            || span <= 0.0
            || !time.is_finite()
            || (first..=last).contains(&time)
        {
            return self.channel.at(time);
        }
        let from_first = f64::from(time) - f64::from(first);
        let repeats = (from_first / span).floor();
        let local = (f64::from(first) + (from_first - repeats * span)) as f32;
        let value = self.channel.at(local.clamp(first, last));
        if self.extrapolation == Extrapolation::Cycle {
            return value;
        }
        let n = repeats as f32;
        match (value, self.channel.at(first), self.channel.at(last)) {
            (TrackValue::Scalar(x), TrackValue::Scalar(a), TrackValue::Scalar(b)) => {
                TrackValue::Scalar(x + n * (b - a))
            }
            (TrackValue::Vector(x), TrackValue::Vector(a), TrackValue::Vector(b)) => {
                TrackValue::Vector(x + n * (b - a))
            }
            (other, _, _) => other,
        }
    }

    /// The same track driving `entity`.
    pub fn on(mut self, entity: Entity) -> Self {
        self.entity = Some(entity);
        self
    }

    /// The same track in clip `name`.
    pub fn in_clip(mut self, name: &str) -> Self {
        self.clip = Some(name.to_owned());
        self
    }
}

/// Which clip plays: tracks and skeleton clips tagged with another clip are skipped;
/// untagged ones always play. `None` plays every clip.
#[derive(Resource, Debug, Clone, Default, PartialEq, Eq)]
pub struct ActiveClip(pub Option<String>);

impl ActiveClip {
    /// True when something tagged with `clip` plays (untagged things always do).
    pub fn plays(&self, clip: &Option<String>) -> bool {
        match (&self.0, clip) {
            (_, None) | (None, Some(_)) => true,
            (Some(a), Some(c)) => a == c,
        }
    }
}

/// One playing track's sample this tick, for the system that applies its target.
pub(crate) struct Sampled {
    /// The entity it drives.
    pub entity: Entity,
    /// What it drives.
    pub target: TrackTarget,
    /// Its value at the clock's time.
    pub value: TrackValue,
}

/// What applying a sampled track did.
pub(crate) enum Applied {
    /// The property took the value, or the track is played another way and skipped.
    Done,
    /// The value's kind is not the target's (a scalar for a bone pose, say).
    WrongValue,
    /// The driven entity lacks the component (or the bone, or the weight) it drives.
    MissingTarget,
}

impl<T, E> From<Result<T, E>> for Applied {
    fn from(r: Result<T, E>) -> Self {
        if r.is_ok() {
            Applied::Done
        } else {
            Applied::MissingTarget
        }
    }
}

impl<T> From<Option<T>> for Applied {
    fn from(o: Option<T>) -> Self {
        o.ok_or(()).into()
    }
}

/// The tracks a target's system applies: every [`SplineTrack`] whose clip plays,
/// sampled at the clock's time in its key unit, with the warnings for those that do not
/// fit their target (each logged once).
#[derive(bevy_ecs::system::SystemParam)]
pub struct PlayingTracks<'w, 's> {
    clock: Res<'w, Clock>,
    active: Res<'w, ActiveClip>,
    tracks: Query<'w, 's, (Entity, &'static SplineTrack)>,
    warnings: ResMut<'w, Warnings>,
}

impl PlayingTracks<'_, '_> {
    /// Hands each playing track whose target `takes` accepts, in query order, to
    /// `apply`, and warns about the ones it could not apply.
    pub(crate) fn apply(
        &mut self,
        takes: impl Fn(&TrackTarget) -> bool,
        mut apply: impl FnMut(&Sampled) -> Applied,
    ) {
        for (own, t) in &self.tracks {
            if !takes(&t.target) || !self.active.plays(&t.clip) {
                continue;
            }
            let sampled = Sampled {
                entity: t.entity.unwrap_or(own),
                target: t.target,
                value: t.sample(t.keys.now(&self.clock)),
            };
            match apply(&sampled) {
                Applied::Done => {}
                Applied::WrongValue => self
                    .warnings
                    .once(own, "track value type does not fit its target"),
                Applied::MissingTarget => self
                    .warnings
                    .once(own, "track target entity lacks the driven component"),
            }
        }
    }
}

/// Animate: samples every transform track ([`TrackTarget::Translation`],
/// [`Rotation`](TrackTarget::Rotation), [`Scale`](TrackTarget::Scale)) into its
/// entity's `Transform`. A translation track leaves alone an entity whose
/// [`Animator`] walks it by root motion made from those tracks (a played Scotty3D
/// skeleton: [`CharacterAsset::walks_by_tracks`](crate::character::CharacterAsset::walks_by_tracks)).
pub fn animate_tracks(
    mut tracks: PlayingTracks,
    mut transforms: Query<&mut Transform>,
    walked: Query<&Character, With<Animator>>,
) {
    let transform_target = |t: &TrackTarget| {
        matches!(
            t,
            TrackTarget::Translation | TrackTarget::Rotation | TrackTarget::Scale
        )
    };
    tracks.apply(transform_target, |s| {
        if matches!(s.target, TrackTarget::Translation)
            && walked.get(s.entity).is_ok_and(|c| c.0.walks_by_tracks)
        {
            return Applied::Done;
        }
        let transform = transforms.get_mut(s.entity);
        match (s.target, s.value) {
            (TrackTarget::Translation, TrackValue::Vector(v)) => {
                transform.map(|mut t| t.translation = v).into()
            }
            (TrackTarget::Rotation, TrackValue::Rotation(q)) => {
                transform.map(|mut t| t.rotation = q).into()
            }
            (TrackTarget::Scale, TrackValue::Vector(v)) => {
                transform.map(|mut t| t.scale = v).into()
            }
            _ => Applied::WrongValue,
        }
    });
}

/// Animate: runs [`TrackTarget::Setter`] tracks, which need world access.
pub fn animate_setters(world: &mut World) {
    let clock = *world.resource::<Clock>();
    let active = world.resource::<ActiveClip>().clone();
    let mut query = world.query::<(Entity, &SplineTrack)>();
    let calls: Vec<(Entity, Entity, Setter, TrackValue)> = query
        .iter(world)
        .filter_map(|(own, t)| match t.target {
            TrackTarget::Setter(f) if active.plays(&t.clip) => Some((
                own,
                t.entity.unwrap_or(own),
                f,
                t.sample(t.keys.now(&clock)),
            )),
            _ => None,
        })
        .collect();
    for (own, entity, f, value) in calls {
        match world.get_entity_mut(entity) {
            Ok(mut e) => f(&mut e, value),
            Err(_) => world
                .resource_mut::<Warnings>()
                .once(own, "setter track's entity is gone"),
        }
    }
}
