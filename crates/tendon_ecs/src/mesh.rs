//! What meshes look like: rigid meshes at their entity's transform ([`RigidMesh`]),
//! and the colour ([`MeshColor`]) and glTF surface ([`Surface`]) a renderer draws any
//! mesh or emitter with.

use bevy_ecs::prelude::*;
use bevy_transform::components::Transform;
use glam::Vec3;

/// A rigid mesh, local to its entity's transform (floors, walls, props).
#[derive(Component, Debug, Clone, Default)]
#[require(Transform)]
pub struct RigidMesh {
    /// Positions.
    pub positions: Vec<Vec3>,
    /// Unit normals (may be empty).
    pub normals: Vec<Vec3>,
    /// Triangles.
    pub indices: Vec<u32>,
}

/// The colour a mesh or an emitter's particles are drawn with, linear RGBA: a glTF
/// primitive's material base colour factor, times the mean colour of its base colour
/// texture (the renderer does not sample textures yet), or a js3d instance's constant
/// albedo. Those without one take the renderer's style colour.
#[derive(Component, Debug, Clone, Copy, PartialEq)]
pub struct MeshColor(pub [f32; 4]);

impl MeshColor {
    /// The colour of each of `asset`'s materials, in order: a texture's mean is taken
    /// once per material, however many primitives share it.
    pub fn of_materials(asset: &tendon_io::gltf::Asset) -> Vec<Self> {
        asset
            .materials
            .iter()
            .map(|m| {
                let texture = m
                    .base_color_texture
                    .and_then(|t| asset.images.get(t.image)?.as_ref())
                    .map_or([1.0; 4], tendon_io::gltf::Image::mean_linear);
                Self(std::array::from_fn(|c| m.base_color[c] * texture[c]))
            })
            .collect()
    }
}

/// How a mesh's surface looks beyond its [`MeshColor`]: its glTF material and the
/// images the material reads (shared by every mesh and instance of one file), and the
/// mesh's texture coordinates, tangents and vertex colours, one per vertex (shared by the
/// instances of one mesh; empty when the file has none). A renderer uploads each image
/// once however many meshes use it.
#[derive(Component, Debug, Clone)]
pub struct Surface {
    /// The material.
    pub material: std::sync::Arc<tendon_io::gltf::Material>,
    /// The file's images, as the material's texture references index them (`None`
    /// for one that could not be decoded: its factor alone applies).
    pub images: std::sync::Arc<[Option<tendon_io::gltf::Image>]>,
    /// TEXCOORD_0 per vertex.
    pub uvs: std::sync::Arc<[glam::Vec2]>,
    /// Bind-pose tangents per vertex, the bitangent's sign in `w` (empty without a
    /// normal map; see [`Primitive::tangents`](tendon_io::gltf::Primitive::tangents)).
    /// A renderer carries them as it carries the normals: skinned, or by the mesh's
    /// transform.
    pub tangents: std::sync::Arc<[glam::Vec4]>,
    /// COLOR_0 per vertex, linear RGBA.
    pub colors: std::sync::Arc<[[f32; 4]]>,
}

impl Surface {
    /// The surface of every primitive of `asset` that has a material, per mesh and
    /// primitive (`None` without one): materials and images shared between them.
    pub fn of_primitives(asset: &tendon_io::gltf::Asset) -> Vec<Vec<Option<Self>>> {
        use std::sync::Arc;
        let images: Arc<[Option<tendon_io::gltf::Image>]> = asset.images.clone().into();
        let materials: Vec<Arc<tendon_io::gltf::Material>> =
            asset.materials.iter().cloned().map(Arc::new).collect();
        asset
            .meshes
            .iter()
            .map(|m| {
                m.primitives
                    .iter()
                    .map(|p| {
                        Some(Self {
                            material: materials.get(p.material?)?.clone(),
                            images: images.clone(),
                            uvs: p.uvs.clone().into(),
                            tangents: p.tangents.clone().into(),
                            colors: p.colors.clone().into(),
                        })
                    })
                    .collect()
            })
            .collect()
    }
}
