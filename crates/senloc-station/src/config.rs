//! The field's settings that change answers (sound speed or temperature, origin, ground
//! altitude, method, loss, bias), as `PUT /v1/config` takes them and as every estimate
//! records them: senloc-app's [`FieldSettings`](senloc_app::FieldSettings), the one builder
//! `senloc locate` shares, so the ranges, the defaults and the rules between them are the
//! same for both. Only the OpenAPI document's picture of them is here.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

pub use senloc_app::settings::{
    FieldSettings as StationConfig, LossName, MethodName, SettingsError as ConfigError,
};

/// The settings table's key of the field's settings (JSON).
pub const CONFIG_KEY: &str = "config";

/// The settings table's key of the settings' version: 1 for a database that never had
/// `PUT /v1/config`, one more with each (the writer stores both in one transaction).
pub const VERSION_KEY: &str = "config_version";

/// The settings stored in the database, as the station solves with them: the defaults
/// where none are stored, or where the stored text is not settings (a later senloc's).
pub fn stored(conn: &rusqlite::Connection) -> Result<StationConfig, crate::db::DbError> {
    Ok(crate::db::setting(conn, CONFIG_KEY)?
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default())
}

/// The version of the stored settings: 1 where none was stored (a new database, or one
/// from before versions, whose settings are then its first).
pub fn stored_version(conn: &rusqlite::Connection) -> Result<u64, crate::db::DbError> {
    Ok(crate::db::setting(conn, VERSION_KEY)?
        .and_then(|t| t.parse::<u64>().ok())
        .filter(|&v| v >= 1)
        .unwrap_or(1))
}

// The schemas below only describe [`StationConfig`] to the OpenAPI document. They stay a
// picture apart from senloc-app's type because utoipa is the station's alone (a tidy rule:
// one crate per outside world), so the app's types cannot derive it; and a schema built by
// hand from the type's serde shape would still need the field docs, the ranges and the
// enum names typed here again, with no compiler to hold them to it. Two tests do: the
// picture round-trips every settings value (below), and the OpenAPI document's
// `StationConfig` has each key, type, null-ness and name the type (de)serialises, its
// descriptions word for word the type's docs (`tests/station/api.rs`).

/// The locator.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[schema(as = MethodName)]
#[serde(rename_all = "lowercase")]
pub(crate) enum MethodSchema {
    /// Maximum likelihood (as `senloc locate` by default).
    #[default]
    Ml,
    /// The 1975 method.
    Classic,
}

/// The loss of the ml fit.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[schema(as = LossName)]
#[serde(rename_all = "lowercase")]
pub(crate) enum LossSchema {
    #[default]
    L2,
    Huber,
    Andrews,
    Cauchy,
}

/// The settings of the field: every field optional, a missing one takes the default
/// `senloc locate` takes. `PUT /v1/config` replaces them as a whole.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = StationConfig)]
#[serde(deny_unknown_fields)]
pub(crate) struct ConfigSchema {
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
    pub method: MethodSchema,
    /// The loss of the ml fit: `l2` (default), `huber`, `andrews`, `cauchy`.
    #[serde(default)]
    pub loss: LossSchema,
    /// The sensors' bias in degrees (-720 to 720), given; absent: estimated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_deg: Option<f64>,
    /// Estimate the field's wind from every sensor's bearings (`--estimate wind`, ml
    /// only); default false: no wind.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub estimate_wind: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every field and every name of the settings round-trips through the schema's picture
    /// unchanged, and the other way: the document describes the type, no more, no less.
    #[test]
    fn the_schema_describes_the_settings_exactly() {
        for (method, loss) in [
            (MethodName::Ml, LossName::L2),
            (MethodName::Ml, LossName::Huber),
            (MethodName::Ml, LossName::Andrews),
            (MethodName::Classic, LossName::Cauchy),
        ] {
            let full = StationConfig {
                sound_speed_m_s: Some(330.0),
                temperature_c: Some(10.0),
                origin: Some([45.0, 7.0]),
                ground_alt_m: Some(200.0),
                method,
                loss,
                bias_deg: Some(2.0),
                estimate_wind: method == MethodName::Ml,
            };
            let v = serde_json::to_value(&full).unwrap();
            let pic: ConfigSchema = serde_json::from_value(v.clone()).unwrap();
            let back = serde_json::to_value(&pic).unwrap();
            assert_eq!(v, back);
            let again: StationConfig = serde_json::from_value(back).unwrap();
            assert_eq!(again, full);
        }
        let none: ConfigSchema = serde_json::from_str("{}").unwrap();
        let none = serde_json::to_value(none).unwrap();
        assert_eq!(
            none,
            serde_json::to_value(StationConfig::default()).unwrap()
        );
        let none: StationConfig = serde_json::from_value(none).unwrap();
        assert_eq!(none, StationConfig::default());
    }
}
