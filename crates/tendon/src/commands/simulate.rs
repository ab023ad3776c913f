//! `tendon simulate`: the particles after simulating a scene for a while.

use clap::Args;
use tendon::ecs::{ParticleState, snapshot};

use crate::args::{Limits, SceneArgs, tick, time};
use crate::error::{Result, print_json, say};
use crate::headless::{check_emitters, check_ticks, load, run_with_progress, summary};

/// `tendon simulate`'s arguments.
#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Simulated seconds.
    #[arg(long, value_parser = time, allow_negative_numbers = true)]
    pub seconds: f64,
    /// Print JSON (otherwise a short summary).
    #[arg(long)]
    pub json: bool,
    /// Seconds per tick (a number or a fraction such as 1/120).
    #[arg(long, default_value = "1/60", value_parser = tick, allow_negative_numbers = true)]
    pub tick: f64,
}

/// The particles a `--json` simulation prints.
#[derive(serde::Serialize)]
struct Particles {
    time: f64,
    particles: Vec<ParticleState>,
}

/// Simulates for `seconds` and prints the particles (or a summary).
pub fn simulate(args: &SimulateArgs, limits: &Limits) -> Result<()> {
    check_ticks(args.seconds, args.tick, limits.max_ticks)?;
    let mut app = load(&args.scene, None)?;
    check_emitters(&mut app, &args.scene.scene, args.seconds, limits)?;
    let stats = run_with_progress(&mut app, args.seconds, args.tick);
    let snap = snapshot(app.world_mut());
    if args.json {
        print_json(&Particles {
            time: snap.time,
            particles: snap.particles,
        })
    } else {
        say(summary(&args.scene.scene, &stats))
    }
}
