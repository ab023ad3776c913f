//! Clips and their playback on joint rigs, as ozz-animation's jobs do it: a [`Clip`]
//! holds every animated channel of one animation packed by joint; a [`SamplingJob`]
//! samples it at a time into a local pose (with a per-instance [`SamplingCache`] so
//! monotonic playback never searches); a [`BlendingJob`] mixes local poses by weight,
//! with per-joint masks and additive layers; [`LocalToModelJob`](crate::skeleton::LocalToModelJob)
//! then gives model space. Poses are slices of [`Transform`], one per joint of a
//! [`JointRig`](crate::skeleton::JointRig).
//!
//! ```
//! use tendon_core::animation::{BlendLayer, BlendingJob, Clip, JointCurve, JointTrack, SamplingCache, SamplingJob};
//! use tendon_core::glam::Vec3;
//! use tendon_core::skeleton::Transform;
//! use tendon_core::spline::{Interpolation, Spline};
//!
//! // Two clips of one joint: a walk that moves it along x, a run that lifts it.
//! let line = |to: Vec3| Spline::from_knots(Interpolation::Linear, &[(0.0, Vec3::ZERO), (1.0, to)]).unwrap();
//! let walk = Clip::new("walk", vec![JointTrack { joint: 0, curve: JointCurve::Translation(line(Vec3::X)) }]);
//! let run = Clip::new("run", vec![JointTrack { joint: 0, curve: JointCurve::Translation(line(Vec3::Y)) }]);
//! let rest = [Transform::IDENTITY];
//! let (mut a, mut b) = ([Transform::IDENTITY], [Transform::IDENTITY]);
//! let (mut ca, mut cb) = (SamplingCache::default(), SamplingCache::default());
//! SamplingJob { clip: &walk, time: 0.5, cache: &mut ca, rest: &rest, out: &mut a }.run().unwrap();
//! SamplingJob { clip: &run, time: 0.5, cache: &mut cb, rest: &rest, out: &mut b }.run().unwrap();
//!
//! // A 50/50 cross-fade between them.
//! let mut out = [Transform::IDENTITY];
//! BlendingJob {
//!     layers: &[BlendLayer::new(&a, 0.5), BlendLayer::new(&b, 0.5)],
//!     additive: &[],
//!     rest: &rest,
//!     threshold: 0.1,
//!     out: &mut out,
//! }
//! .run()
//! .unwrap();
//! assert!((out[0].translation - Vec3::new(0.25, 0.25, 0.0)).length() < 1e-6);
//! ```

use glam::{Mat4, Quat, Vec3, Vec4};

mod player;

pub use player::{
    AnimationPlayer, ClipPlayback, Crossing, FadeCurve, Layer, LayerKind, LoopMode,
    MAX_CROSSINGS_PER_TICK, Marker, PoseScratch, RootDelta, RootMotion,
};

use crate::skeleton::{Transform, pose_rotation};
use crate::spline::{
    Cursor, Interpolation, Location, QuatInterpolation, QuatSample, QuatSpline, Spline,
    locate_from, slerp, slerp_exact, slerp_lanes, slerp4,
};

/// Problems with a clip or a pose job.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnimationError {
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
    /// A clip animates a joint the pose does not have.
    #[error("clip `{clip}` animates joint {joint}, but the pose has {joints} joints")]
    JointOutOfRange {
        /// The clip's name.
        clip: String,
        /// The joint it names.
        joint: u32,
        /// The pose's joint count.
        joints: usize,
    },
    /// A layer's per-joint weights do not match the pose.
    #[error("layer {layer}: {got} joint weights for a pose of {joints} joints")]
    MaskLength {
        /// The layer (among `layers`, then `additive`).
        layer: usize,
        /// How many weights it has.
        got: usize,
        /// How many joints the pose has.
        joints: usize,
    },
}

impl From<crate::LengthMismatch> for AnimationError {
    fn from(m: crate::LengthMismatch) -> Self {
        Self::LengthMismatch {
            what: m.what,
            expected: m.expected,
            got: m.got,
        }
    }
}

