//! `senloc plot`: a map of every located sensor and one of the whole field, from the
//! reports, the track and the results that `senloc locate` wrote; the maps themselves are
//! senloc-plot's ([`senloc_plot::write_plots`]), which `locate --plot` and `demo` call too.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use anyhow::anyhow;
use senloc_io::ResultsFile;
use senloc_plot::{PlotOptions, Window};

use crate::commands::input::{InputArgs, SoundArgs};
use crate::exit::{DataContext, Failure, OtherContext};

#[derive(Debug, clap::Args)]
pub(crate) struct PlotArgs {
    /// The reports and tracks `locate` read. The frame (origin, ground altitude), the time
    /// offset, the largest gap and the speed of sound are those the results file records,
    /// unless given here.
    #[command(flatten)]
    pub input: InputArgs,
    /// Results JSON, as `senloc locate --output FILE` writes it.
    #[arg(long)]
    pub results: PathBuf,
    /// Truth CSV as `senloc simulate` writes it: sensor, x, y (m, in the results' frame)
    /// or sensor, lat, lon (WGS84, truth-latlon.csv), optional bias_deg.
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// Folder for the plots (made if missing): field.png/.svg and sensor-ID.png/.svg.
    #[arg(long)]
    pub out: PathBuf,
    /// Map only this sensor (repeat for more); the whole-field map still shows every one.
    #[arg(long = "sensor", value_name = "ID")]
    pub sensors: Vec<String>,
    /// The speed of sound that places the target at each report (default: the one the
    /// results record).
    #[command(flatten)]
    pub sound: SoundArgs,
    /// A line printed under every map, e.g. "track ASSUMED: not given in the report".
    #[arg(long)]
    pub note: Option<String>,
    /// The part of the plane every map shows, `XMIN,XMAX,YMIN,YMAX` in metres (default:
    /// around the reports and the estimates).
    #[arg(long, allow_hyphen_values = true, value_name = "XMIN,XMAX,YMIN,YMAX")]
    pub window: Option<String>,
}

