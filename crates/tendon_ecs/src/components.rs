//! The components of Tendon's pipeline. Each wraps `tendon_core` data; systems move it
//! between the world and the algorithms.

use std::sync::Arc;

use bevy_ecs::prelude::*;
use bevy_ecs::world::EntityWorldMut;
use bevy_transform::components::Transform;
use glam::{Affine3A, Quat, Vec3, Vec4};
use tendon_core::collide::{CollideError, DeformableCollider, StaticCollider};
use tendon_core::particles::ParticleSystem;
use tendon_core::skeleton::{IkReport, IkWorkspace, LmOptions};
use tendon_core::skin::PackedInfluences;
use tendon_core::spline::{BakedTracks, Cursor, QuatSpline, Spline, StepSpline};

/// Per-vertex joint influences of a skinned mesh (1 to 8 per vertex).
pub type SkinWeights = PackedInfluences;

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
    /// The Euler pose, in degrees, of bone `n` of the target's [`Skeleton`] (Vector).
    BonePose(u32),
    /// The target skeleton's `base_offset` (Vector).
    BaseOffset,
    /// The target [`IkHandle`]'s `enabled` (Flag). Its target is the entity's position:
    /// animate that with [`TrackTarget::Translation`].
    IkEnabled,
    /// The target [`Emitter`]'s spawn rate, particles per second (Scalar).
    EmitterRate,
    /// The target emitter's initial speed (Scalar).
    EmitterSpeed,
    /// Morph weight `n` in the target's [`MorphWeights`] (Scalar).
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
    /// Seconds of [`Clock`](crate::Clock) time.
    #[default]
    Seconds,
    /// Frames at the clock's `frame_rate` (Scotty3D's animator).
    Frames,
}

impl KeyUnit {
    /// The clock's time in this unit.
    pub fn now(self, clock: &crate::Clock) -> f32 {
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
    /// ([`ActiveClip`](crate::ActiveClip)). `None` plays always.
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

/// A skeleton's clips, on the skeleton's entity: each plays while
/// [`ActiveClip`](crate::ActiveClip) selects it.
#[derive(Component, Debug, Clone, Default)]
pub struct SkeletonClips(pub Vec<SkeletonClip>);

/// Every bone's Euler pose for one skeleton, baked together for fast playback: the
/// per-character form of [`TrackTarget::BonePose`] tracks.
#[derive(Debug, Clone)]
pub struct SkeletonClip {
    /// Clip name (matched against [`ActiveClip`](crate::ActiveClip); `None` plays always).
    pub clip: Option<String>,
    /// Bone `bones[i]` is driven by track `i`.
    pub bones: Vec<u32>,
    /// One Vector track (degrees) per entry of `bones`.
    pub poses: BakedTracks<Vec3>,
    /// Unit of the key times.
    pub keys: KeyUnit,
    /// Clip time = clock time - `start`, wrapped into `[0, length)` when `looping`.
    pub start: f32,
    /// Length of the clip in its key unit (for looping).
    pub length: f32,
    /// Whether the clip repeats.
    pub looping: bool,
    pub(crate) cursors: Vec<Cursor>,
    pub(crate) scratch: Vec<Vec3>,
    /// The splines `poses` was baked from (what an [`Animator`](crate::Animator) on the
    /// skeleton plays, exactly).
    pub(crate) source: Vec<Spline<Vec3>>,
}

impl SkeletonClip {
    /// A clip from one Euler-pose spline per listed bone.
    pub fn new(bones: Vec<u32>, poses: &[Spline<Vec3>], length: f32, looping: bool) -> Self {
        let n = bones.len().min(poses.len());
        Self {
            clip: None,
            bones: bones[..n].to_vec(),
            poses: BakedTracks::new(&poses[..n]),
            keys: KeyUnit::Seconds,
            start: 0.0,
            length,
            looping,
            cursors: vec![Cursor::default(); n],
            scratch: vec![Vec3::ZERO; n],
            source: poses[..n].to_vec(),
        }
    }

    /// The Euler-pose spline (degrees) of each bone in `bones`, as given to
    /// [`SkeletonClip::new`].
    pub fn splines(&self) -> &[Spline<Vec3>] {
        &self.source
    }
}

/// A Scotty3D skeleton: the bone model (bones with extents, rolls and Euler pose
/// angles, the base and its offset; handles are rebuilt each tick from the [`IkHandle`]
/// entities that point at it), with joint names for output.
///
/// It is a character like any other: its entity also holds a
/// [`Character`](crate::Character) whose rig is the bone model's
/// [`joint_rig`](tendon_core::skeleton::BoneRig::joint_rig) (kept in step with the bones'
/// parents and names), a [`CharacterPose`](crate::CharacterPose) that the Animate set
/// fills from the bones' current pose, and a [`CharacterSkin`](crate::CharacterSkin) of
/// every bone with the inverse of its bind transform. Given an
/// [`Animator`](crate::Animator) ([`play_skeleton_clips`](crate::play_skeleton_clips)),
/// it plays its clips through the animation player instead, and the blended pose is
/// written back into the bones. FK, IK's write-back, skinning,
/// [`Joint`] followers, snapshots and export then all read one pose of one skeleton
/// model, whichever file it came from.
#[derive(Component, Debug, Clone, Default)]
#[require(
    crate::Character,
    crate::CharacterPose,
    crate::CharacterSkin,
    Transform
)]
pub struct Skeleton {
    /// The bones and base.
    pub rig: tendon_core::skeleton::BoneRig,
    /// One name per bone (missing names print as `bone<i>`).
    pub names: Vec<String>,
}

