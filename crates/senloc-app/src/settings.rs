//! What the user asked the locator to assume, as typed options.

use senloc_core::BiasMode;
use senloc_core::classic::ClassicOptions;
use senloc_core::ml::{MlOptions, NoiseModel};
use senloc_io::{LoadOptions, RunMeta};

/// Which locator solves the sensors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// The 1975 Sensor Position Locator.
    Classic,
    /// Maximum likelihood with the exact propagation delay, covariance and diagnostics.
    Ml,
}

impl Method {
    /// The name the outputs give the method (`method` in the results).
    pub fn name(self) -> &'static str {
        match self {
            Method::Classic => "classic",
            Method::Ml => "ml",
        }
    }
}

/// The locator and its options.
#[derive(Debug, Clone, Copy)]
pub struct LocateSettings {
    pub method: Method,
    pub classic: ClassicOptions,
    pub ml: MlOptions,
    /// The air temperature (C) the speed of sound came from, when it was given so: for
    /// the record of the run only.
    pub temperature_c: Option<f64>,
}

impl LocateSettings {
    /// Checks the chosen method's options once, before any sensor is solved.
    pub fn validate(&self) -> Result<(), senloc_core::CoreError> {
        match self.method {
            Method::Classic => self.classic.validate(),
            Method::Ml => self.ml.validate(),
        }
    }

    /// The speed of sound the chosen method assumes (m/s; infinite for none).
    pub fn sound_speed(&self) -> f64 {
        match self.method {
            Method::Classic => self.classic.sound_speed,
            Method::Ml => self.ml.sound_speed,
        }
    }
}

impl LocateSettings {
    /// The record of the run the outputs carry: senloc's version, the method and every
    /// option that changes the answer.
    pub fn run_meta(&self, load: &LoadOptions) -> RunMeta {
        let c = self.sound_speed();
        let bias = match self.method {
            Method::Classic => self.classic.bias,
            Method::Ml => self.ml.bias,
        };
        let ml = self.method == Method::Ml;
        RunMeta {
            senloc_version: env!("CARGO_PKG_VERSION").to_string(),
            method: self.method.name().to_string(),
            sound_speed_m_s: c.is_finite().then_some(c),
            temperature_c: self.temperature_c,
            bias: match bias {
                BiasMode::Estimate => "estimate".to_string(),
                BiasMode::Given(b) => b.to_degrees().to_string(),
            },
            bias_prior_deg: self
                .ml
                .bias_prior
                .filter(|_| ml)
                .map(|(m, sd)| [m.to_degrees(), sd.to_degrees()]),
            trust_bias: ml && matches!(bias, BiasMode::Given(_)) && !self.ml.check_given_bias,
            loss: ml.then(|| self.ml.loss.name().to_string()),
            bins: self
                .ml
                .bin_width
                .filter(|_| ml)
                .map(|w| (std::f64::consts::TAU / w).round() as u32),
            sigma_deg: self.ml.sigma.filter(|_| ml).map(f64::to_degrees),
            wind_m_s: (ml && (self.ml.wind != [0.0, 0.0] || self.ml.estimate_wind))
                .then_some(self.ml.wind),
            estimate_wind: ml && self.ml.estimate_wind,
            estimate_clock: ml && self.ml.estimate_clock,
            sensor_height_m: (self.ml.sensor_height != 0.0).then_some(self.ml.sensor_height),
            track_sigma_m: self.ml.track_sigma.filter(|_| ml),
            track_sigma_uere_m: load.track_sigma_from_hdop.filter(|_| ml),
            k1_deg: self.ml.k1.filter(|_| ml).map(f64::to_degrees),
            noise_model: ml.then(|| {
                match self.ml.noise {
                    NoiseModel::Constant => "constant",
                    NoiseModel::SqrtRange => "range",
                    NoiseModel::Elevation => "elevation",
                }
                .to_string()
            }),
            passes: (!ml).then_some(self.classic.passes),
            increment: (!ml).then_some(self.classic.increment),
            time_offset_s: load.time_offset,
            max_gap_s: load.max_gap,
            skip_bad_rows: load.skip_bad_rows,
        }
    }
}
