//! The `tendon` program: plays scenes in a window with the editor, and runs, samples,
//! simulates, bakes, renders and benchmarks them headless.

use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use tendon::bench;
use tendon::ecs::{Headless, ParticleState, TickStats, snapshot};
use tendon::io as tendon_io;

#[derive(Parser)]
#[command(
    name = "tendon",
    version,
    about = "Real-time character animation: splines, FK/IK, skinning, particles."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Runs a scene headless for a while and prints a summary.
    Run {
        /// A built-in scene (default, human, waterfall, crowd) or a .gltf/.glb file.
        scene: String,
        /// Simulated seconds.
        #[arg(long, default_value_t = 5.0, allow_hyphen_values = true)]
        seconds: f32,
        /// Clip to play (the scene's default when omitted).
        #[arg(long)]
        clip: Option<String>,
        /// Hold a file's clip at its ends instead of looping it.
        #[arg(long)]
        clamp: bool,
        /// Seconds per tick.
        #[arg(long, default_value_t = 1.0 / 60.0)]
        tick: f32,
        /// Worker threads (all cores when omitted).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Prints the state at a time: joints, skinned meshes and particles, world space.
    Sample {
        /// A built-in scene (default, human, waterfall, crowd) or a .gltf/.glb file.
        scene: String,
        /// Time in seconds (the scene is run from 0 to it).
        #[arg(long, allow_hyphen_values = true)]
        time: f32,
        /// Clip to play (the scene's default when omitted).
        #[arg(long)]
        clip: Option<String>,
        /// Hold a file's clip at its ends instead of looping it.
        #[arg(long)]
        clamp: bool,
        /// Print JSON (otherwise a short summary).
        #[arg(long)]
        json: bool,
        /// Seconds per tick.
        #[arg(long, default_value_t = 1.0 / 60.0)]
        tick: f32,
    },
    /// Prints the particles after simulating for a while.
    Simulate {
        /// A built-in scene (default, human, waterfall, crowd) or a .gltf/.glb file.
        scene: String,
        /// Simulated seconds.
        #[arg(long, allow_hyphen_values = true)]
        seconds: f32,
        /// Print JSON (otherwise a short summary).
        #[arg(long)]
        json: bool,
        /// Seconds per tick.
        #[arg(long, default_value_t = 1.0 / 60.0)]
        tick: f32,
    },
    /// Samples a scene's evaluated animation (tracks, IK, skinning, particles) into a
    /// glTF binary (.glb) that other tools open.
    Bake {
        /// A built-in scene (default, human, waterfall, crowd) or a .gltf/.glb/.js3d file.
        scene: String,
        /// Seconds to bake.
        #[arg(long, allow_hyphen_values = true)]
        seconds: f32,
        /// Frames per second.
        #[arg(long, default_value_t = 24.0)]
        fps: f32,
        /// Clip to play (the scene's default when omitted).
        #[arg(long)]
        clip: Option<String>,
        /// Hold a file's clip at its ends instead of looping it.
        #[arg(long)]
        clamp: bool,
        /// Output file.
        #[arg(long)]
        out: std::path::PathBuf,
    },
    /// Renders a scene headless into a PNG sequence (works without a GPU through Mesa's
    /// software Vulkan driver).
    #[cfg(feature = "render")]
    Render {
        /// A built-in scene (default, human, waterfall, crowd) or a .gltf/.glb/.js3d file.
        scene: String,
        /// Seconds to render.
        #[arg(long, allow_hyphen_values = true)]
        seconds: f32,
        /// Frames per second.
        #[arg(long, default_value_t = 24.0)]
        fps: f32,
        /// Image size, WIDTHxHEIGHT.
        #[arg(long, default_value = "960x540")]
        size: String,
        /// Clip to play (the scene's default when omitted).
        #[arg(long)]
        clip: Option<String>,
        /// Output folder (created; frames are frame_00000.png, ...).
        #[arg(long)]
        out: std::path::PathBuf,
        /// Also write the frames as an animated GIF.
        #[arg(long)]
        gif: Option<std::path::PathBuf>,
        /// Draw bones, joints, IK handles, motion paths and the ground grid.
        #[arg(long)]
        overlays: bool,
        /// Where meshes are skinned: `gpu` (the vertex shader), `cpu` (the Skin set), or
        /// `auto` (the vertex shader on a real GPU, the CPU on a software rasteriser).
        #[arg(long, default_value = "auto")]
        skinning: String,
    },
    /// Opens the viewer and editor: real-time playback in a window, with the timeline,
    /// outliner and inspector.
    #[cfg(feature = "render")]
    Play {
        /// A built-in scene (default, human, waterfall, crowd) or a .gltf/.glb/.js3d file.
        scene: String,
        /// Clip to play (the scene's default when omitted).
        #[arg(long)]
        clip: Option<String>,
        /// Hold a file's clip at its ends instead of looping it.
        #[arg(long)]
        clamp: bool,
        /// Window size, WIDTHxHEIGHT.
        #[arg(long, default_value = "1280x800")]
        size: String,
        /// Close after this many seconds and print the frame time.
        #[arg(long)]
        exit_after: Option<f32>,
    },
    /// Runs the headline benchmarks against same-run baselines.
    Bench {
        /// Smaller sizes, fewer repetitions: seconds instead of a minute.
        #[arg(long)]
        quick: bool,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
}

fn check_time(what: &str, t: f32) -> Result<(), String> {
    if t.is_finite() && t >= 0.0 {
        Ok(())
    } else {
        Err(format!(
            "{what} must be a finite number of seconds >= 0, not {t}"
        ))
    }
}

fn check_tick(t: f32) -> Result<(), String> {
    if t.is_finite() && t > 0.0 {
        Ok(())
    } else {
        Err(format!(
            "--tick must be a positive number of seconds, not {t}"
        ))
    }
}

fn load(
    scene: &str,
    clip: Option<&str>,
    threads: Option<usize>,
    clamp: bool,
) -> Result<Headless, String> {
    let mut app = match threads {
        Some(n) => Headless::with_threads(n).map_err(|e| e.to_string())?,
        None => Headless::new(),
    };
    tendon::scene::spawn(app.world_mut(), scene, clip).map_err(|e| e.to_string())?;
    if clamp {
        app.world_mut()
            .resource_mut::<tendon::ecs::Clock>()
            .loop_range = None;
    }
    Ok(app)
}

fn summary(scene: &str, s: &TickStats) -> String {
    let per_tick = s.elapsed.as_secs_f64() * 1e3 / s.ticks.max(1) as f64;
    format!(
        "{scene}: {} ticks, {per_tick:.3} ms per tick, {} particles alive, IK residual {:.2e}",
        s.ticks, s.particles, s.ik_residual
    )
}

/// Runs to `seconds` with a progress bar when it takes a while.
fn run_with_progress(app: &mut Headless, seconds: f32, tick: f32) -> TickStats {
    let ticks = (seconds / tick).ceil() as u64;
    let bar = (ticks > 600).then(|| {
        let b = ProgressBar::new(ticks);
        if let Ok(style) = ProgressStyle::with_template("{bar:40} {pos}/{len} ticks {eta}") {
            b.set_style(style);
        }
        b
    });
    let start = Instant::now();
    let mut done = 0;
    let chunk = 60.0 * tick;
    while app.clock().elapsed < seconds {
        let to = (app.clock().elapsed + chunk).min(seconds);
        done += app.run_to(to, tick).ticks;
        if let Some(b) = &bar {
            b.set_position(done);
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    app.stats(done, start.elapsed())
}

fn print_json(value: &impl serde::Serialize) -> Result<(), String> {
    let text = serde_json::to_string(value).map_err(|e| e.to_string())?;
    let mut out = std::io::stdout().lock();
    writeln!(out, "{text}").map_err(|e| e.to_string())
}

fn main_inner(cli: Cli) -> Result<(), String> {
    match cli.command {
        #[cfg(feature = "render")]
        None if has_display() => play("default", None, false, "1280x800", None)?,
        None => {
            // No display (or not interactive): the default scene runs headless.
            let mut app = load("default", None, None, false)?;
            let stats = run_with_progress(&mut app, 5.0, 1.0 / 60.0);
            println!("{}", summary("default", &stats));
        }
        Some(Command::Run {
            scene,
            seconds,
            clip,
            clamp,
            tick,
            threads,
        }) => {
            check_time("--seconds", seconds)?;
            check_tick(tick)?;
            let mut app = load(&scene, clip.as_deref(), threads, clamp)?;
            let stats = run_with_progress(&mut app, seconds, tick);
            println!("{}", summary(&scene, &stats));
        }
        Some(Command::Sample {
            scene,
            time,
            clip,
            clamp,
            json,
            tick,
        }) => {
            check_time("--time", time)?;
            check_tick(tick)?;
            let mut app = load(&scene, clip.as_deref(), None, clamp)?;
            app.run_to(time, tick);
            let snap = snapshot(app.world_mut());
            if json {
                print_json(&snap)?;
            } else {
                let joints: usize = snap.skeletons.iter().map(|s| s.joints.len()).sum();
                let verts: usize = snap.meshes.iter().map(|m| m.positions.len()).sum();
                println!(
                    "{scene} at {time} s: {} skeletons ({joints} joints), {} meshes ({verts} vertices), {} particles",
                    snap.skeletons.len(),
                    snap.meshes.len(),
                    snap.particles.len()
                );
            }
        }
        Some(Command::Simulate {
            scene,
            seconds,
            json,
            tick,
        }) => {
            check_time("--seconds", seconds)?;
            check_tick(tick)?;
            let mut app = load(&scene, None, None, false)?;
            let stats = run_with_progress(&mut app, seconds, tick);
            let snap = snapshot(app.world_mut());
            if json {
                #[derive(serde::Serialize)]
                struct Particles {
                    time: f32,
                    particles: Vec<ParticleState>,
                }
                print_json(&Particles {
                    time: snap.time,
                    particles: snap.particles,
                })?;
            } else {
                println!("{}", summary(&scene, &stats));
            }
        }
        Some(Command::Bake {
            scene,
            seconds,
            fps,
            clip,
            clamp,
            out,
        }) => {
            check_time("--seconds", seconds)?;
            if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) {
                return Err(format!("--fps must be in (0, 1000], not {fps}"));
            }
            let mut app = load(&scene, clip.as_deref(), None, clamp)?;
            let baked = tendon::bake::bake(&mut app, seconds, fps);
            let bytes = tendon_io::export::to_glb(&baked);
            std::fs::write(&out, &bytes).map_err(|e| format!("{}: {e}", out.display()))?;
            println!(
                "{}: {} frames at {fps} fps, {} skinned meshes, {} rigid meshes, {} bytes",
                out.display(),
                baked.frames,
                baked.skins.len(),
                baked.meshes.len(),
                bytes.len()
            );
        }
        #[cfg(feature = "render")]
        Some(Command::Render {
            scene,
            seconds,
            fps,
            size,
            clip,
            out,
            gif,
            overlays,
            skinning,
        }) => render(
            &scene,
            (seconds, fps),
            &size,
            clip.as_deref(),
            (&out, gif.as_deref()),
            &skinning,
            tendon::render::Style {
                overlays: if overlays {
                    tendon::render::Overlays::ALL
                } else {
                    tendon::render::Overlays::NONE
                },
                ..Default::default()
            },
        )?,
        #[cfg(feature = "render")]
        Some(Command::Play {
            scene,
            clip,
            clamp,
            size,
            exit_after,
        }) => play(&scene, clip.as_deref(), clamp, &size, exit_after)?,
        Some(Command::Bench { quick, json }) => {
            let rows = bench::run(quick, |w| {
                if !json {
                    eprintln!("done: {w}");
                }
            });
            if json {
                print_json(&rows)?;
            } else {
                println!(
                    "threads: {}\n{:<100} {:>12} {:>12} {:>8}  baseline",
                    rayon::current_num_threads(),
                    "work",
                    "tendon ms",
                    "base ms",
                    "ratio"
                );
                for r in rows {
                    println!(
                        "{:<100} {:>12.3} {:>12.3} {:>8.2}  {}",
                        r.work, r.tendon_ms, r.baseline_ms, r.ratio, r.baseline
                    );
                }
            }
        }
    }
    Ok(())
}

/// True for an interactive run with a display to open a window on.
#[cfg(feature = "render")]
fn has_display() -> bool {
    use std::io::IsTerminal;
    let set = |v: &str| std::env::var_os(v).is_some_and(|s| !s.is_empty());
    (set("DISPLAY") || set("WAYLAND_DISPLAY")) && std::io::stdin().is_terminal()
}

fn parse_size(size: &str) -> Result<(u32, u32), String> {
    size.split_once('x')
        .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)))
        .filter(|&(w, h)| w > 0 && h > 0)
        .ok_or_else(|| format!("--size must be WIDTHxHEIGHT, not `{size}`"))
}

