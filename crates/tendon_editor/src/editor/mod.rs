//! The egui editor, in the spirit of Scotty3D's animate, rig and simulate modes: a
//! timeline (play, loop, rate, frame, keyframe markers, set/clear/move key), an outliner
//! and an inspector (transforms, bone pose, extent, roll and radius, recomputed weights,
//! IK handles and solver, emitter parameters), with undo and redo for every edit.
//!
//! Edits are [`Edit`](tendon_ecs::edit::Edit)s of the egui-free editing model in [`tendon_ecs::edit`]: the value
//! before and after, applied to the world and kept in a [`History`](tendon_ecs::edit::History). A drag of one widget is one edit. A property that a track animates is
//! keyed at the current time instead of set (its track would overwrite it at the next
//! tick); a bone that only a clip animates gets a new bone track, layered over the clip.
//!
//! Each panel is a file: `toolbar`, `timeline`, `outliner`, `inspector`, `player`
//! (the inspector's controls of a character's player) and `machine` (its state
//! machine's state and parameters); `state` holds the editor's
//! state and the edits they make.

mod inspector;
mod machine;
mod outliner;
mod player;
mod state;
mod timeline;
mod toolbar;

use egui::Ui;
use tendon_ecs::Headless;

pub use machine::{DRIVE_TURN, DriveKeys};
pub use state::{Editor, PlayerControls};

impl Editor {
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
}
