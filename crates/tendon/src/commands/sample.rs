//! `tendon sample`: the state of a scene at a time (joints, skinned meshes and
//! particles, world space), as a summary or JSON.

use clap::Args;
use tendon::ecs::snapshot;

use crate::args::{Limits, SceneArgs, tick, time};
use crate::error::{Result, print_json, say};
use crate::headless::{check_emitters, check_ticks, depends_on_its_past, load, run_with_progress};

/// `tendon sample`'s arguments.
#[derive(Args, Debug)]
pub struct SampleArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Time in seconds. A scene without particles or root motion is evaluated at it
    /// directly (a pose depends on the time alone); one with them is ticked from 0 to it.
    #[arg(long, value_parser = time, allow_negative_numbers = true)]
    pub time: f64,
    /// Print JSON (otherwise a short summary).
    #[arg(long)]
    pub json: bool,
    /// Seconds per tick of the particle simulation and root motion (a number or a
    /// fraction).
    #[arg(long, default_value = "1/60", value_parser = tick, allow_negative_numbers = true)]
    pub tick: f64,
}

/// Samples the scene at `time` and prints what it shows.
pub fn sample(args: &SampleArgs, limits: &Limits) -> Result<()> {
    let (time, scene) = (args.time, &args.scene.scene);
    let mut app = load(&args.scene, None)?;
    if depends_on_its_past(&mut app) {
        check_ticks(time, args.tick, limits.max_ticks)?;
        check_emitters(&mut app, scene, time, limits)?;
        if run_with_progress(&mut app, time, args.tick).ticks == 0 {
            // Time 0 runs no tick: evaluate it, as every other time is.
            app.evaluate_at(time);
        }
    } else {
        app.evaluate_at(time);
    }
    let snap = snapshot(app.world_mut());
    if args.json {
        return print_json(&snap);
    }
    let joints: usize = snap.skeletons.iter().map(|s| s.joints.len()).sum();
    let verts: usize = snap.meshes.iter().map(|m| m.positions.len()).sum();
    say(format_args!(
        "{scene} at {time} s: {} skeletons ({joints} joints), {} meshes ({verts} vertices), {} particles",
        snap.skeletons.len(),
        snap.meshes.len(),
        snap.particles.len()
    ))
}
