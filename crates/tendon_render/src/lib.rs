//! Tendon's wgpu renderer, headless: frames of a Tendon world as images, on any Vulkan,
//! Metal or DX12 adapter, including Mesa's software Vulkan driver (lavapipe) on a
//! machine with no GPU.
//!
//! It draws what the world holds after a tick: skinned meshes (skinned in the vertex
//! shader from the joint palette and morph weights, or as the Skin set left them on the
//! CPU), rigid meshes at their transforms, particles as instanced spheres, and the
//! [`Overlays`] an animator needs; depth-tested, 4× MSAA, sRGB. The standard
//! [`Look`] shades glTF metallic-roughness materials (textures, normal maps, alpha
//! masks and blending) under a sun with a shadow map and a sky, tone-mapped; the flat
//! look is Lambert and ambient, without shadows.

#![warn(missing_docs)]

pub use image;
/// The wgpu this renderer draws with (for [`Renderer::device`] and [`Renderer::checked`]).
pub use wgpu;

use bevy_ecs_reexport::*;
use glam::Vec3;

mod camera;
pub mod editor;
mod gpu_skin;
mod materials;
mod overlay;
mod pipelines;
mod scene;
mod vertex;
pub mod viewer;

pub use camera::{Camera, Orbit};
pub use overlay::Overlays;
pub use scene::{CameraLeash, bounds, clear_view, first_view, subject_center, view_bounds};

use pipelines::{COLOR, DEPTH, Pipelines, SAMPLES, SHADOW_SIZE};
use vertex::{FrameUniform, Instance, Vertex};

use gpu_skin::GpuSkins;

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
    /// No window could be opened (no display, or the adapter cannot present to it).
    #[error("no window: {0}")]
    Window(String),
    /// A size of zero or over the adapter's limit.
    #[error("frame size {0}x{1} is not supported (1 to {2} pixels a side)")]
    Size(u32, u32, u32),
    /// The device refused work: out of memory, or a call it found invalid.
    #[error("the graphics device failed: {0}")]
    Gpu(String),
}

/// What is drawn and how: colours (linear RGB), light, skinning and overlays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Style {
    /// Background (where `sky` is `None`).
    pub background: [f64; 3],
    /// A sky backdrop instead of the plain background: its colours at the horizon and
    /// straight up (linear RGB), darker below the horizon. `tendon render` and the
    /// viewer use [`SKY`].
    pub sky_backdrop: Option<([f32; 3], [f32; 3])>,
    /// Skinned meshes.
    pub skin: [f32; 3],
    /// Rigid meshes.
    pub rigid: [f32; 3],
    /// Particles.
    pub particles: [f32; 3],
    /// How surfaces are shaded.
    pub look: Look,
    /// Direction towards the light (the sun).
    pub light: Vec3,
    /// The flat look's ambient share of the colour (0 to 1).
    pub ambient: f32,
    /// The sun's light, linear RGB (the standard look).
    pub sun: [f32; 3],
    /// The sky's light from above, linear RGB (the standard look; from below, the
    /// ground's colour lit by the sun and sky).
    pub sky: [f32; 3],
    /// Whether the sun casts shadows (the standard look).
    pub shadows: bool,
    /// Skin meshes in the vertex shader from their palettes (where the adapter has
    /// storage buffers in the vertex stage); otherwise the CPU-skinned positions are drawn.
    pub gpu_skinning: bool,
    /// Bones, joints, IK handles, motion paths, grid.
    pub overlays: Overlays,
    /// A ground plane of this colour under the scene (`None`: none): at y = 0, or just
    /// under the lowest point when the scene reaches below it, three times the scene's
    /// size across. `tendon render` and the viewer draw it unless told not to.
    pub ground: Option<[f32; 3]>,
}

/// The ground's colour in `tendon render` and the viewer.
pub const GROUND: [f32; 3] = [0.09, 0.09, 0.1];

/// The sky backdrop of `tendon render` and the viewer: a pale horizon under a deeper
/// blue-grey zenith.
pub const SKY: ([f32; 3], [f32; 3]) = ([0.1, 0.11, 0.13], [0.018, 0.024, 0.04]);

