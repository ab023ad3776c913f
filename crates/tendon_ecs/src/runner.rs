//! The headless runner: an app with [`TendonPlugin`] ticked by fixed steps, no window,
//! no GPU.

use std::time::{Duration, Instant};

use bevy_app::{App, PostUpdate};
use bevy_ecs::prelude::*;
use bevy_ecs::schedule::SingleThreadedExecutor;

use crate::clock::Clock;
use crate::ik::IkSolver;
use crate::particles::Emitter;
use crate::plugin::TendonPlugin;

/// Tendon's own runner. Systems run one after another on the calling thread (the sets
/// are a chain anyway); each parallelises inside on its rayon pool, which
/// [`Headless::with_threads`] sizes.
///
/// ```
/// use tendon_ecs::{Headless, scenes, snapshot};
///
/// // The waterfall on two threads, in fixed ticks of 1/60 s for two seconds.
/// let mut app = Headless::with_threads(2).unwrap();
/// scenes::spawn(app.world_mut(), "waterfall", None).unwrap();
/// let stats = app.run_to(2.0, 1.0 / 60.0);
/// assert_eq!(stats.ticks, 120);
/// assert!(stats.particles > 500);
/// // The same scene and seed give the same bits on any number of threads.
/// let mut one = Headless::with_threads(1).unwrap();
/// scenes::spawn(one.world_mut(), "waterfall", None).unwrap();
/// one.run_to(2.0, 1.0 / 60.0);
/// assert_eq!(snapshot(one.world_mut()), snapshot(app.world_mut()));
/// ```
pub struct Headless {
    /// The app; spawn a scene into `app.world_mut()`.
    pub app: App,
    pool: Option<rayon::ThreadPool>,
}

/// What a run did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TickStats {
    /// Ticks run.
    pub ticks: u64,
    /// Wall time they took.
    pub elapsed: Duration,
    /// Particles alive at the end, over every emitter.
    pub particles: usize,
    /// Largest IK residual of the last tick, over every solver.
    pub ik_residual: f32,
}

/// Real-time playback over fixed ticks (what a viewer runs each frame): real seconds
/// accumulate, and each whole `tick` of them runs one tick of the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RealTime {
    /// Seconds of simulation per tick.
    pub tick: f64,
    /// Most ticks one frame runs; the rest of a slow frame is dropped, so that it cannot
    /// snowball into slower and slower frames.
    pub max_ticks: u32,
    /// Real time not yet simulated.
    pending: f64,
}

impl Default for RealTime {
    fn default() -> Self {
        Self {
            tick: 1.0 / 60.0,
            max_ticks: 8,
            pending: 0.0,
        }
    }
}

impl Default for Headless {
    fn default() -> Self {
        Self::new()
    }
}

impl Headless {
    /// A runner on rayon's global pool.
    pub fn new() -> Self {
        let mut app = App::new();
        app.add_plugins(TendonPlugin);
        app.finish();
        app.cleanup();
        app.edit_schedule(PostUpdate, |s| {
            s.set_executor(SingleThreadedExecutor::new());
        });
        Self { app, pool: None }
    }

    /// A runner whose parallel work uses exactly `threads` threads (at least one), pinned
    /// one per core where they fit ([`crate::threads`]).
    pub fn with_threads(threads: usize) -> Result<Self, rayon::ThreadPoolBuildError> {
        Ok(Self::with_pool(crate::threads::worker_pool(threads)?))
    }

    /// A runner whose parallel work runs on `pool`.
    pub fn with_pool(pool: rayon::ThreadPool) -> Self {
        Self {
            pool: Some(pool),
            ..Self::new()
        }
    }

    /// The world.
    pub fn world(&self) -> &World {
        self.app.world()
    }

    /// The world, to spawn into or edit.
    pub fn world_mut(&mut self) -> &mut World {
        self.app.world_mut()
    }

    /// The clock.
    pub fn clock(&self) -> Clock {
        *self.world().resource::<Clock>()
    }

    /// One tick: the clock advances by `dt` real seconds, then every set runs.
    pub fn tick(&mut self, dt: impl Into<f64>) {
        self.world_mut().resource_mut::<Clock>().advance(dt.into());
        self.update();
    }

    fn update(&mut self) {
        // The main sub-app is what `App::update` runs when there are no others; unlike
        // the `App`, it can move to the pool's threads.
        let main = self.app.main_mut();
        // The tick runs on one of the pool's threads: each system's parallel loop then
        // starts from a worker (the caller joins in and the others steal) instead of
        // handing its work across from outside the pool and sleeping until it is done.
        match &self.pool {
            Some(pool) => pool.install(|| main.update()),
            None => rayon::scope(|_| main.update()),
        }
    }

