//! `senloc simulate`: runs a scenario through the 1975 simulator and writes its files;
//! with `--geodetic LAT,LON` also the same field on the earth (GPX, NMEA, lat/lon CSV,
//! reports in UTC, truth in lat/lon), the fixtures of the geodetic readers.
//!
//! Bounds: the simulator's own ([`senloc_sim::simulate::plan`]); the geodetic tracks hold
//! at most [`MAX_GEO_FIXES`] fixes in all, a fix a second where that fits and every few
//! seconds where not (the simulated tracks are straight, so nothing is lost); each NMEA
//! log is named after its target through [`senloc_io::filename`], inside `--out` whatever
//! the id holds.

use crate::exit::{DataContext, Failure, OtherContext};
use anyhow::anyhow;
use senloc_core::Trajectory;
use senloc_io::ReportRow;
use senloc_io::filename::{UniqueNames, sanitise};
use senloc_io::geo::LocalFrame;
use senloc_io::gpswrite::{GeoFix, GeoTruthRow};
use senloc_io::time::UtcTime;
use senloc_sim::{Scenario, Simulation};
use std::path::Path;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub(crate) struct SimulateArgs {
    /// Scenario file (TOML; see examples/appendix-a.toml).
    pub scenario: PathBuf,
    /// Seed of the random noise (default: the scenario's `seed`, else 1).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Folder to write reports.csv, track.csv and truth.csv into (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the field on the earth, with the scenario's x = y = 0 at LAT,LON
    /// (degrees): track.gpx, one NMEA log per target ({target}.nmea, the id made safe for
    /// a file name), track-latlon.csv, reports-utc.csv (RFC 3339 times) and
    /// truth-latlon.csv. The tracks get a fix a second, or every few seconds where the
    /// fixes would pass 100,000 in all (said on stderr, with the --max-gap to locate them).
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

/// Refuses, as bad input and before anything is written, a simulation whose reports.csv
/// or track.csv locate would refuse, by the readers' own rules
/// ([`senloc_io::track::local_sample_problem`], and a file of no reports).
fn check_flat(sim: &Simulation) -> Result<(), Failure> {
    match senloc_app::simulation::flat_problem(sim) {
        Some(m) => Err(Failure::Data(anyhow!(m))),
        None => Ok(()),
    }
}

/// The files [`write_simulation`] writes into its folder.
const SIM_FILES: [&str; 3] = ["reports.csv", "track.csv", "truth.csv"];
/// The files [`write_geodetic`] writes beside them (and one NMEA log a target).
const GEO_FILES: [&str; 4] = [
    "track.gpx",
    "track-latlon.csv",
    "reports-utc.csv",
    "truth-latlon.csv",
];

/// Writes reports.csv, track.csv and truth.csv of a simulation into `dir`, after checking
/// that locate reads them.
pub(crate) fn write_simulation(sim: &Simulation, dir: &Path) -> Result<(), Failure> {
    check_flat(sim)?;
    std::fs::create_dir_all(dir).other_ctx(format!("creating {}", dir.display()))?;
    // Each file by the one output rule (atomic, links followed, devices in place), streamed.
    let put = |name: &str, fill: &mut dyn FnMut(&mut dyn std::io::Write) -> std::io::Result<()>| {
        let p = dir.join(name);
        senloc_io::files::write_with(&p, |w| fill(w)).other_ctx(format!("writing {}", p.display()))
    };
    let rows = report_rows(sim);
    put("reports.csv", &mut |w| {
        senloc_io::write_reports_csv(w, &rows)
    })?;
    put("track.csv", &mut |w| {
        senloc_io::write_track_csv(w, &sim.tracks)
    })?;
    let truth = senloc_app::simulation::truth_rows(sim);
    put("truth.csv", &mut |w| senloc_io::write_truth_csv(w, &truth))?;
    Ok(())
}

/// The files [`write_traffic`] writes beside them when the scenario has vehicles.
const TRAFFIC_FILES: [&str; 2] = ["vehicles.csv", "vehicles-truth.csv"];

/// Writes vehicles.csv (the vehicles' reports, for `track`) and vehicles-truth.csv
/// (their paths) into `dir`.
fn write_traffic(t: &senloc_sim::targets::Traffic, dir: &Path) -> Result<(), Failure> {
    let rows = senloc_app::simulation::traffic_report_rows(t);
    let tracks = senloc_app::simulation::traffic_tracks(t);
    let p = dir.join("vehicles.csv");
    senloc_io::files::write_with(&p, |w| {
        senloc_app::simulation::write_traffic_reports(w, &rows)
    })
    .other_ctx(format!("writing {}", p.display()))?;
    let p = dir.join("vehicles-truth.csv");
    senloc_io::files::write_with(&p, |w| senloc_io::write_track_csv(w, &tracks))
        .other_ctx(format!("writing {}", p.display()))?;
    Ok(())
}

/// The most GPS fixes `--geodetic` writes, all tracks together (about 35 MB of GPX, NMEA
/// and lat/lon CSV).
pub(crate) const MAX_GEO_FIXES: u64 = 100_000;

/// When the geodetic tracks get their fixes: whole seconds after the epoch, every `step`
/// seconds from the first whole second of each track's span, and its last whole second.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct FixPlan {
    /// Seconds between fixes: 1 unless the fixes would pass the cap.
    pub step: f64,
    /// Per track, the times (s) of its fixes.
    pub times: Vec<Vec<f64>>,
}

