//! `senloc locate`: reads reports and tracks (CSV, GPX, NMEA; local metres or WGS84),
//! locates every sensor, writes the results (JSON, CSV, GeoJSON, KML).

use crate::cli::Method;
use crate::exit::{Failure, OtherContext};
use anyhow::anyhow;
use clap::ValueEnum;
use senloc_app::settings::{FieldSettings, LossName, MAX_BIAS_DEG, MethodName};
use senloc_app::{LocateSettings, Located, OutputError, OutputFormat};
use senloc_core::warning::Hint;
use senloc_io::Status;
use senloc_io::error::show_value;

pub(crate) use super::input::{EstimateArg, InputArgs, ModelArgs, SoundArgs};
use std::io::IsTerminal;
use std::path::Path;
use std::path::PathBuf;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum NoiseArg {
    /// The same sigma for every report (or each report's own `sigma`).
    Constant,
    /// Sigma grows as sqrt(D + 1) with the range D (m).
    Range,
    /// Sigma grows as 1 / cos(elevation): an azimuth-only sensor hears a source high
    /// above it less well (capped at 80 degrees).
    Elevation,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum LossArg {
    /// Least squares: the maximum likelihood under Gaussian noise.
    L2,
    /// Huber (k = 1.345): resists wild bearings.
    Huber,
    /// Andrews' sine (a = 1.339), started from Huber: rejects wild bearings outright.
    Andrews,
    /// Cauchy (c = 2.385), started from Huber.
    Cauchy,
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
    /// A table for reading: id, position, bias, 95% ellipse, status, notes.
    Table,
}

/// What `locate --help` says after the options.
const LOCATE_AFTER_HELP: &str = "\
Reports are judged by their emission time at the sensor's estimate: one emitted more than
1 s before the track's first fix or after its last, or inside a track gap longer than
--max-gap, is skipped and counted in the sensor's n_skipped with the reason, never an
error. Bad rows stop the run with all of them listed, or are skipped and counted with
--skip-bad-rows.

The 95% ellipse (ml) is d' C^-1 d <= k2: k2 = 5.991, the chi-square quantile, when the
noise is known (--sigma, a sigma column, --k1 with an snr column); k2 = 2 F(2, dof) when
it is estimated from the residuals.

Each sensor gets a status: located; unreliable (an answer is given, with the reasons it
cannot be trusted: no degrees of freedom left for the noise (the ellipse is then left
out), fewer than 2, a bias standard deviation over 30 degrees, a 95% ellipse larger than
the sensor's distance to the track, no convergence, or with --method classic a triplet
bias spread over 30 degrees or the Cramér-Rao ellipse at its answer larger than that
distance); failed (no answer, with the reason). Every sensor appears in every format.

Exit codes: 0 every sensor located; 3 the results were written but some sensors failed or
are unreliable; 2 bad input or usage, nothing written; 1 an internal error (a file that
cannot be written, ...).";

#[derive(Debug, clap::Args)]
#[command(after_help = LOCATE_AFTER_HELP)]
pub(crate) struct LocateArgs {
    #[command(flatten)]
    pub input: InputArgs,
    /// The field's settings from a JSON file: the `config.json` `senloc station export`
    /// writes (the fields of `PUT /v1/config`: sound_speed_m_s or temperature_c, origin,
    /// ground_alt_m, method, loss, bias_deg; at most 65536 bytes), instead of the flags
    /// that give the same.
    #[arg(long, value_name = "FILE", conflicts_with_all = [
        "method", "loss", "bias", "sound_speed", "temperature", "origin", "ground_alt",
    ])]
    pub settings: Option<PathBuf>,
    /// With --format geojson or kml: a line per report, from the sensor along its bearing
    /// less the bias.
    #[arg(long)]
    pub rays: bool,
    #[arg(long, value_enum, default_value_t = Method::Ml)]
    pub method: Method,
    /// `estimate`, or the sensors' bias in degrees (reported minus true bearing). With ml a
    /// given bias is tested against the bearings; where they contradict it (0.1% level) the
    /// bias is estimated instead, with a warning.
    #[arg(long, default_value = "estimate", allow_hyphen_values = true, value_parser = parse_bias)]
    pub bias: BiasArg,
    /// Keep the --bias DEG given even where the bearings contradict it; ml.
    #[arg(long)]
    pub trust_bias: bool,
    /// A prior on the bias, `DEG,SD` in degrees (a compass reading and its accuracy); ml.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_prior, value_name = "DEG,SD")]
    pub bias_prior: Option<(f64, f64)>,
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
    /// Bearing bins per circle of the sensors (1 to 4294967295): ml fits the binned reports' exact
    /// likelihood (each bearing lies within half a bin of the one reported), which beats
    /// treating the bins as noise of variance width^2/12 where a bin is wider than the
    /// noise; ml.
    #[arg(long)]
    pub bins: Option<u32>,
    /// How the bearing noise depends on the geometry: `constant`; `range` for sigma growing
    /// as sqrt(D + 1), D the 3-D distance in m (the 1975 report's eq. 37); `elevation` for
    /// sigma growing as 1 / cos(elevation) of the source above the sensor; ml.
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
    #[command(flatten)]
    pub sound: SoundArgs,
    #[command(flatten)]
    pub model: ModelArgs,
    /// Passes over the reports (the report's NPASS), at most 1000 (at least 2 with the bias
    /// estimated); classic.
    #[arg(long, default_value_t = 5)]
    pub passes: usize,
    /// Increment factor M of the bias triplets (chains step by 1 + NREP/M reports); classic.
    #[arg(long, default_value_t = 4)]
    pub increment: usize,
    /// The output format (default: a table when standard output is a terminal, JSON
    /// when it is piped or goes to --output).
    #[arg(long, value_enum)]
    pub format: Option<LocateFormat>,
    /// Write the results here instead of standard output.
    #[arg(long)]
    pub output: Option<PathBuf>,
}

