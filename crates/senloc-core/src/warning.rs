//! Warnings: what a user should know about a sensor's answer, and can act on. Both
//! locators give them, and the field gives one (a sensor far worse than its neighbours);
//! each says what is wrong and what would fix it. They stay typed until a front end
//! renders them, once, with its own words for the hints ([`HintText`], [`render`]): so
//! nothing downstream has to find a warning again by its text.

use std::fmt;

use crate::angle::span;
use crate::ml::inv_sym;

/// How much not knowing the bias may inflate the position's standard error before the
/// bearing span is called too small.
pub const SPAN_INFLATION_LIMIT: f64 = 2.5;

/// The closest approach, as a share of the median range, below which the track is said
/// to pass through the sensor.
pub const NEAR_TRACK_SHARE: f64 = 0.05;

/// What a user can do about a warning, typed: each front end names it in its own terms
/// (a flag of the command line, a setting of the station), so the model's messages name
/// none.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hint {
    /// Give a compass reading of the bias as a prior.
    BiasPrior,
    /// Look at each report's residual.
    Residuals,
    /// Keep the given bias whatever the bearings say.
    TrustBias,
    /// Give the bias.
    GiveBias,
    /// Fit with a robust loss (Huber or Andrews).
    RobustLoss,
    /// Give the bearing noise (sigma) instead of estimating it.
    GiveSigma,
    /// Give the clock offset, measured, instead of estimating it.
    GiveClock,
    /// Let the bearing noise be estimated from the residuals instead of giving it.
    EstimateSigma,
}

/// How a front end names what a user can do about a warning ([`Hint`]): the CLI by its
/// flags, the station by its settings. `None` adds nothing to the message.
pub type HintText = fn(Hint) -> Option<String>;

/// No words for any hint: the messages as the model gives them.
pub fn no_hints(_: Hint) -> Option<String> {
    None
}

/// A message a front end can render: its text, and what the user can do about it. The
/// warnings here and [`crate::reliability::Unreliable`]'s reasons both are.
pub trait Advice: fmt::Display {
    /// What the user can do, where a front end has words for it.
    fn advice(&self) -> Option<Hint>;
}

/// The one rendering of a message with its hint: the hint, where the front end has words
/// for it, in parentheses after the message.
pub fn render(message: &impl Advice, hints: HintText) -> String {
    match message.advice().and_then(hints) {
        Some(h) => format!("{message} ({h})"),
        None => message.to_string(),
    }
}

/// How many times the field's median rms residual a sensor's may be before it is said to
/// fit far worse than the others.
pub const RMS_ABOVE_MEDIAN: f64 = 5.0;

/// How many standard deviations a least-squares residual may reach before the bearing is
/// called wild: under Gaussian noise one report in 16,000 goes beyond 4.
pub const WILD_BEARING_SD: f64 = 4.0;

/// The classic locator's spread of triplet biases (eq. 9, degrees) above which it warns.
pub const BIAS_SPREAD_WARN_DEG: f64 = 10.0;

/// Something about a fit that a user should know and can act on.
#[derive(Debug, Clone, PartialEq)]
pub enum Warning {
    /// The bearings span too little angle to tell the bias from the position.
    SmallBearingSpan { span_deg: f64, inflation: f64 },
    /// The track passes through, or nearly through, the sensor.
    TrackNearSensor {
        distance_m: f64,
        typical_range_m: f64,
    },
    /// The negated bearings fit far better: the sensor is probably mirrored.
    Mirrored { rms_deg: f64, mirrored_rms_deg: f64 },
    /// Levenberg-Marquardt stopped before converging.
    NotConverged { iterations: usize },
    /// Reports the robust loss down-weighted below one half, where that moved the answer
    /// by more than its standard deviation from least squares'.
    Outliers { n: usize, of: usize, moved_sd: f64 },
    /// Emission times just beyond the track's ends (within the allowance): the track was
    /// extrapolated.
    ExtrapolatedTrack { n: usize },
    /// The bearings contradict the bias given: the answer has the bias estimated.
    GivenBiasRejected {
        given_deg: f64,
        estimated_deg: f64,
        sd_deg: f64,
        z: f64,
    },
    /// Under least squares, residuals beyond [`WILD_BEARING_SD`] standard deviations.
    WildBearings { n: usize, of: usize, worst_sd: f64 },
    /// The classic locator's triplet biases disagree (eq. 9's spread).
    BiasSpread { spread_deg: f64 },
    /// The clock offset is barely told from the position: one straight leg at one speed
    /// cannot say whether the sensor is further along the track or its clock is late.
    ClockConfounded { inflation: f64, sd_s: f64 },
    /// The clock offset cannot be told from the position at all (one straight leg at a
    /// constant speed): the sensor was solved with the offset given (`offset_s`).
    ClockNotIdentifiable { offset_s: f64 },
    /// The sensor's rms residual is far above the field's median ([`RMS_ABOVE_MEDIAN`]
    /// times): one sensor fitting far worse than its neighbours is a mirrored or misread
    /// sensor, reports of another target, or its clock off. The field gives it, not the
    /// sensor's own fit ([`worse_than_field`]).
    WorseThanField { rms_deg: f64, median_deg: f64 },
}

