//! An animation player as plain data: clips playing at their own times and speeds,
//! cross-fades, loop modes, markers crossed, and the sampled, blended local pose.
//!
//! The player owns no clips: it names them by index into the `&[Arc<Clip>]` its rig
//! shares between instances, and keeps only per-instance state (times, weights,
//! sampling caches, scratch poses), so a thousand characters share one set of clips.

use std::sync::Arc;

use glam::{Quat, Vec2, Vec3};

use super::blend_space::{BlendPoints, line_weights, plane_weights};
use super::blending::{BlendLayer, BlendingJob, additive_delta, blend_pair_in_place};
use super::clip::Clip;
use super::error::AnimationError;
use super::inertial::Inertialization;
use super::sampling::{SamplingCache, SamplingJob};
use crate::skeleton::Transform;

/// How a clip's time runs past its ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LoopMode {
    /// Wraps around: the end is the start again.
    #[default]
    Loop,
    /// Plays once and holds its end (or its start, played backwards).
    Once,
    /// Plays forwards, then backwards, and so on.
    PingPong,
}

/// How a cross-fade's weight moves from 0 to 1 over its duration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FadeCurve {
    /// Evenly.
    Linear,
    /// Slow at both ends (`3s² − 2s³`).
    #[default]
    Smoothstep,
}

impl FadeCurve {
    /// The weight at fraction `s` of the fade (clamped to `[0, 1]`).
    pub fn at(self, s: f32) -> f32 {
        let s = s.clamp(0.0, 1.0);
        match self {
            FadeCurve::Linear => s,
            FadeCurve::Smoothstep => s * s * (3.0 - 2.0 * s),
        }
    }
}

/// A named marker in a clip, at a time in seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Its name (`"footstep_l"`).
    pub name: String,
    /// Seconds into the clip.
    pub time: f32,
}

/// A marker the player crossed.
#[derive(Debug, Clone, PartialEq)]
pub struct Crossing {
    /// The clip (index into the rig's clips).
    pub clip: usize,
    /// The marker's name.
    pub name: String,
    /// The marker's time in the clip.
    pub time: f32,
    /// How far into the tick it was crossed, 0 to 1 (what orders crossings).
    pub at: f32,
}

/// At most this many crossings are reported per clip and tick; a tick that would cross
/// more (a clip of a millisecond played for an hour in one tick) reports the first ones.
pub const MAX_CROSSINGS_PER_TICK: usize = 1024;

/// One clip playing: its own time, speed and loop mode.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipPlayback {
    /// The clip (index into the rig's clips).
    pub clip: usize,
    /// Unwrapped play time, seconds: the clip's own time before its loop mode maps it
    /// into `[0, duration]`.
    pub time: f32,
    /// Clip seconds per player second (negative plays backwards).
    pub speed: f32,
    /// How time runs past the ends.
    pub mode: LoopMode,
    cache: SamplingCache,
}

impl ClipPlayback {
    /// Clip `clip` from its start at speed 1.
    pub fn new(clip: usize, mode: LoopMode) -> Self {
        Self {
            clip,
            time: 0.0,
            speed: 1.0,
            mode,
            cache: SamplingCache::default(),
        }
    }

    /// Where play time `t` is in a clip of `duration` under `mode`.
    pub fn local_time(mode: LoopMode, t: f32, duration: f32) -> f32 {
        if !(duration > 0.0) || !t.is_finite() {
            return 0.0;
        }
        match mode {
            LoopMode::Loop => t.rem_euclid(duration),
            LoopMode::Once => t.clamp(0.0, duration),
            LoopMode::PingPong => {
                let p = t.rem_euclid(2.0 * duration);
                if p <= duration { p } else { 2.0 * duration - p }
            }
        }
    }

    /// The clip time now.
    pub fn clip_time(&self, clips: &[Arc<Clip>]) -> f32 {
        let d = clips.get(self.clip).map_or(0.0, |c| c.duration());
        Self::local_time(self.mode, self.time, d)
    }

    /// Normalised time: the clip time over the duration, in `[0, 1]`.
    pub fn normalized(&self, clips: &[Arc<Clip>]) -> f32 {
        let d = clips.get(self.clip).map_or(0.0, |c| c.duration());
        if d > 0.0 {
            self.clip_time(clips) / d
        } else {
            0.0
        }
    }

    /// Advances by `dt` player seconds, pushing the markers crossed (in the order
    /// crossed) onto `out`. Returns the clip seconds moved (signed).
    fn advance(
        &mut self,
        dt: f32,
        clips: &[Arc<Clip>],
        markers: &[Vec<Marker>],
        out: &mut Vec<Crossing>,
    ) -> f32 {
        let step = dt * self.speed;
        if !(step.is_finite()) || step == 0.0 {
            return 0.0;
        }
        let from = self.time;
        let d = clips.get(self.clip).map_or(0.0, |c| c.duration());
        let mut to = from + step;
        if self.mode == LoopMode::Once && d > 0.0 {
            // Hold at the ends: no time piles up past them.
            to = to.clamp(0.0, d);
        }
        if let Some(ms) = markers.get(self.clip) {
            crossings(self.clip, ms, self.mode, d, from, to, self.speed * dt, out);
        }
        self.time = to;
        to - from
    }
}

