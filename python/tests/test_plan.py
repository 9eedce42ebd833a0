"""`senloc.plan` against `senloc plan` on the same inputs: every column of plan.csv (and
plan-suggested.csv) and every field of plan.json, numbers to 1e-12 relative; the inputs
given as files and in memory; bad input as `InputError` naming the file, line and field."""

import json
import math

import pandas as pd
import pytest

import senloc

from conftest import ROOT, run_cli
from test_parity import same

EX = ROOT / "examples"


def cli_plan(cli, tmp_path, area, route, *flags):
    out = tmp_path / "plan-out"
    run_cli(cli, "plan", f"--area={area}", "--route", route, "--out", out, *flags)
    grid = pd.read_csv(out / "plan.csv", float_precision="round_trip", keep_default_na=False,
                       na_values=[""])
    suggested = None
    if (out / "plan-suggested.csv").exists():
        suggested = pd.read_csv(out / "plan-suggested.csv", float_precision="round_trip",
                                keep_default_na=False, na_values=[""])
    return grid, suggested, json.loads((out / "plan.json").read_text())


def same_frame(want, got):
    assert list(want.columns) == list(got.columns)
    assert len(want) == len(got)
    for col in want.columns:
        for i, (a, b) in enumerate(zip(want[col].tolist(), got[col].tolist())):
            where = f"{col}[{i}]"
            if isinstance(a, float) and math.isnan(a):
                assert isinstance(b, float) and math.isnan(b), where
            elif isinstance(a, (int, float)):
                assert math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12), (where, a, b)
            else:
                assert a == b, (where, a, b)


CASES = [
    # A box over the first leg's route TOML, the bias known, a track error.
    ("-500,-500,3500,2500", EX / "survey-first-leg.toml",
     dict(grid=250.0, bias="known", track_sigma=3.0),
     ["--grid", "250", "--bias", "known", "--track-sigma", "3"]),
    # The expected sensors over the waypoint CSV, the rules of a scenario.
    (EX / "survey-sensors.csv", EX / "survey-route.csv",
     dict(scenario=EX / "survey.toml", target_error=25.0),
     ["--scenario", EX / "survey.toml", "--target-error", "25"]),
    # Constant noise growing with elevation, a sensor height.
    ("-500,-500,3500,2500", EX / "survey-route.csv",
     dict(grid=400.0, sigma=0.7, elevation_noise=True, sensor_height=5.0),
     ["--grid", "400", "--sigma", "0.7", "--elevation-noise", "--sensor-height", "5"]),
]


@pytest.mark.parametrize("area, route, options, flags", CASES)
def test_plan_equals_the_cli(cli, tmp_path, area, route, options, flags):
    grid, _, summary = cli_plan(cli, tmp_path, area, route, *flags)
    p = senloc.plan(str(area), route, **options)
    same_frame(grid, p.grid)
    same(summary, p.summary)
    assert p.suggestion is None and p.suggested_grid is None


def test_suggest_equals_the_cli(cli, tmp_path):
    area, route = "-500,-500,3500,2500", EX / "survey-first-leg.toml"
    grid, suggested, summary = cli_plan(cli, tmp_path, area, route, "--grid", "500", "--suggest")
    p = senloc.plan(area, route, grid=500, suggest=True)
    same_frame(grid, p.grid)
    same_frame(suggested, p.suggested_grid)
    same(summary, p.summary)
    assert p.suggestion == p.summary["suggestion"]


def test_inputs_in_memory_plan_as_their_files(cli, tmp_path):
    grid, _, summary = cli_plan(cli, tmp_path, EX / "survey-sensors.csv", EX / "survey-route.csv")
    sensors = pd.read_csv(EX / "survey-sensors.csv", comment="#")
    waypoints = pd.read_csv(EX / "survey-route.csv", comment="#")
    p = senloc.plan(sensors, waypoints)
    same_frame(grid, p.grid)
    same(summary, p.summary)
    # A box as numbers is the box's text.
    b = senloc.plan((-500, -500, 3500, 2500), EX / "survey-first-leg.toml", grid=500)
    t = senloc.plan("-500,-500,3500,2500", str(EX / "survey-first-leg.toml"), grid=500)
    same_frame(t.grid, b.grid)


def test_bad_input_names_the_file_line_and_field(tmp_path):
    route = tmp_path / "route.csv"
    route.write_text("x,y,speed\n0,0,10\n100,0,ten\n")
    with pytest.raises(senloc.InputError) as e:
        senloc.plan((0, 0, 1000, 1000), route)
    assert isinstance(e.value, ValueError)
    assert e.value.table == str(route) and e.value.row == 3, str(e.value)
    assert "speed" in str(e.value)
    with pytest.raises(senloc.InputError, match=r"^grid 0: expected a positive number"):
        senloc.plan((0, 0, 1000, 1000), EX / "survey-route.csv", grid=0)
    with pytest.raises(senloc.InputError, match="bias"):
        senloc.plan((0, 0, 1000, 1000), EX / "survey-route.csv", bias="maybe")
    with pytest.raises(TypeError, match="unknown option"):
        senloc.plan((0, 0, 1000, 1000), EX / "survey-route.csv", spacing=10)


class _Stop(Exception):
    """What the test's SIGINT handler raises: told apart from anything else."""


@pytest.mark.parametrize("options", [{"grid": 5}, {"grid": 10, "suggest": True}],
                         ids=["grid", "suggest"])
def test_ctrl_c_interrupts_a_long_plan(options):
    # 1.44 million grid points (about 3 s on 2 cores), or the search for a second leg:
    # the interrupt, 0.1 s in, is seen between blocks of points or candidates. A profile
    # hook marks the compiled call's start and end, so the handler knows that the run
    # took the signal while it ran, not the Python after it ended (that would be the
    # hook's own code, the first Python to run once the call returns).
    import signal
    import sys
    import threading

    waypoints = {"x": [-1500.0, 1500.0], "y": [1000.0, 1000.0], "speed": [50.0, 50.0]}
    compiled = senloc._senloc.plan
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
            senloc.plan((-3000, -3000, 3000, 3000), waypoints, sigma=1.0, **options)
    finally:
        sys.setprofile(None)
        timer.cancel()
        signal.signal(signal.SIGINT, old)
    assert state["taken"] == [(True, "plan")], state
