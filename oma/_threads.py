"""Two threads for independent numpy work (per channel, per model order).

numpy's FFTs, LAPACK's eigen-decompositions and most array operations release the
GIL, so two threads halve the wall time of work that splits into independent parts
(measured on 6 channels x 153600 samples: real FFTs 37 -> 19 ms, sorts 20 -> 11 ms).
Calls from a thread other than the main one (a Dask worker's task, a caller's own
pool) stay serial: they are parallel already.  ``OMA_IDENTIFY_THREADS=1`` keeps
every call serial.

Standard library only (numpy where an array is joined).
"""

from __future__ import annotations

import os
import threading

__all__ = ["thread_count", "map_threads", "halves", "rows_apply"]


def thread_count(n_tasks: int, threaded_from: int = 2) -> int:
    """Threads for ``n_tasks`` independent tasks: 2 when the call comes from the main
    thread of a process with 2 or more cores and there are ``threaded_from`` tasks or
    more, else 1 (see the module docstring)."""
    if n_tasks < max(int(threaded_from), 2) or (
            threading.current_thread() is not threading.main_thread()):
        return 1
    want = os.environ.get("OMA_IDENTIFY_THREADS", "2")
    try:
        want = max(1, int(want))
    except ValueError:
        want = 2
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:          # not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(want, cores, 2))


def map_threads(func, items, threaded_from: int = 2) -> list:
    """``[func(x) for x in items]``, on :func:`thread_count` threads; a task's exception
    is raised here."""
    items = list(items)
    if thread_count(len(items), threaded_from) == 1:
        return [func(x) for x in items]
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=2) as pool:
        return list(pool.map(func, items))


def halves(n: int) -> list[slice]:
    """Two slices that split ``range(n)`` (one when ``n`` < 2)."""
    if n < 2:
        return [slice(0, n)]
    return [slice(0, (n + 1) // 2), slice((n + 1) // 2, n)]


def rows_apply(func, a):
    """``func(a)`` for a function of the rows of the 2-D array ``a`` that returns one
    value per row (e.g. ``lambda x: x.std(axis=1)``), on two halves of the rows on
    :func:`thread_count` threads."""
    parts = halves(a.shape[0])
    if len(parts) == 1 or thread_count(a.shape[0]) == 1:
        return func(a)
    import numpy as np

    return np.concatenate(map_threads(lambda sl: func(a[sl]), parts))
