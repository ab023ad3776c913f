//! Rotations: slerp (one at a time, or four in lanes), and [`QuatSpline`] over unit
//! quaternions by slerp, step or squad.

use std::ops::{Add, Mul, Sub};

use glam::{Mat4, Quat, Vec3, Vec4};

use super::knots::{Cursor, Knots, Location, SplineError, time_order};

/// How a [`QuatSpline`] fills the time between keys.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum QuatInterpolation {
    /// Holds the last key.
    Step,
    /// Shortest-path spherical linear interpolation (Scotty3D's rule).
    #[default]
    Slerp,
    /// Spherical cubic (squad) through the keys: smooth at keys, still on the sphere.
    Squad,
}

/// Shortest-path slerp of two unit quaternions; the result is always a unit quaternion.
///
/// The weights `sin(sθ) / sin θ` (for `s = 1 − t` and `t`) come from their series in
/// `x − 1`, where `x = cos θ`: `Σᵢ bᵢ(s) (x − 1)ⁱ` with `b₀ = s` and
/// `bᵢ = bᵢ₋₁ (s² − i²) / (i (2i + 1))`. For `x ≥ 0.7` (rotations under 91° apart, as in
/// every sampled clip) eight terms are within 3·10⁻⁸ of the exact weights, with no
/// `acos` and no `sin`, and more accurate than `acos` near `x = 1`, where it loses
/// half its digits. Wider segments use the exact formula.
#[inline]
pub fn slerp(a: Quat, b: Quat, t: f32) -> Quat {
    let (a4, b4) = (Vec4::from(a), Vec4::from(b));
    let raw = dot4(a4, b4);
    let cos = raw.abs();
    if cos >= SLERP_SERIES_MIN_COS {
        let (s, t) = (1.0 - t, t);
        // Keys under 28° apart (almost every segment of a sampled clip) need only four.
        let (wa, wb) = if cos >= SLERP_FOUR_TERMS_MIN_COS {
            slerp_weights_series::<f32, 3>(s, t, cos)
        } else {
            slerp_weights_series::<f32, 7>(s, t, cos)
        };
        // Flipping `a` into `b`'s hemisphere is flipping its weight.
        let wa = if raw < 0.0 { -wa } else { wa };
        let q = a4 * wa + b4 * wb;
        // |q| is 1 within a few ulps; the same normalisation as ever rounds it as
        // before, so a unit result is unit to the same last bit.
        return Quat::from_vec4(q / dot4(q, q).sqrt());
    }
    slerp_exact(a, b, t)
}

/// [`slerp`] of four pairs at once, one per lane, with the same bits as four calls: the
/// series path runs lane-wise (the four quaternions' components in lanes), wide
/// segments fall back to [`slerp`] one by one. The sampling job batches the rotation
/// channels of a clip through it.
#[inline]
pub fn slerp4(a: [Quat; 4], b: [Quat; 4], t: [f32; 4]) -> [Quat; 4] {
    let lanes = |q: &[Quat; 4]| {
        let [x, y, z, w] = Mat4::from_cols(q[0].into(), q[1].into(), q[2].into(), q[3].into())
            .transpose()
            .to_cols_array_2d();
        [x, y, z, w].map(Vec4::from_array)
    };
    let (q, series) = slerp_lanes(lanes(&a), lanes(&b), Vec4::from_array(t));
    let out = Mat4::from_cols(q[0], q[1], q[2], q[3]).transpose();
    std::array::from_fn(|l| {
        if series & (1 << l) != 0 {
            Quat::from_vec4(out.col(l))
        } else {
            slerp_exact(a[l], b[l], t[l])
        }
    })
}

/// The series path of [`slerp`] on four pairs whose components are in lanes (`qa[0]`
/// holds the four `a`s' x, and so on), at fractions `tb`: the four results' components
/// in lanes, and a bitmask of the lanes whose result holds (the others' keys are too
/// far apart: [`slerp_exact`] gives theirs). Each lane rounds as [`slerp`] does.
#[inline(always)]
pub(crate) fn slerp_lanes(qa: [Vec4; 4], qb: [Vec4; 4], tb: Vec4) -> ([Vec4; 4], u32) {
    let dot =
        |p: &[Vec4; 4], q: &[Vec4; 4]| (p[0] * q[0] + p[2] * q[2]) + (p[1] * q[1] + p[3] * q[3]);
    let raw = dot(&qa, &qb);
    let cos = raw.abs();
    let near = cos.cmpge(Vec4::splat(SLERP_FOUR_TERMS_MIN_COS));
    // Most batches are all near: their four terms alone, not the long chain of eight.
    let (wa, wb) = if near.all() {
        slerp_weights_series::<Vec4, 3>(Vec4::ONE - tb, tb, cos)
    } else {
        let (wa3, wb3) = slerp_weights_series::<Vec4, 3>(Vec4::ONE - tb, tb, cos);
        let (wa7, wb7) = slerp_weights_series::<Vec4, 7>(Vec4::ONE - tb, tb, cos);
        (Vec4::select(near, wa3, wa7), Vec4::select(near, wb3, wb7))
    };
    let wa = Vec4::select(raw.cmplt(Vec4::ZERO), -wa, wa);
    let q = [0, 1, 2, 3].map(|c| qa[c] * wa + qb[c] * wb);
    let len = dot(&q, &q).sqrt();
    let series = cos.cmpge(Vec4::splat(SLERP_SERIES_MIN_COS)).bitmask();
    (q.map(|c| c / len), series)
}

