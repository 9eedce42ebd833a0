//! `senloc locate`: reads reports and tracks (CSV, GPX, NMEA; local metres or WGS84),
//! locates every sensor, writes the results (JSON, CSV, GeoJSON, KML).

use crate::cli::Method;
use crate::exit::{DataContext, Failure, OtherContext};
use anyhow::anyhow;
use clap::ValueEnum;
use senloc_app::{LocateSettings, Located, OutputError, ResultFormat};
use senloc_core::classic::{BiasMode, ClassicOptions};
use senloc_core::ml::{Loss, MlOptions, NoiseModel};
use senloc_core::sound::speed_of_sound;
use senloc_core::warning::Hint;
use senloc_io::{Dataset, LoadError, LoadOptions, Status, TrackFormat};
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
    /// Skip the reports' bad rows (a bearing of `2 63`, `NaN`, a stray text line), each
    /// counted against its sensor in the output, instead of stopping with all of them
    /// listed.
    #[arg(long)]
    pub skip_bad_rows: bool,
    /// With --skip-bad-rows: write the skipped rows here (CSV: file, line, field, reason,
    /// row).
    #[arg(long, requires = "skip_bad_rows")]
    pub rejects: Option<PathBuf>,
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
    /// The bearing noise (degrees) of every report without a `sigma` of its own, known
    /// instead of estimated from the residuals (the 95% ellipse then takes the chi-square
    /// quantile, 5.99; with sigma estimated it takes 2 F(2, dof)); ml.
    #[arg(long)]
    pub sigma: Option<f64>,
    /// With an `snr` column: the constant K1 of the 1975 report's eq. 35 (degrees), each
    /// report's noise being K1 / SNR, known instead of estimated like sigma; ml.
    #[arg(long)]
    pub k1: Option<f64>,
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

/// The locator settings of `locate`'s flags.
pub fn settings_from_args(a: &LocateArgs) -> Result<LocateSettings, Failure> {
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
            || a.residuals.is_some()
            || a.sigma.is_some()
            || a.k1.is_some())
    {
        return Err(Failure::Data(anyhow!(
            "--bias-prior, --trust-bias, --loss, --bins, --noise-model, --sigma, --k1 and \
             --residuals belong to --method ml; the 1975 method has no such options (it takes \
             a given bias as exact)"
        )));
    }
    let degrees = |flag: &str, v: Option<f64>| match v {
        Some(s) if s.is_finite() && (1e-6..=1e6).contains(&s) => Ok(Some(s.to_radians())),
        Some(s) => Err(Failure::Data(anyhow!(
            "{flag} {}: expected degrees, 1e-6 to 1e6",
            senloc_core::fmt::number(s)
        ))),
        None => Ok(None),
    };
    let sigma = degrees("--sigma", a.sigma)?;
    let k1 = degrees("--k1", a.k1)?;
    let settings = LocateSettings {
        method: a.method.into(),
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
            sigma,
            k1,
            ..MlOptions::default()
        },
        temperature_c: a.temperature.filter(|_| a.sound_speed.is_none()),
    };
    settings.validate().data_err()?;
    Ok(settings)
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
    let l = senloc_io::load(reports, &[track.to_path_buf()], &LoadOptions::default())
        .map_err(load_failure)?;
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
        skip_bad_rows: a.skip_bad_rows,
    })
}

impl From<LocateFormat> for ResultFormat {
    fn from(f: LocateFormat) -> Self {
        match f {
            LocateFormat::Json => ResultFormat::Json,
            LocateFormat::Csv => ResultFormat::Csv,
            LocateFormat::Geojson => ResultFormat::Geojson,
            LocateFormat::Kml => ResultFormat::Kml,
        }
    }
}

/// The CLI's words for an output error: what to give to put local metres on the earth.
pub fn output_failure(e: OutputError) -> Failure {
    match e {
        OutputError::NoOrigin { format } => Failure::Data(anyhow!(
            "--format {} places the sensors on the earth, but the tracks give x, y in local \
             metres: give --origin LAT,LON, the WGS84 point where x = y = 0",
            format.name()
        )),
        OutputError::Io(e) => Failure::Other(anyhow!(e).context("formatting the results")),
    }
}

/// The words of the command line for what a user can do about a warning.
pub fn cli_hint(h: Hint) -> Option<String> {
    Some(
        match h {
            Hint::BiasPrior => "--bias-prior DEG,SD gives a compass reading",
            Hint::Residuals => "--residuals FILE shows each report's residual",
            Hint::TrustBias => "--trust-bias keeps the given bias",
            Hint::GiveBias => "--bias DEG gives it",
            Hint::RobustLoss => "--loss huber or --loss andrews",
            Hint::GiveSigma => "--sigma DEG, or a sigma column, gives the noise",
        }
        .to_string(),
    )
}

