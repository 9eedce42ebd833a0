//! The Python binding of senloc (`senloc._senloc`): named columns borrowed from numpy
//! arrays (and lists of text) into senloc-io's column reader, keyword options into
//! senloc-app's typed settings, senloc-app's pipeline run with the GIL released, the
//! results back as the CLI's JSON document. Nothing here is a rule of its own: every check
//! and message is the library's; the Python package (`python/senloc`) shapes the results.

use std::sync::Mutex;

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use senloc_app::options::{LocateOptions, NoiseModelName, TrackSigma};
use senloc_app::settings::{FieldSettings, LossName, MethodName};
use senloc_app::{LocateSettings, OutputFormat};
use senloc_core::warning::Hint;
use senloc_io::reports::columns::{ColumnTable, NamedColumn, Values};
use senloc_io::write::{ResultsMeta, SensorFailure, SensorResult};
use senloc_io::{InputError, LoadError, LoadOptions};

create_exception!(
    _senloc,
    SenlocInputError,
    PyValueError,
    "Bad input: a table, row or column senloc refuses (the message names them)."
);

/// One column as Python gave it: a numpy array borrowed, or text copied.
enum Held<'py> {
    F64(PyReadonlyArray1<'py, f64>),
    I64(PyReadonlyArray1<'py, i64>),
    Text(Vec<Option<String>>),
    Coded(PyReadonlyArray1<'py, i64>, Vec<Option<String>>),
}

/// A table's columns as Python gave them, held while their slices are lent out.
struct HeldTable<'py> {
    name: String,
    columns: Vec<(String, Held<'py>)>,
}

impl<'py> HeldTable<'py> {
    /// A dict of column name to a 1-D numpy array (f64 or i64, borrowed), a list of
    /// str / None, or a tuple (codes, names): int64 codes into a list of str (-1 missing).
    fn of(name: String, d: &Bound<'py, PyDict>) -> PyResult<Self> {
        let mut columns = Vec::with_capacity(d.len());
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            let held = if let Ok(a) = v.extract::<PyReadonlyArray1<'py, f64>>() {
                Held::F64(a)
            } else if let Ok(a) = v.extract::<PyReadonlyArray1<'py, i64>>() {
                Held::I64(a)
            } else if let Ok((codes, names)) =
                v.extract::<(PyReadonlyArray1<'py, i64>, Vec<Option<String>>)>()
            {
                Held::Coded(codes, names)
            } else if let Ok(t) = v.extract::<Vec<Option<String>>>() {
                Held::Text(t)
            } else {
                return Err(SenlocInputError::new_err(format!(
                    "{name}: column '{key}': expected numbers (float64 or int64) or text"
                )));
            };
            columns.push((key, held));
        }
        Ok(HeldTable { name, columns })
    }

    /// The table as senloc-io's column reader takes it, borrowing the arrays.
    fn view(&self) -> PyResult<ColumnTable<'_>> {
        let mut columns = Vec::with_capacity(self.columns.len());
        for (name, h) in &self.columns {
            let values = match h {
                Held::F64(a) => Values::F64(a.as_slice().map_err(|e| {
                    SenlocInputError::new_err(format!("{}: column '{name}': {e}", self.name))
                })?),
                Held::I64(a) => Values::I64(a.as_slice().map_err(|e| {
                    SenlocInputError::new_err(format!("{}: column '{name}': {e}", self.name))
                })?),
                Held::Text(t) => Values::Text(t),
                Held::Coded(c, names) => Values::Coded {
                    codes: c.as_slice().map_err(|e| {
                        SenlocInputError::new_err(format!("{}: column '{name}': {e}", self.name))
                    })?,
                    names,
                },
            };
            columns.push(NamedColumn { name, values });
        }
        Ok(ColumnTable {
            name: self.name.clone(),
            columns,
        })
    }
}

/// The keyword options of a run, by the CLI's flag names in snake_case.
struct Kw<'a, 'py>(&'a Bound<'py, PyDict>);

impl<'py> Kw<'_, 'py> {
    fn get<T: FromPyObjectOwned<'py>>(&self, name: &str) -> PyResult<Option<T>> {
        match self.0.get_item(name)? {
            Some(v) if !v.is_none() => v.extract::<T>().map(Some).map_err(|e| {
                let e: PyErr = e.into();
                SenlocInputError::new_err(format!("{name}: {e}"))
            }),
            _ => Ok(None),
        }
    }

    fn flag(&self, name: &str) -> PyResult<bool> {
        Ok(self.get::<bool>(name)?.unwrap_or(false))
    }
}

fn bad(option: &str, why: impl std::fmt::Display) -> PyErr {
    SenlocInputError::new_err(format!("{option}: {why}"))
}

/// A value checked by the rule that returns why it is refused.
fn checked<T: Copy>(
    option: &str,
    v: Option<T>,
    problem: impl Fn(T) -> Option<String>,
) -> PyResult<Option<T>> {
    match v {
        Some(x) => match problem(x) {
            Some(why) => Err(bad(option, why)),
            None => Ok(Some(x)),
        },
        None => Ok(None),
    }
}