/// The field's settings `locate`'s flags give (those `--settings FILE` gives instead).
fn field_of_args(a: &LocateArgs) -> FieldSettings {
    FieldSettings {
        sound_speed_m_s: a.sound.sound_speed,
        temperature_c: a.sound.temperature,
        origin: a.input.origin.map(|(lat, lon)| [lat, lon]),
        ground_alt_m: a.input.ground_alt,
        method: match a.method {
            Method::Ml => MethodName::Ml,
            Method::Classic => MethodName::Classic,
        },
        loss: a.loss.into(),
        bias_deg: a.bias.0,
        estimate_wind: a.model.estimates(EstimateArg::Wind),
    }
}

/// The flag of a field of the settings.
fn flag_of(field: &str) -> &'static str {
    match field {
        "sound_speed_m_s" => "--sound-speed",
        "temperature_c" => "--temperature",
        "origin" => "--origin",
        "ground_alt_m" => "--ground-alt",
        "loss" => "--loss",
        "bias_deg" => "--bias",
        "estimate_wind" => "--estimate",
        _ => "--method",
    }
}

/// The field's settings of the run: `--settings FILE`'s, or the flags'.
pub(crate) fn field_settings(a: &LocateArgs) -> Result<FieldSettings, Failure> {
    match &a.settings {
        Some(p) => {
            use std::io::Read;
            let mut text = String::new();
            // One byte over the limit is enough to refuse the file.
            std::fs::File::open(p)
                .and_then(|f| {
                    f.take(senloc_app::settings::MAX_SETTINGS_FILE_BYTES + 1)
                        .read_to_string(&mut text)
                })
                .map_err(|e| Failure::Data(anyhow!("--settings {}: {e}", p.display())))?;
            FieldSettings::parse(&text, &p.display().to_string())
                .map_err(|e| Failure::Data(anyhow!("--settings {e}")))
        }
        None => {
            let f = field_of_args(a);
            f.validate()
                .map_err(|e| Failure::Data(anyhow!("{}: {}", flag_of(e.field), e.message)))?;
            Ok(f)
        }
    }
}

/// The locator settings of `locate`'s flags (and `--settings FILE`): the field's settings
/// built by senloc-app, as the station builds its own, and the options only the command
/// line gives.
pub(crate) fn settings_from_args(
    a: &LocateArgs,
    field: &FieldSettings,
) -> Result<LocateSettings, Failure> {
    locate_options(a)
        .settings(field)
        .map_err(|e| Failure::Data(anyhow!(e.render(option_flag))))
}

