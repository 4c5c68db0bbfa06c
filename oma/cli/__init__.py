"""The ``oma`` command.

Each subcommand lives in its own module of this package with two functions:
``add_parser(subparsers)`` and ``run(args) -> int``.  This module only collects
them, so that commands can be added without touching each other.

Exit status: 0 on success, 2 on bad input (the message goes to stderr), 1 on
other failures.
"""

from __future__ import annotations

import argparse
import importlib
import sys

__all__ = ["main", "COMMANDS"]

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


def build_parser() -> argparse.ArgumentParser:
    from .. import __version__

    parser = argparse.ArgumentParser(
        prog="oma", description="Operational modal analysis for bridge measurements.")
    parser.add_argument("--version", action="version", version=f"oma {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in COMMANDS.items():
        try:
            mod = importlib.import_module(f".{module}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{module}":
                raise
            continue  # command not built yet
        p = mod.add_parser(sub)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "_run", None) is None:
        parser.print_help()
        return 0
    from ..io import ReadError

    try:
        return int(args._run(args) or 0)
    except (ReadError, ValueError, KeyError, FileNotFoundError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"oma {args.command}: error: {msg}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