/// `a · b` summed as glam's SSE2 dot does, `(x + z) + (y + w)`, on every target, so
/// that [`slerp`] and [`slerp4`] round alike everywhere.
#[inline(always)]
fn dot4(a: Vec4, b: Vec4) -> f32 {
    (a.x * b.x + a.z * b.z) + (a.y * b.y + a.w * b.w)
}

/// [`slerp`] by `acos` and `sin`, for keys too far apart for the series.
#[cold]
pub(crate) fn slerp_exact(a: Quat, b: Quat, t: f32) -> Quat {
    let mut cos = a.dot(b);
    let a = if cos < 0.0 {
        cos = -cos;
        -a
    } else {
        a
    };
    let angle = cos.clamp(-1.0, 1.0).acos();
    let inv = 1.0 / angle.sin();
    let (wa, wb) = (((1.0 - t) * angle).sin() * inv, (t * angle).sin() * inv);
    Quat::from_vec4(Vec4::from(a) * wa + Vec4::from(b) * wb).normalize()
}

/// Where [`slerp`] switches from the series to the exact weights.
const SLERP_SERIES_MIN_COS: f32 = 0.7;

/// From here up, [`slerp`] sums 1 + 3 terms of its series instead of 1 + 7.
const SLERP_FOUR_TERMS_MIN_COS: f32 = 0.97;

/// `(sin(sa θ) / sin θ, sin(sb θ) / sin θ)` for `cos θ = x`, by the series in
/// [`slerp`]'s comment, after 1 + `TERMS` terms: 3 are within 10⁻⁸ for `x ≥ 0.97`, 7
/// within 3·10⁻⁸ for `x ≥ 0.7`. Generic over `f32` and lanes of four, which round
/// alike because every step is one IEEE operation in the same order; the first terms
/// of the longer sum are the shorter sum.
#[inline(always)]
fn slerp_weights_series<F: Lane, const TERMS: usize>(sa: F, sb: F, x: F) -> (F, F) {
    // 1 / (i (2i + 1)) for i = 1..7.
    const INV: [f32; 7] = [
        1.0 / 3.0,
        1.0 / 10.0,
        1.0 / 21.0,
        1.0 / 36.0,
        1.0 / 55.0,
        1.0 / 78.0,
        1.0 / 105.0,
    ];
    let d = x - F::splat(1.0);
    let (a2, b2) = (sa * sa, sb * sb);
    let (mut ta, mut tb) = (sa, sb);
    let (mut wa, mut wb) = (sa, sb);
    for (i, inv) in INV.iter().enumerate().take(TERMS) {
        let k = (i + 1) as f32;
        let (kk, inv) = (F::splat(k * k), F::splat(*inv));
        ta = ta * ((a2 - kk) * inv * d);
        tb = tb * ((b2 - kk) * inv * d);
        wa = wa + ta;
        wb = wb + tb;
    }
    (wa, wb)
}

/// A number or four lanes of numbers, for arithmetic written once for both.
trait Lane: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {
    fn splat(v: f32) -> Self;
}

impl Lane for f32 {
    #[inline(always)]
    fn splat(v: f32) -> Self {
        v
    }
}

impl Lane for Vec4 {
    #[inline(always)]
    fn splat(v: f32) -> Self {
        Vec4::splat(v)
    }
}

/// What [`QuatSpline::sample_with`] found: a finished rotation, or a slerp still to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum QuatSample {
    /// The rotation.
    Value(Quat),
    /// `slerp(a, b, u)`, left to the caller.
    Slerp(Quat, Quat, f32),
}

/// A keyframed rotation channel.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct QuatSpline {
    kind: QuatInterpolation,
    knots: Knots<Quat>,
}

impl QuatSpline {
    /// An empty rotation spline.
    pub fn new(kind: QuatInterpolation) -> Self {
        Self {
            kind,
            knots: Knots::default(),
        }
    }

    /// Builds from `(time, rotation)` pairs; rotations are normalised.
    pub fn from_knots(kind: QuatInterpolation, knots: &[(f32, Quat)]) -> Result<Self, SplineError> {
        for (i, &(t, q)) in knots.iter().enumerate() {
            check_quat(i, t, q)?;
        }
        let order = time_order(knots.iter().map(|k| k.0))?;
        let mut s = Self::new(kind);
        s.knots.times = order.iter().map(|&i| knots[i].0).collect();
        s.knots.values = order.iter().map(|&i| knots[i].1.normalize()).collect();
        Ok(s)
    }

    /// The interpolation kind.
    pub fn kind(&self) -> QuatInterpolation {
        self.kind
    }

    /// The knots.
    pub fn knots(&self) -> &Knots<Quat> {
        &self.knots
    }

