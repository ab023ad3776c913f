//! `tendon render --video`: frames piped as raw RGBA into an `ffmpeg` found on the
//! machine, which encodes what a browser plays (H.264 in MP4, VP9 in WebM). Tendon
//! carries no video encoder of its own; without `ffmpeg` the render is refused before
//! it starts, with a line saying what to install.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};

/// Why a video could not be made.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    /// No encoder program.
    #[error(
        "--video {path}: no video encoder found (looked for `{program}`); install ffmpeg (Debian: `apt-get install ffmpeg`) or point TENDON_FFMPEG at one; the PNG frames and --gif need nothing"
    )]
    NoEncoder {
        /// The video asked for.
        path: String,
        /// The program looked for.
        program: String,
    },
    /// A container this does not write.
    #[error("--video {0}: the file must end in .mp4 (H.264) or .webm (VP9)")]
    Container(String),
    /// H.264 and VP9 in 4:2:0 need even sides.
    #[error("--video needs an even width and height (H.264 and VP9 in 4:2:0), not {0}x{1}")]
    OddSize(u32, u32),
    /// The encoder failed.
    #[error("--video {path}: {program} {why}")]
    Failed {
        /// The video.
        path: String,
        /// The program.
        program: String,
        /// What went wrong (its last line of output, or the exit status).
        why: String,
    },
}

/// An encoder program that answered, and the codec arguments for the container.
pub struct Encoder {
    program: PathBuf,
    codec: &'static [&'static str],
}

/// The encoder for a video at `path` of `w` × `h` frames: `TENDON_FFMPEG` or `ffmpeg`
/// on PATH, asked for its version to be sure it runs.
pub fn encoder(path: &Path, w: u32, h: u32) -> Result<Encoder, VideoError> {
    let shown = path.display().to_string();
    let codec: &'static [&'static str] = match path.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("mp4") => &[
            "-c:v",
            "libx264",
            "-preset",
            "medium",
            "-crf",
            "18",
            "-pix_fmt",
            "yuv420p",
            "-movflags",
            "+faststart",
        ],
        Some(e) if e.eq_ignore_ascii_case("webm") => &[
            "-c:v",
            "libvpx-vp9",
            "-b:v",
            "0",
            "-crf",
            "30",
            "-pix_fmt",
            "yuv420p",
        ],
        _ => return Err(VideoError::Container(shown)),
    };
    if w % 2 == 1 || h % 2 == 1 {
        return Err(VideoError::OddSize(w, h));
    }
    let program =
        std::env::var_os("TENDON_FFMPEG").map_or_else(|| PathBuf::from("ffmpeg"), PathBuf::from);
    let answers = Command::new(&program)
        .arg("-version")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !answers {
        return Err(VideoError::NoEncoder {
            path: shown,
            program: program.display().to_string(),
        });
    }
    Ok(Encoder { program, codec })
}

/// A video being written: the encoder's process, fed one frame at a time.
pub struct Video {
    child: Child,
    stdin: Option<ChildStdin>,
    path: String,
    program: String,
    /// The encoder writes here; the video lands at its path once it is done.
    file: tendon::io::files::AtomicFile,
}

impl Video {
    /// Starts `encoder` writing `path` from `w` × `h` RGBA frames at `fps`.
    pub fn start(
        encoder: Encoder,
        path: &Path,
        w: u32,
        h: u32,
        fps: f32,
    ) -> Result<Self, VideoError> {
        let shown = path.display().to_string();
        let program = encoder.program.display().to_string();
        let file = tendon::io::files::AtomicFile::create(path).map_err(|e| VideoError::Failed {
            path: shown.clone(),
            program: program.clone(),
            why: format!("cannot be written: {e}"),
        })?;
        let mut child = Command::new(&encoder.program)
            .args([
                "-hide_banner",
                "-loglevel",
                "error",
                "-y",
                "-f",
                "rawvideo",
                "-pix_fmt",
                "rgba",
            ])
            .args([
                "-s",
                &format!("{w}x{h}"),
                "-framerate",
                &format!("{fps}"),
                "-i",
                "-",
            ])
            .args(encoder.codec)
            .arg(file.temporary_path())
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| VideoError::Failed {
                path: shown.clone(),
                program: program.clone(),
                why: format!("did not start: {e}"),
            })?;
        let stdin = child.stdin.take();
        Ok(Self {
            child,
            stdin,
            path: shown,
            program,
            file,
        })
    }

    /// Sends one frame.
    pub fn frame(&mut self, img: &tendon::render::image::RgbaImage) -> Result<(), VideoError> {
        let sent = match &mut self.stdin {
            Some(stdin) => stdin.write_all(img.as_raw()),
            None => Ok(()),
        };
        match sent {
            Ok(()) => Ok(()),
            // The encoder stopped reading: its own message says why.
            Err(_) => Err(self.failure()),
        }
    }

    /// Ends the stream and waits for the encoder to write the file.
    pub fn finish(mut self) -> Result<(), VideoError> {
        drop(self.stdin.take());
        let status = self.child.wait().map_err(|e| VideoError::Failed {
            path: self.path.clone(),
            program: self.program.clone(),
            why: e.to_string(),
        })?;
        if !status.success() {
            return Err(self.failure());
        }
        let Self {
            file,
            path,
            program,
            ..
        } = self;
        file.commit().map_err(|e| VideoError::Failed {
            path,
            program,
            why: format!("cannot be put in place: {e}"),
        })
    }

    /// What the encoder said before it failed.
    fn failure(&mut self) -> VideoError {
        drop(self.stdin.take());
        let mut said = String::new();
        if let Some(mut e) = self.child.stderr.take() {
            let _ = std::io::Read::read_to_string(&mut e, &mut said);
        }
        let status = self.child.wait().map(|s| s.to_string()).unwrap_or_default();
        let last = said
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .unwrap_or("");
        VideoError::Failed {
            path: self.path.clone(),
            program: self.program.clone(),
            why: if last.is_empty() {
                format!("failed ({status})")
            } else {
                format!("failed: {}", last.trim())
            },
        }
    }
}
