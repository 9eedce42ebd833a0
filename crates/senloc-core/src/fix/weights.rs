//! How a run weights the bearings: equally for the maximum likelihood, by the
//! M-estimators' iteratively reweighted least squares with their scale (Lenth's kappa, or
//! the median residual where a wild bearing swamps the mean cosine) otherwise.

use super::kappa_from_resultant;
use super::problem::Problem;
use crate::ml::Loss;

/// How the solver weights the bearings.
#[derive(Clone, Copy)]
pub(super) enum Weighting {
    /// All weights 1 (the von Mises maximum likelihood).
    Equal,
    /// IRLS weights of an M-estimator, with kappa given or re-estimated (Lenth's weighted
    /// mean resultant length) at each iteration.
    /// With `true`, the first iteration scales by the median absolute residual instead
    /// (robust where Lenth's mean cosine is swamped by a wild bearing).
    Robust(Loss, Option<f64>, bool),
}

/// Lenth's kappa from the weighted mean cosine of the residuals.
fn lenth_kappa(r: &[f64], w: &[f64]) -> f64 {
    let ws: f64 = w.iter().sum();
    let c: f64 = r.iter().zip(w).map(|(r, w)| w * r.cos()).sum::<f64>() / ws.max(1e-300);
    kappa_from_resultant(c)
}

/// Each bearing's IRLS weight at `s`: the loss's weight of its residual in standard
/// deviations, `sqrt(kappa) 2 sin(r / 2)`.
pub(super) fn robust_weights(
    p: &Problem<'_>,
    s: [f64; 2],
    loss: Loss,
    kappa: Option<f64>,
    w: &mut [f64],
) {
    let r: Vec<f64> = (0..p.n()).map(|i| p.residual(i, s)).collect();
    let kappa = kappa.unwrap_or_else(|| lenth_kappa(&r, w)).min(1e12);
    for (wi, ri) in w.iter_mut().zip(&r) {
        *wi = loss.weight(kappa.sqrt() * 2.0 * (0.5 * ri).sin());
    }
}

/// The median of `|2 sin(r / 2)|` at `s`.
pub(super) fn median_pseudo(p: &Problem<'_>, s: [f64; 2]) -> f64 {
    let mut a: Vec<f64> = (0..p.n())
        .map(|i| (2.0 * (0.5 * p.residual(i, s)).sin()).abs())
        .collect();
    let mid = a.len() / 2;
    let (_, m, _) = a.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

/// Kappa from the median absolute residual (1.4826 MAD estimates a Gaussian sigma).
pub(super) fn mad_kappa(p: &Problem<'_>, s: [f64; 2]) -> f64 {
    let sigma = 1.4826 * median_pseudo(p, s);
    if sigma > 0.0 {
        (1.0 / (sigma * sigma)).min(1e12)
    } else {
        1e12
    }
}
