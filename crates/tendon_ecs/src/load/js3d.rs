//! Scotty3D js3d scenes into the ECS.

use bevy_ecs::hierarchy::ChildOf;
use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;
use bevy_transform::components::Transform;
use glam::Affine3A;
use tendon_core::skin::PackedInfluences;

use std::collections::HashMap;

use super::LoadError;
use super::LoadLimits;
use crate::skin::SkinnedMesh;
use crate::tracks::{Channel, SplineTrack, TrackTarget};

/// Spawns a Scotty3D scene: transforms as entities; each instance as a child of its
/// transform (rigid meshes as [`RigidMesh`](crate::mesh::RigidMesh) and, when they collide, colliders: fixed unless
/// an animator spline moves their transform; skinned meshes with their skeleton, IK
/// handles and stored weights; particle systems with their live particles); animator
/// splines as frame-keyed tracks. An emitter that would spawn more a step than the
/// world's [`LoadLimits`] allow (the default limits when it has none) is refused before
/// anything is spawned; particles alive are bounded as it runs
/// ([`ParticleSystem::check_run`](tendon_core::particles::ParticleSystem::check_run)
/// for a run of known length).
pub fn spawn_js3d(world: &mut World, scene: &tendon_io::js3d::Scene) -> Result<(), LoadError> {
    use crate::collider::Collider;
    use crate::ik::{IkHandle, IkSolver};
    use crate::mesh::RigidMesh;
    use crate::particles::Emitter;
    use crate::skeleton::Skeleton;
    use crate::tracks::KeyUnit;
    use tendon_core::particles::ParticleSystem;
    use tendon_core::skin::BoneWeights;
    use tendon_io::js3d::{InstanceKind, Knots};

    let limits = LoadLimits::of(world).particles;
    for (name, p) in &scene.particles {
        limits
            .check(&p.params)
            .map_err(|source| LoadError::Emitter {
                emitter: name.clone(),
                source,
            })?;
    }

    let transforms: Vec<Entity> = scene
        .transforms
        .iter()
        .map(|t| {
            world
                .spawn((
                    Name::new(t.name.clone()),
                    Transform {
                        translation: t.translation,
                        rotation: t.rotation,
                        scale: t.scale,
                    },
                ))
                .id()
        })
        .collect();
    for (i, t) in scene.transforms.iter().enumerate() {
        if let Some(p) = t.parent {
            world
                .entity_mut(transforms[i])
                .insert(ChildOf(transforms[p]));
        }
    }
    let world_of = |i: usize| {
        let mut m = Affine3A::IDENTITY;
        let mut at = Some(i);
        while let Some(k) = at {
            let t = &scene.transforms[k];
            m = Affine3A::from_scale_rotation_translation(t.scale, t.rotation, t.translation) * m;
            at = t.parent;
        }
        m
    };
    let animated = |i: usize| {
        let mut at = Some(i);
        while let Some(k) = at {
            if scene
                .splines
                .iter()
                .any(|s| s.resource == scene.transforms[k].name)
            {
                return true;
            }
            at = scene.transforms[k].parent;
        }
        false
    };
    // Resource name -> the entity its channels drive.
    let mut driven: Vec<(String, Entity)> = scene
        .transforms
        .iter()
        .zip(&transforms)
        .map(|(t, &e)| (t.name.clone(), e))
        .collect();
    let mut handles: Vec<(String, u32, Entity)> = Vec::new();
    // Resources by name, looked up once per instance (a scan each is quadratic).
    let (meshes, skinned, emitters) = (
        by_name(&scene.meshes),
        by_name(&scene.skinned_meshes),
        by_name(&scene.particles),
    );
    for inst in &scene.instances {
        let mut e = world.spawn((Name::new(inst.name.clone()), Transform::default()));
        if let Some(t) = inst.transform {
            e.insert(ChildOf(transforms[t]));
        }
        if let Some([r, g, b]) = inst.albedo {
            e.insert(crate::mesh::MeshColor([r, g, b, 1.0]));
        }
        let id = e.id();
        let to_world = inst.transform.map_or(Affine3A::IDENTITY, world_of);
        match &inst.kind {
            InstanceKind::Mesh(name) => {
                let Some(&m) = meshes.get(name.as_str()) else {
                    continue;
                };
                world.entity_mut(id).insert(RigidMesh {
                    positions: m.positions.clone(),
                    normals: m.normals.clone(),
                    indices: m.indices.clone(),
                });
                if inst.collides {
                    let collider = if inst.transform.is_some_and(animated) {
                        Collider::moving(&m.positions, &m.indices)
                    } else {
                        let w: Vec<_> = m
                            .positions
                            .iter()
                            .map(|&p| to_world.transform_point3(p))
                            .collect();
                        Collider::fixed(&w, &m.indices)
                    };
                    // A mesh with no usable triangle simply does not collide.
                    if let Ok(c) = collider {
                        world.entity_mut(id).insert(c);
                    }
                }
            }
            InstanceKind::Skinned(name) => {
                let Some(&s) = skinned.get(name.as_str()) else {
                    continue;
                };
                let rows: Vec<Vec<(u32, f32)>> = s
                    .mesh
                    .vertex_of_corner
                    .iter()
                    .map(|&v| s.mesh.vertex_weights[v as usize].clone())
                    .collect();
                let most = rows.iter().map(Vec::len).max().unwrap_or(1).clamp(1, 8);
                let weights = BoneWeights::from_rows(&rows)
                    .and_then(|w| PackedInfluences::from_sparse(&w, most))
                    .unwrap_or_default();
                let mut rig = s.skeleton.clone();
                let names = (0..rig.bones.len()).map(|i| format!("bone{i}")).collect();
                let core_handles = std::mem::take(&mut rig.handles);
                let mut e = world.entity_mut(id);
                e.insert((
                    Skeleton { rig, names },
                    SkinnedMesh::new(
                        id,
                        weights,
                        s.mesh.positions.clone(),
                        s.mesh.normals.clone(),
                        s.mesh.indices.clone(),
                    ),
                ));
                if inst.collides {
                    e.insert(Collider::skinned());
                }
                if !core_handles.is_empty() {
                    e.insert(IkSolver::default());
                }
                for h in core_handles {
                    let he = world
                        .spawn((
                            Name::new(format!("{} handle {}", inst.name, h.channel_id)),
                            Transform::from_translation(h.target),
                            ChildOf(id),
                            IkHandle {
                                skeleton: id,
                                bone: h.bone,
                                enabled: h.enabled,
                            },
                        ))
                        .id();
                    handles.push((name.clone(), h.channel_id, he));
                }
                driven.push((name.clone(), id));
            }
            InstanceKind::Particles(name) => {
                let Some(&p) = emitters.get(name.as_str()) else {
                    continue;
                };
                // Parameters were validated on import, and against the limits above.
                if let Ok(mut system) = ParticleSystem::with_limits(p.params, limits) {
                    system.particles = p.particles.clone();
                    world.entity_mut(id).insert(Emitter { system });
                }
                driven.push((name.clone(), id));
            }
        }
    }
    // The first instance of a resource is what its splines drive.
    let mut driven_by: HashMap<&str, Entity> = HashMap::new();
    for (name, e) in &driven {
        driven_by.entry(name.as_str()).or_insert(*e);
    }
    for sp in &scene.splines {
        let Some(&target) = driven_by.get(sp.resource.as_str()) else {
            continue;
        };
        let parts: Vec<&str> = sp.channel.split('.').collect();
        let bone_index = |id: u32| {
            world
                .get::<Skeleton>(target)
                .and_then(|s| s.rig.bones.iter().position(|b| b.channel_id == id))
        };
        let handle = |id: u32| {
            handles
                .iter()
                .find(|(n, c, _)| *n == sp.resource && *c == id)
                .map(|h| h.2)
        };
        let track = |channel: Channel, on: TrackTarget| Some((channel, on));
        let catmull = tendon_core::spline::Interpolation::CatmullRom;
        let vec3 =
            |k: &[(f32, glam::Vec3)]| tendon_core::spline::Spline::from_knots(catmull, k).ok();
        let scalar = |k: &[(f32, f32)]| tendon_core::spline::Spline::from_knots(catmull, k).ok();
        let made: Option<(Channel, TrackTarget, Entity)> = match (parts.as_slice(), &sp.knots) {
            (["translation"], Knots::Vec3(k)) => vec3(k)
                .and_then(|s| track(Channel::Vector(s), TrackTarget::Translation))
                .map(|(c, t)| (c, t, target)),
            (["scale"], Knots::Vec3(k)) => vec3(k)
                .and_then(|s| track(Channel::Vector(s), TrackTarget::Scale))
                .map(|(c, t)| (c, t, target)),
            (["rotation"], Knots::Quat(k)) => tendon_core::spline::QuatSpline::from_knots(
                tendon_core::spline::QuatInterpolation::Slerp,
                k,
            )
            .ok()
            .map(|s| (Channel::Rotation(s), TrackTarget::Rotation, target)),
            (["base_offset"], Knots::Vec3(k)) => {
                vec3(k).map(|s| (Channel::Vector(s), TrackTarget::BaseOffset, target))
            }
            (["bone", id, "pose"], Knots::Vec3(k)) => {
                id.parse().ok().and_then(bone_index).and_then(|b| {
                    vec3(k).map(|s| (Channel::Vector(s), TrackTarget::BonePose(b as u32), target))
                })
            }
            (["handle", id, "target"], Knots::Vec3(k)) => {
                id.parse().ok().and_then(handle).and_then(|h| {
                    vec3(k).map(|s| (Channel::Vector(s), TrackTarget::Translation, h))
                })
            }
            (["handle", id, "enabled"], Knots::Bool(k)) => {
                id.parse().ok().and_then(handle).map(|h| {
                    let mut s = tendon_core::spline::StepSpline::default();
                    for &(t, v) in k {
                        // Times were checked finite on import.
                        let _ = s.set(t, v);
                    }
                    (Channel::Flag(s), TrackTarget::IkEnabled, h)
                })
            }
            ([p], Knots::Float(k)) => {
                let on = match *p {
                    "rate" => Some(TrackTarget::EmitterRate),
                    "initial_velocity" => Some(TrackTarget::EmitterSpeed),
                    "spread_angle" => Some(TrackTarget::EmitterSpread),
                    "lifetime" => Some(TrackTarget::EmitterLifetime),
                    _ => None,
                };
                on.and_then(|on| scalar(k).map(|s| (Channel::Scalar(s), on, target)))
            }
            _ => None,
        };
        match made {
            Some((channel, on, entity)) => {
                let mut t = SplineTrack::new(channel, on).on(entity);
                t.keys = KeyUnit::Frames;
                world.spawn((Name::new(format!("{}.{}", sp.resource, sp.channel)), t));
            }
            None => tracing::warn!(
                "{}.{}: channel not supported, ignored",
                sp.resource,
                sp.channel
            ),
        }
    }
    Ok(())
}

/// `list`'s entries by name; the first of a name wins, as a scan finds it.
fn by_name<T>(list: &[(String, T)]) -> HashMap<&str, &T> {
    let mut map = HashMap::with_capacity(list.len());
    for (name, item) in list {
        map.entry(name.as_str()).or_insert(item);
    }
    map
}
