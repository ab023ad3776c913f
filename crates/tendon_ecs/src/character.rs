//! Characters: one entity per animated skeleton, playing its own clips through an
//! [`Animator`] (tendon_core's [`AnimationPlayer`]), posed by one FK job over its joint
//! rig. No joint entities and no per-joint transform propagation on the hot path;
//! [`Joint`](crate::Joint) entities follow joints where game code wants them (a sword in
//! a hand). Clips, rig and markers are shared between instances through an `Arc`.
//!
//! A Scotty3D [`Skeleton`](crate::Skeleton) is a character too: its bone model is the
//! source of its local pose ([`pose_skeletons`]), and from there on FK, IK's write-back,
//! skinning and joint followers are the same code for both. With an [`Animator`]
//! ([`play_skeleton_clips`]) the direction turns round: its clips become player clips,
//! the player poses it, and the pose is written back into the bones.

use std::sync::Arc;

use bevy_ecs::prelude::*;
use bevy_transform::components::{GlobalTransform, Transform};
use glam::{Affine3A, Quat};
use rayon::prelude::*;
use tendon_core::animation::{
    AnimationPlayer, Clip, Crossing, FadeCurve, JointCurve, JointTrack, LoopMode, Marker,
    PoseScratch, RootMotion,
};
use tendon_core::skeleton::{
    JointRig, LocalToModelJob, NO_PARENT, Transform as Local, pose_angles,
};
use tendon_core::spline::Spline;

use crate::{
    Channel, Clock, Joint, KeyUnit, Skeleton, SkeletonClips, SplineTrack, TrackTarget, Warnings,
};

/// What every instance of a character shares: its rig, clips and markers.
#[derive(Debug, Clone, Default)]
pub struct CharacterAsset {
    /// The joints, parents first, with their rest pose.
    pub rig: JointRig,
    /// The clips, in the order an [`AnimationPlayer`] names them.
    pub clips: Vec<Arc<Clip>>,
    /// Per clip, its named markers.
    pub markers: Vec<Vec<Marker>>,
}

impl CharacterAsset {
    /// The clip named `name` (or with that index, as text).
    pub fn clip(&self, name: &str) -> Option<usize> {
        self.clips
            .iter()
            .position(|c| c.name() == name)
            .or_else(|| name.parse().ok().filter(|&i| i < self.clips.len()))
    }
}

/// A character's shared asset. With an [`Animator`] it animates; with a
/// [`CharacterPose`] its pose is computed every tick.
#[derive(Component, Debug, Clone, Default)]
#[require(CharacterPose, Transform)]
pub struct Character(pub Arc<CharacterAsset>);

/// Plays a character's clips: its own time, speed, cross-fades, layers and root motion.
/// The Animate set advances it by the clock's step (so a paused clock pauses it too)
/// and samples its pose.
#[derive(Component, Debug, Clone, Default)]
pub struct Animator(pub AnimationPlayer);

/// A character whose base clips follow the world's [`Clock`] instead of their own time
/// (what a file's scene does: its pose then depends on the clock's time alone, so a
/// scrub, a bake or `tendon sample --time` sees it). The clock's loop range loops the
/// clip; without one the clip holds its ends.
#[derive(Component, Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FollowClock;

/// How a clock-following character's base clips are weighted over clock time (what
/// `tendon sample --blend` and `--fade-to` set up): fixed weights, or a cross-fade from
/// one clip to another starting at an elapsed time. Each clip loops on its own length,
/// so the clock should not loop (give it no loop range).
#[derive(Component, Debug, Clone, PartialEq)]
pub enum ClockBlend {
    /// These clips at these weights, all the time.
    Fixed(Vec<(usize, f32)>),
    /// `from` alone until elapsed time `at`, then a fade to `to` over `seconds`.
    Fade {
        /// The clip before.
        from: usize,
        /// The clip after.
        to: usize,
        /// Elapsed clock seconds at which the fade starts.
        at: f32,
        /// How long it takes.
        seconds: f32,
        /// Its shape.
        curve: FadeCurve,
    },
}

