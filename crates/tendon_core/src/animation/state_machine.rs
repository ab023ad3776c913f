//! An animation state machine over an [`AnimationPlayer`]: states that play a clip, a
//! 1D or 2D blend space, with layers over either; transitions between them on
//! conditions over named parameters (numbers, booleans, one-shot triggers), on the
//! state reaching a normalised exit time, or on an animation event (a marker crossed);
//! each a cross-fade or an inertialization with a duration and a priority; "any state"
//! transitions; re-entry.
//!
//! A [`MachineDef`] is the shared definition (names resolved to indices, checked once by
//! [`MachineDef::validate`]); a [`Machine`] is one character's run of it: parameter
//! values, the current state, the transition in progress.
//!
//! # Evaluation order (what makes a run repeat bit for bit)
//! Each tick, after the player has advanced by the tick's step (the first evaluation
//! starts the initial state from its start, then goes on from 2):
//! 1. The state's clock and the transition in progress move on; a blend space's
//!    parameters are read from the machine's parameters.
//! 2. Candidates are the current state's transitions and the "any state" ones (an any
//!    state transition to the current state only with `reenter`), ordered by priority,
//!    highest first, then as declared.
//! 3. The first candidate whose conditions all hold fires (at most one a tick): its
//!    exit time (the state's normalised time, not wrapped: 1.0 is the end of the first
//!    cycle), its event (a marker of that name crossed in this tick's step), every
//!    parameter condition. The triggers it tested are consumed.
//! 4. Every trigger still set is cleared: a trigger lasts for the one evaluation after
//!    it is set, so a press that no state could use is not held for later.
//! 5. The target state is entered from its start, by a cross-fade or inertialization
//!    from what is shown (a transition during a transition starts from its pose).
//!
//! Nothing here depends on threads or the order characters are evaluated in.

use std::sync::Arc;

use glam::Vec2;

use super::blend_space::BlendPoints;
use super::clip::Clip;
use super::error::AnimationError;
use super::player::{AnimationPlayer, Crossing, FadeCurve, Layer, LoopMode};
use crate::skeleton::Transform;

/// What a parameter holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamKind {
    /// A number (speed, direction).
    Number,
    /// True or false (grounded).
    Bool,
    /// A one-shot event (jump): set, then consumed by the evaluation after.
    Trigger,
}

impl ParamKind {
    /// As a file writes it: `number`, `bool` or `trigger`.
    pub fn name(self) -> &'static str {
        match self {
            ParamKind::Number => "number",
            ParamKind::Bool => "bool",
            ParamKind::Trigger => "trigger",
        }
    }
}

/// A named parameter and its starting value (a boolean is 0 or 1; a trigger starts
/// unset).
#[derive(Debug, Clone, PartialEq)]
pub struct ParamDef {
    /// Its name.
    pub name: String,
    /// What it holds.
    pub kind: ParamKind,
    /// Its value at the start.
    pub default: f32,
}

/// What a state plays.
#[derive(Debug, Clone, PartialEq)]
pub enum Motion {
    /// One clip.
    Clip {
        /// The clip.
        clip: usize,
        /// Looping or once.
        mode: LoopMode,
    },
    /// A 1D blend space on a number parameter.
    Line {
        /// The parameter.
        param: usize,
        /// `(clip, value)`.
        points: Vec<(usize, f32)>,
    },
    /// A 2D blend space on two number parameters (gradient band).
    Plane {
        /// The parameters along x and y.
        params: [usize; 2],
        /// `(clip, point)`.
        points: Vec<(usize, Vec2)>,
    },
}

impl Motion {
    fn clips(&self) -> Vec<usize> {
        match self {
            Motion::Clip { clip, .. } => vec![*clip],
            Motion::Line { points, .. } => points.iter().map(|p| p.0).collect(),
            Motion::Plane { points, .. } => points.iter().map(|p| p.0).collect(),
        }
    }

