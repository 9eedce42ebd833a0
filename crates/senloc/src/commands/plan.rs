//! `senloc plan`: the predicted 95% radial error of a planned route over an area, with
//! `--suggest` the second leg that most reduces the worst of it; flags into
//! [`senloc_app::plan_run`] (the options, their checks and defaults, the run), the outputs
//! written and the results printed.

use crate::exit::{Failure, OtherContext};
use anyhow::anyhow;
use clap::ValueEnum;
use senloc_app::plan::{self as app, PlanOutcome};
use senloc_app::plan_run::{
    self, AreaSource, PlanFailure, PlanOpt, PlanOptions, PlanRun, Progress, RouteSource,
};
use senloc_plot::{HeatMap, heat_map};
use senloc_sim::survey::Suggestion;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum BiasArg {
    Known,
    Unknown,
}

#[derive(Debug, clap::Args)]
pub(crate) struct PlanArgs {
    /// The area of interest: a box x_min,y_min,x_max,y_max (m; with --origin
    /// west,south,east,north in degrees), a GeoJSON file of polygons (the area) or points
    /// (expected sensors), or a CSV of sensors (id, x, y or lat, lon).
    #[arg(long, allow_hyphen_values = true)]
    pub area: String,
    /// The planned route: route TOML (leg and path tables; a scenario file works too), a CSV
    /// of waypoints (x, y, speed, optional z and pass), or a GPX of timed points (needs
    /// --origin). The formats: examples/survey-first-leg.toml.
    #[arg(long)]
    pub route: PathBuf,
    /// Constant bearing noise (degrees) of every report; default: the rules' noise range
    /// model where its k is above 0, else 1 degree.
    #[arg(long)]
    pub sigma: Option<f64>,
    /// Whether the locator will know each sensor's compass bias.
    #[arg(long, value_enum, default_value_t = BiasArg::Unknown)]
    pub bias: BiasArg,
    /// The GPS error of the target's track (m per axis, common to a pass), carried into
    /// the prediction: it does not average out over the reports.
    #[arg(long, default_value_t = 0.0)]
    pub track_sigma: f64,
    /// The sensors' height (m) above the ground plane the route's heights are measured
    /// from.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub sensor_height: f64,
    /// The bearing noise grows as 1 / cos(elevation) (capped at 80 degrees): an
    /// azimuth-only sensor hearing an aircraft above it; --sigma (default 1 degree) is the
    /// noise at the horizon.
    #[arg(long)]
    pub elevation_noise: bool,
    /// Grid spacing (m) over a box or polygons.
    #[arg(long, default_value_t = plan_run::DEFAULT_GRID_M)]
    pub grid: f64,
    /// The error (m) a sensor should be located within (95% radial); the share of the
    /// area at or under it is printed.
    #[arg(long, default_value_t = plan_run::DEFAULT_TARGET_ERROR_M)]
    pub target_error: f64,
    /// Search second legs (direction, offset, and height for an aircraft) that most
    /// reduce the worst predicted error; print before and after and write both maps.
    #[arg(long)]
    pub suggest: bool,
    /// The reporting rules (the field table: range, intervals, cap, bins, temperature; the
    /// noise table)
    /// from this scenario file; default: the route file's own tables, else the defaults.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// WGS84 origin of the local frame (LAT,LON): coordinates of the area are then
    /// lon/lat, and so are the outputs.
    #[arg(long, allow_hyphen_values = true, value_parser = senloc_io::geo::parse_lat_lon, value_name = "LAT,LON")]
    pub origin: Option<(f64, f64)>,
    /// The speed (m/s) a GPX route whose points have no times (planned rtept or trkpt) is
    /// flown at.
    #[arg(long)]
    pub speed: Option<f64>,
    /// The sensors' ground altitude (m) that a GPX route's elevations are measured from.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub ground_alt: f64,
    /// Folder for plan.csv, plan.geojson, plan.json, plan.png and plan.svg (and
    /// plan-suggested.* with --suggest); created if missing.
    #[arg(long, default_value = "plan")]
    pub out: PathBuf,
    /// Also simulate the route's reports at the area's sensors (a sensor list), with the
    /// plan's rules and noise, into this folder (reports.csv, track.csv, truth.csv), for a
    /// rehearsal with `senloc locate`.
    #[arg(long)]
    pub simulate: Option<PathBuf>,
    /// Seed of the simulated noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Every output of the run, before anything is computed or written: each through the one
/// output rule (not over an input nor another output, not a folder), and the folders they
/// go into folders or absent.
fn check_all_outputs(a: &PlanArgs) -> Result<(), Failure> {
    let out = &a.out;
    let mut outputs: Vec<(&str, PathBuf)> = [
        "plan.csv",
        "plan.geojson",
        "plan.json",
        "plan.png",
        "plan.svg",
    ]
    .iter()
    .map(|n| ("--out", out.join(n)))
    .collect();
    if a.suggest {
        for n in ["csv", "geojson", "png", "svg"] {
            outputs.push(("--out", out.join(format!("plan-suggested.{n}"))));
        }
    }
    let mut dirs = vec![("--out", out.as_path())];
    if let Some(d) = &a.simulate {
        dirs.push(("--simulate", d.as_path()));
        for n in ["reports.csv", "track.csv", "truth.csv"] {
            outputs.push(("--simulate", d.join(n)));
        }
    }
    for (flag, d) in &dirs {
        if d.exists() && !d.is_dir() {
            return Err(Failure::Data(anyhow!(
                "{flag} {}: it is a file, and {flag} names a folder to write into",
                d.display()
            )));
        }
    }
    let mut inputs: Vec<(&str, &Path)> = vec![("--route", a.route.as_path())];
    if let Some(p) = AreaSource::Arg(&a.area).file() {
        inputs.push(("--area", p));
    }
    if let Some(s) = &a.scenario {
        inputs.push(("--scenario", s.as_path()));
    }
    let outs: Vec<(&str, &Path)> = outputs.iter().map(|(f, p)| (*f, p.as_path())).collect();
    senloc_io::files::check_outputs(&inputs, &outs).map_err(|m| Failure::Data(anyhow!(m)))?;
    for (flag, p) in &outs {
        senloc_io::files::destination(p)
            .map_err(|e| Failure::Data(anyhow!("{flag} {}: {e}", p.display())))?;
    }
    Ok(())
}

/// The route simulator's refusals in the words of `plan --simulate`: its sensors are the
/// area's list and its targets the route's passes, not a scenario's tables.
fn simulate_error(e: senloc_sim::SimError, a: &PlanArgs) -> Failure {
    use senloc_sim::SimError as E;
    let area = &a.area;
    let route = a.route.display();
    let fix = "(field.delta_s in --scenario)";
    match e {
        E::TooLong { target, steps, .. } => Failure::Data(anyhow!(
            "--simulate: pass {target} of --route {route} takes {steps:.0} look steps, more \
             than senloc simulates; raise the look interval {fix} or shorten the pass"
        )),
        E::TooMuchWork {
            looks,
            sensors,
            targets,
            max_looks,
        } => Failure::Data(anyhow!(
            "--simulate: each of the {sensors} sensors of --area {area} looks at the {targets} \
             passes of --route {route} at every step, over {looks} looks, beyond the \
             {max_looks} senloc allows; list fewer sensors, fly fewer or shorter passes, or \
             raise the look interval {fix}"
        )),
        E::TooManyReports { max_reports } => Failure::Data(anyhow!(
            "--simulate: the sensors of --area {area} could give more than {max_reports} \
             reports over --route {route}; list fewer sensors, fly fewer passes, or lower \
             field.max_reports / raise field.freq_change_s in --scenario"
        )),
        other => Failure::Data(anyhow!("--simulate: {other}")),
    }
}

/// The CLI's names of the plan's options: its flags.
fn flag(o: PlanOpt) -> &'static str {
    match o {
        PlanOpt::Area => "--area",
        PlanOpt::Route => "--route",
        PlanOpt::Scenario => "--scenario",
        PlanOpt::Sigma => "--sigma",
        PlanOpt::TrackSigma => "--track-sigma",
        PlanOpt::SensorHeight => "--sensor-height",
        PlanOpt::Grid => "--grid",
        PlanOpt::TargetError => "--target-error",
        PlanOpt::Suggest => "--suggest",
        PlanOpt::Origin => "--origin",
        PlanOpt::Speed => "--speed",
        PlanOpt::GroundAlt => "--ground-alt",
        PlanOpt::Simulate => "--simulate",
    }
}

