"""`senloc.fix` against `senloc fix`: the same observations (files of tests/data/fix, and a
field on the earth) through both, every field of the JSON document compared (numbers to
1e-12, relative; all else exactly, a file's line numbers less its header line); and the
function in Python's terms (inputs of every kind, errors naming the row and column,
warnings) checked against closed forms."""

import json
import math
import re
import warnings

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest

import senloc

from conftest import ROOT, run_cli
from test_parity import read, same

DATA = ROOT / "tests" / "data" / "fix"


def rows_not_lines(v):
    """The CLI's document with its file lines as a table's rows: `line` less the header
    line, and each "(line N)" in a message as "(line N-1)"."""
    if isinstance(v, dict):
        return {k: (x - 1 if k == "line" else rows_not_lines(x)) for k, x in v.items()}
    if isinstance(v, list):
        return [rows_not_lines(x) for x in v]
    if isinstance(v, str):
        return re.sub(r"\(line (\d+)\)", lambda m: f"(line {int(m.group(1)) - 1})", v)
    return v


def cli_fix(cli, path, *flags):
    p = run_cli(cli, "fix", "--observations", path, "--format", "json", *flags, check=False)
    assert p.returncode in (0, 3), p.stderr
    return rows_not_lines(json.loads(p.stdout))


CASES = [
    ("lenth1981.csv", [], {}),
    ("lenth1981.csv", ["--estimator", "huber", "--tuning", "2"], {"estimator": "huber", "tuning": 2.0}),
    ("otter-synthetic.csv", [], {}),
    ("otter-synthetic.csv", ["--estimator", "andrews", "--sigma", "3"], {"estimator": "andrews", "sigma": 3.0}),
    ("radiotrk.csv", ["--estimator", "lsq"], {"estimator": "lsq"}),
    ("lenth1981.csv", ["--origin", "45.07,7.68"], {"origin": (45.07, 7.68)}),
]


@pytest.mark.parametrize("name,flags,options", CASES)
def test_fix_from_pandas_matches_the_cli(cli, name, flags, options):
    want = cli_fix(cli, DATA / name, *flags)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got = senloc.fix(read(DATA / name), **options)
    same(want, got.document)
    assert len(got.fixes) == want["summary"]["groups"]
    assert list(got.fixes.group) == [f["group"] for f in want["fixes"] + want["failed"]]


def test_stations_on_the_earth_from_pyarrow_match_the_cli(cli, tmp_path):
    # Three stations about Turin, bearings toward a source 2 km north of the first.
    lat0, lon0 = 45.07, 7.68
    stations = [(lat0, lon0), (lat0, lon0 + 0.02), (lat0 + 0.01, lon0 - 0.02)]
    src = (lat0 + 0.018, lon0 + 0.004)
    k = math.cos(math.radians(lat0))
    rows = []
    for g in ("A", "B"):
        for i, (la, lo) in enumerate(stations):
            b = math.degrees(math.atan2((src[1] - lo) * k, src[0] - la)) + (0.3 if g == "B" else 0.0) * (i - 1)
            rows.append({"group": g, "station": f"T{i}", "lat": la, "lon": lo, "bearing": b})
    df = pd.DataFrame(rows)
    path = tmp_path / "obs.csv"
    df.to_csv(path, index=False, float_format="%.17g")
    want = cli_fix(cli, path)
    got = senloc.fix(pa.Table.from_pandas(read(path)))
    same(want, got.document)
    assert got.origin["source"] == "the stations' centroid"
    assert got.fixes.lat.notna().all()


def test_every_field_of_the_cli_csv_is_a_column(cli):
    p = run_cli(cli, "fix", "--observations", DATA / "otter-synthetic.csv", "--format", "csv", check=False)
    header = p.stdout.splitlines()[0].split(",")
    got = senloc.fix(read(DATA / "otter-synthetic.csv"))
    assert set(header) <= set(got.fixes.columns), set(header) - set(got.fixes.columns)


def three_stations(source=(500.0, 2000.0)):
    stations = [(0.0, 0.0), (1000.0, 0.0), (0.0, 1000.0)]
    return {
        "group": np.array(["E1"] * 3, dtype=object),
        "x": np.array([p[0] for p in stations]),
        "y": np.array([p[1] for p in stations]),
        "bearing": np.array([math.degrees(math.atan2(source[0] - x, source[1] - y)) for x, y in stations]),
    }


