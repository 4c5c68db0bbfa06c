"""Inflating a gzip record in one call, on a thread when the caller has other work.

A gzip file of modest size that declares its inflated size in its trailer (a one-member
file, as ``gzip`` and loggers write them) is inflated in one call instead of through
:mod:`gzip`'s stream.  The ``oma`` command starts that call on a thread before it
imports numpy and the readers (:func:`inflate_ahead`), so that the 0.05 s of inflating
the 10 MB sample record run beside the imports; :func:`oma.io.text.read_gz` takes the
result when it reads the same file, unchanged since (:func:`take`).

Standard library only: importing this module costs nothing.
"""

from __future__ import annotations

import os
import threading
import zlib

__all__ = ["INFLATE_WHOLE", "declared_size", "inflate_whole", "inflate_ahead", "take"]

#: a gzip file that declares at most this many bytes once inflated (and is no larger
#: itself) is inflated in one call; larger ones are streamed
INFLATE_WHOLE = 64 << 20


def declared_size(path) -> int | None:
    """The size the (last) member of the gzip file at ``path`` declares, mod 2**32, or None
    when the file is too short to hold a trailer."""
    with open(path, "rb") as fh:
        fh.seek(0, 2)
        if fh.tell() < 18:
            return None
        fh.seek(-4, 2)
        return int.from_bytes(fh.read(4), "little")


def inflate_whole(path, isize: int | None, limit: int) -> bytes | None:
    """The content of a one-member gzip file that declares ``isize`` bytes, inflated in
    one call, or None when it is larger than ``min(limit, INFLATE_WHOLE)``, holds several
    members or padding, or does not inflate to exactly what it declares (the stream then
    reads it, and names what is wrong).  At most ``isize + 1`` bytes are inflated: a
    trailer that lies is no bomb."""
    if not isize or isize > min(limit, INFLATE_WHOLE) or os.path.getsize(path) > INFLATE_WHOLE:
        return None
    with open(path, "rb") as fh:
        data = fh.read()
    d = zlib.decompressobj(16 + zlib.MAX_WBITS)
    try:
        out = d.decompress(data, isize + 1)
    except zlib.error:
        return None
    if not d.eof or d.unused_data or d.unconsumed_tail or len(out) != isize:
        return None
    return out


def _identity(path):
    st = os.stat(path)
    return (os.path.realpath(path), st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)


class _Ahead:
    def __init__(self, path):
        self.key = _identity(path)
        self.out = None
        self.thread = threading.Thread(target=self._run, args=(os.fspath(path),),
                                       name="oma-inflate", daemon=True)
        self.thread.start()

    def _run(self, path):
        try:
            isize = declared_size(path)
            self.out = inflate_whole(path, isize, INFLATE_WHOLE)
        except (OSError, ValueError):
            self.out = None      # the reader finds and names the problem itself


_pending: dict[tuple, _Ahead] = {}
_lock = threading.Lock()


def inflate_ahead(path) -> None:
    """Start inflating the gzip file at ``path`` on a thread (see the module docstring);
    nothing happens when it is not a readable file."""
    try:
        ahead = _Ahead(path)
    except (OSError, ValueError, RuntimeError):
        return
    with _lock:
        _pending[ahead.key] = ahead


def take(path) -> tuple[bool, bytes | None]:
    """``(True, content or None)`` when :func:`inflate_ahead` was called for this file and
    it has not changed since (waits for the thread), else ``(False, None)``.  Each
    inflation is taken once."""
    if not _pending:
        return False, None
    try:
        key = _identity(path)
    except OSError:
        return False, None
    with _lock:
        ahead = _pending.pop(key, None)
        for stale in [k for k in _pending if k[0] == key[0]]:   # the file changed since
            del _pending[stale]
    if ahead is None:
        return False, None
    ahead.thread.join()
    return True, ahead.out