fn failure(e: &PlanFailure) -> Failure {
    Failure::Data(anyhow!(
        "{}",
        e.render(flag, |h| super::input::hint_flag(h).to_string())
    ))
}

/// The options of the flags.
fn options(a: &PlanArgs) -> PlanOptions {
    PlanOptions {
        sigma_deg: a.sigma,
        bias_known: a.bias == BiasArg::Known,
        track_sigma: a.track_sigma,
        sensor_height: a.sensor_height,
        elevation_noise: a.elevation_noise,
        grid: a.grid,
        target_error: a.target_error,
        suggest: a.suggest,
        origin: a.origin,
        speed: a.speed,
        ground_alt: a.ground_alt,
    }
}

/// The search's progress on a terminal.
struct Bar(std::sync::OnceLock<indicatif::ProgressBar>);

impl Progress for Bar {
    fn start(&self, total: u64) {
        let _ = self.0.set(super::bench::progress(total, "second legs"));
    }
    fn tick(&self) {
        if let Some(pb) = self.0.get() {
            pb.inc(1);
        }
    }
}

pub(crate) fn run(a: &PlanArgs) -> Result<(), Failure> {
    let o = options(a);
    o.check().map_err(|e| failure(&e))?;
    check_all_outputs(a)?;
    let prepared = plan_run::prepare(
        &AreaSource::Arg(&a.area),
        &RouteSource::File(&a.route),
        a.scenario.as_deref(),
        &o,
        a.simulate.is_some(),
    )
    .map_err(|e| failure(&e))?;
    // The simulation first: its limits (reports, looks) refuse a run in a moment, where the
    // plan may take long before.
    let simulated = match &a.simulate {
        Some(_) => Some(
            prepared
                .simulate(a.seed)
                .map_err(|e| failure(&e))?
                .map_err(|e| simulate_error(e, a))?,
        ),
        None => None,
    };
    let bar = Bar(std::sync::OnceLock::new());
    let done = prepared.plan(&bar).map_err(|e| failure(&e))?;
    if let Some(pb) = bar.0.get() {
        pb.finish_and_clear();
    }
    write_outputs(a, &done)?;
    if let (Some(sim), Some(dir)) = (&simulated, &a.simulate) {
        super::simulate::write_simulation(sim, dir)?;
    }
    report(
        a,
        &done.outcome,
        done.suggested.as_ref(),
        simulated.as_ref(),
    );
    Ok(())
}

