//! Splines over vector-space values: the value types ([`Interpolant`], [`Rgb`]), the
//! kinds of [`Interpolation`], and [`Spline`] itself, Scotty3D's Catmull-Rom by default.

use std::ops::{Add, Mul, Sub};

use glam::{Vec2, Vec3, Vec3A, Vec4};

use super::knots::{Cursor, Knots, Location, SplineError, finite_time, time_order};

/// Values a [`Spline`] can interpolate: elements of a real vector space.
pub trait Interpolant:
    Copy
    + Default
    + PartialEq
    + std::fmt::Debug
    + Send
    + Sync
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<f32, Output = Self>
    + 'static
{
    /// Euclidean length (used by centripetal Catmull-Rom).
    fn norm(self) -> f32;
    /// True when every component is finite.
    fn all_finite(self) -> bool;
}

macro_rules! impl_interpolant_glam {
    ($($t:ty),*) => {$(
        impl Interpolant for $t {
            #[inline]
            fn norm(self) -> f32 { self.length() }
            #[inline]
            fn all_finite(self) -> bool { self.is_finite() }
        }
    )*};
}
impl_interpolant_glam!(Vec2, Vec3, Vec3A, Vec4);

impl Interpolant for f32 {
    #[inline]
    fn norm(self) -> f32 {
        self.abs()
    }
    #[inline]
    fn all_finite(self) -> bool {
        self.is_finite()
    }
}

/// A linear RGB colour (Scotty3D's `Spectrum`), interpolated like any vector.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Rgb(pub Vec3);

impl Add for Rgb {
    type Output = Rgb;
    #[inline]
    fn add(self, o: Rgb) -> Rgb {
        Rgb(self.0 + o.0)
    }
}
impl Sub for Rgb {
    type Output = Rgb;
    #[inline]
    fn sub(self, o: Rgb) -> Rgb {
        Rgb(self.0 - o.0)
    }
}
impl Mul<f32> for Rgb {
    type Output = Rgb;
    #[inline]
    fn mul(self, s: f32) -> Rgb {
        Rgb(self.0 * s)
    }
}
impl Interpolant for Rgb {
    fn norm(self) -> f32 {
        self.0.length()
    }
    fn all_finite(self) -> bool {
        self.0.is_finite()
    }
}

/// How a [`Spline`] fills the time between knots.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum Interpolation {
    /// Holds the value of the last knot at or before the time.
    Step,
    /// Straight lines between knots.
    Linear,
    /// Uniform Catmull-Rom with mirrored ends (Scotty3D's rule). Interpolating, C1.
    #[default]
    CatmullRom,
    /// Centripetal Catmull-Rom (Barry-Goldman, alpha = 1/2): no cusps or self-loops
    /// on unevenly spaced values. Interpolating, C1 in the curve's own parameter.
    CentripetalCatmullRom,
    /// Cubic Hermite with explicit in/out tangents per knot, in value units per second
    /// (glTF CUBICSPLINE). Interpolating, C0 (C1 when in and out tangents agree).
    Hermite,
    /// Cubic Bezier segments: each knot carries an incoming and outgoing control point.
    /// Interpolating, C0 (C1 when the handles are collinear and balanced).
    Bezier,
    /// Natural cubic spline: global, C2, zero second derivative at both ends.
    /// Moving one knot changes every segment.
    NaturalCubic,
    /// Uniform cubic B-spline over the knot values (approximating, C2 in knot index),
    /// with mirrored phantom points so it starts and ends on the first and last values.
    BSpline,
}

/// Scotty3D's cubic Hermite on the unit interval: position `p0` at 0 and `p1` at 1,
/// tangents `m0` and `m1`.
#[inline]
pub fn cubic_unit_spline<T: Interpolant>(t: f32, p0: T, p1: T, m0: T, m1: T) -> T {
    let t2 = t * t;
    let t3 = t2 * t;
    let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
    let h10 = t3 - 2.0 * t2 + t;
    let h01 = -2.0 * t3 + 3.0 * t2;
    let h11 = t3 - t2;
    p0 * h00 + m0 * h10 + p1 * h01 + m1 * h11
}

/// A keyframed channel of values of type `T`.
#[derive(Debug, Clone, PartialEq)]
pub struct Spline<T: Interpolant> {
    pub(super) kind: Interpolation,
    pub(super) knots: Knots<T>,
    /// Per knot `[in, out]`: tangents for [`Interpolation::Hermite`], control points
    /// for [`Interpolation::Bezier`]; unused by the other kinds.
    pub(super) handles: Vec<[T; 2]>,
    /// Second derivatives for [`Interpolation::NaturalCubic`], rebuilt on every edit.
    pub(super) second: Vec<T>,
}

