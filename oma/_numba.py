"""A thin shim around :func:`numba.njit`: compiled lazily, cached in a user folder.

Every kernel in ``oma`` is decorated with :func:`njit` from this module, so the
compile flags live in one place.  When numba is not installed, or when the
environment variable ``NUMBA_DISABLE_JIT=1`` is set, the decorator returns the
plain Python function: the same kernels then run slowly but correctly.

Lazy.  Importing a module with kernels does not import numba (about 0.2 s):
the decorator returns a light proxy, and the first call of any oma kernel
imports numba, makes the dispatchers of every oma kernel defined so far and
puts them in place of the proxies in the ``oma`` modules (so kernels that call
kernels are compiled against the real dispatchers).

Cache.  Compiled kernels are cached (``cache=True``) in a user cache folder,
never beside the installed package: ``NUMBA_CACHE_DIR`` when it is set, else
``$XDG_CACHE_HOME/oma/numba`` (``~/.cache/oma/numba``; on macOS
``~/Library/Caches/oma/numba``, on Windows ``%LOCALAPPDATA%\\oma\\cache\\numba``).
This is done for oma's kernels only, through a cache class of their own
(numba's documented locator classes), without touching numba's configuration
or the environment, so other libraries' numba caches are unchanged.  If
numba's caching internals are not as expected the kernels are compiled
without a cache.
"""

from __future__ import annotations

import functools
import importlib.util
import os
import sys
import threading
from pathlib import Path

__all__ = ["njit", "prange", "HAVE_NUMBA", "JIT_FLAGS", "cache_dir"]

#: flags shared by every serial kernel
JIT_FLAGS = {"cache": True, "fastmath": False, "error_model": "numpy", "nogil": True}

#: numba is installed and not disabled by NUMBA_DISABLE_JIT=1
HAVE_NUMBA = (os.environ.get("NUMBA_DISABLE_JIT", "0") != "1"
              and importlib.util.find_spec("numba") is not None)

def prange(*args):
    """:func:`numba.prange` in compiled kernels, :func:`range` otherwise.

    Import it from here (``from oma._numba import njit, prange``) instead of
    from numba, so that importing a kernel module does not import numba: when
    the kernels are compiled, module globals bound to this function are
    replaced by ``numba.prange``.
    """
    return range(*args)


_lock = threading.RLock()
_pending: list = []
_cache_class = {}


def cache_dir() -> Path:
    """The folder of oma's compiled-kernel cache (``NUMBA_CACHE_DIR`` if set)."""
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    home = Path.home()
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA") or home / "AppData" / "Local")
        return base / "oma" / "cache" / "numba"
    if sys.platform == "darwin":
        return home / "Library" / "Caches" / "oma" / "numba"
    base = os.environ.get("XDG_CACHE_HOME")
    return (Path(base) if base and os.path.isabs(base) else home / ".cache") / "oma" / "numba"


def _function_cache_class():
    """numba's FunctionCache with a locator that writes into :func:`cache_dir` only."""
    if "cls" in _cache_class:
        return _cache_class["cls"]
    cls = None
    try:
        from numba.core import caching as c

        base = getattr(c, "UserProvidedCacheLocator", None) or getattr(
            c, "_UserProvidedCacheLocator")

        class OmaCacheLocator(base):
            """Cache files under oma's user cache folder, keyed by the source path."""

            def __init__(self, py_func, py_file):
                self._py_file = py_file
                self._lineno = py_func.__code__.co_firstlineno
                self._cache_path = os.path.join(os.fspath(cache_dir()),
                                                self.get_suitable_cache_subpath(py_file))

            @classmethod
            def from_function(cls, py_func, py_file):
                if not os.path.exists(py_file):
                    return None
                self = cls(py_func, py_file)
                try:
                    self.ensure_cache_path()
                except OSError:
                    return None
                return self

        class OmaCacheImpl(c.CompileResultCacheImpl):
            _locator_classes = [OmaCacheLocator]

        class OmaFunctionCache(c.FunctionCache):
            _impl_class = OmaCacheImpl

        cls = OmaFunctionCache
    except Exception:  # pragma: no cover - another numba layout: no cache
        cls = None
    _cache_class["cls"] = cls
    return cls


class _LazyKernel:
    """Stands for a numba kernel until the first call of any oma kernel."""

    def __init__(self, func, sigs, flags):
        self._func, self._sigs, self._flags = func, sigs, flags
        self._disp = None
        functools.update_wrapper(self, func)

    def _dispatcher(self):
        if self._disp is None:
            _materialise()
        return self._disp

    def __call__(self, *args, **kwargs):
        return self._dispatcher()(*args, **kwargs)

    def __getattr__(self, name):  # py_func, signatures, ... of the dispatcher
        if name.startswith("__") or name in ("_func", "_sigs", "_flags", "_disp"):
            raise AttributeError(name)
        return getattr(self._dispatcher(), name)

    def __repr__(self):
        state = "compiled" if self._disp is not None else "not yet compiled"
        return f"<oma kernel {self._func.__qualname__} ({state})>"


def _make(numba, kernel: _LazyKernel):
    flags = dict(kernel._flags)
    cache = flags.pop("cache", False)
    disp = numba.njit(**flags)(kernel._func)
    if cache:
        cls = _function_cache_class()
        if cls is not None:
            try:
                disp._cache = cls(disp.py_func)
            except Exception:  # pragma: no cover - no usable cache folder: compile each time
                pass
    return disp


def _materialise() -> None:
    """Dispatchers for every pending kernel, put in place of the proxies in oma's modules."""
    with _lock:
        if not _pending:
            return
        import numba

        todo = list(_pending)
        for k in todo:
            k._disp = _make(numba, k)
        for name, mod in list(sys.modules.items()):
            if mod is None or not (name == "oma" or name.startswith("oma.")):
                continue
            d = getattr(mod, "__dict__", None)
            if not d:
                continue
            for attr, value in list(d.items()):
                if isinstance(value, _LazyKernel) and value._disp is not None:
                    d[attr] = value._disp
                elif value is prange:
                    d[attr] = numba.prange
        for k in todo:
            if k._sigs:
                for sig in k._sigs:
                    k._disp.compile(sig)
                k._disp.disable_compile()
        del _pending[:len(todo)]


def njit(*args, **kwargs):
    """Compile a kernel with numba (cached in :func:`cache_dir`) or return it unchanged.

    Use as ``@njit`` or ``@njit("float64(float64[:])")``; keyword arguments
    override :data:`JIT_FLAGS`.  Compilation happens at the first call.
    """
    flags = dict(JIT_FLAGS)
    flags.update(kwargs)

    def decorate(func, sigs=()):
        if not HAVE_NUMBA:
            return func
        kernel = _LazyKernel(func, sigs, flags)
        with _lock:
            _pending.append(kernel)
        return kernel

    if len(args) == 1 and callable(args[0]) and not kwargs:
        return decorate(args[0])
    sigs = ()
    if args:
        sigs = args[0] if isinstance(args[0], (list, tuple)) else (args[0],)

    def decorate_with_sigs(func):
        return decorate(func, sigs)

    return decorate_with_sigs