    /// Sets the rotation at `time` (normalised), creating a knot if needed.
    pub fn set(&mut self, time: f32, value: Quat) -> Result<(), SplineError> {
        check_quat(0, time, value)?;
        self.knots.insert(time, value.normalize());
        Ok(())
    }

    /// Removes the knot at exactly `time`; returns whether there was one.
    pub fn erase(&mut self, time: f32) -> bool {
        self.knots.take(time).is_some()
    }

    /// Moves the knot at exactly `from` to `to` (a knot already at `to` is replaced).
    /// Returns whether there was a knot at `from`; a non-finite `to` changes nothing.
    pub fn move_key(&mut self, from: f32, to: f32) -> Result<bool, SplineError> {
        self.knots.move_knot(from, to)
    }

    /// True when a knot sits at exactly `time`.
    pub fn has(&self, time: f32) -> bool {
        self.knots.has(time)
    }

    /// Knot times, ascending.
    pub fn keys(&self) -> &[f32] {
        self.knots.times()
    }

    /// Removes every knot.
    pub fn clear(&mut self) {
        self.knots.truncate(0);
    }

    /// Removes the knots at `time` and after.
    pub fn crop(&mut self, time: f32) {
        let keep = self.knots.times.partition_point(|&t| t < time);
        self.knots.truncate(keep);
    }

    /// The rotation at `time`; identity with no knots.
    pub fn at(&self, time: f32) -> Quat {
        self.eval(self.knots.locate(time), time)
    }

    /// [`QuatSpline::at`] using and updating a playback cursor.
    pub fn at_with(&self, time: f32, cursor: &mut Cursor) -> Quat {
        match self.sample_with(time, cursor) {
            QuatSample::Value(q) => q,
            QuatSample::Slerp(a, b, u) => slerp(a, b, u),
        }
    }

    /// [`QuatSpline::at_with`], except that a slerp segment comes back as its keys and
    /// fraction, so a caller sampling many channels can slerp four at a time
    /// ([`slerp4`]).
    #[inline]
    pub fn sample_with(&self, time: f32, cursor: &mut Cursor) -> QuatSample {
        let loc = self.knots.locate_from(time, cursor);
        if let (Location::Segment(k), QuatInterpolation::Slerp) = (loc, self.kind) {
            let (ts, qs) = (&self.knots.times, &self.knots.values);
            let u = (time - ts[k]) / (ts[k + 1] - ts[k]);
            return QuatSample::Slerp(qs[k], qs[k + 1], u);
        }
        QuatSample::Value(self.eval(loc, time))
    }

    fn eval(&self, loc: Location, time: f32) -> Quat {
        let ts = &self.knots.times;
        let qs = &self.knots.values;
        match loc {
            Location::Empty => Quat::IDENTITY,
            Location::Before => qs[0],
            Location::After => qs[qs.len() - 1],
            Location::Segment(k) => {
                let u = (time - ts[k]) / (ts[k + 1] - ts[k]);
                match self.kind {
                    QuatInterpolation::Step => qs[k],
                    QuatInterpolation::Slerp => slerp(qs[k], qs[k + 1], u),
                    QuatInterpolation::Squad => {
                        let n = qs.len();
                        let q0 = if k > 0 { qs[k - 1] } else { qs[k] };
                        let q3 = if k + 2 < n { qs[k + 2] } else { qs[k + 1] };
                        let (q1, q2) = (qs[k], qs[k + 1]);
                        let a = squad_control(q0, q1, q2);
                        let b = squad_control(q1, q2, q3);
                        slerp(slerp(q1, q2, u), slerp(a, b, u), 2.0 * u * (1.0 - u))
                    }
                }
            }
        }
    }
}

/// Squad's inner control point at `q1` from its neighbours (all on one hemisphere).
fn squad_control(q0: Quat, q1: Quat, q2: Quat) -> Quat {
    let q0 = if q0.dot(q1) < 0.0 { -q0 } else { q0 };
    let q2 = if q2.dot(q1) < 0.0 { -q2 } else { q2 };
    let inv = q1.conjugate();
    let l0 = quat_log(inv * q0);
    let l2 = quat_log(inv * q2);
    (q1 * quat_exp((l0 + l2) * -0.25)).normalize()
}

fn quat_log(q: Quat) -> Vec3 {
    let v = Vec3::new(q.x, q.y, q.z);
    let s = v.length();
    if s < 1e-7 {
        return v;
    }
    let angle = s.atan2(q.w);
    v * (angle / s)
}

fn quat_exp(v: Vec3) -> Quat {
    let a = v.length();
    if a < 1e-7 {
        return Quat::from_xyzw(v.x, v.y, v.z, 1.0).normalize();
    }
    let s = a.sin() / a;
    Quat::from_xyzw(v.x * s, v.y * s, v.z * s, a.cos())
}

fn check_quat(index: usize, time: f32, q: Quat) -> Result<(), SplineError> {
    if !time.is_finite() {
        return Err(SplineError::NonFiniteTime { index, time });
    }
    if !q.is_finite() || q.length_squared() < 1e-12 {
        return Err(SplineError::NonFiniteValue { index, time });
    }
    Ok(())
}
