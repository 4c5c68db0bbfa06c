"""One BLAS thread for the small dense algebra of the identifiers.

The SVDs, QRs and eigen-decompositions of identification work on matrices of
a few hundred rows, where OpenBLAS threads cost more than they give; on a
busy machine with few cores their spinning makes a 120 x 120 eigenproblem 10
to 60 times slower (measured: 60 eigs of orders 2..120, 13.7 s with 2 threads
under load, 0.2 s with one).  :func:`single_blas_thread` limits every loaded
BLAS (numpy's and scipy's copies) to one thread for a block, through
threadpoolctl, and restores the previous counts afterwards.

The thread count of a BLAS library is a setting of the whole process, and
OpenBLAS does not reliably take a new count from a thread other than the main
one (measured with OpenBLAS 0.3.30/0.3.31, pthreads: after the main thread has
set a count, a count set from another thread is ignored, so a limit set there
could not be undone either).  So that callers in several threads never leave
the process changed:

- only the main thread sets the limit; in other threads the block runs with
  the thread counts as they are (it never changes them);
- in the main thread the limit is reference-counted under a lock, so nested
  blocks share it and the counts found by the outermost block are restored
  when it ends (also after an exception).

While the main thread's block runs, other threads also see one BLAS thread.
Set ``OMA_BLAS_THREADS_UNTOUCHED=1`` to leave the thread pools alone.
"""

from __future__ import annotations

import os
import threading
from contextlib import contextmanager

__all__ = ["single_blas_thread", "active_blocks"]

_lock = threading.Lock()
_state = {"depth": 0, "limiter": None}


def active_blocks() -> int:
    """How many :func:`single_blas_thread` blocks of the main thread are running now."""
    return _state["depth"]


def _enter() -> None:
    with _lock:
        if _state["depth"] == 0:
            from threadpoolctl import threadpool_limits

            _state["limiter"] = threadpool_limits(limits=1, user_api="blas")
        _state["depth"] += 1


def _leave() -> None:
    with _lock:
        _state["depth"] -= 1
        if _state["depth"] == 0:
            limiter, _state["limiter"] = _state["limiter"], None
            if limiter is not None:
                limiter.restore_original_limits()


@contextmanager
def single_blas_thread():
    """Run the block (or decorated function) with BLAS limited to one thread.

    Safe to nest and to use from several threads at once: only the main
    thread sets the limit, and the previous thread counts are restored when
    its outermost block ends.
    """
    if (os.environ.get("OMA_BLAS_THREADS_UNTOUCHED")
            or threading.current_thread() is not threading.main_thread()):
        yield
        return
    _enter()
    try:
        yield
    finally:
        _leave()
