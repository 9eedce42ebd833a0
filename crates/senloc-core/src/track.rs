//! Target tracks: time-ordered 3-D samples with linear interpolation, and the report's
//! parametric constant-velocity leg.

use crate::error::CoreError;

/// Anything that knows where the target was at a time.
///
/// `z` is the target's height above the sensors' ground plane.
pub trait Trajectory {
    /// Position (x, y, z) at time `t` (s).
    fn position(&self, t: f64) -> [f64; 3];
    /// Velocity (vx, vy, vz) at time `t` (m/s).
    fn velocity(&self, t: f64) -> [f64; 3];
    /// The span of times the track is known over; infinite for a leg.
    fn span(&self) -> (f64, f64);
    /// An upper bound of the target's speed over the whole track (m/s).
    fn max_speed(&self) -> f64;
}

/// A constant-velocity leg: the 1975 report's parametric track (SIMULATE's ALA, XA, YA,
/// ZA, TA, VA): at time `t_ref` the target is at (`x_ref`, `y_ref`), height `z`, and it
/// moves at `speed` along compass `course` (radians).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    pub course: f64,
    pub speed: f64,
    pub x_ref: f64,
    pub y_ref: f64,
    pub t_ref: f64,
    pub z: f64,
}

impl Leg {
    /// Horizontal velocity (vx, vy).
    pub fn velocity_xy(&self) -> [f64; 2] {
        [
            self.speed * self.course.sin(),
            self.speed * self.course.cos(),
        ]
    }
}

impl Trajectory for Leg {
    fn position(&self, t: f64) -> [f64; 3] {
        let d = self.speed * (t - self.t_ref);
        [
            self.x_ref + d * self.course.sin(),
            self.y_ref + d * self.course.cos(),
            self.z,
        ]
    }
    fn velocity(&self, _t: f64) -> [f64; 3] {
        let [vx, vy] = self.velocity_xy();
        [vx, vy, 0.0]
    }
    fn span(&self) -> (f64, f64) {
        (f64::NEG_INFINITY, f64::INFINITY)
    }
    fn max_speed(&self) -> f64 {
        self.speed.abs()
    }
}

/// One sample of a sampled track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackSample {
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// A track known at sample times, linearly interpolated between them.
///
/// Outside its span the track is extrapolated along its end segments; callers check the
/// span where that matters (a report outside the span is an input error).
#[derive(Debug, Clone, PartialEq)]
pub struct SampledTrack {
    samples: Vec<TrackSample>,
    /// Velocity of each segment (samples[i] to samples[i+1]), kept because the emission
    /// solver asks for it millions of times.
    velocities: Vec<[f64; 3]>,
    max_speed: f64,
    /// The segments longer than the largest gap allowed, in time order: the track there
    /// is a straight line between two fixes, a guess that no report may rest on.
    long_gaps: Vec<usize>,
    /// The standard deviation (m, per horizontal axis) of the fixes' common error, where
    /// it is known (a GPS log's HDOP): see [`SampledTrack::with_position_sigma`].
    position_sigma: Option<f64>,
    /// The largest gap allowed (s), where one was given: see [`SampledTrack::with_max_gap`].
    max_gap: Option<f64>,
}

/// How far (s) beyond either end of a sampled track an emission may fall and still be
/// used, the track extrapolated along its end segment: one second, the interval of a
/// common GPS log, so that an emission a moment before the first fix (or after the last)
/// is not lost, while no report rests on a guess of more than one fix.
pub const END_ALLOWANCE_S: f64 = 1.0;

/// Where a time falls outside what a track knows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Uncovered {
    /// More than [`END_ALLOWANCE_S`] before the first sample at `start`.
    BeforeStart { start: f64 },
    /// More than [`END_ALLOWANCE_S`] after the last sample at `end`.
    AfterEnd { end: f64 },
    /// Inside a gap between fixes at `from` and `to` longer than the largest allowed.
    InGap { from: f64, to: f64 },
}

