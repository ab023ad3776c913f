//! `tendon retarget`: another file's clips on a file's character, written into a copy
//! of that file (everything it holds kept, the retargeted clips added).

use std::path::{Path, PathBuf};

use clap::Args;
use tendon::io as tendon_io;
use tendon_io::gltf::{Asset, FileRetarget};
use tendon_io::maps::MapFile;

use crate::error::{CliError, Result, say};

/// `tendon retarget`'s arguments.
#[derive(Args, Debug)]
pub struct RetargetArgs {
    /// The file whose clips are played (.glb or .gltf).
    pub source: PathBuf,
    /// The clip to retarget (every clip when left out).
    #[arg(long)]
    pub clip: Option<String>,
    /// The file whose character plays them (.glb or .gltf).
    #[arg(long)]
    pub onto: PathBuf,
    /// A bone map file overriding or completing the map made from names (see
    /// docs/retargeting.md).
    #[arg(long, value_name = "FILE")]
    pub map: Option<PathBuf>,
    /// Where the target with the retargeted clips is written (.glb).
    #[arg(long)]
    pub out: PathBuf,
    /// Write over a file being read when --out names it.
    #[arg(long)]
    pub force: bool,
}

/// A glTF file, loaded.
pub fn asset(path: &Path) -> Result<Asset> {
    tendon_io::gltf::load(path).map_err(|e| CliError::Usage(e.to_string()))
}

/// A map file, read (the default map without one).
pub fn map_file(path: Option<&Path>) -> Result<MapFile> {
    let Some(p) = path else {
        return Ok(MapFile::default());
    };
    let text =
        std::fs::read_to_string(p).map_err(|e| CliError::Usage(format!("{}: {e}", p.display())))?;
    tendon_io::maps::parse(&text).map_err(|e| CliError::Usage(format!("{}: {e}", p.display())))
}

/// `source`'s first skin onto `target`'s, through `map`.
pub fn between(
    source: (&Asset, &Path),
    target: (&Asset, &Path),
    map: Option<&Path>,
) -> Result<FileRetarget> {
    let files = (
        source.1.display().to_string(),
        target.1.display().to_string(),
    );
    FileRetarget::new(source.0, target.0, (&files.0, &files.1), &map_file(map)?)
        .map_err(|e| CliError::Usage(e.to_string()))
}

/// Retargets and writes the file.
pub fn retarget(args: &RetargetArgs) -> Result<()> {
    for read in [&args.source, &args.onto] {
        crate::error::not_over(read, &args.out, args.force)?;
    }
    let src = asset(&args.source)?;
    let mut dst = asset(&args.onto)?;
    let r = between(
        (&src, &args.source),
        (&dst, &args.onto),
        args.map.as_deref(),
    )?;
    let clips: Vec<String> = match &args.clip {
        Some(name) => vec![name.clone()],
        None => (0..src.clips.len()).map(|i| i.to_string()).collect(),
    };
    if clips.is_empty() {
        return Err(CliError::Usage(format!(
            "{}: has no clips to retarget",
            args.source.display()
        )));
    }
    let stem = args
        .source
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let file = args.source.display().to_string();
    let mut animations = Vec::new();
    for c in &clips {
        let i = r
            .add_clip(&src, &file, c, &mut dst, &stem)
            .map_err(|e| CliError::Usage(e.to_string()))?;
        animations.push(dst.clips[i].as_new_animation());
    }
    let bytes = std::fs::read(&args.onto)
        .map_err(|e| CliError::Usage(format!("{}: {e}", args.onto.display())))?;
    let dir = args.onto.parent().map(Path::to_owned).unwrap_or_default();
    let out = tendon_io::gltf::with_animations(&bytes, &args.onto, Some(&dir), &animations)
        .map_err(|e| CliError::Usage(e.to_string()))?;
    crate::error::write_atomically(&args.out, &out)?;
    let map = r.retargeter.map();
    let mapped = map.sources.iter().filter(|s| s.is_some()).count();
    let (h, v) = r.retargeter.scale();
    say(format_args!(
        "{}: {} clips retargeted ({}), {mapped} of {} target joints mapped, travel scaled {h:.3} across and {v:.3} up, {} bytes",
        args.out.display(),
        animations.len(),
        animations
            .iter()
            .map(|a| a.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        r.target.rig.len(),
        out.len()
    ))
}