/// Writes every output (each output was checked before anything was computed), each
/// file by the one output rule, streamed.
fn write_outputs(a: &PlanArgs, done: &PlanRun) -> Result<(), Failure> {
    let inputs = &done.prepared.inputs;
    let outcome = &done.outcome;
    let suggested = done.suggested.as_ref();
    let out = &a.out;
    let frame = inputs.frame.as_ref();
    std::fs::create_dir_all(out).other_ctx(format!("creating {}", out.display()))?;
    let write = |name: &str, fill: &dyn Fn(&mut dyn std::io::Write) -> std::io::Result<()>| {
        let p = out.join(name);
        senloc_io::files::write_with(&p, fill).other_ctx(format!("writing {}", p.display()))
    };
    let grid_files = |stem: &str, o: &PlanOutcome| -> Result<(), Failure> {
        write(&format!("{stem}.csv"), &|w| {
            app::with_cells(o, |c| senloc_io::plan::write_plan_csv(w, c, frame))
        })?;
        write(&format!("{stem}.geojson"), &|w| {
            app::with_cells(o, |c| senloc_io::plan::write_plan_geojson(w, c, frame))
        })
    };
    grid_files("plan", outcome)?;
    let lines = inputs.route.lines();
    draw(outcome, &lines, &[], "plan", a, out)?;
    if let Some((s, after)) = suggested {
        grid_files("plan-suggested", after)?;
        let leg: Vec<[f64; 2]> = s.pass.track.samples().iter().map(|p| [p.x, p.y]).collect();
        draw(after, &lines, &[leg], "plan-suggested", a, out)?;
    }
    let summary = done.summary_json();
    write("plan.json", &|w| w.write_all(summary.as_bytes()))
}