/// The CLI's words for a data set that could not be loaded.
pub fn load_failure(e: LoadError) -> Failure {
    match e {
        LoadError::BadRows(b) => Failure::Data(anyhow!(
            "{b}\ngive --skip-bad-rows to locate from the good rows (each bad one counted \
             against its sensor), and --rejects FILE to keep the bad ones with their reason"
        )),
        LoadError::Input(e) => Failure::Data(e.into()),
    }
}

pub fn run(a: &LocateArgs) -> Result<(), Failure> {
    let settings = settings_from_args(a)?;
    let options = load_options(a)?;
    let format = ResultFormat::from(a.format);
    if a.rays && !format.is_geographic() {
        return Err(Failure::Data(anyhow!(
            "--rays draws bearing rays in --format geojson or kml"
        )));
    }
    let loaded = senloc_io::load(&a.reports, &a.track, &options).map_err(load_failure)?;
    for n in &loaded.notes {
        eprintln!("senloc: warning: {n}");
    }
    if loaded.frame.is_none() && format.is_geographic() {
        return Err(output_failure(OutputError::NoOrigin { format }));
    }
    let done = senloc_app::locate(&loaded, &settings, a.residuals.is_some(), cli_hint);
    let run = settings.run_meta(&options);
    let buf = senloc_app::format_located(
        &loaded,
        &done,
        format,
        a.rays,
        settings.sound_speed(),
        Some(&run),
    )
    .map_err(output_failure)?;
    super::emit(&buf, a.output.as_deref())?;
    if let Some(p) = &a.rejects {
        let mut out = Vec::new();
        senloc_io::badrows::write_rejects_csv(
            &mut out,
            &a.reports.display().to_string(),
            &loaded.bad_rows,
        )
        .other_ctx("formatting the rejects")?;
        super::emit(&out, Some(p))?;
        eprintln!(
            "senloc: wrote {} rejected row(s) to {}",
            loaded.bad_rows.len(),
            p.display()
        );
    }
    if let Some(p) = &a.residuals {
        let mut out = Vec::new();
        senloc_io::write_residuals_csv(&mut out, &done.residuals)
            .other_ctx("formatting the residuals")?;
        super::emit(&out, Some(p))?;
    }
    if let Some(dir) = &a.plot {
        let opts = super::plot::PlotOptions {
            sound_speed: settings.sound_speed(),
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
        for w in &r.status_reasons {
            eprintln!("senloc: sensor '{}' is unreliable: {w}", r.id);
        }
    }
    report_skipped(
        &done,
        loaded.bad_rows.iter().filter(|b| b.owner.is_none()).count(),
    );
    report_failures(&a.reports, &done)
}

/// Sums up on standard error the reports left out, by reason, over every sensor.
pub fn report_skipped(done: &Located, unattributed_bad_rows: usize) {
    if unattributed_bad_rows > 0 {
        eprintln!(
            "senloc: skipped {unattributed_bad_rows} bad row(s) that name no sensor (see \
             unattributed_bad_rows in the output)"
        );
    }
    let mut by_reason: Vec<(String, usize, usize)> = Vec::new();
    let groups = done
        .ok
        .iter()
        .map(|r| &r.skipped)
        .chain(done.failed.iter().map(|f| &f.skipped));
    for sensor in groups {
        for g in sensor {
            match by_reason.iter_mut().find(|(m, _, _)| *m == g.message) {
                Some(e) => {
                    e.1 += g.count;
                    e.2 += 1;
                }
                None => by_reason.push((g.message.clone(), g.count, 1)),
            }
        }
    }
    let total: usize = by_reason.iter().map(|e| e.1).sum();
    if total == 0 {
        return;
    }
    eprintln!("senloc: skipped {total} report(s), each counted in its sensor's n_skipped:");
    for (message, n, sensors) in &by_reason {
        eprintln!("senloc:   {n} of {sensors} sensor(s): {message}");
    }
}

/// Names every sensor that could not be located or is unreliable; a partial result
/// (exit 3) when any is.
pub fn report_failures(reports: &Path, done: &Located) -> Result<(), Failure> {
    let unreliable = done
        .ok
        .iter()
        .filter(|r| r.status == Status::Unreliable)
        .count();
    if done.failed.is_empty() && unreliable == 0 {
        return Ok(());
    }
    for f in &done.failed {
        eprintln!(
            "senloc: {}: sensor '{}': {}",
            reports.display(),
            f.id,
            f.error
        );
    }
    let total = done.ok.len() + done.failed.len();
    let mut parts = Vec::new();
    if !done.failed.is_empty() {
        parts.push(format!("{} could not be located", done.failed.len()));
    }
    if unreliable > 0 {
        parts.push(format!(
            "{unreliable} {} unreliable",
            if unreliable == 1 { "is" } else { "are" }
        ));
    }
    Err(Failure::Partial(anyhow!(
        "of {total} sensors, {} (all are in the output, with their status)",
        parts.join(" and ")
    )))
}