/// What one track of a clip drives on its joint.
#[derive(Debug, Clone, PartialEq)]
pub enum JointCurve {
    /// The local translation.
    Translation(Spline<Vec3>),
    /// The local rotation, by slerp (or step, or squad).
    Rotation(QuatSpline),
    /// The local rotation as a cubic Hermite on its four components, normalised after
    /// (glTF CUBICSPLINE rotations; zero length gives the identity).
    CubicRotation(Spline<Vec4>),
    /// The local scale.
    Scale(Spline<Vec3>),
    /// The local rotation of a Scotty3D bone: Euler angles in degrees applied as
    /// `R(z) · R(y) · R(x)` about `axes` (the bone's
    /// [`rotation_axes`](crate::skeleton::Bone::rotation_axes)), the same quaternion the
    /// bone model's pose gives, bit for bit.
    EulerRotation {
        /// The bone's rotation axes `[x, y, z]`.
        axes: [Vec3; 3],
        /// The pose angles, degrees.
        degrees: Spline<Vec3>,
    },
}

impl JointCurve {
    /// The key times, ascending (seconds).
    pub fn key_times(&self) -> &[f32] {
        match self {
            JointCurve::Translation(s) | JointCurve::Scale(s) => s.keys(),
            JointCurve::Rotation(s) => s.keys(),
            JointCurve::CubicRotation(s) => s.keys(),
            JointCurve::EulerRotation { degrees, .. } => degrees.keys(),
        }
    }

    /// The last key time (0 without keys).
    fn last_key(&self) -> f32 {
        self.key_times().last().copied().unwrap_or(0.0)
    }
}

/// A cubic rotation curve's sample as a rotation: normalised, the identity at zero
/// length.
#[inline]
pub(crate) fn cubic_rotation(v: Vec4) -> Quat {
    if v.length_squared() > 0.0 {
        Quat::from_vec4(v.normalize())
    } else {
        Quat::IDENTITY
    }
}

/// One animated channel: a joint's translation, rotation or scale.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTrack {
    /// The joint (an index into the rig's joints).
    pub joint: u32,
    /// What it animates, and how.
    pub curve: JointCurve,
}

/// An animation of one rig: every channel packed together, ordered by joint. Clips are
/// immutable once built, so instances share one (behind an `Arc`) and keep only a
/// [`SamplingCache`] each.
#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    name: String,
    duration: f32,
    keys_per_second: f32,
    tracks: Vec<JointTrack>,
    /// The tracks again, laid out for sampling all at once, where they allow it.
    packed: Option<PackedKeys>,
}

/// A clip's channels laid out to be sampled together, for a clip whose channels are
/// all keyed at the same times and interpolate linearly (slerp for rotations): what
/// exporters write for baked animations, glTF's LINEAR. The time is located once for
/// every channel, and rotations come in groups of four channels with each key's
/// components in lanes, so that a group's four slerps ([`slerp_lanes`]) load their
/// keys as they are. Samples have the same bits as the tracks' own.
#[derive(Debug, Clone, PartialEq)]
struct PackedKeys {
    /// The joint and part of each translation or scale channel.
    vectors: Vec<(u32, VectorPart)>,
    /// Key `k` of vector channel `i` at `k · vectors.len() + i`.
    vector_keys: Vec<Vec3>,
    /// The joint of each rotation channel.
    rotations: Vec<u32>,
    /// Key `k` of rotation group `g` (channels `4g..4g + 4`; a short last group
    /// repeats its first channel) at `k · groups + g`, components in lanes.
    rotation_keys: Vec<[Vec4; 4]>,
}

/// Which part of a joint's transform a vector channel drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum VectorPart {
    Translation,
    Scale,
}