/// Pushes the crossings of `markers` while play time moves from `from` to `to` (the
/// half-open span `(from, to]` forwards, `[to, from)` backwards), in crossing order.
#[allow(clippy::too_many_arguments)]
fn crossings(
    clip: usize,
    markers: &[Marker],
    mode: LoopMode,
    d: f32,
    from: f32,
    to: f32,
    step: f32,
    out: &mut Vec<Crossing>,
) {
    if markers.is_empty() || from == to || !(d > 0.0) {
        return;
    }
    let start = out.len();
    let (lo, hi) = (from.min(to), from.max(to));
    let forward = to > from;
    let period = match mode {
        LoopMode::Loop => d,
        LoopMode::PingPong => 2.0 * d,
        LoopMode::Once => f32::INFINITY,
    };
    // The unwrapped times at which play time maps onto marker time `m`, straight into
    // `out` (no scratch): `at` is the fraction of the tick, increasing in crossing
    // order whichever way time runs, so sorting by it orders them.
    for m in markers {
        let m_t = m.time.clamp(0.0, d);
        let phases: &[f32] = match mode {
            LoopMode::PingPong => &[m_t, 2.0 * d - m_t],
            _ => &[m_t],
        };
        for &phase in phases {
            let (mut k, end) = if period.is_finite() {
                (
                    ((lo - phase) / period).floor() as i64,
                    ((hi - phase) / period).ceil() as i64,
                )
            } else {
                (0, 0)
            };
            while k <= end && out.len() - start < MAX_CROSSINGS_PER_TICK {
                let t = phase + k as f32 * if period.is_finite() { period } else { 0.0 };
                let inside = if forward {
                    t > lo && t <= hi
                } else {
                    t >= lo && t < hi
                };
                if inside {
                    out.push(Crossing {
                        clip,
                        name: m.name.clone(),
                        time: m.time,
                        at: if step != 0.0 { (t - from) / step } else { 0.0 },
                    });
                }
                k += 1;
            }
        }
    }
    let mine = &mut out[start..];
    mine.sort_by(|a, b| a.at.total_cmp(&b.at));
    // A ping-pong marker at an end is both of its phases at once: one crossing.
    let mut kept = start;
    for i in start..out.len() {
        if kept == start || out[kept - 1] != out[i] {
            out.swap(kept, i);
            kept += 1;
        }
    }
    out.truncate(kept);
    debug_assert!(out.len() - start <= MAX_CROSSINGS_PER_TICK);
}

/// Root motion: the horizontal translation and the turn about `up` of one joint are
/// taken out of the pose and reported as a per-tick delta, for the character's
/// transform to apply. Looping accumulates (each loop adds the clip's displacement),
/// and the delta is blended by the base clips' weights like the pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RootMotion {
    /// The joint whose motion moves the character (a hips or root joint).
    pub joint: u32,
    /// "Up" in the space of the joint's parent (unit length): translation along it and
    /// turns about other axes stay in the pose.
    pub up: Vec3,
}

/// What root motion moved in one tick, in the space of the root joint's parent.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RootDelta {
    /// Horizontal translation.
    pub translation: Vec3,
    /// Turn about `up`, radians.
    pub turn: f32,
}

/// A layer over the base blend: its own clip, weight and optional joint mask.
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    /// The clip it plays.
    pub playback: ClipPlayback,
    /// Its weight.
    pub weight: f32,
    /// One weight per joint (empty: every joint), multiplying `weight`.
    pub mask: Vec<f32>,
    /// Override or additive.
    pub kind: LayerKind,
}

/// How a layer combines with what is below it.
#[derive(Debug, Clone, PartialEq)]
pub enum LayerKind {
    /// Blends towards the layer's pose by its weight.
    Override,
    /// Adds the layer's difference from a reference: its clip at `reference_time`
    /// (for example its first frame).
    Additive {
        /// Seconds into the layer's clip that it is the difference from.
        reference_time: f32,
    },
}

/// A clip of the base blend with its weight during cross-fades.
#[derive(Debug, Clone, PartialEq)]
struct Entry {
    playback: ClipPlayback,
    weight: f32,
    from: f32,
    to: f32,
}

/// Where a playing blend space's clips sit.
#[derive(Debug, Clone, PartialEq)]
enum Placement {
    Line(Vec<f32>),
    Plane(Vec<Vec2>),
}

/// A blend space in play: the base entries from `start` on are its clips, placed by
/// `placement` (entries before `start` are fading out).
#[derive(Debug, Clone, PartialEq)]
struct BlendSpace {
    placement: Placement,
    parameter: Vec2,
    phase: f32,
    start: usize,
    weights: Vec<f32>,
}

/// The step (player seconds) over which [`AnimationPlayer::inertialize`] takes the
/// rates of the poses it switches between.
pub const INERTIAL_RATE_STEP: f32 = 1e-3;

/// A cross-fade in progress.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Fade {
    elapsed: f32,
    duration: f32,
    curve: FadeCurve,
}

