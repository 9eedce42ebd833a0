//! The located sensors in every output format: JSON, CSV, GeoJSON and KML, with the rays
//! and the run's metadata.

use senloc_core::{Track, Trajectory};
use senloc_io::gis::{GisInput, LocalRay};
use senloc_io::{Dataset, Loaded, OriginMeta, ResultsMeta, RunMeta};

use crate::pipeline::Located;
use crate::table::{Align, TextTable, decimals_for};
use senloc_core::fmt::significant;

/// The formats answers are written in, located sensors (`locate`, the station) and
/// emitter fixes (`fix`) alike.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputFormat {
    /// JSON: the answers, the failed ones, and the run's record (time base, origin, input
    /// warnings; a fix's summary).
    Json,
    /// CSV: one row per answer.
    Csv,
    /// A GeoJSON FeatureCollection (RFC 7946): points, 95% ellipses, rays (and a locate's
    /// tracks).
    Geojson,
    /// KML for Google Earth: the same features (failed fixes as placemarks without a place).
    Kml,
    /// A table for a terminal: id, position, bias, 95% ellipse, status, with the
    /// warnings and reasons as numbered notes below.
    Table,
}

impl OutputFormat {
    /// The format asked for, else the table where the answers go to a terminal and JSON
    /// where they go to a file or a pipe.
    pub fn chosen(asked: Option<OutputFormat>, to_terminal: bool) -> OutputFormat {
        match asked {
            Some(f) => f,
            None if to_terminal => OutputFormat::Table,
            None => OutputFormat::Json,
        }
    }

    /// Whether the format places the sensors on the earth (and so needs a frame).
    pub fn is_geographic(self) -> bool {
        matches!(self, OutputFormat::Geojson | OutputFormat::Kml)
    }
    /// The format's name, as the outputs and messages give it.
    pub fn name(self) -> &'static str {
        match self {
            OutputFormat::Json => "json",
            OutputFormat::Csv => "csv",
            OutputFormat::Geojson => "geojson",
            OutputFormat::Kml => "kml",
            OutputFormat::Table => "table",
        }
    }
}

/// Why results could not be formatted.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A geographic format was asked of a data set in local metres with no origin.
    #[error(
        "{} places the sensors on the earth, but the tracks give x, y in local metres and no \
         origin ties them to the earth",
        format.name()
    )]
    NoOrigin { format: OutputFormat },
    /// Writing into the buffer failed.
    #[error("formatting the results: {0}")]
    Io(#[from] std::io::Error),
}

/// Each report's bearing ray for the GIS files: from the estimated sensor along the
/// reported bearing less the frame bias, as long as the horizontal range to the target at
/// its (approximate) emission time.
pub fn rays(ds: &Dataset, done: &Located, sound_speed: f64) -> Vec<LocalRay> {
    rays_of(ds, done, sound_speed, None)
}

/// The rays of [`rays`] for each located sensor's `n` latest reports only (by reception
/// time, over all its targets), oldest first: what a live map draws, at a cost that does
/// not grow with the sensors' stored reports.
pub fn latest_rays(ds: &Dataset, done: &Located, sound_speed: f64, n: usize) -> Vec<LocalRay> {
    rays_of(ds, done, sound_speed, Some(n))
}

fn rays_of(ds: &Dataset, done: &Located, sound_speed: f64, latest: Option<usize>) -> Vec<LocalRay> {
    // One lookup per located sensor: a search through the sensors for each would be
    // quadratic in their number.
    let index: std::collections::HashMap<&str, &senloc_io::SensorReports> =
        ds.sensors.iter().map(|s| (s.id.as_str(), s)).collect();
    let mut out = Vec::new();
    for r in &done.ok {
        let Some(sensor) = index.get(r.id.as_str()) else {
            continue;
        };
        let bias = (r.bias_deg - r.convergence_deg.unwrap_or(0.0)).to_radians();
        let first = out.len();
        for p in &sensor.passes {
            let Some((target, track)) = ds.tracks.get(p.track_index) else {
                continue;
            };
            // Each pass is in time order: its latest reports are its last.
            let skip = latest.map_or(0, |n| p.reports.len().saturating_sub(n));
            for o in &p.reports[skip..] {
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
        if let Some(n) = latest {
            let mine = &mut out[first..];
            mine.sort_by(|a, b| a.time.total_cmp(&b.time));
            let cut = mine.len().saturating_sub(n);
            out.drain(first..first + cut);
        }
    }
    out
}

/// The time base, origin and input notes of a loaded data set, and the record of the run
/// when given, for the outputs.
pub fn results_meta(l: &Loaded, run: Option<&RunMeta>) -> ResultsMeta {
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
        run: run.cloned(),
        unattributed_bad_rows: l.bad_rows.iter().filter(|b| b.owner.is_none()).count(),
        wind: None,
        calibration: None,
    }
}

/// Formats the results of a loaded data set in any of the formats; `with_rays` adds the
/// bearing rays to the GIS formats.
pub fn format_located(
    l: &Loaded,
    done: &Located,
    format: OutputFormat,
    with_rays: bool,
    sound_speed: f64,
    run: Option<&RunMeta>,
) -> Result<Vec<u8>, OutputError> {
    let mut buf = Vec::new();
    write_located(&mut buf, l, done, format, with_rays, sound_speed, run)?;
    Ok(buf)
}

/// GIS features made before ([`senloc_io::gis::MadeFeatures`]) that a document copies
/// rather than makes again.
#[derive(Debug, Clone, Copy, Default)]
pub struct MadeBefore<'a> {
    /// `sensors[i]` for `done.ok[i]`.
    pub sensors: &'a [Option<&'a senloc_io::gis::MadeFeatures>],
    /// Tracks by target name ([`senloc_io::gis::MadeFeatures::track`]): used where they
    /// have the track's points.
    pub tracks: &'a [(&'a str, &'a senloc_io::gis::MadeFeatures)],
}

