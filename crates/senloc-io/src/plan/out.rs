//! The plan's outputs: the grid as CSV (a row at a time, each id through the one cell rule
//! [`crate::write::cell`]) and as GeoJSON (a feature at a time: the cells as squares, or
//! the sensors as points), and the JSON summary (see docs/output.md, "plan"). Written into
//! any writer, never built whole; the CLI puts each into its file by the output rule of
//! [`crate::files`]. They take plain values, so that this crate knows neither the
//! simulator's predictions nor its rules.

use std::io::Write;

use serde_json::{Value, json};

use crate::geo::LocalFrame;

/// The prediction at one point of a plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanCell {
    /// The 95% radial error (m); infinite where the point cannot be located.
    pub r95: f64,
    pub rmse: f64,
    /// The reports the point is expected to give.
    pub reports: u32,
}

/// A plan's points and their predictions, as the writers take them.
pub struct PlanCells<'a> {
    /// In the local frame (m).
    pub points: &'a [[f64; 2]],
    /// The sensors' ids, for an area of sensors; `None` for a grid.
    pub ids: Option<&'a [String]>,
    /// The grid spacing (m), for a grid: each point is the centre of its square.
    pub spacing: Option<f64>,
    /// The error (m) a point at or under is `under_target`.
    pub target_error: f64,
    /// The prediction at point `k`.
    pub cell: &'a dyn Fn(usize) -> PlanCell,
}

fn num(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

fn fmt_opt(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.3}")
    } else {
        String::new()
    }
}

fn round(v: f64, scale: f64) -> f64 {
    (v * scale).round() / scale
}

/// Writes the CSV grid, a row at a time: `id` for sensors, `x`, `y` (or `lon`, `lat` with
/// a frame), `r95_m`, `rmse_m`, `reports`, `under_target`.
pub fn write_plan_csv(
    w: &mut dyn Write,
    o: &PlanCells<'_>,
    frame: Option<&LocalFrame>,
) -> std::io::Result<()> {
    let mut out = csv::Writer::from_writer(w);
    let mut head: Vec<&str> = Vec::with_capacity(7);
    if o.ids.is_some() {
        head.push("id");
    }
    head.extend(if frame.is_some() {
        ["lon", "lat"]
    } else {
        ["x", "y"]
    });
    head.extend(["r95_m", "rmse_m", "reports", "under_target"]);
    out.write_record(&head)?;
    let mut row: Vec<String> = Vec::with_capacity(7);
    for (k, p) in o.points.iter().enumerate() {
        let pr = (o.cell)(k);
        row.clear();
        if let Some(id) = o.ids.and_then(|ids| ids.get(k)) {
            row.push(crate::write::cell(id));
        }
        match frame {
            Some(f) => {
                let (lat, lon) = f.ground_to_geodetic(p[0], p[1]);
                row.push(format!("{lon:.8}"));
                row.push(format!("{lat:.8}"));
            }
            None => {
                row.push(format!("{:.3}", p[0]));
                row.push(format!("{:.3}", p[1]));
            }
        }
        row.push(fmt_opt(pr.r95));
        row.push(fmt_opt(pr.rmse));
        row.push(pr.reports.to_string());
        row.push(u8::from(pr.r95 <= o.target_error).to_string());
        out.write_record(&row)?;
    }
    out.flush()
}

/// The CSV grid as a string (see [`write_plan_csv`]).
pub fn plan_csv(o: &PlanCells<'_>, frame: Option<&LocalFrame>) -> String {
    let mut v = Vec::new();
    let _ = write_plan_csv(&mut v, o, frame);
    String::from_utf8(v).unwrap_or_default()
}

