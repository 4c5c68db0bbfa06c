"""Shared pieces of the state-space identifiers: orders, realisation, pole extraction."""

from __future__ import annotations

import numbers
import sys
import warnings
from contextvars import ContextVar
from typing import Callable

import numpy as np

from .._stats import unique
from .._threads import halves, map_threads, thread_count
from ..core import PoleSet, Record
from ..modal.criteria import mpc as _mpc

DEFAULT_ORDERS = range(2, 121, 2)


def check_orders(orders) -> np.ndarray:
    """Sorted unique positive model orders from an int, a range or a sequence."""
    if orders is None:
        orders = DEFAULT_ORDERS
    if isinstance(orders, numbers.Integral) and not isinstance(orders, bool):
        orders = range(2, int(orders) + 1, 2)
    try:
        arr = np.array(list(orders), dtype=np.int64)
    except (TypeError, ValueError):
        raise TypeError(f"orders={orders!r} must be an int or a sequence of ints, "
                        "e.g. range(2, 121, 2)") from None
    if arr.size == 0:
        raise ValueError("orders is empty; give e.g. orders=range(2, 121, 2)")
    if np.any(arr < 1):
        raise ValueError(f"orders must be >= 1, got {arr[arr < 1][:5].tolist()}")
    return unique(arr)


def check_record(record, name="record", *, min_channels=1) -> None:
    if not isinstance(record, Record):
        raise TypeError(f"{name} must be an oma.Record, got {type(record).__name__}")
    if record.n_channels < min_channels:
        raise ValueError(f"{name} has {record.n_channels} channel(s); this method needs at "
                         f"least {min_channels} (use a record with more channels)")
    data = record.data
    # one sum tells a finite record (NaN and inf propagate; the element-wise test only when
    # the sum is not finite, which an overflow of huge finite values can also cause)
    if not np.isfinite(np.sum(data)):
        bad = ~np.isfinite(data)
        if bad.any():
            ch, s = (int(v) for v in np.argwhere(bad)[0])
            raise ValueError(f"{name} has {int(bad.sum())} NaN/inf sample(s), the first in "
                             f"channel {record.channels[ch]!r} at sample {s} (t = "
                             f"{s / record.fs:.3f} s); cut them out with record.select(time=...)"
                             " or interpolate them first")
    # a channel is constant when its largest and smallest samples are equal (std == 0)
    dead = data.max(axis=1) == data.min(axis=1) if data.shape[1] else np.ones(len(data), bool)
    if dead.all():
        raise ValueError(f"{name} is constant on every channel: there is no vibration to "
                         "identify")


def default_block_rows(max_order: int, n_refs: int, n_channels: int) -> int:
    """Block rows so that the Hankel matrix can hold max_order with margin."""
    return int(max(np.ceil((max_order + 2) / min(n_refs, n_channels)),
                   np.ceil(max_order / n_channels) + 1, 10))


def lags_needed(method: str, orders, n_channels: int, n_refs: int,
                n_block_rows: int | None = None, *, fs: float | None = None,
                f_low: float | None = None, n_samples: int | None = None) -> tuple[int, int]:
    """(max_lag, n_block_rows) the correlation must hold for ``ssi-cov`` or ``era``.

    With ``fs``, ``f_low`` (the lowest frequency of interest, Hz, e.g. 0.8 x the
    lowest peak of :func:`oma.identify.settings.record_band` on a first chunk)
    and ``n_samples``, the block rows are those :func:`oma.identify.identify`
    chooses (:func:`oma.identify.settings.block_rows_for`), so that a streamed
    record gives the same poles as the same record in memory; else the
    method's default for the orders.
    """
    orders = check_orders(orders)
    n_max = int(orders[-1])
    if n_block_rows is None and fs is not None and f_low is not None and n_samples is not None:
        from .settings import block_rows_for

        n_block_rows = block_rows_for(fs, f_low, n_max, n_refs if method == "ssi-cov"
                                      else n_channels, n_channels, n_samples)[0]
    if method == "ssi-cov":
        i = n_block_rows or default_block_rows(n_max, n_refs, n_channels)
        return 2 * i - 1, i
    if method == "era":
        p = n_block_rows or default_block_rows(n_max, n_channels, n_channels)
        q = max(int(np.ceil((n_max + 2) / n_refs)), p)
        return p + q, p
    raise ValueError(f"method={method!r}: only 'ssi-cov' and 'era' work from correlations")


