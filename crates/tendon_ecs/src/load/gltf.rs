//! glTF assets into the ECS.

use std::collections::HashMap;

use bevy_ecs::hierarchy::ChildOf;
use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;
use bevy_transform::components::Transform;
use tendon_core::skin::PackedInfluences;
use tendon_io::gltf::{Asset, Curve, RotationCurve};

use super::LoadError;
use std::sync::Arc;

use tendon_core::animation::AnimationPlayer;

use crate::character::{Animator, Character, CharacterSkin, FollowClock, Joint};
use crate::clock::Clock;
use crate::skin::{MorphTargets, MorphWeights, SkinnedMesh};
use crate::tracks::{ActiveClip, Channel, SplineTrack, TrackTarget};

/// One primitive's morph-target deltas (positions, normals, tangents), shared by the
/// nodes that draw it.
type MorphDeltas = (
    Arc<[Vec<glam::Vec3>]>,
    Arc<[Vec<glam::Vec3>]>,
    Arc<[Vec<glam::Vec3>]>,
);

/// Spawns a loaded glTF asset. Each skin becomes a [`Character`] (its joints and the
/// nodes above them as one rig, every clip of the file as its clips, following the
/// [`Clock`]); every other node becomes an entity (parented as in the file), and a rig
/// node that carries something (a mesh, morph weights, a child outside the rig) gets a
/// [`Joint`] entity that follows its joint. Channels on other nodes, and morph
/// weights, become [`SplineTrack`]s in their clip. Each triangle primitive becomes a
/// [`SkinnedMesh`]: on its skin's character when the node has a skin, else following
/// its node rigidly.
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
            known: asset.clip_names(),
        })?),
    };
    let limit = crate::load::LoadLimits::of(world).max_vertices;
    let vertices: u64 = asset
        .nodes
        .iter()
        .filter_map(|n| n.mesh.and_then(|m| asset.meshes.get(m)))
        .flat_map(|m| &m.primitives)
        .map(|p| (p.positions.len() * (1 + p.targets.len())) as u64)
        .sum();
    if vertices > limit as u64 {
        return Err(LoadError::TooManyVertices {
            file: file.to_owned(),
            vertices,
            limit,
        });
    }
    // Skins play as characters: their joints (and the nodes above them) form each
    // character's rig, posed by one FK job; those nodes get no entity of their own
    // unless something hangs on them (a mesh, morph weights, a node outside the rig).
    let rigs: Vec<tendon_io::gltf::SkinRig> = (0..asset.skins.len())
        .filter_map(|s| asset.skin_rig(s))
        .collect();
    let mut in_rig: Vec<Option<(usize, u32)>> = vec![None; asset.nodes.len()];
    for (r, rig) in rigs.iter().enumerate() {
        for (j, &n) in rig.nodes.iter().enumerate() {
            in_rig[n].get_or_insert((r, j as u32));
        }
    }
    let characters: Vec<Entity> = rigs
        .iter()
        .enumerate()
        .map(|(r, rig)| {
            let (shared, skin) = super::character::character_parts(asset, rig, r);
            let e = world
                .spawn((
                    Name::new(asset.skins[r].name.clone()),
                    Transform::default(),
                    Character(Arc::new(shared)),
                    Animator(AnimationPlayer::playing(chosen.unwrap_or(0))),
                    FollowClock,
                ))
                .id();
            world.entity_mut(e).insert(CharacterSkin {
                character: Some(e),
                ..skin
            });
            e
        })
        .collect();
    let needs_entity = |i: usize| {
        let n = &asset.nodes[i];
        in_rig[i].is_none()
            || n.mesh.is_some()
            || !n.weights.is_empty()
            || n.children.iter().any(|&c| in_rig[c].is_none())
    };
    let nodes: Vec<Option<Entity>> = (0..asset.nodes.len())
        .map(|i| {
            if !needs_entity(i) {
                return None;
            }
            let n = &asset.nodes[i];
            let t = Transform {
                translation: n.rest.translation,
                rotation: n.rest.rotation,
                scale: n.rest.scale,
            };
            let mut e = world.spawn((Name::new(n.name.clone()), t));
            if let Some((r, j)) = in_rig[i] {
                // Follows its joint: world space, no parent.
                e.insert(Joint {
                    character: characters[r],
                    joint: j,
                });
            }
            if !n.weights.is_empty() {
                e.insert(MorphWeights(n.weights.clone()));
            }
            Some(e.id())
        })
        .collect();
    for (i, n) in asset.nodes.iter().enumerate() {
        if let (Some(e), Some(p), None) = (nodes[i], n.parent, in_rig[i])
            && let Some(parent) = nodes[p]
        {
            world.entity_mut(e).insert(ChildOf(parent));
        }
    }
    let colors = crate::mesh::MeshColor::of_materials(asset);
    let surfaces = crate::mesh::Surface::of_primitives(asset);
    // Every node drawing a mesh shares its primitives' bind data (skinned weights and
    // rigid ones apart, as nodes may draw one mesh both ways): made once, on first use.
    let mut shared: HashMap<(usize, usize, bool), SkinnedMesh> = HashMap::new();
    let mut morphs: HashMap<(usize, usize), MorphDeltas> = HashMap::new();
    for (i, n) in asset.nodes.iter().enumerate() {
        let Some((m, mesh)) = n.mesh.and_then(|m| Some((m, asset.meshes.get(m)?))) else {
            continue;
        };
        let Some(node) = nodes[i] else {
            continue;
        };
        let skin = n.skin.and_then(|s| characters.get(s).copied());
        for (k, p) in mesh.primitives.iter().enumerate() {
            let skinned = skin.is_some() && p.influences > 0;
            let owner = match skin {
                Some(s) if skinned => s,
                // Rigid: one influence, the node itself.
                _ => node,
            };
            let mut instance = shared
                .entry((m, k, skinned))
                .or_insert_with(|| {
                    let count = p.positions.len();
                    let weights = if skinned {
                        PackedInfluences::from_raw(
                            p.influences,
                            p.joints.clone(),
                            p.weights.clone(),
                        )
                    } else {
                        PackedInfluences::from_raw(1, vec![0; count], vec![1.0; count])
                    };
                    // Import checked weights and counts, so packing cannot fail; an
                    // empty primitive packs to nothing.
                    SkinnedMesh::new(
                        owner,
                        weights.unwrap_or_default(),
                        p.positions.clone(),
                        p.normals.clone(),
                        p.indices.clone(),
                    )
                })
                .clone();
            instance.skeleton = owner;
            let name = super::character::primitive_name(&n.name, k);
            let mut e = world.spawn((Name::new(name), instance));
            if let Some(&color) = p.material.and_then(|m| colors.get(m)) {
                e.insert(color);
            }
            if let Some(Some(surface)) = n.mesh.and_then(|m| surfaces.get(m)?.get(k)) {
                e.insert(surface.clone());
            }
            if !p.targets.is_empty() {
                let (positions, normals, tangents) = morphs.entry((m, k)).or_insert_with(|| {
                    (
                        p.targets.iter().map(|t| t.positions.clone()).collect(),
                        p.targets.iter().map(|t| t.normals.clone()).collect(),
                        p.targets.iter().map(|t| t.tangents.clone()).collect(),
                    )
                });
                e.insert(
                    MorphTargets::new(node, positions.clone(), normals.clone())
                        .with_tangents(tangents.clone()),
                );
            }
        }
    }
    for c in &asset.clips {
        for ch in &c.channels {
            // A rig's joints play from their character's clips (morph weights do not).
            let skeletal = !matches!(ch.curve, Curve::Weights(_)) && in_rig[ch.node].is_some();
            let Some(target) = nodes[ch.node].filter(|_| !skeletal) else {
                continue;
            };
            let tracks = curve_tracks(&ch.curve);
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

/// The [`SplineTrack`]s that play a glTF channel's curve on a node entity (one per morph
/// target for weights), not yet bound to the entity or a clip.
pub fn curve_tracks(curve: &Curve) -> Vec<SplineTrack> {
    match curve {
        Curve::Translation(s) => vec![SplineTrack::new(
            Channel::Vector(s.clone()),
            TrackTarget::Translation,
        )],
        Curve::Scale(s) => vec![SplineTrack::new(
            Channel::Vector(s.clone()),
            TrackTarget::Scale,
        )],
        Curve::Rotation(RotationCurve::Quat(q)) => vec![SplineTrack::new(
            Channel::Rotation(q.clone()),
            TrackTarget::Rotation,
        )],
        Curve::Rotation(RotationCurve::Cubic(q)) => vec![SplineTrack::new(
            Channel::CubicRotation(q.clone()),
            TrackTarget::Rotation,
        )],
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
    }
}
