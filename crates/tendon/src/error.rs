//! Everything that stops the program, as the one line the user sees, and the program's
//! way of writing to stdout (a closed pipe ends it quietly).

use std::fmt::Display;
use std::io::Write;
use std::path::PathBuf;

use crate::args::RangeError;

/// Everything that stops the program; `Display` is the one line the user sees.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A command-line argument clap refused.
    #[error("{0}")]
    Usage(String),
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
    /// A run whose emitters would step past the limit.
    #[error(
        "{scene}: {seconds} s is {steps:.0} emitter steps (emitter `{emitter}` steps every {step} s), over the limit of {limit} (raise it with --max-substeps)"
    )]
    TooManySubsteps {
        scene: String,
        seconds: f64,
        steps: f64,
        emitter: String,
        step: f32,
        limit: u64,
    },
    /// A bake or render over the frame limit.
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
    Video(#[from] crate::video::VideoError),
    /// The renderer failed.
    #[cfg(feature = "render")]
    #[error(transparent)]
    Render(#[from] tendon::render::RenderError),
    /// Stdout was closed by its reader (`| head`): not a failure.
    #[error("broken pipe")]
    BrokenPipe,
}

/// The program's result.
pub type Result<T, E = CliError> = std::result::Result<T, E>;

impl CliError {
    /// A clap error as one line: a value out of its range as `--flag must be ..., not
    /// X`; anything else as clap's first line, without its prefix.
    pub fn from_clap(e: &clap::Error) -> Self {
        use clap::error::{ContextKind, ContextValue, ErrorKind};
        let range = std::error::Error::source(e).and_then(|s| s.downcast_ref::<RangeError>());
        if let (ErrorKind::ValueValidation, Some(range)) = (e.kind(), range)
            && let Some(ContextValue::String(arg)) = e.get(ContextKind::InvalidArg)
        {
            let flag = arg.split_whitespace().next().unwrap_or(arg);
            return Self::Usage(format!("{flag} {range}"));
        }
        let text = e.render().to_string();
        let first = text.lines().next().unwrap_or("bad arguments");
        let first = first.trim_start_matches("error: ");
        // Clap lists what is missing on the lines after its first: name it on that line.
        if e.kind() == ErrorKind::MissingRequiredArgument {
            let missing: Vec<&str> = text
                .lines()
                .skip(1)
                .take_while(|l| !l.trim().is_empty())
                .map(str::trim)
                .collect();
            if !missing.is_empty() {
                return Self::Usage(format!(
                    "{} {} (see --help)",
                    first.trim_end_matches(':'),
                    missing.join(", ")
                ));
            }
        }
        Self::Usage(format!("{first} (see --help)"))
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

/// Writes a line to stdout; a closed pipe ends the program quietly.
pub fn say(line: impl Display) -> Result<()> {
    let mut out = std::io::stdout().lock();
    writeln!(out, "{line}").map_err(|e| match e.kind() {
        std::io::ErrorKind::BrokenPipe => CliError::BrokenPipe,
        _ => CliError::Write {
            path: "stdout".into(),
            source: e,
        },
    })
}

/// Writes `value` as one line of JSON.
pub fn print_json(value: &impl serde::Serialize) -> Result<()> {
    let text = serde_json::to_string(value).map_err(|e| CliError::Encode(e.to_string()))?;
    say(text)
}

/// Characters of an error line printed at most: whatever a file makes a message say,
/// the line stays readable.
pub const MAX_ERROR_CHARS: usize = 2000;

/// `text`, cut to [`MAX_ERROR_CHARS`] characters with how much was left off.
pub fn capped(text: &str) -> std::borrow::Cow<'_, str> {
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

/// Refuses to write `out` over `read` (a file the command opened) unless `force`.
pub fn not_over(read: &std::path::Path, out: &std::path::Path, force: bool) -> Result<()> {
    if !force && tendon::io::files::same_file(read, out) {
        return Err(CliError::Usage(format!(
            "{} is the file being read: give --force to write over it",
            out.display()
        )));
    }
    Ok(())
}

/// Writes `bytes` in place of `path` so that an interrupted write leaves what was
/// there ([`tendon_io::files`]).
pub fn write_atomically(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    tendon::io::files::write_atomically(path, bytes).map_err(|source| CliError::Write {
        path: path.to_owned(),
        source,
    })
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
