//! Scotty3D skeletons: the bone model ([`Skeleton`]: bones with extents, rolls and
//! Euler pose angles, the base and its offset), its baked clips ([`SkeletonClips`]) and
//! the tracks that pose its bones. A skeleton is a character like any other
//! ([`crate::character`]): [`rig_skeletons`] keeps its [`Character`] and
//! [`CharacterSkin`] in step with the bones, and [`pose_skeletons`] makes the bones and
//! the character's local pose one. With an [`Animator`] ([`play_skeleton_clips`]) the
//! direction turns round: its clips become player clips, the player poses it, and the
//! pose is written back into the bones.

use std::collections::HashSet;
use std::sync::Arc;

use bevy_ecs::prelude::*;
use bevy_transform::components::Transform;
use glam::{Affine3A, Vec3};
use rayon::prelude::*;
use tendon_core::animation::{AnimationPlayer, Clip, JointCurve, JointTrack, RootMotion};
use tendon_core::skeleton::{NO_PARENT, Transform as Local, pose_angles};
use tendon_core::spline::{BakedTracks, Cursor, Spline};

use crate::character::{Animator, Character, CharacterAsset, CharacterPose, CharacterSkin};
use crate::clock::Clock;
use crate::tracks::{
    ActiveClip, Applied, Channel, KeyUnit, PlayingTracks, SplineTrack, TrackTarget, TrackValue,
};

/// A skeleton's clips, on the skeleton's entity: each plays while
/// [`ActiveClip`] selects it.
#[derive(Component, Debug, Clone, Default)]
pub struct SkeletonClips(pub Vec<SkeletonClip>);

