"""Helpers shared by the subcommands: the command-line convention in one place.

Every command keeps one convention (shown in ``oma --help``)::

    -o/--out FILE    the main output file
    --report DIR     a report folder (owned by oma: see oma._output.ReportFolder)
    --json FILE      machine output; "--json -" writes it to standard output
    --plot FILE      one figure
    -q/--quiet, -v/--verbose

Use the ``add_*`` functions in ``add_parser`` and, at the start of ``run``,
:func:`check_outputs` (before any computation: it refuses an output that is an
input of the run, the same file twice, a folder for a file, a file for a
folder, an unwritable place, with exit status 2).  Then write with
:func:`write_text_output`, :func:`write_json_output`, :func:`save_figure` (all
atomic) and :func:`report_folder`.  Messages go through :func:`say` /
:func:`note` / :class:`Progress`, which start with the running command's name
(``oma identify: ...``) and obey ``-q`` / ``-v``.

Record-reading options (``--fs``, ``--layout``, ``--channels``, ``--units``,
``--time-column``, ...) are added by :func:`add_read_options` and turned into
keyword arguments of :func:`oma.io.read` by :func:`read_kwargs`.
"""

from __future__ import annotations

import argparse
import functools
import logging
import re
import sys
import time
from contextlib import contextmanager

__all__ = ["Progress", "HelpFormatter", "CONVENTION", "add_out", "add_json", "add_report",
           "add_plot", "add_force", "add_quiet_verbose", "add_read_options", "read_kwargs",
           "read_inputs", "check_outputs", "write_text_output", "write_json_output",
           "save_figure", "report_folder", "say", "note", "command_name", "cli_logging",
           "LOGGER_NAME", "cli_advice", "scenario_inputs", "human_stream"]

#: name of the logger the command messages go to
LOGGER_NAME = "oma.cli"

CONVENTION = """\
every command keeps one convention:
  -o/--out FILE    main output file
  --report DIR     report folder (owned by oma; --force for a folder oma did not write)
  --json FILE      machine output, strict JSON (--json - writes to standard output)
  --plot FILE      one figure
  -q/--quiet       errors only;   -v/--verbose   more detail
  -V/--version     (top level)
Outputs are checked before any work: an output that is one of the run's inputs, or
the same file twice, is refused (exit 2); files are written atomically. Bad input
exits 2 with one line on stderr. "oma COMMAND --help" lists a command's options."""

_state = {"command": None}


def command_name() -> str:
    """``'oma <command>'`` of the running command (``'oma'`` outside one)."""
    c = _state["command"]
    return f"oma {c}" if c else "oma"


# ----------------------------------------------------------------------------- help
_TICKS = re.compile(r"``([^`]*)``")


class HelpFormatter(argparse.HelpFormatter):
    """Shows every option's default (unless the help already says it) and drops ``backticks``.

    Defaults of None and False (flags) are not shown: the help text says what
    happens then.
    """

    def _get_help_string(self, action):
        text = _TICKS.sub(r"\1", action.help or "")
        if "%(default)" in text or "default" in text.lower():
            return text
        d = action.default
        if (d is None or d is False or d is argparse.SUPPRESS or d == []
                or isinstance(action, (argparse._HelpAction, argparse._VersionAction,
                                       argparse._CountAction))):
            return text
        if action.option_strings or action.nargs in ("?", "*"):
            text += " (default: %(default)s)"
        return text

    def _format_text(self, text):
        return super()._format_text(_TICKS.sub(r"\1", text) if text else text)

    def _fill_text(self, text, width, indent):
        if "\n" in text.strip("\n"):  # laid out by hand (the epilog): keep the lines
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


# ----------------------------------------------------------------------------- options
def add_out(p, *, metavar="FILE", help="main output file", required=False, default=None):
    """``-o/--out FILE``: the main output file (``args.out``)."""
    p.add_argument("-o", "--out", metavar=metavar, default=default, required=required,
                   help=help)


def add_json(p, *, help="write the machine-readable JSON here ('-' for standard output)",
             flag_compatible=False):
    """``--json FILE|-``: machine output (``args.json``; ``'-'`` = stdout).

    With ``flag_compatible=True`` a bare ``--json`` (the old flag form) means
    ``--json -``.
    """
    if flag_compatible:
        p.add_argument("--json", metavar="FILE", nargs="?", const="-", default=None, help=help)
    else:
        p.add_argument("--json", metavar="FILE", default=None, help=help)


