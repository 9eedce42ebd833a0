//! `senloc calibrate`: a located field refined from ordinary traffic, every sensor's
//! position and bias solved jointly with the paths of the vehicles it heard, anchored by
//! the field's own GPS-located estimates and surveyed sensors.

use crate::commands::track::{PathArgs, read_field_and_reports};
use crate::exit::{Failure, OtherContext};
use anyhow::anyhow;
use senloc_app::calibration::{CalibrateError, Surveyed, calibrate_reports};
use senloc_app::tracking::field_frame;
use std::path::{Path, PathBuf};

const CALIBRATE_AFTER_HELP: &str = "\
Every sensor's (x, y, bias) and every vehicle's path (the tracker's cubic B-spline) are
solved together by maximum likelihood with the exact delay and a robust loss, each
sensor's estimate and covariance in the field's results taken as its anchor (what the
GPS-logged passes of `locate` fixed), a surveyed sensor's position (--known) added.
The refined field is a results JSON as `locate` writes it: `track` and `plot` read it.
Where the anchors leave the field's translation, rotation or scale free, nothing is
written and the message says which anchor fixes it.

Each sensor's residuals are tested for a change of its bias at an unknown time (a
sensor kicked or blown over) at --false-alarm per sensor (Bonferroni over the splits:
the rate is at most that). A sensor found changed is solved again as two, before and
after, the anchor with the one before; its record is the sensor after, its
`calibration.bump` says when (a 95% bracket) and what it was before.

With --harmonics K each sensor's bias is a constant and harmonics of the bearing up to
order K, solved jointly with the rest; each sensor's order is grown while the Bayesian
information criterion falls, and `calibration.harmonics` gives the terms with their sds.

Exit codes: 0 every vehicle used and the solve converged; 3 the field was written but a
vehicle, sensor or report was left out, or the solve did not converge; 2 bad input, or
anchors that do not fix the field, nothing written; 1 an internal error.";

#[derive(Debug, clap::Args)]
#[command(after_help = CALIBRATE_AFTER_HELP)]
pub(crate) struct CalibrateArgs {
    /// The located field: the results JSON of `senloc locate` (ml).
    #[arg(long)]
    pub field: PathBuf,
    /// Reports CSV of the traffic: sensor, time, bearing, optional target (one vehicle per
    /// target; reports that name none are associated with the field), weight.
    #[arg(long)]
    pub reports: PathBuf,
    #[command(flatten)]
    pub path: PathArgs,
    /// Surveyed sensors: a CSV of sensor, x, y (the field's metres) or sensor, lat, lon.
    #[arg(long)]
    pub known: Option<PathBuf>,
    /// The surveyed positions' sd (m per axis).
    #[arg(long, value_parser = crate::commands::track::positive, default_value_t = 1.0)]
    pub known_sd: f64,
    /// The change test's false-alarm rate per sensor (at most): a sensor whose bias
    /// changed during the traffic (kicked, blown over) is found at this rate and solved
    /// again with a bias each side; 0 tests none.
    #[arg(long, value_parser = false_alarm, default_value_t = senloc_app::calibration::BUMP_FALSE_ALARM)]
    pub false_alarm: f64,
    /// The highest order of harmonics of the bearing in each sensor's bias (a direction
    /// finder's array errors), 0 to 4; each sensor's own order is chosen by BIC. 0: a
    /// constant bias.
    #[arg(long, value_parser = clap::value_parser!(u8).range(0..=4), default_value_t = 0)]
    pub harmonics: u8,
    /// Write the refined field here instead of standard output.
    #[arg(long, short)]
    pub output: Option<PathBuf>,
}

fn false_alarm(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if (0.0..1.0).contains(&v) => Ok(v),
        _ => Err(format!("{s}: expected a rate of at least 0 and below 1")),
    }
}

fn check_files(a: &CalibrateArgs) -> Result<(), Failure> {
    let mut inputs: Vec<(&str, &Path)> = vec![
        ("--field", a.field.as_path()),
        ("--reports", a.reports.as_path()),
    ];
    inputs.extend(a.known.iter().map(|p| ("--known", p.as_path())));
    let outputs: Vec<(&str, &Path)> = a.output.iter().map(|p| ("--output", p.as_path())).collect();
    crate::commands::track::check_io(&inputs, &outputs, &[])
}

