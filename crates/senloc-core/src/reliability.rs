//! When an answer cannot be trusted: the documented thresholds past which a sensor that
//! the locator solved is called unreliable instead of located, each with its reason and
//! what would fix it. An unreliable answer is still given, with its uncertainty where one
//! exists, but never as a clean one.

use std::fmt;

use crate::warning::Hint;

/// A bias standard deviation (degrees) above this leaves the bias unknown in all but name.
pub const MAX_BIAS_SD_DEG: f64 = 30.0;

/// Fewest residual degrees of freedom for an estimated bearing noise to mean something,
/// for both locators (`locate`'s reports, `fix`'s bearings): below it an answer whose
/// noise is estimated is unreliable.
///
/// With `k` degrees of freedom the estimated sigma's relative standard deviation is about
/// `1 / sqrt(2 k)`: 71% from one degree, where the estimate is off by more than a factor of
/// 2 in 43% of cases and the 95% ellipse (`2 F(2, 1)`) must be 8 times wider than with
/// sigma known, so one degree says next to nothing; from 2 it is 50%, and the
/// `2 F(2, 2)` ellipse, 2.5 times wider, still holds the truth 95 times in 100 (the fixer's
/// coverage test, and Lenth's four-bearing groups, located). The fixer's 2 won over the
/// locator's 3, whose only test pinned the threshold itself.
pub const MIN_NOISE_DOF: usize = 2;

/// The classic locator's triplet-bias spread (eq. 9, degrees) above which its answer is
/// unreliable: the triplets then disagree on the bias by more than a right angle's third.
pub const MAX_BIAS_SPREAD_DEG: f64 = 30.0;

/// The 99.9% quantile of chi-square with `d` degrees of freedom, exact
/// ([`crate::dist::chi2_upper_quantile`]).
pub fn chi2_999(d: f64) -> f64 {
    crate::dist::chi2_upper_quantile(1e-3, d)
}

/// The one rule for a noise that was given, not estimated (both locators, `fix` and
/// `locate`): the residuals contradict it when their chi-square against it (the sum of
/// the squared residuals, each over its given standard deviation) passes its 99.9% point on
/// `dof` degrees of freedom. Under the given noise that happens once in a thousand
/// answers; past it the ellipses drawn from that noise are too small for the errors.
/// Fewer than one degree of freedom tests nothing.
pub fn noise_contradicted(chi2: f64, dof: f64) -> bool {
    dof >= 1.0 && (chi2 > chi2_999(dof) || chi2.is_nan())
}

/// Why an answer is unreliable.
///
/// Apart from the fixer's [`crate::fix::Unreliable`], whose comment says why; where the
/// two mean the same thing they share the rule ([`MIN_NOISE_DOF`], [`noise_contradicted`],
/// [`crate::dist::ellipse95_k2`]) and differ only in the words each output documents.
#[derive(Debug, Clone, PartialEq)]
pub enum Unreliable {
    /// As many reports as unknowns, with the noise estimated: the fit is exact and no
    /// uncertainty can be estimated.
    NoNoiseDof { n: usize, unknowns: usize },
    /// Too few residual degrees of freedom for the noise estimate to mean anything.
    FewNoiseDof { dof: usize },
    /// The bias is all but unknown.
    BiasSd { sd_deg: f64 },
    /// The 95% ellipse is larger than the sensor's distance to the track: the data do not
    /// tell even which side of the track the sensor is on. `bound` when the ellipse is
    /// the Cramér-Rao bound at the answer (for the 1975 method, which has none of its
    /// own): the answer's own uncertainty is at least that.
    EllipseBeyondTrack {
        semi_major_m: f64,
        distance_m: f64,
        bound: bool,
    },
    /// The solver stopped before it converged.
    NotConverged,
    /// The classic locator's triplets disagree on the bias.
    BiasSpread { spread_deg: f64 },
    /// The bearing noise was given (a sigma, a K1), and the residuals contradict it
    /// ([`noise_contradicted`]): `rms_deg` against the rms `sigma_deg` given.
    NoiseContradicted {
        rms_deg: f64,
        sigma_deg: f64,
        chi2: f64,
        dof: usize,
    },
}

impl Unreliable {
    /// What the user can do, where a front end has words for it.
    pub fn hint(&self) -> Option<Hint> {
        match self {
            Unreliable::NoNoiseDof { .. } | Unreliable::FewNoiseDof { .. } => Some(Hint::GiveSigma),
            Unreliable::BiasSd { .. } => Some(Hint::BiasPrior),
            Unreliable::NoiseContradicted { .. } => Some(Hint::EstimateSigma),
            _ => None,
        }
    }
}

