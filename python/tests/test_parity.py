"""The same numbers as the CLI: `senloc locate` and `senloc.locate` on the same data, every
field of the JSON document compared (numbers to 1e-12, relative; all else exactly; the
hints of warnings are in each front end's own words, so warnings are compared by count)."""

import json
import math

import numpy as np
import pandas as pd
import pyarrow.csv as pacsv
import pytest

import senloc

from conftest import run_cli

HINTED = {"warnings", "status_reasons"}


def same(a, b, path="doc"):
    if isinstance(a, dict):
        assert isinstance(b, dict), path
        assert sorted(a) == sorted(b), f"{path}: keys {sorted(a)} != {sorted(b)}"
        for k in a:
            if k == "lines":
                # The CLI counts a file's lines (the header is line 1); a table's rows
                # count from 1 at its first row.
                assert [n - 1 for n in a[k]] == b[k], f"{path}.lines"
            elif k in HINTED:
                assert len(a[k]) == len(b[k]), f"{path}.{k}"
            else:
                same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert isinstance(a, (int, float)) and isinstance(b, (int, float)), path
        assert math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12), f"{path}: {a!r} != {b!r}"
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"


def same_columns(want, results):
    """Every field of every sensor of the CLI's document (`sensors`, then `failed`) equals
    its cell of `results.sensors` (gathered in Rust, not from the JSON): numbers to 1e-12,
    a field the document leaves out a NaN or None cell, `ellipse95` flattened."""
    entries = list(want["sensors"]) + list(want["failed"])
    df = results.sensors
    assert len(df) == len(entries)
    for col in senloc.SENSOR_COLUMNS:
        cells = df[col].tolist()
        for i, e in enumerate(entries):
            if col.startswith("ellipse95_"):
                v = (e.get("ellipse95") or {}).get(col[len("ellipse95_"):])
            elif col in ("warnings", "status_reasons"):
                v = e.get(col, [])
            elif col == "skipped":
                v = e.get(col, [])
            else:
                v = e.get(col)
            got = cells[i]
            where = f"sensors[{i}].{col}"
            if v is None:
                assert got is None or (isinstance(got, float) and math.isnan(got)), (where, got)
            else:
                same({col: v}, {col: got}, where)


def same_covariance(want, results):
    """Each sensor's full covariance array equals the CLI's `covariance` matrix to 1e-12,
    with its parameters; NaN where the CLI gives none."""
    entries = list(want["sensors"]) + list(want["failed"])
    full = results.full_covariance
    assert full.shape[0] == len(entries)
    k = full.shape[1]
    assert full.shape == (len(entries), k, k) and k in (3, 4)
    assert results.covariance_parameters == ["x", "y", "bias", "clock"][:k]
    seen = 0
    for i, e in enumerate(entries):
        c = e.get("covariance")
        if c is None:
            assert np.all(np.isnan(full[i])), i
            continue
        seen += 1
        assert c["parameters"] == results.covariance_parameters
        assert c["units"] == results.covariance_units
        np.testing.assert_allclose(full[i], np.asarray(c["matrix"]), rtol=1e-12, atol=1e-12)
        # The position block is the 2x2 covariance the table's sd_x, sd_y, cov_xy give.
        np.testing.assert_allclose(full[i][:2, :2], results.covariance[i], rtol=1e-9, atol=1e-12)
    return seen


def cli_doc(cli, reports, tracks, *flags):
    args = ["locate", "--reports", reports, "--track", *tracks, "--format", "json", *flags]
    p = run_cli(cli, *args, check=False)
    assert p.returncode in (0, 3), p.stderr
    return json.loads(p.stdout)


def read(path):
    return pd.read_csv(path, float_precision="round_trip", keep_default_na=False, na_values=[""])


CASES = [
    ([], {}),
    (["--sigma", "1"], {"sigma": 1.0}),
    (["--loss", "huber", "--bias", "3"], {"loss": "huber", "bias": 3.0}),
    (["--method", "classic"], {"method": "classic"}),
    (["--estimate", "clock"], {"estimate": "clock"}),
]


