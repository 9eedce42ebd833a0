//! What a fix gives: the [`Fix`] with its uncertainty, why the solver stopped
//! ([`Termination`]), what a user should know ([`FixWarning`]), and why a group gives no
//! fix at all ([`FixError`]).

use std::fmt;

use thiserror::Error;

use crate::uncertainty::Ellipse;

use super::Unreliable;

/// Why the solver stopped.
///
/// Apart from the locator's [`crate::ml::Termination`]: the fixer's trust-region solver
/// has stops that Levenberg-Marquardt on one sensor cannot have (a closed form, a peak on
/// a station, a walk beyond the stations), and each variant's words are part of its own
/// command's documented output (`fix`'s "converged", "step small", "max iterations";
/// `locate`'s `step_small`, `max_iterations`), which renaming a variant to the other's
/// would leave saying another thing than its name. What each stop means in the other's
/// terms: the fixer's `Converged` (a negligible step) is the locator's `StepSmall`, its
/// `StepSmall` (no step lowered the objective, at a peak) the locator's
/// `NoDescent { at_minimum: true }`, its `NoDescent` the locator's
/// `NoDescent { at_minimum: false }`, and `MaxIterations` is the same in both.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// The least-squares intersection, in closed form.
    ClosedForm,
    /// The full Gauss-Newton step became negligible: a peak of the likelihood.
    Converged,
    /// No step in a region too small to matter lowered the objective: the solver is at a
    /// peak to working precision, but the step test was not met.
    StepSmall,
    /// The model of the objective predicted no descent where the objective was not at a
    /// minimum (or a value was not finite).
    NoDescent,
    /// The iteration limit was reached.
    MaxIterations,
    /// The solver walked onto a station, where the bearing toward the source is undefined:
    /// the likelihood peaks there.
    OnStation,
    /// The iterate ran beyond the reach of the stations (the bearings meet nowhere ahead).
    Diverged,
}

impl Termination {
    /// The name the outputs give it.
    pub fn name(&self) -> &'static str {
        match self {
            Termination::ClosedForm => "closed form",
            Termination::Converged => "converged",
            Termination::StepSmall => "step small",
            Termination::NoDescent => "no descent",
            Termination::MaxIterations => "max iterations",
            Termination::OnStation => "on station",
            Termination::Diverged => "diverged",
        }
    }

    /// Whether the answer is a peak of the objective.
    pub fn converged(&self) -> bool {
        matches!(
            self,
            Termination::ClosedForm
                | Termination::Converged
                | Termination::StepSmall
                | Termination::OnStation
        )
    }
}

impl fmt::Display for Termination {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Something about a fix a user should know; it does not make the fix unreliable.
#[derive(Debug, Clone, PartialEq)]
pub enum FixWarning {
    /// The likelihood peaks on the station of bearing `index` (and of `colocated - 1`
    /// other bearings taken at the same place): the fix is the station's position, from
    /// the other bearings.
    PeaksOnStation { index: usize, colocated: usize },
    /// The likelihood is higher still far from the stations, toward this compass direction
    /// (degrees) from their centre, where every bearing would be parallel: the fix is the
    /// highest peak near the stations.
    HigherAway { toward_deg: f64 },
    /// Bearings (their indices, the first few of `count`) whose residual exceeds
    /// `limit` standard deviations: more than chance puts there (`expected` of them among
    /// the bearings used, and `count` above the 99.9% point of that Poisson count).
    Outliers {
        indices: Vec<usize>,
        count: usize,
        limit: f64,
        expected: f64,
    },
}

impl FixWarning {
    /// The message, with each bearing's station named by `station(index)`.
    pub fn message(&self, station: &dyn Fn(usize) -> String) -> String {
        match self {
            FixWarning::PeaksOnStation { index, colocated } => {
                let own = if *colocated > 1 {
                    format!("its own {colocated} bearings")
                } else {
                    "its own bearing".to_string()
                };
                format!(
                    "the likelihood peaks on {}: the other bearings point at it, and {own} \
                     cannot place a source at its own position; the fix is the station's \
                     position, with the uncertainty the other bearings give (a bearing from \
                     a station farther off would tell whether the source is really there)",
                    station(*index)
                )
            }
            FixWarning::HigherAway { toward_deg } => format!(
                "the likelihood is higher still far from the stations, toward {toward_deg:.0} \
                 degrees, where the bearings would all be parallel (a wild bearing pulls that \
                 way); the fix is the highest peak near the stations, and a robust estimator \
                 (Andrews) may reject the wild bearing"
            ),
            FixWarning::Outliers {
                indices,
                count,
                limit,
                expected,
            } => {
                let names: Vec<String> = indices.iter().map(|&i| station(i)).collect();
                let more = if *count > indices.len() {
                    format!(" and {} more", count - indices.len())
                } else {
                    String::new()
                };
                format!(
                    "{count} bearing{} more than {limit} standard deviations off the fix \
                     ({}{more}), where chance puts {} of them: a wild bearing pulls the \
                     maximum likelihood; a robust estimator (Andrews) rejects it",
                    if *count == 1 { " lies" } else { "s lie" },
                    names.join(", "),
                    crate::fmt::rounded(*expected, 1)
                )
            }
        }
    }
}

/// A length in words: metres below 10 km, kilometres above, 3 significant digits.
pub fn fmt_length(m: f64) -> String {
    if !m.is_finite() {
        return format!("{m} m");
    }
    if m.abs() >= 1e4 {
        format!("{} km", crate::fmt::figures(m / 1000.0, 3))
    } else {
        format!("{} m", crate::fmt::figures(m, 3))
    }
}

/// Why a group gives no fix at all.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FixError {
    #[error(
        "{n} bearing{}: a fix needs at least 2, taken at two stations",
        if *n == 1 { "" } else { "s" }
    )]
    TooFewBearings { n: usize },
    #[error(
        "all {n} bearings were taken at one station, and bearings from one place cross only \
         there: take bearings from a second station"
    )]
    OneStation { n: usize },
    #[error(
        "the {n} bearings are parallel, so their lines never cross: take a bearing from a \
         station off their line"
    )]
    Parallel { n: usize },
    #[error(
        "the bearings do not meet ahead of the stations: the likelihood keeps rising away \
         from them, toward {toward_deg:.0} degrees, where the bearings would all be parallel \
         (nearly parallel bearings, reversed ones, or one wild bearing pulling the fix away); \
         a robust estimator (Andrews) rejects a wild bearing, and a bearing from a station \
         off their line crosses parallel ones"
    )]
    NoCrossing { toward_deg: f64 },
    #[error("a bearing or a station coordinate is too large to compute with")]
    NotFinite,
    #[error("invalid option: {0}")]
    InvalidOption(String),
}