/// The player: a base blend of clips (one, or several while cross-fading), layers over
/// it, a speed and a pause. [`AnimationPlayer::advance`] moves time on and reports the
/// markers crossed; [`AnimationPlayer::pose`] samples and blends the local pose.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AnimationPlayer {
    /// Multiplies every clip's speed (negative plays everything backwards).
    pub speed: f32,
    /// While paused, time stands still (poses are still sampled).
    pub paused: bool,
    /// Layers over the base blend, in order.
    pub layers: Vec<Layer>,
    /// Root motion, when the character moves by its animation.
    pub root_motion: Option<RootMotion>,
    /// What root motion moved in the last [`advance`](Self::advance).
    pub root_delta: RootDelta,
    base: Vec<Entry>,
    fade: Option<Fade>,
    inertial: Option<Inertialization>,
    space: Option<BlendSpace>,
    scratch: PoseScratch,
    crossed: Vec<Crossing>,
}

/// Buffers [`AnimationPlayer::pose_with`] blends in: the sampled pose of each clip and
/// layer, and a layer's intermediate results. Nothing in them lasts from one call to
/// the next, so one scratch can serve every player a thread poses (it then stays in
/// cache, where a scratch per player would not).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PoseScratch {
    poses: Vec<Vec<Transform>>,
    layers: LayerScratch,
}

impl AnimationPlayer {
    /// A player of clip `clip` (looping) at speed 1.
    pub fn playing(clip: usize) -> Self {
        let mut p = Self {
            speed: 1.0,
            ..Default::default()
        };
        p.play(clip, LoopMode::Loop);
        p
    }

    /// Plays `clip` from its start, alone (any fade or inertialization stops).
    pub fn play(&mut self, clip: usize, mode: LoopMode) {
        self.space = None;
        self.inertial = None;
        self.base.clear();
        self.base.push(Entry {
            playback: ClipPlayback::new(clip, mode),
            weight: 1.0,
            from: 1.0,
            to: 1.0,
        });
        self.fade = None;
    }

    /// Cross-fades from what plays now to `clip` (from its start) over `seconds`. A fade
    /// started during a fade continues from the weights of that moment, so the pose
    /// never jumps. A clip already in the blend fades up from where it is.
    pub fn cross_fade(&mut self, clip: usize, mode: LoopMode, seconds: f32, curve: FadeCurve) {
        self.space = None;
        if !(seconds > 0.0 && seconds.is_finite()) {
            self.play(clip, mode);
            return;
        }
        for e in &mut self.base {
            e.from = e.weight;
            e.to = 0.0;
        }
        match self.base.iter_mut().find(|e| e.playback.clip == clip) {
            Some(e) => {
                e.to = 1.0;
                e.playback.mode = mode;
            }
            None => self.base.push(Entry {
                playback: ClipPlayback::new(clip, mode),
                weight: 0.0,
                from: 0.0,
                to: 1.0,
            }),
        }
        self.fade = Some(Fade {
            elapsed: 0.0,
            duration: seconds,
            curve,
        });
    }

    /// Switches to `clip` (from `start` clip seconds) by inertialization over
    /// `seconds` ([`Inertialization`]): from now on only `clip` is sampled, and the
    /// difference between the pose shown now (the base blend, its layers and any
    /// inertialization in progress) and `clip`'s, with the rate it changes at (taken
    /// over [`INERTIAL_RATE_STEP`]), decays to zero. A switch during a transition starts
    /// from what is shown. Layers and root motion carry on. Samples the clips four times
    /// (it needs `clips` and the rig's `rest` pose, as [`pose`](Self::pose) does); a
    /// duration that is not positive plays `clip` at once.
    pub fn inertialize(
        &mut self,
        clip: usize,
        mode: LoopMode,
        start: f32,
        seconds: f32,
        clips: &[Arc<Clip>],
        rest: &[Transform],
    ) -> Result<(), AnimationError> {
        self.inertialize_with(seconds, clips, rest, |p| {
            p.play(clip, mode);
            if start.is_finite() {
                p.seek(start);
            }
        })
    }

    /// [`inertialize`](Self::inertialize) into whatever `enter` sets up by playing it
    /// outright ([`play`](Self::play), [`play_blend_space_2d`](Self::play_blend_space_2d),
    /// layers): the pose shown now and its rate are taken, `enter` runs, and the
    /// difference from the new pose decays over `seconds`.
    pub fn inertialize_with(
        &mut self,
        seconds: f32,
        clips: &[Arc<Clip>],
        rest: &[Transform],
        enter: impl FnOnce(&mut Self),
    ) -> Result<(), AnimationError> {
        let h = INERTIAL_RATE_STEP;
        let n = rest.len();
        let mut shown = vec![Transform::IDENTITY; n];
        let mut before = vec![Transform::IDENTITY; n];
        self.pose(clips, rest, &mut shown)?;
        self.stepped_back(h, clips).pose(clips, rest, &mut before)?;
        enter(self);
        if !(seconds > 0.0 && seconds.is_finite()) {
            return Ok(());
        }
        let mut next = vec![Transform::IDENTITY; n];
        let mut after = vec![Transform::IDENTITY; n];
        self.pose(clips, rest, &mut next)?;
        let mut ahead = self.clone();
        ahead.advance(h, clips, &[]);
        ahead.pose(clips, rest, &mut after)?;
        self.inertial = Some(Inertialization::new(
            &shown, &before, &next, &after, h, seconds,
        ));
        Ok(())
    }