/// A [`Warning::WorseThanField`] where the rms residual `rms_deg` is more than
/// [`RMS_ABOVE_MEDIAN`] times the field's `median_deg`.
pub fn worse_than_field(rms_deg: f64, median_deg: f64) -> Option<Warning> {
    (rms_deg > RMS_ABOVE_MEDIAN * median_deg).then_some(Warning::WorseThanField {
        rms_deg,
        median_deg,
    })
}

impl Advice for Warning {
    fn advice(&self) -> Option<Hint> {
        self.hint()
    }
}

impl Advice for crate::reliability::Unreliable {
    fn advice(&self) -> Option<Hint> {
        self.hint()
    }
}

impl Warning {
    /// What the user can do, where a front end has words for it.
    pub fn hint(&self) -> Option<Hint> {
        match self {
            Warning::SmallBearingSpan { .. } => Some(Hint::BiasPrior),
            Warning::Outliers { .. } => Some(Hint::Residuals),
            Warning::GivenBiasRejected { .. } => Some(Hint::TrustBias),
            Warning::WildBearings { .. } => Some(Hint::RobustLoss),
            Warning::ClockConfounded { .. } | Warning::ClockNotIdentifiable { .. } => {
                Some(Hint::GiveClock)
            }
            _ => None,
        }
    }
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Warning::SmallBearingSpan {
                span_deg,
                inflation,
            } => write!(
                f,
                "the bearings span only {span_deg:.1} degrees, too little to separate the bias \
                 from the position: the unknown bias inflates the position uncertainty \
                 {inflation:.1}x; a second leg on the other side of the sensor fixes it, or a \
                 compass reading of the bias"
            ),
            Warning::TrackNearSensor {
                distance_m,
                typical_range_m,
            } => write!(
                f,
                "the track passes within {distance_m:.1} m of the sensor (typical range \
                 {typical_range_m:.0} m): bearings swing through 180 degrees there and the \
                 position along the track is poorly fixed; a pass offset to one side fixes it"
            ),
            Warning::Mirrored {
                rms_deg,
                mirrored_rms_deg,
            } => write!(
                f,
                "the negated bearings fit far better (rms {mirrored_rms_deg:.2} vs {rms_deg:.2} \
                 degrees): the sensor reports counter-clockwise (mirrored); negate its bearings"
            ),
            Warning::NotConverged { iterations } => write!(
                f,
                "the fit did not converge in {iterations} iterations; the answer is the last \
                 iterate and may be poor"
            ),
            Warning::Outliers { n, of, moved_sd } => write!(
                f,
                "{n} of {of} reports were down-weighted as outliers, which moved the answer \
                 {moved_sd:.1} standard deviations from least squares'"
            ),
            Warning::GivenBiasRejected {
                given_deg,
                estimated_deg,
                sd_deg,
                z,
            } => {
                // Enough decimals for two significant digits of the standard deviation.
                let d = (1.0 - sd_deg.log10().floor()).clamp(2.0, 8.0) as usize;
                write!(
                    f,
                    "the bearings put the bias at {estimated_deg:.d$} ± {sd_deg:.d$} degrees, \
                     {:.1} standard deviations from the {given_deg:.d$} given: the given bias \
                     is wrong (or the data are), so the bias was estimated; check the sensor's \
                     orientation, or keep the given bias whatever the bearings say",
                    z.abs()
                )
            }
            Warning::ExtrapolatedTrack { n } => write!(
                f,
                "{n} report(s) were emitted just beyond the track's ends; the track was \
                 extrapolated along its end segments there: give the track the fixes before \
                 and after the pass"
            ),
            Warning::WildBearings { n, of, worst_sd } => write!(
                f,
                "{n} of {of} bearings lie more than {WILD_BEARING_SD} standard deviations \
                 from the fit (the worst {worst_sd:.0}): wild bearings pull a least-squares \
                 answer; a robust loss resists them"
            ),
            Warning::ClockConfounded { inflation, sd_s } => write!(
                f,
                "the clock offset is barely told from the position (known only to ± {} s): \
                 not knowing it inflates the position uncertainty {inflation:.1}x; a second \
                 leg in another direction or at another speed separates them, or the offset \
                 measured and given",
                crate::fmt::rounded(*sd_s, 3)
            ),
            Warning::ClockNotIdentifiable { offset_s } => write!(
                f,
                "the clock offset cannot be told from the position on these passes (a \
                 straight leg at one speed: a late clock and a sensor further along the track \
                 give the same bearings), so it was not estimated but taken as {} s; a second \
                 leg in another direction or at another speed separates them",
                crate::fmt::number(*offset_s)
            ),
            Warning::WorseThanField {
                rms_deg,
                median_deg,
            } => write!(
                f,
                "the rms residual, {} degrees, is {:.0} times the field's median ({} degrees): \
                 this sensor fits far worse than the others; a mirrored or misread sensor, \
                 reports of another target, or its clock off?",
                crate::fmt::degrees(*rms_deg),
                rms_deg / median_deg,
                crate::fmt::degrees(*median_deg)
            ),
            Warning::BiasSpread { spread_deg } => write!(
                f,
                "the triplet biases spread {spread_deg:.1} degrees (eq. 9): the bearings do \
                 not agree on one bias, so the 1975 answer is poorly fixed; the modern method \
                 tells how poorly"
            ),
        }
    }
}

