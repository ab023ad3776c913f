//! The animation clock, and the system that makes it follow bevy_time in a Bevy app.

use bevy_ecs::prelude::{Res, ResMut, Resource};
use bevy_time::Time;

/// Animation time: what the Animate set samples, and the step the Simulate set advances.
///
/// Each tick the runner calls [`Clock::advance`] with the wall (or fixed) time that
/// passed; `speed`, `paused` and `loop_range` turn that into animation time. Time is
/// kept in `f64` seconds and ticks are counted, so a run of `N` seconds in ticks of
/// `1/60` is `60·N` ticks and lands on `N` exactly, and a tick still moves time at
/// 10⁷ s (an `f32` clock stops at 2¹⁴ s for ticks of 2⁻¹⁰). Splines sample the `f32`
/// of [`Clock::time`] ([`Clock::sample_time`]); looping players wrap the `f64` first.
#[derive(Resource, Debug, Clone, Copy, PartialEq)]
pub struct Clock {
    /// Current animation time in seconds (inside `loop_range` when looping).
    pub time: f64,
    /// Animation time since the start, never wrapped.
    pub elapsed: f64,
    /// Ticks advanced since the start (zero-length ones included).
    pub ticks: u64,
    /// Animation seconds per real second (negative plays backwards).
    pub speed: f32,
    /// While paused, time stands still and nothing is simulated.
    pub paused: bool,
    /// `Some((start, end))` wraps time into `[start, end)`; `None` runs on.
    pub loop_range: Option<(f32, f32)>,
    /// Frames per second of frame-keyed channels (Scotty3D scenes key in frames).
    pub frame_rate: f32,
    /// Animation time that passed in the last tick (non-negative; what particles step).
    pub delta: f32,
}

impl Default for Clock {
    fn default() -> Self {
        Self {
            time: 0.0,
            elapsed: 0.0,
            ticks: 0,
            speed: 1.0,
            paused: false,
            loop_range: None,
            frame_rate: 24.0,
            delta: 0.0,
        }
    }
}

impl Clock {
    /// Moves time on by `real_dt` seconds of real time. NaN, infinite or negative
    /// `real_dt` counts as zero.
    pub fn advance(&mut self, real_dt: f64) {
        let dt = if real_dt.is_finite() && real_dt > 0.0 {
            real_dt
        } else {
            0.0
        };
        let step = if self.paused || !self.speed.is_finite() {
            0.0
        } else {
            dt * f64::from(self.speed)
        };
        self.delta = step.abs() as f32;
        self.elapsed += step;
        self.time = self.wrap(self.time + step);
        self.ticks += 1;
    }

    /// Moves on to elapsed time `elapsed` exactly (forward, whatever the speed): what a
    /// runner calls to land each tick on its place in a grid of fixed ticks, with no
    /// drift from summing steps. An earlier or non-finite time, or a paused clock,
    /// moves nothing (the tick still counts).
    pub fn advance_to(&mut self, elapsed: f64) {
        self.ticks += 1;
        if !(elapsed.is_finite() && elapsed > self.elapsed) || self.paused {
            self.delta = 0.0;
            return;
        }
        let step = elapsed - self.elapsed;
        self.delta = step as f32;
        self.elapsed = elapsed;
        self.time = self.wrap(self.time + step);
    }

    /// Sets the time directly (a scrub); the next tick simulates nothing extra.
    pub fn seek(&mut self, time: f64) {
        if time.is_finite() {
            self.time = self.wrap(time);
        }
        self.delta = 0.0;
    }

    /// The current time as splines sample it.
    pub fn sample_time(&self) -> f32 {
        self.time as f32
    }

    /// The current time in frames at [`Clock::frame_rate`].
    pub fn frame(&self) -> f64 {
        self.time * f64::from(self.frame_rate)
    }

    /// `t` wrapped into the loop range (unchanged when not looping).
    pub fn wrap(&self, t: f64) -> f64 {
        match self.loop_range {
            Some((a, b)) if b > a && a.is_finite() && b.is_finite() => {
                let (a, b) = (f64::from(a), f64::from(b));
                a + (t - a).rem_euclid(b - a)
            }
            _ => t,
        }
    }
}

/// `PreUpdate`: the clock follows bevy_time's `Time` (virtual time: paused and
/// scaled as the app says), on top of the clock's own speed and pause.
pub fn advance_clock_from_time(time: Res<Time>, mut clock: ResMut<Clock>) {
    clock.advance(time.delta_secs_f64());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_pause_and_loop() {
        let mut c = Clock {
            speed: 2.0,
            loop_range: Some((1.0, 3.0)),
            ..Default::default()
        };
        c.advance(0.75);
        assert_eq!((c.time, c.delta), (1.5, 1.5));
        c.advance(1.0);
        assert_eq!(c.time, 1.5); // 3.5 wraps to 1.5
        c.paused = true;
        c.advance(1.0);
        assert_eq!((c.time, c.delta), (1.5, 0.0));
        c.paused = false;
        c.advance(f64::NAN);
        assert_eq!((c.time, c.delta), (1.5, 0.0));
        c.frame_rate = 24.0;
        assert_eq!(c.frame(), 36.0);
        assert_eq!(c.ticks, 4);
    }

    #[test]
    fn time_still_moves_after_ten_million_seconds() {
        let mut c = Clock::default();
        c.seek(1e7);
        c.elapsed = 1e7;
        let before = c.time;
        c.advance(1.0 / 1024.0);
        assert_eq!(c.time - before, 1.0 / 1024.0);
        assert_eq!(c.delta, 1.0 / 1024.0);
    }
}