    /// The inertialized transition in progress, if any.
    pub fn inertialization(&self) -> Option<&Inertialization> {
        self.inertial.as_ref()
    }

    /// Puts the inertialized transition in progress `elapsed` seconds after its switch
    /// (what a player driven by an outside clock does). Past its end it stops; before
    /// its switch (a negative time) it shows the switch's offsets whole.
    pub fn set_inertial_elapsed(&mut self, elapsed: f32) {
        if let Some(i) = &mut self.inertial
            && !elapsed.is_nan()
        {
            i.elapsed = elapsed;
            if i.done() {
                self.inertial = None;
            }
        }
    }

    /// How fast a blend space's shared phase runs (cycles a second at speed 1): its
    /// clips' weights over their durations; 0 without a blend space.
    /// (The space's own weights: fading in does not slow it.)
    fn space_rate(&self, clips: &[Arc<Clip>]) -> f32 {
        let Some(s) = &self.space else {
            return 0.0;
        };
        self.base[s.start..]
            .iter()
            .map(|e| {
                let d = clips.get(e.playback.clip).map_or(0.0, |c| c.duration());
                if d > 0.0 { e.to / d } else { 0.0 }
            })
            .sum()
    }

    /// Where the blend space's entries start (past the end without one).
    fn space_start(&self) -> usize {
        self.space.as_ref().map_or(usize::MAX, |s| s.start)
    }

    /// This player as it was `h` seconds ago: clip times, fade weights and the
    /// inertialization stepped back (no markers, no root motion).
    fn stepped_back(&self, h: f32, clips: &[Arc<Clip>]) -> Self {
        let mut p = self.clone();
        let dt = if p.paused || !p.speed.is_finite() {
            0.0
        } else {
            h * p.speed
        };
        let rate = p.space_rate(clips);
        let start = p.space_start();
        for (i, e) in p.base.iter_mut().enumerate() {
            let d = clips.get(e.playback.clip).map_or(0.0, |c| c.duration());
            let step = if i >= start {
                dt * rate * d
            } else {
                dt * e.playback.speed
            };
            let mut t = e.playback.time - step;
            if e.playback.mode == LoopMode::Once && d > 0.0 {
                t = t.clamp(0.0, d);
            }
            e.playback.time = t;
        }
        for l in &mut p.layers {
            l.playback.time -= dt * l.playback.speed;
        }
        if let Some(f) = &mut p.fade {
            f.elapsed = (f.elapsed - dt.abs()).max(0.0);
            let s = f.curve.at(f.elapsed / f.duration);
            for e in &mut p.base {
                e.weight = e.from + (e.to - e.from) * s;
            }
        }
        if let Some(i) = &mut p.inertial {
            i.elapsed = (i.elapsed - dt.abs()).max(0.0);
        }
        p
    }

    /// Sets every base clip's play time to `time` clip seconds (a scrub: no marker is
    /// crossed).
    pub fn seek(&mut self, time: f32) {
        if time.is_finite() {
            for e in &mut self.base {
                e.playback.time = time;
            }
        }
    }

    /// Plays a 1D blend space: each `(clip, value)` placed at a value of a parameter
    /// (walk at 1.2 m/s, run at 3.5 m/s), weighted by where `parameter` falls between
    /// its neighbours (held at the ends). The clips share one normalised phase, which
    /// advances at their weighted rate, so their cycles stay in step (feet land
    /// together) whatever their lengths; markers come from the heaviest clip only.
    /// Looping; any fade stops.
    pub fn play_blend_space(&mut self, points: &[(usize, f32)], parameter: f32) {
        self.start_space(BlendPoints::Line(points), Vec2::new(parameter, 0.0), None);
    }

    /// Plays a 2D blend space: each `(clip, point)` placed on two parameters (x and z
    /// velocity, say), weighted by gradient-band interpolation
    /// ([`plane_weights`](super::plane_weights)); phases shared as in
    /// [`play_blend_space`](Self::play_blend_space).
    pub fn play_blend_space_2d(&mut self, points: &[(usize, Vec2)], parameter: Vec2) {
        self.start_space(BlendPoints::Plane(points), parameter, None);
    }

    /// Cross-fades from what plays now into a blend space (1D or 2D, from phase 0) over
    /// `seconds`: what played fades out on its own clocks while the space fades in,
    /// its weights following its parameter throughout. A duration that is not positive
    /// plays the space at once.
    pub fn cross_fade_blend_space(
        &mut self,
        points: BlendPoints<'_>,
        parameter: Vec2,
        seconds: f32,
        curve: FadeCurve,
    ) {
        let fade = (seconds > 0.0 && seconds.is_finite()).then_some((seconds, curve));
        self.start_space(points, parameter, fade);
    }

