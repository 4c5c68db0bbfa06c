"""``oma damping FILE...``: damping from the free decay after each train passage."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from ._common import (HelpFormatter, add_json, add_out, add_plot, add_quiet_verbose,
                      add_read_options, check_outputs, cli_advice, human_stream, read_inputs,
                      read_kwargs, save_figure, write_json_output, write_text_output)

__all__ = ["add_parser", "run"]

_METHODS = ["prony", "matrix_pencil", "era", "log_decrement", "all"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "damping", help="damping ratios from the free decay after train passages",
        formatter_class=HelpFormatter,
        description=(
            "For each passage record: find the free decay (after --t-exit, from --t-entry and "
            "--speed with --span and --train-length, from the energy envelope, or from the "
            "first sample with --free-decay / --t-exit 0), band-filter the record around each "
            "mode (Chebyshev II, zero phase), and fit damped sinusoids jointly over the "
            "channels that pass the record's quality check. Without --band, one band is put "
            "around each spectral peak of the free decay, never on an electrical line "
            "(16.7, 50, 60 Hz and harmonics) nor on a line already present before the train. "
            "Every fit carries a standard deviation (over later start times and single "
            "channels) and a quality flag good / uncertain / bad with its reasons. Prints one "
            "row per passage and mode, then the mean per mode over the fits not rated bad."))
    p.add_argument("files", nargs="+", metavar="FILE", help="passage records (any format "
                   "oma reads: csv, asc, mat, h5, tdms, uff, zip, gz)")
    p.add_argument("--band", nargs=2, type=float, metavar=("LOW", "HIGH"), default=None,
                   help="one frequency band, Hz, holding --modes modes (default: automatic "
                        "bands)")
    p.add_argument("--modes", type=int, metavar="N", default=None,
                   help="modes to fit: in --band (default 1), or the N strongest spectral "
                        "peaks (default: every peak)")
    p.add_argument("--t-exit", type=float, nargs="+", metavar="SECONDS", default=None,
                   help="last axle off the span, s from the record start (one value, or one "
                        "per file); 0 = a free decay from the first sample (default: from the energy envelope)")
    p.add_argument("--t-entry", type=float, nargs="+", metavar="SECONDS", default=None,
                   help="first axle on the span, s (one value, or one per file)")
    p.add_argument("--free-decay", action="store_true",
                   help="the records are free decays from their first sample (impact or "
                        "release test)")
    p.add_argument("--speed", type=float, nargs="+", metavar="M/S", default=None,
                   help="train speed, m/s (one value, or one per file)")
    p.add_argument("--span", type=float, metavar="M", default=None, help="span length, m")
    p.add_argument("--train-length", type=float, metavar="M", default=None,
                   help="first to last axle, m (with --t-entry, --speed and --span gives "
                        "t_exit)")
    p.add_argument("--margin", type=float, default=0.0, metavar="SECONDS",
                   help="seconds skipped after t_exit")
    p.add_argument("--method", default="prony", choices=_METHODS,
                   help="fit of the free decay; 'all' runs every method side by side and "
                        "flags a spread of the damping ratios above 30 %% (default: prony)")
    p.add_argument("--modal-set", metavar="FILE", default=None,
                   help="identified modes (JSON or HDF5 written by oma identify): a fit more "
                        "than 3 %% from every mode is rated uncertain")
    p.add_argument("--lines", nargs="+", metavar="HZ", default=["16.7", "50", "60"],
                   help="electrical line frequencies kept out of the automatic bands, with "
                        "their harmonics (odd ones below 40 Hz); 'none' for none")
    p.add_argument("--keep-flagged", action="store_true",
                   help="fit channels that the quality check flags (dead, clipped, spikes) too")
    add_read_options(p, fs_help="sampling rate, Hz, for files that do not state it")
    add_out(p, help="write the table to this CSV file")
    add_plot(p, help="write the fitted decays over the measured ones (.png, .pdf, .svg)")
    add_json(p, help="write the table and the notes as strict JSON ('-' for standard output)")
    add_quiet_verbose(p)
    return p


def _per_file(values, n, name):
    if values is None:
        return [None] * n
    if len(values) == 1:
        return list(values) * n
    if len(values) != n:
        raise ValueError(f"--{name} has {len(values)} values for {n} files; give one value "
                         "or one per file")
    return list(values)


def _cli_advice(msg: str) -> str:
    """The library's advice in the words of the command line (--fs, --t-exit, ...)."""
    msg = re.sub(r"(e\.g\. )?read\(path, fs=<?Hz>?\)", "--fs HZ", msg)
    msg = cli_advice(msg)
    msg = re.sub(r"\bgive t_exit\b", "give --t-exit", msg)
    msg = re.sub(r"give t_entry/t_exit", "give --t-entry/--t-exit", msg)
    msg = msg.replace("t_exit=0 or free_decay=True", "--t-exit 0 or --free-decay")
    return msg


