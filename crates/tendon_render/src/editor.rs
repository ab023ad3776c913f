//! The egui editor, in the spirit of Scotty3D's animate, rig and simulate modes: a
//! timeline (play, loop, rate, frame, keyframe markers, set/clear/move key), an outliner
//! and an inspector (transforms, bone pose, extent, roll and radius, recomputed weights,
//! IK handles and solver, emitter parameters), with undo and redo for every edit.
//!
//! Edits are [`Edit`]s of the egui-free editing model in [`tendon_ecs::edit`]: the value
//! before and after, applied to the world and kept in a [`History`]. A drag of one widget is one edit. A property that a track animates is
//! keyed at the current time instead of set (its track would overwrite it at the next
//! tick); a bone that only a clip animates gets a new bone track, layered over the clip.

use egui::{Id, Ui};
use glam::{EulerRot, Quat, Vec3};
use tendon_core::animation::{FadeCurve, LayerKind, LoopMode, RootMotion};
use tendon_core::particles::EmitterParams;
use tendon_ecs::bevy_ecs::hierarchy::ChildOf;
use tendon_ecs::bevy_ecs::name::Name;
use tendon_ecs::bevy_ecs::prelude::*;
use tendon_ecs::bevy_transform::components::{GlobalTransform, Transform};
use tendon_ecs::{
    Animator, Character, Clock, ClockBlend, Emitter, FollowClock, Headless, IkHandle, IkMethod,
    IkSolver, RealTime, Skeleton, SkinnedMesh, SplineTrack, TrackValue,
};

use tendon_ecs::edit::{self, Edit, History, Prop, animation_end, keyed_entities, name_of};

use crate::Style;

/// The editor's state: selection, history, what the viewport shows.
pub struct Editor {
    /// The selected entity.
    pub selected: Option<Entity>,
    /// The selected bone of a selected skeleton.
    pub bone: u32,
    /// Undo and redo.
    pub history: History,
    /// What the viewport draws.
    pub style: Style,
    /// Real-time playback's fixed ticks.
    pub playback: RealTime,
    /// Where "Save" writes (a `.glb`: the scene baked over its animation range).
    pub save_path: String,
    /// The last message (saved, refused edit, …).
    pub status: String,
    /// Frame that "Move key" moves the current keys to.
    pub move_to_frame: f32,
    /// The animation player's controls (clip picks, fades, blend space, camera follow).
    pub player: PlayerControls,
}

/// Width of the timeline's name column, so every key row's bar lines up under the
/// ruler.
const NAME_COLUMN: f32 = 110.0;

