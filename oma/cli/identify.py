"""``oma identify FILE --method {era,ssi-cov,ssi-data,fdd,efdd,okid-era}``: modes of a record.

Writes the automatically selected modes, sorted by frequency, as strict JSON
(to ``-o/--out`` and/or ``--json FILE``, else standard output; ``-`` is
standard output)::

    {"method": "ssi-cov", "file": "ambient.csv", "fs": 256.0, "channels": [...],
     "modes": [{"frequency_hz": 6.001, "damping_ratio": 0.0141,
                "shape": {"A1": 0.71, ...}, "shape_imag": {...},
                "frequency_std": ..., "damping_std": ..., "n_poles": 49, "mpc": 0.999}, ...],
     "orders": [2, 120, 2], "meta": {...}}

``--stream`` (HDF5, ssi-cov / era) accumulates the correlations chunk by chunk
(``--chunk-seconds``) from the dataset without loading the record, for records of
many hours; memory stays that of one chunk.

``--method okid-era --inputs CH [CH ...]`` identifies input-output: the named
channels hold the measured input (ground motion at the foundation, a
drop-weight force), the others the response.

``--plot FILE.png`` saves the stabilisation diagram (state-space methods; the
ANPSD behind it) or the singular values with the picked peaks (FDD / EFDD).
Every option of :func:`oma.io.read` is an option here (``--time-column``,
``--channels``, ``--units``, ``--member``, ``--fill-gaps``, ...).  Outputs are
checked before the record is read.  Progress over the model orders goes to
stderr.
"""

from __future__ import annotations

import re
import sys

from ._common import (add_json, add_out, add_plot, add_quiet_verbose, add_read_options,
                      check_outputs, cli_advice, read_inputs, read_kwargs, save_figure, say,
                      write_json_output)

__all__ = ["add_parser", "run", "parse_orders", "cli_message", "METHODS"]

#: methods of ``--method`` (okid-era needs ``--inputs``)
METHODS = ["era", "ssi-cov", "ssi-data", "fdd", "efdd", "okid-era"]

# the library's advice about the sampling rate ("pass fs=<Hz>, e.g. read(path, fs=40.0)")
# in the words of the command line ("give --fs HZ, e.g. --fs 40.0")
_FS_PHRASES = [
    (re.compile(r"e\.g\. read\([^)]*fs=([0-9.]+)\)"), r"e.g. --fs \1"),
    (re.compile(r"\b(pass|give)( a valid| the right rate with)? fs=<Hz>"), r"give\2 --fs HZ"),
    (re.compile(r"\b(pass|give)( a valid| the right rate with)? fs=(?![0-9])"), r"give\2 --fs HZ"),
    (re.compile(r"\bdrop fs=(?![0-9])"), "drop --fs"),
    (re.compile(r"\bfs=([0-9.]+) was passed"), r"--fs \1 was given"),
    (re.compile(r"\bfs=([0-9.]+) was\b"), r"--fs \1 was"),
    (re.compile(r"e\.g\. fs=([0-9.]+)"), r"e.g. --fs \1"),
    (re.compile(r"\bfs=(\S+) must be"), r"--fs \1 must be"),
]


def cli_message(message: str) -> str:
    """Rephrase the library's ``fs=`` advice for the command line (``--fs HZ``)."""
    for pattern, repl in _FS_PHRASES:
        message = pattern.sub(repl, message)
    return cli_advice(message)


def parse_orders(text: str):
    """'2:120' -> range(2, 121, 2); '2:120:4' -> step 4; '40' -> range(2, 41, 2)."""
    parts = text.split(":")
    try:
        nums = [int(p) for p in parts]
    except ValueError:
        raise ValueError(f"--orders {text!r} must be START:STOP[:STEP] integers, e.g. 2:120") from None
    if len(nums) == 1:
        return range(2, nums[0] + 1, 2)
    if len(nums) not in (2, 3):
        raise ValueError(f"--orders {text!r} must be START:STOP[:STEP], e.g. 2:120")
    start, stop = nums[0], nums[1]
    step = nums[2] if len(nums) == 3 else 2
    if start < 1 or stop < start or step < 1:
        raise ValueError(f"--orders {text!r} needs 1 <= START <= STOP and STEP >= 1")
    return range(start, stop + 1, step)


