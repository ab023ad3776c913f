//! The sampling job: a clip at a time into a local pose, with a per-instance
//! [`SamplingCache`] so monotonic playback never searches.

use glam::Quat;

use crate::skeleton::{Transform, pose_rotation};
use crate::spline::{Cursor, Location, QuatSample, locate_from, slerp, slerp4};

use super::clip::*;
use super::error::AnimationError;

/// One instance's playback state for one clip: a cursor per track (one in all for a
/// clip whose tracks share their key times), so that sampling at increasing (or slowly
/// decreasing) times finds each key segment without a search. A cache follows whatever
/// clip it is used with; a seek or a clip change costs one search per track, never a
/// wrong value.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SamplingCache {
    /// The one cursor of a clip whose tracks share their key times: kept inline, so
    /// that sampling such a clip touches no other memory of the instance's.
    shared: Cursor,
    /// One cursor per track, for other clips.
    cursors: Vec<Cursor>,
}

/// Samples a clip at a time into a local pose: joints the clip does not animate keep
/// their rest transform.
#[derive(Debug)]
pub struct SamplingJob<'a> {
    /// The clip.
    pub clip: &'a Clip,
    /// Seconds into the clip (the caller loops or clamps; before the first key and after
    /// the last, each channel holds its end value).
    pub time: f32,
    /// This instance's cursors.
    pub cache: &'a mut SamplingCache,
    /// The rig's rest pose, one per joint.
    pub rest: &'a [Transform],
    /// Output: the local pose, one per joint.
    pub out: &'a mut [Transform],
}

impl SamplingJob<'_> {
    /// Checks lengths and that every track's joint is in the pose.
    pub fn validate(&self) -> Result<(), AnimationError> {
        crate::check_len("out", self.rest.len(), self.out.len())?;
        match self.clip.max_joint() {
            Some(j) if j as usize >= self.out.len() => Err(AnimationError::JointOutOfRange {
                clip: self.clip.name.clone(),
                joint: j,
                joints: self.out.len(),
            }),
            _ => Ok(()),
        }
    }

    /// Runs the job after [`validate`](Self::validate).
    pub fn run(self) -> Result<(), AnimationError> {
        self.validate()?;
        self.out.copy_from_slice(self.rest);
        let tracks = &self.clip.tracks;
        let t = self.time * self.clip.keys_per_second;
        // A packed clip's tracks all have the first one's key times.
        if let Some(packed) = &self.clip.packed
            && let times = tracks[0].curve.key_times()
            && let Location::Segment(k) = locate_from(times, t, &mut self.cache.shared)
        {
            // As each channel's spline works out its fraction.
            let u = (t - times[k]) / (times[k + 1] - times[k]);
            packed.sample_segment(k, u, self.out);
            return Ok(());
        }
        self.cache.cursors.resize(tracks.len(), Cursor::default());
        let mut slerps = SlerpBatch::default();
        for (track, cursor) in tracks.iter().zip(&mut self.cache.cursors) {
            let joint = track.joint as usize;
            let out = &mut self.out[joint];
            match &track.curve {
                JointCurve::Translation(s) => out.translation = s.at_with(t, cursor),
                JointCurve::Scale(s) => out.scale = s.at_with(t, cursor),
                JointCurve::Rotation(s) => match s.sample_with(t, cursor) {
                    QuatSample::Value(q) => out.rotation = q,
                    QuatSample::Slerp(a, b, u) => slerps.push(joint, a, b, u, self.out),
                },
                JointCurve::CubicRotation(s) => {
                    out.rotation = cubic_rotation(s.at_with(t, cursor));
                }
                JointCurve::EulerRotation { axes, degrees } => {
                    out.rotation = pose_rotation(axes, degrees.at_with(t, cursor));
                }
            }
        }
        slerps.finish(self.out);
        Ok(())
    }
}

/// Up to four rotation channels waiting for their slerp, done together by
/// [`slerp4`] (the same bits as one at a time). A clip has at most one rotation track
/// per joint, so a pending write never lands over a later one.
#[derive(Default)]
pub(super) struct SlerpBatch {
    joints: [usize; 4],
    a: [Quat; 4],
    b: [Quat; 4],
    u: [f32; 4],
    len: usize,
}

impl SlerpBatch {
    #[inline]
    fn push(&mut self, joint: usize, a: Quat, b: Quat, u: f32, out: &mut [Transform]) {
        let i = self.len;
        (self.joints[i], self.a[i], self.b[i], self.u[i]) = (joint, a, b, u);
        self.len += 1;
        if self.len == 4 {
            let q = slerp4(self.a, self.b, self.u);
            for (j, q) in self.joints.iter().zip(q) {
                out[*j].rotation = q;
            }
            self.len = 0;
        }
    }

    #[inline]
    fn finish(&mut self, out: &mut [Transform]) {
        match self.len {
            0 => {}
            1 => out[self.joints[0]].rotation = slerp(self.a[0], self.b[0], self.u[0]),
            n => {
                // Two or three left: one batch with its empty lanes repeating lane 0
                // costs less than slerps one by one.
                for i in n..4 {
                    (self.a[i], self.b[i], self.u[i]) = (self.a[0], self.b[0], self.u[0]);
                }
                let q = slerp4(self.a, self.b, self.u);
                for (j, q) in self.joints[..n].iter().zip(q) {
                    out[*j].rotation = q;
                }
            }
        }
    }
}
