//! A Scotty3D bone model's animation (Euler pose splines per bone, an animated base
//! offset) as a [`Clip`] of the model's joint rig.

use glam::Vec3;

use super::clip::{Clip, JointCurve, JointTrack};
use crate::skeleton::BoneRig;
use crate::spline::Spline;

impl BoneRig {
    /// A Scotty3D animation of this bone model as a [`Clip`] of its
    /// [`joint_rig`](BoneRig::joint_rig): each `(bone, spline)` of `poses` (Euler angles in
    /// degrees) becomes a [`JointCurve::EulerRotation`] about that bone's axes, so the
    /// clip's rotations are the ones the bone model gives for those angles, bit for bit;
    /// `base_offset`, when animated, becomes every root's translation (`base +
    /// base_offset`). Key times are in `1 / keys_per_second` seconds (frames at 24 fps
    /// for a js3d file, 1 for seconds). Entries for bones the model lacks are dropped.
    pub fn euler_clip(
        &self,
        name: &str,
        poses: &[(u32, &Spline<Vec3>)],
        base_offset: Option<&Spline<Vec3>>,
        keys_per_second: f32,
    ) -> Clip {
        let mut tracks: Vec<JointTrack> = poses
            .iter()
            .filter_map(|&(bone, degrees)| {
                let axes = self.bones.get(bone as usize)?.rotation_axes();
                Some(JointTrack {
                    joint: bone,
                    curve: JointCurve::EulerRotation {
                        axes,
                        degrees: degrees.clone(),
                    },
                })
            })
            .collect();
        if let Some(offset) = base_offset.filter(|s| s.any()) {
            let root = shifted(offset, self.base);
            tracks.extend(
                (0..self.bones.len())
                    .filter(|&i| self.parent_of(i).is_none())
                    .map(|i| JointTrack {
                        joint: i as u32,
                        curve: JointCurve::Translation(root.clone()),
                    }),
            );
        }
        Clip::new(name, tracks).with_key_rate(keys_per_second)
    }
}

/// `spline` moved by `by`: values and Bezier control points shifted, tangents kept.
fn shifted(spline: &Spline<Vec3>, by: Vec3) -> Spline<Vec3> {
    spline
        .mapped(1.0, |v| v + by, |d| d)
        .unwrap_or_else(|_| spline.clone())
}