    fn params(&self) -> Vec<usize> {
        match self {
            Motion::Clip { .. } => Vec::new(),
            Motion::Line { param, .. } => vec![*param],
            Motion::Plane { params, .. } => params.to_vec(),
        }
    }
}

/// A state.
#[derive(Debug, Clone, PartialEq)]
pub struct StateDef {
    /// Its name.
    pub name: String,
    /// What it plays.
    pub motion: Motion,
    /// Layers over it while it plays (the player's layers and masks; they replace the
    /// previous state's when it is entered).
    pub layers: Vec<Layer>,
}

/// A comparison of a number parameter with a value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compare {
    /// `>`
    Greater,
    /// `>=`
    GreaterEq,
    /// `<`
    Less,
    /// `<=`
    LessEq,
    /// `==`
    Equal,
    /// `!=`
    NotEqual,
}

impl Compare {
    fn holds(self, a: f32, b: f32) -> bool {
        match self {
            Compare::Greater => a > b,
            Compare::GreaterEq => a >= b,
            Compare::Less => a < b,
            Compare::LessEq => a <= b,
            Compare::Equal => a == b,
            Compare::NotEqual => a != b,
        }
    }

    /// As written in a condition (`>`, `>=`, ...).
    pub fn symbol(self) -> &'static str {
        match self {
            Compare::Greater => ">",
            Compare::GreaterEq => ">=",
            Compare::Less => "<",
            Compare::LessEq => "<=",
            Compare::Equal => "==",
            Compare::NotEqual => "!=",
        }
    }
}

/// A condition over a parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Condition {
    /// A number parameter compared with a value.
    Number {
        /// The parameter.
        param: usize,
        /// How.
        op: Compare,
        /// With what.
        value: f32,
    },
    /// A boolean parameter is `value`.
    Bool {
        /// The parameter.
        param: usize,
        /// Wanted.
        value: bool,
    },
    /// A trigger is set (and is consumed when the transition fires).
    Trigger {
        /// The parameter.
        param: usize,
    },
}

impl Condition {
    fn param(&self) -> usize {
        match *self {
            Condition::Number { param, .. }
            | Condition::Bool { param, .. }
            | Condition::Trigger { param } => param,
        }
    }
}

/// How a transition blends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TransitionKind {
    /// A cross-fade (both states sampled for its duration).
    Fade(FadeCurve),
    /// An inertialization (only the new state sampled).
    Inertial,
}

/// A transition.
#[derive(Debug, Clone, PartialEq)]
pub struct TransitionDef {
    /// The state it leaves (`None`: any state).
    pub from: Option<usize>,
    /// The state it enters.
    pub to: usize,
    /// All must hold.
    pub conditions: Vec<Condition>,
    /// The source state's normalised time it waits for (1.0: the end of its first cycle).
    pub exit_time: Option<f32>,
    /// A marker name it waits for (crossed in the tick).
    pub event: Option<String>,
    /// Cross-fade or inertialization.
    pub kind: TransitionKind,
    /// Seconds (0: at once).
    pub duration: f32,
    /// Higher goes first; ties in declared order.
    pub priority: i32,
    /// For an any-state transition: whether it may enter the state it is in.
    pub reenter: bool,
}

impl TransitionDef {
    /// Fires the tick its conditions hold with nothing to wait for: no trigger, event or
    /// exit time, and no duration.
    fn instant(&self) -> bool {
        self.duration <= 0.0
            && self.exit_time.is_none()
            && self.event.is_none()
            && !self
                .conditions
                .iter()
                .any(|c| matches!(c, Condition::Trigger { .. }))
    }
}