/// How a frame shades surfaces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Look {
    /// glTF metallic-roughness materials (base colour, metallic-roughness, normal,
    /// occlusion and emissive textures; alpha mask and blend; double-sidedness) lit by
    /// the glTF specification's BRDF under a sun with a filtered shadow map and a
    /// sky, then Khronos PBR Neutral tone mapping.
    #[default]
    Standard,
    /// Each mesh in one colour (its material's base colour times its texture's mean),
    /// Lambert plus ambient, no shadows: fast, and simple colours for tests.
    Flat,
}

impl Default for Style {
    fn default() -> Self {
        Self {
            background: [0.02, 0.02, 0.03],
            sky_backdrop: None,
            skin: [0.8, 0.45, 0.3],
            rigid: [0.55, 0.55, 0.55],
            particles: [0.1, 0.35, 1.0],
            look: Look::Standard,
            light: Vec3::new(0.4, 1.0, 0.6),
            ambient: 0.25,
            sun: [2.6, 2.5, 2.3],
            sky: [0.32, 0.36, 0.44],
            shadows: true,
            gpu_skinning: true,
            overlays: Overlays::NONE,
            ground: None,
        }
    }
}

/// A renderer: an adapter's device and the pipelines for one colour format.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipelines: Pipelines,
    format: wgpu::TextureFormat,
    /// The adapter, for logs (`name (backend)`).
    pub adapter: String,
    max_size: u32,
    /// A software rasteriser (lavapipe): its vertex shaders run on the CPU.
    software: bool,
    /// Buffers of the meshes skinned by the shader, kept between frames.
    skins: std::sync::Mutex<GpuSkins>,
    /// Textures and materials, uploaded once, kept between frames.
    materials: std::sync::Mutex<materials::Materials>,
    /// The sun's shadow map (sampled) and its comparison sampler.
    shadow: (wgpu::Texture, wgpu::Sampler),
    /// The first device error outside [`Renderer::checked`] (a window's frames), kept
    /// for [`Renderer::take_error`] instead of wgpu's default panic.
    uncaptured: std::sync::Arc<std::sync::Mutex<Option<String>>>,
}

/// A wgpu error as one line: its message, without the multi-line source chain.
fn gpu_message(e: &wgpu::Error) -> String {
    let text = e.to_string();
    let line = text
        .lines()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("unknown error");
    line.trim().to_owned()
}

/// The adapter's limits that Tendon asks for: WebGL2-level defaults, with the adapter's
/// own texture and buffer sizes.
pub fn device_limits(adapter: &wgpu::Adapter) -> wgpu::Limits {
    let have = adapter.limits();
    wgpu::Limits {
        max_storage_buffer_binding_size: have.max_storage_buffer_binding_size,
        max_buffer_size: have.max_buffer_size,
        max_storage_buffers_per_shader_stage: have.max_storage_buffers_per_shader_stage.min(8),
        ..wgpu::Limits::downlevel_defaults().using_resolution(have)
    }
}

