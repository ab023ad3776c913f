//! `tendon bake`: a scene's evaluated animation (tracks, IK, skinning, particles)
//! sampled into a glTF binary (`.glb`) that other tools open.

use std::path::PathBuf;

use clap::Args;
use tendon::io as tendon_io;

use crate::args::{Frames, Limits, SceneArgs};
use crate::error::{Result, say};
use crate::headless::{check_emitters, check_frames, check_ticks, load, progress_bar};

/// `tendon bake`'s arguments.
#[derive(Args, Debug)]
pub struct BakeArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub frames: Frames,
    /// Output file (.glb).
    #[arg(long)]
    pub out: PathBuf,
    /// Write over the scene's own file when --out names it.
    #[arg(long)]
    pub force: bool,
}

/// Bakes the frames and writes the file.
pub fn bake(args: &BakeArgs, limits: &Limits) -> Result<()> {
    crate::error::not_over(
        std::path::Path::new(&args.scene.scene),
        &args.out,
        args.force,
    )?;
    let Frames { seconds, fps } = args.frames;
    check_frames(&args.frames, limits.max_frames)?;
    check_ticks(seconds, args.frames.tick(), limits.max_ticks)?;
    let mut app = load(&args.scene, None)?;
    check_emitters(&mut app, &args.scene.scene, seconds, limits)?;
    let bar = progress_bar(args.frames.count() as u64, "frames");
    let baked = tendon::bake::bake_with_progress(&mut app, seconds as f32, fps, |done, _| {
        bar.set_position(done as u64)
    });
    bar.finish_and_clear();
    let bytes = tendon_io::export::to_glb(&baked);
    let lost = tendon::bake::baked_away(app.world_mut());
    crate::error::write_atomically(&args.out, &bytes)?;
    say(format_args!(
        "{}: {} frames at {fps} fps, {} skinned meshes, {} rigid meshes, {} bytes",
        args.out.display(),
        baked.frames,
        baked.skins.len(),
        baked.meshes.len(),
        bytes.len()
    ))?;
    if lost.is_empty() {
        return Ok(());
    }
    say(format_args!(
        "baked into keys, not kept: {}",
        lost.join(", ")
    ))
}
