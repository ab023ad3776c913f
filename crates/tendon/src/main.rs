//! The `tendon` program: plays scenes in a window with the editor, and runs, samples,
//! simulates, bakes, renders and benchmarks them headless. One module per command
//! (`commands`), the arguments they share and their checks (`args`), what the headless
//! commands share (`headless`), and the one-line errors (`error`).
//!
//! Every failure is one line on stderr (`error: ...`) and exit code 1; success prints
//! nothing on stderr except `warning: ...` lines about the input.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod args;
mod commands;
mod error;
mod headless;
#[cfg(feature = "render")]
mod video;

use args::{Limits, SceneArgs};
use commands::{bake, bench, info, run, sample, simulate};
use error::{CliError, Result, capped, say};

#[derive(Parser)]
#[command(
    name = "tendon",
    version,
    about = "Real-time character animation: splines, FK/IK, skinning, particles."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    limits: Limits,
}

#[derive(Subcommand)]
enum Command {
    /// Runs a scene headless for a while and prints a summary.
    Run(run::RunArgs),
    /// Prints the state at a time: joints, skinned meshes and particles, world space.
    Sample(sample::SampleArgs),
    /// Prints the particles after simulating for a while.
    Simulate(simulate::SimulateArgs),
    /// Samples a scene's evaluated animation (tracks, IK, skinning, particles) into a
    /// glTF binary (.glb) that other tools open.
    Bake(bake::BakeArgs),
    /// Renders a scene headless into a PNG sequence (works without a GPU through Mesa's
    /// software Vulkan driver).
    #[cfg(feature = "render")]
    Render(commands::render::RenderArgs),
    /// Opens the viewer and editor: real-time playback in a window, with the timeline,
    /// outliner and inspector.
    #[cfg(feature = "render")]
    Play(commands::play::PlayArgs),
    /// Lists what a scene file holds: clips with durations, skins and joints, meshes
    /// and morph targets (for .js3d: skeletons, IK handles, emitters, splines).
    Info(info::InfoArgs),
    /// Runs the headline benchmarks against same-run baselines.
    Bench(bench::BenchArgs),
    /// Plays another file's clips on a file's character (a bone map from names, chains
    /// and an optional map file) and writes that file with the retargeted clips added.
    Retarget(commands::retarget::RetargetArgs),
    /// Writes a glTF or GLB file as one GLB or one self-contained .gltf, losing nothing
    /// (its JSON, buffers and images kept as they are).
    Convert(commands::convert::ConvertArgs),
}

/// Without a command: the default scene, in the viewer where there is a display and a
/// terminal, else headless for five seconds.
fn default_job(limits: &Limits) -> Result<()> {
    #[cfg(feature = "render")]
    if commands::play::has_display() && std::io::IsTerminal::is_terminal(&std::io::stdin()) {
        return commands::play::play(&commands::play::PlayArgs::named("default"));
    }
    let mut app = headless::load(&SceneArgs::named("default"), None)?;
    headless::check_emitters(&mut app, "default", 5.0, limits)?;
    let stats = headless::run_with_progress(&mut app, 5.0, 1.0 / 60.0);
    say(headless::summary("default", &stats))?;
    say(
        "ran headless (no display, or not a terminal): `tendon render default --seconds 5 --out frames --gif default.gif` draws it, `tendon play default` opens the viewer on a display",
    )
}

fn main_inner(cli: Cli) -> Result<()> {
    let limits = &cli.limits;
    match &cli.command {
        None => default_job(limits),
        Some(Command::Run(a)) => run::run(a, limits),
        Some(Command::Sample(a)) => sample::sample(a, limits),
        Some(Command::Simulate(a)) => simulate::simulate(a, limits),
        Some(Command::Bake(a)) => bake::bake(a, limits),
        #[cfg(feature = "render")]
        Some(Command::Render(a)) => commands::render::render(a, limits),
        #[cfg(feature = "render")]
        Some(Command::Play(a)) => commands::play::play(a),
        Some(Command::Info(a)) => info::print(a),
        Some(Command::Bench(a)) => bench::bench(a),
        Some(Command::Retarget(a)) => commands::retarget::retarget(a),
        Some(Command::Convert(a)) => commands::convert::convert(a),
    }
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
        Err(e) => Err(CliError::from_clap(&e)),
    };
    match result {
        Ok(()) | Err(CliError::BrokenPipe) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", capped(&e.to_string()));
            ExitCode::FAILURE
        }
    }
}
