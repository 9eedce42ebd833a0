//! Why a fix cannot carry a trustworthy uncertainty, in the words `fix` writes.

use std::fmt;

use super::{MIN_NOISE_DOF, Termination, fmt_length};

/// Why a fix cannot carry a trustworthy uncertainty.
///
/// Apart from the locator's [`crate::reliability::Unreliable`] on purpose. Four reasons
/// mean the same in both: no degree of freedom (`NoDegreesOfFreedom`, the locator's
/// `NoNoiseDof`), too few ([`MIN_NOISE_DOF`], one constant for both), no convergence and a
/// given noise the residuals contradict ([`crate::reliability::noise_contradicted`]);
/// each shares its rule, but not its variant, since the fixer's carry what `fix` reports
/// (the bearings used, its own [`Termination`], the residuals as `2 sin(r/2)`) in the
/// words its output documents, and wrapping the locator's would give one of the two
/// outputs the other's message. The rest are the fixer's alone: a von Mises spread
/// (`ZeroSpread`, `NoConcentration`), parallel bearings, and an ellipse against the
/// stations' reach where the locator's is against the track.
#[derive(Debug, Clone, PartialEq)]
pub enum Unreliable {
    /// The bearings used fix the two coordinates exactly (dof 0).
    NoDegreesOfFreedom { n_used: usize },
    /// Too few degrees of freedom for a meaningful estimate of the bearing error.
    FewDegreesOfFreedom { n_used: usize, dof: f64 },
    /// Every residual is zero, so the bearing error estimates as zero.
    ZeroSpread { n_used: usize },
    /// The residuals scatter like random directions: no concentration to estimate.
    NoConcentration { n_used: usize },
    /// The solver did not reach a peak.
    NotConverged(Termination),
    /// The bearings used are parallel at the fix: no covariance.
    SingularInformation,
    /// The 95% ellipse is larger than the distance to the farthest station used.
    EllipseTooLarge { semi_major_m: f64, reach_m: f64 },
    /// With the bearing error given, the residuals are far larger than it: their
    /// chi-square (`sum (2 sin(r/2))^2 / sigma^2`) exceeds its 99.9% quantile at `dof`.
    ResidualsTooLarge {
        rms_deg: f64,
        sigma_deg: f64,
        chi2: f64,
        dof: f64,
    },
}

impl fmt::Display for Unreliable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Unreliable::NoDegreesOfFreedom { n_used } => write!(
                f,
                "{n_used} bearings fix 2 unknowns exactly: no uncertainty can be estimated; \
                 give the bearing error (sigma) or more bearings"
            ),
            Unreliable::FewDegreesOfFreedom { n_used, dof } => write!(
                f,
                "{n_used} bearings leave {} degree{} of freedom for their error, too few for a \
                 meaningful estimate (at least {MIN_NOISE_DOF} are needed); give the bearing \
                 error (sigma) or more bearings",
                fmt_dof(*dof),
                if (*dof - 1.0).abs() < 1e-9 { "" } else { "s" }
            ),
            Unreliable::ZeroSpread { n_used } => write!(
                f,
                "the {n_used} bearings meet exactly, so their error cannot be estimated from \
                 them; give the bearing error (sigma)"
            ),
            Unreliable::NoConcentration { n_used } => write!(
                f,
                "the {n_used} bearings scatter like random directions around the fix: no \
                 error can be estimated and the fix means little; check the bearings"
            ),
            Unreliable::NotConverged(t) => write!(
                f,
                "the solver stopped without reaching a peak of the likelihood ({t})"
            ),
            Unreliable::SingularInformation => write!(
                f,
                "the bearings used are parallel at the fix, which they do not pin down; \
                 a bearing from a station off their line fixes it"
            ),
            Unreliable::ResidualsTooLarge {
                rms_deg,
                sigma_deg,
                chi2,
                dof,
            } => write!(
                f,
                "the bearings miss the fix by {} degrees rms against the {} degrees given \
                 (chi-square {} on {} degrees of freedom, beyond its 99.9% point): the \
                 ellipse from the given error is too small; a wild bearing (a robust \
                 estimator, Andrews, rejects it) or a larger error than given",
                crate::fmt::figures(*rms_deg, 3),
                crate::fmt::figures(*sigma_deg, 3),
                crate::fmt::figures(*chi2, 3),
                fmt_dof(*dof)
            ),
            Unreliable::EllipseTooLarge {
                semi_major_m,
                reach_m,
            } => write!(
                f,
                "the 95% ellipse ({} semi-major) is larger than the distance from the fix \
                 to its farthest station ({}): the bearings barely cross; bearings from \
                 stations at a wider angle to the source fix it",
                fmt_length(*semi_major_m),
                fmt_length(*reach_m)
            ),
        }
    }
}

/// Degrees of freedom as a whole number where they are one.
fn fmt_dof(d: f64) -> String {
    if (d - d.round()).abs() < 1e-9 {
        format!("{}", d.round())
    } else {
        format!("{d:.1}")
    }
}
