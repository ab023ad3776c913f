//! The frame's geometry on the GPU and its colour passes: the scene (sky, opaque
//! meshes, particles, shader-skinned meshes, lines, then blended draws far to near),
//! and the overlays over it with a fresh depth buffer.

use std::ops::Range;

use glam::Vec3;
use wgpu::util::DeviceExt;

use crate::draw_list::{Draw, DrawList, Pass};
use crate::gpu_skin::GpuSkins;
use crate::materials::{MaterialKey, Materials};
use crate::pipelines::Pipelines;
use crate::vertex::{Instance, Vertex};

/// A buffer holding `bytes` (wgpu refuses empty buffers: an empty one holds one zeroed
/// element).
pub(crate) fn buffer(d: &wgpu::Device, bytes: &[u8], usage: wgpu::BufferUsages) -> wgpu::Buffer {
    d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: if bytes.is_empty() { &[0u8; 32] } else { bytes },
        usage,
    })
}

/// A draw list's vertices, indices, instances and lines uploaded for one frame, with
/// one sphere mesh after the list's vertices (instanced for particles, joints and
/// handles) and the ranges each pass draws.
pub(crate) struct FrameGeometry {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    instances: wgpu::Buffer,
    lines: wgpu::Buffer,
    /// The sphere's indices, and where its vertices start.
    pub(crate) sphere: Range<u32>,
    pub(crate) sphere_base: i32,
    /// The sphere instances of the scene pass and of the overlay pass.
    pub(crate) scene_spheres: Range<u32>,
    pub(crate) over_spheres: Range<u32>,
    /// The first instance of the shader-skinned meshes (one each, in list order).
    pub(crate) skin_instances: u32,
    /// The line vertices of each pass.
    pub(crate) scene_lines: Range<u32>,
    pub(crate) over_lines: Range<u32>,
}

impl FrameGeometry {
    /// Uploads `list`'s geometry (taking its vertex, index, instance and line lists).
    pub(crate) fn upload(d: &wgpu::Device, list: &mut DrawList) -> Self {
        let (sp, si) = tendon_core::shapes::uv_sphere(1.0, 8, 12);
        let mut vertices = std::mem::take(&mut list.vertices);
        let mut indices = std::mem::take(&mut list.indices);
        let sphere_base = vertices.len() as i32;
        let sphere_first = indices.len() as u32;
        vertices.extend(
            sp.iter()
                .map(|&p| Vertex::plain(p, p.normalize_or(Vec3::Y))),
        );
        indices.extend(&si);
        let mut instances = std::mem::take(&mut list.instances);
        let scene_spheres =
            instances.len() as u32..(instances.len() + list.scene.spheres.len()) as u32;
        instances.extend(&list.scene.spheres);
        let over_spheres =
            instances.len() as u32..(instances.len() + list.over.spheres.len()) as u32;
        instances.extend(&list.over.spheres);
        let skin_instances = instances.len() as u32;
        instances.extend(list.skinned.iter().map(|s| Instance {
            offset: [0.0; 3],
            scale: 1.0,
            color: s.tint,
        }));
        let mut lines = std::mem::take(&mut list.lines);
        let scene_lines = 0..lines.len() as u32;
        lines.extend(&list.over_lines);
        let over_lines = scene_lines.end..lines.len() as u32;
        Self {
            vertices: buffer(
                d,
                bytemuck::cast_slice(&vertices),
                wgpu::BufferUsages::VERTEX,
            ),
            indices: buffer(d, bytemuck::cast_slice(&indices), wgpu::BufferUsages::INDEX),
            instances: buffer(
                d,
                bytemuck::cast_slice(&instances),
                wgpu::BufferUsages::VERTEX,
            ),
            lines: buffer(d, bytemuck::cast_slice(&lines), wgpu::BufferUsages::VERTEX),
            sphere: sphere_first..sphere_first + si.len() as u32,
            sphere_base,
            scene_spheres,
            over_spheres,
            skin_instances,
            scene_lines,
            over_lines,
        }
    }

    /// Binds the list's vertices, instances and indices.
    pub(crate) fn bind_meshes(&self, pass: &mut wgpu::RenderPass) {
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_vertex_buffer(1, self.instances.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
    }
}

/// The multisampled colour and depth targets of a frame's colour passes, and the
/// single-sample view the last pass resolves into.
pub(crate) struct ColourTargets<'a> {
    pub(crate) msaa: wgpu::TextureView,
    pub(crate) depth: wgpu::TextureView,
    pub(crate) resolve: &'a wgpu::TextureView,
}

/// What the colour passes of one frame read.
pub(crate) struct ColourPasses<'a> {
    pub(crate) pipelines: &'a Pipelines,
    /// The frame's bind group: its uniform, the shadow map and its sampler.
    pub(crate) frame: &'a wgpu::BindGroup,
    pub(crate) geometry: &'a FrameGeometry,
    pub(crate) list: &'a DrawList,
    pub(crate) skins: &'a GpuSkins,
    pub(crate) materials: &'a Materials,
    /// The background colour (behind the sky, where there is none).
    pub(crate) background: [f64; 3],
    /// Whether the sky backdrop is drawn first.
    pub(crate) sky: bool,
    /// Whether the scene is drawn in the flat look's lean stages.
    pub(crate) flat: bool,
    /// The camera's position, for ordering blended draws.
    pub(crate) eye: Vec3,
}