    fn start_space(
        &mut self,
        points: BlendPoints<'_>,
        parameter: Vec2,
        fade: Option<(f32, FadeCurve)>,
    ) {
        let (clips, placement): (Vec<usize>, Placement) = match points {
            BlendPoints::Line(p) => {
                let mut p: Vec<(usize, f32)> =
                    p.iter().copied().filter(|p| p.1.is_finite()).collect();
                p.sort_by(|a, b| a.1.total_cmp(&b.1));
                (
                    p.iter().map(|p| p.0).collect(),
                    Placement::Line(p.iter().map(|p| p.1).collect()),
                )
            }
            BlendPoints::Plane(p) => {
                let p: Vec<(usize, Vec2)> = p.iter().copied().filter(|p| p.1.is_finite()).collect();
                (
                    p.iter().map(|p| p.0).collect(),
                    Placement::Plane(p.iter().map(|p| p.1).collect()),
                )
            }
        };
        match fade {
            Some((duration, curve)) => {
                // What plays fades out from where it is (no longer a space of its own).
                for e in &mut self.base {
                    e.from = e.weight;
                    e.to = 0.0;
                }
                self.fade = Some(Fade {
                    elapsed: 0.0,
                    duration,
                    curve,
                });
            }
            None => {
                self.fade = None;
                self.inertial = None;
                self.base.clear();
            }
        }
        let start = self.base.len();
        self.base.extend(clips.iter().map(|&clip| Entry {
            playback: ClipPlayback::new(clip, LoopMode::Loop),
            weight: 0.0,
            from: 0.0,
            to: 0.0,
        }));
        self.space = Some(BlendSpace {
            placement,
            parameter: if parameter.is_finite() {
                parameter
            } else {
                Vec2::ZERO
            },
            phase: 0.0,
            start,
            weights: vec![0.0; clips.len()],
        });
        self.weigh_space();
    }

    /// Moves a 1D blend space's parameter (nothing without a blend space).
    pub fn set_blend_parameter(&mut self, parameter: f32) {
        let y = self.space.as_ref().map_or(0.0, |s| s.parameter.y);
        self.set_blend_parameter_2d(Vec2::new(parameter, y));
    }

    /// Moves a blend space's parameters (a 1D space reads `x`; nothing without one).
    pub fn set_blend_parameter_2d(&mut self, parameter: Vec2) {
        if let Some(s) = &mut self.space
            && parameter.is_finite()
        {
            s.parameter = parameter;
            self.weigh_space();
        }
    }

    /// The blend space's normalised phase (`None` without one).
    pub fn blend_phase(&self) -> Option<f32> {
        self.space.as_ref().map(|s| s.phase)
    }

    /// Weights of the blend space's clips from its parameter (scaled by a fade in).
    fn weigh_space(&mut self) {
        let Some(s) = &mut self.space else {
            return;
        };
        match &s.placement {
            Placement::Line(v) => line_weights(v, s.parameter.x, &mut s.weights),
            Placement::Plane(p) => plane_weights(p, s.parameter, &mut s.weights),
        }
        let shown = self
            .fade
            .map_or(1.0, |f| f.curve.at(f.elapsed / f.duration));
        for (e, &w) in self.base[s.start..].iter_mut().zip(&s.weights) {
            e.to = w;
            e.weight = e.from + (w - e.from) * shown;
            if self.fade.is_none() {
                e.from = w;
            }
        }
    }

    /// Sets the base blend to `weights` (clip, weight) outright: no fade, no blend
    /// space. A clip already playing keeps its time and cursors; a new one starts at 0.
    pub fn set_blend(&mut self, weights: &[(usize, f32)]) {
        self.space = None;
        self.fade = None;
        let mut old = std::mem::take(&mut self.base);
        for &(clip, w) in weights {
            let playback = match old.iter().position(|e| e.playback.clip == clip) {
                Some(i) => old.swap_remove(i).playback,
                None => ClipPlayback::new(clip, LoopMode::Loop),
            };
            let w = if w.is_finite() { w.max(0.0) } else { 0.0 };
            self.base.push(Entry {
                playback,
                weight: w,
                from: w,
                to: w,
            });
        }
    }

    /// Drives the base clips from an outside clock: each plays at `time` under `mode`
    /// (a scrub: no marker is crossed, nothing else moves). A looping clip takes `time`
    /// reduced by whole periods in `f64` first, so a clock far past `f32`'s precision
    /// (10⁷ s) still plays the clip smoothly.
    pub fn set_time(&mut self, time: f64, mode: LoopMode, clips: &[Arc<Clip>]) {
        if time.is_finite() {
            for e in &mut self.base {
                let d = clips.get(e.playback.clip).map_or(0.0, |c| c.duration());
                let period = f64::from(match mode {
                    LoopMode::Loop => d,
                    LoopMode::PingPong => 2.0 * d,
                    LoopMode::Once => 0.0,
                });
                let t = if period > 0.0 && time.abs() > period {
                    time.rem_euclid(period)
                } else {
                    time
                };
                e.playback.time = t as f32;
                e.playback.mode = mode;
            }
        }
    }

