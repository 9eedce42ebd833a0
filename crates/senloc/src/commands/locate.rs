//! `senloc locate`: reads reports and tracks (CSV, GPX, NMEA; local metres or WGS84),
//! locates every sensor, writes the results (JSON, CSV, GeoJSON, KML).

use crate::cli::{Method, OutFormat};
use crate::exit::{DataContext, Failure, OtherContext};
use anyhow::anyhow;
use clap::ValueEnum;
use rayon::prelude::*;
use senloc_core::classic::{BiasMode, ClassicOptions, locate_classic};
use senloc_core::ml::{Loss, MlOptions, MlSolution, NoiseModel, locate_ml};
use senloc_core::sound::speed_of_sound;
use senloc_core::{Track, Trajectory};
use senloc_io::geo::LocalFrame;
use senloc_io::gis::{GisInput, LocalRay};
use senloc_io::{
    Dataset, Ellipse95, LoadOptions, Loaded, OriginMeta, ResidualRow, ResultsMeta, SensorFailure,
    SensorResult, TrackFormat,
};
use std::path::Path;
use std::path::PathBuf;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum NoiseArg {
    /// The same sigma for every report (or each report's own `sigma`).
    Constant,
    /// Sigma grows as sqrt(D + 1) with the range D (m).
    Range,
}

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

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TrackFormatArg {
    /// GPX 1.1 (trk/trkseg/trkpt with time, ele).
    Gpx,
    /// NMEA 0183 (RMC, GGA; any talker).
    Nmea,
    /// CSV: time, x, y (m) or time, lat, lon (WGS84).
    Csv,
}

/// Output formats of `locate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LocateFormat {
    /// JSON: sensors, failed, and the time base, origin and input warnings when present.
    Json,
    /// CSV: one row per located sensor.
    Csv,
    /// A GeoJSON FeatureCollection (RFC 7946): sensors, 95% ellipses, rays, tracks.
    Geojson,
    /// KML for Google Earth: the same features.
    Kml,
}