impl ClockBlend {
    /// The weights at elapsed clock time `elapsed`.
    pub fn weights(&self, elapsed: f64) -> Vec<(usize, f32)> {
        match self {
            ClockBlend::Fixed(w) => w.clone(),
            ClockBlend::Fade {
                from,
                to,
                at,
                seconds,
                curve,
            } => {
                let s = if *seconds > 0.0 {
                    curve.at(((elapsed - f64::from(*at)) / f64::from(*seconds)) as f32)
                } else if elapsed >= f64::from(*at) {
                    1.0
                } else {
                    0.0
                };
                if s <= 0.0 {
                    vec![(*from, 1.0)]
                } else if s >= 1.0 {
                    vec![(*to, 1.0)]
                } else {
                    vec![(*from, 1.0 - s), (*to, s)]
                }
            }
        }
    }
}

/// A character's pose this tick: local transforms (what the player sampled and
/// blended; edit them after Animate to pose by hand) and model-space transforms (after
/// FK).
#[derive(Component, Debug, Clone, Default)]
pub struct CharacterPose {
    /// Local transform per joint.
    pub local: Vec<Local>,
    /// Joint-to-character transform per joint.
    pub model: Vec<Affine3A>,
    /// The character entity's world transform this tick.
    pub world: Affine3A,
    locals: Vec<Affine3A>,
}

impl CharacterPose {
    /// Joint `j`'s world transform.
    pub fn joint_world(&self, j: usize) -> Option<Affine3A> {
        self.model.get(j).map(|m| self.world * *m)
    }

    /// FK: the model-space pose of `rig` from the local pose (one [`LocalToModelJob`];
    /// a local pose of another length starts again from the rest pose), placed at
    /// `world`. What the FK set runs for every character, and IK after its solve.
    pub fn run_fk(&mut self, rig: &JointRig, world: Affine3A) {
        let n = rig.len();
        if self.local.len() != n {
            self.local.clone_from(&rig.rest);
        }
        self.locals.resize(n, Affine3A::IDENTITY);
        self.model.resize(n, Affine3A::IDENTITY);
        for (l, t) in self.locals.iter_mut().zip(&self.local) {
            *l = t.to_affine();
        }
        // A rig that fails validation keeps its last model pose.
        let _ = LocalToModelJob {
            parents: &rig.parents,
            locals: &self.locals,
            root: Affine3A::IDENTITY,
            models: &mut self.model,
        }
        .run();
        self.world = world;
    }
}

/// The skin of a mesh on a character: a [`SkinnedMesh`](crate::SkinnedMesh) whose
/// `skeleton` is this entity gets the palette `world(character) · model(joint) ·
/// inverse_bind` for each of `joints` (rig joint indices).
#[derive(Component, Debug, Clone, Default)]
pub struct CharacterSkin {
    /// The character entity.
    pub character: Option<Entity>,
    /// The rig joint of each skin joint.
    pub joints: Vec<u32>,
    /// One inverse bind matrix per skin joint.
    pub inverse_bind: Vec<Affine3A>,
}

/// A marker of a clip crossed by a character's animator: once per crossing, in the
/// order crossed within a tick, characters in entity order.
#[derive(Message, Debug, Clone, PartialEq)]
pub struct AnimationEvent {
    /// The character.
    pub entity: Entity,
    /// The clip's name.
    pub clip: String,
    /// The marker's name.
    pub marker: String,
    /// The marker's time in the clip, seconds.
    pub time: f32,
}

thread_local! {
    /// The blend buffers of every character a worker thread poses: one set, kept hot.
    static POSE_SCRATCH: std::cell::RefCell<PoseScratch> = Default::default();
}

