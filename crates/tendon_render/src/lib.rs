//! Tendon's wgpu renderer, headless: frames of a Tendon world as images, on any Vulkan,
//! Metal or DX12 adapter, including Mesa's software Vulkan driver (lavapipe) on a
//! machine with no GPU.
//!
//! It draws what the world holds after a tick: skinned meshes (as the Skin set left
//! them, world space), rigid meshes at their transforms, and particles as instanced
//! spheres; depth-tested, 4× MSAA, sRGB, one directional light plus ambient.

#![warn(missing_docs)]

pub use image;

use bevy_ecs_reexport::*;
use glam::{Mat4, Vec3};
use tendon_ecs::{Emitter, Mesh, SkinnedMesh};

mod bevy_ecs_reexport {
    pub use tendon_ecs::bevy_ecs::prelude::*;
    pub use tendon_ecs::bevy_transform::components::GlobalTransform;
}

/// Why a frame could not be made.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No graphics adapter (no GPU and no software Vulkan driver).
    #[error(
        "no graphics adapter: {0} (on a machine without a GPU, install Mesa's software Vulkan driver: mesa-vulkan-drivers libvulkan1)"
    )]
    NoAdapter(String),
    /// The adapter refused a device.
    #[error("the graphics device could not be created: {0}")]
    Device(String),
    /// A size of zero or over the adapter's limit.
    #[error("frame size {0}x{1} is not supported (1 to {2} pixels a side)")]
    Size(u32, u32, u32),
}

/// Where the camera is and what it sees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub eye: Vec3,
    /// Point looked at.
    pub target: Vec3,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

impl Camera {
    /// A camera that frames the box `min..max` from direction `from` (towards the eye).
    pub fn framing(min: Vec3, max: Vec3, from: Vec3) -> Self {
        let center = (min + max) * 0.5;
        let radius = ((max - min).length() * 0.5).max(0.1);
        let fov_y = 40f32.to_radians();
        let distance = radius / (fov_y * 0.5).sin() * 1.05;
        Self {
            eye: center + from.normalize_or(Vec3::Z) * distance,
            target: center,
            fov_y,
        }
    }

    /// The view-projection matrix for an image of `width` × `height`.
    pub fn view_proj(&self, width: u32, height: u32) -> Mat4 {
        let up = if (self.eye - self.target).normalize_or(Vec3::Z).y.abs() > 0.99 {
            Vec3::Z
        } else {
            Vec3::Y
        };
        let dist = (self.eye - self.target).length().max(1e-3);
        // wgpu's clip space: depth 0 to 1, y up (the DirectX convention).
        let proj = glam::camera::rh::proj::directx::perspective(
            self.fov_y,
            width as f32 / height.max(1) as f32,
            dist * 0.01,
            dist * 10.0,
        );
        proj * glam::camera::rh::view::look_at_mat4(self.eye, self.target, up)
    }

    /// Where world point `p` lands in an image of `width` × `height` (pixels from the top
    /// left), or `None` behind the camera.
    pub fn project(&self, p: Vec3, width: u32, height: u32) -> Option<(f32, f32)> {
        let c = self.view_proj(width, height) * p.extend(1.0);
        (c.w > 0.0).then(|| {
            let ndc = c.truncate() / c.w;
            (
                (ndc.x + 1.0) * 0.5 * width as f32,
                (1.0 - ndc.y) * 0.5 * height as f32,
            )
        })
    }
}

/// Colours of what is drawn, linear RGB.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Style {
    /// Background.
    pub background: [f64; 3],
    /// Skinned meshes.
    pub skin: [f32; 3],
    /// Rigid meshes.
    pub rigid: [f32; 3],
    /// Particles.
    pub particles: [f32; 3],
    /// Direction towards the light.
    pub light: Vec3,
    /// Ambient share of the colour (0 to 1).
    pub ambient: f32,
}