/// The field's settings of the keywords (or of `settings`, a `config.json` text).
fn field_settings(kw: &Kw<'_, '_>) -> PyResult<FieldSettings> {
    if let Some(text) = kw.get::<String>("settings")? {
        return FieldSettings::parse(&text, "settings").map_err(|e| bad("settings", e));
    }
    let bias = match kw.0.get_item("bias")? {
        None => None,
        Some(v) if v.is_none() => None,
        Some(v) => match v.extract::<f64>() {
            Ok(d) => Some(d),
            Err(_) => match v.extract::<String>() {
                Ok(s) if s.trim().eq_ignore_ascii_case("estimate") => None,
                _ => return Err(bad("bias", "expected \"estimate\" or a bias in degrees")),
            },
        },
    };
    let sound_speed = match kw.0.get_item("sound_speed")? {
        None => None,
        Some(v) if v.is_none() => None,
        Some(v) => match v.extract::<f64>() {
            Ok(c) => Some(c),
            Err(_) => match v.extract::<String>() {
                Ok(s) if s.trim().eq_ignore_ascii_case("none") => Some(f64::INFINITY),
                _ => return Err(bad("sound_speed", "expected a speed in m/s or \"none\"")),
            },
        },
    };
    let method = match kw.get::<String>("method")?.as_deref() {
        None | Some("ml") => MethodName::Ml,
        Some("classic") => MethodName::Classic,
        Some(m) => {
            return Err(bad(
                "method",
                format!("'{m}': expected \"ml\" or \"classic\""),
            ));
        }
    };
    let loss = match kw.get::<String>("loss")?.as_deref() {
        None | Some("l2") => LossName::L2,
        Some("huber") => LossName::Huber,
        Some("andrews") => LossName::Andrews,
        Some("cauchy") => LossName::Cauchy,
        Some(l) => {
            return Err(bad(
                "loss",
                format!("'{l}': expected \"l2\", \"huber\", \"andrews\" or \"cauchy\""),
            ));
        }
    };
    let f = FieldSettings {
        sound_speed_m_s: sound_speed,
        temperature_c: kw.get::<f64>("temperature")?,
        origin: kw.get::<(f64, f64)>("origin")?.map(|(a, b)| [a, b]),
        ground_alt_m: kw.get::<f64>("ground_alt")?,
        method,
        loss,
        bias_deg: bias,
        estimate_wind: estimates(kw)?.1,
    };
    if f.sound_speed_m_s.is_some() && f.temperature_c.is_some() {
        return Err(bad(
            "sound_speed",
            "give sound_speed or temperature, not both",
        ));
    }
    f.validate()
        .map_err(|e| bad(option_of(e.field), e.message))?;
    Ok(f)
}

/// The keyword of a field of the settings.
fn option_of(field: &str) -> &'static str {
    match field {
        "sound_speed_m_s" => "sound_speed",
        "temperature_c" => "temperature",
        "origin" => "origin",
        "ground_alt_m" => "ground_alt",
        "loss" => "loss",
        "bias_deg" => "bias",
        "estimate_wind" => "estimate",
        _ => "method",
    }
}

/// `estimate`: "clock", "wind", or a list of them.
fn estimates(kw: &Kw<'_, '_>) -> PyResult<(bool, bool)> {
    let words: Vec<String> = match kw.0.get_item("estimate")? {
        None => Vec::new(),
        Some(v) if v.is_none() => Vec::new(),
        Some(v) => match v.extract::<String>() {
            Ok(s) => vec![s],
            Err(_) => v
                .extract::<Vec<String>>()
                .map_err(|_| bad("estimate", "expected \"clock\", \"wind\" or a list of them"))?,
        },
    };
    let mut out = (false, false);
    for w in words {
        match w.as_str() {
            "clock" => out.0 = true,
            "wind" => out.1 = true,
            other => {
                return Err(bad(
                    "estimate",
                    format!("'{other}': expected \"clock\" or \"wind\""),
                ));
            }
        }
    }
    Ok(out)
}

/// `track_sigma`: metres per axis, or "hdop" / "hdop:UERE".
fn track_sigma(kw: &Kw<'_, '_>) -> PyResult<Option<TrackSigma>> {
    let Some(v) = kw.0.get_item("track_sigma")?.filter(|v| !v.is_none()) else {
        return Ok(None);
    };
    let t = if let Ok(m) = v.extract::<f64>() {
        TrackSigma::Metres(m)
    } else {
        let s: String = v
            .extract()
            .map_err(|_| bad("track_sigma", "expected metres or \"hdop[:UERE]\""))?;
        let rest = s
            .trim()
            .strip_prefix("hdop")
            .ok_or_else(|| bad("track_sigma", "expected metres or \"hdop[:UERE]\""))?;
        let uere = match rest.strip_prefix(':') {
            Some(u) => u
                .trim()
                .parse::<f64>()
                .map_err(|_| bad("track_sigma", "expected hdop:UERE, the UERE in m"))?,
            None if rest.is_empty() => senloc_io::DEFAULT_UERE_M,
            None => return Err(bad("track_sigma", "expected metres or \"hdop[:UERE]\"")),
        };
        TrackSigma::Hdop { uere }
    };
    match senloc_app::options::track_sigma_problem(t) {
        Some(why) => Err(bad("track_sigma", why)),
        None => Ok(Some(t)),
    }
}

/// `locate`'s own options of the keywords.
fn locate_options(kw: &Kw<'_, '_>) -> PyResult<LocateOptions> {
    let (estimate_clock, estimate_wind) = estimates(kw)?;
    let noise_model = match kw.get::<String>("noise_model")?.as_deref() {
        None | Some("constant") => NoiseModelName::Constant,
        Some("range") => NoiseModelName::Range,
        Some("elevation") => NoiseModelName::Elevation,
        Some(n) => {
            return Err(bad(
                "noise_model",
                format!("'{n}': expected \"constant\", \"range\" or \"elevation\""),
            ));
        }
    };
    let prior = kw.get::<(f64, f64)>("bias_prior")?;
    if let Some((m, sd)) = prior {
        if !m.is_finite()
            || !sd.is_finite()
            || sd <= 0.0
            || m.abs() > senloc_app::settings::MAX_BIAS_DEG
            || sd > 1e6
        {
            return Err(bad(
                "bias_prior",
                "expected (DEG, SD) in degrees, e.g. (12.5, 3) (SD > 0)",
            ));
        }
    }
    let d = LocateOptions::default();
    Ok(LocateOptions {
        bias_prior: prior.map(|(m, sd)| (m.to_radians(), sd.to_radians())),
        trust_bias: kw.flag("trust_bias")?,
        sigma_deg: kw.get::<f64>("sigma")?,
        k1_deg: kw.get::<f64>("k1")?,
        bins: kw.get::<u32>("bins")?,
        noise_model,
        residuals: kw.flag("residuals")?,
        passes: kw.get::<usize>("passes")?.unwrap_or(d.passes),
        increment: kw.get::<usize>("increment")?.unwrap_or(d.increment),
        estimate_clock,
        estimate_wind,
        wind: checked(
            "wind",
            kw.get::<(f64, f64)>("wind")?.map(|(e, n)| [e, n]),
            senloc_app::options::wind_problem,
        )?,
        track_sigma: track_sigma(kw)?,
        sensor_height: checked(
            "sensor_height",
            kw.get::<f64>("sensor_height")?,
            senloc_core::ml::sensor_height_problem,
        )?,
    })
}

