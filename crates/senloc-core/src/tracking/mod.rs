//! Tracking a target nobody logged: its path from the bearings the located sensors report.
//!
//! The stages, a file each:
//! 1. [`spline`]: the path is a uniform cubic B-spline in x(t), y(t), knots every `h`
//!    seconds ([`knot_spacing`] states the rule);
//! 2. [`model`]: a report's model bearing with the exact emission time solved on the
//!    spline, and its derivatives with respect to the control points and the sensor;
//! 3. [`start`]: windows of reports triangulated (delay corrected once) and a spline
//!    fitted through the fixes;
//! 4. [`solve`]: maximum likelihood by iteratively reweighted Gauss-Newton with the
//!    project's robust [`Loss`], on banded normal equations ([`banded`]);
//! 5. [`coverage`]: spans heard by fewer than two sensors, or only at a narrow crossing
//!    angle, are gaps with their reason;
//! 6. [`covariance`]: per-time position and velocity covariance with the sensors taken as
//!    exact, and with their (x, y, bias) covariance carried (the consider covariance
//!    `C = A^-1 + A^-1 B Cs B' A^-1`); the same at a given path is the bound
//!    ([`track_bound`]);
//! 7. [`bound`]: the bound along a known path laid out as the tracker lays out a path
//!    ([`path_bound`]: `senloc track --bound`).
//!
//! Why a spline rather than a constant-velocity smoother: the reports come at arbitrary
//! times from many sensors and each one's emission time falls anywhere on the path, which
//! a continuous-time path evaluates directly; the normal equations stay banded (a report
//! touches four knots); and the covariance is the likelihood's own, not one that depends
//! on a process-noise level nobody knows for a non-cooperative vehicle. The cost, a path
//! too stiff for a manoeuvre shorter than the knot spacing, is bounded by the rule of
//! [`knot_spacing`].

pub mod associate;
pub mod banded;
pub mod bound;
pub mod covariance;
pub mod coverage;
pub mod model;
pub mod solve;
pub mod spline;
pub mod start;
#[cfg(test)]
mod tests;

pub use bound::{PathBound, path_bound};
pub use covariance::{PointBound, track_bound};
pub use coverage::GapReason;
pub use spline::Spline;

use crate::error::{CoreError, Degeneracy};
use crate::ml::{Loss, Medium};

/// Most reports one track takes.
pub const MAX_TRACK_REPORTS: usize = 10_000_000;
/// Most knot spans of one path (at 4 s a knot, over four days).
pub const MAX_TRACK_SPANS: usize = 100_000;
/// Most output points of one path.
pub const MAX_TRACK_POINTS: usize = 1_000_000;

/// A located sensor as the track sees it: position, bias, bearing noise and the
/// covariance of (x, y, bias) from the calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackSensor {
    pub x: f64,
    pub y: f64,
    /// Bias (radians): reported = true + bias + noise.
    pub bias: f64,
    /// Bearing noise sd (radians).
    pub sigma: f64,
    /// Covariance of (x m, y m, bias rad).
    pub cov: [[f64; 3]; 3],
    /// The sensor's clock offset (s): its reports' times less the true times.
    pub clock: f64,
}

/// One report of the target: which sensor, when (reception, s), the bearing (radians, as
/// reported).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackReport {
    pub sensor: usize,
    pub t: f64,
    pub bearing: f64,
    /// The report's weight in (0, 1]: 1 for a report of this target; less for one the
    /// association shares between paths (its probability of being this target's, as in
    /// JPDA). Its bearing's sd is the sensor's over `sqrt(weight)`.
    pub weight: f64,
}

impl TrackReport {
    /// A report of weight 1.
    pub fn new(sensor: usize, t: f64, bearing: f64) -> Self {
        TrackReport {
            sensor,
            t,
            bearing,
            weight: 1.0,
        }
    }
}

/// How to track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackOptions {
    /// Sound speed, wind and the sensors' height.
    pub medium: Medium,
    /// Knot spacing (s); `None`: the rule of [`knot_spacing`].
    pub knot_spacing_s: Option<f64>,
    /// The robust loss; a redescending one is started from the Huber fit.
    pub loss: Loss,
    /// The sd of the acceleration (m/s^2) of the weak prior at each knot that keeps
    /// unheard spans solvable; 10 m/s^2 (about 1 g) is beyond any ground vehicle, so it
    /// bends a heard path by little.
    pub accel_sd: f64,
    /// The least crossing angle (degrees) between two sensors' lines for a span to be
    /// tracked.
    pub min_crossing_deg: f64,
    /// Output step (s).
    pub step_s: f64,
    pub max_iterations: usize,
}