/// What is wrong with a state machine, naming the state, transition or parameter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StateMachineError {
    /// It has no states.
    #[error("the state machine has no states")]
    NoStates,
    /// The initial state index is out of range.
    #[error("initial state {0} is not one of the {1} states")]
    NoInitial(usize, usize),
    /// Two states or two parameters share a name.
    #[error("{what} '{name}' is declared twice")]
    Duplicate {
        /// `state` or `parameter`.
        what: &'static str,
        /// The name.
        name: String,
    },
    /// A state plays a clip the character lacks.
    #[error("state '{state}' plays clip {clip}, but the character has {clips} clips")]
    UnknownClip {
        /// The state.
        state: String,
        /// The clip index.
        clip: usize,
        /// How many clips there are.
        clips: usize,
    },
    /// A state or transition names a parameter index that is not declared.
    #[error("{place} uses parameter {param}, which is not declared")]
    UndeclaredParam {
        /// `state 'x'` or `transition n (a -> b)`.
        place: String,
        /// The index.
        param: usize,
    },
    /// A parameter is used as the wrong kind.
    #[error("{place} uses {kind:?} parameter '{param}' as a {wanted}")]
    WrongKind {
        /// Where.
        place: String,
        /// The parameter.
        param: String,
        /// Its kind.
        kind: ParamKind,
        /// What it was used as.
        wanted: &'static str,
    },
    /// A state or transition index out of range.
    #[error("transition {transition} names state {state}, but there are {states}")]
    UnknownState {
        /// The transition.
        transition: usize,
        /// The index.
        state: usize,
        /// How many states there are.
        states: usize,
    },
    /// A number that must be finite (and for durations and exit times not negative).
    #[error("{place}: {what} is {value}; it must be a finite number{sign}")]
    BadNumber {
        /// Where.
        place: String,
        /// Which number.
        what: &'static str,
        /// Its value.
        value: f32,
        /// ", at least 0" where that applies.
        sign: &'static str,
    },
    /// A blend space with no clips.
    #[error("state '{0}' is a blend space with no clips")]
    EmptySpace(String),
    /// No transition leads to a state from the initial one.
    #[error("state '{state}' cannot be reached from the initial state '{initial}'")]
    Unreachable {
        /// The state.
        state: String,
        /// The initial state.
        initial: String,
    },
    /// Transitions that fire at once, with nothing to wait for, form a cycle.
    #[error(
        "transitions with no duration and nothing to wait for (no trigger, event or exit time) go round in a cycle: {0}"
    )]
    InstantCycle(String),
}

/// A state machine's definition, shared by every character that runs it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MachineDef {
    /// Parameters.
    pub params: Vec<ParamDef>,
    /// States.
    pub states: Vec<StateDef>,
    /// Transitions.
    pub transitions: Vec<TransitionDef>,
    /// The state it starts in.
    pub initial: usize,
}

