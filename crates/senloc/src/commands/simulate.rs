//! `senloc simulate`: runs a scenario through the 1975 simulator and writes its files.

use crate::exit::{DataContext, Failure, OtherContext};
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
    let rows: Vec<ReportRow> = sim
        .reports
        .iter()
        .enumerate()
        .map(|(i, r)| ReportRow {
            sensor: r.sensor.clone(),
            target: Some(r.target.clone()),
            time: r.time,
            bearing_deg: r.bearing_deg,
            weight: r.weight,
            sigma_deg: None,
            line: i + 2,
        })
        .collect();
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

pub fn run(a: &SimulateArgs) -> Result<(), Failure> {
    let scenario = Scenario::load(&a.scenario).data_ctx(a.scenario.display().to_string())?;
    let seed = a.seed.or(scenario.seed).unwrap_or(1);
    let sim = senloc_sim::simulate(&scenario, seed).data_ctx(a.scenario.display().to_string())?;
    write_simulation(&sim, &a.out)?;
    let out = a.out.display();
    eprintln!(
        "senloc: wrote {n} reports of {s} sensors to {out}/{{reports,track,truth}}.csv; locate \
         them with: senloc locate --reports {out}/reports.csv --track {out}/track.csv \
         --temperature {t}",
        n = sim.reports.len(),
        s = sim.truth.len(),
        t = sim.locator.temperature_c
    );
    Ok(())
}
