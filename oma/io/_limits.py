"""The size limit of what a reader inflates or loads, and option hints for messages.

Every reader refuses, before it allocates, data larger than ``max_bytes``: an
archive member or a gzip stream that inflates beyond it, an HDF5 / MAT dataset
that declares more, a text file bigger than it.  The default is 4 GiB, well above
any real record and below the memory of a work station; set it per call with
``read(path, max_bytes=...)`` or for a process with the environment variable
``OMA_MAX_READ_BYTES`` (bytes, or with a suffix ``K``, ``M``, ``G``: ``512M``).
"""

from __future__ import annotations

import os
import re

from ._errors import ReadError

__all__ = ["DEFAULT_MAX_BYTES", "ENV_MAX_BYTES", "resolve_max_bytes", "check_size", "human",
           "hint", "CHUNK"]

#: default limit on inflated / declared data, bytes (4 GiB)
DEFAULT_MAX_BYTES = 4 * 1024 ** 3

#: environment variable that overrides the default limit
ENV_MAX_BYTES = "OMA_MAX_READ_BYTES"

#: bytes read per step when streaming
CHUNK = 1 << 20

_SUFFIX = {"": 1, "B": 1, "K": 1024, "KB": 1024, "KIB": 1024, "M": 1024 ** 2, "MB": 1024 ** 2,
           "MIB": 1024 ** 2, "G": 1024 ** 3, "GB": 1024 ** 3, "GIB": 1024 ** 3,
           "T": 1024 ** 4, "TB": 1024 ** 4, "TIB": 1024 ** 4}


def _parse(value, what: str) -> int:
    if isinstance(value, bool):
        raise ValueError(f"{what}={value!r} must be a number of bytes > 0, e.g. max_bytes=2**30")
    if isinstance(value, (int, float)):
        v = float(value)
    else:
        m = re.fullmatch(r"\s*([0-9.eE+]+)\s*([A-Za-z]*)\s*", str(value))
        if not m or m.group(2).upper() not in _SUFFIX:
            raise ValueError(f"{what}={value!r} is not a size; give bytes or a number with K, M "
                             "or G, e.g. '512M'")
        try:
            v = float(m.group(1)) * _SUFFIX[m.group(2).upper()]
        except ValueError:
            raise ValueError(f"{what}={value!r} is not a size; e.g. '512M'") from None
    if not v > 0 or v != v or v == float("inf"):
        raise ValueError(f"{what}={value!r} must be a number of bytes > 0, e.g. '512M'")
    return int(v)


def resolve_max_bytes(max_bytes=None) -> int:
    """The limit in bytes: ``max_bytes`` if given, else ``$OMA_MAX_READ_BYTES``, else 4 GiB."""
    if max_bytes is not None:
        return _parse(max_bytes, "max_bytes")
    env = os.environ.get(ENV_MAX_BYTES)
    if env:
        return _parse(env, ENV_MAX_BYTES)
    return DEFAULT_MAX_BYTES


def human(n: float) -> str:
    """``4294967296`` -> ``'4 GiB'``."""
    n = float(n)
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.3g} PiB"  # pragma: no cover


def limit_text(limit: int) -> str:
    """What to say about the limit and how to raise it."""
    return (f"the limit is {human(limit)} ({limit} bytes); raise it with "
            f"max_bytes=<bytes> (read(..., max_bytes=...)) or the environment variable "
            f"{ENV_MAX_BYTES} if the file is trusted")


def check_size(nbytes: float, limit: int, what: str, path) -> None:
    """ReadError when ``nbytes`` (what ``what`` would take) exceeds ``limit``."""
    if nbytes > limit:
        raise ReadError(f"{what} would take {human(nbytes)} ({int(nbytes)} bytes), more than the "
                        f"read limit: {limit_text(limit)}", path)


def hint(name: str, value=None) -> str:
    """``hint('fill_gaps', 3)`` -> ``"fill_gaps=3"``: an option of :func:`oma.io.read` as advice.

    Messages name options in the keyword form of :func:`oma.io.read`; the command
    line rewrites them to its flags (``fill_gaps=3`` -> ``--fill-gaps 3``).
    ``value=True`` gives ``resample=True``; a string value is quoted.
    """
    if value is None:
        return f"{name}=<value>"
    if isinstance(value, str) and not value.startswith("<"):
        return f"{name}={value!r}"
    return f"{name}={value}"
