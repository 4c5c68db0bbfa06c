"""Delimited text records: CSV / TXT / TSV, plain ASCII matrices, and the same zipped or gzipped.

The record format
-----------------
A header row, ``time`` first (seconds, uniform), then one column per sensor, values
in the sensor's units; lines starting with ``#`` are comments.  :func:`write_csv`
adds comment lines ``# key: <JSON>`` so that the file reads back into an equal
Record::

    # oma-record 1
    # fs: 256.0
    # units: ["m/s^2", "m/s^2"]
    # directions: ["z", "z"]
    # positions: [[2.5, -1.4, 0.0], [null, null, null]]
    # t0: "2024-05-01T10:00:00"
    time,A1,A2
    0.0,0.0012,-0.0031
    ...

What the reader understands
---------------------------
- delimiters comma, semicolon, tab or whitespace (sniffed), decimal comma with
  semicolon or tab delimiters (or ``decimal=','``);
- a header row or none (then channels are ``ch0``, ``ch1``, ... in file order of
  the data columns);
- units in the header, ``A1 [g]`` or ``A1 (m/s^2)``;
- the time column: a first column named ``time``, ``t``, ``time_s``,
  ``timestamp`` ..., or, header or not, a first column whose values increase
  uniformly (a logger's time ramp); ``time_column=`` names it (by name or
  0-based index) and ``time_column=False`` (or ``'none'``) says there is none.  Its unit comes
  from the header (``time [ms]``; s, ms, us, min, h) or ``time_unit=``; without a
  unit it is seconds, and a rate below 1 Hz from a column without a unit is
  refused (it is likely in ms).  ISO date-time strings give ``t0`` and seconds
  from the first row;
- ``#`` comment lines; those at the top of the form ``# fs: 256``, ``# units:
  [...]``, ``# directions: [...]``, ``# positions: [...]``, ``# t0: ...`` are read
  as metadata, and a logger's ``# ... sampled at 1024 Hz`` (``sampling rate``,
  ``sample rate``, ``sampling frequency``, ``scan rate``) gives the rate;
- empty cells and ``NaN`` are gaps (refused unless ``fill_gaps=`` covers them);
- a file cut inside its last row (too few fields, or no final line break and a
  last value shorter than every other of its column) is an error naming the line.

Large files are parsed in blocks of rows straight into float64 arrays, by
numpy's C parser when the file holds numbers only with a decimal point (no
pandas import), else by pandas' C parser: a file takes about twice its float64
size in memory at the peak
(files, archive members and gzip streams larger than the read limit,
``max_bytes=``, are refused while streaming, see :mod:`oma.io._limits`).
"""

from __future__ import annotations

import contextlib
import csv as _csv
import datetime as _dt
import gzip
import io
import json
import math
import re
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._gunzip import declared_size, inflate_whole, take
from .._stats import median
from ._build import Raw, finish
from ._errors import ReadError
from ._limits import CHUNK, human, limit_text, resolve_max_bytes

__all__ = ["read_csv", "read_ascii", "read_zip", "read_gz", "write_csv", "parse_text"]

TIME_NAMES = ("time", "t", "time_s", "times", "timestamp", "time_stamp", "zeit")
_NA = {"", "nan", "-nan", "+nan", "na", "n/a", "null", "none"}
_UNIT_RE = re.compile(r"^(.*?\S)\s*(?:\[([^\[\]]*)\]|\(([^()]*)\))$")
_META_KEYS = ("fs", "units", "directions", "positions", "t0", "sensitivity", "oma-record")


def split_header_name(cell: str) -> tuple[str, str | None]:
    """``'A1 [g]'`` -> ``('A1', 'g')``; ``'A1'`` -> ``('A1', None)``."""
    cell = cell.strip()
    m = _UNIT_RE.match(cell)
    if not m:
        return cell, None
    unit = m.group(2) if m.group(2) is not None else m.group(3)
    return m.group(1).strip(), unit.strip()


def _decode(data: bytes, path) -> str:
    if b"\x00" in data[:65536]:
        raise ReadError("this is not a text file (it contains NUL bytes); pass format= if the "
                        "suffix is misleading", path)
    for enc in ("utf-8-sig", "latin-1"):
        try:
            return data.decode(enc)
        except UnicodeDecodeError:
            continue
    raise ReadError("the file is not UTF-8 or Latin-1 text", path)  # pragma: no cover


def _comment_meta(body: str, lineno: int, path) -> tuple[str, object] | None:
    m = re.match(r"^\s*([A-Za-z][\w-]*)\s*[:=]\s*(.*)$", body)
    if not m:
        return None
    key, val = m.group(1).lower(), m.group(2).strip()
    if key not in _META_KEYS:
        return None
    try:
        return key, json.loads(val)
    except ValueError:
        pass
    if key == "fs":
        num = re.match(r"^([-+0-9.eE]+)\s*(hz)?$", val, re.IGNORECASE)
        if num:
            try:
                return key, float(num.group(1))
            except ValueError:
                pass
        raise ReadError(f"line {lineno}: the comment '# fs: {val}' is not a sampling rate in Hz; "
                        "write e.g. '# fs: 256'", path)
    if key in ("units", "directions"):
        return key, [v.strip() for v in val.split(",")]
    if key == "t0":
        return key, val
    raise ReadError(f"line {lineno}: the comment '# {key}: ...' is not valid JSON; fix or remove it",
                    path)


def _sniff(lines: list[str]) -> str | None:
    """Delimiter of the first lines: tab, semicolon, comma or None (whitespace)."""
    sample = lines[:6]
    for cand in ("\t", ";", ","):
        counts = {ln.count(cand) for ln in sample}
        if len(counts) == 1 and counts.pop() > 0:
            return cand
    for cand in ("\t", ";", ","):  # a short last line in the sample
        if all(ln.count(cand) > 0 for ln in sample):
            return cand
    return None


def _split(line: str, sep: str | None) -> list[str]:
    if sep is None:
        return line.split()
    if '"' in line:
        return next(_csv.reader([line], delimiter=sep))
    return line.split(sep)


def _is_number(s: str) -> bool:
    try:
        float(s.replace(",", "."))
        return True
    except ValueError:
        return s.strip().lower() in _NA - {""}


