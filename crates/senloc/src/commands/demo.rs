//! `senloc demo`: the main job. Simulates the report's appendix A field, writes the files,
//! locates every sensor from those files both ways (1975 and ml) and prints truth,
//! estimate and error.

use super::APPENDIX_A;
use super::input::load_failure;
use super::locate::{cli_hint, report_failures};
use super::simulate::write_simulation;
use crate::cli::{DemoArgs, Method};
use crate::exit::{DataContext, Failure};
use anyhow::anyhow;
use senloc_app::{LocateSettings, locate_planar};
use senloc_core::classic::{BiasMode, ClassicOptions};
use senloc_core::ml::{MlOptions, NoiseModel};
use senloc_sim::Scenario;
use std::fmt::Write;

pub(super) fn run(a: &DemoArgs) -> Result<(), Failure> {
    let mut scenario = Scenario::from_toml_str(APPENDIX_A).data_ctx("examples/appendix-a.toml")?;
    if !a.xk.is_finite() || a.xk < 0.0 {
        return Err(Failure::Data(anyhow!(
            "--xk {}: expected a number >= 0",
            a.xk
        )));
    }
    scenario.noise.k = a.xk;
    let sim = senloc_sim::simulate(&scenario, a.seed).data_ctx("simulating appendix A")?;
    write_simulation(&sim, &a.out)?;
    let reports = a.out.join("reports.csv");
    let loaded = senloc_io::load(
        &reports,
        &[a.out.join("track.csv")],
        &senloc_io::LoadOptions::default(),
    )
    .map_err(load_failure)?;
    let ds = loaded.dataset;

    let c = sim.locator.sound_speed;
    let settings = |method: Method| LocateSettings {
        method: method.into(),
        classic: ClassicOptions {
            bias: BiasMode::Estimate,
            sound_speed: c,
            passes: sim.locator.passes,
            increment: sim.locator.increment,
            ..ClassicOptions::default()
        },
        ml: MlOptions {
            sound_speed: c,
            // The simulated sensors' noise grows with range (eq. 37); ml is told so.
            noise: if a.xk > 0.0 {
                NoiseModel::SqrtRange
            } else {
                NoiseModel::Constant
            },
            ..MlOptions::default()
        },
        temperature_c: None,
    };
    let classic = locate_planar(&ds, &settings(Method::Classic), false).rendered(cli_hint);
    let classic_status = report_failures(&reports, &classic);
    let ml = locate_planar(&ds, &settings(Method::Ml), false).rendered(cli_hint);
    let ml_status = report_failures(&reports, &ml);

    let truth: Vec<senloc_io::TruthRow> = sim
        .truth
        .iter()
        .map(|t| senloc_io::TruthRow {
            sensor: t.sensor.clone(),
            x: t.x,
            y: t.y,
            bias_deg: t.bias_deg,
        })
        .collect();
    let plots = a.out.join("plots");
    let opts = senloc_plot::PlotOptions {
        sound_speed: c,
        ..senloc_plot::PlotOptions::default()
    };
    let files = super::plot::write_plots(&ds, &ml.ok, Some(&truth), &plots, &opts)?;

    let mut out = String::new();
    let _ = writeln!(
        out,
        "senloc demo: the 1975 report's appendix A field (examples/appendix-a.toml), seed {}:\n\
         target 50 m/s at 200 m, sensors 100, 500, 1000 m off the track, bias estimated,\n\
         noise XK = {} (sigma = XK sqrt(D + 1) rad, ml told so); {} reports; files in {}/\n",
        a.seed,
        a.xk,
        sim.reports.len(),
        a.out.display()
    );
    let _ = writeln!(
        out,
        "{:<7} {:>8} {:>8} {:>6} | {:<7} {:>9} {:>9} {:>7} {:>8} | {:>9} {:>7}",
        "sensor",
        "true x",
        "true y",
        "bias",
        "method",
        "x",
        "y",
        "bias",
        "error m",
        "95% ell.",
        "inside"
    );
    let _ = writeln!(out, "{}", "-".repeat(103));
    for t in &sim.truth {
        for (label, set) in [("classic", &classic), ("ml", &ml)] {
            let Some(e) = set.ok.iter().find(|e| e.id == t.sensor) else {
                continue;
            };
            let (dx, dy) = (e.x - t.x, e.y - t.y);
            let (ell, inside) = match e.ellipse95 {
                Some(el) => {
                    // Coordinates of the error along the ellipse's major and minor axes.
                    let th = el.orientation_deg.to_radians();
                    let along = dx * th.sin() + dy * th.cos();
                    let across = dx * th.cos() - dy * th.sin();
                    let m = (along / el.semi_major_m).powi(2) + (across / el.semi_minor_m).powi(2);
                    (
                        format!("{:.2} m", el.semi_major_m),
                        if m <= 1.0 { "yes" } else { "no" }.to_string(),
                    )
                }
                None => ("-".into(), "-".into()),
            };
            let first = label == "classic";
            let _ = writeln!(
                out,
                "{:<7} {:>8} {:>8} {:>6} | {:<7} {:>9.2} {:>9.2} {:>7.3} {:>8.2} | {:>9} {:>7}",
                if first { t.sensor.as_str() } else { "" },
                if first {
                    format!("{:.1}", t.x)
                } else {
                    String::new()
                },
                if first {
                    format!("{:.1}", t.y)
                } else {
                    String::new()
                },
                if first {
                    format!("{:.2}", t.bias_deg)
                } else {
                    String::new()
                },
                label,
                e.x,
                e.y,
                e.bias_deg,
                dx.hypot(dy),
                ell,
                inside
            );
        }
    }
    let _ = writeln!(
        out,
        "\n95% ell.: semi-major axis of the ml 95% error ellipse; inside: whether it holds the truth.\n\
         Plots (ml): {} files in {}/ (field.png, sensor-<id>.png, and SVG).",
        files.len(),
        plots.display()
    );
    print!("{out}");
    classic_status.and(ml_status)
}
