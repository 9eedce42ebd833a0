//! What the user asked the locator to assume, as typed options; and the one builder of
//! them from the field's settings (the station's config, `senloc locate --settings FILE`
//! and `locate`'s flags), with the one set of ranges and rules.

use senloc_core::BiasMode;
use senloc_core::classic::ClassicOptions;
use senloc_core::ml::{Loss, MlOptions, NoiseModel};
use senloc_io::{LoadOptions, RunMeta};
use serde::{Deserialize, Serialize};
use std::ops::RangeInclusive;

/// The speeds of sound (m/s) a user may give: sound in any gas or liquid a sensor sits in,
/// from 200 m/s (cold heavy gas) to 2000 m/s (water is 1500). A speed outside is a typo
/// (km/s, a temperature) rather than a medium.
pub const SOUND_SPEED_M_S: RangeInclusive<f64> = 200.0..=2000.0;
/// The air temperatures (Celsius) the speed of sound may be taken from.
pub const TEMPERATURE_C: RangeInclusive<f64> = -90.0..=70.0;
/// The temperature (Celsius) of the speed of sound when none is given (340.5 m/s).
pub const DEFAULT_TEMPERATURE_C: f64 = 15.0;
/// The largest bias (degrees, either way) a user may give.
pub const MAX_BIAS_DEG: f64 = 720.0;
/// The largest ground altitude (m, either way) a user may give.
pub const MAX_GROUND_ALT_M: f64 = 1e5;

/// Why a speed of sound cannot be taken (an infinite one is no propagation delay: radio
/// direction finders).
pub fn sound_speed_problem(c: f64) -> Option<String> {
    (!(c == f64::INFINITY || SOUND_SPEED_M_S.contains(&c))).then(|| {
        format!(
            "{} is out of range: expected a speed of sound of {} to {} m/s",
            senloc_core::fmt::number(c),
            SOUND_SPEED_M_S.start(),
            SOUND_SPEED_M_S.end()
        )
    })
}

/// Why an air temperature cannot be taken.
pub fn temperature_problem(t: f64) -> Option<String> {
    (!TEMPERATURE_C.contains(&t)).then(|| {
        format!(
            "{} is out of range: expected air temperature in Celsius, {} to {}",
            senloc_core::fmt::number(t),
            TEMPERATURE_C.start(),
            TEMPERATURE_C.end()
        )
    })
}

/// Why a bias (degrees) cannot be taken.
pub fn bias_problem(d: f64) -> Option<String> {
    (!(d.is_finite() && d.abs() <= MAX_BIAS_DEG)).then(|| {
        format!(
            "{} is out of range: expected a bias in degrees, -{MAX_BIAS_DEG} to {MAX_BIAS_DEG}",
            senloc_core::fmt::number(d)
        )
    })
}

/// Why a ground altitude (m) cannot be taken.
pub fn ground_alt_problem(m: f64) -> Option<String> {
    (!(m.is_finite() && m.abs() <= MAX_GROUND_ALT_M)).then(|| {
        format!(
            "{} is out of range: expected metres, -{MAX_GROUND_ALT_M} to {MAX_GROUND_ALT_M}",
            senloc_core::fmt::number(m)
        )
    })
}

/// The speed of sound of a given speed or air temperature (the speed first; 15 C when
/// neither is given).
pub fn sound_speed_of(speed_m_s: Option<f64>, temperature_c: Option<f64>) -> f64 {
    match (speed_m_s, temperature_c) {
        (Some(c), _) => c,
        (None, Some(t)) => senloc_core::sound::speed_of_sound(t),
        (None, None) => senloc_core::sound::speed_of_sound(DEFAULT_TEMPERATURE_C),
    }
}

/// The locator, as the settings name it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MethodName {
    /// Maximum likelihood (as `senloc locate` by default).
    #[default]
    Ml,
    /// The 1975 method.
    Classic,
}

impl From<MethodName> for Method {
    fn from(m: MethodName) -> Method {
        match m {
            MethodName::Ml => Method::Ml,
            MethodName::Classic => Method::Classic,
        }
    }
}

/// The loss of the ml fit, as the settings name it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LossName {
    #[default]
    L2,
    Huber,
    Andrews,
    Cauchy,
}

impl LossName {
    /// The loss with its tuning constant.
    pub fn loss(self) -> Loss {
        match self {
            LossName::L2 => Loss::L2,
            LossName::Huber => Loss::HUBER,
            LossName::Andrews => Loss::ANDREWS,
            LossName::Cauchy => Loss::CAUCHY,
        }
    }
}

