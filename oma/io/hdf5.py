"""HDF5 records: the oma layout that :func:`write_hdf5` produces, and foreign files.

The oma layout
--------------
File attributes: ``oma_format = "oma-record"``, ``oma_version = 1``.

Dataset ``/data``: float64, shape ``(n_channels, n_samples)``, values in SI units
(gzip-compressed), with attributes

=============  ==============================================================
``fs``         sampling rate, Hz (float)
``channels``   channel names (array of UTF-8 strings)
``units``      SI unit of each channel (array of strings)
``directions`` ``'x'``, ``'y'``, ``'z'`` or ``''`` per channel (array of strings)
``positions``  sensor positions, m, float64 ``(n_channels, 3)``, NaN where unknown
``t0``         optional: ISO 8601 date-time string, or a float offset in s
``meta``       optional: JSON text of the record's ``meta`` (informative only)
=============  ==============================================================

Foreign files
-------------
``read(path, dataset="group/name", fs=...)`` reads any numeric 1-D or 2-D dataset.
Its shorter axis is taken as the channel axis (one row or column per channel).
``fs`` may come from an attribute ``fs``, ``sampling_rate``, ``sample_rate``,
``Fs`` or ``sr`` of the dataset, its group or the file; channel names from a
``channels`` attribute of matching length.  Without ``dataset=`` a file holding
exactly one numeric 2-D dataset is read; otherwise the error lists the datasets.

Nothing outside the file
------------------------
An HDF5 file can make a dataset out of bytes elsewhere: an external link to
another file, external raw storage (``ds.external``), a virtual dataset whose
sources are other files.  These are refused (a ReadError naming the link and
its target) unless ``allow_external=True`` is passed for a trusted file; a soft
link to a dataset that does not exist gets its own message.  A dataset whose
declared shape would take more than the read limit (``max_bytes=``, see
:mod:`oma.io._limits`) is refused before anything is read.
:func:`open_dataset_safely` and :func:`check_dataset` do the same checks for
code that reads a dataset in chunks itself.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json

import numpy as np

from ._build import Raw, finish, rows_array as _rows
from ._errors import ReadError
from ._limits import check_size, resolve_max_bytes

__all__ = ["read_hdf5", "write_hdf5", "FS_ATTRS", "check_dataset", "get_dataset",
           "open_dataset_safely"]

_TRUST = "pass allow_external=True (read(..., allow_external=True)) only if the file is trusted"


def check_dataset(ds, *, allow_external: bool = False, max_bytes=None, path=None,
                  itemsize: int | None = 8):
    """Refuse a dataset whose bytes live outside its file, or that is too large to load.

    Parameters
    ----------
    ds : h5py.Dataset
    allow_external : bool, optional
        Accept external raw storage and virtual datasets with sources in other
        files (default False: refused).
    max_bytes : int or str, optional
        Refuse when the declared shape would take more than this many bytes as
        float64 (``itemsize`` bytes per value).  None: no size check (for code
        that reads the dataset in chunks).
    path : path-like, optional
        The file, for messages (default ``ds.file.filename``).
    itemsize : int, optional
        Bytes per value once loaded (8 for float64; None: the stored dtype's).

    Returns
    -------
    h5py.Dataset
        ``ds`` itself.

    Raises
    ------
    ReadError
        Naming the dataset, the outside file, and the option that accepts it.
    """
    path = ds.file.filename if path is None else path
    name = ds.name
    if not allow_external:
        ext = ds.external
        if ext:
            files = sorted({str(e[0]) for e in ext})
            raise ReadError(f"dataset {name!r} stores its values in external file(s) {files}, "
                            f"outside this file; they are not read: {_TRUST}", path)
        if ds.is_virtual:
            outside = sorted({str(s.file_name) for s in ds.virtual_sources()
                              if str(s.file_name) not in (".", "")})
            if outside:
                raise ReadError(f"dataset {name!r} is a virtual dataset whose sources are in "
                                f"other file(s) {outside}; they are not read: {_TRUST}", path)
    if max_bytes is not None:
        limit = resolve_max_bytes(max_bytes)
        size = 1
        for d in ds.shape:
            size *= int(d)
        check_size(size * (itemsize or ds.dtype.itemsize), limit,
                   f"dataset {name!r} of declared shape {tuple(ds.shape)}", path)
    return ds


def _resolve(f, name: str, allow_external: bool, path, depth: int = 0):
    """The object at ``name``, following hard and soft links, external ones only if allowed."""
    import h5py

    if depth > 16:
        raise ReadError(f"{name!r}: more than 16 nested soft links (a loop?)", path)
    parts = [p for p in str(name).split("/") if p]
    obj = f["/"]
    walked = ""
    for k, part in enumerate(parts):
        if not isinstance(obj, h5py.Group):
            raise ReadError(f"{walked!r} is a dataset, not a group, so {name!r} does not exist",
                            path)
        link = obj.get(part, getlink=True)
        here = walked + "/" + part
        if link is None:
            return None
        if isinstance(link, h5py.ExternalLink):
            if not allow_external:
                raise ReadError(f"{here!r} is an external link to {link.path!r} in the file "
                                f"{link.filename!r}, outside this file; it is not followed: "
                                f"{_TRUST}", path)
            obj = obj.get(part)
            if obj is None:
                raise ReadError(f"{here!r} is an external link to {link.path!r} in "
                                f"{link.filename!r}, which cannot be opened", path)
        elif isinstance(link, h5py.SoftLink):
            target = link.path if link.path.startswith("/") else walked + "/" + link.path
            obj = _resolve(f, target, allow_external, path, depth + 1)
            if obj is None:
                raise ReadError(f"{here!r} is a soft link to {link.path!r}, which does not exist "
                                "in the file (a dangling link); give the dataset's own name "
                                "with dataset=", path)
        else:
            obj = obj[part]
        walked = here
    return obj


def get_dataset(f, name: str, *, allow_external: bool = False, path=None):
    """The dataset ``name`` of the open file ``f``, refusing links outside the file.

    Returns None when there is no object of that name.  External links are
    refused (ReadError) unless ``allow_external``; a soft link to a missing
    object is a ReadError of its own.  External storage and virtual sources are
    checked too (:func:`check_dataset`, no size check).
    """
    import h5py

    path = f.filename if path is None else path
    obj = _resolve(f, name, allow_external, path)
    if obj is None:
        return None
    if not isinstance(obj, h5py.Dataset):
        raise ReadError(f"{name!r} is a group, not a dataset; give a dataset inside it with "
                        f"dataset=", path)
    return check_dataset(obj, allow_external=allow_external, path=path)


@contextlib.contextmanager
def open_dataset_safely(path, dataset: str, *, allow_external: bool = False, max_bytes=None):
    """Open ``path`` and yield its dataset ``dataset``, with nothing read from outside the file.

    For code that reads a dataset in chunks (``identify --stream``)::

        with open_dataset_safely("long.h5", "data") as ds:
            block = ds[:, 0:60000]

    Parameters
    ----------
    path : path-like
    dataset : str
        Name of the dataset in the file.
    allow_external : bool, optional
        Follow external links and read external storage (trusted files only).
    max_bytes : int or str, optional
        Also refuse a dataset declared larger than this (as float64); default
        None, no size check.

    Raises
    ------
    ReadError
        The file cannot be opened, the dataset is missing, is a group, or
        points outside the file.
    """
    import h5py

    try:
        f = h5py.File(path, "r")
    except (OSError, ValueError) as exc:
        raise ReadError(f"this is not a readable HDF5 file ({exc})", path) from None
    with f:
        ds = get_dataset(f, dataset, allow_external=allow_external, path=path)
        if ds is None:
            raise ReadError(f"no dataset {dataset!r} in the file; numeric datasets are "
                            f"{_numeric_datasets(f)[:12]}", path)
        if max_bytes is not None:
            check_dataset(ds, allow_external=allow_external, max_bytes=max_bytes, path=path)
        yield ds

FS_ATTRS = ("fs", "sampling_rate", "sample_rate", "Fs", "FS", "sr", "samplerate")


def _strings(value) -> list[str]:
    out = []
    for v in np.atleast_1d(np.asarray(value, dtype=object)):
        out.append(v.decode("utf-8") if isinstance(v, bytes) else str(v))
    return out


def _find_fs(*objs):
    for o in objs:
        for k in FS_ATTRS:
            if k in o.attrs:
                try:
                    return float(np.asarray(o.attrs[k]).reshape(-1)[0])
                except (TypeError, ValueError, IndexError):
                    return float("nan")
    return None


def _numeric_datasets(f):
    import h5py

    found = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "fiu" and obj.ndim in (1, 2) \
                and obj.size > 1:
            found.append(name)

    f.visititems(visit)
    return found


def read_hdf5(path, *, dataset=None, allow_external=False, max_bytes=None, **common):
    """Read an HDF5 record (see the module docstring for the layout and the safety checks)."""
    import h5py

    limit = resolve_max_bytes(max_bytes)

    try:
        f = h5py.File(path, "r")
    except (OSError, ValueError) as exc:
        raise ReadError(f"this is not a readable HDF5 file ({exc}); it may be truncated or of "
                        "another format (pass format=)", path) from None
    with f:
        if dataset is None and f.attrs.get("oma_format") in ("oma-record", b"oma-record") \
                and f.get("data", getlink=True) is not None:
            ds = get_dataset(f, "data", allow_external=allow_external, path=path)
            if ds is None:
                raise ReadError("the oma record's /data is missing", path)
            check_dataset(ds, allow_external=allow_external, max_bytes=limit, path=path)
            return finish(_read_oma(f, ds, path), fmt="hdf5", **common)
        if dataset is None:
            names = _numeric_datasets(f)
            two_d = [n for n in names if f[n].ndim == 2]
            if len(two_d) == 1:
                dataset = two_d[0]
            elif len(names) == 1:
                dataset = names[0]
            else:
                raise ReadError(f"not an oma HDF5 record, and it holds {len(names)} numeric "
                                f"datasets {names[:12]}; pick one with dataset='<name>' (and fs=)",
                                path)
        ds = get_dataset(f, dataset, allow_external=allow_external, path=path)
        if ds is None:
            raise ReadError(f"dataset={dataset!r} is not a dataset of the file; numeric datasets "
                            f"are {_numeric_datasets(f)[:12]}", path)
        if ds.dtype.kind not in "fiu" or ds.ndim not in (1, 2):
            raise ReadError(f"dataset {dataset!r} is not a numeric 1-D or 2-D array "
                            f"(dtype {ds.dtype}, shape {ds.shape})", path)
        check_dataset(ds, allow_external=allow_external, max_bytes=limit, path=path)
        arr = np.asarray(ds[()], dtype=np.float64)
        if arr.ndim == 1:
            arr = arr[None, :]
        names = _strings(ds.attrs["channels"]) if "channels" in ds.attrs else None
        if names is not None and len(names) == arr.shape[1] and len(names) != arr.shape[0]:
            arr = arr.T
        elif (names is None or len(names) != arr.shape[0]) and arr.shape[0] > arr.shape[1]:
            arr = arr.T
        if names is None or len(names) != arr.shape[0]:
            names = [f"ch{i}" for i in range(arr.shape[0])]
        units = _strings(ds.attrs["units"]) if "units" in ds.attrs else None
        if units is not None and len(units) != len(names):
            units = units * len(names) if len(units) == 1 else None
        raw = Raw(path=str(path), columns=_rows(arr), names=names, units=units,
                  fs=_find_fs(ds, ds.parent, f), meta={"dataset": dataset})
    return finish(raw, fmt="hdf5", **common)


def _read_oma(f, ds, path) -> Raw:
    if ds.ndim != 2 or ds.dtype.kind not in "fiu":
        raise ReadError(f"/data must be a numeric (n_channels, n_samples) array, got dtype "
                        f"{ds.dtype} and shape {ds.shape}", path)
    arr = np.asarray(ds[()], dtype=np.float64)
    a = ds.attrs
    n = arr.shape[0]
    names = _strings(a["channels"]) if "channels" in a else [f"ch{i}" for i in range(n)]
    units = _strings(a["units"]) if "units" in a else None
    dirs = _strings(a["directions"]) if "directions" in a else None
    pos = np.asarray(a["positions"], dtype=np.float64) if "positions" in a else None
    for what, v in (("channels", names), ("units", units), ("directions", dirs)):
        if v is not None and len(v) != n:
            raise ReadError(f"/data has {n} rows but its '{what}' attribute has {len(v)} entries",
                            path)
    if pos is not None and pos.shape != (n, 3):
        raise ReadError(f"/data has {n} rows but its 'positions' attribute has shape {pos.shape}",
                        path)
    t0 = None
    if "t0" in a:
        v = a["t0"]
        if isinstance(v, (bytes, str)):
            v = v.decode() if isinstance(v, bytes) else v
            try:
                t0 = _dt.datetime.fromisoformat(v)
            except ValueError:
                raise ReadError(f"attribute t0={v!r} is not an ISO date-time", path) from None
        else:
            t0 = float(np.asarray(v).reshape(-1)[0])
    fs = a["fs"] if "fs" in a else None
    if fs is not None:
        fs = np.asarray(fs).reshape(-1)
        fs = float(fs[0]) if fs.size and fs.dtype.kind in "fiu" else float("nan")
    return Raw(path=str(path), columns=_rows(arr), names=names, units=units, fs=fs, t0=t0,
               positions=pos, directions=dirs)


def write_hdf5(record, path) -> None:
    """Write ``record`` in the oma HDF5 layout (module docstring); overwrites ``path``."""
    import h5py

    sdt = h5py.string_dtype("utf-8")
    with h5py.File(path, "w") as f:
        f.attrs["oma_format"] = "oma-record"
        f.attrs["oma_version"] = 1
        ds = f.create_dataset("data", data=np.ascontiguousarray(record.data),
                              compression="gzip" if record.data.size > 1024 else None)
        ds.attrs["fs"] = float(record.fs)
        ds.attrs["channels"] = np.array(record.channels, dtype=sdt)
        ds.attrs["units"] = np.array(record.units, dtype=sdt)
        ds.attrs["directions"] = np.array(record.directions, dtype=sdt)
        ds.attrs["positions"] = np.asarray(record.positions, dtype=np.float64)
        if isinstance(record.t0, _dt.datetime):
            ds.attrs["t0"] = record.t0.isoformat()
        elif record.t0 is not None:
            ds.attrs["t0"] = float(record.t0)
        try:
            ds.attrs["meta"] = json.dumps(dict(record.meta), default=str)
        except (TypeError, ValueError):  # pragma: no cover - meta is informative
            pass