impl PackedKeys {
    /// The packed layout of `tracks`, if they all share their key times (two or more)
    /// and interpolate linearly.
    fn of(tracks: &[JointTrack]) -> Option<Self> {
        let times = tracks.first()?.curve.key_times();
        let same_times = |t: &JointTrack| {
            let k = t.curve.key_times();
            k.len() == times.len() && k.iter().zip(times).all(|(a, b)| a.to_bits() == b.to_bits())
        };
        if times.len() < 2 || !tracks.iter().all(same_times) {
            return None;
        }
        let mut vectors = Vec::new();
        let mut vector_splines = Vec::new();
        let mut rotations = Vec::new();
        let mut rotation_splines = Vec::new();
        for t in tracks {
            match &t.curve {
                JointCurve::Translation(s) | JointCurve::Scale(s)
                    if s.kind() == Interpolation::Linear =>
                {
                    let part = if matches!(t.curve, JointCurve::Translation(_)) {
                        VectorPart::Translation
                    } else {
                        VectorPart::Scale
                    };
                    vectors.push((t.joint, part));
                    vector_splines.push(s.knots().values());
                }
                JointCurve::Rotation(s) if s.kind() == QuatInterpolation::Slerp => {
                    rotations.push(t.joint);
                    rotation_splines.push(s.knots().values());
                }
                _ => return None,
            }
        }
        let keys = times.len();
        let vector_keys = (0..keys)
            .flat_map(|k| vector_splines.iter().map(move |v| v[k]))
            .collect();
        let groups = rotations.len().div_ceil(4);
        let group_key = |k: usize, g: usize| {
            let lane = |l: usize| {
                let i = 4 * g + l;
                let channel = if i < rotations.len() { i } else { 4 * g };
                Vec4::from(rotation_splines[channel][k])
            };
            let m = Mat4::from_cols(lane(0), lane(1), lane(2), lane(3)).transpose();
            [m.x_axis, m.y_axis, m.z_axis, m.w_axis]
        };
        let rotation_keys = (0..keys)
            .flat_map(|k| (0..groups).map(move |g| group_key(k, g)))
            .collect();
        Some(Self {
            vectors,
            vector_keys,
            rotations,
            rotation_keys,
        })
    }

    /// Samples segment `k`, `u` of the way through it, over `out` (which holds the
    /// rest pose).
    #[inline]
    fn sample_segment(&self, k: usize, u: f32, out: &mut [Transform]) {
        let m = self.vectors.len();
        let (now, next) = (&self.vector_keys[k * m..], &self.vector_keys[(k + 1) * m..]);
        for (((joint, part), &p1), &p2) in self.vectors.iter().zip(now).zip(next) {
            // As the spline's linear segment: `p1 + (p2 - p1) * u`.
            let v = p1 + (p2 - p1) * u;
            let t = &mut out[*joint as usize];
            match part {
                VectorPart::Translation => t.translation = v,
                VectorPart::Scale => t.scale = v,
            }
        }
        let groups = self.rotations.len().div_ceil(4);
        let now = &self.rotation_keys[k * groups..(k + 1) * groups];
        let next = &self.rotation_keys[(k + 1) * groups..(k + 2) * groups];
        let tb = Vec4::splat(u);
        for ((joints, a), b) in self.rotations.chunks(4).zip(now).zip(next) {
            let (q, series) = slerp_lanes(*a, *b, tb);
            let q = Mat4::from_cols(q[0], q[1], q[2], q[3]).transpose();
            for (l, &joint) in joints.iter().enumerate() {
                out[joint as usize].rotation = if series & (1 << l) != 0 {
                    Quat::from_vec4(q.col(l))
                } else {
                    let lane = |p: &[Vec4; 4]| Quat::from_xyzw(p[0][l], p[1][l], p[2][l], p[3][l]);
                    slerp_exact(lane(a), lane(b), u)
                };
            }
        }
    }
}

impl Clip {
    /// A clip of `tracks` (any order; kept ordered by joint). Its duration is its last
    /// key.
    pub fn new(name: impl Into<String>, mut tracks: Vec<JointTrack>) -> Self {
        tracks.sort_by_key(|t| t.joint);
        let duration = tracks
            .iter()
            .map(|t| t.curve.last_key())
            .fold(0.0f32, f32::max);
        // Of two tracks driving the same part of one joint, sampling in order lets the
        // later win: keep only it (the sampler's batched slerps rely on one each).
        let target = |c: &JointCurve| match c {
            JointCurve::Translation(_) => 0,
            JointCurve::Rotation(_)
            | JointCurve::CubicRotation(_)
            | JointCurve::EulerRotation { .. } => 1,
            JointCurve::Scale(_) => 2,
        };
        let overridden: Vec<bool> = (0..tracks.len())
            .map(|i| {
                tracks[i + 1..]
                    .iter()
                    .take_while(|t| t.joint == tracks[i].joint)
                    .any(|t| target(&t.curve) == target(&tracks[i].curve))
            })
            .collect();
        let mut overridden = overridden.into_iter();
        tracks.retain(|_| !overridden.next().unwrap_or(false));
        Self {
            name: name.into(),
            duration,
            keys_per_second: 1.0,
            packed: PackedKeys::of(&tracks),
            tracks,
        }
    }