/// The keyword of an option of `locate`.
fn keyword(o: senloc_app::options::Opt) -> &'static str {
    use senloc_app::options::Opt;
    match o {
        Opt::Method => "method",
        Opt::Bias => "bias",
        Opt::BiasPrior => "bias_prior",
        Opt::TrustBias => "trust_bias",
        Opt::Loss => "loss",
        Opt::Bins => "bins",
        Opt::NoiseModel => "noise_model",
        Opt::Sigma => "sigma",
        Opt::K1 => "k1",
        Opt::Estimate => "estimate",
        Opt::Wind => "wind",
        Opt::TrackSigma => "track_sigma",
        Opt::SensorHeight => "sensor_height",
        Opt::Residuals => "residuals",
    }
}

/// The reading options of the keywords.
fn load_options(
    kw: &Kw<'_, '_>,
    field: &FieldSettings,
    o: &LocateOptions,
) -> PyResult<LoadOptions> {
    let time_epoch = match kw.get::<String>("time_epoch")? {
        Some(t) => Some(senloc_io::time::parse_rfc3339(&t).map_err(|e| bad("time_epoch", e))?),
        None => None,
    };
    let time_zone = match kw.get::<String>("time_zone")? {
        Some(z) => Some(senloc_io::time::parse_zone(&z).map_err(|e| bad("time_zone", e))?),
        None => None,
    };
    let mut options = LoadOptions {
        track_format: None,
        origin: None,
        ground_alt: None,
        time_offset: checked(
            "time_offset",
            kw.get::<f64>("time_offset")?,
            senloc_app::options::time_offset_problem,
        )?
        .unwrap_or(0.0),
        time_epoch,
        time_zone,
        max_gap: checked(
            "max_gap",
            kw.get::<f64>("max_gap")?,
            senloc_app::options::max_gap_problem,
        )?,
        skip_bad_rows: kw.flag("skip_bad_rows")?,
        track_sigma_from_hdop: None,
    };
    field.apply_to(&mut options);
    options.track_sigma_from_hdop = o.hdop_uere();
    Ok(options)
}

/// What a user of the Python package can do about a warning, in its keywords.
fn py_hint(h: Hint) -> Option<String> {
    Some(
        match h {
            Hint::BiasPrior => "bias_prior=(DEG, SD) gives a compass reading",
            Hint::Residuals => "residuals=True shows each report's residual",
            Hint::TrustBias => "trust_bias=True keeps the given bias",
            Hint::GiveBias => "bias=DEG gives it",
            Hint::RobustLoss => "loss=\"huber\" or loss=\"andrews\"",
            Hint::GiveSigma => "sigma=DEG, or a sigma column, gives the noise",
            Hint::EstimateSigma => {
                "leaving out sigma and k1 (and the reports' sigma column) has the noise estimated"
            }
            Hint::GiveClock => {
                "time_offset=-S corrects a clock measured S seconds late (clock_offset_s = S)"
            }
        }
        .to_string(),
    )
}

/// The keyword that gives what an input error asks for.
fn hint_option(h: senloc_io::error::InputHint) -> &'static str {
    use senloc_io::error::InputHint;
    match h {
        InputHint::Origin => "origin=(LAT, LON)",
        InputHint::TimeEpoch => "time_epoch=\"RFC3339\"",
        InputHint::TimeZone => "time_zone=\"+HH:MM\"",
        InputHint::GroundAlt => "ground_alt=M",
        InputHint::Speed => "speed=M/S",
    }
}

/// An input error in the package's words: the table (where a file would be), the row
/// (where a line would be), the column.
fn input_words(e: &InputError) -> String {
    let mut s = e.file.display().to_string();
    if let Some(l) = e.line {
        s.push_str(&format!(" row {l}"));
    }
    if let Some(f) = &e.field {
        s.push_str(&format!(", column '{f}'"));
    }
    s.push_str(": ");
    s.push_str(&e.message);
    if let Some(h) = e.hint {
        s.push_str(&format!(" (give {})", hint_option(h)));
    }
    s
}

/// The exception of a load error: `SenlocInputError` with `table`, `row`, `column` (of the
/// first error) and `errors` (every bad row as `(row, column, message)`).
fn load_error(py: Python<'_>, e: LoadError) -> PyErr {
    load_error_then(
        py,
        e,
        "give skip_bad_rows=True to locate from the good rows (each bad one counted against \
         its sensor)",
    )
}

/// [`load_error`] with `after` said after the bad rows.
fn load_error_then(py: Python<'_>, e: LoadError, after: &str) -> PyErr {
    let (message, rows): (String, Vec<&InputError>) = match &e {
        LoadError::Input(e) => (input_words(e), vec![e]),
        LoadError::BadRows(b) => {
            let mut text = b.message_with(input_words);
            text.push('\n');
            text.push_str(after);
            (text, b.rows.iter().map(|r| &r.error).collect())
        }
    };
    let err = SenlocInputError::new_err(message);
    let v = err.value(py);
    let first = rows.first();
    let _ = v.setattr("table", first.map(|e| e.file.display().to_string()));
    let _ = v.setattr("row", first.and_then(|e| e.line));
    let _ = v.setattr("column", first.and_then(|e| e.field.clone()));
    let all: Vec<(Option<usize>, Option<String>, String)> = rows
        .iter()
        .map(|e| (e.line, e.field.clone(), e.message.clone()))
        .collect();
    let _ = v.setattr("errors", all);
    err
}

