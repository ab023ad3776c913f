//! What the headless commands share: loading a scene as the arguments say, the checks a
//! run of known length gets before it starts (ticks, emitter steps, particles alive),
//! and running it with a progress bar.

use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use tendon::ecs::bevy_ecs::name::Name;
use tendon::ecs::{Animator, Emitter, Headless, StateHistory, TickStats};

use crate::args::{Frames, Limits, SceneArgs};
use crate::error::{CliError, Result, say};

/// The scene the arguments name, loaded with their options into a runner of `threads`
/// worker threads (`None`: rayon's global pool); the loader's warnings go to stderr.
pub fn load(args: &SceneArgs, threads: Option<usize>) -> Result<Headless> {
    let mut app = match threads {
        Some(n) => Headless::with_threads(n)?,
        None => Headless::new(),
    };
    let loaded = tendon::load::spawn_with(app.world_mut(), &args.scene, &args.options())?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    Ok(app)
}

/// The ticks of `tick` that reach `seconds` (a last tick shorter than `tick` counts;
/// one within 10⁻⁶ of a whole tick's end does not).
fn tick_count(seconds: f64, tick: f64) -> f64 {
    (seconds / tick - 1e-6).ceil().max(0.0)
}

/// Refuses a run of `seconds` in ticks of `tick` past `limit` ticks.
pub fn check_ticks(seconds: f64, tick: f64, limit: u64) -> Result<()> {
    let ticks = tick_count(seconds, tick);
    if ticks <= limit as f64 {
        Ok(())
    } else {
        Err(CliError::TooManyTicks {
            seconds,
            tick,
            ticks,
            limit,
        })
    }
}

/// Refuses a bake or render of more than `limit` frames.
pub fn check_frames(frames: &Frames, limit: u64) -> Result<()> {
    let count = frames.count();
    if count <= limit as f64 {
        Ok(())
    } else {
        Err(CliError::TooManyFrames {
            seconds: frames.seconds,
            fps: frames.fps,
            frames: count,
            limit,
        })
    }
}

/// Refuses a run of the next `seconds` of the loaded `app` that its emitters could not
/// make as asked: more particles alive at once than an emitter's limit (it would stop
/// spawning, and the result would be cut short), or more emitter steps, all emitters
/// together, than `limits.max_substeps`.
pub fn check_emitters(
    app: &mut Headless,
    scene: &str,
    seconds: f64,
    limits: &Limits,
) -> Result<()> {
    let world = app.world_mut();
    let mut steps = 0.0;
    let mut busiest: Option<(f64, String, f32)> = None;
    for (name, e) in world.query::<(Option<&Name>, &Emitter)>().iter(world) {
        let name = name.map_or_else(|| "emitter".to_owned(), |n| n.as_str().to_owned());
        e.system
            .check_run(seconds)
            .map_err(|source| tendon::load::LoadError::Emitter {
                emitter: name.clone(),
                source,
            })?;
        let own = e.system.steps_within(seconds);
        steps += own;
        if busiest.as_ref().is_none_or(|(most, _, _)| own > *most) {
            busiest = Some((own, name, e.system.params().step_size));
        }
    }
    match busiest {
        Some((_, emitter, step)) if steps > limits.max_substeps as f64 => {
            Err(CliError::TooManySubsteps {
                scene: scene.to_owned(),
                seconds,
                steps,
                emitter,
                step,
                limit: limits.max_substeps,
            })
        }
        _ => Ok(()),
    }
}

/// Whether where the scene is at a time depends on the ticks before it: particles
/// are simulated, and root motion moves a character by each tick's step.
pub fn depends_on_its_past(app: &mut Headless) -> bool {
    let world = app.world_mut();
    world.query::<&Emitter>().iter(world).next().is_some()
        || world
            .query::<&Animator>()
            .iter(world)
            .any(|a| a.0.root_motion.is_some())
}

/// A run's one-line summary.
pub fn summary(scene: &str, s: &TickStats) -> String {
    let per_tick = s.elapsed.as_secs_f64() * 1e3 / s.ticks.max(1) as f64;
    format!(
        "{scene}: {} ticks, {per_tick:.3} ms per tick, {} particles alive, IK residual {:.2e}",
        s.ticks, s.particles, s.ik_residual
    )
}

/// One line per state machine switch the run made (a world with a [`StateHistory`]):
/// the clock time, the character, the states and the transition's index in its file.
pub fn print_state_changes(world: &mut tendon::ecs::bevy_ecs::world::World) -> Result<()> {
    let Some(history) = world.get_resource::<StateHistory>() else {
        return Ok(());
    };
    for c in &history.0 {
        let who = world
            .get::<Name>(c.entity)
            .map_or_else(|| c.entity.to_string(), |n| n.as_str().to_owned());
        say(format_args!(
            "{:9.4} s  {who}: {} -> {} (transition {})",
            c.time, c.from, c.to, c.transition
        ))?;
    }
    Ok(())
}

/// A bar on stderr for `len` steps of `unit`; drawn only on a terminal.
pub fn progress_bar(len: u64, unit: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if let Ok(style) =
        ProgressStyle::with_template(&format!("{{bar:40}} {{pos}}/{{len}} {unit} {{eta}}"))
    {
        bar.set_style(style);
    }
    bar
}

/// Runs to `seconds` in ticks of `tick`, with a progress bar on a terminal: chunks of
/// 60 ticks on one grid from 0, so the count is what [`check_ticks`] said (600 for 10 s
/// of 1/60) and the run ends on `seconds` exactly.
pub fn run_with_progress(app: &mut Headless, seconds: f64, tick: f64) -> TickStats {
    let from = app.clock().elapsed;
    let total = tick_count(seconds - from, tick) as u64;
    let bar = progress_bar(total, "ticks");
    let start = Instant::now();
    let mut done = 0;
    while done < total {
        let next = (done + 60).min(total);
        let to = if next == total {
            seconds
        } else {
            from + next as f64 * tick
        };
        let ran = app.run_to(to, tick).ticks;
        if ran == 0 {
            // A paused or stopped clock: nothing more will move.
            break;
        }
        done += ran;
        bar.set_position(done);
    }
    bar.finish_and_clear();
    app.stats(done, start.elapsed())
}
