//! The options of a `locate` run beyond the field's settings ([`crate::FieldSettings`]):
//! the ml model's and classic's own, typed as every front end gives them (the CLI's flags,
//! the Python package's keyword arguments), checked and turned into [`LocateSettings`] in
//! one place. An error is typed ([`OptionsError`]); each front end renders it with its own
//! names of the options ([`OptionsError::render`]): this crate names no flag.

use senloc_core::classic::BiasMode;
use senloc_core::ml::{MlOptions, NoiseModel};

use crate::settings::{FieldSettings, LocateSettings, Method};

/// How the bearing noise depends on the geometry (`--noise-model`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NoiseModelName {
    #[default]
    Constant,
    Range,
    Elevation,
}

/// The track's GPS error (`--track-sigma`): metres per axis, or from the fixes' HDOP.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrackSigma {
    Metres(f64),
    Hdop { uere: f64 },
}

/// The options of `locate` that the field's settings leave out, with the CLI's defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct LocateOptions {
    /// `--bias-prior DEG,SD`, in radians.
    pub bias_prior: Option<(f64, f64)>,
    pub trust_bias: bool,
    pub sigma_deg: Option<f64>,
    pub k1_deg: Option<f64>,
    pub bins: Option<u32>,
    pub noise_model: NoiseModelName,
    /// Whether residuals are asked for (`--residuals FILE`, an ml output).
    pub residuals: bool,
    pub passes: usize,
    pub increment: usize,
    pub estimate_clock: bool,
    pub estimate_wind: bool,
    pub wind: Option<[f64; 2]>,
    pub track_sigma: Option<TrackSigma>,
    pub sensor_height: Option<f64>,
}

impl Default for LocateOptions {
    fn default() -> Self {
        LocateOptions {
            bias_prior: None,
            trust_bias: false,
            sigma_deg: None,
            k1_deg: None,
            bins: None,
            noise_model: NoiseModelName::Constant,
            residuals: false,
            passes: 5,
            increment: 4,
            estimate_clock: false,
            estimate_wind: false,
            wind: None,
            track_sigma: None,
            sensor_height: None,
        }
    }
}

/// An option of `locate`, for a front end to name in its own terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Opt {
    Method,
    Bias,
    BiasPrior,
    TrustBias,
    Loss,
    Bins,
    NoiseModel,
    Sigma,
    K1,
    Estimate,
    Wind,
    TrackSigma,
    SensorHeight,
    Residuals,
}

/// How a front end names an option (the CLI by its flag, Python by its keyword).
pub type OptName = fn(Opt) -> &'static str;

/// Options that contradict each other or are out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptionsError {
    /// A bias prior beside a given bias.
    #[error("a bias prior is for an estimated bias; with a given bias the bias is given")]
    PriorWithGivenBias,
    /// Bins per circle of 0.
    #[error("bins 0: expected at least 1 bin")]
    ZeroBins,
    /// Keeping a given bias without one.
    #[error("keeping a given bias needs a given bias")]
    TrustWithoutBias,
    /// The options of ml with the classic method.
    #[error("options of the ml method given to the classic method")]
    MlOnly,
    /// A bearing noise (degrees) refused: the option and why.
    #[error("{1}")]
    Noise(Opt, String),
    /// The options refused by the locator's own check.
    #[error("{0}")]
    Core(String),
}

impl OptionsError {
    /// The error in a front end's words, its options named by `name`.
    pub fn render(&self, name: OptName) -> String {
        match self {
            OptionsError::PriorWithGivenBias => format!(
                "{} is for an estimated bias; with {} DEG the bias is given",
                name(Opt::BiasPrior),
                name(Opt::Bias)
            ),
            OptionsError::ZeroBins => format!("{} 0: expected at least 1 bin", name(Opt::Bins)),
            OptionsError::TrustWithoutBias => format!(
                "{} keeps a given bias: it needs {} DEG",
                name(Opt::TrustBias),
                name(Opt::Bias)
            ),
            OptionsError::MlOnly => {
                let ml = [
                    Opt::BiasPrior,
                    Opt::TrustBias,
                    Opt::Loss,
                    Opt::Bins,
                    Opt::NoiseModel,
                    Opt::Sigma,
                    Opt::K1,
                    Opt::Estimate,
                    Opt::Wind,
                    Opt::TrackSigma,
                    Opt::SensorHeight,
                ]
                .map(name);
                format!(
                    "{} and {} belong to {} ml; the 1975 method has no such options (it takes \
                     a given bias as exact)",
                    ml.join(", "),
                    name(Opt::Residuals),
                    name(Opt::Method)
                )
            }
            OptionsError::Noise(o, why) => format!("{}{why}", name(*o)),
            OptionsError::Core(m) => m.clone(),
        }
    }
}

impl LocateOptions {
    /// Whether any of the model's options (they belong to ml) was given.
    fn model_given(&self) -> bool {
        self.estimate_clock
            || self.estimate_wind
            || self.wind.is_some()
            || self.track_sigma.is_some()
            || self.sensor_height.is_some()
    }

    /// The track error in metres, where given so.
    pub fn track_sigma_m(&self) -> Option<f64> {
        match self.track_sigma {
            Some(TrackSigma::Metres(m)) => Some(m),
            _ => None,
        }
    }

    /// The UERE to take the tracks' errors from their HDOP, where asked.
    pub fn hdop_uere(&self) -> Option<f64> {
        match self.track_sigma {
            Some(TrackSigma::Hdop { uere }) => Some(uere),
            _ => None,
        }
    }

