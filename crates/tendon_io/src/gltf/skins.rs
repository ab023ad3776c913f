//! Skins: their joints, skeleton root and inverse bind matrices (identity where the
//! file gives none), checked to cover every joint and to be finite.

use glam::Mat4;

use gltf::Document;

use super::loader::{Buffer, Loader, source};
use super::model::*;
use crate::IoError;

impl Loader {
    /// Every skin.
    pub(super) fn skins(&self, doc: &Document, buffers: &[Buffer]) -> Result<Vec<Skin>, IoError> {
        let data = source(buffers);
        let mut skins = Vec::new();
        for s in doc.skins() {
            let path = format!("skins[{}]", s.index());
            let joints: Vec<usize> = s.joints().map(|j| j.index()).collect();
            let inverse_bind: Vec<Mat4> = match s.reader(data).read_inverse_bind_matrices() {
                Some(it) => it.map(|m| Mat4::from_cols_array_2d(&m)).collect(),
                None => vec![Mat4::IDENTITY; joints.len()],
            };
            if inverse_bind.len() < joints.len() {
                return Err(self.invalid(
                    format!("{path}.inverseBindMatrices"),
                    format!(
                        "{} matrices for {} joints",
                        inverse_bind.len(),
                        joints.len()
                    ),
                ));
            }
            if inverse_bind.iter().any(|m| !m.is_finite()) {
                return Err(self.invalid(format!("{path}.inverseBindMatrices"), "not finite"));
            }
            skins.push(Skin {
                name: s
                    .name()
                    .map_or_else(|| format!("skin{}", s.index()), str::to_owned),
                inverse_bind: inverse_bind[..joints.len()].to_vec(),
                joints,
                skeleton: s.skeleton().map(|n| n.index()),
            });
        }

        Ok(skins)
    }
}