def warn_user(message: str) -> None:
    """A UserWarning attributed to the first caller outside the oma package (so that
    the warning names the user's line, not a library internal or a decorator)."""
    import os

    pkg = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    level, f = 1, sys._getframe(0)
    while f is not None and (os.path.abspath(f.f_code.co_filename).startswith(pkg)
                             or f.f_code.co_filename.endswith("contextlib.py")):
        f = f.f_back
        level += 1
    warnings.warn(message, UserWarning, stacklevel=level)


def numerical_rank(s: np.ndarray, n_rows: int, n_cols: int) -> int:
    """Number of singular values above ``s[0] * max(n_rows, n_cols) * eps * 10``."""
    tol = s[0] * max(n_rows, n_cols) * np.finfo(float).eps * 10 if s.size and s[0] > 0 else 0.0
    return int(np.sum(s > tol))


#: while identify computes its reference orders above the orders asked, a cut of the
#: orders is warned about only when it falls below this order (the note is kept)
QUIET_ORDERS_ABOVE: ContextVar = ContextVar("oma_quiet_orders_above", default=None)


def feasible_orders(orders: np.ndarray, n_rows: int, n_cols: int, s: np.ndarray, what: str,
                    *, limit: int | None = None, limit_text: str = "") -> tuple[np.ndarray, str]:
    """The requested orders that the decomposed matrix can hold, and a note when some cannot.

    An order is feasible when it is at most ``min(n_rows, n_cols)``, the
    numerical rank of the matrix (singular values above ``s[0] max(n_rows,
    n_cols) eps 10``) and ``limit`` (e.g. the rows of the shifted
    observability matrix).  When the largest requested order is infeasible the
    feasible ones are used (down to at least one order, the largest even order
    below the limit) and a :class:`UserWarning` says so; the note goes in the
    PoleSet's ``meta['orders_note']`` and the orders used in ``meta['orders_used']``.
    """
    cap = min(n_rows, n_cols)
    reason = f"the size limit {cap} of the {what} ({n_rows} x {n_cols})"
    rank = numerical_rank(s, n_rows, n_cols)
    if rank < cap:
        cap, reason = rank, (f"the numerical rank {rank} of the {what} (the data hold fewer "
                             "independent components than the model order)")
    if limit is not None and limit < cap:
        cap, reason = int(limit), limit_text or f"the limit {limit}"
    if orders[-1] <= cap:
        return orders, ""
    used = orders[orders <= cap]
    if used.size == 0:
        used = np.array([max(cap - cap % 2, 1)], dtype=np.int64)
    note = (f"orders up to {int(orders[-1])} exceed {reason}; used orders "
            f"{int(used[0])}..{int(used[-1])} ({used.size} of {orders.size})")
    quiet = QUIET_ORDERS_ABOVE.get()
    if quiet is None:
        warn_user(note)
    elif used[-1] < quiet:          # the orders asked are cut: say so in their terms
        asked = orders[orders <= quiet]
        warn_user(f"orders up to {int(quiet)} exceed {reason}; used orders "
                  f"{int(used[0])}..{int(used[-1])} ({int(np.sum(used <= quiet))} of "
                  f"{asked.size})")
    return used, note


def progress_printer(label: str) -> Callable[[int, int], None]:
    """A progress callback writing ``label: done/total`` to stderr (updated in place on a
    terminal; only the final line into a file or a pipe)."""
    state = {"last": -1}
    tty = bool(getattr(sys.stderr, "isatty", lambda: False)())

    def report(done: int, total: int) -> None:
        pct = int(100 * done / max(total, 1))
        if not tty and done != total:
            return
        if pct // 10 != state["last"] // 10 or done == total:
            state["last"] = pct
            sys.stderr.write(f"\r{label}: {done}/{total} orders ({pct} %)")
            if done == total:
                sys.stderr.write("\n")
            sys.stderr.flush()

    return report


def normalise_shapes(shapes: np.ndarray) -> np.ndarray:
    """Scale each column so its largest component is real and +1."""
    if shapes.size == 0:
        return shapes
    idx = np.argmax(np.abs(shapes), axis=0)
    ref = shapes[idx, np.arange(shapes.shape[1])]
    ref = np.where(ref == 0, 1.0, ref)
    return shapes / ref


