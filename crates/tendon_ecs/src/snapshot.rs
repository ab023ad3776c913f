//! The state of a world as plain data (what `tendon sample --json` prints).

use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;
use bevy_transform::components::GlobalTransform;
use serde::{Deserialize, Serialize};

use crate::character::{Character, CharacterPose, CharacterSkin};
use crate::clock::Clock;
use crate::mesh::RigidMesh;
use crate::particles::Emitter;
use crate::skin::{JointSkin, SkinnedMesh};

/// Everything a scene shows at one time, world space.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// Elapsed clock time (unwrapped when the clock loops).
    pub time: f64,
    /// Skeletons in spawn order.
    pub skeletons: Vec<SkeletonState>,
    /// Skinned meshes (after skinning), then rigid meshes, each in spawn order.
    pub meshes: Vec<MeshState>,
    /// Every emitter's particles, emitters in spawn order.
    pub particles: Vec<ParticleState>,
}

/// One skeleton.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SkeletonState {
    /// Entity name.
    pub name: String,
    /// Bones in order.
    pub joints: Vec<JointState>,
}

/// One joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Bone name.
    pub name: String,
    /// World transform, column-major 4×4.
    pub world: [f32; 16],
}

/// One mesh.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeshState {
    /// Entity name.
    pub name: String,
    /// World positions.
    pub positions: Vec<[f32; 3]>,
    /// World unit normals.
    pub normals: Vec<[f32; 3]>,
}

/// One particle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParticleState {
    /// World position.
    pub position: [f32; 3],
    /// World velocity.
    pub velocity: [f32; 3],
    /// Seconds left to live: it counts down from the emitter's lifetime and the
    /// particle dies at 0 (Scotty3D's name and rule for `age`).
    pub age: f32,
}

fn name_of(name: Option<&Name>, e: Entity) -> String {
    name.map(|n| n.as_str().to_owned())
        .unwrap_or_else(|| format!("entity{}", e.index()))
}

fn sorted<T>(mut v: Vec<(Entity, T)>) -> Vec<T> {
    v.sort_by_key(|(e, _)| e.index());
    v.into_iter().map(|(_, t)| t).collect()
}

/// The world's state now (after the last tick).
pub fn snapshot(world: &mut World) -> Snapshot {
    let time = world.resource::<Clock>().elapsed;
    let mut skeletons: Vec<(Entity, SkeletonState)> = Vec::new();
    let joint_skins: Vec<(Entity, Vec<Entity>, Vec<String>, String)> = world
        .query::<(Entity, &JointSkin, Option<&Name>)>()
        .iter(world)
        .map(|(e, s, n)| (e, s.joints.clone(), s.names.clone(), name_of(n, e)))
        .collect();
    for (e, joints, names, name) in joint_skins {
        let joints = joints
            .iter()
            .enumerate()
            .map(|(i, &j)| JointState {
                name: names.get(i).cloned().unwrap_or_else(|| format!("joint{i}")),
                world: world
                    .get::<GlobalTransform>(j)
                    .map_or(glam::Mat4::IDENTITY, |g| g.to_matrix())
                    .to_cols_array(),
            })
            .collect();
        skeletons.push((e, SkeletonState { name, joints }));
    }
    // Character skins (a Scotty3D skeleton's lists its bones): their joints in skin
    // order, as joint-entity skins list them.
    let character_skins: Vec<(Entity, SkeletonState)> = world
        .query::<(Entity, &CharacterSkin, Option<&Name>)>()
        .iter(world)
        .filter_map(|(e, s, n)| {
            let c = s.character?;
            let pose = world.get::<CharacterPose>(c)?;
            let names = &world.get::<Character>(c)?.0.rig.names;
            let joints = s
                .joints
                .iter()
                .map(|&j| JointState {
                    name: names
                        .get(j as usize)
                        .cloned()
                        .unwrap_or_else(|| format!("joint{j}")),
                    world: glam::Mat4::from(pose.joint_world(j as usize).unwrap_or_default())
                        .to_cols_array(),
                })
                .collect();
            Some((
                e,
                SkeletonState {
                    name: name_of(n, e),
                    joints,
                },
            ))
        })
        .collect();
    skeletons.extend(character_skins);
    let mut meshes = sorted(
        world
            .query::<(Entity, &SkinnedMesh, Option<&Name>)>()
            .iter(world)
            .map(|(e, m, name)| {
                (
                    e,
                    MeshState {
                        name: name_of(name, e),
                        positions: m.positions.iter().map(|p| p.to_array()).collect(),
                        normals: m.normals.iter().map(|n| n.to_array()).collect(),
                    },
                )
            })
            .collect(),
    );
    meshes.extend(sorted(
        world
            .query::<(Entity, &RigidMesh, &GlobalTransform, Option<&Name>)>()
            .iter(world)
            .map(|(e, m, g, name)| {
                let a = g.affine();
                let inv_t = a.matrix3.inverse().transpose();
                (
                    e,
                    MeshState {
                        name: name_of(name, e),
                        positions: m
                            .positions
                            .iter()
                            .map(|&p| a.transform_point3(p).to_array())
                            .collect(),
                        normals: m
                            .normals
                            .iter()
                            .map(|&n| {
                                (inv_t * glam::Vec3A::from(n))
                                    .normalize_or(n.into())
                                    .to_array()
                            })
                            .collect(),
                    },
                )
            })
            .collect(),
    ));
    let particles = sorted(
        world
            .query::<(Entity, &Emitter)>()
            .iter(world)
            .map(|(e, em)| {
                let ps: Vec<ParticleState> = em
                    .system
                    .particles
                    .iter()
                    .map(|p| ParticleState {
                        position: p.position.to_array(),
                        velocity: p.velocity.to_array(),
                        age: p.age,
                    })
                    .collect();
                (e, ps)
            })
            .collect(),
    )
    .into_iter()
    .flatten()
    .collect();
    Snapshot {
        time,
        skeletons: sorted(skeletons),
        meshes,
        particles,
    }
}
