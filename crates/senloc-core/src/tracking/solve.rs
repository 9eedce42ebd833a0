//! Maximum likelihood of the path: iteratively reweighted Gauss-Newton with
//! Levenberg-Marquardt damping, on banded normal equations.
//!
//! Unknowns: the control points, ordered (x0, y0, x1, y1, ...), so a report's eight
//! derivatives are consecutive and the normal matrix has half-bandwidth 7. The cost is
//! `sum rho(r_i / sigma_i) + 1/2 sum |c_{k-1} - 2 c_k + c_{k+1}|^2 / (a h^2)^2`, the
//! second term the weak acceleration prior of [`TrackOptions::accel_sd`].

use super::banded::Banded;
use super::model::{Seen, air_speed_bound, seen};
use super::spline::Spline;
use super::{TrackOptions, TrackReport, TrackSensor};
use crate::angle::wrap_pi;
use crate::error::{CoreError, Degeneracy};
use crate::ml::Loss;

/// A residual beyond this many sd marks its report an outlier (left out of the coverage
/// and the covariance).
pub const OUTLIER_SD: f64 = 4.0;

pub struct Problem<'a> {
    pub sensors: &'a [TrackSensor],
    pub reports: &'a [TrackReport],
    pub opts: &'a TrackOptions,
}

/// The reports evaluated on one path.
pub struct Eval {
    pub seen: Vec<Seen>,
    /// Residuals `wrap(alpha - bias - theta)` (radians).
    pub r: Vec<f64>,
}

pub struct Fit {
    pub spline: Spline,
    pub eval: Eval,
    pub weights: Vec<f64>,
    pub outliers: usize,
    pub iterations: usize,
    pub converged: bool,
}

impl Problem<'_> {
    pub fn sd(&self, i: usize) -> f64 {
        let r = &self.reports[i];
        self.sensors[r.sensor].sigma / r.weight.sqrt()
    }

    pub fn evaluate(&self, sp: &Spline) -> Result<Eval, CoreError> {
        let mut out = Vec::with_capacity(self.reports.len());
        let mut r = Vec::with_capacity(self.reports.len());
        let vmax = air_speed_bound(sp, &self.opts.medium);
        for rep in self.reports {
            let s = &self.sensors[rep.sensor];
            let v = seen(sp, [s.x, s.y], rep.t, &self.opts.medium, vmax)?;
            r.push(wrap_pi(rep.bearing - s.bias - v.theta));
            out.push(v);
        }
        Ok(Eval { seen: out, r })
    }

    fn cost(&self, sp: &Spline, e: &Eval, loss: Loss) -> f64 {
        let data: f64 = (0..e.r.len()).map(|i| loss.rho(e.r[i] / self.sd(i))).sum();
        data + prior_cost(sp, self.opts.accel_sd)
    }
}

/// The prior's sd of a second difference of control points (m).
fn prior_sd(h: f64, accel_sd: f64) -> f64 {
    accel_sd * h * h
}

pub(crate) fn prior_cost(sp: &Spline, accel_sd: f64) -> f64 {
    let s = prior_sd(sp.h, accel_sd);
    sp.ctrl
        .windows(3)
        .map(|w| {
            (0..2)
                .map(|c| ((w[0][c] - 2.0 * w[1][c] + w[2][c]) / s).powi(2))
                .sum::<f64>()
        })
        .sum::<f64>()
        * 0.5
}

/// Adds the prior's information (times `scale`) to `a` and, where given, its gradient
/// step `-P c` to `g`.
pub fn add_prior(a: &mut Banded, g: Option<&mut [f64]>, sp: &Spline, accel_sd: f64, scale: f64) {
    let w = scale / prior_sd(sp.h, accel_sd).powi(2);
    let coef = [1.0, -2.0, 1.0];
    for k in 0..sp.ctrl.len().saturating_sub(2) {
        for c in 0..2 {
            let idx = [2 * k + c, 2 * (k + 1) + c, 2 * (k + 2) + c];
            a.add_outer(&idx, &coef, w);
        }
    }
    if let Some(g) = g {
        for (k, win) in sp.ctrl.windows(3).enumerate() {
            for c in 0..2 {
                let d = win[0][c] - 2.0 * win[1][c] + win[2][c];
                for (m, cf) in coef.iter().enumerate() {
                    g[2 * (k + m) + c] -= w * cf * d;
                }
            }
        }
    }
}

/// The eight parameter indices and derivatives of one evaluated report.
pub fn row(s: &Seen) -> ([usize; 8], [f64; 8]) {
    let f = s.basis.first;
    (
        std::array::from_fn(|m| 2 * f + m),
        std::array::from_fn(|m| s.d_ctrl[m / 2][m % 2]),
    )
}

fn step(sp: &Spline, delta: &[f64]) -> Spline {
    let mut out = sp.clone();
    for (k, c) in out.ctrl.iter_mut().enumerate() {
        c[0] += delta[2 * k];
        c[1] += delta[2 * k + 1];
    }
    out
}

