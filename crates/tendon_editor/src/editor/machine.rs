//! The state machine's controls of a character: its current state and the transition
//! in progress, a slider per number parameter, a checkbox per boolean, a button per
//! trigger (what `--param` and `--trigger` do headless, by hand).

use egui::Ui;
use tendon_core::animation::{Condition, MachineDef, Motion, ParamKind};
use tendon_ecs::StateMachine;
use tendon_ecs::bevy_ecs::prelude::*;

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
