"""COSMOS / CSMIP Volume-2 strong-motion records (``.v2``, one file or a zip of an event).

The format (COSMOS Strong Motion Data Format v01.20, the form in which CSMIP and
CESMD distribute corrected records) is a sequence of channels, each made of

1. a text header; its first line names the data and the number of text lines,
   ``Corrected acceleration  (Format v01.20 with 13 text lines) ...``.  Line 5
   holds the network code (columns 26-27), the station code (29-34) and the
   station name (from column 41); a line ``Sta Chan  N: <azimuth> deg (Rcrdr
   Chan M) Location: <where>`` the channel and the sensor's place in the
   structure (the station code is also read from ``Code:NN-SSSSS``); the last line the values that stand for unknown (``-999, -999.0``);
2. an integer header, ``100 Integer-header values follow on 10 lines, Format=
   (10I8)``, fixed-width fields;
3. a real header, ``100 Real-header values follow on 17 lines, Format =
   (6F13.6)``;
4. comment lines, ``N Comment line(s) follow, each starting with a "|":``;
5. data sections, each introduced by a line such as ``  8000 acceleration pts,
   approx  40 secs, units=cm/sec2 (04), Format=(8F10.5)`` and followed by the
   values in fixed-width fields (acceleration, then velocity and displacement);
6. ``End-of-data for Chan  N acceleration``.

What is taken (header positions 1-based as in the format's tables):

=========================  ================================================
sampling interval          Real(62), ms
start time                 Int(40) year, Int(42) month, Int(43) day,
                           Int(44) hour, Int(45) minute, Real(30) second
station coordinates        Real(1) latitude, Real(2) longitude, Real(3) elevation
physical units             Int(3): 4 cm/s^2, 2 g, 10 Gal, 11 mg, 7 in/s^2;
                           else the ``units=`` of the data line
station channel number     Int(50), else the ``Sta Chan N`` of the text
sensor orientation         Int(54): 0-360 azimuth (degrees clockwise from
                           north), 400 up, 401 down, 402 vertical, 600
                           longitudinal, 601 tangential (relative to the
                           structure), 500/501 radial/transverse, 700/701 H1/H2
location in the structure  the text ``Location: ...``
=========================  ================================================

Only the acceleration of each channel is read, converted to m/s^2.  Vertical
channels get direction ``'z'`` (a ``down`` sensor's sign is flipped to +z),
longitudinal ``'x'`` and tangential ``'y'`` (the Record's axes along and across
the structure); a horizontal sensor with a compass azimuth gets ``''`` (its
axis relative to the structure is not in the file).  Azimuths, locations,
station and the channel numbers go to ``record.meta['cosmos']``.  Channels are
named ``ch<N>`` (``<station>_ch<N>`` when an archive holds several stations).
"""

from __future__ import annotations

import datetime as _dt
import re
import zipfile
from pathlib import Path

import numpy as np

from ._build import Raw, finish
from ._errors import ReadError
from ._limits import human, limit_text, resolve_max_bytes

__all__ = ["read_cosmos", "read_cosmos_zip", "parse_cosmos", "ORIENTATIONS"]

#: orientation codes of Int(54) other than a 0-360 azimuth
ORIENTATIONS = {400: "up", 401: "down", 402: "vertical", 500: "radial", 501: "transverse",
                600: "longitudinal", 601: "tangential", 700: "H1", 701: "H2", 2000: "other"}
_DIRECTION = {"up": "z", "down": "z", "vertical": "z", "longitudinal": "x", "tangential": "y"}
_PHYSICAL_UNITS = {4: "cm/s^2", 2: "g", 10: "Gal", 11: "mg", 7: "in/s^2", 1: None}

_FIRST = re.compile(r"\(Format\s+v\s*(\d+\.\d+)\s+with\s+(\d+)\s+text\s+lines\)", re.I)
_INT_HEAD = re.compile(r"^\s*(\d+)\s+Integer-header values follow on\s+(\d+)\s+lines?\s*,\s*"
                       r"Format\s*=\s*\(\s*(\d+)\s*I\s*(\d+)\s*\)", re.I)
_REAL_HEAD = re.compile(r"^\s*(\d+)\s+Real-header values follow on\s+(\d+)\s+lines?\s*,\s*"
                        r"Format\s*=\s*\(\s*(\d+)\s*[FEG]\s*(\d+)\.\d+\s*\)", re.I)
