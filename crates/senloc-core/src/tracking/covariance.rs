//! The path's covariance at each output time, with the sensors taken as exact and with
//! the field's uncertainty carried: the consider (Schmidt) covariance
//! `C = A^-1 + A^-1 B Cs B' A^-1`, `A` the path's information, `B` its cross information
//! with each sensor's (x, y, bias), `Cs` that sensor's covariance from the calibration.
//!
//! `A^-1` is needed only within the band (a time's position and velocity depend on four
//! consecutive knots), so it is the band of the inverse ([`Banded::inverse_band`]), never
//! the whole matrix. `A^-1 B` is solved sensor by sensor (three columns each): the cost
//! is the sensors heard times the knots, and the memory one sensor's columns.
//!
//! An M-estimator's covariance is Huber's scalar sandwich on the inverse information, as
//! in `ml::covariance` (`E psi^2 / (E psi')^2` with the degrees of freedom), with the
//! outliers left out of the information. [`track_bound`] is the same at a given path with
//! least squares and every report: the Cramér–Rao bound of the path with the sensors
//! known, and with their covariance carried.

use super::banded::Banded;
use super::model::{Seen, air_speed_bound, seen};
use super::solve::{Fit, OUTLIER_SD, Problem, add_prior, row};
use super::spline::Spline;
use super::{TrackOptions, TrackReport, TrackSensor};
use crate::error::{CoreError, Degeneracy};
use crate::ml::Loss;

/// Covariances of (x, y, vx, vy) at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointCov {
    /// With the field's uncertainty.
    pub cov: [[f64; 4]; 4],
    /// With the sensors exact.
    pub cov_exact: [[f64; 4]; 4],
}

/// The bound at one time.
pub type PointBound = PointCov;

/// The four rows (x, y, vx, vy) of one time over its eight parameters.
fn rows(sp: &Spline, t: f64) -> (usize, [[f64; 8]; 4]) {
    let b = sp.basis(t);
    let mut j = [[0.0; 8]; 4];
    for i in 0..4 {
        j[0][2 * i] = b.pos[i];
        j[1][2 * i + 1] = b.pos[i];
        j[2][2 * i] = b.vel[i];
        j[3][2 * i + 1] = b.vel[i];
    }
    (2 * b.first, j)
}

fn covs(
    prob: &Problem<'_>,
    sp: &Spline,
    seen: &[Seen],
    used: &[bool],
    kfac: f64,
    times: &[f64],
) -> Result<Vec<PointCov>, CoreError> {
    let (sensors, reports, opts) = (prob.sensors, prob.reports, prob.opts);
    let n = 2 * sp.ctrl.len();
    let mut a = Banded::zeros(n);
    for (i, s) in seen.iter().enumerate() {
        if !used[i] {
            continue;
        }
        let sd = sensors[reports[i].sensor].sigma / reports[i].weight.sqrt();
        let (idx, jac) = row(s);
        a.add_outer(&idx, &jac, 1.0 / (sd * sd));
    }
    add_prior(&mut a, None, sp, opts.accel_sd, 1.0 / kfac);
    let l = a.cholesky().ok_or(Degeneracy::SingularInformation)?;
    let z = l.inverse_band();
    let mut out: Vec<PointCov> = times
        .iter()
        .map(|&t| {
            let (o, j) = rows(sp, t);
            let mut c = [[0.0; 4]; 4];
            for p in 0..4 {
                for q in 0..4 {
                    let mut s = 0.0;
                    for m in 0..8 {
                        for k in 0..8 {
                            s += j[p][m] * z.get(o + m, o + k) * j[q][k];
                        }
                    }
                    c[p][q] = kfac * s;
                }
            }
            PointCov {
                cov: c,
                cov_exact: c,
            }
        })
        .collect();
    // The sensors' share, one sensor at a time.
    let mut by_sensor: Vec<(usize, usize)> = (0..reports.len())
        .filter(|&i| used[i])
        .map(|i| (reports[i].sensor, i))
        .collect();
    by_sensor.sort_unstable();
    let rows_t: Vec<(usize, [[f64; 8]; 4])> = times.iter().map(|&t| rows(sp, t)).collect();
    let mut k = 0;
    while k < by_sensor.len() {
        let sensor = by_sensor[k].0;
        let mut bcols = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        while k < by_sensor.len() && by_sensor[k].0 == sensor {
            let i = by_sensor[k].1;
            let sd = sensors[sensor].sigma / reports[i].weight.sqrt();
            let (idx, jac) = row(&seen[i]);
            let js = [seen[i].d_sensor[0], seen[i].d_sensor[1], 1.0];
            for (c, col) in bcols.iter_mut().enumerate() {
                for m in 0..8 {
                    col[idx[m]] += jac[m] * js[c] / (sd * sd);
                }
            }
            k += 1;
        }
        let g: Vec<Vec<f64>> = bcols.iter().map(|b| l.solve_factored(b)).collect();
        let cs = &sensors[sensor].cov;
        for (pc, (o, j)) in out.iter_mut().zip(&rows_t) {
            // M = J_t G (4 x 3), then M Cs M'.
            let mut mm = [[0.0; 3]; 4];
            for p in 0..4 {
                for c in 0..3 {
                    mm[p][c] = (0..8).map(|m| j[p][m] * g[c][o + m]).sum();
                }
            }
            for p in 0..4 {
                for q in 0..4 {
                    let mut s = 0.0;
                    for c in 0..3 {
                        for d in 0..3 {
                            s += mm[p][c] * cs[c][d] * mm[q][d];
                        }
                    }
                    pc.cov[p][q] += s;
                }
            }
        }
    }
    Ok(out)
}

