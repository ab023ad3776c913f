//! `tendon bake`: a scene's evaluated animation (tracks, IK, skinning, morph weights,
//! particles) sampled frame by frame into a glTF that other tools open.

use bevy_ecs::hierarchy::ChildOf;
use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;
use bevy_transform::components::GlobalTransform;
use glam::{Affine3A, Mat4};
use std::path::{Path, PathBuf};

use crate::character::{Character, CharacterPose, CharacterSkin};
use crate::mesh::RigidMesh;
use crate::particles::Emitter;
use crate::runner::Headless;
use crate::skin::{JointSkin, MorphTargets, MorphWeights, SkinnedMesh};
use tendon_io::export::{Bake, BakedMesh, BakedSkin};

/// Where a skinned mesh's joints come from.
enum Source {
    /// Joint entities (glTF skins), with their parents among them.
    Joints(Vec<Entity>),
    /// A character (a Scotty3D skeleton is one) and the rig joints of its skin.
    Character(Entity, Vec<u32>),
}

/// Runs `app` from its current state to `seconds`, sampling `fps` frames per second
/// (frame 0 at the current time), and returns what [`tendon_io::export::to_glb`] writes.
pub fn bake(app: &mut Headless, seconds: f32, fps: f32) -> Bake {
    bake_with_progress(app, seconds, fps, |_, _| {})
}

