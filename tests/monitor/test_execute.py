"""Records in batches per Dask task: sizes, every record once, a failing task retried
one record per task (on a cluster of threads in this process)."""

import os
import time

import pytest

from oma.monitor.execute import WORKER_CONFIG, batch_size, dask_client, map_records

_LOG = []  # paths each task got, in the order the tasks ran (threads of this process)


def _fake(path, seconds):
    """A record that 'takes' ``seconds``; the record named 'poison' raises."""
    if path.endswith("poison"):
        raise MemoryError("killed")
    return {"path": path, "record": os.path.basename(path), "error": "", "seconds": seconds}


def _logged(path, seconds):
    _LOG.append(path)
    return _fake(path, seconds)


@pytest.mark.parametrize("left, n_done, seconds, batch, expected", [
    (100, 0, 0.0, None, 1),     # nothing measured yet: one record per task
    (100, 10, 1.0, None, 10),   # 0.1 s per record -> 10 in a task of ~1 s
    (100, 10, 50.0, None, 1),   # 5 s per record: one per task
    (1000, 10, 0.01, None, 32),  # fast records: at most max_batch
    (20, 10, 0.1, None, 5),     # 20 left on 2 workers: two tasks each, 5 records
    (3, 10, 0.1, None, 1),      # the tail: one by one
    (100, 0, 0.0, 7, 7),        # a fixed batch
])
def test_batch_size(left, n_done, seconds, batch, expected):
    assert batch_size(left, 2, n_done, seconds, batch=batch) == expected


def test_every_record_once_in_growing_batches():
    paths = [f"/data/r{i:03d}.csv" for i in range(60)]
    got = []
    with dask_client("inprocess", 2) as client:
        n = map_records(client, _fake, paths, args=(0.05,), on_result=got.append)
    assert n == 60 and sorted(r["path"] for r in got) == paths


def test_a_failing_batch_is_retried_one_record_per_task():
    paths = [f"/data/r{i:03d}.csv" for i in range(12)] + ["/data/poison"] + \
            [f"/data/s{i:03d}.csv" for i in range(12)]
    got = []
    _LOG.clear()
    with dask_client("inprocess", 1) as client:
        map_records(client, _logged, paths, args=(0.01,), on_result=got.append, batch=5)
    by_path = {r["path"]: r for r in got}
    assert sorted(by_path) == sorted(paths) and len(got) == len(paths)
    assert by_path["/data/poison"]["error"].startswith("worker failed: MemoryError")
    assert all(r["error"] == "" for p, r in by_path.items() if p != "/data/poison")
    # the batch r010..r014 with the poison third ran as a batch up to the poison, then
    # each of its records alone: r010 and r011 ran twice, the poison twice, no other
    assert sum(p == "/data/poison" for p in _LOG) == 2
    twice = sorted(p for p in set(_LOG) if _LOG.count(p) == 2)
    assert twice == ["/data/poison", "/data/r010.csv", "/data/r011.csv"]
    assert len(_LOG) == len(paths) + 3


def test_local_workers_get_the_quiet_settings():
    with dask_client(None, 1) as client:
        got = client.run(lambda: {k: __import__("dask").config.get(k) for k in WORKER_CONFIG})
    assert list(got.values()) == [WORKER_CONFIG]
    import dask

    assert dask.config.get("distributed.worker.profile.enabled") is True  # this process: as it was


def test_workers_are_warm_before_the_records_and_the_cluster_keeps_no_plugin():
    from oma.monitor.execute import warm_workers

    def loaded():
        import sys

        return "oma.identify" in sys.modules and "pandas" in sys.modules

    with dask_client(None, 1) as client:
        assert list(client.run(loaded).values()) == [False]  # a fresh worker process
        with warm_workers(client, "ssi-cov", {"orders": range(2, 13, 2)}):
            assert list(client.run(loaded).values()) == [True]
            plugins = client.run(lambda dask_worker: list(dask_worker.plugins))
            assert any(p.startswith("oma-monitor-warm-up") for p in list(plugins.values())[0])
        plugins = client.run(lambda dask_worker: list(dask_worker.plugins))
        assert not any(p.startswith("oma-monitor-warm-up") for p in list(plugins.values())[0])
