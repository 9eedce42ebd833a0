//! The Cramér–Rao lower bound of a sensor's position and bias.

use crate::error::CoreError;
use crate::ml::{inv_sym, predict};
use crate::report::SensorData;

/// The bound at the truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// Bound on the position covariance (m^2).
    pub cov_xy: [[f64; 2]; 2],
    /// `sqrt(trace)`: the least RMSE of any unbiased position estimate (m).
    pub rmse: f64,
    /// Bound on the bias standard deviation (radians); `None` with the bias known.
    pub sd_bias: Option<f64>,
}

/// The CRLB for a sensor at (`x`, `y`) hearing the reports' targets at the reports'
/// reception times with bearing noise `sigma` (radians; a report's own sigma overrides),
/// and the bias known or not.
///
/// Fisher information `F = sum h_i h_i^T / sigma_i^2` with `h_i` the gradient of the model
/// bearing (delay included) with respect to (x, y, bias). With the bias unknown the
/// position bound is the inverse of the Schur complement, i.e. the position block of
/// `F^-1`; with it known, `A^-1` of the position block `A`.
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
/// use senloc_core::bound::crlb;
/// let unknown = crlb(&data, sx, sy, 1f64.to_radians(), c, false).unwrap();
/// let known = crlb(&data, sx, sy, 1f64.to_radians(), c, true).unwrap();
/// // Knowing the bias never hurts; the bound scales with the noise.
/// assert!(known.rmse <= unknown.rmse);
/// let half = crlb(&data, sx, sy, 0.5f64.to_radians(), c, false).unwrap();
/// assert!((half.rmse - unknown.rmse / 2.0).abs() < 1e-9 * unknown.rmse);
/// ```
pub fn crlb(
    data: &SensorData<'_>,
    x: f64,
    y: f64,
    sigma: f64,
    sound_speed: f64,
    bias_known: bool,
) -> Result<Bound, CoreError> {
    let mut f = [[0.0; 3]; 3];
    for pass in &data.passes {
        for o in pass.reports.iter() {
            let p = predict(pass.track, x, y, o.time, sound_speed)?;
            let s = o.sigma.unwrap_or(sigma) / o.weight.sqrt();
            let h = [p.d_dx, p.d_dy, 1.0];
            for a in 0..3 {
                for b in 0..3 {
                    f[a][b] += h[a] * h[b] / (s * s);
                }
            }
        }
    }
    let np = if bias_known { 2 } else { 3 };
    let inv = inv_sym(&f, np).ok_or(CoreError::Degenerate(crate::Degeneracy::ParallelLines {
        cond: 0.0,
    }))?;
    let cov_xy = [[inv[0][0], inv[0][1]], [inv[1][0], inv[1][1]]];
    Ok(Bound {
        cov_xy,
        rmse: (inv[0][0] + inv[1][1]).sqrt(),
        sd_bias: (!bias_known).then(|| inv[2][2].sqrt()),
    })
}