impl SampledTrack {
    /// Builds a track from samples in strictly increasing time order.
    ///
    /// Errors name the offending sample index (0-based); readers of files turn it into a
    /// line number.
    pub fn new(samples: Vec<TrackSample>) -> Result<Self, CoreError> {
        if samples.len() < 2 {
            return Err(CoreError::Track(format!(
                "{} sample(s); a track needs at least 2",
                samples.len()
            )));
        }
        for (i, s) in samples.iter().enumerate() {
            if ![s.t, s.x, s.y, s.z].iter().all(|v| v.is_finite()) {
                return Err(CoreError::Track(format!("sample {i} is not finite")));
            }
        }
        for (i, w) in samples.windows(2).enumerate() {
            if w[1].t - w[0].t <= 0.0 {
                return Err(CoreError::Track(format!(
                    "sample {} (t = {}) does not come after sample {} (t = {}): times must \
                     increase strictly",
                    i + 1,
                    w[1].t,
                    i,
                    w[0].t
                )));
            }
        }
        let velocities = velocities_of(&samples);
        Ok(SampledTrack {
            max_speed: max_speed_of(0.0, &samples),
            samples,
            velocities,
            long_gaps: Vec::new(),
            position_sigma: None,
            max_gap: None,
        })
    }

    /// Adds samples, in any order, in place: the track becomes the one
    /// [`SampledTrack::new`] builds of all the samples, with the same largest gap and
    /// position error, to the bit. Samples after the last cost their own number of steps
    /// (a log that grows), others a rebuild of the track. A sample that is not finite or
    /// whose time the track (or another new sample) has already is refused, and nothing
    /// changes.
    ///
    /// Returns the spans of time over which the track's position or velocity may have
    /// changed, in order, disjoint, both ends included: from the sample before each new one
    /// to the one after it, unbounded where a new sample is the first or the last.
    pub fn insert_samples(
        &mut self,
        mut new: Vec<TrackSample>,
    ) -> Result<Vec<(f64, f64)>, CoreError> {
        for (i, s) in new.iter().enumerate() {
            if ![s.t, s.x, s.y, s.z].iter().all(|v| v.is_finite()) {
                return Err(CoreError::Track(format!("new sample {i} is not finite")));
            }
        }
        new.sort_by(|a, b| a.t.total_cmp(&b.t));
        let repeated = new.windows(2).find(|w| w[0].t == w[1].t).map(|w| w[0].t);
        let repeated = repeated.or_else(|| {
            new.iter()
                .find(|s| {
                    self.samples
                        .binary_search_by(|p| p.t.total_cmp(&s.t))
                        .is_ok()
                })
                .map(|s| s.t)
        });
        if let Some(t) = repeated {
            return Err(CoreError::Track(format!(
                "a new sample repeats the time t = {t}: times must increase strictly"
            )));
        }
        let Some(first) = new.first() else {
            return Ok(Vec::new());
        };
        let n = self.samples.len();
        if first.t > self.samples[n - 1].t {
            // A log that grows: only the new segments are computed, as `new` computes
            // each segment on its own.
            let from = n - 1;
            self.samples.extend(new);
            let tail = &self.samples[from..];
            self.max_speed = max_speed_of(self.max_speed, tail);
            self.velocities.extend(velocities_of(tail));
            if let Some(g) = self.max_gap {
                self.long_gaps
                    .extend(gaps_of(tail, g).into_iter().map(|i| i + from));
            }
            return Ok(vec![(self.samples[from].t, f64::INFINITY)]);
        }
        let old = std::mem::take(&mut self.samples);
        let mut merged: Vec<(TrackSample, bool)> = Vec::with_capacity(old.len() + new.len());
        let (mut a, mut b) = (old.into_iter().peekable(), new.into_iter().peekable());
        loop {
            let take_new = match (a.peek(), b.peek()) {
                (Some(x), Some(y)) => y.t < x.t,
                (None, Some(_)) => true,
                (Some(_), None) => false,
                (None, None) => break,
            };
            let next = if take_new { b.next() } else { a.next() };
            if let Some(s) = next {
                merged.push((s, take_new));
            }
        }
        let mut changed: Vec<(f64, f64)> = Vec::new();
        for (i, _) in merged.iter().enumerate().filter(|(_, (_, added))| *added) {
            let lo = if i == 0 {
                f64::NEG_INFINITY
            } else {
                merged[i - 1].0.t
            };
            let hi = merged.get(i + 1).map_or(f64::INFINITY, |s| s.0.t);
            match changed.last_mut() {
                Some(last) if lo <= last.1 => last.1 = last.1.max(hi),
                _ => changed.push((lo, hi)),
            }
        }
        let samples: Vec<TrackSample> = merged.into_iter().map(|(s, _)| s).collect();
        self.max_speed = max_speed_of(0.0, &samples);
        self.velocities = velocities_of(&samples);
        self.long_gaps = self.max_gap.map_or_else(Vec::new, |g| gaps_of(&samples, g));
        self.samples = samples;
        Ok(changed)
    }