/// `tendon play`: the window, the editor, and Save through glTF export.
#[cfg(feature = "render")]
fn play(
    scene: &str,
    clip: Option<&str>,
    clamp: bool,
    size: &str,
    exit_after: Option<f32>,
) -> Result<(), String> {
    use tendon::render::editor::{Editor, animation_end};
    use tendon::render::viewer::{ViewerOptions, run};
    let (w, h) = parse_size(size)?;
    if let Some(t) = exit_after {
        check_time("--exit-after", t)?;
    }
    let app = load(scene, clip, None, clamp)?;
    let mut editor = Editor::default();
    editor.save = Some(Box::new(|app: &mut Headless, path: &std::path::Path| {
        let end = animation_end(app.world_mut());
        let fps = app.clock().frame_rate;
        tendon::bake::save_glb(app, path, end, fps)
    }));
    editor.save_path = format!(
        "{}-edited.glb",
        std::path::Path::new(scene)
            .file_stem()
            .map_or("scene".into(), |s| s.to_string_lossy())
    );
    let stats = run(
        app,
        editor,
        ViewerOptions {
            title: format!("Tendon: {scene}"),
            size: [w, h],
            exit_after,
        },
    )
    .map_err(|e| e.to_string())?;
    println!(
        "{scene}: {} frames in {:.1} s, {:.1} ms per frame",
        stats.frames,
        stats.seconds,
        stats.frame_ms()
    );
    Ok(())
}

