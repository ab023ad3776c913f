//! The toolbar: undo and redo, the overlays and GPU skinning, Save, the status line.

use egui::Ui;
use tendon_ecs::Headless;
use tendon_ecs::edit::animation_end;

use super::state::Editor;

impl Editor {
    /// The toolbar's row.
    pub(super) fn toolbar(&mut self, ui: &mut Ui, app: &mut Headless) {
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
                self.save(app);
            }
            ui.separator();
            // A long line ends in an ellipsis within the toolbar; hovering shows it whole.
            ui.add(egui::Label::new(&self.status).truncate());
        });
    }

    /// Save: the scene baked into `save_path`; onto the file it was opened from only
    /// when asked twice in a row. The status line says what happened (an error names
    /// the path and what went wrong; the edits stay).
    pub fn save(&mut self, app: &mut Headless) {
        let path = std::path::PathBuf::from(&self.save_path);
        let onto_opened = self
            .opened
            .as_deref()
            .is_some_and(|o| tendon_io::files::same_file(o, &path));
        if onto_opened && self.confirm_overwrite.as_deref() != Some(path.as_path()) {
            self.status = format!(
                "{} is the file this scene was opened from: press Save again to write over it",
                path.display()
            );
            self.confirm_overwrite = Some(path);
            return;
        }
        self.confirm_overwrite = None;
        let end = animation_end(app.world_mut());
        let fps = app.clock().frame_rate;
        self.status = match tendon_ecs::bake::save_glb(app, &path, end, fps) {
            Ok(saved) => saved.to_string(),
            Err(e) => format!("not saved: {e}"),
        };
    }
}
