//! Clips: every animated channel of one animation, ordered by joint, and (where every
//! track keys the same times linearly, as baked exports do) the same keys packed by key
//! frame for sampling all tracks at once.

use glam::{Mat4, Quat, Vec3, Vec4};

use crate::skeleton::Transform;
use crate::spline::{
    Interpolation, QuatInterpolation, QuatSpline, Spline, slerp_exact, slerp_lanes,
};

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
/// [`SamplingCache`](crate::animation::SamplingCache) each.
#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    pub(super) name: String,
    pub(super) duration: f32,
    pub(super) keys_per_second: f32,
    pub(super) tracks: Vec<JointTrack>,
    /// The tracks again, laid out for sampling all at once, where they allow it.
    pub(super) packed: Option<PackedKeys>,
}

/// A clip's channels laid out to be sampled together, for a clip whose channels are
/// all keyed at the same times and interpolate linearly (slerp for rotations): what
/// exporters write for baked animations, glTF's LINEAR. The time is located once for
/// every channel, and rotations come in groups of four channels with each key's
/// components in lanes, so that a group's four slerps ([`slerp_lanes`]) load their
/// keys as they are. Samples have the same bits as the tracks' own.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct PackedKeys {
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
pub(super) enum VectorPart {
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
    pub(super) fn sample_segment(&self, k: usize, u: f32, out: &mut [Transform]) {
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