/// A run's results as the CLI writes them, kept for the JSON document a caller may ask
/// for ([`Document::json`]): the records and the document's other members.
#[pyclass(frozen, module = "senloc._senloc")]
struct Document {
    ok: Vec<SensorResult>,
    failed: Vec<SensorFailure>,
    meta: ResultsMeta,
}

#[pymethods]
impl Document {
    /// The CLI's JSON document (`senloc locate --format json`) of the run.
    fn json(&self, py: Python<'_>) -> PyResult<String> {
        let out = py.detach(|| {
            let mut buf = Vec::new();
            senloc_io::write_results_json_meta(&mut buf, &self.ok, &self.failed, &self.meta)
                .map(|()| buf)
        });
        out.map(|b| String::from_utf8_lossy(&b).into_owned())
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }

    /// The document's members beside `sensors` and `failed`, as JSON text.
    fn meta(&self) -> PyResult<String> {
        serde_json::to_string(&self.meta).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }
}

/// One column of the sensors table as it is gathered, sensor by sensor.
enum Col {
    /// Numbers; NaN where a sensor has none (a numpy float64 array).
    F64(Vec<f64>),
    /// Counts (a numpy int64 array).
    I64(Vec<i64>),
    /// Python objects (text, None, flags, lists).
    Obj(Vec<Py<PyAny>>),
}

/// The sensors table's columns, by name in the order of the package's `SENSOR_COLUMNS`,
/// gathered in one pass over the records (located, then failed), as the JSON writes each
/// field: a value a record leaves out is NaN (numbers) or None.
fn sensor_columns<'py>(
    py: Python<'py>,
    ok: &[SensorResult],
    failed: &[SensorFailure],
) -> PyResult<Bound<'py, PyDict>> {
    let n = ok.len() + failed.len();
    let nan = f64::NAN;
    let o = |v: Option<f64>| v.unwrap_or(nan);
    #[allow(clippy::cast_precision_loss)]
    let u = |v: Option<usize>| v.map_or(nan, |k| k as f64);
    let none = || py.None();
    let text = |t: &str| -> Py<PyAny> { pyo3::types::PyString::new(py, t).into_any().unbind() };
    let opt_text = |t: Option<&str>| t.map_or_else(none, text);
    let flag = |b: Option<bool>| -> Py<PyAny> {
        match b {
            Some(b) => pyo3::types::PyBool::new(py, b)
                .to_owned()
                .into_any()
                .unbind(),
            None => py.None(),
        }
    };
    let skipped = |groups: &[senloc_io::write::SkipGroup]| -> PyResult<Py<PyAny>> {
        let l = PyList::empty(py);
        for g in groups {
            let d = PyDict::new(py);
            d.set_item("reason", &g.reason)?;
            d.set_item("message", &g.message)?;
            d.set_item("count", g.count)?;
            d.set_item("lines", &g.lines)?;
            l.append(d)?;
        }
        Ok(l.into_any().unbind())
    };
    let notes =
        |v: Vec<String>| -> PyResult<Py<PyAny>> { Ok(PyList::new(py, v)?.into_any().unbind()) };
    macro_rules! cols {
        ($($name:literal => $kind:ident),* $(,)?) => {
            [$(($name, Col::$kind(Vec::with_capacity(n)))),*]
        };
    }
    let mut c = cols![
        "id" => Obj, "x" => F64, "y" => F64, "bias_deg" => F64, "n_reports" => I64,
        "method" => Obj, "bias_estimated" => Obj, "bias_spread_deg" => F64,
        "n_triplets" => F64, "increments" => Obj, "passes" => F64, "sd_x" => F64,
        "sd_y" => F64, "cov_xy" => F64, "sd_bias_deg" => F64,
        "ellipse95_semi_major_m" => F64, "ellipse95_semi_minor_m" => F64,
        "ellipse95_orientation_deg" => F64, "sigma_deg" => F64, "rms_residual_deg" => F64,
        "iterations" => F64, "converged" => Obj, "warnings" => Obj, "lat" => F64,
        "lon" => F64, "origin_lat" => F64, "origin_lon" => F64, "ground_alt_m" => F64,
        "convergence_deg" => F64, "time_epoch" => Obj, "status" => Obj,
        "status_reasons" => Obj, "n_skipped" => I64, "skipped" => Obj,
        "termination" => Obj, "clock_offset_s" => F64, "sd_clock_s" => F64, "error" => Obj,
    ];
    for r in ok {
        let e = r.ellipse95;
        let mut k = 0;
        let mut push = |v: Cell| {
            match (&mut c[k].1, v) {
                (Col::F64(col), Cell::F(x)) => col.push(x),
                (Col::I64(col), Cell::I(x)) => col.push(x),
                (Col::Obj(col), Cell::O(x)) => col.push(x),
                // The table below names each column's kind once: a mismatch is a bug
                // here, shown as a missing value rather than a crash.
                (Col::F64(col), _) => col.push(nan),
                (Col::I64(col), _) => col.push(0),
                (Col::Obj(col), _) => col.push(py.None()),
            }
            k += 1;
        };
        push(Cell::O(text(&r.id)));
        push(Cell::F(r.x));
        push(Cell::F(r.y));
        push(Cell::F(r.bias_deg));
        push(Cell::I(i64::try_from(r.n_reports).unwrap_or(i64::MAX)));
        push(Cell::O(text(&r.method)));
        push(Cell::O(flag(Some(r.bias_estimated))));
        push(Cell::F(o(r.bias_spread_deg)));
        push(Cell::F(u(r.n_triplets)));
        push(Cell::O(match &r.increments {
            Some(v) => PyList::new(py, v)?.into_any().unbind(),
            None => none(),
        }));
        push(Cell::F(u(r.passes)));
        push(Cell::F(o(r.sd_x)));
        push(Cell::F(o(r.sd_y)));
        push(Cell::F(o(r.cov_xy)));
        push(Cell::F(o(r.sd_bias_deg)));
        push(Cell::F(o(e.map(|e| e.semi_major_m))));
        push(Cell::F(o(e.map(|e| e.semi_minor_m))));
        push(Cell::F(o(e.map(|e| e.orientation_deg))));
        push(Cell::F(o(r.sigma_deg)));
        push(Cell::F(o(r.rms_residual_deg)));
        push(Cell::F(u(r.iterations)));
        push(Cell::O(flag(r.converged)));
        push(Cell::O(notes(
            r.warnings.iter().map(ToString::to_string).collect(),
        )?));
        push(Cell::F(o(r.lat)));
        push(Cell::F(o(r.lon)));
        push(Cell::F(o(r.origin_lat)));
        push(Cell::F(o(r.origin_lon)));
        push(Cell::F(o(r.ground_alt_m)));
        push(Cell::F(o(r.convergence_deg)));
        push(Cell::O(opt_text(r.time_epoch.as_deref())));
        push(Cell::O(text(r.status.as_str())));
        push(Cell::O(notes(
            r.status_reasons.iter().map(ToString::to_string).collect(),
        )?));
        push(Cell::I(i64::try_from(r.n_skipped).unwrap_or(i64::MAX)));
        push(Cell::O(skipped(&r.skipped)?));
        push(Cell::O(opt_text(r.termination.as_deref())));
        push(Cell::F(o(r.clock_offset_s)));
        push(Cell::F(o(r.sd_clock_s)));
        push(Cell::O(none()));
    }
    for f in failed {
        for (name, col) in &mut c {
            match (*name, col) {
                ("id", Col::Obj(v)) => v.push(text(&f.id)),
                ("status", Col::Obj(v)) => v.push(text(f.status.as_str())),
                ("error", Col::Obj(v)) => v.push(text(&f.error)),
                ("skipped", Col::Obj(v)) => v.push(skipped(&f.skipped)?),
                ("warnings" | "status_reasons", Col::Obj(v)) => {
                    v.push(PyList::empty(py).into_any().unbind());
                }
                ("n_reports", Col::I64(v)) => {
                    v.push(i64::try_from(f.n_reports).unwrap_or(i64::MAX))
                }
                ("n_skipped", Col::I64(v)) => {
                    v.push(i64::try_from(f.n_skipped).unwrap_or(i64::MAX))
                }
                (_, Col::F64(v)) => v.push(nan),
                (_, Col::I64(v)) => v.push(0),
                (_, Col::Obj(v)) => v.push(py.None()),
            }
        }
    }
    let d = PyDict::new(py);
    for (name, col) in c {
        match col {
            Col::F64(v) => d.set_item(name, PyArray1::from_vec(py, v))?,
            Col::I64(v) => d.set_item(name, PyArray1::from_vec(py, v))?,
            Col::Obj(v) => d.set_item(name, PyList::new(py, v)?)?,
        }
    }
    Ok(d)
}

