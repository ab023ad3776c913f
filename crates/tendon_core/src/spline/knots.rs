//! Knots: a channel's times and values sorted by time, and finding where a time falls
//! among them (by search, or from a [`Cursor`] that remembers the last segment).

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

/// Knot times in ascending order with one value per knot; shared by every spline type.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Knots<V> {
    pub(super) times: Vec<f32>,
    pub(super) values: Vec<V>,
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
    pub(super) fn take(&mut self, time: f32) -> Option<(usize, V)> {
        let i = self.find(time)?;
        let v = self.values[i];
        self.remove(i);
        Some((i, v))
    }
    /// Moves the knot at exactly `from` to `to` (replacing a knot there). Returns
    /// whether there was a knot at `from`; a non-finite `to` changes nothing.
    pub(super) fn move_knot(&mut self, from: f32, to: f32) -> Result<bool, SplineError> {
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
    pub(super) fn insert(&mut self, time: f32, value: V) -> usize {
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
    pub(super) fn remove(&mut self, index: usize) {
        self.times.remove(index);
        self.values.remove(index);
    }
    pub(super) fn truncate(&mut self, len: usize) {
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
    pub(super) segment: u32,
}

/// Input indices in ascending time order; two equal times are an error naming both.
/// A time that can be a key.
pub(super) fn finite_time(time: f32) -> Result<(), SplineError> {
    if time.is_finite() {
        Ok(())
    } else {
        Err(SplineError::NonFiniteTime { index: 0, time })
    }
}

pub(super) fn time_order(times: impl Iterator<Item = f32>) -> Result<Vec<usize>, SplineError> {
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
