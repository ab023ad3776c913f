//! Tendon: real-time character animation on an ECS.
//!
//! The facade over [`core`] (the algorithms as plain data and functions) and [`ecs`]
//! (components, the five chained system sets, the clock, the headless runner and the
//! example scenes, files spawned into a world and baked back out), plus the
//! [`bench`](mod@bench) behind `tendon bench`.

#![warn(missing_docs)]

pub mod bench;

pub use tendon_core as core;
pub use tendon_ecs as ecs;
pub use tendon_ecs::{bake, load};
#[cfg(feature = "render")]
pub use tendon_editor as editor;
pub use tendon_io as io;
#[cfg(feature = "render")]
pub use tendon_render as render;
