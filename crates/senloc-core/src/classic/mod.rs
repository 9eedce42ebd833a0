//! The 1975 Sensor Position Locator (NSWC/WOL/TR 76-8), implemented faithfully as the
//! baseline: triplet bias estimate, speed-of-sound corrections, weighted least squares.

mod spl;
mod triplet;

pub use spl::{BiasMode, ClassicOptions, ClassicSolution, TripletWeight, Update, locate_classic};
pub use triplet::triplet_bias;
