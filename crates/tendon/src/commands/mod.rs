//! One module per command: its arguments and what it does.

pub mod bake;
pub mod bench;
pub mod convert;
pub mod info;
#[cfg(feature = "render")]
pub mod play;
#[cfg(feature = "render")]
pub mod render;
pub mod retarget;
pub mod run;
pub mod sample;
pub mod simulate;
