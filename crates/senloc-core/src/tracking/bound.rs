//! The Cramér–Rao bound along a known path (a GPS log, the simulator's truth): what the
//! tracker could at best do with these reports, with the field's uncertainty carried and
//! with the sensors taken as exact, laid out as the tracker lays out a path.
//!
//! The knots are the tracker's: its spacing rule ([`super::knot_spacing`]) on the
//! reports, the first knot half a spacing before the first emission and the last span
//! holding the last one ([`super::start`] places them so). The emissions are solved on
//! the true path, so the knots are where the tracker would put them had its start been
//! exact. The true path becomes a spline on those knots by least squares through its
//! samples ([`super::solve::fit_points`]): the tracker's own family of paths, so the
//! bound is that of the model the tracker fits. Each output time's status is the gap the
//! tracker would find with every report inlying ([`super::coverage`]).

use super::covariance::{PointBound, track_bound};
use super::model::{air_speed_bound, emission_on, seen};
use super::solve::{Problem, fit_points};
use super::spline::Spline;
use super::{
    TrackOptions, TrackPoint, TrackReport, TrackSensor, TrackSolution, check, coverage,
    knot_spacing, output_times, received,
};
use crate::angle::wrap_pi;
use crate::error::{CoreError, Degeneracy};

/// The sd (m) the true path's samples are fitted with: far below any bound, so the
/// spline follows them as closely as its knots allow.
const PATH_SD_M: f64 = 0.01;

/// The bound along a path.
#[derive(Debug, Clone, PartialEq)]
pub struct PathBound {
    /// The true path as the tracker's spline, each output time's bound as its
    /// covariances (`cov` with the field's uncertainty, `cov_exact` without), the gaps the
    /// tracker would find; the residuals are the reports' bearings against the true path,
    /// every weight 1 (the bound counts every report).
    pub solution: TrackSolution,
    /// Reports left out because their sound left the target before the path's first
    /// sample or after its last (the path says nothing of where it was then).
    pub outside: usize,
}

/// The bound along the path given by `samples` (time, x, y; increasing in time, at least
/// two) for `reports` of the `sensors` (their bearings are used only for the residuals).
pub fn path_bound(
    sensors: &[TrackSensor],
    reports: &[TrackReport],
    opts: &TrackOptions,
    samples: &[(f64, [f64; 2])],
) -> Result<PathBound, CoreError> {
    check(sensors, reports, opts)?;
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        return Err(CoreError::InvalidOption("the path has no samples".into()));
    };
    let finite = |s: &(f64, [f64; 2])| s.0.is_finite() && s.1.iter().all(|v| v.is_finite());
    if samples.len() < 2
        || !samples.iter().all(finite)
        || samples.windows(2).any(|w| w[1].0 <= w[0].0)
    {
        return Err(CoreError::InvalidOption(
            "the path needs two samples or more, finite and increasing in time".into(),
        ));
    }
    let (a, b) = (first.0, last.0);
    // The sensors' clocks removed once, as the tracker does: true reception times.
    let received = received(reports, |i| sensors[i].clock);
    let h = opts
        .knot_spacing_s
        .unwrap_or_else(|| knot_spacing(&received));
    let spans_over = |t0: f64, t1: f64| -> Result<usize, CoreError> {
        let n = ((t1 - t0) / h).ceil().max(1.0);
        if n > super::MAX_TRACK_SPANS as f64 {
            return Err(CoreError::InvalidOption(format!(
                "the path needs over {} knot spans: a wider knot spacing",
                super::MAX_TRACK_SPANS
            )));
        }
        Ok(n as usize)
    };
    // The emissions on the path over its whole span, to place the knots.
    let whole = fit_points(samples, a, h, spans_over(a, b)?, PATH_SD_M, opts.accel_sd)?;
    let vmax = air_speed_bound(&whole, &opts.medium);
    // The reports kept, as given (the bound takes the clocks off itself) and on true
    // reception times (for the residuals and the gaps).
    let mut kept = Vec::with_capacity(reports.len());
    let mut kept_rx = Vec::with_capacity(reports.len());
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (r, rx) in reports.iter().zip(&received) {
        let s = &sensors[r.sensor];
        let tau = emission_on(&whole, [s.x, s.y], rx.t, &opts.medium, vmax)?;
        if (a..=b).contains(&tau) {
            lo = lo.min(tau);
            hi = hi.max(tau);
            kept.push(*r);
            kept_rx.push(*rx);
        }
    }
    let outside = reports.len() - kept.len();
    if kept.len() < 4 {
        return Err(Degeneracy::TooFewReports {
            have: kept.len(),
            need: 4,
            why: "reports whose sound left the target within the path's samples".into(),
        }
        .into());
    }
    let t0 = lo - 0.5 * h;
    let n = spans_over(t0, hi)?;
    let t_end = t0 + n as f64 * h;
    // The samples the knots reach, and the path's ends where the knots pass them: beyond
    // its samples the path is the spline's straight continuation, as in the tracker.
    let within: Vec<(f64, [f64; 2])> = samples
        .iter()
        .copied()
        .filter(|s| (t0..=t_end).contains(&s.0))
        .collect();
    let truth = fit_points(&within, t0, h, n, PATH_SD_M, opts.accel_sd)?;
    let times = output_times(&truth, opts.step_s)?;
    let bounds = track_bound(sensors, &kept, opts, &truth, &times)?;
    solution(sensors, &kept_rx, opts, truth, &times, &bounds)
        .map(|solution| PathBound { solution, outside })
}

/// The path and its bound in the tracker's result (`received`: the reports on true
/// reception times): positions from the true spline,
/// the bound as the covariances, the tracker's gaps with every report inlying.
fn solution(
    sensors: &[TrackSensor],
    received: &[TrackReport],
    opts: &TrackOptions,
    truth: Spline,
    times: &[f64],
    bounds: &[PointBound],
) -> Result<TrackSolution, CoreError> {
    let vmax = air_speed_bound(&truth, &opts.medium);
    let mut seens = Vec::with_capacity(received.len());
    let mut residuals = Vec::with_capacity(received.len());
    for r in received {
        let s = &sensors[r.sensor];
        let v = seen(&truth, [s.x, s.y], r.t, &opts.medium, vmax)?;
        residuals.push(wrap_pi(r.bearing - s.bias - v.theta));
        seens.push(v);
    }
    let prob = Problem {
        sensors,
        reports: received,
        opts,
    };
    let spans = coverage::spans_of(&prob, &truth, &seens, &|_| true);
    let points = times
        .iter()
        .zip(bounds)
        .map(|(&t, c)| {
            let (pos, vel) = truth.eval(t);
            TrackPoint {
                t,
                pos,
                vel,
                cov: c.cov,
                cov_exact: c.cov_exact,
                status: match spans[truth.span_of(t)] {
                    None => super::PointStatus::Tracked,
                    Some(r) => super::PointStatus::Gap(r),
                },
            }
        })
        .collect();
    Ok(TrackSolution {
        gaps: coverage::gaps(&truth, &spans),
        points,
        taus: seens.iter().map(|s| s.tau).collect(),
        residuals,
        weights: vec![1.0; received.len()],
        outliers: 0,
        iterations: 0,
        converged: true,
        spline: truth,
    })
}
