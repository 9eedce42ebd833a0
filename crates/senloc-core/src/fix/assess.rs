//! A fix's uncertainty and reliability: the von Mises concentration (given, or from the
//! residuals' corrected mean resultant length), the covariance and its 95% ellipse, the
//! reasons it is unreliable, and the wild-bearing warning.

use super::problem::{Problem, pseudo_sq};
use super::trust::Run;
use super::{
    Fix, FixError, FixEstimator, FixOptions, FixWarning, MAX_REACH, MIN_NOISE_DOF, Termination,
    Unreliable, kappa_from_resultant,
};

/// The fix's uncertainty, warnings and reliability, at the run's end or on the station
/// the likelihood peaks on (its bearing's index and how many were taken there).
pub(super) fn finish(
    p: &Problem<'_>,
    run: Run,
    on_station: Option<(usize, usize)>,
    opts: &FixOptions,
) -> Result<Fix, FixError> {
    let n = p.n();
    let mut weights = run.weights;
    let mut warnings = Vec::new();
    let (s, termination) = match on_station {
        Some((k, count)) => {
            let first = drop_station(p, k, &mut weights);
            warnings.push(FixWarning::PeaksOnStation {
                index: first,
                colocated: count,
            });
            (p.pts[k], Termination::OnStation)
        }
        None => (run.s, run.termination),
    };
    if termination == Termination::Diverged || s[0].hypot(s[1]) > MAX_REACH * p.spread {
        return Err(FixError::NoCrossing {
            toward_deg: s[0].atan2(s[1]).to_degrees().rem_euclid(360.0),
        });
    }
    let residuals: Vec<f64> = (0..n).map(|i| p.residual(i, s)).collect();
    let reach = (0..n)
        .filter(|&i| weights[i] > 0.0)
        .map(|i| (s[0] - p.pts[i][0]).hypot(s[1] - p.pts[i][1]))
        .fold(0.0, f64::max);
    let n_used = weights.iter().filter(|&&w| w > 0.0).count();
    // The bearings a robust estimator rejected (weight 0) or a station's own at a peak on
    // it carry no degree of freedom; a down-weighted one still does.
    let dof = n_used as f64 - 2.0;
    let mut unreliable = Vec::new();
    let (kappa, sigma_estimated) = match opts.sigma {
        Some(sg) => (1.0 / (sg * sg), false),
        None => (
            estimated_kappa(&residuals, &weights, dof, &mut unreliable),
            true,
        ),
    };
    let sigma = (kappa.is_finite() && kappa > 0.0).then(|| 1.0 / kappa.sqrt());
    let cov = if kappa.is_finite() && kappa > 0.0 {
        let cov = covariance(p, s, &weights, kappa);
        if cov.is_none() {
            unreliable.push(Unreliable::SingularInformation);
        }
        cov
    } else {
        None
    };
    if !termination.converged() {
        unreliable.push(Unreliable::NotConverged(termination));
    }
    if let Some(sg) = opts.sigma {
        unreliable.extend(given_noise_contradicted(&residuals, &weights, sg, dof));
    }
    let mut fix = Fix {
        x: s[0] + p.ox,
        y: s[1] + p.oy,
        cov,
        kappa,
        sigma,
        sigma_estimated,
        dof,
        n,
        n_used,
        iterations: run.iterations,
        starts: 0,
        converged: termination.converged(),
        termination,
        on_station: on_station.map(|(k, _)| k),
        warnings,
        unreliable,
        residuals,
        weights,
    };
    if let Some(e) = fix.ellipse95() {
        if e.semi_major > reach {
            fix.unreliable.push(Unreliable::EllipseTooLarge {
                semi_major_m: e.semi_major,
                reach_m: reach,
            });
        }
    }
    // Wild bearings under the plain estimators, where a sigma is known or well estimated.
    if matches!(opts.estimator, FixEstimator::Mle | FixEstimator::Lsq)
        && (!sigma_estimated || dof >= 4.0)
    {
        if let Some(sg) = fix.sigma {
            fix.warnings
                .extend(wild_bearings(&fix.residuals, &fix.weights, sg));
        }
    }
    Ok(fix)
}

/// Zero weight for the bearings taken at station `k` (their own bearings say nothing of a
/// source at their position); the first of them.
fn drop_station(p: &Problem<'_>, k: usize, weights: &mut [f64]) -> usize {
    let at = p.pts[k];
    let tol = p.colocated_tol();
    for (w, q) in weights.iter_mut().zip(&p.pts) {
        if (q[0] - at[0]).hypot(q[1] - at[1]) <= tol {
            *w = 0.0;
        }
    }
    weights.iter().position(|&w| w == 0.0).unwrap_or(k)
}

