//! The reference evaluator: a glTF asset posed, placed and deformed by the rules of the
//! specification, independent of the runtime it checks.

use glam::{Affine3A, Vec3, Vec3A};
use tendon_core::skin::blend_morph_targets;

use super::model::*;

impl Asset {
    /// A clip by name or by index (as text).
    pub fn clip(&self, name_or_index: &str) -> Option<usize> {
        self.clips
            .iter()
            .position(|c| c.name == name_or_index)
            .or_else(|| {
                name_or_index
                    .parse()
                    .ok()
                    .filter(|&i: &usize| i < self.clips.len())
            })
    }

    /// The clips' names, comma-separated (`none` without clips): what an error about a
    /// clip the file lacks lists.
    pub fn clip_names(&self) -> String {
        if self.clips.is_empty() {
            return "none".to_owned();
        }
        let names: Vec<&str> = self.clips.iter().map(|c| c.name.as_str()).collect();
        names.join(", ")
    }

    /// Every node's pose at `time` of `clip` (rest where a node is not animated; no
    /// clip gives the rest pose). With `looping`, time wraps by the clip's duration;
    /// otherwise it clamps.
    pub fn pose(&self, clip: Option<usize>, time: f32, looping: bool) -> Vec<NodePose> {
        let mut out: Vec<NodePose> = self
            .nodes
            .iter()
            .map(|n| NodePose {
                local: n.rest,
                weights: n.weights.clone(),
            })
            .collect();
        let Some(c) = clip.and_then(|c| self.clips.get(c)) else {
            return out;
        };
        let t = if looping && c.duration > 0.0 {
            time.rem_euclid(c.duration)
        } else {
            time
        };
        for ch in &c.channels {
            let Some(p) = out.get_mut(ch.node) else {
                continue;
            };
            match &ch.curve {
                Curve::Translation(s) => p.local.translation = s.at(t),
                Curve::Rotation(r) => p.local.rotation = r.at(t),
                Curve::Scale(s) => p.local.scale = s.at(t),
                Curve::Weights(ws) => {
                    p.weights = ws.iter().map(|s| s.at(t)).collect();
                }
            }
        }
        out
    }

    /// World transforms of every node for a pose.
    pub fn world(&self, pose: &[NodePose]) -> Vec<Affine3A> {
        let mut w = vec![Affine3A::IDENTITY; self.nodes.len()];
        for &i in &self.order {
            let local = pose
                .get(i)
                .map_or(self.nodes[i].rest, |p| p.local)
                .to_affine();
            w[i] = match self.nodes[i].parent {
                Some(p) => w[p] * local,
                None => local,
            };
        }
        w
    }

    /// The skin's joint matrices for the mesh at `node`:
    /// `inverse(world(node)) · world(joint) · inverseBind`.
    pub fn joint_matrices(&self, skin: usize, node: usize, world: &[Affine3A]) -> Vec<Affine3A> {
        let Some(s) = self.skins.get(skin) else {
            return Vec::new();
        };
        let to_mesh = world.get(node).map_or(Affine3A::IDENTITY, |w| w.inverse());
        s.joints
            .iter()
            .zip(&s.inverse_bind)
            .map(|(&j, ibm)| {
                to_mesh * world.get(j).copied().unwrap_or_default() * Affine3A::from_mat4(*ibm)
            })
            .collect()
    }

    /// The world-space positions and normals of the mesh at `node` for a pose: morph
    /// targets, then skinning (weights renormalised), then the node's world transform.
    pub fn deform(
        &self,
        node: usize,
        pose: &[NodePose],
        world: &[Affine3A],
    ) -> Vec<(Vec<Vec3>, Vec<Vec3>)> {
        let Some(n) = self.nodes.get(node) else {
            return Vec::new();
        };
        let Some(mesh) = n.mesh.and_then(|m| self.meshes.get(m)) else {
            return Vec::new();
        };
        let weights = pose.get(node).map_or(&n.weights, |p| &p.weights);
        let joints = n.skin.map(|s| self.joint_matrices(s, node, world));
        let to_world = world.get(node).copied().unwrap_or_default();
        mesh.primitives
            .iter()
            .map(|p| {
                let mut pos = p.positions.clone();
                let mut nrm = p.normals.clone();
                let targets = || p.targets.iter();
                blend_morph_targets(&mut pos, targets().map(|t| &t.positions[..]), weights);
                blend_morph_targets(&mut nrm, targets().map(|t| &t.normals[..]), weights);
                let k = p.influences;
                for v in 0..pos.len() {
                    let mut m = to_world;
                    if let (Some(js), true) = (&joints, k > 0) {
                        let mut blend = Affine3A::ZERO;
                        for s in 0..k {
                            let w = p.weights[v * k + s];
                            if w > 0.0 {
                                let j = js
                                    .get(p.joints[v * k + s] as usize)
                                    .copied()
                                    .unwrap_or_default();
                                blend.matrix3 += j.matrix3 * w;
                                blend.translation += j.translation * w;
                            }
                        }
                        m = to_world * blend;
                    }
                    pos[v] = m.transform_point3(pos[v]);
                    let it = m.matrix3.inverse().transpose();
                    nrm[v] = Vec3::from(it * Vec3A::from(nrm[v])).normalize_or(nrm[v]);
                }
                (pos, nrm)
            })
            .collect()
    }
}
