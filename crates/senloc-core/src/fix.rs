//! Emitter fixes, the telemetry dual: bearings taken at known stations toward an unknown
//! source, after Lenth (1981), "On finding the source of a signal", Technometrics 23(2).
//!
//! Station `i` at (x_i, y_i) measures `theta_i`, the compass bearing toward the source `s`;
//! `mu_i(s)` is the true one. Estimators:
//! - `Lsq`: the plain least-squares intersection of the bearing lines (closed form);
//! - `Mle`: von Mises maximum likelihood, `max sum cos(theta_i - mu_i(s))`, solved as least
//!   squares on `2 sin(r_i / 2)` (whose square is `2 (1 - cos r_i)`);
//! - `Huber`, `Andrews`: M-estimators on `t_i = sqrt(2 kappa (1 - cos r_i))` (signed), by
//!   iteratively reweighted least squares from the maximum likelihood fix (where the
//!   likelihood has no peak near the stations, from the start of least median residual,
//!   with the median residual as the first iteration's scale).
//!
//! **The solver.** Each step is a Gauss-Newton step inside a trust region (Moré's
//! recipe: the region grows after a step the model predicted well, shrinks after a poor
//! one, and a step that does not lower the objective is refused), and never longer than
//! half the distance to the nearest station: near a station the bearing toward the source
//! turns as fast as 1/distance, and an unbounded step there swings around the station and
//! can throw the iterate out to 1e13 m. Every run ends with a [`Termination`] that says why
//! it stopped. The likelihood has more than one peak (a source behind the stations is a
//! second one), so the maximum likelihood is started from the least-squares intersection
//! and from the crossings of pairs of bearing rays ahead of both stations, and the highest
//! peak near the stations wins. A run that leaves their reach (the likelihood rising
//! toward a direction where all bearings would be parallel, as one wild bearing can make
//! it) is no fix: with no peak near the stations the group fails, and with one the fix
//! carries a [`FixWarning::HigherAway`]. The two unknowns make the trust-region step a 2x2 eigenproblem solved in
//! closed form; a general optimisation crate would not know the stations, the singular
//! points this solver has to watch, which is why the solver is written here.
//!
//! **A peak on a station.** Approaching station `k` along its own bearing makes its
//! residual vanish, whatever the others do, so when the other bearings point at station
//! `k` the likelihood rises toward `k` itself and has no interior peak: the source is at
//! the station, whose own bearing says nothing about a source at its own position. The
//! solver compares the best interior peak with that limit at the stations nearest to it
//! and, where the limit is higher, returns the station's position with a
//! [`FixWarning::PeaksOnStation`] and the uncertainty the other bearings give.
//!
//! **Spread and uncertainty.** With the bearing error given, `kappa = 1 / sigma^2`. Else
//! kappa comes from the mean resultant length `C = mean cos r_i` of the residuals by
//! inverting `A(kappa) = I1(kappa) / I0(kappa)`, after correcting `1 - C` by `n / (n - 2)`
//! for the two coordinates fitted (as `s^2 = RSS / (n - 2)` is for least squares; Lenth's
//! uncorrected C makes 4 bearings look twice as concentrated as they are). The
//! M-estimators weight that mean with their own weights and re-estimate kappa at each
//! iteration, as Lenth does, so that a rejected bearing stops inflating the spread. The
//! covariance is the inverse of the weighted information `sum w_i g_i g_i^T` (g the
//! gradient of mu) scaled by `1/kappa`; its 95% ellipse uses the chi-square quantile
//! (5.991) with the error given and `2 F(2, n - 2)` with it estimated.
//!
//! **Reliability.** A fix is [`Unreliable`] (with the reason) where the data cannot
//! support an uncertainty: the error estimated from fewer than [`MIN_SIGMA_DOF`] degrees
//! of freedom (2 bearings fix 2 unknowns exactly, 3 leave one degree of freedom: an
//! estimate of sigma from one degree is off by more than a factor of 2 in 43% of cases,
//! and its 95% ellipse must be 8 times wider than with sigma known), residuals that are all
//! zero, a solver that did not converge, residuals far beyond a given error (their
//! chi-square above its 99.9% point: a wild bearing, or the error understated), or a 95%
//! ellipse larger than the distance from the fix to its farthest station (the bearings
//! barely cross).
//!
//! Cost: linear in the bearings of a group. The starts are the pairs of up to 8 bearings
//! spread through the group (4 above 64 bearings, 2 above 10,000), and the station check
//! looks at up to 8 distinct stations among the 32 bearings nearest to the fix.

use std::fmt;

use thiserror::Error;

use crate::angle::wrap_pi;
use crate::ml::Loss;
use crate::uncertainty::Ellipse;

/// One bearing toward the source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StationBearing {
    pub x: f64,
    pub y: f64,
    /// Compass bearing (radians) from the station toward the source.
    pub bearing: f64,
}

/// Which of Lenth's estimators.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FixEstimator {
    Lsq,
    Mle,
    /// Huber's psi with tuning constant c (Lenth: 1.5).
    Huber(f64),
    /// Andrews' sine psi with tuning constant c (Lenth: 1.5).
    Andrews(f64),
}