/// The flag of an option of `locate`.
fn option_flag(o: senloc_app::options::Opt) -> &'static str {
    use senloc_app::options::Opt;
    match o {
        Opt::Method => "--method",
        Opt::Bias => "--bias",
        Opt::BiasPrior => "--bias-prior",
        Opt::TrustBias => "--trust-bias",
        Opt::Loss => "--loss",
        Opt::Bins => "--bins",
        Opt::NoiseModel => "--noise-model",
        Opt::Sigma => "--sigma",
        Opt::K1 => "--k1",
        Opt::Estimate => "--estimate",
        Opt::Wind => "--wind",
        Opt::TrackSigma => "--track-sigma",
        Opt::SensorHeight => "--sensor-height",
        Opt::Residuals => "--residuals",
    }
}

/// `locate`'s own options (beyond the field's settings), as senloc-app types them.
pub(crate) fn locate_options(a: &LocateArgs) -> senloc_app::options::LocateOptions {
    use senloc_app::options::{LocateOptions, NoiseModelName, TrackSigma};
    LocateOptions {
        bias_prior: a.bias_prior,
        trust_bias: a.trust_bias,
        sigma_deg: a.sigma,
        k1_deg: a.k1,
        bins: a.bins,
        noise_model: match a.noise_model {
            NoiseArg::Constant => NoiseModelName::Constant,
            NoiseArg::Range => NoiseModelName::Range,
            NoiseArg::Elevation => NoiseModelName::Elevation,
        },
        residuals: a.residuals.is_some(),
        passes: a.passes,
        increment: a.increment,
        estimate_clock: a.model.estimates(EstimateArg::Clock),
        estimate_wind: a.model.estimates(EstimateArg::Wind),
        wind: a.model.wind,
        track_sigma: a.model.track_sigma.map(|t| match t {
            super::input::TrackSigmaArg::Metres(m) => TrackSigma::Metres(m),
            super::input::TrackSigmaArg::Hdop { uere } => TrackSigma::Hdop { uere },
        }),
        sensor_height: a.model.sensor_height,
    }
}

/// `--bias`: the degrees given, or none for `estimate` (kept in degrees, as the settings
/// give them, so that the flag and a settings file build the same bias to the bit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BiasArg(pub Option<f64>);

fn parse_bias(s: &str) -> Result<BiasArg, String> {
    if s.trim().eq_ignore_ascii_case("estimate") {
        return Ok(BiasArg(None));
    }
    match s.trim().parse::<f64>() {
        Ok(d) => match senloc_app::settings::bias_problem(d) {
            Some(m) => Err(format!("expected `estimate`; {m}")),
            None => Ok(BiasArg(Some(d))),
        },
        Err(_) => Err(format!(
            "expected `estimate` or a bias in degrees, -{MAX_BIAS_DEG} to {MAX_BIAS_DEG}"
        )),
    }
}

fn parse_prior(s: &str) -> Result<(f64, f64), String> {
    let bad = || "expected DEG,SD in degrees, e.g. 12.5,3 (SD > 0)".to_string();
    let (m, sd) = s.split_once(',').ok_or_else(bad)?;
    let m: f64 = m.trim().parse().map_err(|_| bad())?;
    let sd: f64 = sd.trim().parse().map_err(|_| bad())?;
    if !m.is_finite() || !sd.is_finite() || sd <= 0.0 || m.abs() > MAX_BIAS_DEG || sd > 1e6 {
        return Err(bad());
    }
    Ok((m.to_radians(), sd.to_radians()))
}

impl From<LossArg> for LossName {
    fn from(a: LossArg) -> Self {
        match a {
            LossArg::L2 => LossName::L2,
            LossArg::Huber => LossName::Huber,
            LossArg::Andrews => LossName::Andrews,
            LossArg::Cauchy => LossName::Cauchy,
        }
    }
}

impl From<LocateFormat> for OutputFormat {
    fn from(f: LocateFormat) -> Self {
        match f {
            LocateFormat::Json => OutputFormat::Json,
            LocateFormat::Csv => OutputFormat::Csv,
            LocateFormat::Geojson => OutputFormat::Geojson,
            LocateFormat::Kml => OutputFormat::Kml,
            LocateFormat::Table => OutputFormat::Table,
        }
    }
}