def _parse_datetime(col, lines, j, name, path):
    import pandas as pd

    ts = pd.to_datetime(pd.Series(col).str.strip(), errors="coerce", format="ISO8601")
    bad = np.flatnonzero(ts.isna().to_numpy())
    if bad.size:
        r = int(bad[0])
        raise ReadError(f"line {int(lines[r])}, column {j + 1} ({name!r}): {col[r]!r} is neither a "
                        "number of seconds nor an ISO date-time; fix that cell", path)
    ns = ts.to_numpy().astype("datetime64[ns]").astype(np.int64)
    t = (ns - ns[0]) / 1e9
    t0 = ts.iloc[0].to_pydatetime()
    return t, t0


def _first_data_line(text: str) -> int:
    for k, line in enumerate(text.splitlines(), start=1):
        if line.strip() and not line.strip().startswith("#"):
            return k
    return 1


def _apply_comment_meta(raw: Raw, kv: dict, path) -> None:
    n = len(raw.names)

    def per_channel(key):
        v = kv[key]
        if isinstance(v, dict):
            return [v.get(nm) for nm in raw.names]
        if isinstance(v, str):
            return [v] * n
        if not isinstance(v, list) or len(v) != n:
            raise ReadError(f"the '# {key}:' comment has {len(v) if isinstance(v, list) else 1} "
                            f"entries for {n} channels; give one per channel", path)
        return v

    if "fs" in kv:
        raw.fs = kv["fs"]
    if "units" in kv:
        cu = per_channel("units")
        raw.units = [u if u is not None else c for u, c in zip(raw.units, cu)]
    if "sensitivity" in kv:
        raw.sensitivities = per_channel("sensitivity")
    if "directions" in kv:
        raw.directions = ["" if d is None else str(d) for d in per_channel("directions")]
    if "positions" in kv:
        pos = per_channel("positions")
        out = np.full((n, 3), np.nan)
        for i, p in enumerate(pos):
            if p is None:
                continue
            if not isinstance(p, list) or len(p) != 3:
                raise ReadError(f"the '# positions:' comment: entry {i + 1} must be [x, y, z] in m",
                                path)
            out[i] = [np.nan if v is None else float(v) for v in p]
        raw.positions = out
    if "t0" in kv:
        v = kv["t0"]
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            raw.t0 = float(v)
        elif isinstance(v, str):
            try:
                raw.t0 = _dt.datetime.fromisoformat(v)
            except ValueError:
                raise ReadError(f"the '# t0:' comment {v!r} is not an ISO date-time", path) from None


_SAMPLED_RE = re.compile(
    r"\b(?:sampled\s+at|sampling\s+(?:rate|frequency)|sample\s+(?:rate|frequency)|scan\s+rate)"
    r"\s*(?:of|is|=|:)?\s*([0-9]+(?:\.[0-9]*)?(?:[eE][-+]?[0-9]+)?)\s*(khz|hz|s/s|sps|samples?\s*/\s*s)?",
    re.IGNORECASE)

#: time units a time column may state, and their factor to s
TIME_UNITS = {"s": 1.0, "sec": 1.0, "secs": 1.0, "second": 1.0, "seconds": 1.0, "ms": 1e-3,
              "msec": 1e-3, "us": 1e-6, "µs": 1e-6, "μs": 1e-6, "min": 60.0, "h": 3600.0}
_NO_UNIT = ("", "-")
#: rows of the head looked at to recognise delimiter, header and time column
HEAD_ROWS = 200


def _comment_rate(body: str) -> float | None:
    """``'Data sampled at 1024 Hz'`` -> 1024.0 (None when the comment states no rate)."""
    m = _SAMPLED_RE.search(body)
    if not m:
        return None
    try:
        v = float(m.group(1))
    except ValueError:
        return None
    if m.group(2) and m.group(2).lower() == "khz":
        v *= 1e3
    return v if v > 0 else None


def _time_factor(unit, name, path) -> tuple[float, bool]:
    """(factor to s, stated) of a time column's unit."""
    if unit is None or str(unit).strip() in _NO_UNIT:
        return 1.0, False
    u = str(unit).strip()
    f = TIME_UNITS.get(u, TIME_UNITS.get(u.lower()))
    if f is None:
        raise ReadError(f"time column {name!r}: unit {unit!r} is not understood; use one of "
                        f"{', '.join(k for k in TIME_UNITS if k.isascii())} (in the header, "
                        "e.g. 'time [ms]', or time_unit='ms')", path)
    return f, True


class _Fallback(Exception):
    """The fast path met something irregular: parse line by line for a precise message."""


@dataclass
class _Spec:
    sep: str | None
    header: bool
    nfields: int            # fields per row as written (a trailing delimiter counts)
    ncol: int               # columns
    decimal: str
    names: list             # one per column
    units: list
    tcol: int | None
    time_factor: float = 1.0
    time_stated: bool = False
    time_guessed: bool = False
    index_column: bool = False  # the first column counts samples: dropped
    datetime: bool = False
    resolution: float | None = None
    meta_kv: dict = field(default_factory=dict)


def _float_cell(c: str, decimal: str) -> float | None:
    c = c.strip().strip('"')
    if decimal != ".":
        c = c.replace(decimal, ".")
    try:
        return float(c)
    except ValueError:
        return None


def _ramp(cells: list[str], decimal: str):
    """(step, resolution, integer) when the cells increase uniformly, else None."""
    if len(cells) < 5:
        return None
    vals = [_float_cell(c, decimal) for c in cells]
    if any(v is None or not math.isfinite(v) for v in vals):
        return None
    v = np.asarray(vals)
    d = np.diff(v)
    if not (d > 0).all():
        return None
    digits = 0
    for c in cells:
        c = c.strip().replace(decimal, ".")
        if "e" in c.lower():
            digits = None
            break
        if "." in c:
            digits = max(digits, len(c.split(".", 1)[1]))
    res = None if digits is None else 10.0 ** -digits
    step = float(median(d))
    tol = max(0.01 * step, 1.01 * res) if res is not None else 0.01 * step
    if np.abs(d - step).max() > tol:
        return None
    integer = bool(np.all(v == np.round(v))) and step == 1.0
    return float(v[-1] - v[0]) / (v.size - 1), res, integer


