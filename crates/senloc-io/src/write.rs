//! Writers: reports, tracks and simulated truth as CSV that the readers take back, and the
//! located sensors as JSON or CSV.
//!
//! Floats are written with Rust's `{}` (shortest text that reads back to the same value),
//! so files round-trip exactly.

use std::io::{self, Write};

use senloc_core::SampledTrack;
use serde::Serialize;

use crate::reports::ReportRow;

/// The true position and bias of a simulated sensor.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TruthRow {
    pub sensor: String,
    pub x: f64,
    pub y: f64,
    pub bias_deg: f64,
}

/// One located sensor. The field names are a public contract (JSON keys and CSV columns):
/// add fields, never rename them.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SensorResult {
    pub id: String,
    pub x: f64,
    pub y: f64,
    pub bias_deg: f64,
    pub n_reports: usize,
    pub method: String,
    pub bias_estimated: bool,
    pub bias_spread_deg: Option<f64>,
    pub n_triplets: Option<usize>,
    pub increments: Option<Vec<usize>>,
    pub passes: Option<usize>,
    /// Standard deviations (m) and covariance (m^2) of the position; ml only.
    pub sd_x: Option<f64>,
    pub sd_y: Option<f64>,
    pub cov_xy: Option<f64>,
    /// Standard deviation of the bias (degrees); ml with the bias estimated.
    pub sd_bias_deg: Option<f64>,
    pub ellipse95: Option<Ellipse95>,
    /// Bearing noise (degrees): estimated from the residuals, or the reports' own.
    pub sigma_deg: Option<f64>,
    pub rms_residual_deg: Option<f64>,
    pub iterations: Option<usize>,
    pub converged: Option<bool>,
    /// Things about the fit a user should act on; empty when there are none.
    pub warnings: Vec<String>,
    /// WGS84 latitude and longitude of the sensor (degrees), when the data set is on the
    /// earth (WGS84 tracks, or `--origin`); left out of the JSON otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lat: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lon: Option<f64>,
    /// The origin of the local frame x, y are in (degrees).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub origin_lat: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub origin_lon: Option<f64>,
    /// The sensors' ground altitude (m, in the tracks' datum): the height of the frame's
    /// origin, z = 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ground_alt_m: Option<f64>,
    /// Grid azimuth of true north at the sensor (degrees, clockwise from the frame's y
    /// axis). On the earth `bias_deg` is against true north: the bias in the frame is
    /// `bias_deg - convergence_deg`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub convergence_deg: Option<f64>,
    /// The UTC time of second 0 of the data set's times (RFC 3339), when it has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_epoch: Option<String>,
}

/// What the whole answer was computed in, written beside the sensors in JSON (and in the
/// GIS files); each part is left out when absent.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ResultsMeta {
    /// The UTC time of second 0 (RFC 3339).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_epoch: Option<String>,
    /// How the epoch was chosen.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_epoch_source: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub origin: Option<OriginMeta>,
    /// What was skipped or assumed in reading the inputs.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub input_warnings: Vec<String>,
}

/// The local frame's origin.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OriginMeta {
    pub lat: f64,
    pub lon: f64,
    /// The sensors' ground altitude: target z is its altitude minus this.
    pub ground_alt_m: f64,
    /// How the origin was chosen ("--origin", "the centroid of the track samples").
    pub source: String,
}

/// The 95% error ellipse of a position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ellipse95 {
    pub semi_major_m: f64,
    pub semi_minor_m: f64,
    /// Compass direction of the major axis, degrees in [0, 180).
    pub orientation_deg: f64,
}

/// A sensor that could not be located, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorFailure {
    pub id: String,
    pub error: String,
}

fn csv_writer<W: Write>(w: W) -> csv::Writer<W> {
    csv::WriterBuilder::new().has_headers(false).from_writer(w)
}

/// Writes reports in the reports CSV format; an absent target is written as "1", the name
/// an unnamed track's target gets.
/// A `sigma` column is written when any row has one.
pub fn write_reports_csv<W: Write>(w: W, rows: &[ReportRow]) -> io::Result<()> {
    let mut out = csv_writer(w);
    let with_sigma = rows.iter().any(|r| r.sigma_deg.is_some());
    let mut header = vec!["sensor", "target", "time", "bearing", "weight"];
    if with_sigma {
        header.push("sigma");
    }
    out.write_record(&header)?;
    for r in rows {
        let mut rec = vec![
            r.sensor.clone(),
            r.target.clone().unwrap_or_else(|| "1".into()),
            r.time.to_string(),
            r.bearing_deg.to_string(),
            r.weight.to_string(),
        ];
        if with_sigma {
            rec.push(opt(r.sigma_deg));
        }
        out.write_record(&rec)?;
    }
    out.flush()
}

/// One report's fit, for `--residuals`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResidualRow {
    pub sensor: String,
    pub target: String,
    pub time: f64,
    pub residual_deg: f64,
    pub weight: f64,
    pub outlier: bool,
}