impl FixEstimator {
    /// The estimator's name, as the outputs give it.
    pub fn name(&self) -> &'static str {
        match self {
            FixEstimator::Lsq => "lsq",
            FixEstimator::Mle => "mle",
            FixEstimator::Huber(_) => "huber",
            FixEstimator::Andrews(_) => "andrews",
        }
    }

    fn loss(&self) -> Option<Loss> {
        match *self {
            FixEstimator::Huber(c) => Some(Loss::Huber(c)),
            FixEstimator::Andrews(c) => Some(Loss::Andrews(c)),
            _ => None,
        }
    }
}

pub use crate::dist::CHI2_2_95;

/// The fewest degrees of freedom (bearings used less the 2 coordinates) from which the
/// bearing error is estimated; below it an estimated-sigma fix is unreliable.
pub const MIN_SIGMA_DOF: f64 = 2.0;

/// A fix farther than this many times the stations' spread from them is no crossing.
pub const MAX_REACH: f64 = 1e4;

/// What the solver assumes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixOptions {
    pub estimator: FixEstimator,
    /// The bearing error's standard deviation (radians), when known; estimated otherwise.
    pub sigma: Option<f64>,
    /// Iterations of one solver run.
    pub max_iterations: usize,
}

impl Default for FixOptions {
    fn default() -> Self {
        FixOptions {
            estimator: FixEstimator::Mle,
            sigma: None,
            max_iterations: 200,
        }
    }
}

impl FixOptions {
    pub fn new(estimator: FixEstimator) -> Self {
        FixOptions {
            estimator,
            ..FixOptions::default()
        }
    }

    /// Checks the options once, before any group is solved.
    pub fn validate(&self) -> Result<(), FixError> {
        if let FixEstimator::Huber(c) | FixEstimator::Andrews(c) = self.estimator {
            if !(c.is_finite() && c > 0.0) {
                return Err(FixError::InvalidOption(format!(
                    "the tuning constant {c} of the M-estimator must be a positive number"
                )));
            }
        }
        if let Some(s) = self.sigma {
            if !(s.is_finite() && s > 0.0 && s < std::f64::consts::FRAC_PI_2) {
                return Err(FixError::InvalidOption(format!(
                    "the bearing error {} degrees must be above 0 and below 90",
                    s.to_degrees()
                )));
            }
        }
        if self.max_iterations == 0 {
            return Err(FixError::InvalidOption(
                "the solver needs at least one iteration".into(),
            ));
        }
        Ok(())
    }
}

/// Why the solver stopped.
///
/// Apart from the locator's [`crate::ml::Termination`] for now: the fixer's trust-region
/// solver has stops that Levenberg-Marquardt on one sensor cannot have (a closed form, a
/// peak on a station, a walk beyond the stations), and each name is part of its own
/// output's documented format (`fix`'s "max iterations", `locate`'s `max_iterations`).
/// Beware that a shared name is not a shared meaning: the fixer's `Converged` (a
/// negligible step) is the locator's `StepSmall`, its `StepSmall` (no step lowered the
/// objective, at a peak) the locator's `NoDescent { at_minimum: true }`, its `NoDescent`
/// the locator's `NoDescent { at_minimum: false }`; only `MaxIterations` is the same.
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

/// Why a fix cannot carry a trustworthy uncertainty.
///
/// Apart from the locator's [`crate::reliability::Unreliable`] on purpose: a fix's
/// reasons are about bearings at stations (a von Mises spread, stations' reach) and a
/// sensor's about reports along a track (a bias, the track's side); each front end words
/// and codes them for its own output. The rules they share have one home each: the 99.9%
/// point of a given noise ([`crate::reliability::chi2_999`]) and the 95% ellipse
/// ([`crate::dist::ellipse95_k2`]).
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
                 meaningful estimate (at least {MIN_SIGMA_DOF} are needed); give the bearing \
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

fn fmt_dof(d: f64) -> String {
    if (d - d.round()).abs() < 1e-9 {
        format!("{}", d.round())
    } else {
        format!("{d:.1}")
    }
}

pub use crate::reliability::chi2_999;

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
    /// The ellipse's quantile: [`CHI2_2_95`] with the bearing error given, `2 F(2, dof)`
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

/// Modified Bessel function ratio `A(k) = I1(k) / I0(k)`, by the power series (k < 50)
/// and the asymptotic expansion beyond (whose first omitted term is below 1e-8 there).
pub fn bessel_ratio(k: f64) -> f64 {
    if k < 50.0 {
        let (mut i0, mut i1) = (0.0, 0.0);
        let mut term0: f64 = 1.0; // (k/2)^(2m) / (m!)^2
        let q = 0.25 * k * k;
        for m in 0..400 {
            let mf = m as f64;
            if m > 0 {
                term0 *= q / (mf * mf);
            }
            i0 += term0;
            i1 += term0 * (0.5 * k) / (mf + 1.0);
            if term0 < 1e-17 * i0 {
                break;
            }
        }
        i1 / i0
    } else {
        // A(k) ~ 1 - 1/(2k) - 1/(8k^2) - 1/(8k^3) - 25/(128 k^4)
        1.0 - 0.5 / k - 0.125 / (k * k) - 0.125 / k.powi(3) - 25.0 / (128.0 * k.powi(4))
    }
}

