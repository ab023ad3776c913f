//! glTF 2.0 import: nodes, meshes (every triangle primitive, morph targets, sparse
//! accessors, normalised integers), skins and animations (every channel and
//! interpolation), evaluated by the rules of the specification.
//!
//! `model` is the data model ([`Asset`] and its parts); an import ([`load`],
//! [`from_slice`]) runs `import`: `validate` checks the file against its bytes and the
//! bounds before anything is built, then `buffers`, `nodes`, `meshes`, `materials`,
//! `skins` and `animations` build their parts (`loader` is what they share).
//! `evaluate` is the reference evaluator ([`Asset::pose`], [`Asset::world`],
//! [`Asset::joint_matrices`], [`Asset::deform`]) that tests check the runtime against;
//! `rig` makes a skin a joint rig with clips ([`SkinRig`]); `append` writes a file back
//! with animations added and nothing else changed ([`with_animations`]).

mod animations;
mod append;
mod buffers;
mod evaluate;
mod import;
mod loader;
mod materials;
mod meshes;
mod model;
mod nodes;
mod retarget;
mod rig;
mod skins;
mod validate;

pub use append::{ChannelPath, NewAnimation, NewChannel, glb_to_embedded_gltf, with_animations};
pub use import::{from_slice, load};
pub use model::*;
pub use retarget::{FileRetarget, RetargetFileError, source_clip};
pub use rig::SkinRig;
