//! The located sensors in every output format: JSON, CSV, GeoJSON and KML, with the rays
//! and the run's metadata.

use senloc_core::{Track, Trajectory};
use senloc_io::gis::{GisInput, LocalRay};
use senloc_io::{Dataset, Loaded, OriginMeta, ResultsMeta, RunMeta};

use crate::pipeline::Located;

/// The formats results are written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResultFormat {
    /// JSON: sensors, failed, and the time base, origin and input warnings when present.
    Json,
    /// CSV: one row per sensor.
    Csv,
    /// A GeoJSON FeatureCollection (RFC 7946): sensors, 95% ellipses, rays, tracks.
    Geojson,
    /// KML for Google Earth: the same features.
    Kml,
}

impl ResultFormat {
    /// Whether the format places the sensors on the earth (and so needs a frame).
    pub fn is_geographic(self) -> bool {
        matches!(self, ResultFormat::Geojson | ResultFormat::Kml)
    }
    /// The format's name, as the outputs and messages give it.
    pub fn name(self) -> &'static str {
        match self {
            ResultFormat::Json => "json",
            ResultFormat::Csv => "csv",
            ResultFormat::Geojson => "geojson",
            ResultFormat::Kml => "kml",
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
    NoOrigin { format: ResultFormat },
    /// Writing into the buffer failed.
    #[error("formatting the results: {0}")]
    Io(#[from] std::io::Error),
}

/// Each report's bearing ray for the GIS files: from the estimated sensor along the
/// reported bearing less the frame bias, as long as the horizontal range to the target at
/// its (approximate) emission time.
pub fn rays(ds: &Dataset, done: &Located, sound_speed: f64) -> Vec<LocalRay> {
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
    }
}

/// Formats the results of a loaded data set in any of the formats; `with_rays` adds the
/// bearing rays to the GIS formats.
pub fn format_located(
    l: &Loaded,
    done: &Located,
    format: ResultFormat,
    with_rays: bool,
    sound_speed: f64,
    run: Option<&RunMeta>,
) -> Result<Vec<u8>, OutputError> {
    let meta = results_meta(l, run);
    let mut buf = Vec::new();
    match format {
        ResultFormat::Json => {
            senloc_io::write_results_json_meta(&mut buf, &done.ok, &done.failed, &meta)?
        }
        ResultFormat::Csv => senloc_io::write_results_csv(&mut buf, &done.ok, &done.failed)?,
        ResultFormat::Geojson | ResultFormat::Kml => {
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
            let g = GisInput {
                frame,
                sensors: &done.ok,
                failed: &done.failed,
                rays: &ray_list,
                tracks: &tracks,
                meta: &meta,
            };
            if format == ResultFormat::Kml {
                senloc_io::gis::write_kml(&mut buf, &g)?
            } else {
                senloc_io::gis::write_geojson(&mut buf, &g)?
            }
        }
    }
    Ok(buf)
}
