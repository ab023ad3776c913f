//! The windowed viewer: real-time playback of a Tendon world in a winit window, with the
//! [`Editor`] panels (egui) around the viewport.
//!
//! Each displayed frame simulates the real time since the last one in fixed ticks
//! ([`Editor::step`]), then draws the world and the panels. In the viewport: left drag
//! orbits (or, starting on the selected IK handle's target, drags the target in the view
//! plane), right or middle drag pans, the wheel zooms, `F` frames the scene. With a
//! character running a state machine (the selected one, else the first), W/A/S/D or
//! the arrows drive it ([`Editor::drive`]) and space fires its first trigger; without
//! one, space pauses.

use std::sync::Arc;
use std::time::Instant;

use glam::Vec3;
use tendon_ecs::Headless;
use tendon_ecs::bevy_transform::components::GlobalTransform;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use crate::editor::{DriveKeys, Editor};
use tendon_ecs::StateMachine;
use tendon_ecs::bevy_ecs::entity::Entity;
use tendon_ecs::bevy_ecs::query::With;
use tendon_render::{CameraLeash, Orbit, RenderError, Renderer, bounds, first_view, wgpu};

/// How the window opens.
#[derive(Debug, Clone)]
pub struct ViewerOptions {
    /// Window title.
    pub title: String,
    /// Inner size in physical pixels.
    pub size: [u32; 2],
    /// Close by itself after this many seconds (for scripted runs and tests).
    pub exit_after: Option<f32>,
    /// Once this many frames have been presented, say so on stderr (`drew N frames`,
    /// one line): what a script waits for before it screenshots the window.
    pub announce_frames: Option<u64>,
}

impl Default for ViewerOptions {
    fn default() -> Self {
        Self {
            title: "Tendon".into(),
            size: [1280, 800],
            exit_after: None,
            announce_frames: None,
        }
    }
}

/// What a viewer run did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ViewerStats {
    /// Frames shown.
    pub frames: u64,
    /// Seconds the window was open.
    pub seconds: f32,
}

impl ViewerStats {
    /// Mean frame time in milliseconds.
    pub fn frame_ms(&self) -> f32 {
        if self.frames == 0 {
            0.0
        } else {
            self.seconds * 1000.0 / self.frames as f32
        }
    }
}

/// Opens the window and runs until it is closed (or `exit_after` passes).
pub fn run(
    app: Headless,
    editor: Editor,
    options: ViewerOptions,
) -> Result<ViewerStats, RenderError> {
    let event_loop = EventLoop::new().map_err(|e| RenderError::Window(e.to_string()))?;
    let mut viewer = Viewer {
        app,
        editor,
        options,
        gpu: None,
        error: None,
        stats: ViewerStats::default(),
        opened: None,
        keys: DriveKeys::default(),
    };
    event_loop
        .run_app(&mut viewer)
        .map_err(|e| RenderError::Window(e.to_string()))?;
    match viewer.error {
        Some(e) => Err(e),
        None => Ok(viewer.stats),
    }
}

/// A drag in the viewport.
#[derive(Debug, Clone, Copy)]
enum Drag {
    Orbit,
    Pan,
    /// The selected IK handle, in the view plane through its target; one undo entry.
    Handle(tendon_ecs::bevy_ecs::entity::Entity, egui::Id),
}

struct Gpu {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    renderer: Renderer,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    orbit: Orbit,
    /// Slides the orbit's target after characters that walk away by root motion.
    leash: Option<CameraLeash>,
    last: Instant,
    cursor: Option<(f32, f32)>,
    drag: Option<Drag>,
}

struct Viewer {
    app: Headless,
    editor: Editor,
    options: ViewerOptions,
    gpu: Option<Gpu>,
    error: Option<RenderError>,
    stats: ViewerStats,
    opened: Option<Instant>,
    /// The driving keys held now (space: pressed since the last frame).
    keys: DriveKeys,
}

