//! Problems the systems meet in the world's data (a track on a missing entity, a skin
//! naming a joint its rig lacks), and things a user should know (an emitter at its
//! particle limit): logged once per entity, and kept for whoever shows them
//! ([`Warnings::take_new`]: the viewer prints them).

use std::collections::HashSet;

use bevy_ecs::prelude::*;

/// Entities already warned about, so a broken entity logs once, not every tick.
#[derive(Resource, Default)]
pub struct Warnings {
    seen: HashSet<(Entity, &'static str)>,
    fresh: Vec<(Entity, String)>,
}

impl Warnings {
    /// Logs that `entity` is skipped for `what`, the first time only.
    pub fn once(&mut self, entity: Entity, what: &'static str) {
        self.first(entity, what, "; skipped");
    }

    /// Logs that `entity` is skipped for `what`, with a detail (the error that says
    /// where), the first time `what` is met for it only.
    pub fn once_because(
        &mut self,
        entity: Entity,
        what: &'static str,
        detail: impl std::fmt::Display,
    ) {
        if self.seen.insert((entity, what)) {
            tracing::warn!("{entity}: {what}: {detail}; skipped");
            self.fresh
                .push((entity, format!("{what}: {detail}; skipped")));
        }
    }

    /// Logs `what` about `entity` (nothing is skipped), the first time only.
    pub fn notice(&mut self, entity: Entity, what: &'static str) {
        self.first(entity, what, "");
    }

    fn first(&mut self, entity: Entity, what: &'static str, then: &str) {
        if self.seen.insert((entity, what)) {
            tracing::warn!("{entity}: {what}{then}");
            self.fresh.push((entity, format!("{what}{then}")));
        }
    }

    /// How many distinct problems were logged.
    pub fn count(&self) -> usize {
        self.seen.len()
    }

    /// Whether warnings were logged since the last [`take_new`](Self::take_new).
    pub fn has_new(&self) -> bool {
        !self.fresh.is_empty()
    }

    /// The warnings logged since the last call, in order, with the entity each is about.
    pub fn take_new(&mut self) -> Vec<(Entity, String)> {
        std::mem::take(&mut self.fresh)
    }
}
