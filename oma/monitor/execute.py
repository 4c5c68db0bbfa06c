"""Run the per-record work on a Dask distributed cluster and stream the results."""

from __future__ import annotations

import math
import os
import time
from contextlib import contextmanager

__all__ = ["SchedulerUnreachable", "dask_client", "map_records", "warm_workers", "batch_size",
           "default_workers", "WORKER_CONFIG"]


class SchedulerUnreachable(ConnectionError):
    """The Dask scheduler at the given address does not answer."""


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _probe(addr: str, timeout: float) -> None:
    """Fail at once when nothing listens at a tcp:// address (refused, unknown host)."""
    import socket
    from urllib.parse import urlsplit

    if "://" not in addr:
        addr_ = "tcp://" + addr
    else:
        addr_ = addr
    u = urlsplit(addr_)
    if u.scheme not in ("tcp", "tls") or not u.hostname:
        return
    try:
        with socket.create_connection((u.hostname, u.port or 8786), timeout=timeout):
            pass
    except OSError as exc:
        raise SchedulerUnreachable(
            f"the Dask scheduler at {addr} cannot be reached ({exc.strerror or exc}); start it "
            "(dask scheduler) or check the address") from None


#: Dask settings of the worker processes of a local cluster (only theirs; this
#: process's configuration is left alone).  A worker that identifies records
#: needs no statistical profiler sampling its thread every 10 ms, and no
#: dashboard metrics polled many times a second: on a machine with as many
#: workers as cores that polling takes CPU from the records.  One BLAS/OpenMP
#: thread per worker (one worker per core) is Dask's own default for the
#: processes it starts.
WORKER_CONFIG = {"distributed.worker.profile.enabled": False,
                 "distributed.worker.memory.monitor-interval": "500ms",
                 "distributed.admin.tick.interval": "500ms",
                 "distributed.admin.system-monitor.interval": "2s",
                 "distributed.admin.system-monitor.disk": False}


@contextmanager
def dask_client(scheduler=None, workers=None, *, connect_timeout: float = 3.0):
    """A ``distributed.Client``: to ``scheduler``, or to a new local cluster.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``); ``'inprocess'`` for
        a cluster of threads inside this process (no worker processes: for
        notebooks and small runs).  None: a ``LocalCluster`` of ``workers``
        processes with one thread each.
    workers : int, optional
        Local worker processes (default one per core).  Ignored with a
        scheduler address.
    connect_timeout : float
        Seconds to wait for the scheduler before :class:`SchedulerUnreachable`.
    """
    from distributed import Client, LocalCluster

    cluster = None
    if scheduler is None or scheduler == "inprocess":
        n = default_workers() if workers is None else int(workers)
        if n < 1:
            raise ValueError(f"workers={workers!r} must be >= 1")
        if scheduler == "inprocess":
            cluster = LocalCluster(n_workers=1, threads_per_worker=n, processes=False,
                                   dashboard_address=None)
        else:
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   dashboard_address=None, config=WORKER_CONFIG)
        client = Client(cluster)
    else:
        addr = str(scheduler)
        _probe(addr, connect_timeout)
        try:
            client = Client(addr, timeout=f"{connect_timeout}s")
        except (OSError, TimeoutError) as exc:
            raise SchedulerUnreachable(
                f"the Dask scheduler at {addr} does not answer within {connect_timeout:g} s "
                f"({type(exc).__name__}); start it (dask scheduler) or check the address") from None
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


@contextmanager
def warm_workers(client, method: str = "ssi-cov", identify_options=None):
    """Warm every worker of ``client`` up (imports, compiled kernels) before the records.

    A context manager: registers :class:`oma.monitor._plugin.WarmUp` (which also
    warms workers that join or restart while it is registered), waits for the
    current workers, and unregisters it on exit, so a shared cluster keeps no
    trace of the run.  A cluster that refuses plugins is left as it is (its
    first records pay the warm-up).
    """
    import uuid

    from ._plugin import WarmUp

    name = f"oma-monitor-warm-up-{uuid.uuid4().hex[:8]}"
    try:
        client.register_plugin(WarmUp(method, identify_options), name=name)
    except Exception:  # noqa: BLE001  (an old or locked-down cluster: no warm-up)
        name = None
    try:
        yield
    finally:
        if name is not None:
            try:
                client.unregister_worker_plugin(name)
            except Exception:  # noqa: BLE001  (a cluster gone already)
                pass