impl MachineDef {
    /// The parameter named `name`.
    pub fn param(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.name == name)
    }

    /// The state named `name`.
    pub fn state(&self, name: &str) -> Option<usize> {
        self.states.iter().position(|s| s.name == name)
    }

    /// How transition `t` reads in an error: `transition 3 (idle -> walk)`.
    pub fn describe(&self, t: usize) -> String {
        let name = |s: Option<usize>| match s {
            None => "any state".to_owned(),
            Some(i) => self
                .states
                .get(i)
                .map_or_else(|| format!("state {i}"), |s| s.name.clone()),
        };
        match self.transitions.get(t) {
            Some(tr) => format!(
                "transition {t} ({} -> {})",
                name(tr.from),
                name(Some(tr.to))
            ),
            None => format!("transition {t}"),
        }
    }

    /// Checks everything a run relies on, against a character with `clips` clips: names
    /// unique; clips, states and parameters in range and of the right kind; numbers
    /// finite; every state reachable from the initial one; no cycle of instant
    /// transitions.
    pub fn validate(&self, clips: usize) -> Result<(), StateMachineError> {
        use StateMachineError as E;
        let n = self.states.len();
        if n == 0 {
            return Err(E::NoStates);
        }
        if self.initial >= n {
            return Err(E::NoInitial(self.initial, n));
        }
        for (i, s) in self.states.iter().enumerate() {
            if self.states[..i].iter().any(|o| o.name == s.name) {
                return Err(E::Duplicate {
                    what: "state",
                    name: s.name.clone(),
                });
            }
        }
        for (i, p) in self.params.iter().enumerate() {
            if self.params[..i].iter().any(|o| o.name == p.name) {
                return Err(E::Duplicate {
                    what: "parameter",
                    name: p.name.clone(),
                });
            }
            if !p.default.is_finite() {
                return Err(E::BadNumber {
                    place: format!("parameter '{}'", p.name),
                    what: "its default",
                    value: p.default,
                    sign: "",
                });
            }
        }
        let kind_of = |place: &str, param: usize| {
            self.params
                .get(param)
                .map(|p| (p.kind, p.name.clone()))
                .ok_or_else(|| E::UndeclaredParam {
                    place: place.to_owned(),
                    param,
                })
        };
        for s in &self.states {
            let place = format!("state '{}'", s.name);
            for clip in s.motion.clips() {
                if clip >= clips {
                    return Err(E::UnknownClip {
                        state: s.name.clone(),
                        clip,
                        clips,
                    });
                }
            }
            for l in &s.layers {
                if l.playback.clip >= clips {
                    return Err(E::UnknownClip {
                        state: s.name.clone(),
                        clip: l.playback.clip,
                        clips,
                    });
                }
            }
            if !matches!(s.motion, Motion::Clip { .. }) && s.motion.clips().is_empty() {
                return Err(E::EmptySpace(s.name.clone()));
            }
            for p in s.motion.params() {
                let (kind, param) = kind_of(&place, p)?;
                if kind != ParamKind::Number {
                    return Err(E::WrongKind {
                        place,
                        param,
                        kind,
                        wanted: "blend space axis (a number)",
                    });
                }
            }
            let values: Vec<f32> = match &s.motion {
                Motion::Clip { .. } => Vec::new(),
                Motion::Line { points, .. } => points.iter().map(|p| p.1).collect(),
                Motion::Plane { points, .. } => {
                    points.iter().flat_map(|p| [p.1.x, p.1.y]).collect()
                }
            };
            if let Some(&v) = values.iter().find(|v| !v.is_finite()) {
                return Err(E::BadNumber {
                    place,
                    what: "a clip's place in the blend space",
                    value: v,
                    sign: "",
                });
            }
        }
        for (t, tr) in self.transitions.iter().enumerate() {
            let place = self.describe(t);
            for s in tr.from.into_iter().chain([tr.to]) {
                if s >= n {
                    return Err(E::UnknownState {
                        transition: t,
                        state: s,
                        states: n,
                    });
                }
            }
            for c in &tr.conditions {
                let (kind, param) = kind_of(&place, c.param())?;
                let wanted = match c {
                    Condition::Number { value, .. } => {
                        if !value.is_finite() {
                            return Err(E::BadNumber {
                                place,
                                what: "a condition's value",
                                value: *value,
                                sign: "",
                            });
                        }
                        (kind != ParamKind::Number).then_some("number")
                    }
                    Condition::Bool { .. } => (kind != ParamKind::Bool).then_some("boolean"),
                    Condition::Trigger { .. } => (kind != ParamKind::Trigger).then_some("trigger"),
                };
                if let Some(wanted) = wanted {
                    return Err(E::WrongKind {
                        place,
                        param,
                        kind,
                        wanted,
                    });
                }
            }
            for (what, v) in [
                ("its duration", Some(tr.duration)),
                ("its exit time", tr.exit_time),
            ] {
                if let Some(v) = v
                    && !(v.is_finite() && v >= 0.0)
                {
                    return Err(E::BadNumber {
                        place,
                        what,
                        value: v,
                        sign: ", at least 0",
                    });
                }
            }
        }
        // Reachability: any-state transitions lead from every reached state.
        let mut reached = vec![false; n];
        reached[self.initial] = true;
        let mut grew = true;
        while grew {
            grew = false;
            for tr in &self.transitions {
                let open = tr.from.is_none_or(|f| reached[f]);
                if open && !reached[tr.to] {
                    reached[tr.to] = true;
                    grew = true;
                }
            }
        }
        if let Some(s) = reached.iter().position(|r| !r) {
            return Err(E::Unreachable {
                state: self.states[s].name.clone(),
                initial: self.states[self.initial].name.clone(),
            });
        }
        self.check_instant_cycles()
    }

    /// A cycle through instant transitions (an any-state one leaves every state) would
    /// switch state every tick for as long as its conditions hold.
    fn check_instant_cycles(&self) -> Result<(), StateMachineError> {
        let n = self.states.len();
        let edges = |s: usize| {
            self.transitions
                .iter()
                .filter(move |t| t.instant() && t.from.is_none_or(|f| f == s))
                .filter(move |t| t.from.is_some() || t.to != s || t.reenter)
                .map(|t| t.to)
        };
        // Depth-first search with colours: 1 on the path, 2 done.
        let mut colour = vec![0u8; n];
        let mut path = Vec::new();
        fn visit(
            s: usize,
            colour: &mut [u8],
            path: &mut Vec<usize>,
            edges: &dyn Fn(usize) -> Vec<usize>,
        ) -> Option<Vec<usize>> {
            colour[s] = 1;
            path.push(s);
            for t in edges(s) {
                if colour[t] == 1 {
                    let at = path.iter().position(|&p| p == t).unwrap_or(0);
                    let mut cycle = path[at..].to_vec();
                    cycle.push(t);
                    return Some(cycle);
                }
                if colour[t] == 0
                    && let Some(c) = visit(t, colour, path, edges)
                {
                    return Some(c);
                }
            }
            path.pop();
            colour[s] = 2;
            None
        }
        let edges = |s: usize| edges(s).collect::<Vec<_>>();
        for s in 0..n {
            if colour[s] == 0
                && let Some(c) = visit(s, &mut colour, &mut path, &edges)
            {
                let names: Vec<&str> = c.iter().map(|&i| self.states[i].name.as_str()).collect();
                return Err(StateMachineError::InstantCycle(names.join(" -> ")));
            }
        }
        Ok(())
    }
}