    /// The same clip keyed in units of `1 / keys_per_second` seconds (frames, for a
    /// Scotty3D animation keyed at 24 fps): play time `t` seconds samples its curves at
    /// `t · keys_per_second`, and its duration becomes its last key over the rate. A
    /// rate that is not finite and positive is ignored.
    pub fn with_key_rate(mut self, keys_per_second: f32) -> Self {
        if keys_per_second.is_finite() && keys_per_second > 0.0 {
            self.keys_per_second = keys_per_second;
            self.duration = self.last_key() / keys_per_second;
        }
        self
    }

    /// How many key-time units make a second (1 unless [`with_key_rate`](Self::with_key_rate)
    /// set it).
    pub fn keys_per_second(&self) -> f32 {
        self.keys_per_second
    }

    /// The last key of any track, in key units.
    fn last_key(&self) -> f32 {
        self.tracks
            .iter()
            .map(|t| t.curve.last_key())
            .fold(0.0f32, f32::max)
    }

    /// The same clip with its duration set to `seconds` (a file's animation can be longer
    /// than its skeleton's keys, through other channels); a negative or non-finite value
    /// keeps the last key.
    pub fn with_duration(mut self, seconds: f32) -> Self {
        if seconds.is_finite() && seconds >= 0.0 {
            self.duration = seconds;
        }
        self
    }

    /// The clip's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Seconds from 0 to the last key.
    pub fn duration(&self) -> f32 {
        self.duration
    }

    /// The tracks, ordered by joint.
    pub fn tracks(&self) -> &[JointTrack] {
        &self.tracks
    }

    /// True when every track is keyed at the same times and interpolates linearly (by
    /// slerp for rotations), as baked animations are: sampling then locates the time
    /// once for all tracks and slerps four rotations at a time, with the same bits.
    pub fn shares_key_times(&self) -> bool {
        self.packed.is_some()
    }

    /// The highest joint any track animates (`None` for a clip without tracks).
    pub fn max_joint(&self) -> Option<u32> {
        self.tracks.last().map(|t| t.joint)
    }
}

/// One instance's playback state for one clip: a cursor per track (one in all for a
/// clip whose tracks share their key times), so that sampling at increasing (or slowly
/// decreasing) times finds each key segment without a search. A cache follows whatever
/// clip it is used with; a seek or a clip change costs one search per track, never a
/// wrong value.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SamplingCache {
    /// The one cursor of a clip whose tracks share their key times: kept inline, so
    /// that sampling such a clip touches no other memory of the instance's.
    shared: Cursor,
    /// One cursor per track, for other clips.
    cursors: Vec<Cursor>,
}

/// Samples a clip at a time into a local pose: joints the clip does not animate keep
/// their rest transform.
#[derive(Debug)]
pub struct SamplingJob<'a> {
    /// The clip.
    pub clip: &'a Clip,
    /// Seconds into the clip (the caller loops or clamps; before the first key and after
    /// the last, each channel holds its end value).
    pub time: f32,
    /// This instance's cursors.
    pub cache: &'a mut SamplingCache,
    /// The rig's rest pose, one per joint.
    pub rest: &'a [Transform],
    /// Output: the local pose, one per joint.
    pub out: &'a mut [Transform],
}