    /// The track with the standard deviation (m, per horizontal axis) of its fixes'
    /// common error: a GPS offset that stays over a pass, which does not average out over
    /// its reports but moves the answer one for one.
    pub fn with_position_sigma(mut self, sigma: f64) -> Self {
        self.set_position_sigma(sigma);
        self
    }

    /// Sets the fixes' common error in place: see [`SampledTrack::with_position_sigma`].
    pub fn set_position_sigma(&mut self, sigma: f64) {
        self.position_sigma = (sigma.is_finite() && sigma >= 0.0).then_some(sigma);
    }

    /// The fixes' common error, where known.
    pub fn position_sigma(&self) -> Option<f64> {
        self.position_sigma
    }

    /// The track with the segments longer than `max_gap` (s) marked as gaps: emissions in
    /// them are [`Uncovered::InGap`]. A `max_gap` that is not a positive number marks none.
    pub fn with_max_gap(mut self, max_gap: f64) -> Self {
        // Kept, so that samples added later are judged by it too.
        self.max_gap = (max_gap > 0.0).then_some(max_gap);
        self.long_gaps = self
            .max_gap
            .map_or_else(Vec::new, |g| gaps_of(&self.samples, g));
        self
    }

    /// The gaps marked by [`SampledTrack::with_max_gap`], as (from, to) times.
    pub fn long_gaps(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.long_gaps
            .iter()
            .map(|&i| (self.samples[i].t, self.samples[i + 1].t))
    }

    /// Whether the track knows where the target was at `t`: within its span (and
    /// [`END_ALLOWANCE_S`] beyond its ends), and not in a long gap.
    pub fn uncovered(&self, t: f64) -> Option<Uncovered> {
        let (start, end) = self.span();
        if t < start - END_ALLOWANCE_S {
            return Some(Uncovered::BeforeStart { start });
        }
        if t > end + END_ALLOWANCE_S {
            return Some(Uncovered::AfterEnd { end });
        }
        if self.long_gaps.is_empty() {
            return None;
        }
        let i = self.segment_of(t);
        let (from, to) = (self.samples[i].t, self.samples[i + 1].t);
        (self.long_gaps.binary_search(&i).is_ok() && t > from && t < to)
            .then_some(Uncovered::InGap { from, to })
    }

    /// The samples, in time order.
    pub fn samples(&self) -> &[TrackSample] {
        &self.samples
    }

    /// The velocity of segment `i` (from sample i to sample i + 1).
    pub fn segment_velocity(&self, i: usize) -> [f64; 3] {
        self.velocities[i]
    }

    /// Position and velocity at `t` with one search.
    pub fn state(&self, t: f64) -> ([f64; 3], [f64; 3]) {
        let i = self.segment_of(t);
        let a = &self.samples[i];
        let v = self.velocities[i];
        let f = t - a.t;
        ([a.x + f * v[0], a.y + f * v[1], a.z + f * v[2]], v)
    }

    /// Index `i` of the segment `[samples[i], samples[i+1]]` that serves time `t`
    /// (end segments serve the times beyond the span).
    pub fn segment_of(&self, t: f64) -> usize {
        let n = self.samples.len();
        // First sample strictly after t; the segment starts one before it.
        let k = self.samples.partition_point(|s| s.t <= t);
        k.clamp(1, n - 1) - 1
    }

