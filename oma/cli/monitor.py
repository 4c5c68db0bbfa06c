"""``oma monitor RECORD... --out DIR``: many records of one bridge, tracks, alarms (on Dask)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

__all__ = ["add_parser", "run"]

_NAME = "oma monitor"


def _orders(text: str):
    try:
        parts = [int(v) for v in text.split(":")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--orders {text!r}: write LOW:HIGH or LOW:HIGH:STEP "
                                         "(integers), e.g. 2:60") from None
    if len(parts) == 2:
        parts.append(2)
    if len(parts) != 3 or parts[0] < 1 or parts[1] < parts[0] or parts[2] < 1:
        raise argparse.ArgumentTypeError(f"--orders {text!r}: write LOW:HIGH[:STEP] with "
                                         "1 <= LOW <= HIGH, e.g. 2:60")
    return range(parts[0], parts[1] + 1, parts[2])


def add_parser(subparsers) -> argparse.ArgumentParser:
    from .identify import METHODS     # the parser loads no numpy (see oma.cli)

    p = subparsers.add_parser(
        "monitor", help="monitor a bridge over many records: mode tracks, temperature, alarms",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description=(
            "Identify the modes of every record on a Dask cluster (a local one by default; the "
            "records are read in the workers), stream the results to Parquet, define mode "
            "tracks on the training records (frequency and MAC), fit the environmental model "
            "(frequency on temperature with a freezing kink, or principal components without "
            "--temperature), and raise alarms from a Hotelling T^2 over the residuals of all "
            "tracks that stays above its training threshold (3 of 4 records). Writes "
            "DIR/modes.parquet, DIR/records.parquet, DIR/report.html and the figures as PNG."))
    p.add_argument("records", nargs="+", metavar="RECORD",
                   help="record files in any format oma reads (a shell glob is fine); the start "
                        "of each from its time stamps / t0, else from a file name such as "
                        "2026-01-10T04-00.csv.gz")
    p.add_argument("--out", "--report", dest="out", metavar="DIR", required=True,
                   help="output folder, a report folder of the convention: modes.parquet, "
                        "records.parquet, report.html and its figures (created)")
    p.add_argument("--temperature", metavar="FILE", default=None,
                   help="CSV with columns time (ISO) and temperature_degC, matched to each "
                        "record's start (default: none, output-only model)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--train-records", type=int, metavar="N", default=None,
                   help="the first N records define the normal state (default: the first "
                        "quarter of the records)")
    g.add_argument("--train-until", metavar="TIME", default=None,
                   help="records starting up to this ISO time define the normal state")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="address of a running Dask scheduler, e.g. tcp://host:8786 (its "
                        "workers must see the record files), or 'inprocess' for worker "
                        "threads in this process (default: a local cluster of --workers "
                        "processes)")
    p.add_argument("--workers", type=int, metavar="N", default=None,
                   help="local worker processes (default: one per core)")
    p.add_argument("--method", default="ssi-cov", choices=list(METHODS),
                   help="identification method")
    p.add_argument("--orders", type=_orders, metavar="LOW:HIGH[:STEP]", default=None,
                   help="model orders of the state-space methods (default: the method's)")
    p.add_argument("--freq-range", type=float, nargs=2, metavar=("LOW", "HIGH"), default=None,
                   help="band of interest, Hz (default: the whole record)")
    p.add_argument("--resume", action="store_true",
                   help="do not identify again the records already in DIR")
    p.add_argument("--no-report", action="store_true",
                   help="write the Parquet tables only (no report.html, no figures)")
    p.add_argument("--json", metavar="FILE", default=None,
                   help="write a summary (tracks, model, alarms, failures) as JSON ('-' = stdout)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="also print every failed record and every record with notes")
    return p


class _Progress:
    """``oma monitor: 120/200 records, 3.4 records/s, 2 failed`` every few seconds."""

    def __init__(self, quiet, every=3.0):
        self.quiet, self.every, self.last = quiet, every, -1e9
        self.first = None

    def __call__(self, done, total, failed, elapsed):
        if self.quiet:
            return
        now = time.perf_counter()
        if self.first is None:
            self.first = (now, done - 1)
        if now - self.last < self.every and done < total:
            return
        self.last = now
        t0, d0 = self.first
        rate = (done - d0) / max(now - t0, 1e-9) if done - d0 > 1 else float("nan")
        print(f"{_NAME}: {done}/{total} records, {rate:.2f} records/s, {failed} failed",
              file=sys.stderr, flush=True)


def _summary(res) -> dict:
    recs = res.records
    failed = recs[recs["error"] != ""]
    return {"records": int(len(recs)), "identified_now": res.n_identified,
            "resumed": res.n_resumed, "failed": int(len(failed)),
            "failures": [{"record": r, "error": e}
                         for r, e in zip(failed["record"], failed["error"])],
            "tracks": json.loads(res.tracks.to_json(orient="records")),
            "model": res.model,
            "alarm_records": int(recs["alarm"].sum()),
            "first_alarm": None if res.first_alarm is None else str(res.first_alarm),
            "out": str(res.out), "seconds": round(res.seconds, 2)}


def run(args) -> int:
    from ..monitor import SchedulerUnreachable
    from ..monitor import run as monitor_run

    out = Path(args.out)
    if args.json not in (None, "-"):
        jp = Path(args.json).resolve()
        if any(Path(r).resolve() == jp for r in args.records) or (
                args.temperature and Path(args.temperature).resolve() == jp):
            print(f"{_NAME}: error: --json {args.json} is one of the inputs; choose another file",
                  file=sys.stderr)
            return 2
    if args.workers is not None and args.workers < 1:
        print(f"{_NAME}: error: --workers {args.workers} must be >= 1", file=sys.stderr)
        return 2
    opts = {}
    if args.orders is not None:
        opts["orders"] = args.orders
    if args.freq_range is not None:
        opts["freq_range"] = tuple(args.freq_range)
    try:
        res = monitor_run(args.records, out=out, temperature=args.temperature,
                          train_records=args.train_records, train_until=args.train_until,
                          scheduler=args.scheduler,
                          workers=None if args.scheduler else args.workers,
                          method=args.method, resume=args.resume, identify_options=opts or None,
                          progress=_Progress(args.quiet), report=not args.no_report)
    except SchedulerUnreachable as exc:
        print(f"{_NAME}: error: {exc}", file=sys.stderr)
        return 2
    recs = res.records
    failed = recs[recs["error"] != ""]
    if args.verbose and not args.quiet:
        for r, e in zip(failed["record"], failed["error"]):
            print(f"{_NAME}: failed {r}: {e}", file=sys.stderr)
        noted = recs[(recs["notes"] != "") & (recs["error"] == "")]
        for r, n in zip(noted["record"], noted["notes"]):
            print(f"{_NAME}: note {r}: {n}", file=sys.stderr)
    if not args.quiet:
        tracks = ", ".join(f"{k}: {f:.3f} Hz" for k, f in zip(res.tracks["track"],
                                                              res.tracks["frequency_hz"]))
        first = res.first_alarm
        print(f"{_NAME}: {len(recs)} records ({res.n_identified} identified now, "
              f"{res.n_resumed} resumed, {len(failed)} failed) in {res.seconds:.1f} s; "
              f"tracks {tracks}", file=sys.stderr)
        print(f"{_NAME}: " + (f"ALARM from {first} ({int(recs['alarm'].sum())} alarm records)"
                              if first is not None else "no alarm"), file=sys.stderr)
        print(f"{_NAME}: wrote {out / 'modes.parquet'}, {out / 'records.parquet'}"
              + ("" if res.report is None else f", {res.report}"), file=sys.stderr)
    if args.json is not None:
        text = json.dumps(_summary(res), indent=2, default=str)
        if args.json == "-":
            print(text)
        else:
            Path(args.json).write_text(text + "\n", encoding="utf-8")
    return 0