impl SamplingJob<'_> {
    /// Checks lengths and that every track's joint is in the pose.
    pub fn validate(&self) -> Result<(), AnimationError> {
        crate::check_len("out", self.rest.len(), self.out.len())?;
        match self.clip.max_joint() {
            Some(j) if j as usize >= self.out.len() => Err(AnimationError::JointOutOfRange {
                clip: self.clip.name.clone(),
                joint: j,
                joints: self.out.len(),
            }),
            _ => Ok(()),
        }
    }

    /// Runs the job after [`validate`](Self::validate).
    pub fn run(self) -> Result<(), AnimationError> {
        self.validate()?;
        self.out.copy_from_slice(self.rest);
        let tracks = &self.clip.tracks;
        let t = self.time * self.clip.keys_per_second;
        // A packed clip's tracks all have the first one's key times.
        if let Some(packed) = &self.clip.packed
            && let times = tracks[0].curve.key_times()
            && let Location::Segment(k) = locate_from(times, t, &mut self.cache.shared)
        {
            // As each channel's spline works out its fraction.
            let u = (t - times[k]) / (times[k + 1] - times[k]);
            packed.sample_segment(k, u, self.out);
            return Ok(());
        }
        self.cache.cursors.resize(tracks.len(), Cursor::default());
        let mut slerps = SlerpBatch::default();
        for (track, cursor) in tracks.iter().zip(&mut self.cache.cursors) {
            let joint = track.joint as usize;
            let out = &mut self.out[joint];
            match &track.curve {
                JointCurve::Translation(s) => out.translation = s.at_with(t, cursor),
                JointCurve::Scale(s) => out.scale = s.at_with(t, cursor),
                JointCurve::Rotation(s) => match s.sample_with(t, cursor) {
                    QuatSample::Value(q) => out.rotation = q,
                    QuatSample::Slerp(a, b, u) => slerps.push(joint, a, b, u, self.out),
                },
                JointCurve::CubicRotation(s) => {
                    out.rotation = cubic_rotation(s.at_with(t, cursor));
                }
                JointCurve::EulerRotation { axes, degrees } => {
                    out.rotation = pose_rotation(axes, degrees.at_with(t, cursor));
                }
            }
        }
        slerps.finish(self.out);
        Ok(())
    }
}

/// Up to four rotation channels waiting for their slerp, done together by
/// [`slerp4`] (the same bits as one at a time). A clip has at most one rotation track
/// per joint, so a pending write never lands over a later one.
#[derive(Default)]
struct SlerpBatch {
    joints: [usize; 4],
    a: [Quat; 4],
    b: [Quat; 4],
    u: [f32; 4],
    len: usize,
}

impl SlerpBatch {
    #[inline]
    fn push(&mut self, joint: usize, a: Quat, b: Quat, u: f32, out: &mut [Transform]) {
        let i = self.len;
        (self.joints[i], self.a[i], self.b[i], self.u[i]) = (joint, a, b, u);
        self.len += 1;
        if self.len == 4 {
            let q = slerp4(self.a, self.b, self.u);
            for (j, q) in self.joints.iter().zip(q) {
                out[*j].rotation = q;
            }
            self.len = 0;
        }
    }

    #[inline]
    fn finish(&mut self, out: &mut [Transform]) {
        match self.len {
            0 => {}
            1 => out[self.joints[0]].rotation = slerp(self.a[0], self.b[0], self.u[0]),
            n => {
                // Two or three left: one batch with its empty lanes repeating lane 0
                // costs less than slerps one by one.
                for i in n..4 {
                    (self.a[i], self.b[i], self.u[i]) = (self.a[0], self.b[0], self.u[0]);
                }
                let q = slerp4(self.a, self.b, self.u);
                for (j, q) in self.joints[..n].iter().zip(q) {
                    out[*j].rotation = q;
                }
            }
        }
    }
}

/// One input of a [`BlendingJob`]: a local pose, its weight, and optionally one weight
/// per joint (a mask: 0 leaves a joint to the other layers).
#[derive(Debug, Clone, Copy)]
pub struct BlendLayer<'a> {
    /// The pose, one transform per joint (for an additive layer: the deltas, as
    /// [`additive_delta`] makes them).
    pub pose: &'a [Transform],
    /// The layer's weight (negative and NaN count as 0).
    pub weight: f32,
    /// Per-joint weights multiplying `weight`; empty for 1 everywhere.
    pub joint_weights: &'a [f32],
}

