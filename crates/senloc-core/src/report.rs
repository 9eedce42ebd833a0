//! Sensor reports, and one sensor's reports grouped by the target they heard.

use std::borrow::Cow;

use crate::angle::{span, wrap_pi};
use crate::error::Degeneracy;
use crate::track::Track;

/// One bearing report of a sensor, as the sensor gave it.
///
/// Its own sigma and signal-to-noise ratio, which most sensors never give, are kept as one
/// `f64` each, "none" a NaN of its own payload ([`Observation::sigma`] and
/// [`Observation::snr`] give them as options): 40 bytes a report rather than the 56 two
/// `Option<f64>` take, and a field of 10^8 reports is held in 1.6 GB less.
#[derive(Clone, Copy)]
pub struct Observation {
    /// Reception time (s): when the sound reached the sensor.
    pub time: f64,
    /// Reported bearing (radians, compass), the sensor's own north: true bearing + bias.
    pub bearing: f64,
    /// Weight (the report's W); 1 when the sensor gives none.
    pub weight: f64,
    /// The report's own bearing noise (radians), or [`NONE_BITS`]'s NaN.
    sigma: f64,
    /// The sensor's signal-to-noise ratio for this report, or [`NONE_BITS`]'s NaN.
    snr: f64,
}

/// The bits of a value not given: a quiet NaN whose payload no arithmetic makes (a NaN
/// given as a value is kept as the processor's own NaN, so it stays a NaN given).
const NONE_BITS: u64 = 0x7ff8_5e1c_0000_0001;

/// An optional value as an [`Observation`] keeps it.
fn packed(v: Option<f64>) -> f64 {
    match v {
        None => f64::from_bits(NONE_BITS),
        Some(x) if x.to_bits() == NONE_BITS => f64::NAN,
        Some(x) => x,
    }
}

/// The optional value an [`Observation`] keeps as `v`.
fn unpacked(v: f64) -> Option<f64> {
    (v.to_bits() != NONE_BITS).then_some(v)
}

impl Observation {
    /// A report with unit weight and no sigma of its own.
    pub fn new(time: f64, bearing: f64) -> Self {
        Observation {
            time,
            bearing,
            weight: 1.0,
            sigma: packed(None),
            snr: packed(None),
        }
    }

    /// A report with every value it can carry.
    pub fn from_parts(
        time: f64,
        bearing: f64,
        weight: f64,
        sigma: Option<f64>,
        snr: Option<f64>,
    ) -> Self {
        Observation {
            time,
            bearing,
            weight,
            sigma: packed(sigma),
            snr: packed(snr),
        }
    }

    /// The report's own bearing noise (radians), where the sensor gives one.
    pub fn sigma(&self) -> Option<f64> {
        unpacked(self.sigma)
    }

    /// The sensor's signal-to-noise ratio for this report, where it gives one: the
    /// report's noise is `K1 / snr` (the 1975 report's eq. 35), K1 estimated like sigma.
    pub fn snr(&self) -> Option<f64> {
        unpacked(self.snr)
    }

    /// The report with its weight set.
    pub fn with_weight(mut self, weight: f64) -> Self {
        self.weight = weight;
        self
    }

    /// The report with its own sigma set (`None`: none).
    pub fn with_sigma(mut self, sigma: Option<f64>) -> Self {
        self.sigma = packed(sigma);
        self
    }

    /// The report with its signal-to-noise ratio set (`None`: none).
    pub fn with_snr(mut self, snr: Option<f64>) -> Self {
        self.snr = packed(snr);
        self
    }

    /// The report with its bearing set.
    pub fn with_bearing(mut self, bearing: f64) -> Self {
        self.bearing = bearing;
        self
    }
}

impl PartialEq for Observation {
    /// Equal values (a NaN equal to nothing), sigma and SNR compared as the options they
    /// are.
    fn eq(&self, other: &Self) -> bool {
        self.time == other.time
            && self.bearing == other.bearing
            && self.weight == other.weight
            && self.sigma() == other.sigma()
            && self.snr() == other.snr()
    }
}

impl std::fmt::Debug for Observation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Observation")
            .field("time", &self.time)
            .field("bearing", &self.bearing)
            .field("weight", &self.weight)
            .field("sigma", &self.sigma())
            .field("snr", &self.snr())
            .finish()
    }
}

/// The reports one sensor made of one target, with that target's track.
#[derive(Debug, Clone)]
pub struct TargetPass<'a> {
    /// The target's name, for messages.
    pub target: &'a str,
    pub track: &'a Track,
    /// Reports in increasing time order: borrowed from a data set, or owned where they
    /// were made for the pass (a subset, a test).
    pub reports: Cow<'a, [Observation]>,
}

/// All the reports of one sensor, by target.
#[derive(Debug, Clone)]
pub struct SensorData<'a> {
    pub sensor: &'a str,
    pub passes: Vec<TargetPass<'a>>,
}

impl SensorData<'_> {
    /// Number of reports over every target.
    pub fn n_reports(&self) -> usize {
        self.passes.iter().map(|p| p.reports.len()).sum()
    }
}

