"""What every reader shares: from the raw columns of a file to a checked Record.

Each format module turns its file into a :class:`Raw` (columns as found, names,
units as stated in the file, a time vector or a rate) and hands it to
:func:`finish`, which applies the options common to all formats (``fs``,
``channels``, ``units``, ``sensitivity``, ``layout``, ``resample``,
``fill_gaps``, ``t0``), checks everything, converts to SI and builds the Record.
"""

from __future__ import annotations

import datetime as _dt
import math
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._stats import median
from ..core.layout import SensorLayout
from ..core.record import Record
from ..core.units import canonical_unit, normalise_unit, to_si
from ._errors import QualityWarning, ReadError

__all__ = ["Raw", "finish", "COMMON_OPTIONS", "unit_alias", "rows_array"]

#: options every reader accepts (see :func:`oma.io.read`)
COMMON_OPTIONS = ("fs", "channels", "units", "sensitivity", "layout", "resample", "fill_gaps", "t0")

#: relative tolerance on each time step before the time stamps count as non-uniform
TIME_TOLERANCE = 0.01

def unit_alias(unit):
    """A unit spelling found in a file, in the canonical spelling of :mod:`oma.core.units`.

    Unknown spellings come back stripped (the conversion then names them).
    """
    if unit is None:
        return None
    u = str(unit).strip()
    try:
        return canonical_unit(u)
    except ValueError:
        return u


def rows_array(arr) -> np.ndarray:
    """``arr`` as a C-contiguous float64 (n_channels, n_samples) array for :class:`Raw`.

    No copy when it is one already; :func:`finish` then builds the Record on it
    without another copy.
    """
    return np.ascontiguousarray(arr, dtype=np.float64)


@dataclass
class Raw:
    """A file's content before the common checks.

    Attributes
    ----------
    path : str
        The file (for messages).
    columns : list of ndarray
        One 1-D float array per channel, in file order.
    names : list of str
        Channel names, one per column.
    units : list of (str or None)
        Unit of each column as the file states it; None when not stated.
    sensitivities : list
        Sensitivity of each column stated by the file (None when not stated).
    time : ndarray or None
        Time stamps of the samples, s (a time column).
    fs : float or None
        Sampling rate stated by the file, Hz.
    t0 : datetime or float or None
        Start time stated by the file.
    positions, directions : optional
        Sensor positions (n, 3) and directions stated by the file.
    lines : ndarray or None
        File line number (1-based) of each sample, for messages (text files).
    meta : dict
        Anything else worth carrying.
    time_unit_stated : bool
        False when a text time column states no unit (then a rate below 1 Hz is
        refused: the column is likely in ms).
    time_resolution : float or None
        Resolution of the written time stamps, s (a step may deviate by it).
    time_guessed : bool
        The time column was recognised by its values, not by its name.
    """

    path: str
    columns: list
    names: list
    units: list | None = None
    sensitivities: list | None = None
    time: np.ndarray | None = None
    fs: float | None = None
    t0: object = None
    positions: np.ndarray | None = None
    directions: list | None = None
    lines: np.ndarray | None = None
    meta: dict = field(default_factory=dict)
    time_unit_stated: bool = True
    time_resolution: float | None = None
    time_guessed: bool = False


def _where(raw: Raw, i: int) -> str:
    """'sample i (line L)' for messages."""
    if raw.lines is not None and 0 <= i < len(raw.lines):
        return f"sample {i} (line {int(raw.lines[i])})"
    return f"sample {i}"


def _per_channel_option(value, names, option, path):
    """Expand a str/number or {channel: value} option to a list aligned with ``names``."""
    if value is None:
        return [None] * len(names)
    if isinstance(value, dict):
        unknown = [k for k in value if k not in names]
        if unknown:
            raise ReadError(f"{option}= names channels {unknown} that are not in the file; "
                            f"its channels are {list(names)}", path)
        return [value.get(n) for n in names]
    if isinstance(value, (list, tuple)):
        if len(value) != len(names):
            raise ReadError(f"{option}= has {len(value)} entries for {len(names)} channels "
                            f"{list(names)}; give one per channel or a dict {{channel: value}}", path)
        return list(value)
    return [value] * len(names)


