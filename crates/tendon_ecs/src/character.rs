//! Characters: one entity per animated skeleton, playing its own clips through an
//! [`Animator`] (tendon_core's [`AnimationPlayer`]), posed by one FK job over its joint
//! rig. No joint entities and no per-joint transform propagation on the hot path;
//! [`Joint`] entities follow joints where game code wants them (a sword in a hand).
//! Clips, rig and markers are shared between instances through an `Arc`; a mesh skinned
//! to a character reads its palette through a [`CharacterSkin`].
//!
//! A Scotty3D skeleton is a character too (see the skeleton module, built on this one):
//! its bone model is the source of its local pose, and from there on FK, IK's
//! write-back, skinning and joint followers are the same code for both.

use std::sync::Arc;

use bevy_ecs::prelude::*;
use bevy_transform::components::{GlobalTransform, Transform};
use glam::{Affine3A, Quat};
use rayon::prelude::*;
use tendon_core::animation::FadeCurve;
use tendon_core::animation::{AnimationPlayer, Clip, Crossing, LoopMode, Marker, PoseScratch};
use tendon_core::skeleton::{JointRig, LocalToModelJob, Transform as Local};

use crate::clock::Clock;
use crate::states::{StateChanged, StateHistory, StateMachine};
use crate::warnings::Warnings;

/// What every instance of a character shares: its rig, clips and markers.
#[derive(Debug, Clone, Default)]
pub struct CharacterAsset {
    /// The joints, parents first, with their rest pose.
    pub rig: JointRig,
    /// The clips, in the order an [`AnimationPlayer`] names them.
    pub clips: Vec<Arc<Clip>>,
    /// Per clip, its named markers.
    pub markers: Vec<Vec<Marker>>,
    /// Whether the clips carry, as root motion, the walk of the translation tracks of
    /// the character's own entity (a played Scotty3D skeleton walked by a track): while
    /// an [`Animator`] plays them,
    /// those tracks leave the entity's translation to it.
    pub walks_by_tracks: bool,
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
    /// `from` alone until elapsed time `at`, then `to` alone, inertialized over
    /// `seconds` from the pose `from` showed at `at` (a pose still depends on the time
    /// alone: the switch is taken at `at` exactly, whatever the ticks).
    Inertial {
        /// The clip before.
        from: usize,
        /// The clip after.
        to: usize,
        /// Elapsed clock seconds of the switch.
        at: f32,
        /// How long the difference takes to decay.
        seconds: f32,
    },
}