def add_report(p, *, help="report folder (created; a rerun replaces only oma's own files)",
               default=None, force=True):
    """``--report DIR`` (``args.report``) and, by default, ``--force`` (``args.force``)."""
    p.add_argument("--report", metavar="DIR", default=default, help=help)
    if force:
        add_force(p)


def add_force(p):
    """``--force``: write into a non-empty report folder that oma did not write."""
    p.add_argument("--force", action="store_true",
                   help="write into a non-empty report folder that oma did not write "
                        "(files oma did not write are kept)")


def add_plot(p, *, help="save the figure to this file (.png, .pdf, .svg)", metavar="FILE"):
    """``--plot FILE``: one figure (``args.plot``)."""
    p.add_argument("--plot", metavar=metavar, default=None, help=help)


def add_quiet_verbose(p):
    """``-q/--quiet`` (``args.quiet``) and ``-v/--verbose`` (``args.verbose``, a count)."""
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress or notes on stderr, errors only")
    p.add_argument("-v", "--verbose", action="count", default=0,
                   help="more detail on stderr (warnings with their origin)")


#: CLI option -> oma.io.read keyword (format-specific ones are checked against the format)
_READ_OPTIONS = {
    "fs": "fs", "layout": "layout", "time_column": "time_column", "channels": "channels",
    "units": "units", "sensitivity": "sensitivity", "decimal": "decimal", "member": "member",
    "fill_gaps": "fill_gaps", "resample": "resample", "variable": "variable",
    "dataset": "dataset", "group": "group", "format": "format", "delimiter": "delimiter",
    "time_unit": "time_unit", "max_bytes": "max_bytes", "allow_external": "allow_external",
}


def add_read_options(p, *, skip=(), fs_help="sampling rate for files that do not store one"):
    """Options of :func:`oma.io.read` for the record file(s) of a command.

    Adds ``--fs HZ``, ``--format``, ``--layout FILE``, ``--time-column COL``,
    ``--channels A,B``, ``--units UNIT|CH=UNIT,...``, ``--sensitivity``,
    ``--decimal C``, ``--delimiter C``, ``--member NAME``, ``--fill-gaps N``,
    ``--resample``, ``--variable NAME``, ``--dataset NAME``, ``--group NAME``
    (names in ``skip`` are left out, e.g. ``skip=("dataset",)`` when the
    command defines its own).  Turn them into keywords with :func:`read_kwargs`.
    """
    g = p.add_argument_group("reading the record")
    opts = [
        ("fs", dict(type=float, metavar="HZ", help=fs_help)),
        ("format", dict(metavar="FMT", help="file format, overriding the suffix "
                        "(csv, ascii, mat, hdf5, tdms, uff, zip, gz, cosmos)")),
        ("layout", dict(metavar="FILE", help="sensor layout (CSV or TOML) merged into the record")),
        ("time_column", dict(metavar="COL", help="text files: the time column, by name or "
                             "0-based index, or 'none' (default: recognised by its values)")),
        ("channels", dict(metavar="A,B,...", help="channels to keep, in this order (default all)")),
        ("units", dict(metavar="UNIT|CH=UNIT,...", help="units of the values in the file, for "
                       "all channels (e.g. g) or per channel (A1=g,A2=mg)")),
        ("sensitivity", dict(metavar="S|CH=S,...", help="sensor sensitivity of voltage "
                             "channels, e.g. '10 V/g' or A1=100mV/g")),
        ("decimal", dict(metavar="C", help="text files: decimal mark, e.g. ','")),
        ("delimiter", dict(metavar="C", help="text files: field delimiter (default: detected)")),
        ("member", dict(metavar="NAME", help="zip archives: the member to read")),
        ("fill_gaps", dict(type=int, metavar="N", help="fill runs of up to N missing samples by "
                           "linear interpolation (default 0: gaps are refused)")),
        ("resample", dict(action="store_true", help="interpolate non-uniform time stamps onto "
                          "a uniform grid instead of refusing")),
        ("variable", dict(metavar="NAME", help="MATLAB files: the variable to read")),
        ("dataset", dict(metavar="NAME", help="HDF5 files: the dataset to read")),
        ("group", dict(metavar="NAME", help="TDMS files: the group to read")),
        ("time_unit", dict(metavar="UNIT", help="text files: unit of the time column when its "
                           "header does not state it (s, ms, us, min, h)")),
        ("max_bytes", dict(metavar="SIZE", help="largest data a file may inflate to, e.g. "
                           "512M or 8G (default 4G, or the OMA_MAX_READ_BYTES variable)")),
        ("allow_external", dict(action="store_true", help="HDF5/MAT files: follow links and "
                                "storage outside the file (only for files you trust)")),
    ]
    for name, kw in opts:
        if name in skip:
            continue
        kw.setdefault("default", None if kw.get("action") != "store_true" else False)
        g.add_argument("--" + name.replace("_", "-"), dest=name, **kw)
    return g


