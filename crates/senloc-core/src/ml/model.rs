//! The bearing model with the exact propagation delay, and its analytic derivatives.
//!
//! The model, in a wind `w` (horizontal, m/s) with sound at `c` (m/s) in the air: the
//! sound heard at the sensor `S` at reception time `t` left the target at `tau`, where
//! `|A - S| = c (t - tau)` and `A = p(tau) + w (t - tau)` is the centre the air has
//! carried the wavefront to; the sensor hears the wave along its normal, so the model
//! bearing is the compass bearing from `S` to `A`. Without wind `A` is the target at
//! emission. With `r = A - S`, `u = r / |r|`, `v_a = v - w` the target's velocity through
//! the air and `D = c + u . v_a` (positive while the target is subsonic in the air):
//! - `d tau / d S = u / D`, so `d theta / d S = grad(theta) . (v_a (u / D) - I)`;
//! - `d tau / d t = (c - u . w) / D`, so `d theta / d t = grad(theta) . (v_a d tau/dt + w)`
//!   (a clock offset `delta` of the reports, `t = t_report - delta`, gives
//!   `d theta / d delta = - d theta / d t`);
//! - `d theta / d w_j = (t - tau) (grad_j(theta) - g u_j / D)` with
//!   `g = grad(theta) . v_a`.
//!
//! `grad(theta) = (r_y, -r_x) / rho^2` with `rho` the horizontal range. The sensor stands
//! `sensor_z` above the ground plane the track's z is measured from.

use crate::error::CoreError;
use crate::propagation::{Emission, emission_in_wind, emission_in_wind_near};
use crate::track::Track;

/// The model bearing of one report and its derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Bearing (radians) from the sensor to the (wind-carried) source.
    pub theta: f64,
    pub d_dx: f64,
    pub d_dy: f64,
    /// With respect to the reception time (rad/s): a clock offset's column is its negative.
    pub d_dt: f64,
    /// With respect to the wind's east and north components (rad per m/s).
    pub d_dw: [f64; 2],
    /// Horizontal distance from the sensor to the source (m).
    pub rho: f64,
    /// Height of the source above the sensor (m).
    pub dz: f64,
    /// Emission time (s).
    pub tau: f64,
    /// Target position at emission.
    pub p: [f64; 3],
}

/// What the model assumes beyond the track: the speed of sound (m/s; infinite for none),
/// the wind (east, north; m/s) and the sensor's height above the ground plane (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Medium {
    pub c: f64,
    pub wind: [f64; 2],
    pub sensor_z: f64,
}

impl Medium {
    /// Still air at `c`, the sensor on the ground.
    pub fn still(c: f64) -> Self {
        Medium {
            c,
            wind: [0.0, 0.0],
            sensor_z: 0.0,
        }
    }
}

/// Predicts the bearing a sensor at (`sx`, `sy`, 0) sees for a reception at `t`, in still
/// air at `c`.
///
/// On a sampled track the emission time may fall before the first sample while the solver
/// explores; the track is then extrapolated (the caller checks the final answer).
pub fn predict(track: &Track, sx: f64, sy: f64, t: f64, c: f64) -> Result<Prediction, CoreError> {
    predict_in_medium(track, sx, sy, t, &Medium::still(c))
}

/// [`predict`] in a medium: wind, sensor height.
pub fn predict_in_medium(
    track: &Track,
    sx: f64,
    sy: f64,
    t: f64,
    m: &Medium,
) -> Result<Prediction, CoreError> {
    let em = emission_in_wind(track, [sx, sy, m.sensor_z], t, m.c, m.wind)?;
    Ok(from_emission(em, sx, sy, t, m))
}

/// A report's model short of the bearing itself: where the sensor sees the wave's centre
/// (`east`, `north` of it), and the bearing's derivatives. The solver takes the residual
/// from it against the reported bearing, one arctangent of a small angle, and never
/// needs the bearing.
#[derive(Debug, Clone, Copy)]
pub(super) struct View {
    pub(super) east: f64,
    pub(super) north: f64,
    pub(super) d_dx: f64,
    pub(super) d_dy: f64,
    pub(super) d_dt: f64,
    pub(super) d_dw: [f64; 2],
    pub(super) rho: f64,
    pub(super) dz: f64,
    /// The 3-D distance from the sensor to the wave's centre (m).
    pub(super) dist: f64,
    pub(super) tau: f64,
    pub(super) p: [f64; 3],
}

impl View {
    fn prediction(self) -> Prediction {
        Prediction {
            // libm's atan2 (within an ulp, as the C library's): the C library's saves and
            // restores the rounding mode on every call.
            theta: libm::atan2(self.east, self.north),
            d_dx: self.d_dx,
            d_dy: self.d_dy,
            d_dt: self.d_dt,
            d_dw: self.d_dw,
            rho: self.rho,
            dz: self.dz,
            tau: self.tau,
            p: self.p,
        }
    }
}

