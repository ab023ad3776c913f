//! `tendon render`: a scene headless into a PNG sequence (and a GIF or a video), with
//! a camera framing its first frame that follows characters walking away.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use tendon::render::image::codecs::gif::{GifEncoder, Repeat};
use tendon::render::{Camera, Look, Overlays, Renderer, Style};

use super::play::look;
use crate::args::{Frames, Limits, SceneArgs, Skinning, size, skinning};
use crate::error::{CliError, Result, say};
use crate::headless::{check_emitters, check_frames, check_ticks, load, progress_bar};
use crate::video;

/// `tendon render`'s arguments.
#[derive(Args, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub frames: Frames,
    /// Image size, WIDTHxHEIGHT (1 to 8192 pixels a side).
    #[arg(long, default_value = "960x540", value_parser = size)]
    pub size: (u32, u32),
    /// Output folder (created; frames are frame_00000.png, ...).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the frames as an animated GIF.
    #[arg(long)]
    pub gif: Option<PathBuf>,
    /// Also write the frames as a video a browser plays: H.264 in MP4 (`.mp4`) or VP9
    /// in WebM (`.webm`), encoded by the `ffmpeg` found on PATH (or named by
    /// `TENDON_FFMPEG`); without one, the render is refused before it starts.
    #[arg(long)]
    pub video: Option<PathBuf>,
    /// Draw bones, joints, IK handles, motion paths and the ground grid.
    #[arg(long)]
    pub overlays: bool,
    /// Where meshes are skinned: `gpu` (the vertex shader), `cpu` (the Skin set), or
    /// `auto` (the vertex shader on a real GPU, the CPU on a software rasteriser).
    #[arg(long, default_value = "auto", value_parser = skinning)]
    pub skinning: Skinning,
    /// Keep the camera where it starts (by default it follows characters that walk
    /// away by root motion, once they move a third of the view from where they began).
    #[arg(long)]
    pub fixed_camera: bool,
    /// Draw no ground plane under the scene.
    #[arg(long)]
    pub no_ground: bool,
    /// How surfaces are shaded: `standard` (glTF materials and textures, sun with
    /// shadows, sky, tone mapping) or `flat` (one colour per mesh, Lambert, no
    /// shadows: fast previews).
    #[arg(long, default_value = "standard", value_parser = look)]
    pub look: Look,
}

impl RenderArgs {
    /// What the frames draw, as the flags say.
    fn style(&self) -> Style {
        Style {
            overlays: if self.overlays {
                Overlays::ALL
            } else {
                Overlays::NONE
            },
            ground: (!self.no_ground).then_some(tendon::render::GROUND),
            sky_backdrop: Some(tendon::render::SKY),
            look: self.look,
            ..Default::default()
        }
    }
}

/// Renders every frame into the output folder (and the GIF and video).
pub fn render(args: &RenderArgs, limits: &Limits) -> Result<()> {
    let Frames { seconds, fps } = args.frames;
    check_frames(&args.frames, limits.max_frames)?;
    check_ticks(seconds, args.frames.tick(), limits.max_ticks)?;
    let (w, h) = args.size;
    // Found before anything is rendered: a missing encoder is one line, at once.
    let video = match &args.video {
        Some(p) => Some((p.as_path(), video::encoder(p, w, h)?)),
        None => None,
    };
    let mut app = load(&args.scene, None)?;
    check_emitters(&mut app, &args.scene.scene, seconds, limits)?;
    let renderer = Renderer::new()?;
    if w > renderer.max_size() || h > renderer.max_size() {
        return Err(tendon::render::RenderError::Size(w, h, renderer.max_size()).into());
    }
    app.tick(0.0);
    let preferred = glam::Vec3::new(1.0, 0.6, 1.6);
    let (lo, hi, from) = tendon::render::first_view(app.world_mut(), preferred).unwrap_or((
        glam::Vec3::splat(-1.0),
        glam::Vec3::ONE,
        preferred,
    ));
    let mut camera = Camera::framing(lo, hi, from);
    // A third of the framed radius of play before the camera follows.
    let slack = (hi - lo).length() / 6.0;
    let mut leash = (!args.fixed_camera)
        .then(|| tendon::render::CameraLeash::new(app.world_mut(), camera, slack))
        .flatten();
    let mut style = args.style();
    style.gpu_skinning = match args.skinning {
        Skinning::Auto => renderer.prefers_gpu_skinning(),
        Skinning::Gpu => renderer.gpu_skinning(),
        Skinning::Cpu => false,
    };
    if style.gpu_skinning {
        // The vertex shader skins; the CPU keeps only what colliders need.
        app.world_mut()
            .insert_resource(tendon::ecs::SkinTarget::Gpu);
    }
    let write_err = |path: &Path| {
        let path = path.to_owned();
        move |source| CliError::Write { path, source }
    };
    let out = args.out.as_path();
    std::fs::create_dir_all(out).map_err(write_err(out))?;
    let frames = args.frames.count() as u64;
    let bar = progress_bar(frames, "frames");
    let start = Instant::now();
    let encode = |e: tendon::render::image::ImageError| CliError::Encode(e.to_string());
    // The GIF goes to a temporary file that lands whole once its encoder is done.
    let mut gif_file = match &args.gif {
        Some(p) => Some(tendon::io::files::AtomicFile::create(p).map_err(write_err(p))?),
        None => None,
    };
    let mut gif = match gif_file.as_mut() {
        Some(file) => {
            let mut e = GifEncoder::new(file);
            e.set_repeat(Repeat::Infinite).map_err(encode)?;
            Some(e)
        }
        None => None,
    };
    let delay =
        tendon::render::image::Delay::from_numer_denom_ms(1000, fps.round().max(1.0) as u32);
    let mut video = match video {
        Some((path, encoder)) => Some(video::Video::start(encoder, path, w, h, fps)?),
        None => None,
    };
    for f in 0..frames {
        if f > 0 {
            app.run_to(f as f64 / f64::from(fps), 1.0 / 60.0);
        }
        if let Some(l) = &mut leash {
            camera = l.follow(app.world_mut());
        }
        let img = renderer.render(app.world_mut(), &camera, &style, w, h)?;
        let path = out.join(format!("frame_{f:05}.png"));
        let mut png = std::io::Cursor::new(Vec::new());
        img.write_to(&mut png, tendon::render::image::ImageFormat::Png)
            .map_err(encode)?;
        crate::error::write_atomically(&path, png.get_ref())?;
        if let Some(v) = &mut video {
            v.frame(&img)?;
        }
        if let Some(e) = &mut gif {
            e.encode_frame(tendon::render::image::Frame::from_parts(img, 0, 0, delay))
                .map_err(encode)?;
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    if let Some(v) = video {
        v.finish()?;
    }
    // Dropping the encoder writes the GIF's trailer.
    drop(gif);
    if let (Some(file), Some(p)) = (gif_file, &args.gif) {
        file.commit().map_err(write_err(p))?;
    }
    let ms = start.elapsed().as_secs_f64() * 1e3 / frames as f64;
    say(format_args!(
        "{}: {frames} frames of {w}x{h} on {}, {} skinning, {ms:.1} ms per frame (simulation included)",
        out.display(),
        renderer.adapter,
        if style.gpu_skinning { "GPU" } else { "CPU" }
    ))
}
