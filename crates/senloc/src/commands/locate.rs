//! `senloc locate`: reads reports and a track, locates every sensor, writes the results.

use crate::cli::{Method, OutFormat};
use crate::exit::{DataContext, Failure, OtherContext};
use anyhow::anyhow;
use clap::ValueEnum;
use rayon::prelude::*;
use senloc_core::classic::{BiasMode, ClassicOptions, locate_classic};
use senloc_core::ml::{Loss, MlOptions, MlSolution, locate_ml};
use senloc_core::sound::speed_of_sound;
use senloc_io::{Dataset, Ellipse95, ResidualRow, SensorFailure, SensorResult};
use std::io::Write;
use std::path::Path;
use std::path::PathBuf;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LossArg {
    /// Least squares: the maximum likelihood under Gaussian noise.
    L2,
    /// Huber (k = 1.345): resists wild bearings.
    Huber,
    /// Andrews' sine (a = 1.339), started from Huber: rejects wild bearings outright.
    Andrews,
    /// Cauchy (c = 2.385), started from Huber.
    Cauchy,
}

#[derive(Debug, clap::Args)]
pub struct LocateArgs {
    /// Reports CSV: columns sensor, time (s), bearing (deg, as reported), optional target,
    /// weight.
    #[arg(long)]
    pub reports: PathBuf,
    /// Track CSV: columns time (s), x, y (m), optional z (m above the sensors), target.
    #[arg(long)]
    pub track: PathBuf,
    #[arg(long, value_enum, default_value_t = Method::Ml)]
    pub method: Method,
    /// `estimate`, or the sensors' bias in degrees (reported minus true bearing).
    #[arg(long, default_value = "estimate", allow_hyphen_values = true)]
    pub bias: String,
    /// A prior on the bias, `DEG,SD` in degrees (a compass reading and its accuracy); ml.
    #[arg(long, allow_hyphen_values = true)]
    pub bias_prior: Option<String>,
    /// Loss of the ml fit.
    #[arg(long, value_enum, default_value_t = LossArg::L2)]
    pub loss: LossArg,
    /// Bearing bins per circle of the sensors (quantisation enters the noise as
    /// width^2/12 where the reports carry a sigma); ml.
    #[arg(long)]
    pub bins: Option<u32>,
    /// Write each report's residual here (CSV: sensor, target, time, residual_deg,
    /// weight, outlier); ml.
    #[arg(long)]
    pub residuals: Option<PathBuf>,
    /// Air temperature (Celsius) for the speed of sound (default 15).
    #[arg(long, conflicts_with = "sound_speed", allow_hyphen_values = true)]
    pub temperature: Option<f64>,
    /// Speed of sound (m/s), or `none` for no propagation delay (radio sensors).
    #[arg(long)]
    pub sound_speed: Option<String>,
    /// Passes over the reports (the report's NPASS); classic.
    #[arg(long, default_value_t = 5)]
    pub passes: usize,
    /// Increment factor M of the bias triplets (chains step by 1 + NREP/M reports); classic.
    #[arg(long, default_value_t = 4)]
    pub increment: usize,
    #[arg(long, value_enum, default_value_t = OutFormat::Json)]
    pub format: OutFormat,
    /// Write the results here instead of standard output.
    #[arg(long)]
    pub output: Option<PathBuf>,
}

/// What the user asked the locator to assume.
#[derive(Debug, Clone, Copy)]
pub struct LocateSettings {
    pub method: Method,
    pub classic: ClassicOptions,
    pub ml: MlOptions,
}

impl LocateSettings {
    pub fn from_args(a: &LocateArgs) -> Result<Self, Failure> {
        let bias = parse_bias(&a.bias)?;
        let sound_speed = sound_speed(a.temperature, a.sound_speed.as_deref())?;
        let bias_prior = a.bias_prior.as_deref().map(parse_prior).transpose()?;
        if bias_prior.is_some() && matches!(bias, BiasMode::Given(_)) {
            return Err(Failure::Data(anyhow!(
                "--bias-prior is for an estimated bias; with --bias DEG the bias is given"
            )));
        }
        let bin_width = match a.bins {
            Some(0) => {
                return Err(Failure::Data(anyhow!("--bins 0: expected at least 1 bin")));
            }
            Some(n) => Some(std::f64::consts::TAU / f64::from(n)),
            None => None,
        };
        if a.method == Method::Classic
            && (bias_prior.is_some()
                || a.loss != LossArg::L2
                || a.bins.is_some()
                || a.residuals.is_some())
        {
            return Err(Failure::Data(anyhow!(
                "--bias-prior, --loss, --bins and --residuals belong to --method ml; the 1975 \
                 method has no such options"
            )));
        }
        Ok(LocateSettings {
            method: a.method,
            classic: ClassicOptions {
                bias,
                passes: a.passes,
                increment: a.increment,
                sound_speed,
            },
            ml: MlOptions {
                bias,
                bias_prior,
                sound_speed,
                loss: match a.loss {
                    LossArg::L2 => Loss::L2,
                    LossArg::Huber => Loss::HUBER,
                    LossArg::Andrews => Loss::ANDREWS,
                    LossArg::Cauchy => Loss::CAUCHY,
                },
                bin_width,
                ..MlOptions::default()
            },
        })
    }
}

