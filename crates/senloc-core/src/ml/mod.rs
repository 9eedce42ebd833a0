//! The modern locator: maximum likelihood of (x, y, bias) with the exact propagation delay
//! inside the model, robust losses, calibrated covariance and actionable diagnostics.

pub mod binned;
mod linalg;
mod loss;
mod model;
mod solve;
mod start;

pub(crate) use linalg::inv_sym;
pub use loss::Loss;
pub use model::{Prediction, predict};
pub use solve::{
    GIVEN_BIAS_LEVEL, GIVEN_BIAS_MIN_DOF, MlOptions, MlSolution, NoiseModel, ReportResidual,
    Warning, locate_ml,
};
pub use start::closed_form_start;
