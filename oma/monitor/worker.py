"""What one worker does with one record: read, clean, identify, return a small result."""

from __future__ import annotations

import os
import sys
import threading
import time
import warnings
from pathlib import Path

import numpy as np

__all__ = ["identify_record", "identify_batch", "warm_up", "remove_spikes"]


def remove_spikes(data: np.ndarray, *, threshold: float = 12.0, max_run: int = 3):
    """Replace isolated spikes by straight lines between their neighbours.

    A spike is a run of at most ``max_run`` samples farther than ``threshold``
    robust standard deviations (1.4826 x the median absolute deviation) from
    the channel's median.  Longer runs are left alone (they are vibration, or a
    problem the quality flags report).

    Parameters
    ----------
    data : ndarray, shape (n_channels, n_samples)
    threshold : float
        In robust standard deviations.
    max_run : int
        Longest run of samples that counts as a spike.

    Returns
    -------
    (ndarray, dict)
        The cleaned copy and ``{channel index: number of samples replaced}``.
    """
    out = np.array(data, dtype=float, copy=True)
    fixed = {}
    for j, x in enumerate(out):
        med = np.median(x)
        mad = 1.4826 * np.median(np.abs(x - med))
        if not np.isfinite(mad) or mad <= 0:
            continue
        bad = np.abs(x - med) > threshold * mad
        if not bad.any():
            continue
        edges = np.flatnonzero(np.diff(np.concatenate(([0], bad.astype(np.int8), [0]))))
        n = 0
        for a, b in zip(edges[::2], edges[1::2]):
            if b - a > max_run:
                continue
            lo, hi = a - 1, b
            if lo < 0 and hi >= x.size:
                continue
            ya = x[lo] if lo >= 0 else x[hi]
            yb = x[hi] if hi < x.size else x[lo]
            x[a:b] = np.linspace(ya, yb, b - a + 2)[1:-1]
            n += b - a
        if n:
            fixed[j] = n
    return out, fixed


def _peak_rss_mb() -> float:
    """Peak resident memory of this process so far, MB (NaN where unknown)."""
    try:
        import resource

        kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return float(kb) / 1024.0 if sys.platform != "darwin" else float(kb) / 2 ** 20
    except (ImportError, OSError):
        return float("nan")


def _error_result(path, name, t0, message, **extra):
    row = {"path": path, "record": name, "start": None, "start_source": "",
            "channels": [], "fs": np.nan, "duration_s": np.nan, "error": message,
            "notes": "", "seconds": time.perf_counter() - t0, "worker": os.getpid(),
            "worker_rss_mb": _peak_rss_mb(), "cpu_seconds": float("nan"),
            "frequency_hz": [], "damping_ratio": [], "frequency_std": [], "damping_std": [],
            "quality": [], "shape_re": [], "shape_im": []}
    row.update(extra)
    return row