    /// [`SampledTrack::segment_of`] searched from segment `near` (a cursor: the answer of
    /// a nearby time, as a sensor's reports in time order give), in steps that double
    /// away from it: a few comparisons where `t` is near, never more than twice the
    /// binary search's. Any `near` gives the same answer as `segment_of`.
    pub fn segment_near(&self, t: f64, near: usize) -> usize {
        if t.is_nan() {
            return self.segment_of(t);
        }
        let smp = &self.samples;
        let last = smp.len() - 2;
        let k = near.min(last);
        // Segment i serves t where (i == 0 or t_i <= t) and (i == last or t < t_i+1).
        let starts_before = |i: usize| i == 0 || smp[i].t <= t;
        let ends_after = |i: usize| i == last || t < smp[i + 1].t;
        if starts_before(k) {
            if ends_after(k) {
                return k;
            }
            // Later: gallop up to a segment that ends after t, then bisect.
            let (mut lo, mut step) = (k + 1, 1);
            let mut hi = loop {
                let h = (k + step).min(last);
                if ends_after(h) {
                    break h;
                }
                lo = h + 1;
                step *= 2;
            };
            // The answer lies in [lo, hi]: the first segment that ends after t.
            while lo < hi {
                let m = lo + (hi - lo) / 2;
                if ends_after(m) {
                    hi = m;
                } else {
                    lo = m + 1;
                }
            }
            hi
        } else {
            // Earlier: gallop down to a segment that starts before t, then bisect.
            let (mut hi, mut step) = (k - 1, 1);
            let mut lo = loop {
                let l = k.saturating_sub(step);
                if starts_before(l) {
                    break l;
                }
                hi = l - 1;
                step *= 2;
            };
            // The answer lies in [lo, hi]: the last segment that starts before t.
            while lo < hi {
                let m = lo + (hi - lo).div_ceil(2);
                if starts_before(m) {
                    lo = m;
                } else {
                    hi = m - 1;
                }
            }
            lo
        }
    }

    /// [`SampledTrack::state`] with the search started at segment `near`
    /// ([`SampledTrack::segment_near`]); returns the segment beside the state.
    pub fn state_near(&self, t: f64, near: usize) -> ([f64; 3], [f64; 3], usize) {
        let i = self.segment_near(t, near);
        let a = &self.samples[i];
        let v = self.velocities[i];
        let f = t - a.t;
        ([a.x + f * v[0], a.y + f * v[1], a.z + f * v[2]], v, i)
    }
}

impl SampledTrack {
    /// The position at `t` on segment `i` (the one [`SampledTrack::segment_of`] gives, or
    /// its neighbour's line beyond it): interpolated between the segment's samples.
    pub fn position_on(&self, t: f64, i: usize) -> [f64; 3] {
        let (a, b) = (&self.samples[i], &self.samples[i + 1]);
        let f = (t - a.t) / (b.t - a.t);
        [
            a.x + f * (b.x - a.x),
            a.y + f * (b.y - a.y),
            a.z + f * (b.z - a.z),
        ]
    }
}

impl Trajectory for SampledTrack {
    fn position(&self, t: f64) -> [f64; 3] {
        self.position_on(t, self.segment_of(t))
    }
    fn velocity(&self, t: f64) -> [f64; 3] {
        self.velocities[self.segment_of(t)]
    }
    fn span(&self) -> (f64, f64) {
        (self.samples[0].t, self.samples[self.samples.len() - 1].t)
    }
    fn max_speed(&self) -> f64 {
        self.max_speed
    }
}

/// The largest of `start` and the speeds of the segments of `samples`: the max is taken
/// in any order with the same result, so a track that grows folds in its new segments.
fn max_speed_of(start: f64, samples: &[TrackSample]) -> f64 {
    samples.windows(2).fold(start, |m, w| {
        let dt = w[1].t - w[0].t;
        let d = ((w[1].x - w[0].x).powi(2) + (w[1].y - w[0].y).powi(2) + (w[1].z - w[0].z).powi(2))
            .sqrt();
        m.max(d / dt)
    })
}