impl<T: Interpolant> Default for Spline<T> {
    fn default() -> Self {
        Self::new(Interpolation::default())
    }
}

impl<T: Interpolant> Spline<T> {
    /// An empty spline of the given kind.
    pub fn new(kind: Interpolation) -> Self {
        Self {
            kind,
            knots: Knots {
                times: Vec::new(),
                values: Vec::new(),
            },
            handles: Vec::new(),
            second: Vec::new(),
        }
    }

    /// Builds a spline from `(time, value)` pairs in any order. Duplicate or
    /// non-finite times and non-finite values are errors.
    pub fn from_knots(kind: Interpolation, knots: &[(f32, T)]) -> Result<Self, SplineError> {
        let with_handles: Vec<(f32, T, [T; 2])> = knots
            .iter()
            .map(|&(t, v)| (t, v, default_handles(kind, v)))
            .collect();
        Self::from_knots_with_handles(kind, &with_handles)
    }

    /// Builds a spline from `(time, value, [in, out])`, where the handles are tangents
    /// (Hermite) or control points (Bezier).
    pub fn from_knots_with_handles(
        kind: Interpolation,
        knots: &[(f32, T, [T; 2])],
    ) -> Result<Self, SplineError> {
        for (i, &(t, v, h)) in knots.iter().enumerate() {
            check_knot(i, t, v, h)?;
        }
        let order = time_order(knots.iter().map(|k| k.0))?;
        let mut s = Self::new(kind);
        s.knots.times = order.iter().map(|&i| knots[i].0).collect();
        s.knots.values = order.iter().map(|&i| knots[i].1).collect();
        s.handles = order.iter().map(|&i| knots[i].2).collect();
        s.rebuild();
        Ok(s)
    }

    /// The same curve moved by an affine map and retimed: knot times scaled by
    /// `time_scale`, values (and Bezier control points) mapped by `point`, Hermite
    /// tangents by its linear part `direction` over `time_scale` (they are per unit
    /// time). For a map that keeps distances, the new curve at `time_scale · t` is
    /// `point` of this one at `t`.
    pub fn mapped(
        &self,
        time_scale: f32,
        point: impl Fn(T) -> T,
        direction: impl Fn(T) -> T,
    ) -> Result<Self, SplineError> {
        let knots: Vec<(f32, T, [T; 2])> = self
            .knots
            .times
            .iter()
            .zip(&self.knots.values)
            .zip(&self.handles)
            .map(|((&t, &v), &h)| {
                let h = match self.kind {
                    Interpolation::Bezier => h.map(&point),
                    Interpolation::Hermite => h.map(|d| direction(d) * (1.0 / time_scale)),
                    _ => h,
                };
                (t * time_scale, point(v), h)
            })
            .collect();
        Self::from_knots_with_handles(self.kind, &knots)
    }

    /// The interpolation kind.
    pub fn kind(&self) -> Interpolation {
        self.kind
    }

    /// Changes the interpolation kind, keeping the knots.
    pub fn set_kind(&mut self, kind: Interpolation) {
        self.kind = kind;
        self.rebuild();
    }

    /// The knots (times ascending, with their values).
    pub fn knots(&self) -> &Knots<T> {
        &self.knots
    }

    /// Per-knot `[in, out]` handles (tangents or control points).
    pub fn handles(&self) -> &[[T; 2]] {
        &self.handles
    }

    /// Sets the value at `time`, creating a knot there if none exists. A new Hermite
    /// knot gets zero tangents and a new Bezier knot gets handles on the value itself.
    pub fn set(&mut self, time: f32, value: T) -> Result<(), SplineError> {
        let h = match self.knots.find(time) {
            Some(i) => self.handles[i],
            None => default_handles(self.kind, value),
        };
        self.set_with_handles(time, value, h)
    }

    /// Sets the value and `[in, out]` handles at `time`.
    pub fn set_with_handles(
        &mut self,
        time: f32,
        value: T,
        handles: [T; 2],
    ) -> Result<(), SplineError> {
        check_knot(0, time, value, handles)?;
        let existed = self.knots.find(time).is_some();
        let i = self.knots.insert(time, value);
        if existed {
            self.handles[i] = handles;
        } else {
            self.handles.insert(i, handles);
        }
        self.rebuild();
        Ok(())
    }

    /// Removes the knot at exactly `time`; returns whether there was one.
    pub fn erase(&mut self, time: f32) -> bool {
        self.take(time).is_some()
    }