def poles_of_realisations(realise: Callable[[int], tuple[np.ndarray, np.ndarray]],
                          orders: np.ndarray, fs: float, *, progress=None,
                          extra: Callable | None = None):
    """Eigen-decompose A_n for each order; return stacked poles, shapes, orders, extras.

    ``realise(n) -> (A, C)``; ``extra(n, A, C, mu, psi, keep) -> dict of per-pole arrays`` (all eigenpairs and the
    mask of the kept ones).
    Only one pole of each complex-conjugate pair is kept (Im > 0).
    """
    all_lam, all_shp, all_ord = [], [], []
    extras: dict[str, list] = {}
    total = orders.size
    for count, (n, (a, c, mu_all, psi_all)) in enumerate(
            zip(orders, _realised(realise, orders)), 1):
        keep = mu_all.imag > 1e-12
        mu, psi = mu_all[keep], psi_all[:, keep]
        lam = np.log(mu) * fs
        shp = c @ psi
        all_lam.append(lam)
        all_shp.append(shp)
        all_ord.append(np.full(lam.size, n, dtype=np.int64))
        if extra is not None:
            for k, v in extra(int(n), a, c, mu_all, psi_all, keep).items():
                extras.setdefault(k, []).append(v)
        if progress is not None:
            progress(count, total)
    lam = np.concatenate(all_lam) if all_lam else np.zeros(0, complex)
    shapes = (np.concatenate(all_shp, axis=1) if all_shp else np.zeros((0, 0), complex))
    orders_out = np.concatenate(all_ord) if all_ord else np.zeros(0, np.int64)
    shapes = normalise_shapes(shapes)
    ind = {k: np.concatenate(v) for k, v in extras.items()}
    ind["mpc"] = _mpc(shapes) if shapes.size else np.zeros(0)
    return lam, shapes, orders_out, ind


#: model orders below which the eigen-decompositions run in the calling thread alone
_THREADED_FROM = 16


def _eig_workers(n_orders: int) -> int:
    """Threads for the per-order eigen-decompositions (:func:`oma._threads.thread_count`
    from ``_THREADED_FROM`` orders): LAPACK releases the GIL, so two threads halve the
    wall time of the 60 orders of a default identification (measured: 0.23 -> 0.13 s
    for orders 2..120).  ``OMA_IDENTIFY_THREADS=1`` keeps every call serial.
    """
    return thread_count(n_orders, _THREADED_FROM)


def _realised(realise, orders):
    """``(A, C, eigenvalues, eigenvectors)`` of each order, in order (see
    :func:`_eig_workers`); a worker's exception is raised here."""
    def one(n):
        a, c = realise(int(n))
        mu, psi = np.linalg.eig(a)
        return a, c, mu, psi

    workers = _eig_workers(len(orders))
    if workers == 1:
        for n in orders:
            yield one(n)
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=workers) as pool:
        # the largest orders take the longest: submitted first, the threads end together
        futures = {int(n): pool.submit(one, n) for n in sorted(orders, reverse=True)}
        for n in orders:
            yield futures[int(n)].result()


def make_poleset(lam, shapes, orders_out, ind, channels, method, meta) -> PoleSet:
    return PoleSet(lam, shapes.reshape(len(channels), lam.size), orders_out, channels, method,
                   ind, meta)