/// The character the keys drive: the selected one if it runs a state machine, else the
/// first that does.
fn driven(world: &mut tendon_ecs::bevy_ecs::world::World, editor: &Editor) -> Option<Entity> {
    if let Some(e) = editor.selected
        && world.get::<StateMachine>(e).is_some()
    {
        return Some(e);
    }
    world
        .query_filtered::<Entity, With<StateMachine>>()
        .iter(world)
        .min()
}

impl Viewer {
    fn open(&mut self, el: &ActiveEventLoop) -> Result<Gpu, RenderError> {
        let attrs = Window::default_attributes()
            .with_title(self.options.title.clone())
            .with_inner_size(winit::dpi::PhysicalSize::new(
                self.options.size[0].max(64),
                self.options.size[1].max(64),
            ));
        let window = Arc::new(
            el.create_window(attrs)
                .map_err(|e| RenderError::Window(e.to_string()))?,
        );
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(
                Box::new(el.owned_display_handle()),
            ));
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| RenderError::Window(e.to_string()))?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: Some(&surface),
            apply_limit_buckets: false,
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("tendon viewer"),
            required_limits: tendon_render::device_limits(&adapter),
            ..Default::default()
        }))
        .map_err(|e| RenderError::Device(e.to_string()))?;
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&adapter, size.width.max(1), size.height.max(1))
            .ok_or_else(|| {
                RenderError::Window("the adapter cannot present to this window".into())
            })?;
        // The shaders write linear colour: present through an sRGB format.
        let caps = surface.get_capabilities(&adapter);
        if let Some(&f) = caps.formats.iter().find(|f| f.is_srgb()) {
            config.format = f;
        }
        config.present_mode = wgpu::PresentMode::AutoVsync;
        surface.configure(&device, &config);
        let egui_renderer = egui_wgpu::Renderer::new(&device, config.format, Default::default());
        let renderer = Renderer::with_device(&adapter, device, queue, config.format);
        tracing::info!("viewer on {}", renderer.adapter);
        if renderer.prefers_gpu_skinning() {
            // The vertex shader skins; the CPU keeps only what colliders need.
            self.app
                .world_mut()
                .insert_resource(tendon_ecs::SkinTarget::Gpu);
        } else {
            self.editor.style.gpu_skinning = false;
        }
        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            el,
            Some(window.scale_factor() as f32),
            None,
            Some(renderer.device().limits().max_texture_dimension_2d as usize),
        );
        // Frame the scene as it is at its first tick (the CPU skin is still on then).
        self.app.tick(0.0);
        let mut orbit = Orbit::default();
        let mut leash = None;
        if let Some((lo, hi, from)) = first_view(self.app.world_mut(), orbit.direction()) {
            // Little play: the viewer frames its subject tightly, with room for that
            // play and for limbs that swing past the first tick's pose (a walker's feet
            // stay in view as he comes towards the camera).
            let slack = (hi - lo).length() / 40.0;
            let room = Vec3::splat(4.0 * slack);
            orbit = orbit.framing(lo - room, hi + room).looking_from(from);
            leash = CameraLeash::new(self.app.world_mut(), orbit.camera(), slack);
        }
        Ok(Gpu {
            window,
            surface,
            config,
            renderer,
            egui_ctx,
            egui_state,
            egui_renderer,
            orbit,
            leash,
            last: Instant::now(),
            cursor: None,
            drag: None,
        })
    }

    fn frame(&mut self) {
        let Some(g) = self.gpu.as_mut() else {
            return;
        };
        let now = Instant::now();
        let dt = (now - g.last).as_secs_f32();
        g.last = now;
        let raw = g.egui_state.take_egui_input(&g.window);
        let editor = &mut self.editor;
        let app = &mut self.app;
        let mut out = g.egui_ctx.run_ui(raw, |ui| editor.ui(ui, app));
        g.egui_state
            .handle_platform_output(&g.window, std::mem::take(&mut out.platform_output));
        if let Some(e) = driven(self.app.world_mut(), &self.editor) {
            self.editor.drive(self.app.world_mut(), e, self.keys, dt);
        }
        self.keys.action = false;
        self.editor.step(&mut self.app, dt);
        g.orbit.target += self.editor.follow_step(self.app.world());
        if let Some(l) = &mut g.leash {
            let before = l.shift();
            l.follow(self.app.world_mut());
            // A character the inspector's "camera follows" tracks is followed there.
            if self.editor.player.follow.is_none() {
                g.orbit.target += l.shift() - before;
            }
        }
        // egui's texture changes apply whether or not this frame is shown.
        let mut textures = std::mem::take(&mut out.textures_delta);
        {
            let (device, queue) = (g.renderer.device(), g.renderer.queue());
            for (id, deltas) in textures.set.drain() {
                for delta in &deltas {
                    g.egui_renderer.update_texture(device, queue, id, delta);
                }
            }
        }
        let mut free = |g: &mut Gpu| {
            for id in textures.free.drain() {
                g.egui_renderer.free_texture(&id);
            }
        };

        let frame = match g.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                g.surface.configure(g.renderer.device(), &g.config);
                free(g);
                return;
            }
            _ => {
                free(g);
                return;
            }
        };
        let view = frame.texture.create_view(&Default::default());
        let device = g.renderer.device().clone();
        let queue = g.renderer.queue().clone();
        let mut enc = device.create_command_encoder(&Default::default());
        let size = (g.config.width, g.config.height);
        g.renderer.encode(
            self.app.world_mut(),
            &g.orbit.camera(),
            &self.editor.style,
            &view,
            size,
            &mut enc,
        );
        let jobs = g
            .egui_ctx
            .tessellate(std::mem::take(&mut out.shapes), out.pixels_per_point);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [size.0, size.1],
            pixels_per_point: out.pixels_per_point,
        };
        let extra = g
            .egui_renderer
            .update_buffers(&device, &queue, &mut enc, &jobs, &screen);
        {
            let mut pass = enc
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("egui"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Load,
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime();
            g.egui_renderer.render(&mut pass, &jobs, &screen);
        }
        queue.submit(extra.into_iter().chain([enc.finish()]));
        free(g);
        g.window.pre_present_notify();
        queue.present(frame);
        self.stats.frames += 1;
        if self.options.announce_frames == Some(self.stats.frames) {
            use std::io::Write;
            let mut err = std::io::stderr().lock();
            let _ = writeln!(err, "drew {} frames", self.stats.frames);
            let _ = err.flush();
        }
    }

    /// Mouse and keys that egui did not take.
    fn viewport_input(&mut self, event: &WindowEvent) {
        let Some(g) = self.gpu.as_mut() else {
            return;
        };
        let (w, h) = (g.config.width, g.config.height);
        match event {
            WindowEvent::MouseInput { state, button, .. } => {
                g.drag = match (state, button) {
                    (ElementState::Pressed, MouseButton::Left) => {
                        Some(pick_handle(&mut self.app, &self.editor, g).unwrap_or(Drag::Orbit))
                    }
                    (ElementState::Pressed, MouseButton::Right | MouseButton::Middle) => {
                        Some(Drag::Pan)
                    }
                    _ => None,
                };
            }
            WindowEvent::CursorMoved { position, .. } => {
                let p = (position.x as f32, position.y as f32);
                if let (Some(prev), Some(drag)) = (g.cursor, g.drag) {
                    let (dx, dy) = (p.0 - prev.0, p.1 - prev.1);
                    match drag {
                        Drag::Orbit => g.orbit.rotate(-dx * 0.01, dy * 0.01),
                        Drag::Pan => g.orbit.pan(-dx / h as f32, dy / h as f32),
                        Drag::Handle(e, id) => {
                            let world = self.app.world_mut();
                            if let Some(target) =
                                world.get::<GlobalTransform>(e).map(|g| g.translation())
                            {
                                let cam = g.orbit.camera();
                                let (o, d) = cam.ray(p.0, p.1, w, h);
                                let normal = (cam.eye - cam.target).normalize_or(Vec3::Z);
                                let denom = d.dot(normal);
                                if denom.abs() > 1e-6 {
                                    let t = (target - o).dot(normal) / denom;
                                    self.editor.drag_handle(world, e, o + d * t, id);
                                }
                            }
                        }
                    }
                }
                g.cursor = Some(p);
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => *y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                g.orbit.zoom(0.9f32.powf(lines));
            }
            WindowEvent::KeyboardInput { event, .. }
                if event.state == ElementState::Pressed
                    && event.logical_key == Key::Character("f".into()) =>
            {
                if let Some((lo, hi)) = bounds(self.app.world_mut()) {
                    g.orbit = g.orbit.framing(lo, hi);
                }
            }
            WindowEvent::KeyboardInput { event, .. }
                if event.state == ElementState::Pressed
                    && event.logical_key == Key::Named(NamedKey::Space) =>
            {
                if driven(self.app.world_mut(), &self.editor).is_some() {
                    self.keys.action = true;
                } else {
                    let mut clock = self.app.world_mut().resource_mut::<tendon_ecs::Clock>();
                    clock.paused = !clock.paused;
                }
            }
            WindowEvent::KeyboardInput { event, .. } => {
                let held = event.state == ElementState::Pressed;
                let k = &mut self.keys;
                match &event.logical_key {
                    Key::Named(NamedKey::ArrowUp) => k.forward = held,
                    Key::Named(NamedKey::ArrowDown) => k.back = held,
                    Key::Named(NamedKey::ArrowLeft) => k.left = held,
                    Key::Named(NamedKey::ArrowRight) => k.right = held,
                    Key::Character(c) => match c.to_lowercase().as_str() {
                        "w" => k.forward = held,
                        "s" => k.back = held,
                        "a" => k.left = held,
                        "d" => k.right = held,
                        _ => {}
                    },
                    _ => {}
                }
            }
            _ => {}
        }
    }
}

