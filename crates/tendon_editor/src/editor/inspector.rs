//! The inspector: the selection's transform, a skeleton's bone (pose, extent, roll,
//! radius, weights), IK handles and solver, an emitter's parameters, and a character's
//! player controls.

use egui::{Id, Ui};
use glam::{EulerRot, Quat, Vec3};
use tendon_core::particles::EmitterParams;
use tendon_ecs::bevy_ecs::prelude::*;
use tendon_ecs::bevy_transform::components::Transform;
use tendon_ecs::edit::{Edit, Prop, name_of};
use tendon_ecs::{
    Animator, Character, Emitter, FollowClock, IkHandle, IkMethod, IkSolver, Skeleton, SplineTrack,
    TrackValue,
};

use super::state::Editor;

impl Editor {
    /// The inspector's panel for the selection.
    pub(super) fn inspector(&mut self, ui: &mut Ui, world: &mut World) {
        let Some(e) = self.selected.filter(|&e| world.get_entity(e).is_ok()) else {
            ui.label("Select something in the outliner.");
            return;
        };
        ui.heading(name_of(world, e));
        if let Some(&t) = world.get::<Transform>(e) {
            egui::CollapsingHeader::new("Transform")
                .default_open(true)
                .show(ui, |ui| self.transform_ui(ui, world, e, t))
                .header_response
                .on_hover_text("Keyed where animated");
        }
        if world.get::<Skeleton>(e).is_some() {
            egui::CollapsingHeader::new("Skeleton")
                .default_open(true)
                .show(ui, |ui| self.skeleton_ui(ui, world, e));
        }
        if let Some(&h) = world.get::<IkHandle>(e) {
            egui::CollapsingHeader::new("IK handle")
                .default_open(true)
                .show(ui, |ui| {
                    let mut on = h.enabled;
                    let r = ui.checkbox(&mut on, "enabled");
                    if r.changed() {
                        self.set_prop(world, e, Prop::IkEnabled, TrackValue::Flag(on), Some(r.id));
                    }
                    ui.label(format!("bone {} of {}", h.bone, name_of(world, h.skeleton)));
                    ui.label("Drag the handle in the viewport, or edit its translation.");
                });
        }
        if world.get::<tendon_ecs::StateMachine>(e).is_some() {
            egui::CollapsingHeader::new("State machine")
                .default_open(true)
                .show(ui, |ui| self.machine_ui(ui, world, e));
        }
        if world.get::<Animator>(e).is_some() && world.get::<Character>(e).is_some() {
            egui::CollapsingHeader::new("Animation player")
                .default_open(true)
                .show(ui, |ui| self.player_ui(ui, world, e));
        } else if world.get::<Skeleton>(e).is_some() {
            egui::CollapsingHeader::new("Animation player")
                .default_open(false)
                .show(ui, |ui| {
                    ui.label("The bones play their clips by the timeline.");
                    let play = ui
                        .button("Play through the animation player")
                        .on_hover_text("Cross-fade, blend and layer this skeleton's clips");
                    if play.clicked() && tendon_ecs::play_skeleton_clips(world, e).is_some() {
                        world.entity_mut(e).insert(FollowClock);
                    }
                });
        }
        if let Some(params) = world.get::<Emitter>(e).map(|em| *em.system.params()) {
            egui::CollapsingHeader::new("Emitter")
                .default_open(true)
                .show(ui, |ui| self.emitter_ui(ui, world, e, params));
        }
        let tracks: Vec<(Entity, String, usize)> = {
            let mut q = world.query::<(Entity, &SplineTrack)>();
            q.iter(world)
                .filter(|(h, t)| t.entity.unwrap_or(*h) == e)
                .map(|(h, t)| (h, format!("{:?}", t.target), t.channel.key_times().len()))
                .collect()
        };
        if !tracks.is_empty() {
            egui::CollapsingHeader::new("Tracks")
                .default_open(true)
                .show(ui, |ui| {
                    for (_, target, keys) in tracks {
                        ui.label(format!("{target}: {keys} keys"));
                    }
                });
        }
    }

    pub(super) fn vec3_ui(ui: &mut Ui, label: &str, v: &mut Vec3, speed: f32) -> Option<Id> {
        let mut changed = None;
        // The label above three equal fields that share the inspector's width: a row
        // sized by its numbers' digits (a rotation of -180.0000) overflowed the fixed
        // panel and moved it.
        ui.label(label);
        ui.horizontal(|ui| {
            let gap = ui.spacing().item_spacing.x;
            let size = [
                ((ui.available_width() - 2.0 * gap) / 3.0).max(30.0),
                ui.spacing().interact_size.y,
            ];
            for (axis, c) in ["x", "y", "z"].iter().zip([&mut v.x, &mut v.y, &mut v.z]) {
                let r = ui
                    .add_sized(
                        size,
                        egui::DragValue::new(c)
                            .speed(speed)
                            .prefix(format!("{axis} ")),
                    )
                    .on_hover_text(format!("{label} {axis}"));
                if r.changed() {
                    changed = Some(r.id);
                }
            }
        });
        changed
    }

