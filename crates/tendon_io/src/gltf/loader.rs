//! What every step of an import shares: the file being loaded (its name for errors,
//! its size for the bounds), its errors, and its checked buffers as the `gltf` readers
//! reach them.

use std::path::PathBuf;

use crate::IoError;

/// The file being loaded.
pub(super) struct Loader {
    pub(super) file: PathBuf,
    /// The file's size: with its buffers', what bounds the elements it may declare
    /// without data.
    pub(super) bytes: usize,
}

impl Loader {
    /// An error at `path` (a JSON path such as `accessors[3]`) of this file.
    pub(super) fn invalid(&self, path: impl Into<String>, message: impl Into<String>) -> IoError {
        IoError::Invalid {
            file: self.file.clone(),
            path: path.into(),
            message: message.into(),
        }
    }
}

/// One buffer's bytes, shared by the buffers that name the same source.
pub(super) type Buffer = std::sync::Arc<Vec<u8>>;

/// How the `gltf` readers reach the checked buffers.
pub(super) fn source<'s>(
    buffers: &'s [Buffer],
) -> impl Fn(gltf::Buffer) -> Option<&'s [u8]> + Copy {
    move |b| buffers.get(b.index()).map(|b| b.as_slice())
}
