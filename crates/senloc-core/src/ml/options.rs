//! The options of the modern locator: what it assumes, and the levels of its tests.

use super::loss::Loss;
use crate::bias::BiasMode;
use crate::error::CoreError;

/// How a report's bearing noise depends on where the target was.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoiseModel {
    /// The same sigma for every report (scaled by its weight or given by its own sigma).
    Constant,
    /// Sigma grows as `sqrt(D + 1)`, D the 3-D distance (m) from the sensor to the target
    /// at emission: the report's own sensor model (eq. 35-37, signal to noise falling with
    /// range). The weights follow the current estimate, so they are refined with it.
    SqrtRange,
    /// Sigma grows as `1 / cos(elevation)`: an azimuth-only sensor measures the bearing of
    /// a source above it less well, as the horizontal part of the wave's direction shrinks
    /// (capped at 80 degrees of elevation).
    Elevation,
}

/// Options of the modern locator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MlOptions {
    pub bias: BiasMode,
    /// A prior on the bias (mean, standard deviation; radians), e.g. a compass reading.
    pub bias_prior: Option<(f64, f64)>,
    /// Speed of sound (m/s); `f64::INFINITY` for no propagation delay (radio).
    pub sound_speed: f64,
    pub loss: Loss,
    /// Width of the sensor's bearing bins (radians): the least-squares stage adds
    /// `width^2 / 12` to each report's variance where the reports carry their own sigma,
    /// and the answer is then refined by the binned reports' exact likelihood (see
    /// [`super::binned`]; not with a robust loss). The covariance stays least squares'
    /// with the bins as noise of variance `width^2 / 12`: where the bins dominate, the
    /// binned answer is usually closer than that says (the likelihood is flat inside the set of
    /// positions consistent with every bin, so its curvature would be no honest guide).
    pub bin_width: Option<f64>,
    pub noise: NoiseModel,
    /// The bearing noise (radians) of every report that gives none of its own, known
    /// instead of estimated from the residuals: the ellipse then uses the chi-square
    /// quantile.
    pub sigma: Option<f64>,
    /// The constant K1 of the report's eq. 35 (radians): with every report giving its SNR,
    /// each report's noise is `K1 / snr`, known instead of K1 being estimated like sigma.
    pub k1: Option<f64>,
    /// Estimate a constant clock offset (s) between the reports' clock and the track's,
    /// beside the position: identifiable only with legs in different directions or speeds
    /// (a warning says when the data barely tell it from the position).
    pub estimate_clock: bool,
    /// The wind (east, north; m/s) that carries the sound: the sound heard at
    /// reception time left the target at the emission time [`crate::propagation::emission_in_wind`]
    /// solves, and the sensor hears it from where the air has carried the wavefront.
    pub wind: [f64; 2],
    /// Estimate the wind, shared by the sensors of a field, from `wind` as the start: a
    /// field-level unknown, which a front end's pipeline estimates over all its sensors
    /// ([`super::wind_share`]); one sensor's fit takes `wind` as given.
    pub estimate_wind: bool,
    /// The sensor's height above the ground plane the track's z is measured from (m).
    pub sensor_height: f64,
    /// The GPS error of the target's track (m, standard deviation per axis), for tracks
    /// that give none of their own: a common offset over each pass, which does not average
    /// out, propagated into the covariance.
    pub track_sigma: Option<f64>,
    pub max_iter: usize,
    /// Run the diagnostics (mirror check, identifiability); off inside the diagnostics.
    pub diagnostics: bool,
    /// With the bias given, test it against the bearings: where the bias they imply
    /// differs from it at the 0.1% level ([`GIVEN_BIAS_LEVEL`]), the answer is the fit with
    /// the bias estimated, with a [`crate::warning::Warning::GivenBiasRejected`]. Off: the given bias is
    /// taken as exact whatever the bearings say.
    pub check_given_bias: bool,
}

