"""senloc from Python: locate bearing-only sensors from pandas, pyarrow or numpy data.

The work is done by senloc's Rust pipeline (the one the ``senloc`` command runs), with the
GIL released; the inputs take the CLI's column names and aliases, the options the CLI's flag
names in snake_case with the same defaults, and the results hold every field the CLI's JSON
gives (docs/output.md).

>>> import senloc
>>> senloc.__version__
'0.1.0'
"""

from __future__ import annotations

import json
import math
import warnings as _warnings
from typing import Any, Dict, Iterable, List, Mapping, Optional

import numpy as np

from . import _senloc

__version__: str = _senloc.version()

InputError = _senloc.SenlocInputError
"""Bad input (a ``ValueError``): the message names the table, the row (1-based, as
``df.iloc[row - 1]``) and the column; the attributes ``table``, ``row``, ``column`` give the
first, ``errors`` every bad row as ``(row, column, message)``."""


class SenlocWarning(UserWarning):
    """What a run assumed or skipped, and why an answer cannot be trusted."""


__all__ = [
    "FixResults",
    "InputError",
    "PlanResults",
    "Results",
    "SenlocWarning",
    "crlb",
    "fix",
    "locate",
    "plan",
    "simulate",
]

# The columns of the sensors table, in the order of docs/output.md's CSV (the JSON's fields
# flattened), failed sensors included.
SENSOR_COLUMNS = [
    "id", "x", "y", "bias_deg", "n_reports", "method", "bias_estimated",
    "bias_spread_deg", "n_triplets", "increments", "passes", "sd_x", "sd_y", "cov_xy",
    "sd_bias_deg", "ellipse95_semi_major_m", "ellipse95_semi_minor_m",
    "ellipse95_orientation_deg", "sigma_deg", "rms_residual_deg", "iterations",
    "converged", "warnings", "lat", "lon", "origin_lat", "origin_lon", "ground_alt_m",
    "convergence_deg", "time_epoch", "status", "status_reasons", "n_skipped", "skipped",
    "termination", "clock_offset_s", "sd_clock_s", "error",
]


def _is_table(v: Any) -> bool:
    mod = type(v).__module__
    return (
        (mod.startswith("pandas") and type(v).__name__ == "DataFrame")
        or (mod.startswith("pyarrow") and type(v).__name__ in ("Table", "RecordBatch"))
        or (isinstance(v, Mapping) and not any(_is_table(x) for x in v.values()))
    )


def _text(values: Iterable[Any]) -> List[Optional[str]]:
    out: List[Optional[str]] = []
    for v in values:
        if v is None or (isinstance(v, float) and math.isnan(v)):
            out.append(None)
        elif isinstance(v, str):
            out.append(v)
        elif hasattr(v, "isoformat"):
            out.append(_iso(v))
        else:
            out.append(str(v))
    return out


def _iso(t: Any) -> str:
    # A tz-aware time as UTC with Z; a naive one without an offset (time_zone applies).
    if getattr(t, "tzinfo", None) is not None:
        import datetime as _dt

        t = t.astimezone(_dt.timezone.utc).replace(tzinfo=None)
        return t.isoformat() + "Z"
    return t.isoformat()


def _coded(s: Any) -> Any:
    """A pandas text (or categorical) column as int64 codes into its distinct values
    (-1 missing): each distinct name crosses into Rust once."""
    import pandas as pd

    if isinstance(s.dtype, pd.CategoricalDtype):
        return (s.cat.codes.to_numpy().astype(np.int64), _text(s.cat.categories.tolist()))
    codes, uniques = pd.factorize(s, use_na_sentinel=True)
    return (codes.astype(np.int64, copy=False), _text(list(uniques)))


def _array(v: Any) -> Any:
    """A column as the binding takes it: float64 or int64 arrays as they are (no copy),
    other numbers as float64, times and text as a list of str / None."""
    a = np.asarray(v) if not isinstance(v, np.ndarray) else v
    if a.ndim != 1:
        raise InputError(f"expected a column of one dimension, got shape {a.shape}")
    if a.dtype == np.float64 or a.dtype == np.int64:
        return np.ascontiguousarray(a)
    if a.dtype.kind in "iub":
        return a.astype(np.int64)
    if a.dtype.kind == "f":
        return a.astype(np.float64)
    if a.dtype.kind == "M":
        import pandas as pd

        return _text(pd.to_datetime(a).to_pydatetime())
    return _text(a.tolist())