impl Renderer {
    /// Any adapter the system has (a GPU, or lavapipe), drawing into sRGB RGBA images.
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
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("tendon"),
            required_limits: device_limits(&adapter),
            ..Default::default()
        }))
        .map_err(|e| RenderError::Device(e.to_string()))?;
        Ok(Self::with_device(&adapter, device, queue, COLOR))
    }

    /// The largest frame side this device draws, in pixels.
    pub fn max_size(&self) -> u32 {
        self.max_size
    }

    /// The first device error raised outside [`Renderer::checked`] since the last call,
    /// if any (what a window's frame loop checks).
    pub fn take_error(&self) -> Option<RenderError> {
        let mut first = self.uncaptured.lock().ok()?;
        first.take().map(RenderError::Gpu)
    }

    /// Runs `f`, turning any out-of-memory or validation error it causes on this
    /// renderer's device into [`RenderError::Gpu`] (wgpu's default is to panic).
    /// Scopes are per thread: `f`'s wgpu calls must be made on the calling thread.
    pub fn checked<R>(&self, f: impl FnOnce() -> R) -> Result<R, RenderError> {
        let memory = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let out = f();
        let invalid = pollster::block_on(validation.pop());
        let exhausted = pollster::block_on(memory.pop());
        match exhausted.or(invalid) {
            Some(e) => Err(RenderError::Gpu(gpu_message(&e))),
            None => Ok(out),
        }
    }

    /// A renderer on a device made from `adapter` (with [`device_limits`]), drawing
    /// into textures of `format` (a window's surface format).
    pub fn with_device(
        adapter: &wgpu::Adapter,
        device: wgpu::Device,
        queue: wgpu::Queue,
        format: wgpu::TextureFormat,
    ) -> Self {
        let info = adapter.get_info();
        let vertex_storage = adapter
            .get_downlevel_capabilities()
            .flags
            .contains(wgpu::DownlevelFlags::VERTEX_STORAGE)
            && device.limits().max_storage_buffers_per_shader_stage >= 3;
        let uncaptured = std::sync::Arc::new(std::sync::Mutex::new(None));
        let slot = uncaptured.clone();
        device.on_uncaptured_error(std::sync::Arc::new(move |e: wgpu::Error| {
            if let Ok(mut first) = slot.lock() {
                first.get_or_insert_with(|| gpu_message(&e));
            }
        }));
        let shadow = (
            device.create_texture(&wgpu::TextureDescriptor {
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
            device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("shadow"),
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                compare: Some(wgpu::CompareFunction::LessEqual),
                ..Default::default()
            }),
        );
        Self {
            uncaptured,
            materials: std::sync::Mutex::new(materials::Materials::new(&device, &queue)),
            shadow,
            pipelines: Pipelines::new(&device, format, vertex_storage),
            max_size: device.limits().max_texture_dimension_2d,
            device,
            queue,
            format,
            adapter: format!("{} ({:?})", info.name, info.backend),
            software: info.device_type == wgpu::DeviceType::Cpu,
            skins: Default::default(),
        }
    }

    /// True when skinning in the vertex shader beats the CPU kernel: a real GPU that can
    /// do it. On a software rasteriser the vertex shader runs on the CPU, slower than
    /// `tendon_core`'s SIMD kernel (`crowd` at 960x540 on lavapipe: about 550 ms per frame
    /// against 170 ms).
    pub fn prefers_gpu_skinning(&self) -> bool {
        self.gpu_skinning() && !self.software
    }

    /// True when skinned meshes can be skinned in the vertex shader.
    pub fn gpu_skinning(&self) -> bool {
        self.pipelines.skinned.is_some()
    }

    /// The device (for a window's surface and egui).
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// The queue.
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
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
        if width == 0 || height == 0 || width > self.max_size || height > self.max_size {
            return Err(RenderError::Size(width, height, self.max_size));
        }
        let d = &self.device;
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let row = (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let (_frame, readback) =
            self.checked(|| self.draw_into_readback(world, camera, style, size, row))?;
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
        let bgra = matches!(
            self.format,
            wgpu::TextureFormat::Bgra8UnormSrgb | wgpu::TextureFormat::Bgra8Unorm
        );
        for y in 0..height as usize {
            let src = &data[y * row as usize..y * row as usize + width as usize * 4];
            let dst = &mut img.as_mut()[y * width as usize * 4..(y + 1) * width as usize * 4];
            dst.copy_from_slice(src);
            if bgra {
                dst.chunks_exact_mut(4).for_each(|p| p.swap(0, 2));
            }
        }
        Ok(img)
    }

    /// [`Renderer::render`]'s GPU work: the frame drawn and copied into a buffer of
    /// `row`-byte rows, submitted.
    fn draw_into_readback(
        &self,
        world: &mut World,
        camera: &Camera,
        style: &Style,
        size: wgpu::Extent3d,
        row: u32,
    ) -> (wgpu::Texture, wgpu::Buffer) {
        let d = &self.device;
        let (width, height) = (size.width, size.height);
        let resolved = d.create_texture(&wgpu::TextureDescriptor {
            label: Some("frame"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: self.format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let readback = d.create_buffer(&wgpu::BufferDescriptor {
            label: None,
            size: row as u64 * height as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut enc = d.create_command_encoder(&Default::default());
        self.encode(
            world,
            camera,
            style,
            &resolved.create_view(&Default::default()),
            (width, height),
            &mut enc,
        );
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
        (resolved, readback)
    }

    /// Records the frame's passes into `enc`, resolving into `target` (a single-sample
    /// view of this renderer's format and `size`): the sun's shadow map (standard look),
    /// the scene, then the overlays over it. Skinned meshes' palettes are queued with
    /// `Queue::write_buffer`, so submit `enc` before encoding the same world again at
    /// another pose.
    pub fn encode(
        &self,
        world: &mut World,
        camera: &Camera,
        style: &Style,
        target: &wgpu::TextureView,
        size: (u32, u32),
        enc: &mut wgpu::CommandEncoder,
    ) {
        use wgpu::util::DeviceExt;
        // A poisoned lock only means an earlier frame panicked; the buffers are whole.
        let mut skins = self.skins.lock().unwrap_or_else(|e| e.into_inner());
        let mut materials = self.materials.lock().unwrap_or_else(|e| e.into_inner());
        skins.begin_frame();
        materials.begin_frame();
        let scene = self.gather(world, style, &mut skins, &mut materials);
        let d = &self.device;
        let (width, height) = (size.0.max(1), size.1.max(1));
        let texture = |format, label| {
            d.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: SAMPLES,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats: &[],
            })
            .create_view(&Default::default())
        };
        let msaa = texture(self.format, "msaa");
        let depth = texture(DEPTH, "depth");
        let standard = style.look == Look::Standard;
        let light = style.light.normalize_or(Vec3::Y);
        let sun = scene
            .casters
            .filter(|_| standard && style.shadows)
            .map(|(lo, hi)| sun_view(light, lo, hi));
        let (light_view_proj, texel) = sun.unwrap_or((glam::Mat4::IDENTITY, 0.0));
        let ground = style.ground.unwrap_or(GROUND);
        let uniform = FrameUniform {
            view_proj: camera.view_proj(width, height).to_cols_array(),
            light_view_proj: light_view_proj.to_cols_array(),
            light_dir: light
                .extend(if sun.is_some() { 1.0 } else { 0.0 })
                .to_array(),
            ambient: [style.ambient, style.ambient, style.ambient, texel],
            sun: [
                style.sun[0],
                style.sun[1],
                style.sun[2],
                if standard { 0.0 } else { 1.0 },
            ],
            sky: [style.sky[0], style.sky[1], style.sky[2], 0.0],
            // Light from below: the ground's colour lit by the sun and sky.
            ground: std::array::from_fn(|c| {
                if c < 3 {
                    ground[c] * (style.sun[c] * light.y.max(0.0) + style.sky[c])
                } else {
                    0.0
                }
            }),
            eye: camera.eye.extend(1.0 / SHADOW_SIZE as f32).to_array(),
            inverse_view_proj: camera.view_proj(width, height).inverse().to_cols_array(),
            horizon: style
                .sky_backdrop
                .map_or([0.0; 4], |(h, _)| [h[0], h[1], h[2], 0.0]),
            zenith: style
                .sky_backdrop
                .map_or([0.0; 4], |(_, z)| [z[0], z[1], z[2], 0.0]),
        };
        let init = |bytes: &[u8], usage| {
            d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: None,
                // wgpu refuses empty buffers: keep one zeroed element.
                contents: if bytes.is_empty() { &[0u8; 32] } else { bytes },
                usage,
            })
        };
        let ubuf = init(bytemuck::bytes_of(&uniform), wgpu::BufferUsages::UNIFORM);
        let shadow_view = self.shadow.0.create_view(&Default::default());
        let frame = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &self.pipelines.frame,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: ubuf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&shadow_view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(&self.shadow.1),
                },
            ],
        });
        // One sphere mesh after the scene's vertices, instanced for both passes.
        let (sp, si) = tendon_core::shapes::uv_sphere(1.0, 8, 12);
        let mut vertices = scene.vertices;
        let mut indices = scene.indices;
        let sphere_base = vertices.len() as i32;
        let sphere_first = indices.len() as u32;
        vertices.extend(
            sp.iter()
                .map(|&p| Vertex::plain(p, p.normalize_or(Vec3::Y))),
        );
        indices.extend(&si);
        let sphere = sphere_first..sphere_first + si.len() as u32;
        let mut instances = scene.instances;
        let scene_spheres =
            instances.len() as u32..(instances.len() + scene.scene.spheres.len()) as u32;
        instances.extend(&scene.scene.spheres);
        let over_spheres =
            instances.len() as u32..(instances.len() + scene.over.spheres.len()) as u32;
        instances.extend(&scene.over.spheres);
        let skin_instances = instances.len() as u32;
        instances.extend(scene.skinned.iter().map(|s| Instance {
            offset: [0.0; 3],
            scale: 1.0,
            color: s.tint,
        }));
        let vbuf = init(bytemuck::cast_slice(&vertices), wgpu::BufferUsages::VERTEX);
        let ibuf = init(bytemuck::cast_slice(&indices), wgpu::BufferUsages::INDEX);
        let instbuf = init(bytemuck::cast_slice(&instances), wgpu::BufferUsages::VERTEX);
        let mut lines = scene.lines;
        let scene_lines = 0..lines.len() as u32;
        lines.extend(&scene.over_lines);
        let over_lines = scene_lines.end..lines.len() as u32;
        let lbuf = init(bytemuck::cast_slice(&lines), wgpu::BufferUsages::VERTEX);
        if sun.is_some() {
            let shadow_frame = d.create_bind_group(&wgpu::BindGroupDescriptor {
                label: None,
                layout: &self.pipelines.shadow_frame,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: ubuf.as_entire_binding(),
                }],
            });
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("shadow"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &shadow_view,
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
            pass.set_bind_group(0, &shadow_frame, &[]);
            pass.set_pipeline(&self.pipelines.shadow);
            pass.set_vertex_buffer(0, vbuf.slice(..));
            pass.set_vertex_buffer(1, instbuf.slice(..));
            pass.set_index_buffer(ibuf.slice(..), wgpu::IndexFormat::Uint32);
            for draw in scene.scene.draws.iter().filter(|d| d.casts && !d.blend) {
                pass.draw_indexed(
                    draw.first..draw.first + draw.count,
                    0,
                    draw.instance..draw.instance + 1,
                );
            }
            if !scene_spheres.is_empty() {
                pass.draw_indexed(sphere.clone(), sphere_base, scene_spheres.clone());
            }
            if let Some((_, shadow, _)) = &self.pipelines.skinned {
                pass.set_pipeline(shadow);
                pass.set_bind_group(1, &self.pipelines.empty, &[]);
                for (k, s) in scene.skinned.iter().enumerate().filter(|(_, s)| !s.blend) {
                    let Some(b) = skins.get(&s.key).filter(|b| b.index_count > 0) else {
                        continue;
                    };
                    pass.set_bind_group(2, &b.bind, &[]);
                    pass.set_vertex_buffer(0, b.vertices.slice(..));
                    pass.set_index_buffer(b.indices.slice(..), wgpu::IndexFormat::Uint32);
                    let inst = skin_instances + k as u32;
                    pass.draw_indexed(0..b.index_count, 0, inst..inst + 1);
                }
            }
        }
        // Blended draws after the opaque ones, the farthest first.
        let far_first = |draws: &[scene::Draw]| {
            let mut order: Vec<scene::Draw> = draws.to_vec();
            order.sort_by(|a, b| {
                let key = |d: &scene::Draw| (d.blend, -(d.center - camera.eye).length_squared());
                let (ka, kb) = (key(a), key(b));
                ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
            });
            order
        };
        for over in [false, true] {
            if over
                && scene.over.draws.is_empty()
                && over_spheres.is_empty()
                && over_lines.is_empty()
            {
                continue;
            }
            let [r, g, b] = style.background;
            let last = over
                || (scene.over.draws.is_empty()
                    && over_spheres.is_empty()
                    && over_lines.is_empty());
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some(if over { "overlays" } else { "scene" }),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &msaa,
                    depth_slice: None,
                    resolve_target: last.then_some(target),
                    ops: wgpu::Operations {
                        load: if over {
                            wgpu::LoadOp::Load
                        } else {
                            wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 })
                        },
                        store: if last {
                            wgpu::StoreOp::Discard
                        } else {
                            wgpu::StoreOp::Store
                        },
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth,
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
            pass.set_bind_group(0, &frame, &[]);
            if !over && style.sky_backdrop.is_some() {
                pass.set_pipeline(&self.pipelines.sky);
                pass.draw(0..3, 0..1);
            }
            let (p, spheres, line_range) = if over {
                (&scene.over, over_spheres.clone(), over_lines.clone())
            } else {
                (&scene.scene, scene_spheres.clone(), scene_lines.clone())
            };
            let sphere_material = if over {
                materials::MaterialKey::Flat
            } else {
                materials::MaterialKey::Plain
            };
            let draws = far_first(&p.draws);
            let opaque = draws.iter().take_while(|d| !d.blend).count();
            let (opaque_draws, blended_draws) = draws.split_at(opaque);
            let mesh_buffers = |pass: &mut wgpu::RenderPass| {
                pass.set_vertex_buffer(0, vbuf.slice(..));
                pass.set_vertex_buffer(1, instbuf.slice(..));
                pass.set_index_buffer(ibuf.slice(..), wgpu::IndexFormat::Uint32);
            };
            let run = |pass: &mut wgpu::RenderPass, list: &[scene::Draw]| {
                for draw in list {
                    let Some(m) = materials.bind(draw.material) else {
                        continue;
                    };
                    pass.set_bind_group(1, m, &[]);
                    pass.draw_indexed(
                        draw.first..draw.first + draw.count,
                        0,
                        draw.instance..draw.instance + 1,
                    );
                }
            };
            // The flat look draws its scene with its own lean stages.
            let flat_scene = !standard && !over;
            pass.set_pipeline(if flat_scene {
                &self.pipelines.lit.flat
            } else {
                &self.pipelines.lit.opaque
            });
            mesh_buffers(&mut pass);
            run(&mut pass, opaque_draws);
            if !spheres.is_empty()
                && let Some(m) = materials.bind(sphere_material)
            {
                pass.set_bind_group(1, m, &[]);
                pass.draw_indexed(sphere.clone(), sphere_base, spheres);
            }
            let skinned = |pass: &mut wgpu::RenderPass, blend: bool| {
                let Some((lit, _, _)) = &self.pipelines.skinned else {
                    return;
                };
                pass.set_pipeline(if blend {
                    &lit.blend
                } else if flat_scene {
                    &lit.flat
                } else {
                    &lit.opaque
                });
                for (k, s) in scene
                    .skinned
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| s.blend == blend)
                {
                    let (Some(b), Some(m)) = (
                        skins.get(&s.key).filter(|b| b.index_count > 0),
                        materials.bind(s.material),
                    ) else {
                        continue;
                    };
                    pass.set_bind_group(1, m, &[]);
                    pass.set_bind_group(2, &b.bind, &[]);
                    pass.set_vertex_buffer(0, b.vertices.slice(..));
                    pass.set_index_buffer(b.indices.slice(..), wgpu::IndexFormat::Uint32);
                    let inst = skin_instances + k as u32;
                    pass.draw_indexed(0..b.index_count, 0, inst..inst + 1);
                }
            };
            if !over {
                skinned(&mut pass, false);
            }
            if !line_range.is_empty() {
                pass.set_pipeline(&self.pipelines.lines);
                pass.set_vertex_buffer(0, lbuf.slice(..));
                pass.draw(line_range, 0..1);
            }
            if !blended_draws.is_empty() {
                pass.set_pipeline(&self.pipelines.lit.blend);
                mesh_buffers(&mut pass);
                run(&mut pass, blended_draws);
            }
            if !over {
                skinned(&mut pass, true);
            }
        }
    }
}

/// A renderer for this crate's unit tests, or `None` (printed) without an adapter;
/// with `TENDON_REQUIRE_GPU=1` (CI) a missing adapter fails instead.
#[cfg(test)]
pub(crate) fn test_renderer() -> Option<Renderer> {
    match Renderer::new() {
        Ok(r) => Some(r),
        Err(e) => {
            assert!(
                std::env::var("TENDON_REQUIRE_GPU").as_deref() != Ok("1"),
                "{e}"
            );
            println!("skipped: {e}");
            None
        }
    }
}

/// The sun's view of casters in `lo..hi` from direction `light` (unit, towards the
/// sun): an orthographic box around their bounding sphere, and one shadow-map texel's
/// size in metres.
fn sun_view(light: Vec3, lo: Vec3, hi: Vec3) -> (glam::Mat4, f32) {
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
