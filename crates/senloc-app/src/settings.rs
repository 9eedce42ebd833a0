//! What the user asked the locator to assume, as typed options.

use senloc_core::classic::ClassicOptions;
use senloc_core::ml::MlOptions;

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
