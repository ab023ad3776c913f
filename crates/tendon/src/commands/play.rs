//! `tendon play`: the viewer and editor in a window (whose Save bakes to glTF).

use std::path::Path;

use clap::Args;
use tendon::editor::Editor;
use tendon::editor::viewer::{ViewerOptions, run};
use tendon::render::Look;

use crate::args::{SceneArgs, size, time};
use crate::error::{CliError, Result, say};
use crate::headless::load;

/// `tendon play`'s arguments.
#[derive(Args, Debug)]
pub struct PlayArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Window size, WIDTHxHEIGHT (1 to 8192 pixels a side).
    #[arg(long, default_value = "1280x800", value_parser = size)]
    pub size: (u32, u32),
    /// Close after this many seconds and print the frame time.
    #[arg(long, value_parser = time, allow_negative_numbers = true)]
    pub exit_after: Option<f64>,
    /// How surfaces are shaded: `standard` or `flat` (as for `render`).
    #[arg(long, default_value = "standard", value_parser = look)]
    pub look: Look,
    /// Print `drew N frames` on stderr once N frames have been drawn (for a script
    /// that screenshots the window).
    #[arg(long, value_name = "N")]
    pub announce_frames: Option<u64>,
}

impl PlayArgs {
    /// The viewer on scene `name`, at the window's default size and look.
    pub fn named(name: &str) -> Self {
        Self {
            scene: SceneArgs::named(name),
            size: (1280, 800),
            exit_after: None,
            look: Look::Standard,
            announce_frames: None,
        }
    }
}

/// `--look`: `standard` or `flat`.
pub fn look(text: &str) -> std::result::Result<Look, String> {
    match text {
        "standard" => Ok(Look::Standard),
        "flat" => Ok(Look::Flat),
        _ => Err(format!("`{text}` is not a look (standard or flat)")),
    }
}

/// True when there is a display to open a window on.
pub fn has_display() -> bool {
    let set = |v: &str| std::env::var_os(v).is_some_and(|s| !s.is_empty());
    set("DISPLAY") || set("WAYLAND_DISPLAY")
}

/// Opens the window on the scene and plays it until it is closed.
pub fn play(args: &PlayArgs) -> Result<()> {
    let (w, h) = args.size;
    let app = load(&args.scene, None)?;
    let scene = args.scene.scene.as_str();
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
        opened: Path::new(scene).is_file().then(|| scene.into()),
        ..Editor::default()
    };
    editor.style.look = args.look;
    let stats = run(
        app,
        editor,
        ViewerOptions {
            title: format!("Tendon: {scene}"),
            size: [w, h],
            exit_after: args.exit_after.map(|t| t as f32),
            announce_frames: args.announce_frames,
        },
    )?;
    say(format_args!(
        "{scene}: {} frames in {:.1} s, {:.1} ms per frame",
        stats.frames,
        stats.seconds,
        stats.frame_ms()
    ))
}
