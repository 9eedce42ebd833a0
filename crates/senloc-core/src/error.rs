//! Errors of the model and the estimators, phrased for the person who has to fix the data.

use thiserror::Error;

/// Why a geometry cannot give an answer.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Degeneracy {
    /// Fewer reports than the unknowns need.
    #[error("{have} usable reports, at least {need} are needed ({why})")]
    TooFewReports {
        have: usize,
        need: usize,
        why: String,
    },
    /// Every bearing is the same, so every bearing line is parallel.
    #[error(
        "the bearings do not move: all {n} reports lie within {span_deg:.4} degrees, so the \
         bearing lines are parallel; a pass closer to the sensor, or one across its field, fixes it"
    )]
    BearingsDoNotMove { n: usize, span_deg: f64 },
    /// The target stood still while it was heard.
    #[error(
        "the target never moved while this sensor heard it (all report positions within \
         {extent_m:.3} m): every bearing line passes through one point; drive the target past \
         the sensor"
    )]
    TargetNeverMoves { extent_m: f64 },
    /// The normal equations are singular: the lines do not cross.
    #[error(
        "the bearing lines are (nearly) parallel and fix no point (condition {cond:.3e}); \
         reports from a wider stretch of track, or a second leg at an angle, fix it"
    )]
    ParallelLines { cond: f64 },
    /// The reports' weights (or own sigmas) span more than floating point can weigh
    /// together.
    #[error(
        "the reports' weights (or their own sigmas) span a ratio of {ratio:.1e}, beyond what \
         can be weighed together: one report would drown all others; check the weight and \
         sigma columns"
    )]
    WeightsOutOfRange { ratio: f64 },
    /// The information of the fit is singular at the answer: some unknown is not fixed.
    #[error(
        "the reports carry no information on the position (or the bias) at the answer: the \
         bearing lines are parallel there, or the weights leave too few reports that count; \
         reports from a wider stretch of track fix it"
    )]
    SingularInformation,
    /// No triplet gave a bias value.
    #[error(
        "no usable triplet for the bias: {why}; give the bias, or pass the sensor with more \
         reports spread along the track"
    )]
    NoBiasTriplet { why: String },
}

/// Errors of senloc-core.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CoreError {
    #[error("degenerate geometry: {0}")]
    Degenerate(#[from] Degeneracy),
    #[error("track: {0}")]
    Track(String),
    #[error(
        "report at t = {} s: the sound would have left the target at t = {} s, before the \
         track's first sample at {} s; extend the track backwards",
        crate::fmt::seconds(*t_rx),
        crate::fmt::seconds(*tau),
        crate::fmt::seconds(*start)
    )]
    EmissionBeforeTrack { t_rx: f64, tau: f64, start: f64 },
    #[error(
        "report at t = {} s lies outside the track's time span [{}, {}] s",
        crate::fmt::seconds(*t),
        crate::fmt::seconds(*start),
        crate::fmt::seconds(*end)
    )]
    OutsideTrack { t: f64, start: f64, end: f64 },
    #[error(
        "the target moves at {speed:.1} m/s, not slower than sound ({c:.1} m/s): the emission \
         time is not unique"
    )]
    Supersonic { speed: f64, c: f64 },
    #[error(
        "the track moves at {speed:.1} m/s between t = {} s and t = {} s, not slower than \
         sound ({c:.1} m/s): a glitch in the track's fixes there? (the emission time is not \
         unique)",
        crate::fmt::seconds(*from),
        crate::fmt::seconds(*to)
    )]
    SupersonicSegment {
        speed: f64,
        c: f64,
        from: f64,
        to: f64,
    },
    #[error("invalid option: {0}")]
    InvalidOption(String),
}