def _columns(table: Any, what: str) -> Dict[str, Any]:
    """The named columns of a pandas DataFrame, a pyarrow Table or a dict of arrays."""
    mod = type(table).__module__
    if mod.startswith("pandas"):
        cols: Dict[str, Any] = {}
        for name in table.columns:
            s = table[name]
            if str(s.dtype).startswith("datetime64"):
                cols[str(name)] = _text(s.dt.to_pydatetime().tolist()) if s.dt.tz is None else _text(
                    s.dt.tz_convert("UTC").dt.to_pydatetime().tolist()
                )
            elif s.dtype.kind in "fiub":
                cols[str(name)] = _array(s.to_numpy())
            else:
                cols[str(name)] = _coded(s)
        return cols
    if mod.startswith("pyarrow"):
        import pyarrow as pa

        cols = {}
        for name in table.column_names:
            c = table.column(name)
            t = c.type
            if pa.types.is_floating(t) or pa.types.is_integer(t):
                if c.null_count:
                    c = c.cast(pa.float64()).fill_null(float("nan"))
                # One chunk without nulls is taken without a copy.
                cols[name] = _array(c.to_numpy())
            elif pa.types.is_string(t) or pa.types.is_large_string(t) or pa.types.is_dictionary(t):
                enc = c.combine_chunks()
                if not pa.types.is_dictionary(enc.type):
                    enc = enc.dictionary_encode()
                codes = enc.indices.fill_null(-1).to_numpy(zero_copy_only=False).astype(np.int64)
                cols[name] = (codes, _text(enc.dictionary.to_pylist()))
            else:
                cols[name] = _text(c.to_pylist())
        return cols
    if isinstance(table, Mapping):
        return {str(k): _array(v) if not isinstance(v, list) else _array_or_text(v) for k, v in table.items()}
    raise TypeError(f"{what}: expected a pandas DataFrame, a pyarrow Table or a dict of arrays")


def _array_or_text(v: list) -> Any:
    if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        return np.asarray(v, dtype=np.float64 if any(isinstance(x, float) for x in v) else np.int64)
    return _text(v)


def _tracks(track: Any) -> list:
    """The tracks as (name, columns): one table is `track`; a list names each `track1`,
    `track2`, ...; a dict of tables names each by its key (as a file's name names it)."""
    if _is_table(track):
        return [("track", _columns(track, "track"))]
    if isinstance(track, Mapping):
        return [(str(k), _columns(v, f"track {k}")) for k, v in track.items()]
    if isinstance(track, (list, tuple)):
        return [(f"track{i + 1}", _columns(t, f"track {i + 1}")) for i, t in enumerate(track)]
    raise TypeError("track: expected a table, a list of tables or a dict of named tables")


_OPTIONS = {
    "method", "bias", "trust_bias", "bias_prior", "sigma", "k1", "loss", "bins",
    "noise_model", "residuals", "passes", "increment", "sound_speed", "temperature",
    "origin", "ground_alt", "time_offset", "time_epoch", "time_zone", "max_gap",
    "skip_bad_rows", "estimate", "wind", "track_sigma", "sensor_height", "settings",
}