/// Animate: every animator advances by the clock's step and samples its character's
/// local pose, characters in parallel; root motion moves the character's `Transform`;
/// crossed markers become [`AnimationEvent`]s.
#[allow(clippy::type_complexity)]
pub fn animate_characters(
    clock: Res<Clock>,
    mut characters: Query<(
        Entity,
        &Character,
        &mut Animator,
        &mut CharacterPose,
        &mut Transform,
        Has<FollowClock>,
        Option<&ClockBlend>,
    )>,
    mut events: MessageWriter<AnimationEvent>,
    mut warnings: ResMut<Warnings>,
) {
    let dt = clock.delta;
    let mut items: Vec<_> = characters.iter_mut().collect();
    let results: Vec<(Entity, Vec<AnimationEvent>, bool)> = items
        .par_iter_mut()
        .map(|(e, c, animator, pose, transform, follows, blend)| {
            let asset = &*c.0;
            let player = &mut animator.0;
            if *follows && let Some(b) = blend {
                player.set_blend(&b.weights(clock.elapsed));
            }
            // Blended clips loop each on its own length (the clock then runs on).
            let mode = if clock.loop_range.is_some() || blend.is_some() {
                LoopMode::Loop
            } else {
                LoopMode::Once
            };
            // Following the clock: cross what this tick's clock step crossed, then sit
            // exactly on the clock's time.
            let (dt, speed) = if *follows {
                let step = if clock.speed < 0.0 { -dt } else { dt };
                player.set_time(clock.time - f64::from(step), mode, &asset.clips);
                (dt, if clock.speed < 0.0 { -1.0 } else { 1.0 })
            } else {
                (dt, player.speed)
            };
            let own_speed = std::mem::replace(&mut player.speed, speed);
            let name = |x: &Crossing| {
                asset
                    .clips
                    .get(x.clip)
                    .map_or_else(String::new, |c| c.name().to_owned())
            };
            let crossed: Vec<AnimationEvent> = player
                .advance(dt, &asset.clips, &asset.markers)
                .iter()
                .map(|x| AnimationEvent {
                    entity: *e,
                    clip: name(x),
                    marker: x.name.clone(),
                    time: x.time,
                })
                .collect();
            player.speed = own_speed;
            if *follows {
                player.set_time(clock.time, mode, &asset.clips);
            }
            let n = asset.rig.len();
            pose.local.resize(n, Local::IDENTITY);
            let ok = POSE_SCRATCH.with_borrow_mut(|scratch| {
                player
                    .pose_with(&asset.clips, &asset.rig.rest, &mut pose.local, scratch)
                    .is_ok()
            });
            let d = player.root_delta;
            if d.translation != glam::Vec3::ZERO || d.turn != 0.0 {
                let t = &mut **transform;
                t.translation += t.rotation * (t.scale * d.translation);
                let up = player.root_motion.map_or(glam::Vec3::Y, |r| r.up);
                t.rotation = (t.rotation * Quat::from_axis_angle(up, d.turn)).normalize();
            }
            (*e, crossed, ok)
        })
        .collect();
    for (e, crossed, ok) in results {
        if !ok {
            warnings.once(e, "character's clips do not fit its rig");
        }
        events.write_batch(crossed);
    }
}