def _analyse(rows: list[str], lines: list[int], meta_kv: dict, path, *, delimiter=None,
             header=None, time_column=None, time_unit=None, decimal=None, fs_hint=None):
    """Delimiter, header, columns and time column from the first rows of a file.

    Returns ``(spec, first_data_row)``: ``rows[first_data_row:]`` are data rows.
    """
    if not rows:
        raise ReadError("the file is empty (no data rows, only blank or comment lines)", path)
    sep = delimiter if delimiter is not None else _sniff(rows)
    if sep is not None and sep.isspace() and sep != "\t":
        sep = None
    first = [c.strip() for c in _split(rows[0], sep)]
    if header is None:
        header = not all(_is_number(c) for c in first if c != "")
    k0 = 1 if header else 0
    data_rows = rows[k0:k0 + HEAD_ROWS]
    if header and not data_rows:
        raise ReadError(f"the file has a header (line {lines[0]}) but no data rows", path)
    head = first if header else None
    nfields = len(first)
    ncol = nfields
    probe = data_rows[:5] if data_rows else rows[:5]
    if sep is not None and probe and all(r.rstrip().endswith(sep) for r in probe):
        if head is not None and head and head[-1] == "":
            ncol = nfields - 1   # a trailing delimiter on every line, the header too
        elif head is not None and len(_split(probe[0], sep)) == nfields + 1:
            nfields += 1         # ... on every data line only
        elif head is None:
            ncol = nfields - 1
    if decimal is None:
        decimal = "."
        if sep in (";", "\t", None):
            text = " ".join(probe)
            if "," in text and "." not in text:
                decimal = ","
    if head is None:
        names = [f"ch{j}" for j in range(ncol)]
        units = [None] * ncol
    else:
        names, units = [], []
        for cell in head[:ncol]:
            nm, u = split_header_name(cell.strip().strip('"').strip("'"))
            names.append(nm)
            units.append(u)
    seen: dict = {}
    for j, nm in enumerate(names):
        if nm in seen:
            raise ReadError(f"duplicate channel name {nm!r} (columns {seen[nm] + 1} and {j + 1}); "
                            "channel names must be unique: rename one of them in the header", path)
        seen[nm] = j
    rate = meta_kv.get("fs") if isinstance(meta_kv.get("fs"), (int, float)) else None
    rate = rate if rate is not None else meta_kv.get("_sampled_at")
    rate = fs_hint if fs_hint is not None else rate
    spec = _Spec(sep=sep, header=bool(header), nfields=nfields, ncol=ncol, decimal=decimal,
                 names=names, units=units, tcol=None, meta_kv=meta_kv)
    firsts = [(_split(r, sep) or [""])[0] for r in data_rows]
    if time_column is None:
        if head is not None and names and names[0].strip().lower() in TIME_NAMES:
            spec.tcol = 0
        elif ncol >= 2:
            r = _ramp(firsts, decimal)
            if r is not None:
                step, res, integer = r
                if integer and time_unit is None:
                    spec.index_column = True
                    spec.tcol = 0
                else:
                    f, stated = _time_factor(time_unit if time_unit is not None else units[0],
                                             names[0], path)
                    if rate is None or math.isclose(1.0 / (step * f), float(rate), rel_tol=0.02):
                        spec.tcol, spec.time_guessed = 0, True
                        spec.resolution = res
    elif isinstance(time_column, str) and time_column not in names and \
            time_column.strip().lower() in ("none", "false", "no"):
        pass  # the command line's '--time-column none': no time column
    elif time_column is not False:
        tc = time_column
        if isinstance(tc, str) and tc not in names and tc.strip().lstrip("-").isdigit():
            tc = int(tc)
        if isinstance(tc, (int, np.integer)) and not isinstance(tc, bool):
            if not 0 <= int(tc) < ncol:
                raise ReadError(f"time_column={tc} is not a column index: the file has {ncol} "
                                f"columns {names} (0-based, 0 to {ncol - 1})", path)
            spec.tcol = int(tc)
        elif tc in names:
            spec.tcol = names.index(tc)
        else:
            raise ReadError(f"time_column={time_column!r} is not a column; columns are {names} "
                            f"(or give a 0-based index, e.g. time_column=0)", path)
    if spec.tcol is not None and not spec.index_column:
        j = spec.tcol
        spec.time_factor, spec.time_stated = _time_factor(
            time_unit if time_unit is not None else units[j], names[j], path)
        cells = [(_split(r, sep) + [""] * ncol)[j] for r in data_rows[:5]]
        spec.datetime = bool(cells) and any(_float_cell(c, decimal) is None and
                                            c.strip().lower() not in _NA for c in cells)
        if spec.resolution is None and not spec.datetime:
            r = _ramp([(_split(x, sep) + [""] * ncol)[j] for x in data_rows], decimal)
            spec.resolution = None if r is None else r[1]
        if spec.resolution is not None:
            spec.resolution *= spec.time_factor
    return spec, k0


def _make_raw(spec: _Spec, path, columns, time, t0, lines) -> Raw:
    names, units = list(spec.names), list(spec.units)
    meta = {}
    if spec.tcol is not None:
        tname = names[spec.tcol]
        del names[spec.tcol], units[spec.tcol]
        if spec.index_column:
            meta["index_column"] = tname
            time = None
        elif spec.time_guessed:
            what = repr(tname) if spec.header else f"column {spec.tcol + 1}"
            meta["time_column"] = f"{what} (recognised by its uniformly increasing values)"
    if not spec.header:
        names = [f"ch{j}" for j in range(len(columns))]
    if not spec.header:
        meta["header"] = False
    raw = Raw(path=str(path), columns=columns, names=names, units=units, time=time, t0=t0,
              lines=lines, meta=meta)
    raw.time_unit_stated = spec.time_stated or spec.datetime
    raw.time_resolution = spec.resolution
    raw.time_guessed = spec.time_guessed
    _apply_comment_meta(raw, spec.meta_kv, path)
    if raw.fs is None and spec.meta_kv.get("_sampled_at") is not None:
        raw.fs = spec.meta_kv["_sampled_at"]
    return raw


def _scan_comment(s: str, k: int, meta_kv: dict, path) -> None:
    body = s.lstrip("#")
    kv = _comment_meta(body, k, path)
    if kv is not None:
        meta_kv[kv[0]] = kv[1]
        return
    rate = _comment_rate(body)
    if rate is not None and "_sampled_at" not in meta_kv:
        meta_kv["_sampled_at"] = rate