/// Rejects data that cannot fix a sensor, before any estimator's arithmetic can hide it:
/// fewer reports than the unknowns (the position's two, and each of `extra`, named as a
/// message says them: "the bias", "the clock offset"), bearings that never move, a target
/// that never moved. `points` are the target positions at the reports and `bearings` the
/// reported bearings, in the same order.
pub fn check_geometry(
    points: &[[f64; 2]],
    bearings: &[f64],
    extra: &[&str],
) -> Result<(), Degeneracy> {
    let unknowns = 2 + extra.len();
    if points.len() < unknowns {
        return Err(Degeneracy::TooFewReports {
            have: points.len(),
            need: unknowns,
            why: match extra {
                [] => "two bearing lines fix a point".into(),
                _ => {
                    let mut names = vec!["x", "y"];
                    names.extend_from_slice(extra);
                    let last = names.pop().unwrap_or_default();
                    format!("{} and {last}: {unknowns} unknowns", names.join(", "))
                }
            },
        });
    }
    // The span is at least any bearing's angle from the first: where one stands clear of
    // it, the span (a sort) is not needed to tell that the bearings move.
    let moves = bearings
        .iter()
        .any(|&a| wrap_pi(a - bearings[0]).abs() > 1e-9);
    let sp = if moves { 1.0 } else { span(bearings) };
    if sp < 1e-12 {
        return Err(Degeneracy::BearingsDoNotMove {
            n: bearings.len(),
            span_deg: sp.to_degrees(),
        });
    }
    let [x0, y0] = points[0];
    // Likewise the extent: compared squared, its root taken only near the threshold.
    let far = points
        .iter()
        .any(|p| (p[0] - x0).powi(2) + (p[1] - y0).powi(2) > 4e-6);
    let extent = if far {
        1.0
    } else {
        points
            .iter()
            .map(|p| (p[0] - x0).hypot(p[1] - y0))
            .fold(0.0, f64::max)
    };
    if extent < 1e-3 {
        return Err(Degeneracy::TargetNeverMoves { extent_m: extent });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_report_keeps_its_optional_values_as_given() {
        assert_eq!(std::mem::size_of::<Observation>(), 40);
        let o = Observation::new(1.0, 0.5);
        assert_eq!((o.sigma(), o.snr(), o.weight), (None, None, 1.0));
        let o = Observation::from_parts(2.0, 0.25, 3.0, Some(0.01), Some(12.5));
        assert_eq!((o.time, o.bearing, o.weight), (2.0, 0.25, 3.0));
        assert_eq!((o.sigma(), o.snr()), (Some(0.01), Some(12.5)));
        assert_eq!(o.with_sigma(None).sigma(), None);
        assert_eq!(o.with_snr(None).snr(), None);
        assert_eq!(o.with_sigma(None).snr(), Some(12.5));
        // Every value an option can hold comes back, the extremes and a NaN given (which
        // the checks then refuse) included; the bits of "none" given as a value come
        // back a NaN, never as none.
        for v in [0.0, -0.0, f64::MIN_POSITIVE, f64::MAX, f64::INFINITY, -1.0] {
            assert_eq!(
                Observation::new(0.0, 0.0).with_sigma(Some(v)).sigma(),
                Some(v)
            );
            assert_eq!(Observation::new(0.0, 0.0).with_snr(Some(v)).snr(), Some(v));
        }
        assert!(
            Observation::new(0.0, 0.0)
                .with_sigma(Some(f64::NAN))
                .sigma()
                .is_some_and(f64::is_nan)
        );
        let none = f64::from_bits(NONE_BITS);
        assert!(
            Observation::new(0.0, 0.0)
                .with_snr(Some(none))
                .snr()
                .is_some_and(f64::is_nan)
        );
        // Equality as the options' (a NaN equal to nothing), the debug text as theirs.
        assert_eq!(Observation::new(1.0, 2.0), Observation::new(1.0, 2.0));
        assert_ne!(
            Observation::new(1.0, 2.0),
            Observation::new(1.0, 2.0).with_sigma(Some(0.1))
        );
        let nan = Observation::new(1.0, 2.0).with_sigma(Some(f64::NAN));
        assert_ne!(nan, nan);
        assert!(format!("{:?}", Observation::new(1.0, 2.0)).contains("sigma: None"));
    }

    #[test]
    fn too_few_reports_counts_the_unknowns_estimated() {
        let points = [[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]];
        let bearings = [0.1, 0.2, 0.3];
        let e = check_geometry(&points, &bearings, &["the bias", "the clock offset"]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "3 usable reports, at least 4 are needed (x, y, the bias and the clock offset: 4 \
             unknowns)"
        );
        let e = check_geometry(&points[..2], &bearings[..2], &["the clock offset"]).unwrap_err();
        assert!(
            e.to_string()
                .contains("at least 3 are needed (x, y and the clock offset: 3 unknowns)"),
            "{e}"
        );
        let e = check_geometry(&points[..1], &bearings[..1], &[]).unwrap_err();
        assert!(
            e.to_string()
                .contains("at least 2 are needed (two bearing lines fix a point)"),
            "{e}"
        );
        assert!(check_geometry(&points, &bearings, &["the bias"]).is_ok());
    }
}