/// [`bake`], calling `progress(done, frames)` after each frame (for a progress bar).
pub fn bake_with_progress(
    app: &mut Headless,
    seconds: f32,
    fps: f32,
    mut progress: impl FnMut(usize, usize),
) -> Bake {
    let fps = if fps.is_finite() && fps > 0.0 {
        fps
    } else {
        24.0
    };
    let frames = (seconds.max(0.0) * fps).floor() as usize + 1;
    app.tick(0.0);
    let world = app.world_mut();
    let mut list: Vec<(Entity, BakedSkin, Source)> = Vec::new();
    let mut meshes: Vec<(Entity, SkinnedMesh)> = world
        .query::<(Entity, &SkinnedMesh)>()
        .iter(world)
        .map(|(e, m)| (e, m.clone()))
        .collect();
    meshes.sort_by_key(|(e, _)| e.index());
    for (e, m) in meshes {
        let name = world
            .get::<Name>(e)
            .map_or_else(|| format!("mesh{}", e.index()), |n| n.as_str().to_owned());
        let (joint_names, parents, inverse_bind, source) = if let (Some(cs), Some(c)) = (
            world.get::<CharacterSkin>(m.skeleton),
            world
                .get::<CharacterSkin>(m.skeleton)
                .and_then(|cs| cs.character)
                .and_then(|c| world.get::<Character>(c)),
        ) {
            let rig = &c.0.rig;
            // A skin joint's parent is its nearest rig ancestor that is a skin joint.
            let parents = cs
                .joints
                .iter()
                .map(|&j| {
                    let mut at = rig.parents.get(j as usize).copied();
                    while let Some(p) = at.filter(|&p| p != tendon_core::skeleton::NO_PARENT) {
                        if let Some(k) = cs.joints.iter().position(|&x| x == p) {
                            return Some(k);
                        }
                        at = rig.parents.get(p as usize).copied();
                    }
                    None
                })
                .collect();
            (
                cs.joints
                    .iter()
                    .map(|&j| {
                        rig.names
                            .get(j as usize)
                            .cloned()
                            .unwrap_or_else(|| format!("joint{j}"))
                    })
                    .collect(),
                parents,
                cs.inverse_bind.iter().map(|a| Mat4::from(*a)).collect(),
                Source::Character(cs.character.unwrap_or(m.skeleton), cs.joints.clone()),
            )
        } else if let Some(js) = world.get::<JointSkin>(m.skeleton) {
            let parents = js
                .joints
                .iter()
                .map(|&j| {
                    world
                        .get::<ChildOf>(j)
                        .and_then(|c| js.joints.iter().position(|&k| k == c.parent()))
                })
                .collect();
            (
                js.names.clone(),
                parents,
                js.inverse_bind.iter().map(|a| Mat4::from(*a)).collect(),
                Source::Joints(js.joints.clone()),
            )
        } else {
            (
                vec![name.clone()],
                vec![None],
                vec![Mat4::IDENTITY],
                Source::Joints(vec![m.skeleton]),
            )
        };
        let k = m.weights.influences();
        let (mut joints, mut weights) = (Vec::new(), Vec::new());
        for v in 0..m.bind_positions.len() {
            let mut slots: Vec<(u16, f32)> = (0..k)
                .map(|s| {
                    (
                        m.weights.joints()[v * k + s],
                        m.weights.weights()[v * k + s],
                    )
                })
                .collect();
            // glTF readers take four influences: keep the largest, renormalised.
            slots.sort_by(|a, b| b.1.total_cmp(&a.1));
            slots.resize(4, (0, 0.0));
            let sum: f32 = slots.iter().map(|s| s.1).sum();
            let scale = if sum > 0.0 { 1.0 / sum } else { 0.0 };
            joints.push([slots[0].0, slots[1].0, slots[2].0, slots[3].0]);
            weights.push([
                slots[0].1 * scale,
                slots[1].1 * scale,
                slots[2].1 * scale,
                slots[3].1 * scale,
            ]);
        }
        list.push((
            e,
            BakedSkin {
                name,
                joint_names,
                parents,
                inverse_bind,
                frames: Vec::new(),
                positions: m.bind_positions.to_vec(),
                normals: m.bind_normals.to_vec(),
                indices: m.indices.to_vec(),
                joints,
                weights,
                morph_positions: world
                    .get::<MorphTargets>(e)
                    .map(|t| t.positions.to_vec())
                    .unwrap_or_default(),
                morph_normals: world
                    .get::<MorphTargets>(e)
                    .map(|t| t.normals.to_vec())
                    .unwrap_or_default(),
                morph_weights: Vec::new(),
                look: world
                    .get::<crate::mesh::Surface>(e)
                    .map(|s| tendon_io::export::Look {
                        material: s.material.clone(),
                        images: s.images.clone(),
                        uvs: s.uvs.clone(),
                        colors: s.colors.clone(),
                    }),
            },
            source,
        ));
    }
    let rigid: Vec<BakedMesh> = world
        .query::<(Entity, &RigidMesh, &GlobalTransform, Option<&Name>)>()
        .iter(world)
        .map(|(e, m, g, n)| BakedMesh {
            name: n.map_or_else(|| format!("mesh{}", e.index()), |n| n.as_str().to_owned()),
            world: g.to_matrix(),
            positions: m.positions.clone(),
            indices: m.indices.clone(),
        })
        .collect();
    let mut particles = Vec::new();
    let start = app.clock().elapsed;
    for f in 0..frames {
        if f > 0 {
            app.run_to(start + f as f64 / f64::from(fps), 1.0 / 60.0);
        }
        let world = app.world_mut();
        for (e, skin, source) in &mut list {
            let frame: Vec<Mat4> = match source {
                Source::Character(c, joints) => {
                    let pose = world.get::<CharacterPose>(*c);
                    joints
                        .iter()
                        .map(|&j| {
                            Mat4::from(
                                pose.and_then(|p| p.joint_world(j as usize))
                                    .unwrap_or(Affine3A::IDENTITY),
                            )
                        })
                        .collect()
                }
                Source::Joints(js) => js
                    .iter()
                    .map(|&j| {
                        world
                            .get::<GlobalTransform>(j)
                            .map_or(Mat4::IDENTITY, |g| g.to_matrix())
                    })
                    .collect(),
            };
            skin.frames.push(frame);
            if skin.morph_targets() > 0 {
                let weights = world
                    .get::<MorphTargets>(*e)
                    .and_then(|t| world.get::<MorphWeights>(t.weights))
                    .map_or_else(Vec::new, |w| w.0.clone());
                skin.morph_weights.push(weights);
            }
        }
        let points: Vec<glam::Vec3> = world
            .query::<&Emitter>()
            .iter(world)
            .flat_map(|e| e.system.particles.iter().map(|p| p.position))
            .collect();
        particles.push(points);
        progress(f + 1, frames);
    }
    if particles.iter().all(Vec::is_empty) {
        particles.clear();
    }
    Bake {
        fps,
        frames,
        skins: list.into_iter().map(|(_, s, _)| s).collect(),
        meshes: rigid,
        particles,
    }
}