impl FixPlan {
    /// The fix times for tracks spanning `spans` (s), at most `max_fixes` in all: the least
    /// whole-second step that keeps them under it. Every track with a whole second in its
    /// span keeps both its ends; that takes two fixes a track, so more than
    /// `max_fixes / 2` such tracks are refused.
    pub(crate) fn new(spans: &[(f64, f64)], max_fixes: u64) -> Result<FixPlan, String> {
        // Whole seconds: the first and last of each span, when it holds one.
        let whole: Vec<Option<(f64, f64)>> = spans
            .iter()
            .map(|&(t0, t1)| {
                let (a, b) = (t0.ceil(), t1.floor());
                (a.is_finite() && b.is_finite() && a <= b).then_some((a, b))
            })
            .collect();
        let tracks = whole.iter().flatten().count() as f64;
        let seconds: f64 = whole.iter().flatten().map(|(a, b)| b - a).sum();
        let max = max_fixes as f64;
        let step = if seconds + tracks <= max {
            1.0
        } else if 2.0 * tracks < max {
            // floor(L / step) + 2 fixes a track at most, so this step keeps the sum in.
            (seconds / (max - 2.0 * tracks)).ceil().max(1.0)
        } else {
            return Err(format!(
                "{tracks} tracks need at least two fixes each, more than the {max_fixes} \
                 fixes --geodetic writes; use fewer [[target]] tables"
            ));
        };
        let times = whole
            .iter()
            .map(|w| {
                let Some((a, b)) = *w else {
                    return Vec::new();
                };
                let n = ((b - a) / step).floor() as u64;
                let mut t: Vec<f64> = (0..=n).map(|j| a + j as f64 * step).collect();
                if t.last().is_some_and(|&l| l < b) {
                    t.push(b);
                }
                t
            })
            .collect();
        Ok(FixPlan { step, times })
    }

    /// The fixes in all.
    pub(crate) fn len(&self) -> usize {
        self.times.iter().map(Vec::len).sum()
    }
}

/// What `write_geodetic` needs planned before anything is written: the fix times, the
/// fixes themselves (checked against the readers), and the NMEA file of each target.
#[derive(Debug, Clone)]
pub(crate) struct GeoPlan {
    pub fixes: FixPlan,
    /// Per track, its name and its fixes on the earth.
    pub tracks: Vec<(String, Vec<GeoFix>)>,
    /// Per track, the NMEA file's name (in `--out`).
    pub nmea: Vec<String>,
}

