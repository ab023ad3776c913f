//! The editor's state (selection, history, what the viewport shows, the player's
//! controls) and the edits its panels and the viewport make: keys set, cleared and
//! moved, handles dragged, weights recomputed, each recorded for undo.

use egui::Id;
use glam::Vec3;
use tendon_core::animation::FadeCurve;
use tendon_ecs::bevy_ecs::hierarchy::ChildOf;
use tendon_ecs::bevy_ecs::prelude::*;
use tendon_ecs::bevy_transform::components::{GlobalTransform, Transform};
use tendon_ecs::edit::{self, Edit, History, Prop, name_of};
use tendon_ecs::{Clock, Emitter, Headless, IkHandle, RealTime, Skeleton, SplineTrack, TrackValue};
use tendon_render::{GROUND, Overlays, SKY, Style};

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
    /// The file the scene was opened from: Save asks once more (a second click) before
    /// writing over it.
    pub opened: Option<std::path::PathBuf>,
    /// Set by a first Save onto [`opened`](Self::opened): the next Save onto the same
    /// path writes.
    pub confirm_overwrite: Option<std::path::PathBuf>,
    /// The last message (saved, refused edit, …).
    pub status: String,
    /// Frame that "Move key" moves the current keys to.
    pub move_to_frame: f32,
    /// The animation player's controls (clip picks, fades, blend space, camera follow).
    pub player: PlayerControls,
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
    /// A picked clip is switched to by inertialization (only it sampled, the
    /// difference decaying over the fade time) instead of a cross-fade.
    pub inertial: bool,
    /// The blend space's two clips (placed at 0 and 1).
    pub blend_clips: (usize, usize),
    /// The blend space's parameter, 0 (first clip) to 1 (second).
    pub blend: f32,
    /// The character the camera follows (its root motion moves it).
    pub follow: Option<Entity>,
    /// Where the followed character was at the last frame.
    pub(super) followed_at: Option<Vec3>,
}

impl Default for PlayerControls {
    fn default() -> Self {
        Self {
            fade_seconds: 0.3,
            fade_curve: FadeCurve::Smoothstep,
            inertial: false,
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
                overlays: Overlays::ALL,
                ground: Some(GROUND),
                sky_backdrop: Some(SKY),
                ..Style::default()
            },
            playback: RealTime::default(),
            save_path: "edited.glb".into(),
            opened: None,
            confirm_overwrite: None,
            status: String::new(),
            move_to_frame: 0.0,
            player: PlayerControls::default(),
        }
    }
}

impl Editor {
    /// Real-time playback: `real_dt` seconds in fixed ticks ([`Headless::play_real_time`]).
    /// The warnings the systems raise (an emitter at its particle limit, a broken
    /// track) are printed to stderr once each and shown in the status line.
    pub fn step(&mut self, app: &mut Headless, real_dt: f32) {
        app.play_real_time(f64::from(real_dt), &mut self.playback);
        let world = app.world_mut();
        // Read first: taking them is a write, which every frame need not make.
        if !world
            .get_resource::<tendon_ecs::Warnings>()
            .is_some_and(|w| w.has_new())
        {
            return;
        }
        let fresh = world.resource_mut::<tendon_ecs::Warnings>().take_new();
        for (e, what) in fresh {
            let line = format!("{}: {what}", name_of(world, e));
            eprintln!("warning: {line}");
            self.status = line;
        }
    }

    /// Sets `prop` of `e` to `value` through [`edit::prop_edit`] and records it.
    pub(super) fn set_prop(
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
    pub(super) fn key_edit(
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
    pub(super) fn selection_props(&self, world: &World) -> Vec<(Entity, Prop)> {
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
    pub(super) fn edit_selection_tracks(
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