    pub(super) fn transform_ui(&mut self, ui: &mut Ui, world: &mut World, e: Entity, t: Transform) {
        let mut p = t.translation;
        if let Some(id) = Self::vec3_ui(ui, "translation", &mut p, 0.01) {
            self.set_prop(world, e, Prop::Translation, TrackValue::Vector(p), Some(id));
        }
        let (x, y, z) = t.rotation.to_euler(EulerRot::XYZ);
        // `+ 0` shows an identity's -0 as 0.
        let mut deg = Vec3::new(x, y, z) * (180.0 / std::f32::consts::PI) + Vec3::ZERO;
        if let Some(id) = Self::vec3_ui(ui, "rotation (degrees)", &mut deg, 0.5) {
            let r = deg * (std::f32::consts::PI / 180.0);
            let q = Quat::from_euler(EulerRot::XYZ, r.x, r.y, r.z);
            self.set_prop(world, e, Prop::Rotation, TrackValue::Rotation(q), Some(id));
        }
        let mut s = t.scale;
        if let Some(id) = Self::vec3_ui(ui, "scale", &mut s, 0.01) {
            self.set_prop(world, e, Prop::Scale, TrackValue::Vector(s), Some(id));
        }
    }

    pub(super) fn skeleton_ui(&mut self, ui: &mut Ui, world: &mut World, e: Entity) {
        let Some(skeleton) = world.get::<Skeleton>(e).cloned() else {
            return;
        };
        let n = skeleton.rig.bones.len();
        if n == 0 {
            ui.label("no bones");
            return;
        }
        self.bone = self.bone.min(n as u32 - 1);
        let bone_name = |i: usize| {
            skeleton
                .names
                .get(i)
                .cloned()
                .unwrap_or_else(|| format!("bone{i}"))
        };
        egui::ComboBox::from_label("bone")
            .selected_text(bone_name(self.bone as usize))
            .show_ui(ui, |ui| {
                for i in 0..n {
                    ui.selectable_value(&mut self.bone, i as u32, bone_name(i));
                }
            });
        let b = self.bone as usize;
        let bone = skeleton.rig.bones[b];
        ui.label("pose (degrees)");
        for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
            let mut v = bone.pose[k];
            let r = ui.add(egui::Slider::new(&mut v, -180.0..=180.0).text(format!("pose {axis}")));
            if r.changed() {
                let mut pose = bone.pose;
                pose[k] = v;
                self.set_prop(
                    world,
                    e,
                    Prop::BonePose(b as u32),
                    TrackValue::Vector(pose),
                    Some(r.id),
                );
            }
        }
        // Rig edits (not animated): extent, roll, radius.
        let mut rig = bone;
        let mut changed = Self::vec3_ui(ui, "extent", &mut rig.extent, 0.005);
        ui.horizontal(|ui| {
            let r = ui.add(egui::Slider::new(&mut rig.roll, -180.0..=180.0).text("roll"));
            if r.changed() {
                changed = Some(r.id);
            }
        });
        ui.horizontal(|ui| {
            let label = ui.label("radius");
            let r = ui
                .add(
                    egui::DragValue::new(&mut rig.radius)
                        .speed(0.005)
                        .range(0.0..=100.0),
                )
                .labelled_by(label.id);
            if r.changed() {
                changed = Some(r.id);
            }
        });
        if let Some(id) = changed
            && rig.extent.is_finite()
        {
            let before = skeleton.rig.bones.clone();
            let mut after = before.clone();
            after[b] = rig;
            self.history.record(
                world,
                Edit::Bones {
                    entity: e,
                    before,
                    after,
                },
                Some(id.value()),
            );
        }
        if ui.button("Recompute weights").clicked() {
            self.recompute_weights(world, e);
        }
        if let Some(solver) = world.get::<IkSolver>(e).map(|s| s.method) {
            let mut method = solver;
            let lm = IkMethod::LevenbergMarquardt(Default::default());
            let gd = IkMethod::GradientDescent(match solver {
                IkMethod::GradientDescent(n) => n,
                _ => 100,
            });
            egui::ComboBox::from_label("IK solver")
                .selected_text(match solver {
                    IkMethod::LevenbergMarquardt(_) => "Levenberg-Marquardt",
                    IkMethod::GradientDescent(_) => "gradient descent",
                })
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut method, lm, "Levenberg-Marquardt");
                    ui.selectable_value(&mut method, gd, "gradient descent");
                });
            if let IkMethod::GradientDescent(steps) = &mut method {
                ui.add(
                    egui::DragValue::new(steps)
                        .range(1..=10_000)
                        .prefix("steps "),
                );
            }
            if method != solver {
                self.history.record(
                    world,
                    Edit::Solver {
                        entity: e,
                        before: solver,
                        after: method,
                    },
                    None,
                );
            }
        }
    }

    pub(super) fn emitter_ui(
        &mut self,
        ui: &mut Ui,
        world: &mut World,
        e: Entity,
        params: EmitterParams,
    ) {
        let mut p = params;
        let mut changed = None;
        let mut field =
            |ui: &mut Ui, v: &mut f32, label: &str, range: std::ops::RangeInclusive<f32>| {
                let r = ui.add(egui::Slider::new(v, range).text(label));
                if r.changed() {
                    changed = Some(r.id);
                }
            };
        let mut rate = p.rate;
        field(ui, &mut rate, "rate (per second)", 0.0..=5000.0);
        field(ui, &mut p.initial_velocity, "speed", 0.0..=50.0);
        field(ui, &mut p.spread_angle, "spread (degrees)", 0.0..=180.0);
        field(ui, &mut p.lifetime, "lifetime (s)", 0.01..=60.0);
        field(ui, &mut p.radius, "radius", 0.001..=1.0);
        field(ui, &mut p.gravity.y, "gravity y", -50.0..=50.0);
        let Some(id) = changed else {
            return;
        };
        if rate != params.rate {
            self.set_prop(
                world,
                e,
                Prop::EmitterRate,
                TrackValue::Scalar(rate),
                Some(id),
            );
        } else if p.validate().is_ok() {
            self.history.record(
                world,
                Edit::Emitter {
                    entity: e,
                    before: params,
                    after: p,
                },
                Some(id.value()),
            );
        }
    }
}