    /// The locator settings of the field's settings and these options, checked.
    pub fn settings(&self, field: &FieldSettings) -> Result<LocateSettings, OptionsError> {
        let mut settings = field.settings();
        let bias = settings.ml.bias;
        if self.bias_prior.is_some() && matches!(bias, BiasMode::Given(_)) {
            return Err(OptionsError::PriorWithGivenBias);
        }
        let bin_width = match self.bins {
            Some(0) => return Err(OptionsError::ZeroBins),
            Some(n) => Some(std::f64::consts::TAU / f64::from(n)),
            None => None,
        };
        if self.trust_bias && !matches!(bias, BiasMode::Given(_)) {
            return Err(OptionsError::TrustWithoutBias);
        }
        // The loss is the field's (checked with it); these are the run's own.
        if settings.method == Method::Classic
            && (self.bias_prior.is_some()
                || self.trust_bias
                || self.bins.is_some()
                || self.noise_model != NoiseModelName::Constant
                || self.residuals
                || self.sigma_deg.is_some()
                || self.k1_deg.is_some()
                || self.model_given())
        {
            return Err(OptionsError::MlOnly);
        }
        // A report's own sigma's rule (one in senloc-io), as plan has it; --k1 keeps its
        // range, a noise at an SNR of 1.
        if let Some(why) = self.sigma_deg.and_then(senloc_io::reports::sigma_problem) {
            return Err(OptionsError::Noise(Opt::Sigma, format!(": {why}")));
        }
        let degrees = |o: Opt, v: Option<f64>| match v {
            Some(s) if s.is_finite() && (1e-6..=1e6).contains(&s) => Ok(Some(s.to_radians())),
            Some(s) => Err(OptionsError::Noise(
                o,
                format!(
                    " {}: expected degrees, 1e-6 to 1e6",
                    senloc_core::fmt::number(s)
                ),
            )),
            None => Ok(None),
        };
        settings.classic.passes = self.passes;
        settings.classic.increment = self.increment;
        settings.ml = MlOptions {
            bias_prior: self.bias_prior,
            bin_width,
            noise: match self.noise_model {
                NoiseModelName::Constant => NoiseModel::Constant,
                NoiseModelName::Range => NoiseModel::SqrtRange,
                NoiseModelName::Elevation => NoiseModel::Elevation,
            },
            check_given_bias: !self.trust_bias,
            sigma: degrees(Opt::Sigma, self.sigma_deg)?,
            k1: degrees(Opt::K1, self.k1_deg)?,
            estimate_clock: self.estimate_clock,
            // A settings file's word counts as the flag's.
            estimate_wind: self.estimate_wind || field.estimate_wind,
            wind: self.wind.unwrap_or([0.0, 0.0]),
            sensor_height: self.sensor_height.unwrap_or(0.0),
            track_sigma: self.track_sigma_m(),
            ..settings.ml
        };
        settings
            .validate()
            .map_err(|e| OptionsError::Core(e.to_string()))?;
        Ok(settings)
    }
}

/// Why a wind (m/s toward east and north) is refused, if it is: each component finite
/// and within 100 m/s.
pub fn wind_problem(wind: [f64; 2]) -> Option<String> {
    (!wind.iter().all(|v| v.is_finite() && v.abs() <= 100.0))
        .then(|| "expected E,N in m/s, e.g. 3,-1.5 (each within 100)".to_string())
}

/// Why a track error is refused, if it is: 0 to 1000 m per axis, or a UERE of 0.1 to 100 m.
pub fn track_sigma_problem(t: TrackSigma) -> Option<String> {
    let ok = match t {
        TrackSigma::Metres(m) => (0.0..=1000.0).contains(&m),
        TrackSigma::Hdop { uere } => (0.1..=100.0).contains(&uere),
    };
    (!ok).then(|| {
        "expected metres per axis (0 to 1000, e.g. 3), or hdop or hdop:UERE (UERE in m, 0.1 \
         to 100, e.g. hdop:5)"
            .to_string()
    })
}

/// Why a time offset (s) is refused, if it is: finite, at most 1e9 either way.
pub fn time_offset_problem(v: f64) -> Option<String> {
    (!(v.is_finite() && v.abs() <= 1e9))
        .then(|| "expected seconds, at most 1e9 either way".to_string())
}

/// Why a largest track gap (s) is refused, if it is: a finite number above 0.
pub fn max_gap_problem(v: f64) -> Option<String> {
    (!(v.is_finite() && v > 0.0)).then(|| "expected a number of seconds greater than 0".to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classic_refuses_the_options_of_ml() {
        let field = FieldSettings {
            method: crate::settings::MethodName::Classic,
            ..FieldSettings::default()
        };
        let o = LocateOptions {
            sigma_deg: Some(1.0),
            ..LocateOptions::default()
        };
        let e = o.settings(&field).unwrap_err();
        assert_eq!(e, OptionsError::MlOnly);
        let named = e.render(|o| if o == Opt::Method { "METHOD" } else { "X" });
        assert!(named.contains("X and X belong to METHOD ml"), "{named}");
        assert!(LocateOptions::default().settings(&field).is_ok());
    }

    #[test]
    fn sigma_is_taken_in_degrees() {
        let o = LocateOptions {
            sigma_deg: Some(2.0),
            ..LocateOptions::default()
        };
        let s = o.settings(&FieldSettings::default()).unwrap();
        assert_eq!(s.ml.sigma, Some(2.0f64.to_radians()));
    }
}
