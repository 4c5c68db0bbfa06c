"""Start times of records and the temperature at each start."""

from __future__ import annotations

import datetime as _dt
import re
from pathlib import Path

import numpy as np

__all__ = ["start_from_name", "record_start", "read_temperature", "match_temperature"]

# 2026-01-10T04-00, 2026-01-10_04-00-30, 2026-01-10 04:00, 20260110T0400, 20260110_040030
_PATTERNS = (
    re.compile(r"(\d{4})-(\d{2})-(\d{2})[T_ ](\d{2})[-:h.]?(\d{2})(?:[-:.]?(\d{2}))?"),
    re.compile(r"(\d{4})(\d{2})(\d{2})[T_](\d{2})(\d{2})(\d{2})?"),
)


def _naive_utc(t: _dt.datetime) -> _dt.datetime:
    """A time zone aware time as naive UTC; a naive time unchanged."""
    if t.tzinfo is not None:
        t = t.astimezone(_dt.timezone.utc).replace(tzinfo=None)
    return t


def start_from_name(name: str) -> _dt.datetime | None:
    """The start time written in a file name, or None.

    Parameters
    ----------
    name : str
        File name such as ``2026-01-10T04-00.csv.gz``, ``2026-01-10_04-00-30.h5``
        or ``20260110T0400.csv``.

    Returns
    -------
    datetime or None
        Naive datetime (as written), None when the name holds no date and time.

    Examples
    --------
    >>> start_from_name("2026-01-10T04-00.csv.gz")
    datetime.datetime(2026, 1, 10, 4, 0)
    """
    stem = Path(str(name)).name
    for pat in _PATTERNS:
        m = pat.search(stem)
        if m:
            y, mo, d, h, mi, s = m.groups()
            try:
                return _dt.datetime(int(y), int(mo), int(d), int(h), int(mi), int(s or 0))
            except ValueError:
                continue
    return None


def record_start(record, path) -> tuple[_dt.datetime | None, str]:
    """Start time of a record and where it came from.

    The record's ``t0`` when it is a date-time (from ISO time stamps or a
    ``t0`` field of the file), else the time in the file name.

    Returns
    -------
    (datetime or None, str)
        Naive start time (aware times converted to UTC) and its source: ``'t0'``,
        ``'file name'`` or ``''`` when neither gives one.
    """
    t0 = getattr(record, "t0", None)
    if isinstance(t0, _dt.datetime):
        return _naive_utc(t0), "t0"
    t = start_from_name(Path(str(path)).name)
    if t is not None:
        return t, "file name"
    return None, ""


def read_temperature(path):
    """Read a temperature file: CSV with columns ``time`` (ISO) and ``temperature_degC``.

    Returns
    -------
    pandas.DataFrame
        Columns ``time`` (naive datetime64, UTC when the file gives zones) and
        ``temperature_degC`` (float), sorted by time, rows without a value dropped.

    Raises
    ------
    ValueError
        Missing file or column, a time that is not ISO, no reading left.
    """
    import pandas as pd

    p = Path(path)
    if not p.is_file():
        raise ValueError(f"temperature file {p} not found; give a CSV with columns time, "
                         "temperature_degC")
    try:
        df = pd.read_csv(p, comment="#")
    except Exception as exc:  # pandas' parser errors have many types
        raise ValueError(f"temperature file {p} could not be read as CSV ({exc})") from exc
    cols = {c.strip(): c for c in df.columns}
    missing = [c for c in ("time", "temperature_degC") if c not in cols]
    if missing:
        raise ValueError(f"temperature file {p} has no column {', '.join(missing)} (columns: "
                         f"{', '.join(map(str, df.columns))}); it needs time (ISO) and "
                         "temperature_degC")
    try:
        t = pd.to_datetime(df[cols["time"]], utc=True, format="ISO8601")
    except (ValueError, TypeError) as exc:
        raise ValueError(f"temperature file {p}: column time is not ISO date-time ({exc}); "
                         "write times as 2026-01-10T04:00:00") from exc
    temp = pd.to_numeric(df[cols["temperature_degC"]], errors="coerce")
    out = pd.DataFrame({"time": t.dt.tz_convert(None), "temperature_degC": temp.astype(float)})
    out = out.dropna().sort_values("time", kind="stable").reset_index(drop=True)
    if out.empty:
        raise ValueError(f"temperature file {p} holds no reading with a time and a number")
    return out


def match_temperature(starts, table, tolerance=None) -> np.ndarray:
    """Temperature at each start: interpolated between readings close enough, else NaN.

    Parameters
    ----------
    starts : sequence of datetime (or NaT/None)
        Record start times.
    table : pandas.DataFrame
        From :func:`read_temperature`.
    tolerance : datetime.timedelta or float, optional
        Largest distance (s, or a timedelta) between a start and a reading used
        for it.  Default: the median spacing of the readings (at least 60 s).
        Between two readings both within the tolerance the value is
        interpolated; with only one within it, that reading; with none, NaN
        (the record is flagged "no temperature", never matched to a far
        reading).

    Returns
    -------
    ndarray of float, degC
    """
    import pandas as pd

    tt = pd.to_datetime(table["time"]).to_numpy("datetime64[ns]").astype(np.int64) / 1e9
    vv = table["temperature_degC"].to_numpy(float)
    if tolerance is None:
        tol = max(60.0, float(np.median(np.diff(tt)))) if tt.size > 1 else 3600.0
    elif isinstance(tolerance, _dt.timedelta):
        tol = tolerance.total_seconds()
    else:
        tol = float(tolerance)
    out = np.full(len(starts), np.nan)
    for i, s in enumerate(starts):
        if s is None or pd.isna(s):
            continue
        x = pd.Timestamp(s).value / 1e9
        j = int(np.searchsorted(tt, x))
        left = j - 1 if j > 0 else None
        right = j if j < tt.size else None
        if right is not None and tt[right] == x:
            out[i] = vv[right]
            continue
        lok = left is not None and x - tt[left] <= tol
        rok = right is not None and tt[right] - x <= tol
        if lok and rok:
            w = (x - tt[left]) / (tt[right] - tt[left])
            out[i] = (1 - w) * vv[left] + w * vv[right]
        elif lok:
            out[i] = vv[left]
        elif rok:
            out[i] = vv[right]
    return out
