//! Tendon's viewer and editor: a winit window that plays a Tendon world in real time
//! and draws it with `tendon_render`, with egui panels around the viewport (the
//! [`editor`]: toolbar, timeline, outliner, inspector and the player's controls) whose
//! every edit can be undone. The renderer itself knows no window and no UI.

#![warn(missing_docs)]

pub mod editor;
pub mod viewer;

pub use editor::{DriveKeys, Editor, PlayerControls};
pub use viewer::{ViewerOptions, run};