/// The segments of `samples` longer than `max_gap` (s), by index.
fn gaps_of(samples: &[TrackSample], max_gap: f64) -> Vec<usize> {
    samples
        .windows(2)
        .enumerate()
        .filter(|(_, w)| w[1].t - w[0].t > max_gap)
        .map(|(i, _)| i)
        .collect()
}

fn velocities_of(samples: &[TrackSample]) -> Vec<[f64; 3]> {
    samples
        .windows(2)
        .map(|w| {
            let dt = w[1].t - w[0].t;
            [
                (w[1].x - w[0].x) / dt,
                (w[1].y - w[0].y) / dt,
                (w[1].z - w[0].z) / dt,
            ]
        })
        .collect()
}

/// A track of either kind.
#[derive(Debug, Clone, PartialEq)]
pub enum Track {
    Leg(Leg),
    Sampled(SampledTrack),
}

impl Track {
    /// The standard deviation (m, per axis) of the track's common position error, where
    /// it is known; none for a leg.
    pub fn position_sigma(&self) -> Option<f64> {
        match self {
            Track::Leg(_) => None,
            Track::Sampled(s) => s.position_sigma(),
        }
    }

    /// Whether the track knows where the target was at `t` (a leg always does); see
    /// [`SampledTrack::uncovered`].
    pub fn uncovered(&self, t: f64) -> Option<Uncovered> {
        match self {
            Track::Leg(_) => None,
            Track::Sampled(s) => s.uncovered(t),
        }
    }

    /// Whether the track covers every one of `times` ([`Track::uncovered`] is none for
    /// each). On a track without long gaps that is their least and greatest within its
    /// span and the allowance, told by a comparison a time rather than a test each (a NaN
    /// time, which [`Track::uncovered`] calls covered, is passed over by both).
    pub fn covers_all(&self, times: impl IntoIterator<Item = f64>) -> bool {
        match self {
            Track::Leg(_) => true,
            Track::Sampled(s) if s.long_gaps.is_empty() => {
                let (lo, hi) = times
                    .into_iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| {
                        (lo.min(t), hi.max(t))
                    });
                let (start, end) = s.span();
                lo >= start - END_ALLOWANCE_S && hi <= end + END_ALLOWANCE_S
            }
            Track::Sampled(s) => times.into_iter().all(|t| s.uncovered(t).is_none()),
        }
    }

    /// Shifts the whole track by (dx, dy): used by invariance tests and by the simulator's
    /// input errors.
    pub fn translated(&self, dx: f64, dy: f64) -> Track {
        match self {
            Track::Leg(l) => Track::Leg(Leg {
                x_ref: l.x_ref + dx,
                y_ref: l.y_ref + dy,
                ..*l
            }),
            Track::Sampled(s) => Track::Sampled(SampledTrack {
                samples: s
                    .samples
                    .iter()
                    .map(|p| TrackSample {
                        x: p.x + dx,
                        y: p.y + dy,
                        ..*p
                    })
                    .collect(),
                velocities: s.velocities.clone(),
                max_speed: s.max_speed,
                long_gaps: s.long_gaps.clone(),
                position_sigma: s.position_sigma,
                max_gap: s.max_gap,
            }),
        }
    }
}