/// A transition that fired.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fired {
    /// Its index in the definition.
    pub transition: usize,
    /// The state left.
    pub from: usize,
    /// The state entered.
    pub to: usize,
}

/// A transition in progress.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InProgress {
    /// Its index in the definition.
    pub transition: usize,
    /// Seconds since it fired.
    pub elapsed: f32,
}

/// One character's run of a [`MachineDef`].
#[derive(Debug, Clone, PartialEq)]
pub struct Machine {
    /// The definition.
    pub def: Arc<MachineDef>,
    /// One value per parameter (a boolean or a set trigger is 1).
    values: Vec<f32>,
    /// Whether any trigger is set (most evaluations have nothing to clear).
    armed: bool,
    current: usize,
    state_time: f32,
    transition: Option<InProgress>,
    fired: Option<Fired>,
    entered: bool,
}

impl Machine {
    /// A run of `def` (validate it first) in its initial state, parameters at their
    /// defaults; the first [`update`](Self::update) starts the initial state playing.
    pub fn new(def: Arc<MachineDef>) -> Self {
        let values = def
            .params
            .iter()
            .map(|p| {
                if p.kind == ParamKind::Trigger {
                    0.0
                } else {
                    p.default
                }
            })
            .collect();
        let current = def.initial;
        Self {
            def,
            values,
            armed: false,
            current,
            state_time: 0.0,
            transition: None,
            fired: None,
            entered: false,
        }
    }

