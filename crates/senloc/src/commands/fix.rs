//! `senloc fix`: emitter fixes from bearings taken at known stations (Lenth 1981); the
//! flags become [`senloc_app::fix::FixSettings`], the library fixes every group.

use crate::cli::{FixArgs, FixEstimatorArg, FixFormatArg};
use crate::exit::{DataContext, Failure};
use anyhow::anyhow;
use senloc_app::OutputFormat;
use senloc_app::fix::{FixEstimatorName, FixOpt, FixOutputError, FixSettings, GroupOutcome};
use senloc_io::LoadError;
use std::io::IsTerminal;

impl From<FixFormatArg> for OutputFormat {
    fn from(f: FixFormatArg) -> Self {
        match f {
            FixFormatArg::Json => OutputFormat::Json,
            FixFormatArg::Csv => OutputFormat::Csv,
            FixFormatArg::Geojson => OutputFormat::Geojson,
            FixFormatArg::Kml => OutputFormat::Kml,
            FixFormatArg::Table => OutputFormat::Table,
        }
    }
}

fn parse_origin(s: &str) -> Result<(f64, f64), Failure> {
    senloc_io::geo::parse_lat_lon(s).map_err(|why| Failure::Data(anyhow!("--origin '{s}': {why}")))
}

/// The settings of `fix`'s flags, by the library's checks.
fn settings(a: &FixArgs) -> Result<FixSettings, Failure> {
    let estimator = match a.estimator {
        FixEstimatorArg::Mle => FixEstimatorName::Mle,
        FixEstimatorArg::Huber => FixEstimatorName::Huber,
        FixEstimatorArg::Andrews => FixEstimatorName::Andrews,
        FixEstimatorArg::Lsq => FixEstimatorName::Lsq,
    };
    let origin = a.origin.as_deref().map(parse_origin).transpose()?;
    FixSettings::new(estimator, a.tuning, a.sigma, origin).map_err(|e| {
        Failure::Data(anyhow!(e.render(|o| match o {
            FixOpt::Tuning => "--tuning",
            FixOpt::Sigma => "--sigma",
        })))
    })
}

/// How many unreliable or failed groups are told on standard error, one line each, before
/// the rest are only counted (every one is in the output with its status and reason).
pub(crate) const TOLD_GROUPS: usize = 10;

/// The groups told on standard error: the first [`TOLD_GROUPS`] unreliable or failed ones
/// (and the warnings of those told), the rest counted.
struct Told<'a> {
    file: &'a str,
    lines: usize,
    untold: usize,
}

impl Told<'_> {
    fn see(&mut self, o: &GroupOutcome) {
        let mut say = |line: String| {
            if self.lines < TOLD_GROUPS {
                // Ids come from the file: shown, never sent to the terminal raw.
                eprintln!("{}", senloc_io::error::visible(&line));
                self.lines += 1;
                true
            } else {
                false
            }
        };
        let file = self.file;
        let told = match o {
            GroupOutcome::Fixed(r) => {
                let mut told = true;
                if let Some(reason) = &r.reason {
                    told &= say(format!(
                        "senloc: {file}: group '{}': unreliable: {reason}",
                        r.group
                    ));
                }
                for w in &r.warnings {
                    told &= say(format!("senloc: warning: {file}: group '{}': {w}", r.group));
                }
                told || (r.reason.is_none() && r.warnings.is_empty())
            }
            GroupOutcome::Failed(f) => say(format!(
                "senloc: {file}: group '{}': failed: {}",
                f.group, f.error
            )),
        };
        if !told {
            self.untold += 1;
        }
    }

    fn finish(&self) {
        if self.untold > 0 {
            eprintln!(
                "senloc: {}: {} more group{} unreliable, failed or with warnings, not told \
                 here: each is in the output with its status, reason and warnings",
                self.file,
                self.untold,
                if self.untold == 1 { "" } else { "s" }
            );
        }
    }
}

pub(super) fn run(a: &FixArgs) -> Result<(), Failure> {
    // Every output is checked before anything is read or written.
    if let Some(out) = &a.output {
        senloc_io::files::check_outputs(
            &[("--observations", a.observations.as_path())],
            &[("--output", out.as_path())],
        )
        .map_err(|e| Failure::Data(anyhow!(e)))?;
        if let Some(why) = senloc_io::files::folder_missing(out) {
            return Err(Failure::Data(anyhow!("--output {why}")));
        }
    }
    let settings = settings(a)?;
    let format = OutputFormat::chosen(
        a.format.map(OutputFormat::from),
        a.output.is_none() && std::io::stdout().is_terminal(),
    );
    if a.rays && !format.is_geographic() {
        return Err(Failure::Data(anyhow!(
            "--rays draws the bearing rays in --format geojson or kml"
        )));
    }
    let obs = senloc_io::read_observations(&a.observations).map_err(|e| match e {
        LoadError::Input(e) => super::input::input_failure(e),
        LoadError::BadRows(b) => Failure::Data(anyhow!(
            "{}\nnothing was fixed: correct the rows named (every group is fixed from a file \
             without bad rows)",
            super::input::bad_rows_text(&b)
        )),
    })?;
    if format.is_geographic() && !obs.geodetic && settings.origin.is_none() {
        return Err(Failure::Data(anyhow!(
            "--format {} places the fixes on the earth, but the stations are x, y in local \
             metres: give --origin LAT,LON, the WGS84 point where x = y = 0 (or the \
             stations as lat, lon)",
            format.name()
        )));
    }
    let prepared = senloc_app::fix::prepare_fixes(obs, &settings).data_err()?;
    if format.is_geographic() && prepared.frame.is_none() {
        return Err(Failure::Data(anyhow!(FixOutputError::NoOrigin { format })));
    }
    let file = a.observations.display().to_string();
    // The table shows every reason and warning; the other formats tell them on stderr.
    let tell = format != OutputFormat::Table || a.output.is_some();
    let mut told = Told {
        file: &file,
        lines: 0,
        untold: 0,
    };
    let mut summary = None;
    super::emit_with(a.output.as_deref(), |w| {
        let mut seen = |o: &GroupOutcome| {
            if tell {
                told.see(o);
            }
        };
        let s =
            senloc_app::fix::write_fixes(prepared, format, a.rays, w, &mut seen).map_err(|e| {
                match e {
                    FixOutputError::Io(e) => e,
                    other => std::io::Error::other(other.to_string()),
                }
            })?;
        summary = Some(s);
        Ok(())
    })?;
    told.finish();
    // A reader that stopped early stopped the run: nothing more to say.
    let Some(s) = summary else {
        return Ok(());
    };
    if s.located == s.groups {
        return Ok(());
    }
    Err(Failure::Partial(anyhow!(
        "{} groups: {} located, {} unreliable, {} failed (every group is in the output with \
         its status)",
        s.groups,
        s.located,
        s.unreliable,
        s.failed
    )))
}
