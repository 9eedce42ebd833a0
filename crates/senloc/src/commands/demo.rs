//! `senloc demo`: the main job. Simulates the report's appendix A field, writes the files,
//! locates every sensor from those files and prints truth, estimate and error.

use super::locate::{LocateSettings, load, locate_all, report_failures};
use super::simulate::write_simulation;
use crate::cli::{DemoArgs, Method};
use crate::exit::{DataContext, Failure};
use senloc_core::classic::{BiasMode, ClassicOptions};
use senloc_sim::Scenario;
use std::fmt::Write;

/// The report's appendix A field, shipped inside the binary so the demo runs anywhere.
const APPENDIX_A: &str = include_str!("../../../../examples/appendix-a.toml");

pub fn run(a: &DemoArgs) -> Result<(), Failure> {
    let scenario = Scenario::from_toml_str(APPENDIX_A).data_ctx("examples/appendix-a.toml")?;
    let sim = senloc_sim::simulate(&scenario, a.seed).data_ctx("simulating appendix A")?;
    write_simulation(&sim, &a.out)?;
    let reports = a.out.join("reports.csv");
    let ds = load(&reports, &a.out.join("track.csv"))?;

    let base = ClassicOptions {
        sound_speed: sim.locator.sound_speed,
        passes: sim.locator.passes,
        increment: sim.locator.increment,
        ..ClassicOptions::default()
    };
    let estimated = LocateSettings {
        method: Method::Classic,
        classic: ClassicOptions {
            bias: BiasMode::Estimate,
            ..base
        },
    };
    let (est, failed) = locate_all(&ds, &estimated);
    report_failures(&reports, &failed, est.len())?;

    let mut out = String::new();
    let _ = writeln!(
        out,
        "senloc demo: the 1975 report's appendix A field (examples/appendix-a.toml, seed {}),\n\
         target 50 m/s at 200 m; {} reports; files in {}/\n",
        a.seed,
        sim.reports.len(),
        a.out.display()
    );
    let _ = writeln!(
        out,
        "{:<8} {:>10} {:>10} {:>8} | {:<16} {:>10} {:>10} {:>9} {:>10}",
        "sensor", "true x", "true y", "bias", "method", "x", "y", "bias", "radial m"
    );
    for t in &sim.truth {
        let Some(e) = est.iter().find(|e| e.id == t.sensor) else {
            continue;
        };
        let given = LocateSettings {
            method: Method::Classic,
            classic: ClassicOptions {
                bias: sim.locator.bias_for(t.bias_deg.to_radians()),
                ..base
            },
        };
        let idx = ds.sensors.iter().position(|s| s.id == t.sensor);
        let set = idx.and_then(|i| {
            senloc_core::classic::locate_classic(&ds.sensor_data(i), &given.classic).ok()
        });
        let row = |label: &str, x: f64, y: f64, b: f64| {
            format!(
                "{:<16} {:>10.2} {:>10.2} {:>9.3} {:>10.3}",
                label,
                x,
                y,
                b,
                (x - t.x).hypot(y - t.y)
            )
        };
        let _ = writeln!(
            out,
            "{:<8} {:>10.2} {:>10.2} {:>8.3} | {}",
            t.sensor,
            t.x,
            t.y,
            t.bias_deg,
            row("classic, est.", e.x, e.y, e.bias_deg)
        );
        if let Some(s) = set {
            let _ = writeln!(
                out,
                "{:<8} {:>10} {:>10} {:>8} | {}",
                "",
                "",
                "",
                "",
                row("classic, set", s.x, s.y, s.bias.to_degrees())
            );
        }
    }
    print!("{out}");
    Ok(())
}
