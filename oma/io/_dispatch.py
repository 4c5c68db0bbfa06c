"""``read`` and ``write``: pick the format from the suffix and call its module."""

from __future__ import annotations

import os
from pathlib import Path

from ._build import COMMON_OPTIONS
from ._errors import ReadError
from ._limits import check_size, resolve_max_bytes

__all__ = ["read", "write", "FORMATS", "WRITABLE", "format_of"]

#: suffix -> format name
SUFFIXES = {
    ".csv": "csv", ".txt": "csv", ".tsv": "csv",
    ".asc": "ascii", ".dat": "ascii",
    ".mat": "mat",
    ".h5": "hdf5", ".hdf5": "hdf5", ".hdf": "hdf5",
    ".tdms": "tdms",
    ".uff": "uff", ".unv": "uff",
    ".zip": "zip",
    ".gz": "gz",
    ".v2": "cosmos", ".v2c": "cosmos",
}

#: format name -> options it accepts besides the common ones
_TEXT = ("delimiter", "header", "time_column", "time_unit", "decimal", "max_bytes")
FORMATS = {
    "csv": _TEXT,
    "ascii": _TEXT,
    "mat": ("variable", "allow_external", "max_bytes"),
    "hdf5": ("dataset", "allow_external", "max_bytes"),
    "tdms": ("group", "max_bytes"),
    "uff": ("max_bytes",),
    "cosmos": ("max_bytes",),
    "zip": ("member",) + _TEXT,
    "gz": _TEXT,
}

#: formats :func:`write` produces
WRITABLE = ("csv", "hdf5", "tdms", "mat", "uff")


def format_of(path, format=None, *, writing=False) -> str:
    """Format name for ``path`` (from ``format`` or the suffix)."""
    table = WRITABLE if writing else tuple(FORMATS)
    if format is not None:
        fmt = str(format).lower().lstrip(".")
        fmt = {"h5": "hdf5", "hdf": "hdf5", "txt": "csv", "tsv": "csv", "asc": "ascii",
               "unv": "uff", "uff58": "uff", "matlab": "mat", "v2": "cosmos",
               "csmip": "cosmos"}.get(fmt, fmt)
        if fmt not in table:
            raise ValueError(f"format={format!r} is not known; choose one of {', '.join(table)}")
        return fmt
    suffix = Path(path).suffix.lower()
    fmt = SUFFIXES.get(suffix)
    if fmt is None or fmt not in table:
        known = sorted(s for s, f in SUFFIXES.items() if f in table)
        msg = (f"unknown format: the suffix {suffix or '(none)'!r} is not one of "
               f"{', '.join(known)}; rename the file or pass format= (one of {', '.join(table)})")
        if writing:
            raise ValueError(f"{path}: {msg}")
        raise ReadError(msg, path)
    return fmt


def _reader(fmt):
    if fmt == "csv":
        from .text import read_csv as f
    elif fmt == "ascii":
        from .text import read_ascii as f
    elif fmt == "zip":
        from .text import read_zip as f
    elif fmt == "gz":
        from .text import read_gz as f
    elif fmt == "hdf5":
        from .hdf5 import read_hdf5 as f
    elif fmt == "mat":
        from .matlab import read_mat as f
    elif fmt == "tdms":
        from .tdms import read_tdms as f
    elif fmt == "cosmos":
        from .cosmos import read_cosmos as f
    else:
        from .uff import read_uff as f
    return f