/// Two-sided level of the test of a given bias against the bearings.
pub const GIVEN_BIAS_LEVEL: f64 = 1e-3;

/// Fewest residual degrees of freedom for the test of a given bias: below them the
/// estimated bias's own uncertainty is too rough to overrule anyone's compass.
pub const GIVEN_BIAS_MIN_DOF: usize = 10;

impl Default for MlOptions {
    fn default() -> Self {
        MlOptions {
            bias: BiasMode::Estimate,
            bias_prior: None,
            sound_speed: crate::sound::speed_of_sound(15.0),
            loss: Loss::L2,
            bin_width: None,
            noise: NoiseModel::Constant,
            sigma: None,
            k1: None,
            estimate_clock: false,
            wind: [0.0, 0.0],
            estimate_wind: false,
            sensor_height: 0.0,
            track_sigma: None,
            max_iter: 100,
            diagnostics: true,
            check_given_bias: true,
        }
    }
}

/// The largest sensor height (m) either way: a mast or a tower is tens of metres, a sensor
/// on a peak above the ground plane of the track a few thousand; beyond this it is a typo
/// or another unit.
pub const MAX_SENSOR_HEIGHT_M: f64 = 10_000.0;

/// Why a sensor height (m) is beyond sense, with the range, if it is: the one rule of the
/// options' check and of every front end's.
pub fn sensor_height_problem(h: f64) -> Option<String> {
    (!(h.is_finite() && h.abs() <= MAX_SENSOR_HEIGHT_M)).then(|| {
        format!(
            "a sensor height of {} m is beyond sense: expected -{} to {} m",
            crate::fmt::number(h),
            crate::fmt::number(MAX_SENSOR_HEIGHT_M),
            crate::fmt::number(MAX_SENSOR_HEIGHT_M)
        )
    })
}

impl MlOptions {
    /// Checks the options before any sensor is solved, so that a bad option is one error,
    /// not one per sensor.
    pub fn validate(&self) -> Result<(), CoreError> {
        if self.sound_speed.is_nan() || self.sound_speed <= 0.0 {
            return Err(CoreError::InvalidOption(format!(
                "speed of sound {} m/s must be positive",
                self.sound_speed
            )));
        }
        if let Some((m, sd)) = self.bias_prior {
            if !(sd > 0.0 && sd.is_finite() && m.is_finite()) {
                return Err(CoreError::InvalidOption(
                    "the bias prior needs a finite mean and a positive standard deviation".into(),
                ));
            }
        }
        if !(self.wind.iter().all(|w| w.is_finite() && w.abs() < 100.0)) {
            return Err(CoreError::InvalidOption(format!(
                "a wind of {}, {} m/s is beyond any the sound could be heard in",
                crate::fmt::number(self.wind[0]),
                crate::fmt::number(self.wind[1])
            )));
        }
        if let Some(m) = sensor_height_problem(self.sensor_height) {
            return Err(CoreError::InvalidOption(m));
        }
        if let Some(t) = self.track_sigma {
            if !(t.is_finite() && (0.0..=1e4).contains(&t)) {
                return Err(CoreError::InvalidOption(format!(
                    "a track error of {} m is beyond sense",
                    crate::fmt::number(t)
                )));
            }
        }
        if let Some(k) = self.k1 {
            if !(k > 0.0 && k.is_finite()) {
                return Err(CoreError::InvalidOption(format!(
                    "K1 {k} rad must be positive and finite"
                )));
            }
        }
        if let Some(s) = self.sigma {
            if !(s > 0.0 && s.is_finite()) {
                return Err(CoreError::InvalidOption(format!(
                    "bearing noise {s} rad must be positive and finite"
                )));
            }
        }
        if let Some(w) = self.bin_width {
            if !(w > 0.0 && w.is_finite()) {
                return Err(CoreError::InvalidOption(format!(
                    "bin width {w} rad must be positive and finite"
                )));
            }
        }
        Ok(())
    }
}