/// Every bone's Euler pose for one skeleton, baked together for fast playback: the
/// per-character form of [`TrackTarget::BonePose`] tracks.
#[derive(Debug, Clone)]
pub struct SkeletonClip {
    /// Clip name (matched against [`ActiveClip`]; `None` plays always).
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
    /// The splines `poses` was baked from (what an [`Animator`] on the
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
/// angles, the base and its offset; handles are rebuilt each tick from the [`IkHandle`](crate::IkHandle)
/// entities that point at it), with joint names for output.
///
/// It is a character like any other: its entity also holds a
/// [`Character`] whose rig is the bone model's
/// [`joint_rig`](tendon_core::skeleton::BoneRig::joint_rig) (kept in step with the bones'
/// parents and names), a [`CharacterPose`] that the Animate set
/// fills from the bones' current pose, and a [`CharacterSkin`] of
/// every bone with the inverse of its bind transform. Given an
/// [`Animator`] ([`play_skeleton_clips`]),
/// it plays its clips through the animation player instead, and the blended pose is
/// written back into the bones. FK, IK's write-back, skinning,
/// [`Joint`](crate::Joint) followers, snapshots and export then all read one pose of one skeleton
/// model, whichever file it came from.
///
/// The Animate set writes the bones' poses (and the base offset) every tick without
/// marking the component changed: a change of a `Skeleton` is an edit (of its bones'
/// parents, extents, rolls or names, or a pose set by hand), and only then does
/// [`rig_skeletons`] check its rig and skin again.
#[derive(Component, Debug, Clone, Default)]
#[require(Character, CharacterPose, CharacterSkin, Transform)]
pub struct Skeleton {
    /// The bones and base.
    pub rig: tendon_core::skeleton::BoneRig,
    /// One name per bone (missing names print as `bone<i>`).
    pub names: Vec<String>,
}

/// Animate: plays every [`SkeletonClip`] into its skeleton's bone poses, skeletons in
/// parallel (a skeleton with an [`Animator`] plays them through it
/// instead).
pub fn animate_skeleton_clips(
    clock: Res<Clock>,
    active: Res<ActiveClip>,
    mut q: Query<(&mut SkeletonClips, &mut Skeleton), Without<Animator>>,
) {
    let mut items: Vec<_> = q.iter_mut().collect();
    items.par_iter_mut().for_each(|(clips, skeleton)| {
        for clip in clips.0.iter_mut().filter(|c| active.plays(&c.clip)) {
            let mut t = clip.keys.now(&clock) - clip.start;
            if clip.looping && clip.length > 0.0 {
                t = t.rem_euclid(clip.length);
            }
            clip.poses
                .sample_all(t, &mut clip.cursors, &mut clip.scratch);
            // A pose, not an edit: see `Skeleton`.
            let bones = &mut skeleton.bypass_change_detection().rig.bones;
            for (&b, &pose) in clip.bones.iter().zip(&clip.scratch) {
                if let Some(bone) = bones.get_mut(b as usize) {
                    bone.pose = pose;
                }
            }
        }
    });
}

/// Animate: samples every [`TrackTarget::BonePose`] and [`TrackTarget::BaseOffset`]
/// track into its skeleton's bones. A skeleton with an [`Animator`] plays these tracks
/// as its clips instead ([`play_skeleton_clips`]).
pub fn animate_bone_tracks(
    mut tracks: PlayingTracks,
    mut skeletons: Query<(&mut Skeleton, Has<Animator>)>,
) {
    let bone_target =
        |t: &TrackTarget| matches!(t, TrackTarget::BonePose(_) | TrackTarget::BaseOffset);
    tracks.apply(bone_target, |s| {
        let mut skeleton = skeletons.get_mut(s.entity).ok();
        if skeleton.as_ref().is_some_and(|(_, played)| *played) {
            return Applied::Done;
        }
        // Poses, not edits: see `Skeleton`.
        let rig = skeleton
            .as_mut()
            .map(|(s, _)| &mut s.bypass_change_detection().rig);
        match (s.target, s.value) {
            (TrackTarget::BonePose(b), TrackValue::Vector(v)) => rig
                .and_then(|r| r.bones.get_mut(b as usize).map(|bone| bone.pose = v))
                .into(),
            (TrackTarget::BaseOffset, TrackValue::Vector(v)) => {
                rig.map(|r| r.base_offset = v).into()
            }
            _ => Applied::WrongValue,
        }
    });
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
/// [`ActiveClip`], says what its bones do: cross-fades, layers, blend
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
    let walks = walks_by_tracks(bones, &tracks);
    let root = root_motion_root(bones).filter(|_| walks);
    let asset = Arc::new(skeleton_asset(bones, clips, walks));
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

/// Whether a played skeleton's clips walk it by root motion: it has translation tracks
/// among its clip sources `own`, and they [walk by root motion](walks_by_root_motion).
fn walks_by_tracks(skeleton: &Skeleton, own: &[&SplineTrack]) -> bool {
    walks_by_root_motion(skeleton, own.iter().copied())
        && own
            .iter()
            .any(|t| matches!(t.target, TrackTarget::Translation))
}

/// A played skeleton's asset: its joint rig with the bind pose as rest, and `clips`
/// (which carry its translation tracks as root motion where `walks`).
fn skeleton_asset(skeleton: &Skeleton, clips: Vec<Arc<Clip>>, walks: bool) -> CharacterAsset {
    let mut rig = skeleton.rig.joint_rig(&skeleton.names);
    skeleton.rig.bind_local_pose_into(&mut rig.rest);
    CharacterAsset {
        rig,
        markers: vec![Vec::new(); clips.len()],
        clips,
        walks_by_tracks: walks,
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

/// Clips from elsewhere (another file's clip retargeted onto the skeleton's joints) that
/// a played skeleton plays after its own: kept when its character is rebuilt from its
/// bones.
#[derive(Component, Debug, Clone, Default)]
pub struct AddedClips(pub Vec<Arc<Clip>>);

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
        Ref<Skeleton>,
        &mut Character,
        &mut CharacterSkin,
        Option<Ref<SkeletonClips>>,
        Option<Ref<Animator>>,
        Option<&Transform>,
        Option<&AddedClips>,
    )>,
    tracks: Query<(Entity, &SplineTrack)>,
    changed: Query<(), Changed<SplineTrack>>,
    mut removed: RemovedComponents<SplineTrack>,
    mut unplayed: RemovedComponents<Animator>,
) {
    let tracks_changed = !changed.is_empty() || removed.read().next().is_some();
    let unplayed: HashSet<Entity> = unplayed.read().collect();
    // Nothing to redo for a skeleton unless it, its character or skin, or what plays it
    // changed since the last tick (the Animate set's own pose writes do not count):
    // nearly always none has, and they are found without going parallel.
    let sources_changed = |clips: &Option<Ref<SkeletonClips>>, played: bool| {
        played && (tracks_changed || clips.as_ref().is_some_and(|c| c.is_changed()))
    };
    let mut items: Vec<_> = skeletons
        .iter_mut()
        .filter(|(e, skeleton, character, skin, clips, animator, _, _)| {
            skeleton.is_changed()
                || character.is_changed()
                || skin.is_changed()
                || sources_changed(clips, animator.is_some())
                || animator.as_ref().is_some_and(|a| a.is_added())
                || unplayed.contains(e)
        })
        .collect();
    items.par_iter_mut().for_each(
        |(e, skeleton, character, skin, clips, animator, frame, added)| {
            let played = animator.is_some();
            let sources_changed = sources_changed(clips, played);
            let skeleton = &**skeleton;
            if sources_changed || !asset_fits(&character.0, skeleton, played) {
                character.0 = Arc::new(if played {
                    let own: Vec<&SplineTrack> = tracks
                        .iter()
                        .filter(|(o, t)| poses_skeleton(*o, t, *e))
                        .map(|(_, t)| t)
                        .collect();
                    let mut clips = skeleton_clips(
                        skeleton,
                        clips.as_deref(),
                        own.iter().copied(),
                        clock.frame_rate,
                        &(*frame).copied().unwrap_or_default(),
                    );
                    if let Some(added) = added {
                        clips.extend(added.0.iter().cloned());
                    }
                    skeleton_asset(skeleton, clips, walks_by_tracks(skeleton, &own))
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
        },
    );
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