/// A [`Warning::SmallBearingSpan`] where the bias, unknown, inflates the position's
/// standard error more than [`SPAN_INFLATION_LIMIT`] times; `info` is the Fisher
/// information of (x, y, bias) and `thetas` gives the model bearings (asked for only
/// where the warning is given).
pub(crate) fn small_span_warning(
    info: &[[f64; 3]; 3],
    thetas: impl FnOnce() -> Vec<f64>,
) -> Option<Warning> {
    let (full, known) = (inv_sym(info, 3)?, inv_sym(info, 2)?);
    let inflation = ((full[0][0] + full[1][1]) / (known[0][0] + known[1][1])).sqrt();
    (inflation > SPAN_INFLATION_LIMIT).then(|| Warning::SmallBearingSpan {
        span_deg: span(&thetas()).to_degrees(),
        inflation,
    })
}

/// A [`Warning::TrackNearSensor`] where the closest range to the target, among `rhos`
/// (horizontal ranges at emission), is below [`NEAR_TRACK_SHARE`] of the median.
pub(crate) fn track_near_warning(
    rhos: impl IntoIterator<Item = f64, IntoIter: Clone>,
) -> Option<Warning> {
    let rhos = rhos.into_iter();
    let closest = rhos.clone().fold(f64::INFINITY, f64::min);
    // Nearly always the closest range is no small share of most ranges: where more than
    // half lie within closest / NEAR_TRACK_SHARE, so does the median, and there is no
    // warning; the median (a selection) is needed only otherwise.
    let (mut n, mut within) = (0usize, 0usize);
    let reach = 0.999 * closest / NEAR_TRACK_SHARE;
    for r in rhos.clone() {
        n += 1;
        within += usize::from(r <= reach);
    }
    if n == 0 || (closest.is_finite() && within > n / 2 + 1) {
        return None;
    }
    let mut v: Vec<f64> = rhos.collect();
    // The median by selection, not a sort.
    let h = v.len() / 2;
    let median = *v.select_nth_unstable_by(h, f64::total_cmp).1;
    (closest < NEAR_TRACK_SHARE * median).then_some(Warning::TrackNearSensor {
        distance_m: closest,
        typical_range_m: median,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The warning as defined: the closest range below NEAR_TRACK_SHARE of the (upper)
    /// median of a sorted copy.
    fn by_definition(rhos: &[f64]) -> Option<(f64, f64)> {
        let mut v = rhos.to_vec();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let (closest, median) = (v[0], v[v.len() / 2]);
        (closest < NEAR_TRACK_SHARE * median).then_some((closest, median))
    }

    #[test]
    fn track_near_warning_is_its_definition_with_or_without_the_median() {
        let median = 1000.0;
        let edge = NEAR_TRACK_SHARE * median;
        let mut cases: Vec<Vec<f64>> = vec![
            vec![],
            vec![5.0],
            vec![0.0, 0.0, 0.0],
            vec![0.0, 10.0, 20.0],
            vec![40.0, 2000.0],
        ];
        // A pass's ranges (a dip to the closest), the closest at, just under and just over
        // the edge, and well on either side of it.
        for closest in [1.0, edge * 0.999_999, edge, edge * 1.000_001, 300.0, 999.0] {
            for n in [3usize, 4, 60, 61] {
                let v: Vec<f64> = (0..n)
                    .map(|i| {
                        let u = (i as f64 / (n - 1) as f64 - 0.5).abs() * 2.0;
                        closest + (2.0 * median - 2.0 * closest) * u
                    })
                    .collect();
                cases.push(v);
            }
            let mut half = vec![closest; 31];
            half.extend(std::iter::repeat_n(median, 30));
            cases.push(half);
        }
        for v in &cases {
            let got = track_near_warning(v.iter().copied()).map(|w| match w {
                Warning::TrackNearSensor {
                    distance_m,
                    typical_range_m,
                } => (distance_m, typical_range_m),
                other => panic!("{other:?}"),
            });
            assert_eq!(got, by_definition(v), "{v:?}");
        }
    }
}
