//! A file's buffers: the GLB chunk, data URIs and files beside it, each checked against
//! its declared length and read once however many buffers name it; external files only
//! from inside the asset's folder.

use std::path::{Component, Path};

use base64::Engine;
use gltf::Document;

use super::loader::{Buffer, Loader};
use crate::IoError;
use crate::MAX_BUFFER_BYTES;

impl Loader {
    /// Every buffer's bytes, checked against its declared length. Buffers with the
    /// same source (the GLB chunk, a URI) share one read of it: a file naming one
    /// 1 GiB file from a thousand buffers reads it once, not into a terabyte.
    pub(super) fn buffers(
        &self,
        doc: &Document,
        blob: Option<&[u8]>,
        dir: Option<&Path>,
    ) -> Result<Vec<Buffer>, IoError> {
        let mut out: Vec<Buffer> = Vec::new();
        let mut read: std::collections::HashMap<Option<&str>, Buffer> = Default::default();
        for b in doc.buffers() {
            let path = format!("buffers[{}]", b.index());
            if b.length() > MAX_BUFFER_BYTES {
                return Err(self.invalid(
                    &path,
                    format!("byteLength {} is over the limit", b.length()),
                ));
            }
            let key = match b.source() {
                gltf::buffer::Source::Bin => None,
                gltf::buffer::Source::Uri(uri) => Some(uri),
            };
            let data = match read.get(&key) {
                Some(data) => data.clone(),
                None => {
                    let data = Buffer::new(match key {
                        None => blob
                            .ok_or_else(|| {
                                self.invalid(&path, "refers to a GLB binary chunk there is none of")
                            })?
                            .to_vec(),
                        Some(uri) => self.uri(uri, dir, &path)?,
                    });
                    read.insert(key, data.clone());
                    data
                }
            };
            if data.len() < b.length() {
                return Err(self.invalid(
                    &path,
                    format!("has {} bytes, byteLength says {}", data.len(), b.length()),
                ));
            }
            out.push(data);
        }
        Ok(out)
    }

    pub(super) fn uri(
        &self,
        uri: &str,
        dir: Option<&Path>,
        path: &str,
    ) -> Result<Vec<u8>, IoError> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let Some((_, payload)) = rest.split_once(";base64,") else {
                return Err(self.invalid(path, "data URI is not base64"));
            };
            if payload.len() / 4 * 3 > MAX_BUFFER_BYTES {
                return Err(self.invalid(path, "data URI is over the size limit"));
            }
            return base64::engine::general_purpose::STANDARD
                .decode(payload.trim_end())
                .map_err(|e| self.invalid(path, format!("bad base64: {e}")));
        }
        let decoded = percent_decode(uri);
        let rel = Path::new(&decoded);
        let escapes = rel.is_absolute()
            || decoded.contains(':')
            || rel
                .components()
                .any(|c| !matches!(c, Component::Normal(_) | Component::CurDir));
        if escapes {
            return Err(self.invalid(path, format!("URI `{uri}` leaves the asset's folder")));
        }
        let Some(dir) = dir else {
            return Err(self.invalid(path, "external buffers are not allowed here"));
        };
        // A file named without a folder (`scene.gltf`) has the empty path as its
        // folder, which names no directory to canonicalise: it is the current one.
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        let full = dir.join(rel);
        // A name that stays inside the folder can still be a link that leaves it: follow
        // links, then check where the file really is.
        let real = |p: &Path| {
            p.canonicalize().map_err(|source| IoError::Read {
                file: p.to_owned(),
                source,
            })
        };
        if !real(&full)?.starts_with(real(dir)?) {
            return Err(self.invalid(
                path,
                format!("URI `{uri}` leaves the asset's folder (through a link)"),
            ));
        }
        let len = std::fs::metadata(&full)
            .map_err(|source| IoError::Read {
                file: full.clone(),
                source,
            })?
            .len();
        if len > MAX_BUFFER_BYTES as u64 {
            return Err(self.invalid(path, format!("`{uri}` is over the size limit")));
        }
        std::fs::read(&full).map_err(|source| IoError::Read { file: full, source })
    }
}

/// `%xx` escapes in a URI decoded (invalid escapes are kept as written).
fn percent_decode(uri: &str) -> String {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%'
            && i + 2 < b.len()
            && let Ok(x) =
                u8::from_str_radix(std::str::from_utf8(&b[i + 1..i + 3]).unwrap_or("zz"), 16)
        {
            out.push(x);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}