impl ColourPasses<'_> {
    /// Whether the overlay pass draws anything.
    fn has_overlays(&self) -> bool {
        !(self.list.over.draws.is_empty()
            && self.geometry.over_spheres.is_empty()
            && self.geometry.over_lines.is_empty())
    }

    /// The scene pass, then the overlay pass where there are overlays; the last of them
    /// resolves into the target.
    pub(crate) fn run(&self, enc: &mut wgpu::CommandEncoder, targets: &ColourTargets) {
        let overlays = self.has_overlays();
        self.pass(enc, targets, false, !overlays);
        if overlays {
            self.pass(enc, targets, true, true);
        }
    }

    /// The scene pass (`over` false: cleared to the background) or the overlay pass
    /// (over what the scene drew, with a fresh depth buffer); `last` resolves.
    fn pass(
        &self,
        enc: &mut wgpu::CommandEncoder,
        targets: &ColourTargets,
        over: bool,
        last: bool,
    ) {
        let (g, p) = (self.geometry, self.pipelines);
        let [r, gr, b] = self.background;
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(if over { "overlays" } else { "scene" }),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &targets.msaa,
                depth_slice: None,
                resolve_target: last.then_some(targets.resolve),
                ops: wgpu::Operations {
                    load: if over {
                        wgpu::LoadOp::Load
                    } else {
                        wgpu::LoadOp::Clear(wgpu::Color {
                            r,
                            g: gr,
                            b,
                            a: 1.0,
                        })
                    },
                    store: if last {
                        wgpu::StoreOp::Discard
                    } else {
                        wgpu::StoreOp::Store
                    },
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, self.frame, &[]);
        if !over && self.sky {
            pass.set_pipeline(&p.sky);
            pass.draw(0..3, 0..1);
        }
        let (list, spheres, line_range): (&Pass, _, _) = if over {
            (
                &self.list.over,
                g.over_spheres.clone(),
                g.over_lines.clone(),
            )
        } else {
            (
                &self.list.scene,
                g.scene_spheres.clone(),
                g.scene_lines.clone(),
            )
        };
        let sphere_material = if over {
            MaterialKey::Flat
        } else {
            MaterialKey::Plain
        };
        let draws = self.far_first(&list.draws);
        let opaque = draws.iter().take_while(|d| !d.blend).count();
        let (opaque_draws, blended_draws) = draws.split_at(opaque);
        // The flat look draws its scene with its own lean stages.
        let flat_scene = self.flat && !over;
        pass.set_pipeline(if flat_scene {
            &p.lit.flat
        } else {
            &p.lit.opaque
        });
        g.bind_meshes(&mut pass);
        self.draw_meshes(&mut pass, opaque_draws);
        if !spheres.is_empty()
            && let Some(m) = self.materials.bind(sphere_material)
        {
            pass.set_bind_group(1, m, &[]);
            pass.draw_indexed(g.sphere.clone(), g.sphere_base, spheres);
        }
        if !over {
            self.draw_skinned(&mut pass, false, flat_scene);
        }
        if !line_range.is_empty() {
            pass.set_pipeline(&p.lines);
            pass.set_vertex_buffer(0, g.lines.slice(..));
            pass.draw(line_range, 0..1);
        }
        if !blended_draws.is_empty() {
            pass.set_pipeline(&p.lit.blend);
            g.bind_meshes(&mut pass);
            self.draw_meshes(&mut pass, blended_draws);
        }
        if !over {
            self.draw_skinned(&mut pass, true, flat_scene);
        }
    }

    /// `draws` with the blended ones after the opaque ones, the farthest first.
    fn far_first(&self, draws: &[Draw]) -> Vec<Draw> {
        let mut order: Vec<Draw> = draws.to_vec();
        order.sort_by(|a, b| {
            let key = |d: &Draw| (d.blend, -(d.center - self.eye).length_squared());
            let (ka, kb) = (key(a), key(b));
            ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
        });
        order
    }

    /// The list's meshes in `draws`, each with its material (the pipeline and buffers
    /// bound).
    fn draw_meshes(&self, pass: &mut wgpu::RenderPass, draws: &[Draw]) {
        for draw in draws {
            let Some(m) = self.materials.bind(draw.material) else {
                continue;
            };
            pass.set_bind_group(1, m, &[]);
            pass.draw_indexed(
                draw.first..draw.first + draw.count,
                0,
                draw.instance..draw.instance + 1,
            );
        }
    }

    /// The shader-skinned meshes that are blended (or not), each from its own buffers.
    fn draw_skinned(&self, pass: &mut wgpu::RenderPass, blend: bool, flat: bool) {
        let Some((lit, _, _)) = &self.pipelines.skinned else {
            return;
        };
        pass.set_pipeline(if blend {
            &lit.blend
        } else if flat {
            &lit.flat
        } else {
            &lit.opaque
        });
        for (k, s) in self
            .list
            .skinned
            .iter()
            .enumerate()
            .filter(|(_, s)| s.blend == blend)
        {
            let (Some(b), Some(m)) = (
                self.skins.get(&s.key).filter(|b| b.index_count > 0),
                self.materials.bind(s.material),
            ) else {
                continue;
            };
            pass.set_bind_group(1, m, &[]);
            pass.set_bind_group(2, &b.bind, &[]);
            pass.set_vertex_buffer(0, b.vertices.slice(..));
            pass.set_index_buffer(b.indices.slice(..), wgpu::IndexFormat::Uint32);
            let inst = self.geometry.skin_instances + k as u32;
            pass.draw_indexed(0..b.index_count, 0, inst..inst + 1);
        }
    }
}
