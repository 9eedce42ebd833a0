"""Shared fixtures: the `senloc` CLI binary built from the same checkout (for the parity
tests), and fields it simulates into temporary folders."""

import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def cli_path():
    """The CLI: $SENLOC_BIN, else the workspace's release build, else its debug build."""
    env = os.environ.get("SENLOC_BIN")
    if env:
        return env
    for p in (ROOT / "target" / "release" / "senloc", ROOT / "target" / "debug" / "senloc"):
        if p.exists():
            return str(p)
    return shutil.which("senloc")


@pytest.fixture(scope="session")
def cli():
    p = cli_path()
    if not p:
        pytest.fail("no senloc binary: build it (cargo build --release -p senloc) or set SENLOC_BIN")
    return p


def run_cli(cli, *args, check=True):
    return subprocess.run([cli, *map(str, args)], capture_output=True, text=True, check=check)


@pytest.fixture(scope="session")
def field(cli, tmp_path_factory):
    """examples/appendix-a.toml simulated: reports.csv, track.csv, truth.csv, and the same
    field on the earth (reports-utc.csv, track-latlon.csv)."""
    out = tmp_path_factory.mktemp("appendix-a")
    run_cli(cli, "simulate", ROOT / "examples" / "appendix-a.toml", "--out", out,
            "--geodetic", "45.07,7.68")
    return out


@pytest.fixture(scope="session")
def two_targets(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("two-targets")
    run_cli(cli, "simulate", ROOT / "examples" / "appendix-a-two-targets.toml", "--out", out)
    return out