/// An entity that follows joint `joint` of `character` (to attach a sword, a camera, a
/// sound; a Scotty3D [`Skeleton`] is a character whose joints are its bones): after IK,
/// its `Transform` and `GlobalTransform` become that joint's world transform. Give it
/// no parent, since the transform it gets is already world space.
#[derive(Component, Debug, Clone, Copy, PartialEq, Eq)]
#[require(Transform)]
pub struct Joint {
    /// The character (or skeleton) entity.
    pub character: Entity,
    /// The joint (bone) followed, an index into the character's rig.
    pub joint: u32,
}

/// How a skeleton's IK handles are solved each tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IkMethod {
    /// Levenberg-Marquardt on all handles at once (the fast default).
    LevenbergMarquardt(LmOptions),
    /// Scotty3D's gradient descent with backtracking, this many steps per tick.
    GradientDescent(u32),
}

/// Puts a skeleton under IK; also reports the last solve.
///
/// Each tick IK starts from the animated pose (the [`Skeleton`]'s bones as the Animate
/// set left them) and writes its result to the entity's
/// [`CharacterPose`](crate::CharacterPose) and [`IkSolver::solved`]
/// only, so a pose depends on the time alone, not on the ticks before it.
#[derive(Component, Debug, Clone)]
pub struct IkSolver {
    /// The solver.
    pub method: IkMethod,
    /// What the last solve did: why it stopped, its iterations, and the largest distance
    /// of an enabled handle's tip from its target (`report.max_residual`).
    pub report: IkReport,
    /// The skeleton as solved this tick (bones with IK's pose, and the handles).
    pub solved: tendon_core::skeleton::BoneRig,
    pub(crate) workspace: IkWorkspace,
}

impl Default for IkSolver {
    fn default() -> Self {
        Self {
            method: IkMethod::LevenbergMarquardt(LmOptions::default()),
            report: IkReport::default(),
            solved: Default::default(),
            workspace: IkWorkspace::default(),
        }
    }
}

/// An IK handle: pulls the tip of `bone` of `skeleton` toward this entity's world
/// position while `enabled`.
#[derive(Component, Debug, Clone, Copy, PartialEq)]
#[require(Transform)]
pub struct IkHandle {
    /// The skeleton entity (with [`Skeleton`] and [`IkSolver`]).
    pub skeleton: Entity,
    /// The bone whose tip is pulled.
    pub bone: u32,
    /// Disabled handles pull nothing.
    pub enabled: bool,
}