def identify_record(path, method: str = "ssi-cov", identify_options=None,
                    read_options=None) -> dict:
    """Read one record and identify its modes; never raises.

    Runs in a Dask worker (or a plain loop): the record's samples never leave
    this function, only the modes do.

    Steps: :func:`oma.io.read` (quality warnings become notes); channels the
    quality check calls dead, flat or NaN are left out of the identification
    (their shape components are NaN); isolated spikes are replaced
    (:func:`remove_spikes`); :func:`oma.identify.identify` with ``method`` and
    ``identify_options``.

    Parameters
    ----------
    path : str
        The record file.
    method : str
        Identification method (default 'ssi-cov').
    identify_options : dict, optional
        Extra keyword arguments of :func:`oma.identify.identify` (default none:
        its own defaults).
    read_options : dict, optional
        Keyword arguments of :func:`oma.io.read`.

    Returns
    -------
    dict
        ``path``, ``record`` (file name), ``start`` (datetime or None),
        ``start_source``, ``channels`` (the file's channels), ``fs`` (Hz),
        ``duration_s``, ``error`` ('' or why it failed), ``notes``, ``seconds``
        (wall time), ``cpu_seconds`` (CPU time of the calling thread; in the main thread, of the process, with the threads the identification starts),
        ``worker`` (process id), ``worker_rss_mb`` (its peak
        resident memory so far, MB) and per mode the lists
        ``frequency_hz``, ``damping_ratio``, ``frequency_std``,
        ``damping_std``, ``quality`` (class or ''), ``shape_re`` and
        ``shape_im`` (flattened mode-major, ``n_modes x n_channels``).
    """
    t_begin = time.perf_counter()
    # in a worker's thread its own CPU time; in the main thread the process's, which
    # includes the threads the identification starts there (see oma.identify._common)
    cpu_clock = (time.process_time if threading.current_thread() is threading.main_thread()
                 else time.thread_time)
    c_begin = cpu_clock()
    path = str(path)
    name = Path(path).name
    from ..io import read
    from .timebase import record_start

    notes = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            rec = read(path, **(read_options or {}))
        for w in caught:
            if "Quality" in type(w.message).__name__:
                text = str(w.message).split("\n")[0]
                text = text[len(name) + 2:] if text.startswith(name + ": ") else text
                text = text[len(path) + 2:] if text.startswith(path + ": ") else text
                if text not in notes:
                    notes.append(text)
    except Exception as exc:  # every failure becomes the record's row
        from .timebase import start_from_name

        t = start_from_name(name)
        return _error_result(path, name, t_begin, f"cannot be read: {exc}", start=t,
                             start_source="file name" if t is not None else "")
    start, source = record_start(rec, path)
    channels = list(rec.channels)
    res = _error_result(path, name, t_begin, "")
    res.update(start=start, start_source=source, channels=channels, fs=float(rec.fs),
               duration_s=float(rec.duration))
    try:
        bad = set()
        try:
            q = rec.quality()
            for kind in ("dead", "flat", "nan"):
                bad.update(q.channels(kind))
        except Exception:  # a quality check that cannot run leaves every channel in
            pass
        keep = [c for c in channels if c not in bad]
        if bad:
            notes.append(f"left out {', '.join(sorted(bad))} (dead/flat/NaN)")
        if len(keep) < 2:
            res.update(error=f"only {len(keep)} usable channel(s) of {len(channels)}",
                       notes="; ".join(notes), seconds=time.perf_counter() - t_begin)
            return res
        use = rec.select(keep) if bad else rec
        data, fixed = remove_spikes(use.data)
        if fixed:
            notes.append("spikes replaced: " + ", ".join(f"{use.channels[j]} ({n} samples)"
                                                         for j, n in fixed.items()))
            use = use.with_data(data, step={"name": "remove_spikes",
                                            "samples": int(sum(fixed.values()))})
        from ..identify import identify

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            modes = identify(use, method, **(identify_options or {}))
        notes += sorted({str(w.message).split(";")[0] for w in caught
                         if not issubclass(w.category, DeprecationWarning)})[:3]
    except Exception as exc:  # every failure becomes the record's row
        res.update(error=f"identification failed: {exc}", notes="; ".join(notes),
                   seconds=time.perf_counter() - t_begin)
        return res
    n = modes.n_modes
    shapes = np.full((len(channels), n), np.nan + 0j)
    rows = [channels.index(c) for c in modes.channels]
    shapes[rows] = modes.shapes

    def per_mode(attr):
        v = getattr(modes, attr, None)
        if v is None:
            return [float("nan")] * n
        return [float(x) for x in np.asarray(v, dtype=float).ravel()[:n]]

    quality = getattr(modes, "quality", None)
    quality = [""] * n if quality is None else [str(x) for x in list(quality)[:n]]
    res.update(frequency_hz=[float(x) for x in modes.frequency_hz],
               damping_ratio=[float(x) for x in modes.damping_ratio],
               frequency_std=per_mode("frequency_std"), damping_std=per_mode("damping_std"),
               quality=quality, shape_re=shapes.real.T.ravel().tolist(),
               shape_im=shapes.imag.T.ravel().tolist(), notes="; ".join(notes),
               seconds=time.perf_counter() - t_begin, worker_rss_mb=_peak_rss_mb(),
               cpu_seconds=cpu_clock() - c_begin)
    return res


def identify_batch(func, paths, *args) -> list:
    """``[func(path, *args) for path in paths]``: several records in one Dask task.

    One task per record costs a scheduler round trip and some CPU in the
    driver, the scheduler and the worker; for records that take a fraction of
    a second that is a good part of the work.  ``func`` must not raise (as
    :func:`identify_record`).
    """
    return [func(p, *args) for p in paths]


def warm_up(method: str = "ssi-cov", identify_options=None) -> float:
    """Import the readers and the identification and load the compiled kernels, once.

    The first record a fresh worker identifies otherwise pays about 2 s of
    imports (pandas for the text readers, scipy, the identification) and
    kernel loading.  Identifies a small seeded noise record (3 channels, 60 s
    at 50 Hz) with ``method`` and ``identify_options``; a failure is ignored
    (the records then report their own errors).

    Returns
    -------
    float
        CPU seconds it took.
    """
    c0 = time.process_time()
    try:
        import pandas  # noqa: F401  (the text readers parse with it)

        from .. import io  # noqa: F401
        from ..core import Record
        from ..identify import identify

        rng = np.random.default_rng(0)
        x = rng.standard_normal((3, 3000))
        x[1] += 0.5 * x[0]
        x[2] += 0.5 * x[1]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            identify(Record(x, 50.0, ["W1", "W2", "W3"]), method, **(identify_options or {}))
    except Exception:  # a warm-up that cannot run leaves the work to the first record
        pass
    return time.process_time() - c0