/// Writes the per-report residuals: `sensor,target,time,residual_deg,weight,outlier`.
pub fn write_residuals_csv<W: Write>(w: W, rows: &[ResidualRow]) -> io::Result<()> {
    let mut out = csv_writer(w);
    out.write_record([
        "sensor",
        "target",
        "time",
        "residual_deg",
        "weight",
        "outlier",
    ])?;
    for r in rows {
        out.write_record([
            r.sensor.as_str(),
            r.target.as_str(),
            &r.time.to_string(),
            &r.residual_deg.to_string(),
            &r.weight.to_string(),
            &r.outlier.to_string(),
        ])?;
    }
    out.flush()
}

/// Writes named tracks in the track CSV format.
pub fn write_track_csv<W: Write>(w: W, tracks: &[(String, SampledTrack)]) -> io::Result<()> {
    let mut out = csv_writer(w);
    out.write_record(["target", "time", "x", "y", "z"])?;
    for (id, track) in tracks {
        for s in track.samples() {
            out.write_record([
                id.as_str(),
                &s.t.to_string(),
                &s.x.to_string(),
                &s.y.to_string(),
                &s.z.to_string(),
            ])?;
        }
    }
    out.flush()
}

/// Writes the true sensor positions and biases of a simulation.
pub fn write_truth_csv<W: Write>(w: W, rows: &[TruthRow]) -> io::Result<()> {
    let mut out = csv_writer(w);
    out.write_record(["sensor", "x", "y", "bias_deg"])?;
    for r in rows {
        out.write_record([
            r.sensor.as_str(),
            &r.x.to_string(),
            &r.y.to_string(),
            &r.bias_deg.to_string(),
        ])?;
    }
    out.flush()
}

#[derive(Serialize)]
struct Results<'a> {
    sensors: &'a [SensorResult],
    failed: &'a [SensorFailure],
    #[serde(flatten)]
    meta: &'a ResultsMeta,
}

/// Writes `{"sensors": [...], "failed": [...]}`, pretty-printed, with a final newline.
pub fn write_results_json<W: Write>(
    w: W,
    ok: &[SensorResult],
    failed: &[SensorFailure],
) -> io::Result<()> {
    write_results_json_meta(w, ok, failed, &ResultsMeta::default())
}

/// [`write_results_json`] with the time base, origin and input warnings after `failed`.
pub fn write_results_json_meta<W: Write>(
    mut w: W,
    ok: &[SensorResult],
    failed: &[SensorFailure],
    meta: &ResultsMeta,
) -> io::Result<()> {
    serde_json::to_writer_pretty(
        &mut w,
        &Results {
            sensors: ok,
            failed,
            meta,
        },
    )?;
    writeln!(w)?;
    w.flush()
}

fn opt<T: ToString>(v: Option<T>) -> String {
    v.map(|v| v.to_string()).unwrap_or_default()
}

