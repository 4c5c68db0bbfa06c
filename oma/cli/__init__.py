"""The ``oma`` command.

Each subcommand lives in its own module of this package with two functions:
``add_parser(subparsers)`` and ``run(args) -> int``.  This module only collects
them, so that commands can be added without touching each other.  Command
modules import nothing heavy at the top (numpy, scipy, matplotlib, numba are
imported inside ``run``), so ``oma --help`` and the parsing are fast.

Exit status: 0 on success, 2 on bad input or a bad output path (one line on
stderr, no traceback), 1 on other failures, 130 when interrupted.
"""

from __future__ import annotations

import argparse
import importlib
import sys

__all__ = ["main", "COMMANDS", "build_parser"]

#: subcommand name -> module in oma.cli
COMMANDS = {
    "info": "info",
    "identify": "identify",
    "damping": "damping",
    "simulate": "simulate",
    "sweep": "sweep",
    "compare": "compare",
    "diagnose": "diagnose",
    "demo": "demo",
    "monitor": "monitor",
}

#: optional packages -> the bridge-oma extra that installs them
EXTRAS = {"nptdms": "tdms", "pyuff": "uff"}


class _VersionAction(argparse.Action):
    """``-V/--version``: the installed distribution's version, looked up only when asked
    (:mod:`importlib.metadata` costs tens of milliseconds of every command's start-up)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help="show the version and exit"):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"oma {_version()}")
        parser.exit()


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("bridge-oma")
    except Exception:  # not installed as a distribution (running from a source tree)
        from .. import __version__

        return __version__


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The ``oma`` parser with every subcommand whose module exists.

    With ``only`` (a command name), only that command's module is imported and
    its parser built: running one command does not pay for the imports of the
    others' ``add_parser``.
    """
    from ._common import CONVENTION, HelpFormatter

    parser = argparse.ArgumentParser(
        prog="oma", description="Operational modal analysis for bridge measurements.",
        epilog=CONVENTION, formatter_class=HelpFormatter)
    parser.add_argument("-V", "--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in COMMANDS.items():
        if only is not None and name != only:
            continue
        try:
            mod = importlib.import_module(f".{module}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{module}" and only is not None:
                raise
            continue  # command not built yet
        except Exception as exc:
            if only is not None:
                raise
            # listing every command: one that cannot be imported must not hide the others
            print(f"oma: note: the command {name!r} is unavailable ({type(exc).__name__}: "
                  f"{exc})", file=sys.stderr)
            continue
        p = mod.add_parser(sub)
        p.formatter_class = HelpFormatter  # defaults shown, no ``backticks``
        p.set_defaults(_run=mod.run)
    return parser


def _missing_dependency(exc: ImportError) -> str:
    name = (getattr(exc, "name", None) or "").split(".")[0]
    text = str(exc)
    if "pip install" in text:
        return text
    extra = EXTRAS.get(name.lower())
    if extra:
        return (f"this needs the optional package {name!r}; install it with "
                f'pip install "bridge-oma[{extra}]"')
    return (f"a required package is missing ({text}); reinstall oma with "
            'pip install "bridge-oma[all]"')


def _os_error(exc: OSError) -> str:
    path = exc.filename if exc.filename is not None else ""
    why = exc.strerror or str(exc)
    if isinstance(exc, IsADirectoryError):
        fix = "give a file name, not a folder"
    elif isinstance(exc, NotADirectoryError):
        fix = "a part of the path is a file, not a folder; choose another location"
    elif isinstance(exc, PermissionError):
        fix = "choose a writable location or fix the permissions"
    elif isinstance(exc, FileNotFoundError):
        fix = "check the path"
    else:
        fix = "check the path and the free space"
    return f"{path}: {why}; {fix}" if path else f"{why}; {fix}"


def _option_strings(parser, command) -> set:
    """The option strings of ``command``'s parser (to rephrase library advice as options)."""
    try:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        return {o for a in sub.choices[command]._actions for o in a.option_strings}
    except (StopIteration, KeyError, AttributeError):
        return set()


def main(argv=None) -> int:
    """Run ``oma`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    first = next((a for a in argv if not a.startswith("-")), None)
    only = first if (first in COMMANDS and argv and argv[0] == first) else None
    try:
        parser = build_parser(only)
        if only is not None and not _option_strings(parser, only):
            parser = build_parser()  # that command is not built: list the others
    except ImportError as exc:  # a command module needs a package that is missing
        print(f"oma {only or ''}: error: {_missing_dependency(exc)}".replace("oma : ", "oma: "),
              file=sys.stderr)
        return 2
    if not argv:
        parser.print_usage(sys.stderr)
        print("oma: error: give a command (oma --help lists them)", file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    if getattr(args, "_run", None) is None:
        parser.print_usage(sys.stderr)
        print("oma: error: give a command (oma --help lists them)", file=sys.stderr)
        return 2
    from ._common import cli_advice, cli_logging

    name = f"oma {args.command}"
    verbose = int(getattr(args, "verbose", 0) or 0)
    with cli_logging(args.command, quiet=bool(getattr(args, "quiet", False)), verbose=verbose):
        try:
            return int(args._run(args) or 0)
        except SystemExit as exc:  # check_outputs already printed its line
            code = exc.code
            return code if isinstance(code, int) else (0 if code is None else 2)
        except KeyboardInterrupt:
            print(f"{name}: interrupted", file=sys.stderr)
            return 130
        except ImportError as exc:
            if verbose:
                import traceback

                traceback.print_exc()
            print(f"{name}: error: {_missing_dependency(exc)}", file=sys.stderr)
            return 2
        except (ValueError, KeyError, TypeError) as exc:
            # ReadError, OutputError, ScenarioError are ValueErrors; messages name the fix
            if isinstance(exc, TypeError) and "option" not in str(exc):
                raise
            if verbose:
                import traceback

                traceback.print_exc()
            msg = str(exc.args[0] if isinstance(exc, KeyError) and exc.args else exc)
            msg = cli_advice(msg, _option_strings(parser, args.command))
            print(f"{name}: error: {msg}", file=sys.stderr)
            return 2
        except OSError as exc:
            if verbose:
                import traceback

                traceback.print_exc()
            print(f"{name}: error: {_os_error(exc)}", file=sys.stderr)
            return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