def locate(reports: Any, track: Any, **options: Any) -> "Results":
    """Locate every sensor of ``reports`` from the ``track`` of the target(s).

    ``reports``: a pandas DataFrame, a pyarrow Table or a dict of numpy arrays with the
    columns of a reports CSV (``sensor``, ``time``, ``bearing``, optional ``target``,
    ``weight``, ``sigma``, ``snr``; the CLI's aliases such as ``sensor_id``, ``azimuth`` and
    ``timestamp`` too). ``track``: one such table (``time``, ``x``, ``y`` [``z``] or ``time``,
    ``lat``, ``lon`` [``alt``], optional ``target``, ``hdop``), a list of them, or a dict of
    named ones (several targets). Times are seconds, or RFC 3339 text / datetimes.

    Options are ``senloc locate``'s flags in snake_case, with the same defaults:
    ``method="ml"``, ``bias="estimate"``, ``trust_bias``, ``bias_prior=(DEG, SD)``,
    ``sigma``, ``k1``, ``loss="l2"``, ``bins``, ``noise_model="constant"``,
    ``residuals=False``, ``passes=5``, ``increment=4``, ``sound_speed`` (m/s or ``"none"``),
    ``temperature``, ``origin=(LAT, LON)``, ``ground_alt``, ``time_offset=0``,
    ``time_epoch``, ``time_zone``, ``max_gap``, ``skip_bad_rows=False``,
    ``estimate="clock"|"wind"|[...]``, ``wind=(E, N)``, ``track_sigma`` (m or
    ``"hdop[:UERE]"``), ``sensor_height``, ``settings`` (a ``config.json`` text).

    Returns :class:`Results`. Raises :class:`InputError` (a ``ValueError``) for bad input,
    naming the table, row and column; warnings go through :mod:`warnings`
    (:class:`SenlocWarning`). Ctrl-C stops a long run between waves of sensors.

    >>> import numpy as np, senloc
    >>> t = np.arange(0.0, 61.0)
    >>> track = {"time": t, "x": 50.0 * t - 1500.0, "y": np.full_like(t, 1000.0)}
    >>> import math
    >>> xs = 50.0 * t[1:60:3] - 1500.0
    >>> bearings = [math.degrees(math.atan2(x, 1000.0)) + 2.0 for x in xs]
    >>> reports = {"sensor": ["S1"] * len(xs), "time": t[1:60:3], "bearing": bearings}
    >>> r = senloc.locate(reports, track, sound_speed="none")
    >>> round(float(r.sensors.x[0]), 6), round(float(r.sensors.y[0]), 6)
    (0.0, 0.0)
    >>> round(float(r.sensors.bias_deg[0]), 9)
    2.0
    """
    unknown = sorted(set(options) - _OPTIONS)
    if unknown:
        raise TypeError(f"locate() got unknown option(s) {', '.join(unknown)}")
    opts = dict(options)
    if isinstance(opts.get("settings"), Mapping):
        opts["settings"] = json.dumps(opts["settings"])
    columns, full, document, residuals, notes, rejects = _senloc.locate(
        _columns(reports, "reports"), _tracks(track), opts
    )
    r = Results(columns, json.loads(document.meta()), document.json, residuals_csv=residuals,
                rejects_csv=rejects, full_covariance=full)
    for n in notes:
        _warnings.warn(n, SenlocWarning, stacklevel=2)
    ids, status = columns["id"], columns["status"]
    for i, (ws, rs) in enumerate(zip(columns["warnings"], columns["status_reasons"])):
        for w in ws:
            _warnings.warn(f"sensor {ids[i]}: {w}", SenlocWarning, stacklevel=2)
        for w in rs:
            _warnings.warn(f"sensor {ids[i]} is unreliable: {w}", SenlocWarning, stacklevel=2)
    for i, e in enumerate(columns["error"]):
        if status[i] == "failed":
            _warnings.warn(f"sensor {ids[i]}: {e}", SenlocWarning, stacklevel=2)
    return r


_CRLB_OPTIONS = {
    "sigma", "bias_known", "sound_speed", "temperature", "origin", "ground_alt",
    "time_offset", "time_epoch", "time_zone", "max_gap", "skip_bad_rows", "estimate",
    "wind", "track_sigma", "sensor_height", "noise_model",
}


