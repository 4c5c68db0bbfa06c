"""Run the per-record work on a Dask distributed cluster and stream the results."""

from __future__ import annotations

import os
import time
from contextlib import contextmanager
from itertools import islice

__all__ = ["SchedulerUnreachable", "dask_client", "map_records", "default_workers"]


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
                                   dashboard_address=None)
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


def map_records(client, func, paths, *, args=(), window=None, on_result=None):
    """Submit ``func(path, *args)`` for each path, at most ``window`` at a time.

    Results are handed to ``on_result(result)`` as they complete (in any order),
    and released at once: the driver never holds more than ``window`` results.
    A task that dies with its worker gives ``func``'s error row instead.

    Returns
    -------
    int
        Number of results handled.
    """
    from distributed import as_completed

    if window is None:
        try:
            n = len(client.scheduler_info(n_workers=-1)["workers"])
        except TypeError:  # older distributed without n_workers
            n = len(client.scheduler_info()["workers"])
        window = max(4, 3 * max(n, 1))
    it = iter(paths)
    futures = {}
    ac = as_completed()
    for p in islice(it, window):
        fut = client.submit(func, p, *args, pure=False)
        futures[fut.key] = p
        ac.add(fut)
    count = 0
    for fut in ac:
        path = futures.pop(fut.key)
        try:
            res = fut.result()
        except Exception as exc:  # the worker died (memory, signal) on this record
            from .worker import _error_result

            res = _error_result(str(path), os.path.basename(str(path)), time.perf_counter(),
                                f"worker failed: {type(exc).__name__}: {exc}")
        fut.release()
        count += 1
        if on_result is not None:
            on_result(res)
        nxt = next(it, None)
        if nxt is not None:
            f2 = client.submit(func, nxt, *args, pure=False)
            futures[f2.key] = nxt
            ac.add(f2)
    return count
