"""Times `senloc.locate` on the 10,000 x 60 field (the files `senloc bench locate --out DIR`
writes) from pandas, against the CLI's in-process time (`senloc bench locate --from DIR`,
its `total`) and a scipy `least_squares` loop over the sensors, in one run, the two
interleaved (one of each per round, best of --repeat); prints the ratios. Not a test:
nothing is asserted.

    python python/bench/bench_locate.py [--senloc BIN] [--dir DIR] [--repeat N] [--scipy-sensors N]

Without --dir the field is made with `senloc bench locate --out DIR`. The scipy loop fits
each sensor's x, y and bias to the bearings, the track interpolated at each report's time
less the sound's travel time (one fixed-point step), as a careful user would write it; it is
timed on --scipy-sensors sensors (default 500) and scaled to the field.
"""

import argparse
import math
import os
import pathlib
import re
import subprocess
import sys
import tempfile
import time
import warnings

import numpy as np
import pandas as pd

import senloc

ROOT = pathlib.Path(__file__).resolve().parents[2]


def cli_bin(given):
    if given:
        return given
    for p in (ROOT / "target" / "release" / "senloc", ROOT / "target" / "debug" / "senloc"):
        if p.exists():
            return str(p)
    return "senloc"


def cli_total(cli, d, repeat):
    """The best `total` of the CLI's own timing of `locate` (read, solve, format, write)."""
    out = subprocess.run([cli, "bench", "locate", "--from", str(d), "--repeat", str(repeat)],
                         capture_output=True, text=True, check=True).stdout
    line = next(l for l in out.splitlines() if l.strip().startswith("total"))
    return float(re.findall(r"[0-9.]+", line)[0]), out


def scipy_loop(reports, track, n_sensors, c=340.29):
    from scipy.optimize import least_squares

    tt, tx, ty = (track[k].to_numpy() for k in ("time", "x", "y"))
    groups = list(reports.groupby("sensor", sort=False))[:n_sensors]
    t0 = time.perf_counter()
    for _, g in groups:
        t = g["time"].to_numpy()
        b = np.radians(g["bearing"].to_numpy())

        def resid(p):
            x, y, bias = p
            px, py = np.interp(t, tt, tx), np.interp(t, tt, ty)
            te = t - np.hypot(px - x, py - y) / c
            px, py = np.interp(te, tt, tx), np.interp(te, tt, ty)
            r = b - bias - np.arctan2(px - x, py - y)
            return np.arctan2(np.sin(r), np.cos(r))

        x0 = [np.interp(t[0], tt, tx), np.interp(t[0], tt, ty) - 1000.0, 0.0]
        least_squares(resid, x0, method="lm")
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--senloc")
    ap.add_argument("--dir")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scipy-sensors", type=int, default=500)
    a = ap.parse_args()
    cli = cli_bin(a.senloc)
    tmp = None
    d = a.dir
    if d is None:
        tmp = tempfile.TemporaryDirectory(prefix="senloc-pybench-")
        d = tmp.name
        subprocess.run([cli, "bench", "locate", "--out", d, "--repeat", "1"], check=True,
                       capture_output=True)
    d = pathlib.Path(d)
    reports = pd.read_csv(d / "reports.csv", float_precision="round_trip")
    track = pd.read_csv(d / "track.csv", float_precision="round_trip")
    n_sensors = reports["sensor"].nunique()
    # Interleaved, best of --repeat each: one senloc.locate, then one in-process CLI run,
    # so that a machine's changing load falls on both alike.
    times, cli_times = [], []
    for _ in range(a.repeat):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t0 = time.perf_counter()
            r = senloc.locate(reports, track)
            times.append(time.perf_counter() - t0)
        cli_times.append(cli_total(cli, d, 1)[0])
    py_best = min(times)
    cli_best = min(cli_times)
    k = min(a.scipy_sensors, n_sensors)
    sp = scipy_loop(reports, track, k) * n_sensors / k
    print(f"field: {n_sensors} sensors, {len(reports)} reports ({d}); {os.cpu_count()} CPUs")
    print(f"senloc.locate from pandas: best {py_best:.3f} s of {a.repeat} "
          f"(median {sorted(times)[len(times) // 2]:.3f} s); {int((r.sensors.status == 'located').sum())} located")
    print(f"CLI in-process (senloc bench locate --from, total): best {cli_best:.3f} s of {a.repeat} "
          f"(median {sorted(cli_times)[len(cli_times) // 2]:.3f} s)")
    print(f"scipy least_squares loop: {sp:.2f} s for the field ({k} sensors timed, scaled)")
    print(f"ratio senloc.locate / CLI: {py_best / cli_best:.2f} (target <= 1.2)")
    print(f"ratio scipy loop / senloc.locate: {sp / py_best:.1f}x")


if __name__ == "__main__":
    sys.exit(main())
