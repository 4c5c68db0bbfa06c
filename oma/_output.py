"""Safe outputs: resolved before any work, written atomically, report folders owned by oma.

Library-level helpers (no command-line imports) used by every command and by
the report writers:

- :func:`resolve_outputs` checks, before any computation, that no output path
  is one of the run's inputs or named twice, that a file output is not a
  folder and a folder output is not a file, and that the location can be
  written; it creates missing parent folders.
- :func:`atomic_path`, :func:`atomic_write_bytes`, :func:`atomic_write_text`
  write to a temporary file in the destination's folder and rename it into
  place, so an interrupted run leaves the previous file whole.
- :class:`ReportFolder` is a folder whose contents oma owns: a manifest
  (``.oma-manifest.json``) lists what oma wrote there, a rerun replaces only
  those files and removes the stale ones, a non-empty folder that oma did not
  write is refused unless ``force=True``, and a lock file refuses a second run
  into the same folder while the first is running.
- :func:`dumps_strict` is :func:`json.dumps` that writes ``null`` for NaN and
  infinities, so every JSON output is strict JSON.

Nothing here changes process-wide state.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path

__all__ = ["OutputError", "resolve_outputs", "atomic_path", "atomic_write_bytes",
           "atomic_write_text", "ReportFolder", "dumps_strict", "strict_json_value",
           "MANIFEST_NAME", "LOCK_NAME"]

MANIFEST_NAME = ".oma-manifest.json"
LOCK_NAME = ".oma-lock"

#: report folders this process holds now: real path -> the outermost ReportFolder
_HELD: dict = {}
_HELD_LOCK = __import__("threading").Lock()


class OutputError(ValueError):
    """An output path that cannot or must not be written (names the path and the fix)."""


# ----------------------------------------------------------------------------- resolving
def _label_items(items, default_label):
    """``[(label, path), ...]`` from a mapping, a sequence of paths or of (label, path)."""
    if items is None:
        return []
    if isinstance(items, (str, os.PathLike)):
        items = [items]
    if isinstance(items, dict):
        pairs = list(items.items())
    else:
        pairs = []
        for it in items:
            if isinstance(it, tuple) and len(it) == 2:
                pairs.append(it)
            else:
                pairs.append((default_label, it))
    return [(str(lab), p) for lab, p in pairs if p is not None and str(p) not in ("", "-")]


def _real(p) -> Path:
    return Path(os.path.realpath(os.path.expanduser(os.fspath(p))))


def _same(a: Path, b: Path) -> bool:
    if a == b:
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _existing_ancestor(p: Path) -> Path:
    q = p
    while not q.exists():
        if q.parent == q:
            break
        q = q.parent
    return q


def _check_writable_folder(folder: Path, label: str, shown) -> None:
    """Probe that a file can be created in ``folder`` (works for root and read-only mounts)."""
    try:
        fd, probe = tempfile.mkstemp(prefix=".oma-probe-", dir=folder)
    except OSError as exc:
        raise OutputError(f"{label} {shown}: cannot write into the folder {folder} "
                          f"({exc.strerror or exc}); choose a writable location or fix its "
                          "permissions") from None
    os.close(fd)
    os.unlink(probe)


def _check_location(target: Path, label: str, shown, kind: str) -> Path | None:
    """Check one output; returns the folder to create (or None)."""
    if kind == "file":
        if target.is_dir():
            raise OutputError(f"{label} {shown} is a folder where a file is expected; give a "
                              f"file name, e.g. {Path(shown) / 'out'}{_suggest_suffix(label)}")
        if target.exists() and not os.access(target, os.W_OK) and os.geteuid() != 0:
            raise OutputError(f"{label} {shown}: the existing file is read-only; choose another "
                              "name or make it writable")
        parent = target.parent
    else:
        if target.exists() and not target.is_dir():
            raise OutputError(f"{label} {shown} is a file where a folder is expected; give a "
                              "folder name (it is created if missing)")
        parent = target
    anc = _existing_ancestor(parent)
    if not anc.is_dir():
        raise OutputError(f"{label} {shown}: {anc} is a file, not a folder, so nothing can be "
                          "written below it; choose another location")
    _check_writable_folder(anc, label, shown)
    return parent if not parent.exists() else None


def _suggest_suffix(label: str) -> str:
    return {"--json": ".json", "--plot": ".png", "--csv": ".csv"}.get(label, "")


def resolve_outputs(inputs=(), outputs=(), *, folders=(), create_parents: bool = True) -> dict:
    """Resolve and check every output path of a run before any work is done.

    Parameters
    ----------
    inputs : sequence of path, or mapping label -> path
        Files the run reads (record, scenario, layout, modes file, records a
        scenario points at).  ``None`` entries are ignored.
    outputs : sequence of path or of (label, path), or mapping label -> path
        Files the run writes.  ``None``, ``""`` and ``"-"`` (standard output)
        are ignored.  The label (e.g. ``"--out"``) is used in messages.
    folders : same forms as ``outputs``
        Folders the run writes into (report folders).
    create_parents : bool
        Create missing parent folders of file outputs (and missing output
        folders), after every check has passed.

    Returns
    -------
    dict
        ``{label: Path}`` of the resolved (real) output paths, in the order
        given (a repeated label gets ``label#2``, ...).

    Raises
    ------
    OutputError
        (a ValueError) naming the path(s) and the fix when an output is an
        input of the run, the same path is given twice, a file output is an
        existing folder (or a folder output an existing file), or the location
        cannot be written.
    """
    ins = [(lab, p, _real(p)) for lab, p in _label_items(inputs, "input")]
    items = ([(lab, p, "file") for lab, p in _label_items(outputs, "output")]
             + [(lab, p, "folder") for lab, p in _label_items(folders, "folder")])
    resolved = []
    for lab, p, kind in items:
        real = _real(p)
        for _ilab, ip, ireal in ins:
            if _same(real, ireal):
                raise OutputError(f"{lab} {p} is an input of this run ({ip}); writing it would "
                                  "destroy the input: choose another output name")
        for olab, op, _okind, oreal in resolved:
            if _same(real, oreal):
                raise OutputError(f"{lab} {p} and {olab} {op} are the same file; give each "
                                  "output its own name")
        resolved.append((lab, p, kind, real))
    to_create = []
    for lab, p, kind, real in resolved:
        d = _check_location(real, lab, p, kind)
        if d is not None:
            to_create.append(d)
    if create_parents:
        for d in to_create:
            try:
                d.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise OutputError(f"cannot create the folder {d} ({exc.strerror or exc}); "
                                  "choose a writable location") from None
    out = {}
    for lab, _p, _kind, real in resolved:
        key, n = lab, 2
        while key in out:
            key, n = f"{lab}#{n}", n + 1
        out[key] = real
    return out


# ----------------------------------------------------------------------------- atomic writes
def _final_mode(path: Path) -> int:
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


@contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; on success rename it onto ``path``.

    The temporary file lives in the same folder (so the rename is atomic on the
    same file system) and keeps the suffix of ``path`` (so writers that choose
    the format by suffix still work).  If the block raises, the temporary file
    is removed and an existing ``path`` is left untouched.

    Parameters
    ----------
    path : str or path-like
        The final file.  Its folder must exist.

    Yields
    ------
    pathlib.Path
        Where to write.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{path.suffix}",
                               dir=folder)
    os.close(fd)
    tmp = Path(tmp)
    mode = _final_mode(path)
    try:
        yield tmp
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file + rename); returns the path."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    return Path(path)


def atomic_write_text(path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (temporary file + rename); returns the path."""
    return atomic_write_bytes(path, text.encode(encoding))


# ----------------------------------------------------------------------------- strict JSON
def strict_json_value(obj):
    """A copy of ``obj`` where NaN/inf are None and numpy scalars/arrays are plain Python."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, (str, bool, int)) or obj is None:
        return obj
    if isinstance(obj, dict):
        return {str(k) if not isinstance(k, str) else k: strict_json_value(v)
                for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict_json_value(v) for v in obj]
    tolist = getattr(obj, "tolist", None)  # numpy arrays and scalars
    if callable(tolist):
        return strict_json_value(tolist())
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, (_dt.datetime, _dt.date)):
        return obj.isoformat()
    return obj


def dumps_strict(obj, **kwargs) -> str:
    """:func:`json.dumps` of ``obj`` with NaN and infinities as ``null`` (strict JSON).

    numpy scalars and arrays are converted to Python numbers and lists.  Keyword
    arguments go to :func:`json.dumps` (``allow_nan`` is always False).
    """
    kwargs["allow_nan"] = False
    return json.dumps(strict_json_value(obj), **kwargs)


# ----------------------------------------------------------------------------- report folders
def _sha256(path: Path) -> str:
    import hashlib          # here: not on the path of a command that writes no report

    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OSError:
        return False
    return True


class ReportFolder:
    """A folder whose files oma owns, for one run (use as a context manager).

    Parameters
    ----------
    path : str or path-like
        The folder; created if missing.  An existing file there is refused.
    force : bool
        Write into a non-empty folder that oma did not write (no manifest).
        Files oma did not write are never removed, even with ``force``.

    Notes
    -----
    On entry the folder is locked (``.oma-lock`` holding the process id, host
    and time): a second run into the same folder is refused with a message
    naming the running process; a lock left by a process that no longer runs
    on this host is taken over.  Files are named through :meth:`path` (or
    written with :meth:`write_text` / :meth:`write_bytes`, atomically), which
    records them.  On a successful exit, files listed by the previous run's
    manifest that this run did not write are removed (unless they were changed
    since oma wrote them), the manifest ``.oma-manifest.json`` is rewritten
    and the lock released.  On an error the files of both runs stay listed.

    Examples
    --------
    >>> with ReportFolder("report") as rf:                      # doctest: +SKIP
    ...     rf.write_text("report.md", text)
    ...     fig.savefig(rf.path("figures/spectrum.png"))
    """

    def __init__(self, path, force: bool = False):
        self.root = Path(path)
        self.force = bool(force)
        self.written: dict[str, None] = {}
        self._previous: dict[str, dict] = {}
        self._locked = False
        self._outer = None
        self.stale_kept: list = []

    # -- lock
    def _lock_path(self) -> Path:
        return self.root / LOCK_NAME

    def _acquire(self) -> None:
        import socket

        lock = self._lock_path()
        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "time": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")}
        for _attempt in range(2):
            try:
                fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                try:
                    other = json.loads(lock.read_text())
                except (OSError, ValueError):
                    other = {}
                pid, host = other.get("pid"), other.get("host")
                if (isinstance(pid, int) and host == info["host"] and not _pid_alive(pid)):
                    try:
                        lock.unlink()  # left by a run that no longer exists
                    except FileNotFoundError:
                        pass
                    continue
                raise OutputError(
                    f"{self.root}: another oma run is writing into this folder (process "
                    f"{pid} on {host}, since {other.get('time', '?')}); wait for it to finish or "
                    f"choose another folder (if no run is active, remove {lock})") from None
            with os.fdopen(fd, "w") as fh:
                json.dump(info, fh)
            self._locked = True
            return
        raise OutputError(f"{self.root}: could not take the lock {lock}; retry")  # pragma: no cover

    def _release(self) -> None:
        if self._locked:
            try:
                self._lock_path().unlink()
            except FileNotFoundError:
                pass
            self._locked = False

    # -- context
    def __enter__(self) -> "ReportFolder":
        import time as _time

        self._t_enter = _time.time() - 1.0  # file systems with coarse time stamps
        key = os.path.realpath(self.root)
        with _HELD_LOCK:
            outer = _HELD.get(key)
        if outer is not None:
            # nested in this process (a command wraps a library writer that also owns the
            # folder): share the outer run's lock and manifest
            self._outer = outer
            return self
        if self.root.exists() and not self.root.is_dir():
            raise OutputError(f"{self.root} is a file where a report folder is expected; give a "
                              "folder name (it is created if missing)")
        try:
            self.root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create the report folder {self.root} "
                              f"({exc.strerror or exc}); choose a writable location") from None
        self._acquire()
        try:
            self._previous = self._read_manifest()
            if self._previous is None:
                others = [p.name for p in self.root.iterdir()
                          if p.name not in (LOCK_NAME, MANIFEST_NAME)]
                if others and not self.force:
                    shown = ", ".join(sorted(others)[:3]) + (", ..." if len(others) > 3 else "")
                    raise OutputError(
                        f"{self.root} is not empty ({shown}) and was not written by oma; choose "
                        "a new or empty folder, or pass --force to write into it (files oma did "
                        "not write are kept)")
                self._previous = {}
        except BaseException:
            self._release()
            raise
        with _HELD_LOCK:
            _HELD[key] = self
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._outer is not None:
            self._outer.written.update(self.written)
            self._outer = None
            return
        with _HELD_LOCK:
            _HELD.pop(os.path.realpath(self.root), None)
        try:
            if exc_type is None:
                self._remove_stale()
                self._write_manifest(complete=True)
            else:
                self._write_manifest(complete=False)
        finally:
            self._release()

    # -- manifest
    def _read_manifest(self):
        m = self.root / MANIFEST_NAME
        if not m.is_file():
            return None
        try:
            data = json.loads(m.read_text())
            return {f["name"]: f for f in data.get("files", []) if "name" in f}
        except (OSError, ValueError, TypeError, KeyError):
            return {}  # damaged manifest: still oma's folder; nothing is removed

    def _entry(self, name: str):
        p = self.root / name
        if not p.is_file():
            return None
        return {"name": name, "size": p.stat().st_size, "sha256": _sha256(p)}

    def _write_manifest(self, complete: bool) -> None:
        files = {}
        if not complete:
            for name, e in self._previous.items():
                if (self.root / name).is_file():
                    files[name] = e
        for name in self.written:
            e = self._entry(name)
            if e is not None:
                files[name] = e
        from . import __version__

        data = {"written_by": f"oma {__version__}",
                "time": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                "complete": complete, "files": [files[k] for k in sorted(files)]}
        atomic_write_text(self.root / MANIFEST_NAME, json.dumps(data, indent=1) + "\n")

    def _remove_stale(self) -> None:
        self.stale_kept = []
        for name, e in self._previous.items():
            if name in self.written:
                continue
            p = self.root / name
            if not p.is_file():
                continue
            if e.get("sha256") and _sha256(p) != e["sha256"]:
                self.stale_kept.append(name)  # changed by someone since oma wrote it
                continue
            p.unlink()
            parent = p.parent
            while parent != self.root and parent.is_dir() and not any(parent.iterdir()):
                parent.rmdir()
                parent = parent.parent

    # -- files
    def _name(self, name) -> str:
        rel = Path(name)
        if rel.is_absolute():
            try:
                rel = rel.relative_to(self.root.resolve())
            except ValueError:
                try:
                    rel = rel.relative_to(self.root)
                except ValueError:
                    raise OutputError(f"{name} is outside the report folder {self.root}") from None
        if any(part == ".." for part in rel.parts) or rel.name in ("", LOCK_NAME, MANIFEST_NAME):
            raise OutputError(f"{name!r} is not a file name inside the report folder {self.root}")
        return rel.as_posix()

    def path(self, name) -> Path:
        """The path of ``name`` inside the folder (parents created), recorded as oma's file."""
        rel = self._name(name)
        p = self.root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        self.written[rel] = None
        return p

    def register(self, path) -> None:
        """Record a file written inside the folder by other code as one of oma's files."""
        self.written[self._name(path)] = None

    def register_changed(self, since: float | None = None) -> list:
        """Record every file in the folder changed since ``since`` (default: entry) as oma's.

        For library writers that take a folder and write into it themselves.
        Returns the names registered.
        """
        t = self._t_enter if since is None else since
        names = []
        for p in self.root.rglob("*"):
            if p.is_file() and p.name not in (LOCK_NAME, MANIFEST_NAME) \
                    and not p.name.startswith(".oma-probe-") and p.stat().st_mtime >= t:
                names.append(self._name(p.relative_to(self.root)))
        for n in names:
            self.written[n] = None
        return names

    @contextmanager
    def atomic(self, name):
        """:func:`atomic_path` for ``name`` inside the folder (recorded as oma's file)."""
        with atomic_path(self.path(name)) as tmp:
            yield tmp

    def write_bytes(self, name, data: bytes) -> Path:
        """Write ``name`` atomically inside the folder; returns its path."""
        return atomic_write_bytes(self.path(name), data)

    def write_text(self, name, text: str) -> Path:
        """Write ``name`` atomically inside the folder (UTF-8); returns its path."""
        return atomic_write_text(self.path(name), text)
