//! Which reports a track can place: a report is used only where the track knows where the
//! target was when its sound left, judged by the emission time at the sensor's estimate,
//! never by the reception time alone.
//!
//! A GPS log often stops when the vehicle stops, while the last reports arrive seconds
//! later: a report received 9 s after the last fix may have been emitted 3 km away, inside
//! the track. So the reports are screened by their emission time, which needs the sensor's
//! position: a first fit uses the reports the track covers at their reception time, then
//! every report is judged at that fit's position and the sensor is solved again on the
//! reports the track covers at emission, until the set settles (at most
//! [`MAX_SCREEN_ROUNDS`] solves). Reports emitted more than
//! [`crate::track::END_ALLOWANCE_S`] before the track's first fix or after its last, or
//! inside a gap longer than the largest allowed, are skipped with their reason; they never
//! stop the other reports.

use std::fmt;

use crate::error::CoreError;
use crate::propagation::emission;
use crate::report::{SensorData, TargetPass};
use crate::track::{END_ALLOWANCE_S, Track, Trajectory, Uncovered};

/// Most solves of one sensor while the set of reports the track covers settles.
pub const MAX_SCREEN_ROUNDS: usize = 4;

/// Why a report was left out of a sensor's fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SkipReason {
    /// Its sound left the target before the track's first fix (`tau`, the emission time
    /// at the estimate, where known).
    EmittedBeforeTrack { tau: Option<f64>, start: f64 },
    /// Its sound left the target after the track's last fix.
    EmittedAfterTrack { tau: Option<f64>, end: f64 },
    /// Its sound left the target inside a gap of the track between fixes at `from` and
    /// `to`.
    EmittedInGap {
        tau: Option<f64>,
        from: f64,
        to: f64,
    },
}

impl SkipReason {
    fn from_uncovered(u: Uncovered, tau: Option<f64>) -> Self {
        match u {
            Uncovered::BeforeStart { start } => SkipReason::EmittedBeforeTrack { tau, start },
            Uncovered::AfterEnd { end } => SkipReason::EmittedAfterTrack { tau, end },
            Uncovered::InGap { from, to } => SkipReason::EmittedInGap { tau, from, to },
        }
    }

    /// A stable short name of the reason, for machine-readable outputs.
    pub fn code(&self) -> &'static str {
        match self {
            SkipReason::EmittedBeforeTrack { .. } => "emitted_before_track",
            SkipReason::EmittedAfterTrack { .. } => "emitted_after_track",
            SkipReason::EmittedInGap { .. } => "emitted_in_track_gap",
        }
    }
}

impl fmt::Display for SkipReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SkipReason::EmittedBeforeTrack { start, .. } => write!(
                f,
                "emitted before the track's first fix (t = {}), more than {END_ALLOWANCE_S} \
                 s before it",
                crate::fmt::seconds(*start)
            ),
            SkipReason::EmittedAfterTrack { end, .. } => write!(
                f,
                "emitted after the track's last fix (t = {}), more than {END_ALLOWANCE_S} \
                 s after it",
                crate::fmt::seconds(*end)
            ),
            SkipReason::EmittedInGap { from, to, .. } => write!(
                f,
                "emitted in a gap of {} between fixes at t = {} and t = {}",
                crate::fmt::duration(to - from),
                crate::fmt::seconds(*from),
                crate::fmt::seconds(*to)
            ),
        }
    }
}

/// A report left out of a sensor's fit: `pass` and `index` are its place in the sensor's
/// data as given, `time` its reception time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkippedReport {
    pub pass: usize,
    pub index: usize,
    pub time: f64,
    pub reason: SkipReason,
}

/// A sensor's answer from the reports the track covers, with the reports left out.
#[derive(Debug, Clone)]
pub struct Screened<S> {
    pub result: Result<S, CoreError>,
    pub skipped: Vec<SkippedReport>,
    /// For each pass of the data the fit saw, the pass of the data as given.
    pub pass_of: Vec<usize>,
    /// For each pass of the data the fit saw, the index of each of its reports in that
    /// pass as given.
    pub index_of: Vec<Vec<usize>>,
}

impl<S> Screened<S> {
    /// The data the fit saw: `data` (as given to [`locate_screened`]) less the skipped
    /// reports.
    pub fn kept<'a>(&self, data: &SensorData<'a>) -> SensorData<'a> {
        SensorData {
            sensor: data.sensor,
            passes: self
                .pass_of
                .iter()
                .zip(&self.index_of)
                .filter_map(|(&p, idx)| {
                    let pass = data.passes.get(p)?;
                    Some(TargetPass {
                        target: pass.target,
                        track: pass.track,
                        reports: idx
                            .iter()
                            .filter_map(|&k| pass.reports.get(k).copied())
                            .collect(),
                    })
                })
                .collect(),
        }
    }

    /// The place in the data as given of report `index` of pass `pass` of the data the
    /// fit saw.
    pub fn original(&self, pass: usize, index: usize) -> Option<(usize, usize)> {
        let p = *self.pass_of.get(pass)?;
        let i = *self.index_of.get(pass)?.get(index)?;
        Some((p, i))
    }
}

