//! The flags every command that reads a data set shares (`locate`, `crlb`, `plot`): the
//! files, the frame they go in, the time base and the sound, turned into typed options by
//! clap value parsers.

use std::path::PathBuf;

use anyhow::anyhow;
use clap::ValueEnum;
use senloc_app::options::TrackSigma;
use senloc_io::error::InputHint;
use senloc_io::time::UtcTime;
use senloc_io::{InputError, LoadError, LoadOptions, Loaded, TrackFormat};

use crate::exit::Failure;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum TrackFormatArg {
    /// GPX 1.1 (trk/trkseg/trkpt with time, ele).
    Gpx,
    /// NMEA 0183 (RMC, GGA; any talker).
    Nmea,
    /// CSV: time, x, y (m) or time, lat, lon (WGS84).
    Csv,
}

/// The reports, the tracks and how to put them in one frame and on one time base.
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct InputArgs {
    /// Reports CSV: columns sensor, time (s, or RFC 3339 UTC), bearing (deg, as reported),
    /// optional target, weight, sigma (deg), snr; `#` starts a comment line.
    #[arg(long)]
    pub reports: PathBuf,
    /// Track file: CSV (time, x, y in m, optional z, target; or time, lat, lon, optional
    /// alt, target), GPX 1.1 or NMEA 0183, chosen by content. Several files for several
    /// targets (`--track A B`, or `--track A --track B`): a file (or a GPX trk) is a
    /// target, named by its file (or trk name).
    #[arg(long, required = true, num_args = 1.., value_name = "FILE")]
    pub track: Vec<PathBuf>,
    /// Read the track files as this format instead of choosing by content.
    #[arg(long, value_enum)]
    pub track_format: Option<TrackFormatArg>,
    /// Origin of the local frame, LAT,LON in degrees (default: the centroid of the GPS
    /// tracks). With x, y tracks it places the answer on the earth. An origin more than
    /// 200 km from every GPS fix is refused (latitude and longitude swapped?).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_origin, value_name = "LAT,LON")]
    pub origin: Option<(f64, f64)>,
    /// The sensors' ground altitude (m, in the tracks' altitude datum); the target's z is
    /// its altitude minus this (default: the tracks' lowest altitude).
    #[arg(long, allow_hyphen_values = true, value_parser = finite_metres)]
    pub ground_alt: Option<f64>,
    /// Seconds added to every report time (a sensor clock that runs off).
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.0, value_parser = finite_seconds)]
    pub time_offset: f64,
    /// The UTC time (RFC 3339) of second 0 of the inputs whose times are seconds, e.g.
    /// reports in seconds beside a GPS track.
    #[arg(long, value_parser = parse_epoch)]
    pub time_epoch: Option<UtcTime>,
    /// The UTC offset of RFC 3339 times that give none, in the reports and CSV tracks (GPX
    /// times without one are UTC, as the GPX schema says): +HH:MM or -HH:MM, the hour 00 to
    /// 23 and the minute 00 to 59 (RFC 3339's time-numoffset, as inside the times), or Z.
    #[arg(long, allow_hyphen_values = true, value_parser = senloc_io::time::parse_zone)]
    pub time_zone: Option<senloc_io::time::Zone>,
    /// The longest gap (s) between track fixes the track is trusted across (default 10 for
    /// GPS tracks; x, y tracks are checked only when this is given): reports emitted in a
    /// longer gap are skipped and counted.
    #[arg(long, value_parser = positive_seconds)]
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
}

impl InputArgs {
    /// The reading options these flags ask for.
    pub(crate) fn load_options(&self) -> LoadOptions {
        LoadOptions {
            track_format: self.track_format.map(|f| match f {
                TrackFormatArg::Gpx => TrackFormat::Gpx,
                TrackFormatArg::Nmea => TrackFormat::Nmea,
                TrackFormatArg::Csv => TrackFormat::Csv,
            }),
            origin: self.origin,
            ground_alt: self.ground_alt,
            time_offset: self.time_offset,
            time_epoch: self.time_epoch,
            time_zone: self.time_zone,
            max_gap: self.max_gap,
            skip_bad_rows: self.skip_bad_rows,
            track_sigma_from_hdop: None,
        }
    }

    /// Loads the data set with `options` (these flags' own, or adjusted by the caller);
    /// the notes on the input go to standard error.
    pub(crate) fn load_with(&self, options: &LoadOptions) -> Result<Loaded, Failure> {
        let l = senloc_io::load(&self.reports, &self.track, options).map_err(load_failure)?;
        for n in &l.notes {
            eprintln!("senloc: warning: {n}");
        }
        Ok(l)
    }
}