impl Trajectory for Track {
    fn position(&self, t: f64) -> [f64; 3] {
        match self {
            Track::Leg(l) => l.position(t),
            Track::Sampled(s) => s.position(t),
        }
    }
    fn velocity(&self, t: f64) -> [f64; 3] {
        match self {
            Track::Leg(l) => l.velocity(t),
            Track::Sampled(s) => s.velocity(t),
        }
    }
    fn span(&self) -> (f64, f64) {
        match self {
            Track::Leg(l) => l.span(),
            Track::Sampled(s) => s.span(),
        }
    }
    fn max_speed(&self) -> f64 {
        match self {
            Track::Leg(l) => l.max_speed(),
            Track::Sampled(s) => s.max_speed(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    fn s(t: f64, x: f64, y: f64, z: f64) -> TrackSample {
        TrackSample { t, x, y, z }
    }

    #[test]
    fn a_search_from_any_segment_finds_the_binary_searchs_segment() {
        // Uneven samples; times before, on, between and after them, from every start.
        let tr = SampledTrack::new(wavy(40)).unwrap();
        let ts: Vec<f64> = tr.samples().iter().map(|p| p.t).collect();
        let mut times = vec![ts[0] - 50.0, ts[ts.len() - 1] + 50.0, f64::NAN];
        for w in ts.windows(2) {
            times.extend([w[0], 0.5 * (w[0] + w[1]), w[1] - 1e-9]);
        }
        for &t in &times {
            let want = tr.segment_of(t);
            for near in (0..ts.len() + 3).chain([usize::MAX]) {
                assert_eq!(tr.segment_near(t, near), want, "t {t} from {near}");
            }
            if t.is_nan() {
                continue;
            }
            let (p, v, k) = tr.state_near(t, 7);
            assert_eq!((p, v, k), {
                let (p, v) = tr.state(t);
                (p, v, want)
            });
        }
    }

    #[test]
    fn leg_moves_along_compass_course() {
        let leg = Leg {
            course: 90f64.to_radians(),
            speed: 50.0,
            x_ref: 10.0,
            y_ref: 20.0,
            t_ref: 2.0,
            z: 200.0,
        };
        let p = leg.position(12.0);
        assert_abs_diff_eq!(p[0], 510.0, epsilon = 1e-9);
        assert_abs_diff_eq!(p[1], 20.0, epsilon = 1e-9);
        assert_abs_diff_eq!(p[2], 200.0, epsilon = 1e-12);
        let v = leg.velocity(0.0);
        assert_abs_diff_eq!(v[0], 50.0, epsilon = 1e-12);
        assert_abs_diff_eq!(v[1], 0.0, epsilon = 1e-12);
    }

    #[test]
    fn sampled_interpolates_linearly() {
        let tr = SampledTrack::new(vec![
            s(0.0, 0.0, 0.0, 0.0),
            s(10.0, 100.0, 0.0, 10.0),
            s(20.0, 100.0, 50.0, 10.0),
        ])
        .unwrap();
        assert_eq!(tr.position(5.0), [50.0, 0.0, 5.0]);
        assert_eq!(tr.position(15.0), [100.0, 25.0, 10.0]);
        assert_eq!(tr.position(10.0), [100.0, 0.0, 10.0]);
        assert_eq!(tr.velocity(12.0), [0.0, 5.0, 0.0]);
        // Extrapolation along the end segments.
        assert_eq!(tr.position(-10.0), [-100.0, 0.0, -10.0]);
        assert_eq!(tr.span(), (0.0, 20.0));
        assert_abs_diff_eq!(
            tr.max_speed(),
            (100f64.powi(2) + 100.0).sqrt() / 10.0,
            epsilon = 1e-12
        );
    }

    /// A track of `n` samples at uneven times, some segments longer than 3 s.
    fn wavy(n: usize) -> Vec<TrackSample> {
        let mut t = 0.0;
        (0..n)
            .map(|i| {
                let f = i as f64;
                t += 1.0 + (f * 0.9).sin() * 0.6 + if i % 7 == 3 { 4.0 } else { 0.0 };
                s(
                    t,
                    (f * 0.31).cos() * 250.0,
                    f * 13.0 - (f * 0.17).sin() * 40.0,
                    (f * 0.05).sin() * 9.0,
                )
            })
            .collect()
    }

    fn built(samples: Vec<TrackSample>) -> SampledTrack {
        SampledTrack::new(samples)
            .unwrap()
            .with_max_gap(3.0)
            .with_position_sigma(2.5)
    }

    #[test]
    fn samples_added_in_place_give_the_track_built_of_all_of_them() {
        let all = wavy(60);
        let whole = built(all.clone());
        assert!(whole.long_gaps().count() > 3, "the test needs gaps");
        // Appended in pieces, as a log grows.
        let mut grown = built(all[..5].to_vec());
        for piece in all[5..].chunks(7) {
            let changed = grown.insert_samples(piece.to_vec()).unwrap();
            // From the old last sample on.
            let last_before = all[all.iter().position(|p| p == &piece[0]).unwrap() - 1].t;
            assert_eq!(changed, vec![(last_before, f64::INFINITY)]);
        }
        assert_eq!(format!("{grown:?}"), format!("{whole:?}"));
        // Out of order: every third sample first, then the others shuffled in.
        let (first, rest): (Vec<_>, Vec<_>) = all.iter().enumerate().partition(|(i, _)| i % 3 == 0);
        let first: Vec<TrackSample> = first.into_iter().map(|(_, p)| *p).collect();
        let mut rest: Vec<TrackSample> = rest.into_iter().map(|(_, p)| *p).collect();
        rest.reverse();
        let mut grown = built(first);
        for piece in rest.chunks(5) {
            grown.insert_samples(piece.to_vec()).unwrap();
        }
        assert_eq!(format!("{grown:?}"), format!("{whole:?}"));
    }

    #[test]
    fn the_spans_an_insertion_changes_are_its_neighbours() {
        let mut tr = built(vec![
            s(0.0, 0.0, 0.0, 0.0),
            s(10.0, 10.0, 0.0, 0.0),
            s(20.0, 20.0, 0.0, 0.0),
            s(30.0, 30.0, 0.0, 0.0),
        ]);
        // One inside, one before the first: the first's span runs to the old first sample.
        let changed = tr
            .insert_samples(vec![s(15.0, 15.0, 5.0, 0.0), s(-5.0, -5.0, 0.0, 0.0)])
            .unwrap();
        assert_eq!(
            changed,
            vec![(f64::NEG_INFINITY, 0.0), (10.0, 20.0)],
            "{tr:?}"
        );
        // Two beside each other merge into one span.
        let changed = tr
            .insert_samples(vec![s(22.0, 22.0, 0.0, 0.0), s(25.0, 25.0, 0.0, 0.0)])
            .unwrap();
        assert_eq!(changed, vec![(20.0, 30.0)]);
        // The speed of the removed segment no longer counts: 10 m/s after 15 s.
        assert_eq!(tr.velocity(12.0), [1.0, 1.0, 0.0]);
        assert_eq!(tr.max_speed(), (25f64 + 25.0).sqrt() / 5.0);
        assert_eq!(tr.insert_samples(Vec::new()).unwrap(), Vec::new());
    }

    #[test]
    fn bad_samples_are_refused_and_change_nothing() {
        let mut tr = built(wavy(10));
        let before = format!("{tr:?}");
        let t3 = tr.samples()[3].t;
        let end = tr.span().1;
        for bad in [
            vec![s(end + 1.0, 0.0, 0.0, 0.0), s(t3, 1.0, 0.0, 0.0)],
            vec![s(end + 1.0, 0.0, 0.0, 0.0), s(end + 1.0, 1.0, 0.0, 0.0)],
            vec![s(end + 1.0, f64::NAN, 0.0, 0.0)],
            vec![s(f64::INFINITY, 0.0, 0.0, 0.0)],
        ] {
            assert!(
                matches!(tr.insert_samples(bad.clone()), Err(CoreError::Track(_))),
                "{bad:?}"
            );
            assert_eq!(format!("{tr:?}"), before);
        }
    }

    #[test]
    fn sampled_rejects_bad_order() {
        let e = SampledTrack::new(vec![s(0.0, 0.0, 0.0, 0.0), s(0.0, 1.0, 0.0, 0.0)]);
        assert!(matches!(e, Err(CoreError::Track(m)) if m.contains("sample 1")));
        assert!(SampledTrack::new(vec![s(0.0, 0.0, 0.0, 0.0)]).is_err());
        assert!(
            SampledTrack::new(vec![s(0.0, 0.0, 0.0, 0.0), s(1.0, f64::NAN, 0.0, 0.0)]).is_err()
        );
    }
}
