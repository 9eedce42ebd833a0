//! The bearing of a report from a path that is itself unknown: the emission time solved
//! on the spline inside every evaluation, and the derivatives with respect to the
//! control points (the emission sliding along the path as it moves) and the sensor's
//! position and bias.
//!
//! With the wavefront's centre `A = p(tau) + w (t - tau)`, `r = A - S`, `u = r / |r|`,
//! `v_a = p'(tau) - w` and `D = c + u . v_a` (positive while the target is subsonic in
//! the air), implicit differentiation of `|r| = c (t - tau)` gives, for a control point's
//! x (weight `B_k(tau)`), `d tau = -u_x B_k / D`, hence
//! `d theta / d c_kx = B_k (g_x - (g . v_a) u_x / D)` with `g = (r_y, -r_x) / rho^2` the
//! gradient of the compass bearing; for the sensor, `d theta / d S = (g . v_a) u / D - g`
//! (the same as `ml::model`'s `d theta / d S`). The solve is the safeguarded Newton of
//! `propagation::emission_time_newton`, in the wind (which that function does not take).

use super::spline::{Basis, Spline};
use crate::error::CoreError;
use crate::ml::Medium;

/// One report's model bearing and its derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seen {
    /// Compass bearing (radians) of the wave's centre from the sensor.
    pub theta: f64,
    /// Emission time (s).
    pub tau: f64,
    /// The control points it depends on, and the derivatives of theta with respect to
    /// their x and y.
    pub basis: Basis,
    pub d_ctrl: [[f64; 2]; 4],
    /// d theta / d (sensor x, sensor y).
    pub d_sensor: [f64; 2],
    /// Horizontal range to the wave's centre (m).
    pub rho: f64,
}

/// The emission time of the sound heard at `s` (x, y) at `t`, in the medium `m`:
/// the root of `f(tau) = |p(tau) + w (t - tau) - S| - c (t - tau)`, increasing while
/// subsonic, by Newton kept inside a bracket.
/// `vmax` bounds the path's speed through the air ([`air_speed_bound`]), computed once
/// for all the reports of one evaluation.
pub fn emission_on(
    spline: &Spline,
    s: [f64; 2],
    t: f64,
    m: &Medium,
    vmax: f64,
) -> Result<f64, CoreError> {
    if !m.c.is_finite() {
        return Ok(t);
    }
    if vmax >= m.c {
        return Err(CoreError::Supersonic {
            speed: vmax,
            c: m.c,
        });
    }
    let f = |tau: f64| {
        let (p, v) = spline.eval(tau);
        let d = t - tau;
        let r = [
            p[0] + m.wind[0] * d - s[0],
            p[1] + m.wind[1] * d - s[1],
            -m.sensor_z,
        ];
        let dist = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        let va = [v[0] - m.wind[0], v[1] - m.wind[1]];
        let ud = if dist > 0.0 {
            (r[0] * va[0] + r[1] * va[1]) / dist
        } else {
            0.0
        };
        (dist - m.c * d, ud + m.c)
    };
    let (f_hi, _) = f(t);
    if f_hi <= 0.0 {
        return Ok(t);
    }
    Ok(crate::propagation::bracketed_newton(
        f,
        t,
        f_hi,
        m.c,
        vmax,
        1e-9,
        1e-12 * t.abs().max(1.0),
    ))
}

/// A bound on the path's speed through the air (m/s).
pub fn air_speed_bound(spline: &Spline, m: &Medium) -> f64 {
    spline.max_speed() + m.wind[0].hypot(m.wind[1])
}