def _check_last_field(last_line: str, previous: list[str], spec: _Spec, lineno: int, path) -> None:
    """A file without a final line break whose last value is shorter than all others: cut."""
    cells = _split(last_line, spec.sep)
    if len(cells) < spec.ncol:
        return  # the field count check names it
    j = spec.ncol - 1
    last = cells[j].strip()
    lengths = [len(_split(r, spec.sep)[j].strip()) for r in previous
               if len(_split(r, spec.sep)) > j]
    if lengths and len(last) < min(lengths):
        raise ReadError(f"line {lineno}: the file ends inside its last value {last!r} (no final "
                        f"line break, and every other value of that column has {min(lengths)} or "
                        "more characters); the file looks truncated: remove or complete the last "
                        "line", path)


def parse_text(text: str, path, *, delimiter=None, header=None, time_column=None, time_unit=None,
               decimal=None, fs_hint=None) -> Raw:
    """Parse delimited text line by line into a :class:`Raw` (see the module docstring).

    The reference path: every check names its line.  Large regular files go
    through the chunked fast path of :func:`read_csv`, which falls back to this
    one for a precise message.
    """
    import pandas as pd

    meta_kv: dict = {}
    rows: list[str] = []
    linenos: list[int] = []
    for k, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            if not rows or len(rows) < 2:
                _scan_comment(s, k, meta_kv, path)
            continue
        rows.append(line.rstrip("\r\n"))
        linenos.append(k)
    spec, k0 = _analyse(rows, linenos, meta_kv, path, delimiter=delimiter, header=header,
                        time_column=time_column, time_unit=time_unit, decimal=decimal,
                        fs_hint=fs_hint)
    sep, ncol = spec.sep, spec.ncol
    rows, linenos = rows[k0:], linenos[k0:]
    lines = np.asarray(linenos)

    # count fields per row: short rows mean a truncated file
    counts = np.fromiter((len(_split(r, sep)) for r in rows), dtype=np.int64, count=len(rows))
    if sep is not None and counts.size and np.all(counts == ncol + 1) and \
            all(r.rstrip().endswith(sep) for r in rows[:5]):
        counts = counts - 1
        rows = [r.rstrip()[:-1] for r in rows]
    wrong = np.flatnonzero(counts != ncol)
    if wrong.size:
        r = int(wrong[0])
        what = "header" if spec.header else "first row"
        hint = ("the file looks truncated: remove or complete the last line"
                if r == len(rows) - 1 and counts[r] < ncol else
                "every row needs one value per column (empty cells are allowed)")
        raise ReadError(f"line {int(lines[r])} has {int(counts[r])} fields where the {what} has "
                        f"{ncol}; {hint}", path)
    if text and text[-1] not in "\r\n" and rows:
        _check_last_field(rows[-1], rows[-101:-1], spec, int(lines[-1]), path)
    decimal = spec.decimal
    names = spec.names
    tcol = spec.tcol

    body = "\n".join(rows)
    opts = dict(sep=r"\s+" if sep is None else sep, header=None, skipinitialspace=True,
                engine="c" if sep is None or len(sep) == 1 else "python")
    frame = pd.read_csv(io.StringIO(body), dtype=str, keep_default_na=False, **opts) \
        if rows else None
    if frame is None or frame.shape != (len(rows), ncol):
        got = 0 if frame is None else frame.shape[1]
        raise ReadError(f"the rows do not split into {ncol} columns (got {got}); check the "
                        "delimiter and quotes (delimiter=',' or ';' or '\\t')", path)
    columns, time, t0 = [], None, None
    for j in range(ncol):
        col = frame[j]
        s = col.str.strip().str.strip('"')
        if decimal != ".":
            s = s.str.replace(decimal, ".", regex=False)
        vals = pd.to_numeric(s, errors="coerce").to_numpy(dtype=np.float64)
        nan = np.isnan(vals)
        if nan.any():
            bad = nan & ~s.str.lower().isin(_NA).to_numpy()
            if bad.any():
                if j == tcol and not spec.index_column:
                    time, t0 = _parse_datetime(col.to_numpy(), lines, j, names[j], path)
                    continue
                r = int(np.flatnonzero(bad)[0])
                low = {n.lower() for n in names}
                hint = ("; this looks like a sensor layout (columns name, x, y, z, ...), not a "
                        "record: pass it as layout= (oma info --layout)"
                        if "name" in low and low & {"x", "y", "z"} else "")
                raise ReadError(f"line {int(lines[r])}, column {j + 1} ({names[j]!r}): "
                                f"{col.iloc[r]!r} is not a number; fix or remove that cell (empty "
                                f"cells and NaN are read as gaps){hint}", path)
        if j == tcol:
            time = vals * spec.time_factor
            continue
        columns.append(vals)
    return _make_raw(spec, path, columns, time, t0, lines)


# ------------------------------------------------------------------- streaming

class _Limited(io.RawIOBase):
    """A binary stream that refuses to give more than ``limit`` bytes and counts lines."""

    def __init__(self, fh, limit: int, path, what: str, prefix: bytes = b""):
        self.fh, self.limit, self.path, self.what = fh, limit, path, what
        self.n = 0
        self.newlines = 0
        self.tail = b""
        self.ended = False
        self._prefix = prefix

    def readable(self):
        return True

    def readinto(self, b):
        want = len(b)
        if self._prefix:
            data, self._prefix = self._prefix[:want], self._prefix[want:]
            b[:len(data)] = data
            return len(data)
        try:
            data = self.fh.read(want)
        except (EOFError, zlib.error, zipfile.BadZipFile, gzip.BadGzipFile) as exc:
            raise ReadError(f"{self.what} is not complete, it cannot be inflated to its end "
                            f"({type(exc).__name__}: {exc}); the file may be truncated",
                            self.path) from None
        k = len(data)
        if not k:
            self.ended = True
            return 0
        self.n += k
        if self.n > self.limit:
            raise ReadError(f"{self.what} inflates to more than the read limit (a decompression "
                            f"bomb, or a record larger than expected): {limit_text(self.limit)}",
                            self.path)
        self.newlines += data.count(b"\n")
        self.tail = (self.tail + data)[-65536:] if k < 65536 else data[-65536:]
        b[:k] = data
        return k

    def close(self):
        try:
            if not self.closed:
                self.fh.close()
        finally:
            super().close()

    def unread(self, data: bytes) -> None:
        """Put ``data`` back in front (it was read already and is counted)."""
        self._prefix = data + self._prefix