/// A mesh skinned to a skeleton entity; the Skin set writes world-space `positions`
/// and `normals` from the bind data. The bind data is in the skeleton's space and
/// immutable, behind `Arc`s: every instance of one mesh (a file's nodes drawing it, a
/// [`CharacterTemplate`](crate::load::CharacterTemplate)'s characters) shares one copy,
/// and only its skinned outputs are its own. An edit replaces an `Arc` (new weights,
/// say) rather than changing what other instances read.
#[derive(Component, Debug, Clone)]
pub struct SkinnedMesh {
    /// The skeleton entity: one with a [`CharacterSkin`](crate::CharacterSkin) (a
    /// Scotty3D [`Skeleton`] has one, naming its bones), or with a [`JointSkin`], or any
    /// entity with a transform (the mesh then follows it rigidly through joint 0).
    pub skeleton: Entity,
    /// Influences per vertex (indices are bones of the skeleton).
    pub weights: Arc<SkinWeights>,
    /// Bind positions.
    pub bind_positions: Arc<[Vec3]>,
    /// Bind normals.
    pub bind_normals: Arc<[Vec3]>,
    /// Triangles.
    pub indices: Arc<[u32]>,
    /// Skinned positions, world space.
    pub positions: Vec<Vec3>,
    /// Skinned unit normals, world space.
    pub normals: Vec<Vec3>,
    pub(crate) palette: Vec<Affine3A>,
}

impl SkinnedMesh {
    /// A mesh before its first skin: outputs start at the bind pose. Give it `Arc`s to
    /// share bind data with other instances, or `Vec`s for a mesh of its own.
    pub fn new(
        skeleton: Entity,
        weights: impl Into<Arc<SkinWeights>>,
        bind_positions: impl Into<Arc<[Vec3]>>,
        bind_normals: impl Into<Arc<[Vec3]>>,
        indices: impl Into<Arc<[u32]>>,
    ) -> Self {
        let (bind_positions, bind_normals) = (bind_positions.into(), bind_normals.into());
        Self {
            skeleton,
            weights: weights.into(),
            positions: bind_positions.to_vec(),
            normals: bind_normals.to_vec(),
            bind_positions,
            bind_normals,
            indices: indices.into(),
            palette: Vec::new(),
        }
    }
}

impl SkinnedMesh {
    /// The world-space palette (`world · model_j · inverse_bind_j` per joint) of the last skin, for
    /// skinning on a GPU.
    pub fn palette(&self) -> &[Affine3A] {
        &self.palette
    }
}

/// Where the Skin set deforms meshes (a resource; [`SkinTarget::Cpu`] when absent).
#[derive(Resource, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SkinTarget {
    /// Skinned positions and normals are written to every [`SkinnedMesh`].
    #[default]
    Cpu,
    /// Only palettes are computed; a renderer skins in its vertex shader. Meshes with a
    /// [`Collider::Skinned`] are still skinned on the CPU (particles hit them), the rest
    /// keep stale `positions` and `normals`.
    Gpu,
}

/// The joints of a skin whose joints are entities (glTF): a [`SkinnedMesh`] whose
/// `skeleton` is this entity gets the palette `world(joint) · inverse_bind`.
#[derive(Component, Debug, Clone, Default)]
pub struct JointSkin {
    /// The joint entities.
    pub joints: Vec<Entity>,
    /// Their names (for output).
    pub names: Vec<String>,
    /// One inverse bind matrix per joint.
    pub inverse_bind: Vec<Affine3A>,
}

/// A node's morph weights (animated by [`TrackTarget::MorphWeight`] tracks). A non-finite
/// weight counts as zero.
#[derive(Component, Debug, Clone, Default, PartialEq)]
pub struct MorphWeights(pub Vec<f32>);

/// Morph targets of a [`SkinnedMesh`], blended into its bind data before skinning with
/// the [`MorphWeights`] of entity `weights`. The deltas are immutable behind `Arc`s,
/// shared by every instance of the mesh, like its bind data.
#[derive(Component, Debug, Clone)]
pub struct MorphTargets {
    /// The entity whose weights apply.
    pub weights: Entity,
    /// Position deltas per target (empty for a target without them).
    pub positions: Arc<[Vec<Vec3>]>,
    /// Normal deltas per target (empty for a target without them).
    pub normals: Arc<[Vec<Vec3>]>,
    /// Tangent deltas per target (`xyz`; empty for a target without them, and for all
    /// targets of a mesh without tangents). The renderer adds them to its
    /// [`Surface`]'s tangents before skinning those.
    pub tangents: Arc<[Vec<Vec3>]>,
    pub(crate) scratch: (Vec<Vec3>, Vec<Vec3>),
}

