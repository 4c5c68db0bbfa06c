"""The passages a diagnosis works on: what stays fixed per passage, and one simulate+compare.

Plain values: a :class:`PassageSetup` per passage, :func:`t_exit` of a model, and an
:class:`Evaluator` that simulates a model on a passage's time grid and compares it with the
measured record (counting the simulations it spends).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from ..core import Record
from .comparison import Comparison, compare

__all__ = ["PassageSetup", "Evaluator", "default_simulate", "t_exit", "as_named",
           "resolve_passage", "alignment_limit"]


def default_simulate(model, measured: Record, *, sensors=None) -> Record:
    """Simulate ``model`` on the time grid of ``measured`` (same fs and duration).

    The sensors are ``sensors`` (a SensorLayout or (name, x, y) rows) or, by
    default, the measured record's vertical channels at their positions.
    """
    from ..sim import simulate

    if sensors is None:
        rows = []
        for c, p, d in zip(measured.channels, measured.positions, measured.directions):
            if d not in ("z", ""):
                continue
            if not (np.isfinite(p[0]) and np.isfinite(p[1])):
                raise ValueError(f"channel {c!r} of the measured record has no (x, y) position; "
                                 "give sensors= (a SensorLayout) or positions in the record")
            rows.append((c, float(p[0]), float(p[1])))
        sensors = rows
    return simulate(model, fs=measured.fs, duration=measured.duration, sensors=sensors).record


def t_exit(model) -> float:
    """Time the last axle leaves the span in the record of ``model``, s."""
    dist = model.bridge.span + model.train.length
    speed = model.speed
    if hasattr(speed, "time_at"):
        tau = float(speed.time_at(dist)) - float(getattr(speed, "t_start", 0.0))
        if math.isfinite(tau):
            return float(model.t_entry + tau)
    return float(model.t_entry + dist / model.entry_speed)


def alignment_limit(frequencies_hz, *, fraction: float = 0.25, cap: float = 0.1) -> float:
    """Largest entry-time correction the alignment may make, s: ``fraction`` of the
    period of the first mode (a larger shift could turn an inverted signal into an
    apparently matching one half a period later), at most ``cap``."""
    f = np.asarray(frequencies_hz, float)
    f = f[np.isfinite(f) & (f > 0)]
    if not f.size:
        return float(cap)
    return float(min(cap, fraction / float(f.min())))


@dataclass(frozen=True)
class PassageSetup:
    """What stays fixed for one passage while candidate models are compared.

    Attributes
    ----------
    name : str
    model : PassageModel
        The baseline model as given.
    measured : Record
    t_entry, t_exit : float
        s after the record's first sample (stated kinematics).
    options : mapping
        Keywords of :func:`oma.compare.compare` for this passage.
    """

    name: str
    model: object
    measured: Record
    t_entry: float
    t_exit: float
    options: Mapping


def make_setup(name: str, model, measured: Record) -> PassageSetup:
    """The setup of one passage from its baseline model and its record."""
    if not isinstance(measured, Record):
        raise TypeError(f"measured passage {name!r} must be a Record, got "
                        f"{type(measured).__name__}")
    freqs = np.asarray(model.bridge.frequency_hz)
    return PassageSetup(name, model, measured, float(model.t_entry), t_exit(model),
                        {"modes": freqs, "speed": model.entry_speed, "train": model.train,
                         "max_shift": alignment_limit(freqs)})


class Evaluator:
    """Simulate + compare one passage; counts the simulations.

    Parameters
    ----------
    simulate : callable
        ``simulate(model, measured_record) -> Record``.
    setups : mapping
        Passage name -> PassageSetup.
    compare_options : mapping
        Extra keywords of :func:`oma.compare.compare` (override the setups').
    """

    def __init__(self, simulate: Callable, setups: Mapping, compare_options: Mapping):
        self.simulate = simulate
        self.setups = setups
        self.options = dict(compare_options)
        self.n = 0

    def __call__(self, model, name: str, *, dtw: bool = True) -> Comparison:
        s = self.setups[name]
        self.n += 1
        sim = self.simulate(model, s.measured)
        opts = {**s.options, **self.options}
        if not dtw:  # a fit: the error only
            opts["dtw_window"] = 0.0
            opts["mode_peaks"] = False
        if "t_entry" not in sim.meta:
            sim = sim.with_meta(t_entry=model.t_entry)
        return compare(sim, s.measured, t_entry=s.t_entry, t_exit=s.t_exit, **opts)


def as_named(items) -> dict:
    """Passages by name: a mapping's keys as strings, a sequence's as '1', '2', ..."""
    if isinstance(items, Mapping):
        return {str(k): v for k, v in items.items()}
    return {str(i + 1): v for i, v in enumerate(list(items))}


def resolve_passage(key, names, what: str, keyed: bool) -> str:
    """The passage name ``key`` refers to (a name, or a 0-based index for a sequence)."""
    if keyed or isinstance(key, str):
        if str(key) in names:
            return str(key)
    elif isinstance(key, (int, np.integer)) and not isinstance(key, bool):
        if 0 <= key < len(names):
            return names[key]
    raise ValueError(f"{what}={key!r} names no passage; passages are {names}"
                     + ("" if keyed else " (or an index 0..n-1)"))
