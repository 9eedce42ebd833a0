//! `senloc simulate`: runs a scenario through the 1975 simulator and writes its files;
//! with `--geodetic LAT,LON` also the same field on the earth (GPX, NMEA, lat/lon CSV,
//! reports in UTC, truth in lat/lon), the fixtures of the geodetic readers.

use crate::exit::{DataContext, Failure, OtherContext};
use anyhow::anyhow;
use senloc_core::Trajectory;
use senloc_io::geo::LocalFrame;
use senloc_io::gpswrite::{GeoFix, GeoTruthRow};
use senloc_io::time::UtcTime;
use senloc_io::{ReportRow, TruthRow};
use senloc_sim::{Scenario, Simulation};
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// Scenario file (TOML; see examples/appendix-a.toml).
    pub scenario: PathBuf,
    /// Seed of the random noise (default: the scenario's `seed`, else 1).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Folder to write reports.csv, track.csv and truth.csv into (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the field on the earth, with the scenario's x = y = 0 at LAT,LON
    /// (degrees): track.gpx, one NMEA log per target ({target}.nmea), track-latlon.csv,
    /// reports-utc.csv (RFC 3339 times) and truth-latlon.csv.
    #[arg(long, allow_hyphen_values = true)]
    pub geodetic: Option<String>,
    /// The sensors' ground altitude (m) in the geodetic files; the target flies at this
    /// plus its z.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub ground_alt: f64,
    /// The UTC time of the simulation's second 0 in the geodetic files (RFC 3339).
    #[arg(long, default_value = "2024-05-14T09:30:00Z")]
    pub epoch: String,
}

/// Writes reports.csv, track.csv and truth.csv of a simulation into `dir`.
pub fn write_simulation(sim: &Simulation, dir: &Path) -> Result<(), Failure> {
    std::fs::create_dir_all(dir).other_ctx(format!("creating {}", dir.display()))?;
    let create = |name: &str| {
        let p = dir.join(name);
        File::create(&p)
            .map(BufWriter::new)
            .other_ctx(format!("creating {}", p.display()))
    };
    let rows = report_rows(sim);
    senloc_io::write_reports_csv(create("reports.csv")?, &rows).other_ctx("writing reports.csv")?;
    senloc_io::write_track_csv(create("track.csv")?, &sim.tracks).other_ctx("writing track.csv")?;
    let truth: Vec<TruthRow> = sim
        .truth
        .iter()
        .map(|t| TruthRow {
            sensor: t.sensor.clone(),
            x: t.x,
            y: t.y,
            bias_deg: t.bias_deg,
        })
        .collect();
    senloc_io::write_truth_csv(create("truth.csv")?, &truth).other_ctx("writing truth.csv")?;
    Ok(())
}

/// Writes the simulation placed on the earth: the scenario's ground plane is the ground
/// frame of `frame` (see `senloc_io::geo`), so x, y map to latitude and longitude by the
/// exact inverse of what `locate` uses and z is the height above `frame.origin_h`. Tracks
/// are sampled once a second, at whole seconds after `epoch` (the simulated tracks are
/// straight between their samples, so nothing is lost). Truth biases are against true
/// north: the simulator's bearings are grid bearings of the flat field, which on the earth
/// are off true north by the convergence at the sensor.
pub fn write_geodetic(
    sim: &Simulation,
    dir: &Path,
    frame: &LocalFrame,
    epoch: UtcTime,
) -> Result<(), Failure> {
    let create = |name: &str| {
        let p = dir.join(name);
        File::create(&p)
            .map(BufWriter::new)
            .other_ctx(format!("creating {}", p.display()))
    };
    let mut tracks: Vec<(String, Vec<GeoFix>)> = Vec::new();
    for (name, track) in &sim.tracks {
        let (t0, t1) = track.span();
        let mut fixes = Vec::new();
        let mut t = t0.ceil();
        while t <= t1 {
            let [x, y, z] = track.position(t);
            let (lat, lon) = frame.ground_to_geodetic(x, y);
            let time = senloc_io::time::add_seconds(epoch, t)
                .ok_or_else(|| Failure::Data(anyhow!("--epoch plus {t} s is out of range")))?;
            fixes.push(GeoFix {
                time,
                lat,
                lon,
                alt: Some(frame.origin_h + z),
            });
            t += 1.0;
        }
        tracks.push((name.clone(), fixes));
    }
    senloc_io::gpswrite::write_gpx(create("track.gpx")?, &tracks).other_ctx("writing track.gpx")?;
    for (name, fixes) in &tracks {
        let file = format!("{name}.nmea");
        senloc_io::gpswrite::write_nmea(create(&file)?, fixes)
            .other_ctx(format!("writing {file}"))?;
    }
    senloc_io::gpswrite::write_geo_track_csv(create("track-latlon.csv")?, &tracks)
        .other_ctx("writing track-latlon.csv")?;
    senloc_io::gpswrite::write_reports_utc_csv(
        create("reports-utc.csv")?,
        &report_rows(sim),
        epoch,
    )
    .other_ctx("writing reports-utc.csv")?;
    let truth: Vec<GeoTruthRow> = sim
        .truth
        .iter()
        .map(|t| {
            let (lat, lon) = frame.ground_to_geodetic(t.x, t.y);
            GeoTruthRow {
                sensor: t.sensor.clone(),
                lat,
                lon,
                bias_deg: t.bias_deg + frame.convergence(lat, lon).to_degrees(),
            }
        })
        .collect();
    senloc_io::gpswrite::write_geo_truth_csv(create("truth-latlon.csv")?, &truth)
        .other_ctx("writing truth-latlon.csv")?;
    Ok(())
}

