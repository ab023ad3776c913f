//! State machines on characters: a [`StateMachine`] beside a character's `Animator`
//! decides what it plays (tendon_core's [`Machine`]: states, parameters, transitions;
//! its evaluation order is documented there). The Animate set evaluates it right
//! after the animator advances, so a transition fires the tick its condition holds and
//! shows in that tick's pose; each switch is a [`StateChanged`] message.
//!
//! Game code sets parameters on the component ([`StateMachine::set`],
//! [`StateMachine::trigger`]); a headless run drives them by time with a
//! [`ParamScript`] (the program's `--param` and `--trigger`).

use std::sync::Arc;

use bevy_ecs::prelude::*;
use tendon_core::animation::{
    AnimationPlayer, Clip, Crossing, Machine, MachineDef, ParamError, ParamScript,
};
use tendon_core::skeleton::Transform as Local;

/// A character's state machine and what drives its parameters.
#[derive(Component, Debug, Clone)]
pub struct StateMachine {
    /// The run: parameters, current state, transition in progress.
    pub machine: Machine,
    /// Parameters by clock time (empty unless a headless run keys them).
    pub script: ParamScript,
    last: Option<f64>,
}

impl StateMachine {
    /// A machine of `def` (validated against the character's clips) in its initial
    /// state.
    pub fn new(def: Arc<MachineDef>) -> Self {
        Self {
            machine: Machine::new(def),
            script: ParamScript::default(),
            last: None,
        }
    }

    /// With parameters driven by `script`.
    pub fn with_script(mut self, script: ParamScript) -> Self {
        self.script = script;
        self
    }

    /// Sets a number or boolean parameter (see [`Machine::set`]).
    pub fn set(&mut self, name: &str, value: f32) -> Result<(), ParamError> {
        self.machine.set(name, value)
    }

    /// Sets a trigger for the next evaluation.
    pub fn trigger(&mut self, name: &str) -> Result<(), ParamError> {
        self.machine.trigger(name)
    }

    /// The current state's name.
    pub fn state(&self) -> &str {
        self.machine.current_name()
    }

    /// One evaluation after `player` advanced by `dt` (crossing `crossed`) at clock
    /// time `elapsed`: the script's values, then the machine. Returns the switch made,
    /// if any.
    pub(crate) fn evaluate(
        &mut self,
        player: &mut AnimationPlayer,
        step: (f32, f64),
        crossed: &[Crossing],
        clips: &[Arc<Clip>],
        rest: &[Local],
    ) -> Result<Option<(usize, usize, usize)>, String> {
        let (dt, elapsed) = step;
        self.machine
            .apply_script(&self.script, self.last, elapsed)
            .map_err(|e| e.to_string())?;
        self.last = Some(elapsed);
        let fired = self
            .machine
            .update(player, dt, crossed, clips, rest)
            .map_err(|e| e.to_string())?;
        Ok(fired.map(|f| (f.transition, f.from, f.to)))
    }
}

/// A character's state machine switched state.
#[derive(Message, Debug, Clone, PartialEq)]
pub struct StateChanged {
    /// The character.
    pub entity: Entity,
    /// The transition's index in its machine.
    pub transition: usize,
    /// The state left.
    pub from: String,
    /// The state entered.
    pub to: String,
    /// Clock seconds (elapsed) of the tick it fired in.
    pub time: f64,
}

impl StateChanged {
    /// The message for transition `transition` of `def` from `from` to `to`.
    pub(crate) fn new(
        entity: Entity,
        def: &MachineDef,
        (transition, from, to): (usize, usize, usize),
        time: f64,
    ) -> Self {
        let name = |s: usize| {
            def.states
                .get(s)
                .map_or_else(String::new, |s| s.name.clone())
        };
        Self {
            entity,
            transition,
            from: name(from),
            to: name(to),
            time,
        }
    }
}

/// Every switch of every state machine, in order, where a world has this resource
/// (what a headless run prints afterwards; messages last two ticks only).
#[derive(Resource, Debug, Clone, Default, PartialEq)]
pub struct StateHistory(pub Vec<StateChanged>);
