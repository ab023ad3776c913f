//! Step channels over any value (an on/off flag): each key holds until the next.

use super::knots::{Knots, Location, SplineError, finite_time};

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
