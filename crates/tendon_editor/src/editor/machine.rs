//! The state machine's controls of a character: its current state and the transition
//! in progress, a slider per number parameter, a checkbox per boolean, a button per
//! trigger (what `--param` and `--trigger` do headless, by hand); and driving it from
//! the keyboard ([`Editor::drive`]: a small game).

use egui::Ui;
use glam::{Quat, Vec3};
use tendon_core::animation::{Condition, MachineDef, Motion, ParamKind};
use tendon_ecs::bevy_ecs::prelude::*;
use tendon_ecs::bevy_transform::components::Transform;
use tendon_ecs::{Animator, Character, StateMachine};

use super::state::Editor;

/// A number parameter's slider range: what its conditions and blend spaces mention,
/// widened by one either side (0 to 1 when nothing does).
fn range(def: &MachineDef, param: usize) -> (f32, f32) {
    let mut seen: Vec<f32> = Vec::new();
    for t in &def.transitions {
        for c in &t.conditions {
            if let Condition::Number {
                param: p, value, ..
            } = *c
                && p == param
            {
                seen.push(value);
            }
        }
    }
    for s in &def.states {
        match &s.motion {
            Motion::Line { param: p, points } if *p == param => {
                seen.extend(points.iter().map(|q| q.1));
            }
            Motion::Plane { params, points } => {
                for (axis, p) in params.iter().enumerate() {
                    if *p == param {
                        seen.extend(points.iter().map(|q| q.1[axis]));
                    }
                }
            }
            _ => {}
        }
    }
    seen.push(def.params[param].default);
    let lo = seen.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = seen.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    if lo < hi {
        (lo.min(0.0) - 1.0, hi + 1.0)
    } else {
        (0.0, 1.0)
    }
}

impl Editor {
    /// The machine's state, and its parameters to set by hand.
    pub(super) fn machine_ui(&mut self, ui: &mut Ui, world: &mut World, e: Entity) {
        let Some(mut sm) = world.get_mut::<StateMachine>(e) else {
            return;
        };
        let def = sm.machine.def.clone();
        let transition = sm.machine.transition().map(|t| {
            let (to, d) = def.transitions.get(t.transition).map_or(("?", 0.0), |tr| {
                (def.states[tr.to].name.as_str(), tr.duration)
            });
            format!(" · into `{to}` {:.2} / {d:.2} s", t.elapsed)
        });
        ui.label(format!(
            "state `{}` for {:.2} s{}",
            sm.state(),
            sm.machine.state_time(),
            transition.unwrap_or_default()
        ));
        for (i, p) in def.params.iter().enumerate() {
            let value = sm.machine.value(i).unwrap_or(0.0);
            match p.kind {
                ParamKind::Number => {
                    let (lo, hi) = range(&def, i);
                    let mut v = value;
                    if ui
                        .add(egui::Slider::new(&mut v, lo..=hi).text(p.name.as_str()))
                        .changed()
                    {
                        let _ = sm.machine.set_index(i, v);
                    }
                }
                ParamKind::Bool => {
                    let mut on = value != 0.0;
                    if ui.checkbox(&mut on, p.name.as_str()).changed() {
                        let _ = sm.machine.set_index(i, f32::from(u8::from(on)));
                    }
                }
                ParamKind::Trigger => {
                    if ui.button(p.name.as_str()).clicked() {
                        let _ = sm.machine.set_index(i, 1.0);
                    }
                }
            }
        }
    }
}

/// The keys held (or pressed) this frame for [`Editor::drive`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DriveKeys {
    /// W or up: faster.
    pub forward: bool,
    /// S or down: slower, to a stop.
    pub back: bool,
    /// A or left: turn left.
    pub left: bool,
    /// D or right: turn right.
    pub right: bool,
    /// Space (pressed this frame): the machine's first trigger.
    pub action: bool,
}

/// How fast a driven character turns, radians a second.
pub const DRIVE_TURN: f32 = 2.0;

impl Editor {
    /// Drives character `e`'s state machine from the keyboard for a frame of `dt`
    /// seconds: forward eases its speed parameter (the first number parameter named
    /// `speed`, else the first number parameter) up to the largest value its machine
    /// mentions, back and letting go ease it down to 0 (over a second from one to the
    /// other; not a parameter a [`ParamScript`](tendon_core::animation::ParamScript)
    /// keys); left and right turn the character; the action fires its first trigger.
    /// While its state blends on the speed (a locomotion state) a character whose clips
    /// carry no root motion is moved forward by it, half its height a second per unit
    /// of speed (game code's job in a game; here so the keys go somewhere). The camera
    /// follows it. Returns whether `e` has a machine.
    pub fn drive(&mut self, world: &mut World, e: Entity, keys: DriveKeys, dt: f32) -> bool {
        let Some(def) = world.get::<StateMachine>(e).map(|m| m.machine.def.clone()) else {
            return false;
        };
        let scripted: Vec<String> = world
            .get::<StateMachine>(e)
            .map(|m| m.script.values.iter().map(|k| k.name.clone()).collect())
            .unwrap_or_default();
        // A parameter `--param` keys stays the script's.
        let speed = def
            .params
            .iter()
            .position(|p| p.kind == ParamKind::Number && p.name == "speed")
            .or_else(|| def.params.iter().position(|p| p.kind == ParamKind::Number))
            .filter(|&i| !scripted.contains(&def.params[i].name));
        let trigger = def.params.iter().position(|p| p.kind == ParamKind::Trigger);
        let dt = if dt.is_finite() {
            dt.clamp(0.0, 0.25)
        } else {
            0.0
        };
        let mut now = 0.0;
        if let Some(mut sm) = world.get_mut::<StateMachine>(e) {
            if let Some(i) = speed {
                let (lo, hi) = range(&def, i);
                let top = (hi - 1.0).max(lo + 1.0);
                let v = sm.machine.value(i).unwrap_or(0.0);
                let goal = if keys.forward && !keys.back { top } else { 0.0 };
                let rate = top.abs().max(1.0) * dt;
                now = v + (goal - v).clamp(-rate, rate);
                let _ = sm.machine.set_index(i, now);
            }
            if keys.action
                && let Some(i) = trigger
            {
                let _ = sm.machine.set_index(i, 1.0);
            }
        }
        // It walks while its state blends on the speed (a locomotion state), unless its
        // clips move it by root motion.
        let walking = world.get::<StateMachine>(e).is_some_and(|m| {
            let motion = &m.machine.def.states[m.machine.current()].motion;
            matches!(motion, Motion::Line { param, .. } if Some(*param) == speed)
                || matches!(motion, Motion::Plane { params, .. } if params.iter().any(|p| Some(*p) == speed))
        });
        let rooted = world
            .get::<Animator>(e)
            .is_some_and(|a| a.0.root_motion.is_some());
        let height = world
            .get::<Character>(e)
            .map_or(1.0, |c| c.0.rig.rest_height());
        if let Some(mut t) = world.get_mut::<Transform>(e) {
            let turn = f32::from(u8::from(keys.left)) - f32::from(u8::from(keys.right));
            let rotation = (t.rotation * Quat::from_rotation_y(turn * DRIVE_TURN * dt)).normalize();
            t.rotation = rotation;
            if walking && !rooted {
                t.translation += rotation * Vec3::Z * (now * 0.5 * height * dt);
            }
        }
        if self.player.follow != Some(e) {
            self.player.follow = Some(e);
            self.player.followed_at = None;
        }
        true
    }
}