/// The covariances of a fitted path at `times`.
pub fn at_times(prob: &Problem<'_>, fit: &Fit, times: &[f64]) -> Result<Vec<PointCov>, CoreError> {
    let n = fit.eval.r.len();
    let u: Vec<f64> = (0..n).map(|i| fit.eval.r[i] / prob.sd(i)).collect();
    let used: Vec<bool> = u.iter().map(|x| x.abs() <= OUTLIER_SD).collect();
    let loss = prob.opts.loss;
    let kfac = if loss == Loss::L2 {
        1.0
    } else {
        let s_psi2: f64 = u.iter().map(|&x| loss.psi(x).powi(2)).sum();
        let s_dpsi: f64 = u.iter().map(|&x| loss.dpsi(x)).sum();
        let dof = n.saturating_sub(2 * fit.spline.ctrl.len()).max(1);
        let a = s_psi2 / dof as f64;
        let b = (s_dpsi / n as f64).max(1e-6);
        a / (b * b)
    };
    covs(prob, &fit.spline, &fit.eval.seen, &used, kfac, times)
}

/// The Cramér–Rao bound of the path at `times` for reports at the reports' times and
/// sensors (their bearings unused), the path being `truth` (a spline on the knots the
/// tracker would use: [`super::solve::fit_points`] fits one to a known path), least
/// squares with every report: with the sensors known (`cov_exact`) and with each sensor's
/// covariance carried (`cov`). The weak acceleration prior is counted, as the tracker
/// counts it.
pub fn track_bound(
    sensors: &[TrackSensor],
    reports: &[TrackReport],
    opts: &TrackOptions,
    truth: &Spline,
    times: &[f64],
) -> Result<Vec<PointBound>, CoreError> {
    let reports = super::received(reports, |i| sensors.get(i).map_or(0.0, |s| s.clock));
    let mut sn = Vec::with_capacity(reports.len());
    let vmax = air_speed_bound(truth, &opts.medium);
    for r in &reports {
        let s = sensors.get(r.sensor).ok_or_else(|| {
            CoreError::InvalidOption(format!("a report (t = {}) names no sensor", r.t))
        })?;
        sn.push(seen(truth, [s.x, s.y], r.t, &opts.medium, vmax)?);
    }
    let used = vec![true; reports.len()];
    let prob = Problem {
        sensors,
        reports: &reports,
        opts,
    };
    covs(&prob, truth, &sn, &used, 1.0, times)
}
