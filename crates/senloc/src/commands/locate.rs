//! `senloc locate`: reads reports and a track, locates every sensor, writes the results.

use crate::cli::{LocateArgs, Method, OutFormat};
use crate::exit::{DataContext, Failure, OtherContext};
use anyhow::anyhow;
use rayon::prelude::*;
use senloc_core::classic::{BiasMode, ClassicOptions, locate_classic};
use senloc_core::sound::speed_of_sound;
use senloc_io::{Dataset, SensorFailure, SensorResult};
use std::io::Write;
use std::path::Path;

/// What the user asked the locator to assume.
#[derive(Debug, Clone, Copy)]
pub struct LocateSettings {
    pub method: Method,
    pub classic: ClassicOptions,
}

impl LocateSettings {
    pub fn from_args(a: &LocateArgs) -> Result<Self, Failure> {
        let bias = parse_bias(&a.bias)?;
        let sound_speed = match (&a.sound_speed, a.temperature) {
            (Some(s), _) => parse_sound_speed(s)?,
            (None, Some(t)) => {
                if !t.is_finite() || !(-90.0..=70.0).contains(&t) {
                    return Err(Failure::Data(anyhow!(
                        "--temperature {t}: expected air temperature in Celsius, -90 to 70"
                    )));
                }
                speed_of_sound(t)
            }
            (None, None) => speed_of_sound(15.0),
        };
        Ok(LocateSettings {
            method: a.method,
            classic: ClassicOptions {
                bias,
                passes: a.passes,
                increment: a.increment,
                sound_speed,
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

fn parse_sound_speed(s: &str) -> Result<f64, Failure> {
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

/// Reads and checks the reports and track files.
pub fn load(reports: &Path, track: &Path) -> Result<Dataset, Failure> {
    let rows = senloc_io::read_reports(reports).data_err()?;
    let tracks = senloc_io::read_track(track).data_err()?;
    senloc_io::assemble(&rows, reports, &tracks).data_err()
}

/// Locates every sensor of a data set, in parallel; the order of the results is the
/// order of the sensors in the file, whatever the thread count.
pub fn locate_all(ds: &Dataset, s: &LocateSettings) -> (Vec<SensorResult>, Vec<SensorFailure>) {
    let out: Vec<Result<SensorResult, SensorFailure>> = (0..ds.sensors.len())
        .into_par_iter()
        .map(|i| {
            let data = ds.sensor_data(i);
            locate_classic(&data, &s.classic)
                .map(|sol| SensorResult {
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
                })
                .map_err(|e| SensorFailure {
                    id: data.sensor.to_string(),
                    error: e.to_string(),
                })
        })
        .collect();
    let mut ok = Vec::new();
    let mut failed = Vec::new();
    for r in out {
        match r {
            Ok(v) => ok.push(v),
            Err(f) => failed.push(f),
        }
    }
    (ok, failed)
}

pub fn run(a: &LocateArgs) -> Result<(), Failure> {
    let settings = LocateSettings::from_args(a)?;
    if settings.method == Method::Ml {
        eprintln!("senloc: warning: --method ml is not available in this version; running classic");
    }
    let ds = load(&a.reports, &a.track)?;
    let (ok, failed) = locate_all(&ds, &settings);
    let mut buf = Vec::new();
    match a.format {
        OutFormat::Json => senloc_io::write_results_json(&mut buf, &ok, &failed),
        OutFormat::Csv => senloc_io::write_results_csv(&mut buf, &ok),
    }
    .other_ctx("formatting the results")?;
    match &a.output {
        Some(p) => std::fs::write(p, &buf).other_ctx(format!("writing {}", p.display()))?,
        None => std::io::stdout()
            .write_all(&buf)
            .other_ctx("writing to standard output")?,
    }
    report_failures(&a.reports, &failed, ok.len())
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