impl<'a> BlendLayer<'a> {
    /// A layer of `pose` at `weight` over every joint.
    pub fn new(pose: &'a [Transform], weight: f32) -> Self {
        Self {
            pose,
            weight,
            joint_weights: &[],
        }
    }

    /// The same layer restricted by per-joint weights.
    pub fn masked(self, joint_weights: &'a [f32]) -> Self {
        Self {
            joint_weights,
            ..self
        }
    }

    /// The layer's effective weight at `joint`.
    #[inline]
    fn weight_at(&self, joint: usize) -> f32 {
        usable_weight(self.weight * self.joint_weights.get(joint).copied().unwrap_or(1.0))
    }
}

/// A blend weight as the jobs use it: negative, NaN and infinite weights count as 0.
#[inline]
fn usable_weight(w: f32) -> f32 {
    if w > 0.0 && w.is_finite() { w } else { 0.0 }
}

/// Mixes local poses, per joint, as ozz-animation's blending job does: normal layers
/// by their weights (translations and scales averaged, rotations summed with each
/// flipped into the accumulated hemisphere, then normalised), the rest pose filling in
/// where their total weight is below `threshold`, then additive layers applied on top
/// (`t + w·Δt`, `r · nlerp(1, Δr, w)`, `s · lerp(1, Δs, w)`). A joint that only one
/// layer weighs (at or above `threshold`) takes that layer's transform exactly.
#[derive(Debug)]
pub struct BlendingJob<'a> {
    /// Normal layers.
    pub layers: &'a [BlendLayer<'a>],
    /// Additive layers (poses of deltas), applied in order after the normal blend.
    pub additive: &'a [BlendLayer<'a>],
    /// The rig's rest pose.
    pub rest: &'a [Transform],
    /// Total weight below which the rest pose fills in (ozz's default is 0.1).
    pub threshold: f32,
    /// Output: the blended local pose.
    pub out: &'a mut [Transform],
}

impl BlendingJob<'_> {
    /// Checks that every pose, mask and the output match the rest pose's length.
    pub fn validate(&self) -> Result<(), AnimationError> {
        let n = self.rest.len();
        crate::check_len("out", n, self.out.len())?;
        for (i, l) in self.layers.iter().chain(self.additive).enumerate() {
            crate::check_len("layer pose", n, l.pose.len())?;
            if !l.joint_weights.is_empty() && l.joint_weights.len() != n {
                return Err(AnimationError::MaskLength {
                    layer: i,
                    got: l.joint_weights.len(),
                    joints: n,
                });
            }
        }
        Ok(())
    }

    /// Runs the job after [`validate`](Self::validate).
    pub fn run(self) -> Result<(), AnimationError> {
        self.validate()?;
        let threshold = if self.threshold.is_finite() {
            self.threshold.max(0.0)
        } else {
            0.0
        };
        if self.additive.is_empty()
            && self.layers.len() <= UNIFORM_LAYERS
            && self.layers.iter().all(|l| l.joint_weights.is_empty())
        {
            self.blend_uniform(threshold);
            return Ok(());
        }
        for j in 0..self.rest.len() {
            let mut blended = blend_joint(self.layers, j, self.rest[j], threshold);
            for layer in self.additive {
                let w = layer.weight_at(j);
                if w > 0.0 {
                    blended = apply_additive(blended, &layer.pose[j], w);
                }
            }
            self.out[j] = blended;
        }
        Ok(())
    }
}