def test_exact_bearings_give_the_source_and_aliases_are_taken():
    obs = three_stations()
    r = senloc.fix(obs, sigma=1.0)
    f = r.fixes.iloc[0]
    assert (f.x, f.y) == (pytest.approx(500.0, abs=1e-6), pytest.approx(2000.0, abs=1e-6))
    assert f.status == "located" and f.sigma_deg == 1.0 and not f.sigma_estimated
    c = r.covariance[0]
    assert c.shape == (2, 2) and c[0, 0] == pytest.approx(f.sd_x ** 2)
    assert np.all(np.linalg.eigvalsh(c) > 0)
    # The CLI's aliases of a header, in any case: azimuth is bearing.
    df = pd.DataFrame({"GROUP": obs["group"], "x": obs["x"], "y": obs["y"], "azimuth": obs["bearing"]})
    assert senloc.fix(df, sigma=1.0).fixes.x[0] == pytest.approx(500.0, abs=1e-6)
    assert "<table" in r._repr_html_()


def test_bad_rows_raise_a_value_error_naming_each_row_and_column():
    obs = three_stations()
    obs["bearing"][1] = 800.0
    obs["y"][2] = np.nan
    with pytest.raises(senloc.InputError) as e:
        senloc.fix(obs)
    assert isinstance(e.value, ValueError)
    assert (e.value.table, e.value.row, e.value.column) == ("observations", 2, "bearing")
    assert [(row, col) for row, col, _ in e.value.errors] == [(2, "bearing"), (3, "y")]
    assert "observations row 2, column 'bearing'" in str(e.value)
    assert "skip_bad_rows" not in str(e.value)


def test_both_kinds_of_position_and_bad_options_are_refused():
    obs = three_stations()
    with pytest.raises(senloc.InputError, match="both as x, y and as lat, lon"):
        senloc.fix({**obs, "lat": obs["x"], "lon": obs["y"]})
    with pytest.raises(senloc.InputError, match="missing column 'y'"):
        senloc.fix({k: v for k, v in obs.items() if k != "y"})
    with pytest.raises(senloc.InputError, match="tuning 0: expected a positive constant"):
        senloc.fix(obs, tuning=0.0)
    with pytest.raises(senloc.InputError, match="sigma 95"):
        senloc.fix(obs, sigma=95.0)
    with pytest.raises(senloc.InputError, match="estimator"):
        senloc.fix(obs, estimator="median")
    with pytest.raises(TypeError, match="rays"):
        senloc.fix(obs, rays=True)


def test_an_unreliable_group_warns():
    # Three bearings with the error estimated: one degree of freedom, unreliable.
    with pytest.warns(senloc.SenlocWarning, match="group E1: unreliable"):
        r = senloc.fix(three_stations())
    assert r.fixes.status[0] == "unreliable" and r.fixes.reason[0]


class _Stop(Exception):
    """What the test's SIGINT handler raises."""


def test_ctrl_c_interrupts_a_long_fix():
    # 400,000 groups of three stations: the interrupt, 0.1 s in, is seen between chunks
    # of groups. A profile hook marks the compiled call's start and end, so the handler
    # knows the run took the signal while it ran (after it, the first Python to run is
    # the hook's own code).
    import signal
    import sys
    import threading

    n = 400_000
    groups = np.repeat(np.arange(n), 3)
    sx = np.tile([0.0, 1000.0, 0.0], n)
    sy = np.tile([0.0, 0.0, 1000.0], n)
    tx, ty = 400.0 + (groups % 7) * 10.0, 300.0
    obs = {
        "group": groups.astype(np.int64),
        "x": sx,
        "y": sy,
        "bearing": np.degrees(np.arctan2(tx - sx, ty - sy)),
    }
    compiled = senloc._senloc.fix
    state = {"running": False, "taken": []}

    def profile(frame, event, arg):
        if arg is compiled and event == "c_call":
            state["running"] = True
        elif arg is compiled and event in ("c_return", "c_exception"):
            state["running"] = False

    def handler(signum, frame):
        state["taken"].append((state["running"], frame.f_code.co_name))
        raise _Stop()

    old = signal.signal(signal.SIGINT, handler)
    timer = threading.Timer(0.1, lambda: signal.raise_signal(signal.SIGINT))
    sys.setprofile(profile)
    timer.start()
    try:
        with pytest.raises(_Stop):
            senloc.fix(obs)
    finally:
        sys.setprofile(None)
        timer.cancel()
        signal.signal(signal.SIGINT, old)
    assert state["taken"] == [(True, "fix")], state
