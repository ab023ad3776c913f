//! Blend spaces: clips placed at values of one parameter (a line) or two (a plane),
//! and the weights a parameter value gives them. What [`AnimationPlayer`] plays as a
//! blend space (its clips on one shared phase) and a state machine's state can be.
//!
//! - On a line the two neighbours of the value share it linearly; past the ends the end
//!   clip takes it all.
//! - On a plane the weights are gradient-band interpolation (Johansen's Cartesian
//!   form, as Unity's freeform 2D blend trees use): each clip's weight is the least, over
//!   every other clip, of how far the value is from the band between the two, clamped at
//!   zero and normalised. They are non-negative, sum to 1, reproduce a clip exactly at
//!   its own point, and move continuously with the value; the nearest clip always keeps
//!   at least half of the unnormalised weight, so the sum never vanishes. Put the clips
//!   on comparable axes (x and z velocity in m/s): a direction in radians beside a speed
//!   in m/s weighs the two unevenly.
//!
//! [`AnimationPlayer`]: super::AnimationPlayer
//!
//! ```
//! use tendon_core::animation::plane_weights;
//! use tendon_core::glam::Vec2;
//!
//! // Idle at the origin, walks forward, left and right.
//! let points = [Vec2::ZERO, Vec2::new(0.0, 1.5), Vec2::new(-1.5, 0.0), Vec2::new(1.5, 0.0)];
//! let mut w = [0.0; 4];
//! plane_weights(&points, Vec2::new(0.0, 1.5), &mut w);
//! assert_eq!(w, [0.0, 1.0, 0.0, 0.0]);
//! plane_weights(&points, Vec2::new(0.4, 0.6), &mut w);
//! assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6 && w.iter().all(|&x| x >= 0.0));
//! ```

use glam::Vec2;

/// Where a blend space's clips sit.
#[derive(Debug, Clone, PartialEq)]
pub enum BlendPoints<'a> {
    /// `(clip, value)` on one parameter.
    Line(&'a [(usize, f32)]),
    /// `(clip, point)` on two parameters.
    Plane(&'a [(usize, Vec2)]),
}

/// Weights of clips at `values` (ascending) for `x` into `out` (one per value): the two
/// neighbours share it linearly; outside the range the end clip takes it all. A value
/// that is not finite gives the first clip.
pub fn line_weights(values: &[f32], x: f32, out: &mut [f32]) {
    out.fill(0.0);
    let n = values.len().min(out.len());
    let Some(last) = n.checked_sub(1) else {
        return;
    };
    let i = if x.is_nan() {
        0
    } else {
        values[..n].partition_point(|&v| v <= x)
    };
    if i == 0 {
        out[0] = 1.0;
    } else if i > last {
        out[last] = 1.0;
    } else {
        let (a, b) = (values[i - 1], values[i]);
        let t = if b > a { (x - a) / (b - a) } else { 1.0 };
        out[i - 1] = 1.0 - t;
        out[i] = t;
    }
}

/// Gradient-band weights of clips at `points` for `p` into `out` (one per point; see
/// the module's notes). Two clips at one point share its weight; a value that is not
/// finite gives the first clip.
pub fn plane_weights(points: &[Vec2], p: Vec2, out: &mut [f32]) {
    out.fill(0.0);
    let n = points.len().min(out.len());
    if n == 0 {
        return;
    }
    if !p.is_finite() {
        out[0] = 1.0;
        return;
    }
    let mut sum = 0.0;
    for i in 0..n {
        let mut w = 1.0f32;
        let d = p - points[i];
        for (j, q) in points[..n].iter().enumerate() {
            let band = *q - points[i];
            let l2 = band.length_squared();
            if j == i || l2 <= 0.0 {
                continue;
            }
            w = w.min(1.0 - d.dot(band) / l2);
        }
        out[i] = w.max(0.0);
        sum += out[i];
    }
    if sum > 0.0 && sum.is_finite() {
        for w in &mut out[..n] {
            *w /= sum;
        }
    } else {
        // Only reachable with points too far apart for f32 (the nearest keeps ≥ ½).
        out[..n].fill(0.0);
        out[0] = 1.0;
    }
}
