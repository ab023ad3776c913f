//! The systems of the five sets. Each gathers its components, runs `tendon_core` on them
//! (in parallel where entities are independent, which keeps results identical on any
//! number of threads) and writes the results back.

use std::collections::{HashMap, HashSet};

use bevy_ecs::prelude::*;
use bevy_transform::components::{GlobalTransform, Transform};
use glam::Vec3;
use rayon::prelude::*;
use tendon_core::collide::{Colliders, DeformableCollider, RayCast};
use tendon_core::skin::{Palette, SkinningJob, blend_morph_targets};

use crate::Clock;
use crate::components::*;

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

/// Entities already warned about, so a broken entity logs once, not every tick.
#[derive(Resource, Default)]
pub struct Warnings(HashSet<(Entity, &'static str)>);

impl Warnings {
    /// Logs `what` about `entity` the first time only.
    pub fn once(&mut self, entity: Entity, what: &'static str) {
        if self.0.insert((entity, what)) {
            tracing::warn!("{entity}: {what}; skipped");
        }
    }

    /// How many distinct problems were logged.
    pub fn count(&self) -> usize {
        self.0.len()
    }
}

fn track_time(clock: &Clock, keys: KeyUnit) -> f32 {
    keys.now(clock)
}

/// Animate: samples every [`SplineTrack`] (except setters) into its property.
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn animate_tracks(
    clock: Res<Clock>,
    active: Res<ActiveClip>,
    tracks: Query<(Entity, &SplineTrack)>,
    mut transforms: Query<&mut Transform>,
    mut skeletons: Query<&mut Skeleton>,
    mut handles: Query<&mut IkHandle>,
    mut emitters: Query<&mut Emitter>,
    mut morphs: Query<&mut MorphWeights>,
    played: Query<(), (With<Skeleton>, With<crate::Animator>)>,
    mut warnings: ResMut<Warnings>,
) {
    for (own, track) in &tracks {
        if !active.plays(&track.clip) || matches!(track.target, TrackTarget::Setter(_)) {
            continue;
        }
        let entity = track.entity.unwrap_or(own);
        // A skeleton with an animator plays these tracks as its clips, and a track
        // that walks it as their root motion.
        let as_clip = match track.target {
            TrackTarget::BonePose(_) | TrackTarget::BaseOffset => played.contains(entity),
            TrackTarget::Translation => {
                played.contains(entity)
                    && skeletons.get(entity).is_ok_and(|s| {
                        let own = tracks
                            .iter()
                            .filter(|(o, t)| t.entity.unwrap_or(*o) == entity)
                            .map(|(_, t)| t);
                        crate::character::walks_by_root_motion(s, own)
                    })
            }
            _ => false,
        };
        if as_clip {
            continue;
        }
        let value = track.sample(track_time(&clock, track.keys));
        let ok = match (track.target, value) {
            (TrackTarget::Translation, TrackValue::Vector(v)) => transforms
                .get_mut(entity)
                .map(|mut t| t.translation = v)
                .is_ok(),
            (TrackTarget::Rotation, TrackValue::Rotation(q)) => transforms
                .get_mut(entity)
                .map(|mut t| t.rotation = q)
                .is_ok(),
            (TrackTarget::Scale, TrackValue::Vector(v)) => {
                transforms.get_mut(entity).map(|mut t| t.scale = v).is_ok()
            }
            (TrackTarget::BonePose(b), TrackValue::Vector(v)) => skeletons
                .get_mut(entity)
                .ok()
                .and_then(|mut s| s.rig.bones.get_mut(b as usize).map(|bone| bone.pose = v))
                .is_some(),
            (TrackTarget::BaseOffset, TrackValue::Vector(v)) => skeletons
                .get_mut(entity)
                .map(|mut s| s.rig.base_offset = v)
                .is_ok(),
            (TrackTarget::IkEnabled, TrackValue::Flag(f)) => {
                handles.get_mut(entity).map(|mut h| h.enabled = f).is_ok()
            }
            (TrackTarget::MorphWeight(i), TrackValue::Scalar(x)) => morphs
                .get_mut(entity)
                .ok()
                .and_then(|mut m| m.0.get_mut(i as usize).map(|w| *w = x))
                .is_some(),
            (
                target @ (TrackTarget::EmitterRate
                | TrackTarget::EmitterSpeed
                | TrackTarget::EmitterSpread
                | TrackTarget::EmitterLifetime),
                TrackValue::Scalar(x),
            ) => emitters
                .get_mut(entity)
                .map(|mut e| {
                    let mut p = *e.system.params();
                    match target {
                        TrackTarget::EmitterRate => p.rate = x,
                        TrackTarget::EmitterSpeed => p.initial_velocity = x,
                        TrackTarget::EmitterSpread => p.spread_angle = x,
                        _ => p.lifetime = x,
                    }
                    // An invalid value (negative rate, NaN) keeps the last good one.
                    e.system.set_params(p).is_ok()
                })
                .unwrap_or(false),
            _ => {
                warnings.once(own, "track value type does not fit its target");
                continue;
            }
        };
        if !ok {
            warnings.once(own, "track target entity lacks the driven component");
        }
    }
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
                t.sample(track_time(&clock, t.keys)),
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

/// Animate: plays every [`SkeletonClip`] into its skeleton's bone poses, skeletons in
/// parallel (a skeleton with an [`Animator`](crate::Animator) plays them through it
/// instead).
pub fn animate_skeleton_clips(
    clock: Res<Clock>,
    active: Res<ActiveClip>,
    mut q: Query<(&mut SkeletonClips, &mut Skeleton), Without<crate::Animator>>,
) {
    let mut items: Vec<_> = q.iter_mut().collect();
    items.par_iter_mut().for_each(|(clips, skeleton)| {
        for clip in clips.0.iter_mut().filter(|c| active.plays(&c.clip)) {
            let mut t = track_time(&clock, clip.keys) - clip.start;
            if clip.looping && clip.length > 0.0 {
                t = t.rem_euclid(clip.length);
            }
            clip.poses
                .sample_all(t, &mut clip.cursors, &mut clip.scratch);
            let bones = &mut skeleton.rig.bones;
            for (&b, &pose) in clip.bones.iter().zip(&clip.scratch) {
                if let Some(bone) = bones.get_mut(b as usize) {
                    bone.pose = pose;
                }
            }
        }
    });
}

/// IK: gathers each skeleton's [`IkHandle`]s (targets into skeleton space), solves from
/// the animated pose, writes the solved bones into the skeleton's
/// [`CharacterPose`](crate::CharacterPose) and redoes the FK the solve invalidated.
/// Skeletons in parallel.
pub fn inverse_kinematics(
    handles: Query<(Entity, &IkHandle, &GlobalTransform)>,
    mut skeletons: Query<(
        Entity,
        &Skeleton,
        &mut IkSolver,
        &GlobalTransform,
        &crate::Character,
        &mut crate::CharacterPose,
    )>,
    mut warnings: ResMut<Warnings>,
) {
    let mut by_skeleton: HashMap<Entity, Vec<(u32, Vec3, bool)>> = HashMap::new();
    for (e, h, g) in &handles {
        if skeletons.get(h.skeleton).is_err() {
            warnings.once(e, "IK handle's skeleton is missing or has no IkSolver");
            continue;
        }
        by_skeleton
            .entry(h.skeleton)
            .or_default()
            .push((h.bone, g.translation(), h.enabled));
    }
    let mut items: Vec<_> = skeletons.iter_mut().collect();
    items
        .par_iter_mut()
        .for_each(|(e, skeleton, solver, g, character, pose)| {
            let Some(list) = by_skeleton.get(e) else {
                return;
            };
            let to_local = g.affine().inverse();
            let solver = &mut **solver;
            let rig = &mut solver.solved;
            rig.clone_from(&skeleton.rig);
            rig.handles.clear();
            for (i, &(bone, target, enabled)) in list.iter().enumerate() {
                rig.handles.push(tendon_core::skeleton::IkGoal {
                    bone,
                    target: to_local.transform_point3(target),
                    enabled,
                    channel_id: i as u32,
                });
            }
            solver.report = match solver.method {
                IkMethod::LevenbergMarquardt(options) => {
                    rig.solve_ik_lm(&options, &mut solver.workspace)
                }
                IkMethod::GradientDescent(steps) => rig.solve_ik_with(steps, &mut solver.workspace),
            };
            // The Animate set sized the local pose to the bones.
            rig.current_local_pose_into(&mut pose.local);
            pose.run_fk(&character.0.rig, g.affine());
        });
}

/// What a skinned mesh's `skeleton` can be: a character's skin (a Scotty3D skeleton
/// included), a skin of joint entities, or any entity with a transform.
#[derive(bevy_ecs::system::SystemParam)]
pub struct PaletteSources<'w, 's> {
    joint_skins: Query<'w, 's, &'static JointSkin>,
    character_skins: Query<'w, 's, &'static crate::CharacterSkin>,
    character_poses: Query<'w, 's, &'static crate::CharacterPose>,
    globals: Query<'w, 's, &'static GlobalTransform>,
}

/// Skin: every skinned mesh's world positions and normals, meshes in parallel. The
/// palette is `world(character) · (model(joint) · IBM_j)` for a
/// [`CharacterSkin`](crate::CharacterSkin) (for a Scotty3D skeleton `W · P_j · B_j⁻¹`),
/// `world(joint) · IBM_j` for a [`JointSkin`], and the entity's world transform (one
/// joint) for any other entity with a transform; morph targets are blended in first; skinned colliders are refitted to
/// the result.
#[allow(clippy::type_complexity)]
pub fn skin_meshes(
    sources: PaletteSources,
    weights: Query<&MorphWeights>,
    mut meshes: Query<(
        Entity,
        &mut SkinnedMesh,
        Option<&mut MorphTargets>,
        Option<&mut Collider>,
    )>,
    target: Option<Res<SkinTarget>>,
    mut warnings: ResMut<Warnings>,
) {
    let PaletteSources {
        joint_skins,
        character_skins,
        character_poses,
        globals,
    } = sources;
    let on_gpu = matches!(target.as_deref(), Some(SkinTarget::Gpu));
    let mut items: Vec<_> = meshes.iter_mut().collect();
    let failures: Vec<(Entity, &'static str)> = items
        .par_iter_mut()
        .filter_map(|(e, mesh, morph, collider)| {
            let mesh = &mut **mesh;
            mesh.palette.clear();
            if let Ok(skin) = joint_skins.get(mesh.skeleton) {
                for (j, ibm) in skin.joints.iter().zip(&skin.inverse_bind) {
                    let Ok(g) = globals.get(*j) else {
                        return Some((*e, "skin joint entity is gone"));
                    };
                    mesh.palette.push(g.affine() * *ibm);
                }
            } else if let Ok(skin) = character_skins.get(mesh.skeleton) {
                let Some(pose) = skin.character.and_then(|c| character_poses.get(c).ok()) else {
                    return Some((*e, "character skin's character is missing"));
                };
                for (&j, ibm) in skin.joints.iter().zip(&skin.inverse_bind) {
                    let Some(m) = pose.model.get(j as usize) else {
                        return Some((*e, "character skin names a joint its rig lacks"));
                    };
                    mesh.palette.push(pose.world * (*m * *ibm));
                }
            } else if let Ok(g) = globals.get(mesh.skeleton) {
                // Bound to a plain entity: the mesh follows it rigidly (joint 0).
                mesh.palette.push(g.affine());
            } else {
                return Some((*e, "skinned mesh's skeleton is missing"));
            }
            // A renderer skins it from the palette; only colliders need CPU positions.
            if on_gpu && !matches!(collider.as_deref(), Some(Collider::Skinned(_))) {
                return None;
            }
            let n = mesh.bind_positions.len();
            mesh.positions.resize(n, Vec3::ZERO);
            mesh.normals.resize(n, Vec3::ZERO);
            let (bind_p, bind_n) = match morph {
                Some(m) => {
                    let m = &mut **m;
                    let w = weights
                        .get(m.weights)
                        .map(|w| w.0.as_slice())
                        .unwrap_or(&[]);
                    let (sp, sn) = &mut m.scratch;
                    sp.clear();
                    sp.extend_from_slice(&mesh.bind_positions);
                    sn.clear();
                    sn.extend_from_slice(&mesh.bind_normals);
                    blend_morph_targets(sp, m.positions.iter().map(Vec::as_slice), w);
                    blend_morph_targets(sn, m.normals.iter().map(Vec::as_slice), w);
                    (&sp[..], &sn[..])
                }
                None => (&mesh.bind_positions[..], &mesh.bind_normals[..]),
            };
            let job = SkinningJob {
                palette: Palette::Linear(&mesh.palette),
                influences: &mesh.weights,
                positions: bind_p,
                normals: bind_n,
                out_positions: &mut mesh.positions,
                out_normals: &mut mesh.normals,
            };
            if job.run().is_err() {
                return Some((
                    *e,
                    "skinned mesh's weights or sizes do not fit its skeleton",
                ));
            }
            if let Some(collider) = collider
                && let Collider::Skinned(bvh) = &mut **collider
            {
                match bvh {
                    Some(b) => {
                        if b.refit(&mesh.positions).is_err() {
                            return Some((*e, "skinned collider lost its vertices"));
                        }
                    }
                    None => match DeformableCollider::new(&mesh.positions, &mesh.indices) {
                        Ok(b) => *bvh = Some(b),
                        Err(_) => return Some((*e, "skinned collider has no usable triangles")),
                    },
                }
            }
            None
        })
        .collect();
    for (e, what) in failures {
        warnings.once(e, what);
    }
}

/// Skin: moving rigid colliders follow their entity's transform (refitted).
pub fn move_colliders(mut q: Query<(&GlobalTransform, &mut Collider)>) {
    for (g, mut c) in &mut q {
        if let Collider::Moving {
            local,
            bvh,
            world,
            at,
            ..
        } = &mut *c
        {
            let a = g.affine();
            *at = a;
            world.clear();
            world.extend(local.iter().map(|&p| a.transform_point3(p)));
            // Same vertex count as at construction, so refit cannot fail.
            let _ = bvh.refit(world);
        }
    }
}

/// Simulate: moving colliders first push the particles they swept since the last
/// simulated tick (rigid ones by their transform's motion, skinned ones by their
/// triangles' motion since the last refit), then every emitter advances by the clock's delta (fixed steps inside
/// each emitter's accumulator) against every collider as it is this tick.
pub fn simulate_particles(
    clock: Res<Clock>,
    mut colliders: Query<&mut Collider>,
    mut emitters: Query<(&GlobalTransform, &mut Emitter)>,
) {
    if clock.delta <= 0.0 || clock.delta.is_nan() {
        return;
    }
    // Colliders that moved since the last step push what they swept first: rigid ones
    // from their transform, skinned ones from their triangles' motion since the last
    // refit.
    for c in colliders.iter() {
        match c {
            Collider::Moving {
                still,
                simulated_at: Some(from),
                at,
                ..
            } => {
                for (_, mut e) in &mut emitters {
                    e.system.carry(&**still, from, at, clock.delta);
                }
            }
            Collider::Skinned(Some(b)) => {
                for (_, mut e) in &mut emitters {
                    e.system.carry_deforming(b, clock.delta);
                }
            }
            _ => {}
        }
    }
    for mut c in &mut colliders {
        if let Collider::Moving {
            simulated_at, at, ..
        } = &mut *c
        {
            *simulated_at = Some(*at);
        }
    }
    let colliders = colliders.as_readonly();
    let refs: Vec<&dyn RayCast> = colliders
        .iter()
        .filter_map(|c| match c {
            Collider::Fixed(s) => Some(s as &dyn RayCast),
            Collider::Moving { bvh, .. } => Some(bvh as &dyn RayCast),
            Collider::Skinned(b) => b.as_ref().map(|b| b as &dyn RayCast),
        })
        .collect();
    let scene = Colliders(&refs);
    for (g, mut e) in &mut emitters {
        e.system.advance(&scene, &g.affine(), clock.delta);
    }
}
