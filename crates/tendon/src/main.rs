//! The `tendon` program: plays scenes in a window with the editor, and runs, samples,
//! simulates, bakes, renders and benchmarks them headless.
//!
//! Every failure is one line on stderr (`error: ...`) and exit code 1; success prints
//! nothing on stderr except `warning: ...` lines about the input.

use std::fmt::Display;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};

mod info;
#[cfg(feature = "render")]
mod video;
use indicatif::{ProgressBar, ProgressStyle};
use tendon::bench;
use tendon::ecs::{Emitter, Headless, ParticleState, TickStats, snapshot};
use tendon::io as tendon_io;

/// What a scene argument accepts.
const SCENE_HELP: &str =
    "A built-in scene (default, human, waterfall, crowd) or a .gltf, .glb or .js3d file";

/// Ticks one command may run unless `--max-ticks` says otherwise: 4.6 hours of
/// simulated time at 60 ticks a second. It bounds the wait a mistyped number can cause.
const DEFAULT_MAX_TICKS: u64 = 1_000_000;

/// Frames one bake or render may make unless `--max-frames` says otherwise: 69 minutes
/// at 24 fps. The default scene bakes to about 13 KB a frame, so the limit bounds such a
/// bake near 1.3 GB (1,000 s at 1,000 fps would have needed 13 GB).
const DEFAULT_MAX_FRAMES: u64 = 100_000;

/// Frame sizes the program accepts, a side.
const MAX_SIDE: u32 = 8192;

#[derive(Parser)]
#[command(
    name = "tendon",
    version,
    about = "Real-time character animation: splines, FK/IK, skinning, particles."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Most ticks one command may run (a longer run is refused before it starts).
    #[arg(long, global = true, default_value_t = DEFAULT_MAX_TICKS)]
    max_ticks: u64,
    /// Most frames one bake or render may make (a longer one is refused before it
    /// starts: a bake keeps every frame in memory until it writes the file).
    #[arg(long, global = true, default_value_t = DEFAULT_MAX_FRAMES)]
    max_frames: u64,
}

/// What to load and how its clip plays: every command that opens a scene takes these.
#[derive(clap::Args)]
struct SceneArgs {
    #[arg(help = SCENE_HELP)]
    scene: String,
    /// Clip to play (the scene's default when omitted).
    #[arg(long)]
    clip: Option<String>,
    /// Hold a file's clip at its ends instead of looping it.
    #[arg(long)]
    clamp: bool,
    /// Cross-fade a file's characters from the clip to this one (see --fade-at, --fade-time).
    #[arg(long, conflicts_with = "blend")]
    fade_to: Option<String>,
    /// Seconds at which the cross-fade starts.
    #[arg(long, default_value_t = 0.0, value_parser = seconds, allow_negative_numbers = true)]
    fade_at: f64,
    /// Seconds the cross-fade takes (smoothstep).
    #[arg(long, default_value = "0.5", value_parser = seconds, allow_negative_numbers = true)]
    fade_time: f64,
    /// Blend a file's characters' clips at fixed weights: CLIP:WEIGHT,CLIP:WEIGHT,...
    #[arg(long)]
    blend: Option<String>,
    /// Most particles one emitter may keep alive (rate × lifetime; default 10,000,000).
    #[arg(long)]
    max_particles: Option<usize>,
    /// Most particles one emitter may spawn a step (rate × step; default 100,000).
    #[arg(long)]
    max_spawns: Option<usize>,
    /// Most mesh vertices a file may make after instancing (default 10,000,000).
    #[arg(long)]
    max_vertices: Option<usize>,
}

impl SceneArgs {
    /// Scene `name` with its default clip, looping, unblended.
    fn named(name: &str) -> Self {
        Self {
            scene: name.into(),
            clip: None,
            clamp: false,
            fade_to: None,
            fade_at: 0.0,
            fade_time: 0.5,
            blend: None,
            max_particles: None,
            max_spawns: None,
            max_vertices: None,
        }
    }
}

/// The frames `bake` and `render` sample.
#[derive(clap::Args)]
struct Frames {
    /// Seconds to sample, from 0 (frames at 0, 1/fps, ..., up to this time).
    #[arg(long, value_parser = seconds, allow_negative_numbers = true)]
    seconds: f64,
    /// Frames per second.
    #[arg(long, default_value_t = 24.0, allow_negative_numbers = true)]
    fps: f32,
}

