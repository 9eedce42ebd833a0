//! The bearing model with the exact propagation delay, and its analytic derivatives.

use crate::error::CoreError;
use crate::propagation::{Emission, emission, emission_sampled_from};
use crate::track::Track;

/// The model bearing of one report and its gradient with respect to the sensor position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Bearing (radians) from the sensor to the target at emission time.
    pub theta: f64,
    pub d_dx: f64,
    pub d_dy: f64,
    /// Horizontal distance from the sensor to the target at emission (m).
    pub rho: f64,
    /// Emission time (s).
    pub tau: f64,
    /// Target position at emission.
    pub p: [f64; 3],
}

/// Predicts the bearing a sensor at (`sx`, `sy`, 0) sees for a reception at `t`.
///
/// With `e, n` the east and north offsets of the target from the sensor and
/// `rho^2 = e^2 + n^2`: `d theta/d x0 = -n / rho^2`, `d theta/d y0 = e / rho^2`; the
/// delay moves the emission time by `u / (c + u.v)` per metre of sensor motion (u the unit
/// vector from the sensor to the target), which adds `g u_h / (c + u.v)` with
/// `g = (n vx - e vy) / rho^2`. On a sampled track the emission time may fall before the
/// first sample while the solver explores; the track is then extrapolated (the caller
/// checks the final answer).
pub fn predict(track: &Track, sx: f64, sy: f64, t: f64, c: f64) -> Result<Prediction, CoreError> {
    let em = emission(track, [sx, sy, 0.0], t, c)?;
    Ok(from_emission(em, sx, sy, c))
}

/// [`predict`] for a solver that calls it again and again for one report: `hint` carries
/// the track segment of the last emission from call to call (`usize::MAX` for none).
pub(super) fn predict_hinted(
    track: &Track,
    sx: f64,
    sy: f64,
    t: f64,
    c: f64,
    hint: &mut usize,
) -> Result<Prediction, CoreError> {
    let em = match track {
        Track::Sampled(tr) => {
            let start = (*hint != usize::MAX).then_some(*hint);
            let (em, k) = emission_sampled_from(tr, [sx, sy, 0.0], t, c, start)?;
            *hint = k;
            em
        }
        Track::Leg(_) => emission(track, [sx, sy, 0.0], t, c)?,
    };
    Ok(from_emission(em, sx, sy, c))
}

fn from_emission(em: Emission, sx: f64, sy: f64, c: f64) -> Prediction {
    let (tau, p) = (em.tau, em.p);
    let (e, n) = (p[0] - sx, p[1] - sy);
    let rho2 = e * e + n * n;
    let theta = e.atan2(n);
    let mut d_dx = -n / rho2;
    let mut d_dy = e / rho2;
    if c.is_finite() {
        let v = em.v;
        let r3 = (rho2 + p[2] * p[2]).sqrt();
        if r3 > 0.0 {
            let u = [e / r3, n / r3, p[2] / r3];
            let denom = c + u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
            let g = (n * v[0] - e * v[1]) / rho2;
            d_dx += g * u[0] / denom;
            d_dy += g * u[1] / denom;
        }
    }
    Prediction {
        theta,
        d_dx,
        d_dy,
        rho: rho2.sqrt(),
        tau,
        p,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::wrap_pi;
    use crate::track::{Leg, SampledTrack, TrackSample};
    use approx::assert_abs_diff_eq;

    #[test]
    fn gradient_matches_finite_differences() {
        let leg = Track::Leg(Leg {
            course: 1.2,
            speed: 80.0,
            x_ref: -300.0,
            y_ref: 50.0,
            t_ref: 0.0,
            z: 150.0,
        });
        let sampled = Track::Sampled(
            SampledTrack::new(vec![
                TrackSample {
                    t: 0.0,
                    x: -2000.0,
                    y: 0.0,
                    z: 100.0,
                },
                TrackSample {
                    t: 20.0,
                    x: -500.0,
                    y: 300.0,
                    z: 120.0,
                },
                TrackSample {
                    t: 60.0,
                    x: 1500.0,
                    y: -200.0,
                    z: 80.0,
                },
            ])
            .unwrap(),
        );
        for tr in [&leg, &sampled] {
            for &t in &[5.0, 15.0, 30.0, 45.0] {
                for &c in &[331.0, f64::INFINITY] {
                    let (sx, sy) = (200.0, 400.0);
                    let p = predict(tr, sx, sy, t, c).unwrap();
                    let h = 1e-4;
                    let fx = |dx: f64, dy: f64| predict(tr, sx + dx, sy + dy, t, c).unwrap().theta;
                    let nx = wrap_pi(fx(h, 0.0) - fx(-h, 0.0)) / (2.0 * h);
                    let ny = wrap_pi(fx(0.0, h) - fx(0.0, -h)) / (2.0 * h);
                    assert_abs_diff_eq!(p.d_dx, nx, epsilon = 1e-8);
                    assert_abs_diff_eq!(p.d_dy, ny, epsilon = 1e-8);
                }
            }
        }
    }
}