_COMMENTS = re.compile(r"^\s*(\d+)\s+Comment line", re.I)
_DATA = re.compile(r"^\s*(\d+)\s+(acceleration|velocity|displacement)\s+pts.*?Format\s*=\s*"
                   r"\(\s*(\d+)\s*[FEG]\s*(\d+)\.\d+\s*\)", re.I)
_DATA_UNITS = re.compile(r"units\s*=\s*([^,(]+?)\s*(?:\((\d+)\))?\s*,", re.I)
_CODE = re.compile(r"Code\s*:\s*([A-Za-z0-9_]{1,2})-([A-Za-z0-9_]+)")
_CHAN = re.compile(r"Chan\s+(\d+)\s*:\s*([-+]?\w+)")
_LOCATION = re.compile(r"Location\s*:\s*(.*?)\s*$", re.I)
_UNKNOWN = re.compile(r"unknown/unspecified\s*:\s*([-+]?\d+)\s*,\s*([-+]?[\d.]+)", re.I)


def _fields(lines, start, n_values, per_line, width, path, what):
    """``n_values`` numbers in fixed-width fields from ``lines[start:]``; (values, next line)."""
    n_lines = -(-n_values // per_line)
    if start + n_lines > len(lines):
        raise ReadError(f"line {len(lines)}: the file ends inside the {what} ({n_values} values "
                        f"on {n_lines} lines from line {start + 1}); the file is truncated", path)
    out = []
    for k in range(start, start + n_lines):
        line = lines[k].rstrip("\r\n")
        want = min(per_line, n_values - len(out))
        for j in range(want):
            cell = line[j * width:(j + 1) * width].strip()
            if not cell:
                raise ReadError(f"line {k + 1}: the {what} has {j} of the {want} values this "
                                "line should hold; the file is truncated or damaged", path)
            try:
                out.append(float(cell.replace("D", "E").replace("d", "e")))
            except ValueError:
                raise ReadError(f"line {k + 1}, columns {j * width + 1}-{(j + 1) * width}: "
                                f"{cell!r} in the {what} is not a number", path) from None
    return np.asarray(out), start + n_lines


def _channel(lines, k, path) -> tuple[dict, int]:
    """Parse the channel starting at line ``k``; returns (channel, next line)."""
    m = _FIRST.search(lines[k])
    if not m:
        raise ReadError(f"line {k + 1}: {lines[k].strip()[:60]!r} does not start a COSMOS "
                        "channel (expected '... (Format v01.20 with 13 text lines) ...')", path)
    n_text = int(m.group(2))
    text = [ln.rstrip("\r\n") for ln in lines[k:k + n_text]]
    if len(text) < n_text:
        raise ReadError(f"line {len(lines)}: the file ends inside the text header", path)
    unknown_i, unknown_r = -999, -999.0
    for ln in text:
        u = _UNKNOWN.search(ln)
        if u:
            unknown_i, unknown_r = int(u.group(1)), float(u.group(2))
    j = k + n_text
    mi = _INT_HEAD.match(lines[j]) if j < len(lines) else None
    if not mi:
        raise ReadError(f"line {j + 1}: expected the integer header line ('100 Integer-header "
                        "values follow on 10 lines, Format= (10I8)')", path)
    ints, j = _fields(lines, j + 1, int(mi.group(1)), int(mi.group(3)), int(mi.group(4)), path,
                      "integer header")
    mr = _REAL_HEAD.match(lines[j]) if j < len(lines) else None
    if not mr:
        raise ReadError(f"line {j + 1}: expected the real header line ('100 Real-header values "
                        "follow on 17 lines, Format = (6F13.6)')", path)
    reals, j = _fields(lines, j + 1, int(mr.group(1)), int(mr.group(3)), int(mr.group(4)), path,
                       "real header")
    mc = _COMMENTS.match(lines[j]) if j < len(lines) else None
    comments = []
    if mc:
        comments = [ln.rstrip("\r\n") for ln in lines[j + 1:j + 1 + int(mc.group(1))]]
        j += 1 + int(mc.group(1))
    acc, data_units, data_line = None, None, None
    while j < len(lines):
        line = lines[j]
        if line.lstrip().lower().startswith("end-of-data"):
            j += 1
            break
        md = _DATA.match(line)
        if not md:
            if not line.strip():
                j += 1
                continue
            raise ReadError(f"line {j + 1}: expected a data line ('8000 acceleration pts, ..., "
                            f"Format=(8F10.5)') or 'End-of-data', found {line.strip()[:60]!r}",
                            path)
        n, kind = int(md.group(1)), md.group(2).lower()
        values, j2 = _fields(lines, j + 1, n, int(md.group(3)), int(md.group(4)), path,
                             f"{kind} data")
        if kind == "acceleration":
            acc, data_line = values, j + 1
            mu = _DATA_UNITS.search(line)
            data_units = mu.group(1).strip() if mu else None
        j = j2
    else:  # no 'End-of-data' line
        raise ReadError(f"line {len(lines)}: the file ends before the 'End-of-data' line of "
                        "its last channel; the file is truncated", path)
    if acc is None:
        raise ReadError(f"line {k + 1}: the channel holds no acceleration data", path)

    def geti(i):  # 1-based, None when unknown
        v = int(ints[i - 1]) if i <= ints.size else unknown_i
        return None if v == unknown_i else v

    def getr(i):
        v = float(reals[i - 1]) if i <= reals.size else unknown_r
        return None if v == unknown_r else v

    station_line = text[4] if len(text) > 4 else ""
    code_m = _CODE.search(station_line)
    if code_m:
        network, station = code_m.group(1), code_m.group(2)
    else:
        station = station_line[28:34].strip() or None
        network = station_line[25:27].strip() or None
    chan_text = next((_CHAN.search(ln) for ln in text if _CHAN.search(ln)), None)
    location = next((_LOCATION.search(ln).group(1) for ln in text if _LOCATION.search(ln)), "")
    number = geti(50)
    if number is None and chan_text:
        number = int(chan_text.group(1))
    orient = geti(54)
    if orient is None and chan_text:
        word = chan_text.group(2)
        orient = int(word) if word.lstrip("+-").isdigit() else None
    code = geti(3)
    unit = _PHYSICAL_UNITS.get(code) if code is not None else None
    if unit is None:
        unit = _units_from_text(data_units)
    if unit is None:
        raise ReadError(f"line {data_line}: the units of channel {number} are not stated "
                        f"(Int(3) = {code}, data line units={data_units!r}); pass units='cm/s^2' "
                        "(or the right unit)", path)
    dt_ms = getr(62)
    if dt_ms is None or not dt_ms > 0:
        raise ReadError(f"line {k + 1}: channel {number} states no sampling interval (Real(62), "
                        "ms); pass fs=<Hz>", path)
    t0 = None
    y, mo, d, h, mi_ = (geti(i) for i in (40, 42, 43, 44, 45))
    sec = getr(30)
    if None not in (y, mo, d, h, mi_):
        try:
            t0 = _dt.datetime(y, mo, d, h, mi_) + _dt.timedelta(seconds=sec or 0.0)
        except (ValueError, OverflowError):
            t0 = None
    kind = ORIENTATIONS.get(orient) if orient is not None else None
    if orient is not None and 0 <= orient <= 360:
        kind = "azimuth"
    direction = _DIRECTION.get(kind, "")
    values = -acc if kind == "down" else acc
    return dict(number=number, station=station, network=network, location=location,
                orientation=orient, orientation_kind=kind, direction=direction, unit=unit,
                dt=dt_ms / 1000.0, values=values, t0=t0, flipped=kind == "down",
                lat=getr(1), lon=getr(2), elevation=getr(3), header=text[0].strip(),
                comments=len(comments), line=k + 1), j


def _units_from_text(u):
    if not u:
        return None
    s = u.lower().replace(" ", "")
    table = {"cm/sec2": "cm/s^2", "cm/s2": "cm/s^2", "cm/sec/sec": "cm/s^2", "cm/s/s": "cm/s^2",
             "g": "g", "gal": "Gal", "mg": "mg", "in/sec2": "in/s^2", "in/s/s": "in/s^2",
             "m/s2": "m/s^2", "m/sec2": "m/s^2"}
    return table.get(s)


def parse_cosmos(text: str, path) -> list[dict]:
    """Every channel of a COSMOS V2 text (see the module docstring), in file order."""
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise ReadError("the file is empty", path)
    out, k = [], 0
    while k < len(lines):
        if not lines[k].strip():
            k += 1
            continue
        ch, k = _channel(lines, k, path)
        out.append(ch)
    return out


def _raw(channels: list[dict], path, sources) -> Raw:
    dts = {round(c["dt"], 12) for c in channels}
    if len(dts) > 1:
        parts = ", ".join(f"ch{c['number']}: {c['dt'] * 1e3:g} ms" for c in channels)
        raise ReadError(f"the channels have different sampling intervals ({parts}); read them "
                        "separately with member= (one file per channel)", path)
    stations = {c["station"] for c in channels}
    names = []
    for c in channels:
        tag = f"ch{c['number']}" if c["number"] is not None else f"ch{len(names) + 1}"
        names.append(tag if len(stations) == 1 else f"{c['station']}_{tag}")
    meta = {"cosmos": {
        "station": [c["station"] for c in channels],
        "network": channels[0]["network"],
        "channels": [c["number"] for c in channels],
        "orientation": [c["orientation"] for c in channels],
        "orientation_kind": [c["orientation_kind"] for c in channels],
        "azimuth_deg": [c["orientation"] if c["orientation_kind"] == "azimuth" else None
                        for c in channels],
        "locations": [c["location"] for c in channels],
        "sign_flipped": [c["flipped"] for c in channels],
        "units_in_file": [c["unit"] for c in channels],
        "start_times": [None if c["t0"] is None else c["t0"].isoformat() for c in channels],
        "latitude": channels[0]["lat"], "longitude": channels[0]["lon"],
        "sources": sources,
    }}
    t0s = [c["t0"] for c in channels if c["t0"] is not None]
    return Raw(path=str(path), columns=[c["values"] for c in channels], names=names,
               units=[c["unit"] for c in channels], fs=1.0 / channels[0]["dt"],
               t0=min(t0s) if t0s else None, directions=[c["direction"] for c in channels],
               meta=meta)


def _order(channels):
    return sorted(channels, key=lambda c: (str(c["station"]), c["number"] if c["number"]
                                           is not None else 10 ** 9))


def read_cosmos(path, *, max_bytes=None, **common):
    """Read a COSMOS / CSMIP Volume-2 file (one or several channels) into a Record.

    Parameters
    ----------
    path : path-like
        A ``.v2`` file.
    max_bytes : int or str, optional
        Read limit (see :mod:`oma.io._limits`).
    **common
        The options every reader takes (``channels=``, ``units=``, ``fs=``, ...).
    """
    limit = resolve_max_bytes(max_bytes)
    size = Path(path).stat().st_size
    if size > limit:
        raise ReadError(f"the file is {human(size)}, more than the read limit: "
                        f"{limit_text(limit)}", path)
    text = Path(path).read_bytes().decode("latin-1")
    channels = _order(parse_cosmos(text, path))
    return finish(_raw(channels, path, [Path(path).name]), fmt="cosmos", **common)


def read_cosmos_zip(path, *, opener=None, max_bytes=None, members=None, **common):
    """Read the ``.v2`` files of a zip (one event, one file per channel) as one Record.

    ``members`` restricts the files read (default every ``.v2`` member).
    """
    limit = resolve_max_bytes(max_bytes)
    src = opener() if opener is not None else str(path)
    try:
        zf = zipfile.ZipFile(src)
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        raise ReadError(f"this is not a readable zip archive ({exc})", path) from None
    channels, sources, total = [], [], 0
    with zf:
        infos = [i for i in zf.infolist() if not i.is_dir()
                 and Path(i.filename).suffix.lower() in (".v2", ".v2c")
                 and not i.filename.startswith("__MACOSX")]
        if members is not None:
            infos = [i for i in infos if i.filename in members or Path(i.filename).name in members]
        if not infos:
            raise ReadError("the zip holds no COSMOS Volume-2 file (.v2)", path)
        for info in sorted(infos, key=lambda i: i.filename):
            total += info.file_size
            if total > limit:
                raise ReadError(f"the .v2 members declare {human(total)} once inflated, more than "
                                f"the read limit: {limit_text(limit)}", path)
            with zf.open(info) as fh:
                data = fh.read(limit + 1)
            if len(data) > limit:
                raise ReadError(f"member {info.filename!r} inflates to more than the read limit: "
                                f"{limit_text(limit)}", path)
            where = f"{path}!{info.filename}"
            channels.extend(parse_cosmos(data.decode("latin-1"), where))
            sources.append(info.filename)
    return finish(_raw(_order(channels), path, sources), fmt="cosmos", **common)