/// The flag that gives what an input error asks for.
pub(crate) fn hint_flag(h: InputHint) -> &'static str {
    match h {
        InputHint::Origin => "--origin LAT,LON",
        InputHint::TimeEpoch => "--time-epoch RFC3339",
        InputHint::TimeZone => "--time-zone +HH:MM",
        InputHint::GroundAlt => "--ground-alt M",
        InputHint::Speed => "--speed M/S",
    }
}

/// An input error as the CLI says it: the message, and the flag that fixes it.
pub(crate) fn render_input(e: &InputError) -> String {
    match e.hint {
        Some(h) => format!("{e} ({})", hint_flag(h)),
        None => e.to_string(),
    }
}

/// An input error as a failure of bad data (exit 2), in the CLI's words.
pub(crate) fn input_failure(e: InputError) -> Failure {
    Failure::Data(anyhow!(render_input(&e)))
}

/// Every bad row of a file in the CLI's words: the count, the first
/// [`senloc_io::badrows::LISTED_BAD_ROWS`] with their line and field (and the flag a hint asks for), the rest
/// counted.
pub(crate) fn bad_rows_text(b: &senloc_io::BadRows) -> String {
    b.message_with(render_input)
}

/// The CLI's words for a data set that could not be loaded.
pub(crate) fn load_failure(e: LoadError) -> Failure {
    match e {
        LoadError::BadRows(b) => Failure::Data(anyhow!(
            "{}\ngive --skip-bad-rows to locate from the good rows (each bad one counted \
             against its sensor), and --rejects FILE to keep the bad ones with their reason",
            bad_rows_text(&b)
        )),
        LoadError::Input(e) => input_failure(e),
    }
}

/// The speed of sound, from the air temperature or given.
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct SoundArgs {
    /// Air temperature (Celsius, -90 to 70) for the speed of sound (default 15: 340.5 m/s).
    #[arg(long, conflicts_with = "sound_speed", allow_hyphen_values = true, value_parser = parse_temperature)]
    pub temperature: Option<f64>,
    /// Speed of sound (m/s), or `none` for no propagation delay (radio sensors).
    #[arg(long, value_parser = parse_sound_speed)]
    pub sound_speed: Option<f64>,
}

impl SoundArgs {
    /// The speed of sound (m/s; infinite for none).
    pub(crate) fn speed(&self) -> f64 {
        senloc_app::settings::sound_speed_of(self.sound_speed, self.temperature)
    }

    /// Whether either flag was given.
    pub(crate) fn given(&self) -> bool {
        self.sound_speed.is_some() || self.temperature.is_some()
    }
}

/// What `--estimate` adds to the unknowns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum EstimateArg {
    /// A constant offset of each sensor's clock from the track's (s).
    Clock,
    /// The wind, one for the whole field (m/s east and north).
    Wind,
}

/// The track's GPS error: metres per axis, or from the fixes' HDOP times a UERE.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum TrackSigmaArg {
    Metres(f64),
    Hdop { uere: f64 },
}

/// What the model assumes beyond the 1975 report's: the wind, the sensors' height, the
/// track's GPS error, and which of them (and the clock) are unknowns (`locate`, `crlb`).
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct ModelArgs {
    /// Add to the unknowns: `clock` (a constant offset between each sensor's clock and the
    /// track's; needs legs in different directions or at different speeds, or it is said
    /// not to be identifiable) or `wind` (one for the field, shared by its sensors, from
    /// --wind as the start; kept as given where the sensors do not fix it). Repeat for
    /// both; ml.
    #[arg(long, value_enum, value_name = "clock|wind")]
    pub estimate: Vec<EstimateArg>,
    /// The wind, E,N in m/s toward the east and north: the air carries the sound, so the
    /// sound reaches the sensor from where the wind has carried the wavefront's centre
    /// (default 0,0); ml.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_wind, value_name = "E,N")]
    pub wind: Option<[f64; 2]>,
    /// The target track's GPS error, carried into the covariance and the ellipses (a
    /// shift common to a pass, which more reports do not average out): metres per axis,
    /// or `hdop[:UERE]` for each track's rms HDOP times a user equivalent range error
    /// (default 5 m) over sqrt 2; ml.
    #[arg(long, value_parser = parse_track_sigma, value_name = "M|hdop[:UERE]")]
    pub track_sigma: Option<TrackSigmaArg>,
    /// The sensors' height (m) above the ground the track's altitude is measured from (a
    /// mast, a tree); the delay and the elevation are from there; ml.
    /// -10000 to 10000.
    #[arg(long, allow_hyphen_values = true, value_parser = sensor_height)]
    pub sensor_height: Option<f64>,
}