/// One robust fit from `sp` with `loss`.
fn run(
    prob: &Problem<'_>,
    mut sp: Spline,
    loss: Loss,
) -> Result<(Spline, Eval, usize, bool), CoreError> {
    let n = 2 * sp.ctrl.len();
    let mut e = prob.evaluate(&sp)?;
    let mut cost = prob.cost(&sp, &e, loss);
    let mut lambda = 1e-6;
    for it in 0..prob.opts.max_iterations {
        let mut a = Banded::zeros(n);
        let mut g = vec![0.0; n];
        for i in 0..e.r.len() {
            let sd = prob.sd(i);
            let u = e.r[i] / sd;
            let w = loss.weight(u) / (sd * sd);
            let (idx, jac) = row(&e.seen[i]);
            a.add_outer(&idx, &jac, w);
            for m in 0..8 {
                g[idx[m]] += w * jac[m] * e.r[i];
            }
        }
        add_prior(&mut a, Some(&mut g), &sp, prob.opts.accel_sd, 1.0);
        let mut accepted = false;
        for _ in 0..12 {
            let mut damped = a.clone();
            for i in 0..n {
                damped.add(i, i, lambda * a.get(i, i).max(1e-12));
            }
            let Some(l) = damped.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let delta = l.solve_factored(&g);
            let trial = step(&sp, &delta);
            // A step that makes the path supersonic or puts it on a sensor is refused.
            let Ok(te) = prob.evaluate(&trial) else {
                lambda *= 10.0;
                continue;
            };
            let tc = prob.cost(&trial, &te, loss);
            if tc <= cost {
                let small = delta.iter().fold(0.0f64, |m, d| m.max(d.abs())) < 1e-4;
                let flat = cost - tc <= 1e-12 * cost.max(1e-300);
                sp = trial;
                e = te;
                cost = tc;
                lambda = (lambda * 0.1).max(1e-12);
                accepted = true;
                if small || flat {
                    return Ok((sp, e, it + 1, true));
                }
                break;
            }
            lambda *= 10.0;
        }
        if !accepted {
            // No step lowers the cost: at the minimum to working precision.
            return Ok((sp, e, it + 1, true));
        }
    }
    let n_it = prob.opts.max_iterations;
    Ok((sp, e, n_it, false))
}

/// The robust maximum-likelihood path from the start `sp`.
pub fn fit(prob: &Problem<'_>, sp: Spline) -> Result<Fit, CoreError> {
    let huber = if prob.opts.loss == Loss::L2 {
        Loss::L2
    } else {
        Loss::HUBER
    };
    let (mut sp, mut e, mut its, mut conv) = run(prob, sp, huber)?;
    if prob.opts.loss != huber {
        let (s2, e2, i2, c2) = run(prob, sp, prob.opts.loss)?;
        sp = s2;
        e = e2;
        its += i2;
        conv = c2;
    }
    let weights: Vec<f64> = (0..e.r.len())
        .map(|i| prob.opts.loss.weight(e.r[i] / prob.sd(i)))
        .collect();
    let outliers = (0..e.r.len())
        .filter(|&i| (e.r[i] / prob.sd(i)).abs() > OUTLIER_SD)
        .count();
    if outliers == e.r.len() {
        return Err(Degeneracy::SingularInformation.into());
    }
    Ok(Fit {
        spline: sp,
        eval: e,
        weights,
        outliers,
        iterations: its,
        converged: conv,
    })
}

/// The least-squares spline through timed points (with the weak prior, which fills the
/// spans no point reaches), on knots from `t0` every `h` for `spans` spans. `sd` is the
/// points' sd (m).
pub fn fit_points(
    points: &[(f64, [f64; 2])],
    t0: f64,
    h: f64,
    spans: usize,
    sd: f64,
    accel_sd: f64,
) -> Result<Spline, CoreError> {
    let mut sp = Spline {
        t0,
        h,
        ctrl: vec![[0.0; 2]; spans + 3],
    };
    let n = 2 * sp.ctrl.len();
    let mut a = Banded::zeros(n);
    let mut g = vec![0.0; n];
    let w = 1.0 / (sd * sd);
    for &(t, p) in points {
        let b = sp.basis(t);
        for c in 0..2 {
            let idx: [usize; 4] = std::array::from_fn(|i| 2 * (b.first + i) + c);
            a.add_outer(&idx, &b.pos, w);
            for i in 0..4 {
                g[idx[i]] += w * b.pos[i] * p[c];
            }
        }
    }
    add_prior(&mut a, None, &sp, accel_sd, 1.0);
    let l = a.cholesky().ok_or(Degeneracy::SingularInformation)?;
    let x = l.solve_factored(&g);
    for (k, c) in sp.ctrl.iter_mut().enumerate() {
        *c = [x[2 * k], x[2 * k + 1]];
    }
    Ok(sp)
}
