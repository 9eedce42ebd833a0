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
#[derive(Debug, Clone, PartialEq, Serialize)]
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
pub fn write_reports_csv<W: Write>(w: W, rows: &[ReportRow]) -> io::Result<()> {
    let mut out = csv_writer(w);
    out.write_record(["sensor", "target", "time", "bearing", "weight"])?;
    for r in rows {
        out.write_record([
            r.sensor.as_str(),
            r.target.as_deref().unwrap_or("1"),
            &r.time.to_string(),
            &r.bearing_deg.to_string(),
            &r.weight.to_string(),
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
}

/// Writes `{"sensors": [...], "failed": [...]}`, pretty-printed, with a final newline.
pub fn write_results_json<W: Write>(
    mut w: W,
    ok: &[SensorResult],
    failed: &[SensorFailure],
) -> io::Result<()> {
    serde_json::to_writer_pretty(
        &mut w,
        &Results {
            sensors: ok,
            failed,
        },
    )?;
    writeln!(w)?;
    w.flush()
}

fn opt<T: ToString>(v: Option<T>) -> String {
    v.map(|v| v.to_string()).unwrap_or_default()
}

/// Writes one row per located sensor; `increments` are joined by ';', absent values are
/// empty.
pub fn write_results_csv<W: Write>(w: W, ok: &[SensorResult]) -> io::Result<()> {
    let mut out = csv_writer(w);
    out.write_record([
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
    ])?;
    for r in ok {
        let increments = r
            .increments
            .as_ref()
            .map(|v| v.iter().map(usize::to_string).collect::<Vec<_>>().join(";"));
        out.write_record([
            r.id.as_str(),
            &r.x.to_string(),
            &r.y.to_string(),
            &r.bias_deg.to_string(),
            &r.n_reports.to_string(),
            &r.method,
            &r.bias_estimated.to_string(),
            &opt(r.bias_spread_deg),
            &opt(r.n_triplets),
            &increments.unwrap_or_default(),
            &opt(r.passes),
        ])?;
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
        }
    }

    #[test]
    fn results_csv() {
        let mut buf = Vec::new();
        write_results_csv(&mut buf, &[result("s1", true), result("s,2", false)]).unwrap();
        assert_eq!(
            String::from_utf8(buf).unwrap(),
            "id,x,y,bias_deg,n_reports,method,bias_estimated,bias_spread_deg,n_triplets,\
             increments,passes\n\
             s1,2500.125,-0.1,1.5,48,classic,true,0.25,12,13;14,2\n\
             \"s,2\",2500.125,-0.1,1.5,48,classic,false,,,,\n"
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
        assert_eq!(s.as_object().map(|o| o.len()), Some(11));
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
}