    /// Removes the knot at exactly `time`: its value and handles.
    fn take(&mut self, time: f32) -> Option<(T, [T; 2])> {
        let (i, value) = self.knots.take(time)?;
        let handles = self.handles.remove(i);
        self.rebuild();
        Some((value, handles))
    }

    /// Moves the knot at exactly `from` to `to` with its value and handles (a knot
    /// already at `to` is replaced). Returns whether there was a knot at `from`; a
    /// non-finite `to` is refused and leaves the spline as it was.
    pub fn move_key(&mut self, from: f32, to: f32) -> Result<bool, SplineError> {
        if !self.has(from) {
            return Ok(false);
        }
        finite_time(to)?;
        match self.take(from) {
            Some((value, handles)) => self.set_with_handles(to, value, handles).map(|()| true),
            None => Ok(false),
        }
    }

    /// True when a knot sits at exactly `time`.
    pub fn has(&self, time: f32) -> bool {
        self.knots.has(time)
    }

    /// True when the spline has at least one knot.
    pub fn any(&self) -> bool {
        !self.knots.is_empty()
    }

    /// Knot times, ascending.
    pub fn keys(&self) -> &[f32] {
        self.knots.times()
    }

    /// Removes every knot.
    pub fn clear(&mut self) {
        self.knots.truncate(0);
        self.handles.clear();
        self.second.clear();
    }

    /// Removes the knots at `time` and after (Scotty3D's `crop`).
    pub fn crop(&mut self, time: f32) {
        let keep = self.knots.times.partition_point(|&t| t < time);
        self.knots.truncate(keep);
        self.handles.truncate(keep);
        self.rebuild();
    }

    /// The value at `time`. No knots: `T::default()`; before the first / after the
    /// last knot: the first / last value; NaN time: the first value.
    #[inline]
    pub fn at(&self, time: f32) -> T {
        self.eval(self.knots.locate(time), time)
    }

    /// [`Spline::at`] using and updating a playback cursor.
    #[inline]
    pub fn at_with(&self, time: f32, cursor: &mut Cursor) -> T {
        self.eval(self.knots.locate_from(time, cursor), time)
    }

    #[inline]
    fn eval(&self, loc: Location, time: f32) -> T {
        let v = &self.knots.values;
        match loc {
            Location::Empty => T::default(),
            Location::Before => v[0],
            Location::After => v[v.len() - 1],
            Location::Segment(k) => self.eval_segment(k, time),
        }
    }

