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

use glam::{Mat4, Quat, Vec2, Vec3, Vec3A, Vec4};
use std::ops::{Add, Mul, Sub};

/// Errors from building or editing a spline.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SplineError {
    /// A knot time was NaN or infinite.
    #[error("knot {index}: time {time} is not finite")]
    NonFiniteTime {
        /// Position of the knot in the input (or 0 for a single `set`).
        index: usize,
        /// The offending time.
        time: f32,
    },
    /// A knot value (or tangent / control point) had a NaN or infinite component.
    #[error("knot {index} at time {time}: value is not finite")]
    NonFiniteValue {
        /// Position of the knot in the input (or 0 for a single `set`).
        index: usize,
        /// Time of the knot.
        time: f32,
    },
    /// Two knots in one batch had the same time.
    #[error("knots {first} and {second} share the time {time}")]
    DuplicateTime {
        /// Index of the first knot with that time.
        first: usize,
        /// Index of the second knot with that time.
        second: usize,
        /// The shared time.
        time: f32,
    },
}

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

/// Knot times in ascending order with one value per knot; shared by every spline type.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Knots<V> {
    times: Vec<f32>,
    values: Vec<V>,
}

impl<V: Copy> Knots<V> {
    /// Number of knots.
    #[inline]
    pub fn len(&self) -> usize {
        self.times.len()
    }
    /// True when there are no knots.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }
    /// Knot times, ascending.
    #[inline]
    pub fn times(&self) -> &[f32] {
        &self.times
    }
    /// Knot values, in time order.
    #[inline]
    pub fn values(&self) -> &[V] {
        &self.values
    }
    /// Index of the knot at exactly `time`, if any.
    pub fn find(&self, time: f32) -> Option<usize> {
        self.times.binary_search_by(|t| t.total_cmp(&time)).ok()
    }
    /// True when a knot sits at exactly `time`.
    #[inline]
    pub fn has(&self, time: f32) -> bool {
        self.find(time).is_some()
    }
    /// Removes the knot at exactly `time`: the index it had and its value.
    fn take(&mut self, time: f32) -> Option<(usize, V)> {
        let i = self.find(time)?;
        let v = self.values[i];
        self.remove(i);
        Some((i, v))
    }
    /// Moves the knot at exactly `from` to `to` (replacing a knot there). Returns
    /// whether there was a knot at `from`; a non-finite `to` changes nothing.
    fn move_knot(&mut self, from: f32, to: f32) -> Result<bool, SplineError> {
        if !self.has(from) {
            return Ok(false);
        }
        finite_time(to)?;
        if let Some((_, v)) = self.take(from) {
            self.insert(to, v);
        }
        Ok(true)
    }
    /// Inserts or replaces the knot at `time`; returns its index.
    fn insert(&mut self, time: f32, value: V) -> usize {
        match self.times.binary_search_by(|t| t.total_cmp(&time)) {
            Ok(i) => {
                self.values[i] = value;
                i
            }
            Err(i) => {
                self.times.insert(i, time);
                self.values.insert(i, value);
                i
            }
        }
    }
    fn remove(&mut self, index: usize) {
        self.times.remove(index);
        self.values.remove(index);
    }
    fn truncate(&mut self, len: usize) {
        self.times.truncate(len);
        self.values.truncate(len);
    }
    /// Where `time` falls among the knots; see [`locate`].
    #[inline]
    pub fn locate(&self, time: f32) -> Location {
        locate(&self.times, time)
    }
    /// [`Knots::locate`] starting from a cursor; see [`locate_from`].
    #[inline]
    pub fn locate_from(&self, time: f32, cursor: &mut Cursor) -> Location {
        locate_from(&self.times, time, cursor)
    }
}

/// Where `time` falls in ascending `times`: before the first, after the last, or
/// inside segment `k` (from `times[k]` to `times[k + 1]`, with
/// `times[k] <= time < times[k + 1]`). NaN counts as before the first knot.
#[inline]
pub fn locate(times: &[f32], time: f32) -> Location {
    let n = times.len();
    if n == 0 {
        return Location::Empty;
    }
    if !(time > times[0]) {
        return Location::Before;
    }
    if time >= times[n - 1] {
        return Location::After;
    }
    Location::Segment(times.partition_point(|&t| t <= time) - 1)
}