/// The emission of one report for a solver that asks again and again: `hint` carries the
/// track segment of the last emission from call to call (`usize::MAX` for none), and
/// `near` a segment near the reception's, where known, to search from without one. `s`
/// is the sensor (x, y, height).
#[inline(always)]
pub(super) fn emission_hinted(
    track: &Track,
    s: [f64; 3],
    t: f64,
    m: &Medium,
    hint: &mut usize,
    near: Option<usize>,
) -> Result<Emission, CoreError> {
    match track {
        Track::Sampled(tr) => {
            let start = (*hint != usize::MAX).then_some(*hint);
            let (em, k) = emission_in_wind_near(tr, s, t, m.c, m.wind, start, near)?;
            *hint = k;
            Ok(em)
        }
        Track::Leg(_) => emission_in_wind(track, s, t, m.c, m.wind),
    }
}

fn from_emission(em: Emission, sx: f64, sy: f64, t: f64, m: &Medium) -> Prediction {
    view(em, sx, sy, t, m).prediction()
}

/// The [`View`] of emission `em` from a sensor at (`sx`, `sy`) for a reception at `t`.
/// Inlined into the solver's evaluation, which drops what it does not use (the wind's
/// derivatives).
#[inline(always)]
pub(super) fn view(em: Emission, sx: f64, sy: f64, t: f64, m: &Medium) -> View {
    let (tau, p) = (em.tau, em.p);
    let d = if m.c.is_finite() { t - tau } else { 0.0 };
    let w = [m.wind[0], m.wind[1], 0.0];
    // The wave's centre, and the sensor's view of it.
    let a = [p[0] + w[0] * d, p[1] + w[1] * d, p[2]];
    let (e, n, z) = (a[0] - sx, a[1] - sy, a[2] - m.sensor_z);
    let rho2 = e * e + n * n;
    let va = [em.v[0] - w[0], em.v[1] - w[1], em.v[2]];
    let finite = m.c.is_finite();
    // With r = (e, n, z) and |r| = c (t - tau) (the emission's own equation), u / D is
    // r / D' with D' = c |r| + r . v_a = |r| D: one reciprocal, of rho^2 D', serves both
    // rho^2 and D'.
    let r3 = if finite {
        m.c * d
    } else {
        (rho2 + z * z).sqrt()
    };
    let dd = m.c * r3 + e * va[0] + n * va[1] + z * va[2];
    let moving = finite && r3 > 0.0;
    let inv = 1.0 / (rho2 * if moving { dd } else { 1.0 });
    let inv_rho2 = if moving { dd * inv } else { inv };
    let grad = [n * inv_rho2, -e * inv_rho2];
    let (mut d_dx, mut d_dy) = (-grad[0], -grad[1]);
    let gv = grad[0] * va[0] + grad[1] * va[1];
    let mut d_dt = gv;
    let mut d_dw = [0.0, 0.0];
    if moving {
        let inv_dd = rho2 * inv;
        // d tau / d S = u / D = r / D', times d theta / d tau = g.
        let k = gv * inv_dd;
        d_dx += k * e;
        d_dy += k * n;
        let dtau_dt = (m.c * r3 - e * w[0] - n * w[1]) * inv_dd;
        d_dt = gv * dtau_dt + grad[0] * w[0] + grad[1] * w[1];
        d_dw = [d * (grad[0] - k * e), d * (grad[1] - k * n)];
    }
    View {
        east: e,
        north: n,
        d_dx,
        d_dy,
        d_dt,
        d_dw,
        rho: rho2.sqrt(),
        dz: z,
        dist: r3,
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

    #[test]
    fn wind_time_and_height_derivatives_match_finite_differences() {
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
        let m = Medium {
            c: 331.0,
            wind: [7.0, -4.0],
            sensor_z: 12.0,
        };
        let (sx, sy) = (200.0, 400.0);
        for &t in &[5.0, 15.0, 30.0, 45.0] {
            let p = predict_in_medium(&sampled, sx, sy, t, &m).unwrap();
            let th = |dx: f64, dy: f64, dt: f64, dw: [f64; 2]| {
                let mm = Medium {
                    wind: [m.wind[0] + dw[0], m.wind[1] + dw[1]],
                    ..m
                };
                predict_in_medium(&sampled, sx + dx, sy + dy, t + dt, &mm)
                    .unwrap()
                    .theta
            };
            let h = 1e-4;
            let fd = |a: f64, b: f64| wrap_pi(a - b) / (2.0 * h);
            assert_abs_diff_eq!(
                p.d_dx,
                fd(th(h, 0.0, 0.0, [0.0; 2]), th(-h, 0.0, 0.0, [0.0; 2])),
                epsilon = 1e-8
            );
            assert_abs_diff_eq!(
                p.d_dt,
                fd(th(0.0, 0.0, h, [0.0; 2]), th(0.0, 0.0, -h, [0.0; 2])),
                epsilon = 1e-8
            );
            for j in 0..2 {
                let mut dw = [0.0; 2];
                dw[j] = h;
                let mut mw = [0.0; 2];
                mw[j] = -h;
                assert_abs_diff_eq!(
                    p.d_dw[j],
                    fd(th(0.0, 0.0, 0.0, dw), th(0.0, 0.0, 0.0, mw)),
                    epsilon = 1e-8
                );
            }
        }
        // In still air the wind and the height change nothing but what they must.
        let still = predict_in_medium(&sampled, sx, sy, 30.0, &Medium::still(331.0)).unwrap();
        let old = predict(&sampled, sx, sy, 30.0, 331.0).unwrap();
        assert_eq!(still, old);
    }
}