/// The sensors' full covariances: the (n, k, k) array, the parameters' names and units.
type FullCovariance<'py> = (Bound<'py, PyAny>, Vec<String>, Vec<String>);

/// The full covariance of every sensor (located then failed), as the JSON's `covariance`
/// gives it: an (n, k, k) float64 array (NaN for a sensor without one; a sensor of fewer
/// parameters padded with NaN), its parameters' names and units; `None` when no sensor
/// has one.
fn covariances<'py>(
    py: Python<'py>,
    ok: &[SensorResult],
    n_failed: usize,
) -> PyResult<Option<FullCovariance<'py>>> {
    let widest = ok
        .iter()
        .filter_map(|r| r.covariance.as_ref())
        .max_by_key(|c| c.parameters.len());
    let Some(widest) = widest else {
        return Ok(None);
    };
    let k = widest.parameters.len();
    let n = ok.len() + n_failed;
    let mut v = vec![f64::NAN; n * k * k];
    for (s, r) in ok.iter().enumerate() {
        let Some(c) = &r.covariance else { continue };
        for (i, row) in c.matrix.iter().enumerate().take(k) {
            for (j, x) in row.iter().enumerate().take(k) {
                v[(s * k + i) * k + j] = *x;
            }
        }
    }
    let a = PyArray1::from_vec(py, v).reshape([n, k, k])?.into_any();
    Ok(Some((a, widest.parameters.clone(), widest.units.clone())))
}

/// One value pushed into a column.
enum Cell {
    F(f64),
    I(i64),
    O(Py<PyAny>),
}

/// What `locate` hands back: the sensors' columns, their full covariances
/// ([`covariances`]), the run's [`Document`], the residuals CSV, the input notes and the
/// rejected rows CSV.
type LocateOut<'py> = (
    Bound<'py, PyDict>,
    Option<FullCovariance<'py>>,
    Document,
    String,
    Vec<String>,
    String,
);

