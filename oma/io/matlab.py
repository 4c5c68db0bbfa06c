"""MATLAB .mat records: v4/v5/v7 through :func:`scipy.io.loadmat`, v7.3 through h5py.

Which variable
--------------
``variable='X'`` names it.  Otherwise the reader takes

1. a file written by :func:`write_mat` (variables ``oma_format``, ``data``,
   ``fs``, ``channels``, ``units``, ``directions``, ``positions``, ``t0``);
2. else a struct with a numeric field ``data`` (and ``fs`` / ``channels`` fields);
3. else the one numeric array that is not a scalar (the UFJF laboratory
   frame files hold one variable ``X``, 4096 x 4).

The shorter axis of the array is the channel axis (columns of a tall matrix
are channels).  A numeric scalar named ``fs``, ``Fs``, ``sr``, ``srate``,
``sampling_rate`` or ``sample_rate`` gives the rate; else pass ``fs=``.  A
cell array of strings named ``channels`` or ``names`` gives channel names.
MATLAB v7.3 files are HDF5: their arrays are read the same way (MATLAB stores
them transposed, which the shorter-axis rule absorbs).
"""

from __future__ import annotations

import datetime as _dt

import numpy as np

from ._build import Raw, finish, rows_array as _rows
from ._errors import ReadError
from ._limits import check_size, resolve_max_bytes

__all__ = ["read_mat", "write_mat"]

_FS_NAMES = ("fs", "Fs", "FS", "sr", "srate", "sampling_rate", "sample_rate", "samplerate")
_NAME_VARS = ("channels", "names", "channel_names", "labels")


def _cellstr(v) -> list[str] | None:
    if v is None:
        return None
    a = np.asarray(v)
    if a.dtype.kind == "U":
        return [str(s).rstrip() for s in a.reshape(-1)] if a.ndim else [str(a)]
    if a.dtype == object:
        out = []
        for c in a.reshape(-1):
            c = np.asarray(c)
            if c.size == 0:
                out.append("")
            elif c.dtype.kind in "US":
                out.append(str(c.reshape(-1)[0]))
            else:
                return None
        return out
    return None


def _scalar(v):
    a = np.asarray(v)
    if a.dtype.kind in "fiu" and a.size == 1:
        return float(a.reshape(-1)[0])
    return None