/// The CLI's words for an output error: what to give to put local metres on the earth.
pub(crate) fn output_failure(e: OutputError) -> Failure {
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
pub(crate) fn cli_hint(h: Hint) -> Option<String> {
    Some(
        match h {
            Hint::BiasPrior => "--bias-prior DEG,SD gives a compass reading",
            Hint::Residuals => "--residuals FILE shows each report's residual",
            Hint::TrustBias => "--trust-bias keeps the given bias",
            Hint::GiveBias => "--bias DEG gives it",
            Hint::RobustLoss => "--loss huber or --loss andrews",
            Hint::GiveSigma => "--sigma DEG, or a sigma column, gives the noise",
            Hint::EstimateSigma => {
                "leaving out --sigma and --k1 (and the reports' sigma column) has the noise \
                 estimated"
            }
            Hint::GiveClock => {
                "--time-offset -S corrects a clock measured S seconds late (clock_offset_s = S)"
            }
        }
        .to_string(),
    )
}

/// Refuses, before anything is read or written, outputs over the inputs or each other, and
/// a plot folder that is a file.
fn check_files(a: &LocateArgs) -> Result<(), Failure> {
    let mut inputs: Vec<(&str, &Path)> = vec![("--reports", a.input.reports.as_path())];
    inputs.extend(a.input.track.iter().map(|t| ("--track", t.as_path())));
    inputs.extend(a.settings.iter().map(|p| ("--settings", p.as_path())));
    let mut outputs: Vec<(&str, &Path)> = Vec::new();
    for (flag, p) in [
        ("--output", &a.output),
        ("--residuals", &a.residuals),
        ("--rejects", &a.input.rejects),
        ("--plot", &a.plot),
    ] {
        if let Some(p) = p {
            outputs.push((flag, p.as_path()));
        }
    }
    senloc_io::files::check_outputs(&inputs, &outputs).map_err(|e| Failure::Data(anyhow!(e)))?;
    for (flag, p) in outputs.iter().filter(|(f, _)| *f != "--plot") {
        if let Some(why) = senloc_io::files::folder_missing(p) {
            return Err(Failure::Data(anyhow!("{flag} {why}")));
        }
    }
    if let Some(dir) = &a.plot {
        // The maps' names wait for the located sensors; the folder is checked now.
        let none = senloc_plot::plot_paths(&[], dir, &senloc_plot::PlotOptions::default());
        check_plots_of(a, dir, &none)?;
    }
    Ok(())
}

/// [`super::plot::check_plots`] for `locate --plot`: the maps against the inputs and the
/// other outputs of the run.
fn check_plots_of(
    a: &LocateArgs,
    dir: &Path,
    paths: &senloc_plot::PlotPaths,
) -> Result<(), Failure> {
    let mut inputs: Vec<(&str, &Path)> = vec![("--reports", a.input.reports.as_path())];
    inputs.extend(a.input.track.iter().map(|t| ("--track", t.as_path())));
    inputs.extend(a.settings.iter().map(|p| ("--settings", p.as_path())));
    let outputs: Vec<(&str, &Path)> = [
        ("--output", &a.output),
        ("--residuals", &a.residuals),
        ("--rejects", &a.input.rejects),
    ]
    .into_iter()
    .filter_map(|(f, p)| p.as_deref().map(|p| (f, p)))
    .collect();
    super::plot::check_plots("--plot", dir, paths, &inputs, &outputs)
}

pub(crate) fn run(a: &LocateArgs) -> Result<(), Failure> {
    check_files(a)?;
    let field = field_settings(a)?;
    let settings = settings_from_args(a, &field)?;
    let mut options = a.input.load_options();
    field.apply_to(&mut options);
    options.track_sigma_from_hdop = a.model.hdop_uere();
    let format = OutputFormat::chosen(
        a.format.map(OutputFormat::from),
        a.output.is_none() && std::io::stdout().is_terminal(),
    );
    if a.rays && !format.is_geographic() {
        return Err(Failure::Data(anyhow!(
            "--rays draws bearing rays in --format geojson or kml"
        )));
    }
    let loaded = a.input.load_with(&options)?;
    if loaded.frame.is_none() && format.is_geographic() {
        return Err(output_failure(OutputError::NoOrigin { format }));
    }
    // Rendered here, once: every output, map and message below says the hints in flags.
    let done = senloc_app::locate(&loaded, &settings, a.residuals.is_some()).rendered(cli_hint);
    let plot_opts = senloc_plot::PlotOptions {
        sound_speed: settings.sound_speed(),
        failed: done.failed.clone(),
        ..senloc_plot::PlotOptions::default()
    };
    // The maps are named now that the located sensors are known, and checked before the
    // first output is written.
    if let Some(dir) = &a.plot {
        check_plots_of(a, dir, &senloc_plot::plot_paths(&done.ok, dir, &plot_opts))?;
    }
    let run = settings.run_meta(&options);
    // Streamed into the output as it is made (a large field's document is never held
    // whole); the only output error beside the writing's own, no origin for a map, was
    // refused above, before anything was written.
    super::emit_with(a.output.as_deref(), |w| {
        senloc_app::write_located(
            w,
            &loaded,
            &done,
            format,
            a.rays,
            settings.sound_speed(),
            Some(&run),
        )
        .map_err(|e| match e {
            OutputError::Io(e) => e,
            other => std::io::Error::other(other.to_string()),
        })
    })?;
    if let Some(p) = &a.input.rejects {
        let mut out = Vec::new();
        senloc_io::badrows::write_rejects_csv(
            &mut out,
            &a.input.reports.display().to_string(),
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
        let files = super::plot::write_plots(&loaded.dataset, &done.ok, None, dir, &plot_opts)?;
        eprintln!("senloc: wrote {} plots to {}", files.len(), dir.display());
    }
    for r in &done.ok {
        for w in &r.warnings {
            eprintln!("senloc: warning: sensor {}: {w}", show_value(&r.id));
        }
        for w in &r.status_reasons {
            eprintln!("senloc: sensor {} is unreliable: {w}", show_value(&r.id));
        }
    }
    report_skipped(
        &done,
        loaded.bad_rows.iter().filter(|b| b.owner.is_none()).count(),
    );
    let outcome = report_failures(&a.input.reports, &done);
    // `locate::run` is the process's last work (main exits right after it) and these hold
    // only memory: the kernel takes it back at exit at once, where freeing a large field's
    // data set block by block would run on one thread after the last byte is written.
    std::mem::forget((loaded, done));
    outcome
}

/// Sums up on standard error the reports left out, by reason, over every sensor.
pub(crate) fn report_skipped(done: &Located, unattributed_bad_rows: usize) {
    if unattributed_bad_rows > 0 {
        eprintln!(
            "senloc: skipped {unattributed_bad_rows} bad row(s) that name no sensor (see \
             unattributed_bad_rows in the output)"
        );
    }
    let mut by_reason: Vec<(String, usize, usize)> = Vec::new();
    let mut index: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
    let groups = done
        .ok
        .iter()
        .map(|r| &r.skipped)
        .chain(done.failed.iter().map(|f| &f.skipped));
    for sensor in groups {
        for g in sensor {
            match index.get(g.message.as_str()) {
                Some(&k) => {
                    by_reason[k].1 += g.count;
                    by_reason[k].2 += 1;
                }
                None => {
                    index.insert(&g.message, by_reason.len());
                    by_reason.push((g.message.clone(), g.count, 1));
                }
            }
        }
    }
    // A long list of reasons (a track of many gaps) is cut to the first twenty.
    let total: usize = by_reason.iter().map(|e| e.1).sum();
    let more = by_reason.len().saturating_sub(20);
    by_reason.truncate(20);
    if total == 0 {
        return;
    }
    eprintln!("senloc: skipped {total} report(s), each counted in its sensor's n_skipped:");
    for (message, n, sensors) in &by_reason {
        // The count is of reports, the second of the sensors they came from.
        eprintln!("senloc:   {n} report(s), from {sensors} sensor(s): {message}");
    }
    if more > 0 {
        eprintln!(
            "senloc:   ... and {more} more reasons (each sensor's skipped list has them all)"
        );
    }
}

/// Names every sensor that could not be located or is unreliable; a partial result
/// (exit 3) when any is.
pub(crate) fn report_failures(reports: &Path, done: &Located) -> Result<(), Failure> {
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
            "senloc: {}: sensor {}: {}",
            reports.display(),
            show_value(&f.id),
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
