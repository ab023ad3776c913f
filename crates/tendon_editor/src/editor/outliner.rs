//! The outliner: every named entity as a tree, a click selects.

use egui::Ui;
use tendon_ecs::bevy_ecs::hierarchy::ChildOf;
use tendon_ecs::bevy_ecs::name::Name;
use tendon_ecs::bevy_ecs::prelude::*;
use tendon_ecs::bevy_transform::components::Transform;
use tendon_ecs::edit::name_of;
use tendon_ecs::{Emitter, IkHandle, Skeleton, SkinnedMesh, SplineTrack};

use super::state::Editor;

impl Editor {
    /// The outliner's tree.
    pub(super) fn outliner(&mut self, ui: &mut Ui, world: &mut World) {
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
}