/// The timeline's ruler, `width` pixels for `0..end` seconds: ticks labelled in
/// seconds with their frame at `fps`, the loop range shaded with a handle at each
/// end (drag to move it), the playhead; a click or drag elsewhere scrubs.
fn ruler(ui: &mut Ui, clock: &mut Clock, end: f32, width: f32, fps: f32) {
    let (rect, response) =
        ui.allocate_exact_size(egui::vec2(width, 28.0), egui::Sense::click_and_drag());
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Slider, true, "timeline ruler"));
    let end = end.max(1e-3);
    let x = |t: f32| rect.left() + rect.width() * (t / end).clamp(0.0, 1.0);
    let time_at = |px: f32| ((px - rect.left()) / rect.width()).clamp(0.0, 1.0) * end;
    let painter = ui.painter_at(rect);
    let visuals = ui.visuals();
    painter.rect_filled(rect, 2.0, visuals.extreme_bg_color);
    if let Some((a, b)) = clock.loop_range {
        let span = egui::Rect::from_x_y_ranges(x(a)..=x(b), rect.y_range());
        painter.rect_filled(span, 0.0, visuals.selection.bg_fill.gamma_multiply(0.35));
        for t in [a, b] {
            let handle = egui::Rect::from_center_size(
                egui::pos2(x(t), rect.center().y),
                egui::vec2(4.0, rect.height()),
            );
            painter.rect_filled(handle, 1.0, visuals.selection.bg_fill);
        }
    }
    // Ticks at least 60 px apart, at 1, 2 or 5 times a power of ten seconds.
    let min_step = 60.0 / rect.width() * end;
    let step = [1.0f32, 2.0, 5.0]
        .iter()
        .flat_map(|m| (-3..4).map(move |p| m * 10f32.powi(p)))
        .filter(|s| *s >= min_step)
        .fold(f32::INFINITY, f32::min)
        .min(end);
    let text = visuals.text_color();
    let font = egui::FontId::proportional(10.0);
    let mut k = 0;
    while k as f32 * step <= end * 1.0001 && k < 1000 {
        let t = k as f32 * step;
        let px = x(t);
        painter.line_segment(
            [
                egui::pos2(px, rect.bottom() - 8.0),
                egui::pos2(px, rect.bottom()),
            ],
            egui::Stroke::new(1.0, text),
        );
        let label = format!("{} s · {}", trim(t), (t * fps).round());
        painter.text(
            egui::pos2(px + 2.0, rect.top() + 1.0),
            egui::Align2::LEFT_TOP,
            label,
            font.clone(),
            text,
        );
        k += 1;
    }
    let now = x(clock.sample_time());
    painter.line_segment(
        [egui::pos2(now, rect.top()), egui::pos2(now, rect.bottom())],
        egui::Stroke::new(2.0, egui::Color32::LIGHT_RED),
    );
    // Dragging starts on a loop handle (within 5 px) or scrubs.
    // Which loop handle a drag holds (0 start, 1 end), kept in egui's memory.
    let held = response.id.with("loop handle");
    if response.drag_started()
        && let (Some(p), Some((a, b))) = (ui.input(|i| i.pointer.press_origin()), clock.loop_range)
    {
        let handle = [(0u8, a), (1, b)]
            .into_iter()
            .find(|(_, t)| (x(*t) - p.x).abs() <= 5.0)
            .map(|(i, _)| i);
        ui.data_mut(|d| d.insert_temp(held, handle));
    }
    let handle: Option<u8> = ui.data(|d| d.get_temp(held)).flatten();
    if let Some(p) = response.interact_pointer_pos()
        && (response.clicked() || response.dragged())
    {
        let t = time_at(p.x);
        match (handle, clock.loop_range) {
            (Some(0), Some((_, b))) if response.dragged() => {
                clock.loop_range = Some((t.min(b - 1.0 / fps).max(0.0), b));
            }
            (Some(1), Some((a, _))) if response.dragged() => {
                clock.loop_range = Some((a, t.max(a + 1.0 / fps).min(end)));
            }
            _ => clock.seek(f64::from((t * fps).round() / fps)),
        }
    }
    if response.drag_stopped() {
        ui.data_mut(|d| d.remove::<Option<u8>>(held));
    }
}