/// Kappa with `A(kappa) = c`, by bisection on the monotone ratio.
pub fn kappa_from_resultant(c: f64) -> f64 {
    if c.is_nan() || c <= 0.0 {
        return 0.0;
    }
    if c >= 1.0 - 1e-12 {
        return f64::INFINITY;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while bessel_ratio(hi) < c {
        hi *= 2.0;
        if hi > 1e12 {
            return hi;
        }
    }
    for _ in 0..200 {
        let m = 0.5 * (lo + hi);
        if bessel_ratio(m) < c {
            lo = m;
        } else {
            hi = m;
        }
        if hi - lo <= 1e-12 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// `(2 sin(r/2))^2 = 2 (1 - cos r)`.
fn pseudo_sq(r: f64) -> f64 {
    let h = 2.0 * (0.5 * r).sin();
    h * h
}

/// The bearings of a group moved to a local origin (the stations' bounding-box centre), so
/// that far-off coordinates (UTM northings of 4e6 m) cost no precision.
struct Problem<'a> {
    obs: &'a [StationBearing],
    ox: f64,
    oy: f64,
    /// Station coordinates about the origin.
    pts: Vec<[f64; 2]>,
    /// The stations' spread: the diagonal of their bounding box (m).
    spread: f64,
}

impl<'a> Problem<'a> {
    fn new(obs: &'a [StationBearing]) -> Self {
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for o in obs {
            x0 = x0.min(o.x);
            x1 = x1.max(o.x);
            y0 = y0.min(o.y);
            y1 = y1.max(o.y);
        }
        let (ox, oy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        Problem {
            obs,
            ox,
            oy,
            pts: obs.iter().map(|o| [o.x - ox, o.y - oy]).collect(),
            spread: (x1 - x0).hypot(y1 - y0),
        }
    }

    fn n(&self) -> usize {
        self.obs.len()
    }

    /// The bearing toward `s` from station `i`, and its gradient.
    fn mu(&self, i: usize, s: [f64; 2]) -> (f64, [f64; 2]) {
        let (e, n) = (s[0] - self.pts[i][0], s[1] - self.pts[i][1]);
        let r2 = (e * e + n * n).max(1e-300);
        (e.atan2(n), [n / r2, -e / r2])
    }

    fn residual(&self, i: usize, s: [f64; 2]) -> f64 {
        wrap_pi(self.obs[i].bearing - self.mu(i, s).0)
    }

    /// The objective `sum w (2 sin(r/2))^2 = sum 2 w (1 - cos r)`, in the first form,
    /// which keeps its relative precision where `1 - cos r` would cancel.
    fn objective(&self, w: &[f64], s: [f64; 2]) -> f64 {
        (0..self.n())
            .map(|i| w[i] * pseudo_sq(self.residual(i, s)))
            .sum()
    }

    /// The objective, the Gauss-Newton half-gradient `g = J^T W pr` and `H = J^T W J`.
    fn linearise(&self, w: &[f64], s: [f64; 2]) -> (f64, [f64; 2], [[f64; 2]; 2]) {
        let (mut f, mut g, mut h) = (0.0, [0.0; 2], [[0.0; 2]; 2]);
        for i in 0..self.n() {
            if w[i] == 0.0 {
                continue;
            }
            let (mu, gr) = self.mu(i, s);
            let r = wrap_pi(self.obs[i].bearing - mu);
            let half = 0.5 * r;
            let pr = 2.0 * half.sin();
            let j = [-half.cos() * gr[0], -half.cos() * gr[1]];
            f += w[i] * pr * pr;
            for a in 0..2 {
                g[a] += w[i] * j[a] * pr;
                for b in 0..2 {
                    h[a][b] += w[i] * j[a] * j[b];
                }
            }
        }
        (f, g, h)
    }

    /// Distance from `s` to the nearest station, and its index.
    fn nearest(&self, s: [f64; 2]) -> (f64, usize) {
        let mut best = (f64::INFINITY, 0);
        for (i, p) in self.pts.iter().enumerate() {
            let d = (s[0] - p[0]).hypot(s[1] - p[1]);
            if d < best.0 {
                best = (d, i);
            }
        }
        best
    }

    /// The least-squares intersection of the bearing lines (local coordinates).
    fn lsq(&self) -> Option<[f64; 2]> {
        // Minimise sum ((x - x_i) cos th - (y - y_i) sin th)^2: linear in (x, y).
        let (mut a, mut bm, mut d, mut g0, mut g1) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (o, p) in self.obs.iter().zip(&self.pts) {
            let (s, c) = o.bearing.sin_cos();
            let rhs = p[0] * c - p[1] * s;
            a += c * c;
            bm += -c * s;
            d += s * s;
            g0 += c * rhs;
            g1 += -s * rhs;
        }
        let det = a * d - bm * bm;
        if det.is_nan() || det <= 1e-12 * (a + d).powi(2) {
            return None;
        }
        Some([(d * g0 - bm * g1) / det, (a * g1 - bm * g0) / det])
    }

    /// Where the rays of bearings `i` and `j` cross ahead of both stations.
    fn ray_crossing(&self, i: usize, j: usize) -> Option<[f64; 2]> {
        let (p, q) = (self.pts[i], self.pts[j]);
        let u = [self.obs[i].bearing.sin(), self.obs[i].bearing.cos()];
        let v = [self.obs[j].bearing.sin(), self.obs[j].bearing.cos()];
        let cross = u[0] * v[1] - u[1] * v[0];
        if cross.abs() < 1e-6 {
            return None;
        }
        let d = [q[0] - p[0], q[1] - p[1]];
        let t = (d[0] * v[1] - d[1] * v[0]) / cross;
        let s = (d[0] * u[1] - d[1] * u[0]) / cross;
        (t > 0.0 && s > 0.0).then(|| [p[0] + t * u[0], p[1] + t * u[1]])
    }

    /// The starts of the maximum likelihood: the least-squares intersection, then the
    /// forward crossings of pairs of a sample of bearings spread through the group.
    fn starts(&self) -> Vec<[f64; 2]> {
        let n = self.n();
        let mut out: Vec<[f64; 2]> = self.lsq().into_iter().collect();
        let m = match n {
            0..=64 => 8,
            65..=10_000 => 4,
            _ => 2,
        }
        .min(n);
        let sample: Vec<usize> = (0..m).map(|k| k * n / m).collect();
        for (a, &i) in sample.iter().enumerate() {
            for &j in &sample[a + 1..] {
                if let Some(c) = self.ray_crossing(i, j) {
                    out.push(c);
                }
            }
        }
        out
    }
}

/// One solver run's end.
#[derive(Debug, Clone)]
struct Run {
    s: [f64; 2],
    f: f64,
    weights: Vec<f64>,
    iterations: usize,
    termination: Termination,
    /// The station the run ended on, with `OnStation`.
    station: Option<usize>,
}

/// The step minimising `2 g.d + d^T H d` within `|d| <= radius` (H symmetric positive
/// semidefinite), from H's eigen-decomposition; and whether the radius limited it.
fn trust_step(h: [[f64; 2]; 2], g: [f64; 2], radius: f64) -> ([f64; 2], bool) {
    let (a, b, d) = (h[0][0], 0.5 * (h[0][1] + h[1][0]), h[1][1]);
    let m = 0.5 * (a + d);
    let r = (0.25 * (a - d).powi(2) + b * b).sqrt();
    let l = [m + r, (m - r).max(0.0)];
    let v1 = if b.abs() > 1e-300 {
        let (ex, ey) = (l[0] - d, b);
        let n = ex.hypot(ey);
        [ex / n, ey / n]
    } else if a >= d {
        [1.0, 0.0]
    } else {
        [0.0, 1.0]
    };
    let v = [v1, [-v1[1], v1[0]]];
    let gp = [
        v[0][0] * g[0] + v[0][1] * g[1],
        v[1][0] * g[0] + v[1][1] * g[1],
    ];
    let coef = |mu: f64| -> [f64; 2] {
        let c = |k: usize| {
            if gp[k] == 0.0 {
                0.0
            } else {
                -gp[k] / (l[k] + mu)
            }
        };
        [c(0), c(1)]
    };
    let to_xy = |c: [f64; 2]| {
        [
            c[0] * v[0][0] + c[1] * v[1][0],
            c[0] * v[0][1] + c[1] * v[1][1],
        ]
    };
    let norm = |c: [f64; 2]| c[0].hypot(c[1]);
    if l[1] > 1e-12 * l[0] {
        let c = coef(0.0);
        if norm(c) <= radius {
            return (to_xy(c), false);
        }
    }
    // |d(mu)| falls from its value at 0 to at most radius at mu = |g| / radius.
    let (mut lo, mut hi) = (0.0, g[0].hypot(g[1]) / radius);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if norm(coef(mid)) > radius {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (to_xy(coef(hi)), true)
}

/// The decrease of the objective the Gauss-Newton model predicts for step `d`.
fn predicted(h: [[f64; 2]; 2], g: [f64; 2], d: [f64; 2]) -> f64 {
    -(2.0 * (g[0] * d[0] + g[1] * d[1])
        + d[0] * (h[0][0] * d[0] + h[0][1] * d[1])
        + d[1] * (h[1][0] * d[0] + h[1][1] * d[1]))
}

/// How the solver weights the bearings.
#[derive(Clone, Copy)]
enum Weighting {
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

fn robust_weights(p: &Problem<'_>, s: [f64; 2], loss: Loss, kappa: Option<f64>, w: &mut [f64]) {
    let r: Vec<f64> = (0..p.n()).map(|i| p.residual(i, s)).collect();
    let kappa = kappa.unwrap_or_else(|| lenth_kappa(&r, w)).min(1e12);
    for (wi, ri) in w.iter_mut().zip(&r) {
        *wi = loss.weight(kappa.sqrt() * 2.0 * (0.5 * ri).sin());
    }
}

/// The median of `|2 sin(r / 2)|` at `s`.
fn median_pseudo(p: &Problem<'_>, s: [f64; 2]) -> f64 {
    let mut a: Vec<f64> = (0..p.n())
        .map(|i| (2.0 * (0.5 * p.residual(i, s)).sin()).abs())
        .collect();
    let mid = a.len() / 2;
    let (_, m, _) = a.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

/// Kappa from the median absolute residual (1.4826 MAD estimates a Gaussian sigma).
fn mad_kappa(p: &Problem<'_>, s: [f64; 2]) -> f64 {
    let sigma = 1.4826 * median_pseudo(p, s);
    if sigma > 0.0 {
        (1.0 / (sigma * sigma)).min(1e12)
    } else {
        1e12
    }
}

/// One trust-region run from `start`.
fn descend(p: &Problem<'_>, start: [f64; 2], weighting: Weighting, max_it: usize) -> Run {
    let n = p.n();
    let mut w = vec![1.0; n];
    let mut s = start;
    let reach = MAX_REACH * p.spread;
    let mut radius = p.nearest(s).0.max(1e-3 * p.spread);
    let end = |s: [f64; 2], w: Vec<f64>, it: usize, t: Termination, station: Option<usize>| {
        let f = p.objective(&w, s);
        Run {
            s,
            f,
            weights: w,
            iterations: it,
            termination: t,
            station,
        }
    };
    for it in 1..=max_it {
        if let Weighting::Robust(loss, kappa, robust_start) = weighting {
            let kappa = match kappa {
                None if robust_start && it == 1 => Some(mad_kappa(p, s)),
                k => k,
            };
            robust_weights(p, s, loss, kappa, &mut w);
        }
        let (f, g, h) = p.linearise(&w, s);
        if !(f.is_finite() && g[0].is_finite() && g[1].is_finite()) {
            return end(s, w, it, Termination::NoDescent, None);
        }
        let (dn, k) = p.nearest(s);
        let tol = 1e-10 * dn + 1e-14 * p.spread;
        if dn <= 1e-9 * p.spread {
            return end(s, w, it, Termination::OnStation, Some(k));
        }
        if f == 0.0 || (g[0] == 0.0 && g[1] == 0.0) {
            return end(s, w, it, Termination::Converged, None);
        }
        // Never more than half way to the nearest station: the bearing from it turns as
        // 1/distance, and no linear model holds across it.
        let cap = 0.5 * dn;
        let (full, _) = trust_step(h, g, f64::INFINITY);
        // Converged when the full step is negligible, or when all it could gain is within
        // the objective's rounding (the step of a problem with residuals shrinks only
        // linearly, and a gain that rounding hides cannot be tested for: the residuals
        // carry the absolute rounding of the bearings, 1e-13 of f and more). A gain of
        // 1e-10 f is a move of about 1e-5 standard errors.
        if full[0].hypot(full[1]) <= tol || predicted(h, g, full) <= 1e-10 * f {
            let t = [s[0] + full[0], s[1] + full[1]];
            return end(t, w, it, Termination::Converged, None);
        }
        loop {
            let (d, limited) = trust_step(h, g, radius.min(cap));
            let len = d[0].hypot(d[1]);
            let pred = predicted(h, g, d);
            if pred.is_nan() || pred <= 0.0 || !len.is_finite() {
                return end(s, w, it, Termination::NoDescent, None);
            }
            let t = [s[0] + d[0], s[1] + d[1]];
            let ft = p.objective(&w, t);
            let rho = (f - ft) / pred;
            if rho > 1e-4 && ft.is_finite() {
                if rho > 0.75 && limited {
                    radius = (2.0 * len).max(radius);
                } else if rho < 0.25 {
                    radius = 0.25 * len;
                }
                s = t;
                if t[0].hypot(t[1]) > reach {
                    return end(s, w, it, Termination::Diverged, None);
                }
                if !limited && len <= tol {
                    return end(s, w, it, Termination::Converged, None);
                }
                break;
            }
            radius = 0.25 * len;
            if radius <= tol {
                return end(s, w, it, Termination::StepSmall, None);
            }
        }
    }
    end(s, w, max_it, Termination::MaxIterations, None)
}

/// The limit of the objective approaching station `k` along the best direction: the
/// bearings taken elsewhere as at the station, those taken at the station (within `tol`)
/// at their weighted mean direction.
fn station_limit(p: &Problem<'_>, w: &[f64], k: usize, tol: f64) -> (f64, usize) {
    let at = p.pts[k];
    let (mut f, mut ws, mut sx, mut cx, mut count) = (0.0, 0.0, 0.0, 0.0, 0);
    for i in 0..p.n() {
        let q = p.pts[i];
        if (q[0] - at[0]).hypot(q[1] - at[1]) <= tol {
            ws += w[i];
            sx += w[i] * p.obs[i].bearing.sin();
            cx += w[i] * p.obs[i].bearing.cos();
            count += 1;
        } else {
            f += w[i] * pseudo_sq(p.residual(i, at));
        }
    }
    (f + 2.0 * (ws - sx.hypot(cx)), count)
}

/// Up to `m` stations nearest to `s`, distinct in position, in order of distance.
fn nearest_stations(p: &Problem<'_>, s: [f64; 2], m: usize, tol: f64) -> Vec<usize> {
    let mut d: Vec<(f64, usize)> = p
        .pts
        .iter()
        .enumerate()
        .map(|(i, q)| ((s[0] - q[0]).hypot(s[1] - q[1]), i))
        .collect();
    // Enough candidates to find m distinct positions among repeated stations, in linear
    // time.
    let keep = (4 * m).min(d.len());
    if keep < d.len() {
        d.select_nth_unstable_by(keep, |a, b| a.0.total_cmp(&b.0));
        d.truncate(keep);
    }
    d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut out: Vec<usize> = Vec::new();
    for (_, i) in d {
        let q = p.pts[i];
        if out
            .iter()
            .all(|&j| (p.pts[j][0] - q[0]).hypot(p.pts[j][1] - q[1]) > tol)
        {
            out.push(i);
            if out.len() == m {
                break;
            }
        }
    }
    out
}

/// Locates the source of one group of bearings.
///
/// # Examples
///
/// ```
/// use senloc_core::angle::bearing;
/// use senloc_core::fix::{FixEstimator, FixOptions, StationBearing, fix};
/// // Four stations around an emitter at (300, 400), exact bearings.
/// let obs: Vec<StationBearing> = [(0.0, 0.0), (1000.0, 0.0), (0.0, 1000.0), (1000.0, 800.0)]
///     .iter()
///     .map(|&(x, y)| StationBearing { x, y, bearing: bearing(x, y, 300.0, 400.0) })
///     .collect();
/// let f = fix(&obs, &FixOptions::new(FixEstimator::Mle)).unwrap();
/// assert!((f.x - 300.0).abs() < 1e-6 && (f.y - 400.0).abs() < 1e-6);
/// ```
pub fn fix(obs: &[StationBearing], opts: &FixOptions) -> Result<Fix, FixError> {
    opts.validate()?;
    let n = obs.len();
    if n < 2 {
        return Err(FixError::TooFewBearings { n });
    }
    if obs
        .iter()
        .any(|o| !(o.x.is_finite() && o.y.is_finite() && o.bearing.is_finite()))
    {
        return Err(FixError::NotFinite);
    }
    let p = Problem::new(obs);
    if !p.spread.is_finite() {
        return Err(FixError::NotFinite);
    }
    if p.spread < 1e-6 {
        return Err(FixError::OneStation { n });
    }
    let colocated_tol = 1e-9 * p.spread;
    let weighting = |est: FixEstimator, robust_start: bool| match est.loss() {
        Some(l) => Weighting::Robust(l, opts.sigma.map(|s| 1.0 / (s * s)), robust_start),
        None => Weighting::Equal,
    };
    let mut starts_run = 0;
    // The objective and direction of the best run that ran away from the stations.
    let mut higher_away: Option<(f64, f64)> = None;
    let best: Run = match opts.estimator {
        FixEstimator::Lsq => {
            let s = p.lsq().ok_or(FixError::Parallel { n })?;
            Run {
                s,
                f: p.objective(&vec![1.0; n], s),
                weights: vec![1.0; n],
                iterations: 0,
                termination: Termination::ClosedForm,
                station: None,
            }
        }
        est => {
            let starts = p.starts();
            if starts.is_empty() {
                return Err(FixError::Parallel { n });
            }
            let runs: Vec<Run> = starts
                .iter()
                .map(|&s0| descend(&p, s0, Weighting::Equal, opts.max_iterations))
                .collect();
            let usable = |r: &&Run| r.termination != Termination::Diverged && r.f.is_finite();
            let pick = |pred: &dyn Fn(&Run) -> bool| {
                runs.iter()
                    .filter(usable)
                    .filter(|r| pred(r))
                    .min_by(|a, b| a.f.total_cmp(&b.f))
                    .cloned()
            };
            let ml = pick(&|_| true);
            let away = runs
                .iter()
                .filter(|r| r.termination == Termination::Diverged)
                .min_by(|a, b| a.f.total_cmp(&b.f));
            let toward = |r: &Run| r.s[0].atan2(r.s[1]).to_degrees().rem_euclid(360.0);
            higher_away = away.map(|a| (a.f, toward(a)));
            starts_run = starts.len();
            if est == FixEstimator::Mle {
                match ml {
                    Some(m) => m,
                    None => {
                        return Err(FixError::NoCrossing {
                            toward_deg: away.map_or(0.0, toward),
                        });
                    }
                }
            } else {
                // The M-estimators refine the best interior maximum likelihood fix. Where
                // the likelihood has none (a wild bearing sends it away), they start from
                // the start whose median residual is least, and scale their first step by
                // that median: Lenth's mean cosine would count the wild bearing in.
                let interior = pick(&|r| r.termination != Termination::OnStation).or(ml.clone());
                let (from, robust_start) = match &interior {
                    Some(r) => (r.s, false),
                    None => {
                        let best = starts
                            .iter()
                            .map(|&s0| (median_pseudo(&p, s0), s0))
                            .min_by(|a, b| a.0.total_cmp(&b.0))
                            .map_or(starts[0], |b| b.1);
                        (best, true)
                    }
                };
                higher_away = None;
                let mut r = descend(&p, from, weighting(est, robust_start), opts.max_iterations);
                r.iterations += ml.map_or(0, |m| m.iterations);
                r
            }
        }
    };
    if !(best.s[0].is_finite() && best.s[1].is_finite()) {
        return Err(FixError::NotFinite);
    }
    // A peak on a station: compare the best fix with the limits at the stations near it.
    let mut best_f = best.f;
    let mut on_station: Option<(usize, usize)> = None;
    if best.termination != Termination::ClosedForm {
        let mut cands = nearest_stations(&p, best.s, 8, colocated_tol);
        if let Some(k) = best.station {
            cands.insert(0, k);
        }
        let mut best_limit: Option<(f64, usize, usize)> = None;
        for k in cands {
            let (lim, count) = station_limit(&p, &best.weights, k, colocated_tol);
            if count < n && best_limit.is_none_or(|b| lim < b.0) {
                best_limit = Some((lim, k, count));
            }
        }
        if let Some((lim, k, count)) = best_limit {
            let at_station = best.termination == Termination::OnStation;
            if at_station || lim < best.f - 1e-12 * (1.0 + best.f) {
                on_station = Some((k, count));
                best_f = best_f.min(lim);
            }
        }
    }
    let higher_away = higher_away
        .filter(|&(f, _)| f < best_f - 1e-12 * (1.0 + best_f))
        .map(|(_, toward)| toward);
    let mut f = finish(&p, best, on_station, opts)?;
    f.starts = starts_run;
    if let Some(toward_deg) = higher_away {
        f.warnings.push(FixWarning::HigherAway { toward_deg });
    }
    Ok(f)
}

/// The fix's uncertainty, warnings and reliability.
fn finish(
    p: &Problem<'_>,
    run: Run,
    on_station: Option<(usize, usize)>,
    opts: &FixOptions,
) -> Result<Fix, FixError> {
    let n = p.n();
    let colocated_tol = 1e-9 * p.spread;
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
                if dof < MIN_SIGMA_DOF - 1e-9 {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::bearing;
    use approx::assert_abs_diff_eq;

    fn sb(x: f64, y: f64, b: f64) -> StationBearing {
        StationBearing { x, y, bearing: b }
    }

    fn toward(stations: &[(f64, f64)], src: (f64, f64)) -> Vec<StationBearing> {
        stations
            .iter()
            .map(|&(x, y)| sb(x, y, bearing(x, y, src.0, src.1)))
            .collect()
    }

    #[test]
    fn bessel_ratio_known_values() {
        // I1(1)/I0(1) = 0.565159104 / 1.266065878.
        assert_abs_diff_eq!(bessel_ratio(1.0), 0.565159104 / 1.266065878, epsilon = 1e-8);
        // I1(5)/I0(5) = 24.33564214 / 27.23987182.
        assert_abs_diff_eq!(bessel_ratio(5.0), 24.33564214 / 27.23987182, epsilon = 1e-8);
        // Both branches agree near the switch.
        let a = bessel_ratio(49.999_999);
        let b = bessel_ratio(50.0);
        assert_abs_diff_eq!(a, b, epsilon = 1e-8);
        assert_abs_diff_eq!(kappa_from_resultant(bessel_ratio(3.7)), 3.7, epsilon = 1e-8);
    }

    #[test]
    fn trust_step_is_newton_inside_and_on_the_boundary_outside() {
        let h = [[4.0, 1.0], [1.0, 2.0]];
        let g = [1.0, -2.0];
        let (d, lim) = trust_step(h, g, 10.0);
        assert!(!lim);
        // H d = -g.
        assert_abs_diff_eq!(4.0 * d[0] + d[1], -1.0, epsilon = 1e-12);
        assert_abs_diff_eq!(d[0] + 2.0 * d[1], 2.0, epsilon = 1e-12);
        let (d, lim) = trust_step(h, g, 0.1);
        assert!(lim);
        assert_abs_diff_eq!(d[0].hypot(d[1]), 0.1, epsilon = 1e-9);
        // Singular H: the step stays inside the region along the gradient's descent.
        let (d, lim) = trust_step([[1.0, 0.0], [0.0, 0.0]], [0.0, 1.0], 2.0);
        assert!(lim);
        assert_abs_diff_eq!(d[1], -2.0, epsilon = 1e-9);
    }

    #[test]
    fn exact_bearings_give_the_source_for_every_estimator() {
        let src = (350.0, -120.0);
        let stations = [(0.0, 0.0), (1000.0, 0.0), (500.0, 800.0), (-200.0, -900.0)];
        let obs = toward(&stations, src);
        for est in [
            FixEstimator::Lsq,
            FixEstimator::Mle,
            FixEstimator::Huber(1.5),
            FixEstimator::Andrews(1.5),
        ] {
            let f = fix(&obs, &FixOptions::new(est)).unwrap();
            assert_abs_diff_eq!(f.x, src.0, epsilon = 1e-6);
            assert_abs_diff_eq!(f.y, src.1, epsilon = 1e-6);
            assert!(f.converged, "{est:?}: {:?}", f.termination);
        }
    }

    #[test]
    fn one_station_or_diverging_bearings_give_no_fix() {
        let one = [sb(5.0, 5.0, 0.1), sb(5.0, 5.0, 0.7), sb(5.0, 5.0, 1.3)];
        let e = fix(&one, &FixOptions::default()).unwrap_err();
        assert!(e.to_string().contains("one station"), "{e}");
        // Bearings that meet behind the stations: 45 from (0,0), 225 from (100,0) and 135
        // from (50,50) never cross ahead of all three; no wild fix is returned.
        let d = std::f64::consts::PI / 4.0;
        let behind = [
            sb(0.0, 0.0, d),
            sb(100.0, 0.0, 5.0 * d),
            sb(50.0, 50.0, 3.0 * d),
        ];
        for est in [FixEstimator::Mle, FixEstimator::Andrews(1.5)] {
            if let Ok(f) = fix(&behind, &FixOptions::new(est)) {
                assert!(f.x.hypot(f.y) < 1e6, "{est:?}: {f:?}");
            }
        }
    }

    #[test]
    fn two_bearings_fix_exactly_and_are_unreliable_without_sigma() {
        let obs = [
            sb(0.0, 0.0, std::f64::consts::FRAC_PI_4),
            sb(100.0, 0.0, -std::f64::consts::FRAC_PI_4),
        ];
        let f = fix(&obs, &FixOptions::default()).unwrap();
        assert_abs_diff_eq!(f.x, 50.0, epsilon = 1e-9);
        assert_abs_diff_eq!(f.y, 50.0, epsilon = 1e-9);
        assert!(f.cov.is_none() && f.ellipse95().is_none());
        assert_eq!(
            f.unreliable,
            vec![Unreliable::NoDegreesOfFreedom { n_used: 2 }]
        );
        assert!(
            f.unreliable[0]
                .to_string()
                .starts_with("2 bearings fix 2 unknowns exactly: no uncertainty can be estimated")
        );
        // With the bearing error given the same two bearings carry a covariance.
        let opts = FixOptions {
            sigma: Some(1f64.to_radians()),
            ..FixOptions::default()
        };
        let f = fix(&obs, &opts).unwrap();
        assert!(f.is_reliable(), "{:?}", f.unreliable);
        assert_eq!(f.quantile95(), Some(CHI2_2_95));
        // Each line's perpendicular sd at 70.7 m is 70.7 * 1 degree; the lines cross at a
        // right angle, so both axes of the covariance are that.
        let e = f.ellipse95().unwrap();
        let sd = 50f64.hypot(50.0) * 1f64.to_radians();
        assert_abs_diff_eq!(e.semi_major, sd * CHI2_2_95.sqrt(), epsilon = 1e-9);
        assert_abs_diff_eq!(e.semi_minor, sd * CHI2_2_95.sqrt(), epsilon = 1e-9);
        let par = [sb(0.0, 0.0, 0.3), sb(100.0, 0.0, 0.3)];
        assert_eq!(
            fix(&par, &FixOptions::new(FixEstimator::Lsq)),
            Err(FixError::Parallel { n: 2 })
        );
        assert!(fix(&par, &FixOptions::default()).is_err());
    }

    #[test]
    fn three_bearings_leave_one_degree_of_freedom() {
        let obs = [
            sb(0.0, 0.0, 0.80),
            sb(100.0, 0.0, -0.76),
            sb(50.0, -80.0, 0.02),
        ];
        let f = fix(&obs, &FixOptions::default()).unwrap();
        assert_abs_diff_eq!(f.dof, 1.0, epsilon = 1e-12);
        assert!(matches!(
            f.unreliable[0],
            Unreliable::FewDegreesOfFreedom { n_used: 3, .. }
        ));
        assert!(
            f.unreliable[0]
                .to_string()
                .starts_with("3 bearings leave 1 degree of freedom"),
            "{}",
            f.unreliable[0]
        );
    }

    #[test]
    fn bad_options_are_refused() {
        for o in [
            FixOptions::new(FixEstimator::Huber(-1.0)),
            FixOptions::new(FixEstimator::Andrews(f64::NAN)),
            FixOptions {
                sigma: Some(0.0),
                ..FixOptions::default()
            },
        ] {
            assert!(matches!(o.validate(), Err(FixError::InvalidOption(_))));
        }
    }

    #[test]
    fn chi_square_quantiles() {
        // -2 ln 0.001 for 2 degrees of freedom; NIST's table (1.3.6.7.4) for 10 and 30:
        // 29.588, 59.703, to its 3 decimals (Wilson-Hilferty's form used before was 1% off).
        assert_abs_diff_eq!(chi2_999(2.0), -2.0 * 0.001f64.ln(), epsilon = 1e-12);
        assert_abs_diff_eq!(chi2_999(10.0), 29.588, epsilon = 5e-4);
        assert_abs_diff_eq!(chi2_999(30.0), 59.703, epsilon = 5e-4);
    }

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