/// Why [`save_glb`] wrote nothing.
#[derive(Debug, thiserror::Error)]
pub enum SaveError {
    /// Saving writes glTF binaries only.
    #[error("{}: saving writes .glb files", .0.display())]
    NotGlb(PathBuf),
    /// The file could not be written.
    #[error("{}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
}

/// What [`save_glb`] wrote; its `Display` is the line the editor's status bar shows.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Saved {
    /// The file written.
    pub path: PathBuf,
    /// Frames baked.
    pub frames: usize,
    /// Bytes written.
    pub bytes: usize,
    /// What the scene has that a `.glb` of baked keys does not keep as such
    /// ([`baked_away`]).
    pub lost: Vec<String>,
}

/// What a scene has that a baked `.glb` keeps only as its effect (keys, point clouds),
/// one item each: IK handles, spline tracks, emitters, colliders, state machines, and a
/// character's several clips (one baked clip of the range shown). Empty when nothing
/// would be lost.
pub fn baked_away(world: &mut World) -> Vec<String> {
    let count = |n: usize, one: &str, many: &str| match n {
        0 => None,
        1 => Some(format!("1 {one}")),
        n => Some(format!("{n} {many}")),
    };
    let mut clip_sets: Vec<Vec<String>> = world
        .query::<&Character>()
        .iter(world)
        .filter(|c| c.0.clips.len() > 1)
        .map(|c| c.0.clips.iter().map(|c| c.name().to_owned()).collect())
        .collect();
    clip_sets.extend(
        world
            .query_filtered::<&crate::skeleton::SkeletonClips, Without<crate::character::Animator>>(
            )
            .iter(world)
            .filter(|c| c.0.len() > 1)
            .map(|c| {
                c.0.iter()
                    .enumerate()
                    .map(|(i, c)| c.clip.clone().unwrap_or_else(|| format!("clip {i}")))
                    .collect()
            }),
    );
    // Instances share their clips: each set once.
    clip_sets.sort();
    clip_sets.dedup();
    let clips: Vec<String> = clip_sets
        .into_iter()
        .map(|names| format!("clips {} (one baked clip)", names.join(", ")))
        .collect();
    [
        count(
            world.query::<&crate::ik::IkHandle>().iter(world).count(),
            "IK handle",
            "IK handles",
        ),
        count(
            world
                .query::<&crate::tracks::SplineTrack>()
                .iter(world)
                .count(),
            "spline track",
            "spline tracks",
        ),
        count(
            world.query::<&Emitter>().iter(world).count(),
            "emitter (its particles as point clouds)",
            "emitters (their particles as point clouds)",
        ),
        count(
            world
                .query::<&crate::collider::Collider>()
                .iter(world)
                .count(),
            "collider",
            "colliders",
        ),
        count(
            world
                .query::<&crate::states::StateMachine>()
                .iter(world)
                .count(),
            "state machine",
            "state machines",
        ),
    ]
    .into_iter()
    .flatten()
    .chain(clips)
    .collect()
}

impl std::fmt::Display for Saved {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "saved {}: {} frames, {} bytes",
            self.path.display(),
            self.frames,
            self.bytes
        )?;
        if !self.lost.is_empty() {
            write!(f, "; baked into keys, not kept: {}", self.lost.join(", "))?;
        }
        Ok(())
    }
}

/// The editor's Save: bakes what `app` shows from time 0 over `seconds` at `fps` into a
/// glTF binary at `path` (tracks, edits, IK and skinning baked in). The clock is put
/// back afterwards (time, pause and speed); particles stay where the bake left them.
pub fn save_glb(
    app: &mut Headless,
    path: &Path,
    seconds: f32,
    fps: f32,
) -> Result<Saved, SaveError> {
    if !path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"))
    {
        return Err(SaveError::NotGlb(path.to_owned()));
    }
    let baked = app.from_the_start(|app| bake(app, seconds, fps));
    let bytes = tendon_io::export::to_glb(&baked);
    tendon_io::files::write_atomically(path, &bytes).map_err(|source| SaveError::Write {
        path: path.to_owned(),
        source,
    })?;
    Ok(Saved {
        path: path.to_owned(),
        frames: baked.frames,
        bytes: bytes.len(),
        lost: baked_away(app.world_mut()),
    })
}