    /// Sets every base clip's time to `fraction` of its duration (normalised time).
    pub fn seek_normalized(&mut self, fraction: f32, clips: &[Arc<Clip>]) {
        if fraction.is_finite() {
            for e in &mut self.base {
                let d = clips.get(e.playback.clip).map_or(0.0, |c| c.duration());
                e.playback.time = fraction * d;
            }
        }
    }

    /// The base blend's clips and their weights now.
    pub fn weights(&self) -> impl Iterator<Item = (&ClipPlayback, f32)> {
        self.base.iter().map(|e| (&e.playback, e.weight))
    }

    /// The base clip with the largest weight (what "the current clip" means).
    pub fn current(&self) -> Option<&ClipPlayback> {
        self.base
            .iter()
            .max_by(|a, b| a.weight.total_cmp(&b.weight))
            .map(|e| &e.playback)
    }

    /// True while a cross-fade runs.
    pub fn fading(&self) -> bool {
        self.fade.is_some()
    }

    /// Moves time on by `dt` seconds: every base clip and layer, and any fade. Returns
    /// the markers crossed in this step, in the order crossed (`markers[c]` are clip
    /// `c`'s). A paused player, or `dt` that is not a positive finite number, moves
    /// nothing and crosses nothing.
    pub fn advance(
        &mut self,
        dt: f32,
        clips: &[Arc<Clip>],
        markers: &[Vec<Marker>],
    ) -> &[Crossing] {
        self.crossed.clear();
        self.root_delta = RootDelta::default();
        if self.paused || !(dt > 0.0 && dt.is_finite()) {
            return &self.crossed;
        }
        let dt = dt
            * if self.speed.is_finite() {
                self.speed
            } else {
                0.0
            };
        self.root_delta = RootDelta::default();
        // A blend space moves one shared phase; each clip steps its share of it.
        let rate = self.space_rate(clips);
        let phase_step = self.space.as_mut().map(|s| {
            s.phase += dt * rate;
            dt * rate
        });
        // In a blend space the clips cross their markers together: only the heaviest
        // (the leader) reports them, once.
        let start = self.space_start();
        let leader = phase_step.and_then(|_| {
            (start..self.base.len())
                .max_by(|&a, &b| self.base[a].weight.total_cmp(&self.base[b].weight))
        });
        for (i, e) in self.base.iter_mut().enumerate() {
            let from = e.playback.time;
            let markers = if i >= start && leader.is_some_and(|l| l != i) {
                &[][..]
            } else {
                markers
            };
            let step = match phase_step.filter(|_| i >= start) {
                Some(p) => {
                    e.playback.speed = 1.0;
                    p * clips.get(e.playback.clip).map_or(0.0, |c| c.duration())
                }
                None => dt,
            };
            e.playback.advance(step, clips, markers, &mut self.crossed);
            if let (Some(rm), Some(clip)) = (self.root_motion, clips.get(e.playback.clip)) {
                let (t0, y0) = root_motion_at(clip, rm, e.playback.mode, from);
                let (t1, y1) = root_motion_at(clip, rm, e.playback.mode, e.playback.time);
                self.root_delta.translation += (t1 - t0) * e.weight;
                self.root_delta.turn += (y1 - y0) * e.weight;
            }
        }
        for l in &mut self.layers {
            l.playback.advance(dt, clips, markers, &mut self.crossed);
        }
        self.crossed.sort_by(|a, b| a.at.total_cmp(&b.at));
        if let Some(i) = &mut self.inertial {
            i.elapsed += dt.abs();
            if i.done() {
                self.inertial = None;
            }
        }
        if let Some(f) = &mut self.fade {
            f.elapsed += dt.abs();
            let s = f.curve.at(f.elapsed / f.duration);
            for e in &mut self.base {
                e.weight = e.from + (e.to - e.from) * s;
            }
            if f.elapsed >= f.duration {
                match &mut self.space {
                    // A space keeps its clips at weight 0: its parameter may move.
                    Some(space) => {
                        self.base.drain(..space.start);
                        space.start = 0;
                    }
                    None => self.base.retain(|e| e.to > 0.0),
                }
                for e in &mut self.base {
                    e.weight = e.to;
                    e.from = e.to;
                }
                self.fade = None;
            }
        }
        &self.crossed
    }

    /// Samples and blends the local pose into `out` (one transform per joint of the rig
    /// whose rest pose is `rest`): the base clips by their weights, then each layer in
    /// order (an override layer blends towards its pose by its weight and mask; an
    /// additive layer adds its clip's difference from its reference frame). One clip
    /// and no layers samples straight into `out`.
    pub fn pose(
        &mut self,
        clips: &[Arc<Clip>],
        rest: &[Transform],
        out: &mut [Transform],
    ) -> Result<(), AnimationError> {
        let mut scratch = std::mem::take(&mut self.scratch);
        let posed = self.pose_with(clips, rest, out, &mut scratch);
        self.scratch = scratch;
        posed
    }