    /// The current state.
    pub fn current(&self) -> usize {
        self.current
    }

    /// The current state's name.
    pub fn current_name(&self) -> &str {
        self.def
            .states
            .get(self.current)
            .map_or("", |s| s.name.as_str())
    }

    /// Seconds in the current state.
    pub fn state_time(&self) -> f32 {
        self.state_time
    }

    /// The transition in progress.
    pub fn transition(&self) -> Option<InProgress> {
        self.transition
    }

    /// The transition the last update fired.
    pub fn fired(&self) -> Option<Fired> {
        self.fired
    }

    /// A parameter's value (a boolean is 0 or 1, a trigger 1 while set).
    pub fn value(&self, param: usize) -> Option<f32> {
        self.values.get(param).copied()
    }

    /// Sets a number or boolean parameter by name (a boolean: 0 is false, anything
    /// else true; a trigger: anything but 0 sets it). Unknown names and values that are
    /// not finite are refused.
    pub fn set(&mut self, name: &str, value: f32) -> Result<(), ParamError> {
        let i = self.def.param(name).ok_or_else(|| ParamError::Unknown {
            name: name.to_owned(),
            known: self.def.params.iter().map(|p| p.name.clone()).collect(),
        })?;
        self.set_index(i, value)
    }

    /// [`set`](Self::set) by index.
    pub fn set_index(&mut self, param: usize, value: f32) -> Result<(), ParamError> {
        let Some(p) = self.def.params.get(param) else {
            return Err(ParamError::Unknown {
                name: format!("#{param}"),
                known: self.def.params.iter().map(|p| p.name.clone()).collect(),
            });
        };
        if !value.is_finite() {
            return Err(ParamError::NotFinite {
                name: p.name.clone(),
                value,
            });
        }
        match p.kind {
            ParamKind::Number => self.values[param] = value,
            ParamKind::Bool => self.values[param] = f32::from(u8::from(value != 0.0)),
            ParamKind::Trigger => {
                self.values[param] = f32::from(u8::from(value != 0.0));
                self.armed |= value != 0.0;
            }
        }
        Ok(())
    }

    /// Sets trigger `name` (or any parameter to 1).
    pub fn trigger(&mut self, name: &str) -> Result<(), ParamError> {
        self.set(name, 1.0)
    }

    fn holds(&self, c: &Condition) -> bool {
        match *c {
            Condition::Number { param, op, value } => {
                self.values.get(param).is_some_and(|&v| op.holds(v, value))
            }
            Condition::Bool { param, value } => {
                self.values.get(param).is_some_and(|&v| (v != 0.0) == value)
            }
            Condition::Trigger { param } => self.values.get(param).is_some_and(|&v| v != 0.0),
        }
    }

    /// The current state's normalised time: its seconds over its clip's length, or a
    /// blend space's phase (not wrapped).
    pub fn normalized_time(&self, player: &AnimationPlayer, clips: &[Arc<Clip>]) -> f32 {
        match self.def.states.get(self.current).map(|s| &s.motion) {
            Some(Motion::Clip { clip, .. }) => {
                let d = clips.get(*clip).map_or(0.0, |c| c.duration());
                if d > 0.0 {
                    self.state_time / d
                } else {
                    f32::INFINITY
                }
            }
            Some(_) => player.blend_phase().unwrap_or(0.0),
            None => 0.0,
        }
    }

