"""oma: operational modal analysis for bridge measurements.

Read field records into a :class:`Record`, identify modes from ambient vibration,
estimate damping from the free decay after trains, simulate trains crossing the
bridge with the identified modes, compare with the measurement and diagnose the
missing physical effect.

The top level exports the nouns only; the verbs live in the subpackages:
``oma.io``, ``oma.signal``, ``oma.modal``, ``oma.identify``, ``oma.sim``,
``oma.compare``, ``oma.plot``.  The nouns are loaded at their first use
(``oma.Record``, ``from oma import Record``), with numpy: importing ``oma`` alone,
or the ``oma`` command's argument parsing, loads neither.
"""

from typing import TYPE_CHECKING

__version__ = "0.1.0"

__all__ = ["Record", "ModalSet", "PoleSet", "SensorLayout", "__version__"]

_NOUNS = ("Record", "ModalSet", "PoleSet", "SensorLayout")

if TYPE_CHECKING:
    from .core import ModalSet, PoleSet, Record, SensorLayout


def __getattr__(name):
    if name in _NOUNS:
        from . import core

        value = getattr(core, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'oma' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_NOUNS))