/// Where a playing Scotty3D skeleton's clips come from: its [`SkeletonClips`] (each
/// one clip, by its name) and the [`SplineTrack`]s that pose its bones or its base
/// offset (one clip per clip name, `animation` for tracks that name none), in that
/// order. The clips play the source splines themselves (not the baked playback
/// curves), keyed in the tracks' unit at `frame_rate`.
///
/// A translation track of the skeleton's own entity (a character walked by a track)
/// becomes its clip's root motion ([`root_motion_root`]) unless the entity also has a
/// rotation, scale or base-offset track: the roots' translation moves by the track's
/// displacement
/// from its first key, taken into the skeleton's axes by `frame` (its transform's
/// rotation and scale), so the animator moves the character as the track did, and a
/// fade to a clip without it brings him to a stop.
pub fn skeleton_clips<'a>(
    skeleton: &Skeleton,
    clips: Option<&SkeletonClips>,
    tracks: impl IntoIterator<Item = &'a SplineTrack>,
    frame_rate: f32,
    frame: &Transform,
) -> Vec<Arc<Clip>> {
    let bones = &skeleton.rig;
    let rate = |unit: KeyUnit| unit.from_seconds(1.0, frame_rate);
    let mut out: Vec<Arc<Clip>> = clips
        .into_iter()
        .flat_map(|c| &c.0)
        .map(|c| {
            let poses: Vec<(u32, &Spline<glam::Vec3>)> =
                c.bones.iter().copied().zip(c.splines()).collect();
            let name = c.clip.as_deref().unwrap_or(UNNAMED_CLIP);
            let clip = bones.euler_clip(name, &poses, None, rate(c.keys));
            Arc::new(clip.with_duration(c.keys.to_seconds(c.length, frame_rate)))
        })
        .collect();
    // Tracks grouped by clip name and key unit, in the order first met.
    type Group<'t> = (
        &'t str,
        KeyUnit,
        Vec<(u32, &'t Spline<glam::Vec3>)>,
        Option<&'t Spline<glam::Vec3>>,
    );
    let mut groups: Vec<Group<'a>> = Vec::new();
    let tracks: Vec<&'a SplineTrack> = tracks.into_iter().collect();
    let walks_by_root = walks_by_root_motion(skeleton, tracks.iter().copied());
    let mut walks: Vec<(&'a str, KeyUnit, &'a Spline<glam::Vec3>)> = Vec::new();
    for t in tracks {
        let Channel::Vector(spline) = &t.channel else {
            continue;
        };
        let name = t.clip.as_deref().unwrap_or(UNNAMED_CLIP);
        match t.target {
            TrackTarget::Translation => {
                walks.push((name, t.keys, spline));
                continue;
            }
            TrackTarget::Scale => continue,
            _ => {}
        }
        let i = match groups.iter().position(|g| g.0 == name && g.1 == t.keys) {
            Some(i) => i,
            None => {
                groups.push((name, t.keys, Vec::new(), None));
                groups.len() - 1
            }
        };
        match t.target {
            TrackTarget::BonePose(b) => groups[i].2.push((b, spline)),
            TrackTarget::BaseOffset => groups[i].3 = Some(spline),
            _ => {}
        }
    }
    out.extend(groups.into_iter().map(|(name, unit, poses, offset)| {
        Arc::new(bones.euler_clip(name, &poses, offset, rate(unit)))
    }));
    if !walks_by_root {
        return out;
    }
    let roots: Vec<u32> = (0..bones.bones.len())
        .filter(|&b| bones.parent_of(b).is_none())
        .map(|b| b as u32)
        .collect();
    let to_skeleton = glam::Mat3::from_quat(frame.rotation.inverse());
    let inv_scale = frame.scale.recip();
    for (name, unit, spline) in walks {
        let Some(&first) = spline.knots().values().first() else {
            continue;
        };
        let i = out
            .iter()
            .position(|c| c.name() == name)
            .unwrap_or_else(|| {
                out.push(Arc::new(
                    Clip::new(name, Vec::new()).with_key_rate(rate(unit)),
                ));
                out.len() - 1
            });
        let clip = &out[i];
        let local = |d: glam::Vec3| to_skeleton * d * inv_scale;
        let Ok(moved) = spline.mapped(
            clip.keys_per_second() / rate(unit),
            |v| bones.base + local(v - first),
            local,
        ) else {
            continue;
        };
        // On every root, as a base offset is.
        let mut tracks = clip.tracks().to_vec();
        tracks.extend(roots.iter().map(|&joint| JointTrack {
            joint,
            curve: JointCurve::Translation(moved.clone()),
        }));
        let duration = clip.duration().max(moved_end(spline, rate(unit)));
        out[i] = Arc::new(
            Clip::new(name, tracks)
                .with_key_rate(clip.keys_per_second())
                .with_duration(duration),
        );
    }
    out
}