    /// One evaluation (see the module's order), after `player` advanced by `dt`
    /// (crossing `crossed`): may switch `player` to another state. `clips` and `rest`
    /// are the character's (an inertialization samples them).
    pub fn update(
        &mut self,
        player: &mut AnimationPlayer,
        dt: f32,
        crossed: &[Crossing],
        clips: &[Arc<Clip>],
        rest: &[Transform],
    ) -> Result<Option<Fired>, AnimationError> {
        self.fired = None;
        let first = !self.entered;
        if first {
            // The first evaluation starts the initial state, then looks for a way out.
            self.entered = true;
            let state = self.current;
            self.enter(player, state, None, clips, rest)?;
        }
        let speed = if player.speed.is_finite() {
            player.speed
        } else {
            0.0
        };
        let step = if first || !dt.is_finite() || player.paused {
            0.0
        } else {
            (dt * speed).abs()
        };
        self.state_time += step;
        if let Some(t) = &mut self.transition {
            t.elapsed += step;
            let d = self
                .def
                .transitions
                .get(t.transition)
                .map_or(0.0, |t| t.duration);
            if t.elapsed >= d {
                self.transition = None;
            }
        }
        self.read_space_params(player);
        // Taken once, and only if a transition waits for it.
        let mut normalized = None;
        // Borrowed, not cloned: a thousand characters sharing one definition would
        // otherwise contend on its reference count every tick.
        let def = &*self.def;
        let mut best: Option<usize> = None;
        for (i, tr) in def.transitions.iter().enumerate() {
            let from_here = match tr.from {
                Some(f) => f == self.current,
                None => tr.to != self.current || tr.reenter,
            };
            if !from_here
                || best.is_some_and(|b| def.transitions[b].priority >= tr.priority)
                || tr.exit_time.is_some_and(|e| {
                    *normalized.get_or_insert_with(|| self.normalized_time(player, clips)) < e
                })
                || tr
                    .event
                    .as_ref()
                    .is_some_and(|e| !crossed.iter().any(|c| &c.name == e))
                || !tr.conditions.iter().all(|c| self.holds(c))
            {
                continue;
            }
            best = Some(i);
        }
        let to = best.map(|b| def.transitions[b].to);
        // The fired transition's triggers are consumed, and every other trigger lapses.
        if self.armed {
            self.armed = false;
            for (v, p) in self.values.iter_mut().zip(&self.def.params) {
                if p.kind == ParamKind::Trigger {
                    *v = 0.0;
                }
            }
        }
        let (Some(b), Some(to)) = (best, to) else {
            return Ok(None);
        };
        let fired = Fired {
            transition: b,
            from: self.current,
            to,
        };
        self.enter(player, to, Some(b), clips, rest)?;
        self.fired = Some(fired);
        Ok(Some(fired))
    }

    fn read_space_params(&self, player: &mut AnimationPlayer) {
        let value = |p: usize| self.values.get(p).copied().unwrap_or(0.0);
        match self.def.states.get(self.current).map(|s| &s.motion) {
            Some(Motion::Line { param, .. }) => player.set_blend_parameter(value(*param)),
            Some(Motion::Plane { params, .. }) => {
                player.set_blend_parameter_2d(Vec2::new(value(params[0]), value(params[1])));
            }
            _ => {}
        }
    }