@pytest.mark.parametrize("flags,options", CASES)
def test_local_field_from_pandas_matches_the_cli(cli, field, flags, options):
    want = cli_doc(cli, field / "reports.csv", [field / "track.csv"], *flags)
    got = senloc.locate(read(field / "reports.csv"), read(field / "track.csv"), **options)
    same_columns(want, got)
    n = same_covariance(want, got)
    assert n > 0 or options.get("method") == "classic"
    # The clock is among the parameters where the CLI estimated one.
    clocked = any(s.get("clock_offset_s") is not None for s in want["sensors"])
    assert got.full_covariance.shape[1:] == ((4, 4) if clocked else (3, 3))
    same(want, got.document)


def test_pyarrow_and_dicts_give_the_same_document(cli, field):
    want = cli_doc(cli, field / "reports.csv", [field / "track.csv"])
    ropts = pacsv.ConvertOptions(strings_can_be_null=True)
    rep = pacsv.read_csv(field / "reports.csv", convert_options=ropts)
    trk = pacsv.read_csv(field / "track.csv")
    same(want, senloc.locate(rep, trk).document)
    r = read(field / "reports.csv")
    t = read(field / "track.csv")
    same(want, senloc.locate({c: r[c].to_numpy() for c in r}, {c: t[c].to_numpy() for c in t}).document)


def test_utc_reports_on_a_gps_track_match_the_cli(cli, field):
    want = cli_doc(cli, field / "reports-utc.csv", [field / "track-latlon.csv"])
    got = senloc.locate(read(field / "reports-utc.csv"), {"track-latlon": read(field / "track-latlon.csv")})
    # The input warnings name the table where the CLI names the file.
    assert len(want.pop("input_warnings", [])) == len(got.document.pop("input_warnings", []))
    same_columns(want, got)
    same(want, got.document)


def test_two_targets_match_the_cli(cli, two_targets):
    d = two_targets
    want = cli_doc(cli, d / "reports.csv", [d / "track.csv"])
    got = senloc.locate(read(d / "reports.csv"), read(d / "track.csv"))
    same_columns(want, got)
    same(want, got.document)


def test_every_field_of_the_cli_csv_is_a_column(cli, field):
    p = run_cli(cli, "locate", "--reports", field / "reports.csv", "--track", field / "track.csv",
                "--format", "csv", check=False)
    header = p.stdout.splitlines()[0].split(",")
    got = senloc.locate(read(field / "reports.csv"), read(field / "track.csv"))
    assert set(header) <= set(got.sensors.columns), set(header) - set(got.sensors.columns)
    assert set(got.sensors.status) <= {"located", "unreliable", "failed"}


def test_simulate_gives_the_cli_files(cli, tmp_path):
    from conftest import ROOT

    scenario = ROOT / "examples" / "appendix-a-two-targets.toml"
    run_cli(cli, "simulate", scenario, "--out", tmp_path, "--seed", "7")
    sim = senloc.simulate(scenario, seed=7)
    for name, got in zip(("reports", "track", "truth"), sim):
        want = read(tmp_path / f"{name}.csv")
        pd.testing.assert_frame_equal(got, want, check_exact=True)
    # The same scenario as text, and its located field equals the CLI's on the files.
    again = senloc.simulate(scenario.read_text(), seed=7)
    pd.testing.assert_frame_equal(again.reports, sim.reports)
    want = cli_doc(cli, tmp_path / "reports.csv", [tmp_path / "track.csv"])
    same(want, senloc.locate(sim.reports, sim.track).document)


def test_a_bad_scenario_is_an_input_error():
    with pytest.raises(senloc.InputError):
        senloc.simulate("this is = not [ toml")


@pytest.mark.parametrize("flags,options", [
    (["--sigma", "0.5"], {"sigma": 0.5}),
    (["--sigma", "1", "--bias-known", "--temperature", "20"], {"sigma": 1.0, "bias_known": True, "temperature": 20.0}),
])
def test_crlb_matches_the_cli(cli, field, flags, options):
    p = run_cli(cli, "crlb", "--reports", field / "reports.csv", "--track", field / "track.csv",
                "--truth", field / "truth.csv", *flags)
    want = json.loads(p.stdout)
    got = senloc.crlb(read(field / "reports.csv"), read(field / "track.csv"), read(field / "truth.csv"), **options)
    same(want, got.attrs["document"])
    assert list(got.id) == [b["id"] for b in want["bounds"]]
