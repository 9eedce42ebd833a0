//! Sensor reports, and one sensor's reports grouped by the target they heard.

use std::borrow::Cow;

use crate::angle::{span, wrap_pi};
use crate::error::Degeneracy;
use crate::track::Track;

/// One bearing report of a sensor, as the sensor gave it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Reception time (s): when the sound reached the sensor.
    pub time: f64,
    /// Reported bearing (radians, compass), the sensor's own north: true bearing + bias.
    pub bearing: f64,
    /// Weight (the report's W); 1 when the sensor gives none.
    pub weight: f64,
    /// The report's own bearing noise (radians), where the sensor gives one.
    pub sigma: Option<f64>,
    /// The sensor's signal-to-noise ratio for this report, where it gives one: the
    /// report's noise is `K1 / snr` (the 1975 report's eq. 35), K1 estimated like sigma.
    pub snr: Option<f64>,
}

impl Observation {
    /// A report with unit weight and no sigma of its own.
    pub fn new(time: f64, bearing: f64) -> Self {
        Observation {
            time,
            bearing,
            weight: 1.0,
            sigma: None,
            snr: None,
        }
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
