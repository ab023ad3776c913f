//! An import from start to end: the file parsed, its references prechecked (the
//! `gltf` crate's own validation follows some unchecked), its buffers read, every
//! accessor bounded and typed, then the model built part by part.

use std::path::Path;

use gltf::Document;

use super::loader::{Buffer, Loader};
use super::materials::material;
use super::model::Asset;
use super::nodes::Hierarchy;
use super::validate::validation_summary;
use crate::IoError;

/// Loads glTF or GLB bytes. `file` names them in errors; `dir` is where external
/// buffers live (`None` refuses them).
pub fn from_slice(bytes: &[u8], file: &Path, dir: Option<&Path>) -> Result<Asset, IoError> {
    let l = Loader {
        file: file.to_owned(),
        bytes: bytes.len(),
    };
    let parse = |e: gltf::Error| IoError::Parse {
        format: "glTF",
        file: l.file.clone(),
        message: match &e {
            gltf::Error::Validation(problems) => validation_summary(problems),
            _ => e.to_string(),
        },
    };
    let raw = gltf::Gltf::from_slice_without_validation(bytes).map_err(parse)?;
    let root = raw.document.into_json();
    // References the `gltf` crate's validation follows without checking (found by
    // fuzzing): they must be in range before it runs.
    l.precheck(&root)?;
    let document = Document::from_json(root).map_err(parse)?;
    let buffers = l.buffers(&document, raw.blob.as_deref(), dir)?;
    l.check_accessors(&document, &buffers)?;
    l.check_types(&document)?;
    l.asset(&document, &buffers, dir)
}

impl Loader {
    /// The model, from a validated document and its buffers.
    fn asset(
        &self,
        doc: &Document,
        buffers: &[Buffer],
        dir: Option<&Path>,
    ) -> Result<Asset, IoError> {
        let Hierarchy {
            nodes,
            roots,
            order,
        } = self.nodes(doc)?;
        let mut warnings = Vec::new();
        let meshes = self.meshes(doc, buffers, &mut warnings)?;
        let skins = self.skins(doc, buffers)?;
        let clips = self.clips(doc, buffers)?;
        let images = self.images(doc, buffers, dir, &mut warnings);
        let materials = doc
            .materials()
            .map(|m| material(&m, &mut warnings))
            .collect();
        Ok(Asset {
            nodes,
            roots,
            meshes,
            skins,
            clips,
            order,
            materials,
            images,
            warnings,
        })
    }
}

/// Loads a `.gltf` or `.glb` file (external buffers are read from its folder).
pub fn load(path: &Path) -> Result<Asset, IoError> {
    let bytes = std::fs::read(path).map_err(|source| IoError::Read {
        file: path.to_owned(),
        source,
    })?;
    let dir = path.parent().map(Path::to_owned).unwrap_or_default();
    from_slice(&bytes, path, Some(&dir))
}