    /// [`pose`](Self::pose) blending in `scratch` instead of the player's own buffers:
    /// what a system posing many players on one thread uses, one scratch for all.
    pub fn pose_with(
        &mut self,
        clips: &[Arc<Clip>],
        rest: &[Transform],
        out: &mut [Transform],
        scratch: &mut PoseScratch,
    ) -> Result<(), AnimationError> {
        self.blend(clips, rest, out, scratch)?;
        if let Some(rm) = self.root_motion
            && let Some(root) = out.get_mut(rm.joint as usize)
        {
            // The root stays where the base clips start it: what moved is the delta.
            let (mut start_t, mut start_turn, mut total) = (Vec3::ZERO, 0.0, 0.0);
            let (mut now_t, mut now_turn) = (Vec3::ZERO, 0.0);
            for e in &self.base {
                if let Some(clip) = clips.get(e.playback.clip) {
                    let (t0, y0) = root_motion_at(clip, rm, LoopMode::Once, 0.0);
                    let c =
                        ClipPlayback::local_time(e.playback.mode, e.playback.time, clip.duration());
                    let (t1, y1) = root_motion_at(clip, rm, LoopMode::Once, c);
                    start_t += t0 * e.weight;
                    start_turn += y0 * e.weight;
                    now_t += t1 * e.weight;
                    now_turn += y1 * e.weight;
                    total += e.weight;
                }
            }
            if total > 0.0 {
                root.translation -= (now_t - start_t) / total;
                root.rotation = (Quat::from_axis_angle(rm.up, (start_turn - now_turn) / total)
                    * root.rotation)
                    .normalize();
            }
        }
        if let Some(i) = &self.inertial {
            i.apply(out);
        }
        Ok(())
    }

    fn blend(
        &mut self,
        clips: &[Arc<Clip>],
        rest: &[Transform],
        out: &mut [Transform],
        scratch: &mut PoseScratch,
    ) -> Result<(), AnimationError> {
        let n = rest.len();
        if self.base.len() == 1 && self.layers.is_empty() {
            return sample(&mut self.base[0].playback, clips, rest, out);
        }
        if let [a, b] = &mut self.base[..]
            && self.layers.is_empty()
        {
            // A cross-fade: the first clip straight into `out`, the blend in place.
            if scratch.poses.is_empty() {
                scratch.poses.push(Vec::new());
            }
            let other = &mut scratch.poses[0];
            other.resize(n, Transform::IDENTITY);
            sample(&mut a.playback, clips, rest, out)?;
            sample(&mut b.playback, clips, rest, other)?;
            if blend_pair_in_place(out, a.weight, other, b.weight, rest, BLEND_THRESHOLD)? {
                return Ok(());
            }
            // Weights too light to blend alone: the general blend fills in the rest
            // pose (sampling again, which gives the same poses).
        }
        let sources = self.base.len() + self.layers.len();
        let s = &mut scratch.poses;
        s.resize_with(sources, Vec::new);
        for pose in s.iter_mut() {
            pose.resize(n, Transform::IDENTITY);
        }
        let (base_poses, layer_poses) = s.split_at_mut(self.base.len());
        for (e, pose) in self.base.iter_mut().zip(base_poses.iter_mut()) {
            sample(&mut e.playback, clips, rest, pose)?;
        }
        // A cross-fade blends two or three clips: keep their layers on the stack.
        const ON_STACK: usize = 4;
        fn layer<'a>((e, p): (&Entry, &'a Vec<Transform>)) -> BlendLayer<'a> {
            BlendLayer::new(p, e.weight)
        }
        let mut stack = [BlendLayer::new(&[], 0.0); ON_STACK];
        let heap: Vec<BlendLayer>;
        let layers: &[BlendLayer] = if self.base.len() <= ON_STACK {
            for (slot, l) in stack
                .iter_mut()
                .zip(self.base.iter().zip(base_poses.iter()).map(layer))
            {
                *slot = l;
            }
            &stack[..self.base.len()]
        } else {
            heap = self.base.iter().zip(base_poses.iter()).map(layer).collect();
            &heap
        };
        BlendingJob {
            layers,
            additive: &[],
            rest,
            threshold: BLEND_THRESHOLD,
            out,
        }
        .run()?;
        let t = &mut scratch.layers;
        for (l, pose) in self.layers.iter_mut().zip(layer_poses.iter_mut()) {
            sample(&mut l.playback, clips, rest, pose)?;
            let w = if l.weight.is_finite() {
                l.weight.clamp(0.0, 1.0)
            } else {
                0.0
            };
            t.below.clear();
            t.below.extend_from_slice(out);
            match l.kind {
                LayerKind::Override => {
                    t.keep.clear();
                    t.over.clear();
                    for j in 0..n {
                        let m = l.mask.get(j).copied().unwrap_or(1.0);
                        let over = w * if m.is_finite() {
                            m.clamp(0.0, 1.0)
                        } else {
                            0.0
                        };
                        t.keep.push(1.0 - over);
                        t.over.push(over);
                    }
                    BlendingJob {
                        layers: &[
                            BlendLayer::new(&t.below, 1.0).masked(&t.keep),
                            BlendLayer::new(pose, 1.0).masked(&t.over),
                        ],
                        additive: &[],
                        rest,
                        threshold: 0.0,
                        out,
                    }
                    .run()?;
                }
                LayerKind::Additive { reference_time } => {
                    let Some(clip) = clips.get(l.playback.clip) else {
                        continue;
                    };
                    t.reference.resize(n, Transform::IDENTITY);
                    t.delta.resize(n, Transform::IDENTITY);
                    SamplingJob {
                        clip,
                        time: reference_time,
                        cache: &mut t.reference_cache,
                        rest,
                        out: &mut t.reference,
                    }
                    .run()?;
                    additive_delta(pose, &t.reference, &mut t.delta)?;
                    BlendingJob {
                        layers: &[BlendLayer::new(&t.below, 1.0)],
                        additive: &[BlendLayer::new(&t.delta, w).masked(&l.mask)],
                        rest,
                        threshold: 0.0,
                        out,
                    }
                    .run()?;
                }
            }
        }
        Ok(())
    }
}