/// The seconds a spline keyed at `keys_per_second` runs to its last key.
fn moved_end(spline: &Spline<glam::Vec3>, keys_per_second: f32) -> f32 {
    spline
        .knots()
        .times()
        .last()
        .map_or(0.0, |&t| t / keys_per_second)
}

/// The joint whose root motion moves a played skeleton whose own entity has
/// translation tracks: its first root. (Every root of the bone model sits at the base
/// plus its offset, so [`pose_skeletons`] puts the others where this one is.) `None`
/// for a skeleton without bones.
pub fn root_motion_root(skeleton: &Skeleton) -> Option<u32> {
    let bones = &skeleton.rig;
    (0..bones.bones.len())
        .find(|&i| bones.parent_of(i).is_none())
        .map(|r| r as u32)
}

/// The name of a skeleton clip made of sources that name no clip.
pub const UNNAMED_CLIP: &str = "animation";

/// Whether `track` is one of `skeleton`'s clip sources: it poses a bone or the base
/// offset of that entity, or moves, turns or scales the entity itself.
fn poses_skeleton(own: Entity, track: &SplineTrack, skeleton: Entity) -> bool {
    matches!(
        track.target,
        TrackTarget::BonePose(_)
            | TrackTarget::BaseOffset
            | TrackTarget::Translation
            | TrackTarget::Rotation
            | TrackTarget::Scale
    ) && track.entity.unwrap_or(own) == skeleton
}

/// Whether a played skeleton's translation tracks among `own` (the tracks of its own
/// entity) become root motion: it has a root, and no track turns or scales the entity
/// (root motion moves a character in its own axes, which those would change under it)
/// or animates its base offset (which moves the roots already). Otherwise they stay on
/// its transform.
pub(crate) fn walks_by_root_motion<'a>(
    skeleton: &Skeleton,
    mut own: impl Iterator<Item = &'a SplineTrack>,
) -> bool {
    root_motion_root(skeleton).is_some()
        && !own.any(|t| {
            matches!(
                t.target,
                TrackTarget::Rotation | TrackTarget::Scale | TrackTarget::BaseOffset
            )
        })
}

/// Makes the Scotty3D skeleton `skeleton` a character played by an [`Animator`]: its
/// clips ([`skeleton_clips`]) go into its [`Character`] now, and it gets an animator
/// playing the first of them (unless it has one). From then on the animator, not
/// [`ActiveClip`](crate::ActiveClip), says what its bones do: cross-fades, layers, blend
/// spaces, events and root motion work as on a glTF character, and IK still starts from
/// the blended pose. Bones no clip animates sit in their bind pose. Returns the asset,
/// or `None` (and changes nothing) when the entity is not a skeleton or has no clips.
pub fn play_skeleton_clips(world: &mut World, skeleton: Entity) -> Option<Arc<CharacterAsset>> {
    let frame_rate = world.get_resource::<Clock>().map_or(24.0, |c| c.frame_rate);
    let mut q = world.query::<(Entity, &SplineTrack)>();
    let tracks: Vec<&SplineTrack> = q
        .iter(world)
        .filter(|(own, t)| poses_skeleton(*own, t, skeleton))
        .map(|(_, t)| t)
        .collect();
    let bones = world.get::<Skeleton>(skeleton)?;
    let frame = world
        .get::<Transform>(skeleton)
        .copied()
        .unwrap_or_default();
    let clips = skeleton_clips(
        bones,
        world.get::<SkeletonClips>(skeleton),
        tracks.iter().copied(),
        frame_rate,
        &frame,
    );
    if clips.is_empty() {
        return None;
    }
    // A track that walks the character moves it by root motion now.
    let root = root_motion_root(bones).filter(|_| {
        walks_by_root_motion(bones, tracks.iter().copied())
            && tracks
                .iter()
                .any(|t| matches!(t.target, TrackTarget::Translation))
    });
    let asset = Arc::new(skeleton_asset(bones, clips));
    let mut e = world.entity_mut(skeleton);
    e.insert(Character(asset.clone()));
    if !e.contains::<Animator>() {
        e.insert(Animator(AnimationPlayer::playing(0)));
    }
    if let (Some(joint), Some(mut animator)) = (root, e.get_mut::<Animator>())
        && animator.0.root_motion.is_none()
    {
        animator.0.root_motion = Some(RootMotion {
            joint,
            up: glam::Vec3::Y,
        });
    }
    Some(asset)
}