def _orient(arr, names):
    arr = np.asarray(arr, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[None, :]
    arr = arr.reshape(arr.shape[0], -1) if arr.ndim > 2 else arr
    if names is not None and len(names) == arr.shape[1] and len(names) != arr.shape[0]:
        return arr.T
    if (names is None or len(names) != arr.shape[0]) and arr.shape[0] > arr.shape[1]:
        return arr.T
    return arr


def _is_numeric_array(v) -> bool:
    a = np.asarray(v) if not isinstance(v, np.ndarray) else v
    return a.dtype.kind in "fiu" and a.ndim in (1, 2) and a.size > 1 and min(a.shape) >= 1


def _declared_v5_bytes(path) -> int:
    """Bytes the numeric variables of a v5 file declare (as float64), from their headers only."""
    import scipy.io

    total = 0
    for _name, shape, cls in scipy.io.whosmat(str(path)):
        n = 1
        for d in shape:
            n *= int(d)
        if cls not in ("char", "cell", "struct", "object", "function_handle", "opaque"):
            total += 8 * n
    return total


def read_mat(path, *, variable=None, allow_external=False, max_bytes=None, **common):
    """Read a MATLAB file (see the module docstring).

    ``max_bytes`` bounds what the declared arrays may take as float64 (see
    :mod:`oma.io._limits`); ``allow_external`` lets a v7.3 (HDF5) file follow
    links and storage outside itself (see :mod:`oma.io.hdf5`).
    """
    import h5py

    limit = resolve_max_bytes(max_bytes)
    if h5py.is_hdf5(str(path)):
        return _read_v73(path, variable, common, allow_external, limit)
    import scipy.io

    try:
        declared = _declared_v5_bytes(path)
    except Exception as exc:
        raise ReadError(f"this is not a readable MATLAB file ({type(exc).__name__}: {exc}); it may "
                        "be truncated or of another format", path) from None
    check_size(declared, limit, "the arrays the MATLAB file declares", path)
    try:
        m = scipy.io.loadmat(str(path), squeeze_me=False, struct_as_record=True,
                             chars_as_strings=True)
    except NotImplementedError as exc:  # v7.3 with an odd header
        raise ReadError(f"this MATLAB file cannot be read ({exc})", path) from None
    except Exception as exc:
        raise ReadError(f"this is not a readable MATLAB file ({type(exc).__name__}: {exc}); it may "
                        "be truncated or of another format", path) from None
    m = {k: v for k, v in m.items() if not k.startswith("__")}
    if variable is None and "oma_format" in m and "data" in m:
        return finish(_oma_raw(m, path), fmt="mat", **common)
    fs = next((_scalar(m[k]) for k in _FS_NAMES if k in m and _scalar(m[k]) is not None), None)
    names = next((_cellstr(m[k]) for k in _NAME_VARS if k in m and _cellstr(m[k])), None)
    if variable is not None:
        if variable not in m:
            raise ReadError(f"variable={variable!r} is not in the file; it holds {sorted(m)}", path)
        v = m[variable]
    else:
        structs = [k for k, v in m.items() if isinstance(v, np.ndarray) and v.dtype.names
                   and "data" in v.dtype.names]
        arrays = [k for k, v in m.items() if isinstance(v, np.ndarray) and v.dtype.names is None
                  and _is_numeric_array(v)]
        if len(structs) == 1 and not arrays:
            variable = structs[0]
        elif len(arrays) == 1:
            variable = arrays[0]
        elif not arrays and not structs:
            raise ReadError(f"the file holds no numeric 2-D array (variables: {sorted(m)}); pass "
                            "variable='<name>'", path)
        else:
            raise ReadError(f"the file holds several arrays {sorted(arrays + structs)}; pick one "
                            "with variable='<name>'", path)
        v = m[variable]
    if isinstance(v, np.ndarray) and v.dtype.names:
        if v.size != 1 or "data" not in v.dtype.names:
            raise ReadError(f"variable {variable!r} is a struct array without a single 'data' "
                            "field; pass the numeric variable with variable=", path)
        s = v.reshape(-1)[0]
        fs = _scalar(s["fs"]) if "fs" in v.dtype.names else fs
        names = _cellstr(s["channels"]) if "channels" in v.dtype.names else names
        v = s["data"]
    if not _is_numeric_array(v):
        a = np.asarray(v)
        raise ReadError(f"variable {variable!r} is not a numeric 1-D or 2-D array (dtype "
                        f"{a.dtype}, shape {a.shape})", path)
    arr = _orient(v, names)
    if names is None or len(names) != arr.shape[0]:
        names = [f"ch{i}" for i in range(arr.shape[0])]
    raw = Raw(path=str(path), columns=_rows(arr), names=names, fs=fs, meta={"variable": variable})
    return finish(raw, fmt="mat", **common)


def _oma_raw(m, path) -> Raw:
    data = np.asarray(m["data"], dtype=np.float64)
    if data.ndim != 2:
        raise ReadError(f"'data' must be (n_channels, n_samples), got shape {data.shape}", path)
    n = data.shape[0]
    names = _cellstr(m.get("channels")) or [f"ch{i}" for i in range(n)]
    units = _cellstr(m.get("units"))
    dirs = _cellstr(m.get("directions"))
    pos = np.asarray(m["positions"], dtype=float) if "positions" in m else None
    t0 = None
    if "t0" in m:
        s = _cellstr(m["t0"])
        if s:
            try:
                t0 = _dt.datetime.fromisoformat(s[0])
            except ValueError:
                raise ReadError(f"t0 {s[0]!r} is not an ISO date-time", path) from None
        else:
            t0 = _scalar(m["t0"])
    if pos is not None and pos.size == 3 * n:
        pos = pos.reshape(n, 3)
    return Raw(path=str(path), columns=_rows(data), names=names, units=units, fs=_scalar(m["fs"]),
               t0=t0, positions=pos, directions=dirs)


def _read_v73(path, variable, common, allow_external=False, limit=None):
    import h5py

    from .hdf5 import _resolve, check_dataset

    try:
        f = h5py.File(str(path), "r")
    except (OSError, ValueError) as exc:
        raise ReadError(f"this MATLAB v7.3 (HDF5) file cannot be opened ({exc})", path) from None
    with f:
        keys = [k for k in f.keys() if not k.startswith("#")]
        dsets = {}
        for k in keys:
            if variable is not None and k != variable and k not in _FS_NAMES:
                continue
            obj = _resolve(f, k, allow_external, path)  # refuses links out of the file
            if not isinstance(obj, h5py.Dataset):
                continue  # MATLAB structs and references are groups
            d = check_dataset(obj, allow_external=allow_external, path=path)
            if d is not None:
                dsets[k] = d
        fs = None
        for k in _FS_NAMES:
            if k in dsets and dsets[k].size == 1 and dsets[k].dtype.kind in "fiu":
                fs = float(np.asarray(dsets[k][()]).reshape(-1)[0])
                break
        if variable is not None:
            if variable not in dsets:
                raise ReadError(f"variable={variable!r} is not a numeric variable of the file; it "
                                f"holds {keys}", path)
        else:
            arrays = [k for k, d in dsets.items() if d.dtype.kind in "fiu" and d.ndim in (1, 2)
                      and d.size > 1]
            if len(arrays) != 1:
                raise ReadError(f"the MATLAB v7.3 file holds {len(arrays)} numeric arrays "
                                f"{arrays}; pick one with variable='<name>'", path)
            variable = arrays[0]
        d = dsets[variable]
        if d.dtype.kind not in "fiu" or d.ndim not in (1, 2):
            raise ReadError(f"variable {variable!r} is not a numeric 1-D or 2-D array", path)
        check_dataset(d, allow_external=allow_external, max_bytes=limit, path=path)
        arr = _orient(d[()], None)
    raw = Raw(path=str(path), columns=_rows(arr), names=[f"ch{i}" for i in range(arr.shape[0])],
              fs=fs, meta={"variable": variable, "mat_version": "7.3"})
    return finish(raw, fmt="mat", **common)


def write_mat(record, path) -> None:
    """Write ``record`` as a MATLAB v5 file that :func:`read_mat` reads back equal.

    Variables: ``data`` (n_channels x n_samples, SI), ``fs``, ``channels``,
    ``units``, ``directions`` (cell arrays of strings), ``positions``
    (n_channels x 3, m, NaN unknown), ``t0`` (ISO string or seconds, when
    known) and ``oma_format = 'oma-record'``.
    """
    import scipy.io

    def cell(items):
        a = np.empty((len(items),), dtype=object)
        for i, s in enumerate(items):
            a[i] = str(s)
        return a

    out = {"oma_format": "oma-record", "data": np.asarray(record.data), "fs": float(record.fs),
           "channels": cell(record.channels), "units": cell(record.units),
           "directions": cell(record.directions), "positions": np.asarray(record.positions)}
    if isinstance(record.t0, _dt.datetime):
        out["t0"] = cell([record.t0.isoformat()])
    elif record.t0 is not None:
        out["t0"] = float(record.t0)
    scipy.io.savemat(str(path), out, do_compression=True, oned_as="row")
