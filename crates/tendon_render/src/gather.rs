//! The world gathered into a [`DrawList`]: skinned meshes (their buffers prepared for
//! the shader, or skinned on the CPU), rigid meshes, particles, the ground and the
//! overlays.

use glam::{Vec3, Vec4};
use tendon_core::skin::{blend_morph_targets, skin_tangents};
use tendon_ecs::bevy_ecs::prelude::*;
use tendon_ecs::bevy_transform::components::GlobalTransform;
use tendon_ecs::{Emitter, MeshColor, MorphTargets, MorphWeights, RigidMesh, SkinnedMesh, Surface};

use crate::draw_list::{DrawList, Shading, SkinnedDraw};
use crate::framing::bounds;
use crate::gpu_skin::GpuSkins;
use crate::materials::{MaterialKey, Materials};
use crate::overlay;
use crate::pipelines::Pipelines;
use crate::style::{Look, Style};

/// What `world` draws in `style`; meshes the shader skins get their buffers in `skins`
/// (where `pipelines` can skin), materials theirs in `materials`.
pub(crate) fn gather(
    (d, q): (&wgpu::Device, &wgpu::Queue),
    pipelines: &Pipelines,
    world: &mut World,
    style: &Style,
    skins: &mut GpuSkins,
    materials: &mut Materials,
) -> DrawList {
    let mut s = DrawList::default();
    let layout = &pipelines.material;
    let shader = match &pipelines.skinned {
        Some((_, _, layout)) if style.gpu_skinning => Some(layout),
        _ => None,
    };
    let standard = style.look == Look::Standard;
    for key in [MaterialKey::Plain, MaterialKey::Ground, MaterialKey::Flat] {
        materials.builtin(d, layout, key);
    }
    let skin = [style.skin[0], style.skin[1], style.skin[2], 1.0];
    let world_id = world.id();
    let mut query = world.query::<(
        Entity,
        &SkinnedMesh,
        Option<&MorphTargets>,
        Option<&MeshColor>,
        Option<&Surface>,
    )>();
    for (e, m, targets, own, surface) in query.iter(world) {
        // A material's colour where the mesh has one, the style's otherwise; in the
        // standard look a file's material shades it all.
        let color = own.map_or(skin, |c| c.0);
        let file = surface.filter(|_| standard);
        let (tint, material, blend) = match file {
            Some(f) => (
                [1.0; 4],
                materials.surface(d, q, layout, f),
                f.material.alpha == tendon_io::gltf::AlphaMode::Blend,
            ),
            None => (color, MaterialKey::Plain, false),
        };
        let on_gpu = shader.is_some_and(|skin_layout| {
            let morph = targets.map(|t| {
                let w = world.get::<MorphWeights>(t.weights);
                (t, w.map_or(&[][..], |w| &w.0[..]))
            });
            let key = (world_id, e);
            skins.prepare(d, q, skin_layout, key, m, morph, file)
        });
        if on_gpu {
            s.skinned.push(SkinnedDraw {
                key: (world_id, e),
                tint,
                material,
                blend,
            });
            // Bounds for the sun: the bind box carried by every joint's transform.
            let bind = m
                .bind_positions
                .iter()
                .fold(None, |b: Option<(Vec3, Vec3)>, &p| {
                    Some(b.map_or((p, p), |(lo, hi)| (lo.min(p), hi.max(p))))
                });
            if let Some((lo, hi)) = bind {
                for a in m.palette() {
                    for c in corners(lo, hi) {
                        s.cast(a.transform_point3(c));
                    }
                }
            }
        } else {
            // A normal-mapped surface's tangents, morphed and skinned as its normals
            // were.
            let mut tangents = Vec::new();
            if let Some(f) = file.filter(|f| f.tangents.len() == m.bind_positions.len()) {
                let morph = targets.filter(|t| !t.tangents.is_empty()).map(|t| {
                    let w = world.get::<MorphWeights>(t.weights);
                    morphed_tangents(&f.tangents, t, w.map_or(&[][..], |w| &w.0[..]))
                });
                let bind = morph.as_deref().unwrap_or(&f.tangents[..]);
                tangents.resize(bind.len(), Vec4::ZERO);
                let skinned = skin_tangents(m.palette(), &m.weights, bind, &mut tangents);
                if skinned.is_err() {
                    tangents.clear();
                }
            }
            let shading = Shading {
                tint,
                material,
                uvs: file.map_or(&[][..], |f| &f.uvs[..]),
                colors: file.map_or(&[][..], |f| &f.colors[..]),
                tangents: &tangents,
                blend,
                casts: true,
            };
            s.push_mesh(&m.positions, &m.normals, &m.indices, &shading);
        }
    }
    let mut rigid = world.query::<(&RigidMesh, &GlobalTransform, Option<&MeshColor>)>();
    for (m, g, own) in rigid.iter(world) {
        let a = g.affine();
        let p: Vec<Vec3> = m.positions.iter().map(|&v| a.transform_point3(v)).collect();
        let n: Vec<Vec3> = if m.normals.len() == m.positions.len() {
            m.normals
                .iter()
                .map(|&v| a.transform_vector3(v).normalize_or(Vec3::Y))
                .collect()
        } else {
            tendon_core::shapes::vertex_normals(&p, &m.indices)
        };
        let color = own.map_or(style.rigid, |c| [c.0[0], c.0[1], c.0[2]]);
        s.push_mesh(&p, &n, &m.indices, &Shading::plain(color));
    }
    let c = style.particles;
    let particles = [c[0], c[1], c[2], 1.0];
    let mut emitters = world.query::<(&Emitter, Option<&MeshColor>)>();
    for (e, own) in emitters.iter(world) {
        let color = own.map_or(particles, |c| c.0);
        let r = e.system.params().radius;
        s.push_spheres(
            e.system.particles.iter().map(|p| (p.position, r, color)),
            false,
        );
    }
    // The bounds of what is drawn, taken once for the ground and the overlays.
    let drawn = if style.ground.is_some() || style.overlays.any() {
        bounds(world)
    } else {
        None
    };
    if let (Some(color), Some((lo, hi))) = (style.ground, drawn) {
        s.push_ground(lo, hi, color);
    }
    overlay::gather(world, &style.overlays, drawn, &mut s);
    s
}

/// The corners of the box `lo..hi`.
fn corners(lo: Vec3, hi: Vec3) -> [Vec3; 8] {
    std::array::from_fn(|k| {
        Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        )
    })
}

/// Bind tangents with morph `targets`' tangent deltas added at `weights`
/// ([`blend_morph_targets`]' rule); the bitangent signs stay.
fn morphed_tangents(tangents: &[Vec4], targets: &MorphTargets, weights: &[f32]) -> Vec<Vec4> {
    let mut xyz: Vec<Vec3> = tangents.iter().map(|t| t.truncate()).collect();
    blend_morph_targets(
        &mut xyz,
        targets.tangents.iter().map(Vec::as_slice),
        weights,
    );
    xyz.iter()
        .zip(tangents)
        .map(|(v, t)| v.extend(t.w))
        .collect()
}