def read(path, format=None, **options):
    """Read a measured (or simulated) record into a :class:`oma.Record`.

    Parameters
    ----------
    path : str or path-like
        The file.  Its suffix picks the format: ``.csv .txt .tsv`` (delimited
        text), ``.asc .dat`` (plain ASCII matrix), ``.mat`` (MATLAB v5 / v7.3),
        ``.h5 .hdf5`` (HDF5), ``.tdms`` (NI TDMS), ``.uff .unv`` (UFF 58),
        ``.zip`` (one text record inside, or the ``.v2`` files of an event),
        ``.gz`` (gzipped text), ``.v2`` (COSMOS / CSMIP Volume 2).
    format : str, optional
        Override the suffix: ``'csv'``, ``'ascii'``, ``'mat'``, ``'hdf5'``,
        ``'tdms'``, ``'uff'``, ``'zip'``, ``'gz'``, ``'cosmos'``.
    fs : float, optional
        Sampling rate, Hz.  Required when the file does not give it (plain
        ASCII matrices); when the file gives it too, the two must agree.
    channels : str or sequence of str, optional
        Channels to keep, in this order (default all, in file order).
    units : str or dict, optional
        Units of the values in the file (all channels, or ``{channel: unit}``):
        ``'g'``, ``'mg'``, ``'m/s^2'``, ``'cm/s2'``, ``'µε'``, ``'V'``, ... (letter
        case matters where an SI prefix does: ``'mV'`` not ``'MV'``).  They take
        precedence over the units the file states.  Values are converted to SI.
        Channels without a stated unit are taken as m/s^2 (listed in
        ``record.meta['assumed_units']``).
    sensitivity : str or float or dict, optional
        Sensor sensitivity for voltage channels, e.g. ``'10 V/g'`` or
        ``{'A1': '102 mV/(m/s^2)'}``; a bare number is V/g.
    layout : path or SensorLayout, optional
        Sensor layout (see :func:`read_layout`) merged into the record: the
        coordinates the layout knows (a NaN coordinate keeps the file's),
        directions, and the units/sensitivities of channels whose file does
        not state them (a file unit that contradicts the layout is an error).
        Layout sensors that are not in the file are ignored; a layout that
        matches no channel of the file is an error.
    resample : bool, optional
        When the time stamps are not uniform, interpolate linearly onto a
        uniform grid (at ``fs`` or at the median step) instead of refusing.
    fill_gaps : int, optional
        Fill runs of up to this many NaN/missing/infinite samples by linear
        interpolation (the nearest value at the ends); longer runs are refused.
        Default 0 (every gap is refused).  All-NaN channels are kept and
        flagged dead.
    t0 : datetime or float, optional
        Start time, overriding the file's.
    max_bytes : int or str, optional
        Read limit: archives that inflate beyond it, datasets that declare
        more, are refused before they are loaded (default 4 GiB, or the
        environment variable ``OMA_MAX_READ_BYTES``; e.g. ``'512M'``).
    **options
        Format specific: ``delimiter``, ``header``, ``time_column`` (name,
        0-based index, or False for none), ``time_unit`` (``'s'``, ``'ms'``,
        ``'min'``...), ``decimal`` (text); ``variable`` (mat); ``dataset``
        (hdf5); ``allow_external`` (hdf5, mat v7.3: follow links and storage
        outside the file, trusted files only); ``group`` (tdms); ``member``
        (zip).

    Returns
    -------
    Record
        Values in SI units; ``meta`` holds ``file`` and ``format``.

    Raises
    ------
    ReadError
        For every problem with the file (missing, empty, truncated, unknown
        format, non-numeric cells, non-uniform time, gaps, unequal lengths,
        duplicate names, bad fs, unknown unit).  The message names the file,
        the channel or line, and what to do.

    Warns
    -----
    QualityWarning
        For dead, clipped or NaN channels (also in ``record.quality()``).

    Examples
    --------
    >>> rec = read("ambient.csv")                                # doctest: +SKIP
    >>> rec = read("dherita1.asc", fs=40.0)                      # doctest: +SKIP
    >>> rec = read("run.tdms", group="cDAQ", sensitivity="10 V/g")  # doctest: +SKIP
    """
    p = Path(os.fspath(path)).expanduser()
    fmt = format_of(p, format)
    extra = FORMATS[fmt]
    unknown = [k for k in options if k not in COMMON_OPTIONS and k not in extra]
    if unknown:
        raise TypeError(f"read() got unknown option(s) {unknown} for format {fmt!r}; options are "
                        f"{', '.join(COMMON_OPTIONS + extra)}")
    if not p.exists():
        raise ReadError(f"file not found (working directory {os.getcwd()}); check the path", p)
    if p.is_dir():
        raise ReadError("this is a directory, not a record file", p)
    if p.stat().st_size == 0:
        raise ReadError("the file is empty (0 bytes); it may not have been written completely", p)
    reader = _reader(fmt)
    if fmt in ("tdms", "uff"):  # their libraries load the whole file: bound the file itself
        check_size(p.stat().st_size, resolve_max_bytes(options.pop("max_bytes", None)),
                   "the file", p)
    try:
        return reader(p, **options)
    except (ReadError, ImportError):
        raise
    except MemoryError:
        raise ReadError("there is not enough memory to read this file; read fewer channels "
                        "(channels=[...]), lower the read limit (max_bytes=, or the environment "
                        "variable OMA_MAX_READ_BYTES) to be refused early, or cut the record",
                        p) from None
    except ValueError as exc:
        raise ReadError(str(exc), p) from exc
    except Exception as exc:  # a library choked on a malformed file
        raise ReadError(f"could not be read as {fmt} ({type(exc).__name__}: {exc}); the file may "
                        "be truncated or of another format (pass format=)", p) from exc


def write(record, path, format=None) -> Path:
    """Write ``record`` to ``path`` in a format :func:`read` gives back equal.

    Parameters
    ----------
    record : Record
    path : str or path-like
        Output file; the suffix picks the format (``.csv``, ``.h5``/``.hdf5``,
        ``.tdms``, ``.mat``, ``.uff``/``.unv``) unless ``format`` is given.
        An existing file is replaced.
    format : str, optional
        ``'csv'``, ``'hdf5'``, ``'tdms'``, ``'mat'`` or ``'uff'``.

    Returns
    -------
    Path
        The file written.
    """
    p = Path(os.fspath(path))
    fmt = format_of(p, format, writing=True)
    if fmt == "csv":
        from .text import write_csv as w
    elif fmt == "hdf5":
        from .hdf5 import write_hdf5 as w
    elif fmt == "tdms":
        from .tdms import write_tdms as w
    elif fmt == "mat":
        from .matlab import write_mat as w
    else:
        from .uff import write_uff as w
    w(record, p)
    return p
