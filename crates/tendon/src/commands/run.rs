//! `tendon run`: a scene headless for a while, and a summary of the run.

use clap::Args;

use crate::args::{Limits, SceneArgs, Threads, threads, tick, time};
use crate::error::{Result, say};
use crate::headless::{
    check_emitters, check_ticks, load, print_state_changes, run_with_progress, summary,
};
use tendon::ecs::StateHistory;

/// `tendon run`'s arguments.
#[derive(Args, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Simulated seconds.
    #[arg(long, default_value = "5", value_parser = time, allow_negative_numbers = true)]
    pub seconds: f64,
    /// Seconds per tick (a number or a fraction such as 1/120).
    #[arg(long, default_value = "1/60", value_parser = tick, allow_negative_numbers = true)]
    pub tick: f64,
    /// Worker threads: 0 (the default) for one per core, at most 4 per core.
    #[arg(long, default_value = "0", value_parser = threads, allow_negative_numbers = true)]
    pub threads: Threads,
}

/// Runs the scene for `seconds` and prints the summary.
pub fn run(args: &RunArgs, limits: &Limits) -> Result<()> {
    check_ticks(args.seconds, args.tick, limits.max_ticks)?;
    let mut app = load(&args.scene, args.threads.0)?;
    check_emitters(&mut app, &args.scene.scene, args.seconds, limits)?;
    app.world_mut().init_resource::<StateHistory>();
    let stats = run_with_progress(&mut app, args.seconds, args.tick);
    say(summary(&args.scene.scene, &stats))?;
    print_state_changes(app.world_mut())
}