/// Plans the geodetic files of `sim` placed by `frame` with at most `max_fixes` fixes, and
/// checks every fix and report time by the readers' own rules
/// ([`senloc_io::gpswrite::fix_problem`], [`senloc_io::time::rfc3339_problem`]): a plan
/// whose files `locate` would refuse is refused here, as bad input naming the option, before
/// anything is written.
pub(crate) fn plan_geodetic(
    sim: &Simulation,
    frame: &LocalFrame,
    epoch: UtcTime,
    max_fixes: u64,
) -> Result<GeoPlan, Failure> {
    let spans: Vec<(f64, f64)> = sim.tracks.iter().map(|(_, t)| t.span()).collect();
    let fixes =
        FixPlan::new(&spans, max_fixes).map_err(|e| Failure::Data(anyhow!("--geodetic: {e}")))?;
    let at = |t: f64| {
        senloc_io::time::add_seconds(epoch, t).ok_or_else(|| {
            Failure::Data(anyhow!(
                "--epoch plus {} s (a time of the simulation) is out of range",
                senloc_core::fmt::number(t)
            ))
        })
    };
    // Which option moves what the readers refuse.
    let refuse = |field: &str, m: String, name: &str| {
        let flag = if field == "alt" {
            format!("--ground-alt {}", senloc_core::fmt::number(frame.origin_h))
        } else if field == "time" {
            format!("--epoch {}", senloc_io::time::format_utc(epoch))
        } else {
            "--geodetic".to_string()
        };
        Failure::Data(anyhow!(
            "{flag}: {name} would be written so that locate refuses it ({m}); nothing was \
             written"
        ))
    };
    let mut tracks = Vec::with_capacity(sim.tracks.len());
    for ((id, track), times) in sim.tracks.iter().zip(&fixes.times) {
        let mut out = Vec::with_capacity(times.len());
        for &t in times {
            let [x, y, z] = track.position(t);
            let (lat, lon) = frame.ground_to_geodetic(x, y);
            let fix = GeoFix {
                time: at(t)?,
                lat,
                lon,
                alt: Some(frame.origin_h + z),
            };
            if let Some((field, m)) = senloc_io::gpswrite::fix_problem(&fix) {
                let what = format!(
                    "the fix of target {} at {} s",
                    senloc_io::error::show_value(id),
                    senloc_core::fmt::number(t)
                );
                return Err(refuse(field, m, &what));
            }
            out.push(fix);
        }
        tracks.push((id.clone(), out));
    }
    // The reports' times, in RFC 3339 in reports-utc.csv: the first and the last suffice,
    // the rule being a range of years.
    let (lo, hi) = sim
        .reports
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
            (a.min(r.time), b.max(r.time))
        });
    for t in [lo, hi].into_iter().filter(|t| t.is_finite()) {
        if let Some(m) = senloc_io::time::rfc3339_problem(at(t)?) {
            let what = format!("a report at {} s", senloc_core::fmt::number(t));
            return Err(refuse("time", m, &what));
        }
    }
    let mut names = UniqueNames::default();
    let nmea = sim
        .tracks
        .iter()
        .map(|(id, _)| format!("{}.nmea", names.name(&sanitise(id))))
        .collect();
    Ok(GeoPlan {
        fixes,
        tracks,
        nmea,
    })
}