impl ClockBlend {
    /// The weights at elapsed clock time `elapsed`.
    pub fn weights(&self, elapsed: f64) -> Vec<(usize, f32)> {
        match self {
            ClockBlend::Fixed(w) => w.clone(),
            ClockBlend::Inertial { from, to, at, .. } => {
                vec![(if elapsed < f64::from(*at) { *from } else { *to }, 1.0)]
            }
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
}

impl CharacterPose {
    /// The local pose and the model pose at once (for a job that corrects one and
    /// reads the other); [`run_fk`](Self::run_fk) afterwards keeps them consistent.
    pub fn local_and_model_mut(&mut self) -> (&mut [Local], &mut [Affine3A]) {
        (&mut self.local, &mut self.model)
    }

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
        self.model.resize(n, Affine3A::IDENTITY);
        // A rig that fails validation keeps its last model pose.
        let _ = LocalToModelJob {
            parents: &rig.parents,
            locals: &self.local,
            root: Affine3A::IDENTITY,
            models: &mut self.model,
        }
        .run();
        self.world = world;
    }
}

/// The skin of a mesh on a character: a `SkinnedMesh` whose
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

/// A clock-driven inertialized switch from clip `from` to `to` at elapsed `at`, over
/// `seconds`: before it `from` alone; within the transition `to` with the offsets of the
/// switch (made once, at `at` exactly, and kept while the player is in that
/// transition), put where this tick's `step` of the clock will leave them at `elapsed`;
/// after it `to` alone.
fn follow_inertial(
    player: &mut AnimationPlayer,
    asset: &CharacterAsset,
    [from, to]: [usize; 2],
    (at, seconds): (f64, f32),
    (elapsed, step): (f64, f32),
    mode: LoopMode,
) {
    let since = (elapsed - at) as f32;
    if elapsed < at || since >= seconds {
        player.set_blend(&[(if elapsed < at { from } else { to }, 1.0)]);
        player.set_inertial_elapsed(f32::MAX);
        return;
    }
    let in_it =
        player.inertialization().is_some() && player.weights().map(|(p, _)| p.clip).eq([to]);
    if !in_it {
        // The pose `from` showed at the switch, and its rate just before; every clip
        // plays at the clock's time, `to` too.
        player.set_blend(&[(from, 1.0)]);
        player.set_time(at, mode, &asset.clips);
        let _ = player.inertialize(to, mode, at as f32, seconds, &asset.clips, &asset.rig.rest);
    }
    // The tick's advance then moves it on by the step.
    player.set_inertial_elapsed(since - step.abs());
}

/// Animate: every animator advances by the clock's step, its [`StateMachine`] (if it
/// has one) evaluates, and it samples its character's local pose, characters in
/// parallel; root motion moves the character's `Transform`; crossed markers become
/// [`AnimationEvent`]s and state switches [`StateChanged`] messages.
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
        Option<&mut StateMachine>,
    )>,
    mut events: MessageWriter<AnimationEvent>,
    mut changes: MessageWriter<StateChanged>,
    mut history: Option<ResMut<StateHistory>>,
    mut warnings: ResMut<Warnings>,
) {
    let dt = clock.delta;
    let mut items: Vec<_> = characters.iter_mut().collect();
    // Per character: its events, its state switch, and a state machine's error.
    type Outcome = (
        Entity,
        Vec<AnimationEvent>,
        Option<StateChanged>,
        bool,
        Option<String>,
    );
    let results: Vec<Outcome> = items
        .par_iter_mut()
        .map(
            |(e, c, animator, pose, transform, follows, blend, machine)| {
                let asset = &*c.0;
                let player = &mut animator.0;
                // Blended clips loop each on its own length (the clock then runs on).
                let mode = if clock.loop_range.is_some() || blend.is_some() {
                    LoopMode::Loop
                } else {
                    LoopMode::Once
                };
                if *follows && let Some(b) = blend {
                    match b {
                        ClockBlend::Inertial {
                            from,
                            to,
                            at,
                            seconds,
                        } => follow_inertial(
                            player,
                            asset,
                            [*from, *to],
                            (f64::from(*at), *seconds),
                            (clock.elapsed, dt),
                            mode,
                        ),
                        _ => player.set_blend(&b.weights(clock.elapsed)),
                    }
                }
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
                let crossings = player.advance(dt, &asset.clips, &asset.markers);
                let crossed: Vec<AnimationEvent> = crossings
                    .iter()
                    .map(|x| AnimationEvent {
                        entity: *e,
                        clip: name(x),
                        marker: x.name.clone(),
                        time: x.time,
                    })
                    .collect();
                let crossings = machine.as_ref().map(|_| crossings.to_vec());
                player.speed = own_speed;
                if *follows {
                    player.set_time(clock.time, mode, &asset.clips);
                }
                let mut failed = None;
                let mut change = None;
                if let (Some(m), Some(crossings)) = (machine.as_deref_mut(), crossings) {
                    match m.evaluate(
                        player,
                        (dt, clock.elapsed),
                        &crossings,
                        &asset.clips,
                        &asset.rig.rest,
                    ) {
                        Ok(Some(f)) => {
                            change = Some(StateChanged::new(*e, &m.machine.def, f, clock.elapsed));
                        }
                        Ok(None) => {}
                        Err(why) => failed = Some(why),
                    }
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
                (*e, crossed, change, ok, failed)
            },
        )
        .collect();
    for (e, crossed, change, ok, failed) in results {
        if !ok {
            warnings.once(e, "character's clips do not fit its rig");
        }
        if let Some(why) = failed {
            warnings.once_because(e, "state machine", why);
        }
        events.write_batch(crossed);
        if let (Some(h), Some(c)) = (history.as_deref_mut(), &change) {
            h.0.push(c.clone());
        }
        changes.write_batch(change);
    }
}

/// FK: every character's model-space pose from its local pose
/// ([`CharacterPose::run_fk`]), characters in parallel.
pub fn pose_characters(mut characters: Query<(&Character, &GlobalTransform, &mut CharacterPose)>) {
    let mut items: Vec<_> = characters.iter_mut().collect();
    items
        .par_iter_mut()
        .for_each(|(c, g, pose)| pose.run_fk(&c.0.rig, g.affine()));
}

/// Skin (first): [`Joint`] entities take their joint's world transform, and what hangs
/// under them (a hat under the head, a sword in a hand: entities parented to a joint
/// follower) is placed from it in the same tick. Bevy's propagation ran before the
/// joints were posed, so without this they would show the last tick's joint, or on
/// the first tick the joint's rest transform taken as world.
pub fn follow_joints(
    poses: Query<&CharacterPose>,
    mut joints: Query<(Entity, &Joint, &mut Transform, &mut GlobalTransform)>,
    children: Query<&Children>,
    mut hung: Query<(&Transform, &mut GlobalTransform), Without<Joint>>,
    mut warnings: ResMut<Warnings>,
    mut stack: bevy_ecs::system::Local<Vec<(Entity, Affine3A)>>,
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
                stack.push((e, world));
            }
            None => warnings.once(e, "joint's character or joint is missing"),
        }
    }
    // Down every follower's subtree, parents before children. A joint follower met on
    // the way is placed by its own joint (above), not by its parent.
    while let Some((parent, world)) = stack.pop() {
        for &child in children.get(parent).into_iter().flatten() {
            if let Ok((local, mut g)) = hung.get_mut(child) {
                let placed = world * local.compute_affine();
                *g = GlobalTransform::from(placed);
                stack.push((child, placed));
            }
        }
    }
}

/// An entity that follows joint `joint` of `character` (to attach a sword, a camera, a
/// sound; a Scotty3D [`Skeleton`](crate::Skeleton) is a character whose joints are its bones): after IK,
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
