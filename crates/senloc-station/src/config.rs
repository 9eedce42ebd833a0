//! The field's settings that change answers (sound speed or temperature, origin, ground
//! altitude, method, loss, bias), as `PUT /v1/config` takes them and as every estimate
//! records them; and how they become the library's options.

use senloc_app::{LocateSettings, Method};
use senloc_core::BiasMode;
use senloc_core::classic::ClassicOptions;
use senloc_core::ml::{Loss, MlOptions};
use senloc_io::LoadOptions;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// The locator.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum MethodName {
    /// Maximum likelihood (as `senloc locate` by default).
    #[default]
    Ml,
    /// The 1975 method.
    Classic,
}

/// The loss of the ml fit.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum LossName {
    #[default]
    L2,
    Huber,
    Andrews,
    Cauchy,
}

/// The settings of the field: every field optional, a missing one takes the default
/// `senloc locate` takes. `PUT /v1/config` replaces them as a whole.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct StationConfig {
    /// Speed of sound (m/s, 1 to 100000); default: from the temperature.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sound_speed_m_s: Option<f64>,
    /// Air temperature (Celsius, -90 to 70) for the speed of sound; default 15 (340.5 m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub temperature_c: Option<f64>,
    /// The WGS84 point of x = y = 0, `[lat, lon]` (degrees); default: the centroid of the
    /// WGS84 track points.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<[f64; 2]>,
    /// The sensors' ground altitude (m, in the tracks' datum); default: the tracks' lowest.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground_alt_m: Option<f64>,
    /// `ml` (default) or `classic`.
    #[serde(default)]
    pub method: MethodName,
    /// The loss of the ml fit: `l2` (default), `huber`, `andrews`, `cauchy`.
    #[serde(default)]
    pub loss: LossName,
    /// The sensors' bias in degrees, given; absent: estimated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_deg: Option<f64>,
}

/// A setting out of its range: the field and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct ConfigError {
    pub field: &'static str,
    pub message: String,
}

fn within(field: &'static str, v: Option<f64>, lo: f64, hi: f64) -> Result<(), ConfigError> {
    match v {
        Some(x) if !(x.is_finite() && (lo..=hi).contains(&x)) => Err(ConfigError {
            field,
            message: format!("{x} is out of range: expected {lo} to {hi}"),
        }),
        _ => Ok(()),
    }
}

impl StationConfig {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        within("sound_speed_m_s", self.sound_speed_m_s, 1.0, 1e5)?;
        within("temperature_c", self.temperature_c, -90.0, 70.0)?;
        within("ground_alt_m", self.ground_alt_m, -1e4, 1e5)?;
        within("bias_deg", self.bias_deg, -720.0, 720.0)?;
        if let Some([lat, lon]) = self.origin {
            within("origin", Some(lat), -90.0, 90.0)?;
            within("origin", Some(lon), -180.0, 180.0)?;
        }
        if self.sound_speed_m_s.is_some() && self.temperature_c.is_some() {
            return Err(ConfigError {
                field: "temperature_c",
                message: "give the speed of sound or the temperature, not both".into(),
            });
        }
        if self.method == MethodName::Classic && self.loss != LossName::L2 {
            return Err(ConfigError {
                field: "loss",
                message: "the loss belongs to method ml; the 1975 method has none".into(),
            });
        }
        self.settings().validate().map_err(|e| ConfigError {
            field: "method",
            message: e.to_string(),
        })
    }

    /// The speed of sound these settings assume (m/s).
    pub fn sound_speed(&self) -> f64 {
        match (self.sound_speed_m_s, self.temperature_c) {
            (Some(c), _) => c,
            (None, Some(t)) => senloc_core::sound::speed_of_sound(t),
            (None, None) => senloc_core::sound::speed_of_sound(15.0),
        }
    }

    /// The locator settings, as `senloc locate` builds them from the same choices.
    pub fn settings(&self) -> LocateSettings {
        let bias = match self.bias_deg {
            Some(d) => BiasMode::Given(d.to_radians()),
            None => BiasMode::Estimate,
        };
        let sound_speed = self.sound_speed();
        LocateSettings {
            method: match self.method {
                MethodName::Ml => Method::Ml,
                MethodName::Classic => Method::Classic,
            },
            classic: ClassicOptions {
                bias,
                sound_speed,
                ..ClassicOptions::default()
            },
            ml: MlOptions {
                bias,
                sound_speed,
                loss: match self.loss {
                    LossName::L2 => Loss::L2,
                    LossName::Huber => Loss::HUBER,
                    LossName::Andrews => Loss::ANDREWS,
                    LossName::Cauchy => Loss::CAUCHY,
                },
                ..MlOptions::default()
            },
            temperature_c: self
                .temperature_c
                .filter(|_| self.sound_speed_m_s.is_none()),
        }
    }

    /// The load options of these settings.
    pub fn load_options(&self) -> LoadOptions {
        LoadOptions {
            origin: self.origin.map(|[a, b]| (a, b)),
            ground_alt: self.ground_alt_m,
            ..LoadOptions::default()
        }
    }
}
