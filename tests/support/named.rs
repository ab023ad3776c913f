//! Finding a scene's entities by name, for tests.

use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;

/// The entity named `name` (panics naming it when there is none).
pub fn named(world: &mut World, name: &str) -> Entity {
    world
        .query::<(Entity, &Name)>()
        .iter(world)
        .find(|(_, n)| n.as_str() == name)
        .map(|(e, _)| e)
        .unwrap_or_else(|| panic!("no entity named {name}"))
}
