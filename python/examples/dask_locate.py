"""Locate a field held as Parquet partitioned by sensor with Dask: each partition's reports
through `senloc.locate` on a worker, with the whole track, the sensors put together.

    python dask_locate.py REPORTS_DIR TRACK.parquet [SCHEDULER]

REPORTS_DIR is a Parquet dataset partitioned by sensor (`df.to_parquet(dir,
partition_cols=["sensor"])`); without SCHEDULER a local cluster of 2 workers runs it
(`tcp://host:8786` runs it on that cluster; each worker needs `pip install ./python`).
Every sensor is solved on its own, so the partitions' sensors equal one `locate` of the
whole field (but for an estimated wind and the warning on a sensor far noisier than the
field's median, which need the whole field).
"""

import sys
import warnings

import dask
import dask.dataframe as dd
import pandas as pd

import senloc


def locate_partition(reports: pd.DataFrame, track: pd.DataFrame, options: dict) -> pd.DataFrame:
    """One partition's sensors, located (no rows: no sensors)."""
    if len(reports) == 0:
        return pd.DataFrame(columns=senloc.SENSOR_COLUMNS)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", senloc.SenlocWarning)
        return senloc.locate(reports, track, **options).sensors


def locate_partitioned(reports_dir: str, track: pd.DataFrame, client, **options) -> pd.DataFrame:
    """Every sensor of the partitioned reports, located partition by partition on the
    client's cluster, sorted by sensor id."""
    parts = dd.read_parquet(reports_dir).to_delayed()
    track_on_cluster = client.scatter(track, broadcast=True)
    located = [dask.delayed(locate_partition)(p, track_on_cluster, options) for p in parts]
    frames = client.compute(located, sync=True)
    return pd.concat(frames, ignore_index=True).sort_values("id", ignore_index=True)


def main(argv):
    from dask.distributed import Client, LocalCluster

    reports_dir, track_path = argv[1], argv[2]
    track = pd.read_parquet(track_path)
    if len(argv) > 3:
        client = Client(argv[3])
    else:
        client = Client(LocalCluster(n_workers=2, threads_per_worker=1))
    with client:
        sensors = locate_partitioned(reports_dir, track, client)
    print(sensors[["id", "x", "y", "bias_deg", "status"]].to_string(index=False))


if __name__ == "__main__":
    main(sys.argv)