/// Locates every sensor of the reports (a dict of columns) joined to the tracks (a list
/// of (name, dict of columns)), with the keyword options: the sensors table's columns
/// (gathered in Rust, see [`sensor_columns`]), the [`Document`] of the run, the residuals
/// CSV (empty unless asked), the input notes, and the rejected rows CSV.
#[pyfunction]
#[pyo3(signature = (reports, tracks, options))]
fn locate<'py>(
    py: Python<'py>,
    reports: &Bound<'py, PyDict>,
    tracks: &Bound<'py, PyList>,
    options: &Bound<'py, PyDict>,
) -> PyResult<LocateOut<'py>> {
    let kw = Kw(options);
    let field = field_settings(&kw)?;
    let opts = locate_options(&kw)?;
    let settings: LocateSettings = opts
        .settings(&field)
        .map_err(|e| SenlocInputError::new_err(e.render(keyword)))?;
    let load = load_options(&kw, &field, &opts)?;
    let (rep, held) = hold(reports, tracks)?;
    let rep_view = rep.view()?;
    let track_views: Vec<ColumnTable<'_>> =
        held.iter().map(HeldTable::view).collect::<PyResult<_>>()?;
    let residuals = opts.residuals;
    let interrupt = Interrupt::default();
    let stop = || interrupt.stopped();
    type Out = Result<Option<(Document, String, Vec<String>, String)>, String>;
    let out: Result<Out, LoadError> = py.detach(|| {
        let loaded = senloc_io::load_columns(&rep_view, &track_views, &load)?;
        let Some(done) = senloc_app::locate_until(&loaded, &settings, residuals, &stop) else {
            return Ok(Ok(None));
        };
        let done = done.rendered(py_hint);
        let run = settings.run_meta(&load);
        // The document's members as the CLI's writer makes them (format_located's JSON).
        let mut meta = senloc_app::results_meta(&loaded, Some(&run));
        meta.wind = done.wind.clone();
        let mut res = Vec::new();
        if residuals {
            if let Err(e) = senloc_io::write_residuals_csv(&mut res, &done.residuals) {
                return Ok(Err(e.to_string()));
            }
        }
        let mut rejects = Vec::new();
        if !loaded.bad_rows.is_empty() {
            if let Err(e) =
                senloc_io::badrows::write_rejects_csv(&mut rejects, "reports", &loaded.bad_rows)
            {
                return Ok(Err(e.to_string()));
            }
        }
        Ok(Ok(Some((
            Document {
                ok: done.ok,
                failed: done.failed,
                meta,
            },
            String::from_utf8_lossy(&res).into_owned(),
            loaded.notes.clone(),
            String::from_utf8_lossy(&rejects).into_owned(),
        ))))
    });
    match out {
        Err(e) => Err(load_error(py, e)),
        Ok(Err(e)) => Err(PyRuntimeError::new_err(e)),
        Ok(Ok(None)) => Err(interrupt.error()),
        Ok(Ok(Some((doc, res, notes, rejects)))) => {
            let cols = sensor_columns(py, &doc.ok, &doc.failed)?;
            let cov = covariances(py, &doc.ok, doc.failed.len())?;
            Ok((cols, cov, doc, res, notes, rejects))
        }
    }
}

/// Simulates a scenario (`kind`: "path" of a TOML file, "toml" text, or "json" text of its
/// table) with `seed` (default: the scenario's, else 1): the texts of reports.csv, track.csv
/// and truth.csv as `senloc simulate` writes them.
#[pyfunction]
#[pyo3(signature = (scenario, kind, seed=None))]
fn simulate(
    py: Python<'_>,
    scenario: String,
    kind: &str,
    seed: Option<u64>,
) -> PyResult<(String, String, String)> {
    let parsed = match kind {
        "path" => senloc_sim::Scenario::load(&scenario),
        "toml" => senloc_sim::Scenario::from_toml_str(&scenario),
        _ => {
            let v: toml::Value = serde_json::from_str(&scenario).map_err(|e| bad("scenario", e))?;
            let text = toml::to_string(&v).map_err(|e| bad("scenario", e))?;
            senloc_sim::Scenario::from_toml_str(&text)
        }
    }
    .map_err(|e| SenlocInputError::new_err(e.to_string()))?;
    let seed = seed.or(parsed.seed).unwrap_or(1);
    let out = py.detach(|| -> Result<[Vec<u8>; 3], String> {
        let sim = senloc_sim::simulate(&parsed, seed).map_err(|e| e.to_string())?;
        if let Some(m) = senloc_app::simulation::flat_problem(&sim) {
            return Err(m);
        }
        senloc_app::simulation::flat_csvs(&sim).map_err(|e| e.to_string())
    });
    let [r, t, u] = out.map_err(SenlocInputError::new_err)?;
    let text = |b: Vec<u8>| String::from_utf8_lossy(&b).into_owned();
    Ok((text(r), text(t), text(u)))
}

/// The Cramér–Rao bound of each sensor of the reports (joined to the tracks) at its true
/// position in `truth` (a truth CSV's text), with the keyword options of `senloc crlb`:
/// the CLI's JSON document and the sensors the truth leaves out.
#[pyfunction]
#[pyo3(signature = (reports, tracks, truth, options))]
fn crlb<'py>(
    py: Python<'py>,
    reports: &Bound<'py, PyDict>,
    tracks: &Bound<'py, PyList>,
    truth: String,
    options: &Bound<'py, PyDict>,
) -> PyResult<(String, Vec<String>)> {
    let kw = Kw(options);
    let sigma = kw
        .get::<f64>("sigma")?
        .ok_or_else(|| bad("sigma", "the bearing noise (degrees) is needed"))?;
    senloc_app::crlb::check_sigma(sigma).map_err(|e| bad("sigma", e))?;
    let field = field_settings(&kw)?;
    let opts = locate_options(&kw)?;
    let model = senloc_app::crlb::bound_model(field.sound_speed(), kw.flag("bias_known")?, &opts);
    let wind_unknown = opts.estimate_wind;
    let load = load_options(&kw, &field, &opts)?;
    let (rep, held) = hold(reports, tracks)?;
    let rep_view = rep.view()?;
    let track_views: Vec<ColumnTable<'_>> =
        held.iter().map(HeldTable::view).collect::<PyResult<_>>()?;
    let out = py.detach(
        || -> Result<Result<(String, Vec<String>), String>, LoadError> {
            let loaded = senloc_io::load_columns(&rep_view, &track_views, &load)?;
            let truth = senloc_io::truth::parse_truth_in_frame(
                &truth,
                std::path::Path::new("truth"),
                loaded.truth_frame(),
                loaded.dataset.track_extent(),
            )?;
            Ok(
                senloc_app::crlb::crlb(&loaded, &truth, sigma, &model, wind_unknown)
                    .map(|b| (senloc_app::crlb::bounds_json(&b).to_string(), b.no_truth))
                    .map_err(|e| e.to_string()),
            )
        },
    );
    match out {
        Err(e) => Err(load_error(py, e)),
        Ok(Err(e)) => Err(SenlocInputError::new_err(e)),
        Ok(Ok(v)) => Ok(v),
    }
}