def crlb(reports: Any, track: Any, truth: Any, **options: Any) -> Any:
    """The Cramér–Rao bound of each sensor at its true position, as ``senloc crlb``:
    ``truth`` is a table (or a truth CSV's path) of ``sensor``, ``x``, ``y`` (or ``lat``,
    ``lon``), ``bias_deg``; ``sigma`` (degrees) is required; the other options are the
    CLI's (``bias_known``, ``sound_speed``, ``temperature``, ``estimate``, ``wind``,
    ``track_sigma``, ``sensor_height``, ``noise_model``, and the reading options of
    :func:`locate`). Returns a DataFrame of the bounds (``id``, ``n_reports``,
    ``bias_known``, ``sigma_deg``, ``crlb_rmse_m``, ``sd_x``, ``sd_y``, ``cov_xy``,
    ``sd_bias_deg``, ``sd_clock_s``), the field's wind bound in ``.attrs["wind"]``.
    """
    import os

    import pandas as pd

    unknown = sorted(set(options) - _CRLB_OPTIONS)
    if unknown:
        raise TypeError(f"crlb() got unknown option(s) {', '.join(unknown)}")
    if isinstance(truth, (str, os.PathLike)):
        with open(truth, encoding="utf-8") as f:
            text = f.read()
    else:
        if type(truth).__module__.startswith("pyarrow"):
            truth = truth.to_pandas()
        text = pd.DataFrame(truth).to_csv(index=False)
    doc, no_truth = _senloc.crlb(_columns(reports, "reports"), _tracks(track), text, dict(options))
    for s in no_truth:
        _warnings.warn(f"sensor {s} has reports but no row in the truth", SenlocWarning, stacklevel=2)
    d = json.loads(doc)
    df = pd.DataFrame(d["bounds"])
    df.attrs["wind"] = d.get("wind")
    df.attrs["document"] = d
    return df


def simulate(scenario: Any, seed: Optional[int] = None) -> Any:
    """Simulate a scenario (a TOML file's path, TOML text, or a dict of its table) with
    ``seed`` (default: the scenario's ``seed``, else 1), as ``senloc simulate`` does: a
    named tuple ``(reports, track, truth)`` of DataFrames, the very rows of the CLI's
    reports.csv, track.csv and truth.csv.

    >>> import senloc
    >>> sim = senloc.simulate("examples/appendix-a.toml") # doctest: +SKIP
    >>> sim = senloc.simulate({"sensors": [{"id": "S1", "x": 0, "y": 0, "bias_deg": 3}],
    ...     "targets": [{"id": "T1", "start": [-2000, 1000], "velocity": [50, 0],
    ...                  "duration_s": 80, "report_interval_s": 2}],
    ...     "noise": {"sigma_deg": 0.5}}, seed=1) # doctest: +SKIP
    """
    import os
    from collections import namedtuple

    if isinstance(scenario, Mapping):
        kind, text = "json", json.dumps(scenario)
    elif isinstance(scenario, os.PathLike) or (
        isinstance(scenario, str) and "\n" not in scenario and scenario.endswith(".toml")
    ):
        kind, text = "path", os.fspath(scenario)
    else:
        kind, text = "toml", str(scenario)
    reports, track, truth = _senloc.simulate(text, kind, seed)
    Simulated = namedtuple("Simulated", ["reports", "track", "truth"])
    return Simulated(_csv(reports), _csv(track), _csv(truth))


_PLAN_OPTIONS = {
    "scenario", "sigma", "bias", "track_sigma", "sensor_height", "elevation_noise", "grid",
    "target_error", "suggest", "origin", "speed", "ground_alt",
}


def _plan_area(area: Any) -> tuple:
    """The area as the binding takes it: ("arg", text) for a path or a box's text,
    ("box", (x_min, y_min, x_max, y_max)), or ("text", text, name) for a GeoJSON dict or
    a table of sensors (``id``, ``x``, ``y`` or ``lat``, ``lon``)."""
    import os

    if isinstance(area, (str, os.PathLike)):
        return ("arg", os.fspath(area))
    if isinstance(area, Mapping) and "type" in area:
        return ("text", json.dumps(area), "area.geojson")
    if isinstance(area, (tuple, list, np.ndarray)) and len(area) == 4 and not _is_table(area):
        return ("box", tuple(float(v) for v in area))
    return ("text", _table_csv(area, "area"), "area.csv")