def _mapping_or_text(text):
    """'g' -> 'g'; 'A1=g,A2=mg' -> {'A1': 'g', 'A2': 'mg'}."""
    if text is None or "=" not in text:
        return text
    out = {}
    for part in text.split(","):
        if not part.strip():
            continue
        if "=" not in part:
            raise ValueError(f"{text!r}: give one value for all channels (e.g. g) or CH=VALUE "
                             "pairs separated by commas (e.g. A1=g,A2=mg)")
        k, v = part.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def read_kwargs(args, path=None) -> dict:
    """Keyword arguments of :func:`oma.io.read` from the options of :func:`add_read_options`.

    Only options that were given are passed.  With ``path``, a format-specific
    option that does not apply to the file's format is refused with a message
    naming the option and the formats it applies to (instead of a TypeError
    from the reader).
    """
    kw = {}
    for dest, key in _READ_OPTIONS.items():
        v = getattr(args, dest, None)
        if v is None or v is False:
            continue
        if dest == "channels":
            v = [c.strip() for c in str(v).split(",") if c.strip()]
        elif dest in ("units", "sensitivity"):
            try:
                v = _mapping_or_text(v)
            except ValueError as exc:
                raise ValueError(f"--{dest} {exc}") from None
        elif dest == "time_column":
            v = int(v) if str(v).lstrip("-").isdigit() else v
        kw[key] = v
    if path is not None:
        _check_format_options(kw, path)
    return kw


def _check_format_options(kw, path) -> None:
    try:
        from ..io import _dispatch
        from ..io._build import COMMON_OPTIONS

        fmt = _dispatch.format_of(_dispatch.Path(str(path)).expanduser(), kw.get("format"))
        allowed = set(COMMON_OPTIONS) | set(_dispatch.FORMATS[fmt]) | {"format"}
        formats = dict(_dispatch.FORMATS)
    except Exception:  # the reader's own check (a TypeError) then applies
        return
    for key in list(kw):
        if key in allowed:
            continue
        where = sorted(f for f, extra in formats.items() if key in extra)
        opt = "--" + key.replace("_", "-")
        raise ValueError(f"{opt} does not apply to {fmt} files ({path})"
                         + (f"; it is for {', '.join(where)} files" if where else "")
                         + f": drop {opt}")


def read_inputs(args) -> list:
    """Files named by the reading options that are inputs of the run (the layout file)."""
    lay = getattr(args, "layout", None)
    return [lay] if isinstance(lay, str) and lay else []


def scenario_inputs(scenario) -> list:
    """Every file a scenario run reads: the scenario file, its ambient and passage records.

    ``scenario`` is a loaded :class:`oma.scenario.Scenario` or a path (then the
    file is loaded; a scenario that cannot be loaded gives just its path, and
    the command's own loading reports the error).
    """
    if isinstance(scenario, (str, bytes)) or hasattr(scenario, "__fspath__"):
        try:
            from ..scenario import load_scenario

            scenario = load_scenario(scenario)
        except Exception:
            return [scenario]
    files = [scenario.path]
    if getattr(scenario, "ambient", None) is not None:
        files.append(scenario.ambient)
    files.extend(p.file for p in getattr(scenario, "passages", ()))
    return files