def _fill_gaps(x: np.ndarray, name: str, fs: float, fill_gaps: int, raw: Raw) -> np.ndarray:
    bad = ~np.isfinite(x)
    if not bad.any() or bad.all():
        return x  # all-NaN channels go through and are flagged dead
    padded = np.concatenate(([False], bad, [False])).astype(np.int8)
    d = np.diff(padded)
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    lengths = ends - starts
    longest = int(lengths.argmax())
    if lengths[longest] > fill_gaps:
        s, n = int(starts[longest]), int(lengths[longest])
        total = int(bad.sum())
        raise ReadError(
            f"channel {name!r} has a gap of {n} NaN/missing/infinite samples ({n / fs:.6g} s) starting at "
            f"{_where(raw, s)}, t = {s / fs:.6g} s ({total} missing samples in {len(lengths)} "
            f"gap(s) in all); pass fill_gaps={n} (or more) to fill gaps of up to that many samples "
            "by linear interpolation, or cut the record around the gap", raw.path)
    x = x.copy()
    good = np.flatnonzero(~bad)
    idx = np.flatnonzero(bad)
    # linear inside, the nearest value at the ends (np.interp holds the end values)
    x[idx] = np.interp(idx, good, x[good])
    return x


def _check_time(raw: Raw, t: np.ndarray, n: int):
    """Return (fs, uniform, median step) from time stamps; ReadError on bad ones."""
    if t.shape[0] != n:
        raise ReadError(f"the time column has {t.shape[0]} values for {n} samples", raw.path)
    if n < 2:
        return None, True, None
    finite = np.isfinite(t)
    if not finite.all():
        i = int(np.flatnonzero(~finite)[0])
        raise ReadError(f"the time stamp of {_where(raw, i)} is missing or not a number; "
                        "every row needs a time stamp (or drop the time column and pass fs=)",
                        raw.path)
    d = np.diff(t)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        kind = "repeats" if d[bad[0]] == 0 else "decreases"
        raise ReadError(f"time stamps must increase: the time {kind} at {_where(raw, i)} "
                        f"(t = {float(t[i])!r} s after t = {float(t[i - 1])!r} s); sort the rows by time and "
                        "remove duplicates", raw.path)
    step = float(median(d))
    tol = TIME_TOLERANCE * step
    if raw.time_resolution is not None:
        tol = max(tol, 1.01 * float(raw.time_resolution))
    off = np.flatnonzero(np.abs(d - step) > tol)
    if off.size:
        return 1.0 / step, False, (step, int(off[0]) + 1, float(d[off[0]]))
    fs = (n - 1) / float(t[-1] - t[0])
    return fs, True, None


def _as_fs(value, what, path):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ReadError(f"{what} {value!r} is not a number; the sampling rate is in Hz, e.g. fs=256.0",
                        path) from None
    if not math.isfinite(v) or v <= 0:
        raise ReadError(f"{what} {value!r} must be a sampling rate > 0 Hz; pass a valid fs= "
                        "(e.g. fs=256.0)", path)
    return v


def _caller_level() -> int:
    """stacklevel of the first frame outside oma.io (so warnings point at the user's call)."""
    level, frame = 1, sys._getframe(1)
    while frame is not None and frame.f_globals.get("__name__", "").startswith("oma.io"):
        level += 1
        frame = frame.f_back
    return level


