//! Emitter fixes, the telemetry dual: bearings taken at known stations toward an unknown
//! source, after Lenth (1981), "On finding the source of a signal", Technometrics 23(2).
//!
//! Station `i` at (x_i, y_i) measures `theta_i`, the compass bearing toward the source `s`;
//! `mu_i(s)` is the true one. Estimators:
//! - `Lsq`: the plain least-squares intersection of the bearing lines (closed form);
//! - `Mle`: von Mises maximum likelihood, `max sum cos(theta_i - mu_i(s))`, solved as least
//!   squares on `2 sin(r_i / 2)` (whose square is `2 (1 - cos r_i)`);
//! - `Huber`, `Andrews`: M-estimators on `t_i = sqrt(2 kappa (1 - cos r_i))` (signed), by
//!   iteratively reweighted least squares from the least-squares intersection.
//!
//! Kappa comes from the mean resultant length `C = mean cos r_i` of the residuals by
//! inverting `A(kappa) = I1(kappa) / I0(kappa) = C`; the M-estimators weight that mean
//! with their own weights, re-estimating kappa at each iteration, so a rejected bearing
//! stops inflating the spread (with Lenth's unweighted C, one wild bearing in six keeps
//! kappa so low that Andrews never rejects it). The covariance is the inverse of the
//! weighted information `sum w_i g_i g_i^T` (g the gradient of mu) scaled by `1/kappa`.

use crate::angle::wrap_pi;
use crate::error::{CoreError, Degeneracy};
use crate::ml::{Loss, inv_sym};
use crate::uncertainty::Ellipse;

/// One bearing toward the source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StationBearing {
    pub x: f64,
    pub y: f64,
    /// Compass bearing (radians) from the station toward the source.
    pub bearing: f64,
}

/// Which of Lenth's estimators.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FixEstimator {
    Lsq,
    Mle,
    /// Huber's psi with tuning constant c (Lenth: 1.5).
    Huber(f64),
    /// Andrews' sine psi with tuning constant c (Lenth: 1.5).
    Andrews(f64),
}

/// A fix and its uncertainty.
#[derive(Debug, Clone, PartialEq)]
pub struct Fix {
    pub x: f64,
    pub y: f64,
    /// Covariance of (x, y); `None` with two bearings, which fix a point but not its spread.
    pub cov: Option<[[f64; 2]; 2]>,
    /// The von Mises concentration of the residuals (infinite when they are all zero).
    pub kappa: f64,
    pub n: usize,
    pub iterations: usize,
    pub converged: bool,
}

impl Fix {
    /// The 95% ellipse, with `2 F(2, n - 2)` as the quantile since kappa is estimated.
    pub fn ellipse95(&self) -> Option<Ellipse> {
        let c = self.cov?;
        let m = self.n.saturating_sub(2).max(1) as f64;
        Some(Ellipse::from_cov(c, m * (0.05f64.powf(-2.0 / m) - 1.0)))
    }
}

/// Modified Bessel function ratio `A(k) = I1(k) / I0(k)`, by the power series (k < 10)
/// and the asymptotic expansion beyond (whose first omitted term is below 1e-8 there).
pub fn bessel_ratio(k: f64) -> f64 {
    if k < 50.0 {
        let (mut i0, mut i1) = (0.0, 0.0);
        let mut term0: f64 = 1.0; // (k/2)^(2m) / (m!)^2
        let q = 0.25 * k * k;
        for m in 0..400 {
            let mf = m as f64;
            if m > 0 {
                term0 *= q / (mf * mf);
            }
            i0 += term0;
            i1 += term0 * (0.5 * k) / (mf + 1.0);
            if term0 < 1e-17 * i0 {
                break;
            }
        }
        i1 / i0
    } else {
        // A(k) ~ 1 - 1/(2k) - 1/(8k^2) - 1/(8k^3) - 25/(128 k^4)
        1.0 - 0.5 / k - 0.125 / (k * k) - 0.125 / k.powi(3) - 25.0 / (128.0 * k.powi(4))
    }
}

