//! What the modern locator returns: the estimate, its covariance and ellipse, each
//! report's residual, and how the solver stopped.

use crate::reliability::Unreliable;
use crate::warning::Warning;

/// Why Levenberg-Marquardt stopped. Apart from the fixer's [`crate::fix::Termination`],
/// which says why (its trust-region solver has stops this one cannot have).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// The last step was below a thousandth of the estimate's own standard deviation (or
    /// a tenth of a millimetre and a nanoradian).
    StepSmall,
    /// The last step lowered the cost by less than a part in 10^15.
    CostFlat,
    /// No damped step lowered the cost: a minimum of the cost, to the arithmetic's
    /// precision, where the gradient is negligible (`at_minimum`), or a stall.
    NoDescent { at_minimum: bool },
    /// The iteration limit came first.
    MaxIterations,
}

impl Termination {
    /// Whether the answer is a minimum of the cost.
    pub fn converged(self) -> bool {
        !matches!(
            self,
            Termination::MaxIterations | Termination::NoDescent { at_minimum: false }
        )
    }

    /// A stable short name, for the outputs.
    pub fn code(self) -> &'static str {
        match self {
            Termination::StepSmall => "step_small",
            Termination::CostFlat => "cost_flat",
            Termination::NoDescent { at_minimum: true } => "no_descent_at_minimum",
            Termination::NoDescent { at_minimum: false } => "no_descent",
            Termination::MaxIterations => "max_iterations",
        }
    }
}

/// One report's fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReportResidual {
    /// Index of the target pass in the sensor's data, and of the report within it.
    pub pass: usize,
    pub index: usize,
    pub time: f64,
    /// Reported minus model bearing (radians), wrapped.
    pub residual: f64,
    /// The robust weight the report ended with (1 under L2).
    pub weight: f64,
    pub outlier: bool,
}

/// What the modern locator found for one sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct MlSolution {
    pub x: f64,
    pub y: f64,
    /// Bias (radians, in (-pi, pi]): estimated, or the one given.
    pub bias: f64,
    pub bias_estimated: bool,
    /// Covariance of (x, y, bias) (m^2, m rad, rad^2); the bias row is zero when given.
    /// With a clock offset estimated, this is its marginal (the offset's uncertainty is
    /// in it).
    pub cov: [[f64; 3]; 3],
    /// The clock offset (s: the reports' clock minus the track's), where estimated.
    pub clock_offset: Option<f64>,
    /// Its standard deviation (s).
    pub sd_clock: Option<f64>,
    /// The clock offset's row of the covariance of (x, y, bias, clock) (m s, m s, rad s,
    /// s^2), where estimated: with `cov` the full 4x4 ([`MlSolution::covariance`]).
    pub cov_clock: Option<[f64; 4]>,
    /// Bearing noise (radians): estimated from the residuals, or the reports' own.
    pub sigma: f64,
    pub sigma_estimated: bool,
    /// Degrees of freedom of the residuals (reports less unknowns).
    pub dof: usize,
    pub rms_residual: f64,
    pub iterations: usize,
    /// Whether the fit reached a minimum of its cost ([`Termination::converged`]).
    pub converged: bool,
    /// How the last Levenberg-Marquardt run stopped.
    pub termination: Termination,
    pub residuals: Vec<ReportResidual>,
    pub warnings: Vec<Warning>,
    /// Why the answer cannot be trusted ([`crate::reliability`]); empty when it can.
    pub unreliable: Vec<Unreliable>,
    /// The closest horizontal range from the estimate to the target while it was heard
    /// (m, at the reports' emission times).
    pub closest_range_m: f64,
    /// Each report's emission time at the estimate (s), in the order of `residuals`.
    pub emission_times: Vec<f64>,
    pub n_reports: usize,
}

impl MlSolution {
    /// Whether the covariance means anything: not where the noise was estimated from a
    /// fit with no residual degrees of freedom (the fit is exact, the covariance zero).
    pub fn uncertainty_known(&self) -> bool {
        !(self.sigma_estimated && self.dof == 0)
    }

    /// The factor k^2 of the 95% ellipse `d^T C^-1 d <= k^2`: the chi-square quantile with
    /// the noise known, and `2 F(2, dof)` with it estimated from the residuals
    /// ([`crate::dist::ellipse95_k2`]).
    pub fn ellipse_k2(&self) -> f64 {
        ellipse_k2(self.sigma_estimated, self.dof)
    }

    /// The full covariance of the unknowns (x, y, bias[, clock]) in m, rad and s: `cov`,
    /// bordered by the clock's row where it was estimated. What a later step that carries
    /// the field's uncertainty (tracking, a consider covariance) needs; the bias row is
    /// zero where the bias was given.
    pub fn covariance(&self) -> Vec<Vec<f64>> {
        let mut m: Vec<Vec<f64>> = self.cov.iter().map(|r| r.to_vec()).collect();
        if let Some(c) = self.cov_clock {
            for (row, v) in m.iter_mut().zip(c) {
                row.push(v);
            }
            m.push(c.to_vec());
        }
        m
    }

    /// The 95% error ellipse of the position.
    pub fn ellipse95(&self) -> crate::uncertainty::Ellipse {
        crate::uncertainty::Ellipse::from_cov(
            [
                [self.cov[0][0], self.cov[0][1]],
                [self.cov[1][0], self.cov[1][1]],
            ],
            self.ellipse_k2(),
        )
    }
}

/// [`MlSolution::ellipse_k2`] for a noise estimated (or not) with `dof` degrees of freedom:
/// [`crate::dist::ellipse95_k2`]. With an estimated noise and no degrees of freedom the
/// covariance is zero ([`MlSolution::uncertainty_known`] is false), so any finite factor
/// draws the same point; the noise-given one keeps it finite.
pub(crate) fn ellipse_k2(sigma_estimated: bool, dof: usize) -> f64 {
    crate::dist::ellipse95_k2(sigma_estimated.then_some(dof as f64))
        .or(crate::dist::ellipse95_k2(None))
        .unwrap_or(f64::NAN)
}
