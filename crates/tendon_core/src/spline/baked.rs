//! Many tracks baked together for playback: each segment's cubic coefficients stored
//! contiguously, sampled with a cursor per track and prefetched ahead.

use super::curve::{Interpolant, Interpolation, Spline};
use super::knots::{Cursor, Location, locate_from};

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