/// A played skeleton's asset: its joint rig with the bind pose as rest, and `clips`.
fn skeleton_asset(skeleton: &Skeleton, clips: Vec<Arc<Clip>>) -> CharacterAsset {
    let mut rig = skeleton.rig.joint_rig(&skeleton.names);
    skeleton.rig.bind_local_pose_into(&mut rig.rest);
    CharacterAsset {
        rig,
        markers: vec![Vec::new(); clips.len()],
        clips,
    }
}

/// Whether `asset` still fits `skeleton`: the same parents and names and, for a played
/// skeleton, the same bone offsets in its rest pose and the same rotation axes in its
/// clips (an edit of an extent or a roll rebuilds it).
fn asset_fits(asset: &CharacterAsset, skeleton: &Skeleton, played: bool) -> bool {
    let bones = &skeleton.rig;
    let rig = &asset.rig;
    let n = bones.bones.len();
    let shape = rig.len() == n
        && (0..n).all(|i| {
            rig.parents[i] == bones.parent_of(i).map_or(NO_PARENT, |p| p as u32)
                && skeleton.names.get(i).map_or_else(
                    || is_default_bone_name(&rig.names[i], i),
                    |name| rig.names[i] == *name,
                )
        });
    if !shape || !played {
        return shape;
    }
    let offsets = (0..n).all(|i| match bones.parent_of(i) {
        Some(p) => rig.rest[i].translation == bones.bones[p].extent,
        None => true,
    });
    offsets
        && asset
            .clips
            .iter()
            .flat_map(|c| c.tracks())
            .all(|t| match &t.curve {
                JointCurve::EulerRotation { axes, .. } => bones
                    .bones
                    .get(t.joint as usize)
                    .is_some_and(|b| b.rotation_axes() == *axes),
                _ => true,
            })
}

/// Animate (first): keeps every Scotty3D skeleton's [`Character`] and [`CharacterSkin`]
/// in step with its bones, skeletons in parallel. The rig is rebuilt only when an edit
/// changes the bones' parents or names (for a skeleton played by an [`Animator`], also
/// its extents, rolls or clip sources); the skin names every bone with the inverse of its
/// bind transform (a translation, so always invertible).
#[allow(clippy::type_complexity)]
pub fn rig_skeletons(
    clock: Res<Clock>,
    mut skeletons: Query<(
        Entity,
        &Skeleton,
        &mut Character,
        &mut CharacterSkin,
        Option<Ref<SkeletonClips>>,
        Has<Animator>,
        Option<&Transform>,
    )>,
    tracks: Query<(Entity, &SplineTrack)>,
    changed: Query<(), Changed<SplineTrack>>,
    mut removed: RemovedComponents<SplineTrack>,
) {
    let tracks_changed = !changed.is_empty() || removed.read().next().is_some();
    let mut items: Vec<_> = skeletons.iter_mut().collect();
    items
        .par_iter_mut()
        .for_each(|(e, skeleton, character, skin, clips, played, frame)| {
            let sources_changed =
                *played && (tracks_changed || clips.as_ref().is_some_and(|c| c.is_changed()));
            if sources_changed || !asset_fits(&character.0, skeleton, *played) {
                character.0 = Arc::new(if *played {
                    let own = tracks
                        .iter()
                        .filter(|(o, t)| poses_skeleton(*o, t, *e))
                        .map(|(_, t)| t);
                    let clips = skeleton_clips(
                        skeleton,
                        clips.as_deref(),
                        own,
                        clock.frame_rate,
                        &(*frame).copied().unwrap_or_default(),
                    );
                    skeleton_asset(skeleton, clips)
                } else {
                    CharacterAsset {
                        rig: skeleton.rig.joint_rig(&skeleton.names),
                        ..Default::default()
                    }
                });
            }
            let n = skeleton.rig.bones.len();
            let skin = &mut **skin;
            skin.character = Some(*e);
            if skin.joints.len() != n {
                skin.joints = (0..n as u32).collect();
            }
            skin.inverse_bind.resize(n, Affine3A::IDENTITY);
            skeleton.rig.inverse_bind_into(&mut skin.inverse_bind);
        });
}