# ----------------------------------------------------------------------------- outputs
def check_outputs(args=None, *, inputs=(), outputs=None, folders=None) -> dict:
    """Resolve and check the outputs before any computation; exit 2 with one line if bad.

    Parameters
    ----------
    args : argparse.Namespace, optional
        When ``outputs`` / ``folders`` are not given they are taken from the
        convention's options present on ``args``: ``out``, ``json``, ``plot``,
        ``csv`` (files) and ``report`` (folder).
    inputs : sequence of path
        The run's input files (record(s), scenario, layout, modes file, the
        records a scenario points at).
    outputs, folders : mapping label -> path, optional

    Returns
    -------
    dict
        ``{label: resolved Path}`` (see :func:`oma._output.resolve_outputs`).
    """
    from .._output import OutputError, resolve_outputs

    if outputs is None:
        outputs = {f"--{k}": getattr(args, k) for k in ("out", "json", "plot", "csv")
                   if isinstance(getattr(args, k, None), str)}
    if folders is None:
        folders = {"--report": getattr(args, "report")} if isinstance(
            getattr(args, "report", None), str) else {}
    try:
        return resolve_outputs([i for i in inputs if i is not None], outputs, folders=folders)
    except OutputError as exc:
        print(f"{command_name()}: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


def human_stream(args):
    """Where a command prints its human summary: stderr when machine output goes to stdout.

    (``--json -`` or ``-o -``), so that standard output stays valid JSON; else stdout.
    """
    for k in ("json", "out"):
        if getattr(args, k, None) == "-":
            return sys.stderr
    return sys.stdout


def write_text_output(dest, text: str) -> str:
    """Write ``text`` to ``dest`` atomically, or to stdout for None / ``'-'``; returns where."""
    if not text.endswith("\n"):
        text += "\n"
    if dest is None or str(dest) == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
        return "-"
    from .._output import atomic_write_text

    atomic_write_text(dest, text)
    return str(dest)


def write_json_output(dest, obj, *, indent=2) -> str:
    """Strict JSON (NaN/inf -> null) of ``obj`` to ``dest`` (None/``'-'`` = stdout), atomically."""
    from .._output import dumps_strict

    return write_text_output(dest, dumps_strict(obj, indent=indent))


def save_figure(fig, path, *, dpi=110) -> str:
    """Save a matplotlib figure atomically (format from the suffix) and close it.

    Works for a :class:`matplotlib.figure.Figure` without a canvas (it gets a
    ``FigureCanvasAgg``) and for pyplot figures (closed afterwards); never
    calls ``matplotlib.use``.
    """
    from .._output import atomic_path
    from ..plot._figure import with_canvas

    with_canvas(fig)
    with atomic_path(path) as tmp:
        fmt = str(path).rsplit(".", 1)[-1].lower() if "." in str(path) else "png"
        fig.savefig(tmp, dpi=dpi, format=fmt)
    pyplot = sys.modules.get("matplotlib.pyplot")
    if pyplot is not None:
        pyplot.close(fig)
    return str(path)


def report_folder(args, path=None):
    """A :class:`oma._output.ReportFolder` for ``--report`` (``--force`` if the command has it)."""
    from .._output import ReportFolder

    return ReportFolder(path if path is not None else args.report,
                        force=bool(getattr(args, "force", False)))


# ----------------------------------------------------------------------------- messages
def _logger():
    return logging.getLogger(LOGGER_NAME)


def say(message: str) -> None:
    """A progress or result note on stderr, ``oma <command>: message`` (hidden by ``-q``)."""
    _logger().info(message)


def note(message: str) -> None:
    """A warning-level note on stderr (shown unless ``-q``)."""
    _logger().warning(message)


class _Prefix(logging.Formatter):
    def format(self, record):
        msg = record.getMessage()
        if record.levelno >= logging.ERROR:
            msg = "error: " + msg
        return f"{command_name()}: {msg}"


_WARNING_LINE = re.compile(r"^(?P<file>.*?):(?P<line>\d+): (?P<cat>\w+): (?P<msg>.*)$", re.S)


class _WarningFormat(logging.Formatter):
    """``oma <command>: warning: <message>`` (with category and origin when verbose)."""

    def __init__(self, verbose: int):
        super().__init__()
        self.verbose = verbose

    def format(self, record):
        text = record.getMessage().rstrip("\n")
        m = _WARNING_LINE.match(text)
        if m is None:
            return f"{command_name()}: warning: {text}"
        lines = m.group("msg").split("\n")
        while len(lines) > 1 and lines[-1].startswith("  "):
            lines.pop()  # the source line warnings.formatwarning appends
        msg = "\n".join(lines)
        if self.verbose:
            return (f"{command_name()}: warning: {m.group('cat')}: {msg} "
                    f"({m.group('file')}:{m.group('line')})")
        return f"{command_name()}: warning: {msg}"


@contextmanager
def cli_logging(command: str | None, *, quiet: bool = False, verbose: int = 0):
    """Route the command's messages and Python warnings to stderr for one command run.

    Installs a stderr handler on the ``oma.cli`` logger (errors only with
    ``quiet``, INFO by default, DEBUG with ``-v``) and routes warnings through
    :func:`logging.captureWarnings` to the ``py.warnings`` logger, shown as one
    line ``oma <command>: warning: <message>`` (with the category and origin
    only with ``-v``; none with ``-q``).  Everything is restored on exit
    (capturing stays on only if it was on before).  For the command-line entry
    point only, never for library code.
    """
    log = _logger()
    pyw = logging.getLogger("py.warnings")
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_Prefix())
    whandler = logging.StreamHandler(sys.stderr)
    whandler.setFormatter(_WarningFormat(verbose))
    old = (log.level, log.propagate, _state["command"], pyw.level, pyw.propagate)
    was_capturing = getattr(logging, "_warnings_showwarning", None) is not None
    _state["command"] = command
    log.addHandler(handler)
    log.propagate = False
    log.setLevel(logging.ERROR if quiet else (logging.DEBUG if verbose else logging.INFO))
    pyw.addHandler(whandler)
    pyw.propagate = False
    pyw.setLevel(logging.ERROR if quiet else logging.WARNING)
    logging.captureWarnings(True)
    try:
        yield log
    finally:
        if not was_capturing:
            logging.captureWarnings(False)
        pyw.removeHandler(whandler)
        pyw.setLevel(old[3])
        pyw.propagate = old[4]
        log.removeHandler(handler)
        log.setLevel(old[0])
        log.propagate = old[1]
        _state["command"] = old[2]


