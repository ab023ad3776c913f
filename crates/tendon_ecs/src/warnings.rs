//! Problems the systems meet in the world's data (a track on a missing entity, a skin
//! naming a joint its rig lacks): logged once per entity, and skipped.

use std::collections::HashSet;

use bevy_ecs::prelude::*;

/// Entities already warned about, so a broken entity logs once, not every tick.
#[derive(Resource, Default)]
pub struct Warnings(HashSet<(Entity, &'static str)>);

impl Warnings {
    /// Logs `what` about `entity` the first time only.
    pub fn once(&mut self, entity: Entity, what: &'static str) {
        if self.0.insert((entity, what)) {
            tracing::warn!("{entity}: {what}; skipped");
        }
    }

    /// How many distinct problems were logged.
    pub fn count(&self) -> usize {
        self.0.len()
    }
}
