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
pub mod files;
pub mod gltf;
pub mod js3d;
pub mod maps;
pub mod states;

use std::path::PathBuf;

/// Largest buffer or data URI accepted (bytes).
pub const MAX_BUFFER_BYTES: usize = 1 << 30;

/// Decoded RGBA bytes all of a glTF file's images together may take: a PNG of zeros
/// compresses a thousandfold, so the file's size bounds nothing here. An image past it
/// is left out with a warning (its materials use their base colour factor alone),
/// checked from its header before it is decoded.
pub const MAX_IMAGE_BYTES: usize = 1 << 30;

/// Largest element count of an accessor with no buffer view (all zeros, maybe sparse).
pub const MAX_IMPLICIT_ELEMENTS: usize = 1 << 24;

/// Deepest node hierarchy accepted (levels, a root being the first): glTF nodes, js3d
/// transforms and bones. Deeper files are refused at import. Real rigs are tens of
/// levels deep; the limit keeps hierarchy passes that a runtime may do recursively, or
/// ancestor by ancestor (Bevy's transform propagation), within stack and time.
pub const MAX_HIERARCHY_DEPTH: usize = 1024;

/// What is wrong with a parent list.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum HierarchyProblem {
    /// Following parents from this element comes back to it.
    Cycle(usize),
    /// This element lies deeper than [`MAX_HIERARCHY_DEPTH`] (its depth, counting a
    /// root as 1).
    TooDeep(usize, usize),
}

/// The message for an element `depth` levels deep, past [`MAX_HIERARCHY_DEPTH`].
pub(crate) fn too_deep(depth: usize) -> String {
    format!("lies {depth} levels deep, past the limit of {MAX_HIERARCHY_DEPTH} levels")
}

/// Checks `parent` (indices already in range) for cycles and depth in linear time:
/// each element's depth is found once, by walking up only to the first ancestor whose
/// depth is known.
pub(crate) fn check_hierarchy(parent: &[Option<usize>]) -> Result<(), HierarchyProblem> {
    const UNKNOWN: usize = usize::MAX;
    const VISITING: usize = usize::MAX - 1;
    let mut depth = vec![UNKNOWN; parent.len()];
    let mut path = Vec::new();
    for i in 0..parent.len() {
        let mut p = i;
        let mut next = 1;
        while depth[p] == UNKNOWN {
            depth[p] = VISITING;
            path.push(p);
            match parent[p] {
                Some(q) => p = q,
                None => break,
            }
        }
        match depth[p] {
            VISITING if parent[p].is_some() => return Err(HierarchyProblem::Cycle(i)),
            VISITING => {}
            d => next = d + 1,
        }
        for &q in path.iter().rev() {
            if next > MAX_HIERARCHY_DEPTH {
                return Err(HierarchyProblem::TooDeep(q, next));
            }
            depth[q] = next;
            next += 1;
        }
        path.clear();
    }
    Ok(())
}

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

#[cfg(test)]
mod hierarchy_tests {
    use super::*;

    #[test]
    fn depth_and_cycles_are_found_in_one_pass() {
        assert_eq!(check_hierarchy(&[None, Some(0), Some(1), Some(0)]), Ok(()));
        assert_eq!(
            check_hierarchy(&[Some(2), Some(0), Some(1)]),
            Err(HierarchyProblem::Cycle(0))
        );
        assert_eq!(
            check_hierarchy(&[None, Some(2), Some(1)]),
            Err(HierarchyProblem::Cycle(1))
        );
        // A chain exactly at the limit passes; one more level does not, whichever end
        // the walk starts from.
        let chain = |n: usize| -> Vec<Option<usize>> { (0..n).map(|i| i.checked_sub(1)).collect() };
        assert_eq!(check_hierarchy(&chain(MAX_HIERARCHY_DEPTH)), Ok(()));
        assert_eq!(
            check_hierarchy(&chain(MAX_HIERARCHY_DEPTH + 1)),
            Err(HierarchyProblem::TooDeep(
                MAX_HIERARCHY_DEPTH,
                MAX_HIERARCHY_DEPTH + 1
            ))
        );
        let mut reversed: Vec<Option<usize>> = (0..=MAX_HIERARCHY_DEPTH)
            .map(|i| (i < MAX_HIERARCHY_DEPTH).then_some(i + 1))
            .collect();
        assert_eq!(
            check_hierarchy(&reversed),
            Err(HierarchyProblem::TooDeep(0, MAX_HIERARCHY_DEPTH + 1))
        );
        reversed[MAX_HIERARCHY_DEPTH] = Some(0);
        assert_eq!(check_hierarchy(&reversed), Err(HierarchyProblem::Cycle(0)));
    }
}
