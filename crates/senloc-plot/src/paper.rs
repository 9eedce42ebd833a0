//! The 1975 report's figures drawn from our runs: Figures 16-22 (radial error against each
//! error source, from Table 1) and Figures 12, 13 and 15 (bearing lines of Runs #1 and #2,
//! on the straight tracks recovered from their printed reports).

use std::path::{Path, PathBuf};

use senloc_core::Trajectory;
use senloc_sim::paper::{self, CaseOutcome, PaperRun};
use senloc_sim::table1::{
    self, BiasCondition, CONDITIONS, DISTANCES, ErrorType, FINE_BINS, Table1Result,
};

use crate::{
    BearingLines, FieldPlot, LineChart, Marker, PlotError, PlotFiles, ReportMark, SensorLayer,
    Series, TrackLine, field_plot, line_chart,
};

/// Radial errors below this are drawn at it: a log axis has no zero.
const FLOOR_M: f64 = 0.01;

/// A figure's file-name part from a condition's label ("bias error" -> "bias-error"). Apart
/// from senloc-io's `filename::sanitise` on purpose: these are the program's own labels,
/// never a user's id (nothing to escape, no two alike), and the figures' documented names
/// join words with '-' where the sanitiser writes '_'.
fn slug(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect()
}

fn axis_label(error: ErrorType) -> String {
    match error {
        ErrorType::Bias => "bias error (deg)".into(),
        ErrorType::Noise => "K, noise constant (sigma = K sqrt(D + 1) rad)".into(),
        ErrorType::Course => "course error (deg)".into(),
        ErrorType::Z => "altitude error (m)".into(),
        ErrorType::Speed => "speed error (m/s)".into(),
        ErrorType::Temperature => "temperature error (C)".into(),
        ErrorType::Bins => "bearing bins per circle".into(),
        e => format!("{} error ({})", e.label(), e.unit()),
    }
}

/// Figures 16-22, one chart per figure and column group that has values: a line per
/// distance for classic (solid) and ml (dashed), the printed values as markers.
pub fn table1_figures(res: &Table1Result, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    make_folder(dir)?;
    let mut files = Vec::new();
    for &(fig, error, caption) in &table1::FIGURES {
        // The figures plot the runs with fine bins (runs 53-58 repeat XK and BIAS at 256).
        let rows: Vec<_> = res
            .rows
            .iter()
            .filter(|r| {
                r.row.error == error && (error == ErrorType::Bins || r.row.bins == FINE_BINS)
            })
            .collect();
        for (ci, cond) in CONDITIONS.iter().enumerate() {
            if error == ErrorType::Bias && cond.bias == BiasCondition::Calculated {
                // Printed as "-": a correctly estimated bias leaves nothing to plot.
                continue;
            }
            let mut chart = LineChart::new(
                format!("Figure {fig}: {caption} ({})", cond.label()),
                axis_label(error),
                "radial error of the sensor (m)",
            );
            chart.log_y = true;
            chart.note = Some(format!(
                "solid: classic (1975), dashed: ml; markers: printed Table 1; {} trials per noisy cell, \
                 errors below {FLOOR_M} m drawn at {FLOOR_M} m",
                res.trials
            ));
            for (di, d) in DISTANCES.iter().enumerate() {
                let k = ci * 3 + di;
                let mut classic = Vec::new();
                let mut ml = Vec::new();
                let mut printed = Vec::new();
                for r in &rows {
                    let x = if error == ErrorType::Bins {
                        r.row.bins as f64
                    } else {
                        r.row.amount
                    };
                    let c = &r.cells[k];
                    classic.push((x, c.classic.mean.max(FLOOR_M)));
                    ml.push((x, c.ml.mean.max(FLOOR_M)));
                    if let Some(p) = c.printed {
                        printed.push((x, p.max(FLOOR_M)));
                    }
                }
                for v in [&mut classic, &mut ml, &mut printed] {
                    v.retain(|p| p.1.is_finite());
                    v.sort_by(|a, b| a.0.total_cmp(&b.0));
                }
                chart
                    .series
                    .push(Series::line(format!("classic, {d} m"), classic, di));
                chart
                    .series
                    .push(Series::line(format!("ml, {d} m"), ml, di).dashed());
                chart.series.push(
                    Series::markers(format!("printed, {d} m"), printed, di)
                        .with_marker(Marker::Cross),
                );
            }
            let stem = dir.join(format!("fig{fig}-{}", slug(&cond.label())));
            let f = line_chart(&chart, &stem)?;
            files.push(f.png);
            files.push(f.svg);
        }
    }
    Ok(files)
}

/// Figure 12, 13 or 15 (`fig`): lines from the target at each report along the
/// bias-corrected bearing, as the report draws them, with our SPL answer for one printed
/// case of the run (`outcome`, from `senloc_sim::paper::locate_run`) and the truth;
/// written to `dir/fig<fig>.png/.svg`.
pub fn run_figure(
    fig: u32,
    run: &PaperRun,
    outcome: &CaseOutcome,
    dir: &Path,
) -> Result<PlotFiles, PlotError> {
    make_folder(dir)?;
    let o = outcome;
    let bias = match o.printed.bias {
        senloc_core::classic::BiasMode::Given(b) => b,
        senloc_core::classic::BiasMode::Estimate => o.bias_deg.to_radians(),
    };
    let t0 = run.reports.first().map_or(0.0, |r| r.time) - 15.0;
    let t1 = run.reports.last().map_or(0.0, |r| r.time) + 15.0;
    let track = TrackLine {
        name: "(recovered)".into(),
        points: [t0, t1]
            .iter()
            .map(|&t| {
                let p = run.track.position(t);
                [p[0], p[1]]
            })
            .collect(),
    };
    // Where the truck was when each report's sound left it, seen from our answer.
    let c = paper::paper_sound_speed();
    let reports = run
        .reports
        .iter()
        .map(|r| {
            let tau =
                senloc_core::propagation::emission_time_leg(&run.track, [o.x, o.y, 0.0], r.time, c)
                    .unwrap_or(r.time);
            let p = run.track.position(tau);
            ReportMark {
                track: 0,
                target: [p[0], p[1]],
                bearing: r.bearing,
            }
        })
        .collect();
    let mut plot = FieldPlot::new(format!(
        "Figure {fig}: simulated SPL lines ({}), {}",
        run.name, o.printed.label
    ));
    plot.note = Some(
        "track RECOVERED: the report's Figures 11 and 14 are lost; the straight constant-speed \
         track that best fits the printed reports (the prose's bias and speed, exact delay)"
            .into(),
    );
    plot.tracks = vec![track];
    plot.bearing_lines = BearingLines::Full;
    plot.sensors = vec![SensorLayer {
        id: run.name.to_string(),
        estimate: Some([o.x, o.y]),
        ellipse: None,
        truth: Some([run.truth.x, run.truth.y]),
        bias,
        reports,
        info: vec![
            format!(
                "ours (classic): x {:.2} m, y {:.2} m, {:.2} m from the truth",
                o.x, o.y, o.radial_error
            ),
            format!(
                "printed: x {:.2} m, y {:.2} m, {:.2} m",
                o.printed.printed_x, o.printed.printed_y, o.printed.printed_radial_error
            ),
        ],
    }];
    field_plot(&plot, &dir.join(format!("fig{fig}")))
}

fn make_folder(dir: &Path) -> Result<(), PlotError> {
    std::fs::create_dir_all(dir).map_err(|e| PlotError::Folder {
        dir: dir.to_path_buf(),
        message: e.to_string(),
    })
}
