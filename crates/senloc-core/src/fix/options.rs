//! What a fix starts from: the bearings taken at stations, which of Lenth's estimators,
//! and what the solver assumes, checked once before any group is solved.

use super::FixError;
use crate::ml::Loss;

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

    pub(super) fn loss(&self) -> Option<Loss> {
        match *self {
            FixEstimator::Huber(c) => Some(Loss::Huber(c)),
            FixEstimator::Andrews(c) => Some(Loss::Andrews(c)),
            _ => None,
        }
    }
}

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