class Progress:
    """Prints ``oma <command>: [  12.3 s] message`` lines on stderr (silent with ``quiet``).

    Parameters
    ----------
    quiet : bool
        Print nothing.
    command : str, optional
        The command's name; default the running command's.
    """

    def __init__(self, quiet: bool = False, command: str | None = None):
        self.quiet = quiet
        self.command = command
        self.start = time.perf_counter()

    def __call__(self, message: str) -> None:
        if not self.quiet:
            name = f"oma {self.command}" if self.command else command_name()
            print(f"{name}: [{time.perf_counter() - self.start:7.1f} s] {message}",
                  file=sys.stderr, flush=True)


# ----------------------------------------------------------------------------- advice
_ADVICE_KEYS = ("time_column", "fill_gaps", "resample", "member", "variable", "dataset", "group",
                "format", "decimal", "delimiter", "channels", "units", "sensitivity", "layout",
                "inputs", "time_unit", "max_bytes", "allow_external")


@functools.lru_cache(maxsize=1)
def _advice():
    """(keyword, pattern, replacement) of :func:`cli_advice`, compiled on first use."""
    return [
        ("resample", re.compile(r"\bresample=True\b"), "--resample"),
        ("fs", re.compile(r"\b(?:read\([^)]*\bfs=([0-9.]+)\))"), r"--fs \1"),
        ("fs", re.compile(r"\bfs=<Hz>"), "--fs HZ"),
        ("fs", re.compile(r"\bfs=([0-9][0-9.]*)"), r"--fs \1"),
        ("fs", re.compile(r"\bfs=(?=[\s,;.)]|$)"), "--fs HZ"),
        ("frequencies", re.compile(r"\bfrequencies=\[([^\]]*)\]"),
         lambda m: "--frequencies " + ",".join(v.strip() for v in m.group(1).split(","))),
    ] + [
        (key, re.compile(r"\b(" + key + r")=(\'[^\']*\'|\"[^\"]*\"|<[^>]*>|[^\s,;)]+)?"),
         lambda m: "--" + m.group(1).replace("_", "-")
         + ((" " + m.group(2).strip("'\"")) if m.group(2) else ""))
        for key in _ADVICE_KEYS
    ]


def cli_advice(message: str, options=None) -> str:
    """Rephrase the library's keyword advice (``fs=40``, ``resample=True``, ``member=...``)
    in the words of the command line (``--fs 40``, ``--resample``, ``--member ...``).

    With ``options`` (the option strings of the running command), only keywords
    that are options of the command are rephrased, so an error never prescribes
    an option the command does not have.
    """
    for key, pattern, repl in _advice():
        if options is not None and "--" + key.replace("_", "-") not in options:
            continue
        message = pattern.sub(repl, message)
    return message
