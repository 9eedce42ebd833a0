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
//! support an uncertainty: the error estimated from fewer than [`MIN_NOISE_DOF`] degrees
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
//!
//! Read in this order, a stage a file:
//! - `options`: the bearings ([`StationBearing`]), the estimator and what the solver
//!   assumes ([`FixOptions`]);
//! - `problem`: a group's bearings about a local origin, their residuals, the objective and
//!   its Gauss-Newton model;
//! - `start`: the least-squares intersection (closed form) and the crossings of pairs of
//!   bearing rays the maximum likelihood starts from;
//! - `trust` and `weights`: one trust-region run, stopping with a [`Termination`], with
//!   the M-estimators' reweighting;
//! - `station`: whether the likelihood peaks on a station instead;
//! - `kappa`, `assess` and `unreliable`: the von Mises concentration, the covariance, the
//!   warnings and the reasons a fix is [`Unreliable`];
//! - `solution`: the [`Fix`], its [`FixWarning`]s and [`FixError`]s.

mod assess;
mod kappa;
mod options;
mod problem;
mod solution;
mod start;
mod station;
mod trust;
mod unreliable;
mod weights;

pub use crate::dist::CHI2_2_95;
pub use crate::reliability::{MIN_NOISE_DOF, chi2_999};
pub use assess::poisson_upper_point;
pub use kappa::{bessel_ratio, kappa_from_resultant};
pub use options::{FixEstimator, FixOptions, StationBearing};
pub use solution::{Fix, FixError, FixWarning, Termination, fmt_length};
pub use unreliable::Unreliable;

use problem::Problem;
use trust::{Run, descend};
use weights::{Weighting, median_pseudo};

/// A fix farther than this many times the stations' spread from them is no crossing.
// Here, not in `options`, so that the README's limits name it `fix::MAX_REACH`.
pub const MAX_REACH: f64 = 1e4;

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
    let p = problem_of(obs, opts)?;
    let found = search(&p, opts)?;
    let best = found.best;
    if !(best.s[0].is_finite() && best.s[1].is_finite()) {
        return Err(FixError::NotFinite);
    }
    let (on_station, best_f) = station::peak_on_station(&p, &best);
    let higher_away = found
        .higher_away
        .filter(|&(f, _)| f < best_f - 1e-12 * (1.0 + best_f))
        .map(|(_, toward)| toward);
    let mut f = assess::finish(&p, best, on_station, opts)?;
    f.starts = found.starts;
    if let Some(toward_deg) = higher_away {
        f.warnings.push(FixWarning::HigherAway { toward_deg });
    }
    Ok(f)
}

/// The options and the bearings checked, moved to their local origin.
fn problem_of<'a>(obs: &'a [StationBearing], opts: &FixOptions) -> Result<Problem<'a>, FixError> {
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
    Ok(p)
}

/// What the search of the objective found.
struct Search {
    /// The run that gives the fix (before the check for a peak on a station).
    best: Run,
    /// Solver runs started; 0 for the closed form.
    starts: usize,
    /// The objective and compass direction (degrees) of the best run that ran away from
    /// the stations, where the maximum likelihood is the answer.
    higher_away: Option<(f64, f64)>,
}

/// The estimator's run: the closed form, the best of the maximum likelihood's starts, or
/// an M-estimator refining it.
fn search(p: &Problem<'_>, opts: &FixOptions) -> Result<Search, FixError> {
    let n = p.n();
    if opts.estimator == FixEstimator::Lsq {
        let s = p.lsq().ok_or(FixError::Parallel { n })?;
        let best = Run {
            s,
            f: p.objective(&vec![1.0; n], s),
            weights: vec![1.0; n],
            iterations: 0,
            termination: Termination::ClosedForm,
            station: None,
        };
        return Ok(Search {
            best,
            starts: 0,
            higher_away: None,
        });
    }
    let starts = p.starts();
    if starts.is_empty() {
        return Err(FixError::Parallel { n });
    }
    let runs: Vec<Run> = starts
        .iter()
        .map(|&s0| descend(p, s0, Weighting::Equal, opts.max_iterations))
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
    let Some(loss) = opts.estimator.loss() else {
        // The maximum likelihood: the highest interior peak.
        return match ml {
            Some(best) => Ok(Search {
                best,
                starts: starts.len(),
                higher_away: away.map(|a| (a.f, toward(a))),
            }),
            None => Err(FixError::NoCrossing {
                toward_deg: away.map_or(0.0, toward),
            }),
        };
    };
    // The M-estimators refine the best interior maximum likelihood fix. Where the
    // likelihood has none (a wild bearing sends it away), they start from the start whose
    // median residual is least, and scale their first step by that median: Lenth's mean
    // cosine would count the wild bearing in.
    let interior = pick(&|r| r.termination != Termination::OnStation).or(ml.clone());
    let (from, robust_start) = match &interior {
        Some(r) => (r.s, false),
        None => {
            let best = starts
                .iter()
                .map(|&s0| (median_pseudo(p, s0), s0))
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .map_or(starts[0], |b| b.1);
            (best, true)
        }
    };
    let weighting = Weighting::Robust(loss, opts.sigma.map(|s| 1.0 / (s * s)), robust_start);
    let mut best = descend(p, from, weighting, opts.max_iterations);
    best.iterations += ml.map_or(0, |m| m.iterations);
    Ok(Search {
        best,
        starts: starts.len(),
        higher_away: None,
    })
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
}