impl MorphTargets {
    /// Targets blended with the weights of entity `weights` (`Arc`s to share them with
    /// other instances, `Vec`s for targets of its own).
    pub fn new(
        weights: Entity,
        positions: impl Into<Arc<[Vec<Vec3>]>>,
        normals: impl Into<Arc<[Vec<Vec3>]>>,
    ) -> Self {
        Self {
            weights,
            positions: positions.into(),
            normals: normals.into(),
            tangents: Arc::from(Vec::new()),
            scratch: Default::default(),
        }
    }

    /// The same targets with tangent deltas (one list per target).
    pub fn with_tangents(mut self, tangents: impl Into<Arc<[Vec<Vec3>]>>) -> Self {
        self.tangents = tangents.into();
        self
    }
}

/// A rigid mesh, local to its entity's transform (floors, walls, props).
#[derive(Component, Debug, Clone, Default)]
#[require(Transform)]
pub struct RigidMesh {
    /// Positions.
    pub positions: Vec<Vec3>,
    /// Unit normals (may be empty).
    pub normals: Vec<Vec3>,
    /// Triangles.
    pub indices: Vec<u32>,
}

/// One particle (position, velocity, seconds left). Particles live in their [`Emitter`]
/// as one contiguous array rather than as entities, so a step touches no entity storage.
pub use tendon_core::particles::Particle;

/// A particle emitter at its entity's transform (particles start at its origin and fly
/// around its +y axis) with its live particles.
#[derive(Component, Debug, Clone)]
#[require(Transform)]
pub struct Emitter {
    /// The emitter and its particles, world space.
    pub system: ParticleSystem,
}

/// The colour a mesh or an emitter's particles are drawn with, linear RGBA: a glTF
/// primitive's material base colour factor, times the mean colour of its base colour
/// texture (the renderer does not sample textures yet), or a js3d instance's constant
/// albedo. Those without one take the renderer's style colour.
#[derive(Component, Debug, Clone, Copy, PartialEq)]
pub struct MeshColor(pub [f32; 4]);

impl MeshColor {
    /// The colour of each of `asset`'s materials, in order: a texture's mean is taken
    /// once per material, however many primitives share it.
    pub fn of_materials(asset: &tendon_io::gltf::Asset) -> Vec<Self> {
        asset
            .materials
            .iter()
            .map(|m| {
                let texture = m
                    .base_color_texture
                    .and_then(|t| asset.images.get(t.image)?.as_ref())
                    .map_or([1.0; 4], tendon_io::gltf::Image::mean_linear);
                Self(std::array::from_fn(|c| m.base_color[c] * texture[c]))
            })
            .collect()
    }
}

/// How a mesh's surface looks beyond its [`MeshColor`]: its glTF material and the
/// images the material reads (shared by every mesh and instance of one file), and the
/// mesh's texture coordinates, tangents and vertex colours, one per vertex (shared by the
/// instances of one mesh; empty when the file has none). A renderer uploads each image
/// once however many meshes use it.
#[derive(Component, Debug, Clone)]
pub struct Surface {
    /// The material.
    pub material: std::sync::Arc<tendon_io::gltf::Material>,
    /// The file's images, as the material's texture references index them (`None`
    /// for one that could not be decoded: its factor alone applies).
    pub images: std::sync::Arc<[Option<tendon_io::gltf::Image>]>,
    /// TEXCOORD_0 per vertex.
    pub uvs: std::sync::Arc<[glam::Vec2]>,
    /// Bind-pose tangents per vertex, the bitangent's sign in `w` (empty without a
    /// normal map; see [`Primitive::tangents`](tendon_io::gltf::Primitive::tangents)).
    /// A renderer carries them as it carries the normals: skinned, or by the mesh's
    /// transform.
    pub tangents: std::sync::Arc<[glam::Vec4]>,
    /// COLOR_0 per vertex, linear RGBA.
    pub colors: std::sync::Arc<[[f32; 4]]>,
}