/// The blend of two unmasked layers written over the first one's pose, without a
/// third buffer: what a [`BlendingJob`] of `[base at w_base, other at w_other]` with
/// no additive layers gives, bit for bit. Returns false, with `base` untouched, where
/// that blend needs the rest pose (total weight below `threshold`): the caller runs
/// the job then. A cross-fade's blend, done in the buffer the first clip was sampled
/// into.
pub fn blend_pair_in_place(
    base: &mut [Transform],
    w_base: f32,
    other: &[Transform],
    w_other: f32,
    rest: &[Transform],
    threshold: f32,
) -> Result<bool, AnimationError> {
    let n = rest.len();
    crate::check_len("base", n, base.len())?;
    crate::check_len("other", n, other.len())?;
    let threshold = if threshold.is_finite() {
        threshold.max(0.0)
    } else {
        0.0
    };
    let (wa, wb) = (usable_weight(w_base), usable_weight(w_other));
    let total = wa + wb;
    if !(total >= threshold) || total <= 0.0 {
        return Ok(false);
    }
    match (wa > 0.0, wb > 0.0) {
        // One layer alone: its pose exactly.
        (true, false) => {}
        (false, true) => base.copy_from_slice(other),
        _ => {
            let inv = 1.0 / total;
            for ((a, b), rest) in base.iter_mut().zip(other).zip(rest) {
                let mut sums = BlendSums::first(a, wa);
                sums.add(b, wb);
                *a = sums.normalised(inv, rest.rotation);
            }
        }
    }
    Ok(true)
}

/// Layers the unmasked path of [`BlendingJob`] takes (a cross-fade has two or three).
const UNIFORM_LAYERS: usize = 4;

impl BlendingJob<'_> {
    /// [`blend_joint`] for unmasked layers and no additive ones, where every joint has
    /// the same weights: the per-layer work is done once, not per joint, and every
    /// joint gets the same bits as [`blend_joint`] gives it (the same sums in the same
    /// order).
    fn blend_uniform(self, threshold: f32) {
        let mut poses: [&[Transform]; UNIFORM_LAYERS] = [&[]; UNIFORM_LAYERS];
        let mut weights = [0.0f32; UNIFORM_LAYERS];
        let (mut m, mut total) = (0, 0.0f32);
        for l in self.layers {
            let w = l.weight_at(0);
            if w > 0.0 {
                (poses[m], weights[m]) = (l.pose, w);
                m += 1;
                total += w;
            }
        }
        if m == 1 && total >= threshold {
            self.out.copy_from_slice(poses[0]);
            return;
        }
        let fill = if total < threshold {
            let w = threshold - total;
            total += w;
            Some(w)
        } else {
            None
        };
        if total <= 0.0 {
            self.out.copy_from_slice(self.rest);
            return;
        }
        let inv = 1.0 / total;
        if let (2, None) = (m, fill) {
            // A cross-fade: two poses, nothing to fill.
            let (a, b) = (poses[0], poses[1]);
            let (wa, wb) = (weights[0], weights[1]);
            for (((out, rest), a), b) in self.out.iter_mut().zip(self.rest).zip(a).zip(b) {
                let mut sums = BlendSums::first(a, wa);
                sums.add(b, wb);
                *out = sums.normalised(inv, rest.rotation);
            }
            return;
        }
        let (poses, weights) = (&poses[..m], &weights[..m]);
        for (j, (out, rest)) in self.out.iter_mut().zip(self.rest).enumerate() {
            let mut sums = BlendSums::default();
            for (pose, &w) in poses.iter().zip(weights) {
                sums.add(&pose[j], w);
            }
            if let Some(w) = fill {
                sums.add(rest, w);
            }
            *out = sums.normalised(inv, rest.rotation);
        }
    }
}

/// One joint's weighted sums while blending.
#[derive(Default)]
struct BlendSums {
    translation: Vec3,
    scale: Vec3,
    rotation: Vec4,
}

impl BlendSums {
    /// The sums of `t` alone at weight `w`: what `default()` then `add(t, w)` gives,
    /// bit for bit (nothing accumulated yet, so no hemisphere to flip into).
    #[inline]
    fn first(t: &Transform, w: f32) -> Self {
        Self {
            translation: Vec3::ZERO + t.translation * w,
            scale: Vec3::ZERO + t.scale * w,
            rotation: Vec4::ZERO + Vec4::from(t.rotation) * w,
        }
    }

    /// Adds `t` at weight `w`, its rotation flipped into the hemisphere of what is
    /// accumulated, so opposite signs do not cancel.
    #[inline]
    fn add(&mut self, t: &Transform, w: f32) {
        // Four lanes instead of three scalars: the same IEEE operations per component.
        self.translation += t.translation * w;
        self.scale += t.scale * w;
        let q = Vec4::from(t.rotation);
        self.rotation += if self.rotation.dot(q) < 0.0 { -q } else { q } * w;
    }

