//! The wind as an unknown shared by the sensors of a field: each sensor's share of the
//! information on it, with the sensor's own unknowns eliminated, and how its answer moves
//! with it. The field's wind is then estimated by Gauss-Newton over the sensors (each
//! re-solved at every step), which is the joint maximum likelihood: at each sensor's own
//! optimum the gradient of the total cost in the wind is the sum of the sensors' partial
//! gradients (the envelope theorem), and its curvature the sum of their Schur complements.

use super::linalg::{Sym, inv_sym};
use super::options::MlOptions;
use super::problem::Problem;
use super::solution::MlSolution;
use crate::error::CoreError;
use crate::report::SensorData;

/// One sensor's share of the wind's estimate, at its answer for the wind its options give.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindShare {
    /// Information on the wind (east, north; per (m/s)^2) with the sensor's own unknowns
    /// eliminated: `K^T W K - K^T W J (J^T W J)^-1 J^T W K`.
    pub info: [[f64; 2]; 2],
    /// The gradient of the sensor's cost (half the weighted squared residuals) in the wind.
    pub grad: [f64; 2],
    /// How the sensor's (x, y, bias) move per m/s of wind: `-(J^T W J)^-1 J^T W K`.
    pub moves: [[f64; 2]; 3],
}

/// The wind share of a sensor solved with `opts` (its `wind`) to `sol`, on the same data.
pub fn wind_share(
    data: &SensorData<'_>,
    opts: &MlOptions,
    sol: &MlSolution,
) -> Result<WindShare, CoreError> {
    let (prob, _) = Problem::new(data, opts)?;
    let p = prob.point(sol.x, sol.y, sol.bias, sol.clock_offset.unwrap_or(0.0));
    let e = prob.eval(&p)?;
    prob.refresh_noise(&e);
    let sigma = if prob.sigma_known { 1.0 } else { sol.sigma };
    let np = prob.np;
    let mut jj: Sym = [[0.0; 4]; 4];
    let mut jk = [[0.0; 2]; 4];
    let mut kk = [[0.0; 2]; 2];
    let mut grad = [0.0; 2];
    let delta = prob.clock_of(&p);
    for (i, rep) in prob.reps.iter().enumerate() {
        let pr =
            super::model::predict_in_medium(rep.track, p[0], p[1], rep.t - delta, &prob.medium)?;
        // r = alpha - theta - b, so dr / dw = - d theta / dw.
        let k = [-pr.d_dw[0], -pr.d_dw[1]];
        let sd = prob.sd(i, sigma);
        let w = 1.0 / (sd * sd);
        let j = &e.j[i];
        for a in 0..np {
            for b in 0..np {
                jj[a][b] += w * j[a] * j[b];
            }
            for c in 0..2 {
                jk[a][c] += w * j[a] * k[c];
            }
        }
        for c in 0..2 {
            grad[c] += w * k[c] * e.r[i];
            for d in 0..2 {
                kk[c][d] += w * k[c] * k[d];
            }
        }
    }
    let Some((info, a)) = super::linalg::eliminate(&jj, &jk, &kk, np) else {
        return Err(crate::error::Degeneracy::SingularInformation.into());
    };
    let mut moves = [[0.0; 2]; 3];
    let rows = [Some(0), Some(1), prob.bias_slot];
    for (out, slot) in rows.iter().enumerate() {
        if let Some(r) = slot {
            moves[out] = a[*r];
        }
    }
    Ok(WindShare { info, grad, moves })
}

/// Most Gauss-Newton steps of the field's wind.
pub const MAX_WIND_STEPS: usize = 20;

/// A wind standard deviation (m/s, either component) above this leaves the wind unknown
/// in all but name: it is then taken as given instead.
pub const MAX_WIND_SD: f64 = 5.0;

/// The longest Gauss-Newton step (m/s): far from the answer the quadratic model is no
/// guide, and a gale is no field's wind.
const MAX_WIND_STEP: f64 = 10.0;

/// How the field's wind came out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WindOutcome {
    /// Estimated, with its covariance ((m/s)^2, east and north).
    Estimated { cov: [[f64; 2]; 2] },
    /// Fewer than two sensors gave a share, or their information is singular: the start
    /// stands.
    NotFixed,
    /// Estimated, but only to `sd` m/s (beyond [`MAX_WIND_SD`]): the start stands.
    TooUncertain { sd: f64 },
}

/// The field's wind and how it was found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldWind {
    /// The wind every sensor should be solved in: the estimate, or the start.
    pub wind: [f64; 2],
    pub outcome: WindOutcome,
    /// The sensors whose shares the last step summed.
    pub sensors: usize,
    pub steps: usize,
}