/// Which reports are used, per pass of the data as given.
type Mask = Vec<Vec<bool>>;

/// Solves one sensor with `fit` on the reports its tracks cover at emission, as the
/// module doc says; `at` gives a solution's position (x, y), and the emission times it
/// found for the reports it was given, in order, where it has them (so they are not
/// solved for again); `c` is the speed of sound (m/s, infinite for none). Tracks that are
/// legs cover every time, so the data go to `fit` as they are.
pub fn locate_screened<S>(
    data: &SensorData<'_>,
    c: f64,
    fit: impl Fn(&SensorData<'_>) -> Result<S, CoreError>,
    at: impl Fn(&S) -> ([f64; 2], Option<Vec<f64>>),
) -> Screened<S> {
    let identity = |data: &SensorData<'_>| {
        (
            (0..data.passes.len()).collect(),
            data.passes
                .iter()
                .map(|p| (0..p.reports.len()).collect())
                .collect(),
        )
    };
    if data.passes.iter().all(|p| matches!(p.track, Track::Leg(_))) {
        let (pass_of, index_of) = identity(data);
        return Screened {
            result: fit(data),
            skipped: Vec::new(),
            pass_of,
            index_of,
        };
    }
    // Nearly always every report is covered at reception and at emission: then the one fit
    // on the data as given is the answer, told without the masks. Where the emissions
    // leave the track, the screening below goes on from this fit, the one it makes first.
    let mut first = None;
    let covered_at_reception = data
        .passes
        .iter()
        .all(|p| !p.reports.is_empty() && p.track.covers_all(p.reports.iter().map(|o| o.time)));
    if covered_at_reception {
        let result = fit(data);
        let settled = match &result {
            Ok(sol) => covered_at_emission(data, at(sol), c),
            Err(_) => true,
        };
        if settled {
            let (pass_of, index_of) = identity(data);
            return Screened {
                result,
                skipped: Vec::new(),
                pass_of,
                index_of,
            };
        }
        first = Some(result);
    }
    // First the reports the track covers at reception. A report received before the
    // track's start (less the allowance) was surely emitted before it; without a delay
    // the reception time is the emission time.
    let uncovered: Vec<Vec<Option<Uncovered>>> = data
        .passes
        .iter()
        .map(|p| {
            p.reports
                .iter()
                .map(|o| p.track.uncovered(o.time))
                .collect()
        })
        .collect();
    let mut reasons: Vec<Vec<Option<SkipReason>>> = data
        .passes
        .iter()
        .zip(&uncovered)
        .map(|(p, us)| {
            p.reports
                .iter()
                .zip(us)
                .map(|(o, u)| {
                    let u = (*u)?;
                    let sure = !c.is_finite() || matches!(u, Uncovered::BeforeStart { .. });
                    sure.then(|| SkipReason::from_uncovered(u, (!c.is_finite()).then_some(o.time)))
                })
                .collect()
        })
        .collect();
    let at_reception: Mask = uncovered
        .iter()
        .map(|us| us.iter().map(Option::is_none).collect())
        .collect();
    let sure: Mask = reasons
        .iter()
        .map(|r| r.iter().map(Option::is_none).collect())
        .collect();
    // Every report kept and no pass empty: the data as given, not a copy of them.
    let fit_on = |mask: &Mask| {
        if mask.iter().flatten().all(|u| *u) && data.passes.iter().all(|p| !p.reports.is_empty()) {
            fit(data)
        } else {
            fit(&subset(data, mask).0)
        }
    };
    let mut mask = at_reception;
    let mut result = match first {
        Some(r) => r,
        None => fit_on(&mask),
    };
    if result.is_err() && mask != sure {
        mask = sure;
        result = fit_on(&mask);
    }
    for _ in 1..MAX_SCREEN_ROUNDS {
        let Ok(sol) = &result else { break };
        let ([x, y], known) = at(sol);
        let known = known.filter(|k| k.len() == mask.iter().flatten().filter(|u| **u).count());
        let (next, why) = at_emission(data, (x, y), c, &mask, known.as_deref());
        if next == mask {
            reasons = why;
            break;
        }
        mask = next;
        reasons = why;
        result = fit_on(&mask);
    }
    let (pass_of, index_of) = kept_indices(data, mask.as_slice());
    let mut skipped = Vec::new();
    for (pi, (p, used)) in data.passes.iter().zip(&mask).enumerate() {
        for (k, (o, &u)) in p.reports.iter().zip(used).enumerate() {
            if u {
                continue;
            }
            let reason = reasons[pi][k].unwrap_or_else(|| {
                // Left out by the reception test and never judged at an estimate.
                let u = p.track.uncovered(o.time).unwrap_or(Uncovered::AfterEnd {
                    end: p.track.span().1,
                });
                SkipReason::from_uncovered(u, None)
            });
            skipped.push(SkippedReport {
                pass: pi,
                index: k,
                time: o.time,
                reason,
            });
        }
    }
    Screened {
        result,
        skipped,
        pass_of,
        index_of,
    }
}