/// Fixes every group of the observations (a dict of columns: `group`, `x`, `y` or `lat`,
/// `lon`, `bearing`, optional `station`) with the keyword options of `senloc fix`
/// (`estimator`, `tuning`, `sigma`, `origin`): the CLI's JSON document.
#[pyfunction]
#[pyo3(signature = (observations, options))]
fn fix<'py>(
    py: Python<'py>,
    observations: &Bound<'py, PyDict>,
    options: &Bound<'py, PyDict>,
) -> PyResult<String> {
    use senloc_app::fix::{FixEstimatorName, FixOpt, FixSettings};
    let kw = Kw(options);
    let estimator = match kw.get::<String>("estimator")? {
        None => FixEstimatorName::Mle,
        Some(e) => FixEstimatorName::from_name(&e).ok_or_else(|| {
            let names: Vec<String> = FixEstimatorName::ALL
                .iter()
                .map(|(n, _)| format!("\"{n}\""))
                .collect();
            bad("estimator", format!("'{e}': expected {}", names.join(", ")))
        })?,
    };
    let settings = FixSettings::new(
        estimator,
        kw.get::<f64>("tuning")?
            .unwrap_or(senloc_app::fix::DEFAULT_TUNING),
        kw.get::<f64>("sigma")?,
        kw.get::<(f64, f64)>("origin")?,
    )
    .map_err(|e| {
        SenlocInputError::new_err(e.render(|o| match o {
            FixOpt::Tuning => "tuning",
            FixOpt::Sigma => "sigma",
        }))
    })?;
    let held = HeldTable::of("observations".into(), observations)?;
    let view = held.view()?;
    let interrupt = Interrupt::default();
    type Out = Result<Option<Result<String, String>>, LoadError>;
    let out: Out = py.detach(|| {
        let obs = senloc_io::reports::columns::read_observation_columns(&view)?;
        let prepared = match senloc_app::fix::prepare_fixes(obs, &settings) {
            Ok(p) => p,
            Err(e) => return Ok(Some(Err(e.to_string()))),
        };
        let Some(run) = prepared.solve_until(&|| !interrupt.stopped()) else {
            return Ok(None);
        };
        Ok(Some(
            senloc_app::fix::format_fixes(&run, OutputFormat::Json, false)
                .map(|b| String::from_utf8_lossy(&b).into_owned())
                .map_err(|e| e.to_string()),
        ))
    });
    let out = match out {
        Ok(None) => return Err(interrupt.error()),
        Ok(Some(v)) => Ok(v),
        Err(e) => Err(e),
    };
    match out {
        Err(e) => Err(load_error_then(
            py,
            e,
            "nothing was fixed: correct the rows named (every group is fixed from a table \
             without bad rows)",
        )),
        Ok(Err(e)) => Err(SenlocInputError::new_err(e)),
        Ok(Ok(v)) => Ok(v),
    }
}

/// The keyword of an option of `plan`.
fn plan_keyword(o: senloc_app::plan_run::PlanOpt) -> &'static str {
    use senloc_app::plan_run::PlanOpt;
    match o {
        PlanOpt::Area => "area",
        PlanOpt::Route => "route",
        PlanOpt::Scenario => "scenario",
        PlanOpt::Sigma => "sigma",
        PlanOpt::TrackSigma => "track_sigma",
        PlanOpt::SensorHeight => "sensor_height",
        PlanOpt::Grid => "grid",
        PlanOpt::TargetError => "target_error",
        PlanOpt::Suggest => "suggest",
        PlanOpt::Origin => "origin",
        PlanOpt::Speed => "speed",
        PlanOpt::GroundAlt => "ground_alt",
        PlanOpt::Simulate => "simulate",
    }
}

/// `plan`'s options of the keywords (the CLI's defaults where one is not given).
fn plan_options(kw: &Kw<'_, '_>) -> PyResult<senloc_app::plan_run::PlanOptions> {
    let d = senloc_app::plan_run::PlanOptions::default();
    let bias_known = match kw.get::<String>("bias")?.as_deref() {
        None | Some("unknown") => false,
        Some("known") => true,
        Some(b) => {
            return Err(bad(
                "bias",
                format!("'{b}': expected \"known\" or \"unknown\""),
            ));
        }
    };
    Ok(senloc_app::plan_run::PlanOptions {
        sigma_deg: kw.get::<f64>("sigma")?,
        bias_known,
        track_sigma: kw.get::<f64>("track_sigma")?.unwrap_or(d.track_sigma),
        sensor_height: kw.get::<f64>("sensor_height")?.unwrap_or(d.sensor_height),
        elevation_noise: kw.flag("elevation_noise")?,
        grid: kw.get::<f64>("grid")?.unwrap_or(d.grid),
        target_error: kw.get::<f64>("target_error")?.unwrap_or(d.target_error),
        suggest: kw.flag("suggest")?,
        origin: kw.get::<(f64, f64)>("origin")?,
        speed: kw.get::<f64>("speed")?,
        ground_alt: kw.get::<f64>("ground_alt")?.unwrap_or(d.ground_alt),
    })
}

/// Python's Ctrl-C seen from a run that has let go of the GIL: asked on the thread that
/// called in (where Python delivers signals), it takes the GIL for a moment to look, and
/// keeps the exception the signal handler raised (KeyboardInterrupt, or whatever a
/// handler of the user's raised) to give back.
#[derive(Default)]
struct Interrupt(Mutex<Option<PyErr>>);

