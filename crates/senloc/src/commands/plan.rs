//! `senloc plan`: the predicted 95% radial error of a planned route over an area, with
//! `--suggest` the second leg that most reduces the worst of it; thin over
//! [`senloc_io::plan`] (the files), [`senloc_app::plan`] and [`senloc_sim::survey`].

use crate::exit::{DataContext, Failure, OtherContext};
use anyhow::anyhow;
use clap::ValueEnum;
use senloc_app::plan::{self as app, Area, PlanError, PlanOutcome, PlanRefusal};
use senloc_io::geo::LocalFrame;
use senloc_plot::{HeatMap, heat_map};
use senloc_sim::route::{OpenLegs, Route, RouteNoise, simulate_route};
use senloc_sim::survey::{PlanNoise, PlanRules, SuggestOptions, Suggestion, suggest};
use senloc_sim::{Field, Noise, Scenario, SensorSpec};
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
    #[arg(long, default_value_t = 50.0)]
    pub grid: f64,
    /// The error (m) a sensor should be located within (95% radial); the share of the
    /// area at or under it is printed.
    #[arg(long, default_value_t = 10.0)]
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

/// Whether `--area` is a box (numbers and commas) rather than a file: a file of that name
/// is the file; any count of numbers is a box, so that a box of three is refused as a box.
fn is_box(s: &str) -> bool {
    s.contains(',')
        && s.split(',').all(|p| p.trim().parse::<f64>().is_ok())
        && !Path::new(s).exists()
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
    if !is_box(&a.area) {
        inputs.push(("--area", Path::new(&a.area)));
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

pub(crate) fn run(a: &PlanArgs) -> Result<(), Failure> {
    check_flags(a)?;
    check_all_outputs(a)?;
    let inputs = read_inputs(a)?;
    let (rules, sigma) = rules_of(a, &inputs.field, &inputs.noise);
    let grid =
        app::grid(&inputs.area, a.grid).map_err(|m| Failure::Data(anyhow!("--area: {m}")))?;
    // The simulation first: its limits (reports, looks) refuse a run in a moment, where the
    // plan may take long before.
    let simulated = simulate(a, &inputs, sigma)?;
    let (outcome, suggested) = plan_all(a, &inputs, &rules, grid)?;
    write_outputs(a, &inputs, &rules, &outcome, suggested.as_ref())?;
    if let (Some(sim), Some(dir)) = (&simulated, &a.simulate) {
        super::simulate::write_simulation(sim, dir)?;
    }
    report(a, &outcome, suggested.as_ref(), simulated.as_ref());
    Ok(())
}

/// The flags' own values, before any file is read.
fn check_flags(a: &PlanArgs) -> Result<(), Failure> {
    if !(a.track_sigma.is_finite() && (0.0..=1000.0).contains(&a.track_sigma)) {
        return Err(Failure::Data(anyhow!(
            "--track-sigma {}: expected metres from 0 to 1000",
            a.track_sigma
        )));
    }
    for (flag, v) in [("--grid", a.grid), ("--target-error", a.target_error)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(Failure::Data(anyhow!(
                "{flag} {v}: expected a positive number"
            )));
        }
    }
    if let Some(why) = a.sigma.and_then(senloc_io::reports::sigma_problem) {
        // A report's own sigma's rule (one in senloc-io), as locate has it.
        return Err(Failure::Data(anyhow!("--sigma: {why}")));
    }
    // locate's rule for the ground altitude (one in senloc-app's settings).
    if senloc_app::settings::ground_alt_problem(a.ground_alt).is_some() {
        let max = senloc_app::settings::MAX_GROUND_ALT_M;
        return Err(Failure::Data(anyhow!(
            "--ground-alt {}: expected metres, -{max} to {max}",
            a.ground_alt
        )));
    }
    if let Some(v) = a.speed {
        if !(v.is_finite() && v > 0.0) {
            return Err(Failure::Data(anyhow!(
                "--speed {v}: expected a positive number of metres per second"
            )));
        }
    }
    // locate's limit and words (one rule in the core).
    if let Some(why) = senloc_core::ml::sensor_height_problem(a.sensor_height) {
        return Err(Failure::Data(anyhow!("--sensor-height: {why}")));
    }
    Ok(())
}

/// What the plan is of: the frame, the area, the route and the reporting rules.
struct Inputs {
    frame: Option<LocalFrame>,
    area: Area,
    bounds: [f64; 4],
    route: Route,
    field: Field,
    noise: Noise,
}

/// A reader's error with the flag that fixes it, where one does (its typed hint).
fn with_hint(e: PlanError, prefix: &str) -> Failure {
    match e.hint {
        Some(h) => Failure::Data(anyhow!("{prefix}{e} ({})", super::input::hint_flag(h))),
        None => Failure::Data(anyhow!("{prefix}{e}")),
    }
}

/// Reads the area, the scenario's rules and the route (its open legs bounded by the area
/// and the rules' range); the rules are the scenario's, else the route file's own tables.
fn read_inputs(a: &PlanArgs) -> Result<Inputs, Failure> {
    let frame = a
        .origin
        .map(|(lat, lon)| LocalFrame::new(lat, lon, a.ground_alt))
        .transpose()
        .data_ctx("--origin")?;
    let area = if is_box(&a.area) {
        senloc_io::plan::parse_box(&a.area, frame.as_ref()).map_err(|e| with_hint(e, "--area "))?
    } else {
        senloc_io::plan::read_area(Path::new(&a.area), frame.as_ref())
            .map_err(|e| with_hint(e, ""))?
    };
    if a.simulate.is_some() && !matches!(area, Area::Points(_)) {
        return Err(Failure::Data(anyhow!(
            "--simulate needs an --area that lists sensors (a CSV or GeoJSON of points)"
        )));
    }
    let scenario_rules = match &a.scenario {
        Some(p) => {
            let s = Scenario::load(p).data_err()?;
            Some((s.field, s.noise))
        }
        None => None,
    };
    let bounds = area
        .bounds()
        .ok_or_else(|| Failure::Data(anyhow!("--area: the area is empty")))?;
    let open = OpenLegs {
        area: bounds,
        range: scenario_rules
            .as_ref()
            .map_or_else(|| Field::default().range_m, |(f, _)| f.range_m),
    };
    let ctx = app::RouteContext {
        frame: frame.as_ref(),
        ground_alt: a.ground_alt,
        open: Some(&open),
        speed: a.speed,
    };
    let route = app::read_route(&a.route, &ctx).map_err(|e| with_hint(e, ""))?;
    let (field, noise) = scenario_rules
        .or_else(|| {
            route
                .field
                .clone()
                .map(|f| (f, route.noise.clone().unwrap_or_default()))
        })
        .or_else(|| route.noise.clone().map(|n| (Field::default(), n)))
        .unwrap_or_default();
    Ok(Inputs {
        frame,
        area,
        bounds,
        route,
        field,
        noise,
    })
}

/// The plan's rules from the field's and the flags, and the constant sigma (radians) where
/// there is one (the rules' range model has none).
fn rules_of(a: &PlanArgs, field: &Field, noise: &Noise) -> (PlanRules, Option<f64>) {
    let sigma = match a.sigma {
        Some(s) => Some(s.to_radians()),
        None if noise.k > 0.0 && !a.elevation_noise => None,
        None => Some(1f64.to_radians()),
    };
    let mut rules = PlanRules {
        track_sigma: a.track_sigma,
        sensor_height: a.sensor_height,
        ..PlanRules::of(field, noise, sigma, a.bias == BiasArg::Known)
    };
    if a.elevation_noise {
        if let PlanNoise::Constant(s) = rules.noise {
            rules.noise = PlanNoise::Elevation(s);
        }
    }
    (rules, sigma)
}

/// With `--simulate`, the route's reports at the area's sensors, by the plan's rules.
fn simulate(
    a: &PlanArgs,
    inputs: &Inputs,
    sigma: Option<f64>,
) -> Result<Option<senloc_sim::Simulation>, Failure> {
    if a.simulate.is_none() {
        return Ok(None);
    }
    let Area::Points(list) = &inputs.area else {
        return Err(Failure::Data(anyhow!(
            "--simulate needs an --area that lists sensors (a CSV or GeoJSON of points)"
        )));
    };
    let sensors: Vec<SensorSpec> = list
        .iter()
        .map(|(id, p)| SensorSpec {
            id: id.clone(),
            x: p[0],
            y: p[1],
            bias_deg: 0.0,
        })
        .collect();
    let noise = &inputs.noise;
    let noise_model = match sigma {
        Some(s) => RouteNoise::Constant(s),
        None => RouteNoise::Range {
            k: noise.k,
            sn_cpa: noise.sn_cpa,
        },
    };
    simulate_route(
        &inputs.route,
        &sensors,
        &inputs.field,
        noise_model,
        noise.mean_deg,
        a.seed,
    )
    .map(Some)
    .map_err(|e| simulate_error(e, a))
}

/// The plan over the grid, and with `--suggest` the second leg and the plan with it.
fn plan_all(
    a: &PlanArgs,
    inputs: &Inputs,
    rules: &PlanRules,
    grid: app::Grid,
) -> Result<(PlanOutcome, Option<(Suggestion, PlanOutcome)>), Failure> {
    let outcome =
        app::plan(&inputs.route, rules, grid.clone(), a.target_error).map_err(|e| match e {
            // The work bound: the grid, the area and the rules are as much to change.
            PlanRefusal::Work(m) => Failure::Data(anyhow!("{m} (--grid, --area, --scenario)")),
            PlanRefusal::Route(m) => Failure::Data(anyhow!("--route {}: {m}", a.route.display())),
        })?;
    let suggested = if a.suggest {
        Some(run_suggest(&inputs.route, rules, &grid, inputs.bounds, a)?)
    } else {
        None
    };
    Ok((outcome, suggested))
}

/// Writes every output (each output was checked before anything was computed), each
/// file by the one output rule, streamed.
fn write_outputs(
    a: &PlanArgs,
    inputs: &Inputs,
    rules: &PlanRules,
    outcome: &PlanOutcome,
    suggested: Option<&(Suggestion, PlanOutcome)>,
) -> Result<(), Failure> {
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
    let summary = app::summary_json(
        outcome,
        rules,
        &inputs.route,
        suggested.map(|(s, o)| (s, o)),
    );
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

fn run_suggest(
    route: &Route,
    rules: &PlanRules,
    grid: &app::Grid,
    bounds: [f64; 4],
    a: &PlanArgs,
) -> Result<(Suggestion, PlanOutcome), Failure> {
    let Some(first) = route.passes.first() else {
        return Err(Failure::Data(anyhow!(
            "--suggest: the route has no first leg"
        )));
    };
    let first_only = Route {
        passes: vec![first.clone()],
        field: None,
        noise: None,
    };
    let opts = SuggestOptions::around(bounds, first, rules.range);
    let pb = super::bench::progress(opts.candidates() as u64, "second legs");
    let s = suggest(&first_only, rules, &grid.points, &opts, 2500, &|| pb.inc(1))
        .map_err(|m| Failure::Data(anyhow!("--suggest: {m}")))?;
    pb.finish_and_clear();
    let after = app::plan_with(&first_only, &s, rules, grid.clone(), a.target_error)
        .map_err(|m| Failure::Data(anyhow!("--suggest: {m}")))?;
    Ok((s, after))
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