def _n_workers(client) -> int:
    try:
        info = client.scheduler_info(n_workers=-1)
    except TypeError:  # older distributed without n_workers
        info = client.scheduler_info()
    return max(len(info["workers"]), 1)


def batch_size(left: int, n_workers: int, n_done: int, seconds_done: float, *, batch=None,
               task_seconds: float = 1.0, max_batch: int = 32) -> int:
    """Records in the next task of :func:`map_records`.

    ``batch`` when given; else 1 until a record is done, then as many as take
    ``task_seconds`` at the mean wall time ``seconds_done / n_done`` of the
    records done so far; never more than ``max_batch``, nor more than
    ``ceil(left / (2 n_workers))`` (every worker still gets two tasks of the
    ``left`` records, so the run does not end on one worker), nor less than 1.
    """
    if batch is not None:
        size = int(batch)
    elif n_done <= 0:
        size = 1
    else:
        size = int(task_seconds / max(seconds_done / n_done, 1e-3))
    return max(1, min(size, int(max_batch), math.ceil(left / (2 * max(int(n_workers), 1)))))


def map_records(client, func, paths, *, args=(), window=None, on_result=None, batch=None,
                task_seconds: float = 1.0, max_batch: int = 32):
    """Run ``func(path, *args)`` for every path on the cluster, a few records per task.

    Records are grouped into tasks (:func:`oma.monitor.worker.identify_batch`)
    so that the per-task cost of Dask (scheduler round trip, serialisation,
    some CPU in the driver, the scheduler and the worker) is shared by several
    short records.  Unless ``batch`` is given, the first tasks hold one record
    each; later ones as many as take about ``task_seconds`` by the wall time
    the records so far took (at most ``max_batch``, and few enough that every
    worker still gets two tasks of what is left).  At most ``window`` tasks are
    in flight, so the driver never holds more than ``window`` batches of
    results.  Results are handed to ``on_result(result)`` as their tasks
    complete (in any order), and released at once.  A task that dies with its
    worker is run again one record per task, so only the record that kills a
    worker gets ``func``'s error row ("worker failed: ...").

    Parameters
    ----------
    client : distributed.Client
    func : callable(path, *args) -> dict
        Must not raise; its result has ``seconds`` (wall time, s).
    paths : iterable of str
    args : tuple
        Further arguments of ``func``.
    window : int, optional
        Tasks in flight (default 3 per worker, at least 4).
    on_result : callable(dict), optional
    batch : int, optional
        Fixed records per task (default: adaptive as above).
    task_seconds : float
        Aimed-at wall time of one task, s.
    max_batch : int
        Most records in one task.

    Returns
    -------
    int
        Number of results handled.
    """
    from distributed import as_completed

    from .worker import _error_result, identify_batch

    n_workers = _n_workers(client)
    if window is None:
        window = max(4, 3 * n_workers)
    todo = list(paths)  # the paths only (not the records): small
    pos = 0
    retry: list = []
    stats = {"n": 0, "seconds": 0.0}
    futures = {}
    ac = as_completed()

    def next_batch():
        nonlocal pos
        if retry:
            return [retry.pop(0)]
        left = len(todo) - pos
        if left <= 0:
            return None
        size = batch_size(left, n_workers, stats["n"], stats["seconds"], batch=batch,
                          task_seconds=task_seconds, max_batch=max_batch)
        chunk = todo[pos:pos + size]
        pos += size
        return chunk

    def submit():
        chunk = next_batch()
        if chunk is None:
            return False
        fut = client.submit(identify_batch, func, chunk, *args, pure=False)
        futures[fut.key] = chunk
        ac.add(fut)
        return True

    for _ in range(window):
        if not submit():
            break
    count = 0
    for fut in ac:
        chunk = futures.pop(fut.key)
        try:
            results = fut.result()
        except Exception as exc:  # the worker died (memory, signal) in this task
            fut.release()
            if len(chunk) > 1:
                retry.extend(chunk)  # again one by one: only the culprit fails
                for _ in range(min(window - len(futures), len(retry))):
                    submit()
                continue
            path = str(chunk[0])
            results = [_error_result(path, os.path.basename(path), time.perf_counter(),
                                     f"worker failed: {type(exc).__name__}: {exc}")]
        fut.release()
        for res in results:
            count += 1
            if res.get("seconds") == res.get("seconds"):  # not NaN
                stats["n"] += 1
                stats["seconds"] += float(res["seconds"])
            if on_result is not None:
                on_result(res)
        del results
        submit()
    return count