/// Writes the GeoJSON grid, a feature at a time: a FeatureCollection of the cells as
/// squares (a grid) or of the sensors as points, each with `r95_m`, `rmse_m`, `reports`,
/// `under_target` (and `id`).
pub fn write_plan_geojson(
    w: &mut dyn Write,
    o: &PlanCells<'_>,
    frame: Option<&LocalFrame>,
) -> std::io::Result<()> {
    let at = |x: f64, y: f64| match frame {
        Some(f) => {
            let (lat, lon) = f.ground_to_geodetic(x, y);
            json!([round(lon, 1e8), round(lat, 1e8)])
        }
        None => json!([round(x, 1e3), round(y, 1e3)]),
    };
    w.write_all(br#"{"type":"FeatureCollection","features":["#)?;
    for (k, p) in o.points.iter().enumerate() {
        let pr = (o.cell)(k);
        let geometry = match o.spacing {
            Some(g) => {
                let h = 0.5 * g;
                let ring: Vec<Value> = [[-h, -h], [h, -h], [h, h], [-h, h], [-h, -h]]
                    .iter()
                    .map(|d| at(p[0] + d[0], p[1] + d[1]))
                    .collect();
                json!({"type": "Polygon", "coordinates": [ring]})
            }
            None => json!({"type": "Point", "coordinates": at(p[0], p[1])}),
        };
        let mut props = json!({
            "r95_m": num(pr.r95),
            "rmse_m": num(pr.rmse),
            "reports": pr.reports,
            "under_target": pr.r95 <= o.target_error,
        });
        if let Some(id) = o.ids.and_then(|ids| ids.get(k)) {
            props["id"] = json!(id);
        }
        if k > 0 {
            w.write_all(b",")?;
        }
        serde_json::to_writer(
            &mut *w,
            &json!({"type": "Feature", "geometry": geometry, "properties": props}),
        )?;
    }
    w.write_all(b"]}\n")
}

/// The GeoJSON grid as a string (see [`write_plan_geojson`]).
pub fn plan_geojson(o: &PlanCells<'_>, frame: Option<&LocalFrame>) -> String {
    let mut v = Vec::new();
    let _ = write_plan_geojson(&mut v, o, frame);
    String::from_utf8(v).unwrap_or_default()
}

/// A plan's summary in numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutcomeSummary {
    pub points: usize,
    pub spacing: Option<f64>,
    pub target_error: f64,
    /// The share of the points at or under the target error.
    pub share_under: f64,
    /// The median 95% radius (m); infinite when more than half are unlocatable.
    pub median_r95: f64,
    /// The points that can be located, and those that cannot.
    pub located: usize,
    pub unlocatable: usize,
    /// The largest 95% radius (m) of the points that can be located.
    pub max_r95: f64,
}

/// A pass of the route, as the summary lists it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassSummary<'a> {
    pub id: &'a str,
    pub waypoints: usize,
    pub duration_s: f64,
}

/// The reporting rules of a plan, as the summary lists them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RulesSummary {
    pub range_m: f64,
    pub look_interval_s: f64,
    pub report_interval_s: f64,
    pub max_reports: usize,
    pub sound_speed_mps: f64,
    pub bin_width_deg: f64,
    pub bias_known: bool,
    pub track_sigma_m: f64,
    pub sensor_height_m: f64,
    /// The noise model's name (`constant`, `sqrt_range`, `elevation`), the name of its
    /// number (`sigma_deg`, `sigma0_deg`) and the number (degrees).
    pub noise: (&'static str, &'static str, f64),
}

/// A suggested second leg, as the summary gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SuggestionSummary {
    pub direction_deg: f64,
    pub offset_m: f64,
    pub height_m: f64,
    pub speed_mps: f64,
    pub start: [f64; 2],
    pub end: [f64; 2],
    pub duration_s: f64,
    pub candidates: usize,
    /// The plan with the leg.
    pub plan: OutcomeSummary,
}

/// The summary of a plan, as JSON. The largest finite radius is null where no point is
/// locatable, and the worst null where one is not.
pub fn plan_summary(o: &OutcomeSummary) -> Value {
    let max_finite = if o.located > 0 {
        num(o.max_r95)
    } else {
        Value::Null
    };
    json!({
        "points": o.points,
        "spacing_m": o.spacing,
        "target_error_m": o.target_error,
        "share_under_target": o.share_under,
        "worst_r95_m": if o.unlocatable > 0 { Value::Null } else { max_finite.clone() },
        "max_finite_r95_m": max_finite,
        "median_r95_m": num(o.median_r95),
        "unlocatable": o.unlocatable,
    })
}

/// The JSON summary of a run (pretty, one final newline): the plan, the route's passes,
/// the rules, and with a suggestion its leg and the plan after it.
pub fn summary_json(
    before: &OutcomeSummary,
    rules: &RulesSummary,
    passes: &[PassSummary<'_>],
    suggested: Option<&SuggestionSummary>,
) -> String {
    let (model, key, value) = rules.noise;
    let mut noise = json!({ "model": model });
    noise[key] = json!(value);
    let mut v = json!({
        "plan": plan_summary(before),
        "route": {
            "passes": passes.iter().map(|p| json!({
                "id": p.id,
                "waypoints": p.waypoints,
                "duration_s": p.duration_s,
            })).collect::<Vec<_>>(),
        },
        "rules": {
            "range_m": rules.range_m,
            "look_interval_s": rules.look_interval_s,
            "report_interval_s": rules.report_interval_s,
            "max_reports": rules.max_reports,
            "sound_speed_mps": rules.sound_speed_mps,
            "bin_width_deg": rules.bin_width_deg,
            "bias_known": rules.bias_known,
            "track_sigma_m": rules.track_sigma_m,
            "sensor_height_m": rules.sensor_height_m,
            "noise": noise,
        },
    });
    if let Some(s) = suggested {
        v["suggestion"] = json!({
            "direction_deg": s.direction_deg,
            "offset_m": s.offset_m,
            "height_m": s.height_m,
            "speed_mps": s.speed_mps,
            "start": s.start,
            "end": s.end,
            "duration_s": s.duration_s,
            "candidates": s.candidates,
            "plan": plan_summary(&s.plan),
        });
    }
    let mut s = serde_json::to_string_pretty(&v).unwrap_or_default();
    s.push('\n');
    s
}