/// `t` seconds as the ruler writes them: no trailing zeros (`0.5`, `2`).
fn trim(t: f32) -> String {
    let s = format!("{t:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_owned()
}

/// The inspector's controls of a character's
/// [`AnimationPlayer`](tendon_core::animation::AnimationPlayer). They drive playback,
/// not the scene: they are not edits and have no undo.
#[derive(Debug, Clone, PartialEq)]
pub struct PlayerControls {
    /// Seconds a picked clip takes to fade in (0 switches at once).
    pub fade_seconds: f32,
    /// The fade's curve.
    pub fade_curve: FadeCurve,
    /// The blend space's two clips (placed at 0 and 1).
    pub blend_clips: (usize, usize),
    /// The blend space's parameter, 0 (first clip) to 1 (second).
    pub blend: f32,
    /// The character the camera follows (its root motion moves it).
    pub follow: Option<Entity>,
    /// Where the followed character was at the last frame.
    followed_at: Option<Vec3>,
}

impl Default for PlayerControls {
    fn default() -> Self {
        Self {
            fade_seconds: 0.3,
            fade_curve: FadeCurve::Smoothstep,
            blend_clips: (0, 1),
            blend: 0.5,
            follow: None,
            followed_at: None,
        }
    }
}

impl Default for Editor {
    fn default() -> Self {
        Self {
            selected: None,
            bone: 0,
            history: History::default(),
            style: Style {
                overlays: crate::Overlays::ALL,
                ground: Some(crate::GROUND),
                sky_backdrop: Some(crate::SKY),
                ..Style::default()
            },
            playback: RealTime::default(),
            save_path: "edited.glb".into(),
            status: String::new(),
            move_to_frame: 0.0,
            player: PlayerControls::default(),
        }
    }
}

impl Editor {
    /// Real-time playback: `real_dt` seconds in fixed ticks ([`Headless::play_real_time`]).
    pub fn step(&mut self, app: &mut Headless, real_dt: f32) {
        app.play_real_time(f64::from(real_dt), &mut self.playback);
    }

    /// Sets `prop` of `e` to `value` through [`edit::prop_edit`] and records it.
    fn set_prop(
        &mut self,
        world: &mut World,
        e: Entity,
        prop: Prop,
        value: TrackValue,
        widget: Option<Id>,
    ) {
        match edit::prop_edit(world, e, prop, value) {
            Ok(Some(edit)) => self.history.record(world, edit, widget.map(|w| w.value())),
            Ok(None) => {}
            Err(err) => self.status = format!("key refused: {err}"),
        }
    }

    /// [`edit::key_edit`], with a refused key shown in the status bar.
    fn key_edit(
        &mut self,
        world: &mut World,
        e: Entity,
        prop: Prop,
        value: TrackValue,
        create: bool,
    ) -> Option<Edit> {
        edit::key_edit(world, e, prop, value, create).unwrap_or_else(|err| {
            self.status = format!("key refused: {err}");
            None
        })
    }

    /// The properties "Set key" keys for the selection.
    fn selection_props(&self, world: &World) -> Vec<(Entity, Prop)> {
        let Some(e) = self.selected else {
            return Vec::new();
        };
        if world.get::<Skeleton>(e).is_some() {
            vec![(e, Prop::BonePose(self.bone))]
        } else if world.get::<IkHandle>(e).is_some() {
            vec![(e, Prop::Translation)]
        } else if world.get::<Emitter>(e).is_some() {
            vec![(e, Prop::EmitterRate)]
        } else if world.get::<Transform>(e).is_some() {
            vec![
                (e, Prop::Translation),
                (e, Prop::Rotation),
                (e, Prop::Scale),
            ]
        } else {
            Vec::new()
        }
    }

    /// Keys the selection's properties at the current time with their current values.
    pub fn set_key(&mut self, world: &mut World) {
        let mut edits = Vec::new();
        for (e, prop) in self.selection_props(world) {
            if let Some(v) = prop.value(world, e)
                && let Some(edit) = self.key_edit(world, e, prop, v, true)
            {
                edits.push(edit);
            }
        }
        if !edits.is_empty() {
            self.history.record(world, Edit::Group(edits), None);
            self.history.close();
        }
    }

    /// Edits of the tracks driving the selection's properties, each changed by `change`
    /// (which returns false to leave a track alone).
    fn edit_selection_tracks(
        &mut self,
        world: &mut World,
        mut change: impl FnMut(&mut SplineTrack, f32) -> bool,
    ) -> usize {
        let clock = world.get_resource::<Clock>().copied().unwrap_or_default();
        let mut edits = Vec::new();
        for (e, prop) in self.selection_props(world) {
            let Some(holder) = edit::driving_track(world, e, prop) else {
                continue;
            };
            let Some(before) = world.get::<SplineTrack>(holder).cloned() else {
                continue;
            };
            let mut after = before.clone();
            let now = after.keys.now(&clock);
            if change(&mut after, now) {
                edits.push(Edit::Track {
                    entity: holder,
                    before: Some(Box::new(before)),
                    after: Some(Box::new(after)),
                });
            }
        }
        let n = edits.len();
        if n > 0 {
            self.history.record(world, Edit::Group(edits), None);
            self.history.close();
        }
        n
    }

    /// Removes the selection's keys at the current time; returns how many tracks lost one.
    pub fn clear_key(&mut self, world: &mut World) -> usize {
        self.edit_selection_tracks(world, |t, now| t.channel.erase_key(now))
    }

    /// Moves the selection's keys at the current time to frame `frame`.
    pub fn move_key(&mut self, world: &mut World, frame: f32) -> usize {
        let rate = world.get_resource::<Clock>().map_or(24.0, |c| c.frame_rate);
        self.edit_selection_tracks(world, |t, now| {
            let to = t.keys.from_seconds(frame / rate.max(1e-6), rate);
            to != now && matches!(t.channel.move_key(now, to), Ok(true))
        })
    }

    /// Draws the editor's panels around the viewport (the space left over) and applies
    /// what the user does to `app`.
    pub fn ui(&mut self, ui: &mut Ui, app: &mut Headless) {
        let world = app.world_mut();
        let (undo, redo) = ui.input_mut(|i| {
            let redo = i.consume_key(
                egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
                egui::Key::Z,
            ) || i.consume_key(egui::Modifiers::COMMAND, egui::Key::Y);
            (i.consume_key(egui::Modifiers::COMMAND, egui::Key::Z), redo)
        });
        if undo {
            self.history.undo(world);
        }
        if redo {
            self.history.redo(world);
        }
        egui::Panel::top("tendon toolbar").show(ui, |ui| self.toolbar(ui, app));
        egui::Panel::bottom("tendon timeline").show(ui, |ui| self.timeline(ui, app.world_mut()));
        // Fixed widths: what is selected never resizes the viewport.
        egui::Panel::left("tendon outliner")
            .exact_size(200.0)
            .resizable(false)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.outliner(ui, app.world_mut()))
            });
        egui::Panel::right("tendon inspector")
            .exact_size(300.0)
            .resizable(false)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.inspector(ui, app.world_mut()))
            });
        // A drag ends with the pointer's release (its last change still merges above).
        if !ui.input(|i| i.pointer.any_down()) && ui.memory(|m| m.focused().is_none()) {
            self.history.close();
        }
    }

    fn toolbar(&mut self, ui: &mut Ui, app: &mut Headless) {
        ui.horizontal(|ui| {
            let world = app.world_mut();
            if ui
                .add_enabled(self.history.undo_len() > 0, egui::Button::new("Undo"))
                .clicked()
            {
                self.history.undo(world);
            }
            if ui
                .add_enabled(self.history.redo_len() > 0, egui::Button::new("Redo"))
                .clicked()
            {
                self.history.redo(world);
            }
            ui.separator();
            let o = &mut self.style.overlays;
            ui.checkbox(&mut o.bones, "Bones");
            ui.checkbox(&mut o.joints, "Joints");
            ui.checkbox(&mut o.ik, "IK handles");
            ui.checkbox(&mut o.paths, "Paths");
            ui.checkbox(&mut o.grid, "Grid");
            if ui
                .checkbox(&mut self.style.gpu_skinning, "GPU skinning")
                .changed()
            {
                // Without the CPU's positions, a CPU-skinned frame would show bind poses.
                app.world_mut().insert_resource(if self.style.gpu_skinning {
                    tendon_ecs::SkinTarget::Gpu
                } else {
                    tendon_ecs::SkinTarget::Cpu
                });
            }
            ui.separator();
            ui.add(egui::TextEdit::singleline(&mut self.save_path).desired_width(140.0))
                .labelled_by(ui.label("path").id);
            if ui.button("Save").clicked() {
                let path = std::path::PathBuf::from(&self.save_path);
                let end = animation_end(app.world_mut());
                let fps = app.clock().frame_rate;
                self.status = match tendon_ecs::bake::save_glb(app, &path, end, fps) {
                    Ok(saved) => saved.to_string(),
                    Err(e) => format!("not saved: {e}"),
                };
            }
            ui.separator();
            ui.label(&self.status);
        });
    }

    fn timeline(&mut self, ui: &mut Ui, world: &mut World) {
        let end = animation_end(world);
        let Some(mut clock) = world.get_resource::<Clock>().copied() else {
            return;
        };
        let before = clock;
        ui.horizontal(|ui| {
            let label = if clock.paused { "Play" } else { "Pause" };
            if ui.button(label).clicked() {
                clock.paused = !clock.paused;
            }
            let mut looping = clock.loop_range.is_some();
            if ui.checkbox(&mut looping, "Loop").changed() {
                clock.loop_range = looping.then_some((0.0, end));
            }
            let rate = ui.label("rate");
            ui.add(
                egui::DragValue::new(&mut clock.speed)
                    .speed(0.01)
                    .range(-4.0..=4.0),
            )
            .labelled_by(rate.id);
            let fps = clock.frame_rate.max(1.0);
            let mut frame = (clock.sample_time() * fps).round();
            // A clock run on past the animation (a walk cycled on) still shows its frame.
            let last = (end * fps).ceil().max(frame);
            let slider = ui.add(
                egui::Slider::new(&mut frame, 0.0..=last)
                    .step_by(1.0)
                    .text("frame"),
            );
            if slider.changed() {
                clock.seek(f64::from(frame / fps));
            }
            ui.label(format!("{:.2} s", clock.time));
        });
        ui.horizontal(|ui| {
            if ui.button("Set key").clicked() {
                self.set_key(world);
            }
            if ui.button("Clear key").clicked() && self.clear_key(world) == 0 {
                self.status = "no key at this time".into();
            }
            if ui.button("Move key").clicked() && self.move_key(world, self.move_to_frame) == 0 {
                self.status = "no key at this time".into();
            }
            let to = ui.label("to frame");
            ui.add(egui::DragValue::new(&mut self.move_to_frame).speed(1.0))
                .labelled_by(to.id);
        });
        // A ruler over the key rows, both spanning the scene's animation: seconds and
        // frames at its ticks, the playhead, the loop range and its handles.
        let rows = keyed_entities(world);
        let bar = (ui.available_width() - NAME_COLUMN - 16.0).max(40.0);
        let fps = clock.frame_rate.max(1.0);
        ui.horizontal(|ui| {
            ui.add_space(NAME_COLUMN + ui.spacing().item_spacing.x);
            ruler(ui, &mut clock, end, bar, fps);
        });
        // One row of keyframe markers per animated object; a click on a marker seeks.
        // Many animated objects (a glTF rig) scroll inside a few rows' height.
        egui::ScrollArea::vertical()
            .max_height(120.0)
            .show(ui, |ui| {
                for (e, keys) in rows {
                    let name = name_of(world, e);
                    ui.horizontal(|ui| {
                        let chosen = self.selected == Some(e);
                        // Long names are cut to the column (the full name on hover).
                        let short: String = if name.chars().count() > 20 {
                            name.chars().take(19).chain(['…']).collect()
                        } else {
                            name.clone()
                        };
                        let label =
                            egui::Button::selectable(chosen, egui::RichText::new(short).small());
                        if ui
                            .add_sized([NAME_COLUMN, 14.0], label)
                            .on_hover_text(&name)
                            .clicked()
                        {
                            self.selected = Some(e);
                        }
                        let (rect, response) =
                            ui.allocate_exact_size(egui::vec2(bar, 12.0), egui::Sense::click());
                        let painter = ui.painter_at(rect);
                        painter.rect_filled(rect, 2.0, ui.visuals().extreme_bg_color);
                        let x = |t: f32| rect.left() + rect.width() * (t / end).clamp(0.0, 1.0);
                        for &k in &keys {
                            painter.circle_filled(
                                egui::pos2(x(k), rect.center().y),
                                3.0,
                                egui::Color32::YELLOW,
                            );
                        }
                        painter.line_segment(
                            [
                                egui::pos2(x(clock.sample_time()), rect.top()),
                                egui::pos2(x(clock.sample_time()), rect.bottom()),
                            ],
                            egui::Stroke::new(1.5, egui::Color32::LIGHT_RED),
                        );
                        if response.clicked()
                            && let Some(p) = response.interact_pointer_pos()
                            && let Some(&k) = keys.iter().min_by(|a, b| {
                                (x(**a) - p.x).abs().total_cmp(&(x(**b) - p.x).abs())
                            })
                            && (x(k) - p.x).abs() < 6.0
                        {
                            clock.seek(f64::from(k));
                        }
                    });
                }
            });
        if clock != before
            && let Some(mut c) = world.get_resource_mut::<Clock>()
        {
            *c = clock;
        }
    }

    fn outliner(&mut self, ui: &mut Ui, world: &mut World) {
        ui.heading("Scene");
        let mut q = world.query::<(Entity, Option<&ChildOf>)>();
        let all: Vec<(Entity, Option<Entity>)> = q
            .iter(world)
            .map(|(e, p)| (e, p.map(|p| p.parent())))
            .collect();
        // Scene objects: entities with a transform or a name (not the world's own
        // entities, such as resources). Track holders that drive another entity are
        // listed under it in the inspector.
        let shown = |e: Entity| {
            let placed = world.get::<Transform>(e).is_some();
            let named = world.get::<Name>(e).is_some();
            let track_only = world
                .get::<SplineTrack>(e)
                .is_some_and(|t| t.entity.is_some_and(|t| t != e))
                && !placed;
            (placed || named) && !track_only
        };
        let mut stack: Vec<(Entity, usize)> = all
            .iter()
            .filter(|(e, p)| p.is_none() && shown(*e))
            .map(|(e, _)| (*e, 0))
            .collect();
        stack.sort_by_key(|(e, _)| std::cmp::Reverse(*e));
        while let Some((e, depth)) = stack.pop() {
            let mut tags = Vec::new();
            if world.get::<Skeleton>(e).is_some() {
                tags.push("skeleton");
            }
            if world.get::<SkinnedMesh>(e).is_some() {
                tags.push("skin");
            }
            if world.get::<tendon_ecs::RigidMesh>(e).is_some() {
                tags.push("mesh");
            }
            if world.get::<IkHandle>(e).is_some() {
                tags.push("IK handle");
            }
            if world.get::<Emitter>(e).is_some() {
                tags.push("emitter");
            }
            let label = if tags.is_empty() {
                name_of(world, e)
            } else {
                format!("{} ({})", name_of(world, e), tags.join(", "))
            };
            ui.horizontal(|ui| {
                ui.add_space(12.0 * depth as f32);
                if ui
                    .selectable_label(self.selected == Some(e), label)
                    .clicked()
                {
                    self.selected = Some(e);
                    self.bone = 0;
                }
            });
            let mut children: Vec<Entity> = all
                .iter()
                .filter(|(c, p)| *p == Some(e) && shown(*c))
                .map(|(c, _)| *c)
                .collect();
            children.sort_by_key(|c| std::cmp::Reverse(*c));
            stack.extend(children.into_iter().map(|c| (c, depth + 1)));
        }
    }

    fn inspector(&mut self, ui: &mut Ui, world: &mut World) {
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

    /// Clip list (a click cross-fades to the clip), fade time and curve, speed, a 1D
    /// blend space between two clips, layer weights, root motion and camera follow.
    fn player_ui(&mut self, ui: &mut Ui, world: &mut World, e: Entity) {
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
        ui.label("Clips (click to cross-fade)");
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
                player.cross_fade(i, LoopMode::Loop, c.fade_seconds, c.fade_curve);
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

    /// How far the character the camera follows moved since the last call (zero at the
    /// first call after it was chosen, and without one).
    pub fn follow_step(&mut self, world: &World) -> Vec3 {
        let c = &mut self.player;
        let Some(now) = c
            .follow
            .and_then(|e| world.get::<GlobalTransform>(e))
            .map(|g| g.translation())
        else {
            c.followed_at = None;
            return Vec3::ZERO;
        };
        let step = c.followed_at.map_or(Vec3::ZERO, |then| now - then);
        c.followed_at = Some(now);
        step
    }

    fn vec3_ui(ui: &mut Ui, label: &str, v: &mut Vec3, speed: f32) -> Option<Id> {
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

    fn transform_ui(&mut self, ui: &mut Ui, world: &mut World, e: Entity, t: Transform) {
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

    fn skeleton_ui(&mut self, ui: &mut Ui, world: &mut World, e: Entity) {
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

    /// [`edit::recompute_weights`] for skeleton `e`, recorded as one edit.
    pub fn recompute_weights(&mut self, world: &mut World, e: Entity) {
        match edit::recompute_weights(world, e) {
            Ok(Some(edit)) => {
                let n = match &edit {
                    Edit::Group(edits) => edits.len(),
                    _ => 1,
                };
                self.history.record(world, edit, None);
                self.history.close();
                self.status = format!("recomputed the weights of {n} mesh(es)");
            }
            Ok(None) => {}
            Err(err) => self.status = format!("weights not recomputed: {err}"),
        }
    }

    fn emitter_ui(&mut self, ui: &mut Ui, world: &mut World, e: Entity, params: EmitterParams) {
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

    /// Moves IK handle `e`'s target to world point `to` (a viewport drag): the handle's
    /// translation, keyed where animated. `widget` merges one drag into one edit.
    pub fn drag_handle(&mut self, world: &mut World, e: Entity, to: Vec3, widget: Id) {
        if !to.is_finite() {
            return;
        }
        let parent = world
            .get::<ChildOf>(e)
            .and_then(|p| {
                world.get::<tendon_ecs::bevy_transform::components::GlobalTransform>(p.parent())
            })
            .map(|g| g.affine())
            .unwrap_or_default();
        let local = parent.inverse().transform_point3(to);
        self.set_prop(
            world,
            e,
            Prop::Translation,
            TrackValue::Vector(local),
            Some(widget),
        );
    }
}