def _plan_route(route: Any) -> tuple:
    """The route as the binding takes it: ("file", path), or ("text", text, name) for
    route TOML text or a table of waypoints (``x``, ``y``, ``speed``, optional ``z``,
    ``pass``)."""
    import os

    if isinstance(route, os.PathLike) or (isinstance(route, str) and "\n" not in route):
        return ("file", os.fspath(route))
    if isinstance(route, str):
        return ("text", route, "route.toml")
    return ("text", _table_csv(route, "route"), "route.csv")


def _table_csv(table: Any, what: str) -> str:
    """A table's rows as a CSV's text, every number to 17 significant digits (exact)."""
    import pandas as pd

    if type(table).__module__.startswith("pyarrow"):
        table = table.to_pandas()
    if not (isinstance(table, Mapping) or type(table).__module__.startswith("pandas")):
        raise TypeError(f"{what}: expected a path, a pandas DataFrame, a pyarrow Table or a dict of columns")
    return pd.DataFrame(table).to_csv(index=False, float_format="%.17g")


def plan(area: Any, route: Any, **options: Any) -> "PlanResults":
    """The predicted 95% radial error of a planned route over an area, as ``senloc plan``
    does; with ``suggest=True`` also the second leg that most reduces the worst of it.

    ``area``: as ``--area`` takes it (a path: a GeoJSON of polygons or points, a CSV of
    sensors; or a box's text ``"x_min,y_min,x_max,y_max"``), a box as a tuple of four
    numbers (m; with ``origin`` west, south, east, north in degrees), a GeoJSON dict, or a
    table of expected sensors (``id``, ``x``, ``y`` or ``lat``, ``lon``). ``route``: a
    route file's path (route TOML, a CSV of waypoints, a GPX), route TOML text, or a table
    of waypoints (``x``, ``y``, ``speed``, optional ``z``, ``pass``).

    Options are ``senloc plan``'s flags in snake_case, with the same defaults:
    ``scenario`` (a scenario file of the reporting rules), ``sigma`` (degrees; default
    the rules' noise range model where its k is above 0, else 1), ``bias="unknown"``
    (``"known"``), ``track_sigma=0``, ``sensor_height=0``, ``elevation_noise=False``,
    ``grid=50``, ``target_error=10``, ``suggest=False``, ``origin=(LAT, LON)``,
    ``speed`` (m/s of a GPX route without times), ``ground_alt=0``.

    Returns :class:`PlanResults`. Raises :class:`InputError` (a ``ValueError``) for bad
    input, naming the file, line and field (``table``, ``row``, ``column``). The GIL is
    released while the plan is made; Ctrl-C stops it between blocks of grid points or
    candidate legs.

    >>> import senloc
    >>> waypoints = {"x": [-1500.0, 1500.0], "y": [1000.0, 1000.0], "speed": [50.0, 50.0]}
    >>> p = senloc.plan((-1000, -1000, 1000, 1000), waypoints, grid=250, sigma=1.0)
    >>> len(p.grid), list(p.grid.columns)
    (64, ['x', 'y', 'r95_m', 'rmse_m', 'reports', 'under_target'])
    >>> p.summary["plan"]["points"]
    64
    """
    unknown = sorted(set(options) - _PLAN_OPTIONS)
    if unknown:
        raise TypeError(f"plan() got unknown option(s) {', '.join(unknown)}")
    import os

    opts = dict(options)
    scenario = opts.pop("scenario", None)
    if scenario is not None:
        scenario = os.fspath(scenario)
    csv, suggested, summary = _senloc.plan(_plan_area(area), _plan_route(route), scenario, opts)
    return PlanResults(csv, suggested, json.loads(summary))