impl TrackOptions {
    pub fn new(medium: Medium) -> Self {
        TrackOptions {
            medium,
            knot_spacing_s: None,
            loss: Loss::HUBER,
            accel_sd: 10.0,
            min_crossing_deg: 15.0,
            step_s: 1.0,
            max_iterations: 50,
        }
    }
}

/// Default knot spacing (s).
pub const KNOT_SPACING_S: f64 = 4.0;
/// The widest knot spacing the rule picks (s).
pub const KNOT_SPACING_MAX_S: f64 = 16.0;
/// Reports a heard span should hold on average.
pub const REPORTS_PER_SPAN: f64 = 8.0;

/// The knot spacing rule: 4 s, widened (up to 16 s) until a span holds 8 reports on
/// average over the record. Why 4 s: a cubic spline's error on a turn is about
/// `5/384 h^4 |p''''|`, `|p''''| = a^3 / v^2` on a circle; a 3 m/s^2 turn at 15 m/s gives
/// 0.4 m, below what bearings of a degree fix at hundreds of metres, while a knot every
/// 4 s still follows a vehicle that changes course over a few seconds. Too few reports a
/// span and the spline follows the noise, hence the widening.
pub fn knot_spacing(reports: &[TrackReport]) -> f64 {
    let (lo, hi) = reports
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, r| {
            (a.0.min(r.t), a.1.max(r.t))
        });
    let duration = hi - lo;
    if duration.is_nan() || duration <= 0.0 {
        return KNOT_SPACING_S;
    }
    let rate = reports.len() as f64 / duration;
    (REPORTS_PER_SPAN / rate).clamp(KNOT_SPACING_S, KNOT_SPACING_MAX_S)
}

/// The state of one output time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PointStatus {
    Tracked,
    Gap(GapReason),
}

/// The path at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    pub t: f64,
    pub pos: [f64; 2],
    pub vel: [f64; 2],
    /// Covariance of (x, y, vx, vy) with the field's uncertainty carried.
    pub cov: [[f64; 4]; 4],
    /// The same with the sensors taken as exact.
    pub cov_exact: [[f64; 4]; 4],
    pub status: PointStatus,
}

/// A run of knot spans that are not tracked, and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gap {
    pub from: f64,
    pub to: f64,
    pub reason: GapReason,
}

/// The tracked path.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackSolution {
    pub spline: Spline,
    pub points: Vec<TrackPoint>,
    pub gaps: Vec<Gap>,
    /// Each report's emission time (s), residual (radians) and robust weight.
    pub taus: Vec<f64>,
    pub residuals: Vec<f64>,
    pub weights: Vec<f64>,
    /// Reports more than [`solve::OUTLIER_SD`] sd off the path.
    pub outliers: usize,
    pub iterations: usize,
    pub converged: bool,
}

fn check(
    sensors: &[TrackSensor],
    reports: &[TrackReport],
    opts: &TrackOptions,
) -> Result<(), CoreError> {
    let bad = |m: String| Err(CoreError::InvalidOption(m));
    if reports.len() > MAX_TRACK_REPORTS {
        return bad(format!("over {MAX_TRACK_REPORTS} reports for one track"));
    }
    if reports.len() < 4 {
        return Err(Degeneracy::TooFewReports {
            have: reports.len(),
            need: 4,
            why: "a path needs reports from two sensors at least".into(),
        }
        .into());
    }
    for r in reports {
        if r.sensor >= sensors.len()
            || !r.t.is_finite()
            || !r.bearing.is_finite()
            || r.weight.is_nan()
            || r.weight <= 0.0
            || r.weight > 1.0
        {
            return bad(format!(
                "a report (t = {}) names no sensor or is not finite",
                r.t
            ));
        }
    }
    for s in sensors {
        let finite = [s.x, s.y, s.bias, s.sigma, s.clock]
            .iter()
            .chain(s.cov.iter().flatten())
            .all(|v| v.is_finite());
        if !finite || s.sigma <= 0.0 {
            return bad("a sensor's position, bias, sigma or covariance is not finite, or its sigma is not positive".into());
        }
    }
    if let Some(h) = opts.knot_spacing_s
        && !(h > 0.0 && h.is_finite())
    {
        return bad(format!("the knot spacing must be positive (got {h})"));
    }
    if !(opts.step_s > 0.0 && opts.step_s.is_finite()) {
        return bad(format!(
            "the output step must be positive (got {})",
            opts.step_s
        ));
    }
    if !(opts.accel_sd > 0.0 && opts.accel_sd.is_finite()) {
        return bad("the acceleration prior's sd must be positive".into());
    }
    if !(opts.min_crossing_deg >= 0.0 && opts.min_crossing_deg <= 90.0) {
        return bad("the least crossing angle must lie in [0, 90] degrees".into());
    }
    if opts.medium.c.is_nan() || opts.medium.c <= 0.0 {
        return bad("the speed of sound must be positive".into());
    }
    Ok(())
}

