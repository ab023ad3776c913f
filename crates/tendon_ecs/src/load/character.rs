//! glTF skins as [`Character`]s: one entity per instance, its clips shared.

use std::sync::Arc;

use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;
use bevy_transform::components::Transform;
use glam::Affine3A;
use tendon_core::animation::AnimationPlayer;
use tendon_core::skin::PackedInfluences;
use tendon_io::gltf::{Asset, SkinRig};

use super::LoadError;
use crate::character::{Animator, Character, CharacterAsset, CharacterSkin};
use crate::skin::SkinnedMesh;

/// A glTF skin ready to be spawned many times: the shared [`CharacterAsset`] (rig,
/// clips) and the skinned meshes each instance gets a copy of.
#[derive(Debug, Clone)]
pub struct CharacterTemplate {
    /// What every instance shares.
    pub asset: Arc<CharacterAsset>,
    /// The character's name.
    pub name: String,
    skin: CharacterSkin,
    meshes: Vec<(
        String,
        SkinnedMesh,
        Option<crate::mesh::MeshColor>,
        Option<crate::mesh::Surface>,
    )>,
}

impl CharacterTemplate {
    /// Skin `skin` of `asset` (named `file` in errors) with every mesh drawn with it,
    /// and every clip of the file.
    pub fn from_gltf(asset: &Asset, file: &str, skin: usize) -> Result<Self, LoadError> {
        let rig = asset.skin_rig(skin).ok_or_else(|| LoadError::NoSkin {
            file: file.to_owned(),
            skin,
            skins: asset.skins.len(),
        })?;
        let (shared, character_skin) = character_parts(asset, &rig, skin);
        let mut meshes = Vec::new();
        let colors = crate::mesh::MeshColor::of_materials(asset);
        let surfaces = crate::mesh::Surface::of_primitives(asset);
        for n in asset.nodes.iter().filter(|n| n.skin == Some(skin)) {
            let Some(mesh) = n.mesh.and_then(|m| asset.meshes.get(m)) else {
                continue;
            };
            for (k, p) in mesh.primitives.iter().enumerate() {
                if p.influences == 0 {
                    continue;
                }
                // Import checked weights and counts: packing cannot fail.
                let weights =
                    PackedInfluences::from_raw(p.influences, p.joints.clone(), p.weights.clone())
                        .unwrap_or_default();
                let name = primitive_name(&n.name, k);
                meshes.push((
                    name,
                    SkinnedMesh::new(
                        Entity::PLACEHOLDER,
                        weights,
                        p.positions.clone(),
                        p.normals.clone(),
                        p.indices.clone(),
                    ),
                    p.material.and_then(|m| colors.get(m).copied()),
                    n.mesh.and_then(|m| surfaces.get(m)?.get(k)?.clone()),
                ));
            }
        }
        Ok(Self {
            asset: Arc::new(shared),
            name: asset.skins[skin].name.clone(),
            skin: character_skin,
            meshes,
        })
    }

    /// Spawns one instance at `at`, playing clip `clip` (looping) from its start.
    /// Returns the character entity; its meshes are entities of their own, skinned to a
    /// [`CharacterSkin`] on the character.
    pub fn spawn(&self, world: &mut World, at: Transform, clip: usize) -> Entity {
        let character = world
            .spawn((
                Name::new(self.name.clone()),
                at,
                Character(self.asset.clone()),
                Animator(AnimationPlayer::playing(clip)),
            ))
            .id();
        world.entity_mut(character).insert(CharacterSkin {
            character: Some(character),
            ..self.skin.clone()
        });
        for (name, mesh, color, surface) in &self.meshes {
            let mut mesh = mesh.clone();
            mesh.skeleton = character;
            let mut e = world.spawn((Name::new(name.clone()), mesh));
            if let Some(color) = color {
                e.insert(*color);
            }
            if let Some(surface) = surface {
                e.insert(surface.clone());
            }
        }
        character
    }
}

/// What a glTF skin's characters share (its rig, every clip of the file, their
/// markers) and the skin that meshes bind to (not yet on a character).
pub(super) fn character_parts(
    asset: &Asset,
    rig: &SkinRig,
    skin: usize,
) -> (CharacterAsset, CharacterSkin) {
    let clips = (0..asset.clips.len())
        .filter_map(|c| asset.rig_clip(rig, c).map(Arc::new))
        .collect();
    let shared = CharacterAsset {
        rig: rig.rig.clone(),
        clips,
        markers: file_markers(asset),
        walks_by_tracks: false,
    };
    let inverse_bind = asset.skins.get(skin).map_or_else(Vec::new, |s| {
        s.inverse_bind
            .iter()
            .map(|m| Affine3A::from_mat4(*m))
            .collect()
    });
    let skin = CharacterSkin {
        character: None,
        joints: rig.skin_joints.clone(),
        inverse_bind,
    };
    (shared, skin)
}

/// A mesh primitive's entity name: the node's, with `/k` after the first.
pub(super) fn primitive_name(node: &str, k: usize) -> String {
    if k == 0 {
        node.to_owned()
    } else {
        format!("{node}/{k}")
    }
}

/// Every clip's markers from the file (`extras.markers`), in clip order.
fn file_markers(asset: &Asset) -> Vec<Vec<tendon_core::animation::Marker>> {
    asset
        .clips
        .iter()
        .map(|c| {
            c.markers
                .iter()
                .map(|(name, time)| tendon_core::animation::Marker {
                    name: name.clone(),
                    time: *time,
                })
                .collect()
        })
        .collect()
}