def _pair(text: str, name: str):
    try:
        a, b = (float(v) for v in text.split(":"))
    except ValueError:
        raise ValueError(f"{name} {text!r} must be LOW:HIGH in Hz, e.g. 0.5:20") from None
    return a, b


def add_parser(subparsers):
    p = subparsers.add_parser(
        "identify", help="identify modes of an ambient record (SSI, ERA, FDD, EFDD, OKID-ERA)",
        description="Identify frequencies, damping ratios and mode shapes of an ambient record "
                    "and write the automatically selected modes as JSON. With --method okid-era "
                    "and --inputs, the measured input channels (ground motion, a force) are used "
                    "for input-output identification.")
    p.add_argument("file", metavar="FILE", help="record file (csv, asc, mat, h5, tdms, uff, zip, gz)")
    p.add_argument("--method", default="ssi-cov", choices=METHODS,
                   help="identification method")
    p.add_argument("--inputs", nargs="+", default=None, metavar="CH",
                   help="okid-era: the channels that hold the measured input (the others are "
                        "the responses)")
    p.add_argument("--orders", default="2:120", metavar="START:STOP[:STEP]",
                   help="model orders of the state-space methods (step 2 if omitted)")
    p.add_argument("--reference-orders", default="2:120", metavar="START:STOP[:STEP]|asked",
                   help="orders whose stable poles decide the modes, whatever --orders is "
                        "(modes that only --orders finds are added as 'uncertain'); 'asked': "
                        "decide on --orders itself")
    p.add_argument("--freq-range", default=None, metavar="LOW:HIGH",
                   help="band of interest, Hz (default: the whole band)")
    p.add_argument("--frequencies", default=None, metavar="F1,F2,...",
                   help="manual selection: one mode near each frequency, Hz (default: automatic)")
    p.add_argument("--ref-channels", default=None, metavar="A,B,...",
                   help="reference channels of the state-space methods (default: all channels)")
    p.add_argument("--block-rows", type=int, default=None, metavar="I",
                   help="block rows of the Hankel matrix (default: from the lowest frequency and "
                        "the highest order)")
    add_out(p, metavar="modes.json", help="write the modes JSON here (default: standard output)")
    add_json(p, help="write the modes JSON here too ('-' for standard output)")
    add_plot(p, metavar="stab.png",
             help="save the stabilisation diagram (or the singular values for FDD/EFDD)")
    p.add_argument("--stream", action="store_true",
                   help="HDF5 only, ssi-cov / era: accumulate the correlations chunk by chunk "
                        "without loading the record (for records of many hours)")
    p.add_argument("--chunk-seconds", type=float, default=600.0, metavar="S",
                   help="chunk length for --stream, s")
    add_quiet_verbose(p)
    add_read_options(p, fs_help="sampling rate for files that do not store one, Hz")
    return p