/// Writes one row per located sensor; `increments` are joined by ';', warnings by ' | ',
/// the ellipse is flattened into `ellipse95_*` columns, absent values are empty.
/// Columns `lat`, `lon`, `origin_lat`, `origin_lon`, `ground_alt_m`, `convergence_deg`
/// follow when any sensor is on the earth, and `time_epoch` when any has one.
pub fn write_results_csv<W: Write>(w: W, ok: &[SensorResult]) -> io::Result<()> {
    let mut out = csv_writer(w);
    let geo = ok.iter().any(|r| r.lat.is_some());
    let epoch = ok.iter().any(|r| r.time_epoch.is_some());
    let mut header = vec![
        "id",
        "x",
        "y",
        "bias_deg",
        "n_reports",
        "method",
        "bias_estimated",
        "bias_spread_deg",
        "n_triplets",
        "increments",
        "passes",
        "sd_x",
        "sd_y",
        "cov_xy",
        "sd_bias_deg",
        "ellipse95_semi_major_m",
        "ellipse95_semi_minor_m",
        "ellipse95_orientation_deg",
        "sigma_deg",
        "rms_residual_deg",
        "iterations",
        "converged",
        "warnings",
    ];
    if geo {
        header.extend([
            "lat",
            "lon",
            "origin_lat",
            "origin_lon",
            "ground_alt_m",
            "convergence_deg",
        ]);
    }
    if epoch {
        header.push("time_epoch");
    }
    out.write_record(&header)?;
    for r in ok {
        let increments = r
            .increments
            .as_ref()
            .map(|v| v.iter().map(usize::to_string).collect::<Vec<_>>().join(";"));
        let mut rec = vec![
            r.id.clone(),
            r.x.to_string(),
            r.y.to_string(),
            r.bias_deg.to_string(),
            r.n_reports.to_string(),
            r.method.clone(),
            r.bias_estimated.to_string(),
            opt(r.bias_spread_deg),
            opt(r.n_triplets),
            increments.unwrap_or_default(),
            opt(r.passes),
            opt(r.sd_x),
            opt(r.sd_y),
            opt(r.cov_xy),
            opt(r.sd_bias_deg),
            opt(r.ellipse95.map(|e| e.semi_major_m)),
            opt(r.ellipse95.map(|e| e.semi_minor_m)),
            opt(r.ellipse95.map(|e| e.orientation_deg)),
            opt(r.sigma_deg),
            opt(r.rms_residual_deg),
            opt(r.iterations),
            opt(r.converged),
            r.warnings.join(" | "),
        ];
        if geo {
            rec.extend([
                opt(r.lat),
                opt(r.lon),
                opt(r.origin_lat),
                opt(r.origin_lon),
                opt(r.ground_alt_m),
                opt(r.convergence_deg),
            ]);
        }
        if epoch {
            rec.push(r.time_epoch.clone().unwrap_or_default());
        }
        out.write_record(&rec)?;
    }
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(id: &str, full: bool) -> SensorResult {
        SensorResult {
            id: id.into(),
            x: 2500.125,
            y: -0.1,
            bias_deg: 1.5,
            n_reports: 48,
            method: "classic".into(),
            bias_estimated: full,
            bias_spread_deg: full.then_some(0.25),
            n_triplets: full.then_some(12),
            increments: full.then(|| vec![13, 14]),
            passes: full.then_some(2),
            ellipse95: full.then_some(Ellipse95 {
                semi_major_m: 3.0,
                semi_minor_m: 1.0,
                orientation_deg: 45.0,
            }),
            warnings: if full {
                vec!["a".into(), "b".into()]
            } else {
                vec![]
            },
            ..SensorResult::default()
        }
    }

    #[test]
    fn results_csv() {
        let mut buf = Vec::new();
        write_results_csv(&mut buf, &[result("s1", true), result("s,2", false)]).unwrap();
        assert_eq!(
            String::from_utf8(buf).unwrap(),
            "id,x,y,bias_deg,n_reports,method,bias_estimated,bias_spread_deg,n_triplets,\
             increments,passes,sd_x,sd_y,cov_xy,sd_bias_deg,ellipse95_semi_major_m,\
             ellipse95_semi_minor_m,ellipse95_orientation_deg,sigma_deg,rms_residual_deg,\
             iterations,converged,warnings\n\
             s1,2500.125,-0.1,1.5,48,classic,true,0.25,12,13;14,2,,,,,3,1,45,,,,,a | b\n\
             \"s,2\",2500.125,-0.1,1.5,48,classic,false,,,,,,,,,,,,,,,,\n"
        );
    }

    #[test]
    fn results_json_has_every_field() {
        let mut buf = Vec::new();
        write_results_json(&mut buf, &[result("s1", false)], &[]).unwrap();
        let text = String::from_utf8(buf).unwrap();
        assert!(text.ends_with("}\n"));
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["failed"], serde_json::json!([]));
        let s = &v["sensors"][0];
        assert_eq!(s["bias_spread_deg"], serde_json::Value::Null);
        assert_eq!(s["increments"], serde_json::Value::Null);
        assert_eq!(s.as_object().map(|o| o.len()), Some(21));
        assert_eq!(s["warnings"], serde_json::json!([]));
        assert_eq!(s["ellipse95"], serde_json::Value::Null);
    }

    #[test]
    fn truth_csv() {
        let mut buf = Vec::new();
        let rows = [TruthRow {
            sensor: "s1".into(),
            x: 1.0,
            y: 2.5,
            bias_deg: -3.0,
        }];
        write_truth_csv(&mut buf, &rows).unwrap();
        assert_eq!(
            String::from_utf8(buf).unwrap(),
            "sensor,x,y,bias_deg\ns1,1,2.5,-3\n"
        );
    }

    #[test]
    fn geodetic_fields_only_when_present() {
        let mut r = result("s1", false);
        r.lat = Some(45.5);
        r.lon = Some(7.25);
        r.origin_lat = Some(45.0);
        r.origin_lon = Some(7.0);
        r.ground_alt_m = Some(300.0);
        r.convergence_deg = Some(-0.1);
        r.time_epoch = Some("2024-05-14T09:30:00Z".into());
        let mut buf = Vec::new();
        write_results_csv(&mut buf, &[r.clone(), result("s2", false)]).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let mut lines = text.lines();
        assert!(lines.next().unwrap().ends_with(
            ",warnings,lat,lon,origin_lat,origin_lon,ground_alt_m,convergence_deg,time_epoch"
        ));
        assert!(
            lines
                .next()
                .unwrap()
                .ends_with(",,45.5,7.25,45,7,300,-0.1,2024-05-14T09:30:00Z")
        );
        assert!(lines.next().unwrap().ends_with(",,,,,,,,"));
        let meta = ResultsMeta {
            time_epoch: r.time_epoch.clone(),
            input_warnings: vec!["w".into()],
            ..ResultsMeta::default()
        };
        let mut buf = Vec::new();
        write_results_json_meta(&mut buf, &[r], &[], &meta).unwrap();
        let v: serde_json::Value = serde_json::from_slice(&buf).unwrap();
        assert_eq!(v["sensors"][0].as_object().map(|o| o.len()), Some(28));
        assert_eq!(v["sensors"][0]["lat"], 45.5);
        assert_eq!(v["time_epoch"], "2024-05-14T09:30:00Z");
        assert_eq!(v["input_warnings"], serde_json::json!(["w"]));
        assert!(v.get("origin").is_none());
    }
}
