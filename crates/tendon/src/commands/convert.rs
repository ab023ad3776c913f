//! `tendon convert`: a scene file written in another form, losing nothing: a glTF or
//! GLB file as one GLB or one self-contained `.gltf` (its JSON, buffers and images
//! kept as they are, external files carried inside).

use std::path::{Path, PathBuf};

use clap::Args;
use tendon::io as tendon_io;

use crate::error::{CliError, Result, say};

/// `tendon convert`'s arguments.
#[derive(Args, Debug)]
pub struct ConvertArgs {
    /// The file to convert (.gltf or .glb).
    pub input: PathBuf,
    /// Where it is written: .glb (binary) or .gltf (one JSON file, buffers embedded).
    #[arg(long)]
    pub out: PathBuf,
    /// Write over the input when --out names it.
    #[arg(long)]
    pub force: bool,
}

fn extension(p: &Path) -> String {
    p.extension()
        .map_or_else(String::new, |e| e.to_string_lossy().to_ascii_lowercase())
}

/// Converts and writes the file.
pub fn convert(args: &ConvertArgs) -> Result<()> {
    crate::error::not_over(&args.input, &args.out, args.force)?;
    let (from, to) = (extension(&args.input), extension(&args.out));
    if !matches!(from.as_str(), "gltf" | "glb") {
        return Err(CliError::Usage(format!(
            "{}: convert reads .gltf and .glb files (Scotty3D .js3d scenes are not converted yet)",
            args.input.display()
        )));
    }
    if !matches!(to.as_str(), "gltf" | "glb") {
        return Err(CliError::Usage(format!(
            "{}: convert writes .glb or .gltf (a .js3d writer does not exist yet)",
            args.out.display()
        )));
    }
    // Loaded first: a file the importer refuses is not converted.
    let asset = tendon_io::gltf::load(&args.input).map_err(|e| CliError::Usage(e.to_string()))?;
    let bytes = std::fs::read(&args.input)
        .map_err(|e| CliError::Usage(format!("{}: {e}", args.input.display())))?;
    let dir = args.input.parent().map(Path::to_owned).unwrap_or_default();
    let fail = |e: tendon_io::IoError| CliError::Usage(e.to_string());
    let glb =
        tendon_io::gltf::with_animations(&bytes, &args.input, Some(&dir), &[]).map_err(fail)?;
    let out = if to == "glb" {
        glb
    } else {
        tendon_io::gltf::glb_to_embedded_gltf(&glb, &args.out).map_err(fail)?
    };
    crate::error::write_atomically(&args.out, &out)?;
    say(format_args!(
        "{}: {} nodes, {} meshes, {} skins, {} clips, {} materials, {} images, {} bytes",
        args.out.display(),
        asset.nodes.len(),
        asset.meshes.len(),
        asset.skins.len(),
        asset.clips.len(),
        asset.materials.len(),
        asset.images.len(),
        out.len()
    ))
}