/// The reports on true reception times: each less its sensor's clock offset,
/// `clock(sensor)` (the one rule of the tracker, its bound, the association and the
/// calibration).
pub fn received(reports: &[TrackReport], clock: impl Fn(usize) -> f64) -> Vec<TrackReport> {
    reports
        .iter()
        .map(|r| TrackReport {
            t: r.t - clock(r.sensor),
            ..*r
        })
        .collect()
}

/// The reports with the sensors' clocks removed (true reception times) and the robust
/// maximum-likelihood path fitted to them.
fn fitted(
    sensors: &[TrackSensor],
    reports: &[TrackReport],
    opts: &TrackOptions,
) -> Result<(Vec<TrackReport>, solve::Fit), CoreError> {
    check(sensors, reports, opts)?;
    let reports = received(reports, |i| sensors[i].clock);
    let h = opts
        .knot_spacing_s
        .unwrap_or_else(|| knot_spacing(&reports));
    let prob = solve::Problem {
        sensors,
        reports: &reports,
        opts,
    };
    let first = start::start(&prob, h)?;
    let fit = solve::fit(&prob, first)?;
    Ok((reports, fit))
}

/// The path alone, without its covariance, gaps or output points: where a joint solve
/// ([`crate::calibrate`]) starts.
pub fn fit_path(
    sensors: &[TrackSensor],
    reports: &[TrackReport],
    opts: &TrackOptions,
) -> Result<Spline, CoreError> {
    fitted(sensors, reports, opts).map(|(_, f)| f.spline)
}

/// Tracks one target from its reports: the path, its per-time covariance (with and without
/// the field's uncertainty) and its gaps.
pub fn track(
    sensors: &[TrackSensor],
    reports: &[TrackReport],
    opts: &TrackOptions,
) -> Result<TrackSolution, CoreError> {
    let (reports, fit) = fitted(sensors, reports, opts)?;
    let prob = solve::Problem {
        sensors,
        reports: &reports,
        opts,
    };
    let spans = coverage::spans(&prob, &fit);
    let times = output_times(&fit.spline, opts.step_s)?;
    let covs = covariance::at_times(&prob, &fit, &times)?;
    let points = times
        .iter()
        .zip(covs)
        .map(|(&t, c)| {
            let (pos, vel) = fit.spline.eval(t);
            let status = match spans[fit.spline.span_of(t)] {
                None => PointStatus::Tracked,
                Some(r) => PointStatus::Gap(r),
            };
            TrackPoint {
                t,
                pos,
                vel,
                cov: c.cov,
                cov_exact: c.cov_exact,
                status,
            }
        })
        .collect();
    Ok(TrackSolution {
        gaps: coverage::gaps(&fit.spline, &spans),
        points,
        taus: fit.eval.seen.iter().map(|s| s.tau).collect(),
        residuals: fit.eval.r.clone(),
        weights: fit.weights.clone(),
        outliers: fit.outliers,
        iterations: fit.iterations,
        converged: fit.converged,
        spline: fit.spline,
    })
}

/// The output times: the multiples of `step` from the first knot to the last (whole
/// steps of the data set's clock, so two tracks of one record line up).
pub fn output_times(spline: &Spline, step: f64) -> Result<Vec<f64>, CoreError> {
    let first = (spline.t0 / step).ceil();
    let last = (spline.t_end() / step).floor();
    let n = last - first;
    if n.is_nan() || n >= MAX_TRACK_POINTS as f64 {
        return Err(CoreError::InvalidOption(format!(
            "over {MAX_TRACK_POINTS} output points: a longer step"
        )));
    }
    if n < 0.0 {
        return Ok(Vec::new());
    }
    Ok((0..=n as usize)
        .map(|k| (first + k as f64) * step)
        .collect())
}