/// What the run found, on stdout.
fn report(
    a: &PlanArgs,
    outcome: &PlanOutcome,
    suggested: Option<&(Suggestion, PlanOutcome)>,
    simulated: Option<&senloc_sim::Simulation>,
) {
    print_outcome("plan", outcome, a.target_error);
    if let Some((s, after)) = suggested {
        println!(
            "suggested second leg: course {:.0} deg, offset {:.0} m, height {:.0} m, {:.1} m/s \
             ({} candidates)",
            s.direction_deg, s.offset_m, s.height_m, s.speed, s.tried
        );
        println!(
            "worst 95% radial error: before {}, after {}",
            worst_text(&s.before),
            worst_text(&s.after)
        );
        print_outcome("with the suggested leg", after, a.target_error);
    }
    if let (Some(sim), Some(dir)) = (simulated, &a.simulate) {
        println!(
            "simulated {} reports of {} sensors into {}",
            sim.reports.len(),
            sim.truth.len(),
            dir.display()
        );
    }
    println!("wrote {}", a.out.display());
}

fn worst_text(w: &senloc_sim::survey::Worst) -> String {
    if w.located == 0 {
        format!("all {} point(s) unlocatable", w.unlocatable)
    } else if w.unlocatable > 0 {
        format!(
            "{} point(s) unlocatable (worst of the rest {:.1} m)",
            w.unlocatable, w.max_r95
        )
    } else {
        format!("{:.1} m", w.max_r95)
    }
}

fn print_outcome(what: &str, o: &PlanOutcome, target: f64) {
    println!(
        "{what}: {} point(s); 95% radial error median {}, worst {}; share under {target} m: \
         {:.1}%",
        o.grid.points.len(),
        if o.median_r95.is_finite() {
            format!("{:.1} m", o.median_r95)
        } else {
            "unlocatable".into()
        },
        worst_text(&o.worst),
        100.0 * o.share_under
    );
}

/// Draws a heat map into `out`: each picture whole or absent.
fn draw(
    o: &PlanOutcome,
    route: &[Vec<[f64; 2]>],
    suggested: &[Vec<[f64; 2]>],
    stem: &str,
    a: &PlanArgs,
    out: &Path,
) -> Result<(), Failure> {
    let mut map = HeatMap::new(format!(
        "Predicted 95% radial error{}",
        if suggested.is_empty() {
            ""
        } else {
            ", with the suggested second leg"
        }
    ));
    map.points = o.grid.points.clone();
    map.values = o.predictions.iter().map(|p| p.r95).collect();
    map.spacing = o.grid.spacing;
    map.route = route.to_vec();
    map.suggested = suggested.to_vec();
    map.target = a.target_error;
    map.note = Some(format!(
        "{:.1}% of the {} point(s) at or under {} m; Cramér–Rao bound with the reporting \
         rules and the exact delay, bias {}.",
        100.0 * o.share_under,
        o.grid.points.len(),
        a.target_error,
        if a.bias == BiasArg::Known {
            "known"
        } else {
            "unknown"
        }
    ));
    // senloc-plot writes each picture by the one output rule (atomic, a link followed, a
    // FIFO written in place).
    heat_map(&map, &out.join(stem)).other_ctx("drawing the plan")?;
    Ok(())
}