fn report_rows(sim: &Simulation) -> Vec<ReportRow> {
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
            snr: None,
            line: i + 2,
        })
        .collect()
}

fn parse_lat_lon(s: &str) -> Result<(f64, f64), Failure> {
    let bad = |why: String| {
        Failure::Data(anyhow!(
            "--geodetic '{s}': {why}; expected LAT,LON in degrees, e.g. 45.07,7.68"
        ))
    };
    let (a, b) = s.split_once(',').ok_or_else(|| bad("no comma".into()))?;
    let lat: f64 = a
        .trim()
        .parse()
        .map_err(|_| bad("the latitude is not a number".into()))?;
    let lon: f64 = b
        .trim()
        .parse()
        .map_err(|_| bad("the longitude is not a number".into()))?;
    senloc_io::geo::check_geodetic(lat, lon, 0.0).map_err(|e| bad(e.to_string()))?;
    Ok((lat, lon))
}

pub fn run(a: &SimulateArgs) -> Result<(), Failure> {
    let geodetic = match &a.geodetic {
        Some(g) => {
            let (lat, lon) = parse_lat_lon(g)?;
            let frame = LocalFrame::new(lat, lon, a.ground_alt)
                .map_err(|e| Failure::Data(anyhow!("--ground-alt: {e}")))?;
            let epoch = senloc_io::time::parse_rfc3339(&a.epoch)
                .map_err(|e| Failure::Data(anyhow!("--epoch '{}': {e}", a.epoch)))?;
            Some((frame, epoch))
        }
        None => None,
    };
    let scenario = Scenario::load(&a.scenario).data_ctx(a.scenario.display().to_string())?;
    let seed = a.seed.or(scenario.seed).unwrap_or(1);
    let sim = senloc_sim::simulate(&scenario, seed).data_ctx(a.scenario.display().to_string())?;
    write_simulation(&sim, &a.out)?;
    if let Some((frame, epoch)) = &geodetic {
        write_geodetic(&sim, &a.out, frame, *epoch)?;
    }
    let out = a.out.display();
    eprintln!(
        "senloc: wrote {n} reports of {s} sensors to {out}/{{reports,track,truth}}.csv; locate \
         them with: senloc locate --reports {out}/reports.csv --track {out}/track.csv \
         --temperature {t}",
        n = sim.reports.len(),
        s = sim.truth.len(),
        t = sim.locator.temperature_c
    );
    if geodetic.is_some() {
        let nmea = sim
            .tracks
            .first()
            .map_or_else(String::new, |(n, _)| format!("{n}.nmea"));
        eprintln!(
            "senloc: on the earth too: {out}/{{track.gpx,{nmea},track-latlon.csv,\
             reports-utc.csv,truth-latlon.csv}}; e.g. senloc locate --reports \
             {out}/reports-utc.csv --track {out}/track.gpx --temperature {t} --ground-alt {g}",
            t = sim.locator.temperature_c,
            g = a.ground_alt
        );
    }
    Ok(())
}