/// [`format_located`] with the GIS features of some located sensors and tracks made
/// before ([`MadeBefore`]): the same bytes, what was made before copied rather than made
/// again.
pub fn format_located_made(
    l: &Loaded,
    done: &Located,
    format: OutputFormat,
    with_rays: bool,
    sound_speed: f64,
    run: Option<&RunMeta>,
    made: &MadeBefore<'_>,
) -> Result<Vec<u8>, OutputError> {
    let mut buf = Vec::new();
    write_located_made(&mut buf, l, done, format, with_rays, sound_speed, run, made)?;
    Ok(buf)
}

/// [`format_located`] written to `buf` as it is made: a large field's document is never
/// held whole (the CLI streams it into its output file).
pub fn write_located(
    buf: &mut dyn std::io::Write,
    l: &Loaded,
    done: &Located,
    format: OutputFormat,
    with_rays: bool,
    sound_speed: f64,
    run: Option<&RunMeta>,
) -> Result<(), OutputError> {
    write_located_made(
        buf,
        l,
        done,
        format,
        with_rays,
        sound_speed,
        run,
        &MadeBefore::default(),
    )
}

/// [`format_located_made`] written to `buf` as it is made: the one body of every results
/// writer here.
#[allow(clippy::too_many_arguments)]
fn write_located_made(
    mut buf: &mut dyn std::io::Write,
    l: &Loaded,
    done: &Located,
    format: OutputFormat,
    with_rays: bool,
    sound_speed: f64,
    run: Option<&RunMeta>,
    made: &MadeBefore<'_>,
) -> Result<(), OutputError> {
    let mut meta = results_meta(l, run);
    meta.wind = done.wind.clone();
    match format {
        OutputFormat::Json => {
            senloc_io::write_results_json_meta(&mut buf, &done.ok, &done.failed, &meta)?
        }
        OutputFormat::Csv => senloc_io::write_results_csv(&mut buf, &done.ok, &done.failed)?,
        OutputFormat::Table => buf.write_all(located_table(done).as_bytes())?,
        OutputFormat::Geojson | OutputFormat::Kml => {
            let Some(frame) = &l.frame else {
                return Err(OutputError::NoOrigin { format });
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
            let made_tracks: Vec<Option<&senloc_io::gis::MadeFeatures>> = tracks
                .iter()
                .map(|(name, _)| made.tracks.iter().find(|(n, _)| n == name).map(|(_, m)| *m))
                .collect();
            let g = GisInput {
                frame,
                sensors: &done.ok,
                failed: &done.failed,
                rays: &ray_list,
                tracks: &tracks,
                meta: &meta,
                made: made.sensors,
                made_tracks: &made_tracks,
            };
            if format == OutputFormat::Kml {
                senloc_io::gis::write_kml(&mut buf, &g)?
            } else {
                senloc_io::gis::write_geojson(&mut buf, &g)?
            }
        }
    }
    Ok(())
}

/// A rounded number never shows as "-0.000".
fn no_negative_zero(s: String) -> String {
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

/// The located sensors as a table for a terminal, as the demo prints them: id, position
/// (x, y, or latitude and longitude on the earth) to a tenth of its standard deviation,
/// bias, 95% ellipse, status; warnings, reasons and errors as numbered notes below.
pub fn located_table(done: &Located) -> String {
    let geo = done.ok.iter().any(|r| r.lat.is_some());
    let (a, b) = if geo { ("lat", "lon") } else { ("x m", "y m") };
    // The clock offset's column only where one was estimated: the common case stays narrow.
    let clock = done.ok.iter().any(|r| r.clock_offset_s.is_some());
    let mut columns = vec![
        ("sensor", Align::Left),
        ("n", Align::Right),
        (a, Align::Right),
        (b, Align::Right),
        ("bias deg", Align::Right),
        ("95% ellipse m", Align::Right),
        ("at deg", Align::Right),
        ("status", Align::Left),
        ("notes", Align::Left),
    ];
    const CLOCK_AT: usize = 5;
    if clock {
        columns.insert(CLOCK_AT, ("clock s", Align::Right));
    }
    let mut t = TextTable::new(&columns);
    let mut notes: Vec<String> = Vec::new();
    let mut note = |text: String| {
        notes.push(text);
        format!("[{}]", notes.len())
    };
    for r in &done.ok {
        let sd = r.sd_x.zip(r.sd_y).map(|(a, b)| a.min(b));
        let d = decimals_for(sd);
        let (p, q) = match (r.lat, r.lon) {
            (Some(lat), Some(lon)) => (
                format!("{lat:.*}", (d + 5).min(8)),
                format!("{lon:.*}", (d + 5).min(8)),
            ),
            _ => (format!("{:.*}", d, r.x), format!("{:.*}", d, r.y)),
        };
        let bias_d = r.sd_bias_deg.map_or(2, |s| decimals_for(Some(s)).max(1));
        let (ell, at) = match r.ellipse95 {
            Some(e) => (
                format!(
                    "{} x {}",
                    significant(e.semi_major_m, 3),
                    significant(e.semi_minor_m, 3)
                ),
                format!("{:.0}", e.orientation_deg),
            ),
            None => ("-".into(), "-".into()),
        };
        let mut marks = Vec::new();
        let reasons = r.status_reasons.iter().map(ToString::to_string);
        for w in reasons.chain(r.warnings.iter().map(ToString::to_string)) {
            marks.push(note(format!("{}: {w}", r.id)));
        }
        if r.n_skipped > 0 {
            let why: Vec<String> = r
                .skipped
                .iter()
                .map(|g| format!("{} {}", g.count, g.message))
                .collect();
            marks.push(note(format!(
                "{}: {} report(s) skipped: {}",
                r.id,
                r.n_skipped,
                why.join("; ")
            )));
        }
        let mut row = vec![
            r.id.clone(),
            r.n_reports.to_string(),
            p,
            q,
            no_negative_zero(format!("{:.*}", bias_d, r.bias_deg)),
            ell,
            at,
            r.status.as_str().into(),
            marks.join(" "),
        ];
        if clock {
            let c = match (r.clock_offset_s, r.sd_clock_s) {
                (Some(c), sd) => no_negative_zero(format!("{c:.*}", decimals_for(sd))),
                (None, _) => "-".into(),
            };
            row.insert(CLOCK_AT, c);
        }
        t.push(row);
    }
    for f in &done.failed {
        let mark = note(format!("{}: {}", f.id, f.error));
        let mut row = vec![
            f.id.clone(),
            f.n_reports.to_string(),
            "-".into(),
            "-".into(),
            "-".into(),
            "-".into(),
            "-".into(),
            "failed".into(),
            mark,
        ];
        if clock {
            row.insert(CLOCK_AT, "-".into());
        }
        t.push(row);
    }
    let unreliable = done
        .ok
        .iter()
        .filter(|r| r.status == senloc_io::Status::Unreliable)
        .count();
    let mut out = t.render();
    out.push_str(&format!(
        "\n{} sensors: {} located, {} unreliable, {} failed. 95% ellipse: semi-axes (m) and the \
         compass direction of the major axis. Bias: reported minus true bearing{}.\n",
        done.ok.len() + done.failed.len(),
        done.ok.len() - unreliable,
        unreliable,
        done.failed.len(),
        if geo { ", against true north" } else { "" }
    ));
    if clock {
        out.push_str("Clock: the reports' clock minus the track's.\n");
    }
    if let Some(w) = &done.wind {
        match (w.sd_east_m_s, w.sd_north_m_s) {
            (Some(se), Some(sn)) => out.push_str(&format!(
                "Wind (estimated from {} sensors): {} ± {} m/s east, {} ± {} m/s north.\n",
                w.sensors,
                significant(w.east_m_s, 3),
                significant(se, 2),
                significant(w.north_m_s, 3),
                significant(sn, 2)
            )),
            _ => out.push_str(&format!(
                "Wind: {}\n",
                w.note.as_deref().unwrap_or("taken as given")
            )),
        }
    }
    if !notes.is_empty() {
        out.push('\n');
        for (k, n) in notes.iter().enumerate() {
            // Shown like the table's cells: an id's control characters escaped.
            out.push_str(&format!("[{}] {}\n", k + 1, senloc_io::error::visible(n)));
        }
    }
    out
}