/// Whether the tracks cover every report of `data` at its emission time for a sensor at
/// `xy`, as [`at_emission`] judges them all used: from the fit's emission times, where it
/// gives one for each report, or solved for here.
fn covered_at_emission(
    data: &SensorData<'_>,
    (xy, known): ([f64; 2], Option<Vec<f64>>),
    c: f64,
) -> bool {
    let n = data.n_reports();
    let known = known.filter(|k| k.len() == n);
    let mut start = 0;
    data.passes.iter().all(|p| match &known {
        // The pass's emission times, in order, are the next of the fit's.
        Some(k) => {
            let end = start + p.reports.len();
            let Some(taus) = k.get(start..end) else {
                return false;
            };
            start = end;
            p.track.covers_all(taus.iter().copied())
        }
        None => p.reports.iter().all(|o| {
            emission(p.track, [xy[0], xy[1], 0.0], o.time, c)
                .ok()
                .is_none_or(|e| p.track.uncovered(e.tau).is_none())
        }),
    })
}

/// Which reports the tracks cover at their emission time for a sensor at (x, y), and why
/// the others are not covered.
/// `known` are the emission times the fit computed for the reports `used` keeps, in
/// order, where it gives them: only the others are solved for here.
fn at_emission(
    data: &SensorData<'_>,
    (x, y): (f64, f64),
    c: f64,
    used: &Mask,
    known: Option<&[f64]>,
) -> (Mask, Vec<Vec<Option<SkipReason>>>) {
    let mut mask = Vec::with_capacity(data.passes.len());
    let mut why = Vec::with_capacity(data.passes.len());
    let mut next_known = known.map(|k| k.iter());
    for (p, u) in data.passes.iter().zip(used) {
        let mut m = Vec::with_capacity(p.reports.len());
        let mut w = Vec::with_capacity(p.reports.len());
        for (o, &was_used) in p.reports.iter().zip(u) {
            let tau = match (&mut next_known, was_used) {
                (Some(k), true) => k.next().copied(),
                // A track the emission cannot be solved on is left to the fit to report.
                _ => emission(p.track, [x, y, 0.0], o.time, c)
                    .ok()
                    .map(|e| e.tau),
            };
            let reason = tau.and_then(|tau| {
                p.track
                    .uncovered(tau)
                    .map(|u| SkipReason::from_uncovered(u, Some(tau)))
            });
            m.push(reason.is_none());
            w.push(reason);
        }
        mask.push(m);
        why.push(w);
    }
    (mask, why)
}

/// The data with only the reports `mask` keeps, passes left empty dropped; and for each
/// kept pass its index in `data`, and for each kept report its index in its pass.
fn subset<'a>(data: &SensorData<'a>, mask: &Mask) -> (SensorData<'a>, Vec<usize>, Vec<Vec<usize>>) {
    let (pass_of, index_of) = kept_indices(data, mask);
    let passes = pass_of
        .iter()
        .zip(&index_of)
        .map(|(&pi, idx)| {
            let p = &data.passes[pi];
            TargetPass {
                target: p.target,
                track: p.track,
                reports: idx.iter().map(|&k| p.reports[k]).collect(),
            }
        })
        .collect();
    (
        SensorData {
            sensor: data.sensor,
            passes,
        },
        pass_of,
        index_of,
    )
}

/// [`subset`]'s indices alone: for each pass `mask` keeps a report of, its index in
/// `data`, and the indices of the reports kept in it.
fn kept_indices(data: &SensorData<'_>, mask: &[Vec<bool>]) -> (Vec<usize>, Vec<Vec<usize>>) {
    let mut pass_of = Vec::new();
    let mut index_of = Vec::new();
    for (pi, (p, used)) in data.passes.iter().zip(mask).enumerate() {
        let idx: Vec<usize> = (0..p.reports.len()).filter(|&k| used[k]).collect();
        if idx.is_empty() {
            continue;
        }
        pass_of.push(pi);
        index_of.push(idx);
    }
    (pass_of, index_of)
}
