//! Nodes and their hierarchy: rest transforms, meshes, skins and weights; one parent
//! each, no cycle, within the depth limit; roots from the default scene.

use glam::{Quat, Vec3};
use tendon_core::skeleton::Transform;

use gltf::Document;

use super::loader::Loader;
use super::model::*;
use crate::IoError;

/// A file's nodes with their roots (the default scene's, else every parentless node)
/// and an order that visits parents first.
pub(super) struct Hierarchy {
    pub(super) nodes: Vec<Node>,
    pub(super) roots: Vec<usize>,
    pub(super) order: Vec<usize>,
}

impl Loader {
    /// Every node, its hierarchy checked.
    pub(super) fn nodes(&self, doc: &Document) -> Result<Hierarchy, IoError> {
        let mut nodes: Vec<Node> = Vec::new();
        for n in doc.nodes() {
            let (t, r, s) = n.transform().decomposed();
            let rest = Transform {
                translation: Vec3::from(t),
                rotation: Quat::from_array(r).normalize(),
                scale: Vec3::from(s),
            };
            if !(rest.translation.is_finite()
                && rest.rotation.is_finite()
                && rest.scale.is_finite())
            {
                return Err(
                    self.invalid(format!("nodes[{}]", n.index()), "transform is not finite")
                );
            }
            let weights = n
                .weights()
                .or_else(|| n.mesh().and_then(|m| m.weights()))
                .map(<[f32]>::to_vec)
                .unwrap_or_default();
            nodes.push(Node {
                name: n
                    .name()
                    .map_or_else(|| format!("node{}", n.index()), str::to_owned),
                parent: None,
                children: n.children().map(|c| c.index()).collect(),
                rest,
                mesh: n.mesh().map(|m| m.index()),
                skin: n.skin().map(|s| s.index()),
                weights,
            });
        }
        for i in 0..nodes.len() {
            for c in nodes[i].children.clone() {
                if c == i || nodes[c].parent.is_some() {
                    return Err(self.invalid(
                        format!("nodes[{i}].children"),
                        format!("node {c} has more than one parent or is its own child"),
                    ));
                }
                nodes[c].parent = Some(i);
            }
        }
        let roots: Vec<usize> = match doc.default_scene().or_else(|| doc.scenes().next()) {
            Some(scene) => scene.nodes().map(|n| n.index()).collect(),
            None => (0..nodes.len())
                .filter(|&i| nodes[i].parent.is_none())
                .collect(),
        };
        // Parents first; a cycle leaves nodes unreached from any parentless node.
        let mut order: Vec<usize> = (0..nodes.len())
            .filter(|&i| nodes[i].parent.is_none())
            .collect();
        let mut k = 0;
        while k < order.len() {
            let children = nodes[order[k]].children.clone();
            order.extend(children);
            k += 1;
        }
        if order.len() != nodes.len() {
            return Err(self.invalid("nodes", "the hierarchy has a cycle"));
        }
        let parents: Vec<Option<usize>> = nodes.iter().map(|n| n.parent).collect();
        if let Err(crate::HierarchyProblem::TooDeep(i, depth)) = crate::check_hierarchy(&parents) {
            return Err(self.invalid(format!("nodes[{i}]"), crate::too_deep(depth)));
        }

        Ok(Hierarchy {
            nodes,
            roots,
            order,
        })
    }
}