def welch_psd(data: np.ndarray, fs: float, nperseg: int, *, detrend=False,
              max_segments: int | None = None, center=None):
    """One-sided Welch PSD of each row, Hann window, half-overlapping segments (numpy only).

    The numbers of :func:`scipy.signal.welch` with ``nperseg``, ``axis=1`` and
    its other defaults (periodic Hann window, ``noverlap = nperseg // 2``,
    ``nfft = nperseg``, density scaling, mean over segments; ``detrend=False``
    or ``'constant'``, the segment's mean removed), to rounding, without
    importing :mod:`scipy.signal` (most of a second of start-up).

    Parameters
    ----------
    data : ndarray, shape (n_channels, n_samples)
    fs : float
        Sampling rate, Hz.
    nperseg : int
        Samples per segment (at most n_samples).
    detrend : False or 'constant'
    max_segments : int, optional
        Average at most this many of the half-overlapping segments, evenly spread
        over the record (all of them by default): the cost of a long record stays
        that of a short one where the spectrum's shape is all that is needed.
    center : ndarray, shape (n_channels,), optional
        Subtracted from each row first (e.g. the rows' means): the spectra of
        ``data - center[:, None]`` without that copy of the record, only the
        segments used are shifted.

    Returns
    -------
    f : ndarray, shape (nperseg // 2 + 1,)
        Frequencies, Hz.
    p : ndarray, shape (n_channels, nperseg // 2 + 1)
        PSD, (unit of data)^2 / Hz.
    """
    data = np.atleast_2d(np.asarray(data, dtype=float))
    n = data.shape[1]
    if center is not None:
        center = np.asarray(center, dtype=float).reshape(data.shape[0])
    nperseg = int(nperseg)
    if not 1 <= nperseg <= n:
        raise ValueError(f"nperseg={nperseg} must be between 1 and the record's {n} samples")
    if detrend not in (False, "constant"):
        raise ValueError(f"detrend={detrend!r} must be False or 'constant'")
    step = nperseg - nperseg // 2
    starts = np.arange((n - nperseg) // step + 1) * step
    if max_segments is not None and starts.size > max_segments:
        starts = starts[unique(np.linspace(0, starts.size - 1, int(max_segments))
                                  .round().astype(int))]
    n_seg = starts.size
    w = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(nperseg) / nperseg)   # periodic Hann
    windows = np.lib.stride_tricks.sliding_window_view(data, nperseg, axis=1)

    def rows_sum(rows):
        """The sum over segments of the squared spectra of these channels."""
        acc = np.zeros((rows.stop - rows.start, nperseg // 2 + 1))
        per = max(1, (1 << 18) // max(acc.shape[0] * nperseg, 1))      # segments per batch
        for a in range(0, n_seg, per):
            seg = windows[rows, starts[a:a + per]]                      # (ch, s, nperseg)
            if center is not None:
                seg = seg - center[rows, None, None]
            if detrend == "constant":
                seg = seg - seg.mean(axis=2, keepdims=True)
            spec = np.fft.rfft(seg * w, axis=2)
            acc += np.sum(spec.real ** 2 + spec.imag ** 2, axis=1)
        return acc

    # two halves of the channels on two threads (oma._threads), when there are several
    acc = np.concatenate(map_threads(rows_sum, halves(data.shape[0])), axis=0)
    p = acc / (n_seg * fs * np.sum(w * w))
    p[:, 1:nperseg // 2 + (nperseg % 2)] *= 2      # one-sided: all lines but DC and Nyquist
    return np.fft.rfftfreq(nperseg, 1.0 / fs), p


def peaks_by_prominence(x: np.ndarray, prominence: float) -> np.ndarray:
    """Indices of the local maxima of ``x`` at least ``prominence`` above their higher base.

    :func:`scipy.signal.find_peaks` ``(x, prominence=prominence)[0]`` without
    importing :mod:`scipy.signal`: a local maximum is a sample (or the middle
    of a flat run) above both neighbours; its bases are the lowest values
    between it and the first higher sample (or the end) on each side.

    Parameters
    ----------
    x : ndarray, shape (n,)
    prominence : float
        Least prominence, in the unit of ``x``.

    Returns
    -------
    ndarray of int
    """
    x = np.asarray(x, dtype=float).ravel()
    n = x.size
    if n < 3:
        return np.zeros(0, dtype=np.int64)
    # runs of equal samples: a run above the runs on both sides is a peak, at its middle
    starts = np.concatenate(([0], np.flatnonzero(x[1:] != x[:-1]) + 1))
    vals = x[starts]
    k = np.flatnonzero((vals[1:-1] > vals[:-2]) & (vals[1:-1] > vals[2:])) + 1
    if k.size == 0:
        return np.zeros(0, dtype=np.int64)
    peaks = (starts[k] + starts[k + 1] - 1) // 2
    # between two neighbouring peaks the samples fall, then rise: the base on a side is
    # the lowest valley between the peak and the nearest strictly higher peak (or the end)
    valley = np.minimum.reduceat(x, peaks).tolist()     # min over [peak_j, peak_j+1)
    v = x[peaks].tolist()
    m = len(v)
    left = [0.0] * m
    stack: list[tuple[float, float]] = []               # (peak value, lowest since the one below)
    for j in range(m):
        low = float(x[:peaks[0] + 1].min()) if j == 0 else valley[j - 1]
        while stack and stack[-1][0] <= v[j]:
            low = min(low, stack.pop()[1])
        left[j] = low
        stack.append((v[j], low))
    right = [0.0] * m
    stack = []
    for j in range(m - 1, -1, -1):
        low = valley[j]
        while stack and stack[-1][0] <= v[j]:
            low = min(low, stack.pop()[1])
        right[j] = low
        stack.append((v[j], low))
    prom = np.asarray(v) - np.maximum(left, right)
    return peaks[prom >= prominence].astype(np.int64)
