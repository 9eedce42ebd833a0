//! A fix's uncertainty and reliability: the von Mises concentration (given, or from the
//! residuals' corrected mean resultant length), the covariance and its 95% ellipse, the
//! reasons it is unreliable, and the wild-bearing warning.

use super::problem::{Problem, pseudo_sq};
use super::trust::Run;
use super::{
    Fix, FixError, FixEstimator, FixOptions, FixWarning, MAX_REACH, MIN_NOISE_DOF, Termination,
    Unreliable, kappa_from_resultant,
};

/// The fix's uncertainty, warnings and reliability.
pub(super) fn finish(
    p: &Problem<'_>,
    run: Run,
    on_station: Option<(usize, usize)>,
    opts: &FixOptions,
) -> Result<Fix, FixError> {
    let n = p.n();
    let colocated_tol = p.colocated_tol();
    let mut weights = run.weights;
    let mut warnings = Vec::new();
    let mut termination = run.termination;
    let s = match on_station {
        Some((k, count)) => {
            let at = p.pts[k];
            for i in 0..n {
                if (p.pts[i][0] - at[0]).hypot(p.pts[i][1] - at[1]) <= colocated_tol {
                    weights[i] = 0.0;
                }
            }
            let first = (0..n).find(|&i| weights[i] == 0.0).unwrap_or(k);
            warnings.push(FixWarning::PeaksOnStation {
                index: first,
                colocated: count,
            });
            termination = Termination::OnStation;
            at
        }
        None => run.s,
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
    let n_w: f64 = weights.iter().sum();
    // The bearings a robust estimator rejected (weight 0) or a station's own at a peak on
    // it carry no degree of freedom; a down-weighted one still does.
    let dof = n_used as f64 - 2.0;
    let mut unreliable = Vec::new();
    let (kappa, sigma_estimated) = match opts.sigma {
        Some(sg) => (1.0 / (sg * sg), false),
        None => {
            if dof <= 1e-9 {
                unreliable.push(Unreliable::NoDegreesOfFreedom { n_used });
                (f64::NAN, true)
            } else {
                let c = residuals
                    .iter()
                    .zip(&weights)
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
                (k, true)
            }
        }
    };
    let sigma = (kappa.is_finite() && kappa > 0.0).then(|| 1.0 / kappa.sqrt());
    let cov = if kappa.is_finite() && kappa > 0.0 {
        let mut info = [[0.0; 2]; 2];
        for i in 0..n {
            let (_, g) = p.mu(i, s);
            for a in 0..2 {
                for b in 0..2 {
                    info[a][b] += weights[i] * g[a] * g[b];
                }
            }
        }
        let det = info[0][0] * info[1][1] - info[0][1] * info[1][0];
        if det.is_finite() && det > 1e-12 * info[0][0] * info[1][1] && det > 0.0 {
            Some([
                [info[1][1] / det / kappa, -info[0][1] / det / kappa],
                [-info[1][0] / det / kappa, info[0][0] / det / kappa],
            ])
        } else {
            unreliable.push(Unreliable::SingularInformation);
            None
        }
    } else {
        None
    };
    if !termination.converged() {
        unreliable.push(Unreliable::NotConverged(termination));
    }
    // The residuals against a given error: a chi-square on dof degrees of freedom.
    if let Some(sg) = opts.sigma {
        if dof >= 1.0 {
            let ss: f64 = residuals
                .iter()
                .zip(&weights)
                .filter(|(_, w)| **w > 0.0)
                .map(|(r, w)| w * pseudo_sq(*r))
                .sum();
            let chi2 = ss / (sg * sg);
            if crate::reliability::noise_contradicted(chi2, dof) {
                unreliable.push(Unreliable::ResidualsTooLarge {
                    rms_deg: (ss / n_used as f64).sqrt().to_degrees(),
                    sigma_deg: sg.to_degrees(),
                    chi2,
                    dof,
                });
            }
        }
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
            const LIMIT: f64 = 4.0;
            let used = (0..n).filter(|&i| fix.weights[i] > 0.0).count();
            let wild: Vec<usize> = (0..n)
                .filter(|&i| fix.weights[i] > 0.0 && fix.residuals[i].abs() > LIMIT * sg)
                .collect();
            // Among many bearings some lie beyond 4 sd by chance (63 in a million): only a
            // count chance rarely reaches tells of wild bearings.
            let expected = used as f64 * 2.0 * crate::normal::upper_tail(LIMIT);
            if wild.len() > poisson_upper_point(expected, WILD_CHANCE) {
                fix.warnings.push(FixWarning::Outliers {
                    count: wild.len(),
                    indices: wild.into_iter().take(5).collect(),
                    limit: LIMIT,
                    expected,
                });
            }
        }
    }
    Ok(fix)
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
