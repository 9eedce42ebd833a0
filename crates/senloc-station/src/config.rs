//! The field's settings that change answers (sound speed or temperature, origin, ground
//! altitude, method, loss, bias), as `PUT /v1/config` takes them and as every estimate
//! records them: senloc-app's [`FieldSettings`](senloc_app::FieldSettings), the one builder `senloc locate` shares,
//! so the ranges, the defaults and the rules between them are the same for both.

pub use senloc_app::settings::{
    FieldSettings as StationConfig, LossName, MethodName, SettingsError as ConfigError,
};

/// The settings stored in the database, as the station solves with them: the defaults
/// where none are stored, or where the stored text is not settings (a later senloc's).
pub fn stored(conn: &rusqlite::Connection) -> Result<StationConfig, crate::db::DbError> {
    Ok(crate::db::setting(conn, "config")?
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default())
}
