//! A glTF skin as a runtime joint rig, and the file's animations as clips of it.

use tendon_core::animation::{Clip, JointCurve, JointTrack};
use tendon_core::skeleton::{JointRig, NO_PARENT};

use super::model::{Asset, Curve, RotationCurve};

/// A skin's skeleton as a [`JointRig`]: its joints and every node above them (so the rig
/// is a whole hierarchy from the scene's roots, parents first), rest transforms from the
/// file. FK of the rig from the identity gives the asset's world transforms of those
/// nodes ([`Asset::world`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SkinRig {
    /// The rig: names, parents (parents first), rest pose.
    pub rig: JointRig,
    /// The asset node of each rig joint.
    pub nodes: Vec<usize>,
    /// For each of the skin's joints (in the skin's order), its rig joint: what the
    /// skinning palette indexes.
    pub skin_joints: Vec<u32>,
}

impl Asset {
    /// Skin `skin` as a runtime rig (`None` when there is no such skin).
    pub fn skin_rig(&self, skin: usize) -> Option<SkinRig> {
        let s = self.skins.get(skin)?;
        let mut wanted = vec![false; self.nodes.len()];
        for &j in &s.joints {
            // Each joint and its ancestors; a loaded asset has no cycles, and the walk
            // stops at the first node already taken.
            let mut at = Some(j);
            while let Some(n) = at.filter(|&n| n < wanted.len() && !wanted[n]) {
                wanted[n] = true;
                at = self.nodes[n].parent;
            }
        }
        let mut index = vec![NO_PARENT; self.nodes.len()];
        let mut rig = JointRig::default();
        let mut nodes = Vec::new();
        for &n in self.order.iter().filter(|&&n| wanted[n]) {
            index[n] = nodes.len() as u32;
            nodes.push(n);
            let node = &self.nodes[n];
            rig.names.push(node.name.clone());
            rig.parents
                .push(node.parent.map_or(NO_PARENT, |p| index[p]));
            rig.rest.push(node.rest);
        }
        let skin_joints = s.joints.iter().map(|&j| index[j]).collect();
        Some(SkinRig {
            rig,
            nodes,
            skin_joints,
        })
    }

    /// Clip `clip` as a clip of `rig`, as long as the file's animation: the channels on
    /// the rig's nodes (morph weights and channels on other nodes are not the
    /// skeleton's, and are left out).
    pub fn rig_clip(&self, rig: &SkinRig, clip: usize) -> Option<Clip> {
        let c = self.clips.get(clip)?;
        let tracks = c
            .channels
            .iter()
            .filter_map(|ch| {
                let joint = rig.nodes.iter().position(|&n| n == ch.node)? as u32;
                let curve = match &ch.curve {
                    Curve::Translation(s) => JointCurve::Translation(s.clone()),
                    Curve::Scale(s) => JointCurve::Scale(s.clone()),
                    Curve::Rotation(RotationCurve::Quat(q)) => JointCurve::Rotation(q.clone()),
                    Curve::Rotation(RotationCurve::Cubic(v)) => {
                        JointCurve::CubicRotation(v.clone())
                    }
                    Curve::Weights(_) => return None,
                };
                Some(JointTrack { joint, curve })
            })
            .collect();
        Some(Clip::new(c.name.clone(), tracks).with_duration(c.duration))
    }
}