impl fmt::Display for Unreliable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Unreliable::NoNoiseDof { n, unknowns } => write!(
                f,
                "{n} reports fix {unknowns} unknowns exactly: no uncertainty can be \
                 estimated; give the bearing noise, or more reports"
            ),
            Unreliable::FewNoiseDof { dof } => write!(
                f,
                "only {dof} degree(s) of freedom are left to estimate the bearing noise (at \
                 least {MIN_NOISE_DOF} are needed for it to mean something): give the bearing \
                 noise, or more reports"
            ),
            Unreliable::BiasSd { sd_deg } => write!(
                f,
                "the bias is known only to ± {sd_deg:.0} degrees (more than \
                 {MAX_BIAS_SD_DEG:.0}): the bearings cannot tell the bias from the position; a \
                 second leg at an angle, a pass on the other side, or a compass reading of the \
                 bias fixes it"
            ),
            Unreliable::EllipseBeyondTrack {
                semi_major_m,
                distance_m,
                bound,
            } => write!(
                f,
                "the 95% ellipse{} ({}) is larger than the sensor's distance to the track \
                 ({}): the data do not fix the sensor; more reports, or a pass closer to it, \
                 fix it",
                if *bound {
                    " of the Cramér-Rao bound at this answer"
                } else {
                    ""
                },
                crate::fmt::metres(*semi_major_m),
                crate::fmt::metres(*distance_m)
            ),
            Unreliable::NotConverged => write!(
                f,
                "the solver did not converge: the answer is where it stopped"
            ),
            Unreliable::NoiseContradicted {
                rms_deg,
                sigma_deg,
                chi2,
                dof,
            } => write!(
                f,
                "the residuals contradict the bearing noise given: they are {} degrees rms \
                 against {} degrees (chi-square {} on {dof} degrees of freedom, beyond its \
                 99.9% point), so the ellipse drawn from that noise is too small for the \
                 errors; let the noise be estimated from the residuals, or check the track, \
                 the clock and the sound speed",
                crate::fmt::degrees(*rms_deg),
                crate::fmt::degrees(*sigma_deg),
                crate::fmt::rounded(*chi2, 1)
            ),
            Unreliable::BiasSpread { spread_deg } => write!(
                f,
                "the triplet biases spread {spread_deg:.0} degrees (more than \
                 {MAX_BIAS_SPREAD_DEG:.0}): the 1975 method's bias, and so its position, are \
                 not fixed; the modern method tells by how much"
            ),
        }
    }
}

/// The checks on an answer with a covariance: noise degrees of freedom (when the noise is
/// estimated), the bias's standard deviation (when estimated, radians), the 95% ellipse's
/// semi-major axis against the closest range to the track (m), convergence.
pub fn assess(
    n: usize,
    unknowns: usize,
    sigma_estimated: bool,
    sd_bias: Option<f64>,
    semi_major_m: f64,
    closest_m: f64,
    converged: bool,
) -> Vec<Unreliable> {
    let mut out = Vec::new();
    let dof = n.saturating_sub(unknowns);
    if sigma_estimated && dof == 0 {
        out.push(Unreliable::NoNoiseDof { n, unknowns });
        return out;
    }
    if sigma_estimated && dof < MIN_NOISE_DOF {
        out.push(Unreliable::FewNoiseDof { dof });
    }
    if let Some(sd) = sd_bias {
        if sd.to_degrees() > MAX_BIAS_SD_DEG || !sd.is_finite() {
            out.push(Unreliable::BiasSd {
                sd_deg: sd.to_degrees(),
            });
        }
    }
    // A NaN ellipse is no answer either.
    if semi_major_m.is_nan() || semi_major_m > closest_m {
        out.push(Unreliable::EllipseBeyondTrack {
            semi_major_m,
            distance_m: closest_m,
            bound: false,
        });
    }
    if !converged {
        out.push(Unreliable::NotConverged);
    }
    out
}