/// A fix and its uncertainty.
#[derive(Debug, Clone, PartialEq)]
pub struct Fix {
    pub x: f64,
    pub y: f64,
    /// Covariance of (x, y); `None` where the bearings cannot give one (see `unreliable`).
    pub cov: Option<[[f64; 2]; 2]>,
    /// The von Mises concentration the covariance uses: `1 / sigma^2` with sigma given;
    /// estimated otherwise (infinite when the residuals are all zero, NaN with no degree of
    /// freedom).
    pub kappa: f64,
    /// The bearing error (radians): the one given, or `1 / sqrt(kappa)` estimated.
    pub sigma: Option<f64>,
    pub sigma_estimated: bool,
    /// Degrees of freedom of the residuals: the bearings used (weight above 0) less 2.
    pub dof: f64,
    /// The bearings in the group.
    pub n: usize,
    /// The bearings the fix and its uncertainty rest on (all but a station's own at a
    /// peak on that station).
    pub n_used: usize,
    /// Iterations of the run that gave the fix (with the maximum likelihood run an
    /// M-estimator started from).
    pub iterations: usize,
    /// Solver runs started (the maximum likelihood's starts); 0 for the closed form.
    pub starts: usize,
    pub converged: bool,
    pub termination: Termination,
    /// The bearing whose station the fix is on, at a peak on a station.
    pub on_station: Option<usize>,
    pub warnings: Vec<FixWarning>,
    /// Why the uncertainty cannot be trusted; empty for a reliable fix.
    pub unreliable: Vec<Unreliable>,
    /// Each bearing's residual (radians, observed minus the bearing toward the fix).
    pub residuals: Vec<f64>,
    /// Each bearing's final weight (1 but for the M-estimators; 0 for a station's own
    /// bearing at a peak on it).
    pub weights: Vec<f64>,
}

impl Fix {
    /// The ellipse's quantile: [`CHI2_2_95`](super::CHI2_2_95) with the bearing error given, `2 F(2, dof)`
    /// at 95% with it estimated; `None` without the degrees of freedom.
    pub fn quantile95(&self) -> Option<f64> {
        crate::dist::ellipse95_k2(self.sigma_estimated.then_some(self.dof))
    }

    /// The 95% ellipse.
    pub fn ellipse95(&self) -> Option<Ellipse> {
        Some(Ellipse::from_cov(self.cov?, self.quantile95()?))
    }

    pub fn is_reliable(&self) -> bool {
        self.unreliable.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_read_well() {
        assert_eq!(fmt_length(1234.567), "1235 m");
        assert_eq!(fmt_length(12.3456), "12.3 m");
        assert_eq!(fmt_length(123_456.0), "123 km");
        assert_eq!(fmt_length(0.012345), "0.0123 m");
        assert_eq!(fmt_length(2.5), "2.5 m");
        assert_eq!(fmt_length(5.0), "5 m");
    }
}