/// Writes the simulation placed on the earth: the scenario's ground plane is the ground
/// frame of `frame` (see `senloc_io::geo`), so x, y map to latitude and longitude by the
/// exact inverse of what `locate` uses and z is the height above `frame.origin_h`. Tracks
/// are sampled at the whole seconds after `epoch` that `plan` gives (the simulated tracks
/// are straight between their samples, so nothing is lost). Truth biases are against true
/// north: the simulator's bearings are grid bearings of the flat field, which on the earth
/// are off true north by the convergence at the sensor.
pub(crate) fn write_geodetic(
    sim: &Simulation,
    dir: &Path,
    frame: &LocalFrame,
    epoch: UtcTime,
    plan: &GeoPlan,
) -> Result<(), Failure> {
    // Each file by the one output rule (atomic, links followed, devices in place), streamed.
    let put = |name: &str, fill: &mut dyn FnMut(&mut dyn std::io::Write) -> std::io::Result<()>| {
        let p = dir.join(name);
        senloc_io::files::write_with(&p, |w| fill(w)).other_ctx(format!("writing {}", p.display()))
    };
    let tracks = &plan.tracks;
    put("track.gpx", &mut |w| {
        senloc_io::gpswrite::write_gpx(w, tracks)
    })?;
    for ((_, fixes), file) in tracks.iter().zip(&plan.nmea) {
        put(file, &mut |w| senloc_io::gpswrite::write_nmea(w, fixes))?;
    }
    put("track-latlon.csv", &mut |w| {
        senloc_io::gpswrite::write_geo_track_csv(w, tracks)
    })?;
    let rows = report_rows(sim);
    put("reports-utc.csv", &mut |w| {
        senloc_io::gpswrite::write_reports_utc_csv(w, &rows, epoch)
    })?;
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
    put("truth-latlon.csv", &mut |w| {
        senloc_io::gpswrite::write_geo_truth_csv(w, &truth)
    })?;
    Ok(())
}

fn report_rows(sim: &Simulation) -> Vec<ReportRow> {
    senloc_app::simulation::report_rows(sim)
}

fn parse_lat_lon(s: &str) -> Result<(f64, f64), Failure> {
    senloc_io::geo::parse_lat_lon(s)
        .map_err(|why| Failure::Data(anyhow!("--geodetic '{s}': {why}")))
}