    /// Starts `state` on `player` by `transition` (none: at once).
    fn enter(
        &mut self,
        player: &mut AnimationPlayer,
        state: usize,
        transition: Option<usize>,
        clips: &[Arc<Clip>],
        rest: &[Transform],
    ) -> Result<(), AnimationError> {
        let def = Arc::clone(&self.def);
        let Some(s) = def.states.get(state) else {
            return Ok(());
        };
        let tr = transition.and_then(|t| def.transitions.get(t));
        let (kind, seconds) = tr.map_or((TransitionKind::Inertial, 0.0), |t| (t.kind, t.duration));
        let value = |p: usize| self.values.get(p).copied().unwrap_or(0.0);
        let plane = |params: &[usize; 2]| Vec2::new(value(params[0]), value(params[1]));
        let play = |p: &mut AnimationPlayer| {
            match &s.motion {
                Motion::Clip { clip, mode } => p.play(*clip, *mode),
                Motion::Line { param, points } => p.play_blend_space(points, value(*param)),
                Motion::Plane { params, points } => p.play_blend_space_2d(points, plane(params)),
            }
            p.layers.clone_from(&s.layers);
        };
        // A clip cannot fade into itself from its start: re-entering a clip state by a
        // cross-fade inertializes instead.
        let reenters_clip = state == self.current && matches!(s.motion, Motion::Clip { .. });
        let kind = match kind {
            TransitionKind::Fade(_) if reenters_clip => TransitionKind::Inertial,
            k => k,
        };
        match kind {
            TransitionKind::Fade(curve) if seconds > 0.0 => {
                match &s.motion {
                    Motion::Clip { clip, mode } => player.cross_fade(*clip, *mode, seconds, curve),
                    Motion::Line { param, points } => player.cross_fade_blend_space(
                        BlendPoints::Line(points),
                        Vec2::new(value(*param), 0.0),
                        seconds,
                        curve,
                    ),
                    Motion::Plane { params, points } => player.cross_fade_blend_space(
                        BlendPoints::Plane(points),
                        plane(params),
                        seconds,
                        curve,
                    ),
                }
                player.layers.clone_from(&s.layers);
            }
            TransitionKind::Inertial if seconds > 0.0 => {
                player.inertialize_with(seconds, clips, rest, play)?;
            }
            _ => play(player),
        }
        self.current = state;
        self.state_time = 0.0;
        self.transition = transition
            .filter(|_| seconds > 0.0)
            .map(|transition| InProgress {
                transition,
                elapsed: 0.0,
            });
        Ok(())
    }
}

/// A parameter's values over time: keys `(seconds, value)` in ascending time, linear
/// between them and held past the ends.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamKeys {
    /// The parameter.
    pub name: String,
    /// `(seconds, value)`, ascending in time.
    pub keys: Vec<(f32, f32)>,
}

impl ParamKeys {
    /// The value at `t` seconds (0 without keys).
    pub fn at(&self, t: f32) -> f32 {
        let k = &self.keys;
        let Some(first) = k.first() else {
            return 0.0;
        };
        let i = k.partition_point(|&(kt, _)| kt <= t);
        if i == 0 {
            return first.1;
        }
        if i == k.len() {
            return k[i - 1].1;
        }
        let ((t0, v0), (t1, v1)) = (k[i - 1], k[i]);
        if t1 > t0 {
            v0 + (v1 - v0) * ((t - t0) / (t1 - t0))
        } else {
            v1
        }
    }
}

/// What drives a machine's parameters by time alone (a headless run's `--param` and
/// `--trigger`): values by keys, triggers at times.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ParamScript {
    /// Parameters set from keys every evaluation.
    pub values: Vec<ParamKeys>,
    /// `(trigger, seconds)`: set by the first evaluation at or past that time.
    pub triggers: Vec<(String, f32)>,
}

impl Machine {
    /// Applies `script` for an evaluation at `now` seconds whose last one was at `before`
    /// (`None` for the first): every keyed parameter takes its value at `now`, and the
    /// triggers timed in `(before, now]` (from the start for the first) are set.
    pub fn apply_script(
        &mut self,
        script: &ParamScript,
        before: Option<f64>,
        now: f64,
    ) -> Result<(), ParamError> {
        for k in &script.values {
            self.set(&k.name, k.at(now as f32))?;
        }
        for (name, t) in &script.triggers {
            let t = f64::from(*t);
            if before.is_none_or(|b| t > b) && t <= now {
                self.trigger(name)?;
            }
        }
        Ok(())
    }
}

/// A parameter that cannot be set.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// No parameter has that name.
    #[error("no parameter '{name}' (the state machine has: {})", known.join(", "))]
    Unknown {
        /// The name asked for.
        name: String,
        /// The names there are.
        known: Vec<String>,
    },
    /// The value is NaN or infinite.
    #[error("parameter '{name}' cannot be {value}")]
    NotFinite {
        /// The parameter.
        name: String,
        /// The value.
        value: f32,
    },
}
