"""Universal File Format dataset 58 time records (pyuff, ``pip install 'bridge-oma[uff]'``).

Reading: every dataset 58 with function type 1 (time response) is a channel.
Its name is the ID line 1 (else ``<entity>_<node><dir>``), its rate is
``1 / abscissa_inc``, its unit the ordinate axis units label, its direction the
response direction (1, 2, 3 -> 'x', 'y', 'z'; 0 -> ''; -1, -2, -3 flip the sign of
the values so that they are the +axis component) and its position the
coordinates of its response node in a dataset 15 when the file has one.

Writing (:func:`write_uff`): binary dataset 58 records (float64, exact) with
the channel name in ID line 1 and, because the fixed-width fields of UFF hold
only six significant digits, exact values in ID lines 2-5:
``oma fs=<Hz> t0=<iso|s|none> n=<channels>``, ``oma unit=<unit>``, ``oma dir=<d>``,
``oma xyz=<x> <y> <z>``.  A dataset 15 holds the nodes of channels with known
positions, for other software.
"""

from __future__ import annotations

import datetime as _dt

import numpy as np

from .._optional import require
from ._build import Raw, finish
from ._errors import ReadError

__all__ = ["read_uff", "write_uff"]

_DIRS = {0: "", 1: "x", 2: "y", 3: "z", -1: "x", -2: "y", -3: "z"}
_DIR_CODE = {"": 0, "x": 1, "y": 2, "z": 3}


def _oma_fields(ids) -> dict:
    out = {}
    for s in ids:
        s = str(s).strip()
        if not s.startswith("oma "):
            continue
        rest = s[4:]
        if rest.startswith("xyz="):
            out["xyz"] = rest[4:].split()
            continue
        for part in rest.split(" "):
            if "=" in part:
                k, v = part.split("=", 1)
                out[k] = v
    return out


def _none(s):
    s = "" if s is None else str(s).strip()
    return None if s in ("", "NONE") else s


def _check_complete(path) -> None:
    """ReadError when the file does not end with a dataset's closing ``-1`` line (cut)."""
    with open(path, "rb") as fh:
        data = fh.read()
    end = data.rstrip()
    if end.endswith(b"-1") and end[-4:-2] in (b"  ", b"\n ", b" \n") or end == b"-1":
        return
    # where the cut dataset started: after the last complete delimiter pair
    last = end.rfind(b"    -1")
    line = data.count(b"\n", 0, len(end)) + 1
    start = data.count(b"\n", 0, last) + 2 if last >= 0 else 1
    raise ReadError(f"the file ends at line {line} inside a dataset that began near line {start}, "
                    "without its closing '    -1' line: the file is truncated and its last "
                    "channel(s) are missing or cut; copy the file again from the logger", path)


def read_uff(path, **common):
    """Read the time records (dataset 58, function type 1) of a UFF file.

    A file cut short (its last dataset without the closing ``-1`` line) and a
    record with fewer values than it declares are errors, not fewer channels.
    """
    pyuff = require("pyuff", "uff")
    _check_complete(path)
    try:
        u = pyuff.UFF(str(path))
        types = list(np.atleast_1d(u.get_set_types()))
        sets = u.read_sets(list(range(len(types)))) if types else []
    except Exception as exc:  # pyuff raises many kinds on malformed files
        raise ReadError(f"this is not a readable UFF file ({type(exc).__name__}: {exc}); it may be "
                        "truncated or of another format", path) from None
    if isinstance(sets, dict):
        sets = [sets]
    nodes = {}
    for s in sets:
        if s.get("type") == 15:
            for k, n in enumerate(s.get("node_nums", [])):
                nodes[int(n)] = (float(s["x"][k]), float(s["y"][k]), float(s["z"][k]))
    recs = [s for s in sets if s.get("type") == 58 and int(s.get("func_type", -1)) == 1]
    if not recs:
        kinds = sorted({int(s.get("type", -1)) for s in sets})
        raise ReadError(f"the UFF file holds no time records (dataset 58, function type 1); "
                        f"dataset types found: {kinds}", path)
    names, cols, units, dirs, pos, rates, t0s = [], [], [], [], [], [], []
    for s in recs:
        oma = _oma_fields([s.get(f"id{k}", "") for k in range(2, 6)])
        node = int(s.get("rsp_node", 0))
        code = int(s.get("rsp_dir", 0))
        d = _DIRS.get(code, "")
        name = _none(s.get("id1")) or f"{_none(s.get('rsp_ent_name')) or 'node'}_{node}{d}"
        names.append(name)
        values = np.asarray(s["data"]).real.astype(np.float64)
        declared = s.get("num_pts")
        if declared is not None and int(declared) != values.size:
            raise ReadError(f"channel {name!r} declares {int(declared)} values but holds "
                            f"{values.size}; the file is truncated or damaged", path)
        # a sensor measuring along -x/-y/-z: store the +axis component (Record convention)
        cols.append(-values if code < 0 and "dir" not in oma else values)
        units.append(oma.get("unit", _none(s.get("ordinate_axis_units_lab"))))
        dirs.append(oma.get("dir", d))
        if "xyz" in oma and len(oma["xyz"]) == 3:
            pos.append([float(v) for v in oma["xyz"]])
        else:
            pos.append(nodes.get(node, (np.nan, np.nan, np.nan)))
        inc = float(s.get("abscissa_inc", 0.0))
        if not int(s.get("abscissa_spacing", 1)):
            x = np.asarray(s.get("x", []), dtype=float)
            dx = np.diff(x)
            if x.size > 1 and not np.allclose(dx, dx[0], rtol=1e-6):
                raise ReadError(f"channel {name!r} has uneven abscissa spacing; only uniformly "
                                "sampled time records are read", path)
            inc = float(dx[0]) if x.size > 1 else inc
        fs = float(oma["fs"]) if "fs" in oma else (1.0 / inc if inc > 0 else float("nan"))
        rates.append(fs)
        t0 = oma.get("t0")
        if t0 in (None, "none"):
            t0 = None
        else:
            try:
                t0 = float(t0)
            except ValueError:
                try:
                    t0 = _dt.datetime.fromisoformat(t0)
                except ValueError:
                    t0 = None
        t0s.append(t0)
    declared = [_oma_fields([s.get("id2", "")]).get("n") for s in recs]
    declared = {int(v) for v in declared if v is not None and str(v).isdigit()}
    if declared and max(declared) != len(recs):
        raise ReadError(f"the file declares {max(declared)} channels but holds {len(recs)} time "
                        f"records ({names}); the file is truncated: copy it again", path)
    r = np.array(rates)
    if not np.allclose(r, r[0], rtol=1e-5, equal_nan=True):
        parts = ", ".join(f"{n!r}: {v:g} Hz" for n, v in zip(names, r))
        raise ReadError(f"the time records have different rates ({parts}); read them separately",
                        path)
    raw = Raw(path=str(path), columns=cols, names=names, units=units, fs=float(r[0]),
              t0=t0s[0], positions=np.array(pos, dtype=float), directions=dirs)
    return finish(raw, fmt="uff", **common)


