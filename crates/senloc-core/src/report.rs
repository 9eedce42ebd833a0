//! Sensor reports, and one sensor's reports grouped by the target they heard.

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
}

impl Observation {
    /// A report with unit weight and no sigma of its own.
    pub fn new(time: f64, bearing: f64) -> Self {
        Observation {
            time,
            bearing,
            weight: 1.0,
            sigma: None,
        }
    }
}

/// The reports one sensor made of one target, with that target's track.
#[derive(Debug, Clone)]
pub struct TargetPass<'a> {
    /// The target's name, for messages.
    pub target: &'a str,
    pub track: &'a Track,
    /// Reports in increasing time order.
    pub reports: Vec<Observation>,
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