class PlanResults:
    """A survey plan: :attr:`grid` (a DataFrame, one row a point: every column of the
    CLI's plan.csv), :attr:`summary` (the CLI's plan.json as a dict), and with
    ``suggest=True`` :attr:`suggestion` (the suggested second leg, the summary's
    ``suggestion``) and :attr:`suggested_grid` (plan-suggested.csv's rows); None
    without."""

    def __init__(self, csv: str, suggested_csv: Optional[str], summary: Dict[str, Any]) -> None:
        self.grid = _csv(csv)
        self.suggested_grid = _csv(suggested_csv) if suggested_csv else None
        self.summary: Dict[str, Any] = summary
        self.suggestion: Optional[Dict[str, Any]] = summary.get("suggestion")

    def __len__(self) -> int:
        return len(self.grid)

    def __repr__(self) -> str:
        p = self.summary.get("plan", {})
        return f"<senloc.PlanResults: {len(self)} points, share under target {p.get('share_under_target')}>"

    def _repr_html_(self) -> str:
        return (
            f"<p><b>senloc plan</b>: {len(self)} points</p>"
            + self.grid.to_html(max_rows=50, na_rep="")
        )

    def to_json(self) -> str:
        """The CLI's plan.json."""
        return json.dumps(self.summary)


# The columns of the fixes table: every field of a fix in docs/output.md (`ellipse95`
# flattened as the CSV flattens it), then a failed group's `error`; one row a group, in the
# observations' order of first appearance.
FIX_COLUMNS = [
    "id", "group", "status", "x", "y", "lat", "lon", "sd_x", "sd_y", "cov_xy",
    "ellipse95_semi_major_m", "ellipse95_semi_minor_m", "ellipse95_orientation_deg",
    "ellipse_quantile", "n", "n_used", "kappa", "sigma_deg", "sigma_estimated", "dof",
    "estimator", "iterations", "starts", "converged", "termination", "on_station", "reason",
    "warnings", "line", "error",
]

_FIX_OPTIONS = {"estimator", "tuning", "sigma", "origin"}


def fix(observations: Any, **options: Any) -> "FixResults":
    """Fix each emitter from bearings taken at known stations, as ``senloc fix`` does
    (Lenth 1981): one fix a ``group``.

    ``observations``: a pandas DataFrame, a pyarrow Table or a dict of numpy arrays with the
    columns of an observations CSV: ``group``, the station as ``x``, ``y`` (local metres) or
    ``lat``, ``lon`` (WGS84 degrees), ``bearing`` (degrees from the station toward the
    emitter), optional ``station`` (a name for messages); the CLI's aliases too.

    Options are ``senloc fix``'s flags in snake_case, with the same defaults:
    ``estimator="mle"`` (``"huber"``, ``"andrews"``, ``"lsq"``), ``tuning=1.5`` (the
    M-estimators' constant), ``sigma`` (the bearing error in degrees, when known; else
    estimated from each group), ``origin=(LAT, LON)`` (the local frame's origin: with x, y
    stations it puts the fixes on the earth; with lat, lon stations it replaces their
    centroid).

    Returns :class:`FixResults`. Raises :class:`InputError` (a ``ValueError``) for bad input,
    naming the table, row and column of every bad row; each unreliable or failed group's
    reason and warnings go through :mod:`warnings` (:class:`SenlocWarning`). Ctrl-C stops a
    long run between chunks of groups.

    >>> import math, senloc
    >>> stations = [(0.0, 0.0), (1000.0, 0.0), (0.0, 1000.0)]
    >>> obs = {"group": ["E1"] * 3, "x": [p[0] for p in stations],
    ...        "y": [p[1] for p in stations],
    ...        "bearing": [math.degrees(math.atan2(500.0 - x, 2000.0 - y)) for x, y in stations]}
    >>> r = senloc.fix(obs, sigma=1.0)
    >>> f = r.fixes.iloc[0]
    >>> f.group, round(float(f.x), 6), round(float(f.y), 6)
    ('E1', 500.0, 2000.0)
    """
    unknown = sorted(set(options) - _FIX_OPTIONS)
    if unknown:
        raise TypeError(f"fix() got unknown option(s) {', '.join(unknown)}")
    doc = _senloc.fix(_columns(observations, "observations"), dict(options))
    r = FixResults(json.loads(doc))
    for e in r.document.get("fixes", []):
        if e.get("reason"):
            _warnings.warn(f"group {e['group']}: unreliable: {e['reason']}", SenlocWarning, stacklevel=2)
        for w in e.get("warnings", []):
            _warnings.warn(f"group {e['group']}: {w}", SenlocWarning, stacklevel=2)
    for e in r.document.get("failed", []):
        _warnings.warn(f"group {e['group']}: failed: {e['error']}", SenlocWarning, stacklevel=2)
    return r