pub(crate) fn run(a: &PlotArgs) -> Result<(), Failure> {
    let window = a.window.as_deref().map(parse_window).transpose()?;
    let ResultsFile {
        sensors: results,
        failed,
        meta,
    } = read_results(&a.results)?;
    let mut inputs: Vec<(&str, &Path)> = vec![
        ("--reports", a.input.reports.as_path()),
        ("--results", a.results.as_path()),
    ];
    inputs.extend(a.input.track.iter().map(|t| ("--track", t.as_path())));
    inputs.extend(a.truth.iter().map(|t| ("--truth", t.as_path())));
    // What the maps will be is known from the results alone: checked before anything is
    // read further or written.
    let only = (!a.sensors.is_empty()).then(|| a.sensors.clone());
    let paths = senloc_plot::plot_paths(
        &results,
        &a.out,
        &PlotOptions {
            only: only.clone(),
            ..PlotOptions::default()
        },
    );
    check_plots("--out", &a.out, &paths, &inputs, &[])?;
    // The frame, time base and sound of the run that made the results, unless overridden.
    let mut options = a.input.load_options();
    if let Some(o) = &meta.origin {
        options.origin = options.origin.or(Some((o.lat, o.lon)));
        options.ground_alt = options.ground_alt.or(Some(o.ground_alt_m));
    }
    if let Some(run) = &meta.run {
        if a.input.time_offset == 0.0 {
            options.time_offset = run.time_offset_s;
        }
        options.max_gap = options.max_gap.or(run.max_gap_s);
        options.skip_bad_rows |= run.skip_bad_rows;
    }
    if options.time_epoch.is_none() {
        options.time_epoch = meta
            .time_epoch
            .as_deref()
            .and_then(|t| senloc_io::time::parse_rfc3339(t).ok());
    }
    let sound_speed = match (&meta.run, a.sound.given()) {
        (Some(run), false) => run.sound_speed_m_s.unwrap_or(f64::INFINITY),
        _ => a.sound.speed(),
    };
    let loaded = a.input.load_with(&options)?;
    let ds = &loaded.dataset;
    let ids: HashSet<&str> = ds.sensors.iter().map(|s| s.id.as_str()).collect();
    for r in &results {
        if !ids.contains(r.id.as_str()) {
            return Err(Failure::Data(anyhow!(
                "{}: sensor '{}' is not in the reports {} (its sensors: {}); are these the \
                 results of those reports?",
                a.results.display(),
                r.id,
                a.input.reports.display(),
                id_list(ds.sensors.iter().map(|s| s.id.as_str()))
            )));
        }
    }
    let located: HashSet<&str> = results.iter().map(|r| r.id.as_str()).collect();
    for id in &a.sensors {
        if !located.contains(id.as_str()) {
            return Err(Failure::Data(anyhow!(
                "--sensor '{id}': not among the located sensors of {} ({})",
                a.results.display(),
                id_list(results.iter().map(|r| r.id.as_str()))
            )));
        }
    }
    let truth = a
        .truth
        .as_deref()
        .map(|t| senloc_io::truth::read_truth_in_frame(t, loaded.truth_frame(), ds.track_extent()))
        .transpose()
        .map_err(crate::commands::input::input_failure)?;
    let opts = PlotOptions {
        sound_speed,
        note: a.note.clone(),
        window,
        only,
        failed,
        ..PlotOptions::default()
    };
    let files = write_plots(ds, &results, truth.as_deref(), &a.out, &opts)?;
    eprintln!(
        "senloc: wrote {} plots to {} ({})",
        files.len(),
        a.out.display(),
        files
            .iter()
            .filter_map(|f| f.file_name().and_then(|n| n.to_str()))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}

/// Refuses, before anything is written, a plot folder that is a file and a plot file over
/// an input or another output of the run (`flag` names the folder's option); says on
/// standard error how many located sensors get no map of their own, past
/// [`senloc_plot::MAX_SENSOR_MAPS`], and how to map them.
pub(crate) fn check_plots(
    flag: &str,
    dir: &Path,
    paths: &senloc_plot::PlotPaths,
    inputs: &[(&str, &Path)],
    outputs: &[(&str, &Path)],
) -> Result<(), Failure> {
    if dir.exists() && !dir.is_dir() {
        return Err(Failure::Data(anyhow!(
            "{flag} {}: this is a file, not a folder: the plots are written into a folder \
             (made if missing); give a folder's name",
            dir.display()
        )));
    }
    // One plot at a time beside the other outputs: the plots are distinct by their names
    // (senloc_io::filename::UniqueNames), so comparing them with each other would only
    // make the check quadratic in their number.
    let mut with: Vec<(&str, &Path)> = outputs.to_vec();
    let files = paths.files();
    for f in &files {
        with.push((flag, f));
        senloc_io::files::check_outputs(inputs, &with).map_err(|e| Failure::Data(anyhow!(e)))?;
        with.pop();
    }
    if paths.left_out > 0 {
        eprintln!(
            "senloc: {flag} {}: {} sensors mapped one by one (at most {} a run, the first by \
             id), {} left out; the whole field's map shows every one, and `senloc plot \
             --sensor ID` maps the ones you choose",
            dir.display(),
            paths.maps(),
            senloc_plot::MAX_SENSOR_MAPS,
            paths.left_out
        );
    }
    Ok(())
}

/// The maps of [`senloc_plot::write_plots`], an error of theirs an environment failure
/// (exit 1) naming the file or folder.
pub(crate) fn write_plots(
    ds: &senloc_io::Dataset,
    results: &[senloc_io::SensorResult],
    truth: Option<&[senloc_io::TruthRow]>,
    dir: &Path,
    opts: &PlotOptions,
) -> Result<Vec<PathBuf>, Failure> {
    senloc_plot::write_plots(ds, results, truth, dir, opts).other_ctx("plotting")
}

fn id_list<'a>(ids: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<String> = ids.map(|s| format!("'{s}'")).collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

fn parse_window(s: &str) -> Result<Window, Failure> {
    let bad = || {
        Failure::Data(anyhow!(
            "--window '{s}': expected XMIN,XMAX,YMIN,YMAX in metres with XMIN < XMAX and \
             YMIN < YMAX"
        ))
    };
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|_| bad()))
        .collect::<Result<_, _>>()?;
    let [x_min, x_max, y_min, y_max] = v[..] else {
        return Err(bad());
    };
    let w = Window {
        x_min,
        x_max,
        y_min,
        y_max,
    };
    if w.is_usable() { Ok(w) } else { Err(bad()) }
}

/// Reads the results JSON of `senloc locate`; errors name the file and, where they can,
/// the line, the sensor and the field.
pub(crate) fn read_results(path: &Path) -> Result<ResultsFile, Failure> {
    let text = std::fs::read_to_string(path)
        .data_ctx(format!("{}: cannot read the results", path.display()))?;
    parse_results(&text, path)
}

fn parse_results(text: &str, path: &Path) -> Result<ResultsFile, Failure> {
    senloc_io::write::parse_results_json(text, path).data_err()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows() {
        let w = parse_window("-10,10,0,5").unwrap();
        assert_eq!((w.x_min, w.y_max), (-10.0, 5.0));
        assert!(parse_window("1,0,0,1").is_err());
        assert!(parse_window("0,1,0").is_err());
    }
}