pub fn parse_bias(s: &str) -> Result<BiasMode, Failure> {
    if s.eq_ignore_ascii_case("estimate") {
        return Ok(BiasMode::Estimate);
    }
    match s.trim().parse::<f64>() {
        Ok(d) if d.is_finite() => Ok(BiasMode::Given(d.to_radians())),
        _ => Err(Failure::Data(anyhow!(
            "--bias '{s}': expected `estimate` or a bias in degrees"
        ))),
    }
}

fn parse_prior(s: &str) -> Result<(f64, f64), Failure> {
    let bad = || {
        Failure::Data(anyhow!(
            "--bias-prior '{s}': expected DEG,SD in degrees, e.g. 12.5,3 (SD > 0)"
        ))
    };
    let (m, sd) = s.split_once(',').ok_or_else(bad)?;
    let m: f64 = m.trim().parse().map_err(|_| bad())?;
    let sd: f64 = sd.trim().parse().map_err(|_| bad())?;
    if !m.is_finite() || !sd.is_finite() || sd <= 0.0 {
        return Err(bad());
    }
    Ok((m.to_radians(), sd.to_radians()))
}

/// The speed of sound from `--sound-speed` (m/s or `none`) or `--temperature` (C).
pub fn sound_speed(temperature: Option<f64>, speed: Option<&str>) -> Result<f64, Failure> {
    match (speed, temperature) {
        (Some(s), _) => {
            if s.eq_ignore_ascii_case("none") {
                return Ok(f64::INFINITY);
            }
            match s.trim().parse::<f64>() {
                Ok(c) if c.is_finite() && c > 0.0 => Ok(c),
                _ => Err(Failure::Data(anyhow!(
                    "--sound-speed '{s}': expected a speed in m/s or `none`"
                ))),
            }
        }
        (None, Some(t)) => {
            if !t.is_finite() || !(-90.0..=70.0).contains(&t) {
                return Err(Failure::Data(anyhow!(
                    "--temperature {t}: expected air temperature in Celsius, -90 to 70"
                )));
            }
            Ok(speed_of_sound(t))
        }
        (None, None) => Ok(speed_of_sound(15.0)),
    }
}

/// Reads and checks the reports and track files.
pub fn load(reports: &Path, track: &Path) -> Result<Dataset, Failure> {
    let rows = senloc_io::read_reports(reports).data_err()?;
    let tracks = senloc_io::read_track(track).data_err()?;
    senloc_io::assemble(&rows, reports, &tracks).data_err()
}

/// Everything `locate` found.
#[derive(Debug, Default)]
pub struct Located {
    pub ok: Vec<SensorResult>,
    pub failed: Vec<SensorFailure>,
    pub residuals: Vec<ResidualRow>,
}

/// The output record of an ml solution.
pub fn ml_result(id: &str, s: &MlSolution) -> SensorResult {
    let e = s.ellipse95();
    SensorResult {
        id: id.to_string(),
        x: s.x,
        y: s.y,
        bias_deg: s.bias.to_degrees(),
        n_reports: s.n_reports,
        method: "ml".into(),
        bias_estimated: s.bias_estimated,
        sd_x: Some(s.cov[0][0].sqrt()),
        sd_y: Some(s.cov[1][1].sqrt()),
        cov_xy: Some(s.cov[0][1]),
        sd_bias_deg: s.bias_estimated.then(|| s.cov[2][2].sqrt().to_degrees()),
        ellipse95: Some(Ellipse95 {
            semi_major_m: e.semi_major,
            semi_minor_m: e.semi_minor,
            orientation_deg: e.orientation.to_degrees(),
        }),
        sigma_deg: Some(s.sigma.to_degrees()),
        rms_residual_deg: Some(s.rms_residual.to_degrees()),
        iterations: Some(s.iterations),
        converged: Some(s.converged),
        warnings: s.warnings.iter().map(ToString::to_string).collect(),
        ..SensorResult::default()
    }
}