def _ascii_ok(s: str, what: str, limit: int) -> str:
    if s != s.strip() or not s.isascii() or not s.isprintable() or len(s) > limit:
        raise ValueError(f"{what} {s!r} cannot be written to UFF: it must be printable ASCII of at "
                         f"most {limit} characters without leading or trailing spaces; rename it "
                         "or write HDF5 instead")
    return s


def write_uff(record, path) -> None:
    """Write ``record`` as UFF dataset 58 time records (binary, float64); read back equal."""
    pyuff = require("pyuff", "uff")
    n = record.n_samples
    if n < 2:
        raise ValueError("UFF dataset 58 needs at least 2 samples per channel; write CSV or HDF5 "
                         "for a single sample")
    if isinstance(record.t0, _dt.datetime):
        t0 = record.t0.isoformat()
    elif record.t0 is None:
        t0 = "none"
    else:
        t0 = repr(float(record.t0))
    x = np.arange(n) / record.fs
    sets = []
    known = [i for i in range(record.n_channels) if np.isfinite(record.positions[i]).all()]
    if known:
        p = np.array(record.positions[known])
        p[np.abs(p) < 1e-30] = 0.0  # 3-digit exponents break the fixed-width fields; exact in id5
        p = np.clip(p, -9.9e29, 9.9e29)
        sets.append(pyuff.prepare_15(node_nums=np.array(known) + 1, def_cs=np.zeros(len(known), int),
                                     disp_cs=np.zeros(len(known), int),
                                     color=np.zeros(len(known), int),
                                     x=p[:, 0].copy(), y=p[:, 1].copy(), z=p[:, 2].copy()))
    for i, name in enumerate(record.channels):
        _ascii_ok(name, "channel name", 80)
        unit = record.units[i]
        if unit:
            _ascii_ok(unit, f"unit of channel {name!r}", 70)
        xyz = " ".join(repr(float(v)) for v in record.positions[i])
        if len("oma xyz=" + xyz) > 80:
            xyz = " ".join(f"{float(v):.12g}" for v in record.positions[i])
        ids = [f"oma fs={float(record.fs)!r} t0={t0} n={record.n_channels}", f"oma unit={unit}",
               f"oma dir={record.directions[i]}", f"oma xyz={xyz}"]
        if any(len(s) > 80 for s in ids):
            raise ValueError(f"channel {name!r}: its metadata does not fit the 80-character UFF "
                             "ID lines; write HDF5 instead")
        label = unit if unit and len(unit) <= 20 else "NONE"
        sets.append(pyuff.prepare_58(
            binary=1, func_type=1, rsp_node=i + 1, rsp_dir=_DIR_CODE[record.directions[i]],
            ref_node=0, ref_dir=0, id1=name, id2=ids[0], id3=ids[1], id4=ids[2], id5=ids[3],
            data=np.ascontiguousarray(record.data[i]), x=x, abscissa_min=0.0,
            abscissa_inc=1.0 / record.fs, abscissa_spacing=1, ord_data_type=4,
            ordinate_axis_units_lab=label, abscissa_axis_units_lab="s",
            rsp_ent_name=(name.replace(" ", "_")[:10] or "oma"), abscissa_spec_data_type=17,
            ordinate_spec_data_type=12 if record.units[i] == "m/s^2" else 0,
            orddenom_spec_data_type=0, z_axis_spec_data_type=0))
    # pyuff's mode="overwrite" truncates the file again before the binary block of the
    # first set, losing its header: start from an empty file and add every set
    with open(path, "w", encoding="utf-8"):
        pass
    u = pyuff.UFF(str(path))
    u.write_sets(sets, mode="add")