#[derive(Debug, clap::Args)]
pub struct LocateArgs {
    /// Reports CSV: columns sensor, time (s, or RFC 3339 UTC), bearing (deg, as reported),
    /// optional target, weight, sigma.
    #[arg(long)]
    pub reports: PathBuf,
    /// Track file: CSV (time, x, y in m, optional z, target; or time, lat, lon, optional
    /// alt, target), GPX or NMEA, chosen by content. Give it again for more targets: a file
    /// (or a GPX trk) is a target, named by its file (or trk name).
    #[arg(long, required = true)]
    pub track: Vec<PathBuf>,
    /// Read the track files as this format instead of choosing by content.
    #[arg(long, value_enum)]
    pub track_format: Option<TrackFormatArg>,
    /// Origin of the local frame, LAT,LON in degrees (default: the centroid of the GPS
    /// tracks). With x, y tracks it places the answer on the earth.
    #[arg(long, allow_hyphen_values = true)]
    pub origin: Option<String>,
    /// The sensors' ground altitude (m, in the tracks' altitude datum); the target's z is
    /// its altitude minus this (default: the tracks' lowest altitude).
    #[arg(long, allow_hyphen_values = true)]
    pub ground_alt: Option<f64>,
    /// Seconds added to every report time (a sensor clock that runs off).
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.0)]
    pub time_offset: f64,
    /// The UTC time (RFC 3339) of second 0 of the inputs whose times are seconds, e.g.
    /// reports in seconds beside a GPS track.
    #[arg(long)]
    pub time_epoch: Option<String>,
    /// The longest gap (s) between track fixes that a report may fall in (default 10 for
    /// GPS tracks; x, y tracks are checked only when this is given).
    #[arg(long)]
    pub max_gap: Option<f64>,
    /// With --format geojson or kml: a line per report, from the sensor along its bearing
    /// less the bias.
    #[arg(long)]
    pub rays: bool,
    #[arg(long, value_enum, default_value_t = Method::Ml)]
    pub method: Method,
    /// `estimate`, or the sensors' bias in degrees (reported minus true bearing). With ml a
    /// given bias is tested against the bearings; where they contradict it (0.1% level) the
    /// bias is estimated instead, with a warning.
    #[arg(long, default_value = "estimate", allow_hyphen_values = true)]
    pub bias: String,
    /// Keep the --bias DEG given even where the bearings contradict it; ml.
    #[arg(long)]
    pub trust_bias: bool,
    /// A prior on the bias, `DEG,SD` in degrees (a compass reading and its accuracy); ml.
    #[arg(long, allow_hyphen_values = true)]
    pub bias_prior: Option<String>,
    /// Loss of the ml fit.
    #[arg(long, value_enum, default_value_t = LossArg::L2)]
    pub loss: LossArg,
    /// Bearing bins per circle of the sensors: ml fits the binned reports' exact
    /// likelihood (each bearing lies within half a bin of the one reported), which beats
    /// treating the bins as noise of variance width^2/12 where a bin is wider than the
    /// noise; ml.
    #[arg(long)]
    pub bins: Option<u32>,
    /// How the bearing noise depends on range: `constant`, or `range` for sigma growing as
    /// sqrt(D + 1), D the 3-D distance in m (the 1975 report's eq. 37); ml.
    #[arg(long, value_enum, default_value_t = NoiseArg::Constant)]
    pub noise_model: NoiseArg,
    /// Write each report's residual here (CSV: sensor, target, time, residual_deg,
    /// weight, outlier); ml.
    #[arg(long)]
    pub residuals: Option<PathBuf>,
    /// Draw the located sensors into this folder: the whole field and one map per sensor,
    /// PNG and SVG (track, target positions, bias-corrected bearing lines, estimate and
    /// its 95% ellipse).
    #[arg(long)]
    pub plot: Option<PathBuf>,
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
    #[arg(long, value_enum, default_value_t = LocateFormat::Json)]
    pub format: LocateFormat,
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
        if a.trust_bias && !matches!(bias, BiasMode::Given(_)) {
            return Err(Failure::Data(anyhow!(
                "--trust-bias keeps a given bias: it needs --bias DEG"
            )));
        }
        if a.method == Method::Classic
            && (bias_prior.is_some()
                || a.trust_bias
                || a.loss != LossArg::L2
                || a.bins.is_some()
                || a.noise_model != NoiseArg::Constant
                || a.residuals.is_some())
        {
            return Err(Failure::Data(anyhow!(
                "--bias-prior, --trust-bias, --loss, --bins, --noise-model and --residuals belong \
                 to --method ml; the 1975 method has no such options (it takes a given bias as \
                 exact)"
            )));
        }
        Ok(LocateSettings {
            method: a.method,
            classic: ClassicOptions {
                bias,
                passes: a.passes,
                increment: a.increment,
                sound_speed,
                ..ClassicOptions::default()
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
                noise: match a.noise_model {
                    NoiseArg::Constant => NoiseModel::Constant,
                    NoiseArg::Range => NoiseModel::SqrtRange,
                },
                check_given_bias: !a.trust_bias,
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

/// Reads and checks the reports and track files (any track format, default options);
/// notes on the input go to standard error.
pub fn load(reports: &Path, track: &Path) -> Result<Dataset, Failure> {
    let l = senloc_io::load(reports, &[track.to_path_buf()], &LoadOptions::default()).data_err()?;
    for n in &l.notes {
        eprintln!("senloc: warning: {n}");
    }
    Ok(l.dataset)
}

fn parse_origin(s: &str) -> Result<(f64, f64), Failure> {
    let bad = |why: &str| {
        Failure::Data(anyhow!(
            "--origin '{s}': {why}; expected LAT,LON in degrees, e.g. 45.07,7.68"
        ))
    };
    let (a, b) = s.split_once(',').ok_or_else(|| bad("no comma"))?;
    let lat: f64 = a
        .trim()
        .parse()
        .map_err(|_| bad("the latitude is not a number"))?;
    let lon: f64 = b
        .trim()
        .parse()
        .map_err(|_| bad("the longitude is not a number"))?;
    senloc_io::geo::check_geodetic(lat, lon, 0.0).map_err(|e| bad(&e.to_string()))?;
    Ok((lat, lon))
}

/// The reading options of `locate` from its flags.
pub fn load_options(a: &LocateArgs) -> Result<LoadOptions, Failure> {
    let origin = a.origin.as_deref().map(parse_origin).transpose()?;
    let time_epoch = a
        .time_epoch
        .as_deref()
        .map(|t| {
            senloc_io::time::parse_rfc3339(t)
                .map_err(|e| Failure::Data(anyhow!("--time-epoch '{t}': {e}")))
        })
        .transpose()?;
    if let Some(g) = a.max_gap {
        if !(g.is_finite() && g > 0.0) {
            return Err(Failure::Data(anyhow!(
                "--max-gap {g}: expected a number of seconds greater than 0"
            )));
        }
    }
    if let Some(g) = a.ground_alt {
        if !g.is_finite() {
            return Err(Failure::Data(anyhow!("--ground-alt {g}: expected metres")));
        }
    }
    if !a.time_offset.is_finite() {
        return Err(Failure::Data(anyhow!(
            "--time-offset {}: expected seconds",
            a.time_offset
        )));
    }
    Ok(LoadOptions {
        track_format: a.track_format.map(|f| match f {
            TrackFormatArg::Gpx => TrackFormat::Gpx,
            TrackFormatArg::Nmea => TrackFormat::Nmea,
            TrackFormatArg::Csv => TrackFormat::Csv,
        }),
        origin,
        ground_alt: a.ground_alt,
        time_offset: a.time_offset,
        time_epoch,
        max_gap: a.max_gap,
    })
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

type One = Result<(SensorResult, Vec<ResidualRow>), SensorFailure>;

/// Locates sensor `i` of a data set.
fn locate_one(ds: &Dataset, i: usize, s: &LocateSettings, residuals: bool) -> One {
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
}

fn collect(out: Vec<One>) -> Located {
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

/// Locates every sensor of a data set, in parallel; the order of the results is the
/// order of the sensors in the file, whatever the thread count.
pub fn locate_all(ds: &Dataset, s: &LocateSettings, residuals: bool) -> Located {
    collect(
        (0..ds.sensors.len())
            .into_par_iter()
            .map(|i| locate_one(ds, i, s, residuals))
            .collect(),
    )
}

/// The settings with a given bias or a bias prior (against true north) turned into the
/// frame's, where true north is `convergence` (rad) off the frame's y axis.
fn settings_in_frame(s: &LocateSettings, convergence: f64) -> LocateSettings {
    let shift = |b: BiasMode| match b {
        BiasMode::Given(v) => BiasMode::Given(v - convergence),
        other => other,
    };
    let mut out = *s;
    out.classic.bias = shift(s.classic.bias);
    out.ml.bias = shift(s.ml.bias);
    out.ml.bias_prior = s.ml.bias_prior.map(|(m, sd)| (m - convergence, sd));
    out
}

/// [`locate_all`] for a data set on the earth: each sensor's bias is against true north
/// at the sensor (the frame's y axis is true north only on the origin's meridian), and its
/// latitude and longitude are added. A given bias or bias prior is turned into the frame's
/// at the sensor's position from a first solve, then the sensor is solved again (the
/// convergence moves by 1e-7 rad per metre of position, so once is enough).
pub fn locate_all_on_earth(
    ds: &Dataset,
    s: &LocateSettings,
    residuals: bool,
    frame: &LocalFrame,
) -> Located {
    let given = match s.method {
        Method::Classic => !matches!(s.classic.bias, BiasMode::Estimate),
        Method::Ml => !matches!(s.ml.bias, BiasMode::Estimate) || s.ml.bias_prior.is_some(),
    };
    let out: Vec<One> = (0..ds.sensors.len())
        .into_par_iter()
        .map(|i| {
            let on_earth = |r: &SensorResult| {
                let (lat, lon) = frame.ground_to_geodetic(r.x, r.y);
                (lat, lon, frame.convergence(lat, lon))
            };
            let first = locate_one(ds, i, s, residuals)?;
            let (mut r, rows) = if given {
                locate_one(
                    ds,
                    i,
                    &settings_in_frame(s, on_earth(&first.0).2),
                    residuals,
                )?
            } else {
                first
            };
            let (lat, lon, g) = on_earth(&r);
            r.bias_deg += g.to_degrees();
            r.lat = Some(lat);
            r.lon = Some(lon);
            r.origin_lat = Some(frame.origin_lat);
            r.origin_lon = Some(frame.origin_lon);
            r.ground_alt_m = Some(frame.origin_h);
            r.convergence_deg = Some(g.to_degrees());
            Ok((r, rows))
        })
        .collect();
    collect(out)
}

/// Each report's bearing ray for the GIS files: from the estimated sensor along the
/// reported bearing less the frame bias, as long as the horizontal range to the target at
/// its (approximate) emission time.
fn rays(ds: &Dataset, done: &Located, sound_speed: f64) -> Vec<LocalRay> {
    let mut out = Vec::new();
    for r in &done.ok {
        let Some(sensor) = ds.sensors.iter().find(|s| s.id == r.id) else {
            continue;
        };
        let bias = (r.bias_deg - r.convergence_deg.unwrap_or(0.0)).to_radians();
        for p in &sensor.passes {
            let Some((target, track)) = ds.tracks.get(p.track_index) else {
                continue;
            };
            for o in &p.reports {
                let at = |t: f64| {
                    let q = track.position(t);
                    [q[0] - r.x, q[1] - r.y, q[2]]
                };
                let d = at(o.time);
                let range = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let e = at(o.time - range / sound_speed);
                let length = e[0].hypot(e[1]);
                let a = o.bearing - bias;
                out.push(LocalRay {
                    sensor: r.id.clone(),
                    target: target.clone(),
                    time: o.time,
                    bearing_deg: o.bearing.to_degrees(),
                    from: [r.x, r.y],
                    to: [r.x + length * a.sin(), r.y + length * a.cos()],
                });
            }
        }
    }
    out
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

/// The time base, origin and input notes of a loaded data set, for the outputs.
pub fn results_meta(l: &Loaded) -> ResultsMeta {
    ResultsMeta {
        time_epoch: l.epoch.map(senloc_io::time::format_utc),
        time_epoch_source: l.epoch.and(l.epoch_source.clone()),
        origin: l.frame.map(|f| OriginMeta {
            lat: f.origin_lat,
            lon: f.origin_lon,
            ground_alt_m: f.origin_h,
            source: l.origin_source.clone().unwrap_or_default(),
        }),
        input_warnings: l.notes.clone(),
    }
}

fn no_origin(format: LocateFormat) -> Failure {
    Failure::Data(anyhow!(
        "--format {} places the sensors on the earth, but the tracks give x, y in local \
         metres: give --origin LAT,LON, the WGS84 point where x = y = 0",
        if format == LocateFormat::Kml {
            "kml"
        } else {
            "geojson"
        }
    ))
}

/// Formats the results of a loaded data set in any of `locate`'s formats.
pub fn format_located(
    l: &Loaded,
    done: &Located,
    format: LocateFormat,
    with_rays: bool,
    sound_speed: f64,
) -> Result<Vec<u8>, Failure> {
    let meta = results_meta(l);
    let mut buf = Vec::new();
    match format {
        LocateFormat::Json => {
            senloc_io::write_results_json_meta(&mut buf, &done.ok, &done.failed, &meta)
        }
        LocateFormat::Csv => senloc_io::write_results_csv(&mut buf, &done.ok),
        LocateFormat::Geojson | LocateFormat::Kml => {
            let Some(frame) = &l.frame else {
                return Err(no_origin(format));
            };
            let ray_list = if with_rays {
                rays(&l.dataset, done, sound_speed)
            } else {
                Vec::new()
            };
            let tracks: Vec<(String, Vec<[f64; 2]>)> = l
                .dataset
                .tracks
                .iter()
                .filter_map(|(name, t)| match t {
                    Track::Sampled(s) => Some((
                        name.clone(),
                        s.samples().iter().map(|p| [p.x, p.y]).collect(),
                    )),
                    Track::Leg(_) => None,
                })
                .collect();
            let g = GisInput {
                frame,
                sensors: &done.ok,
                failed: &done.failed,
                rays: &ray_list,
                tracks: &tracks,
                meta: &meta,
            };
            if format == LocateFormat::Kml {
                senloc_io::gis::write_kml(&mut buf, &g)
            } else {
                senloc_io::gis::write_geojson(&mut buf, &g)
            }
        }
    }
    .other_ctx("formatting the results")?;
    Ok(buf)
}

pub fn run(a: &LocateArgs) -> Result<(), Failure> {
    let settings = LocateSettings::from_args(a)?;
    let options = load_options(a)?;
    if a.rays && !matches!(a.format, LocateFormat::Geojson | LocateFormat::Kml) {
        return Err(Failure::Data(anyhow!(
            "--rays draws bearing rays in --format geojson or kml"
        )));
    }
    let loaded = senloc_io::load(&a.reports, &a.track, &options).data_err()?;
    for n in &loaded.notes {
        eprintln!("senloc: warning: {n}");
    }
    if loaded.frame.is_none() && matches!(a.format, LocateFormat::Geojson | LocateFormat::Kml) {
        return Err(no_origin(a.format));
    }
    let mut done = match &loaded.frame {
        Some(f) => locate_all_on_earth(&loaded.dataset, &settings, a.residuals.is_some(), f),
        None => locate_all(&loaded.dataset, &settings, a.residuals.is_some()),
    };
    if let Some(e) = loaded.epoch {
        let t = senloc_io::time::format_utc(e);
        for r in &mut done.ok {
            r.time_epoch = Some(t.clone());
        }
    }
    let buf = format_located(&loaded, &done, a.format, a.rays, settings.ml.sound_speed)?;
    super::emit(&buf, a.output.as_deref())?;
    if let Some(p) = &a.residuals {
        let f = std::fs::File::create(p).other_ctx(format!("creating {}", p.display()))?;
        senloc_io::write_residuals_csv(std::io::BufWriter::new(f), &done.residuals)
            .other_ctx(format!("writing {}", p.display()))?;
    }
    if let Some(dir) = &a.plot {
        let opts = super::plot::PlotOptions {
            sound_speed: settings.ml.sound_speed,
            failed: done.failed.clone(),
            ..super::plot::PlotOptions::default()
        };
        let files = super::plot::write_plots_with(&loaded.dataset, &done.ok, None, dir, &opts)?;
        eprintln!("senloc: wrote {} plots to {}", files.len(), dir.display());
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