    /// The sums divided by the total weight (`inv` is its inverse), the rotation
    /// normalised (`fallback` where the sum has no usable length).
    #[inline]
    fn normalised(self, inv: f32, fallback: Quat) -> Transform {
        let len2 = self.rotation.length_squared();
        Transform {
            translation: self.translation * inv,
            rotation: if len2 > 0.0 && len2.is_finite() {
                Quat::from_vec4(self.rotation / len2.sqrt())
            } else {
                fallback
            },
            scale: self.scale * inv,
        }
    }
}

/// The normal layers' blend at joint `j`.
#[inline]
fn blend_joint(layers: &[BlendLayer], j: usize, rest: Transform, threshold: f32) -> Transform {
    let mut only = None;
    let mut contributors = 0;
    let mut total = 0.0f32;
    let mut sums = BlendSums::default();
    for layer in layers {
        let w = layer.weight_at(j);
        if w > 0.0 {
            contributors += 1;
            only = Some(&layer.pose[j]);
            total += w;
            sums.add(&layer.pose[j], w);
        }
    }
    if contributors == 1
        && total >= threshold
        && let Some(t) = only
    {
        return *t;
    }
    if total < threshold {
        let w = threshold - total;
        total += w;
        sums.add(&rest, w);
    }
    if total <= 0.0 {
        return rest;
    }
    sums.normalised(1.0 / total, rest.rotation)
}

/// `base` with an additive delta applied at weight `w` (in `(0, ∞)`; 1 is the whole
/// delta).
#[inline]
fn apply_additive(base: Transform, delta: &Transform, w: f32) -> Transform {
    // An identity rotation delta (a joint the additive clip leaves as its reference)
    // leaves the rotation's bits alone.
    let rotation = if delta.rotation == Quat::IDENTITY {
        base.rotation
    } else {
        let d = if w == 1.0 {
            delta.rotation
        } else {
            nlerp(Quat::IDENTITY, delta.rotation, w)
        };
        (base.rotation * d).normalize()
    };
    Transform {
        translation: base.translation + delta.translation * w,
        rotation,
        scale: base.scale * (Vec3::ONE + (delta.scale - Vec3::ONE) * w),
    }
}

/// Normalised linear interpolation along the shorter arc.
#[inline]
fn nlerp(a: Quat, b: Quat, t: f32) -> Quat {
    let (va, mut vb) = (Vec4::from(a), Vec4::from(b));
    if va.dot(vb) < 0.0 {
        vb = -vb;
    }
    let v = va + (vb - va) * t;
    let len2 = v.length_squared();
    if len2 > 0.0 {
        Quat::from_vec4(v / len2.sqrt())
    } else {
        a
    }
}

/// The additive deltas that turn `reference` into `pose`, joint by joint: what an
/// additive layer holds (`Δt = t − t_ref`, `Δr = r_ref⁻¹ · r`, `Δs = s / s_ref`; a zero
/// reference scale gives a delta of 1). Applying the delta of a pose to its reference
/// at weight 1 gives the pose back; the delta of the reference itself changes nothing.
pub fn additive_delta(
    pose: &[Transform],
    reference: &[Transform],
    out: &mut [Transform],
) -> Result<(), AnimationError> {
    crate::check_len("reference", pose.len(), reference.len())?;
    crate::check_len("out", pose.len(), out.len())?;
    for ((o, p), r) in out.iter_mut().zip(pose).zip(reference) {
        let s = Vec3::select(r.scale.cmpeq(Vec3::ZERO), Vec3::ONE, p.scale / r.scale);
        // Equal rotations give the identity exactly (the product would be off by a
        // rounding), so a joint at its reference changes nothing at all.
        let rotation = if p.rotation == r.rotation {
            Quat::IDENTITY
        } else {
            (r.rotation.conjugate() * p.rotation).normalize()
        };
        *o = Transform {
            translation: p.translation - r.translation,
            rotation,
            scale: s,
        };
    }
    Ok(())
}