class _Source:
    """How to (re)open the bytes of a text record: a file, bytes, or an archive stream."""

    def __init__(self, opener, path, limit: int, what: str = "the file", size=None,
                 tail=None):
        self.opener, self.path, self.limit, self.what = opener, path, limit, what
        self._size, self._tail = size, tail

    def size(self) -> int | None:
        """Bytes of the text when known (a file, a zip member), for sizing the arrays."""
        return self._size() if callable(self._size) else self._size

    def tail(self) -> bytes | None:
        """The last few KiB of the text when cheap to get (a file), else None."""
        return self._tail() if callable(self._tail) else None

    def open(self) -> _Limited:
        return _Limited(self.opener(), self.limit, self.path, self.what)

    def read_all(self) -> bytes:
        with contextlib.closing(self.open()) as fh:
            out = bytearray()
            while True:
                chunk = fh.read(CHUNK)
                if not chunk:
                    return bytes(out)
                out += chunk


def _read_head(fh: _Limited, path):
    """(head bytes up to a line break, encoding) of the first rows, at most a few MiB."""
    buf = bytearray()
    while True:
        chunk = fh.read(1 << 16)
        if chunk:
            buf += chunk
        if not chunk or buf.count(b"\n") > HEAD_ROWS + 60 or len(buf) > (4 << 20):
            break
    if not chunk:
        cut = len(buf)
    else:
        cut = buf.rfind(b"\n") + 1 or len(buf)
    head = bytes(buf[:cut])
    fh.unread(bytes(buf[cut:]))
    if b"\x00" in head[:65536]:
        raise ReadError("this is not a text file (it contains NUL bytes); pass format= if the "
                        "suffix is misleading", path)
    try:
        head.decode("utf-8-sig")
        return head, "utf-8"
    except UnicodeDecodeError:
        return head, "latin-1"


class _Columns:
    """Channels filled chunk by chunk into one flat float64 buffer, channel after channel.

    Sized from an estimate of the number of rows (grown by 25 % when it is short),
    then compacted in place: the record's array is a view of the buffer, never a
    second copy of the data.  Without an estimate (a stream of unknown size) the
    chunks are kept and joined at the end (about twice the data at the peak).
    """

    def __init__(self, n_channels: int, rows_hint: int | None, with_time: bool):
        self.m = n_channels
        self.n = 0
        self.chunks = None
        if rows_hint is None:  # size unknown (a stream): keep the chunks, join them at the end
            self.chunks, self.tchunks = [], []
            self.cap, self.buf, self.time = 0, None, None
            self.with_time = with_time
            return
        self.cap = max(int(rows_hint), 1 << 16)
        self.buf = np.empty(self.m * self.cap)
        self.time = np.empty(self.cap) if with_time else None

    def _grow(self, need: int) -> None:
        cap = max(int(self.cap * 1.25), need)
        buf = np.empty(self.m * cap)
        for i in range(self.m):
            buf[i * cap:i * cap + self.n] = self.buf[i * self.cap:i * self.cap + self.n]
        self.buf = buf
        if self.time is not None:
            t = np.empty(cap)
            t[:self.n] = self.time[:self.n]
            self.time = t
        self.cap = cap

    def add(self, block: np.ndarray, t: np.ndarray | None) -> None:
        k = block.shape[0]
        if self.chunks is not None:
            self.chunks.append(np.ascontiguousarray(block.T))
            if t is not None:
                self.tchunks.append(np.asarray(t, dtype=np.float64))
            self.n += k
            return
        if self.n + k > self.cap:
            self._grow(self.n + k)
        a = self.n
        for i in range(self.m):
            self.buf[i * self.cap + a:i * self.cap + a + k] = block[:, i]
        if t is not None:
            self.time[a:a + k] = t
        self.n += k

    def result(self):
        n = self.n
        if self.chunks is not None:
            data = np.empty((self.m, n))
            a = 0
            while self.chunks:
                c = self.chunks.pop(0)
                data[:, a:a + c.shape[1]] = c
                a += c.shape[1]
                del c
            time = None
            if self.with_time:
                time = np.concatenate(self.tchunks) if self.tchunks else np.zeros(0)
                self.tchunks = []
            return data, time
        for i in range(1, self.m):  # compact: channel i moves from i*cap to i*n
            np.copyto(self.buf[i * n:(i + 1) * n], self.buf[i * self.cap:i * self.cap + n])
        data = self.buf[:self.m * n].reshape(self.m, n)
        time = None if self.time is None else self.time[:n]
        return data, time


def _rows_hint(src: "_Source", head_rows: list[str], head_bytes: int) -> int | None:
    """Rows the source holds, estimated from its size and the lengths of its first rows."""
    size = src.size()
    if not size or not head_rows:
        return None
    per_row = sum(len(r) + 1 for r in head_rows) / len(head_rows)
    tail = src.tail()
    if tail:
        lines = [ln for ln in tail.split(b"\n")[1:] if ln.strip()]
        if lines:
            per_row = 0.5 * (per_row + sum(len(ln) + 1 for ln in lines) / len(lines))
    return int(max(0, size - head_bytes) / max(per_row, 1.0) * 1.02) + 64


def _head_spec(fh: _Limited, path, opts: dict, fs_hint):
    """Read the first rows of ``fh``, analyse them, put back what is data.

    Returns ``(spec, enc, rows, linenos, k0, header_end)``.
    """
    head, enc = _read_head(fh, path)
    meta_kv: dict = {}
    rows, linenos = [], []
    offset, header_end = 0, 0
    parts = head.split(b"\n")
    if parts and parts[-1] == b"":
        parts.pop()
    for k, bl in enumerate(parts, start=1):
        offset += len(bl) + 1
        s = bl.decode(enc, "replace").strip()
        if s and not s.startswith("#"):
            rows.append(bl.decode(enc, "replace").rstrip("\r\n"))
            linenos.append(k)
            if len(rows) == 1:
                header_end = offset
        elif s.startswith("#") and len(rows) < 2:
            _scan_comment(s, k, meta_kv, path)
    if rows:
        rows[0] = rows[0].lstrip("\ufeff")
    spec, k0 = _analyse(rows, linenos, meta_kv, path, fs_hint=fs_hint, **opts)
    if spec.sep is not None and len(spec.sep) != 1:
        raise _Fallback
    fh.unread(head[header_end:] if k0 == 1 else head)
    return spec, enc, rows, linenos, k0, header_end, head