pub(crate) fn run(a: &CalibrateArgs) -> Result<(), Failure> {
    let settings = a.path.settings(1.0)?;
    check_files(a)?;
    let (field, reports) = read_field_and_reports(&a.field, &a.reports)?;
    let surveyed = match &a.known {
        None => Vec::new(),
        Some(p) => {
            let frame = field_frame(&field).map_err(|e| Failure::Data(anyhow!("{e}")))?;
            let tf = match &frame {
                Some(f) => senloc_io::truth::TruthFrame::Earth {
                    frame: f,
                    origin_given: true,
                },
                None => senloc_io::truth::TruthFrame::Local,
            };
            senloc_io::truth::read_truth_in_frame(p, tf, None)
                .map_err(crate::commands::input::input_failure)?
                .into_iter()
                .map(|r| Surveyed {
                    id: r.sensor,
                    x: r.x,
                    y: r.y,
                    sd_m: a.known_sd,
                })
                .collect()
        }
    };
    let run = calibrate_reports(
        &field,
        &reports,
        &settings,
        &surveyed,
        &senloc_app::calibration::CalibrateOptions {
            false_alarm: a.false_alarm,
            harmonics: usize::from(a.harmonics),
        },
    )
    .map_err(|e| match e {
        CalibrateError::Input(m) | CalibrateError::Unfixed(m) => Failure::Data(anyhow!(m)),
        CalibrateError::Solve(m) => Failure::Data(anyhow!("the joint solve failed: {m}")),
    })?;
    let mut out = Vec::new();
    senloc_io::write::write_results_json_meta(
        &mut out,
        &run.field.sensors,
        &run.field.failed,
        &run.field.meta,
    )
    .other_ctx("formatting")?;
    super::emit(&out, a.output.as_deref())?;
    say(&run);
    if run.complete() {
        Ok(())
    } else {
        Err(Failure::Partial(anyhow!(
            "some of the traffic or the field was left out, or the solve did not converge \
             (see above)"
        )))
    }
}

/// What a user should know, on standard error: the vehicles, the gain, each motion's sd.
fn say(run: &senloc_app::calibration::CalibrateRun) {
    for n in &run.notes {
        eprintln!("senloc: warning: {n}");
    }
    if let Some(a) = run.association {
        eprintln!(
            "senloc: the reports name no vehicle: {} reports assigned to one, {} shared \
             between two, {} fit none (clutter)",
            a.assigned, a.shared, a.clutter
        );
    }
    if run.reports_unplaced > 0 {
        eprintln!(
            "senloc: warning: {} reports name sensors the field does not hold: not used",
            run.reports_unplaced
        );
    }
    let Some(m) = &run.field.meta.calibration else {
        return;
    };
    for l in &m.vehicles_left_out {
        eprintln!(
            "senloc: warning: vehicle {} left out: {}",
            l.vehicle, l.reason
        );
    }
    let refined: Vec<&senloc_io::write::SensorCalibration> = run
        .field
        .sensors
        .iter()
        .filter_map(|s| s.calibration.as_deref())
        .collect();
    let rms = |f: &dyn Fn(&senloc_io::write::SensorCalibration) -> Option<f64>| {
        let v: Vec<f64> = refined.iter().filter_map(|c| f(c)).collect();
        (!v.is_empty()).then(|| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt())
    };
    let before = rms(&|c| c.sd_before_m);
    let after = rms(&|c| Some(c.sd_after_m)).unwrap_or(f64::NAN);
    eprintln!(
        "senloc: {} sensors refined from {} vehicle{} ({} reports, {} iterations{}): position \
         sd {}{after:.2} m RMS",
        refined.len(),
        m.vehicles,
        if m.vehicles == 1 { "" } else { "s" },
        m.reports,
        m.iterations,
        if m.converged { "" } else { ", not converged" },
        before.map_or(String::new(), |b| format!("{b:.2} m -> "))
    );
    for r in &run.field.sensors {
        let Some(b) = r.calibration.as_ref().and_then(|c| c.bump.as_ref()) else {
            continue;
        };
        let after = match (b.bias_after_deg, b.sd_bias_after_deg) {
            (Some(a), Some(sd)) => format!(
                "{a:.2} +- {sd:.2} degrees after ({} reports; moved {:.1} m)",
                b.reports_after,
                b.moved_m.unwrap_or(0.0)
            ),
            _ => "too few reports after it to solve it again".into(),
        };
        eprintln!(
            "senloc: sensor {}: its bias changed between {:.1} s and {:.1} s (95% bracket {:.1} \
             to {:.1} s; z {:.1} against {:.2} at a false-alarm rate of {}): {:.2}{} degrees \
             before, {after}",
            r.id,
            b.between_s[0],
            b.between_s[1],
            b.bracket_s[0],
            b.bracket_s[1],
            b.z,
            b.threshold,
            b.false_alarm,
            b.bias_before_deg,
            b.sd_bias_before_deg
                .map_or(String::new(), |s| format!(" +- {s:.2}")),
        );
    }
    if m.harmonics > 0 {
        let mut by_order = vec![0usize; m.harmonics + 1];
        for h in run
            .field
            .sensors
            .iter()
            .filter_map(|r| r.calibration.as_ref()?.harmonics.as_ref())
        {
            if let Some(c) = by_order.get_mut(h.order) {
                *c += 1;
            }
        }
        let words: Vec<String> = by_order
            .iter()
            .enumerate()
            .map(|(o, c)| format!("{c} of order {o}"))
            .collect();
        eprintln!(
            "senloc: the biases' harmonics of the bearing (BIC up to order {}): {}",
            m.harmonics,
            words.join(", ")
        );
    }
    let motions: Vec<String> = m
        .motions
        .iter()
        .map(|x| format!("{} {:.2} m", x.motion.replace('_', " "), x.sd_m))
        .collect();
    eprintln!(
        "senloc: the whole field's motions, sd: {}",
        motions.join(", ")
    );
}