/// Total weight of the base clips below which the rest pose fills in (ozz's default).
const BLEND_THRESHOLD: f32 = 0.1;

/// The root joint's horizontal translation and turn about `up` at play time `t`, with
/// each full loop adding the clip's displacement (so looping walks on).
fn root_motion_at(clip: &Clip, rm: RootMotion, mode: LoopMode, t: f32) -> (Vec3, f32) {
    let d = clip.duration();
    let (translation, rotation) = root_channels(clip, rm.joint);
    let rate = clip.keys_per_second();
    let at = |c: f32| {
        let c = c * rate;
        let t = translation.map_or(Vec3::ZERO, |s| s.at(c));
        let horizontal = t - rm.up * t.dot(rm.up);
        let turn = rotation.map_or(0.0, |r| twist_angle(rotation_at(r, c), rm.up));
        (horizontal, turn)
    };
    if !(d > 0.0) || !t.is_finite() {
        return at(0.0);
    }
    match mode {
        LoopMode::Loop => {
            let loops = (t / d).floor();
            let (t_end, y_end) = at(d);
            let (t_start, y_start) = at(0.0);
            let (tc, yc) = at(t.rem_euclid(d));
            (
                tc + (t_end - t_start) * loops,
                yc + (y_end - y_start) * loops,
            )
        }
        _ => at(ClipPlayback::local_time(mode, t, d)),
    }
}

/// The root joint's translation spline and rotation curve, if the clip has them.
fn root_channels(
    clip: &Clip,
    joint: u32,
) -> (
    Option<&crate::spline::Spline<Vec3>>,
    Option<&super::clip::JointCurve>,
) {
    use super::clip::JointCurve;
    let mut translation = None;
    let mut rotation = None;
    for t in clip.tracks().iter().filter(|t| t.joint == joint) {
        match &t.curve {
            JointCurve::Translation(s) => translation = Some(s),
            c @ (JointCurve::Rotation(_)
            | JointCurve::CubicRotation(_)
            | JointCurve::EulerRotation { .. }) => rotation = Some(c),
            JointCurve::Scale(_) => {}
        }
    }
    (translation, rotation)
}

/// A rotation curve's value at clip time `c` (as [`SamplingJob`] samples it).
fn rotation_at(curve: &super::clip::JointCurve, c: f32) -> Quat {
    match curve {
        super::clip::JointCurve::Rotation(q) => q.at(c),
        super::clip::JointCurve::CubicRotation(v) => super::cubic_rotation(v.at(c)),
        super::clip::JointCurve::EulerRotation { axes, degrees } => {
            crate::skeleton::pose_rotation(axes, degrees.at(c))
        }
        _ => Quat::IDENTITY,
    }
}

/// The angle of `q`'s twist about unit `axis` (swing-twist decomposition), in
/// `(-π, π]`.
fn twist_angle(q: Quat, axis: Vec3) -> f32 {
    let along = Vec3::new(q.x, q.y, q.z).dot(axis);
    let angle = 2.0 * along.atan2(q.w);
    // The same rotation as -q: keep the angle in (-π, π].
    if angle > std::f32::consts::PI {
        angle - std::f32::consts::TAU
    } else if angle <= -std::f32::consts::PI {
        angle + std::f32::consts::TAU
    } else {
        angle
    }
}

/// Buffers a layered blend reuses from tick to tick.
#[derive(Debug, Clone, Default, PartialEq)]
struct LayerScratch {
    below: Vec<Transform>,
    keep: Vec<f32>,
    over: Vec<f32>,
    reference: Vec<Transform>,
    reference_cache: SamplingCache,
    delta: Vec<Transform>,
}

/// Samples `p`'s clip at its clip time into `out` (the rest pose for a missing clip).
fn sample(
    p: &mut ClipPlayback,
    clips: &[Arc<Clip>],
    rest: &[Transform],
    out: &mut [Transform],
) -> Result<(), AnimationError> {
    let Some(clip) = clips.get(p.clip) else {
        out.copy_from_slice(rest);
        return Ok(());
    };
    let time = ClipPlayback::local_time(p.mode, p.time, clip.duration());
    SamplingJob {
        clip,
        time,
        cache: &mut p.cache,
        rest,
        out,
    }
    .run()
}
