//! Keyframed channels: splines over vector-space values and over rotations.
//!
//! A [`Spline<T>`] holds knots sorted by time and evaluates them with one of the
//! [`Interpolation`] kinds. Catmull-Rom is the default and follows Scotty3D exactly:
//! missing neighbours at the ends are mirrored and each segment is evaluated through
//! [`cubic_unit_spline`] (Hermite on the unit interval) with tangents scaled by the
//! segment's duration. [`QuatSpline`] interpolates rotations by shortest-path slerp.
//!
//! For playback, [`Cursor`] remembers the last segment so that sampling at
//! monotonically increasing times costs no search; [`sample_tracks`] samples many
//! tracks at one time with one cursor per track.
//!
//! ```
//! use tendon_core::glam::Vec3;
//! use tendon_core::spline::{Cursor, Interpolation, Spline};
//!
//! let keys = [(0.0, Vec3::ZERO), (1.0, Vec3::X), (2.0, Vec3::new(1.0, 1.0, 0.0))];
//! let s = Spline::from_knots(Interpolation::CatmullRom, &keys).unwrap();
//! assert_eq!(s.at(1.0), Vec3::X); // through every knot
//! assert_eq!(s.at(-5.0), Vec3::ZERO); // held before the first
//! // Playback: a cursor makes monotonic sampling search-free, with the same values.
//! let mut cursor = Cursor::default();
//! for k in 0..=20 {
//!     let t = k as f32 * 0.1;
//!     assert_eq!(s.at_with(t, &mut cursor), s.at(t));
//! }
//! ```
//!
//! One file per part: `knots` (times, values, locating a time), `curve` (value types,
//! interpolation kinds, [`Spline`]), `quaternion` (slerp, [`QuatSpline`]), `step`
//! ([`StepSpline`]) and `baked` ([`BakedTracks`]).

mod baked;
mod curve;
mod knots;
mod quaternion;
mod step;

pub use baked::BakedTracks;
pub use curve::{Interpolant, Interpolation, Rgb, Spline, cubic_unit_spline, sample_tracks};
pub use knots::{Cursor, Knots, Location, SplineError, locate, locate_from};
pub use quaternion::{QuatInterpolation, QuatSample, QuatSpline, slerp, slerp4};
pub(crate) use quaternion::{slerp_exact, slerp_lanes};
pub use step::StepSpline;
