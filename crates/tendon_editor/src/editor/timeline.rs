//! The timeline: play, loop, rate and frame, the ruler with the loop range and the
//! playhead, a row of keys per keyed entity, and set, clear and move key.

use egui::Ui;
use tendon_ecs::Clock;
use tendon_ecs::bevy_ecs::prelude::*;
use tendon_ecs::edit::{animation_end, keyed_entities, name_of};

use super::state::Editor;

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

impl Editor {
    /// The timeline's panel.
    pub(super) fn timeline(&mut self, ui: &mut Ui, world: &mut World) {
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
}
