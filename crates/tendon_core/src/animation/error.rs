//! Why an animation job refused its input.

/// Problems with a clip or a pose job.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnimationError {
    /// Slices that must match in length do not.
    #[error("{what}: expected {expected} entries, got {got}")]
    LengthMismatch {
        /// Which slice.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A clip animates a joint the pose does not have.
    #[error("clip `{clip}` animates joint {joint}, but the pose has {joints} joints")]
    JointOutOfRange {
        /// The clip's name.
        clip: String,
        /// The joint it names.
        joint: u32,
        /// The pose's joint count.
        joints: usize,
    },
    /// A layer's per-joint weights do not match the pose.
    #[error("layer {layer}: {got} joint weights for a pose of {joints} joints")]
    MaskLength {
        /// The layer (among `layers`, then `additive`).
        layer: usize,
        /// How many weights it has.
        got: usize,
        /// How many joints the pose has.
        joints: usize,
    },
}

impl From<crate::LengthMismatch> for AnimationError {
    fn from(m: crate::LengthMismatch) -> Self {
        Self::LengthMismatch {
            what: m.what,
            expected: m.expected,
            got: m.got,
        }
    }
}
