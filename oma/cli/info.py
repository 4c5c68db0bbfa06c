"""``oma info FILE... [--fs HZ] [--json]``: what a record holds, and what looks wrong in it.

For each file: channels, sampling rate, duration, units, min / max / RMS per
channel and the quality flags (dead, clipped, NaN channels) as a table, or with
``--json`` one JSON object per file, one per line::

    {"file": "ambient.csv", "format": "csv", "fs": 256.0, "n_samples": 153600,
     "n_channels": 8, "duration": 600.0, "t0": null, "channels": ["A1", ...],
     "units": ["m/s^2", ...], "directions": ["z", ...], "positions": [[2.5, -1.4, 0.0], ...],
     "assumed_units": [], "stats": {"A1": {"min": ..., "max": ..., "mean": ..., "rms": ...,
     "std": ...}, ...}, "quality": [{"channel": "A3", "kind": "clipped", "detail": "..."}]}

A file that cannot be read gives its error on stderr; the exit status is then 2
(after the other files have been reported).
"""

from __future__ import annotations

import datetime as _dt
import math
import sys
import warnings

from ._common import (add_json, add_out, add_quiet_verbose, add_read_options, check_outputs,
                      cli_advice, read_inputs, read_kwargs, write_text_output)

__all__ = ["add_parser", "run", "summarise"]


def add_parser(subparsers):
    p = subparsers.add_parser(
        "info", help="summarise record files: channels, fs, duration, units, stats, quality",
        description="Read each record file and print its channels, sampling rate, duration, "
                    "units, min/max/RMS per channel and quality flags (dead, clipped, NaN).")
    p.add_argument("files", nargs="*", metavar="FILE", help="record files (csv, asc, mat, h5, tdms, "
                   "uff, zip, gz)")
    add_out(p, help="write the table here (default: standard output)")
    add_json(p, flag_compatible=True,
             help="write one JSON object per file, one per line, to FILE.json ('-' or a bare "
                  "--json: standard output)")
    add_quiet_verbose(p)
    add_read_options(p, fs_help="sampling rate for files that do not store one (plain ASCII "
                                "matrices), Hz; files that store one keep theirs")
    return p


_JSON_SUFFIXES = (".json", ".jsonl", ".ndjson")


def _check_json_target(args) -> None:
    """The old flag form ``--json FILE...``: a bare ``--json`` took the first record as its value.

    A value without a JSON suffix (.json, .jsonl, .ndjson) is such a record:
    it goes back to the files, and the JSON goes to standard output (never
    over the record).
    """
    j = args.json
    if j is None or j == "-":
        return
    from pathlib import Path

    p = Path(j)
    if p.suffix.lower() not in _JSON_SUFFIXES:
        args.files = [j, *args.files]
        args.json = "-"


def _num(v):
    v = float(v)
    return v if math.isfinite(v) else None


def summarise(rec, path) -> dict:
    """The JSON-able summary of one Record that ``oma info --json`` prints."""
    import numpy as np

    stats = {}
    for name, x in zip(rec.channels, rec.data):
        good = x[np.isfinite(x)]
        if good.size:
            stats[name] = {"min": _num(good.min()), "max": _num(good.max()),
                           "mean": _num(good.mean()), "rms": _num(np.sqrt(np.mean(good**2))),
                           "std": _num(good.std())}
        else:
            stats[name] = {"min": None, "max": None, "mean": None, "rms": None, "std": None}
    t0 = rec.t0
    if isinstance(t0, _dt.datetime):
        t0 = t0.isoformat()
    elif t0 is not None:
        t0 = float(t0)
    return {
        "file": str(path),
        "format": rec.meta.get("format"),
        "fs": rec.fs,
        "n_samples": rec.n_samples,
        "n_channels": rec.n_channels,
        "duration": rec.duration,
        "t0": t0,
        "channels": list(rec.channels),
        "units": list(rec.units),
        "directions": list(rec.directions),
        "positions": [[_num(v) for v in p] for p in rec.positions.tolist()],
        "units_in_file": rec.meta.get("units_in_file"),
        "assumed_units": list(rec.meta.get("assumed_units", [])),
        "stats": stats,
        "quality": rec.quality().to_list(),
    }


def _g(v) -> str:
    return "-" if v is None else f"{v:.4g}"


def _table(s: dict) -> str:
    lines = [f"{s['file']} ({s['format']})",
             f"  fs {s['fs']:g} Hz, {s['n_samples']} samples, {s['duration']:.6g} s, "
             f"{s['n_channels']} channels" + (f", t0 {s['t0']}" if s["t0"] is not None else "")]
    flags = {}
    for q in s["quality"]:
        flags.setdefault(q["channel"], []).append(q["kind"])
    w = max([7] + [len(c) for c in s["channels"]])
    uw = max([4] + [len(u) for u in s["units"]])
    lines.append(f"  {'channel':<{w}}  {'unit':<{uw}}  dir  {'min':>10}  {'max':>10}  {'rms':>10}"
                 "  quality")
    for c, u, d in zip(s["channels"], s["units"], s["directions"]):
        st = s["stats"][c]
        lines.append(f"  {c:<{w}}  {u:<{uw}}  {d or '-':<3}  {_g(st['min']):>10}  "
                     f"{_g(st['max']):>10}  {_g(st['rms']):>10}  {','.join(flags.get(c, [])) or 'ok'}")
    if s["assumed_units"]:
        lines.append(f"  units not stated in the file, taken as m/s^2: {', '.join(s['assumed_units'])}")
    for q in s["quality"]:
        lines.append(f"  ! {q['channel']}: {q['kind']} ({q['detail']})")
    return "\n".join(lines)


def run(args) -> int:
    _check_json_target(args)
    if not args.files:
        raise ValueError("give at least one record file: oma info FILE [FILE ...]")
    check_outputs(args, inputs=[*args.files, *read_inputs(args)])
    from .._output import dumps_strict
    from ..io import QualityWarning, ReadError, read

    status = 0
    tables, lines = [], []
    for path in args.files:
        try:
            options = read_kwargs(args, path)
            fs = options.pop("fs", None)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", QualityWarning)  # shown as flags below
                try:
                    rec = read(path, **options)
                except ReadError:
                    if fs is None:
                        raise
                    # --fs is for files that do not store a rate; files that do keep theirs
                    rec = read(path, fs=fs, **options)
        except (ReadError, ValueError, TypeError) as exc:
            msg = cli_advice(str(exc))
            if len(args.files) == 1:
                raise ValueError(msg) from None  # the dispatcher: message, status 2
            print(f"oma info: error: {msg}", file=sys.stderr)
            status = 2
            continue
        s = summarise(rec, path)
        if args.json is not None:
            lines.append(dumps_strict(s))
        if args.json is None or args.out:
            tables.append(_table(s))
    if lines:
        write_text_output(args.json, "\n".join(lines))
    if tables:
        write_text_output(args.out, "\n\n".join(tables))
    return status