    #[inline]
    pub(super) fn eval_segment(&self, k: usize, time: f32) -> T {
        let ts = &self.knots.times;
        let ps = &self.knots.values;
        let n = ts.len();
        let (t1, t2) = (ts[k], ts[k + 1]);
        let (p1, p2) = (ps[k], ps[k + 1]);
        let dt = t2 - t1;
        let u = (time - t1) / dt;
        match self.kind {
            Interpolation::Step => p1,
            Interpolation::Linear => p1 + (p2 - p1) * u,
            Interpolation::CatmullRom => {
                let (t0, p0) = if k > 0 {
                    (ts[k - 1], ps[k - 1])
                } else {
                    (t1 - dt, p1 - (p2 - p1))
                };
                let (t3, p3) = if k + 2 < n {
                    (ts[k + 2], ps[k + 2])
                } else {
                    (t2 + dt, p2 + (p2 - p1))
                };
                let m0 = (p2 - p0) * (dt / (t2 - t0));
                let m1 = (p3 - p1) * (dt / (t3 - t1));
                cubic_unit_spline(u, p1, p2, m0, m1)
            }
            Interpolation::CentripetalCatmullRom => {
                let p0 = if k > 0 { ps[k - 1] } else { p1 - (p2 - p1) };
                let p3 = if k + 2 < n { ps[k + 2] } else { p2 + (p2 - p1) };
                centripetal(u, p0, p1, p2, p3)
            }
            Interpolation::Hermite => {
                let m0 = self.handles[k][1] * dt;
                let m1 = self.handles[k + 1][0] * dt;
                cubic_unit_spline(u, p1, p2, m0, m1)
            }
            Interpolation::Bezier => {
                let c1 = self.handles[k][1];
                let c2 = self.handles[k + 1][0];
                let s = 1.0 - u;
                p1 * (s * s * s)
                    + c1 * (3.0 * s * s * u)
                    + c2 * (3.0 * s * u * u)
                    + p2 * (u * u * u)
            }
            Interpolation::NaturalCubic => {
                let a = (t2 - time) / dt;
                let b = 1.0 - a;
                let (m1, m2) = (self.second[k], self.second[k + 1]);
                p1 * a + p2 * b + (m1 * (a * a * a - a) + m2 * (b * b * b - b)) * (dt * dt / 6.0)
            }
            Interpolation::BSpline => {
                let q0 = if k > 0 { ps[k - 1] } else { p1 - (p2 - p1) };
                let q3 = if k + 2 < n { ps[k + 2] } else { p2 + (p2 - p1) };
                let (u2, u3) = (u * u, u * u * u);
                let s = 1.0 - u;
                let b0 = s * s * s / 6.0;
                let b1 = (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0;
                let b2 = (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0;
                let b3 = u3 / 6.0;
                q0 * b0 + p1 * b1 + p2 * b2 + q3 * b3
            }
        }
    }

    /// Recomputes derived data after an edit (only natural cubic has any).
    fn rebuild(&mut self) {
        self.second.clear();
        if self.kind != Interpolation::NaturalCubic {
            return;
        }
        let ts = &self.knots.times;
        let ps = &self.knots.values;
        let n = ts.len();
        self.second.resize(n, T::default());
        if n < 3 {
            return;
        }
        // Thomas algorithm on the tridiagonal system for interior second derivatives
        // (natural ends: M_0 = M_{n-1} = 0).
        let m = n - 2;
        let mut c_prime = vec![0.0f32; m];
        let mut d_prime = vec![T::default(); m];
        for i in 0..m {
            let j = i + 1;
            let h0 = ts[j] - ts[j - 1];
            let h1 = ts[j + 1] - ts[j];
            let a = h0;
            let b = 2.0 * (h0 + h1);
            let c = h1;
            let d = ((ps[j + 1] - ps[j]) * (1.0 / h1) - (ps[j] - ps[j - 1]) * (1.0 / h0)) * 6.0;
            if i == 0 {
                c_prime[i] = c / b;
                d_prime[i] = d * (1.0 / b);
            } else {
                let denom = b - a * c_prime[i - 1];
                c_prime[i] = c / denom;
                d_prime[i] = (d - d_prime[i - 1] * a) * (1.0 / denom);
            }
        }
        let mut next = T::default();
        for i in (0..m).rev() {
            let x = d_prime[i] - next * c_prime[i];
            self.second[i + 1] = x;
            next = x;
        }
    }
}

pub(super) fn default_handles<T: Interpolant>(kind: Interpolation, value: T) -> [T; 2] {
    match kind {
        Interpolation::Bezier => [value, value],
        _ => [T::default(), T::default()],
    }
}

pub(super) fn check_knot<T: Interpolant>(
    index: usize,
    time: f32,
    v: T,
    h: [T; 2],
) -> Result<(), SplineError> {
    if !time.is_finite() {
        return Err(SplineError::NonFiniteTime { index, time });
    }
    if !(v.all_finite() && h[0].all_finite() && h[1].all_finite()) {
        return Err(SplineError::NonFiniteValue { index, time });
    }
    Ok(())
}

/// Barry-Goldman evaluation of a centripetal Catmull-Rom segment from `p1` (u = 0)
/// to `p2` (u = 1).
#[inline]
pub(super) fn centripetal<T: Interpolant>(u: f32, p0: T, p1: T, p2: T, p3: T) -> T {
    // Knot spacing sqrt(distance); a floor keeps coincident points from dividing by zero.
    let step = |a: T, b: T| (b - a).norm().sqrt().max(1e-6);
    let s0 = 0.0;
    let s1 = s0 + step(p0, p1);
    let s2 = s1 + step(p1, p2);
    let s3 = s2 + step(p2, p3);
    let s = s1 + (s2 - s1) * u;
    let lerp =
        |a: T, b: T, sa: f32, sb: f32| a * ((sb - s) / (sb - sa)) + b * ((s - sa) / (sb - sa));
    let a1 = lerp(p0, p1, s0, s1);
    let a2 = lerp(p1, p2, s1, s2);
    let a3 = lerp(p2, p3, s2, s3);
    let b1 = lerp(a1, a2, s0, s2);
    let b2 = lerp(a2, a3, s1, s3);
    lerp(b1, b2, s1, s2)
}

/// Samples `tracks[i]` at `time` into `out[i]`, each with its own cursor.
/// The three slices must have the same length (shorter ones bound the work).
pub fn sample_tracks<T: Interpolant>(
    tracks: &[Spline<T>],
    time: f32,
    cursors: &mut [Cursor],
    out: &mut [T],
) {
    for ((s, c), o) in tracks.iter().zip(cursors.iter_mut()).zip(out.iter_mut()) {
        *o = s.at_with(time, c);
    }
}
