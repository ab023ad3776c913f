//! Clips and their playback on joint rigs, as ozz-animation's jobs do it: a [`Clip`]
//! holds every animated channel of one animation packed by joint; a [`SamplingJob`]
//! samples it at a time into a local pose (with a per-instance [`SamplingCache`] so
//! monotonic playback never searches); a [`BlendingJob`] mixes local poses by weight,
//! with per-joint masks and additive layers; [`LocalToModelJob`](crate::skeleton::LocalToModelJob)
//! then gives model space. Poses are slices of [`Transform`](crate::skeleton::Transform), one per joint of a
//! [`JointRig`](crate::skeleton::JointRig).
//!
//! ```
//! use tendon_core::animation::{BlendLayer, BlendingJob, Clip, JointCurve, JointTrack, SamplingCache, SamplingJob};
//! use tendon_core::glam::Vec3;
//! use tendon_core::skeleton::Transform;
//! use tendon_core::spline::{Interpolation, Spline};
//!
//! // Two clips of one joint: a walk that moves it along x, a run that lifts it.
//! let line = |to: Vec3| Spline::from_knots(Interpolation::Linear, &[(0.0, Vec3::ZERO), (1.0, to)]).unwrap();
//! let walk = Clip::new("walk", vec![JointTrack { joint: 0, curve: JointCurve::Translation(line(Vec3::X)) }]);
//! let run = Clip::new("run", vec![JointTrack { joint: 0, curve: JointCurve::Translation(line(Vec3::Y)) }]);
//! let rest = [Transform::IDENTITY];
//! let (mut a, mut b) = ([Transform::IDENTITY], [Transform::IDENTITY]);
//! let (mut ca, mut cb) = (SamplingCache::default(), SamplingCache::default());
//! SamplingJob { clip: &walk, time: 0.5, cache: &mut ca, rest: &rest, out: &mut a }.run().unwrap();
//! SamplingJob { clip: &run, time: 0.5, cache: &mut cb, rest: &rest, out: &mut b }.run().unwrap();
//!
//! // A 50/50 cross-fade between them.
//! let mut out = [Transform::IDENTITY];
//! BlendingJob {
//!     layers: &[BlendLayer::new(&a, 0.5), BlendLayer::new(&b, 0.5)],
//!     additive: &[],
//!     rest: &rest,
//!     threshold: 0.1,
//!     out: &mut out,
//! }
//! .run()
//! .unwrap();
//! assert!((out[0].translation - Vec3::new(0.25, 0.25, 0.0)).length() < 1e-6);
//! ```

//!
//! One job per file: `clip` ([`Clip`] and its tracks), `sampling` ([`SamplingJob`]),
//! `blend_space` (where a blend space's clips sit and their weights: [`line_weights`],
//! [`plane_weights`]),
//! `blending` ([`BlendingJob`], [`blend_pair_in_place`], [`additive_delta`]),
//! `inertial` ([`Inertialization`]: transitions that sample only the new clip),
//! `player` ([`AnimationPlayer`], built on the three) and `state_machine` ([`Machine`]
//! over a shared [`MachineDef`]: states, parameters and transitions driving a player); `bone_clip` makes a Scotty3D bone
//! model's animation a clip ([`BoneRig::euler_clip`](crate::skeleton::BoneRig::euler_clip)).

mod blend_space;
mod blending;
mod bone_clip;
mod clip;
mod error;
mod inertial;
mod player;
mod sampling;
mod state_machine;

pub use blend_space::{BlendPoints, line_weights, plane_weights};
pub use blending::{BlendLayer, BlendingJob, additive_delta, blend_pair_in_place};
pub(crate) use clip::cubic_rotation;
pub use clip::{Clip, JointCurve, JointTrack};
pub use error::AnimationError;
pub use inertial::{Decay, Inertialization};
pub use player::{
    AnimationPlayer, ClipPlayback, Crossing, FadeCurve, INERTIAL_RATE_STEP, Layer, LayerKind,
    LoopMode, MAX_CROSSINGS_PER_TICK, Marker, PoseScratch, RootDelta, RootMotion,
};
pub use sampling::{SamplingCache, SamplingJob};
pub use state_machine::{
    Compare, Condition, Fired, InProgress, Machine, MachineDef, Motion, ParamDef, ParamError,
    ParamKeys, ParamKind, ParamScript, StateDef, StateMachineError, TransitionDef, TransitionKind,
};