def finish(raw: Raw, *, fs=None, channels=None, units=None, sensitivity=None, layout=None,
           resample=False, fill_gaps=0, t0=None, fmt: str = "") -> Record:
    """Check the columns of ``raw``, apply the common options and build the Record."""
    path = raw.path
    names = [str(n) for n in raw.names]
    block = raw.columns if isinstance(raw.columns, np.ndarray) and raw.columns.ndim == 2 \
        and raw.columns.dtype == np.float64 else None  # a reader's own array: no copy
    cols = list(raw.columns)
    if not cols:
        raise ReadError("the file holds no channels (no data columns found)", path)
    if len(names) != len(cols):
        raise ReadError(f"{len(names)} channel names for {len(cols)} data columns", path)
    for i, nm in enumerate(names):
        if not nm.strip():
            raise ReadError(f"column {i + 1} has no channel name; name every channel in the header",
                            path)
    seen: dict[str, int] = {}
    for i, nm in enumerate(names):
        if nm in seen:
            raise ReadError(f"duplicate channel name {nm!r} (columns {seen[nm] + 1} and {i + 1}); "
                            "channel names must be unique: rename one of them in the file", path)
        seen[nm] = i
    lengths = [np.asarray(c).shape[0] for c in cols]
    if len(set(lengths)) > 1:
        parts = ", ".join(f"{n!r}: {k}" for n, k in zip(names, lengths))
        raise ReadError(f"channels of unequal length ({parts} samples); all channels of a record "
                        "must have the same number of samples: cut them to one length, or read "
                        "the channels of each length with channels=[...]", path)
    n = lengths[0]
    if n == 0:
        raise ReadError("the file holds no samples (0 rows of data)", path)
    file_units = list(raw.units) if raw.units is not None else [None] * len(names)
    file_sens = list(raw.sensitivities) if raw.sensitivities is not None else [None] * len(names)
    positions = (np.full((len(names), 3), np.nan) if raw.positions is None
                 else np.array(raw.positions, dtype=float).reshape(len(names), 3))
    directions = list(raw.directions) if raw.directions is not None else ["z"] * len(names)

    # ---------------------------------------------------------- channel choice
    if channels is not None:
        want = [channels] if isinstance(channels, str) else [str(c) for c in channels]
        if len(set(want)) != len(want):
            raise ReadError(f"channels={want!r} names a channel twice", path)
        missing = [c for c in want if c not in seen]
        if missing:
            raise ReadError(f"channels {missing} are not in the file; its channels are {names}",
                            path)
        rows = [seen[c] for c in want]
        block = None
        names = want
        cols = [cols[r] for r in rows]
        file_units = [file_units[r] for r in rows]
        file_sens = [file_sens[r] for r in rows]
        positions = positions[rows]
        directions = [directions[r] for r in rows]

    # ------------------------------------------------------------ sampling rate
    if fill_gaps is None or isinstance(fill_gaps, bool) or not isinstance(fill_gaps, (int, np.integer)) \
            or fill_gaps < 0:
        raise ValueError(f"fill_gaps={fill_gaps!r} must be an integer >= 0 (the longest run of "
                         "NaN samples to fill by interpolation)")
    user_fs = None if fs is None else _as_fs(fs, "fs=", path)
    file_fs = raw.fs
    if file_fs is not None:
        try:
            file_fs = float(file_fs)
        except (TypeError, ValueError):
            file_fs = float("nan")
        if not math.isfinite(file_fs) or file_fs <= 0:
            if user_fs is None:
                raise ReadError(f"the file states a sampling rate fs={raw.fs!r}, which is not > 0 Hz; "
                                "pass the right rate with fs=<Hz>", path)
            file_fs = None
    if block is not None:
        data = np.ascontiguousarray(block)
    else:
        data = np.vstack([np.asarray(c, dtype=np.float64) for c in cols])
    del cols, block
    rec_t0 = raw.t0
    step_info = None
    if raw.time is not None:
        t = np.asarray(raw.time, dtype=np.float64)
        t_fs, uniform, info = _check_time(raw, t, n)
        guessed = (" (the first column was taken as the time column because its first values "
                   "increase uniformly; pass time_column=False if it is a channel)"
                   if raw.time_guessed else "")
        if not uniform:
            step, i, d = info
            if not resample:
                raise ReadError(
                    f"time stamps are not uniform: the step before {_where(raw, i)} is {d:.6g} s, "
                    f"the median step is {step:.6g} s (tolerance {TIME_TOLERANCE:.0%}); pass "
                    f"resample=True to interpolate linearly onto a uniform grid at "
                    f"{1 / step:.6g} Hz (or at fs=<Hz>){guessed}", path)
            step_info = t
        confirmed = any(v is not None and t_fs is not None and math.isclose(t_fs, v, rel_tol=1e-3)
                        for v in (user_fs, file_fs))
        if t_fs is not None and t_fs < 1.0 and not raw.time_unit_stated and not confirmed:
            raise ReadError(
                f"the time column states no unit and its step of {1 / t_fs:.6g} gives a sampling "
                f"rate of {t_fs:.6g} Hz if it is in seconds, below 1 Hz: the times are likely in "
                f"ms (that would be {1e3 * t_fs:.6g} Hz); state the unit in the header (e.g. "
                f"'time [ms]') or pass time_unit='ms' (or time_unit='s' if they are seconds)"
                f"{guessed}", path)
        if t_fs is not None and uniform:
            if user_fs is not None and not math.isclose(t_fs, user_fs, rel_tol=1e-3):
                unit = (" (if the time column is in ms, pass time_unit='ms')"
                        if math.isclose(1e3 * t_fs, user_fs, rel_tol=1e-3) else "")
                raise ReadError(f"the time column gives fs = {t_fs:.9g} Hz but fs={user_fs:g} was "
                                f"passed; drop fs= or fix the time column{unit}", path)
            if file_fs is not None and not math.isclose(t_fs, file_fs, rel_tol=1e-3):
                raise ReadError(f"the time column gives fs = {t_fs:.9g} Hz but the file states "
                                f"fs = {file_fs:g} Hz; fix one of them", path)
            rate = user_fs or file_fs or t_fs
        elif t_fs is not None:
            rate = user_fs or t_fs
        else:  # a single sample
            rate = user_fs or file_fs
        if rec_t0 is None and n and t[0] != 0:
            rec_t0 = float(t[0])
    else:
        if user_fs is not None and file_fs is not None and not math.isclose(user_fs, file_fs,
                                                                            rel_tol=1e-9):
            raise ReadError(f"the file states fs = {file_fs:g} Hz but fs={user_fs:g} was passed; "
                            "drop fs= to use the file's rate", path)
        rate = user_fs or file_fs
    if rate is None:
        if raw.meta.get("index_column"):
            raise ReadError(f"no sampling rate: the first column ({raw.meta['index_column']!r}) "
                            "counts samples (0, 1, 2, ...) and the file states no fs; pass "
                            "fs=<Hz>, e.g. read(path, fs=40.0), or time_unit='ms' if that column "
                            "is the time in ms", path)
        raise ReadError("no sampling rate: the file has no time column and states no fs; pass "
                        "fs=<Hz>, e.g. read(path, fs=40.0)", path)

    # ------------------------------------------------------------ gaps, resample
    for i, nm in enumerate(names):
        data[i] = _fill_gaps(data[i], nm, rate, int(fill_gaps), raw)
    provenance = []
    if step_info is not None:
        t = step_info
        m = int(math.floor((t[-1] - t[0]) * rate + 1e-9)) + 1
        grid = t[0] + np.arange(m) / rate
        data = np.vstack([np.interp(grid, t, x) if np.isfinite(x).any() else np.full(m, np.nan)
                          for x in data])
        provenance.append({"step": "resample", "method": "linear", "fs": rate,
                           "n_samples_in": int(n)})

    # -------------------------------------------------------------------- layout
    if layout is not None and not isinstance(layout, SensorLayout):
        from .layout import read_layout
        layout = read_layout(layout)
    lay_units = [None] * len(names)
    lay_sens = [None] * len(names)
    if layout is not None:
        if not any(layout.get(nm) is not None for nm in names):
            raise ReadError(f"the sensor layout matches no channel of the file: it names "
                            f"{list(layout.names)[:12]}, the file's channels are {names[:12]}; "
                            "rename the sensors of the layout or the columns of the file (or pass "
                            "channels= to pick channels)", path)
        for i, nm in enumerate(names):
            s = layout.get(nm)
            if s is not None:
                lay_units[i], lay_sens[i] = s.units, s.sensitivity

    # --------------------------------------------------------------------- units
    opt_units = _per_channel_option(units, names, "units", path)
    opt_sens = _per_channel_option(sensitivity, names, "sensitivity", path)
    si_units = []
    assumed = []
    for i, nm in enumerate(names):
        fu, lu = unit_alias(file_units[i]), unit_alias(lay_units[i])
        if opt_units[i] is not None:
            u = unit_alias(opt_units[i])
        elif fu is not None:
            if lu is not None and normalise_unit(lu) != normalise_unit(fu):
                raise ReadError(f"channel {nm!r}: the file says its unit is {fu!r} but the sensor "
                                f"layout says {lu!r}; fix one of them or pass units={{{nm!r}: ...}} "
                                "to decide", path)
            u = fu
        elif lu is not None:
            u = lu
        else:
            u = None
        if u is None:
            assumed.append(nm)
            si_units.append("m/s^2")
            continue
        sens = next((s for s in (opt_sens[i], lay_sens[i], file_sens[i]) if s is not None), None)
        try:
            data[i], si = to_si(data[i], u, sens)
        except ValueError as exc:
            raise ReadError(f"channel {nm!r}: {exc}", path) from None
        si_units.append(si)

    # ----------------------------------------------------------------- metadata
    meta = {"file": path, "format": fmt, **raw.meta}
    if assumed:
        meta["assumed_units"] = assumed
    if any(u is not None for u in file_units):
        meta["units_in_file"] = [None if u is None else str(u) for u in file_units]
    if t0 is not None:
        rec_t0 = t0
    if rec_t0 is not None and not isinstance(rec_t0, (_dt.datetime, float, int)):
        raise ReadError(f"t0={rec_t0!r} must be a datetime or a number of seconds", path)
    for i, d in enumerate(directions):
        d = "" if d is None else str(d).strip().lower()
        directions[i] = d.lstrip("+") if d.lstrip("+") in ("x", "y", "z", "") else d
    if layout is not None:  # the layout's known coordinates and directions win
        for i, nm in enumerate(names):
            s = layout.get(nm)
            if s is None:
                continue
            p = np.asarray(s.position, dtype=float)
            known = np.isfinite(p)
            positions[i, known] = p[known]
            if s.direction is not None:
                directions[i] = s.direction
    try:
        rec = Record(data, rate, names, units=si_units, positions=positions,
                     directions=directions, t0=rec_t0, meta=meta, provenance=provenance,
                     copy=False)
    except ValueError as exc:
        raise ReadError(str(exc), path) from None
    level = _caller_level()
    for flag in rec.quality():
        warnings.warn(QualityWarning(f"{Path(path).name}: {flag}"), stacklevel=level)
    return rec