impl Interrupt {
    /// Whether a signal handler has raised since the run began.
    fn stopped(&self) -> bool {
        Python::attach(|py| match py.check_signals() {
            Ok(()) => false,
            Err(e) => {
                if let Ok(mut g) = self.0.lock() {
                    *g = Some(e);
                }
                true
            }
        })
    }

    /// The exception to raise for a run that stopped.
    fn error(self) -> PyErr {
        self.0
            .into_inner()
            .ok()
            .flatten()
            .unwrap_or_else(|| PyKeyboardInterrupt::new_err("interrupted"))
    }
}

/// A plan's progress as Python sees it: nothing shown, the interrupt looked at.
impl senloc_app::plan_run::Progress for Interrupt {
    fn start(&self, _: u64) {}
    fn tick(&self) {}
    fn go_on(&self) -> bool {
        !self.stopped()
    }
}

/// A plan's failure as `SenlocInputError`: the message in the package's keywords, and for
/// a file's error its `table` (the file), `row` (its line) and `column` (the field).
fn plan_error(py: Python<'_>, e: &senloc_app::plan_run::PlanFailure) -> PyErr {
    let err =
        SenlocInputError::new_err(e.render(plan_keyword, |h| format!("give {}", hint_option(h))));
    let v = err.value(py);
    let located = e.located();
    let _ = v.setattr(
        "table",
        located.and_then(|l| l.file.as_ref().map(|f| f.display().to_string())),
    );
    let _ = v.setattr("row", located.and_then(|l| l.line));
    let _ = v.setattr("column", located.and_then(|l| l.field.clone()));
    let errors: Vec<(Option<usize>, Option<String>, String)> = located
        .map(|l| (l.line, l.field.clone(), l.message.clone()))
        .into_iter()
        .collect();
    let _ = v.setattr("errors", errors);
    err
}

/// Plans a survey as `senloc plan` does: `area` is `("arg", text)` (as `--area` takes
/// it: a box or a file's path), `("box", (x_min, y_min, x_max, y_max))` or `("text",
/// text, name)` (a file's text, read by its name's extension); `route` is `("file",
/// path)` or `("text", text, name)`; `scenario` the path of the rules' scenario file.
/// Returns the plan's CSV, the suggested leg's plan CSV (with `suggest`) and the summary's
/// JSON, as the CLI writes plan.csv, plan-suggested.csv and plan.json.
#[pyfunction]
#[pyo3(signature = (area, route, scenario, options))]
fn plan<'py>(
    py: Python<'py>,
    area: &Bound<'py, PyTuple>,
    route: &Bound<'py, PyTuple>,
    scenario: Option<String>,
    options: &Bound<'py, PyDict>,
) -> PyResult<(String, Option<String>, String)> {
    use senloc_app::plan_run::{AreaSource, PlanFailure, RouteSource};
    use std::path::{Path, PathBuf};
    let kw = Kw(options);
    let o = plan_options(&kw)?;
    let area_kind: String = area.get_item(0)?.extract()?;
    let (area_text, area_name, area_box): (String, PathBuf, Option<[f64; 4]>) =
        match area_kind.as_str() {
            "box" => {
                let b: (f64, f64, f64, f64) = area
                    .get_item(1)?
                    .extract()
                    .map_err(|_| bad("area", "expected a box (x_min, y_min, x_max, y_max)"))?;
                (String::new(), PathBuf::new(), Some([b.0, b.1, b.2, b.3]))
            }
            "text" => (
                area.get_item(1)?.extract()?,
                PathBuf::from(area.get_item(2)?.extract::<String>()?),
                None,
            ),
            _ => (area.get_item(1)?.extract()?, PathBuf::new(), None),
        };
    let route_kind: String = route.get_item(0)?.extract()?;
    let route_first: String = route.get_item(1)?.extract()?;
    let route_name: Option<String> = if route_kind == "text" {
        Some(route.get_item(2)?.extract()?)
    } else {
        None
    };
    let interrupt = Interrupt::default();
    let out = py.detach(|| {
        let area = match (area_kind.as_str(), area_box) {
            (_, Some(b)) => AreaSource::Box(b),
            ("text", None) => AreaSource::Text {
                text: &area_text,
                path: &area_name,
            },
            _ => AreaSource::Arg(&area_text),
        };
        let route = match &route_name {
            Some(n) => RouteSource::Text {
                text: &route_first,
                path: Path::new(n),
            },
            None => RouteSource::File(Path::new(&route_first)),
        };
        let done = senloc_app::plan_run::run(
            &area,
            &route,
            scenario.as_deref().map(Path::new),
            &o,
            &interrupt,
        )?;
        Ok::<_, senloc_app::plan_run::PlanFailure>((
            done.csv(false).unwrap_or_default(),
            done.csv(true),
            done.summary_json(),
        ))
    });
    match out {
        Err(PlanFailure::Stopped) => Err(interrupt.error()),
        Err(e) => Err(plan_error(py, &e)),
        Ok(v) => Ok(v),
    }
}

/// The reports and tracks of a call, held while their columns are lent out.
fn hold<'py>(
    reports: &Bound<'py, PyDict>,
    tracks: &Bound<'py, PyList>,
) -> PyResult<(HeldTable<'py>, Vec<HeldTable<'py>>)> {
    let rep = HeldTable::of("reports".into(), reports)?;
    let mut held = Vec::with_capacity(tracks.len());
    for t in tracks.iter() {
        let t = t.cast::<PyTuple>()?;
        let name: String = t.get_item(0)?.extract()?;
        let cols = t.get_item(1)?;
        held.push(HeldTable::of(name, cols.cast::<PyDict>()?)?);
    }
    Ok((rep, held))
}

/// The version of senloc the module was built from.
#[pyfunction]
fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

#[pymodule]
fn _senloc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("SenlocInputError", m.py().get_type::<SenlocInputError>())?;
    m.add_class::<Document>()?;
    m.add_function(wrap_pyfunction!(locate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(crlb, m)?)?;
    m.add_function(wrap_pyfunction!(fix, m)?)?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    Ok(())
}