/// The settings of a field that change answers: every field optional, a missing one takes
/// the default `senloc locate` takes. The station's `PUT /v1/config` takes them, its
/// export writes them to `config.json`, and `senloc locate --settings FILE` reads that.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldSettings {
    /// Speed of sound (m/s, 200 to 2000); default: from the temperature.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sound_speed_m_s: Option<f64>,
    /// Air temperature (Celsius, -90 to 70) for the speed of sound; default 15 (340.5 m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub temperature_c: Option<f64>,
    /// The WGS84 point of x = y = 0, `[lat, lon]` (degrees); default: the centroid of the
    /// WGS84 track points.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<[f64; 2]>,
    /// The sensors' ground altitude (m, -100000 to 100000, in the tracks' datum); default:
    /// the tracks' lowest.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground_alt_m: Option<f64>,
    /// `ml` (default) or `classic`.
    #[serde(default)]
    pub method: MethodName,
    /// The loss of the ml fit: `l2` (default), `huber`, `andrews`, `cauchy`.
    #[serde(default)]
    pub loss: LossName,
    /// The sensors' bias in degrees (-720 to 720), given; absent: estimated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_deg: Option<f64>,
    /// Estimate the field's wind from every sensor's bearings (`--estimate wind`, ml
    /// only); default false: no wind.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub estimate_wind: bool,
}

/// A setting that cannot be taken: the field (as [`FieldSettings`] names it) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct SettingsError {
    pub field: &'static str,
    pub message: String,
}

impl FieldSettings {
    /// Checks every field's range and the rules between them.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let check = |field: &'static str, problem: Option<String>| match problem {
            Some(message) => Err(SettingsError { field, message }),
            None => Ok(()),
        };
        check(
            "sound_speed_m_s",
            self.sound_speed_m_s.and_then(sound_speed_problem),
        )?;
        check(
            "temperature_c",
            self.temperature_c.and_then(temperature_problem),
        )?;
        check(
            "ground_alt_m",
            self.ground_alt_m.and_then(ground_alt_problem),
        )?;
        check("bias_deg", self.bias_deg.and_then(bias_problem))?;
        if let Some([lat, lon]) = self.origin {
            check(
                "origin",
                senloc_io::geo::check_geodetic(lat, lon, 0.0)
                    .err()
                    .map(|e| e.to_string()),
            )?;
        }
        if self.sound_speed_m_s.is_some() && self.temperature_c.is_some() {
            return Err(SettingsError {
                field: "temperature_c",
                message: "give the speed of sound or the temperature, not both".into(),
            });
        }
        if self.method == MethodName::Classic && self.estimate_wind {
            return Err(SettingsError {
                field: "estimate_wind",
                message: "the wind belongs to method ml; the 1975 method has none".into(),
            });
        }
        if self.method == MethodName::Classic && self.loss != LossName::L2 {
            return Err(SettingsError {
                field: "loss",
                message: "the loss belongs to method ml; the 1975 method has none".into(),
            });
        }
        self.settings().validate().map_err(|e| SettingsError {
            field: "method",
            message: e.to_string(),
        })
    }

    /// The speed of sound these settings assume (m/s).
    pub fn sound_speed(&self) -> f64 {
        sound_speed_of(self.sound_speed_m_s, self.temperature_c)
    }

    /// The locator settings of these choices, every other option at `senloc locate`'s
    /// default (as given: [`FieldSettings::validate`] checks them).
    pub fn settings(&self) -> LocateSettings {
        let bias = match self.bias_deg {
            Some(d) => BiasMode::Given(d.to_radians()),
            None => BiasMode::Estimate,
        };
        let sound_speed = self.sound_speed();
        LocateSettings {
            method: self.method.into(),
            classic: ClassicOptions {
                bias,
                sound_speed,
                ..ClassicOptions::default()
            },
            ml: MlOptions {
                bias,
                sound_speed,
                loss: self.loss.loss(),
                estimate_wind: self.estimate_wind,
                ..MlOptions::default()
            },
            temperature_c: self
                .temperature_c
                .filter(|_| self.sound_speed_m_s.is_none()),
        }
    }

    /// Sets the load options these settings give (the origin, the ground altitude).
    pub fn apply_to(&self, load: &mut LoadOptions) {
        if let Some([lat, lon]) = self.origin {
            load.origin = Some((lat, lon));
        }
        if let Some(g) = self.ground_alt_m {
            load.ground_alt = Some(g);
        }
    }

    /// The load options of these settings, every other at its default.
    pub fn load_options(&self) -> LoadOptions {
        let mut o = LoadOptions::default();
        self.apply_to(&mut o);
        o
    }

    /// The settings a file's text gives (the JSON of `PUT /v1/config`, as the station's
    /// export writes it to `config.json`; at most [`MAX_SETTINGS_FILE_BYTES`]), checked;
    /// the error names the file, the line and the field.
    pub fn parse(text: &str, file: &str) -> Result<FieldSettings, String> {
        let f: FieldSettings = senloc_io::text::parse_json_doc(
            text,
            file,
            MAX_SETTINGS_FILE_BYTES,
            "the settings of a field",
        )?;
        f.validate().map_err(|e| {
            let line = senloc_io::text::line_of_key(text, e.field);
            format!("{file}: line {line}: {e}")
        })?;
        Ok(f)
    }
}

/// The largest settings file (bytes): the settings are a few lines.
pub const MAX_SETTINGS_FILE_BYTES: u64 = 65_536;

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