def run(args) -> int:
    import pandas as pd

    from ..damping import PassageDamping, damping_table, passage_damping
    from ..io import ReadError, read

    # with --json - the JSON owns stdout: the table and notes go to stderr
    stream = human_stream(args)
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, file=stream))
    check_outputs(args, inputs=[*args.files, args.modal_set, *read_inputs(args)])
    n = len(args.files)
    t_exit = _per_file(args.t_exit, n, "t-exit")
    t_entry = _per_file(args.t_entry, n, "t-entry")
    speed = _per_file(args.speed, n, "speed")
    if args.free_decay and any(v not in (None, 0.0) for v in t_exit + t_entry):
        raise ValueError("--free-decay analyses the record from its first sample; leave out "
                         "--t-exit and --t-entry (or give --t-exit 0)")
    modes = None
    if args.modal_set:
        from ..core.modal_set import ModalSet

        if not Path(args.modal_set).exists():
            raise FileNotFoundError(f"--modal-set {args.modal_set}: no such file")
        modes = ModalSet.load(args.modal_set)
    if [v.lower() for v in args.lines] == ["none"]:
        lines = ()
    else:
        try:
            lines = tuple(float(v) for v in args.lines)
        except ValueError:
            raise ValueError(f"--lines {' '.join(args.lines)}: give frequencies in Hz, e.g. "
                             "--lines 16.7 50, or --lines none") from None
    results = []
    for i, f in enumerate(args.files):
        path = Path(f)
        try:
            if not path.exists():
                raise FileNotFoundError(f"{f}: no such file")
            try:
                rec = read(path, **read_kwargs(args, path))
            except ReadError as exc:
                raise ValueError(_cli_advice(str(exc))) from None
            res = passage_damping(rec, band=args.band, n_modes=args.modes, method=args.method,
                                  t_entry=t_entry[i], t_exit=t_exit[i], speed=speed[i],
                                  span=args.span, train_length=args.train_length,
                                  margin=args.margin, free_decay=args.free_decay,
                                  exclude_flagged=not args.keep_flagged, modes=modes,
                                  lines=lines,
                                  name=str(f), on_error="record")
        except (ValueError, KeyError, FileNotFoundError) as exc:
            msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
            res = PassageDamping(None, [], [], [], str(f), speed[i], float("nan"),
                                 {"method": args.method}, (), msg)
        if res.error:
            res = PassageDamping(res.segments, [], [], [], res.name, res.speed, float("nan"),
                                 dict(res.meta), res.notes, _cli_advice(res.error),
                                 res.excluded)
            print(f"oma damping: {f}: {res.error}", file=sys.stderr)
        results.append(res)
    if not any(r.ok for r in results):
        if n == 1:
            raise ValueError(f"{args.files[0]}: {results[0].error}")
        raise ValueError(f"none of the {n} passages gave a damping estimate (see the messages "
                         "above)")
    table = damping_table(results)
    cols = ["file", "passage", "speed", "peak_acceleration", "mode", "frequency_hz",
            "damping_ratio", "damping_std", "frequency_std", "quality", "method",
            "method_spread", "reasons", "error", "channel", "band_low", "band_high", "t_free",
            "t_fit", "t_end", "residual", "n_fits", "uncertainty", "excluded_channels", "notes",
            "n"]
    table = table[[c for c in cols if c in table.columns]]
    if not args.quiet:
        show = table[["file", "passage", "mode", "frequency_hz", "damping_ratio",
                      "damping_std", "quality", "method", "residual"]].copy()
        show["file"] = [Path(str(v)).name for v in show["file"]]
        show.insert(4, "damping_%", 100 * show.pop("damping_ratio"))
        show.insert(5, "std_%", 100 * show.pop("damping_std"))
        with pd.option_context("display.width", 200, "display.max_columns", 20):
            say(show.to_string(index=False, float_format=lambda v: f"{v:.3f}",
                               na_rep="-"))
        for res in results:
            s = res.segments
            if s is not None:
                how = {"envelope": ", estimated from the energy envelope",
                       "free_decay": ", a pure free decay: from the blow of an impact, else the first sample"}.get(s.method, "")
                say(f"# {res.name}: free decay {s.t_free:.3f}-{s.t_end:.3f} s ({s.method}{how})")
            if res.excluded:
                say(f"# {res.name}: channels left out: {', '.join(res.excluded)}")
            if args.verbose:
                for note in res.notes:
                    say(f"#   {note}")
                for e in res.estimates:
                    for r in e.reasons:
                        say(f"#   {e.method} {', '.join(f'{f:.2f}' for f in e.frequency_hz)} "
                            f"Hz ({e.quality}): {r}")
        if not args.verbose and any(r.notes for r in results):
            say("# bands or channels were skipped; -v lists why")
    if args.out:
        write_text_output(args.out, table.to_csv(index=False))
        if args.out != "-":
            say(f"wrote {args.out}")
    if args.json:
        doc = {"rows": [{k: (None if v is pd.NA else v) for k, v in row.items()}
                        for row in table.astype(object).to_dict(orient="records")],
               "passages": [{"file": r.name, "error": r.error, "notes": list(r.notes),
                             "excluded_channels": list(r.excluded),
                             "t_free": None if r.segments is None else r.segments.t_free,
                             "t_end": None if r.segments is None else r.segments.t_end,
                             "segmentation": None if r.segments is None else r.segments.method}
                            for r in results]}
        write_json_output(args.json, doc)
        if args.json != "-":
            say(f"wrote {args.json}")
    if args.plot:
        from ..plot.damping import plot_passage_damping

        fig, _ = plot_passage_damping(results)
        save_figure(fig, args.plot, dpi=110)
        say(f"wrote {args.plot}")
    return 0
