//! The renderer: an adapter's device, the pipelines for one colour format, and what it
//! keeps between frames (shader-skinned meshes' buffers, textures and materials, the
//! shadow map). A frame is gathered from the world, uploaded, then drawn in its passes:
//! the sun's shadow map, the scene, the overlays.

use glam::Vec3;
use tendon_ecs::bevy_ecs::prelude::World;

use crate::camera::Camera;
use crate::error::{RenderError, gpu_message};
use crate::gather::gather;
use crate::gpu_skin::GpuSkins;
use crate::materials::Materials;
use crate::passes::{ColourPasses, ColourTargets, FrameGeometry, buffer};
use crate::pipelines::{COLOR, DEPTH, Pipelines, SAMPLES, SHADOW_SIZE};
use crate::shadow::{ShadowMap, ShadowPass, sun_view};
use crate::style::{GROUND, Look, Style};
use crate::vertex::FrameUniform;

/// A renderer: an adapter's device and the pipelines for one colour format.
pub struct Renderer {
    pub(crate) device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    pub(crate) pipelines: Pipelines,
    pub(crate) format: wgpu::TextureFormat,
    /// The adapter, for logs (`name (backend)`).
    pub adapter: String,
    pub(crate) max_size: u32,
    /// A software rasteriser (lavapipe): its vertex shaders run on the CPU.
    pub(crate) software: bool,
    /// Buffers of the meshes skinned by the shader, kept between frames.
    pub(crate) skins: std::sync::Mutex<GpuSkins>,
    /// Textures and materials, uploaded once, kept between frames.
    pub(crate) materials: std::sync::Mutex<Materials>,
    /// The sun's shadow map (sampled) and its comparison sampler.
    pub(crate) shadow: ShadowMap,
    /// The first device error outside [`Renderer::checked`] (a window's frames), kept
    /// for [`Renderer::take_error`] instead of wgpu's default panic.
    pub(crate) uncaptured: std::sync::Arc<std::sync::Mutex<Option<String>>>,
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
        Self {
            uncaptured,
            materials: std::sync::Mutex::new(Materials::new(&device, &queue)),
            shadow: ShadowMap::new(&device),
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
        // A poisoned lock only means an earlier frame panicked; the buffers are whole.
        let mut skins = self.skins.lock().unwrap_or_else(|e| e.into_inner());
        let mut materials = self.materials.lock().unwrap_or_else(|e| e.into_inner());
        skins.begin_frame();
        materials.begin_frame();
        let d = &self.device;
        let mut list = gather(
            (d, &self.queue),
            &self.pipelines,
            world,
            style,
            &mut skins,
            &mut materials,
        );
        let (width, height) = (size.0.max(1), size.1.max(1));
        let standard = style.look == Look::Standard;
        let light = style.light.normalize_or(Vec3::Y);
        let sun = list
            .casters
            .filter(|_| standard && style.shadows)
            .map(|(lo, hi)| sun_view(light, lo, hi));
        let uniform = frame_uniform(camera, style, sun, (width, height));
        let ubuf = buffer(d, bytemuck::bytes_of(&uniform), wgpu::BufferUsages::UNIFORM);
        let shadow_view = self.shadow.texture.create_view(&Default::default());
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
                    resource: wgpu::BindingResource::Sampler(&self.shadow.sampler),
                },
            ],
        });
        let geometry = FrameGeometry::upload(d, &mut list);
        if sun.is_some() {
            ShadowPass {
                device: d,
                pipelines: &self.pipelines,
                uniform: &ubuf,
                geometry: &geometry,
                list: &list,
                skins: &skins,
            }
            .run(enc, &shadow_view);
        }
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
        let targets = ColourTargets {
            msaa: texture(self.format, "msaa"),
            depth: texture(DEPTH, "depth"),
            resolve: target,
        };
        ColourPasses {
            pipelines: &self.pipelines,
            frame: &frame,
            geometry: &geometry,
            list: &list,
            skins: &skins,
            materials: &materials,
            background: style.background,
            sky: style.sky_backdrop.is_some(),
            flat: !standard,
            eye: camera.eye,
        }
        .run(enc, &targets);
    }
}

/// The frame's uniform: the camera, the sun (`sun`: its view of the casters and a
/// shadow-map texel's size, `None` without shadows) and the style's light and sky, for
/// a target of `width` x `height`.
fn frame_uniform(
    camera: &Camera,
    style: &Style,
    sun: Option<(glam::Mat4, f32)>,
    (width, height): (u32, u32),
) -> FrameUniform {
    let standard = style.look == Look::Standard;
    let light = style.light.normalize_or(Vec3::Y);
    let (light_view_proj, texel) = sun.unwrap_or((glam::Mat4::IDENTITY, 0.0));
    let ground = style.ground.unwrap_or(GROUND);
    FrameUniform {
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
    }
}

/// Whether a missing graphics adapter is a failure rather than a skip:
/// `TENDON_REQUIRE_GPU=1` (CI, which installs Mesa's software Vulkan driver).
pub fn adapter_required() -> bool {
    std::env::var("TENDON_REQUIRE_GPU").as_deref() == Ok("1")
}

impl Renderer {
    /// A renderer for a test, or `None` with the reason printed on a machine without any
    /// adapter; where an [adapter is required](adapter_required) (CI), a missing one
    /// fails the test instead.
    pub fn for_test() -> Option<Self> {
        match Self::new() {
            Ok(r) => {
                println!("adapter: {}", r.adapter);
                Some(r)
            }
            Err(e) => {
                assert!(!adapter_required(), "{e}");
                println!("skipped: {e}");
                None
            }
        }
    }
}
