//! The player's controls of a character: its clips (a click cross-fades or
//! inertializes), fade time and curve, speed, a 1D blend space, layer weights, root motion and camera follow.

use egui::Ui;
use glam::Vec3;
use tendon_core::animation::{FadeCurve, LayerKind, LoopMode, RootMotion};
use tendon_ecs::bevy_ecs::prelude::*;
use tendon_ecs::{Animator, Character, ClockBlend, FollowClock};

use super::state::Editor;

impl Editor {
    /// Clip list (a click cross-fades to the clip), fade time and curve, speed, a 1D
    /// blend space between two clips, layer weights, root motion and camera follow.
    pub(super) fn player_ui(&mut self, ui: &mut Ui, world: &mut World, e: Entity) {
        let Some(asset) = world.get::<Character>(e).map(|c| c.0.clone()) else {
            return;
        };
        let Some(mut animator) = world.get::<Animator>(e).cloned() else {
            return;
        };
        let before = animator.clone();
        let player = &mut animator.0;
        let c = &mut self.player;
        let name = |i: usize| {
            asset
                .clips
                .get(i)
                .map_or_else(|| format!("clip {i}"), |c| c.name().to_owned())
        };
        let weights: Vec<(usize, f32)> = player.weights().map(|(p, w)| (p.clip, w)).collect();
        ui.label(if c.inertial {
            "Clips (click to switch, inertialized)"
        } else {
            "Clips (click to cross-fade)"
        });
        for (i, clip) in asset.clips.iter().enumerate() {
            let w = weights.iter().find(|x| x.0 == i).map_or(0.0, |x| x.1);
            let label = format!(
                "{} ({:.2} s){}",
                clip.name(),
                clip.duration(),
                if w > 0.0 {
                    format!(" · weight {w:.2}")
                } else {
                    String::new()
                }
            );
            if ui.selectable_label(w > 0.0, label).clicked() {
                if c.inertial {
                    let (clips, rest) = (&asset.clips, &asset.rig.rest);
                    let _ = player.inertialize(i, LoopMode::Loop, 0.0, c.fade_seconds, clips, rest);
                } else {
                    player.cross_fade(i, LoopMode::Loop, c.fade_seconds, c.fade_curve);
                }
            }
        }
        ui.horizontal(|ui| {
            ui.label("fade");
            ui.add(
                egui::DragValue::new(&mut c.fade_seconds)
                    .range(0.0..=10.0)
                    .speed(0.01)
                    .suffix(" s"),
            );
            ui.radio_value(&mut c.fade_curve, FadeCurve::Linear, "linear");
            ui.radio_value(&mut c.fade_curve, FadeCurve::Smoothstep, "smooth");
        });
        ui.horizontal(|ui| {
            ui.label("switch by");
            ui.radio_value(&mut c.inertial, false, "cross-fade");
            ui.radio_value(&mut c.inertial, true, "inertialization");
        });
        ui.horizontal(|ui| {
            ui.checkbox(&mut player.paused, "paused");
            ui.add(
                egui::Slider::new(&mut player.speed, -2.0..=2.0)
                    .text("speed")
                    .fixed_decimals(2),
            );
        });
        if asset.clips.len() >= 2 {
            ui.separator();
            ui.label("Blend space");
            let n = asset.clips.len();
            let (mut a, mut b) = c.blend_clips;
            (a, b) = (a.min(n - 1), b.min(n - 1));
            egui::ComboBox::new("blend from", "at 0")
                .selected_text(name(a))
                .show_ui(ui, |ui| {
                    for i in 0..n {
                        ui.selectable_value(&mut a, i, name(i));
                    }
                });
            egui::ComboBox::new("blend to", "at 1")
                .selected_text(name(b))
                .show_ui(ui, |ui| {
                    for i in 0..n {
                        ui.selectable_value(&mut b, i, name(i));
                    }
                });
            let moved = ui
                .add(egui::Slider::new(&mut c.blend, 0.0..=1.0).text("blend"))
                .changed();
            let in_space = player.blend_phase().is_some();
            if (a, b) != c.blend_clips || (moved && !in_space) || ui.button("Play blend").clicked()
            {
                player.play_blend_space(&[(a, 0.0), (b, 1.0)], c.blend);
            } else if moved {
                player.set_blend_parameter(c.blend);
            }
            c.blend_clips = (a, b);
        }
        if !player.layers.is_empty() {
            ui.separator();
            ui.label("Layers");
            for (i, l) in player.layers.iter_mut().enumerate() {
                let kind = match l.kind {
                    LayerKind::Override => "override",
                    LayerKind::Additive { .. } => "additive",
                };
                ui.add(
                    egui::Slider::new(&mut l.weight, 0.0..=1.0)
                        .text(format!("{i}: {} ({kind})", name(l.playback.clip))),
                );
            }
        }
        ui.separator();
        let mut root = player.root_motion.is_some();
        if ui
            .checkbox(&mut root, "root motion")
            .on_hover_text("The root joint's horizontal motion and turn move the character")
            .changed()
        {
            // The rig's first joint is a root (parents come first).
            player.root_motion = root.then_some(RootMotion {
                joint: 0,
                up: Vec3::Y,
            });
        }
        let mut follow = c.follow == Some(e);
        if ui.checkbox(&mut follow, "camera follows").changed() {
            c.follow = follow.then_some(e);
            c.followed_at = None;
        }
        if animator.0 != before.0 {
            // Picked by hand: the character plays on its own time from now on, not the
            // timeline's (a fade needs time of its own to run).
            world
                .entity_mut(e)
                .remove::<(FollowClock, ClockBlend)>()
                .insert(animator);
        }
    }
}