def _finish_fast(src, fh, path, spec, enc, store, linenos, k0, t0):
    """The checks after the last row (a cut last line), then the Raw."""
    if store.n == 0:
        raise _Fallback
    tail = fh.tail
    lineno = fh.newlines + (0 if tail.endswith(b"\n") else 1)
    if tail and tail[-1:] not in (b"\n", b"\r"):
        lines_tail = tail.decode(enc, "replace").splitlines()
        good = [ln for ln in lines_tail[1:-1] if ln.strip() and not ln.lstrip().startswith("#")]
        if good:
            _check_last_field(lines_tail[-1].rstrip("\r\n"), good[-100:], spec, lineno, path)
    n = store.n
    data, time = store.result()
    lines = None
    if k0 < len(linenos) and lineno - linenos[k0] + 1 == n:  # no comment or blank line inside
        lines = _LineMap(linenos[k0], n)
    return _make_raw(spec, path, data, time, t0, lines)


#: bytes of text parsed by numpy at a time (cut at a line break)
_NUMPY_BLOCK = 1 << 20
_DATA_LINE = re.compile(rb"^[ \t]*[^#\s]", re.M)


def _parse_numpy(src: _Source, path, opts: dict, fs_hint=None) -> Raw:
    """numpy's C parser (:func:`numpy.loadtxt`) block by block straight into float64 arrays.

    For the common file: numbers only (no date-time column), decimal point, one
    field per column.  Anything else, or any irregular cell, raises _Fallback
    (then pandas' parser, then the line-by-line reference path).  numpy is
    already loaded, pandas takes a third of a second to import.
    """
    fh = src.open()
    reading = False
    try:
        spec, enc, rows, linenos, k0, header_end, head = _head_spec(fh, path, opts, fs_hint)
        if (spec.decimal != "." or spec.nfields != spec.ncol or k0 > 1
                or (spec.tcol is not None and spec.datetime)
                or (k0 == 0 and head.startswith(b"\xef\xbb\xbf"))):
            raise _Fallback
        data_cols = [j for j in range(spec.ncol) if j != spec.tcol]
        store = _Columns(len(data_cols), _rows_hint(src, rows[k0:], header_end),
                         spec.tcol is not None)
        kw = {"delimiter": spec.sep, "comments": "#", "ndmin": 2, "dtype": np.float64,
              "encoding": "latin1"}
        if spec.sep is not None:
            kw["quotechar"] = '"'
        rest = b""
        while True:
            reading = True
            chunk = fh.read(_NUMPY_BLOCK)
            reading = False
            if chunk:
                buf = rest + chunk
                cut = buf.rfind(b"\n") + 1
                if cut == 0:
                    rest = buf
                    continue
                text, rest = buf[:cut], buf[cut:]
            else:
                text, rest = rest, b""
            if _DATA_LINE.search(text):
                # bytes read as latin-1 (6 % faster than numpy's default decoding): a cell
                # that is not ASCII is not a number either (-> _Fallback);
                # a block without comments or quotes is parsed without looking for them
                kb = dict(kw)
                if b"#" not in text:
                    kb["comments"] = None
                if b'"' not in text:
                    kb.pop("quotechar", None)
                arr = np.loadtxt(io.BytesIO(text), **kb)
                if arr.shape[1] != spec.ncol or np.isnan(arr).any():
                    raise _Fallback
                tv = None
                if spec.tcol is not None:
                    tv = arr[:, spec.tcol] * spec.time_factor
                    block = arr[:, data_cols]
                else:
                    block = arr
                store.add(block, tv)
                del arr, block, tv
            if not chunk:
                break
        return _finish_fast(src, fh, path, spec, enc, store, linenos, k0, None)
    except ReadError:
        if reading:   # the read limit, a truncated archive: the same for every parser
            raise
        raise _Fallback from None
    except (ValueError, TypeError, OverflowError, UnicodeDecodeError, IndexError):
        raise _Fallback from None
    finally:
        fh.close()


def _parse_fast(src: _Source, path, *, delimiter=None, header=None, time_column=None,
                time_unit=None, decimal=None, fs_hint=None) -> Raw:
    """Chunked pandas C parser straight into float64 arrays; _Fallback on anything irregular."""
    import pandas as pd

    opts = {"delimiter": delimiter, "header": header, "time_column": time_column,
            "time_unit": time_unit, "decimal": decimal}
    fh = src.open()
    store = None
    try:
        spec, enc, rows, linenos, k0, header_end, _ = _head_spec(fh, path, opts, fs_hint)
        cols = [f"c{j}" for j in range(spec.nfields)]
        use = cols[:spec.ncol]
        dt_col = cols[spec.tcol] if spec.tcol is not None and spec.datetime else None
        dtype = {c: (str if c == dt_col else np.float64) for c in use}
        na = sorted(_NA | {t.upper() for t in _NA} | {"NaN"})
        reader = pd.read_csv(io.BufferedReader(fh, buffer_size=1 << 20), sep=spec.sep or r"\s+",
                             header=None, names=cols, usecols=use, dtype=dtype, comment="#",
                             skip_blank_lines=True, decimal=spec.decimal, keep_default_na=False,
                             na_values=na, skipinitialspace=True, engine="c", chunksize=1 << 17,
                             encoding="utf-8-sig" if enc == "utf-8" else enc, quotechar='"')
        t0 = None
        ns0 = None
        data_cols = [c for j, c in enumerate(use) if j != spec.tcol]
        store = _Columns(len(data_cols), _rows_hint(src, rows[k0:], header_end),
                         spec.tcol is not None)
        with reader:
            for frame in reader:
                if frame.shape[1] != spec.ncol:
                    raise _Fallback
                block = frame[data_cols].to_numpy(dtype=np.float64)
                if np.isnan(block).any():
                    raise _Fallback
                tv = None
                if spec.tcol is not None:
                    tc = frame[use[spec.tcol]]
                    if dt_col is not None:
                        ts = pd.to_datetime(tc.str.strip(), errors="coerce", format="ISO8601")
                        if ts.isna().any():
                            raise _Fallback
                        ns = ts.to_numpy().astype("datetime64[ns]").astype(np.int64)
                        if ns0 is None:
                            ns0, t0 = int(ns[0]), ts.iloc[0].to_pydatetime()
                        tv = (ns - ns0) / 1e9
                    else:
                        tv = tc.to_numpy(dtype=np.float64)
                        if np.isnan(tv).any():
                            raise _Fallback
                        tv = tv * spec.time_factor
                store.add(block, tv)
                del frame, block, tv
        return _finish_fast(src, fh, path, spec, enc, store, linenos, k0, t0)
    except (pd.errors.ParserError, ValueError, TypeError, OverflowError, UnicodeDecodeError,
            IndexError):
        raise _Fallback from None
    except ReadError:
        raise
    finally:
        fh.close()


