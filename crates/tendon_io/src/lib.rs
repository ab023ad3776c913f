//! Tendon's importers and exporter: glTF 2.0 (`.gltf` with external or embedded buffers, `.glb`)
//! into plain data ([`gltf::Asset`]) that plays with `tendon_core`'s splines and
//! skinning.
//!
//! Importers never panic on bad files: every problem is an [`IoError`] naming the file
//! and the place in it (a JSON path such as `accessors[3]`). URIs that leave the asset's
//! folder are refused, data URIs and buffers are bounded, and no allocation is sized
//! from a count in the file before the bytes behind it have been checked.

#![warn(missing_docs)]

pub mod export;
pub mod gltf;
pub mod js3d;

use std::path::PathBuf;

/// Largest buffer or data URI accepted (bytes).
pub const MAX_BUFFER_BYTES: usize = 1 << 30;

/// Largest element count of an accessor with no buffer view (all zeros, maybe sparse).
pub const MAX_IMPLICIT_ELEMENTS: usize = 1 << 24;

/// Why a file could not be imported.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The file (or a buffer it names) could not be read.
    #[error("{file}: {source}")]
    Read {
        /// The file.
        file: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// Not parseable as the format (truncated, garbage, invalid JSON or GLB).
    #[error("{file}: not a valid {format} file: {message}")]
    Parse {
        /// The file.
        file: PathBuf,
        /// The format expected (`glTF`, `js3d`).
        format: &'static str,
        /// The parser's message.
        message: String,
    },
    /// Parsed, but something in it is wrong.
    #[error("{file}: {path}: {message}")]
    Invalid {
        /// The file.
        file: PathBuf,
        /// Where: a JSON path such as `meshes[0].primitives[1].indices`.
        path: String,
        /// What is wrong.
        message: String,
    },
}
