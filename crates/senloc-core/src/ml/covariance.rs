//! The covariance of the modern locator's estimate, and each report's residual record.
//!
//! Least squares: the inverse Fisher information at the estimate, with the noise known or
//! estimated. An M-estimator: Huber's sandwich, which for these problems reduces to a scalar
//! factor on the inverse information (Huber 1981, 7.6): `E psi^2 / (E psi')^2`, with the
//! small-sample correction for the degrees of freedom. A bias prior adds its information.

use super::linalg::{Sym, add_offset_share, inv_sym};
use super::loss::Loss;
use super::options::MlOptions;
use super::problem::{Eval, Problem};
use super::solution::ReportResidual;
use crate::error::{CoreError, Degeneracy};

/// The covariance of the parameters (in their slots) and the Fisher information without
/// the prior.
pub(super) struct Covariance {
    pub(super) cov: Sym,
    pub(super) info: Sym,
}

/// The covariance at evaluation `e` with noise scale `sigma`: the bearings' share, and the
/// track's where its position error is known (the option's, or each track's own). A track
/// offset `d` of pass `k` moves the answer by `S_k d`, `S_k = F^-1 sum_i J_i w_i J_i,xy^T`
/// (over the pass's reports; `J_i,xy` the position columns, since offsetting the track is
/// moving the sensor the other way): one for one with a single pass, shared by the passes'
/// weights otherwise; `sigma_k^2 S_k S_k^T` is added for each.
pub(super) fn covariance(
    prob: &Problem<'_>,
    e: &Eval,
    sigma: f64,
    opts: &MlOptions,
) -> Result<Covariance, CoreError> {
    let np = prob.np;
    let n = prob.n();
    let loss = opts.loss;
    let mut info = [[0.0; 4]; 4];
    let (mut s_psi2, mut s_dpsi) = (0.0, 0.0);
    for i in 0..n {
        let sd = prob.sd(i, sigma);
        let u = e.r[i] / sd;
        s_psi2 += loss.psi(u).powi(2);
        s_dpsi += loss.dpsi(u);
        let w = 1.0 / (sd * sd);
        for a in 0..np {
            for b in 0..np {
                info[a][b] += e.j[i][a] * e.j[i][b] * w;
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
    if let (Some((_, sd)), Some(k)) = (opts.bias_prior, prob.bias_slot) {
        prior_info[k][k] += 1.0 / (sd * sd) / kfac;
    }
    let Some(inv) = inv_sym(&prior_info, np) else {
        return Err(Degeneracy::SingularInformation.into());
    };
    let mut cov = [[0.0; 4]; 4];
    for a in 0..np {
        for b in 0..np {
            cov[a][b] = kfac * inv[a][b];
        }
    }
    // The track's share, pass by pass.
    let passes = prob.reps.iter().map(|r| r.pass).max().map_or(0, |m| m + 1);
    for k in 0..passes {
        let Some(track) = prob.reps.iter().find(|r| r.pass == k).map(|r| r.track) else {
            continue;
        };
        let Some(st) = track.position_sigma().or(opts.track_sigma) else {
            continue;
        };
        if st == 0.0 {
            continue;
        }
        // m = sum_i J_i w_i J_i,xy^T over the pass (np x 2).
        let mut m = [[0.0; 2]; 4];
        for (i, rep) in prob.reps.iter().enumerate() {
            if rep.pass != k {
                continue;
            }
            let sd = prob.sd(i, sigma);
            let w = 1.0 / (sd * sd);
            for a in 0..np {
                for c in 0..2 {
                    m[a][c] += e.j[i][a] * w * e.j[i][c];
                }
            }
        }
        add_offset_share(&mut cov, &inv, &m, st, np);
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