class _LineMap:
    """File line of each sample when the data rows are contiguous (no array of n ints)."""

    def __init__(self, first: int, n: int):
        self.first, self.n = first, n

    def __len__(self):
        return self.n

    def __getitem__(self, i):
        return self.first + int(i)


def _parse_source(src: _Source, path, opts: dict, fs_hint=None) -> Raw:
    try:
        return _parse_numpy(src, path, opts, fs_hint=fs_hint)
    except _Fallback:
        pass
    try:
        return _parse_fast(src, path, fs_hint=fs_hint, **opts)
    except _Fallback:
        pass
    return parse_text(_decode(src.read_all(), path), path, fs_hint=fs_hint, **opts)


def _file_tail(path, n=16384) -> bytes:
    with open(path, "rb") as fh:
        fh.seek(0, 2)
        end = fh.tell()
        fh.seek(max(0, end - n))
        return fh.read()


def _file_source(path, limit) -> _Source:
    return _Source(lambda: open(path, "rb"), path, limit, "the file",
                   size=lambda: Path(path).stat().st_size, tail=lambda: _file_tail(path))


def _bytes_source(data: bytes, path, limit) -> _Source:
    return _Source(lambda: io.BytesIO(data), path, limit, "the data", size=len(data),
                   tail=lambda: data[-16384:])


_TEXT_OPTIONS = ("delimiter", "header", "time_column", "time_unit", "decimal")


def _text_opts(kw: dict) -> dict:
    return {k: kw.pop(k) for k in _TEXT_OPTIONS if k in kw}


def _name_headerless(raw: Raw, options: dict) -> None:
    """A file without a header: ``channels=[...]`` with one new name per data column names them."""
    want = options.get("channels")
    if raw.meta.get("header", True) or want is None or isinstance(want, str):
        return
    want = [str(c) for c in want]
    if len(want) == len(raw.names) and not set(want) <= set(raw.names):
        raw.names = want
        raw.meta["names_from"] = "channels="
        options.pop("channels")


def _read_text_raw(path, data, source, max_bytes, options):
    """The parsed table of a text record (bytes, a file or a source), channels named."""
    limit = resolve_max_bytes(max_bytes)
    opts = _text_opts(options)
    if source is None:
        source = _bytes_source(data, path, limit) if data is not None else _file_source(path, limit)
    raw = _parse_source(source, path, opts, fs_hint=options.get("fs"))
    _name_headerless(raw, options)
    return raw


def read_csv(path, data: bytes | None = None, *, source: _Source | None = None, max_bytes=None,
             **options):
    """Read a delimited text record (see the module docstring for what is understood).

    A file without a header row names its channels ``ch0``, ``ch1``, ...; pass
    ``channels=[...]`` with one name per data column to name them instead.
    """
    raw = _read_text_raw(path, data, source, max_bytes, options)
    return finish(raw, fmt="csv", **options)


def read_ascii(path, data: bytes | None = None, *, source: _Source | None = None, max_bytes=None,
               **options):
    """Read a plain ASCII matrix: one column per channel, no header needed, ``fs`` required.

    Heritage Court Tower setups, for example: ``read("dherita1.asc", fs=40.0)``.
    """
    raw = _read_text_raw(path, data, source, max_bytes, options)
    if raw.time is None and raw.fs is None and options.get("fs") is None:
        raise ReadError("a plain ASCII matrix does not store its sampling rate; pass fs=<Hz>, "
                        "e.g. read(path, fs=40.0)", path)
    return finish(raw, fmt="ascii", **options)


def _inner_reader(name: str):
    suffixes = [s.lower() for s in Path(name).suffixes]
    for s in reversed(suffixes):
        if s in (".asc", ".dat"):
            return read_ascii
        if s in (".csv", ".txt", ".tsv"):
            return read_csv
        if s in (".mat", ".h5", ".hdf5", ".tdms", ".uff", ".unv"):
            return None
    return read_csv


class _Member(io.RawIOBase):
    """A zip member's stream that closes its archive too."""

    def __init__(self, zf, info):
        self.zf, self.fh = zf, zf.open(info)

    def readable(self):
        return True

    def read(self, n=-1):
        return self.fh.read(n)

    def readinto(self, b):  # pragma: no cover - _Limited calls read()
        data = self.fh.read(len(b))
        b[:len(data)] = data
        return len(data)

    def close(self):
        try:
            self.fh.close()
            self.zf.close()
        finally:
            super().close()


class _GzipOf(gzip.GzipFile):
    """A gzip stream over another stream, closing that one too."""

    def __init__(self, inner):
        self._inner = inner
        super().__init__(fileobj=inner, mode="rb")

    def close(self):
        try:
            super().close()
        finally:
            self._inner.close()


def _open_zip(opener, path):
    """``opener()`` gives a path (the archive owns the file) or a seekable in-memory stream."""
    try:
        return zipfile.ZipFile(opener())
    except (zipfile.BadZipFile, zlib.error, OSError, ValueError, EOFError) as exc:
        raise ReadError(f"this is not a readable zip archive ({exc}); the file may be truncated",
                        path) from None


def _zip_infos(zf, path):
    infos = [i for i in zf.infolist() if not i.is_dir() and not i.filename.startswith("__MACOSX")]
    if not infos:
        raise ReadError("the zip archive holds no file", path)
    return infos


def _peek(src: _Source) -> bytes:
    with contextlib.closing(src.open()) as fh:
        return fh.read(4)


