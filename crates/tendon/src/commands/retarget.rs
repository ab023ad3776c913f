//! `tendon retarget`: another file's clips on a file's character, written into a copy
//! of that file (everything it holds kept, the retargeted clips added).

use std::path::{Path, PathBuf};

use clap::Args;
use tendon::core::retarget::{BoneMap, RetargetOptions, Retargeter};
use tendon::core::{animation::JointCurve, skeleton::JointRig};
use tendon::io as tendon_io;
use tendon_io::gltf::{Asset, ChannelPath, NewAnimation, NewChannel, SkinRig};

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
}

/// A glTF file's first skin as a rig, with the asset.
pub fn rig_of(path: &Path) -> Result<(Asset, SkinRig)> {
    let asset = tendon_io::gltf::load(path).map_err(|e| CliError::Usage(e.to_string()))?;
    let rig = asset
        .skin_rig(0)
        .ok_or_else(|| CliError::Usage(format!("{}: has no skin to retarget", path.display())))?;
    Ok((asset, rig))
}

/// The map and retargeter of `source` onto `target` (a map file applied).
pub fn retargeter(source: &JointRig, target: &JointRig, map: Option<&Path>) -> Result<Retargeter> {
    let file = match map {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| CliError::Usage(format!("{}: {e}", p.display())))?;
            tendon_io::maps::parse(&text)
                .map_err(|e| CliError::Usage(format!("{}: {e}", p.display())))?
        }
        None => Default::default(),
    };
    let fail = |e: tendon::core::retarget::RetargetError| CliError::Usage(e.to_string());
    let bone_map = BoneMap::new(source, target, &file.pairs()).map_err(fail)?;
    let options = RetargetOptions {
        horizontal: file.horizontal,
        vertical: file.vertical,
        feet: file.feet.unwrap_or(true),
        ..RetargetOptions::default()
    };
    Retargeter::new(source, target, bone_map, options).map_err(fail)
}

/// Retargets and writes the file.
pub fn retarget(args: &RetargetArgs) -> Result<()> {
    let (src_asset, src) = rig_of(&args.source)?;
    let (dst_asset, dst) = rig_of(&args.onto)?;
    let r = retargeter(&src.rig, &dst.rig, args.map.as_deref())?;
    let clips: Vec<usize> = match &args.clip {
        Some(name) => vec![src_asset.clip(name).ok_or_else(|| {
            let names: Vec<&str> = src_asset.clips.iter().map(|c| c.name.as_str()).collect();
            CliError::Usage(format!(
                "{}: no clip '{name}' (its clips: {})",
                args.source.display(),
                names.join(", ")
            ))
        })?],
        None => (0..src_asset.clips.len()).collect(),
    };
    if clips.is_empty() {
        return Err(CliError::Usage(format!(
            "{}: has no clips to retarget",
            args.source.display()
        )));
    }
    let mut animations = Vec::new();
    for c in clips {
        let Some(clip) = src_asset.rig_clip(&src, c) else {
            continue;
        };
        let mut name = clip.name().to_owned();
        if dst_asset.clip(&name).is_some() {
            let stem = args
                .source
                .file_stem()
                .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
            name = format!("{name} ({stem})");
        }
        let baked = r
            .bake(&clip, &name)
            .map_err(|e| CliError::Usage(e.to_string()))?;
        animations.push(NewAnimation {
            name,
            channels: baked
                .tracks()
                .iter()
                .filter_map(|t| {
                    let node = *dst.nodes.get(t.joint as usize)?;
                    let (path, times, values) = match &t.curve {
                        JointCurve::Rotation(q) => (
                            ChannelPath::Rotation,
                            q.knots().times().to_vec(),
                            q.knots()
                                .values()
                                .iter()
                                .flat_map(|v| v.to_array())
                                .collect(),
                        ),
                        JointCurve::Translation(s) => (
                            ChannelPath::Translation,
                            s.knots().times().to_vec(),
                            s.knots()
                                .values()
                                .iter()
                                .flat_map(|v| v.to_array())
                                .collect(),
                        ),
                        _ => return None,
                    };
                    Some(NewChannel {
                        node,
                        path,
                        times,
                        values,
                    })
                })
                .collect(),
        });
    }
    let bytes = std::fs::read(&args.onto)
        .map_err(|e| CliError::Usage(format!("{}: {e}", args.onto.display())))?;
    let dir = args.onto.parent().map(Path::to_owned).unwrap_or_default();
    let out = tendon_io::gltf::with_animations(&bytes, &args.onto, Some(&dir), &animations)
        .map_err(|e| CliError::Usage(e.to_string()))?;
    crate::error::write_atomically(&args.out, &out)?;
    let map = r.map();
    let mapped = map.sources.iter().filter(|s| s.is_some()).count();
    let (h, v) = r.scale();
    say(format_args!(
        "{}: {} clips retargeted ({}), {mapped} of {} target joints mapped, travel scaled {h:.3} across and {v:.3} up, {} bytes",
        args.out.display(),
        animations.len(),
        animations
            .iter()
            .map(|a| a.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        dst.rig.len(),
        out.len()
    ))
}
