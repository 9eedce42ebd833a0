//! The modern locator: maximum likelihood of (x, y, bias) with the exact propagation delay
//! inside the model, robust losses, calibrated covariance and actionable diagnostics.
//!
//! Read in this order, a stage a file:
//! - [`options`](MlOptions): what the fit assumes (bias given or estimated, a bias prior,
//!   the loss, bins, the noise model) and the levels of its tests;
//! - `model` and `problem`: each report's model bearing with the exact emission time and
//!   its analytic gradient; the residuals, the Jacobian and the costs;
//! - `start`: a closed-form start, free of local minima, refined on delay-corrected
//!   positions;
//! - `lm`: Levenberg-Marquardt with iteratively reweighted least squares, stopping with a
//!   [`Termination`] reason;
//! - `fit`: the pipeline of one fit: least squares (or Huber, then the robust loss), the
//!   binned stage (`binned_stage`, the exact likelihood of binned bearings, `binned`), the
//!   noise, the covariance (`covariance`), the residuals and the diagnostics
//!   (`diagnostics`);
//! - `given_bias`: with the bias given, the test of it against the bearings;
//! - `wind`: a sensor's share of the field's wind, for the joint estimate.

pub mod binned;
mod binned_stage;
mod covariance;
mod diagnostics;
mod fit;
mod given_bias;
pub(crate) mod linalg;
mod lm;
mod loss;
mod model;
mod options;
mod problem;
mod solution;
mod start;
mod wind;

pub use crate::warning::Warning;
pub use linalg::add_spread;
pub(crate) use linalg::{add_offset_share, eliminate, inv_sym};
pub use loss::Loss;
pub use model::{Medium, Prediction, predict, predict_in_medium};
pub use options::{
    GIVEN_BIAS_LEVEL, GIVEN_BIAS_MIN_DOF, MAX_SENSOR_HEIGHT_M, MlOptions, NoiseModel,
    sensor_height_problem,
};
pub use solution::{MlSolution, ReportResidual, Termination};
pub use start::closed_form_start;
pub use wind::{
    FieldWind, MAX_WIND_SD, MAX_WIND_STEPS, WindOutcome, WindShare, solve_field_wind, wind_share,
};

use crate::bias::BiasMode;
use crate::error::CoreError;
use crate::report::SensorData;

/// Locates one sensor by maximum likelihood (or a robust M-estimate).
///
/// Every report of the sensor, from every target, enters one fit; each residual recomputes
/// the exact emission time for the current sensor position. A given bias is tested
/// against the bearings unless [`MlOptions::check_given_bias`] is off.
///
/// # Examples
///
/// ```
/// use senloc_core::angle::bearing;
/// use senloc_core::propagation::emission_time;
/// use senloc_core::{Leg, Observation, SensorData, TargetPass, Track, Trajectory};
///
/// // A target flying east at 50 m/s, 200 m up; a sensor 500 m north of its track,
/// // rotated 3 degrees; sound at 340.5 m/s.
/// let c = 340.5;
/// let track = Track::Leg(Leg { course: 90f64.to_radians(), speed: 50.0,
///     x_ref: 0.0, y_ref: 0.0, t_ref: 0.0, z: 200.0 });
/// let (sx, sy, bias) = (2500.0, 500.0, 3f64.to_radians());
/// let reports: Vec<Observation> = (0..100)
///     .map(|k| {
///         let t = k as f64;
///         let tau = emission_time(&track, [sx, sy, 0.0], t, c).unwrap();
///         let p = track.position(tau);
///         Observation::new(t, bearing(sx, sy, p[0], p[1]) + bias)
///     })
///     .collect();
/// let data = SensorData {
///     sensor: "DR500",
///     passes: vec![TargetPass { target: "T1", track: &track, reports: reports.into() }],
/// };
/// use senloc_core::ml::{MlOptions, locate_ml};
/// let sol = locate_ml(&data, &MlOptions { sound_speed: c, ..MlOptions::default() }).unwrap();
/// assert!((sol.x - sx).abs() < 1e-3 && (sol.y - sy).abs() < 1e-3);
/// assert!((sol.bias - bias).abs() < 1e-7);
/// assert!(sol.converged && sol.unreliable.is_empty());
/// ```
pub fn locate_ml(data: &SensorData<'_>, opts: &MlOptions) -> Result<MlSolution, CoreError> {
    let sol = match fit::fit(data, opts) {
        // Exactly confounded with the position (a straight leg at one speed): solve with
        // the offset given rather than fail the sensor, and say so.
        Err(CoreError::Degenerate(crate::Degeneracy::SingularInformation))
            if opts.estimate_clock =>
        {
            let o = MlOptions {
                estimate_clock: false,
                ..*opts
            };
            let mut sol = fit::fit(data, &o)?;
            sol.warnings
                .push(Warning::ClockNotIdentifiable { offset_s: 0.0 });
            sol
        }
        r => r?,
    };
    Ok(match opts.bias {
        BiasMode::Given(_) => given_bias::test_given_bias(data, opts, sol),
        BiasMode::Estimate => sol,
    })
}
