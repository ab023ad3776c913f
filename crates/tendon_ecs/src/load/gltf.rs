//! glTF assets into the ECS.

use bevy_ecs::hierarchy::ChildOf;
use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;
use bevy_transform::components::Transform;
use glam::Affine3A;
use tendon_core::skin::PackedInfluences;
use tendon_io::gltf::{Asset, Curve, RotationCurve};

use super::LoadError;
use crate::{
    ActiveClip, Channel, Clock, JointSkin, MorphTargets, MorphWeights, SkinnedMesh, SplineTrack,
    TrackTarget,
};

/// Spawns a loaded glTF asset. Every node becomes an entity (parented as in the file);
/// each clip's channels become [`SplineTrack`]s in that clip; each triangle primitive
/// becomes a [`SkinnedMesh`]: on its skin's [`JointSkin`] entity when the node has a
/// skin, else following its node rigidly.
pub fn spawn_gltf(
    world: &mut World,
    asset: &Asset,
    file: &str,
    clip: Option<&str>,
) -> Result<(), LoadError> {
    let chosen = match clip {
        None => (!asset.clips.is_empty()).then_some(0),
        Some(c) => Some(asset.clip(c).ok_or_else(|| LoadError::UnknownClip {
            file: file.to_owned(),
            clip: c.to_owned(),
            known: if asset.clips.is_empty() {
                "none".to_owned()
            } else {
                asset
                    .clips
                    .iter()
                    .map(|c| c.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            },
        })?),
    };
    let nodes: Vec<Entity> = asset
        .nodes
        .iter()
        .map(|n| {
            let t = Transform {
                translation: n.rest.translation,
                rotation: n.rest.rotation,
                scale: n.rest.scale,
            };
            let mut e = world.spawn((Name::new(n.name.clone()), t));
            if !n.weights.is_empty() {
                e.insert(MorphWeights(n.weights.clone()));
            }
            e.id()
        })
        .collect();
    for (i, n) in asset.nodes.iter().enumerate() {
        if let Some(p) = n.parent {
            world.entity_mut(nodes[i]).insert(ChildOf(nodes[p]));
        }
    }
    let skins: Vec<Entity> = asset
        .skins
        .iter()
        .map(|s| {
            world
                .spawn((
                    Name::new(s.name.clone()),
                    JointSkin {
                        joints: s.joints.iter().map(|&j| nodes[j]).collect(),
                        names: s
                            .joints
                            .iter()
                            .map(|&j| asset.nodes[j].name.clone())
                            .collect(),
                        inverse_bind: s
                            .inverse_bind
                            .iter()
                            .map(|m| Affine3A::from_mat4(*m))
                            .collect(),
                    },
                ))
                .id()
        })
        .collect();
    for (i, n) in asset.nodes.iter().enumerate() {
        let Some(mesh) = n.mesh.and_then(|m| asset.meshes.get(m)) else {
            continue;
        };
        let skin = n.skin.and_then(|s| skins.get(s).copied());
        for (k, p) in mesh.primitives.iter().enumerate() {
            let count = p.positions.len();
            let (owner, weights) = match skin {
                Some(s) if p.influences > 0 => (
                    s,
                    PackedInfluences::from_raw(p.influences, p.joints.clone(), p.weights.clone()),
                ),
                // Rigid: one influence, the node itself.
                _ => (
                    nodes[i],
                    PackedInfluences::from_raw(1, vec![0; count], vec![1.0; count]),
                ),
            };
            // Import checked weights and counts, so packing cannot fail; an empty
            // primitive packs to nothing.
            let weights = weights.unwrap_or_default();
            let name = if k == 0 {
                n.name.clone()
            } else {
                format!("{}/{k}", n.name)
            };
            let mut e = world.spawn((
                Name::new(name),
                SkinnedMesh::new(
                    owner,
                    weights,
                    p.positions.clone(),
                    p.normals.clone(),
                    p.indices.clone(),
                ),
            ));
            if !p.targets.is_empty() {
                e.insert(MorphTargets::new(
                    nodes[i],
                    p.targets.iter().map(|t| t.positions.clone()).collect(),
                    p.targets.iter().map(|t| t.normals.clone()).collect(),
                ));
            }
        }
    }
    for c in &asset.clips {
        for ch in &c.channels {
            let target = nodes[ch.node];
            let tracks: Vec<SplineTrack> = match &ch.curve {
                Curve::Translation(s) => vec![SplineTrack::new(
                    Channel::Vector(s.clone()),
                    TrackTarget::Translation,
                )],
                Curve::Scale(s) => vec![SplineTrack::new(
                    Channel::Vector(s.clone()),
                    TrackTarget::Scale,
                )],
                Curve::Rotation(RotationCurve::Quat(q)) => {
                    vec![SplineTrack::new(
                        Channel::Rotation(q.clone()),
                        TrackTarget::Rotation,
                    )]
                }
                Curve::Rotation(RotationCurve::Cubic(q)) => {
                    vec![SplineTrack::new(
                        Channel::CubicRotation(q.clone()),
                        TrackTarget::Rotation,
                    )]
                }
                Curve::Weights(ws) => ws
                    .iter()
                    .enumerate()
                    .map(|(i, s)| {
                        SplineTrack::new(
                            Channel::Scalar(s.clone()),
                            TrackTarget::MorphWeight(i as u32),
                        )
                    })
                    .collect(),
            };
            for t in tracks {
                world.spawn(t.on(target).in_clip(&c.name));
            }
        }
    }
    let active = chosen.map(|c| &asset.clips[c]);
    world.insert_resource(ActiveClip(active.map(|c| c.name.clone())));
    let mut clock = world.resource_mut::<Clock>();
    clock.loop_range = active
        .filter(|c| c.duration > 0.0)
        .map(|c| (0.0, c.duration));
    Ok(())
}