/// Kappa with `A(kappa) = c`, by bisection on the monotone ratio.
pub fn kappa_from_resultant(c: f64) -> f64 {
    if c.is_nan() || c <= 0.0 {
        return 0.0;
    }
    if c >= 1.0 - 1e-12 {
        return f64::INFINITY;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while bessel_ratio(hi) < c {
        hi *= 2.0;
        if hi > 1e12 {
            return hi;
        }
    }
    for _ in 0..200 {
        let m = 0.5 * (lo + hi);
        if bessel_ratio(m) < c {
            lo = m;
        } else {
            hi = m;
        }
        if hi - lo <= 1e-12 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

fn mu_and_grad(b: &StationBearing, x: f64, y: f64) -> (f64, [f64; 2]) {
    let (e, n) = (x - b.x, y - b.y);
    let r2 = (e * e + n * n).max(1e-300);
    (e.atan2(n), [n / r2, -e / r2])
}

fn lsq(obs: &[StationBearing], w: Option<&[f64]>) -> Option<(f64, f64)> {
    // Minimise sum w_i ((x - x_i) cos th - (y - y_i) sin th)^2 / rho_i^0: linear in (x, y).
    let (mut a, mut bm, mut d, mut g0, mut g1) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (i, o) in obs.iter().enumerate() {
        let wi = w.map_or(1.0, |w| w[i]);
        let (s, c) = o.bearing.sin_cos();
        let rhs = o.x * c - o.y * s;
        a += wi * c * c;
        bm += -wi * c * s;
        d += wi * s * s;
        g0 += wi * c * rhs;
        g1 += -wi * s * rhs;
    }
    let det = a * d - bm * bm;
    if det.is_nan() || det <= 1e-12 * (a + d).powi(2) {
        return None;
    }
    Some(((d * g0 - bm * g1) / det, (a * g1 - bm * g0) / det))
}

/// Locates the source of one group of bearings.
pub fn fix(obs: &[StationBearing], est: FixEstimator) -> Result<Fix, CoreError> {
    let n = obs.len();
    if n < 2 {
        return Err(Degeneracy::TooFewReports {
            have: n,
            need: 2,
            why: "two bearing lines fix a point".into(),
        }
        .into());
    }
    let (sx, sy) = (obs[0].x, obs[0].y);
    let spread = obs
        .iter()
        .map(|o| (o.x - sx).hypot(o.y - sy))
        .fold(0.0, f64::max);
    if spread < 1e-6 {
        return Err(Degeneracy::TooFewReports {
            have: 1,
            need: 2,
            why: "every bearing was taken at one station, and bearings from one place cross \
                  only there: take bearings from a second station"
                .into(),
        }
        .into());
    }
    let (mut x, mut y) = lsq(obs, None).ok_or(Degeneracy::ParallelLines { cond: 0.0 })?;
    let resid = |x: f64, y: f64| -> Vec<f64> {
        obs.iter()
            .map(|o| wrap_pi(o.bearing - mu_and_grad(o, x, y).0))
            .collect()
    };
    // Kappa from the mean resultant length, weighted by the M-estimator's weights so that
    // the bearings it rejects do not inflate the spread it standardises by.
    let kappa_of = |r: &[f64], w: &[f64]| {
        let ws: f64 = w.iter().sum();
        let c: f64 = r.iter().zip(w).map(|(r, w)| w * r.cos()).sum::<f64>() / ws.max(1e-300);
        kappa_from_resultant(c)
    };
    let mut iterations = 0;
    let mut converged = true;
    let mut weights = vec![1.0; n];
    if est != FixEstimator::Lsq {
        // Pseudo-residuals 2 sin(r/2) (von Mises) weighted by the M-estimator's psi(t)/t.
        let loss = match est {
            FixEstimator::Huber(c) => Some(Loss::Huber(c)),
            FixEstimator::Andrews(c) => Some(Loss::Andrews(c)),
            _ => None,
        };
        converged = false;
        for it in 1..=200 {
            iterations = it;
            let r = resid(x, y);
            let kappa = kappa_of(&r, &weights).min(1e12);
            let (mut h, mut g) = ([[0.0; 3]; 3], [0.0; 2]);
            for (i, o) in obs.iter().enumerate() {
                let (_, gr) = mu_and_grad(o, x, y);
                let half = 0.5 * r[i];
                let pr = 2.0 * half.sin();
                let w = match loss {
                    Some(l) => l.weight(kappa.sqrt() * pr),
                    None => 1.0,
                };
                weights[i] = w;
                // d pr / d s = -cos(r/2) grad mu.
                let j = [-half.cos() * gr[0], -half.cos() * gr[1]];
                for a in 0..2 {
                    g[a] += w * j[a] * pr;
                    for b in 0..2 {
                        h[a][b] += w * j[a] * j[b];
                    }
                }
            }
            let Some(inv) = inv_sym(&h, 2) else { break };
            let dx = inv[0][0] * g[0] + inv[0][1] * g[1];
            let dy = inv[1][0] * g[0] + inv[1][1] * g[1];
            x -= dx;
            y -= dy;
            if dx.hypot(dy) < 1e-9 * (1.0 + x.hypot(y)) {
                converged = true;
                break;
            }
        }
    }
    let r = resid(x, y);
    let kappa = kappa_of(&r, &weights);
    let cov = if n >= 3 && kappa.is_finite() && kappa > 0.0 {
        let mut info = [[0.0; 3]; 3];
        for (i, o) in obs.iter().enumerate() {
            let (_, g) = mu_and_grad(o, x, y);
            for a in 0..2 {
                for b in 0..2 {
                    info[a][b] += weights[i] * g[a] * g[b];
                }
            }
        }
        inv_sym(&info, 2).map(|inv| {
            [
                [inv[0][0] / kappa, inv[0][1] / kappa],
                [inv[1][0] / kappa, inv[1][1] / kappa],
            ]
        })
    } else {
        None
    };
    // A fix far beyond the stations means the bearings do not meet ahead of them (or the
    // iteration ran off): no answer is better than a wild one.
    let far = (x - sx).hypot(y - sy) > 1e4 * spread;
    if !(x.is_finite() && y.is_finite() && converged) || far {
        return Err(Degeneracy::ParallelLines { cond: 0.0 }.into());
    }
    Ok(Fix {
        x,
        y,
        cov,
        kappa,
        n,
        iterations,
        converged,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::bearing;
    use approx::assert_abs_diff_eq;

    #[test]
    fn bessel_ratio_known_values() {
        // I1(1)/I0(1) = 0.565159104 / 1.266065878.
        assert_abs_diff_eq!(bessel_ratio(1.0), 0.565159104 / 1.266065878, epsilon = 1e-8);
        // I1(5)/I0(5) = 24.33564214 / 27.23987182.
        assert_abs_diff_eq!(bessel_ratio(5.0), 24.33564214 / 27.23987182, epsilon = 1e-8);
        // Both branches agree near the switch.
        let a = bessel_ratio(49.999_999);
        let b = bessel_ratio(50.0);
        assert_abs_diff_eq!(a, b, epsilon = 1e-8);
        assert_abs_diff_eq!(kappa_from_resultant(bessel_ratio(3.7)), 3.7, epsilon = 1e-8);
    }

    #[test]
    fn exact_bearings_give_the_source_for_every_estimator() {
        let src = (350.0, -120.0);
        let stations = [(0.0, 0.0), (1000.0, 0.0), (500.0, 800.0), (-200.0, -900.0)];
        let obs: Vec<StationBearing> = stations
            .iter()
            .map(|&(x, y)| StationBearing {
                x,
                y,
                bearing: bearing(x, y, src.0, src.1),
            })
            .collect();
        for est in [
            FixEstimator::Lsq,
            FixEstimator::Mle,
            FixEstimator::Huber(1.5),
            FixEstimator::Andrews(1.5),
        ] {
            let f = fix(&obs, est).unwrap();
            assert_abs_diff_eq!(f.x, src.0, epsilon = 1e-6);
            assert_abs_diff_eq!(f.y, src.1, epsilon = 1e-6);
        }
    }

    #[test]
    fn one_station_or_diverging_bearings_give_no_fix() {
        let one = [
            StationBearing {
                x: 5.0,
                y: 5.0,
                bearing: 0.1,
            },
            StationBearing {
                x: 5.0,
                y: 5.0,
                bearing: 0.7,
            },
            StationBearing {
                x: 5.0,
                y: 5.0,
                bearing: 1.3,
            },
        ];
        let e = fix(&one, FixEstimator::Mle).unwrap_err();
        assert!(e.to_string().contains("one station"), "{e}");
        // Bearings that meet behind the stations: 45 from (0,0), 225 from (100,0) and 135
        // from (50,50) never cross ahead of all three; no wild fix is returned.
        let d = std::f64::consts::PI / 4.0;
        let behind = [
            StationBearing {
                x: 0.0,
                y: 0.0,
                bearing: d,
            },
            StationBearing {
                x: 100.0,
                y: 0.0,
                bearing: 5.0 * d,
            },
            StationBearing {
                x: 50.0,
                y: 50.0,
                bearing: 3.0 * d,
            },
        ];
        for est in [FixEstimator::Mle, FixEstimator::Andrews(1.5)] {
            if let Ok(f) = fix(&behind, est) {
                assert!(f.x.hypot(f.y) < 1e6, "{est:?}: {f:?}");
            }
        }
    }

    #[test]
    fn two_bearings_fix_without_spread_and_parallel_fails() {
        let obs = [
            StationBearing {
                x: 0.0,
                y: 0.0,
                bearing: std::f64::consts::FRAC_PI_4,
            },
            StationBearing {
                x: 100.0,
                y: 0.0,
                bearing: -std::f64::consts::FRAC_PI_4,
            },
        ];
        let f = fix(&obs, FixEstimator::Mle).unwrap();
        assert_abs_diff_eq!(f.x, 50.0, epsilon = 1e-9);
        assert_abs_diff_eq!(f.y, 50.0, epsilon = 1e-9);
        assert!(f.cov.is_none());
        let par = [
            StationBearing {
                x: 0.0,
                y: 0.0,
                bearing: 0.3,
            },
            StationBearing {
                x: 100.0,
                y: 0.0,
                bearing: 0.3,
            },
        ];
        assert!(fix(&par, FixEstimator::Lsq).is_err());
    }
}