class FixResults:
    """The fixes of a run: :attr:`fixes` (a DataFrame, one row a group, failed ones
    included: every field of docs/output.md's ``senloc fix`` section), :attr:`summary`
    (counts by status), :attr:`estimator`, :attr:`sigma_deg_given`, :attr:`origin` (the
    frame's origin on the earth, or None), :attr:`covariance` (each fix's 2x2 position
    covariance, m²; NaN without one) and :attr:`document`, the CLI's JSON document."""

    def __init__(self, document: Dict[str, Any]) -> None:
        import pandas as pd

        self.document: Dict[str, Any] = document
        entries = list(document.get("fixes", [])) + list(document.get("failed", []))
        data: Dict[str, list] = {k: [e.get(k) for e in entries] for k in FIX_COLUMNS}
        ellipses = [e.get("ellipse95") or {} for e in entries]
        for k in ("semi_major_m", "semi_minor_m", "orientation_deg"):
            data["ellipse95_" + k] = [el.get(k) for el in ellipses]
        data["warnings"] = [list(e.get("warnings", [])) for e in entries]
        self.fixes = pd.DataFrame(data, columns=FIX_COLUMNS)
        self.summary: Dict[str, int] = document.get("summary", {})
        self.estimator: str = document.get("estimator", "")
        self.sigma_deg_given: Optional[float] = document.get("sigma_deg_given")
        self.origin: Optional[Dict[str, Any]] = document.get("origin")
        self.covariance: np.ndarray = _covariance(data)

    def __len__(self) -> int:
        return len(self.fixes)

    def __repr__(self) -> str:
        return f"<senloc.FixResults: {len(self)} groups {self.summary}>"

    def _repr_html_(self) -> str:
        return (
            f"<p><b>senloc fix</b>: {len(self)} groups, estimator {self.estimator}</p>"
            + self.fixes.to_html(max_rows=50, na_rep="")
        )

    def to_json(self) -> str:
        """The CLI's JSON document (``senloc fix --format json``)."""
        return json.dumps(self.document)


def _covariance(data: Dict[str, Any]) -> np.ndarray:
    """Each row's 2x2 position covariance (m²) from ``sd_x``, ``sd_y``, ``cov_xy``; NaN
    where there is none."""
    num = lambda k: np.array([np.nan if v is None else v for v in data[k]], dtype=np.float64) if not isinstance(data[k], np.ndarray) else data[k]
    sx, sy, cxy = num("sd_x"), num("sd_y"), num("cov_xy")
    cov = np.empty((len(sx), 2, 2))
    cov[:, 0, 0], cov[:, 1, 1] = sx * sx, sy * sy
    cov[:, 0, 1] = cov[:, 1, 0] = np.where(np.isnan(sx), np.nan, np.nan_to_num(cxy))
    return cov


def _note(w: Any) -> str:
    return w if isinstance(w, str) else w.get("message", str(w))