impl Surface {
    /// The surface of every primitive of `asset` that has a material, per mesh and
    /// primitive (`None` without one): materials and images shared between them.
    pub fn of_primitives(asset: &tendon_io::gltf::Asset) -> Vec<Vec<Option<Self>>> {
        use std::sync::Arc;
        let images: Arc<[Option<tendon_io::gltf::Image>]> = asset.images.clone().into();
        let materials: Vec<Arc<tendon_io::gltf::Material>> =
            asset.materials.iter().cloned().map(Arc::new).collect();
        asset
            .meshes
            .iter()
            .map(|m| {
                m.primitives
                    .iter()
                    .map(|p| {
                        Some(Self {
                            material: materials.get(p.material?)?.clone(),
                            images: images.clone(),
                            uvs: p.uvs.clone().into(),
                            tangents: p.tangents.clone().into(),
                            colors: p.colors.clone().into(),
                        })
                    })
                    .collect()
            })
            .collect()
    }
}

/// What a loaded file may make the runtime create (the defaults when the world has no
/// such resource): each limit refused at load with the limit's name.
#[derive(bevy_ecs::prelude::Resource, Debug, Clone, Copy, PartialEq, Eq)]
pub struct LoadLimits {
    /// Given to every emitter a loader spawns.
    pub particles: tendon_core::particles::ParticleLimits,
    /// Mesh vertices (morph targets' included) after instancing: every node that draws
    /// a mesh gets its own skinned output (positions and normals, 24 bytes a vertex)
    /// and its own morph targets, while the bind data is shared between them. 10
    /// million by default, about 250 MB of output.
    pub max_vertices: usize,
}

impl LoadLimits {
    /// The world's limits, or the defaults when it has none.
    pub fn of(world: &bevy_ecs::world::World) -> Self {
        world.get_resource::<Self>().copied().unwrap_or_default()
    }
}

impl Default for LoadLimits {
    fn default() -> Self {
        Self {
            particles: Default::default(),
            max_vertices: 10_000_000,
        }
    }
}

/// Geometry that particles bounce off.
#[derive(Component)]
pub enum Collider {
    /// World-space triangles that never move (a compressed wide BVH).
    Fixed(StaticCollider),
    /// Triangles local to the entity, following its transform every tick (refitted);
    /// particles it sweeps are pushed along ([`ParticleSystem::carry`](tendon_core::particles::ParticleSystem::carry)).
    Moving {
        /// Local positions.
        local: Vec<Vec3>,
        /// The refitted BVH over the world positions.
        bvh: DeformableCollider,
        /// World positions this tick.
        world: Vec<Vec3>,
        /// The triangles in the entity's own space, where its motion is a particle's.
        still: Box<StaticCollider>,
        /// Its transform when particles last stepped (`None` before the first step).
        simulated_at: Option<Affine3A>,
        /// Its transform now.
        at: Affine3A,
    },
    /// The entity's own [`SkinnedMesh`], refitted to its skinned positions every tick
    /// (built at the first skin).
    Skinned(Option<DeformableCollider>),
}

impl Collider {
    /// A collider that never moves, from world-space triangles.
    pub fn fixed(positions: &[Vec3], indices: &[u32]) -> Result<Self, CollideError> {
        StaticCollider::new(positions, indices).map(Collider::Fixed)
    }

    /// A rigid collider following its entity, from entity-local triangles.
    pub fn moving(positions: &[Vec3], indices: &[u32]) -> Result<Self, CollideError> {
        Ok(Collider::Moving {
            bvh: DeformableCollider::new(positions, indices)?,
            still: Box::new(StaticCollider::new(positions, indices)?),
            local: positions.to_vec(),
            world: positions.to_vec(),
            simulated_at: None,
            at: Affine3A::IDENTITY,
        })
    }

    /// The entity's skinned mesh, deforming with it.
    pub fn skinned() -> Self {
        Collider::Skinned(None)
    }
}