/// [`locate`] starting from the segment a cursor remembers, and updating it: the
/// same segment or the next one (forward playback) costs no search.
#[inline]
pub fn locate_from(times: &[f32], time: f32, cursor: &mut Cursor) -> Location {
    let n = times.len();
    let k = cursor.segment as usize;
    if k + 1 < n {
        let (t1, t2) = (times[k], times[k + 1]);
        // At exactly the first knot, `locate` says `Before`: so must the cursor, or the
        // two would give values a rounding apart.
        if time >= t1 && time < t2 && (k > 0 || time > t1) {
            return Location::Segment(k);
        }
        if k + 2 < n && time >= t2 && time < times[k + 2] {
            cursor.segment = (k + 1) as u32;
            return Location::Segment(k + 1);
        }
    }
    let loc = locate(times, time);
    if let Location::Segment(s) = loc {
        cursor.segment = s as u32;
    }
    loc
}

/// Result of [`Knots::locate`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    /// No knots.
    Empty,
    /// At or before the first knot (or NaN).
    Before,
    /// At or after the last knot.
    After,
    /// Strictly inside the spline, in the segment starting at this knot.
    Segment(usize),
}

/// Remembers the segment of the last sample, so monotonic playback finds the next
/// one in constant time. One cursor per track; any cursor works with any spline
/// (a stale one only costs a search).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Cursor {
    segment: u32,
}