impl ModelArgs {
    pub(crate) fn estimates(&self, e: EstimateArg) -> bool {
        self.estimate.contains(&e)
    }

    /// The UERE to take the tracks' errors from their HDOP, where asked.
    pub(crate) fn hdop_uere(&self) -> Option<f64> {
        match self.track_sigma {
            Some(TrackSigmaArg::Hdop { uere }) => Some(uere),
            _ => None,
        }
    }
}

pub(crate) fn parse_wind(s: &str) -> Result<[f64; 2], String> {
    let bad = || "expected E,N in m/s, e.g. 3,-1.5 (each within 100)".to_string();
    let (e, n) = s.split_once(',').ok_or_else(bad)?;
    let e: f64 = e.trim().parse().map_err(|_| bad())?;
    let n: f64 = n.trim().parse().map_err(|_| bad())?;
    match senloc_app::options::wind_problem([e, n]) {
        Some(m) => Err(m),
        None => Ok([e, n]),
    }
}

fn parse_track_sigma(s: &str) -> Result<TrackSigmaArg, String> {
    let bad = || {
        "expected metres per axis (0 to 1000, e.g. 3), or hdop or hdop:UERE (UERE in m, \
         0.1 to 100, e.g. hdop:5)"
            .to_string()
    };
    let t = s.trim();
    if let Some(rest) = t.strip_prefix("hdop").or_else(|| t.strip_prefix("HDOP")) {
        let uere = match rest.strip_prefix(':') {
            Some(u) => u.trim().parse::<f64>().map_err(|_| bad())?,
            None if rest.is_empty() => senloc_io::DEFAULT_UERE_M,
            None => return Err(bad()),
        };
        return match senloc_app::options::track_sigma_problem(TrackSigma::Hdop { uere }) {
            Some(m) => Err(m),
            None => Ok(TrackSigmaArg::Hdop { uere }),
        };
    }
    match t.parse::<f64>() {
        Ok(m) => match senloc_app::options::track_sigma_problem(TrackSigma::Metres(m)) {
            Some(why) => Err(why),
            None => Ok(TrackSigmaArg::Metres(m)),
        },
        Err(_) => Err(bad()),
    }
}

fn parse_origin(s: &str) -> Result<(f64, f64), String> {
    senloc_io::geo::parse_lat_lon(s)
}

pub(crate) fn number(s: &str) -> Result<f64, String> {
    s.trim()
        .parse::<f64>()
        .map_err(|_| format!("'{}' is not a number", senloc_io::error::show_value(s)))
}

fn finite_metres(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    match senloc_app::settings::ground_alt_problem(v) {
        Some(m) => Err(m),
        None => Ok(v),
    }
}

pub(crate) fn sensor_height(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    match senloc_core::ml::sensor_height_problem(v) {
        Some(m) => Err(m),
        None => Ok(v),
    }
}

pub(crate) fn finite_seconds(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    match senloc_app::options::time_offset_problem(v) {
        Some(m) => Err(m),
        None => Ok(v),
    }
}

fn positive_seconds(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    match senloc_app::options::max_gap_problem(v) {
        Some(m) => Err(m),
        None => Ok(v),
    }
}

fn parse_epoch(s: &str) -> Result<UtcTime, String> {
    senloc_io::time::parse_rfc3339(s)
}

fn parse_temperature(s: &str) -> Result<f64, String> {
    let t = number(s)?;
    match senloc_app::settings::temperature_problem(t) {
        Some(m) => Err(m),
        None => Ok(t),
    }
}

fn parse_sound_speed(s: &str) -> Result<f64, String> {
    if s.trim().eq_ignore_ascii_case("none") {
        return Ok(f64::INFINITY);
    }
    match s.trim().parse::<f64>() {
        // `inf` is no speed: `none` says no propagation delay.
        Ok(c) if c.is_finite() => match senloc_app::settings::sound_speed_problem(c) {
            Some(m) => Err(format!("{m}, or `none`")),
            None => Ok(c),
        },
        Ok(_) | Err(_) => Err("expected a speed in m/s or `none`".into()),
    }
}