/// Locates every sensor of a data set, in parallel; the order of the results is the
/// order of the sensors in the file, whatever the thread count.
pub fn locate_all(ds: &Dataset, s: &LocateSettings, residuals: bool) -> Located {
    type One = Result<(SensorResult, Vec<ResidualRow>), SensorFailure>;
    let out: Vec<One> = (0..ds.sensors.len())
        .into_par_iter()
        .map(|i| {
            let data = ds.sensor_data(i);
            let fail = |e: senloc_core::CoreError| SensorFailure {
                id: data.sensor.to_string(),
                error: e.to_string(),
            };
            match s.method {
                Method::Classic => locate_classic(&data, &s.classic)
                    .map(|sol| {
                        let r = SensorResult {
                            id: data.sensor.to_string(),
                            x: sol.x,
                            y: sol.y,
                            bias_deg: sol.bias.to_degrees(),
                            n_reports: sol.n_reports,
                            method: "classic".into(),
                            bias_estimated: sol.bias_estimated,
                            bias_spread_deg: sol.bias_spread.map(f64::to_degrees),
                            n_triplets: sol.bias_estimated.then_some(sol.n_triplets),
                            increments: Some(sol.increments.clone()),
                            passes: Some(s.classic.passes),
                            ..SensorResult::default()
                        };
                        (r, Vec::new())
                    })
                    .map_err(fail),
                Method::Ml => locate_ml(&data, &s.ml)
                    .map(|sol| {
                        let rows = if residuals {
                            sol.residuals
                                .iter()
                                .map(|r| ResidualRow {
                                    sensor: data.sensor.to_string(),
                                    target: data.passes[r.pass].target.to_string(),
                                    time: r.time,
                                    residual_deg: r.residual.to_degrees(),
                                    weight: r.weight,
                                    outlier: r.outlier,
                                })
                                .collect()
                        } else {
                            Vec::new()
                        };
                        (ml_result(data.sensor, &sol), rows)
                    })
                    .map_err(fail),
            }
        })
        .collect();
    let mut done = Located::default();
    for r in out {
        match r {
            Ok((v, rows)) => {
                done.ok.push(v);
                done.residuals.extend(rows);
            }
            Err(f) => done.failed.push(f),
        }
    }
    done
}

/// Formats the results as the user asked.
pub fn format_results(done: &Located, format: OutFormat) -> Result<Vec<u8>, Failure> {
    let mut buf = Vec::new();
    match format {
        OutFormat::Json => senloc_io::write_results_json(&mut buf, &done.ok, &done.failed),
        OutFormat::Csv => senloc_io::write_results_csv(&mut buf, &done.ok),
    }
    .other_ctx("formatting the results")?;
    Ok(buf)
}

pub fn run(a: &LocateArgs) -> Result<(), Failure> {
    let settings = LocateSettings::from_args(a)?;
    let ds = load(&a.reports, &a.track)?;
    let done = locate_all(&ds, &settings, a.residuals.is_some());
    let buf = format_results(&done, a.format)?;
    match &a.output {
        Some(p) => std::fs::write(p, &buf).other_ctx(format!("writing {}", p.display()))?,
        None => std::io::stdout()
            .write_all(&buf)
            .other_ctx("writing to standard output")?,
    }
    if let Some(p) = &a.residuals {
        let f = std::fs::File::create(p).other_ctx(format!("creating {}", p.display()))?;
        senloc_io::write_residuals_csv(std::io::BufWriter::new(f), &done.residuals)
            .other_ctx(format!("writing {}", p.display()))?;
    }
    for r in &done.ok {
        for w in &r.warnings {
            eprintln!("senloc: warning: sensor '{}': {w}", r.id);
        }
    }
    report_failures(&a.reports, &done.failed, done.ok.len())
}

/// Names every sensor that could not be located; an error (exit 2) when any failed.
pub fn report_failures(
    reports: &Path,
    failed: &[SensorFailure],
    n_ok: usize,
) -> Result<(), Failure> {
    if failed.is_empty() {
        return Ok(());
    }
    for f in failed {
        eprintln!(
            "senloc: {}: sensor '{}': {}",
            reports.display(),
            f.id,
            f.error
        );
    }
    Err(Failure::Data(anyhow!(
        "{} of {} sensors could not be located (the others are in the output)",
        failed.len(),
        failed.len() + n_ok
    )))
}