/// Kappa from the residuals' weighted mean cosine, `1 - C` corrected by `n / dof` for the
/// two coordinates fitted (as `RSS / (n - 2)` is); with the reasons, if any, that the
/// estimate means nothing. NaN without a degree of freedom.
fn estimated_kappa(
    residuals: &[f64],
    weights: &[f64],
    dof: f64,
    unreliable: &mut Vec<Unreliable>,
) -> f64 {
    let n_used = weights.iter().filter(|&&w| w > 0.0).count();
    if dof <= 1e-9 {
        unreliable.push(Unreliable::NoDegreesOfFreedom { n_used });
        return f64::NAN;
    }
    let n_w: f64 = weights.iter().sum();
    let c = residuals
        .iter()
        .zip(weights)
        .map(|(r, w)| w * r.cos())
        .sum::<f64>()
        / n_w;
    let corrected = 1.0 - (n_used as f64 / dof) * (1.0 - c);
    let k = kappa_from_resultant(corrected);
    if dof < MIN_NOISE_DOF as f64 - 1e-9 {
        unreliable.push(Unreliable::FewDegreesOfFreedom { n_used, dof });
    }
    if k.is_infinite() {
        unreliable.push(Unreliable::ZeroSpread { n_used });
    } else if k <= 0.0 {
        unreliable.push(Unreliable::NoConcentration { n_used });
    }
    k
}

/// The inverse of the weighted information `sum w g g^T` at `s`, over `kappa`; `None`
/// where the bearings used are parallel there.
fn covariance(p: &Problem<'_>, s: [f64; 2], weights: &[f64], kappa: f64) -> Option<[[f64; 2]; 2]> {
    let mut info = [[0.0; 2]; 2];
    for (i, w) in weights.iter().enumerate() {
        let (_, g) = p.mu(i, s);
        for a in 0..2 {
            for b in 0..2 {
                info[a][b] += w * g[a] * g[b];
            }
        }
    }
    let det = info[0][0] * info[1][1] - info[0][1] * info[1][0];
    (det.is_finite() && det > 1e-12 * info[0][0] * info[1][1] && det > 0.0).then(|| {
        [
            [info[1][1] / det / kappa, -info[0][1] / det / kappa],
            [-info[1][0] / det / kappa, info[0][0] / det / kappa],
        ]
    })
}

/// The residuals against a given error `sg`: their chi-square on `dof` degrees of freedom
/// beyond its 99.9% point ([`crate::reliability::noise_contradicted`], the locator's rule).
fn given_noise_contradicted(
    residuals: &[f64],
    weights: &[f64],
    sg: f64,
    dof: f64,
) -> Option<Unreliable> {
    if dof < 1.0 {
        return None;
    }
    let n_used = weights.iter().filter(|&&w| w > 0.0).count();
    let ss: f64 = residuals
        .iter()
        .zip(weights)
        .filter(|(_, w)| **w > 0.0)
        .map(|(r, w)| w * pseudo_sq(*r))
        .sum();
    let chi2 = ss / (sg * sg);
    crate::reliability::noise_contradicted(chi2, dof).then(|| Unreliable::ResidualsTooLarge {
        rms_deg: (ss / n_used as f64).sqrt().to_degrees(),
        sigma_deg: sg.to_degrees(),
        chi2,
        dof,
    })
}

/// The bearings used whose residual passes 4 `sg`, where more of them lie there than
/// chance puts.
fn wild_bearings(residuals: &[f64], weights: &[f64], sg: f64) -> Option<FixWarning> {
    const LIMIT: f64 = 4.0;
    let used = weights.iter().filter(|&&w| w > 0.0).count();
    let wild: Vec<usize> = (0..residuals.len())
        .filter(|&i| weights[i] > 0.0 && residuals[i].abs() > LIMIT * sg)
        .collect();
    // Among many bearings some lie beyond 4 sd by chance (63 in a million): only a count
    // chance rarely reaches tells of wild bearings.
    let expected = used as f64 * 2.0 * crate::normal::upper_tail(LIMIT);
    (wild.len() > poisson_upper_point(expected, WILD_CHANCE)).then(|| FixWarning::Outliers {
        count: wild.len(),
        indices: wild.into_iter().take(5).collect(),
        limit: LIMIT,
        expected,
    })
}

/// How rarely chance alone may raise the wild-bearing warning.
const WILD_CHANCE: f64 = 1e-3;

/// The smallest `k` with `P(X > k) <= alpha` for a Poisson count `X` of mean `mean`: the
/// count beyond which chance alone is that rare.
pub fn poisson_upper_point(mean: f64, alpha: f64) -> usize {
    if !(mean.is_finite() && mean > 0.0) {
        return 0;
    }
    // The pmf term by term from k = 0 in log space (no underflow at a large mean); the
    // walk stops within a few standard deviations past the mean.
    let (mut ln_p, mut cdf, mut k) = (-mean, 0.0f64, 0usize);
    let limit = mean + 40.0 * mean.sqrt() + 40.0;
    loop {
        cdf += ln_p.exp();
        if 1.0 - cdf <= alpha || k as f64 > limit {
            return k;
        }
        k += 1;
        ln_p += mean.ln() - (k as f64).ln();
    }
}