/// A keyframed channel of values of type `T`.
#[derive(Debug, Clone, PartialEq)]
pub struct Spline<T: Interpolant> {
    kind: Interpolation,
    knots: Knots<T>,
    /// Per knot `[in, out]`: tangents for [`Interpolation::Hermite`], control points
    /// for [`Interpolation::Bezier`]; unused by the other kinds.
    handles: Vec<[T; 2]>,
    /// Second derivatives for [`Interpolation::NaturalCubic`], rebuilt on every edit.
    second: Vec<T>,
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
    fn eval_segment(&self, k: usize, time: f32) -> T {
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

/// Input indices in ascending time order; two equal times are an error naming both.
/// A time that can be a key.
fn finite_time(time: f32) -> Result<(), SplineError> {
    if time.is_finite() {
        Ok(())
    } else {
        Err(SplineError::NonFiniteTime { index: 0, time })
    }
}

fn time_order(times: impl Iterator<Item = f32>) -> Result<Vec<usize>, SplineError> {
    let times: Vec<f32> = times.collect();
    let mut order: Vec<usize> = (0..times.len()).collect();
    order.sort_by(|&a, &b| times[a].total_cmp(&times[b]).then(a.cmp(&b)));
    for w in order.windows(2) {
        if times[w[0]] == times[w[1]] {
            return Err(SplineError::DuplicateTime {
                first: w[0],
                second: w[1],
                time: times[w[0]],
            });
        }
    }
    Ok(order)
}

fn default_handles<T: Interpolant>(kind: Interpolation, value: T) -> [T; 2] {
    match kind {
        Interpolation::Bezier => [value, value],
        _ => [T::default(), T::default()],
    }
}

fn check_knot<T: Interpolant>(index: usize, time: f32, v: T, h: [T; 2]) -> Result<(), SplineError> {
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
fn centripetal<T: Interpolant>(u: f32, p0: T, p1: T, p2: T, p3: T) -> T {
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

/// Holds the last key (Scotty3D's `Spline<bool>`); `false` with no knots.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepSpline<V> {
    knots: Knots<V>,
}

impl<V: Copy + Default> StepSpline<V> {
    /// Sets the value at `time`.
    pub fn set(&mut self, time: f32, value: V) -> Result<(), SplineError> {
        finite_time(time)?;
        self.knots.insert(time, value);
        Ok(())
    }
    /// The knots.
    pub fn knots(&self) -> &Knots<V> {
        &self.knots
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
    /// The value of the last knot at or before `time` (the first before it; default when empty).
    pub fn at(&self, time: f32) -> V {
        let v = &self.knots.values;
        match self.knots.locate(time) {
            Location::Empty => V::default(),
            Location::Before => v[0],
            Location::After => v[v.len() - 1],
            Location::Segment(k) => v[k],
        }
    }
}

/// How many tracks ahead [`BakedTracks::sample_all`] prefetches.
const PREFETCH_AHEAD: usize = 8;

/// A cache hint; never dereferences `p`, so any address is allowed.
#[inline(always)]
fn prefetch<P>(p: *const P) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: prefetch is only a hint; it does not access memory architecturally and
    // cannot fault, whatever the address.
    unsafe {
        std::arch::x86_64::_mm_prefetch(p as *const i8, std::arch::x86_64::_MM_HINT_T0);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// One baked segment: `value(u) = ((c[0]·u + c[1])·u + c[2])·u + c[3]` with
/// `u = (time - start) · inv_dt`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct BakedSegment<T> {
    c: [T; 4],
    inv_dt: f32,
}

/// Many tracks baked for playback: every segment of every track as cubic coefficients
/// in one contiguous array, knot times in another, so sampling all tracks at one time
/// streams through memory. Any [`Interpolation`] kind bakes exactly (each is a cubic
/// per segment), up to float rounding against [`Spline::at`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BakedTracks<T: Interpolant> {
    /// Start of track `i`'s knot times in `times`; its segments start at `knot_start[i] - i`.
    knot_start: Vec<u32>,
    times: Vec<f32>,
    segments: Vec<BakedSegment<T>>,
    /// Value before the first and after the last knot of each track.
    ends: Vec<[T; 2]>,
}

impl<T: Interpolant> BakedTracks<T> {
    /// Bakes a set of splines (kept in order: track `i` is `splines[i]`).
    pub fn new(splines: &[Spline<T>]) -> Self {
        let mut baked = Self {
            knot_start: Vec::with_capacity(splines.len() + 1),
            ..Default::default()
        };
        for s in splines {
            baked.knot_start.push(baked.times.len() as u32);
            let ts = s.knots.times();
            let vs = s.knots.values();
            baked.times.extend_from_slice(ts);
            baked.ends.push(match vs {
                [] => [T::default(); 2],
                [first, .., last] => [*first, *last],
                [only] => [*only; 2],
            });
            for k in 0..ts.len().saturating_sub(1) {
                let (t1, t2) = (ts[k], ts[k + 1]);
                let at = |u: f32| s.eval_segment(k, t1 + (t2 - t1) * u);
                // Kinds through their knots end each segment exactly on the next knot.
                let f3 = match s.kind {
                    Interpolation::Step | Interpolation::BSpline => at(1.0),
                    _ => vs[k + 1],
                };
                // The cubic through four samples (u = 0, 1/3, 2/3, 1), in power form.
                let (f0, f1, f2) = (at(0.0), at(1.0 / 3.0), at(2.0 / 3.0));
                let c3 = f0;
                let c2 = (f0 * -11.0 + f1 * 18.0 - f2 * 9.0 + f3 * 2.0) * 0.5;
                let c1 = (f0 * 2.0 - f1 * 5.0 + f2 * 4.0 - f3) * 4.5;
                let c0 = (f0 * -1.0 + f1 * 3.0 - f2 * 3.0 + f3) * 4.5;
                baked.segments.push(BakedSegment {
                    c: [c0, c1, c2, c3],
                    inv_dt: 1.0 / (t2 - t1),
                });
            }
        }
        baked.knot_start.push(baked.times.len() as u32);
        baked
    }

    /// Number of tracks.
    pub fn len(&self) -> usize {
        self.ends.len()
    }

    /// True when there are no tracks.
    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }

    /// Samples track `i` at `time` with its cursor (NaN time gives the first value).
    #[inline]
    pub fn sample(&self, track: usize, time: f32, cursor: &mut Cursor) -> T {
        let (a, b) = (
            self.knot_start[track] as usize,
            self.knot_start[track + 1] as usize,
        );
        let ts = &self.times[a..b];
        let ends = self.ends[track];
        let k = match locate_from(ts, time, cursor) {
            Location::Empty | Location::Before => return ends[0],
            Location::After => return ends[1],
            Location::Segment(k) => k,
        };
        let seg = &self.segments[a - track + k];
        let u = (time - ts[k]) * seg.inv_dt;
        ((seg.c[0] * u + seg.c[1]) * u + seg.c[2]) * u + seg.c[3]
    }

    /// Samples every track at `time` into `out`, one cursor per track.
    pub fn sample_all(&self, time: f32, cursors: &mut [Cursor], out: &mut [T]) {
        let n = self.len().min(cursors.len()).min(out.len());
        for i in 0..n {
            // Tracks' segments are ~1 KiB apart at unpredictable offsets: ask for a later
            // track's likely segment (its cursor) now, so it is cached when we get there.
            if let Some(j) = (i + PREFETCH_AHEAD < n).then_some(i + PREFETCH_AHEAD) {
                let k = self.knot_start[j] as usize;
                let seg = (k - j + cursors[j].segment as usize)
                    .min(self.segments.len().saturating_sub(1));
                prefetch(
                    self.times
                        .as_ptr()
                        .wrapping_add(k + cursors[j].segment as usize),
                );
                prefetch(self.segments.as_ptr().wrapping_add(seg));
            }
            out[i] = self.sample(i, time, &mut cursors[i]);
        }
    }
}