def _stream(args, orders, freq_range, freqs, refs, progress):
    """Correlations accumulated from an HDF5 dataset, then poles, stabilisation, selection."""
    import numpy as np

    from ..identify import era, select_modes, ssi_cov, stabilization
    from ..identify._common import lags_needed
    from ..io import ReadError, open_dataset_safely
    from ..signal.correlation import correlation_from_chunks, resolve_ref_channels

    if args.method not in ("ssi-cov", "era"):
        raise ValueError(f"--stream works with --method ssi-cov or era, not {args.method!r}")

    name = args.dataset or "data"
    with open_dataset_safely(args.file, name,
                             allow_external=bool(getattr(args, "allow_external", False))) as ds:
        if ds.ndim != 2:
            raise ReadError(f"dataset {name!r} has shape {ds.shape}; --stream needs 2-D",
                            args.file)
        transposed = ds.shape[0] > ds.shape[1]
        n_ch, n = (ds.shape[1], ds.shape[0]) if transposed else ds.shape
        attrs = ds.attrs
        fs = args.fs if args.fs is not None else (float(np.asarray(attrs["fs"]).reshape(-1)[0])
                                                  if "fs" in attrs else None)
        if fs is None:
            raise ValueError("the dataset has no 'fs' attribute; give --fs HZ")
        names = ([v.decode() if isinstance(v, bytes) else str(v) for v in attrs["channels"]]
                 if "channels" in attrs else [f"ch{i}" for i in range(n_ch)])
        positions = np.asarray(attrs["positions"]) if "positions" in attrs else None
        n_refs = resolve_ref_channels(names, refs).size
        f_low = None
        if args.block_rows is None:
            # the block rows from the record, as for a record in memory: the lowest
            # frequency of interest from a first chunk (a few minutes)
            from ..core import Record
            from ..identify.settings import lowest_frequency_of_interest

            m = min(n, max(int(min(args.chunk_seconds, 600.0) * fs), 256))
            first = np.asarray(ds[:m] if transposed else ds[:, :m], dtype=np.float64)
            try:
                f_low = lowest_frequency_of_interest(
                    Record(first.T if transposed else first, fs, channels=names), freq_range)
            except ValueError:
                f_low = None
        max_lag, i = lags_needed(args.method, orders, n_ch, n_refs, args.block_rows,
                                 fs=fs, f_low=f_low, n_samples=n)
        step = max(int(args.chunk_seconds * fs), 2 * max_lag)
        n_chunks = -(-n // step)

        def chunks():
            for k, a in enumerate(range(0, n, step)):
                block = ds[a:a + step] if transposed else ds[:, a:a + step]
                if not args.quiet:
                    sys.stderr.write(f"\rcorrelations: chunk {k + 1}/{n_chunks} "
                                     f"({min(a + step, n) / fs / 3600:.2f} h)")
                    sys.stderr.flush()
                yield np.asarray(block.T if transposed else block, dtype=np.float64)
            if not args.quiet:
                sys.stderr.write("\n")

        corr = correlation_from_chunks(chunks(), fs=fs, max_lag=max_lag, channels=names,
                                       ref_channels=refs, positions=positions)
    if args.method == "ssi-cov":
        poles = ssi_cov(corr, n_block_rows=i, orders=orders, progress=progress)
    else:
        poles = era(corr, n_block_rows=i, orders=orders, progress=progress)
    stab = stabilization(poles, freq_range=freq_range)
    modes = select_modes(stab, frequencies=freqs)
    if modes.n_modes == 0:
        raise ValueError(f"{args.method}: no stable physical mode found; try higher orders, "
                         "another --freq-range or --frequencies")
    return modes, stab, fs, n


def _check_inputs_option(args):
    if args.method == "okid-era" and not args.inputs:
        raise ValueError("--method okid-era needs the measured input channels: give --inputs CH "
                         "[CH ...] (oma info FILE lists the channels)")
    if args.inputs and args.method != "okid-era":
        raise ValueError(f"--inputs is for --method okid-era (input-output identification), not "
                         f"--method {args.method}: drop --inputs or use --method okid-era")
    if args.stream and args.method not in ("ssi-cov", "era"):
        raise ValueError(f"--stream works with --method ssi-cov or era, not {args.method!r}")


def _reference(text: str):
    """``--reference-orders``: 'asked' -> None (decide on --orders), else a range."""
    if text.strip().lower() == "asked":
        return None
    try:
        return parse_orders(text)
    except ValueError as exc:
        raise ValueError(str(exc).replace("--orders", "--reference-orders")
                         + " (or 'asked')") from None


def _identify(record, args, orders, freq_range, freqs, refs, progress):
    from ..identify.auto import run_identification

    extra = {}
    if args.method == "okid-era":
        missing = [c for c in args.inputs if c not in record.channels]
        if missing:
            raise ValueError(f"--inputs {' '.join(missing)}: not channel(s) of {args.file}; its "
                             f"channels are {', '.join(record.channels)}")
        extra["inputs"] = list(args.inputs)
        from ..identify import auto

        if "okid-era" not in getattr(auto, "METHODS", ()):
            raise ValueError("--method okid-era is not available in this version of the "
                             "identifier (input-output identification); use --method ssi-cov "
                             "on the response channels (--channels) meanwhile")
    try:
        if args.method not in ("fdd", "efdd", "okid-era"):
            extra["reference_orders"] = _reference(args.reference_orders)
        return run_identification(record, args.method, orders=orders, freq_range=freq_range,
                                  frequencies=freqs, n_block_rows=args.block_rows,
                                  ref_channels=refs, progress=progress, **extra)
    except TypeError as exc:
        if "inputs" in str(exc):
            raise ValueError(f"--inputs: the identifier does not take measured inputs for "
                             f"--method {args.method} ({exc})") from None
        raise


def run(args) -> int:
    if not args.stream and str(args.file).lower().endswith(".gz"):
        from .._gunzip import inflate_ahead

        inflate_ahead(args.file)   # beside the imports below (numpy, the readers)
    _check_inputs_option(args)
    # outputs before any work: never an input, never the same file twice
    check_outputs(args, inputs=[args.file, *read_inputs(args)])
    orders = parse_orders(args.orders)
    _reference(args.reference_orders)           # a bad value fails before the record is read
    freq_range = None if args.freq_range is None else _pair(args.freq_range, "--freq-range")
    freqs = None
    if args.frequencies:
        try:
            freqs = [float(v) for v in args.frequencies.split(",")]
        except ValueError:
            raise ValueError(f"--frequencies {args.frequencies!r} must be numbers separated by "
                             "commas, e.g. 1.2,3.9") from None
    refs = None if not args.ref_channels else args.ref_channels.split(",")

    from ..identify._common import progress_printer
    from ..io import read

    progress = None if args.quiet else progress_printer(f"oma identify: {args.method}")
    record = None
    if args.stream:
        modes, stab, fs, n_samples = _stream(args, orders, freq_range, freqs, refs, progress)
    else:
        opts = read_kwargs(args, args.file)
        try:
            record = read(args.file, **opts)
        except ValueError as exc:  # ReadError too; its message already names the file
            text = cli_message(str(exc))
            if text == str(exc):
                raise
            raise ValueError(text) from None
        fs, n_samples = record.fs, record.n_samples
        say(f"{args.file}: {record.n_channels} channels x {record.n_samples} samples at "
            f"{record.fs:g} Hz, method {args.method}")
        modes, stab = _identify(record, args, orders, freq_range, freqs, refs, progress)
    d = modes.to_dict()
    mpc = list(modes.meta.get("mpc", []))
    for i, m in enumerate(d["modes"]):
        if i < len(mpc):
            m["mpc"] = mpc[i]
    out = {"method": args.method, "file": str(args.file), "fs": fs,
           "n_samples": n_samples, "channels": d["channels"], "modes": d["modes"],
           "orders": None if args.method in ("fdd", "efdd")
           else [orders.start, orders.stop - 1, orders.step],
           "freq_range": None if freq_range is None else list(freq_range),
           "positions": d["positions"], "meta": d["meta"]}
    if args.method == "okid-era":
        out["inputs"] = list(args.inputs)
    if args.out or not args.json:
        write_json_output(args.out, out)
    if args.json:
        write_json_output(args.json, out)
    if args.plot:
        from ..signal.spectral import anpsd

        if stab is not None:
            from ..plot.stabilization import plot_stabilization

            fig, _ = plot_stabilization(stab, spectrum=None if record is None else anpsd(record),
                                        modes=modes, freq_range=freq_range)
        else:
            from ..identify.fdd import fdd_svd
            from ..plot.spectra import plot_singular_values

            fig, _ = plot_singular_values(fdd_svd(record), modes=modes)
        save_figure(fig, args.plot, dpi=110)
    import numpy as np

    n = modes.n_modes
    fstd = np.asarray(getattr(modes, "frequency_std", np.full(n, np.nan)), dtype=float)
    zstd = np.asarray(getattr(modes, "damping_std", np.full(n, np.nan)), dtype=float)
    mpc = np.asarray(getattr(modes, "mpc", np.full(n, np.nan)), dtype=float)
    quality = tuple(getattr(modes, "quality", ()) or ("",) * n)
    say("   f (Hz)    std f    zeta (%)  std zeta    MPC   poles  quality")
    for k in range(n):
        say(f"  {modes.frequency_hz[k]:8.4f}  {fstd[k]:7.4f}  {100 * modes.damping_ratio[k]:8.3f}"
            f"  {100 * zstd[k]:8.3f}  {mpc[k]:5.2f}  {int(modes.n_poles[k]):5d}  "
            f"{quality[k] or '-'}")
    return 0