def _unpack(src: _Source, name: str, path, member, depth: int, options, limit: int):
    magic = _peek(src)
    if magic[:4] == b"PK\x03\x04" and depth < 3:
        data = src.read_all()
        return _read_zip_source(lambda: io.BytesIO(data), path, member, depth + 1, options, limit)
    if magic[:2] == b"\x1f\x8b" and depth < 3:
        inner = _Source(lambda: _GzipOf(src.opener()), path, limit,
                        f"the gzip stream {name!r}")
        return _unpack(inner, name.removesuffix(".gz"), path, member, depth + 1, options, limit)
    reader = _inner_reader(name)
    if reader is None:
        raise ReadError(f"the archive member {name!r} is not a text record; only CSV/ASCII (and "
                        "COSMOS .v2) members are read from archives: extract it first", path)
    return reader(path, source=src, max_bytes=limit, **options)


def _read_zip_source(opener, path, member, depth, options, limit):
    zf = _open_zip(opener, path)
    with zf:
        infos = _zip_infos(zf, path)
    if member is None and any(Path(i.filename).suffix.lower() == ".v2" for i in infos):
        from .cosmos import read_cosmos_zip

        return read_cosmos_zip(path, opener=opener, max_bytes=limit, **options)
    if member is not None:
        pick = [i for i in infos if i.filename == member or Path(i.filename).name == member]
        if not pick:
            raise ReadError(f"member={member!r} is not in the zip; it holds "
                            f"{[i.filename for i in infos]}", path)
        info = pick[0]
    elif len(infos) == 1:
        info = infos[0]
    else:
        raise ReadError(f"the zip holds {len(infos)} files {[i.filename for i in infos][:10]}; "
                        "pick one with member='<name>'", path)
    if info.file_size > limit:
        raise ReadError(f"member {info.filename!r} declares {human(info.file_size)} "
                        f"({info.file_size} bytes) once inflated, more than the read limit: "
                        f"{limit_text(limit)}", path)
    if Path(info.filename).suffix.lower() == ".v2":
        from .cosmos import read_cosmos_zip

        return read_cosmos_zip(path, opener=opener, max_bytes=limit, members=[info.filename],
                               **options)

    def member_opener():
        z = _open_zip(opener, path)
        try:
            return _Member(z, z.getinfo(info.filename))
        except (zipfile.BadZipFile, zlib.error, OSError, ValueError, EOFError,
                NotImplementedError) as exc:
            z.close()
            raise ReadError(f"member {info.filename!r} cannot be extracted ({exc}); the archive "
                            "may be truncated or use an unsupported compression", path) from None

    src = _Source(member_opener, path, limit, f"member {info.filename!r}", size=info.file_size)
    return _unpack(src, info.filename, path, None, depth, options, limit)


def read_zip(path, *, member=None, max_bytes=None, **options):
    """Read a zip archive holding one text record (or pick it with ``member=``).

    The member is streamed, never inflated whole beyond the read limit
    (``max_bytes=``); a zip of COSMOS Volume-2 files (``.v2``, one per channel
    of an event) gives one multi-channel record (:mod:`oma.io.cosmos`).  The
    UniBw Munich test-bridge record is a CSV in a zip (the member's name ends
    in ``.csv.zip`` although it is plain text: the content decides).
    """
    limit = resolve_max_bytes(max_bytes)
    return _read_zip_source(lambda: str(path), path, member, 0, options, limit)


def read_gz(path, *, max_bytes=None, **options):
    """Read a gzipped text record (``record.csv.gz``): inflated in one call when it declares
    at most 64 MiB (:mod:`oma._gunzip`), else streamed within the read limit."""
    limit = resolve_max_bytes(max_bytes)
    isize = declared_size(path)     # the size the (last) member declares, mod 2**32
    if isize is not None and isize > limit:
        raise ReadError(f"the gzip stream declares {human(isize)} ({isize} bytes) once inflated, "
                        f"more than the read limit: {limit_text(limit)}", path)
    taken, whole = take(path)       # inflated on a thread while the command started
    if not taken:
        whole = inflate_whole(path, isize, limit)
    if whole is not None:
        src = _Source(lambda: io.BytesIO(whole), path, limit, "the gzip stream",
                      size=len(whole), tail=lambda: whole[-16384:])
        return _unpack(src, Path(path).name.removesuffix(".gz"), path, None, 1, options, limit)
    src = _Source(lambda: gzip.open(path, "rb"), path, limit, "the gzip stream",
                  size=isize or None)
    try:
        magic = _peek(src)
    except ReadError:
        raise
    except OSError as exc:
        raise ReadError(f"this is not a complete gzip file ({exc}); it may be truncated", path) \
            from None
    if not magic:
        raise ReadError("the gzip file inflates to nothing (0 bytes)", path)
    return _unpack(src, Path(path).name.removesuffix(".gz"), path, None, 1, options, limit)


# ------------------------------------------------------------------------ writer

def _check_csv_name(name: str) -> None:
    bad = (name != name.strip() or any(ch in name for ch in ',;"\t\r\n#') or
           split_header_name(name) != (name, None) or name == "time")
    if bad:
        raise ValueError(f"channel name {name!r} cannot be written to a CSV header unambiguously "
                         "(no leading/trailing spaces, no , ; \" # tab, no trailing [unit] or (unit), "
                         "not 'time'); rename it with record.rename({...}) or write "
                         "HDF5 instead")


def _json_float(v: float):
    return None if not math.isfinite(v) else float(v)


def write_csv(record, path) -> None:
    """Write ``record`` in the record format of SCENARIO.md (``time`` + channels, SI values).

    ``#`` comment lines carry fs, units, directions, positions and t0, so that
    :func:`oma.io.read` gives back an equal Record.  Values are written with the
    shortest representation that round-trips float64 exactly.
    """
    import pandas as pd

    for c in record.channels:
        _check_csv_name(c)
    head = ["# oma-record: 1",
            f"# fs: {json.dumps(float(record.fs))}",
            f"# units: {json.dumps(list(record.units))}",
            f"# directions: {json.dumps(list(record.directions))}",
            "# positions: " + json.dumps([[_json_float(v) for v in p] if np.isfinite(p).any()
                                          else None for p in record.positions.tolist()])]
    if isinstance(record.t0, _dt.datetime):
        head.append(f"# t0: {json.dumps(record.t0.isoformat())}")
    elif record.t0 is not None:
        head.append(f"# t0: {json.dumps(float(record.t0))}")
    frame = pd.DataFrame(record.data.T, columns=list(record.channels))
    frame.insert(0, "time", record.time)
    with open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write("\n".join(head) + "\n")
        frame.to_csv(fh, index=False, lineterminator="\n", na_rep="NaN")
