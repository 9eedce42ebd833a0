//! The field's settings that change answers (sound speed or temperature, origin, ground
//! altitude, method, loss, bias), as `PUT /v1/config` takes them and as every estimate
//! records them: senloc-app's [`FieldSettings`], the one builder `senloc locate` shares,
//! so the ranges, the defaults and the rules between them are the same for both.

pub use senloc_app::settings::{
    FieldSettings as StationConfig, LossName, MethodName, SettingsError as ConfigError,
};