/// Animate (last): every Scotty3D skeleton's bones and its character's local pose are
/// made one, skeletons in parallel. Without an [`Animator`] the bone model (as clips,
/// tracks and setters left it) becomes the local pose. With one, the animator's pose
/// becomes the bones' Euler angles (the nearest to their last angles, [`pose_angles`])
/// and, where a clip moved a root, the base offset: IK then starts from the blended pose,
/// and the editor shows it.
pub fn pose_skeletons(mut skeletons: Query<(&mut Skeleton, &mut CharacterPose, Has<Animator>)>) {
    let mut items: Vec<_> = skeletons.iter_mut().collect();
    items.par_iter_mut().for_each(|(skeleton, pose, played)| {
        let n = skeleton.rig.bones.len();
        if !*played || pose.local.len() != n {
            pose.local.resize(n, Local::IDENTITY);
            skeleton.rig.current_local_pose_into(&mut pose.local);
            return;
        }
        let rig = &mut skeleton.bypass_change_detection().rig;
        let root = (0..n).find(|&i| rig.parent_of(i).is_none());
        for (bone, local) in rig.bones.iter_mut().zip(&pose.local) {
            bone.pose = pose_angles(&bone.rotation_axes(), local.rotation, bone.pose);
        }
        if let Some(r) = root {
            if rig.base + rig.base_offset != pose.local[r].translation
                && pose.local[r].translation.is_finite()
            {
                rig.base_offset = pose.local[r].translation - rig.base;
            }
            // Every root sits where the first does (root motion moves that one).
            let at = pose.local[r].translation;
            for i in r + 1..n {
                if rig.parent_of(i).is_none() {
                    pose.local[i].translation = at;
                }
            }
        }
    });
}

/// Whether `name` is `bone<i>`, the name [`BoneRig::joint_rig`] gives a bone without
/// one, checked without formatting it (this runs every tick).
///
/// [`BoneRig::joint_rig`]: tendon_core::skeleton::BoneRig::joint_rig
fn is_default_bone_name(name: &str, i: usize) -> bool {
    name.strip_prefix("bone").is_some_and(|d| {
        d.bytes().all(|b| b.is_ascii_digit())
            && (d == "0" || !d.starts_with('0'))
            && d.parse::<usize>() == Ok(i)
    })
}

/// FK: every character's model-space pose from its local pose
/// ([`CharacterPose::run_fk`]), characters in parallel.
pub fn pose_characters(mut characters: Query<(&Character, &GlobalTransform, &mut CharacterPose)>) {
    let mut items: Vec<_> = characters.iter_mut().collect();
    items
        .par_iter_mut()
        .for_each(|(c, g, pose)| pose.run_fk(&c.0.rig, g.affine()));
}

/// Skin (first): [`Joint`] entities take their joint's world transform.
pub fn follow_joints(
    poses: Query<&CharacterPose>,
    mut joints: Query<(Entity, &Joint, &mut Transform, &mut GlobalTransform)>,
    mut warnings: ResMut<Warnings>,
) {
    for (e, joint, mut t, mut g) in &mut joints {
        match poses
            .get(joint.character)
            .ok()
            .and_then(|p| p.joint_world(joint.joint as usize))
        {
            Some(world) => {
                *t = Transform::from_matrix(world.into());
                *g = GlobalTransform::from(world);
            }
            None => warnings.once(e, "joint's character or joint is missing"),
        }
    }
}