class Results:
    """The results of a run: :attr:`sensors` (a DataFrame, one row per sensor, failed ones
    included, every field of docs/output.md), :attr:`run` (the settings), :attr:`warnings`
    (the input warnings), :attr:`covariance` (each sensor's 2x2 position covariance, m²),
    :attr:`full_covariance` (each sensor's full covariance of the unknowns named by
    :attr:`covariance_parameters`, ``x``, ``y``, ``bias`` and ``clock`` where estimated,
    in :attr:`covariance_units`: an (n, k, k) array, NaN for a sensor without one: the
    JSON's ``covariance``), :attr:`residuals` and :attr:`rejects` (DataFrames, when asked
    / when rows were skipped), and :attr:`document`, the CLI's JSON document itself (made
    when first asked for).

    The columns come from the binding as arrays (numbers, NaN where a sensor has none)
    and lists (text, flags, lists), gathered in Rust from the run's records: no JSON text
    is made or read unless :attr:`document` is asked for."""

    def __init__(
        self,
        columns: Dict[str, Any],
        meta: Dict[str, Any],
        document: Any = None,
        residuals_csv: str = "",
        rejects_csv: str = "",
        full_covariance: Any = None,
    ) -> None:
        import pandas as pd

        self.sensors = pd.DataFrame(columns, columns=SENSOR_COLUMNS, copy=False)
        if full_covariance is None:
            full_covariance = (np.full((len(self.sensors), 3, 3), np.nan), ["x", "y", "bias"], ["m", "m", "deg"])
        self.full_covariance: np.ndarray = full_covariance[0]
        self.covariance_parameters: List[str] = list(full_covariance[1])
        self.covariance_units: List[str] = list(full_covariance[2])
        self._document = document
        self.run: Dict[str, Any] = meta.get("run", {})
        self.warnings: List[str] = [_note(w) for w in meta.get("input_warnings", [])]
        self.time_epoch: Optional[str] = meta.get("time_epoch")
        self.origin: Optional[Dict[str, Any]] = meta.get("origin")
        self.wind: Optional[Dict[str, Any]] = meta.get("wind")
        self.unattributed_bad_rows: int = meta.get("unattributed_bad_rows", 0)
        self.covariance: np.ndarray = _covariance(columns)
        self.residuals = _csv(residuals_csv)
        self.rejects = _csv(rejects_csv)

    @property
    def document(self) -> Dict[str, Any]:
        """The CLI's JSON document (``senloc locate --format json``) as a dict."""
        if callable(self._document):
            self._document = json.loads(self._document())
        return self._document

    def __len__(self) -> int:
        return len(self.sensors)

    def __repr__(self) -> str:
        n = self.sensors.status.value_counts().to_dict() if len(self.sensors) else {}
        return f"<senloc.Results: {len(self)} sensors {n}>"

    def _repr_html_(self) -> str:
        shown = self.sensors.drop(columns=["skipped"])
        return (
            f"<p><b>senloc</b>: {len(self)} sensors, method {self.run.get('method')}</p>"
            + shown.to_html(max_rows=50, na_rep="")
        )

    def to_json(self) -> str:
        """The CLI's JSON document (``senloc locate --format json``)."""
        return json.dumps(self.document)

    def plot(self, ax: Any = None, track: Any = None) -> Any:
        """Draw the sensors and their 95% ellipses (and a track's x, y when given) with
        matplotlib; returns the axes."""
        try:
            import matplotlib.pyplot as plt
            from matplotlib.patches import Ellipse
        except ImportError as e:  # pragma: no cover - matplotlib is optional
            raise ImportError("Results.plot() needs matplotlib: pip install matplotlib") from e
        if ax is None:
            _, ax = plt.subplots()
        s = self.sensors[self.sensors.status != "failed"]
        if track is not None:
            cols = _columns(track, "track")
            if "x" in cols and "y" in cols:
                ax.plot(cols["x"], cols["y"], "-", color="0.6", lw=1, label="track")
        colours = s.status.map({"located": "tab:blue", "unreliable": "tab:orange"}).fillna("tab:red")
        ax.scatter(s.x, s.y, c=list(colours), s=12, zorder=3, label="sensors")
        for _, r in s.iterrows():
            if r.ellipse95_semi_major_m is not None and not pd_isna(r.ellipse95_semi_major_m):
                ax.add_patch(
                    Ellipse(
                        (r.x, r.y),
                        2 * r.ellipse95_semi_major_m,
                        2 * r.ellipse95_semi_minor_m,
                        # Compass orientation of the major axis to matplotlib's angle.
                        angle=90.0 - r.ellipse95_orientation_deg,
                        fill=False,
                        color="tab:blue",
                        lw=0.8,
                    )
                )
        ax.set_aspect("equal")
        ax.set_xlabel("x (m, east)")
        ax.set_ylabel("y (m, north)")
        return ax


def pd_isna(v: Any) -> bool:
    try:
        return bool(math.isnan(v))
    except TypeError:
        return v is None


def _csv(text: str) -> Any:
    if not text:
        return None
    import io

    import pandas as pd

    return pd.read_csv(io.StringIO(text), float_precision="round_trip", keep_default_na=False, na_values=[""])
