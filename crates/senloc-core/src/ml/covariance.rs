//! The covariance of the modern locator's estimate, and each report's residual record.
//!
//! Least squares: the inverse Fisher information at the estimate, with the noise known or
//! estimated. An M-estimator: Huber's sandwich, which for these problems reduces to a scalar
//! factor on the inverse information (Huber 1981, 7.6): `E psi^2 / (E psi')^2`, with the
//! small-sample correction for the degrees of freedom. A bias prior adds its information.

use super::linalg::{Sym, inv_sym};
use super::loss::Loss;
use super::options::MlOptions;
use super::problem::{Eval, Problem};
use super::solution::ReportResidual;
use crate::error::{CoreError, Degeneracy};

/// The covariance of (x, y, bias) and the Fisher information without the prior.
pub(super) struct Covariance {
    pub(super) cov: [[f64; 3]; 3],
    pub(super) info: Sym,
}

/// The covariance at evaluation `e` with noise scale `sigma`.
pub(super) fn covariance(
    prob: &Problem<'_>,
    e: &Eval,
    sigma: f64,
    opts: &MlOptions,
) -> Result<Covariance, CoreError> {
    let np = prob.np;
    let n = prob.n();
    let loss = opts.loss;
    let mut info = [[0.0; 3]; 3];
    let (mut s_psi2, mut s_dpsi) = (0.0, 0.0);
    for i in 0..n {
        let sd = prob.sd(i, sigma);
        let u = e.r[i] / sd;
        s_psi2 += loss.psi(u).powi(2);
        s_dpsi += loss.dpsi(u);
        for a in 0..np {
            for b in 0..np {
                info[a][b] += e.j[i][a] * e.j[i][b] / (sd * sd);
            }
        }
    }
    let kfac = if loss == Loss::L2 {
        1.0
    } else {
        let a = s_psi2 / prob.dof().max(1) as f64;
        let b = (s_dpsi / n as f64).max(1e-6);
        a / (b * b)
    };
    let mut prior_info = info;
    if let (Some((_, sd)), 3) = (opts.bias_prior, np) {
        prior_info[2][2] += 1.0 / (sd * sd) / kfac;
    }
    let Some(inv) = inv_sym(&prior_info, np) else {
        return Err(Degeneracy::SingularInformation.into());
    };
    let mut cov = [[0.0; 3]; 3];
    for a in 0..np {
        for b in 0..np {
            cov[a][b] = kfac * inv[a][b];
        }
    }
    Ok(Covariance { cov, info })
}

/// Each report's residual, robust weight and outlier flag (beyond 3 standard deviations
/// under least squares; weighted below one half by a robust loss).
pub(super) fn residual_rows(
    prob: &Problem<'_>,
    e: &Eval,
    sigma: f64,
    loss: Loss,
) -> Vec<ReportResidual> {
    (0..prob.n())
        .map(|i| {
            let u = e.r[i] / prob.sd(i, sigma);
            let w = loss.weight(u);
            let rep = &prob.reps[i];
            ReportResidual {
                pass: rep.pass,
                index: rep.index,
                time: rep.t,
                residual: e.r[i],
                weight: w,
                outlier: if loss == Loss::L2 {
                    u.abs() > 3.0
                } else {
                    w < 0.5
                },
            }
        })
        .collect()
}
