"""Optional dependencies that fail kindly."""

from __future__ import annotations

import importlib

__all__ = ["require", "MissingDependency"]


class MissingDependency(ImportError):
    """An optional package is not installed; the message names the extra to install.

    Attributes
    ----------
    extra : str
        The ``bridge-oma`` extra that provides the package.
    """

    def __init__(self, message: str, *, name: str, extra: str):
        super().__init__(message, name=name)
        self.extra = extra


def require(module: str, extra: str):
    """Import ``module`` or raise :class:`MissingDependency` naming the pip extra to install.

    Parameters
    ----------
    module : str
        Importable module name, e.g. ``"nptdms"``.
    extra : str
        The ``bridge-oma`` extra that provides it, e.g. ``"tdms"``.
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingDependency(
            f"this feature needs the optional package {module!r}; install it with "
            f'pip install "bridge-oma[{extra}]"', name=module, extra=extra) from exc