#[derive(Subcommand)]
enum Command {
    /// Runs a scene headless for a while and prints a summary.
    Run {
        #[command(flatten)]
        scene: SceneArgs,
        /// Simulated seconds.
        #[arg(long, default_value = "5", value_parser = seconds, allow_negative_numbers = true)]
        seconds: f64,
        /// Seconds per tick (a number or a fraction such as 1/120).
        #[arg(long, default_value = "1/60", value_parser = seconds, allow_negative_numbers = true)]
        tick: f64,
        /// Worker threads: 0 (the default) for one per core, at most 4 per core.
        #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
        threads: i64,
    },
    /// Prints the state at a time: joints, skinned meshes and particles, world space.
    Sample {
        #[command(flatten)]
        scene: SceneArgs,
        /// Time in seconds. A scene without particles or root motion is evaluated at
        /// it directly (a pose depends on the time alone); one with them is ticked from
        /// 0 to it.
        #[arg(long, value_parser = seconds, allow_negative_numbers = true)]
        time: f64,
        /// Print JSON (otherwise a short summary).
        #[arg(long)]
        json: bool,
        /// Seconds per tick of the particle simulation and root motion (a number or a
        /// fraction).
        #[arg(long, default_value = "1/60", value_parser = seconds, allow_negative_numbers = true)]
        tick: f64,
    },
    /// Prints the particles after simulating for a while.
    Simulate {
        #[command(flatten)]
        scene: SceneArgs,
        /// Simulated seconds.
        #[arg(long, value_parser = seconds, allow_negative_numbers = true)]
        seconds: f64,
        /// Print JSON (otherwise a short summary).
        #[arg(long)]
        json: bool,
        /// Seconds per tick (a number or a fraction such as 1/120).
        #[arg(long, default_value = "1/60", value_parser = seconds, allow_negative_numbers = true)]
        tick: f64,
    },
    /// Samples a scene's evaluated animation (tracks, IK, skinning, particles) into a
    /// glTF binary (.glb) that other tools open.
    Bake {
        #[command(flatten)]
        scene: SceneArgs,
        #[command(flatten)]
        frames: Frames,
        /// Output file (.glb).
        #[arg(long)]
        out: PathBuf,
    },
    /// Renders a scene headless into a PNG sequence (works without a GPU through Mesa's
    /// software Vulkan driver).
    #[cfg(feature = "render")]
    Render {
        #[command(flatten)]
        scene: SceneArgs,
        #[command(flatten)]
        frames: Frames,
        /// Image size, WIDTHxHEIGHT (1 to 8192 pixels a side).
        #[arg(long, default_value = "960x540")]
        size: String,
        /// Output folder (created; frames are frame_00000.png, ...).
        #[arg(long)]
        out: PathBuf,
        /// Also write the frames as an animated GIF.
        #[arg(long)]
        gif: Option<PathBuf>,
        /// Also write the frames as a video a browser plays: H.264 in MP4 (`.mp4`) or VP9
        /// in WebM (`.webm`), encoded by the `ffmpeg` found on PATH (or named by
        /// `TENDON_FFMPEG`); without one, the render is refused before it starts.
        #[arg(long)]
        video: Option<PathBuf>,
        /// Draw bones, joints, IK handles, motion paths and the ground grid.
        #[arg(long)]
        overlays: bool,
        /// Where meshes are skinned: `gpu` (the vertex shader), `cpu` (the Skin set), or
        /// `auto` (the vertex shader on a real GPU, the CPU on a software rasteriser).
        #[arg(long, default_value = "auto")]
        skinning: String,
        /// Keep the camera where it starts (by default it follows characters that walk
        /// away by root motion, once they move a third of the view from where they began).
        #[arg(long)]
        fixed_camera: bool,
        /// Draw no ground plane under the scene.
        #[arg(long)]
        no_ground: bool,
        /// How surfaces are shaded: `standard` (glTF materials and textures, sun with
        /// shadows, sky, tone mapping) or `flat` (one colour per mesh, Lambert, no
        /// shadows: fast previews).
        #[arg(long, default_value = "standard", value_parser = ["standard", "flat"])]
        look: String,
    },
    /// Opens the viewer and editor: real-time playback in a window, with the timeline,
    /// outliner and inspector.
    #[cfg(feature = "render")]
    Play {
        #[command(flatten)]
        scene: SceneArgs,
        /// Window size, WIDTHxHEIGHT (1 to 8192 pixels a side).
        #[arg(long, default_value = "1280x800")]
        size: String,
        /// Close after this many seconds and print the frame time.
        #[arg(long, value_parser = seconds, allow_negative_numbers = true)]
        exit_after: Option<f64>,
        /// How surfaces are shaded: `standard` or `flat` (as for `render`).
        #[arg(long, default_value = "standard", value_parser = ["standard", "flat"])]
        look: String,
    },
    /// Lists what a scene file holds: clips with durations, skins and joints, meshes
    /// and morph targets (for .js3d: skeletons, IK handles, emitters, splines).
    Info {
        #[arg(help = SCENE_HELP)]
        scene: String,
        /// Print JSON (otherwise one line per item).
        #[arg(long)]
        json: bool,
    },
    /// Runs the headline benchmarks against same-run baselines.
    Bench {
        /// A tenth of the sizes and a third of the repetitions, for a first look: the
        /// ratios are noisier and small sizes favour neither side.
        #[arg(long)]
        quick: bool,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
}

/// Everything that stops the program; `Display` is the one line the user sees.
#[derive(Debug, thiserror::Error)]
enum CliError {
    /// A command-line argument clap refused.
    #[error("{0}")]
    Usage(String),
    /// A number outside its range.
    #[error("{flag} must be {range}, not {value}")]
    Range {
        flag: &'static str,
        range: String,
        value: String,
    },
    /// A size that is not WIDTHxHEIGHT.
    #[error("--size must be WIDTHxHEIGHT (for example 960x540), not `{0}`")]
    SizeFormat(String),
    /// A size with a side out of range.
    #[error("--size {0}: each side must be 1 to {MAX_SIDE} pixels")]
    SizeRange(String),
    /// A run over the tick limit.
    #[error(
        "{seconds} s in ticks of {tick} s is {ticks:.0} ticks, over the limit of {limit} (raise it with --max-ticks, or use a longer --tick)",
        tick = fraction(*tick)
    )]
    TooManyTicks {
        seconds: f64,
        tick: f64,
        ticks: f64,
        limit: u64,
    },
    #[error(
        "{seconds} s at {fps} fps is {frames:.0} frames, over the limit of {limit} (raise it with --max-frames)"
    )]
    TooManyFrames {
        seconds: f64,
        fps: f32,
        frames: f64,
        limit: u64,
    },
    /// No display for a window.
    #[error(
        "no display (DISPLAY / WAYLAND_DISPLAY unset): try `tendon render {0} --seconds 5 --out frames` for images"
    )]
    NoDisplay(String),
    /// The scene could not be loaded.
    #[error(transparent)]
    Load(#[from] tendon::load::LoadError),
    /// The worker threads could not be started.
    #[error("could not start the worker threads: {0}")]
    Threads(#[from] rayon::ThreadPoolBuildError),
    /// A file or folder could not be written.
    #[error("{}: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    /// Output could not be encoded.
    #[error("{0}")]
    Encode(String),
    /// `--video` without an encoder, or one that failed.
    #[cfg(feature = "render")]
    #[error("{0}")]
    Video(#[from] video::VideoError),
    /// The renderer failed.
    #[cfg(feature = "render")]
    #[error(transparent)]
    Render(#[from] tendon::render::RenderError),
    /// Stdout was closed by its reader (`| head`): not a failure.
    #[error("broken pipe")]
    BrokenPipe,
}

type Result<T, E = CliError> = std::result::Result<T, E>;

/// Seconds as a number or a fraction (`1/60`); ranges are checked by each command.
fn seconds(text: &str) -> std::result::Result<f64, String> {
    let parse = |s: &str| {
        s.trim()
            .parse::<f64>()
            .map_err(|_| format!("`{text}` is not a number of seconds"))
    };
    match text.split_once('/') {
        Some((a, b)) => Ok(parse(a)? / parse(b)?),
        None => parse(text),
    }
}

/// `tick` as the user probably wrote it: `1/60` rather than `0.016666668`.
fn fraction(tick: f64) -> String {
    let per_second = 1.0 / tick;
    let whole = per_second.round();
    if whole >= 2.0 && (per_second - whole).abs() < 1e-3 {
        format!("1/{whole}")
    } else {
        tick.to_string()
    }
}

fn check_time(flag: &'static str, t: f64) -> Result<()> {
    if t.is_finite() && t >= 0.0 {
        Ok(())
    } else {
        Err(CliError::Range {
            flag,
            range: "a finite number of seconds >= 0".into(),
            value: t.to_string(),
        })
    }
}

fn check_tick(t: f64) -> Result<()> {
    if t.is_finite() && t > 0.0 {
        Ok(())
    } else {
        Err(CliError::Range {
            flag: "--tick",
            range: "a positive number of seconds".into(),
            value: t.to_string(),
        })
    }
}

fn check_fps(fps: f32) -> Result<()> {
    if fps.is_finite() && fps > 0.0 && fps <= 1000.0 {
        Ok(())
    } else {
        Err(CliError::Range {
            flag: "--fps",
            range: "in (0, 1000]".into(),
            value: fps.to_string(),
        })
    }
}

/// Refuses a bake or render of `seconds` at `fps` past `limit` frames.
fn check_frames(seconds: f64, fps: f32, limit: u64) -> Result<()> {
    let frames = (seconds * f64::from(fps)).floor() + 1.0;
    if frames <= limit as f64 {
        Ok(())
    } else {
        Err(CliError::TooManyFrames {
            seconds,
            fps,
            frames,
            limit,
        })
    }
}

/// Refuses a run of `seconds` in ticks of `tick` past `limit` ticks.
fn check_ticks(seconds: f64, tick: f64, limit: u64) -> Result<()> {
    let ticks = (seconds / tick - 1e-6).ceil().max(0.0);
    if ticks <= limit as f64 {
        Ok(())
    } else {
        Err(CliError::TooManyTicks {
            seconds,
            tick,
            ticks,
            limit,
        })
    }
}

/// `--threads`: 0 is one per core; more than four per core is refused.
fn check_threads(threads: i64) -> Result<Option<usize>> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let most = 4 * cores;
    match usize::try_from(threads) {
        Ok(0) => Ok(None),
        Ok(n) if n <= most => Ok(Some(n)),
        _ => Err(CliError::Range {
            flag: "--threads",
            range: format!("0 (one per core) to {most} (4 per core on {cores} cores)"),
            value: threads.to_string(),
        }),
    }
}

fn parse_size(size: &str) -> Result<(u32, u32)> {
    let (w, h) = size
        .split_once('x')
        .and_then(|(w, h)| Some((w.trim().parse::<u64>().ok()?, h.trim().parse::<u64>().ok()?)))
        .ok_or_else(|| CliError::SizeFormat(size.to_owned()))?;
    let side = 1..=u64::from(MAX_SIDE);
    if side.contains(&w) && side.contains(&h) {
        Ok((w as u32, h as u32))
    } else {
        Err(CliError::SizeRange(size.to_owned()))
    }
}

/// Writes a line to stdout; a closed pipe ends the program quietly.
fn say(line: impl Display) -> Result<()> {
    let mut out = std::io::stdout().lock();
    writeln!(out, "{line}").map_err(|e| match e.kind() {
        std::io::ErrorKind::BrokenPipe => CliError::BrokenPipe,
        _ => CliError::Write {
            path: "stdout".into(),
            source: e,
        },
    })
}

fn print_json(value: &impl serde::Serialize) -> Result<()> {
    let text = serde_json::to_string(value).map_err(|e| CliError::Encode(e.to_string()))?;
    say(text)
}

fn load(args: &SceneArgs, threads: Option<usize>) -> Result<Headless> {
    let mut app = match threads {
        Some(n) => Headless::with_threads(n)?,
        None => Headless::new(),
    };
    let d = tendon::ecs::LoadLimits::default();
    app.world_mut().insert_resource(tendon::ecs::LoadLimits {
        particles: tendon::core::particles::ParticleLimits {
            max_alive: args.max_particles.unwrap_or(d.particles.max_alive),
            max_spawns_per_step: args.max_spawns.unwrap_or(d.particles.max_spawns_per_step),
        },
        max_vertices: args.max_vertices.unwrap_or(d.max_vertices),
    });
    let loaded = tendon::load::spawn(app.world_mut(), &args.scene, args.clip.as_deref())?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    blend_characters(&mut app, args)?;
    if args.clamp {
        app.world_mut()
            .resource_mut::<tendon::ecs::Clock>()
            .loop_range = None;
    }
    Ok(app)
}

/// `--fade-to` / `--blend`: a [`ClockBlend`](tendon::ecs::ClockBlend) on every character
/// of the file, its clips named as the file names them.
fn blend_characters(app: &mut Headless, args: &SceneArgs) -> Result<()> {
    use tendon::core::animation::FadeCurve;
    use tendon::ecs::{Character, ClockBlend, FollowClock};
    if args.fade_to.is_none() && args.blend.is_none() {
        return Ok(());
    }
    check_time("--fade-at", args.fade_at)?;
    check_time("--fade-time", args.fade_time)?;
    let world = app.world_mut();
    // Scotty3D skeletons with clips blend through an animator too.
    let skeletons: Vec<_> = world
        .query_filtered::<tendon::ecs::bevy_ecs::entity::Entity, (
            tendon::ecs::bevy_ecs::query::With<tendon::ecs::Skeleton>,
            tendon::ecs::bevy_ecs::query::Without<tendon::ecs::Animator>,
        )>()
        .iter(world)
        .collect();
    for e in skeletons {
        if tendon::ecs::play_skeleton_clips(world, e).is_some() {
            world.entity_mut(e).insert(FollowClock);
        }
    }
    let characters: Vec<_> = world
        .query_filtered::<(
            tendon::ecs::bevy_ecs::entity::Entity,
            &Character,
        ), tendon::ecs::bevy_ecs::query::With<FollowClock>>()
        .iter(world)
        .map(|(e, c)| (e, c.0.clone()))
        .collect();
    if characters.is_empty() {
        return Err(CliError::Usage(format!(
            "--fade-to and --blend play a scene's characters and skeletons with clips; {} has none",
            args.scene
        )));
    }
    for (e, asset) in characters {
        let clip = |name: &str| {
            asset.clip(name).ok_or_else(|| {
                CliError::Usage(format!(
                    "{}: no clip `{name}` (clips: {})",
                    args.scene,
                    asset
                        .clips
                        .iter()
                        .map(|c| c.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })
        };
        let blend = match (&args.fade_to, &args.blend) {
            (Some(to), _) => ClockBlend::Fade {
                from: args.clip.as_deref().map_or(Ok(0), clip)?,
                to: clip(to)?,
                at: args.fade_at as f32,
                seconds: args.fade_time as f32,
                curve: FadeCurve::Smoothstep,
            },
            (None, Some(list)) => {
                let mut weights = Vec::new();
                for item in list.split(',') {
                    let (name, w) = item
                        .split_once(':')
                        .and_then(|(n, w)| Some((n.trim(), w.trim().parse::<f32>().ok()?)))
                        .filter(|(_, w)| w.is_finite() && *w >= 0.0)
                        .ok_or_else(|| CliError::Range {
                            flag: "--blend",
                            range: "CLIP:WEIGHT,... with weights >= 0".into(),
                            value: format!("`{list}`"),
                        })?;
                    weights.push((clip(name)?, w));
                }
                ClockBlend::Fixed(weights)
            }
            (None, None) => continue,
        };
        world.entity_mut(e).insert(blend);
    }
    // Each clip loops on its own length: the clock must not wrap at the first one's.
    world.resource_mut::<tendon::ecs::Clock>().loop_range = None;
    Ok(())
}

/// Whether where the scene is at a time depends on the ticks before it: particles
/// are simulated, and root motion moves a character by each tick's step.
fn depends_on_its_past(app: &mut Headless) -> bool {
    let world = app.world_mut();
    world.query::<&Emitter>().iter(world).next().is_some()
        || world
            .query::<&tendon::ecs::Animator>()
            .iter(world)
            .any(|a| a.0.root_motion.is_some())
}

fn summary(scene: &str, s: &TickStats) -> String {
    let per_tick = s.elapsed.as_secs_f64() * 1e3 / s.ticks.max(1) as f64;
    format!(
        "{scene}: {} ticks, {per_tick:.3} ms per tick, {} particles alive, IK residual {:.2e}",
        s.ticks, s.particles, s.ik_residual
    )
}

/// A bar on stderr for `len` steps of `unit`; drawn only on a terminal.
fn progress_bar(len: u64, unit: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if let Ok(style) =
        ProgressStyle::with_template(&format!("{{bar:40}} {{pos}}/{{len}} {unit} {{eta}}"))
    {
        bar.set_style(style);
    }
    bar
}

/// Runs to `seconds` in ticks of `tick`, with a progress bar on a terminal: chunks of
/// 60 ticks on one grid from 0, so the count is what [`check_ticks`] said (600 for 10 s
/// of 1/60) and the run ends on `seconds` exactly.
fn run_with_progress(app: &mut Headless, seconds: f64, tick: f64) -> TickStats {
    let from = app.clock().elapsed;
    let total = ((seconds - from) / tick - 1e-6).ceil().max(0.0) as u64;
    let bar = progress_bar(total, "ticks");
    let start = Instant::now();
    let mut done = 0;
    while done < total {
        let next = (done + 60).min(total);
        let to = if next == total {
            seconds
        } else {
            from + next as f64 * tick
        };
        let ran = app.run_to(to, tick).ticks;
        if ran == 0 {
            // A paused or stopped clock: nothing more will move.
            break;
        }
        done += ran;
        bar.set_position(done);
    }
    bar.finish_and_clear();
    app.stats(done, start.elapsed())
}

/// Points the graphics stack at a private runtime folder when the session has none,
/// so Mesa does not warn about it on every run.
fn ensure_runtime_dir() {
    let usable = std::env::var_os("XDG_RUNTIME_DIR")
        .map(PathBuf::from)
        .is_some_and(|p| p.is_dir());
    if usable {
        return;
    }
    let dir = std::env::temp_dir().join(format!("tendon-runtime-{}", std::process::id()));
    #[cfg(unix)]
    let made = {
        use std::os::unix::fs::DirBuilderExt;
        std::fs::DirBuilder::new()
            .recursive(true)
            .mode(0o700)
            .create(&dir)
            .is_ok()
    };
    #[cfg(not(unix))]
    let made = std::fs::create_dir_all(&dir).is_ok();
    if made {
        // SAFETY: called first thing in `main`, before any other thread exists.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
    }
}

fn main_inner(cli: Cli) -> Result<()> {
    let (max_ticks, max_frames) = (cli.max_ticks, cli.max_frames);
    match cli.command {
        #[cfg(feature = "render")]
        None if has_display() && std::io::IsTerminal::is_terminal(&std::io::stdin()) => play(
            &SceneArgs::named("default"),
            "1280x800",
            None,
            Default::default(),
        )?,
        None => {
            // No display (or not interactive): the default scene runs headless.
            let mut app = load(&SceneArgs::named("default"), None)?;
            let stats = run_with_progress(&mut app, 5.0, 1.0 / 60.0);
            say(summary("default", &stats))?;
            say(
                "ran headless (no display, or not a terminal): `tendon render default --seconds 5 --out frames --gif default.gif` draws it, `tendon play default` opens the viewer on a display",
            )?;
        }
        Some(Command::Run {
            scene,
            seconds,
            tick,
            threads,
        }) => {
            check_time("--seconds", seconds)?;
            check_tick(tick)?;
            check_ticks(seconds, tick, max_ticks)?;
            let threads = check_threads(threads)?;
            let mut app = load(&scene, threads)?;
            let stats = run_with_progress(&mut app, seconds, tick);
            say(summary(&scene.scene, &stats))?;
        }
        Some(Command::Sample {
            scene,
            time,
            json,
            tick,
        }) => {
            check_time("--time", time)?;
            check_tick(tick)?;
            let mut app = load(&scene, None)?;
            if depends_on_its_past(&mut app) {
                check_ticks(time, tick, max_ticks)?;
                if run_with_progress(&mut app, time, tick).ticks == 0 {
                    // Time 0 runs no tick: evaluate it, as every other time is.
                    app.evaluate_at(time);
                }
            } else {
                app.evaluate_at(time);
            }
            let snap = snapshot(app.world_mut());
            if json {
                print_json(&snap)?;
            } else {
                let joints: usize = snap.skeletons.iter().map(|s| s.joints.len()).sum();
                let verts: usize = snap.meshes.iter().map(|m| m.positions.len()).sum();
                say(format_args!(
                    "{} at {time} s: {} skeletons ({joints} joints), {} meshes ({verts} vertices), {} particles",
                    scene.scene,
                    snap.skeletons.len(),
                    snap.meshes.len(),
                    snap.particles.len()
                ))?;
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
            check_ticks(seconds, tick, max_ticks)?;
            let mut app = load(&scene, None)?;
            let stats = run_with_progress(&mut app, seconds, tick);
            let snap = snapshot(app.world_mut());
            if json {
                #[derive(serde::Serialize)]
                struct Particles {
                    time: f64,
                    particles: Vec<ParticleState>,
                }
                print_json(&Particles {
                    time: snap.time,
                    particles: snap.particles,
                })?;
            } else {
                say(summary(&scene.scene, &stats))?;
            }
        }
        Some(Command::Bake {
            scene,
            frames: Frames { seconds, fps },
            out,
        }) => {
            check_time("--seconds", seconds)?;
            check_fps(fps)?;
            check_frames(seconds, fps, max_frames)?;
            check_ticks(seconds, 1.0 / 60.0_f64.max(f64::from(fps)), max_ticks)?;
            let mut app = load(&scene, None)?;
            let bar = progress_bar((seconds * f64::from(fps)).floor() as u64 + 1, "frames");
            let baked =
                tendon::bake::bake_with_progress(&mut app, seconds as f32, fps, |done, _| {
                    bar.set_position(done as u64)
                });
            bar.finish_and_clear();
            let bytes = tendon_io::export::to_glb(&baked);
            std::fs::write(&out, &bytes).map_err(|source| CliError::Write {
                path: out.clone(),
                source,
            })?;
            say(format_args!(
                "{}: {} frames at {fps} fps, {} skinned meshes, {} rigid meshes, {} bytes",
                out.display(),
                baked.frames,
                baked.skins.len(),
                baked.meshes.len(),
                bytes.len()
            ))?;
        }
        #[cfg(feature = "render")]
        Some(Command::Render {
            scene,
            frames,
            size,
            out,
            gif,
            video,
            overlays,
            skinning,
            fixed_camera,
            no_ground,
            look,
        }) => render(
            &scene,
            (&frames, max_ticks, max_frames),
            &size,
            (&out, gif.as_deref(), video.as_deref()),
            (&skinning, fixed_camera),
            tendon::render::Style {
                overlays: if overlays {
                    tendon::render::Overlays::ALL
                } else {
                    tendon::render::Overlays::NONE
                },
                ground: (!no_ground).then_some(tendon::render::GROUND),
                sky_backdrop: Some(tendon::render::SKY),
                look: parse_look(&look),
                ..Default::default()
            },
        )?,
        #[cfg(feature = "render")]
        Some(Command::Play {
            scene,
            size,
            exit_after,
            look,
        }) => play(&scene, &size, exit_after, parse_look(&look))?,
        Some(Command::Info { scene, json }) => {
            let inventory = info::info(&scene)?;
            if json {
                print_json(&inventory)?;
            } else {
                say(inventory.to_string().trim_end())?;
            }
        }
        Some(Command::Bench { quick, json }) => {
            let rows = bench::run(quick, |w| {
                if !json {
                    eprintln!("done: {w}");
                }
            });
            if json {
                print_json(&rows)?;
            } else {
                say(format_args!(
                    "threads: {}; ratio = tendon ms / base ms (below 1: Tendon is faster); cpu/wall = cores Tendon kept busy\n{:<100} {:>12} {:>12} {:>8} {:>9}  baseline",
                    rayon::current_num_threads(),
                    "work",
                    "tendon ms",
                    "base ms",
                    "ratio",
                    "cpu/wall"
                ))?;
                for r in rows {
                    say(format_args!(
                        "{:<100} {:>12.3} {:>12.3} {:>8.2} {:>9.2}  {}",
                        r.work, r.tendon_ms, r.baseline_ms, r.ratio, r.cpu_per_wall, r.baseline
                    ))?;
                }
            }
        }
    }
    Ok(())
}

/// True when there is a display to open a window on.
#[cfg(feature = "render")]
fn has_display() -> bool {
    let set = |v: &str| std::env::var_os(v).is_some_and(|s| !s.is_empty());
    set("DISPLAY") || set("WAYLAND_DISPLAY")
}

/// A `--look` value (clap has checked it is one of the two).
#[cfg(feature = "render")]
fn parse_look(look: &str) -> tendon::render::Look {
    if look == "flat" {
        tendon::render::Look::Flat
    } else {
        tendon::render::Look::Standard
    }
}

/// `tendon play`: the window and the editor (whose Save bakes to glTF).
#[cfg(feature = "render")]
fn play(
    args: &SceneArgs,
    size: &str,
    exit_after: Option<f64>,
    look: tendon::render::Look,
) -> Result<()> {
    use tendon::editor::Editor;
    use tendon::editor::viewer::{ViewerOptions, run};
    let (w, h) = parse_size(size)?;
    if let Some(t) = exit_after {
        check_time("--exit-after", t)?;
    }
    let app = load(args, None)?;
    let scene = args.scene.as_str();
    if !has_display() {
        return Err(CliError::NoDisplay(scene.to_owned()));
    }
    let mut editor = Editor {
        save_path: format!(
            "{}-edited.glb",
            Path::new(scene)
                .file_stem()
                .map_or("scene".into(), |s| s.to_string_lossy())
        ),
        ..Editor::default()
    };
    editor.style.look = look;
    let stats = run(
        app,
        editor,
        ViewerOptions {
            title: format!("Tendon: {scene}"),
            size: [w, h],
            exit_after: exit_after.map(|t| t as f32),
        },
    )?;
    say(format_args!(
        "{scene}: {} frames in {:.1} s, {:.1} ms per frame",
        stats.frames,
        stats.seconds,
        stats.frame_ms()
    ))
}

/// `tendon render`: a fixed camera framing the scene's first frame, then one PNG per frame.
#[cfg(feature = "render")]
fn render(
    scene: &SceneArgs,
    (&Frames { seconds, fps }, max_ticks, max_frames): (&Frames, u64, u64),
    size: &str,
    (out, gif, video): (&Path, Option<&Path>, Option<&Path>),
    (skinning, fixed_camera): (&str, bool),
    mut style: tendon::render::Style,
) -> Result<()> {
    use tendon::render::image::codecs::gif::{GifEncoder, Repeat};
    use tendon::render::{Camera, Renderer};
    check_time("--seconds", seconds)?;
    check_fps(fps)?;
    check_frames(seconds, fps, max_frames)?;
    check_ticks(seconds, 1.0 / 60.0_f64.max(f64::from(fps)), max_ticks)?;
    let (w, h) = parse_size(size)?;
    if !matches!(skinning, "auto" | "gpu" | "cpu") {
        return Err(CliError::Range {
            flag: "--skinning",
            range: "auto, gpu or cpu".into(),
            value: format!("`{skinning}`"),
        });
    }
    // Found before anything is rendered: a missing encoder is one line, at once.
    let video = match video {
        Some(p) => Some((p, video::encoder(p, w, h)?)),
        None => None,
    };
    let mut app = load(scene, None)?;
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
    let mut leash = (!fixed_camera)
        .then(|| tendon::render::CameraLeash::new(app.world_mut(), camera, slack))
        .flatten();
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
    let write_err = |path: &Path| {
        let path = path.to_owned();
        move |source| CliError::Write { path, source }
    };
    std::fs::create_dir_all(out).map_err(write_err(out))?;
    let frames = (seconds * f64::from(fps)).floor() as u64 + 1;
    let bar = progress_bar(frames, "frames");
    let start = Instant::now();
    let encode = |e: tendon::render::image::ImageError| CliError::Encode(e.to_string());
    let mut encoder = match gif {
        Some(p) => {
            let file = std::fs::File::create(p).map_err(write_err(p))?;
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
        img.save(&path).map_err(encode)?;
        if let Some(v) = &mut video {
            v.frame(&img)?;
        }
        if let Some(e) = &mut encoder {
            e.encode_frame(tendon::render::image::Frame::from_parts(img, 0, 0, delay))
                .map_err(encode)?;
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    if let Some(v) = video {
        v.finish()?;
    }
    let ms = start.elapsed().as_secs_f64() * 1e3 / frames as f64;
    say(format_args!(
        "{}: {frames} frames of {w}x{h} on {}, {} skinning, {ms:.1} ms per frame (simulation included)",
        out.display(),
        renderer.adapter,
        if style.gpu_skinning { "GPU" } else { "CPU" }
    ))
}

/// Characters of an error line printed at most: whatever a file makes a message say,
/// the line stays readable.
const MAX_ERROR_CHARS: usize = 2000;

/// `text`, cut to [`MAX_ERROR_CHARS`] characters with how much was left off.
fn capped(text: &str) -> std::borrow::Cow<'_, str> {
    match text.char_indices().nth(MAX_ERROR_CHARS) {
        None => text.into(),
        Some((cut, _)) => format!(
            "{}… ({} more characters)",
            &text[..cut],
            text[cut..].chars().count()
        )
        .into(),
    }
}

fn main() -> ExitCode {
    ensure_runtime_dir();
    // Rayon's global pool (the default for `--threads 0`): one pinned worker per core.
    // Failing leaves rayon's own pool, which is only slower.
    let _ = tendon_ecs::threads::init_global_pool(tendon_ecs::threads::available_cores());
    let result = match Cli::try_parse() {
        Ok(cli) => main_inner(cli),
        Err(e) if !e.use_stderr() => {
            // --help and --version.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            // clap's first line, without its prefix: one line, like every other error.
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or("bad arguments");
            Err(CliError::Usage(format!(
                "{} (see --help)",
                first.trim_start_matches("error: ")
            )))
        }
    };
    match result {
        Ok(()) | Err(CliError::BrokenPipe) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", capped(&e.to_string()));
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_error_lines_are_cut_on_a_character_boundary_with_a_count() {
        assert_eq!(capped("short"), "short");
        let long = "é".repeat(MAX_ERROR_CHARS + 5);
        let cut = capped(&long);
        assert!(cut.starts_with(&"é".repeat(MAX_ERROR_CHARS)));
        assert!(cut.ends_with("… (5 more characters)"), "{cut}");
        assert_eq!(capped(&"x".repeat(MAX_ERROR_CHARS)).len(), MAX_ERROR_CHARS);
    }
}