/// The model bearing of a report heard at `t` by a sensor at `s`, with its derivatives;
/// `vmax` as for [`emission_on`].
pub fn seen(
    spline: &Spline,
    s: [f64; 2],
    t: f64,
    m: &Medium,
    vmax: f64,
) -> Result<Seen, CoreError> {
    let tau = emission_on(spline, s, t, m, vmax)?;
    let basis = spline.basis(tau);
    let (p, v) = spline.eval(tau);
    let d = if m.c.is_finite() { t - tau } else { 0.0 };
    let r = [
        p[0] + m.wind[0] * d - s[0],
        p[1] + m.wind[1] * d - s[1],
        -m.sensor_z,
    ];
    let rho2 = r[0] * r[0] + r[1] * r[1];
    if rho2 <= 0.0 {
        return Err(crate::Degeneracy::SingularInformation.into());
    }
    let g = [r[1] / rho2, -r[0] / rho2];
    let mut k = [0.0; 2];
    if m.c.is_finite() {
        let dist = (rho2 + r[2] * r[2]).sqrt();
        let va = [v[0] - m.wind[0], v[1] - m.wind[1]];
        let dd = m.c + (r[0] * va[0] + r[1] * va[1]) / dist;
        let gv = g[0] * va[0] + g[1] * va[1];
        k = [gv * r[0] / dist / dd, gv * r[1] / dist / dd];
    }
    let dx = g[0] - k[0];
    let dy = g[1] - k[1];
    Ok(Seen {
        theta: r[0].atan2(r[1]),
        tau,
        basis,
        d_ctrl: std::array::from_fn(|i| [basis.pos[i] * dx, basis.pos[i] * dy]),
        d_sensor: [-dx, -dy],
        rho: rho2.sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::wrap_pi;
    use crate::propagation::emission_time_newton;
    use crate::track::Trajectory;

    struct On<'a>(&'a Spline);
    impl Trajectory for On<'_> {
        fn position(&self, t: f64) -> [f64; 3] {
            let (p, _) = self.0.eval(t);
            [p[0], p[1], 0.0]
        }
        fn velocity(&self, t: f64) -> [f64; 3] {
            let (_, v) = self.0.eval(t);
            [v[0], v[1], 0.0]
        }
        fn span(&self) -> (f64, f64) {
            (f64::NEG_INFINITY, f64::INFINITY)
        }
        fn max_speed(&self) -> f64 {
            self.0.max_speed()
        }
    }

    fn curve() -> Spline {
        Spline {
            t0: 0.0,
            h: 4.0,
            ctrl: (0..12)
                .map(|i| {
                    let a = i as f64 * 0.25;
                    [600.0 * a.sin() - 200.0, 500.0 * a.cos() + 40.0 * i as f64]
                })
                .collect(),
        }
    }

    #[test]
    fn emission_agrees_with_the_projects_newton_in_still_air() {
        let sp = curve();
        let m = Medium::still(340.0);
        for &t in &[3.0, 11.0, 20.5, 33.0] {
            let a = emission_on(&sp, [300.0, -900.0], t, &m, air_speed_bound(&sp, &m)).unwrap();
            let b = emission_time_newton(&On(&sp), [300.0, -900.0, 0.0], t, 340.0).unwrap();
            assert!((a - b).abs() < 1e-8, "{a} {b}");
        }
    }

    #[test]
    fn derivatives_match_finite_differences_in_wind() {
        let sp = curve();
        let m = Medium {
            c: 335.0,
            wind: [4.0, -3.0],
            sensor_z: 1.5,
        };
        let s = [250.0, -700.0];
        let t = 17.3;
        let a = seen(&sp, s, t, &m, air_speed_bound(&sp, &m)).unwrap();
        let h = 1e-4;
        for i in 0..4 {
            for c in 0..2 {
                let mut p = sp.clone();
                p.ctrl[a.basis.first + i][c] += h;
                let mut q = sp.clone();
                q.ctrl[a.basis.first + i][c] -= h;
                let num = wrap_pi(
                    seen(&p, s, t, &m, air_speed_bound(&p, &m)).unwrap().theta
                        - seen(&q, s, t, &m, air_speed_bound(&q, &m)).unwrap().theta,
                ) / (2.0 * h);
                assert!(
                    (num - a.d_ctrl[i][c]).abs() < 1e-9,
                    "{i} {c}: {num} {}",
                    a.d_ctrl[i][c]
                );
            }
        }
        for c in 0..2 {
            let mut sp1 = s;
            sp1[c] += h;
            let mut sp2 = s;
            sp2[c] -= h;
            let num = wrap_pi(
                seen(&sp, sp1, t, &m, air_speed_bound(&sp, &m))
                    .unwrap()
                    .theta
                    - seen(&sp, sp2, t, &m, air_speed_bound(&sp, &m))
                        .unwrap()
                        .theta,
            ) / (2.0 * h);
            assert!(
                (num - a.d_sensor[c]).abs() < 1e-9,
                "{num} {}",
                a.d_sensor[c]
            );
        }
        // The emission equation holds.
        let (p, _) = sp.eval(a.tau);
        let d = t - a.tau;
        let r = ((p[0] + m.wind[0] * d - s[0]).powi(2)
            + (p[1] + m.wind[1] * d - s[1]).powi(2)
            + 1.5f64.powi(2))
        .sqrt();
        assert!((r - m.c * d).abs() < 1e-6);
    }
}
