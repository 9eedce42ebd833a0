"""Beyond one machine: a field held as Parquet partitioned by sensor, each partition located
by `senloc.locate` on a Dask LocalCluster of 2 workers, equals one `locate` of the whole."""

import math
import pathlib
import sys
import warnings

import pandas as pd
import pytest

import senloc

from conftest import run_cli

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "examples"))

# Fields that need the whole field: the noisy-sensor warning compares a sensor with the
# field's median.
WHOLE_FIELD = {"warnings"}


@pytest.fixture(scope="module")
def bench_field(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("bench-field")
    run_cli(cli, "bench", "locate", "--sensors", "40", "--reports", "30", "--repeat", "1",
            "--out", out)
    return out


def test_partitions_on_a_local_cluster_equal_one_locate(bench_field, tmp_path):
    from dask.distributed import Client, LocalCluster

    import dask_locate

    reports = pd.read_csv(bench_field / "reports.csv", float_precision="round_trip")
    track = pd.read_csv(bench_field / "track.csv", float_precision="round_trip")
    reports["sensor"] = reports["sensor"].astype(str)
    parquet = tmp_path / "reports"
    reports.to_parquet(parquet, partition_cols=["sensor"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", senloc.SenlocWarning)
        whole = senloc.locate(reports, track).sensors.sort_values("id", ignore_index=True)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            assert len(client.scheduler_info()["workers"]) == 2
            parts = dask_locate.locate_partitioned(str(parquet), track, client)
    assert list(parts.id) == list(whole.id)
    assert len(parts) == reports.sensor.nunique()
    for col in senloc.SENSOR_COLUMNS:
        if col in WHOLE_FIELD:
            continue
        for a, b in zip(whole[col], parts[col]):
            if isinstance(a, float) and math.isnan(a):
                assert isinstance(b, float) and math.isnan(b), col
            else:
                assert a == b, (col, a, b)
