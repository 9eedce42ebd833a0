//! The measurement model and the estimators of senloc, free of I/O and randomness.
//!
//! Conventions, used everywhere in senloc:
//! - local frame: x east, y north, z up, metres; sensors lie at z = 0 unless stated;
//! - bearings are compass azimuths, clockwise from north; radians inside this crate,
//!   degrees at every user-facing interface;
//! - a sensor *reports* `alpha = true_bearing + bias + noise` (the 1975 report's
//!   "rotational bias", ALROT);
//! - a target course is a compass angle: velocity = speed * (sin course, cos course);
//! - time is in seconds in one epoch per data set.

// A library prints nothing: its callers decide what reaches the terminal.
#![warn(clippy::print_stdout, clippy::print_stderr)]
// Index loops over 2x2 and 3x3 matrices read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod angle;
pub mod bias;
pub mod bound;
pub mod calibrate;
pub mod classic;
pub mod dist;
pub mod error;
pub mod fix;
pub mod fmt;
pub mod ml;
pub mod normal;
pub mod propagation;
pub mod reliability;
pub mod report;
pub mod screen;
pub mod sound;
pub mod track;
pub mod tracking;
pub mod uncertainty;
pub mod warning;

pub use bias::BiasMode;
pub use error::{CoreError, Degeneracy};
pub use report::{Observation, SensorData, TargetPass};
pub use track::{Leg, SampledTrack, Track, TrackSample, Trajectory, Uncovered};