/// The warnings and unreliability of a 1975 answer at (`x`, `y`) with bias `bias`
/// (radians; `bias_estimated` as SPL ran), from the same diagnostics the modern method
/// runs: the bearing span (from the Fisher information at the answer), a track through the
/// sensor, the triplets' bias spread (eq. 9, radians, where SPL estimated the bias), and
/// the Cramér-Rao bound's 95% ellipse at the answer against the distance to the track
/// (the noise estimated from the answer's own residuals). `c` is the speed of sound.
pub fn assess_classic(
    data: &crate::report::SensorData<'_>,
    (x, y, bias): (f64, f64, f64),
    bias_estimated: bool,
    bias_spread: Option<f64>,
    c: f64,
) -> (Vec<crate::warning::Warning>, Vec<Unreliable>) {
    use crate::warning::{BIAS_SPREAD_WARN_DEG, Warning, small_span_warning, track_near_warning};
    let mut warnings = Vec::new();
    let mut unreliable = Vec::new();
    let np = if bias_estimated { 3 } else { 2 };
    let mut info = [[0.0; 3]; 3];
    let (mut rhos, mut thetas) = (Vec::new(), Vec::new());
    let mut ss = 0.0;
    for p in &data.passes {
        for o in p.reports.iter() {
            let Ok(pr) = crate::ml::predict(p.track, x, y, o.time, c) else {
                continue;
            };
            let r = crate::angle::wrap_pi(o.bearing - pr.theta - bias);
            ss += r * r;
            let j = [-pr.d_dx, -pr.d_dy, -1.0];
            for a in 0..np {
                for b in 0..np {
                    info[a][b] += j[a] * j[b];
                }
            }
            rhos.push(pr.rho);
            thetas.push(pr.theta);
        }
    }
    let n = rhos.len();
    if np == 3 {
        warnings.extend(small_span_warning(&info, || thetas));
    }
    warnings.extend(track_near_warning(rhos.iter().copied()));
    if let Some(s) = bias_spread.filter(|_| bias_estimated) {
        let deg = s.to_degrees();
        if deg > BIAS_SPREAD_WARN_DEG {
            warnings.push(Warning::BiasSpread { spread_deg: deg });
        }
        if deg > MAX_BIAS_SPREAD_DEG {
            unreliable.push(Unreliable::BiasSpread { spread_deg: deg });
        }
    }
    let dof = n.saturating_sub(np);
    if dof == 0 {
        unreliable.push(Unreliable::NoNoiseDof { n, unknowns: np });
        return (warnings, unreliable);
    }
    let s2 = ss / dof as f64;
    let closest = rhos.iter().copied().fold(f64::INFINITY, f64::min);
    if let Some(inv) = crate::ml::inv_sym(&info, np) {
        let cov = [
            [s2 * inv[0][0], s2 * inv[0][1]],
            [s2 * inv[1][0], s2 * inv[1][1]],
        ];
        // dof > 0 here, so the factor exists.
        let k2 = crate::dist::ellipse95_k2(Some(dof as f64)).unwrap_or(f64::NAN);
        let e = crate::uncertainty::Ellipse::from_cov(cov, k2);
        if e.semi_major.is_nan() || e.semi_major > closest {
            unreliable.push(Unreliable::EllipseBeyondTrack {
                semi_major_m: e.semi_major,
                distance_m: closest,
                bound: true,
            });
        }
    }
    (warnings, unreliable)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dist::{chi2_upper_tail, ellipse95_k2};

    #[test]
    fn one_degree_of_freedom_says_next_to_nothing_about_the_noise() {
        // MIN_NOISE_DOF's reasons, from the chi-square law of k s^2 / sigma^2: from one
        // degree s is off by more than a factor of 2 (s^2 / sigma^2 beyond 4 or below 1/4)
        // in 42.8% of cases, P(|Z| > 2) + P(|Z| < 1/2) = 0.0455 + 0.3829; from two,
        // exp(-4) + 1 - exp(-1/4) = 0.2395.
        let off_by_2 = |k: f64| chi2_upper_tail(4.0 * k, k) + 1.0 - chi2_upper_tail(0.25 * k, k);
        assert!((off_by_2(1.0) - (0.045_500_3 + 0.382_924_9)).abs() < 1e-6);
        assert!((off_by_2(2.0) - ((-4f64).exp() + 1.0 - (-0.25f64).exp())).abs() < 1e-9);
        // The 95% ellipse from one degree, 2 F(2, 1) = 2 (0.05^-2 - 1) / 2 = 399, is 8.2 times
        // the known-sigma one (sqrt(399 / 5.991)); from two, 2 F(2, 2) = 38, 2.5 times.
        let widen = |k: f64| (ellipse95_k2(Some(k)).unwrap() / ellipse95_k2(None).unwrap()).sqrt();
        assert!((widen(1.0) - (399f64 / 5.991_465).sqrt()).abs() < 1e-3);
        assert!((widen(2.0) - (38f64 / 5.991_465).sqrt()).abs() < 1e-3);
        assert_eq!(MIN_NOISE_DOF, 2);
    }
}
