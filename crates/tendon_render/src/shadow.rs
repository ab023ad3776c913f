//! The sun's shadow: its map (a depth texture sampled with a comparison sampler), the
//! sun's orthographic view of what casts shadows, and the pass that draws the casters
//! into the map.

use glam::Vec3;

use crate::draw_list::DrawList;
use crate::gpu_skin::GpuSkins;
use crate::passes::FrameGeometry;
use crate::pipelines::{DEPTH, Pipelines, SHADOW_SIZE};

/// The sun's shadow map and the comparison sampler the lit pass reads it with.
pub(crate) struct ShadowMap {
    pub(crate) texture: wgpu::Texture,
    pub(crate) sampler: wgpu::Sampler,
}

impl ShadowMap {
    /// A `SHADOW_SIZE`² depth map with a linear comparison sampler (bilinear PCF).
    pub(crate) fn new(device: &wgpu::Device) -> Self {
        Self {
            texture: device.create_texture(&wgpu::TextureDescriptor {
                label: Some("shadow map"),
                size: wgpu::Extent3d {
                    width: SHADOW_SIZE,
                    height: SHADOW_SIZE,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: DEPTH,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            }),
            sampler: device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("shadow"),
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                compare: Some(wgpu::CompareFunction::LessEqual),
                ..Default::default()
            }),
        }
    }
}

/// The sun's view of casters in `lo..hi` from direction `light` (unit, towards the
/// sun): an orthographic box around their bounding sphere, and one shadow-map texel's
/// size in metres.
pub(crate) fn sun_view(light: Vec3, lo: Vec3, hi: Vec3) -> (glam::Mat4, f32) {
    let center = (lo + hi) * 0.5;
    let r = ((hi - lo).length() * 0.5).max(1e-3);
    let up = if light.y.abs() > 0.99 {
        Vec3::Z
    } else {
        Vec3::Y
    };
    let view = glam::camera::rh::view::look_at_mat4(center + light * (2.0 * r), center, up);
    let proj = glam::camera::rh::proj::directx::orthographic(-r, r, -r, r, 0.01 * r, 6.0 * r);
    (proj * view, 2.0 * r / SHADOW_SIZE as f32)
}

/// What the shadow pass reads: the pipelines, the frame's uniform (its light view), the
/// frame's geometry and draw list, and the shader-skinned meshes' buffers.
pub(crate) struct ShadowPass<'a> {
    pub(crate) device: &'a wgpu::Device,
    pub(crate) pipelines: &'a Pipelines,
    pub(crate) uniform: &'a wgpu::Buffer,
    pub(crate) geometry: &'a FrameGeometry,
    pub(crate) list: &'a DrawList,
    pub(crate) skins: &'a GpuSkins,
}

impl ShadowPass<'_> {
    /// Draws every opaque caster of the scene pass (meshes, particles, shader-skinned
    /// meshes) into `map`, cleared first.
    pub(crate) fn run(&self, enc: &mut wgpu::CommandEncoder, map: &wgpu::TextureView) {
        let (p, g) = (self.pipelines, self.geometry);
        let frame = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &p.shadow_frame,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: self.uniform.as_entire_binding(),
            }],
        });
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("shadow"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: map,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &frame, &[]);
        pass.set_pipeline(&p.shadow);
        g.bind_meshes(&mut pass);
        for draw in self.list.scene.draws.iter().filter(|d| d.casts && !d.blend) {
            pass.draw_indexed(
                draw.first..draw.first + draw.count,
                0,
                draw.instance..draw.instance + 1,
            );
        }
        if !g.scene_spheres.is_empty() {
            pass.draw_indexed(g.sphere.clone(), g.sphere_base, g.scene_spheres.clone());
        }
        if let Some((_, shadow, _)) = &p.skinned {
            pass.set_pipeline(shadow);
            pass.set_bind_group(1, &p.empty, &[]);
            for (k, s) in self
                .list
                .skinned
                .iter()
                .enumerate()
                .filter(|(_, s)| !s.blend)
            {
                let Some(b) = self.skins.get(&s.key).filter(|b| b.index_count > 0) else {
                    continue;
                };
                pass.set_bind_group(2, &b.bind, &[]);
                pass.set_vertex_buffer(0, b.vertices.slice(..));
                pass.set_index_buffer(b.indices.slice(..), wgpu::IndexFormat::Uint32);
                let inst = g.skin_instances + k as u32;
                pass.draw_indexed(0..b.index_count, 0, inst..inst + 1);
            }
        }
    }
}