/// The field's wind by Gauss-Newton over its sensors: `shares_at(w)` solves every sensor
/// in the wind `w` and gives the shares of those it could ([`wind_share`]); their
/// information and gradients are summed and a step taken, until it moves less than a
/// millimetre a second (at most [`MAX_WIND_STEPS`]). Where the sensors do not fix it the
/// start stands ([`WindOutcome`]). The caller chooses how the sensors are solved (in
/// parallel, screened), so the estimate is the same whoever drives it.
pub fn solve_field_wind(
    start: [f64; 2],
    mut shares_at: impl FnMut([f64; 2]) -> Vec<WindShare>,
) -> FieldWind {
    let mut w = start;
    let mut last: Option<([[f64; 2]; 2], usize)> = None;
    let mut steps = 0;
    for step in 1..=MAX_WIND_STEPS {
        steps = step;
        let shares = shares_at(w);
        let (mut h, mut g) = ([[0.0; 2]; 2], [0.0; 2]);
        for sh in &shares {
            for a in 0..2 {
                g[a] += sh.grad[a];
                for b in 0..2 {
                    h[a][b] += sh.info[a][b];
                }
            }
        }
        let inv = match inv_sym(&h, 2) {
            Some(inv) if shares.len() >= 2 && g.iter().all(|v| v.is_finite()) => inv,
            _ => {
                last = None;
                break;
            }
        };
        // The cost is half the weighted squares, so the step is -H^-1 g.
        let mut dw = [
            -(inv[0][0] * g[0] + inv[0][1] * g[1]),
            -(inv[1][0] * g[0] + inv[1][1] * g[1]),
        ];
        let len = dw[0].hypot(dw[1]);
        if len > MAX_WIND_STEP {
            dw = [dw[0] * MAX_WIND_STEP / len, dw[1] * MAX_WIND_STEP / len];
        }
        w = [w[0] + dw[0], w[1] + dw[1]];
        last = Some((inv, shares.len()));
        if len < 1e-3 {
            break;
        }
    }
    match last {
        Some((cov, n)) => {
            let sd = cov[0][0].max(cov[1][1]).sqrt();
            if sd <= MAX_WIND_SD {
                FieldWind {
                    wind: w,
                    outcome: WindOutcome::Estimated { cov },
                    sensors: n,
                    steps,
                }
            } else {
                FieldWind {
                    wind: start,
                    outcome: WindOutcome::TooUncertain { sd },
                    sensors: n,
                    steps,
                }
            }
        }
        None => FieldWind {
            wind: start,
            outcome: WindOutcome::NotFixed,
            sensors: 0,
            steps,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Shares of a quadratic cost with its minimum at `at`: information `h`, gradient
    /// `h (w - at)`, as a sensor far from any other unknown gives.
    fn quadratic(at: [f64; 2], h: [[f64; 2]; 2]) -> impl Fn([f64; 2]) -> WindShare {
        move |w| WindShare {
            info: h,
            grad: [
                h[0][0] * (w[0] - at[0]) + h[0][1] * (w[1] - at[1]),
                h[1][0] * (w[0] - at[0]) + h[1][1] * (w[1] - at[1]),
            ],
            moves: [[0.0; 2]; 3],
        }
    }

    #[test]
    fn a_quadratic_field_is_solved_in_one_step_to_the_information_weighted_mean() {
        // Two sensors each fixing one component: the joint minimum is exact after one
        // step (the second confirms it), with the inverse of the summed information.
        let a = quadratic([4.0, 100.0], [[4.0, 0.0], [0.0, 1e-6]]);
        let b = quadratic([-100.0, -2.0], [[1e-6, 0.0], [0.0, 9.0]]);
        let f = solve_field_wind([0.0, 0.0], |w| vec![a(w), b(w)]);
        let WindOutcome::Estimated { cov } = f.outcome else {
            panic!("{f:?}")
        };
        let expect_e = (4.0 * 4.0 + 1e-6 * -100.0) / (4.0 + 1e-6);
        let expect_n = (1e-6 * 100.0 + 9.0 * -2.0) / (1e-6 + 9.0);
        assert!((f.wind[0] - expect_e).abs() < 1e-9 && (f.wind[1] - expect_n).abs() < 1e-9);
        assert!((cov[0][0] - 1.0 / (4.0 + 1e-6)).abs() < 1e-12);
        assert!((cov[1][1] - 1.0 / (9.0 + 1e-6)).abs() < 1e-12);
        assert_eq!(f.steps, 2);
    }

    #[test]
    fn one_sensor_or_weak_information_leaves_the_start() {
        let a = quadratic([4.0, 1.0], [[4.0, 0.0], [0.0, 4.0]]);
        let f = solve_field_wind([1.0, 2.0], |w| vec![a(w)]);
        assert_eq!(f.outcome, WindOutcome::NotFixed);
        assert_eq!(f.wind, [1.0, 2.0]);
        // Information of 0.01 per (m/s)^2: a 10 m/s standard deviation.
        let weak = quadratic([4.0, 1.0], [[0.005, 0.0], [0.0, 0.005]]);
        let f = solve_field_wind([1.0, 2.0], |w| vec![weak(w), weak(w)]);
        assert!(matches!(f.outcome, WindOutcome::TooUncertain { sd } if (sd - 10.0).abs() < 1e-9));
        assert_eq!(f.wind, [1.0, 2.0]);
    }
}