    /// Plays `real_dt` seconds of real time in ticks of `rt.tick` (at most
    /// `rt.max_ticks`); returns the ticks run. Paused, or with less than a tick pending,
    /// one zero tick shows the latest edits.
    pub fn play_real_time(&mut self, real_dt: f64, rt: &mut RealTime) -> u32 {
        if self.clock().paused || !(real_dt.is_finite() && real_dt > 0.0) {
            self.tick(0.0);
            return 0;
        }
        let tick = if rt.tick > 0.0 && rt.tick.is_finite() {
            rt.tick
        } else {
            1.0 / 60.0
        };
        rt.pending += real_dt;
        let mut ran = 0;
        while rt.pending >= tick && ran < rt.max_ticks.max(1) {
            self.tick(tick);
            rt.pending -= tick;
            ran += 1;
        }
        if ran == rt.max_ticks.max(1) {
            rt.pending = 0.0;
        }
        if ran == 0 {
            self.tick(0.0);
        }
        ran
    }

    /// Runs `f` with the clock playing from time 0 at speed 1 (unpaused), then puts the
    /// clock's time, pause and speed back and shows that time again (one zero tick).
    /// Particles stay where `f` left them. What baking a whole animation uses.
    pub fn from_the_start<R>(&mut self, f: impl FnOnce(&mut Self) -> R) -> R {
        let before = self.clock();
        {
            let mut clock = self.world_mut().resource_mut::<Clock>();
            clock.paused = false;
            clock.speed = 1.0;
            clock.seek(0.0);
        }
        let out = f(self);
        {
            let mut clock = self.world_mut().resource_mut::<Clock>();
            clock.paused = before.paused;
            clock.speed = before.speed;
            clock.seek(before.time);
        }
        self.tick(0.0);
        out
    }

    /// Evaluates the world at elapsed time `time` in one update, without ticking
    /// through the time before it: what `run_to(time, ..)` at speed 1 shows for
    /// everything that depends on the time alone (tracks, clips, FK, IK, which starts
    /// from the animated pose, and skinning). Particles do not move (the clock's delta
    /// is zero). A non-finite `time` evaluates the current time again.
    ///
    /// ```
    /// use tendon_ecs::{Headless, scenes, snapshot};
    ///
    /// let mut ticked = Headless::new();
    /// scenes::spawn(ticked.world_mut(), "human", None).unwrap();
    /// ticked.run_to(0.75, 1.0 / 60.0);
    ///
    /// let mut direct = Headless::new();
    /// scenes::spawn(direct.world_mut(), "human", None).unwrap();
    /// direct.evaluate_at(0.75);
    /// assert_eq!(snapshot(direct.world_mut()), snapshot(ticked.world_mut()));
    /// ```
    pub fn evaluate_at(&mut self, time: impl Into<f64>) {
        let time = time.into();
        if time.is_finite() {
            let mut clock = self.world_mut().resource_mut::<Clock>();
            clock.elapsed = time;
            clock.time = clock.wrap(time);
            clock.delta = 0.0;
        } else {
            self.world_mut().resource_mut::<Clock>().delta = 0.0;
        }
        self.update();
    }

    /// Runs ticks of `max_dt` real seconds until the clock's elapsed time is exactly
    /// `time` (at a positive speed; an earlier or non-finite time, or a paused clock,
    /// runs nothing). The ticks lie on a grid from the clock's elapsed time at the call:
    /// tick `k` lands on `start + k·max_dt·speed`, computed, not summed, so there is no
    /// drift; the last is shortened to land on `time` (one within a millionth of a tick
    /// of the grid counts as on it, so 10 s of 1/60 is 600 ticks). With a loop range the
    /// clock's `time` wraps, but the run still ends at elapsed `time`.
    pub fn run_to(&mut self, time: impl Into<f64>, max_dt: impl Into<f64>) -> TickStats {
        let (time, max_dt) = (time.into(), max_dt.into());
        let start = Instant::now();
        let step = if max_dt.is_finite() && max_dt > 0.0 {
            max_dt
        } else {
            1.0 / 60.0
        };
        let moves = |c: Clock| !c.paused && c.speed > 0.0 && c.speed.is_finite();
        let clock = self.clock();
        let from = clock.elapsed;
        if !(time.is_finite() && time > from && moves(clock)) {
            return self.stats(0, start.elapsed());
        }
        let per_tick = step * f64::from(clock.speed);
        let n = ((time - from) / per_tick - 1e-6).ceil().max(1.0);
        let mut ticks = 0u64;
        while (ticks as f64) < n && moves(self.clock()) {
            ticks += 1;
            let to = if ticks as f64 >= n {
                time
            } else {
                from + ticks as f64 * per_tick
            };
            self.world_mut().resource_mut::<Clock>().advance_to(to);
            self.update();
        }
        self.stats(ticks, start.elapsed())
    }

    /// The run's summary after `ticks` ticks in `elapsed`.
    pub fn stats(&mut self, ticks: u64, elapsed: Duration) -> TickStats {
        let world = self.world_mut();
        let particles = world
            .query::<&Emitter>()
            .iter(world)
            .map(|e| e.system.particles.len())
            .sum();
        let ik_residual = world
            .query::<&IkSolver>()
            .iter(world)
            .map(|s| s.report.max_residual)
            .fold(0.0, f32::max);
        TickStats {
            ticks,
            elapsed,
            particles,
            ik_residual,
        }
    }
}