/// A press on the selected IK handle's target (within 12 pixels) starts dragging it.
fn pick_handle(app: &mut Headless, editor: &Editor, g: &Gpu) -> Option<Drag> {
    let e = editor.selected?;
    let world = app.world_mut();
    world.get::<tendon_ecs::IkHandle>(e)?;
    let target = world.get::<GlobalTransform>(e)?.translation();
    let (x, y) = g
        .orbit
        .camera()
        .project(target, g.config.width, g.config.height)?;
    let (cx, cy) = g.cursor?;
    ((x - cx).hypot(y - cy) < 12.0).then(|| Drag::Handle(e, egui::Id::unique(("handle drag", e))))
}

impl ApplicationHandler for Viewer {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        if self.gpu.is_some() {
            return;
        }
        match self.open(el) {
            Ok(g) => {
                self.gpu = Some(g);
                self.opened = Some(Instant::now());
            }
            Err(e) => {
                self.error = Some(e);
                el.exit();
            }
        }
    }

    fn window_event(&mut self, el: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let Some(g) = self.gpu.as_mut() else {
            return;
        };
        let response = g.egui_state.on_window_event(&g.window, &event);
        match &event {
            WindowEvent::CloseRequested => el.exit(),
            WindowEvent::Resized(size) => {
                g.config.width = size.width.max(1);
                g.config.height = size.height.max(1);
                g.surface.configure(g.renderer.device(), &g.config);
            }
            WindowEvent::RedrawRequested => {
                self.frame();
                if let Some(e) = self.gpu.as_ref().and_then(|g| g.renderer.take_error()) {
                    self.error = Some(e);
                    el.exit();
                    return;
                }
                if let (Some(limit), Some(opened)) = (self.options.exit_after, self.opened)
                    && opened.elapsed().as_secs_f32() >= limit
                {
                    el.exit();
                }
            }
            WindowEvent::MouseInput {
                state: ElementState::Released,
                ..
            } => {
                g.drag = None;
                self.editor.history.close();
            }
            _ if !response.consumed && !g.egui_ctx.egui_wants_pointer_input() => {
                self.viewport_input(&event)
            }
            WindowEvent::CursorMoved { position, .. } => {
                g.cursor = Some((position.x as f32, position.y as f32));
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _: &ActiveEventLoop) {
        if let Some(g) = &self.gpu {
            g.window.request_redraw();
        }
    }

    fn exiting(&mut self, _: &ActiveEventLoop) {
        if let Some(opened) = self.opened {
            self.stats.seconds = opened.elapsed().as_secs_f32();
        }
    }
}
