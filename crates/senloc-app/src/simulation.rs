//! A simulated field as the files `senloc simulate` writes (reports.csv, track.csv,
//! truth.csv; with vehicles, vehicles.csv and vehicles-truth.csv), for every front end:
//! the rows, the check that `locate` reads them back, and the CSV texts.

use senloc_io::{ReportRow, TruthRow};
use senloc_sim::Simulation;

/// Why a simulation's flat files could not be located, if so: no reports, or a track
/// sample the track reader refuses ([`senloc_io::track::local_sample_problem`]).
pub fn flat_problem(sim: &Simulation) -> Option<String> {
    if sim.reports.is_empty() {
        return Some(
            "the scenario gives no reports (no sensor hears a target within its range_m), and \
             locate refuses a reports file without any; nothing was written"
                .to_string(),
        );
    }
    for (id, track) in &sim.tracks {
        for p in track.samples() {
            if let Some((field, m)) = senloc_io::track::local_sample_problem(p.t, p.x, p.y, p.z) {
                return Some(format!(
                    "the track of target {} would be written with a {field} locate refuses \
                     ({m}); change the scenario's target; nothing was written",
                    senloc_io::error::show_value(id)
                ));
            }
        }
    }
    None
}

/// The reports of a simulation as reports.csv's rows (the header is line 1).
pub fn report_rows(sim: &Simulation) -> Vec<ReportRow> {
    sim.reports
        .iter()
        .enumerate()
        .map(|(i, r)| ReportRow {
            sensor: r.sensor.clone(),
            target: Some(r.target.clone()),
            time: r.time,
            bearing_deg: r.bearing_deg,
            weight: r.weight,
            sigma_deg: None,
            snr: r.snr,
            line: i + 2,
        })
        .collect()
}

/// The truth of a simulation as truth.csv's rows.
pub fn truth_rows(sim: &Simulation) -> Vec<TruthRow> {
    sim.truth
        .iter()
        .map(|t| TruthRow {
            sensor: t.sensor.clone(),
            x: t.x,
            y: t.y,
            bias_deg: t.bias_deg,
        })
        .collect()
}

/// The texts of reports.csv, track.csv and truth.csv, as `senloc simulate` writes them.
pub fn flat_csvs(sim: &Simulation) -> std::io::Result<[Vec<u8>; 3]> {
    let mut reports = Vec::new();
    senloc_io::write_reports_csv(&mut reports, &report_rows(sim))?;
    let mut track = Vec::new();
    senloc_io::write_track_csv(&mut track, &sim.tracks)?;
    let mut truth = Vec::new();
    senloc_io::write_truth_csv(&mut truth, &truth_rows(sim))?;
    Ok([reports, track, truth])
}

/// The reports of a scenario's vehicles as vehicles.csv's rows (the reports `senloc track`
/// reads), in time order.
pub fn traffic_report_rows(traffic: &senloc_sim::targets::Traffic) -> Vec<ReportRow> {
    traffic
        .reports
        .iter()
        .enumerate()
        .map(|(i, r)| ReportRow {
            sensor: r.sensor.clone(),
            target: r.target.clone(),
            time: r.time,
            bearing_deg: r.bearing_deg,
            weight: 1.0,
            sigma_deg: None,
            snr: None,
            line: i + 2,
        })
        .collect()
}

/// Writes vehicles.csv: a `target` column only where the reports name their vehicle
/// (`[traffic] labelled`, which the scenario allows only without clutter), as a field's
/// own reports would come: unnamed, for `track` to associate.
pub fn write_traffic_reports<W: std::io::Write>(w: W, rows: &[ReportRow]) -> std::io::Result<()> {
    let named = rows.iter().all(|r| r.target.is_some()) && !rows.is_empty();
    let columns = senloc_io::write::ReportColumns {
        target: named,
        sigma: false,
        snr: false,
    };
    let mut out = senloc_io::write::ReportsCsvWriter::new(w, columns)?;
    for r in rows {
        let time = r.time.to_string();
        out.write(&senloc_io::write::ReportCells::of(
            r,
            r.target.as_deref().unwrap_or_default(),
            &time,
        ))?;
    }
    out.finish()
}

/// The vehicles' true paths, as a track file (vehicles-truth.csv) in the format locate
/// reads, to score a tracker against.
pub fn traffic_tracks(
    traffic: &senloc_sim::targets::Traffic,
) -> Vec<(String, senloc_core::SampledTrack)> {
    traffic
        .vehicles
        .iter()
        .map(|v| (v.id.clone(), v.track.clone()))
        .collect()
}