impl Default for Style {
    fn default() -> Self {
        Self {
            background: [0.02, 0.02, 0.03],
            skin: [0.8, 0.45, 0.3],
            rigid: [0.55, 0.55, 0.55],
            particles: [0.1, 0.35, 1.0],
            light: Vec3::new(0.4, 1.0, 0.6),
            ambient: 0.25,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Instance {
    offset: [f32; 3],
    scale: f32,
    color: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FrameUniform {
    view_proj: [f32; 16],
    light_dir: [f32; 4],
    ambient: [f32; 4],
}

/// Everything of a world that is drawn, gathered on the CPU.
#[derive(Default)]
struct Scene {
    vertices: Vec<Vertex>,
    indices: Vec<u32>,
    /// `(first index, index count, instance)` per mesh.
    draws: Vec<(u32, u32, u32)>,
    instances: Vec<Instance>,
    /// Instanced spheres: first instance and count.
    spheres: (u32, u32),
    sphere_range: (u32, u32, i32),
}

/// A headless renderer: an adapter, a device and one pipeline.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    /// The adapter, for logs (`name (backend)`).
    pub adapter: String,
    max_size: u32,
}

const COLOR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const SAMPLES: u32 = 4;

impl Renderer {
    /// Any adapter the system has (a GPU, or lavapipe).
    pub fn new() -> Result<Self, RenderError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("tendon"),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .map_err(|e| RenderError::Device(e.to_string()))?;
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("tendon lit"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("tendon"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let vertex_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
        let instance_attrs = wgpu::vertex_attr_array![2 => Float32x3, 3 => Float32, 4 => Float32x4];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("tendon lit"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[
                    Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<Vertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &vertex_attrs,
                    }),
                    Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<Instance>() as u64,
                        step_mode: wgpu::VertexStepMode::Instance,
                        attributes: &instance_attrs,
                    }),
                ],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState {
                count: SAMPLES,
                ..Default::default()
            },
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(COLOR.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        Ok(Self {
            max_size: device.limits().max_texture_dimension_2d,
            device,
            queue,
            pipeline,
            layout,
            adapter: format!("{} ({:?})", info.name, info.backend),
        })
    }

    fn gather(world: &mut World, style: &Style) -> Scene {
        let mut s = Scene::default();
        let add = |s: &mut Scene, p: &[Vec3], n: &[Vec3], idx: &[u32], color: [f32; 3]| {
            let base = s.vertices.len() as u32;
            let first = s.indices.len() as u32;
            s.vertices.extend(
                p.iter()
                    .zip(n.iter().chain(std::iter::repeat(&Vec3::Y)))
                    .map(|(p, n)| Vertex {
                        position: p.to_array(),
                        normal: n.to_array(),
                    }),
            );
            s.indices.extend(
                idx.iter()
                    .filter(|&&i| (i as usize) < p.len())
                    .map(|&i| base + i),
            );
            s.instances.push(Instance {
                offset: [0.0; 3],
                scale: 1.0,
                color: [color[0], color[1], color[2], 1.0],
            });
            let count = s.indices.len() as u32 - first;
            s.draws.push((first, count, s.instances.len() as u32 - 1));
        };
        for m in world.query::<&SkinnedMesh>().iter(world) {
            add(&mut s, &m.positions, &m.normals, &m.indices, style.skin);
        }
        for (m, g) in world.query::<(&Mesh, &GlobalTransform)>().iter(world) {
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
            add(&mut s, &p, &n, &m.indices, style.rigid);
        }
        let (sp, si) = tendon_core::shapes::uv_sphere(1.0, 6, 8);
        let sn: Vec<Vec3> = sp.iter().map(|v| v.normalize_or(Vec3::Y)).collect();
        let base = s.vertices.len() as i32;
        let first = s.indices.len() as u32;
        s.vertices.extend(sp.iter().zip(&sn).map(|(p, n)| Vertex {
            position: p.to_array(),
            normal: n.to_array(),
        }));
        s.indices.extend(&si);
        s.sphere_range = (first, si.len() as u32, base);
        let start = s.instances.len() as u32;
        for e in world.query::<&Emitter>().iter(world) {
            let r = e.system.params().radius;
            let c = style.particles;
            s.instances
                .extend(e.system.particles.iter().map(|p| Instance {
                    offset: p.position.to_array(),
                    scale: r,
                    color: [c[0], c[1], c[2], 1.0],
                }));
        }
        s.spheres = (start, s.instances.len() as u32 - start);
        s
    }

    /// Draws `world` as `camera` sees it into an sRGB image.
    pub fn render(
        &self,
        world: &mut World,
        camera: &Camera,
        style: &Style,
        width: u32,
        height: u32,
    ) -> Result<image::RgbaImage, RenderError> {
        use wgpu::util::DeviceExt;
        if width == 0 || height == 0 || width > self.max_size || height > self.max_size {
            return Err(RenderError::Size(width, height, self.max_size));
        }
        let scene = Self::gather(world, style);
        let d = &self.device;
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let target = |samples, format, usage| {
            d.create_texture(&wgpu::TextureDescriptor {
                label: None,
                size,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let msaa = target(SAMPLES, COLOR, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let resolved = target(
            1,
            COLOR,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let depth = target(SAMPLES, DEPTH, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let uniform = FrameUniform {
            view_proj: camera.view_proj(width, height).to_cols_array(),
            light_dir: style.light.normalize_or(Vec3::Y).extend(0.0).to_array(),
            ambient: [style.ambient; 4],
        };
        let ubuf = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: None,
            contents: bytemuck::bytes_of(&uniform),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: ubuf.as_entire_binding(),
            }],
        });
        let init = |bytes: &[u8], usage| {
            d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: None,
                // wgpu refuses empty buffers: keep one zeroed element.
                contents: if bytes.is_empty() { &[0u8; 32] } else { bytes },
                usage,
            })
        };
        let vbuf = init(
            bytemuck::cast_slice(&scene.vertices),
            wgpu::BufferUsages::VERTEX,
        );
        let ibuf = init(
            bytemuck::cast_slice(&scene.indices),
            wgpu::BufferUsages::INDEX,
        );
        let instbuf = init(
            bytemuck::cast_slice(&scene.instances),
            wgpu::BufferUsages::VERTEX,
        );
        let row = (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback = d.create_buffer(&wgpu::BufferDescriptor {
            label: None,
            size: row as u64 * height as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut enc = d.create_command_encoder(&Default::default());
        {
            let msaa_view = msaa.create_view(&Default::default());
            let resolved_view = resolved.create_view(&Default::default());
            let depth_view = depth.create_view(&Default::default());
            let [r, g, b] = style.background;
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("frame"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &msaa_view,
                    depth_slice: None,
                    resolve_target: Some(&resolved_view),
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                        store: wgpu::StoreOp::Discard,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth_view,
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
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.set_vertex_buffer(0, vbuf.slice(..));
            pass.set_vertex_buffer(1, instbuf.slice(..));
            pass.set_index_buffer(ibuf.slice(..), wgpu::IndexFormat::Uint32);
            for &(first, count, inst) in &scene.draws {
                if count > 0 {
                    pass.draw_indexed(first..first + count, 0, inst..inst + 1);
                }
            }
            let (first, count, base) = scene.sphere_range;
            let (start, n) = scene.spheres;
            if n > 0 {
                pass.draw_indexed(first..first + count, base, start..start + n);
            }
        }
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &resolved,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(height),
                },
            },
            size,
        );
        self.queue.submit([enc.finish()]);
        let slice = readback.slice(..);
        slice.map_async(wgpu::MapMode::Read, |_| {});
        d.poll(wgpu::PollType::Wait {
            submission_index: None,
            timeout: None,
        })
        .map_err(|e| RenderError::Device(e.to_string()))?;
        let data = slice
            .get_mapped_range()
            .map_err(|e| RenderError::Device(e.to_string()))?;
        let mut img = image::RgbaImage::new(width, height);
        for y in 0..height as usize {
            let src = &data[y * row as usize..y * row as usize + width as usize * 4];
            img.as_mut()[y * width as usize * 4..(y + 1) * width as usize * 4].copy_from_slice(src);
        }
        Ok(img)
    }
}

/// The bounds of everything drawn (meshes and particles), or `None` when empty.
pub fn bounds(world: &mut World) -> Option<(Vec3, Vec3)> {
    let mut lo = Vec3::splat(f32::MAX);
    let mut hi = Vec3::splat(f32::MIN);
    let mut grow = |p: Vec3| {
        if p.is_finite() {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    };
    for m in world.query::<&SkinnedMesh>().iter(world) {
        m.positions.iter().for_each(|&p| grow(p));
    }
    for (m, g) in world.query::<(&Mesh, &GlobalTransform)>().iter(world) {
        let a = g.affine();
        m.positions
            .iter()
            .for_each(|&p| grow(a.transform_point3(p)));
    }
    for e in world.query::<&Emitter>().iter(world) {
        e.system.particles.iter().for_each(|p| grow(p.position));
    }
    (lo.x <= hi.x).then_some((lo, hi))
}