pub(crate) fn run(a: &SimulateArgs) -> Result<(), Failure> {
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
    // The scenario's errors name its file themselves, once.
    let scenario = Scenario::load(&a.scenario).data_err()?;
    let seed = a.seed.or(scenario.seed).unwrap_or(1);
    let sim = senloc_sim::simulate(&scenario, seed)
        .data_ctx(format!("scenario {}", a.scenario.display()))?;
    let traffic = senloc_sim::targets::simulate_traffic(&scenario, seed)
        .data_ctx(format!("scenario {}: its vehicles", a.scenario.display()))?;
    let geo_plan = match &geodetic {
        Some((frame, epoch)) => Some(plan_geodetic(&sim, frame, *epoch, MAX_GEO_FIXES)?),
        None => None,
    };
    // The scenario may lie in the output folder under an output's name: refused before
    // anything is written, as every command's outputs are.
    let mut names: Vec<String> = SIM_FILES.iter().map(|n| n.to_string()).collect();
    if traffic.is_some() {
        names.extend(TRAFFIC_FILES.iter().map(|n| n.to_string()));
    }
    if let Some(plan) = &geo_plan {
        names.extend(GEO_FILES.iter().map(|n| n.to_string()));
        names.extend(plan.nmea.iter().cloned());
    }
    let paths: Vec<(String, std::path::PathBuf)> = names
        .into_iter()
        .map(|n| (format!("--out {n}"), a.out.join(n)))
        .collect();
    let outputs: Vec<(&str, &Path)> = paths
        .iter()
        .map(|(w, p)| (w.as_str(), p.as_path()))
        .collect();
    senloc_io::files::check_outputs(&[("the scenario", a.scenario.as_path())], &outputs)
        .map_err(|m| Failure::Data(anyhow!(m)))?;
    write_simulation(&sim, &a.out)?;
    if let Some(t) = &traffic {
        write_traffic(t, &a.out)?;
    }
    if let (Some((frame, epoch)), Some(plan)) = (&geodetic, &geo_plan) {
        write_geodetic(&sim, &a.out, frame, *epoch, plan)?;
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
    if let Some(t) = &traffic {
        let clutter = t.reports.iter().filter(|r| r.source.is_none()).count();
        eprintln!(
            "senloc: and {n} reports of {v} vehicle{s} nobody logged ({clutter} of them clutter) \
             to {out}/vehicles.csv, their paths to {out}/vehicles-truth.csv; track them, once \
             the field is located (--format json --output field.json), with: senloc track \
             --field field.json --reports {out}/vehicles.csv --temperature {t}",
            n = t.reports.len(),
            v = t.vehicles.len(),
            s = if t.vehicles.len() == 1 { "" } else { "s" },
            t = sim.locator.temperature_c
        );
    }
    if scenario.noise.write_snr && scenario.noise.k > 0.0 {
        let k1 = scenario.noise.k1().to_degrees();
        eprintln!(
            "senloc: each report carries its S/N (eq. 36); its noise is K1 / S/N (eq. 35) with \
             K1 = {} deg, which locate estimates, or is told with --k1 {}",
            senloc_core::fmt::number(k1),
            senloc_core::fmt::number(k1)
        );
    }
    if let Some(plan) = &geo_plan {
        let nmea = plan.nmea.first().cloned().unwrap_or_default();
        let step = plan.fixes.step;
        // Fixes further apart than locate allows by default need its --max-gap.
        let gap_flag = if step > senloc_io::input::DEFAULT_MAX_GAP_S {
            format!(" --max-gap {step}")
        } else {
            String::new()
        };
        eprintln!(
            "senloc: on the earth too: {out}/{{track.gpx,{nmea},track-latlon.csv,\
             reports-utc.csv,truth-latlon.csv}}; e.g. senloc locate --reports \
             {out}/reports-utc.csv --track {out}/track.gpx --temperature {t} --ground-alt \
             {g}{gap_flag}",
            t = sim.locator.temperature_c,
            g = a.ground_alt,
        );
        if step > 1.0 {
            eprintln!(
                "senloc: note: a fix a second would pass the {MAX_GEO_FIXES} fixes --geodetic \
                 writes, so the tracks have one every {step} s ({} in all; the tracks are \
                 straight, so nothing is lost){}",
                plan.fixes.len(),
                if gap_flag.is_empty() {
                    String::new()
                } else {
                    format!(
                        ", more than the {} s locate allows between GPS fixes by default: \
                         give it{gap_flag}",
                        senloc_io::input::DEFAULT_MAX_GAP_S
                    )
                }
            );
        }
        let renamed: Vec<String> = sim
            .tracks
            .iter()
            .zip(&plan.nmea)
            .filter(|((id, _), file)| format!("{id}.nmea") != **file)
            .map(|((id, _), file)| format!("target {} in {file}", senloc_io::error::show_value(id)))
            .collect();
        if !renamed.is_empty() {
            eprintln!(
                "senloc: note: NMEA logs named after ids that are no safe file name: {}",
                renamed.join(", ")
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::commands::APPENDIX_A;

    fn args(scenario: &Path, out: &Path, geodetic: bool) -> SimulateArgs {
        SimulateArgs {
            scenario: scenario.to_path_buf(),
            seed: None,
            out: out.to_path_buf(),
            geodetic: geodetic.then(|| "45.07,7.68".to_string()),
            ground_alt: 0.0,
            epoch: "2024-05-14T09:30:00Z".into(),
        }
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn fix_plans_stay_under_the_cap_and_keep_the_ends() {
        // A track of 10^12 s: a fix a second would be 10^12 of them (the old loop).
        let p = FixPlan::new(&[(-17.6, 1e12)], MAX_GEO_FIXES).unwrap();
        assert!(p.len() as u64 <= MAX_GEO_FIXES, "{}", p.len());
        assert_eq!(p.times[0][0], -17.0);
        assert_eq!(*p.times[0].last().unwrap(), 1e12);
        assert!(p.step >= 1e7 && p.step == p.step.round(), "{}", p.step);
        assert!(
            p.times[0]
                .windows(2)
                .all(|w| w[1] > w[0] && w[1] - w[0] <= p.step)
        );
        // Short tracks keep a fix a second, on whole seconds.
        let p = FixPlan::new(&[(-17.6, 120.3), (0.0, 0.5), (3.2, 3.4)], MAX_GEO_FIXES).unwrap();
        assert_eq!(p.step, 1.0);
        assert_eq!(p.times[0].len(), 138);
        assert_eq!(p.times[1], vec![0.0]);
        assert!(p.times[2].is_empty());
        // Many tracks share the cap; each keeps its two ends.
        let spans = vec![(0.0, 5000.0); 40];
        let p = FixPlan::new(&spans, 1000).unwrap();
        assert!(p.len() <= 1000, "{}", p.len());
        assert!(
            p.times
                .iter()
                .all(|t| t[0] == 0.0 && *t.last().unwrap() == 5000.0)
        );
        let e = FixPlan::new(&vec![(0.0, 10.0); 600], 1000).unwrap_err();
        assert!(e.contains("600 tracks"), "{e}");
    }

    /// Appendix A with a target at 0.01 m/s stepped every 50 s, every report kept: heard
    /// for some 5.5 10^5 s.
    fn slow_field() -> Scenario {
        let mut sc = Scenario::from_toml_str(APPENDIX_A).unwrap();
        sc.targets[0].speed = 0.01;
        sc.field.delta_s = 50.0;
        sc.field.max_reports = 100_000;
        sc
    }

    #[test]
    fn a_long_track_is_written_with_fewer_fixes_that_read_back() {
        let sim = senloc_sim::simulate(&slow_field(), 1).unwrap();
        let (t0, t1) = sim.tracks[0].1.span();
        assert!(t1 - t0 > 5e5, "{t0} {t1}");
        let epoch = senloc_io::time::parse_rfc3339("2024-05-14T09:30:00Z").unwrap();
        let frame = LocalFrame::new(45.07, 7.68, 0.0).unwrap();
        let plan = plan_geodetic(&sim, &frame, epoch, 1000).unwrap();
        assert!(plan.fixes.step > 500.0, "{}", plan.fixes.step);
        let dir = tempfile::tempdir().unwrap();
        write_geodetic(&sim, dir.path(), &frame, epoch, &plan).unwrap();
        let gpx = std::fs::read_to_string(dir.path().join("track.gpx")).unwrap();
        let n = gpx.matches("<trkpt").count();
        assert!(n <= 1000 && n == plan.fixes.len(), "{n}");
        let nmea = std::fs::read_to_string(dir.path().join("T1.nmea")).unwrap();
        assert_eq!(nmea.lines().count(), 2 * n);
        // The GPX and the NMEA log read back, every fix (the spacing passes the readers'
        // checks of sense).
        for f in ["track.gpx", "T1.nmea"] {
            let file = senloc_io::read_track_file(&dir.path().join(f), None).unwrap();
            assert_eq!(file.tracks.len(), 1);
            assert_eq!(file.tracks[0].samples.len(), n, "{f}");
        }
    }

    #[test]
    fn target_ids_with_path_separators_stay_inside_out() {
        let dir = tempfile::tempdir().unwrap();
        let abs = format!("/tmp/senloc-simulate-test-{}-y", std::process::id());
        let ids = ["../x", abs.as_str(), "a\\b", ".."];
        let mut text = APPENDIX_A.replace("id = \"T1\"", "id = \"../x\"");
        // Three more targets on the same leg, a second apart.
        let leg = "course_deg = 90.0\nx = 0.0\ny = 0.0\nz = 200.0\nspeed = 50.0\n";
        for (k, id) in ids.iter().enumerate().skip(1) {
            let id = id.replace('\\', "\\\\");
            text.push_str(&format!(
                "\n[[target]]\nid = \"{id}\"\nt_ref = {k}.0\n{leg}"
            ));
        }
        let scenario = dir.path().join("hostile.toml");
        std::fs::write(&scenario, &text).unwrap();
        let out = dir.path().join("out");
        run(&args(&scenario, &out, true)).unwrap();
        // Nothing was written beside `out` or at the absolute path.
        assert_eq!(names(dir.path()), vec!["hostile.toml", "out"]);
        assert!(!Path::new(&format!("{abs}.nmea")).exists());
        let written = names(&out);
        let nmea: Vec<&String> = written.iter().filter(|n| n.ends_with(".nmea")).collect();
        let abs_name = format!("{}.nmea", sanitise(&abs));
        let want = ["_...nmea", ".._x.nmea", abs_name.as_str(), "a_b.nmea"];
        assert_eq!(nmea.len(), 4, "{written:?}");
        for w in want {
            assert!(written.iter().any(|n| n == w), "{w} not in {written:?}");
        }
        // Four distinct logs: the targets are a second apart.
        let logs: std::collections::HashSet<String> = nmea
            .iter()
            .map(|n| std::fs::read_to_string(out.join(n)).unwrap())
            .collect();
        assert_eq!(logs.len(), 4);
    }

    #[test]
    fn ids_that_sanitise_alike_get_their_own_logs() {
        let mut sc = Scenario::from_toml_str(APPENDIX_A).unwrap();
        let t = sc.targets[0].clone();
        for (k, id) in ["a/b", "a:b", "A_b"].iter().enumerate() {
            let mut c = t.clone();
            c.id = id.to_string();
            c.t_ref = k as f64 + 1.0;
            sc.targets.push(c);
        }
        let sim = senloc_sim::simulate(&sc, 1).unwrap();
        let epoch = senloc_io::time::parse_rfc3339("2024-05-14T09:30:00Z").unwrap();
        let frame = LocalFrame::new(45.07, 7.68, 0.0).unwrap();
        let plan = plan_geodetic(&sim, &frame, epoch, MAX_GEO_FIXES).unwrap();
        assert_eq!(
            plan.nmea,
            ["T1.nmea", "a_b.nmea", "a_b-2.nmea", "A_b-3.nmea"]
        );
    }

    #[test]
    fn files_locate_would_refuse_are_not_written() {
        let dir = tempfile::tempdir().unwrap();
        let scenario = dir.path().join("a.toml");
        std::fs::write(&scenario, APPENDIX_A).unwrap();
        let out = dir.path().join("out");
        for (epoch, alt, flag, why) in [
            // Past year 9999: no RFC 3339 time (the tester's case).
            ("9999-12-31T23:59:59Z", 0.0, "--epoch", "outside the years"),
            // NMEA's two-digit year would read 2100 as 2000.
            (
                "2100-01-01T00:00:00Z",
                0.0,
                "--epoch",
                "outside the years 1980 to 2079",
            ),
            (
                "1975-01-01T00:00:00Z",
                0.0,
                "--epoch",
                "outside the years 1980 to 2079",
            ),
            (
                "2024-05-14T09:30:00Z",
                1e300,
                "--ground-alt",
                "outside -1000 to 100000 m",
            ),
            (
                "2024-05-14T09:30:00Z",
                -5000.0,
                "--ground-alt",
                "outside -1000 to 100000 m",
            ),
        ] {
            let mut a = args(&scenario, &out, true);
            a.epoch = epoch.into();
            a.ground_alt = alt;
            let e = run(&a).unwrap_err();
            assert_eq!(e.code(), 2, "{epoch} {alt}");
            let m = e.message();
            assert!(m.starts_with(flag) && m.contains(why), "{m}");
            assert!(!out.exists(), "{epoch} {alt}: something was written");
        }
        // A target out of every sensor's range, or flying 200 km up: no file locate reads.
        for (edits, why) in [
            (
                &[("range_m = 3000.0", "range_m = 10.0")][..],
                "gives no reports",
            ),
            (
                &[
                    ("z = 200.0", "z = 200000.0"),
                    ("range_m = 3000.0", "range_m = 210000.0"),
                ][..],
                "a z locate refuses",
            ),
        ] {
            let sc = dir.path().join("b.toml");
            let text = edits
                .iter()
                .fold(APPENDIX_A.to_string(), |t, (a, b)| t.replacen(a, b, 1));
            std::fs::write(&sc, text).unwrap();
            let from = edits[0].0;
            let e = run(&args(&sc, &out, false)).unwrap_err();
            assert_eq!(e.code(), 2, "{from}");
            assert!(e.message().contains(why), "{}", e.message());
            assert!(!out.exists(), "{from}: something was written");
        }
        // The extremes the readers take are written, and read back.
        let mut a = args(&scenario, &out, true);
        a.epoch = "2079-12-31T23:50:00Z".into();
        a.ground_alt = 99_000.0;
        run(&a).unwrap();
        for f in ["track.gpx", "T1.nmea", "track-latlon.csv"] {
            senloc_io::read_track_file(&out.join(f), None).unwrap();
        }
        senloc_io::read_reports_timed(&out.join("reports-utc.csv")).unwrap();
    }

    #[test]
    fn scenario_errors_name_the_path_once() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let bad = dir.path().join("bad.toml");
        std::fs::write(&bad, APPENDIX_A.replace("y = 100.0", "y = nan")).unwrap();
        let still = dir.path().join("still.toml");
        std::fs::write(&still, APPENDIX_A.replace("speed = 50.0", "speed = 0.0")).unwrap();
        let missing = dir.path().join("missing.toml");
        for (p, what) in [
            (&bad, "sensor[0].y"),
            (&still, "target[0].speed"),
            (&missing, "cannot read"),
        ] {
            let e = run(&args(p, &out, false)).unwrap_err();
            assert_eq!(e.code(), 2);
            let m = e.message();
            let shown = p.display().to_string();
            assert_eq!(m.matches(&shown).count(), 1, "{m}");
            assert!(m.contains(what), "{m}");
            assert!(m.matches("os error").count() <= 1, "{m}");
        }
        assert!(!out.exists());
    }

    #[test]
    fn snr_is_written_and_reads_back() {
        assert_eq!(senloc_sim::scenario::MAX_SNR, senloc_io::reports::MAX_SNR);
        let dir = tempfile::tempdir().unwrap();
        let scenario = dir.path().join("snr.toml");
        let text = APPENDIX_A
            .replace("k = 0.0 ", "k = 0.001 ")
            .replace("sn_cpa = 1.0", "sn_cpa = 4.0")
            .replace("write_snr = false", "write_snr = true");
        std::fs::write(&scenario, text).unwrap();
        let out = dir.path().join("out");
        run(&args(&scenario, &out, true)).unwrap();
        let sc = Scenario::load(&scenario).unwrap();
        assert!(sc.noise.write_snr);
        let sim = senloc_sim::simulate(&sc, sc.seed.unwrap()).unwrap();
        let rows = senloc_io::read_reports_timed(&out.join("reports.csv")).unwrap();
        assert_eq!(rows.len(), sim.reports.len());
        for (row, r) in rows.iter().map(|t| &t.row).zip(&sim.reports) {
            assert_eq!(row.snr, r.snr);
            assert!(row.snr.is_some());
        }
        let utc = std::fs::read_to_string(out.join("reports-utc.csv")).unwrap();
        assert!(
            utc.starts_with("sensor,target,time,bearing,weight,snr\n"),
            "{utc}"
        );
        // Without the option, no column.
        let plain = dir.path().join("plain");
        std::fs::write(&scenario, APPENDIX_A).unwrap();
        run(&args(&scenario, &plain, false)).unwrap();
        let head = std::fs::read_to_string(plain.join("reports.csv")).unwrap();
        assert!(head.starts_with("sensor,target,time,bearing,weight\n"));
    }
}