/// `tendon render`: a fixed camera framing the scene's first frame, then one PNG per frame.
#[cfg(feature = "render")]
fn render(
    scene: &str,
    (seconds, fps): (f32, f32),
    size: &str,
    clip: Option<&str>,
    (out, gif): (&std::path::Path, Option<&std::path::Path>),
    skinning: &str,
    mut style: tendon::render::Style,
) -> Result<(), String> {
    use tendon::render::{Camera, Renderer, bounds};
    check_time("--seconds", seconds)?;
    if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) {
        return Err(format!("--fps must be in (0, 1000], not {fps}"));
    }
    let (w, h) = parse_size(size)?;
    if !matches!(skinning, "auto" | "gpu" | "cpu") {
        return Err(format!(
            "--skinning must be auto, gpu or cpu, not `{skinning}`"
        ));
    }
    let renderer = Renderer::new().map_err(|e| e.to_string())?;
    let mut app = load(scene, clip, None, false)?;
    app.tick(0.0);
    let (lo, hi) = bounds(app.world_mut()).unwrap_or((glam::Vec3::splat(-1.0), glam::Vec3::ONE));
    let camera = Camera::framing(lo, hi, glam::Vec3::new(1.0, 0.6, 1.6));
    style.gpu_skinning = match skinning {
        "auto" => renderer.prefers_gpu_skinning(),
        "gpu" => renderer.gpu_skinning(),
        _ => false,
    };
    if style.gpu_skinning {
        // The vertex shader skins; the CPU keeps only what colliders need.
        app.world_mut()
            .insert_resource(tendon::ecs::SkinTarget::Gpu);
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let frames = (seconds * fps).floor() as u64 + 1;
    let bar = ProgressBar::new(frames);
    if let Ok(s) = ProgressStyle::with_template("{bar:40} {pos}/{len} frames {eta}") {
        bar.set_style(s);
    }
    let start = Instant::now();
    let mut encoder = match gif {
        Some(p) => {
            let file = std::fs::File::create(p).map_err(|e| format!("{}: {e}", p.display()))?;
            let mut e = tendon::render::image::codecs::gif::GifEncoder::new(file);
            e.set_repeat(tendon::render::image::codecs::gif::Repeat::Infinite)
                .map_err(|e| e.to_string())?;
            Some(e)
        }
        None => None,
    };
    let delay =
        tendon::render::image::Delay::from_numer_denom_ms(1000, fps.round().max(1.0) as u32);
    for f in 0..frames {
        if f > 0 {
            app.run_to(f as f32 / fps, 1.0 / 60.0);
        }
        let img = renderer
            .render(app.world_mut(), &camera, &style, w, h)
            .map_err(|e| e.to_string())?;
        let path = out.join(format!("frame_{f:05}.png"));
        img.save(&path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        if let Some(e) = &mut encoder {
            e.encode_frame(tendon::render::image::Frame::from_parts(img, 0, 0, delay))
                .map_err(|e| e.to_string())?;
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let ms = start.elapsed().as_secs_f64() * 1e3 / frames as f64;
    println!(
        "{}: {frames} frames of {w}x{h} on {}, {} skinning, {ms:.1} ms per frame (simulation included)",
        out.display(),
        renderer.adapter,
        if style.gpu_skinning { "GPU" } else { "CPU" }
    );
    Ok(())
}

fn main() -> ExitCode {
    match main_inner(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
